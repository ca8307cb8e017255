//! Dynamic Matrix Control (DMC), the paper's Eqs. (8)–(14).
//!
//! The model is a finite step response `a_1 … a_N`: the change of the measured contact-force error
//! (N) `i` samples after a unit step of the hinge torque (N m), including the loop delay (so
//! `a_i = 0` for `i ≤ τ/T`). The controlled output is the error `y = e = Fc − f0` itself, so the
//! reference trajectory is `w_P = 0` (tracking a force set-point `f0` is the same thing as driving
//! `e` to zero; a set-point change is a step in `−e`).
//!
//! At every sample `k` the controller
//! 1. corrects the prediction with the measured output (Eq. 13):
//!    `ỹ_cor = ỹ_N1(k−1) + h·ε(k)`, `ε(k) = y(k) − ỹ_1(k|k−1)`;
//! 2. shifts it one sample on (Eq. 14): `ỹ_N0(k) = S ỹ_cor`, the last element repeated (the model
//!    assumes the step response has settled at `N`);
//! 3. computes the move from the first row `dᵀ` of `(AᵀQA + R)⁻¹AᵀQ` (Eq. 12):
//!    `Δu(k) = dᵀ(w_P − ỹ_P0(k))`, `u(k) = u(k−1) + Δu(k)`;
//! 4. adds the move's effect to the prediction (Eq. 8): `ỹ_N1(k) = ỹ_N0(k) + a·Δu(k)`.
//!
//! Steps 1–2 are [`Dmc::correct`], step 3 is [`Dmc::optimal_move`], step 4 is [`Dmc::commit`];
//! [`Controller::step`] runs all three. A wrapper (see [`crate::dmc_fuzzy`]) can apply a move
//! other than DMC's own and keep the predictor consistent by committing the move it applied.
//! Each step costs O(N) and allocates nothing; the gain is computed once in [`Dmc::try_new`].
//!
//! See `docs/control-dmc.md` for the defaults and their justification.

use crate::{ControlError, ControlInput, Controller};

/// Default prediction horizon beyond the delay, samples: `P = delay + 20` (capped at `N`).
///
/// It suits a response that rises within about 20 samples (the first-order plants of the tests).
/// A response that rises more slowly needs `P − delay` to cover the rise: with a shorter horizon
/// DMC can diverge even with the exact model, whatever `R` (the multibody pantograph, whose
/// response peaks 118 samples after a step, is such a plant; see `docs/control-dmc.md`).
pub const DEFAULT_HORIZON_BEYOND_DELAY: usize = 20;
/// Default control horizon, moves: `M = 5` (capped at `P − delay`).
pub const DEFAULT_CONTROL_HORIZON: usize = 5;
/// Default relative control weight `ρ` of [`ControlWeight::Relative`] (dimensionless).
pub const DEFAULT_RELATIVE_WEIGHT: f64 = 0.1;

/// The control weight `R = diag(r_1 … r_M)` of Eq. (10).
///
/// `r_i` has the unit (N / (N m))², so that `r_i Δu²` (N m)² is commensurate with the squared
/// error in N².
#[derive(Debug, Clone, PartialEq)]
pub enum ControlWeight {
    /// `r_i = ρ · Σ_{i=d+1}^{P} a_i²` for every move: `ρ` (dimensionless, `≥ 0`) times the
    /// Q-weighted energy of the step response over the prediction horizon, which is the first
    /// diagonal entry of `AᵀQA`. With one move (`M = 1`) this makes the move `1/(1+ρ)` of the
    /// unweighted least-squares move, whatever the plant's gain.
    Relative(f64),
    /// The same absolute weight `r` for every move, (N / (N m))², `≥ 0`.
    Uniform(f64),
    /// One absolute weight per move (`M` entries), (N / (N m))², each `≥ 0`.
    PerMove(Vec<f64>),
}

/// Parameters of a [`Dmc`] controller (validated by [`Dmc::try_new`]).
#[derive(Debug, Clone, PartialEq)]
pub struct DmcParams {
    /// Step-response model `a_1 … a_N`, N of error per N m of torque, sampled every `Ts`
    /// (`a_i` is the response `i` samples after the step). It includes the loop delay, so
    /// `a_i = 0` for the first `delay_samples` entries. Its length is the model horizon `N`; the
    /// shift of Eq. (14) assumes it has settled by then (`a_N ≈ a_{N+1}`).
    pub step_response: Vec<f64>,
    /// Prediction horizon `P`, samples: `delay_samples < P ≤ N`.
    pub prediction_horizon: usize,
    /// Control horizon `M`, moves: `1 ≤ M ≤ P`.
    pub control_horizon: usize,
    /// Control weight `R` of Eq. (10).
    pub control_weight: ControlWeight,
    /// Loop delay `τ/T`, samples: `q_i = 0` for `i ≤ delay_samples`, else 1 (Eq. 11).
    pub delay_samples: usize,
    /// Error-weight (correction) vector `h` of Eq. (13), `N` entries, dimensionless. `None` means
    /// `h_i = 1` for all `i`: the present prediction error is assumed to persist (a step output
    /// disturbance), which makes the correction exact for a constant disturbance. See
    /// [`error_weights_alpha`] for the `h_1 = 1, h_i = α` family.
    pub error_weights: Option<Vec<f64>>,
    /// Symmetric limit on the output torque `|u| ≤ limit`, N m (`> 0`); `None` for no limit.
    pub output_limit_nm: Option<f64>,
}

impl DmcParams {
    /// Parameters with the documented defaults for a step-response model:
    /// `N = step_response.len()`, `P = min(delay + 20, N)`, `M = min(5, P − delay)` (at least 1),
    /// `R = ρ (AᵀQA)_11 I` with `ρ = 0.1`, `h = 1`, no output limit.
    pub fn with_defaults(step_response: Vec<f64>, delay_samples: usize) -> Self {
        let n = step_response.len();
        let p = (delay_samples + DEFAULT_HORIZON_BEYOND_DELAY).min(n);
        let m = DEFAULT_CONTROL_HORIZON
            .min(p.saturating_sub(delay_samples))
            .max(1);
        DmcParams {
            step_response,
            prediction_horizon: p,
            control_horizon: m,
            control_weight: ControlWeight::Relative(DEFAULT_RELATIVE_WEIGHT),
            delay_samples,
            error_weights: None,
            output_limit_nm: None,
        }
    }
}

/// The correction vector `h_1 = 1`, `h_i = alpha` for `1 < i ≤ n` (dimensionless).
///
/// `alpha = 1` is the default of [`DmcParams::error_weights`]; `alpha < 1` trusts the model more
/// than the measurement and slows the disturbance rejection.
pub fn error_weights_alpha(n: usize, alpha: f64) -> Vec<f64> {
    (0..n).map(|i| if i == 0 { 1.0 } else { alpha }).collect()
}

/// Dynamic Matrix Control, paper Eqs. (8)–(14). See the [module docs](self).
///
/// ## Storage (why each step is one pass)
/// The prediction vector lives in a ring buffer `buf` with a moving origin: logical element `j`
/// (the prediction `ỹ(k+j+1|k)`) is `buf[(origin + j) mod N]`. The shift `S` of Eq. (14) is then
/// O(1): the origin moves on by one and the old last element is copied into the freed slot (the
/// last element is repeated). The correction `h ε` of Eq. (13) is kept pending after
/// [`Dmc::correct`] (a read between `correct` and `commit` adds `h_{j+1} ε` to the one element it
/// reads) and is applied by [`Dmc::commit`] in the same pass as the move, `ỹ_N1 = (ỹ + h ε) +
/// a Δu`, element by element, in the same order of floating-point operations as the textbook
/// three-pass form, so the results are bit-identical to it. When all `h_i` (`i ≥ 2`) are equal
/// (the default `h = 1`) the pass reads no `h` at all.
#[derive(Debug, Clone)]
pub struct Dmc {
    params: DmcParams,
    /// Step response `a_1 … a_N`, N / (N m).
    a: Vec<f64>,
    /// Correction vector `h`, dimensionless.
    h: Vec<f64>,
    /// Correction weights of the shifted prediction, dimensionless: `hs[j] = h[min(j + 1, N − 1)]`
    /// (0-based), the weight that Eq. (13) puts on the element that the shift moves to `j`.
    hs: Vec<f64>,
    /// `Some(c)` when every entry of `hs` equals `c` (bit for bit): the fused pass uses `c ε`.
    hs_uniform: Option<f64>,
    /// First row of `(AᵀQA + R)⁻¹AᵀQ`, N m / N, `P` entries.
    gain: Vec<f64>,
    /// Index of the first nonzero entry of `gain` (the entries before it are exact zeros).
    gain_start: usize,
    /// Ring buffer of the prediction vector, N (see the type docs): `ỹ_N1(k−1)` shifted once
    /// (correction pending) between `correct` and `commit`, `ỹ_N1(k)` after `commit`.
    buf: Vec<f64>,
    /// Physical index of logical element 0 in `buf`.
    origin: usize,
    /// A correction `h ε` is pending (set by `correct`, applied by `commit`).
    pending: bool,
    /// Corrected estimate of the present output `ỹ_cor(k|k)`, N.
    current: f64,
    /// Last prediction error `ε(k) = y(k) − ỹ_1(k|k−1)`, N.
    pred_error: f64,
    /// Last committed output `u(k)`, N m.
    u: f64,
    /// Last committed move `Δu(k)`, N m.
    last_move: f64,
}

impl Dmc {
    /// Validates the parameters, builds `A` (Eq. 9), `Q` (Eq. 11) and `R`, and computes the first
    /// row of the gain `(AᵀQA + R)⁻¹AᵀQ` (Eq. 12) by a Cholesky factorisation.
    ///
    /// # Errors
    /// [`ControlError::OutOfRange`] naming `control.dmc.<field>` for: an empty or non-finite step
    /// response, or one that is zero over `delay < i ≤ P`; `P ≤ delay_samples` or `P > N`;
    /// `M = 0` or `M > P`; a negative or non-finite control weight or a per-move weight vector
    /// whose length is not `M`; an error-weight vector whose length is not `N` or with a
    /// non-finite entry; a non-positive output limit; and a singular `AᵀQA + R`
    /// (reported on `control.dmc.control_weight`).
    pub fn try_new(params: DmcParams) -> Result<Dmc, ControlError> {
        let a = &params.step_response;
        let n = a.len();
        ControlError::check(
            n > 0,
            "control.dmc.step_response",
            "[] (length 0)",
            "at least one coefficient",
        )?;
        for (i, v) in a.iter().enumerate() {
            ControlError::check(
                v.is_finite(),
                format_args!("control.dmc.step_response[{i}]"),
                v,
                "finite",
            )?;
        }
        let p = params.prediction_horizon;
        let m = params.control_horizon;
        let dly = params.delay_samples;
        ControlError::check(
            p > dly,
            "control.dmc.prediction_horizon",
            p,
            format_args!("> delay_samples = {dly} (Eq. 11: P > tau/T)"),
        )?;
        ControlError::check(
            p <= n,
            "control.dmc.prediction_horizon",
            p,
            format_args!("<= model length N = step_response.len() = {n}"),
        )?;
        ControlError::check(
            (1..=p).contains(&m),
            "control.dmc.control_horizon",
            m,
            format_args!("1 ..= prediction_horizon = {p}"),
        )?;
        ControlError::check(
            a[dly..p].iter().any(|&v| v != 0.0),
            "control.dmc.step_response",
            "all zero after the delay",
            format_args!("a nonzero a_i for {} <= i <= P = {p}", dly + 1),
        )?;
        let h = match &params.error_weights {
            None => vec![1.0; n],
            Some(h) => {
                ControlError::check(
                    h.len() == n,
                    "control.dmc.error_weights",
                    format_args!("{} entries", h.len()),
                    format_args!("exactly N = step_response.len() = {n} entries"),
                )?;
                for (i, v) in h.iter().enumerate() {
                    ControlError::check(
                        v.is_finite(),
                        format_args!("control.dmc.error_weights[{i}]"),
                        v,
                        "finite",
                    )?;
                }
                h.clone()
            }
        };
        if let Some(lim) = params.output_limit_nm {
            ControlError::check(
                lim.is_finite() && lim > 0.0,
                "control.dmc.output_limit_nm",
                lim,
                "finite and > 0 N m",
            )?;
        }
        // Q-weighted energy of the step response over the horizon = (AᵀQA)_11.
        let energy: f64 = a[dly..p].iter().map(|v| v * v).sum();
        let r: Vec<f64> = match &params.control_weight {
            ControlWeight::Relative(rho) => {
                ControlError::check_nonneg("control.dmc.control_weight", *rho)?;
                vec![rho * energy; m]
            }
            ControlWeight::Uniform(r) => {
                ControlError::check_nonneg("control.dmc.control_weight", *r)?;
                vec![*r; m]
            }
            ControlWeight::PerMove(rs) => {
                ControlError::check(
                    rs.len() == m,
                    "control.dmc.control_weight",
                    format_args!("{} entries", rs.len()),
                    format_args!("exactly control_horizon = {m} entries"),
                )?;
                for (i, &v) in rs.iter().enumerate() {
                    ControlError::check_nonneg(&format!("control.dmc.control_weight[{i}]"), v)?;
                }
                rs.clone()
            }
        };
        let gain = first_gain_row(a, p, m, dly, &r).ok_or_else(|| {
            ControlError::out_of_range(
                "control.dmc.control_weight",
                format!("{:?}", params.control_weight),
                &format!(
                    "large enough that A^T Q A + R is positive definite \
                     (needs r > 0 when M = {m} > P - delay = {})",
                    p - dly
                ),
            )
        })?;
        let hs: Vec<f64> = (0..n).map(|j| h[(j + 1).min(n - 1)]).collect();
        let hs_uniform = hs
            .iter()
            .all(|v| v.to_bits() == hs[0].to_bits())
            .then_some(hs[0]);
        let gain_start = gain.iter().position(|&g| g != 0.0).unwrap_or(p);
        Ok(Dmc {
            a: a.clone(),
            h,
            hs,
            hs_uniform,
            gain,
            gain_start,
            buf: vec![0.0; n],
            origin: 0,
            pending: false,
            current: 0.0,
            pred_error: 0.0,
            u: 0.0,
            last_move: 0.0,
            params,
        })
    }

    /// The validated parameters.
    pub fn params(&self) -> &DmcParams {
        &self.params
    }

    /// Model horizon `N`, samples.
    pub fn model_len(&self) -> usize {
        self.a.len()
    }

    /// Loop delay `τ/T` the controller was built for, samples.
    pub fn delay_samples(&self) -> usize {
        self.params.delay_samples
    }

    /// First row `dᵀ` of `(AᵀQA + R)⁻¹AᵀQ`, N m per N, `P` entries (zero for `i ≤ delay`).
    pub fn gain_row(&self) -> &[f64] {
        &self.gain
    }

    /// Physical index in `buf` of logical element `j < N`.
    #[inline]
    fn phys(&self, j: usize) -> usize {
        let p = self.origin + j;
        if p >= self.buf.len() {
            p - self.buf.len()
        } else {
            p
        }
    }

    /// Logical element `j < N` of the prediction vector, N, with the pending correction.
    #[inline]
    fn element(&self, j: usize) -> f64 {
        let y = self.buf[self.phys(j)];
        if self.pending {
            y + self.hs[j] * self.pred_error
        } else {
            y
        }
    }

    /// Applies a pending correction without a move (only when `correct` is called twice in a
    /// row; the normal path fuses it into `commit`).
    fn flush(&mut self) {
        if self.pending {
            let eps = self.pred_error;
            let o = self.origin;
            let n = self.buf.len();
            let (head, tail) = self.buf.split_at_mut(o);
            for (y, h) in tail.iter_mut().zip(&self.hs[..n - o]) {
                *y += h * eps;
            }
            for (y, h) in head.iter_mut().zip(&self.hs[n - o..]) {
                *y += h * eps;
            }
            self.pending = false;
        }
    }

    /// Feedback correction and shift (Eqs. 13–14) with the measured output `y(k)` (the error
    /// `e = Fc − f0`, N). Returns the prediction error `ε(k) = y(k) − ỹ_1(k|k−1)`, N.
    ///
    /// Call exactly once per sample, before [`Dmc::optimal_move`] and [`Dmc::commit`]. O(1): the
    /// shift moves the ring's origin and the correction `h ε` is applied by [`Dmc::commit`].
    #[inline]
    pub fn correct(&mut self, y: f64) -> f64 {
        self.flush();
        let n = self.buf.len();
        let first = self.buf[self.origin];
        let eps = y - first;
        self.current = first + self.h[0] * eps;
        // ỹ_N0[j] = ỹ_N1[j+1] + h[j+1] ε; the last element is repeated (S): the slot of the
        // old element 0 becomes the new element N−1 and gets a copy of the old element N−1.
        let last = self.buf[self.phys(n - 1)];
        let old = self.origin;
        self.origin = self.phys(1);
        self.buf[old] = last;
        self.pred_error = eps;
        self.pending = true;
        eps
    }

    /// DMC's optimal move `Δu*(k) = dᵀ(w_P − ỹ_P0(k))` with `w_P = 0` (Eq. 12, first row), N m.
    ///
    /// Valid between [`Dmc::correct`] and [`Dmc::commit`] (it reads the free response `ỹ_P0`).
    /// The leading zeros of `dᵀ` (the delay) are skipped; the sum runs in index order.
    #[inline]
    pub fn optimal_move(&self) -> f64 {
        -(self.gain_start..self.gain.len())
            .map(|j| self.gain[j] * self.element(j))
            .sum::<f64>()
    }

    /// Records the move actually applied, `Δu(k)` (N m): `u(k) = u(k−1) + Δu(k)` and
    /// `ỹ_N1(k) = ỹ_N0(k) + a Δu(k)` (Eq. 8). Call once per sample after [`Dmc::correct`].
    /// One pass over the `N` elements (the pending correction of Eq. 13 is applied in it).
    #[inline]
    pub fn commit(&mut self, delta_u: f64) {
        self.u += delta_u;
        self.last_move = delta_u;
        let o = self.origin;
        let k = self.buf.len() - o;
        let (head, tail) = self.buf.split_at_mut(o);
        let (a_tail, a_head) = self.a.split_at(k);
        if self.pending {
            let eps = self.pred_error;
            match self.hs_uniform {
                Some(c) => {
                    let ce = c * eps;
                    fused_uniform(tail, a_tail, ce, delta_u);
                    fused_uniform(head, a_head, ce, delta_u);
                }
                None => {
                    let (h_tail, h_head) = self.hs.split_at(k);
                    fused(tail, a_tail, h_tail, eps, delta_u);
                    fused(head, a_head, h_head, eps, delta_u);
                }
            }
            self.pending = false;
        } else {
            for (y, a) in tail.iter_mut().zip(a_tail) {
                *y += a * delta_u;
            }
            for (y, a) in head.iter_mut().zip(a_head) {
                *y += a * delta_u;
            }
        }
    }

    /// Records the output actually applied, `u(k)` in N m (same as
    /// `commit(u_applied − u(k−1))`).
    pub fn notify_applied(&mut self, u_applied: f64) {
        self.commit(u_applied - self.u);
    }

    /// Prediction `ỹ(k+i|k)` of the error, N.
    ///
    /// After [`Dmc::commit`] (and after [`Controller::step`]) it includes the move of sample `k`
    /// (`ỹ_N1`); between [`Dmc::correct`] and [`Dmc::commit`] it is the free response `ỹ_N0`.
    /// `i = 0` gives the corrected present output `ỹ_cor(k|k)`; `i > N` gives `ỹ(k+N|k)` (the
    /// model assumes the response has settled at `N`).
    pub fn predicted(&self, i: usize) -> f64 {
        if i == 0 {
            self.current
        } else {
            self.element(i.min(self.buf.len()) - 1)
        }
    }

    /// The last prediction error `ε(k) = y(k) − ỹ_1(k|k−1)`, N.
    pub fn prediction_error(&self) -> f64 {
        self.pred_error
    }

    /// The last committed output `u(k)`, N m.
    pub fn output(&self) -> f64 {
        self.u
    }

    /// The last committed move `Δu(k)`, N m.
    pub fn last_move(&self) -> f64 {
        self.last_move
    }

    /// Clamps a torque to the output limit, N m (identity without a limit).
    pub fn limit(&self, u: f64) -> f64 {
        match self.params.output_limit_nm {
            Some(l) => u.clamp(-l, l),
            None => u,
        }
    }
}

impl Controller for Dmc {
    fn step(&mut self, input: &ControlInput) -> f64 {
        self.correct(input.error_n);
        let target = self.limit(self.u + self.optimal_move());
        self.commit(target - self.u);
        self.u
    }

    fn reset(&mut self) {
        self.buf.fill(0.0);
        self.origin = 0;
        self.pending = false;
        self.current = 0.0;
        self.pred_error = 0.0;
        self.u = 0.0;
        self.last_move = 0.0;
    }
}

/// Defines an element-wise kernel that runs with 4-lane AVX2 vectors when the CPU has them
/// (checked at run time; the test is a cached flag) and with the x86-64 baseline's 2-lane SSE2
/// otherwise (other architectures: the baseline build). It is the same scalar loop compiled
/// twice: only the vector width differs, never the floating-point operations (no fused
/// multiply-add is enabled and the loops have no reductions, so nothing is reassociated), so
/// both variants give bit-identical results. AVX-512 is deliberately not used: on several
/// Xeon generations it lowers the clock of the core, which would slow the plant integration
/// that shares the core with the controller.
macro_rules! widest_simd {
    ($(#[$m:meta])* fn $name:ident($($arg:ident: $ty:ty),*) $body:block) => {
        $(#[$m])*
        #[inline]
        fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked at run time just above).
                    return unsafe { avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

widest_simd! {
    /// `y = (y + h ε) + a Δu` element by element (Eqs. 13 and 8 fused).
    fn fused(y: &mut [f64], a: &[f64], h: &[f64], eps: f64, du: f64) {
        for ((y, &a), &h) in y.iter_mut().zip(a).zip(h) {
            *y = (*y + h * eps) + a * du;
        }
    }
}

widest_simd! {
    /// [`fused`] with every `h ε` equal to `ce`.
    fn fused_uniform(y: &mut [f64], a: &[f64], ce: f64, du: f64) {
        for (y, &a) in y.iter_mut().zip(a) {
            *y = (*y + ce) + a * du;
        }
    }
}

/// First row of `(AᵀQA + R)⁻¹AᵀQ` with `A[i][j] = a[i−j]` (0-based, `i ≥ j`), `q_i = 0` for the
/// first `dly` rows. `None` when `AᵀQA + R` is not (numerically) positive definite.
fn first_gain_row(a: &[f64], p: usize, m: usize, dly: usize, r: &[f64]) -> Option<Vec<f64>> {
    let at = |i: usize, j: usize| if i >= j { a[i - j] } else { 0.0 };
    // H = AᵀQA + R (M × M, row-major).
    let mut hm = vec![0.0; m * m];
    for j in 0..m {
        for l in 0..=j {
            let s: f64 = (dly..p).map(|i| at(i, j) * at(i, l)).sum();
            hm[j * m + l] = s;
            hm[l * m + j] = s;
        }
        hm[j * m + j] += r[j];
    }
    // H is symmetric, so its inverse's first row is x with H x = e_1.
    let mut x = vec![0.0; m];
    x[0] = 1.0;
    cholesky_solve(&mut hm, m, &mut x)?;
    Some(
        (0..p)
            .map(|i| {
                if i < dly {
                    0.0
                } else {
                    (0..m).map(|j| at(i, j) * x[j]).sum()
                }
            })
            .collect(),
    )
}

/// Solves `H x = b` in place (`b` becomes `x`) for a symmetric positive-definite `H` (row-major,
/// `m × m`, overwritten by its Cholesky factor). `None` if a pivot is not above
/// `1e-12 × max diag(H)` (singular or indefinite).
fn cholesky_solve(hm: &mut [f64], m: usize, b: &mut [f64]) -> Option<()> {
    let scale = (0..m).map(|j| hm[j * m + j].abs()).fold(0.0, f64::max);
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let tol = 1e-12 * scale;
    for j in 0..m {
        let mut d = hm[j * m + j];
        for k in 0..j {
            d -= hm[j * m + k] * hm[j * m + k];
        }
        if d.is_nan() || d <= tol {
            return None;
        }
        let ljj = d.sqrt();
        hm[j * m + j] = ljj;
        for i in j + 1..m {
            let mut s = hm[i * m + j];
            for k in 0..j {
                s -= hm[i * m + k] * hm[j * m + k];
            }
            hm[i * m + j] = s / ljj;
        }
    }
    // Forward (L y = b) then backward (Lᵀ x = y) substitution.
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= hm[i * m + k] * b[k];
        }
        b[i] = s / hm[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= hm[k * m + i] * b[k];
        }
        b[i] = s / hm[i * m + i];
    }
    Some(())
}

/// DMC in closed loop with the plant that is exactly its own model: the LTI plant
/// `e(k) = 1 N + Σ_j a_{min(k−j, N)} Δu(j)` of the step response `a` of `params`, with a unit
/// output step disturbance from `k = 0`; no model error, no time variation, no delay error, so
/// whatever it does is DMC's own (a horizon too short for the plant's rise shows here). Returns the
/// largest |u| (N m) and |e| at the end (N) after `steps` samples; stops early once
/// `|u| > 1e6`. An error if `params` are not valid.
pub fn exact_model_disturbance(
    params: DmcParams,
    steps: usize,
) -> Result<(f64, f64), ControlError> {
    let a = params.step_response.clone();
    let n = a.len();
    let mut c = Dmc::try_new(params)?;
    let mut moves: Vec<f64> = Vec::with_capacity(steps);
    let (mut u_prev, mut u_max, mut e) = (0.0, 0.0f64, 0.0);
    for k in 0..steps {
        e = 1.0;
        for (j, du) in moves.iter().enumerate() {
            e += a[(k - j).min(n) - 1] * du;
        }
        let u = c.step(&ControlInput {
            error_n: e,
            ..Default::default()
        });
        moves.push(u - u_prev);
        u_prev = u;
        u_max = u_max.max(u.abs());
        if !(u_max < 1e6) {
            break;
        }
    }
    Ok((u_max, e.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(a: Vec<f64>, p: usize, m: usize, dly: usize, r: f64) -> DmcParams {
        DmcParams {
            step_response: a,
            prediction_horizon: p,
            control_horizon: m,
            control_weight: ControlWeight::Uniform(r),
            delay_samples: dly,
            error_weights: None,
            output_limit_nm: None,
        }
    }

    #[test]
    fn cholesky_solves_hand_example() {
        // H = [[4, 2], [2, 3]], b = [2, 1]: x = [0.5, 0].
        let mut h = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        cholesky_solve(&mut h, 2, &mut b).unwrap();
        assert!((b[0] - 0.5).abs() < 1e-15 && b[1].abs() < 1e-15, "{b:?}");
        let mut s = vec![1.0, 1.0, 1.0, 1.0];
        assert!(cholesky_solve(&mut s, 2, &mut [1.0, 0.0]).is_none());
    }

    #[test]
    fn single_move_gain_matches_hand_value() {
        // M = 1: d_i = q_i a_i / (Σ q a² + r); a = [0, 1, 2], delay 1, r = 1 -> [0, 1/6, 2/6].
        let dmc = Dmc::try_new(params(vec![0.0, 1.0, 2.0], 3, 1, 1, 1.0)).unwrap();
        let g = dmc.gain_row();
        let want = [0.0, 1.0 / 6.0, 2.0 / 6.0];
        for (x, w) in g.iter().zip(want) {
            assert!((x - w).abs() < 1e-15, "{g:?}");
        }
    }

    #[test]
    fn square_unweighted_gain_is_inverse_first_row() {
        // A = [[1, 0], [2, 1]], R = 0: G = A⁻¹ = [[1, 0], [−2, 1]], first row [1, 0].
        let dmc = Dmc::try_new(params(vec![1.0, 2.0], 2, 2, 0, 0.0)).unwrap();
        let g = dmc.gain_row();
        assert!((g[0] - 1.0).abs() < 1e-14 && g[1].abs() < 1e-14, "{g:?}");
    }

    #[test]
    fn relative_weight_scales_with_energy() {
        // a = [0, 1, 2], delay 1, ρ = 1: r = 5, d = [0, 1/10, 2/10].
        let mut p = params(vec![0.0, 1.0, 2.0], 3, 1, 1, 0.0);
        p.control_weight = ControlWeight::Relative(1.0);
        let dmc = Dmc::try_new(p).unwrap();
        assert!((dmc.gain_row()[2] - 0.2).abs() < 1e-15);
    }

    #[test]
    fn correction_and_shift_follow_eqs_13_14() {
        let mut p = params(vec![1.0, 2.0, 3.0], 2, 1, 0, 1.0);
        p.error_weights = Some(vec![1.0, 0.5, 0.25]);
        let mut dmc = Dmc::try_new(p).unwrap();
        // Prediction starts at zero; ε = 4: ỹ_cor = [4, 2, 1], shifted -> [2, 1, 1].
        let eps = dmc.correct(4.0);
        assert_eq!(eps, 4.0);
        assert_eq!(dmc.predicted(0), 4.0);
        assert_eq!(
            [dmc.predicted(1), dmc.predicted(2), dmc.predicted(3)],
            [2.0, 1.0, 1.0]
        );
        dmc.commit(-1.0);
        assert_eq!(
            [dmc.predicted(1), dmc.predicted(2), dmc.predicted(3)],
            [1.0, -1.0, -2.0]
        );
        assert_eq!(dmc.predicted(7), -2.0);
        assert_eq!(dmc.output(), -1.0);
        dmc.notify_applied(0.5);
        assert_eq!(dmc.last_move(), 1.5);
    }

    #[test]
    fn output_limit_clamps_and_predictor_sees_applied_move() {
        let mut p = params(vec![1.0, 1.0], 2, 1, 0, 0.0);
        p.output_limit_nm = Some(0.25);
        let mut dmc = Dmc::try_new(p).unwrap();
        let u = dmc.step(&ControlInput {
            error_n: 10.0,
            ..Default::default()
        });
        assert_eq!(u, -0.25);
        // The prediction holds the applied move only: 10 − 0.25.
        assert_eq!(dmc.predicted(1), 9.75);
        dmc.reset();
        assert_eq!((dmc.output(), dmc.predicted(1)), (0.0, 0.0));
    }
}
