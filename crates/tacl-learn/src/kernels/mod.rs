//! Which CPU kernels libtorch runs, and the setting that pins them to one
//! path every x86-64 CPU has.
//!
//! libtorch picks its vector kernels by CPU: ATen's own (`ATEN_CPU_CAPABILITY`:
//! DEFAULT, AVX2 or AVX512), oneMKL's matrix products (its code branch) and
//! oneDNN's convolutions (its instruction set). An AVX2 machine and an
//! AVX-512 machine therefore sum in other orders and a run's weights differ
//! from the first update. [`CpuKernels::Portable`] names the path every
//! x86-64 CPU runs: ATen's DEFAULT kernels, oneMKL's COMPATIBLE branch (SSE2,
//! the one branch oneMKL keeps on non-Intel CPUs too) and oneDNN at SSE4.1.
//! libtorch reads these variables once, before its first operation, so the
//! program sets them by starting itself again ([`CpuKernels::missing_env`]).

use serde::{Deserialize, Serialize};

/// Which CPU kernels a run's tensor operations use (`runner.cpu_kernels`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CpuKernels {
    /// The fastest this CPU has: runs repeat on CPUs of the same kind only.
    #[default]
    Native,
    /// One path on every x86-64 CPU: runs repeat across CPU kinds.
    Portable,
}

/// The environment of [`CpuKernels::Portable`].
pub const PORTABLE_ENV: [(&str, &str); 3] = [
    ("ATEN_CPU_CAPABILITY", "default"),
    ("MKL_CBWR", "COMPATIBLE"),
    ("ONEDNN_MAX_CPU_ISA", "SSE41"),
];

impl CpuKernels {
    /// The setting's name as configs spell it.
    pub fn name(self) -> &'static str {
        match self {
            CpuKernels::Native => "native",
            CpuKernels::Portable => "portable",
        }
    }

    /// The environment variables this process lacks for these kernels
    /// (none for native: the variables a user set stay theirs).
    pub fn missing_env(self) -> Vec<(&'static str, &'static str)> {
        match self {
            CpuKernels::Native => Vec::new(),
            CpuKernels::Portable => PORTABLE_ENV
                .into_iter()
                .filter(|(k, v)| std::env::var(k).ok().as_deref() != Some(*v))
                .collect(),
        }
    }
}

/// The CPU kernels a process runs, as a run records them (its config.toml's
/// `[cpu]`): so that a user can see why two runs differ.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CpuRecord {
    /// The processor (`model name` of /proc/cpuinfo).
    #[serde(default)]
    pub model: String,
    /// ATen's vector path: DEFAULT, AVX2 or AVX512.
    #[serde(default)]
    pub cpu_capability: String,
    /// oneMKL's reproducibility branch: OFF (it picks by CPU), COMPATIBLE,
    /// AVX2, ...
    #[serde(default)]
    pub mkl_cbwr: String,
    /// oneDNN's instruction-set ceiling (`ONEDNN_MAX_CPU_ISA`; ALL when unset).
    #[serde(default)]
    pub onednn_max_cpu_isa: String,
}

impl CpuRecord {
    /// This process's kernels. Asking fixes ATen's choice, as its first
    /// operation would.
    pub fn current() -> CpuRecord {
        CpuRecord {
            model: cpu_model(),
            cpu_capability: aten_cpu_capability(),
            mkl_cbwr: mkl_branch_name(mkl_cbwr_branch()),
            onednn_max_cpu_isa: ["ONEDNN_MAX_CPU_ISA", "DNNL_MAX_CPU_ISA"]
                .iter()
                .find_map(|k| std::env::var(k).ok())
                .unwrap_or_else(|| "ALL".into()),
        }
    }

    /// Whether two records name the same kernels (the processor's name
    /// aside: two CPUs on one path compute alike).
    pub fn same_kernels(&self, other: &CpuRecord) -> bool {
        self.cpu_capability == other.cpu_capability
            && self.mkl_cbwr == other.mkl_cbwr
            && self.onednn_max_cpu_isa == other.onednn_max_cpu_isa
    }

    /// One line: `AVX512 (oneMKL branch OFF, oneDNN ALL) on <model>`.
    pub fn summary(&self) -> String {
        format!(
            "{} (oneMKL branch {}, oneDNN {}) on {}",
            self.cpu_capability,
            self.mkl_cbwr,
            self.onednn_max_cpu_isa,
            if self.model.is_empty() {
                "an unnamed CPU"
            } else {
                &self.model
            }
        )
    }
}

unsafe extern "C" {
    fn tacl_aten_cpu_capability(buf: *mut std::ffi::c_char, len: usize) -> usize;
    fn tacl_mkl_cbwr_branch() -> std::ffi::c_int;
}

/// ATen's vector path (`at::get_cpu_capability()`).
pub fn aten_cpu_capability() -> String {
    let mut buf = [0 as std::ffi::c_char; 64];
    // SAFETY: the shim writes at most buf.len() bytes, NUL-terminated.
    unsafe { tacl_aten_cpu_capability(buf.as_mut_ptr(), buf.len()) };
    // SAFETY: NUL-terminated within buf (above).
    unsafe { std::ffi::CStr::from_ptr(buf.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

/// oneMKL's code branch (its MKL_CBWR_* constants; 1 is OFF).
pub fn mkl_cbwr_branch() -> i32 {
    // SAFETY: a query without arguments to check.
    unsafe { tacl_mkl_cbwr_branch() }
}

/// The name oneMKL's documentation gives a branch code (STRICT flag aside).
pub fn mkl_branch_name(code: i32) -> String {
    let name = match code & 0xffff {
        1 => "OFF",
        2 => "AUTO",
        3 => "COMPATIBLE",
        4 => "SSE2",
        6 => "SSSE3",
        7 => "SSE4_1",
        8 => "SSE4_2",
        9 => "AVX",
        10 => "AVX2",
        11 => "AVX512_MIC",
        12 => "AVX512",
        13 => "AVX512_MIC_E1",
        14 => "AVX512_E1",
        _ => return format!("code {code}"),
    };
    if code & 0x10000 != 0 {
        format!("{name},STRICT")
    } else {
        name.into()
    }
}

/// The processor's name, from /proc/cpuinfo (empty where there is none).
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_default()
}
