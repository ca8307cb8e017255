//! Linear analysis of the loop: "will feedback help?" before running a sweep.
//!
//! The standing pantograph is linearised against the catenary at chosen positions `x` and the
//! loop of the paper's Fig. 1 is closed in the frequency domain:
//!
//! * catenary point receptance `R_c(ω) = Σ φ_n(x)² / (ω_n² − ω² + 2jζ_nω_nω) + r(x)`, with the
//!   static-correction flexibility `r(x) = static_compliance(x) − modal_compliance(x)` of the
//!   truncated modes (m/N, wire displacement up per N of contact force);
//! * pantograph receptances from the complex dynamic stiffness `K − ω²M + jωC` of the model's
//!   own linearisation ([`pcs_model::pantograph::Linearisation`]): `H_hh` (head displacement per
//!   N of upward head force) and `H_hu` (head displacement per N m of control torque; on a lumped
//!   chain the torque acts as a force `τ / lever` on the control mass, as in
//!   [`crate::build::pantograph`]);
//! * contact spring `K̃_c = k_c + jω c_c`;
//! * plant `P(jω) = ΔFc/Δu = H_hu / (1/K̃_c + H_hh + R_c)` (N per N m; `u > 0` raises the head).
//!
//! The controller's response `C(e^{jωTs})` is measured, for any [`Controller`], by feeding a
//! small sinusoidal error through [`Controller::step`] at the sample rate and fitting the first
//! harmonic of the output after the transients ([`first_harmonic`]): exact for linear controllers
//! (PID, DMC), small-signal for the fuzzy ones. With the zero-order hold
//! `ZOH(jω) = (1 − e^{−jωTs})/(jωTs)`, the optional actuator lag `A` and anti-alias filter `F`
//! and the total delay `τ = τs + τa`, the **loop gain** in the usual negative-feedback sense is
//!
//! ```text
//! L(jω) = −C(e^{jωTs}) · ZOH(jω) · A(jω) · F(jω) · P(jω) · e^{−jωτ}
//! ```
//!
//! (the minus sign because every controller of `pcs-control` already outputs `u = −PID(e)`), so
//! that a disturbance `d` of the contact force is seen as `Fc = S d` with
//! `S(jω) = 1 / (1 + L(jω))`. Margins are taken against `L = −1`.
//!
//! The σ prediction: with the one-sided PSD `G(f)` of the uncontrolled, 20 Hz low-passed contact
//! force over the statistics window ([`welch_psd`]), the controlled σ is predicted as
//! `sqrt(Σ |S(f)|² G(f) Δf)`. See `docs/analysis.md` for the conventions and the limits (the
//! plant is time-varying along the span; the prediction uses one position at a time).

use crate::build;
use crate::identify;
use crate::metrics;
use crate::run::{self, Recording};
use crate::scenario::{ControllerKind, Scenario};
use crate::SimError;
use pcs_control::filter::Butterworth;
use pcs_control::lag::FirstOrderLag;
use pcs_control::{ControlInput, Controller};
use pcs_model::catenary::Catenary;
use pcs_model::contact::ContactLaw;
use pcs_model::pantograph::{Linearisation, Pantograph, MAX_DOF};
use std::f64::consts::PI;
use std::ops::{Add, Div, Mul, Neg, Sub};
use std::sync::Arc;

/// A complex number (no dependency for five operations).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Complex {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Complex {
    /// `re + j im`.
    pub const fn new(re: f64, im: f64) -> Self {
        Complex { re, im }
    }
    /// A real number.
    pub const fn real(re: f64) -> Self {
        Complex { re, im: 0.0 }
    }
    /// `e^{jφ}`.
    pub fn cis(phi: f64) -> Self {
        Complex::new(phi.cos(), phi.sin())
    }
    /// Modulus.
    pub fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }
    /// Argument, rad in (−π, π].
    pub fn arg(self) -> f64 {
        self.im.atan2(self.re)
    }
    /// Reciprocal.
    pub fn inv(self) -> Self {
        let d = self.re * self.re + self.im * self.im;
        Complex::new(self.re / d, -self.im / d)
    }
    /// Product with a real number.
    pub fn scale(self, k: f64) -> Self {
        Complex::new(self.re * k, self.im * k)
    }
    /// Whether both parts are finite.
    pub fn is_finite(self) -> bool {
        self.re.is_finite() && self.im.is_finite()
    }
}

impl Add for Complex {
    type Output = Complex;
    fn add(self, o: Complex) -> Complex {
        Complex::new(self.re + o.re, self.im + o.im)
    }
}
impl Sub for Complex {
    type Output = Complex;
    fn sub(self, o: Complex) -> Complex {
        Complex::new(self.re - o.re, self.im - o.im)
    }
}
impl Mul for Complex {
    type Output = Complex;
    fn mul(self, o: Complex) -> Complex {
        Complex::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}
impl Div for Complex {
    type Output = Complex;
    fn div(self, o: Complex) -> Complex {
        let d = o.re * o.re + o.im * o.im;
        Complex::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
}
impl Neg for Complex {
    type Output = Complex;
    fn neg(self) -> Complex {
        Complex::new(-self.re, -self.im)
    }
}

/// Solves the complex `n × n` system `a x = b` (n ≤ 3) by Gaussian elimination with partial
/// pivoting; `None` if singular.
fn solve_small(mut a: [[Complex; 3]; 3], mut b: [Complex; 3], n: usize) -> Option<[Complex; 3]> {
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| {
            a[i][c]
                .abs()
                .partial_cmp(&a[j][c].abs())
                .unwrap_or(std::cmp::Ordering::Equal)
        })?;
        if a[p][c].abs() == 0.0 || !a[p][c].is_finite() {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = a[r][c] / a[c][c];
            for k in c..n {
                a[r][k] = a[r][k] - f * a[c][k];
            }
            b[r] = b[r] - f * b[c];
        }
    }
    let mut x = [Complex::default(); 3];
    for r in (0..n).rev() {
        let mut s = b[r];
        for k in r + 1..n {
            s = s - a[r][k] * x[k];
        }
        x[r] = s / a[r][r];
    }
    Some(x)
}

/// The modal data of the catenary at one point, computed once: `φ_n(x)²`, `ω_n`, `ζ_n` and the
/// static-correction flexibility.
#[derive(Debug, Clone, PartialEq)]
pub struct PointReceptance {
    /// Position, m.
    pub x_m: f64,
    /// Squared mode shapes at x, φ_n(x)², 1/kg.
    pub phi2: Vec<f64>,
    /// Circular natural frequencies ω_n, rad/s.
    pub omega: Vec<f64>,
    /// Modal damping ratios ζ_n (dimensionless).
    pub zeta: Vec<f64>,
    /// Flexibility of the truncated modes `static_compliance(x) − modal_compliance(x)`, m/N.
    pub residual_m_per_n: f64,
}

impl PointReceptance {
    /// Extracts the modal data of `cat` at `x_m` (m).
    pub fn new(cat: &Catenary, x_m: f64) -> Self {
        // The beam that carries the dynamics at x: the catenary itself (origin 0), or on a
        // sectioned line the model of the window the pantograph at x runs in.
        // On a line with overlaps, the rail running at x (its model coordinate).
        let u = cat.model_position(x_m);
        let (cat, origin) = cat.window_at(u);
        let x_local = u - origin;
        let mut phi = vec![0.0; cat.modes()];
        cat.mode_shapes_at(x_local, &mut phi);
        let omega = cat.frequencies_hz().iter().map(|f| 2.0 * PI * f).collect();
        PointReceptance {
            x_m,
            phi2: phi.iter().map(|p| p * p).collect(),
            omega,
            zeta: cat.damping_ratios().to_vec(),
            residual_m_per_n: cat.static_compliance(x_local) - cat.modal_compliance(x_local),
        }
    }

    /// `R_c(ω)`: wire displacement (m, up) per N of upward point force at x, at `omega` rad/s.
    pub fn at(&self, omega: f64) -> Complex {
        let mut r = Complex::real(self.residual_m_per_n);
        for ((&p2, &wn), &z) in self.phi2.iter().zip(&self.omega).zip(&self.zeta) {
            let d = Complex::new(wn * wn - omega * omega, 2.0 * z * wn * omega);
            r = r + d.inv().scale(p2);
        }
        r
    }
}

/// The catenary point receptance `R_c(ω)` at `x_m` (m), m/N (see [`PointReceptance`]).
pub fn catenary_receptance(cat: &Catenary, x_m: f64, omega: f64) -> Complex {
    PointReceptance::new(cat, x_m).at(omega)
}

/// Receptances of the free pantograph (no contact) at one frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PantographReceptance {
    /// Head displacement per N of upward force on the head, m/N.
    pub head_m_per_n: Complex,
    /// Head displacement per N m of control torque (positive raises the head), m/(N m).
    pub control_m_per_nm: Complex,
}

/// The pantograph's receptances at `omega` (rad/s), from the model's own linearisation
/// ([`PantographModel::linearisation`]; see [`receptance`]).
///
/// [`PantographModel::linearisation`]: pcs_model::pantograph::PantographModel::linearisation
pub fn pantograph_receptance(p: &Pantograph, omega: f64) -> PantographReceptance {
    receptance(&p.linearisation(), omega)
}

/// The receptances of a linearised pantograph at `omega` (rad/s): the complex dynamic stiffness
/// `A = K − ω²M + jωC` is solved for a unit upward head force and for a unit control torque, and
/// the head coordinate of each solution read (NaN if `A` is singular).
pub fn receptance(lin: &Linearisation, omega: f64) -> PantographReceptance {
    let w2 = omega * omega;
    let n = lin.dof;
    let mut a = [[Complex::default(); MAX_DOF]; MAX_DOF];
    for (i, row) in a.iter_mut().enumerate().take(n) {
        for (j, aij) in row.iter_mut().enumerate().take(n) {
            *aij = Complex::new(
                lin.stiffness[i][j] - w2 * lin.mass[i][j],
                omega * lin.damping[i][j],
            );
        }
    }
    let mut eh = [Complex::default(); MAX_DOF];
    eh[lin.head] = Complex::real(1.0);
    let eu = lin.control.map(Complex::real);
    let nan = Complex::new(f64::NAN, f64::NAN);
    PantographReceptance {
        head_m_per_n: solve_small(a, eh, n).map_or(nan, |x| x[lin.head]),
        control_m_per_nm: solve_small(a, eu, n).map_or(nan, |x| x[lin.head]),
    }
}

/// The plant `P(jω) = ΔFc/Δu` (N per N m) from the pantograph receptances, the contact law and
/// the catenary receptance `rc` (m/N) at `omega` (rad/s):
/// `P = H_hu / (1/(k_c + jω c_c) + H_hh + R_c)`.
pub fn plant_response(
    pan: &PantographReceptance,
    contact: &ContactLaw,
    rc: Complex,
    omega: f64,
) -> Complex {
    let kc = Complex::new(contact.stiffness, omega * contact.damping);
    pan.control_m_per_nm / (kc.inv() + pan.head_m_per_n + rc)
}

/// The zero-order hold with the sampler, `(1 − e^{−jωTs}) / (jωTs)` (1 at ω = 0).
pub fn zoh(omega: f64, ts: f64) -> Complex {
    let x = omega * ts;
    if x == 0.0 {
        return Complex::real(1.0);
    }
    (Complex::real(1.0) - Complex::cis(-x)) / Complex::new(0.0, x)
}

/// A pure delay `e^{−jωτ}` for `tau_s` seconds.
pub fn delay(omega: f64, tau_s: f64) -> Complex {
    Complex::cis(-omega * tau_s)
}

/// The loop gain in the negative-feedback sense, `L = −C · ZOH · P · e^{−jωτ}` (`c` already
/// carries the controller's sign, `u = −PID(e)`), for a plant response `p`, at `omega` (rad/s),
/// sample period `ts` (s) and total delay `tau_s` (s). Extra factors (lag, filter) multiply `c`.
pub fn loop_gain(c: Complex, p: Complex, omega: f64, ts: f64, tau_s: f64) -> Complex {
    -(c * zoh(omega, ts) * p * delay(omega, tau_s))
}

/// The sensitivity `S = 1 / (1 + L)` of the loop gain `l` from [`loop_gain`].
pub fn sensitivity(l: Complex) -> Complex {
    (Complex::real(1.0) + l).inv()
}

/// Result of a first-harmonic fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicFit {
    /// Output's first harmonic per unit input amplitude (complex gain; phase relative to the
    /// input sine).
    pub gain: Complex,
    /// RMS of the fit residual relative to the fitted harmonic's amplitude (dimensionless): ~1e-12
    /// for a linear system, larger where a nonlinear one makes harmonics.
    pub residual: f64,
}

/// Measures the first-harmonic response of a sampled system at `f_hz`: feeds
/// `u_k = amplitude · sin(2π f k T)` (`T = sample_s`) to `step(u_k, k)`, discards `settle`
/// samples (at least one period), then fits `y_k ≈ a cos + b sin + c` by least squares over
/// at least two periods (and at least 256 samples). The constant `c` absorbs the offset an
/// integrator keeps from the start-up transient, which never decays. The gain is
/// `(b + j a) / amplitude` (`y = |G| sin(ωt + arg G)`).
pub fn first_harmonic(
    mut step: impl FnMut(f64, usize) -> f64,
    f_hz: f64,
    sample_s: f64,
    amplitude: f64,
    settle: usize,
) -> HarmonicFit {
    let per_period = 1.0 / (f_hz * sample_s);
    let settle = settle.max(per_period.ceil() as usize);
    let fit = ((2.0 * per_period).ceil() as usize).max(256);
    let w = 2.0 * PI * f_hz * sample_s;
    for k in 0..settle {
        step(amplitude * (w * k as f64).sin(), k);
    }
    // Normal equations of [cos, sin, 1].
    let mut ata = [[0.0; 3]; 3];
    let mut atb = [0.0; 3];
    let mut ys = Vec::with_capacity(fit);
    for k in settle..settle + fit {
        let ph = w * k as f64;
        let y = step(amplitude * ph.sin(), k);
        let r = [ph.cos(), ph.sin(), 1.0];
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += r[i] * r[j];
            }
            atb[i] += r[i] * y;
        }
        ys.push(y);
    }
    let a = ata.map(|row| row.map(Complex::real));
    let b = atb.map(Complex::real);
    let x = solve_small(a, b, 3).unwrap_or([Complex::new(f64::NAN, f64::NAN); 3]);
    let (ca, sb, c0) = (x[0].re, x[1].re, x[2].re);
    let mut ss = 0.0;
    for (i, &y) in ys.iter().enumerate() {
        let ph = w * (settle + i) as f64;
        let e = y - (ca * ph.cos() + sb * ph.sin() + c0);
        ss += e * e;
    }
    let amp = ca.hypot(sb);
    let rms = (ss / fit as f64).sqrt();
    HarmonicFit {
        gain: Complex::new(sb / amplitude, ca / amplitude),
        residual: if amp > 0.0 { rms / amp } else { rms },
    }
}

/// The controller's response `C(e^{jωTs})` at `f_hz`, measured through [`Controller::step`] at
/// the sample period `ts` (s) with an error sine of `amplitude_n` (N). The controller is reset
/// first and left in a used state. `position` gives the position (m) at sample k (for
/// controllers that use it).
pub fn controller_response(
    ctrl: &mut dyn Controller,
    ts: f64,
    f_hz: f64,
    amplitude_n: f64,
    settle: usize,
    position: impl Fn(usize) -> f64,
) -> HarmonicFit {
    ctrl.reset();
    first_harmonic(
        |e, k| {
            ctrl.step(&ControlInput {
                error_n: e,
                time_s: k as f64 * ts,
                position_m: position(k),
            })
        },
        f_hz,
        ts,
        amplitude_n,
        settle,
    )
}

/// Gain and phase margins of a loop gain sampled on an ascending frequency grid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Margins {
    /// Gain margin `−20 log10 |L|` at the phase crossover (arg L = −180° mod 360°) where it is
    /// smallest in magnitude, dB: the smallest gain change, up (> 0) or down (< 0, a
    /// conditionally stable loop), that puts L on −1. `None` when the phase never crosses −180°
    /// on the grid. Read it with [`nyquist_unstable_poles`]: a margin says how far the loop is
    /// from changing its stability, not which side it is on.
    pub gain_margin_db: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// Phase margin `180° + arg L` (wrapped to (−180°, 180°]) at the gain crossover (|L| = 1)
    /// where it is smallest in magnitude, degrees; `None` when |L| never crosses 1 on the grid.
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub crossover_hz: Option<f64>,
}

/// Unwraps a phase sequence (rad) by continuity.
pub fn unwrap_phase(phase: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(phase.len());
    let mut offset = 0.0;
    for (i, &p) in phase.iter().enumerate() {
        if i > 0 {
            let prev = phase[i - 1];
            let d = p - prev;
            if d > PI {
                offset -= 2.0 * PI;
            } else if d < -PI {
                offset += 2.0 * PI;
            }
        }
        out.push(p + offset);
    }
    out
}

/// Margins of `l` sampled at `freq_hz` (ascending, > 0). Crossings are located between grid
/// points by linear interpolation in log f (of log |L| and of the unwrapped phase), so a grid of
/// a few hundred points per decade gives them to a small fraction of a degree.
pub fn margins(freq_hz: &[f64], l: &[Complex]) -> Margins {
    let n = freq_hz.len().min(l.len());
    let mut m = Margins::default();
    if n < 2 {
        return m;
    }
    let lf: Vec<f64> = freq_hz[..n].iter().map(|f| f.ln()).collect();
    let lm: Vec<f64> = l[..n].iter().map(|z| z.abs().ln()).collect();
    let ph = unwrap_phase(&l[..n].iter().map(|z| z.arg()).collect::<Vec<_>>());
    let interp = |v: &[f64], i: usize, t: f64| v[i] + t * (v[i + 1] - v[i]);
    for i in 0..n - 1 {
        // Gain crossover.
        let (a, b) = (lm[i], lm[i + 1]);
        if a.is_finite() && b.is_finite() && (a == 0.0 || (a > 0.0) != (b > 0.0)) && a != b {
            let t = a / (a - b);
            let phi = interp(&ph, i, t).to_degrees();
            let mut pm = (phi + 180.0).rem_euclid(360.0);
            if pm > 180.0 {
                pm -= 360.0;
            }
            if !matches!(m.phase_margin_deg, Some(old) if old.abs() <= pm.abs()) {
                m.phase_margin_deg = Some(pm);
                m.crossover_hz = Some(interp(&lf, i, t).exp());
            }
        }
        // Phase crossovers: every odd multiple of 180° between the two unwrapped phases (a
        // crossing exactly on the right-hand grid point is counted in the next interval).
        let (p0, p1) = (ph[i].to_degrees(), ph[i + 1].to_degrees());
        if p0 == p1 {
            continue;
        }
        let (lo, hi) = (p0.min(p1), p0.max(p1));
        let mut k = ((lo - 180.0) / 360.0).ceil();
        while 180.0 + 360.0 * k <= hi {
            let target = 180.0 + 360.0 * k;
            if target != p1 {
                let t = (target - p0) / (p1 - p0);
                let gm = -20.0 * interp(&lm, i, t) / std::f64::consts::LN_10;
                if !matches!(m.gain_margin_db, Some(old) if old.abs() <= gm.abs()) {
                    m.gain_margin_db = Some(gm);
                    m.phase_crossover_hz = Some(interp(&lf, i, t).exp());
                }
            }
            k += 1.0;
        }
    }
    m
}

/// Number of closed-loop poles in the right half-plane by the Nyquist criterion, for a loop
/// whose open loop has no right-half-plane poles (true here: the plant is a damped structure and
/// the controllers are stable, an integrator at most). `l` is `L(jω)` on an ascending grid that
/// must start where `L` follows its low-frequency asymptote (a real constant, or `K/(jω)` for an
/// integrator) and end where `|L| < 0.5`, and be dense enough that `arg(1 + L)` moves by less
/// than π between points.
///
/// Let `φ` be the unwrapped `arg(1 + L)`, started from its principal value `φ_s` at the first
/// point. The contour runs up the imaginary axis, indented to the right around an integrator
/// pole; by symmetry the winding of `1 + L` is `2 (φ_end − φ_s)` plus the indentation's
/// `2 (φ_s − φ_0)`, where `φ_0` is the argument at ω = 0 itself, a multiple of π (`1 + L` is real
/// there, or at ±∞ on the real axis for an integrator): `0` for `φ_s` in (−3π/4, π/4], else
/// `±π`. So `Z = −(φ_end − φ_0) / π`. Returns `None` when the conditions do not hold (high end
/// not small, a point on −1, or a non-integer count).
pub fn nyquist_unstable_poles(l: &[Complex]) -> Option<i32> {
    let last = l.last()?;
    if last.abs() > 0.5 {
        return None;
    }
    let mut phi = Vec::with_capacity(l.len());
    for z in l {
        let w = Complex::real(1.0) + *z;
        if !(w.is_finite() && w.abs() > 0.0) {
            return None;
        }
        phi.push(w.arg());
    }
    let u = unwrap_phase(&phi);
    let phi_s = u[0];
    let phi_0 = if phi_s > PI / 4.0 {
        PI
    } else if phi_s <= -0.75 * PI {
        -PI
    } else {
        0.0
    };
    let z = -(u[u.len() - 1] - phi_0) / PI;
    let r = z.round();
    if (z - r).abs() > 0.2 {
        return None;
    }
    Some(r as i32)
}

/// One-sided power spectral density by Welch's method (written here): Hann-windowed segments of
/// `segment` samples with 50 % overlap, each with its mean removed, averaged. `fs` in Hz; returns
/// `(frequencies Hz, PSD in unit²/Hz)` at `k fs / segment`, `k = 0 ..= segment/2`, normalised so
/// that `Σ PSD Δf` is the variance of the signal (Parseval, window power removed). A record
/// shorter than `segment` is analysed as one segment of its own length.
pub fn welch_psd(x: &[f64], fs: f64, segment: usize) -> (Vec<f64>, Vec<f64>) {
    let n = segment.min(x.len()).max(2);
    if x.len() < 2 {
        return (vec![0.0], vec![0.0]);
    }
    let hop = (n / 2).max(1);
    let win: Vec<f64> = (0..n)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / n as f64).cos())
        .collect();
    let u: f64 = win.iter().map(|w| w * w).sum();
    let bins = n / 2 + 1;
    let mut psd = vec![0.0; bins];
    let mut count = 0usize;
    let mut start = 0usize;
    // Twiddles once: cos/sin of 2π k i / n via the recurrence-free table of one period.
    let table: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / n as f64;
            (a.cos(), a.sin())
        })
        .collect();
    let mut seg = vec![0.0; n];
    while start + n <= x.len() {
        let s = &x[start..start + n];
        let mean = s.iter().sum::<f64>() / n as f64;
        for i in 0..n {
            seg[i] = (s[i] - mean) * win[i];
        }
        for (k, p) in psd.iter_mut().enumerate() {
            let (mut re, mut im) = (0.0, 0.0);
            let mut idx = 0usize;
            for &v in &seg {
                let (c, sn) = table[idx];
                re += v * c;
                im -= v * sn;
                idx += k;
                if idx >= n {
                    idx -= n;
                }
            }
            let mut pk = (re * re + im * im) / (fs * u);
            if k != 0 && 2 * k != n {
                pk *= 2.0;
            }
            *p += pk;
        }
        count += 1;
        start += hop;
    }
    for p in &mut psd {
        *p /= count.max(1) as f64;
    }
    let freq = (0..bins).map(|k| k as f64 * fs / n as f64).collect();
    (freq, psd)
}

/// Predicted σ (unit of the signal) of the controlled force: `sqrt(Σ |S(f)|² PSD(f) Δf)` over
/// the PSD bins, with `|S|` interpolated linearly in log f between the grid points
/// `(grid_hz, s_mag)` and held at its end values outside the grid.
pub fn predicted_sigma(psd_freq: &[f64], psd: &[f64], grid_hz: &[f64], s_mag: &[f64]) -> f64 {
    if psd_freq.len() < 2 || grid_hz.is_empty() {
        return f64::NAN;
    }
    let df = psd_freq[1] - psd_freq[0];
    let mut acc = 0.0;
    for (&f, &g) in psd_freq.iter().zip(psd) {
        let s = interp_log(grid_hz, s_mag, f);
        acc += s * s * g * df;
    }
    acc.sqrt()
}

fn interp_log(x: &[f64], y: &[f64], xq: f64) -> f64 {
    let n = x.len().min(y.len());
    if xq <= x[0] {
        return y[0];
    }
    if xq >= x[n - 1] {
        return y[n - 1];
    }
    let i = x[..n]
        .partition_point(|&v| v <= xq)
        .saturating_sub(1)
        .min(n - 2);
    let t = (xq.ln() - x[i].ln()) / (x[i + 1].ln() - x[i].ln());
    y[i] + t * (y[i + 1] - y[i])
}

/// A logarithmic grid of `n >= 2` points from `lo` to `hi` (Hz).
pub fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let n = n.max(2);
    (0..n)
        .map(|i| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// Where along a span the pantograph is linearised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Position {
    /// At a support (the stiffest point).
    Support,
    /// A quarter span after a support.
    Quarter,
    /// Mid-span (the softest point).
    Mid,
    /// At this fraction of the span after a support, in [0, 1).
    Fraction(f64),
}

impl Position {
    /// Fraction of the span after the support.
    pub fn fraction(self) -> f64 {
        match self {
            Position::Support => 0.0,
            Position::Quarter => 0.25,
            Position::Mid => 0.5,
            Position::Fraction(f) => f,
        }
    }
    /// Label used in the output files.
    pub fn label(self) -> String {
        match self {
            Position::Support => "support".into(),
            Position::Quarter => "quarter".into(),
            Position::Mid => "mid".into(),
            Position::Fraction(f) => format!("{f}"),
        }
    }
    /// Parses `support`, `quarter`, `mid` or a span fraction in [0, 1).
    pub fn parse(s: &str) -> Result<Position, SimError> {
        match s.trim() {
            "support" => Ok(Position::Support),
            "quarter" => Ok(Position::Quarter),
            "mid" => Ok(Position::Mid),
            t => match t.parse::<f64>() {
                Ok(f) if (0.0..1.0).contains(&f) => Ok(Position::Fraction(f)),
                _ => Err(SimError::field(
                    "analysis.positions",
                    t,
                    "support, quarter, mid or a fraction of the span in [0, 1)",
                )),
            },
        }
    }
}

/// Settings of [`analyze`].
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisConfig {
    /// Positions along the span in the middle of the statistics window.
    pub positions: Vec<Position>,
    /// Total loop delays τ = τs + τa, ms (each a multiple of the sample time, >= 0).
    pub delays_ms: Vec<f64>,
    /// Lowest grid frequency, Hz (> 0).
    pub f_min_hz: f64,
    /// Highest grid frequency, Hz (below the controller's Nyquist frequency 1/(2Ts)).
    pub f_max_hz: f64,
    /// Number of log-spaced grid points (>= 2).
    pub points: usize,
    /// Amplitude of the error sine fed to the controller, N (> 0; small: small-signal).
    pub amplitude_n: f64,
    /// Samples discarded before the harmonic fit (at least three periods are always dropped).
    pub settle_samples: usize,
    /// Run the uncontrolled scenario and predict the controlled σ from its spectrum.
    pub predict_sigma: bool,
    /// Also run the closed loop at each delay (all of it on the sensor side) for the simulated σ.
    pub simulate: bool,
    /// Welch segment length, s (> 0).
    pub psd_segment_s: f64,
}

impl Default for AnalysisConfig {
    fn default() -> Self {
        AnalysisConfig {
            positions: vec![Position::Support, Position::Quarter, Position::Mid],
            delays_ms: vec![0.0, 5.0, 10.0, 20.0, 30.0],
            f_min_hz: 0.5,
            f_max_hz: 200.0,
            points: 240,
            amplitude_n: 0.1,
            settle_samples: 1000,
            predict_sigma: true,
            simulate: true,
            psd_segment_s: 2.0,
        }
    }
}

impl AnalysisConfig {
    /// The loops alone at the total delays `delays_ms`: the default positions and grid, without
    /// the σ prediction and the simulated runs (the settings of a stability check).
    pub fn loops_only(delays_ms: Vec<f64>) -> AnalysisConfig {
        AnalysisConfig {
            delays_ms,
            predict_sigma: false,
            simulate: false,
            ..AnalysisConfig::default()
        }
    }
}

/// The sensitivity at one (delay, position).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopResult {
    /// Total delay, ms.
    pub delay_ms: f64,
    /// Index into [`Analysis::positions`].
    pub position: usize,
    /// Loop gain L on the grid (dimensionless).
    pub loop_gain: Vec<Complex>,
    /// |S| on the grid (dimensionless).
    pub s_mag: Vec<f64>,
    /// Margins of L.
    pub margins: Margins,
    /// Closed-loop right-half-plane poles by [`nyquist_unstable_poles`] on the extended, refined
    /// grid (`Some(0)`: stable; `None`: the count could not be made).
    pub unstable_poles: Option<i32>,
    /// Predicted σ of the 20 Hz force with this loop, N (`None` without the uncontrolled run or
    /// when the loop is not known to be stable).
    pub predicted_sigma_n: Option<f64>,
}

/// Everything [`analyze`] computes.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// Frequency grid, Hz.
    pub freq_hz: Vec<f64>,
    /// The positions analysed, with their absolute x (m).
    pub positions: Vec<(Position, f64)>,
    /// Plant P(jω) per position on the grid, N per N m.
    pub plant: Vec<Vec<Complex>>,
    /// Name of the controller analysed (the scenario's; `pid` when the scenario has none).
    pub controller: String,
    /// Delays analysed, ms.
    pub delays_ms: Vec<f64>,
    /// Controller response C(e^{jωTs}) per delay on the grid (the same for every delay unless
    /// the controller depends on it, as DMC does), N m per N.
    pub controller_frf: Vec<Vec<Complex>>,
    /// Largest relative fit residual of the controller responses (≈1e-12 for linear ones).
    pub controller_fit_residual: f64,
    /// One entry per (delay, position), delay-major.
    pub loops: Vec<LoopResult>,
    /// Span-passing frequency v/s, Hz.
    pub span_passing_hz: f64,
    /// σ of the uncontrolled 20 Hz force over the window (from the run), N.
    pub uncontrolled_sigma_n: Option<f64>,
    /// σ of the uncontrolled force from its PSD, sqrt(Σ PSD Δf), N (checks the spectrum).
    pub uncontrolled_sigma_psd_n: Option<f64>,
    /// Simulated σ of the closed loop per delay (delay on the sensor side), N, for a run whose
    /// verdict is `ok`; otherwise `Err` with the verdict's name (`contact-loss`, `growing`,
    /// `diverged`) or the error.
    pub simulated_sigma_n: Vec<Result<f64, String>>,
}

fn check_config(s: &Scenario, cfg: &AnalysisConfig) -> Result<(), SimError> {
    let ts = s.sample_time_s();
    if !(cfg.f_min_hz.is_finite() && cfg.f_min_hz > 0.0) {
        return Err(SimError::field("analysis.f_min_hz", cfg.f_min_hz, "> 0"));
    }
    let nyq = 0.5 / ts;
    if !(cfg.f_max_hz.is_finite() && cfg.f_max_hz > cfg.f_min_hz && cfg.f_max_hz < nyq) {
        return Err(SimError::field(
            "analysis.f_max_hz",
            cfg.f_max_hz,
            &format!(
                "({}, {nyq}) Hz: above f_min and below the controller's Nyquist frequency 1/(2Ts)",
                cfg.f_min_hz
            ),
        ));
    }
    if cfg.points < 2 || cfg.points > 100_000 {
        return Err(SimError::field("analysis.points", cfg.points, "2..=100000"));
    }
    if !(cfg.amplitude_n.is_finite() && cfg.amplitude_n > 0.0) {
        return Err(SimError::field(
            "analysis.amplitude_n",
            cfg.amplitude_n,
            "finite and > 0",
        ));
    }
    if !(cfg.psd_segment_s.is_finite() && cfg.psd_segment_s > 0.0) {
        return Err(SimError::field(
            "analysis.psd_segment_s",
            cfg.psd_segment_s,
            "finite and > 0",
        ));
    }
    if cfg.positions.is_empty() {
        return Err(SimError::field(
            "analysis.positions",
            "(empty)",
            "at least one position",
        ));
    }
    if cfg.delays_ms.is_empty() {
        return Err(SimError::field(
            "analysis.delays_ms",
            "(empty)",
            "at least one delay",
        ));
    }
    let ts_ms = s.control.sample_time_ms;
    for &d in &cfg.delays_ms {
        let r = d / ts_ms;
        if !(d.is_finite() && d >= 0.0 && (r - r.round()).abs() < 1e-9 && d <= 10_000.0) {
            return Err(SimError::field(
                "analysis.delays_ms",
                d,
                &format!("a multiple of control.sample_time_ms = {ts_ms} in [0, 10000] ms"),
            ));
        }
    }
    Ok(())
}

/// Runs the whole analysis of a scenario (see the module docs). The controller is the
/// scenario's, or its PID gains when `control.controller = "none"` (there is nothing to
/// analyse otherwise). DMC controllers identify their step response once without delay and shift
/// it for each delay.
pub fn analyze(s: &Scenario, cfg: &AnalysisConfig) -> Result<Analysis, SimError> {
    check_config(s, cfg)?;
    analyze_on(s, cfg, build::catenary(s)?)
}

/// As [`analyze`], on `cat`, the catenary of `s` already built (its line and numerics, as
/// `build::catenary(s)` would build it; another line is refused): the same analysis without a
/// second eigen-solve, for a caller that holds the catenary (`pcsim reproduce`).
pub fn analyze_on(
    s: &Scenario,
    cfg: &AnalysisConfig,
    cat: Arc<Catenary>,
) -> Result<Analysis, SimError> {
    check_config(s, cfg)?;
    if *cat.params() != build::catenary_params(s) {
        return Err(SimError::field(
            "catenary",
            "a catenary built for another line",
            "the catenary of the analysed scenario",
        ));
    }
    let ts = s.sample_time_s();
    let mut sc = s.clone();
    if sc.control.controller == ControllerKind::None {
        sc.control.controller = ControllerKind::Pid;
    }
    sc.control.sensor_delay_ms = 0.0;
    sc.control.actuator_delay_ms = 0.0;
    let pan = build::pantograph(&sc)?;
    let contact = sc.contact;
    let freq = log_grid(cfg.f_min_hz, cfg.f_max_hz, cfg.points);
    let span = cat.params().properties.span_m;
    let (w0, w1) = sc.stats_window_m();
    let base = (0.5 * (w0 + w1) / span).floor() * span;
    let positions: Vec<(Position, f64)> = cfg
        .positions
        .iter()
        .map(|&p| (p, base + p.fraction() * span))
        .collect();
    let pan_r: Vec<PantographReceptance> = freq
        .iter()
        .map(|f| pantograph_receptance(&pan, 2.0 * PI * f))
        .collect();
    let plant: Vec<Vec<Complex>> = positions
        .iter()
        .map(|&(_, x)| {
            let pr = PointReceptance::new(&cat, x);
            freq.iter()
                .zip(&pan_r)
                .map(|(f, h)| {
                    let w = 2.0 * PI * f;
                    plant_response(h, &contact, pr.at(w), w)
                })
                .collect()
        })
        .collect();
    // The Nyquist count needs the loop down to its low-frequency asymptote and a denser grid:
    // the controller is also measured below f_min (20 points a decade down to f_min/50), and
    // interpolated (linearly in log f) between the main grid points, where P is exact.
    let low: Vec<f64> = {
        let n = (20.0 * 50f64.log10()).ceil() as usize;
        let mut g = log_grid(cfg.f_min_hz / 50.0, cfg.f_min_hz, n + 1);
        g.pop();
        g
    };
    // Actuator lag and anti-alias filter, measured like the controller at the plant rate.
    let dt = sc.dt_s();
    let (extra, extra_low): (Vec<Complex>, Vec<Complex>) = {
        let tau = sc.control.actuator_time_constant_ms * 1e-3;
        let mut lag = if tau > 0.0 {
            Some(FirstOrderLag::try_new(tau, dt, 0.0)?)
        } else {
            None
        };
        let mut aa = match sc.control.anti_alias_hz {
            Some(fc) => Some(Butterworth::try_new_named(
                "control.anti_alias",
                2,
                fc,
                1.0 / dt,
            )?),
            None => None,
        };
        let mut measure = |grid: &[f64]| -> Vec<Complex> {
            grid.iter()
                .map(|&f| {
                    let mut g = Complex::real(1.0);
                    if let Some(l) = lag.as_mut() {
                        l.reset(0.0);
                        g = g * first_harmonic(|u, _| l.step(u), f, dt, 1.0, 4000).gain;
                    }
                    if let Some(b) = aa.as_mut() {
                        b.reset_to(0.0);
                        g = g * first_harmonic(|u, _| b.filter(u), f, dt, 1.0, 4000).gain;
                    }
                    g
                })
                .collect()
        };
        let main = measure(&freq);
        (main, measure(&low))
    };
    // Controller responses.
    let step0 = if sc.control.controller.uses_dmc() {
        let plant0 = build::plant(&sc, cat.clone())?;
        Some(identify::step_response(&sc, &plant0)?.mean)
    } else {
        None
    };
    let speed = sc.speed_m_per_s();
    let start = w0;
    let mut controller_frf: Vec<Vec<Complex>> = Vec::with_capacity(cfg.delays_ms.len());
    let mut controller_low: Vec<Vec<Complex>> = Vec::with_capacity(cfg.delays_ms.len());
    let mut worst_resid = 0.0f64;
    for (i, &d_ms) in cfg.delays_ms.iter().enumerate() {
        if i > 0 && step0.is_none() {
            controller_frf.push(controller_frf[0].clone());
            controller_low.push(controller_low[0].clone());
            continue;
        }
        let mut sd = sc.clone();
        sd.control.sensor_delay_ms = d_ms;
        let shifted = step0.as_ref().map(|a| {
            let d = sd.sensor_delay_samples();
            let mut v = vec![0.0; a.len()];
            if d < a.len() {
                v[d..].copy_from_slice(&a[..a.len() - d]);
            }
            v
        });
        let mut ctrl = build::controller(&sd, shifted.as_deref())?;
        let mut measure = |grid: &[f64]| -> Vec<Complex> {
            grid.iter()
                .map(|&f| {
                    let h = controller_response(
                        ctrl.as_mut(),
                        ts,
                        f,
                        cfg.amplitude_n,
                        cfg.settle_samples,
                        |k| start + speed * ts * k as f64,
                    );
                    worst_resid = worst_resid.max(h.residual);
                    h.gain
                })
                .collect()
        };
        controller_frf.push(measure(&freq));
        controller_low.push(measure(&low));
    }
    // Uncontrolled spectrum.
    let mut uncontrolled_sigma_n = None;
    let mut uncontrolled_sigma_psd_n = None;
    let mut psd: Option<(Vec<f64>, Vec<f64>)> = None;
    if cfg.predict_sigma {
        let mut su = sc.clone();
        su.control.controller = ControllerKind::None;
        let r = run::run_on(&su, cat.clone(), Recording::Minimal)?;
        let fs = 1.0 / dt;
        let filtered =
            metrics::filter_force(&r.trace.pantograph.contact_force_n, fs, &su.stats.metrics())?;
        let window: Vec<f64> = r
            .trace
            .pantograph
            .position_m
            .iter()
            .zip(&filtered)
            .filter(|(&p, _)| p >= w0 && p < w1)
            .map(|(_, &f)| f)
            .collect();
        let seg = ((cfg.psd_segment_s * fs).round() as usize).max(16);
        let (pf, mut pv) = welch_psd(&window, fs, seg);
        let df = pf.get(1).map_or(0.0, |f1| f1 - pf[0]);
        let from_psd = (pv.iter().sum::<f64>() * df).sqrt();
        // The spectrum's shape from Welch, its area from the window's own variance, so that
        // |S| = 1 predicts exactly the uncontrolled σ (Welch loses the slowest content and the
        // windowed segment edges; the shortfall is reported).
        let sigma = r.stats.std_n;
        if from_psd > 0.0 {
            let k = (sigma / from_psd).powi(2);
            pv.iter_mut().for_each(|v| *v *= k);
        }
        uncontrolled_sigma_psd_n = Some(from_psd);
        uncontrolled_sigma_n = Some(sigma);
        psd = Some((pf, pv));
    }
    let mut loops = Vec::with_capacity(cfg.delays_ms.len() * positions.len());
    for (di, &d_ms) in cfg.delays_ms.iter().enumerate() {
        let tau = d_ms * 1e-3;
        for (pi, p) in plant.iter().enumerate() {
            let l: Vec<Complex> = freq
                .iter()
                .enumerate()
                .map(|(k, &f)| {
                    let c = controller_frf[di][k] * extra[k];
                    loop_gain(c, p[k], 2.0 * PI * f, ts, tau)
                })
                .collect();
            let s_mag: Vec<f64> = l.iter().map(|&z| sensitivity(z).abs()).collect();
            let unstable_poles = {
                let pr = PointReceptance::new(&cat, positions[pi].1);
                let at = |f: f64, c: Complex| {
                    let w = 2.0 * PI * f;
                    let pw = plant_response(&pantograph_receptance(&pan, w), &contact, pr.at(w), w);
                    loop_gain(c, pw, w, ts, tau)
                };
                let mut ln: Vec<Complex> = low
                    .iter()
                    .enumerate()
                    .map(|(k, &f)| at(f, controller_low[di][k] * extra_low[k]))
                    .collect();
                const SUB: usize = 8;
                for k in 0..freq.len() {
                    let ck = controller_frf[di][k] * extra[k];
                    ln.push(l[k]);
                    if k + 1 < freq.len() {
                        let ck1 = controller_frf[di][k + 1] * extra[k + 1];
                        for j in 1..SUB {
                            let t = j as f64 / SUB as f64;
                            let f = (freq[k].ln() * (1.0 - t) + freq[k + 1].ln() * t).exp();
                            ln.push(at(f, ck.scale(1.0 - t) + ck1.scale(t)));
                        }
                    }
                }
                nyquist_unstable_poles(&ln)
            };
            let predicted_sigma_n = match (psd.as_ref(), unstable_poles) {
                (Some((pf, pv)), Some(0)) => Some(predicted_sigma(pf, pv, &freq, &s_mag)),
                _ => None,
            };
            loops.push(LoopResult {
                delay_ms: d_ms,
                position: pi,
                margins: margins(&freq, &l),
                loop_gain: l,
                s_mag,
                unstable_poles,
                predicted_sigma_n,
            });
        }
    }
    let simulated_sigma_n = if cfg.simulate {
        cfg.delays_ms
            .iter()
            .map(|&d_ms| {
                let mut sd = sc.clone();
                sd.control.sensor_delay_ms = d_ms;
                // σ only for a run whose verdict is `ok`; otherwise the verdict's name.
                match run::attempt(&sd, cat.clone(), Recording::Minimal, &Default::default()) {
                    Ok(r) if r.verdict().is_ok() => Ok(r.stats.std_n),
                    Ok(r) => Err(r.verdict().name().to_string()),
                    Err(e) => Err(e.to_string()),
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    Ok(Analysis {
        freq_hz: freq,
        positions,
        plant,
        controller: sc.control.controller.name().to_string(),
        delays_ms: cfg.delays_ms.clone(),
        controller_frf,
        controller_fit_residual: worst_resid,
        loops,
        span_passing_hz: speed / span,
        uncontrolled_sigma_n,
        uncontrolled_sigma_psd_n,
        simulated_sigma_n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn complex_arithmetic() {
        let a = Complex::new(1.0, 2.0);
        let b = Complex::new(3.0, -1.0);
        assert_eq!(a * b, Complex::new(5.0, 5.0));
        let q = (a * b) / b;
        assert!((q - a).abs() < 1e-15);
        assert!((Complex::cis(0.3).arg() - 0.3).abs() < 1e-15);
    }

    #[test]
    fn small_solver_3x3() {
        // [[2,1,0],[1,3,1],[0,1,4]] x = [1,2,3]: by Cramer's rule (det 18) x = (1/3, 1/3, 2/3).
        let r = Complex::real;
        let a = [
            [r(2.0), r(1.0), r(0.0)],
            [r(1.0), r(3.0), r(1.0)],
            [r(0.0), r(1.0), r(4.0)],
        ];
        let x = solve_small(a, [r(1.0), r(2.0), r(3.0)], 3).unwrap();
        // Check the residual against the hand-written matrix.
        let res = [
            2.0 * x[0].re + x[1].re - 1.0,
            x[0].re + 3.0 * x[1].re + x[2].re - 2.0,
            x[1].re + 4.0 * x[2].re - 3.0,
        ];
        assert!(res.iter().all(|e| e.abs() < 1e-14), "{res:?}");
        let want = [1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0];
        for (xi, wi) in x.iter().zip(want) {
            assert!((xi.re - wi).abs() < 1e-14 && xi.im == 0.0, "{x:?}");
        }
    }

    #[test]
    fn zoh_is_half_sample_delay_at_low_frequency() {
        let ts = 1e-3;
        let w = 2.0 * PI * 1.0;
        let z = zoh(w, ts);
        assert!((z.arg() + w * ts / 2.0).abs() < 1e-12);
        // |ZOH| = sinc(ωTs/2).
        let x = w * ts / 2.0;
        assert!((z.abs() - x.sin() / x).abs() < 1e-12);
    }

    #[test]
    fn unwrap_removes_jumps() {
        let p = [3.0, -3.0, 2.9];
        let u = unwrap_phase(&p);
        assert!((u[1] - (-3.0 + 2.0 * PI)).abs() < 1e-15);
        assert!((u[2] - 2.9).abs() < 1e-15);
    }

    #[test]
    fn positions_parse() {
        assert_eq!(Position::parse("mid").unwrap(), Position::Mid);
        assert_eq!(Position::parse("0.1").unwrap(), Position::Fraction(0.1));
        let e = Position::parse("1.5").unwrap_err().to_string();
        assert!(e.contains("analysis.positions") && e.contains("1.5"), "{e}");
    }
}
