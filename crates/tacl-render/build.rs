//! Puts MuJoCo's library folder (MUJOCO_DYNAMIC_LINK_DIR, set by
//! .cargo/config.toml) on the rpath of this crate's tests.
fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
