//! Puts libtorch's lib/ folder (from torch-sys, which found it through the
//! LIBTORCH of .cargo/config.toml) on the rpath of this crate's tests. Only
//! libtorch_cpu and libc10 end up needed; `-ltorch` is not added on purpose,
//! it would pull every CUDA library (see scripts/setup-libtorch.sh).
fn main() {
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo::rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
