//! `pcsim reproduce`: the paper's whole study in one command.
//!
//! Runs [`pcs_sim::study`] on the paper's plant (or the plant of `--scenario FILE` and
//! `--set KEY=VALUE`), then writes under `--out DIR`:
//! `figures/fig01.svg … fig15.svg`, `figures/figS1.svg` (identified DMC step responses),
//! `figures/figS2.svg` (sensitivity |S(jω)|, when a claim fails), `tables/table1…4.{csv,md}`,
//! `results.csv`, `claims.json`, `report.html` and `report.md`. With `--readme PATH` it rewrites
//! the block between `<!-- headline:start -->` and `<!-- headline:end -->` of that file and
//! writes the headline figure (Fig. 8) to `docs/figures/headline.svg` next to it. The file
//! formats and the claim criteria are in `docs/reproduce.md`.

use crate::common::{verdict_counts, CliError};
use crate::figures::study::label;
use crate::io::{self, OutputDir};
use crate::report::{Block, Report, Table};
use anyhow::Context;
use pcs_control::fuzzy::{format_rule_table, RuleBase};
use pcs_sim::grid::Grid;
use pcs_sim::run::{self, Models, Recording};
use pcs_sim::scenario::{ActsOn, ControllerKind, PantographPreset, Scenario};
use pcs_sim::study::{
    self, CaseResult, Claim, DelayMode, Sigma, Study, StudyGrid, HEADLINE_DELAY_MS,
};
use pcs_sim::tuning;
use pcs_sim::verdict::Verdict;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Start marker of the README headline block.
pub const HEADLINE_START: &str = "<!-- headline:start -->";
/// End marker of the README headline block.
pub const HEADLINE_END: &str = "<!-- headline:end -->";

/// Options of `pcsim reproduce`.
#[derive(Debug, Clone, clap::Args)]
pub struct ReproduceArgs {
    /// Output directory.
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Quicker: the repetitive controller on 0, 10, 20, 30 ms only (the paper's controllers,
    /// and so the claims, still on the full grid).
    #[arg(long)]
    pub quick: bool,
    /// The studied plant (`--scenario`, `--set`).
    #[command(flatten)]
    pub study: StudyScenarioArgs,
    /// Worker threads (results are identical whatever the number).
    #[arg(long, default_value_t = default_jobs())]
    pub jobs: usize,
    /// Rewrite the headline block of this Markdown file (e.g. README.md) and write the headline
    /// figure to docs/figures/headline.svg next to it.
    #[arg(long)]
    pub readme: Option<PathBuf>,
    /// The formats of the results table (`--format`).
    #[command(flatten)]
    pub format: crate::commands::sweep::ResultsFormatArgs,
    /// Identify the plant, learn the trip learner's maps and compute the catenary modes anew
    /// instead of reading them from the cache of earlier runs (the results are the same to the
    /// bit either way; the cache is then neither read nor written). `PCSIM_CACHE=off` does the same; `PCSIM_CACHE_DIR` moves
    /// the cache (default: the platform's cache directory, `~/.cache/pcsim` on Linux).
    #[arg(long)]
    pub no_cache: bool,
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The controlled columns of the tables and findings: the paper's four, then the repetitive
/// controller (beyond the paper; not used by any claim).
const CONTROLLED: [ControllerKind; 5] = [
    ControllerKind::Pid,
    ControllerKind::FuzzyPid,
    ControllerKind::ImprovedFuzzyPid,
    ControllerKind::DmcFuzzyPid,
    ControllerKind::Repetitive,
];

fn fmt3(v: f64) -> String {
    format!("{v:.3}")
}

/// A σ cell: the value of an `ok` run, the verdict of any other, `not run` for a point outside
/// the grid.
fn sigma_cell(s: Sigma) -> String {
    match s {
        Sigma::Value(v) => fmt3(v),
        Sigma::NotOk(v) => v.name().into(),
        Sigma::Missing => "not run".into(),
    }
}

fn change_cell(st: &Study, s: Sigma) -> String {
    match s {
        Sigma::Value(v) => {
            let c = st.change_pct(v);
            if c.is_finite() {
                format!("{c:+.2}")
            } else {
                "–".into()
            }
        }
        Sigma::NotOk(v) => v.name().into(),
        Sigma::Missing => "not run".into(),
    }
}

/// The plant a study runs on (`pcsim reproduce`, `pcsim readings`): a scenario file with
/// overrides, or the paper's plant.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct StudyScenarioArgs {
    /// Scenario file (TOML) of the plant to study; absent: the paper's plant (the default
    /// scenario with the multibody pantograph). What the study varies is set per run: the
    /// controller and the delays (with `pcsim readings` also the pantograph, where the control
    /// acts, the gain factor, the delay-line start and the window).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Override a key of the studied scenario, e.g. `--set train.speed_kmh=250` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl StudyScenarioArgs {
    /// The studied scenario ([`study_base`]).
    pub fn load(&self) -> Result<Scenario, CliError> {
        study_base(self.scenario.as_deref(), &self.set)
    }

    /// The options as a command line gives them, each after a space (` --scenario FILE`, then
    /// ` --set KEY=VALUE` for each override), for the rerun command of a report.
    pub fn command_line(&self) -> String {
        let mut c = String::new();
        if let Some(p) = &self.scenario {
            c.push_str(&format!(" --scenario {}", p.display()));
        }
        for a in &self.set {
            c.push_str(&format!(" --set {a}"));
        }
        c
    }
}

/// The studied scenario: `--scenario FILE` (or the paper's plant: the default scenario with
/// `pantograph.preset = multibody`) with the `--set` overrides, validated.
pub fn study_base(scenario: Option<&Path>, set: &[String]) -> Result<Scenario, CliError> {
    let mut pairs: Vec<(String, String)> = Vec::new();
    if scenario.is_none() {
        pairs.push(("pantograph.preset".into(), "multibody".into()));
    }
    for a in set {
        pairs.push(pcs_sim::scenario::parse_set(a).map_err(|e| CliError::Input(e.to_string()))?);
    }
    Scenario::load_with_overrides(scenario, &pairs).map_err(|e| CliError::Input(e.to_string()))
}

/// Why DMC-Fuzzy-PID and the improved fuzzy PID give the same run without delay, when they do
/// (bit for bit); `None` when they differ.
fn dmc_equals_improved_note(st: &Study) -> Option<String> {
    let a = st.get(ControllerKind::ImprovedFuzzyPid, DelayMode::None, 0.0)?;
    let b = st.get(ControllerKind::DmcFuzzyPid, DelayMode::None, 0.0)?;
    let same = a.verdict == b.verdict
        && a.std_n.to_bits() == b.std_n.to_bits()
        && a.mean_n.to_bits() == b.mean_n.to_bits();
    (same && st.base.control.dmc.wiring == pcs_sim::scenario::DmcFuzzyWiring::PredictedError).then(|| {
        "DMC-Fuzzy-PID equals the improved fuzzy PID without delay, to every digit, and this is expected: in the default wiring (control.dmc.wiring = \"predicted-error\") the fuzzy PID acts on the DMC prediction of the error d = τ/Ts samples ahead, and with no delay (d = 0) that prediction is the DMC's corrected present output, which its feedback correction (h₁ = 1) sets to the measured error itself. The fuzzy PID then sees the same error sequence as the improved fuzzy PID alone and the DMC part changes nothing; with a delay the prediction differs from the measurement and the two controllers part.".to_string()
    })
}

/// Splits `text` at the headline markers: (before, after), the markers excluded.
pub fn split_headline(text: &str) -> Option<(&str, &str)> {
    let i = text.find(HEADLINE_START)?;
    let j = text[i..].find(HEADLINE_END)? + i;
    Some((&text[..i], &text[j + HEADLINE_END.len()..]))
}

/// Runs the study and writes every output (see the module docs).
pub fn reproduce(args: &ReproduceArgs) -> Result<(), CliError> {
    let t0 = Instant::now();
    let formats = args.format.formats()?;
    let readme_text = match &args.readme {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| CliError::Input(format!("--readme {}: {e}", p.display())))?;
            if split_headline(&text).is_none() {
                return Err(CliError::Input(format!(
                    "--readme {}: the file has no `{HEADLINE_START}` … `{HEADLINE_END}` block to rewrite; add the two lines where the headline table should go",
                    p.display()
                )));
            }
            Some(text)
        }
        None => None,
    };
    let base = args.study.load()?;
    let grid = if args.quick {
        StudyGrid::quick()
    } else {
        StudyGrid::full()
    };
    let tty = std::io::stderr().is_terminal();
    let progress = move |done: usize, total: usize| {
        if tty {
            let w = 30;
            let filled = done * w / total.max(1);
            let mut e = std::io::stderr().lock();
            let _ = write!(
                e,
                "\rreproduce [{}{}] {done}/{total} runs",
                "#".repeat(filled),
                " ".repeat(w - filled)
            );
            if done == total {
                let _ = writeln!(e);
            }
        }
    };
    // The exploration, the long line and the sensitivity figure run on the study's pool beside
    // its runs, from the moment its models are identified (the sensitivity figure is computed
    // whether or not a claim fails, and kept only when one does).
    // The cache, or why there is none (said on the command's last lines).
    let (cache, cache_off) = if args.no_cache {
        pcs_sim::cache::set_mode_store(None);
        (None, "--no-cache")
    } else if pcs_sim::cache::DiskCache::disabled_by_env() {
        (None, "PCSIM_CACHE turns it off")
    } else {
        match crate::commands::cache::build_id() {
            None => (None, "this executable cannot be read to identify its build"),
            // The store of catenary modes is a cache on the same directory: the command's own
            // entries are both caches', so that trimming either keeps them all.
            Some(id) => match pcs_sim::cache::DiskCache::from_env(id) {
                Some(c) => match pcs_sim::cache::mode_store() {
                    Some(modes) => (Some(c.sharing_own_entries_with(&modes)), ""),
                    None => (Some(c), ""),
                },
                None => (None, "no cache directory: set PCSIM_CACHE_DIR or HOME"),
            },
        }
    };
    let (st, ((exploration, long), (sensitivity, extra_s))) = study::run_study_cached(
        &base,
        &grid,
        args.jobs,
        &progress,
        cache.as_ref(),
        |catenary, models| {
            let t_extra = Instant::now();
            let span = |n: &'static str| pcs_sim::timeline::span(move || n.into());
            let (el, sens) = rayon::join(
                || {
                    rayon::join(
                        || {
                            let _t = span("exploration");
                            exploration(&base, &catenary, cache.as_ref())
                        },
                        || {
                            let _t = span("long line");
                            long_line(&base, models)
                        },
                    )
                },
                || {
                    let _t = span("sensitivity");
                    sensitivity_figure(&base, catenary.clone())
                },
            );
            (el, (sens, t_extra.elapsed().as_secs_f64()))
        },
    )?;
    let claims = st.claims();
    let any_fails = claims.iter().any(|c| !c.holds);
    let (exploration, long) = (exploration?, long?);
    let sensitivity = if any_fails { Some(sensitivity?) } else { None };

    let out =
        OutputDir::new(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let files_span = pcs_sim::timeline::span(|| "files".into());
    let figs = crate::figures::study::all(&st, sensitivity);
    let tables = tables(&st);
    let elapsed = t0.elapsed().as_secs_f64();
    let rep = report(
        &st,
        &claims,
        &figs,
        &tables,
        &exploration,
        &long,
        args,
        elapsed,
        extra_s,
    );
    let (html, md) = (rep.to_html(), rep.to_markdown("figures"));
    // Every file is written atomically (a temporary, synced, renamed); the files are written
    // side by side so that their syncs overlap.
    let out = &out;
    let rows: Vec<&CaseResult> = st.grid().collect();
    let mut writes: Vec<FileWrite<'_>> = Vec::new();
    for (id, svg, _) in &figs {
        writes.push(Box::new(move || {
            out.write(format!("figures/{id}.svg"), svg.as_bytes())
                .with_context(|| format!("writing figures/{id}.svg"))?;
            Ok(())
        }));
    }
    for (name, t, _) in &tables {
        writes.push(Box::new(move || {
            out.write(format!("tables/{name}.csv"), t.to_csv().as_bytes())
                .with_context(|| format!("writing tables/{name}.csv"))?;
            Ok(())
        }));
        writes.push(Box::new(move || {
            let md = match name.as_str() {
                "table1" => table1_markdown(),
                _ => t.to_markdown(),
            };
            out.write(format!("tables/{name}.md"), md.as_bytes())
                .with_context(|| format!("writing tables/{name}.md"))?;
            Ok(())
        }));
    }
    let (st_ref, rows_ref, claims_ref, formats_ref) = (&st, &rows, &claims, &formats);
    writes.push(Box::new(move || {
        io::write_csv_records(
            &out.path("results.csv")?,
            &pcs_sim::case::HEADER,
            st_ref.grid().map(|r| r.to_record()).collect::<Vec<_>>(),
        )
        .context("writing results.csv")?;
        Ok(())
    }));
    writes.push(Box::new(move || {
        crate::commands::sweep::write_results_binary(out.root(), rows_ref, formats_ref).map(|_| ())
    }));
    writes.push(Box::new(move || {
        out.write_json("claims.json", claims_ref)
            .context("writing claims.json")?;
        Ok(())
    }));
    let (html_ref, md_ref) = (&html, &md);
    writes.push(Box::new(move || {
        out.write("report.html", html_ref.as_bytes())
            .context("writing report.html")?;
        Ok(())
    }));
    writes.push(Box::new(move || {
        out.write("report.md", md_ref.as_bytes())
            .context("writing report.md")?;
        Ok(())
    }));
    write_side_by_side(writes)?;
    drop(files_span);
    eprint!("{}", pcs_sim::timeline::lines());

    if let (Some(p), Some(text)) = (&args.readme, readme_text) {
        write_readme(p, &text, &st, &claims, &figs)?;
    }
    let held = claims.iter().filter(|c| c.holds).count();
    let total = t0.elapsed().as_secs_f64();
    println!(
        "pcsim reproduce: {} runs ({}; verdicts: {}), {} catenary modes built in {:.3} s, runs {:.3} s (sum of time loops {:.3} s on {} threads), exploration + long line + sensitivity {extra_s:.3} s beside the runs; {held}/10 claims hold (judged on the paper's full delay grid)",
        st.results.len() + 1,
        if args.quick {
            "quick: repetitive controller on 0, 10, 20, 30 ms"
        } else {
            "full grid"
        },
        verdict_counts(st.grid().map(|r| r.verdict)),
        st.modes,
        st.catenary_wall_s,
        st.runs_wall_s,
        study::loop_wall_s(&st.results),
        args.jobs
    );
    for c in &claims {
        println!(
            "  {:<4}{:<6}{}",
            c.id,
            if c.holds { "holds" } else { "fails" },
            c.measured
        );
    }
    println!("  wrote {}", args.out.display());
    match &cache {
        Some(c) => {
            c.trim();
            let (hits, misses, replaced) = c.counts();
            let unwritten = c.unwritten();
            println!(
                "  cache {}: {hits} entries read, {misses} computed{}{}",
                c.dir().display(),
                if unwritten > 0 {
                    format!(", {unwritten} of them not written")
                } else {
                    " and written".to_string()
                },
                if replaced > 0 {
                    format!(" ({replaced} of them replacing entries of another build)")
                } else {
                    String::new()
                }
            );
            for w in c.take_warnings() {
                eprintln!("warning: {w}");
            }
        }
        None => println!("  cache off ({cache_off})"),
    }
    if let Some(c) = pcs_sim::cache::mode_store_if_made() {
        let (hits, misses, _) = c.counts();
        println!("  catenary modes: {hits} read from the cache, {misses} computed");
    }
    println!("total wall time {total:.2} s");
    Ok(())
}

/// The writing of one output file.
type FileWrite<'a> = Box<dyn FnOnce() -> Result<(), CliError> + Send + 'a>;

/// Most threads that write output files at once.
const WRITER_THREADS: usize = 8;

/// Runs the writes on up to [`WRITER_THREADS`] threads (the calling thread alone if none can be
/// started); every write runs, and the first error in list order is returned.
fn write_side_by_side(writes: Vec<FileWrite<'_>>) -> Result<(), CliError> {
    let n = writes.len();
    let queue = std::sync::Mutex::new(writes.into_iter().enumerate().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::with_capacity(n));
    let work = || loop {
        let next = queue.lock().unwrap_or_else(|e| e.into_inner()).pop();
        let Some((i, w)) = next else { break };
        let r = w();
        results
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((i, r));
    };
    std::thread::scope(|sc| {
        for _ in 1..WRITER_THREADS.min(n) {
            if std::thread::Builder::new().spawn_scoped(sc, work).is_err() {
                break;
            }
        }
        work();
    });
    let mut results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().try_for_each(|(_, r)| r)
}

// ---------------------------------------------------------------- figures

/// Fig. S2: the sensitivity |S(jω)| of the paper's PID on the paper's plant at 0, 10 and 20 ms
/// total delay, at a support and at mid-span (from `pcs_sim::analysis`).
fn sensitivity_figure(
    base: &Scenario,
    catenary: std::sync::Arc<pcs_model::catenary::Catenary>,
) -> Result<String, CliError> {
    use pcs_sim::analysis::{analyze_on, AnalysisConfig, Position};
    let mut s = base.clone();
    s.control.controller = ControllerKind::Pid;
    let cfg = AnalysisConfig {
        positions: vec![Position::Support, Position::Mid],
        delays_ms: vec![0.0, 10.0, 20.0],
        points: 200,
        predict_sigma: false,
        simulate: false,
        ..AnalysisConfig::default()
    };
    // The study's line: its catenary is already built.
    let a = analyze_on(&s, &cfg, catenary)?;
    Ok(crate::figures::analysis::sensitivity(
        &a,
        "Fig. S2: sensitivity |S(jω)| of PID on the paper's plant (|S| > 1 amplifies)",
    ))
}

// ---------------------------------------------------------------- tables

fn table1() -> Table {
    let terms = ["NB", "NM", "NS", "ZO", "PS", "PM", "PB"];
    let mut t = Table::new(
        ["rule_base", "output", "E"]
            .into_iter()
            .map(String::from)
            .chain(terms.iter().map(|x| format!("EC={x}"))),
    );
    for (name, rb) in [
        ("improved", RuleBase::improved()),
        ("traditional", RuleBase::traditional()),
    ] {
        for (k, out) in ["dKp", "dKi", "dKd"].iter().enumerate() {
            let tab = rb.table(k).copied().unwrap_or(rb.dkp);
            for (i, row) in tab.iter().enumerate() {
                let mut r = vec![name.to_string(), out.to_string(), terms[i].to_string()];
                r.extend(row.iter().map(|x| x.name().to_string()));
                t.push(r);
            }
        }
    }
    t
}

/// The two rule bases of Table 1: (heading, base).
fn table1_bases() -> [(&'static str, RuleBase); 2] {
    [
        (
            "Improved rule base (the paper's Table 1)",
            RuleBase::improved(),
        ),
        (
            "Traditional rule base (Liu Jinkun)",
            RuleBase::traditional(),
        ),
    ]
}

/// One rule base as the paper's 7 × 7 grid: rows E, columns EC, cells ΔKp/ΔKi/ΔKd.
fn table1_grid(rb: &RuleBase) -> Table {
    let terms = ["NB", "NM", "NS", "ZO", "PS", "PM", "PB"];
    let mut t = Table::new(
        std::iter::once("E \\ EC".to_string()).chain(terms.iter().map(|x| x.to_string())),
    );
    for i in 0..7 {
        let mut r = vec![terms[i].to_string()];
        for j in 0..7 {
            r.push(format!(
                "{}/{}/{}",
                rb.dkp[i][j].name(),
                rb.dki[i][j].name(),
                rb.dkd[i][j].name()
            ));
        }
        t.push(r);
    }
    t
}

/// How many of the 49 entries of each output differ between the improved and the traditional
/// base: [ΔKp, ΔKi, ΔKd].
fn table1_differences() -> [usize; 3] {
    let (a, b) = (RuleBase::improved(), RuleBase::traditional());
    let mut n = [0; 3];
    for (k, c) in n.iter_mut().enumerate() {
        if let (Some(x), Some(y)) = (a.table(k), b.table(k)) {
            *c = (0..7)
                .flat_map(|i| (0..7).map(move |j| (i, j)))
                .filter(|&(i, j)| x[i][j] != y[i][j])
                .count();
        }
    }
    n
}

/// Table 1 in the paper's layout: cells ΔKp/ΔKi/ΔKd, improved then traditional.
fn table1_markdown() -> String {
    let mut s = String::from("# Table 1: fuzzy rules, cells ΔKp/ΔKi/ΔKd (rows E, columns EC)\n\n");
    for (name, rb) in table1_bases() {
        s.push_str(&format!(
            "## {name}\n\n{}\n",
            table1_grid(&rb).to_markdown()
        ));
        s.push_str(&format!(
            "One-line form: ΔKp `{}`; ΔKi `{}`; ΔKd `{}`\n\n",
            format_rule_table(&rb.dkp),
            format_rule_table(&rb.dki),
            format_rule_table(&rb.dkd)
        ));
    }
    s
}

fn delay_table(st: &Study, mode: DelayMode) -> Table {
    let mut header = vec!["delay (ms)".to_string(), "no control σ (N)".to_string()];
    for k in CONTROLLED {
        header.push(format!("{} σ (N)", label(k)));
        header.push(format!("{} change (%)", label(k)));
    }
    let mut t = Table::new(header);
    let s0 = st.sigma(ControllerKind::None, DelayMode::None, 0.0);
    for d in std::iter::once(0.0).chain(st.delays_ms.iter().copied()) {
        let mut r = vec![format!("{d}"), sigma_cell(s0)];
        for k in CONTROLLED {
            let s = st.sigma(k, mode, d);
            r.push(sigma_cell(s));
            r.push(change_cell(st, s));
        }
        t.push(r);
    }
    t
}

/// What a cell of Tables 2–4 that is not a number means (and, when it holds, why DMC-Fuzzy-PID
/// equals the improved fuzzy PID at 0 ms).
fn delay_table_note(st: &Study) -> String {
    let mut s = " A cell with a number is the σ of a run whose verdict is ok; any other cell is the run's verdict (contact-loss: the pantograph lost contact in the window; growing: the force envelope grows over the window; diverged: the run stopped early; invalid: the case could not be built), whose σ is not a measurement; \"not run\": outside this study's grid.".to_string();
    if let Some(n) = dmc_equals_improved_note(st) {
        s.push(' ');
        s.push_str(&n);
    }
    s
}

/// Tables as (file stem, table, caption).
fn tables(st: &Study) -> Vec<(String, Table, String)> {
    let note = delay_table_note(st);
    vec![
        ("table1".into(), table1(), "Table 1: rule tables of the improved base (the paper's Table 1) and the traditional base; rows E, columns EC.".into()),
        ("table2".into(), delay_table(st, DelayMode::Sensor), format!("Table 2: σ of the 20 Hz contact force against the sensor delay, and its change against no control.{note}")),
        ("table3".into(), delay_table(st, DelayMode::Actuator), "Table 3: the same against the actuator delay.".into()),
        ("table4".into(), delay_table(st, DelayMode::Both), "Table 4: the same with the delay in both the sensor and the actuator (each).".into()),
    ]
}

// ---------------------------------------------------------------- exploration

/// Runs of the exploration section: the lumped DSA250 with the control force on the pan-head.
struct Exploration {
    /// (controller, delay in each element ms, verdict, σ in N).
    rows: Vec<(ControllerKind, f64, Verdict, f64)>,
}

fn exploration(
    study_base: &Scenario,
    catenary: &std::sync::Arc<pcs_model::catenary::Catenary>,
    cache: Option<&pcs_sim::cache::DiskCache>,
) -> Result<Exploration, CliError> {
    let mut base = study_base.clone();
    base.pantograph.preset = PantographPreset::Dsa250;
    base.control.acts_on = ActsOn::Head;
    let mut list = vec![(ControllerKind::None, 0.0)];
    for k in [
        ControllerKind::Pid,
        ControllerKind::ImprovedFuzzyPid,
        ControllerKind::DmcFuzzyPid,
    ] {
        list.push((k, 0.0));
        list.push((k, HEADLINE_DELAY_MS));
    }
    // One identification of the DMC step response serves both DMC-Fuzzy-PID runs (the model of
    // a delayed loop is the same response with leading zeros).
    let models = {
        let _t = pcs_sim::timeline::span(|| "identify".into());
        let identify = || Models::identify_step_response(&base, catenary.clone());
        match cache {
            Some(c) => c.models(&base, false, identify)?,
            None => identify()?,
        }
    };
    let rows = Grid::current()
        .map(&list, |_, &(k, d)| {
            let _t = pcs_sim::timeline::span(|| "run".into());
            let mut s = base.clone();
            s.control.controller = k;
            s.control.sensor_delay_ms = d;
            s.control.actuator_delay_ms = d;
            let o = run::attempt(&s, catenary.clone(), Recording::Minimal, &models)
                .map_err(CliError::from)?;
            Ok((k, d, o.verdict(), o.stats.std_n))
        })
        .into_iter()
        .collect::<Result<Vec<_>, CliError>>()?;
    Ok(Exploration { rows })
}

// ---------------------------------------------------------------- beyond the paper

/// Learning passes of the long-line run (as `pcsim beyond`).
pub const LONG_LINE_PASSES: u32 = 5;

/// The repetitive controller's online setting on the line lengthened for learning
/// ([`LONG_LINE_PASSES`] × the LCM period before the same 24-span window), at
/// [`HEADLINE_DELAY_MS`] + [`HEADLINE_DELAY_MS`], with the study's frequency response.
struct LongLine {
    /// Spans of the long line.
    spans: u32,
    /// Start of the statistics window, m.
    window_start_m: f64,
    /// No control: (verdict, σ in N, contact loss in %, largest torque in N m).
    none: (Verdict, f64, f64, f64),
    /// As `none`, for the repetitive controller.
    repetitive: (Verdict, f64, f64, f64),
    /// Wall time (catenary and both runs), s.
    wall_s: f64,
}

fn long_line(base: &Scenario, study_models: &Models) -> Result<LongLine, CliError> {
    let t0 = Instant::now();
    let mut s = base.clone();
    s.control.sensor_delay_ms = HEADLINE_DELAY_MS;
    s.control.actuator_delay_ms = HEADLINE_DELAY_MS;
    let c = s.catenary_values();
    let period_m = tuning::lcm_m(c.properties.span_m, c.properties.joint_spacing_m);
    let mut long = tuning::with_learning_passes(&s, period_m, LONG_LINE_PASSES);
    // This run measures the online setting (learning within the run), which needs the long line.
    long.control.ilc.learning = pcs_sim::scenario::RepetitiveLearning::Online;
    long.validate()
        .map_err(|e| CliError::Input(e.to_string()))?;
    let cat = {
        let _t = pcs_sim::timeline::span(|| "catenary".into());
        pcs_sim::build::catenary(&long)?
    };
    let models = Models {
        step_response: None,
        frequency_response: study_models.frequency_response.clone(),
        line_maps: None,
    };
    let outs = Grid::current()
        .map(
            &[ControllerKind::None, ControllerKind::Repetitive],
            |_, &k| {
                let _t = pcs_sim::timeline::span(|| "run".into());
                let mut sk = long.clone();
                sk.control.controller = k;
                let o = run::attempt(&sk, cat.clone(), Recording::Minimal, &models)
                    .map_err(CliError::from)?;
                Ok((
                    o.verdict(),
                    o.stats.std_n,
                    o.stats.contact_loss_pct,
                    o.torque_max_nm,
                ))
            },
        )
        .into_iter()
        .collect::<Result<Vec<_>, CliError>>()?;
    let nan = (Verdict::Invalid, f64::NAN, f64::NAN, f64::NAN);
    Ok(LongLine {
        spans: long.catenary.spans,
        window_start_m: long.stats_window_m().0,
        none: outs.first().copied().unwrap_or(nan),
        repetitive: outs.get(1).copied().unwrap_or(nan),
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The section "Beyond the paper: repetitive control" (numbers from this run only).
fn beyond_section(st: &Study, long: &LongLine) -> Vec<Block> {
    use ControllerKind as K;
    use DelayMode as M;
    let mut v = Vec::new();
    let s = &st.base;
    let (w0, _) = s.stats_window_m();
    let r = &s.control.repetitive;
    let c = s.catenary_values();
    let period = tuning::lcm_m(c.properties.span_m, c.properties.joint_spacing_m);
    v.push(Block::Paragraph(format!(
        "Not part of the paper and not used by any claim (docs/beyond.md). The repetitive controller (control.controller = \"repetitive\", here with control.ilc.learning = \"{}\"{}) holds maps of the torque along the whole line, indexed by the train's position, one per speed band, and plays them ahead of the actuator delay, interpolated at the run's speed; in each band, after each of {} learning trips over the same line it updates the map offline from the whole recorded error (zero-phase: through the inverse of the plant's torque → force response, γ = {} per trip, Q flat {}–{} Hz, zero from {} Hz and over {:?} Hz, phase guard {}°, safeguard {}: a trip worse than the best by more than {} % or with more loss of contact is rejected, the best map restored and γ halved), then the run itself is made: a held-out trip, at a speed between the bands (control.ilc.speed_step_kmh = {} km/h apart, never at a learned speed) and with its own sensor-noise seed. The tables and figures use the held-out run's σ; the table below puts the best learning trips beside it. The response is identified once in this run ({} frequencies, up to {} Hz, sines of 20 N m). It is a column of Tables 2–4 and results.csv and a dashed curve in Fig. 8 and is added to Figs. 13–14, with the same plant, line, delays and (absent) torque limit as the paper's controllers.",
        s.control.ilc.learning.name(),
        if s.control.ilc.learning == pcs_sim::scenario::RepetitiveLearning::Trips { ": trip-to-trip iterative learning control" } else { "" },
        s.control.ilc.trips, s.control.ilc.trip_gain, s.control.ilc.low_cut_hz, s.control.ilc.pass_hz, s.control.ilc.stop_hz, s.control.ilc.notches_hz, s.control.ilc.phase_guard_deg, if s.control.ilc.safeguard { "on" } else { "off" }, 100.0 * s.control.ilc.safeguard_tolerance, s.control.ilc.speed_step_kmh,
        st.models.frequency_response.as_ref().map_or(0, |x| x.len()),
        st.models.frequency_response.as_ref().and_then(|x| x.last()).map_or(0.0, |p| p.freq_hz),
    )));
    let s0 = st.sigma(K::None, M::None, 0.0).value();
    let at = |m: M, d: f64| -> String {
        match st.sigma(K::Repetitive, m, d) {
            Sigma::Value(x) => format!("{x:.3} N ({:+.1} %)", st.change_pct(x)),
            other => sigma_cell(other),
        }
    };
    let h = HEADLINE_DELAY_MS;
    v.push(Block::Paragraph(format!(
        "On the default line (window from {:.0} m after the start at {:.0} m; every learning trip runs the same line), measured here (uncontrolled σ {}): without delay {}, at {h} ms + {h} ms {}; over the whole grid its σ ranges {}. The delays are exact position shifts of the map, so its σ hardly depends on them.",
        w0 - s.train.start_m,
        s.train.start_m,
        s0.map_or("n/a".into(), |z| format!("{z:.3} N")),
        at(M::None, 0.0),
        at(M::Both, h),
        {
            let all: Vec<&CaseResult> = st.grid().filter(|r| r.controller == K::Repetitive).collect();
            let vals: Vec<f64> = all.iter().filter_map(|r| r.ok_std_n()).collect();
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if vals.is_empty() { format!("n/a (none of its {} runs is ok)", all.len()) } else { format!("{lo:.3}–{hi:.3} N over the {} of its {} runs whose verdict is ok", vals.len(), all.len()) }
        }
    )));
    let mut lt = Table::new([
        "delay (sensor + actuator, ms)",
        "held-out run σ (N)",
        "verdict",
        "best learning trip σ per band (N)",
    ]);
    let rows = std::iter::once((M::None, 0.0)).chain(
        st.repetitive_delays_ms
            .iter()
            .filter(|&&d| d > 0.0)
            .map(|&d| (M::Both, d)),
    );
    for (m, d) in rows {
        if let Some(r) = st.get(K::Repetitive, m, d) {
            lt.push([
                format!("{d} + {d}"),
                fmt3(r.std_n),
                r.verdict.name().to_string(),
                r.learning_best_std_n.map_or("–".into(), |(lo, hi)| {
                    format!("{}–{}", fmt3(lo), fmt3(hi))
                }),
            ]);
        }
    }
    v.push(Block::table(
        lt,
        Some("The repetitive controller's held-out runs beside its learning trips (simulated force; a learning trip is judged by the measured force)"),
    ));
    let cell = |r: &(Verdict, f64, f64, f64)| -> [String; 3] {
        match r {
            (v, sd, loss, tq) if v.is_ok() => [fmt3(*sd), format!("{loss:.2}"), format!("{tq:.1}")],
            (Verdict::Diverged | Verdict::Invalid, ..) => [r.0.name().into(), "".into(), "".into()],
            (v, _, loss, tq) => [v.name().into(), format!("{loss:.2}"), format!("{tq:.1}")],
        }
    };
    let mut t = Table::new([
        "controller",
        "σ (N)",
        "change (%)",
        "contact loss (%)",
        "largest torque (N m)",
    ]);
    let z = long.none.0.is_ok().then_some(long.none.1);
    for (name, r) in [
        ("no control", &long.none),
        // The caption says it is the online setting; tests/reproduce.rs looks for this row.
        ("repetitive", &long.repetitive),
    ] {
        let [a, b, c] = cell(r);
        let ch = match (r.0.is_ok(), z) {
            (true, Some(z)) => format!("{:+.2}", 100.0 * (r.1 - z) / z),
            _ => r.0.name().into(),
        };
        t.push([name.to_string(), a, ch, b, c]);
    }
    v.push(Block::Paragraph(format!(
        "The online setting (control.ilc.learning = \"online\": {} harmonics over one {period} m period, learning within the run up to {} Hz, γ = {} and λ = {} per pass) cannot learn on the default line, whose window begins less than one period after the start; on a lengthened line, measured in this run ({:.2} s): {} spans instead of {}, the train starts at {} m as usual and runs {LONG_LINE_PASSES} × {period} m before the same 24-span window (from {:.0} m), at {h} ms sensor + {h} ms actuator delay, with the response identified on the default line and no torque limit.",
        r.harmonics, r.max_freq_hz, r.learning_gain, r.forgetting,
        long.wall_s, long.spans, c.spans, s.train.start_m, long.window_start_m
    )));
    v.push(Block::table(
        t,
        Some(&format!(
            "Online repetitive setting after {LONG_LINE_PASSES} learning passes on the lengthened line, {h} ms + {h} ms delay"
        )),
    ));
    v.push(Block::Paragraph("More in `pcsim beyond` and docs/beyond.md: every delay 0–30 ms in each mode against the paper's controllers and a PID tuned per delay, all with a 200 N m torque limit, robustness to k_eq, kc, speed, span and noise, and the learning curve over the passes.".into()));
    v
}

// ---------------------------------------------------------------- report

fn kv(k: &str, v: impl Into<String>) -> (String, String) {
    (k.to_string(), v.into())
}

/// The result cell of a run-time check: the text `pass` when the check holds, else `fail`.
fn passes(holds: bool, pass: &str) -> String {
    if holds {
        pass.into()
    } else {
        "fail".into()
    }
}

#[allow(clippy::too_many_arguments)]
fn report(
    st: &Study,
    claims: &[Claim],
    figs: &[(String, String, String)],
    tables: &[(String, Table, String)],
    ex: &Exploration,
    long: &LongLine,
    args: &ReproduceArgs,
    elapsed_s: f64,
    extra_s: f64,
) -> Report {
    use ControllerKind as K;
    use DelayMode as M;
    let s = &st.base;
    let mut rep = Report::new("pcsim reproduce: active pantograph control under sensor and actuator delay (Qi et al., IAVSD 2021)");
    let fig = |id: &str| -> Block {
        let (i, svg, cap) = figs.iter().find(|f| f.0 == id).cloned().unwrap_or_default();
        Block::figure(&i, svg, cap)
    };
    let held = claims.iter().filter(|c| c.holds).count();

    // Summary
    {
        let sec = rep.section("Summary");
        sec.paragraph(format!(
            "The paper's study redone on a transparent model: {} controllers (none, PID, traditional and improved fuzzy PID, DMC-Fuzzy-PID) with delays of {} ms in the sensor, the actuator and both, plus a repetitive controller beyond the paper (its own section; not used by the claims; delays {} ms), {} runs in all. {held} of the paper's 10 claims hold on this plant, judged on the paper's full delay grid; see \"Claims\" for each criterion and \"Findings\" for what the numbers say.",
            study::PAPER_CONTROLLERS.len(),
            std::iter::once(0.0).chain(st.delays_ms.iter().copied()).map(|d| format!("{d}")).collect::<Vec<_>>().join(", "),
            std::iter::once(0.0).chain(st.repetitive_delays_ms.iter().copied()).map(|d| format!("{d}")).collect::<Vec<_>>().join(", "),
            st.results.len() + 1,
        ));
        sec.paragraph(format!(
            "Every run has a verdict, judged from the run itself: ok; contact-loss (loss of contact in the statistics window above {} %); growing (σ of the 20 Hz force over the window's last third more than {}× σ over its first third, on its own and relative to the same line without control); diverged (the run stopped before the end of the line: a numerical failure, or the loop drove the pantograph onto its stop); invalid (the case could not be built). Only ok runs have a σ in the claims, tables and figures; elsewhere the verdict is printed in place of a number (docs/outputs.md). Verdicts of the {} grid runs: {}.",
            s.stats.contact_loss_limit_pct,
            s.stats.growth_limit,
            st.results.len(),
            verdict_counts(st.grid().map(|r| r.verdict))
        ));
        let mut cmd = String::from("cargo run --release -- reproduce");
        if args.quick {
            cmd.push_str(" --quick");
        }
        cmd.push_str(&args.study.command_line());
        sec.push(Block::Preformatted(format!(
            "{cmd}   # this report; total wall time {elapsed_s:.2} s (catenary {:.3} s, study runs {:.3} s, exploration, long line and sensitivity {extra_s:.3} s) with --jobs {}",
            st.catenary_wall_s,
            st.runs_wall_s,
            args.jobs
        )));
    }

    // Model
    {
        let cv = s.catenary_values();
        let mb = pcs_sim::build::multibody(s).ok();
        let fz = pcs_sim::build::fuzzy_config(s)
            .unwrap_or_else(|_| pcs_control::fuzzy::FuzzyPidConfig::improved());
        let mut kvs: Vec<(String, String)> = Vec::new();
        let (w0, w1) = s.stats_window_m();
        let sec = rep.section("Model, parameters and sources");
        sec.paragraph("Every value below is the one this run used (read from the scenario and the model at run time). The paper gives no plant parameters; the sources are given per group.");
        sec.push(Block::Heading(format!(
            "Catenary: {} ({})",
            s.catenary.preset.name(),
            s.catenary.preset.source()
        )));
        sec.push(Block::KeyValue(vec![
            kv(
                "spans × span",
                format!(
                    "{} × {} m (line {:.1} m)",
                    cv.spans,
                    cv.properties.span_m,
                    cv.length_m()
                ),
            ),
            kv(
                "mass per length ρA",
                format!("{} kg/m", cv.properties.rho_a_kg_per_m),
            ),
            kv(
                "bending stiffness EI",
                format!("{} N m²", cv.properties.ei_n_m2),
            ),
            kv(
                "suspension k_eq, m_eq",
                format!(
                    "{} N/m, {} kg",
                    cv.properties.k_eq_n_per_m, cv.properties.m_eq_kg
                ),
            ),
            kv(
                "busbar joints",
                format!(
                    "{} kg every {} m",
                    cv.properties.joint_mass_kg, cv.properties.joint_spacing_m
                ),
            ),
            kv(
                "Rayleigh damping α, β",
                format!(
                    "{} 1/s, {} s",
                    cv.properties.rayleigh_alpha_per_s, cv.properties.rayleigh_beta_s
                ),
            ),
            kv(
                "modes",
                format!(
                    "{} (all below {} Hz, {} elements per span)",
                    st.modes, s.solver.mode_cutoff_hz, s.solver.elements_per_span
                ),
            ),
        ]));
        match (s.lumped_values(), &mb) {
            (None, Some(m)) => {
                let mp = &m.params().design;
                sec.push(Block::Heading(format!(
                    "Pantograph: multibody frame ({}; docs/multibody.md), torque on the lower-arm hinge",
                    s.pantograph.preset.source()
                )));
                kvs.extend([
                    kv(
                        "arms L1, L2, lever c, push rod L3",
                        format!(
                            "{} m, {} m, {} m, {} m",
                            mp.lower_arm_length_m,
                            mp.upper_arm_length_m,
                            mp.lever_length_m,
                            mp.push_rod_length_m
                        ),
                    ),
                    kv(
                        "arm masses (lower, upper, push rod)",
                        format!(
                            "{} kg, {} kg, {} kg",
                            mp.lower_arm_mass_kg, mp.upper_arm_mass_kg, mp.push_rod_mass_kg
                        ),
                    ),
                    kv(
                        "pan-head mass, stiffness, damping",
                        format!(
                            "{} kg, {} N/m, {} N s/m",
                            mp.head_mass_kg, mp.head_stiffness_n_per_m, mp.head_damping_n_s_per_m
                        ),
                    ),
                    kv(
                        "hinge damper",
                        format!(
                            "equivalent to {} N s/m at the head",
                            mp.hinge_damping_at_head_n_s_per_m
                        ),
                    ),
                    kv(
                        "lever ∂y_head/∂θ at working height",
                        format!("{:.4} m/rad", m.lever_m_per_rad()),
                    ),
                    kv(
                        "equivalent frame mass",
                        format!("{:.3} kg", m.equivalent_frame_mass_kg()),
                    ),
                    kv(
                        "static air-spring torque",
                        format!("{:.3} N m", m.static_torque_nm()),
                    ),
                    kv(
                        "working lower-arm angle",
                        format!("{:.2}°", m.working_angle_rad().to_degrees()),
                    ),
                ]);
            }
            (Some(v), _) => {
                sec.push(Block::Heading(format!(
                    "Pantograph: {} lumped model ({}), control acting at {}",
                    s.pantograph.preset.name(),
                    s.pantograph.preset.source(),
                    s.control.acts_on.name()
                )));
                let list = |xs: &[f64]| {
                    xs.iter()
                        .map(|x| format!("{x}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                kvs.extend([
                    kv("masses, head first", format!("{} kg", list(&v.masses_kg))),
                    kv("stiffnesses", format!("{} N/m", list(&v.stiffness_n_per_m))),
                    kv("dampings", format!("{} N s/m", list(&v.damping_n_s_per_m))),
                ]);
            }
            (None, None) => {}
        }
        sec.push(Block::KeyValue(kvs));
        sec.push(Block::Heading(
            "Contact, train, numerics, statistics".into(),
        ));
        sec.push(Block::KeyValue(vec![
            kv("contact (paper Eq. 3)", format!("k_c = {} N/m, c_c = {} N s/m", s.contact.stiffness, s.contact.damping)),
            kv("speed, target f0 = 70 + 0.00097 v²", format!("{} km/h, {:.1} N", s.train.speed_kmh, s.target_force_n())),
            kv("start position", format!("{} m", s.train.start_m)),
            kv("solver step dt", format!("{} s", s.dt_s())),
            kv("statistics window", format!("{w0:.1}–{w1:.1} m, 20 Hz low-pass (order {}, {})", s.stats.filter_order, if s.stats.zero_phase { "zero phase" } else { "causal" })),
            kv("controller sample time Ts", format!("{} ms; delays are shift registers of whole samples filled with the static state", s.control.sample_time_ms)),
            kv("PID (paper §3.2)", format!("Kp {}, Ki {}, Kd {} (N m per N)", s.control.kp, s.control.ki, s.control.kd)),
            kv("fuzzy PID (docs/control-pid-fuzzy.md)", format!("Ke {}, Kec {}, K_Δp {}, K_Δi {}, K_Δd {}", fz.ke, fz.kec, fz.k_dp, fz.k_di, fz.k_dd)),
            kv("DMC-Fuzzy-PID (docs/control-dmc.md)", format!("model from {} step instants over a span, N = {} samples; default horizons P = delay + 20, M = 5; wiring: {}", pcs_sim::identify::INSTANTS, pcs_sim::identify::DEFAULT_SAMPLES, match s.control.dmc.wiring { pcs_sim::scenario::DmcFuzzyWiring::PredictedError => "predicted error", pcs_sim::scenario::DmcFuzzyWiring::DmcPlusCorrection => "DMC plus correction", pcs_sim::scenario::DmcFuzzyWiring::Literal => "literal" })),
            kv("verdict limits", format!("contact loss above {} % of the window; growth ratio above {}", s.stats.contact_loss_limit_pct, s.stats.growth_limit)),
        ]));
        sec.push(fig("fig01"));
        sec.push(fig("fig02"));
    }

    // Verification
    {
        let sec = rep.section("Verification (computed in this run)");
        let mut t = Table::new(["check", "expected", "measured", "result"]);
        let f0 = s.target_force_n();
        if let Some(o) = st.uncontrolled().and_then(|r| r.run.as_deref()) {
            let d = o.stats.mean_n - f0;
            t.push([
                "uncontrolled mean contact force vs f0".to_string(),
                format!("≈ {f0:.1} N (static uplift f0; mean of a linear contact ≈ static force)"),
                format!("{:.3} N ({:+.3} %)", o.stats.mean_n, 100.0 * d / f0),
                if (d / f0).abs() < 0.01 {
                    "pass (within 1 %)".into()
                } else {
                    "fail (off by more than 1 %)".into()
                },
            ]);
        }
        // Identities of the model: compared on the runs themselves (bit for bit, whatever their
        // verdicts), not on σ as a measurement.
        match (st.uncontrolled(), st.zero_gain_pid()) {
            (Some(a), b) if a.std_n.is_finite() && b.std_n.is_finite() => t.push([
                "PID with Kp = Ki = Kd = 0 vs no control".to_string(),
                "σ bit-identical".to_string(),
                format!("{:.6} N vs {:.6} N", a.std_n, b.std_n),
                passes(a.std_n.to_bits() == b.std_n.to_bits(), "pass"),
            ]),
            _ => t.push([
                "PID with zero gains".to_string(),
                "σ bit-identical".into(),
                "a run did not complete".into(),
                "fail".into(),
            ]),
        }
        match (
            st.get(K::Pid, M::Sensor, 10.0),
            st.get(K::Pid, M::Actuator, 10.0),
        ) {
            (Some(a), Some(b)) if a.std_n.is_finite() && b.std_n.is_finite() => t.push([
                "PID σ, 10 ms sensor-only vs 10 ms actuator-only (the same run, whatever its verdict)".to_string(),
                "equal (time-invariant controller, see C10)".to_string(),
                format!(
                    "{:.6} N vs {:.6} N (difference {:.1e} N; verdicts {}, {})",
                    a.std_n,
                    b.std_n,
                    (a.std_n - b.std_n).abs(),
                    a.verdict,
                    b.verdict
                ),
                if a.std_n.to_bits() == b.std_n.to_bits() && a.verdict == b.verdict {
                    "pass (bit-identical)".into()
                } else if (a.std_n - b.std_n).abs() <= 1e-9 * a.std_n.abs() {
                    "pass (within 1e-9)".into()
                } else {
                    "fail".into()
                },
            ]),
            (Some(a), Some(b)) => t.push([
                "PID at 10 ms sensor vs actuator".to_string(),
                "the same run".into(),
                format!("verdicts {} vs {}", a.verdict, b.verdict),
                passes(
                    a.verdict == b.verdict && a.reason == b.reason,
                    "pass (both stopped the same way)",
                ),
            ]),
            _ => t.push([
                "PID at 10 ms sensor vs actuator".to_string(),
                "the same run".into(),
                "not run".into(),
                "not run".into(),
            ]),
        }
        for (lab, sd, ad, sr) in &st.step_responses {
            let d = ((sd + ad) / s.control.sample_time_ms).round() as usize;
            let zeros = sr.mean.iter().take(d).all(|v| *v == 0.0);
            let next = sr.mean.get(d).copied().unwrap_or(0.0);
            t.push([
                format!("DMC step response ({lab}): first τ/Ts = {d} samples"),
                "exactly 0, then non-zero".to_string(),
                format!(
                    "{} zeros; a_(d+1) = {next:.3e} N per N m",
                    sr.mean.iter().take_while(|v| **v == 0.0).count()
                ),
                passes(zeros && next != 0.0, "pass"),
            ]);
        }
        sec.push(Block::table(t, Some("Run-time checks")));
        sec.paragraph("Test suites behind the model (run with `cargo test --release`): crates/pcs-control/tests (delay line, PID against hand-computed sequences, fuzzy test vectors, DMC on a known plant), crates/pcs-model/tests (catenary modes, multibody closure, energy, frequencies), crates/pcs-sim/tests (scenarios, closed loop, analysis), crates/pcsim/tests (SVG, report, this command). Docs: docs/multibody.md, docs/control-pid-fuzzy.md, docs/control-dmc.md, docs/statistics.md, docs/scenario.md, docs/reproduce.md.");
    }

    // Figures
    {
        let sec = rep.section("PID under delay (paper §3, Figs. 3–8)");
        for id in ["fig03", "fig04", "fig05", "fig06", "fig07", "fig08"] {
            sec.push(fig(id));
        }
    }
    {
        let sec = rep.section("Fuzzy PID (paper §4.1, Figs. 9–11, Table 1)");
        for id in ["fig09", "fig10", "fig11"] {
            sec.push(fig(id));
        }
    }
    {
        let sec = rep.section("DMC-Fuzzy-PID under delay (paper §4.2–4.3, Figs. 12–15)");
        for id in ["fig12", "fig13", "fig14", "fig15", "figS1"] {
            sec.push(fig(id));
        }
    }
    {
        let sec = rep.section("Tables");
        for (name, t, cap) in tables {
            if name == "table1" {
                let d = table1_differences();
                for (i, (_, rb)) in table1_bases().iter().enumerate() {
                    let c = if i == 0 {
                        "Table 1: the improved rule base (the paper's Table 1); rows E, columns EC, cells ΔKp/ΔKi/ΔKd.".to_string()
                    } else {
                        format!(
                            "Table 1 for comparison: the traditional rule base (Liu Jinkun); entries that differ from the improved base: ΔKp {} of 49, ΔKi {}, ΔKd {} (Fig. 9 shows the ΔKp surfaces).",
                            d[0], d[1], d[2]
                        )
                    };
                    sec.push(Block::table(table1_grid(rb), Some(&c)));
                }
            } else {
                sec.push(Block::table(t.clone(), Some(cap)));
            }
        }
    }
    {
        let sec = rep.section("Claims");
        let mut t = Table::new(["id", "claim", "paper", "measured", "holds"]);
        for c in claims {
            t.push([
                c.id.clone(),
                c.claim.clone(),
                c.paper.clone(),
                c.measured.clone(),
                if c.holds {
                    "holds".into()
                } else {
                    "fails".to_string()
                },
            ]);
        }
        sec.push(Block::table(
            t,
            Some(&format!(
                "The paper's claims, evaluated on this study (claims.json); grid: {}",
                claims.first().map_or("none", |c| c.grid.as_str())
            )),
        ));
        for c in claims {
            sec.paragraph(format!(
                "{} ({}): {}",
                c.id,
                if c.holds { "holds" } else { "fails" },
                c.why
            ));
        }
        if figs.iter().any(|f| f.0 == "figS2") {
            sec.paragraph("Why claims fail: Fig. S2 shows the sensitivity of the paper's PID on this plant. Where |S| exceeds 1 at the frequencies that carry the contact-force fluctuation (the span-passing frequency and its harmonics), feedback amplifies σ instead of reducing it, and each millisecond of delay adds phase lag that raises |S| further.");
            sec.push(fig("figS2"));
        }
    }
    {
        let sec = rep.section("Findings");
        for p in findings(st, claims) {
            sec.paragraph(p);
        }
    }
    {
        let sec = rep.section("Beyond the paper: repetitive control");
        for b in beyond_section(st, long) {
            sec.push(b);
        }
    }
    {
        let sec = rep.section("Exploration (not the paper's plant)");
        sec.paragraph("Not part of the reproduction and not used by any claim. The same controllers with the same gains on a different plant: the lumped three-mass DSA250 pantograph (pantograph.preset = dsa250) with the control acting as a force on the pan-head (control.acts_on = head, force = torque / lever, the multibody lever), on the same catenary. Range searched: this one configuration, at 0 ms and at 20 ms + 20 ms; nothing was tuned.");
        let ok_sigma = |r: &(K, f64, Verdict, f64)| r.2.is_ok().then_some(r.3);
        let s0 = ex.rows.iter().find(|r| r.0 == K::None).and_then(ok_sigma);
        let mut t = Table::new(["controller", "delay", "σ (N)", "change (%)"]);
        for r in &ex.rows {
            let (k, d, v, sd) = *r;
            t.push([
                label(k).to_string(),
                if d == 0.0 {
                    "none".to_string()
                } else {
                    format!("{d} ms + {d} ms")
                },
                if v.is_ok() { fmt3(sd) } else { v.name().into() },
                match (v.is_ok(), s0) {
                    (true, Some(z)) => format!("{:+.2}", 100.0 * (sd - z) / z),
                    (false, _) => v.name().into(),
                    _ => "–".into(),
                },
            ]);
        }
        sec.push(Block::table(
            t,
            Some("DSA250 lumped, control force on the head (cells that are not numbers: the run's verdict)"),
        ));
        let pid0 = ex
            .rows
            .iter()
            .find(|r| r.0 == K::Pid && r.1 == 0.0)
            .and_then(ok_sigma);
        let studied = match (
            st.sigma(K::Pid, M::None, 0.0),
            st.uncontrolled().and_then(|r| r.ok_std_n()),
        ) {
            (Sigma::Value(v), Some(z0)) => format!(
                "{} it ({z0:.2} N → {v:.2} N)",
                if v < z0 { "reduces" } else { "raises" }
            ),
            (other, _) => format!("has no σ (verdict {})", sigma_cell(other)),
        };
        if let (Some(z), Some(p)) = (s0, pid0) {
            sec.paragraph(format!(
                "Found: on this plant the PID without delay {} σ from {z:.2} N to {p:.2} N ({:+.1} %), whereas on the studied plant it {studied}.",
                if p < z { "reduces" } else { "raises" },
                100.0 * (p - z) / z,
            ));
        }
    }
    {
        let sec = rep.section("Reproducing");
        sec.push(Block::Preformatted("cargo run --release -- reproduce            # full grid, writes out/reproduce\ncargo run --release -- reproduce --quick    # repetitive controller on 0, 10, 20, 30 ms only\ncargo run --release -- reproduce --scenario my-plant.toml --set train.speed_kmh=250   # the study on another plant\nscripts/check-report.sh out/reproduce       # headless-Chromium check of report.html".into()));
        sec.paragraph("Files: figures/fig01–fig15.svg, figS1.svg (and figS2.svg when a claim fails), tables/table1–4.csv/.md, results.csv (every case), claims.json, report.html, report.md. Formats and criteria: docs/reproduce.md.");
    }
    rep
}

/// Sentences generated from the measured numbers only (σ of `ok` runs; every other run by its
/// verdict).
fn findings(st: &Study, claims: &[Claim]) -> Vec<String> {
    use DelayMode as M;
    let mut v = Vec::new();
    let Some(s0) = st.uncontrolled().and_then(|r| r.ok_std_n()) else {
        return vec![format!(
            "The uncontrolled run's verdict is {}: there is no reference σ, so no finding on σ can be drawn.",
            st.uncontrolled().map_or("not run".to_string(), |r| r.verdict.to_string())
        )];
    };
    let (mut red, mut rai, mut bad) = (Vec::new(), Vec::new(), Vec::new());
    for k in CONTROLLED {
        match st.sigma(k, M::None, 0.0) {
            Sigma::Value(x) if x < s0 => red.push(format!(
                "{} ({x:.2} N, {:+.1} %)",
                label(k),
                st.change_pct(x)
            )),
            Sigma::Value(x) => rai.push(format!(
                "{} ({x:.2} N, {:+.1} %)",
                label(k),
                st.change_pct(x)
            )),
            other => bad.push(format!("{} ({})", label(k), sigma_cell(other))),
        }
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    v.push(format!(
        "Without delay the uncontrolled σ is {s0:.2} N. Controllers that reduce it: {}. Controllers that raise it: {}. Runs without a valid σ (verdict not ok): {}.",
        list(&red),
        list(&rai),
        list(&bad)
    ));
    if let Some(n) = dmc_equals_improved_note(st) {
        v.push(n);
    }
    for k in CONTROLLED {
        let delays = if k == ControllerKind::Repetitive {
            &st.repetitive_delays_ms
        } else {
            &st.delays_ms
        };
        let rows: Vec<&CaseResult> = st
            .grid()
            .filter(|r| r.controller == k && r.delay_mode != M::None)
            .collect();
        let parts: Vec<String> = DelayMode::MODES
            .iter()
            .map(|&m| {
                match delays.iter().find_map(|&d| match st.sigma(k, m, d) {
                    Sigma::NotOk(vd) => Some((d, vd)),
                    _ => None,
                }) {
                    Some((d, vd)) => format!("{} first not ok at {d} ms ({vd})", m.name()),
                    None => format!(
                        "{} ok up to {} ms",
                        m.name(),
                        delays.last().copied().unwrap_or(0.0)
                    ),
                }
            })
            .collect();
        let below = rows
            .iter()
            .filter(|r| r.ok_std_n().is_some_and(|x| x < s0))
            .count();
        v.push(format!(
            "{}: verdicts over its {} delayed runs: {} ({}); it reduces σ below the uncontrolled value at {below} of them.",
            label(k),
            rows.len(),
            verdict_counts(rows.iter().map(|r| r.verdict)),
            parts.join("; "),
        ));
    }
    let h = HEADLINE_DELAY_MS;
    let at: Vec<String> = CONTROLLED
        .iter()
        .map(|&k| match st.sigma(k, M::Both, h) {
            Sigma::Value(x) => format!("{} {x:.2} N ({:+.1} %)", label(k), st.change_pct(x)),
            other => format!("{} {}", label(k), sigma_cell(other)),
        })
        .collect();
    v.push(format!("At {h} ms + {h} ms: {}.", at.join(", ")));
    let held: Vec<&str> = claims
        .iter()
        .filter(|c| c.holds)
        .map(|c| c.id.as_str())
        .collect();
    let failed: Vec<&str> = claims
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.id.as_str())
        .collect();
    v.push(format!(
        "Of the paper's claims, {} hold ({}) and {} fail ({}) on this plant with the paper's gains.",
        held.len(),
        if held.is_empty() { "none".into() } else { held.join(", ") },
        failed.len(),
        if failed.is_empty() { "none".into() } else { failed.join(", ") }
    ));
    v
}

// ---------------------------------------------------------------- README

/// The headline block (Markdown) for the README; `figure` is the figure's path relative to the
/// README.
pub fn headline_markdown(st: &Study, claims: &[Claim], figure: &str, quick: bool) -> String {
    let mut t = Table::new(["claim", "paper", "measured", "holds"]);
    for id in ["C1", "C5", "C7", "C8"] {
        if let Some(c) = claims.iter().find(|c| c.id == id) {
            t.push([
                format!("{}: {}", c.id, c.claim),
                c.paper.clone(),
                c.measured.clone(),
                if c.holds {
                    "yes".into()
                } else {
                    "no".to_string()
                },
            ]);
        }
    }
    let mut s2 = Table::new([
        "controller",
        "σ, no delay (N)",
        "change (%)",
        "σ, 20 ms + 20 ms (N)",
        "change (%)",
    ]);
    for k in study::STUDY_CONTROLLERS {
        let a = st.sigma(k, DelayMode::None, 0.0);
        let b = st.sigma(k, DelayMode::Both, HEADLINE_DELAY_MS);
        s2.push([
            label(k).to_string(),
            sigma_cell(a),
            change_cell(st, a),
            sigma_cell(b),
            change_cell(st, b),
        ]);
    }
    let held = claims.iter().filter(|c| c.holds).count();
    let shown = t.rows.len();
    let mut notes = vec![format!(
        "The first table shows the {shown} claims that the paper states with a number or a figure of σ; {held} of the paper's 10 claims hold (all ten, with their criteria, in the report `out/reproduce/report.html`). A cell that is not a number is the run's verdict (contact-loss, growing, diverged): the run has no σ that a claim may use ([docs/outputs.md](docs/outputs.md))."
    )];
    // What the figure shows at every delay, in words (a run that is not ok has no point, only
    // a glyph for its verdict).
    notes.push(format!(
        "The figure: σ of the 20 Hz contact force against the delay of the sensor, the actuator or each, with the uncontrolled σ as a line; only a run whose verdict is ok has a point, any other is a glyph for its verdict in the \"no value\" strip above the plot. PID: {}. Repetitive (dashed): {}.",
        crate::figures::study::verdicts_by_delay(st, ControllerKind::Pid),
        crate::figures::study::verdicts_by_delay(st, ControllerKind::Repetitive)
    ));
    if let Some(n) = dmc_equals_improved_note(st) {
        notes.push(n);
    }
    format!(
        "{HEADLINE_START}\n<!-- generated by `pcsim reproduce{} --readme`; do not edit by hand -->\n\n{}\n{}\n![Fig. 8: σ with PID against the delay]({figure})\n\n{}\n{HEADLINE_END}",
        if quick { " --quick" } else { "" },
        t.to_markdown(),
        s2.to_markdown(),
        notes.join("\n\n")
    )
}

fn write_readme(
    path: &Path,
    text: &str,
    st: &Study,
    claims: &[Claim],
    figs: &[(String, String, String)],
) -> Result<(), CliError> {
    let (before, after) = split_headline(text).ok_or_else(|| {
        CliError::Input(format!(
            "--readme {}: headline markers vanished",
            path.display()
        ))
    })?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let fig_rel = "docs/figures/headline.svg";
    let fig_path = dir.join(fig_rel);
    if let Some(p) = fig_path.parent() {
        io::ensure_dir(p)?;
    }
    let svg = figs
        .iter()
        .find(|f| f.0 == "fig08")
        .map(|f| f.1.clone())
        .unwrap_or_default();
    io::atomic_write(&fig_path, svg.as_bytes())?;
    let quick = st.repetitive_delays_ms.len() < study::FULL_DELAYS_MS.len() - 1;
    let new = format!(
        "{before}{}{after}",
        headline_markdown(st, claims, fig_rel, quick)
    );
    io::atomic_write(path, new.as_bytes())?;
    Ok(())
}
