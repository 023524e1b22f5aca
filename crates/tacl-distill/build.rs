//! Puts MuJoCo's library folder (MUJOCO_DYNAMIC_LINK_DIR, set by
//! .cargo/config.toml) and libtorch's on the rpath of this crate's tests.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    // libtorch's lib/ folder, from the direct torch-sys dependency.
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
