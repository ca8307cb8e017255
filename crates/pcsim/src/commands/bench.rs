//! `pcsim bench`: the speed figures the issues ask for, measured in one process so that ratios
//! compare like with like. Each figure is the median of `--repeat` runs. The time loop is
//! single-threaded; the eigen-solver and the DMC identification's stepped runs use the rayon
//! pool (every core), and their times are reported apart. The whole-run rows time what
//! `pcsim run` does (modes, identification where needed, time loop with the full trace), and a
//! DMC-Fuzzy-PID run whose model is read from a file (`control.dmc.step_response_csv`) instead.
//!
//! The second table is per mode-step (one mode advanced by one time step): the modal kernel
//! alone and the time loops, each beside the floor of the kernel estimated on this machine in
//! the same run (`pcs_model::catenary::floor`, `docs/performance.md`).

use crate::cli::CliError;
use pcs_control::fuzzy::FuzzyPidConfig;
use pcs_control::{ControlInput, Controller};
use pcs_model::catenary::{floor, Catenary};
use pcs_sim::run::{run_on, run_on_with_model, Recording};
use pcs_sim::scenario::Scenario;
use std::time::Instant;

/// Arguments of `pcsim bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Repetitions of each measurement (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite timings"));
    v[v.len() / 2]
}

fn scenario(pairs: &[(&str, &str)]) -> Result<Scenario, CliError> {
    Scenario::from_toml_with_overrides(None, pairs).map_err(|e| CliError::Input(e.to_string()))
}

/// The catenary's modal kernel alone (no pantograph): `steps` steps over the line at the
/// scenario's speed and step, the force a smooth function of time; returns the wall time and a
/// checksum.
fn kernel_alone(cat: &Catenary, s: &Scenario, with_rate: bool, steps: usize) -> (f64, f64) {
    let (dt, speed) = (s.dt_s(), s.speed_m_per_s());
    let integ = cat.integrator(dt);
    let x0 = 0.25 * cat.length_m();
    let mut st = cat.state_under_static_force(x0, 100.0);
    let mut acc = 0.0;
    let t0 = Instant::now();
    for k in 1..=steps {
        let x = x0 + speed * dt * k as f64;
        let wire = integ.predict(cat, &mut st, x, speed, with_rate);
        let f = 100.0 + 10.0 * (k as f64 * 0.01).sin() + 1e3 * wire.height0.clamp(-0.01, 0.01);
        integ.commit(&mut st, f);
        acc += wire.height_per_n + wire.rate_per_n;
    }
    (t0.elapsed().as_secs_f64(), std::hint::black_box(acc))
}

/// The floor of one mode-step on this machine (ns) for `modes` modes, and its three parts:
/// arithmetic at the probed peak, memory traffic over the kernel's working set, and the
/// serial-sum latency. Each probe is the fastest of `n` timings.
struct Floor {
    arithmetic_ns: f64,
    memory_ns: f64,
    serial_ns: f64,
    working_set_kib: f64,
}

impl Floor {
    fn probe(modes: usize, n: usize) -> Self {
        let best = |f: &mut dyn FnMut() -> f64| -> f64 {
            (0..n.max(3))
                .map(|_| {
                    let t0 = Instant::now();
                    std::hint::black_box(f());
                    t0.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let iters = 2_000_000;
        let per_mul = best(&mut || floor::arithmetic_probe(iters))
            / (iters * floor::ARITHMETIC_PROBE_MULTIPLIES) as f64;
        let adds = 8_000_000;
        let per_add = best(&mut || floor::add_latency_probe(adds)) / adds as f64;
        let blocks = modes.div_ceil(4);
        let ro = vec![1.0f64; 48 * blocks];
        let mut rw = vec![0.0f64; 12 * blocks];
        let passes = 2000;
        let per_mode = best(&mut || {
            let mut c = 0.0;
            for _ in 0..passes {
                c += floor::stream_probe(&ro, &mut rw);
            }
            c
        }) / (passes * 4 * blocks) as f64;
        let bytes = floor::FRICTIONLESS.bytes_read as usize * modes;
        Floor {
            arithmetic_ns: per_mul * 1e9,
            memory_ns: per_mode * 1e9,
            serial_ns: per_add * 1e9,
            working_set_kib: bytes as f64 / 1024.0,
        }
    }

    /// The floor of a mode-step of cost `c`, ns.
    fn of(&self, c: &floor::ModeStepCost) -> f64 {
        (c.multiplies as f64 * self.arithmetic_ns)
            .max(self.memory_ns)
            .max(c.serial_adds as f64 * self.serial_ns)
    }
}

/// Runs the benchmarks and prints a table.
pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    let n = args.repeat.max(1);
    let base = scenario(&[])?;
    // Modes.
    let mut t_modes = Vec::new();
    let mut cat = None;
    for _ in 0..n {
        let t0 = Instant::now();
        cat = Some(pcs_sim::build::catenary(&base)?);
        t_modes.push(t0.elapsed().as_secs_f64());
    }
    let cat = cat.expect("at least one build");
    let modes = cat.modes();
    let mb = scenario(&[("pantograph.preset", "multibody")])?;
    let pid = scenario(&[
        ("pantograph.preset", "multibody"),
        ("control.controller", "pid"),
        ("control.gain_scale", "0.1"),
    ])?;
    let dmcf = scenario(&[
        ("pantograph.preset", "multibody"),
        ("control.controller", "dmc-fuzzy-pid"),
        ("control.gain_scale", "0.1"),
    ])?;
    let damped = scenario(&[("contact.damping_n_s_per_m", "50")])?;
    let plant = pcs_sim::build::plant(&dmcf, cat.clone())?;
    let mut t_idents = Vec::new();
    let mut model = None;
    for _ in 0..n {
        let t0 = Instant::now();
        model = Some(pcs_sim::identify::step_response(&dmcf, &plant)?);
        t_idents.push(t0.elapsed().as_secs_f64());
    }
    let model = model.expect("at least one identification");
    let t_ident = median(t_idents);
    // The same on a one-thread pool: what the threads save.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| CliError::Input(e.to_string()))?;
    let mut t_idents1 = Vec::new();
    for _ in 0..n {
        let t0 = Instant::now();
        let m1 = one.install(|| pcs_sim::identify::step_response(&dmcf, &plant))?;
        t_idents1.push(t0.elapsed().as_secs_f64());
        std::hint::black_box(m1.mean[m1.mean.len() - 1]);
    }
    let t_ident1 = median(t_idents1);
    // The four configurations are run round-robin, so that a burst of load on this shared
    // machine hits all of them alike and the ratios stay meaningful.
    let configs: [(&Scenario, Option<&pcs_sim::identify::StepResponse>); 5] = [
        (&base, None),
        (&mb, None),
        (&pid, None),
        (&dmcf, Some(&model)),
        (&damped, None),
    ];
    let mut walls = vec![Vec::new(); configs.len()];
    let (mut steps, mut sim) = (0, 0.0);
    for _ in 0..n {
        for (i, (s, m)) in configs.iter().enumerate() {
            let r = run_on_with_model(s, cat.clone(), Recording::Minimal, *m)?;
            walls[i].push(r.wall_s);
            if i == 0 {
                steps = r.steps;
                sim = r.simulated_s;
            }
        }
    }
    // Whole runs as `pcsim run` does them (`pcs_sim::run::run` with the full trace: modes, the
    // DMC identification where the controller needs it, the time loop; file output excluded),
    // the configurations alternated for the same reason. The third is DMC-Fuzzy-PID with its
    // model read from a file (`control.dmc.step_response_csv`, the step_response.csv a DMC run
    // writes): modes, reading and checking the file, time loop.
    let model_file = std::env::temp_dir().join(format!(
        "pcsim-bench-step-response-{}.csv",
        std::process::id()
    ));
    std::fs::write(&model_file, model.to_csv())?;
    let model_path = model_file.to_string_lossy().into_owned();
    let dmcf_file = scenario(&[
        ("pantograph.preset", "multibody"),
        ("control.controller", "dmc-fuzzy-pid"),
        ("control.gain_scale", "0.1"),
        ("control.dmc.step_response_csv", &model_path),
    ])?;
    let mut whole = [Vec::new(), Vec::new(), Vec::new()];
    let mut sigma = [0.0f64; 3];
    let timed = (|| -> Result<(), CliError> {
        for _ in 0..n {
            for (i, s) in [&mb, &dmcf, &dmcf_file].into_iter().enumerate() {
                let t0 = Instant::now();
                let r = pcs_sim::run::run(s, Recording::Full)?;
                whole[i].push(t0.elapsed().as_secs_f64());
                sigma[i] = std::hint::black_box(r.stats.std_n);
            }
        }
        Ok(())
    })();
    let _ = std::fs::remove_file(&model_file);
    timed?;
    let [whole_mb, whole_dmcf, whole_file] = whole;
    let (whole_mb, whole_dmcf, whole_file) =
        (median(whole_mb), median(whole_dmcf), median(whole_file));
    let mut med = walls.into_iter().map(median);
    let (w_lumped, w_mb, w_pid, w_dmcf, w_damped) = (
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
    );
    // The modal kernel alone, both paths interleaved, and the floor probes.
    let (mut k_plain, mut k_rate) = (Vec::new(), Vec::new());
    let kernel_steps = steps as usize;
    for _ in 0..n {
        k_plain.push(kernel_alone(&cat, &base, false, kernel_steps).0);
        k_rate.push(kernel_alone(&cat, &base, true, kernel_steps).0);
    }
    let floor = Floor::probe(modes, n);
    // Controller updates.
    let ts = base.sample_time_s();
    let per_update = |c: &mut dyn Controller| -> f64 {
        let k = 20_000;
        let t0 = Instant::now();
        let mut acc = 0.0;
        for i in 0..k {
            let e = 20.0 * (i as f64 * 0.013).sin();
            acc += c.step(&ControlInput {
                error_n: e,
                time_s: i as f64 * ts,
                position_m: 0.0,
            });
        }
        std::hint::black_box(acc);
        t0.elapsed().as_secs_f64() / k as f64
    };
    let mut full = pcs_control::fuzzy::FuzzyPid::try_new(FuzzyPidConfig::improved(), ts)
        .map_err(|e| CliError::Input(e.to_string()))?;
    let mut cfg = FuzzyPidConfig::improved();
    cfg.use_query_table = true;
    let mut table = pcs_control::fuzzy::FuzzyPid::try_new(cfg, ts)
        .map_err(|e| CliError::Input(e.to_string()))?;
    let u_full = median((0..n).map(|_| per_update(&mut full)).collect());
    let u_table = median((0..n).map(|_| per_update(&mut table)).collect());
    let mut dmc_ctrl = pcs_sim::build::controller(&dmcf, Some(&model.mean))?;
    let u_dmcf = median((0..n).map(|_| per_update(dmc_ctrl.as_mut())).collect());
    let _ = run_on(&base, cat.clone(), Recording::Minimal)?; // warm path check

    println!(
        "pcsim bench (median of {n}, configurations interleaved; time loop on one thread, mode build and identification on {} threads)",
        rayon::current_num_threads()
    );
    println!("  default scenario: {modes} modes, {steps} steps, {sim:.2} s simulated");
    println!("  {:<52}{:>12}", "measurement", "value");
    let row = |name: &str, v: String| println!("  {name:<52}{v:>12}");
    row(
        "mode build (eigen-solver + static correction), s",
        format!("{:.3}", median(t_modes)),
    );
    row("time loop, lumped dsa250, s", format!("{w_lumped:.4}"));
    row(
        "  steps per second",
        format!("{:.0}", steps as f64 / w_lumped),
    );
    row(
        "  ns per step per mode",
        format!("{:.2}", w_lumped / steps as f64 / modes as f64 * 1e9),
    );
    row(
        "  real-time factor (simulated / wall)",
        format!("{:.0}", sim / w_lumped),
    );
    row("time loop, multibody, s", format!("{w_mb:.4}"));
    row("  multibody / lumped", format!("{:.2}", w_mb / w_lumped));
    row("time loop, multibody + PID, s", format!("{w_pid:.4}"));
    row(
        "time loop, multibody + DMC-Fuzzy-PID (model given), s",
        format!("{w_dmcf:.4}"),
    );
    row(
        "  DMC-Fuzzy-PID / uncontrolled multibody",
        format!("{:.2}", w_dmcf / w_mb),
    );
    row(
        "DMC step-response identification, s",
        format!("{t_ident:.3}"),
    );
    row("  the same on one thread, s", format!("{t_ident1:.3}"));
    // A `pcsim run` with a DMC controller identifies its model first: the honest whole cost.
    row(
        "  share of a DMC-Fuzzy-PID run (identification + loop)",
        format!("{:.0} %", t_ident / (t_ident + w_dmcf) * 100.0),
    );
    row(
        "whole run (modes + loop), uncontrolled multibody, s",
        format!("{whole_mb:.4}"),
    );
    row(
        "whole run (modes + identification + loop), DMC-F-PID, s",
        format!("{whole_dmcf:.4}"),
    );
    row(
        "  whole DMC-Fuzzy-PID run / whole uncontrolled run",
        format!("{:.2}", whole_dmcf / whole_mb),
    );
    row(
        "whole run (modes + model file + loop), DMC-F-PID, s",
        format!("{whole_file:.4}"),
    );
    row(
        "  whole run, DMC-F-PID with a model file / uncontrolled",
        format!("{:.2}", whole_file / whole_mb),
    );
    row(
        "  σ with the model file = σ identified (bit for bit)",
        (if sigma[2].to_bits() == sigma[1].to_bits() {
            "yes"
        } else {
            "NO"
        })
        .to_string(),
    );
    row(
        "improved fuzzy PID update, full inference, µs",
        format!("{:.3}", u_full * 1e6),
    );
    row("  share of Ts", format!("{:.3} %", u_full / ts * 100.0));
    row(
        "improved fuzzy PID update, query table, µs",
        format!("{:.3}", u_table * 1e6),
    );
    row(
        &format!("DMC-Fuzzy-PID update (N = {}), µs", model.mean.len()),
        format!("{:.3}", u_dmcf * 1e6),
    );
    let per = |wall: f64, steps: usize| wall / steps as f64 / modes as f64 * 1e9;
    let (f_plain, f_rate) = (
        floor.of(&floor::FRICTIONLESS),
        floor.of(&floor::CONTACT_DAMPING),
    );
    println!();
    println!(
        "  per mode-step ({modes} modes; floor of the modal kernel on this machine, see docs/performance.md)"
    );
    println!(
        "  {:<52}{:>10}{:>10}{:>10}",
        "measurement", "ns", "floor ns", "ratio"
    );
    let prow = |name: &str, ns: f64, fl: f64| {
        println!("  {name:<52}{ns:>10.3}{fl:>10.3}{:>10.2}", ns / fl);
    };
    prow(
        "modal kernel alone, frictionless",
        per(median(k_plain), kernel_steps),
        f_plain,
    );
    prow(
        "modal kernel alone, contact damping",
        per(median(k_rate), kernel_steps),
        f_rate,
    );
    let steps = steps as usize;
    prow("time loop, lumped dsa250", per(w_lumped, steps), f_plain);
    prow(
        "time loop, lumped dsa250, contact damping 50 N s/m",
        per(w_damped, steps),
        f_rate,
    );
    prow("time loop, multibody", per(w_mb, steps), f_plain);
    row(
        "  multibody pantograph's own step (multibody − lumped), ns",
        format!("{:.0}", (w_mb - w_lumped) / steps as f64 * 1e9),
    );
    println!("  floor parts (fastest of {n} probes):");
    row(
        "  one multiply in the kernel's mix at peak rate, ns",
        format!("{:.4}", floor.arithmetic_ns),
    );
    row(
        &format!(
            "  memory: {} + {} bytes per mode over {:.1} KiB, ns",
            floor::FRICTIONLESS.bytes_read,
            floor::FRICTIONLESS.bytes_written,
            floor.working_set_kib
        ),
        format!("{:.3}", floor.memory_ns),
    );
    row(
        "  one add latency (serial sums), ns",
        format!("{:.3}", floor.serial_ns),
    );
    Ok(())
}
