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
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo::rustc-link-search=native={dir}");
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
    println!("cargo::rustc-link-lib=dylib=torch_cpu");
    println!("cargo::rustc-link-lib=dylib=c10");
}
