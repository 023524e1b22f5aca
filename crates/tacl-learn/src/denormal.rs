//! Flushing denormal floats to zero (the CPU's FTZ and DAZ modes, what
//! `torch.set_flush_denormal(True)` sets). Long training drives some
//! gradients of the depth student into the denormal range, where every
//! operation on them takes tens of times longer: measured here, the DAgger
//! update went from 2 s to 6 s an iteration over its first 15 iterations,
//! and back to 2.3 s with the modes set (docs/BENCHMARKS.md). The modes
//! belong to a thread; threads started afterwards (libtorch's OpenMP
//! workers, the simulator's pool) inherit them from the thread that starts
//! them.

/// Sets (or clears) FTZ and DAZ on the calling thread until the guard is
/// dropped, when the previous modes come back. On CPUs other than x86-64
/// it does nothing ([`DenormalGuard::active`] is false).
pub fn flush_denormals(on: bool) -> DenormalGuard {
    DenormalGuard::set(on)
}

/// The previous floating-point modes of a thread, restored on drop.
#[derive(Debug)]
pub struct DenormalGuard {
    previous: Option<u32>,
}

/// MXCSR's flush-to-zero (bit 15) and denormals-are-zero (bit 6).
#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = 0x8040;

impl DenormalGuard {
    #[cfg(target_arch = "x86_64")]
    #[allow(deprecated)]
    fn set(on: bool) -> Self {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        // SAFETY: only the FTZ and DAZ bits of this thread's MXCSR change;
        // no other state is touched and the previous value is restored.
        unsafe {
            let previous = _mm_getcsr();
            let next = if on {
                previous | FTZ_DAZ
            } else {
                previous & !FTZ_DAZ
            };
            _mm_setcsr(next);
            Self {
                previous: Some(previous),
            }
        }
    }

    #[cfg(not(target_arch = "x86_64"))]
    fn set(_on: bool) -> Self {
        Self { previous: None }
    }

    /// Whether the modes could be set on this CPU.
    pub fn active(&self) -> bool {
        self.previous.is_some()
    }
}

impl Drop for DenormalGuard {
    #[allow(deprecated)]
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if let Some(p) = self.previous {
            // SAFETY: restores the value read in `set`.
            unsafe { std::arch::x86_64::_mm_setcsr(p) };
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn denormals_flush_while_the_guard_lives() {
        let tiny = std::hint::black_box(1e-39f32);
        let half = |x: f32| std::hint::black_box(x) * std::hint::black_box(0.5f32);
        assert!(half(tiny) > 0.0, "denormals by default");
        {
            let g = super::flush_denormals(true);
            if g.active() {
                assert_eq!(half(tiny), 0.0, "flushed");
            }
        }
        assert!(half(tiny) > 0.0, "restored");
    }
}
