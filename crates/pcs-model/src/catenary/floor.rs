//! The floor of the catenary's modal kernel: what a mode-step must do at the least, and probes
//! of how fast this machine does it, for `pcsim bench` (see `docs/performance.md`).
//!
//! A mode-step must read the mode's eight transition coefficients, its four mode-shape values at
//! the element under the pantograph and its state between steps (three values), write the state
//! back (three values), and do the multiplies and adds of the exact transition in a fixed order
//! ([`FRICTIONLESS`], [`CONTACT_DAMPING`]). Whatever the implementation, a mode-step cannot take
//! less time than the larger of
//! * its multiplies and adds issued at the machine's peak rate for that mix
//!   ([`arithmetic_probe`]),
//! * its bytes streamed at the bandwidth of the cache level that holds the working set
//!   (`modes × bytes per mode`, [`stream_probe`]),
//! * with contact damping, one floating-point add latency per mode: the four sums are kept
//!   serial in mode order so that the results do not change ([`add_latency_probe`]).
//!
//! The probes are compiled like the kernel: with AVX2 when the CPU has it (checked at run time),
//! else for baseline x86-64; they only have to be timed.

/// What one mode-step of the kernel must do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeStepCost {
    /// Floating-point multiplies.
    pub multiplies: u32,
    /// Floating-point adds.
    pub adds: u32,
    /// Adds that form a chain from one mode to the next (serial sums).
    pub serial_adds: u32,
    /// Bytes read: 8 coefficients, 4 mode-shape values, 3 state values.
    pub bytes_read: u32,
    /// Bytes written: 3 state values.
    pub bytes_written: u32,
}

/// The frictionless pass (no contact damping): commit `f₀ = φ F`, `q`, `q̇` (3 multiplies,
/// 2 adds), shape `φ` (4, 3), free response `qp`, `vp` (6, 4), sums `Σ φ qp`, `Σ φ² g1q`
/// (3, 2).
pub const FRICTIONLESS: ModeStepCost = ModeStepCost {
    multiplies: 16,
    adds: 11,
    serial_adds: 0,
    bytes_read: 120,
    bytes_written: 24,
};

/// The pass with contact damping: the frictionless work, the slope `φ'` (4, 3), and the rate
/// sums and their products (6 multiplies, 4 adds), the four sums serial in mode order.
pub const CONTACT_DAMPING: ModeStepCost = ModeStepCost {
    multiplies: 26,
    adds: 18,
    serial_adds: 1,
    bytes_read: 120,
    bytes_written: 24,
};

/// Independent multiply chains of the arithmetic probe.
const MUL_CHAINS: usize = 8;
/// Independent add chains of the arithmetic probe (8 : 6, near the kernel's 16 : 11).
const ADD_CHAINS: usize = 6;

/// Runs `iterations` rounds of [`MUL_CHAINS`] independent 4-wide multiplies and [`ADD_CHAINS`]
/// independent 4-wide adds (the kernel's mix of multiplies and adds); returns a checksum. Time it
/// and divide by `iterations × 8 × 4` for the time per multiply in that mix.
pub fn arithmetic_probe(iterations: usize) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { avx2::arithmetic(iterations) };
        }
    }
    arithmetic_body(iterations)
}

/// Multiplies per round of [`arithmetic_probe`] (lanes counted).
pub const ARITHMETIC_PROBE_MULTIPLIES: usize = MUL_CHAINS * 4;

fn arithmetic_body(iterations: usize) -> f64 {
    // Baseline x86-64 has SSE2: two lanes per register.
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe {
            let c = _mm_set1_pd(std::hint::black_box(1.0 + 1e-12));
            let d = _mm_set1_pd(std::hint::black_box(1e-300));
            let mut m = [_mm_set1_pd(1.0); 2 * MUL_CHAINS];
            let mut a = [_mm_setzero_pd(); 2 * ADD_CHAINS];
            for _ in 0..iterations {
                for x in m.iter_mut() {
                    *x = _mm_mul_pd(*x, c);
                }
                for x in a.iter_mut() {
                    *x = _mm_add_pd(*x, d);
                }
            }
            let mut t = [0.0; 2];
            let mut s = 0.0;
            for x in m.iter().chain(a.iter()) {
                _mm_storeu_pd(t.as_mut_ptr(), *x);
                s += t[0] + t[1];
            }
            s
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let c = std::hint::black_box(1.0 + 1e-12);
        let d = std::hint::black_box(1e-300);
        let mut m = [1.0f64; 4 * MUL_CHAINS];
        let mut a = [0.0f64; 4 * ADD_CHAINS];
        for _ in 0..iterations {
            for x in m.iter_mut() {
                *x *= c;
            }
            for x in a.iter_mut() {
                *x += d;
            }
        }
        m.iter().chain(a.iter()).sum()
    }
}

/// Runs a chain of `n` dependent adds; returns its result. Time it and divide by `n` for the
/// latency of one add.
pub fn add_latency_probe(n: usize) -> f64 {
    let d = std::hint::black_box(1e-300);
    let mut x = std::hint::black_box(1.0f64);
    for _ in 0..n / 4 {
        x += d;
        x += d;
        x += d;
        x += d;
    }
    x
}

/// One pass of the kernel's memory traffic without its arithmetic: reads all of `read_only`
/// and all of `read_write`, and writes `read_write` back; returns a checksum. With
/// `read_only.len() = 12 · modes` and `read_write.len() = 3 · modes` it moves
/// [`ModeStepCost::bytes_read`] and [`ModeStepCost::bytes_written`] per mode over a working set of
/// the kernel's size (per block of four modes: 48 values read-only, 12 read-write).
pub fn stream_probe(read_only: &[f64], read_write: &mut [f64]) -> f64 {
    let blocks = read_write.len() / 12;
    assert!(
        read_write.len() == 12 * blocks && read_only.len() == 48 * blocks,
        "stream probe: 48 read-only and 12 read-write values per block of four modes"
    );
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above); lengths checked above.
            return unsafe { avx2::stream(read_only, read_write) };
        }
    }
    stream_body(read_only, read_write)
}

#[inline(always)]
fn stream_body(read_only: &[f64], read_write: &mut [f64]) -> f64 {
    let mut acc = [[0.0f64; 4]; 4];
    for (ro, rw) in read_only
        .chunks_exact(48)
        .zip(read_write.chunks_exact_mut(12))
    {
        for (k, x) in ro.chunks_exact(4).enumerate() {
            for l in 0..4 {
                acc[k % 4][l] = acc[k % 4][l].max(x[l]);
            }
        }
        for x in rw.chunks_exact_mut(4) {
            for l in 0..4 {
                x[l] = x[l].max(acc[0][l]);
            }
        }
    }
    acc.iter().flatten().sum()
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn arithmetic(iterations: usize) -> f64 {
        use super::{ADD_CHAINS, MUL_CHAINS};
        let c = _mm256_set1_pd(std::hint::black_box(1.0 + 1e-12));
        let d = _mm256_set1_pd(std::hint::black_box(1e-300));
        let mut m = [_mm256_set1_pd(1.0); MUL_CHAINS];
        let mut a = [_mm256_setzero_pd(); ADD_CHAINS];
        for _ in 0..iterations {
            for x in m.iter_mut() {
                *x = _mm256_mul_pd(*x, c);
            }
            for x in a.iter_mut() {
                *x = _mm256_add_pd(*x, d);
            }
        }
        let mut s = _mm256_setzero_pd();
        for x in m.iter().chain(a.iter()) {
            s = _mm256_add_pd(s, *x);
        }
        let mut t = [0.0; 4];
        _mm256_storeu_pd(t.as_mut_ptr(), s);
        t.iter().sum()
    }

    /// The kernel's loads and stores, with `max` (not an add, so the arithmetic pipes are free)
    /// to keep every load live.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn stream(read_only: &[f64], read_write: &mut [f64]) -> f64 {
        let mut acc = [_mm256_setzero_pd(); 4];
        let blocks = read_only.len() / 48;
        let (ro, rw) = (read_only.as_ptr(), read_write.as_mut_ptr());
        for b in 0..blocks {
            let r = ro.add(48 * b);
            for k in 0..12 {
                acc[k % 4] = _mm256_max_pd(acc[k % 4], _mm256_loadu_pd(r.add(4 * k)));
            }
            let w = rw.add(12 * b);
            for k in 0..3 {
                let x = _mm256_loadu_pd(w.add(4 * k));
                _mm256_storeu_pd(w.add(4 * k), _mm256_max_pd(x, acc[k]));
            }
        }
        let mut t = [0.0; 4];
        _mm256_storeu_pd(
            t.as_mut_ptr(),
            _mm256_add_pd(_mm256_add_pd(acc[0], acc[1]), _mm256_add_pd(acc[2], acc[3])),
        );
        t.iter().sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probes_compute_what_they_say() {
        // (1 + 1e-12)^10 on each multiply lane, 10 × 1e-300 on each add lane.
        let a = arithmetic_probe(10);
        let want = (MUL_CHAINS * 4) as f64 * (1.0f64 + 1e-12).powi(10);
        assert!((a - want).abs() < 1e-9, "{a} vs {want}");
        assert_eq!(add_latency_probe(8), 1.0);
        let ro: Vec<f64> = (0..96).map(|i| i as f64).collect();
        let mut rw = vec![-1.0; 24];
        let s = stream_probe(&ro, &mut rw);
        assert!(s > 0.0);
        // Every written value is the running max of lane 0's loads, never below the old value.
        assert!(rw.iter().all(|&x| x >= 0.0));
        // The counts add up: 12 values read-only and 3 read-write per mode, 8 bytes each.
        assert_eq!(FRICTIONLESS.bytes_read, (12 + 3) * 8);
        assert_eq!(FRICTIONLESS.bytes_written, 3 * 8);
    }
}
