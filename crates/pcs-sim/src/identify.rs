//! Identification of the step-response model a_1 … a_N for DMC (paper Eq. 8–9).
//!
//! The plant is time-varying: the contact point moves along spans whose stiffness varies. One
//! model is made by averaging: from the uncontrolled steady running, `INSTANTS` copies of the
//! state are taken at step instants spread evenly over one span at the start of the statistics
//! window; each copy is run on with a torque step of `AMPLITUDE_NM` (through the actuator lag, if
//! any), and the difference between its contact force and that of the unstepped run, sampled
//! every Ts and divided by the amplitude, is that instant's response. The unstepped run is one
//! run shared by all instants (it is the steady running itself, continued until the last
//! instant's response is complete), so the identification costs `1 + INSTANTS` runs of `N`
//! samples after the approach instead of `2 · INSTANTS`. The stepped copies run on the rayon
//! pool (each spawned when the reference run reaches its instant), their forces combined in
//! instant order, so the model is bit-identical for any number of threads. The model is their mean, shifted by the
//! loop delay (sensor + actuator), so `a_i = 0` for `i <= τ/Ts`. While the head stays in contact
//! the plant is linear, so the amplitude only has to be small enough not to lift it.

use crate::scenario::Scenario;
use crate::SimError;
use pcs_control::lag::FirstOrderLag;
use pcs_model::plant::{Plant, PlantState};

/// Number of step instants averaged (spread over one span).
pub const INSTANTS: usize = 8;
/// Torque step amplitude, N m.
pub const AMPLITUDE_NM: f64 = 1.0;
/// Default model length N, samples (1.2 s at Ts = 1 ms: the multibody frame's 4.3 Hz contact
/// mode has decayed by then; the shift of Eq. 14 assumes a settled response).
pub const DEFAULT_SAMPLES: usize = 1200;

/// An identified step-response model.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponse {
    /// The averaged model a_1 … a_N (N of contact force per N m of torque), delay included.
    pub mean: Vec<f64>,
    /// The response of each instant (same layout).
    pub individual: Vec<Vec<f64>>,
    /// Positions of the step instants, m.
    pub instants_m: Vec<f64>,
    /// Loop delay included in the model, samples.
    pub delay_samples: usize,
    /// Sample period, s.
    pub sample_time_s: f64,
}

impl StepResponse {
    /// The same plant response with another loop delay (samples): the model of a loop with a
    /// different sensor/actuator delay differs only by the leading zeros, so one identification
    /// serves every delay of a sweep. The length N is kept.
    pub fn with_delay(&self, delay_samples: usize) -> StepResponse {
        let shift = |r: &Vec<f64>| -> Vec<f64> {
            let n = r.len();
            let plant = &r[self.delay_samples.min(n)..];
            let mut out = vec![0.0; n];
            for (i, v) in plant.iter().enumerate() {
                if delay_samples + i < n {
                    out[delay_samples + i] = *v;
                }
            }
            out
        };
        StepResponse {
            mean: shift(&self.mean),
            individual: self.individual.iter().map(shift).collect(),
            instants_m: self.instants_m.clone(),
            delay_samples,
            sample_time_s: self.sample_time_s,
        }
    }
}

/// The scenario key of the model file, as the user writes it.
pub const MODEL_FILE_KEY: &str = "control.dmc.step_response_csv";

impl StepResponse {
    /// The model as the CSV text that `pcsim identify` and `pcsim run` write
    /// (`step_response.csv`): a header `sample,time_s,mean_n_per_nm` followed by one column per
    /// step instant, `instant{j}_at_{x:.2}m_n_per_nm`; then one row per sample `i = 1 … N`:
    /// `i`, `i · Ts` (s), `a_i` and each instant's response (N per N m), each number in the
    /// shortest form that reads back to the same `f64` (`0` for zero). [`parse_step_response_csv`]
    /// reads it back bit for bit.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("sample,time_s,mean_n_per_nm");
        for (j, x) in self.instants_m.iter().enumerate() {
            out.push_str(&format!(",instant{}_at_{:.2}m_n_per_nm", j + 1, x));
        }
        out.push('\n');
        let num = |v: f64| {
            if v == 0.0 {
                "0".to_string()
            } else {
                format!("{v}")
            }
        };
        for i in 0..self.mean.len() {
            out.push_str(&num((i + 1) as f64));
            out.push(',');
            out.push_str(&num((i + 1) as f64 * self.sample_time_s));
            out.push(',');
            out.push_str(&num(self.mean[i]));
            for r in &self.individual {
                out.push(',');
                out.push_str(&num(r.get(i).copied().unwrap_or(f64::NAN)));
            }
            out.push('\n');
        }
        out
    }
}

/// Reads the step-response model of `control.dmc.step_response_csv` (the scenario's path,
/// already resolved against the scenario file's directory by [`Scenario::load_with_overrides`])
/// and checks it against the scenario with [`parse_step_response_csv`].
///
/// [`Scenario::load_with_overrides`]: crate::scenario::Scenario::load_with_overrides
pub fn load_step_response_csv(s: &Scenario) -> Result<StepResponse, SimError> {
    let path = &s.control.dmc.step_response_csv;
    let text = std::fs::read_to_string(path).map_err(|e| {
        SimError::field(
            MODEL_FILE_KEY,
            format!("`{path}`"),
            &format!("must name a readable step-response CSV file ({e})"),
        )
    })?;
    parse_step_response_csv(&text, path, s)
}

/// Parses a step-response model in the format of [`StepResponse::to_csv`] and checks it against
/// the scenario `s`; `origin` (the file name) is quoted in the errors.
///
/// Required: a header with the columns `time_s` and `mean_n_per_nm` (a `sample` column, if
/// present, must count `1, 2, …`; `instant{j}_at_{x}m_n_per_nm` columns are read as the
/// instants' responses; other columns are ignored); every row with the header's number of
/// fields; finite numbers; `time_s = i · Ts` on row `i` (to `1e-6 Ts`: the spacing must be
/// `control.sample_time_ms`, starting one sample after the step); at least
/// `max(d + 1, P, N)` samples where `d` is the loop delay in samples and `P`, `N` the
/// prediction and model horizons when they are set; and `a_i = 0` for `i ≤ d` (the model
/// includes the loop delay: a nonzero coefficient inside it contradicts the scenario's delays,
/// so it is an error, not a warning). Every error is a [`SimError`] naming
/// `control.dmc.step_response_csv`, the offending value and the valid range.
pub fn parse_step_response_csv(
    text: &str,
    origin: &str,
    s: &Scenario,
) -> Result<StepResponse, SimError> {
    let err = |value: String, range: String| SimError::field(MODEL_FILE_KEY, value, &range);
    let options = crate::table::ReadOptions {
        comments: false,
        trim: true,
    };
    let table = match crate::table::CsvTable::parse(text, options) {
        Ok(t) => t,
        Err(e) if e.line.is_none() => {
            return Err(err(
                format!("`{origin}` (empty)"),
                "must be a step-response CSV with a header line and one row per sample".into(),
            ))
        }
        Err(e) => return Err(err(format!("`{origin}` {e}"), "must be CSV".into())),
    };
    let names = &table.header;
    let header = names.join(",");
    let col = |name: &str| names.iter().position(|h| h == name);
    let (Some(ct), Some(cm)) = (col("time_s"), col("mean_n_per_nm")) else {
        return Err(err(
            format!("`{origin}` with the header `{header}`"),
            "must have the columns `time_s` (s) and `mean_n_per_nm` (N per N m), as in the \
             step_response.csv that `pcsim run` and `pcsim identify` write"
                .into(),
        ));
    };
    let cs = col("sample");
    let mut instants: Vec<(usize, f64)> = Vec::new();
    for (k, h) in names.iter().enumerate() {
        if let Some(rest) = h.strip_prefix("instant") {
            let x = rest
                .split_once("_at_")
                .and_then(|(_, x)| x.strip_suffix("m_n_per_nm"))
                .and_then(|x| x.parse::<f64>().ok())
                .filter(|x| x.is_finite());
            if let Some(x) = x {
                instants.push((k, x));
            }
        }
    }
    let ts = s.sample_time_s();
    let mut mean = Vec::new();
    let mut line_of = Vec::new();
    let mut individual: Vec<Vec<f64>> = vec![Vec::new(); instants.len()];
    for (line, fields) in &table.rows {
        let line = *line;
        if fields.len() != names.len() {
            return Err(err(
                format!("`{origin}` line {line} with {} fields", fields.len()),
                format!("every row must have the header's {} fields", names.len()),
            ));
        }
        let number = |k: usize| -> Result<f64, SimError> {
            match fields[k].parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(
                    format!(
                        "`{origin}` line {line}, column `{}` = `{}`",
                        names[k], fields[k]
                    ),
                    "must be a finite number".into(),
                )),
            }
        };
        let i = mean.len() + 1;
        if let Some(c) = cs {
            let v = number(c)?;
            if v != i as f64 {
                return Err(err(
                    format!("`{origin}` line {line}, sample = {v}"),
                    format!("must be {i}: the samples count 1, 2, … without gaps"),
                ));
            }
        }
        let t = number(ct)?;
        let want = i as f64 * ts;
        if !((t - want).abs() <= 1e-6 * ts) {
            return Err(err(
                format!("`{origin}` line {line}, time_s = {t} s (sample {i})"),
                format!(
                    "must be {i} × control.sample_time_ms = {want} s: the model's sample spacing \
                     must equal the scenario's Ts = {} ms, its first sample one Ts after the step",
                    s.control.sample_time_ms
                ),
            ));
        }
        mean.push(number(cm)?);
        line_of.push(line);
        for (r, &(k, _)) in individual.iter_mut().zip(&instants) {
            r.push(number(k)?);
        }
    }
    let d = s.sensor_delay_samples() + s.actuator_delay_samples();
    let dm = &s.control.dmc;
    let mut need = (
        d + 1,
        format!("the loop delay of {d} samples + 1 (P > τ/Ts needs N > τ/Ts)"),
    );
    for (key, v) in [
        ("control.dmc.prediction_horizon", dm.prediction_horizon),
        ("control.dmc.model_horizon", dm.model_horizon),
    ] {
        if let Some(v) = v.map(|v| v as usize).filter(|&v| v > need.0) {
            need = (v, format!("{key} = {v}"));
        }
    }
    if mean.len() < need.0 {
        return Err(err(
            format!("`{origin}` with {} samples", mean.len()),
            format!("must have at least {} samples: {}", need.0, need.1),
        ));
    }
    if let Some(i) = mean.iter().take(d).position(|&a| a != 0.0) {
        return Err(err(
            format!("`{origin}` line {}: a_{} = {}", line_of[i], i + 1, mean[i]),
            format!(
                "must be 0 for i <= {d}, the loop delay (control.sensor_delay_ms + \
                 control.actuator_delay_ms) / Ts: the model includes the delay; zero those \
                 samples in the file or lower the delays"
            ),
        ));
    }
    Ok(StepResponse {
        mean,
        individual,
        instants_m: instants.iter().map(|&(_, x)| x).collect(),
        delay_samples: d,
        sample_time_s: ts,
    })
}

/// Identifies the step response of the scenario's plant (see the module docs).
pub fn step_response(s: &Scenario, plant: &Plant) -> Result<StepResponse, SimError> {
    let _t = crate::timeline::span(|| "step response".into());
    let n = s
        .control
        .dmc
        .identification_steps
        .map_or(DEFAULT_SAMPLES, |v| v as usize);
    let d = s.sensor_delay_samples() + s.actuator_delay_samples();
    if n <= d + 1 {
        return Err(SimError::field(
            "control.dmc.identification_steps",
            n,
            &format!("must exceed the loop delay of {d} samples by at least 2"),
        ));
    }
    let sps = s.steps_per_sample() as u64;
    let p = plant.params();
    let span = plant.catenary().params().properties.span_m;
    let (w0, _) = s.stats_window_m();
    let per_sample = p.speed_m_s * p.dt_s * sps as f64;
    let first = ((w0 - p.start_m) / per_sample).round().max(0.0) as u64;
    let spacing = (span / INSTANTS as f64 / per_sample).round().max(1.0) as u64;
    let tau = s.control.actuator_time_constant_ms * 1e-3;
    // One unstepped run serves as the reference of every instant: the reference copy of the
    // state at an instant would follow exactly this trajectory (the plant step is a pure
    // function of the state), so its forces are recorded once, over the samples
    // `first + 1 ..= last instant + (N − delay)`, and each stepped copy is compared with them.
    let m = (n - d) as u64;
    let last = first + (INSTANTS as u64 - 1) * spacing;
    let mut state = plant.initial_state()?;
    let mut sample = 0u64;
    while sample < first {
        for _ in 0..sps {
            plant.step(&mut state, 0.0)?;
        }
        sample += 1;
    }
    // The stepped copies are independent of each other and of the reference run, so each is
    // spawned on the rayon pool as soon as the reference run reaches its instant, while the
    // reference run goes on (one thread: the same runs one after another). Each stepped run
    // records its own raw forces into its own slot; the differences are formed afterwards, in
    // instant order, with the same operations as a sequential identification, so the model is
    // bit-identical whatever the number of threads.
    // base[i] = unstepped force after sample first + 1 + i, N.
    let mut base = Vec::with_capacity((last + m - first) as usize);
    let mut instants_m = Vec::with_capacity(INSTANTS);
    let mut raw: Vec<Result<Vec<f64>, SimError>> = (0..INSTANTS).map(|_| Ok(Vec::new())).collect();
    let mut reference: Result<(), SimError> = Ok(());
    rayon::scope(|scope| {
        let mut slots = raw.iter_mut();
        let advance_to = |target: u64,
                          state: &mut PlantState,
                          sample: &mut u64,
                          base: &mut Vec<f64>|
         -> Result<(), SimError> {
            while *sample < target {
                for _ in 0..sps {
                    plant.step(state, 0.0)?;
                }
                base.push(state.force_n);
                *sample += 1;
            }
            Ok(())
        };
        for j in 0..INSTANTS as u64 {
            if let Err(e) = advance_to(first + j * spacing, &mut state, &mut sample, &mut base) {
                reference = Err(e);
                return;
            }
            instants_m.push(state.position_m);
            let start = state.clone();
            if let Some(slot) = slots.next() {
                scope.spawn(move |_| *slot = stepped_forces(plant, start, m as usize, sps, tau));
            }
        }
        reference = advance_to(last + m, &mut state, &mut sample, &mut base);
    });
    reference?;
    let mut individual = Vec::with_capacity(INSTANTS);
    for (j, forces) in raw.into_iter().enumerate() {
        let forces = forces?;
        let offset = (j as u64 * spacing) as usize;
        let mut r = vec![0.0; n];
        for ((ri, f), reference) in r.iter_mut().skip(d).zip(&forces).zip(&base[offset..]) {
            *ri = (f - reference) / AMPLITUDE_NM;
        }
        individual.push(r);
    }
    let mean = (0..n)
        .map(|i| individual.iter().map(|r| r[i]).sum::<f64>() / INSTANTS as f64)
        .collect();
    Ok(StepResponse {
        mean,
        individual,
        instants_m,
        delay_samples: d,
        sample_time_s: s.sample_time_s(),
    })
}

/// The contact force after each of `samples` samples of `sps` steps from `state` under a torque
/// step of [`AMPLITUDE_NM`] applied at the start (through the actuator lag of time constant
/// `tau_s`, s, if positive), N.
fn stepped_forces(
    plant: &Plant,
    mut state: PlantState,
    samples: usize,
    sps: u64,
    tau_s: f64,
) -> Result<Vec<f64>, SimError> {
    let mut lag = if tau_s > 0.0 {
        Some(FirstOrderLag::try_new(tau_s, plant.params().dt_s, 0.0)?)
    } else {
        None
    };
    let mut out = Vec::with_capacity(samples);
    for _ in 0..samples {
        for _ in 0..sps {
            let u = lag.as_mut().map_or(AMPLITUDE_NM, |l| l.step(AMPLITUDE_NM));
            plant.step(&mut state, u)?;
        }
        out.push(state.force_n);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook identification, written out independently: for every instant, two copies of
    /// the state, one stepped and one not, each run for the `N − delay` samples of the response.
    fn two_runs_per_instant(s: &Scenario, plant: &Plant) -> Vec<Vec<f64>> {
        let n = s.control.dmc.identification_steps.unwrap() as usize;
        let d = s.sensor_delay_samples() + s.actuator_delay_samples();
        let sps = s.steps_per_sample();
        let p = plant.params();
        let per_sample = p.speed_m_s * p.dt_s * sps as f64;
        let first = ((s.stats_window_m().0 - p.start_m) / per_sample).round() as usize;
        let spacing = (plant.catenary().params().properties.span_m / INSTANTS as f64 / per_sample)
            .round() as usize;
        let tau = s.control.actuator_time_constant_ms * 1e-3;
        let mut state = plant.initial_state().unwrap();
        let mut out = Vec::new();
        let mut sample = 0;
        for j in 0..INSTANTS {
            while sample < first + j * spacing {
                for _ in 0..sps {
                    plant.step(&mut state, 0.0).unwrap();
                }
                sample += 1;
            }
            let (mut reference, mut stepped) = (state.clone(), state.clone());
            let mut lag = FirstOrderLag::try_new(tau, p.dt_s, 0.0).unwrap();
            let mut r = vec![0.0; n];
            for ri in r.iter_mut().skip(d) {
                for _ in 0..sps {
                    let u = if tau > 0.0 {
                        lag.step(AMPLITUDE_NM)
                    } else {
                        AMPLITUDE_NM
                    };
                    plant.step(&mut reference, 0.0).unwrap();
                    plant.step(&mut stepped, u).unwrap();
                }
                *ri = (stepped.force_n - reference.force_n) / AMPLITUDE_NM;
            }
            out.push(r);
        }
        out
    }

    #[test]
    fn shared_reference_run_gives_the_two_runs_per_instant_model_bit_for_bit() {
        for lag_ms in ["0", "5"] {
            let s = Scenario::from_toml_with_overrides(
                None,
                &[
                    ("pantograph.preset", "multibody"),
                    ("control.controller", "dmc"),
                    ("control.sensor_delay_ms", "3"),
                    ("control.actuator_delay_ms", "2"),
                    ("control.actuator_time_constant_ms", lag_ms),
                    ("control.dmc.identification_steps", "150"),
                ],
            )
            .unwrap();
            let plant = crate::build::plant(&s, crate::build::catenary(&s).unwrap()).unwrap();
            let model = step_response(&s, &plant).unwrap();
            let want = two_runs_per_instant(&s, &plant);
            assert_eq!(model.individual, want, "lag {lag_ms} ms");
            assert_eq!(model.delay_samples, 5);
            assert!(model.mean[..5].iter().all(|&a| a == 0.0));
            // A torque that raises the head raises the force once the delay has passed.
            assert!(model.mean[149] > 0.0, "{}", model.mean[149]);
        }
    }
}
