//! Where the module finds MuJoCo's and libtorch's shared libraries. Installed,
//! it sits in site-packages/tacl/ beside the `mujoco` and `torch` wheels it
//! was built against (python/pyproject.toml pins both), so it looks in
//! `$ORIGIN/../mujoco` and `$ORIGIN/../torch/lib` first; then in the
//! repository's own .deps/ (an in-place build), as the binaries do.
fn main() {
    println!("cargo::rustc-link-arg=-Wl,-rpath,$ORIGIN/../mujoco:$ORIGIN/../torch/lib");
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    if let Ok(dir) = std::env::var("MUJOCO_DYNAMIC_LINK_DIR") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
