//! The catenary's per-step modal pass in six layouts and builds, on the same synthetic data: why
//! the kernel in `pcs_model::catenary` is what it is (`docs/performance.md`).
//!
//! `cargo run --release -p pcs-model --example kernel_layouts [modes] [steps]`
//!
//! Every variant makes, per step, the commit of the previous step's force and the prediction at
//! the new contact point, with the same IEEE operations in the same order, so all print the same
//! checksum. The mode-shape rows come from a matrix of 600 rows and change every 38 steps, as
//! when a pantograph crosses the elements of the default line. Times are thread CPU time (a
//! loaded machine does not inflate them), the fastest of 7 rounds, in ns per mode-step.
//!
//! 1. one 64-byte struct of coefficients per mode, two passes, baseline x86-64 build (the layout
//!    before this kernel);
//! 2. the coefficients in eight separate arrays, baseline build;
//! 3. layout 1 compiled with AVX2 enabled;
//! 4. blocks of four modes (each coefficient as four adjacent values), two passes, `[f64; 4]`
//!    lanes left to the compiler's vectorizer, AVX2 build;
//! 5. the blocks of 4 with explicit AVX2 multiplies and adds, two passes;
//! 6. the blocks with explicit AVX2, one pass per step (the commit deferred into the next
//!    prediction): the kernel the crate uses.

use std::hint::black_box;

type Lane = [f64; 4];

/// Transition coefficients of one mode.
#[derive(Clone, Copy, Default)]
struct ModeStep {
    p11: f64,
    p12: f64,
    p21: f64,
    p22: f64,
    g0q: f64,
    g0v: f64,
    g1q: f64,
    g1v: f64,
}

/// The same for four modes.
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
struct Block {
    p11: Lane,
    p12: Lane,
    p21: Lane,
    p22: Lane,
    g0q: Lane,
    g0v: Lane,
    g1q: Lane,
    g1v: Lane,
}

/// Separate arrays, one per coefficient.
struct Arrays {
    p11: Vec<f64>,
    p12: Vec<f64>,
    p21: Vec<f64>,
    p22: Vec<f64>,
    g0q: Vec<f64>,
    g0v: Vec<f64>,
    g1q: Vec<f64>,
    g1v: Vec<f64>,
}

/// Modal state: q, v, f0 between steps and the pass's scratch phi, qp, vp.
#[derive(Clone)]
struct State {
    q: Vec<f64>,
    v: Vec<f64>,
    fp: Vec<f64>,
    phi: Vec<f64>,
    qp: Vec<f64>,
    vp: Vec<f64>,
}

impl State {
    fn new(nm: usize) -> Self {
        let z = vec![0.0; nm];
        State {
            q: z.clone(),
            v: z.clone(),
            fp: z.clone(),
            phi: z.clone(),
            qp: z.clone(),
            vp: z,
        }
    }
}

/// One step: commit `f`, then predict with shape weights `n` on `rows`; returns `(y, g)`.
type StepFn = fn(&Data, &mut State, [&[f64]; 4], [f64; 4], f64) -> (f64, f64);

struct Data {
    aos: Vec<ModeStep>,
    arrays: Arrays,
    blocks: Vec<Block>,
}

/// `(y, g)` from the four partial sums of each, added pairwise.
#[inline(always)]
fn lane_sums(ys: Lane, gs: Lane) -> (f64, f64) {
    (
        (ys[0] + ys[1]) + (ys[2] + ys[3]),
        (gs[0] + gs[1]) + (gs[2] + gs[3]),
    )
}

#[inline(always)]
fn aos_body(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
    let c = &d.aos;
    let nm = c.len();
    let (phi, qp, vp) = (&s.phi[..nm], &s.qp[..nm], &s.vp[..nm]);
    let (q, v, fp) = (&mut s.q[..nm], &mut s.v[..nm], &mut s.fp[..nm]);
    for (m, c) in c.iter().enumerate() {
        let fm = phi[m] * f;
        q[m] = qp[m] + c.g1q * fm;
        v[m] = vp[m] + c.g1v * fm;
        fp[m] = fm;
    }
    let (wi, ti, wj, tj) = (&r[0][..nm], &r[1][..nm], &r[2][..nm], &r[3][..nm]);
    let (mut ys, mut gs) = ([0.0f64; 4], [0.0f64; 4]);
    let (q, v, fp) = (&s.q[..nm], &s.v[..nm], &s.fp[..nm]);
    let (sphi, sqp, svp) = (&mut s.phi[..nm], &mut s.qp[..nm], &mut s.vp[..nm]);
    for m in 0..nm {
        let c = &c[m];
        let phi = n[0] * wi[m] + n[1] * ti[m] + n[2] * wj[m] + n[3] * tj[m];
        let qp = c.p11 * q[m] + c.p12 * v[m] + c.g0q * fp[m];
        let vp = c.p21 * q[m] + c.p22 * v[m] + c.g0v * fp[m];
        sphi[m] = phi;
        sqp[m] = qp;
        svp[m] = vp;
        ys[m & 3] += phi * qp;
        gs[m & 3] += phi * phi * c.g1q;
    }
    lane_sums(ys, gs)
}

fn aos_scalar(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
    aos_body(d, s, r, n, f)
}

fn arrays_scalar(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
    let c = &d.arrays;
    let nm = c.p11.len();
    for m in 0..nm {
        let fm = s.phi[m] * f;
        s.q[m] = s.qp[m] + c.g1q[m] * fm;
        s.v[m] = s.vp[m] + c.g1v[m] * fm;
        s.fp[m] = fm;
    }
    let (mut ys, mut gs) = ([0.0f64; 4], [0.0f64; 4]);
    for m in 0..nm {
        let phi = n[0] * r[0][m] + n[1] * r[1][m] + n[2] * r[2][m] + n[3] * r[3][m];
        let qp = c.p11[m] * s.q[m] + c.p12[m] * s.v[m] + c.g0q[m] * s.fp[m];
        let vp = c.p21[m] * s.q[m] + c.p22[m] * s.v[m] + c.g0v[m] * s.fp[m];
        s.phi[m] = phi;
        s.qp[m] = qp;
        s.vp[m] = vp;
        ys[m & 3] += phi * qp;
        gs[m & 3] += phi * phi * c.g1q[m];
    }
    lane_sums(ys, gs)
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::*;
    use std::arch::x86_64::*;

    #[target_feature(enable = "avx2")]
    unsafe fn aos(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
        aos_body(d, s, r, n, f)
    }

    #[inline(always)]
    fn lane(s: &[f64], i: usize) -> Lane {
        let mut o = [0.0; 4];
        o.copy_from_slice(&s[i..i + 4]);
        o
    }

    #[target_feature(enable = "avx2")]
    unsafe fn lanes(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
        let c = &d.blocks;
        let nm = 4 * c.len();
        let (phi, qp, vp) = (&s.phi[..nm], &s.qp[..nm], &s.vp[..nm]);
        let (q, v, fp) = (&mut s.q[..nm], &mut s.v[..nm], &mut s.fp[..nm]);
        for (b, cb) in c.iter().enumerate() {
            let i = 4 * b;
            let (ph, qpb, vpb) = (lane(phi, i), lane(qp, i), lane(vp, i));
            let (mut qb, mut vb, mut fb) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            for l in 0..4 {
                fb[l] = ph[l] * f;
                qb[l] = qpb[l] + cb.g1q[l] * fb[l];
                vb[l] = vpb[l] + cb.g1v[l] * fb[l];
            }
            q[i..i + 4].copy_from_slice(&qb);
            v[i..i + 4].copy_from_slice(&vb);
            fp[i..i + 4].copy_from_slice(&fb);
        }
        let (q, v, fp) = (&s.q[..nm], &s.v[..nm], &s.fp[..nm]);
        let (sphi, sqp, svp) = (&mut s.phi[..nm], &mut s.qp[..nm], &mut s.vp[..nm]);
        let (mut ys, mut gs) = ([0.0f64; 4], [0.0f64; 4]);
        for (b, cb) in c.iter().enumerate() {
            let i = 4 * b;
            let (a0, a1, a2, a3) = (lane(r[0], i), lane(r[1], i), lane(r[2], i), lane(r[3], i));
            let (qb, vb, fb) = (lane(q, i), lane(v, i), lane(fp, i));
            let (mut ph, mut qpb, mut vpb) = ([0.0; 4], [0.0; 4], [0.0; 4]);
            for l in 0..4 {
                ph[l] = n[0] * a0[l] + n[1] * a1[l] + n[2] * a2[l] + n[3] * a3[l];
                qpb[l] = cb.p11[l] * qb[l] + cb.p12[l] * vb[l] + cb.g0q[l] * fb[l];
                vpb[l] = cb.p21[l] * qb[l] + cb.p22[l] * vb[l] + cb.g0v[l] * fb[l];
                ys[l] += ph[l] * qpb[l];
                gs[l] += ph[l] * ph[l] * cb.g1q[l];
            }
            sphi[i..i + 4].copy_from_slice(&ph);
            sqp[i..i + 4].copy_from_slice(&qpb);
            svp[i..i + 4].copy_from_slice(&vpb);
        }
        lane_sums(ys, gs)
    }

    #[inline(always)]
    unsafe fn ld(s: &[f64], i: usize) -> __m256d {
        _mm256_loadu_pd(s[i..i + 4].as_ptr())
    }

    #[inline(always)]
    unsafe fn cl(x: &Lane) -> __m256d {
        _mm256_load_pd(x.as_ptr())
    }

    #[inline(always)]
    unsafe fn st(s: &mut [f64], i: usize, x: __m256d) {
        _mm256_storeu_pd(s[i..i + 4].as_mut_ptr(), x)
    }

    /// `((a0 x0 + a1 x1) + a2 x2) + a3 x3` for the shape; `(p q + r v) + g f` for qp and vp.
    #[inline(always)]
    unsafe fn shape(n: &[__m256d; 4], x: [__m256d; 4]) -> __m256d {
        let m = _mm256_mul_pd;
        let a = _mm256_add_pd;
        a(
            a(a(m(n[0], x[0]), m(n[1], x[1])), m(n[2], x[2])),
            m(n[3], x[3]),
        )
    }

    #[inline(always)]
    unsafe fn free(p: &Lane, r: &Lane, g: &Lane, q: __m256d, v: __m256d, f: __m256d) -> __m256d {
        let m = _mm256_mul_pd;
        let a = _mm256_add_pd;
        a(a(m(cl(p), q), m(cl(r), v)), m(cl(g), f))
    }

    /// The commit of block `i` (modes `i` to `i + 3`) of the force `fv`: its `(q, v, f0)`.
    #[inline(always)]
    unsafe fn commit(cb: &Block, s: &State, i: usize, fv: __m256d) -> (__m256d, __m256d, __m256d) {
        let fm = _mm256_mul_pd(ld(&s.phi, i), fv);
        let q = _mm256_add_pd(ld(&s.qp, i), _mm256_mul_pd(cl(&cb.g1q), fm));
        let v = _mm256_add_pd(ld(&s.vp, i), _mm256_mul_pd(cl(&cb.g1v), fm));
        (q, v, fm)
    }

    /// The prediction of block `i` from its shape `phi` and committed `[q, v, f0]`: stores its
    /// phi, qp, vp and adds its terms to the partial sums `[ys, gs]`.
    #[inline(always)]
    unsafe fn predict(
        cb: &Block,
        s: &mut State,
        i: usize,
        phi: __m256d,
        [q, v, fm]: [__m256d; 3],
        [ys, gs]: [&mut __m256d; 2],
    ) {
        let qp = free(&cb.p11, &cb.p12, &cb.g0q, q, v, fm);
        let vp = free(&cb.p21, &cb.p22, &cb.g0v, q, v, fm);
        st(&mut s.phi, i, phi);
        st(&mut s.qp, i, qp);
        st(&mut s.vp, i, vp);
        *ys = _mm256_add_pd(*ys, _mm256_mul_pd(phi, qp));
        *gs = _mm256_add_pd(*gs, _mm256_mul_pd(_mm256_mul_pd(phi, phi), cl(&cb.g1q)));
    }

    #[inline(always)]
    unsafe fn sums(ys: __m256d, gs: __m256d) -> (f64, f64) {
        let (mut y, mut g) = ([0.0; 4], [0.0; 4]);
        _mm256_storeu_pd(y.as_mut_ptr(), ys);
        _mm256_storeu_pd(g.as_mut_ptr(), gs);
        ((y[0] + y[1]) + (y[2] + y[3]), (g[0] + g[1]) + (g[2] + g[3]))
    }

    #[target_feature(enable = "avx2")]
    unsafe fn two_pass(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
        let c = &d.blocks;
        let fv = _mm256_set1_pd(f);
        for (b, cb) in c.iter().enumerate() {
            let i = 4 * b;
            let (q, v, fm) = commit(cb, s, i, fv);
            st(&mut s.q, i, q);
            st(&mut s.v, i, v);
            st(&mut s.fp, i, fm);
        }
        let n = n.map(|x| _mm256_set1_pd(x));
        let (mut ys, mut gs) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for (b, cb) in c.iter().enumerate() {
            let i = 4 * b;
            let phi = shape(&n, [ld(r[0], i), ld(r[1], i), ld(r[2], i), ld(r[3], i)]);
            let (q, v, fm) = (ld(&s.q, i), ld(&s.v, i), ld(&s.fp, i));
            predict(cb, s, i, phi, [q, v, fm], [&mut ys, &mut gs]);
        }
        sums(ys, gs)
    }

    #[target_feature(enable = "avx2")]
    unsafe fn fused(d: &Data, s: &mut State, r: [&[f64]; 4], n: [f64; 4], f: f64) -> (f64, f64) {
        let c = &d.blocks;
        let fv = _mm256_set1_pd(f);
        let n = n.map(|x| _mm256_set1_pd(x));
        let (mut ys, mut gs) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for (b, cb) in c.iter().enumerate() {
            let i = 4 * b;
            let phi = shape(&n, [ld(r[0], i), ld(r[1], i), ld(r[2], i), ld(r[3], i)]);
            let (q, v, fm) = commit(cb, s, i, fv);
            predict(cb, s, i, phi, [q, v, fm], [&mut ys, &mut gs]);
        }
        sums(ys, gs)
    }

    /// The AVX2 variants; `None` without AVX2.
    pub fn variants() -> Option<[StepFn; 4]> {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return None;
        }
        // SAFETY (each wrapper): only handed out after the AVX2 check above.
        Some([
            |d, s, r, n, f| unsafe { aos(d, s, r, n, f) },
            |d, s, r, n, f| unsafe { lanes(d, s, r, n, f) },
            |d, s, r, n, f| unsafe { two_pass(d, s, r, n, f) },
            |d, s, r, n, f| unsafe { fused(d, s, r, n, f) },
        ])
    }
}

/// A deterministic value in [-1, 1).
fn val(k: u64) -> f64 {
    let mut x = k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    x ^= x >> 31;
    x = x.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x ^= x >> 27;
    (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Thread CPU time, s (wall time where not available).
fn cpu_s() -> f64 {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is valid and writable for the call.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9;
        }
    }
    use std::sync::OnceLock;
    static T0: OnceLock<std::time::Instant> = OnceLock::new();
    T0.get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

fn main() {
    let mut args = std::env::args().skip(1);
    let nm = args.next().and_then(|a| a.parse().ok()).unwrap_or(275usize);
    let steps = args
        .next()
        .and_then(|a| a.parse().ok())
        .unwrap_or(14_687usize);
    let nm = nm.div_ceil(4) * 4; // the block layouts need whole blocks
    let mut aos = vec![ModeStep::default(); nm];
    for (m, c) in aos.iter_mut().enumerate() {
        // A lightly damped oscillator per mode: |eigenvalues| < 1.
        let w = 0.05 + 0.3 * m as f64 / nm as f64;
        let (cs, sn) = (w.cos() * 0.999, w.sin() * 0.999);
        *c = ModeStep {
            p11: cs,
            p12: sn / (1.0 + m as f64),
            p21: -sn * (1.0 + m as f64),
            p22: cs,
            g0q: 1e-7 * (1.0 + 0.1 * val(8 * m as u64)),
            g0v: 1e-4 * (1.0 + 0.1 * val(8 * m as u64 + 1)),
            g1q: 1e-7 * (1.0 + 0.1 * val(8 * m as u64 + 2)),
            g1v: 1e-4 * (1.0 + 0.1 * val(8 * m as u64 + 3)),
        };
    }
    let col = |g: fn(&ModeStep) -> f64| aos.iter().map(g).collect::<Vec<f64>>();
    let arrays = Arrays {
        p11: col(|c| c.p11),
        p12: col(|c| c.p12),
        p21: col(|c| c.p21),
        p22: col(|c| c.p22),
        g0q: col(|c| c.g0q),
        g0v: col(|c| c.g0v),
        g1q: col(|c| c.g1q),
        g1v: col(|c| c.g1v),
    };
    let mut blocks = vec![Block::default(); nm / 4];
    for (m, c) in aos.iter().enumerate() {
        let (b, l) = (&mut blocks[m / 4], m % 4);
        (b.p11[l], b.p12[l], b.p21[l], b.p22[l]) = (c.p11, c.p12, c.p21, c.p22);
        (b.g0q[l], b.g0v[l], b.g1q[l], b.g1v[l]) = (c.g0q, c.g0v, c.g1q, c.g1v);
    }
    let data = Data {
        aos,
        arrays,
        blocks,
    };
    let rows = 600;
    let matrix: Vec<f64> = (0..rows * nm)
        .map(|i| 0.05 * val(1_000_000 + i as u64))
        .collect();
    let run = |step: StepFn| -> (f64, u64) {
        let mut s = State::new(nm);
        let mut f = 0.0;
        let mut check = 0.0;
        let t0 = cpu_s();
        for k in 0..steps {
            let e = 2 * ((k / 38) % (rows / 2 - 2));
            let r = |j: usize| &matrix[(e + j) * nm..(e + j + 1) * nm];
            let t = (k % 38) as f64 / 38.0;
            let n = [1.0 - t, 0.1 * t, t, -0.1 * t];
            let (y, g) = step(&data, &mut s, [r(0), r(1), r(2), r(3)], n, f);
            f = 100.0 + (1e3 * y).clamp(-10.0, 10.0) + 1e6 * g;
            check += y;
        }
        (cpu_s() - t0, black_box(check).to_bits())
    };
    let mut variants: Vec<(&str, StepFn)> = vec![
        ("1 one struct per mode, baseline build", aos_scalar),
        ("2 eight coefficient arrays, baseline build", arrays_scalar),
    ];
    #[cfg(target_arch = "x86_64")]
    if let Some([a, l, t, f]) = avx2::variants() {
        variants.push(("3 one struct per mode, AVX2 build", a));
        variants.push(("4 blocks of 4, [f64; 4] lanes, two passes", l));
        variants.push(("5 blocks of 4, AVX2 intrinsics, two passes", t));
        variants.push(("6 blocks of 4, AVX2 intrinsics, one pass", f));
    }
    let mut best = vec![f64::INFINITY; variants.len()];
    let mut bits = vec![0u64; variants.len()];
    for _ in 0..7 {
        for (i, (_, step)) in variants.iter().enumerate() {
            let (t, b) = run(*step);
            best[i] = best[i].min(t);
            bits[i] = b;
        }
    }
    println!("{nm} modes, {steps} steps; ns per mode-step (thread CPU, fastest of 7), ratio to 1");
    for (i, (name, _)) in variants.iter().enumerate() {
        let ns = best[i] / (steps * nm) as f64 * 1e9;
        let base = best[0] / (steps * nm) as f64 * 1e9;
        println!(
            "  {name:<46}{ns:>8.3}{:>8.2}   checksum {:016x}",
            ns / base,
            bits[i]
        );
    }
    assert!(
        bits.iter().all(|&b| b == bits[0]),
        "the variants must give the same bits"
    );
}
