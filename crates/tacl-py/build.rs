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
    let mut version = "unknown".to_string();
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        // A wheel's torch folder says its version in version.py; the module
        // refuses to load beside another torch (python/tacl/__init__.py).
        let file = std::path::Path::new(&dir).join("../version.py");
        println!("cargo::rerun-if-changed={}", file.display());
        if let Ok(text) = std::fs::read_to_string(&file)
            && let Some(line) = text.lines().find(|l| l.starts_with("__version__"))
            && let Some(v) = line.split(['\'', '"']).nth(1)
        {
            version = v.to_string();
        }
    }
    println!("cargo::rustc-env=TACL_LIBTORCH_VERSION={version}");
}
