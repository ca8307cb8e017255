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

use crate::common::CliError;
use pcs_control::fuzzy::FuzzyPidConfig;
use pcs_control::{ControlInput, Controller};
use pcs_model::catenary::{floor, use_kernel_build, Catenary, KernelBuild};
use pcs_model::plant::Plant;
use pcs_sim::run::{run_on, run_on_with_model, Recording};
use pcs_sim::scenario::Scenario;
use std::time::Instant;

/// Arguments of `pcsim bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct BenchArgs {
    /// Repetitions of each measurement (the median is reported; the fastest in the per
    /// mode-step table).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Only the per mode-step table: the modal kernel, the plant's steps and the floor.
    #[arg(long)]
    pub per_mode_step: bool,
    /// With --per-mode-step: this many catenary modes instead of those below the default
    /// cut-off (the working set, and so the cache level, grows with the modes).
    #[arg(long, requires = "per_mode_step")]
    pub modes: Option<usize>,
    /// Also time the study: `pcsim reproduce --quick` and `pcsim reproduce`, this many runs each
    /// (alternating), each run cold (an empty cache) and then warm (its cache read), each a child
    /// process of this executable writing into a temporary directory; wall and CPU (user +
    /// system) time, median and range. 0: not timed.
    #[arg(long, default_value_t = 3)]
    pub study: usize,
    /// Only the study's table (see --study).
    #[arg(long, conflicts_with = "per_mode_step")]
    pub study_only: bool,
    /// Only the line-length table: the default scenario on lines of these lengths, km (e.g.
    /// `2,20`), as one beam and cut into sections, each run a child process `pcsim run --trace
    /// none` on one core (one thread); mode build, time loop, CPU time and memory, per km: of
    /// the run with the median CPU time of `--repeat` runs of each row, with their CPU range.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["per_mode_step", "study_only"])]
    pub line_km: Option<Vec<f64>>,
    /// With --line-km: lines up to this length are also run as one beam, km (its cost grows
    /// with the square of the length: 1.7 GB and a minute at 10 km).
    #[arg(long, default_value_t = 2.5, requires = "line_km")]
    pub one_beam_max_km: f64,
    /// With --line-km: spans per section of the sectioned runs.
    #[arg(long, default_value_t = 30, requires = "line_km")]
    pub section_spans: u32,
}

/// One run of the line-length table: a child `pcsim run` on one thread; its figures.
struct LineRun {
    modes: u64,
    build_s: f64,
    loop_s: f64,
    wall_s: f64,
    cpu_s: f64,
    max_rss_mb: f64,
    std_n: f64,
}

/// Runs `pcsim run` with `sets` as a child process of this executable on one thread
/// (`RAYON_NUM_THREADS=1`) and reads its summary and its resource use.
fn line_run(sets: &[String]) -> Result<LineRun, CliError> {
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Other(anyhow::anyhow!("the bench's own executable: {e}")))?;
    let dir = std::env::temp_dir().join(format!("pcsim-bench-line-{}", std::process::id()));
    let mut args: Vec<String> = vec!["run".into(), "--trace".into(), "none".into()];
    for kv in sets {
        args.push("--set".into());
        args.push(kv.clone());
    }
    args.push("--out".into());
    args.push(dir.to_string_lossy().into_owned());
    let t0 = Instant::now();
    let child = std::process::Command::new(&exe)
        .args(&args)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .map_err(|e| CliError::Other(anyhow::anyhow!("pcsim run: {e}")))?;
    let (ok, cpu_s, max_rss_mb) = wait_with_usage(child)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let fail = |what: String| {
        let _ = std::fs::remove_dir_all(&dir);
        CliError::Other(anyhow::anyhow!("pcsim {}: {what}", args.join(" ")))
    };
    if !ok {
        return Err(fail("failed while timing the line lengths".into()));
    }
    let text = std::fs::read_to_string(dir.join("summary.json"))
        .map_err(|e| fail(format!("its summary: {e}")))?;
    let _ = std::fs::remove_dir_all(&dir);
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| fail(format!("its summary: {e}")))?;
    let num = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    Ok(LineRun {
        modes: v["modes"].as_u64().unwrap_or(0),
        build_s: num("mode_build_s"),
        loop_s: num("wall_s"),
        wall_s,
        cpu_s,
        max_rss_mb,
        std_n: num("std_n"),
    })
}

/// Waits for `child`; whether it succeeded, its CPU time (user + system, s) and its largest
/// resident set, MB (NaN where not available).
fn wait_with_usage(mut child: std::process::Child) -> Result<(bool, f64, f64), CliError> {
    #[cfg(unix)]
    {
        let pid = child.id() as libc::pid_t;
        let mut status = 0;
        // SAFETY: an all-zero rusage is a valid value, and `u` is writable for the call.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: `pid` is our own child, not yet waited for; `status` and `u` are writable.
        let r = unsafe { libc::wait4(pid, &mut status, 0, &mut u) };
        if r == pid {
            let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            let ok = libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0;
            // ru_maxrss is in kilobytes on Linux.
            return Ok((
                ok,
                tv(u.ru_utime) + tv(u.ru_stime),
                u.ru_maxrss as f64 / 1024.0,
            ));
        }
    }
    let st = child
        .wait()
        .map_err(|e| CliError::Other(anyhow::anyhow!("pcsim run: {e}")))?;
    Ok((st.success(), f64::NAN, f64::NAN))
}

/// The line-length table (`--line-km`): the default scenario on lines of `kms` km (spans of
/// the default 8.5 m), statistics from span 40 to 8 spans before the end, as one beam (up to
/// `one_beam_max_km`) and in sections of `section_spans` spans; `repeat` child runs per row, the
/// one of median CPU time shown, with the range of their CPU times.
fn line_lengths(
    kms: &[f64],
    one_beam_max_km: f64,
    section_spans: u32,
    repeat: usize,
) -> Result<(), CliError> {
    let span_m = scenario(&[])?.catenary_values().properties.span_m;
    println!(
        "pcsim bench --line-km: `pcsim run --trace none --set catenary.spans=N \
         --set stats.skip_start_spans=40 --set stats.skip_end_spans=8` [--set \
         catenary.section_spans={section_spans}], one thread, a child process each; per row \
         the run of median CPU time of {repeat}, and the CPU range"
    );
    println!(
        "{:>7} {:>6} {:>12} {:>6} {:>9} {:>9} {:>8} {:>8} {:>13} {:>8} {:>9} {:>9}",
        "line km",
        "spans",
        "model",
        "modes",
        "build s",
        "loop s",
        "wall s",
        "CPU s",
        "CPU range s",
        "RSS MB",
        "CPU s/km",
        "σ N"
    );
    for &km in kms {
        if !(km.is_finite() && km > 0.0) {
            return Err(CliError::Input(format!(
                "--line-km: {km} is not a line length in km (a positive number)"
            )));
        }
        let spans = ((km * 1000.0 / span_m).round() as u32).max(60);
        let len_km = spans as f64 * span_m / 1000.0;
        let mut base = vec![
            format!("catenary.spans={spans}"),
            "stats.skip_start_spans=40".to_string(),
            "stats.skip_end_spans=8".to_string(),
        ];
        let mut rows = Vec::new();
        if km <= one_beam_max_km {
            rows.push(("one beam".to_string(), base.clone()));
        }
        base.push(format!("catenary.section_spans={section_spans}"));
        rows.push((format!("sections {section_spans}"), base));
        for (name, sets) in rows {
            // A line too short for the window is a row that says so.
            let pairs: Vec<(&str, &str)> =
                sets.iter().filter_map(|kv| kv.split_once('=')).collect();
            if let Err(e) = scenario(&pairs) {
                println!("{len_km:>7.2} {spans:>6} {name:>12}   not run: {e}");
                continue;
            }
            let mut runs = (0..repeat.max(1))
                .map(|_| line_run(&sets))
                .collect::<Result<Vec<_>, _>>()?;
            runs.sort_by(|a, b| a.cpu_s.total_cmp(&b.cpu_s));
            let range = format!("{:.3}–{:.3}", runs[0].cpu_s, runs[runs.len() - 1].cpu_s);
            let r = &runs[runs.len() / 2];
            println!(
                "{:>7.2} {:>6} {:>12} {:>6} {:>9.3} {:>9.3} {:>8.3} {:>8.3} {:>13} {:>8.0} {:>9.4} {:>9.4}",
                len_km,
                spans,
                name,
                r.modes,
                r.build_s,
                r.loop_s,
                r.wall_s,
                r.cpu_s,
                range,
                r.max_rss_mb,
                r.cpu_s / len_km,
                r.std_n
            );
        }
    }
    Ok(())
}

/// CPU time (user + system) of the waited-for child processes so far, s; `None` where not
/// available.
fn children_cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        // SAFETY: an all-zero rusage is a valid value, and `u` is writable for the call.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: `u` is a valid, writable rusage for the duration of the call.
        if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) } == 0 {
            let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            return Some(tv(u.ru_utime) + tv(u.ru_stime));
        }
    }
    None
}

/// The study's time: `runs` rounds of `pcsim reproduce --quick` and `pcsim reproduce`, each
/// command twice in a round: cold (an empty cache directory of its own: the plant identified
/// and the maps learned) and then warm (the same directory: both read from the cache of the
/// cold run), each a child process of this executable (rounds alternate the commands, so that a
/// change of the machine's load hits all four); prints wall and CPU time, median and range.
fn study_times(runs: usize) -> Result<(), CliError> {
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Other(anyhow::anyhow!("the bench's own executable: {e}")))?;
    let dir = std::env::temp_dir().join(format!("pcsim-bench-study-{}", std::process::id()));
    let out = dir.join("out").to_string_lossy().into_owned();
    let commands: [(&str, &[&str]); 2] = [
        (
            "reproduce --quick",
            &["reproduce", "--quick", "--out", &out],
        ),
        ("reproduce", &["reproduce", "--out", &out]),
    ];
    let names: Vec<String> = commands
        .iter()
        .flat_map(|(n, _)| [format!("pcsim {n}, cold"), format!("pcsim {n}, warm")])
        .collect();
    let mut times: Vec<(Vec<f64>, Vec<f64>)> = vec![(Vec::new(), Vec::new()); names.len()];
    for round in 0..runs {
        for (k, (name, args)) in commands.iter().enumerate() {
            let cache = dir.join(format!("cache-{round}-{k}"));
            for (w, temp) in ["cold", "warm"].iter().enumerate() {
                let c0 = children_cpu_s();
                let t0 = Instant::now();
                let status = std::process::Command::new(&exe)
                    .args(*args)
                    .env_remove("PCSIM_CACHE")
                    .env("PCSIM_CACHE_DIR", &cache)
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::null())
                    .status()
                    .map_err(|e| CliError::Other(anyhow::anyhow!("pcsim {name}: {e}")))?;
                let wall = t0.elapsed().as_secs_f64();
                if !status.success() {
                    let _ = std::fs::remove_dir_all(&dir);
                    return Err(CliError::Other(anyhow::anyhow!(
                        "pcsim {name} ({temp}) failed ({status}) while timing the study"
                    )));
                }
                times[2 * k + w].0.push(wall);
                if let (Some(a), Some(b)) = (c0, children_cpu_s()) {
                    times[2 * k + w].1.push(b - a);
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let range = |v: &[f64]| {
        if v.is_empty() {
            return "n/a".to_string();
        }
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        format!("{:.2} ({:.2}–{:.2})", median(v.to_vec()), lo, hi)
    };
    println!(
        "\nthe study, {runs} runs each (alternating), child processes on this machine: median (range); cold: an empty cache (the plant identified, the maps learned), warm: the cache of the cold run read"
    );
    println!(
        "{:<34} {:>22} {:>22}",
        "command", "wall, s", "CPU (user + sys), s"
    );
    for (name, (wall, cpu)) in names.iter().zip(&times) {
        println!("{:<34} {:>22} {:>22}", name, range(wall), range(cpu));
    }
    Ok(())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).expect("finite timings"));
    v[v.len() / 2]
}

fn scenario(pairs: &[(&str, &str)]) -> Result<Scenario, CliError> {
    Scenario::from_toml_with_overrides(None, pairs).map_err(|e| CliError::Input(e.to_string()))
}

/// CPU time of this thread, s (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`), so that time the
/// thread spends preempted on a shared machine is not counted; `None` where not available.
fn thread_cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut t = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `t` is a valid, writable timespec for the duration of the call.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0 {
            return Some(t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9);
        }
    }
    None
}

/// Runs `f` and returns its thread CPU time (wall time where CPU time is not available), s.
fn cpu_timed<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let (c0, t0) = (thread_cpu_s(), Instant::now());
    let out = f();
    let wall = t0.elapsed().as_secs_f64();
    match (c0, thread_cpu_s()) {
        (Some(a), Some(b)) => (b - a, out),
        _ => (wall, out),
    }
}

/// The catenary's modal kernel alone (no pantograph): `steps` steps over the line at the
/// scenario's speed and step, the force a smooth function of time; returns the thread CPU time.
fn kernel_alone(cat: &Catenary, s: &Scenario, with_rate: bool, steps: u64) -> f64 {
    let (dt, speed) = (s.dt_s(), s.speed_m_per_s());
    let integ = cat.integrator(dt);
    let x0 = 0.25 * cat.length_m();
    let mut st = cat.state_under_static_force(x0, 100.0);
    let (t, acc) = cpu_timed(|| {
        let mut acc = 0.0;
        for k in 1..=steps {
            let x = x0 + speed * dt * k as f64;
            let wire = integ.predict(cat, &mut st, x, speed, with_rate);
            let f = 100.0 + 10.0 * (k as f64 * 0.01).sin() + 1e3 * wire.height0.clamp(-0.01, 0.01);
            integ.commit(&mut st, f);
            acc += wire.height_per_n + wire.rate_per_n;
        }
        acc
    });
    std::hint::black_box(acc);
    t
}

/// The plant's steps alone (catenary, contact, pantograph; no controller, no recording) over
/// `steps` steps from the static state: the model part of a run's time loop. Thread CPU time, s.
fn plant_steps(plant: &Plant, steps: u64) -> Result<f64, CliError> {
    let mut st = plant
        .initial_state()
        .map_err(|e| CliError::Input(e.to_string()))?;
    let (t, r) = cpu_timed(|| -> Result<(), pcs_model::ModelError> {
        for _ in 0..steps {
            plant.step(&mut st, 0.0)?;
        }
        Ok(())
    });
    r.map_err(|e| CliError::Input(e.to_string()))?;
    std::hint::black_box(st.force_n);
    Ok(t)
}

/// The floor parts probed on this machine (fastest of the repeats), ns: one multiply in the
/// kernel's mix of multiplies and adds at peak rate, one mode's memory traffic over the
/// kernel's working set (each the fastest over the vector widths the CPU has), and the
/// latencies `[add, div, sqrt, sin_cos]`.
struct Floor {
    multiply_ns: f64,
    memory_ns: f64,
    /// Per vector width (`f64` lanes): `(lanes, multiply ns, memory ns)`.
    widths: Vec<(usize, f64, f64)>,
    latency_ns: [f64; 4],
    working_set_kib: f64,
}

impl Floor {
    fn probe(modes: usize, n: usize) -> Self {
        let best = |f: &mut dyn FnMut() -> f64| -> f64 {
            (0..n.max(3))
                .map(|_| cpu_timed(|| std::hint::black_box(f())).0)
                .fold(f64::INFINITY, f64::min)
        };
        let iters = 2_000_000;
        let mut stream = floor::StreamProbe::new(modes);
        let passes = 2000;
        let widths: Vec<(usize, f64, f64)> = floor::probe_widths()
            .into_iter()
            .map(|w| {
                let multiply = best(&mut || floor::arithmetic_probe(w, iters).unwrap_or(0.0))
                    / (iters * floor::arithmetic_probe_multiplies(w)) as f64;
                let per_mode = best(&mut || {
                    let mut c = 0.0;
                    for _ in 0..passes {
                        c += stream.run(w).unwrap_or(0.0);
                    }
                    c
                }) / (passes * stream.modes()) as f64;
                (w, multiply * 1e9, per_mode * 1e9)
            })
            .collect();
        let chain = 2_000_000;
        let mut lat = [0.0; 4];
        for (l, op) in lat.iter_mut().zip([
            floor::LatencyOp::Add,
            floor::LatencyOp::Div,
            floor::LatencyOp::Sqrt,
            floor::LatencyOp::SinCos,
        ]) {
            *l = best(&mut || floor::latency_probe(op, chain)) / chain as f64 * 1e9;
        }
        lat[3] = (lat[3] - lat[0]).max(0.0); // the probe's sin_cos chain has one add per link
                                             // The written state is part of what is read: the working set is the bytes read.
        let bytes = floor::FRICTIONLESS.bytes_read as usize * modes;
        let min =
            |f: fn(&(usize, f64, f64)) -> f64| widths.iter().map(f).fold(f64::INFINITY, f64::min);
        Floor {
            multiply_ns: min(|w| w.1),
            memory_ns: min(|w| w.2),
            widths,
            latency_ns: lat,
            working_set_kib: bytes as f64 / 1024.0,
        }
    }

    /// The floor of a mode-step of cost `c`, ns: the largest of its multiplies at peak rate,
    /// its memory traffic and its serial adds.
    fn of(&self, c: &floor::ModeStepCost) -> f64 {
        (c.multiplies as f64 * self.multiply_ns)
            .max(self.memory_ns)
            .max(c.serial_adds as f64 * self.latency_ns[0])
    }

    /// The multibody pantograph's step chain, ns.
    fn multibody_step_ns(&self) -> f64 {
        floor::chain_ns(&floor::MULTIBODY_CHAIN, self.latency_ns)
    }
}

/// The per mode-step table: the modal kernel alone (both contact paths) and the plant's steps
/// (lumped, lumped with contact damping, multibody) in thread CPU time, interleaved, beside the
/// floor probed in the same process; `run_walls` adds the fastest wall times of whole runs'
/// time loops (lumped, damped, multibody). `extra` are scenario overrides for every plant (they
/// must match how `cat` was built).
fn per_mode_step(
    n: usize,
    cat: &std::sync::Arc<Catenary>,
    extra: &[(&str, &str)],
    run_walls: Option<[f64; 3]>,
) -> Result<(), CliError> {
    let with = |pairs: &[(&str, &str)]| -> Result<Scenario, CliError> {
        scenario(&[extra, pairs].concat())
    };
    let base = with(&[])?;
    let damped = with(&[("contact.damping_n_s_per_m", "50")])?;
    let mb = with(&[("pantograph.preset", "multibody")])?;
    let modes = cat.modes();
    let probe = pcs_sim::build::plant(&base, cat.clone())?;
    let steps = probe.steps_until(cat.length_m() - 1e-9);
    // Per mode-step, in thread CPU time: the modal kernel alone (both paths) and the plant's
    // steps alone (lumped, lumped with contact damping, multibody), interleaved; then the floor
    // probes.
    let plants = [
        pcs_sim::build::plant(&base, cat.clone())?,
        pcs_sim::build::plant(&damped, cat.clone())?,
        pcs_sim::build::plant(&mb, cat.clone())?,
    ];
    let mut cpu = vec![Vec::new(); 5];
    // The modal kernel alone with each build of the pass this CPU runs (the same bits; the
    // rows above use the widest, the default).
    let builds = KernelBuild::available();
    let mut by_build = vec![[Vec::new(), Vec::new()]; builds.len()];
    for _ in 0..n {
        cpu[0].push(kernel_alone(cat, &base, false, steps));
        cpu[1].push(kernel_alone(cat, &base, true, steps));
        for (i, p) in plants.iter().enumerate() {
            cpu[2 + i].push(plant_steps(p, steps)?);
        }
        for (&b, t) in builds.iter().zip(by_build.iter_mut()) {
            use_kernel_build(Some(b)).map_err(|e| CliError::Input(e.to_string()))?;
            t[0].push(kernel_alone(cat, &base, false, steps));
            t[1].push(kernel_alone(cat, &base, true, steps));
        }
        use_kernel_build(None).map_err(|e| CliError::Input(e.to_string()))?;
    }
    let floor = Floor::probe(modes, n);
    let fastest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let row = |name: &str, v: String| println!("  {name:<52}{v:>12}");
    let per = |t: f64| t / steps as f64 / modes as f64 * 1e9;
    let (f_plain, f_rate) = (
        floor.of(&floor::FRICTIONLESS),
        floor.of(&floor::CONTACT_DAMPING),
    );
    let f_mb = f_plain + floor.multibody_step_ns() / modes as f64;
    println!();
    println!(
        "  per mode-step ({modes} modes), fastest of {n}: thread CPU time, or wall time for a run's whole time loop"
    );
    println!(
        "  {:<52}{:>10}{:>10}{:>8}",
        "measurement", "ns", "floor ns", "ratio"
    );
    let prow = |name: &str, ns: f64, fl: f64| {
        println!("  {name:<52}{ns:>10.3}{fl:>10.3}{:>8.2}", ns / fl);
    };
    prow(
        "modal kernel alone, frictionless",
        per(fastest(&cpu[0])),
        f_plain,
    );
    prow(
        "modal kernel alone, contact damping",
        per(fastest(&cpu[1])),
        f_rate,
    );
    prow("plant steps, lumped dsa250", per(fastest(&cpu[2])), f_plain);
    prow(
        "plant steps, lumped, contact damping 50 N s/m",
        per(fastest(&cpu[3])),
        f_rate,
    );
    prow("plant steps, multibody", per(fastest(&cpu[4])), f_mb);
    for (&b, t) in builds.iter().zip(&by_build) {
        let name = format!("modal kernel alone, {} build", b.name());
        prow(
            &format!("{name}, frictionless"),
            per(fastest(&t[0])),
            f_plain,
        );
        prow(&format!("{name}, damping"), per(fastest(&t[1])), f_rate);
    }
    if let Some(w) = run_walls {
        prow(
            "time loop of a run, lumped dsa250 (wall)",
            per(w[0]),
            f_plain,
        );
        prow(
            "time loop of a run, lumped, contact damping (wall)",
            per(w[1]),
            f_rate,
        );
        prow("time loop of a run, multibody (wall)", per(w[2]), f_mb);
    }
    row(
        "  multibody pantograph's own step (multibody − lumped), ns",
        format!(
            "{:.0}",
            (fastest(&cpu[4]) - fastest(&cpu[2])) / steps as f64 * 1e9
        ),
    );
    println!("  floor parts (fastest of {n} probes, thread CPU time; docs/performance.md):");
    row(
        "  one multiply at peak rate in the kernel's mix, ns",
        format!("{:.4}", floor.multiply_ns),
    );
    row(
        &format!(
            "  memory: {} B read + {} B written per mode, {:.1} KiB",
            floor::FRICTIONLESS.bytes_read,
            floor::FRICTIONLESS.bytes_written,
            floor.working_set_kib
        ),
        format!("{:.3}", floor.memory_ns),
    );
    for &(w, mul, mem) in &floor.widths {
        row(
            &format!(
                "    {:>3}-bit vectors: multiply / memory per mode, ns",
                64 * w
            ),
            format!("{mul:.4}/{mem:.3}"),
        );
    }
    let [add, div, sqrt, sc] = floor.latency_ns;
    row(
        "  latency add / div / sqrt / sin_cos, ns",
        format!("{add:.2}/{div:.2}/{sqrt:.2}/{sc:.1}"),
    );
    row(
        "  multibody step chain (latency floor), ns",
        format!("{:.0}", floor.multibody_step_ns()),
    );
    Ok(())
}

/// Runs the benchmarks and prints a table.
pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    let n = args.repeat.max(1);
    let base = scenario(&[])?;
    if args.study_only {
        return study_times(args.study.max(1));
    }
    if let Some(kms) = &args.line_km {
        return line_lengths(kms, args.one_beam_max_km, args.section_spans, n);
    }
    if args.per_mode_step {
        let modes = args.modes.map(|m| m.to_string());
        let extra: Vec<(&str, &str)> = modes
            .as_deref()
            .map(|m| ("solver.modes", m))
            .into_iter()
            .collect();
        let cat = pcs_sim::build::catenary(&scenario(&extra)?)?;
        println!("pcsim bench --per-mode-step (time loop on one thread)");
        return per_mode_step(n, &cat, &extra, None);
    }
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
    let walls_all = walls.clone();
    let mut med = walls.into_iter().map(median);
    let (w_lumped, w_mb, w_pid, w_dmcf, w_damped) = (
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
        med.next().unwrap_or(f64::NAN),
    );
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
    row(
        "time loop, lumped, contact damping 50 N s/m, s",
        format!("{w_damped:.4}"),
    );
    row(
        "  damped / frictionless",
        format!("{:.2}", w_damped / w_lumped),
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
    let fastest = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let run_walls = [0usize, 4, 1].map(|i| fastest(&walls_all[i]));
    per_mode_step(n, &cat, &[], Some(run_walls))?;
    if args.study > 0 {
        study_times(args.study)?;
    }
    Ok(())
}
