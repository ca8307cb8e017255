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
//!   (`modes × bytes per mode`, [`StreamProbe`]),
//! * the adds chained from one mode to the next, one floating-point add latency each
//!   ([`latency_probe`]); none in either path, whose sums are four partial sums by mode index
//!   modulo 4 (with contact damping they were serial in mode order before, one per mode).
//!
//! The multibody pantograph adds a per-step cost that no throughput can hide: its implicit step
//! is a chain of two Newton iterations, each a sine and cosine, two square roots, six divisions
//! and some forty dependent adds and multiplies from one iterate to the next
//! ([`MULTIBODY_CHAIN`]); its floor is that chain's latency ([`latency_probe`]).
//!
//! The arithmetic and memory probes run at every vector width the CPU has ([`probe_widths`]:
//! baseline x86-64, AVX2, AVX-512F, checked at run time), so that the floor is that of the
//! fastest width per value on this machine; they only have to be timed.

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
/// sums and their products (6 multiplies, 4 adds); the four sums are partial sums by mode index
/// modulo 4, as in the frictionless pass.
pub const CONTACT_DAMPING: ModeStepCost = ModeStepCost {
    multiplies: 26,
    adds: 18,
    serial_adds: 0,
    bytes_read: 120,
    bytes_written: 24,
};

/// The dependency chain of one step of the multibody pantograph, from the start of the step to
/// its converged force (two Newton iterations in contact, the usual case). Per iteration, each
/// operation needing the one before: the lower-arm angle (3 adds and multiplies), `sin θ, cos θ`,
/// the elbow and its squared distance to the push-rod hinge (4), its square root and reciprocal,
/// the circle intersection (3) and its square root, the lever and push-rod directions and the
/// transmission determinant (6) and its reciprocal, the angle rate `dα/dθ` (2); then the head
/// lever arm and the head's free response (7), its height (a division), the contact force (3 and
/// a division), the head acceleration (1 and a division), the head height (2), the residual of
/// the frame equation (7), the Newton step (a division) and the update (1). Only operations on
/// that one path are counted, so the chain's latency is a lower bound of the step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatencyChain {
    /// `sin_cos` calls.
    pub sin_cos: u32,
    /// Square roots.
    pub sqrt: u32,
    /// Divisions.
    pub div: u32,
    /// Adds and multiplies (each one add latency).
    pub add_or_mul: u32,
}

/// [`LatencyChain`] of a multibody step: two Newton iterations of one `sin_cos`, two square
/// roots, six divisions and 41 adds and multiplies (40 in the last, which stops at the step).
pub const MULTIBODY_CHAIN: LatencyChain = LatencyChain {
    sin_cos: 2,
    sqrt: 4,
    div: 12,
    add_or_mul: 81,
};

/// Which operation [`latency_probe`] chains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LatencyOp {
    /// `x ← x + d`.
    Add,
    /// `x ← c / x`.
    Div,
    /// `x ← √x`.
    Sqrt,
    /// `x ← sin(x) + cos(x)·0` (the sine and cosine of `f64::sin_cos`, then one add).
    SinCos,
}

/// Runs a chain of `n` dependent operations `op`; returns its result. Time it and divide by `n`
/// for the latency of one operation (for [`LatencyOp::SinCos`] subtract one add latency).
pub fn latency_probe(op: LatencyOp, n: usize) -> f64 {
    let d = std::hint::black_box(1e-300);
    let c = std::hint::black_box(1.0 + 1e-9);
    let mut x = std::hint::black_box(0.7f64);
    match op {
        LatencyOp::Add => {
            for _ in 0..n {
                x += d;
            }
        }
        LatencyOp::Div => {
            for _ in 0..n {
                x = c / x;
            }
        }
        LatencyOp::Sqrt => {
            for _ in 0..n {
                x = x.sqrt();
            }
        }
        LatencyOp::SinCos => {
            for _ in 0..n {
                let (s, co) = x.sin_cos();
                x = s + co * d;
            }
        }
    }
    x
}

/// The latency floor of a chain, ns, from the per-operation latencies (ns) of
/// [`latency_probe`]: `[add, div, sqrt, sin_cos]`.
pub fn chain_ns(chain: &LatencyChain, latency_ns: [f64; 4]) -> f64 {
    let [add, div, sqrt, sc] = latency_ns;
    chain.add_or_mul as f64 * add
        + chain.div as f64 * div
        + chain.sqrt as f64 * sqrt
        + chain.sin_cos as f64 * sc
}

/// Independent multiply chains of the arithmetic probe.
const MUL_CHAINS: usize = 8;
/// Independent add chains of the arithmetic probe (8 : 6, near the kernel's 16 : 11).
const ADD_CHAINS: usize = 6;

/// The vector widths, in `f64` lanes, that this CPU runs the probes at: 2 (x86-64 baseline,
/// SSE2; elsewhere plain code), and 4 with AVX2 and 8 with AVX-512F where the CPU has them. The
/// floor takes, for each probe, the fastest width per value.
pub fn probe_widths() -> Vec<usize> {
    let mut w = vec![2];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            w.push(4);
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            w.push(8);
        }
    }
    w
}

/// Runs `iterations` rounds of [`MUL_CHAINS`] independent `lanes`-wide multiplies and
/// [`ADD_CHAINS`] independent `lanes`-wide adds (the kernel's mix of multiplies and adds);
/// returns a checksum, or `None` for a width not in [`probe_widths`]. Time it and divide by
/// `iterations ×` [`arithmetic_probe_multiplies`] for the time per multiply in that mix.
pub fn arithmetic_probe(lanes: usize, iterations: usize) -> Option<f64> {
    if !probe_widths().contains(&lanes) {
        return None;
    }
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the CPU supports the width's instruction set (checked just above).
        match lanes {
            8 => return Some(unsafe { avx512::arithmetic(iterations) }),
            4 => return Some(unsafe { avx2::arithmetic(iterations) }),
            _ => {}
        }
    }
    Some(arithmetic_body(iterations))
}

/// Multiplies per round of [`arithmetic_probe`] at `lanes` lanes (lanes counted).
pub fn arithmetic_probe_multiplies(lanes: usize) -> usize {
    MUL_CHAINS * lanes
}

fn arithmetic_body(iterations: usize) -> f64 {
    // Baseline x86-64 has SSE2: two lanes per register.
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86-64 baseline.
        unsafe {
            let c = _mm_set1_pd(std::hint::black_box(1.0 + 1e-12));
            let d = _mm_set1_pd(std::hint::black_box(1e-300));
            let mut m = [_mm_set1_pd(1.0); MUL_CHAINS];
            let mut a = [_mm_setzero_pd(); ADD_CHAINS];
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
        let mut m = [1.0f64; 2 * MUL_CHAINS];
        let mut a = [0.0f64; 2 * ADD_CHAINS];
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

/// Eight values on a 64-byte boundary: one aligned 512-bit load, or two 256-bit ones (the
/// kernel's blocks of eight modes).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
struct Oct([f64; 8]);

/// The kernel's memory traffic without its arithmetic, over a working set of the kernel's size:
/// per block of eight modes 12 aligned loads of eight values from a read-only stream (the
/// coefficients and the mode shapes) and 3 loads and stores on a read-write stream (the state
/// between steps), that is [`ModeStepCost::bytes_read`] and [`ModeStepCost::bytes_written`] per
/// mode. On x86-64 the loads and stores are bare moves (inline assembly, no arithmetic on the
/// values, so no arithmetic pipe limits them), 256-bit or 512-bit wide.
#[derive(Debug, Clone)]
pub struct StreamProbe {
    read_only: Vec<Oct>,
    read_write: Vec<Oct>,
}

impl StreamProbe {
    /// Buffers for `modes` modes (rounded up to a multiple of eight).
    pub fn new(modes: usize) -> Self {
        let blocks = modes.div_ceil(8);
        StreamProbe {
            read_only: vec![Oct([1.0; 8]); 12 * blocks],
            read_write: vec![Oct::default(); 3 * blocks],
        }
    }

    /// Modes covered (a multiple of eight).
    pub fn modes(&self) -> usize {
        self.read_write.len() / 3 * 8
    }

    /// One pass over the buffers with loads and stores `lanes` values wide; returns a checksum,
    /// or `None` for a width not in [`probe_widths`]. Time it and divide by [`Self::modes`].
    pub fn run(&mut self, lanes: usize) -> Option<f64> {
        if !probe_widths().contains(&lanes) {
            return None;
        }
        #[cfg(target_arch = "x86_64")]
        {
            let (ro, rw) = (&self.read_only, &mut self.read_write);
            // SAFETY: the CPU supports the width's instruction set (checked just above); the
            // moves stay inside each block's `Oct`s.
            match lanes {
                8 => unsafe { avx512::stream(ro, rw) },
                4 => unsafe { avx2::stream(ro, rw) },
                _ => stream_body(ro, rw),
            }
            Some(self.read_write[0].0[0] + self.read_only[0].0[0])
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            stream_body(&self.read_only, &mut self.read_write);
            Some(self.read_write[0].0[0])
        }
    }
}

/// The baseline stream: `max` and `min` keep every load live (not an add, so that the add pipes
/// stay free); slower than bare moves where an arithmetic pipe limits it. The accumulators start
/// at +∞, so the read-write values are written back unchanged.
fn stream_body(read_only: &[Oct], read_write: &mut [Oct]) {
    let mut acc = [[std::hint::black_box(f64::INFINITY); 8]; 4];
    for (ro, rw) in read_only
        .chunks_exact(12)
        .zip(read_write.chunks_exact_mut(3))
    {
        for (k, x) in ro.iter().enumerate() {
            for l in 0..8 {
                acc[k % 4][l] = acc[k % 4][l].max(x.0[l]);
            }
        }
        for x in rw.iter_mut() {
            for l in 0..8 {
                x.0[l] = x.0[l].min(acc[0][l]);
            }
        }
    }
}

/// The probes at one vector width, compiled for its instruction set: the arithmetic mix with
/// `$mul`, `$add` on `$v`, and the stream as bare moves of the register class `$class` (the
/// block's twelve read-only loads, then three loads and stores of the read-write stream, per
/// `$step` bytes of each `Oct`).
#[cfg(target_arch = "x86_64")]
macro_rules! width_probes {
    ($module:ident, $feature:literal, $v:ty, $set1:ident, $zero:ident, $mul:ident, $add:ident,
     $storeu:ident, $lanes:literal, $class:ident, $step:literal) => {
        mod $module {
            use std::arch::x86_64::*;

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn arithmetic(iterations: usize) -> f64 {
                use super::{ADD_CHAINS, MUL_CHAINS};
                let c = $set1(std::hint::black_box(1.0 + 1e-12));
                let d = $set1(std::hint::black_box(1e-300));
                let mut m: [$v; MUL_CHAINS] = [$set1(1.0); MUL_CHAINS];
                let mut a: [$v; ADD_CHAINS] = [$zero(); ADD_CHAINS];
                for _ in 0..iterations {
                    for x in m.iter_mut() {
                        *x = $mul(*x, c);
                    }
                    for x in a.iter_mut() {
                        *x = $add(*x, d);
                    }
                }
                let mut s = $zero();
                for x in m.iter().chain(a.iter()) {
                    s = $add(s, *x);
                }
                let mut t = [0.0; $lanes];
                $storeu(t.as_mut_ptr(), s);
                t.iter().sum()
            }

            #[target_feature(enable = $feature)]
            pub(super) unsafe fn stream(read_only: &[super::Oct], read_write: &mut [super::Oct]) {
                for (ro, rw) in read_only
                    .chunks_exact(12)
                    .zip(read_write.chunks_exact_mut(3))
                {
                    let (r, w) = (ro.as_ptr(), rw.as_mut_ptr());
                    for h in (0..64usize).step_by($step) {
                        // SAFETY: `r` points to 12 and `w` to 3 `Oct`s of 64 bytes, `h` is
                        // below 64 and a multiple of the move's width, to which `Oct`'s 64-byte
                        // alignment aligns every address.
                        std::arch::asm!(
                            "vmovapd {a0}, [{r} + {h}]",
                            "vmovapd {a1}, [{r} + {h} + 64]",
                            "vmovapd {a2}, [{r} + {h} + 128]",
                            "vmovapd {a3}, [{r} + {h} + 192]",
                            "vmovapd {a4}, [{r} + {h} + 256]",
                            "vmovapd {a5}, [{r} + {h} + 320]",
                            "vmovapd {a6}, [{r} + {h} + 384]",
                            "vmovapd {a7}, [{r} + {h} + 448]",
                            "vmovapd {a0}, [{r} + {h} + 512]",
                            "vmovapd {a1}, [{r} + {h} + 576]",
                            "vmovapd {a2}, [{r} + {h} + 640]",
                            "vmovapd {a3}, [{r} + {h} + 704]",
                            "vmovapd {b0}, [{w} + {h}]",
                            "vmovapd {b1}, [{w} + {h} + 64]",
                            "vmovapd {b2}, [{w} + {h} + 128]",
                            "vmovapd [{w} + {h}], {b0}",
                            "vmovapd [{w} + {h} + 64], {b1}",
                            "vmovapd [{w} + {h} + 128], {b2}",
                            r = in(reg) r,
                            w = in(reg) w,
                            h = in(reg) h,
                            a0 = out($class) _,
                            a1 = out($class) _,
                            a2 = out($class) _,
                            a3 = out($class) _,
                            a4 = out($class) _,
                            a5 = out($class) _,
                            a6 = out($class) _,
                            a7 = out($class) _,
                            b0 = out($class) _,
                            b1 = out($class) _,
                            b2 = out($class) _,
                            options(nostack, preserves_flags),
                        );
                    }
                }
                // The moves leave the upper halves of the vector registers dirty, which the
                // compiler does not know; clear them, or the scalar SSE code after the probe
                // (the latency probes) runs slower, each add a cycle longer.
                _mm256_zeroupper();
            }
        }
    };
}

#[cfg(target_arch = "x86_64")]
width_probes!(
    avx2,
    "avx2",
    __m256d,
    _mm256_set1_pd,
    _mm256_setzero_pd,
    _mm256_mul_pd,
    _mm256_add_pd,
    _mm256_storeu_pd,
    4,
    ymm_reg,
    32
);
#[cfg(target_arch = "x86_64")]
width_probes!(
    avx512,
    "avx512f",
    __m512d,
    _mm512_set1_pd,
    _mm512_setzero_pd,
    _mm512_mul_pd,
    _mm512_add_pd,
    _mm512_storeu_pd,
    8,
    zmm_reg,
    64
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probes_compute_what_they_say() {
        // (1 + 1e-12)^10 on each multiply lane, 10 × 1e-300 on each add lane, at every width.
        let widths = probe_widths();
        assert_eq!(widths[0], 2);
        for &w in &widths {
            let a = arithmetic_probe(w, 10).expect("a width of this CPU");
            let want = arithmetic_probe_multiplies(w) as f64 * (1.0f64 + 1e-12).powi(10);
            assert!((a - want).abs() < 1e-9, "{w} lanes: {a} vs {want}");
        }
        assert_eq!(arithmetic_probe(3, 10), None);
        assert_eq!(latency_probe(LatencyOp::Add, 8), 0.7);
        assert!((latency_probe(LatencyOp::Sqrt, 200) - 1.0).abs() < 1e-15);
        let d = latency_probe(LatencyOp::Div, 3);
        assert!((d - (1.0 + 1e-9) / 0.7).abs() < 1e-15);
        assert!(latency_probe(LatencyOp::SinCos, 3).is_finite());
        assert_eq!(
            chain_ns(&MULTIBODY_CHAIN, [1.0, 10.0, 100.0, 1000.0]),
            81.0 + 120.0 + 400.0 + 2000.0
        );
        let mut p = StreamProbe::new(7);
        assert_eq!(p.modes(), 8);
        // The read-write stream is read and written back unchanged at every width.
        for (k, x) in p
            .read_write
            .iter_mut()
            .flat_map(|o| o.0.iter_mut())
            .enumerate()
        {
            *x = k as f64;
        }
        for &w in &widths {
            assert_eq!(p.run(w), Some(1.0), "{w} lanes");
            let back = p.read_write.iter().flat_map(|o| o.0.iter());
            assert!(back.enumerate().all(|(k, &x)| x == k as f64));
        }
        assert_eq!(p.run(16), None);
        // The counts add up: 12 values read-only and 3 read-write per mode, 8 bytes each.
        assert_eq!(FRICTIONLESS.bytes_read, (12 + 3) * 8);
        assert_eq!(FRICTIONLESS.bytes_written, 3 * 8);
        assert_eq!(p.read_only.len() * 64, 12 * 8 * p.modes());
    }
}
