//! Puts libtorch's lib/ folder (from torch-sys, which found it through the
//! LIBTORCH of .cargo/config.toml) on the rpath of this crate's tests, and
//! compiles the two-function shim that asks libtorch which CPU kernels it
//! runs (src/kernels/capability.cpp). Only libtorch_cpu and libc10 end up
//! needed; `-ltorch` is not added on purpose, it would pull every CUDA
//! library (docs/learning.md).
fn main() {
    println!("cargo::rerun-if-changed=src/kernels/capability.cpp");
    cc::Build::new()
        .cpp(true)
        .std("c++17")
        .file("src/kernels/capability.cpp")
        .compile("tacl_capability");
    let mut version = "unknown".to_string();
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo::rustc-link-search=native={dir}");
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
        // A wheel's torch folder says its version in version.py (the
        // Python package refuses to load beside another torch).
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
    println!("cargo::rustc-link-lib=dylib=torch_cpu");
    println!("cargo::rustc-link-lib=dylib=c10");
}
