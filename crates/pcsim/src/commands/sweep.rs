//! `pcsim sweep` and `pcsim merge`: the files of a sweep (docs/sweeps.md).
//!
//! A sweep directory holds
//! - `sweep.json`: the manifest (number of cases, shard, fingerprint of the cases), written
//!   before any case runs, so that `--resume` and `merge` can tell the same sweep from another;
//! - `cases/NNNN.csv`: one finished case each (header and one row, `change_pct` empty), written
//!   atomically the moment the case finishes;
//! - `results.csv`: every case of the shard in case order with `change_pct`, written atomically
//!   from the case files once all of them exist;
//! - with several pantographs (`[[train.pantographs]]`), `cases/NNNN.pantographs.csv` beside each
//!   case file (written before it) and `pantographs.csv`: one row per pantograph of each case
//!   ([`PANTOGRAPH_HEADER`]), in case order.
//!
//! An interrupted sweep (Ctrl-C, a killed job, a `stop` file in the directory) therefore leaves
//! only complete files, and `--resume` runs only the cases that have no case file.

use crate::common::{verdict_counts, CliError, ScenarioArgs};
use crate::formats::{tables, Format};
use crate::io;
use anyhow::Context;
use pcs_sim::case::{PantographRow, PANTOGRAPH_HEADER};
use pcs_sim::grid::JobObserver;
use pcs_sim::sweep::{self, CaseResult, Shard, SweepSpec, HEADER};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Version of the manifest and row format.
const FORMAT: u32 = 1;

/// `pcsim sweep`: controllers × delay mode × delay over a scenario.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// Sweep spec (TOML: `controllers`, `modes`, `delays_ms`, `set`); the default sweep when
    /// absent.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// The base scenario and its overrides (applied after the spec's `set`).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Worker threads (0: one per core).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub jobs: usize,
    /// Run only slice K of N (cases with index mod N = K − 1, and the baseline).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Keep the finished cases in DIR and run only the missing ones.
    #[arg(long)]
    pub resume: bool,
    /// Run at most N cases in this invocation (then stop; finish later with `--resume`).
    #[arg(long, value_name = "N")]
    pub limit: Option<usize>,
    /// The formats of the results table (`--format`).
    #[command(flatten)]
    pub format: ResultsFormatArgs,
}

/// The file formats of a results table (`pcsim sweep`, `merge`, `reproduce`).
#[derive(Debug, Clone, clap::Args)]
pub struct ResultsFormatArgs {
    /// Formats of the results table: a comma-separated list of csv, npz (results.npz, NumPy),
    /// mat (results.mat, MATLAB). results.csv is always written (merge and plot --sweep read
    /// it); the others are written beside it.
    #[arg(long = "format", value_name = "FORMATS", default_value = "csv")]
    pub format: String,
}

impl Default for ResultsFormatArgs {
    fn default() -> Self {
        ResultsFormatArgs {
            format: "csv".into(),
        }
    }
}

impl ResultsFormatArgs {
    /// The formats, csv always among them.
    pub fn formats(&self) -> Result<Vec<Format>, CliError> {
        let mut f = Format::parse_list("--format", &self.format, false).map_err(CliError::Input)?;
        if !f.contains(&Format::Csv) {
            f.insert(0, Format::Csv);
        }
        Ok(f)
    }
}

/// Writes `DIR/results.npz` and `DIR/results.mat` for the binary formats in `formats` (the CSV
/// is written by the caller) and removes those of an earlier run in a format not asked for
/// now; returns the paths written.
pub fn write_results_binary(
    dir: &Path,
    rows: &[&CaseResult],
    formats: &[Format],
) -> Result<Vec<PathBuf>, CliError> {
    let written = tables::write_results_binary(dir, rows, formats)
        .with_context(|| format!("writing the results table in {}", dir.display()))?;
    remove_stale_results(dir, formats)?;
    Ok(written)
}

/// Removes `DIR/results.npz` / `.mat` (every format but CSV) of an earlier run when `formats`
/// does not hold them.
fn remove_stale_results(dir: &Path, formats: &[Format]) -> Result<(), CliError> {
    for f in Format::ALL.into_iter().filter(|f| *f != Format::Csv) {
        let p = dir.join(format!("results.{f}"));
        if !formats.contains(&f) && p.is_file() {
            std::fs::remove_file(&p)
                .with_context(|| format!("removing {} of an earlier run", p.display()))?;
        }
    }
    Ok(())
}

/// `pcsim merge`: join the `results.csv` of shard directories into one.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Output directory of the merged sweep.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The shard directories (each with `sweep.json` and `results.csv`).
    #[arg(required = true, value_name = "SHARD_DIR")]
    pub shards: Vec<PathBuf>,
    /// The formats of the results table (`--format`).
    #[command(flatten)]
    pub format: ResultsFormatArgs,
}

/// The manifest `sweep.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Format version.
    pub format: u32,
    /// Number of cases of the whole sweep (all shards).
    pub cases: usize,
    /// The shard this directory holds, `K/N`.
    pub shard: String,
    /// Fingerprint of the cases (hex), see `pcs_sim::sweep::fingerprint`.
    pub fingerprint: String,
}

fn input(e: impl std::fmt::Display) -> CliError {
    CliError::Input(e.to_string())
}

/// Reads a sweep result file (header [`HEADER`], then rows); errors name the file, the line,
/// and the column and value that are wrong.
pub fn read_rows(path: &Path) -> Result<Vec<CaseResult>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let table = pcs_sim::table::CsvTable::parse(&text, pcs_sim::table::ReadOptions::default())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if table.header.iter().map(String::as_str).ne(HEADER) {
        return Err(format!(
            "{}: not a sweep result file (expected the header {})",
            path.display(),
            HEADER.join(",")
        ));
    }
    table
        .rows
        .iter()
        .map(|(line, r)| {
            CaseResult::from_record(r).map_err(|e| format!("{}: line {line}: {e}", path.display()))
        })
        .collect()
}

fn rows_text(rows: &[CaseResult], blank_change: bool) -> String {
    let mut s = io::csv_line(&HEADER);
    for r in rows {
        let mut rec = r.to_record();
        if blank_change {
            rec[pcs_sim::case::CHANGE_PCT_COLUMN].clear();
        }
        s.push_str(&io::csv_line(&rec));
    }
    s
}

fn write_rows(path: &Path, rows: &[CaseResult]) -> Result<(), CliError> {
    io::atomic_write(path, rows_text(rows, false).as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn case_file(dir: &Path, index: usize) -> PathBuf {
    dir.join(format!("{index:04}.csv"))
}

/// The pantographs' rows of case `index` (several pantographs only).
fn pantograph_case_file(dir: &Path, index: usize) -> PathBuf {
    dir.join(format!("{index:04}.pantographs.csv"))
}

/// Reads a `pantographs.csv` (header [`PANTOGRAPH_HEADER`], then rows); errors name the file,
/// the line, and the column and value that are wrong.
pub fn read_pantograph_rows(path: &Path) -> Result<Vec<PantographRow>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let table = pcs_sim::table::CsvTable::parse(&text, pcs_sim::table::ReadOptions::default())
        .map_err(|e| format!("{}: {e}", path.display()))?;
    if table
        .header
        .iter()
        .map(String::as_str)
        .ne(PANTOGRAPH_HEADER)
    {
        return Err(format!(
            "{}: not a pantographs file (expected the header {})",
            path.display(),
            PANTOGRAPH_HEADER.join(",")
        ));
    }
    table
        .rows
        .iter()
        .map(|(line, r)| {
            PantographRow::from_record(r)
                .map_err(|e| format!("{}: line {line}: {e}", path.display()))
        })
        .collect()
}

fn pantograph_rows_text(rows: &[PantographRow]) -> String {
    let mut s = io::csv_line(&PANTOGRAPH_HEADER);
    for r in rows {
        s.push_str(&io::csv_line(&r.to_record()));
    }
    s
}

/// Writes `pantographs.csv` in `out` when any row has pantographs (else removes a stale one);
/// returns its path when written.
fn write_pantograph_rows(out: &Path, rows: &[PantographRow]) -> Result<Option<PathBuf>, CliError> {
    let path = out.join("pantographs.csv");
    if rows.is_empty() {
        if path.exists() {
            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
        }
        return Ok(None);
    }
    io::atomic_write(&path, pantograph_rows_text(rows).as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(Some(path))
}

/// The pantographs' case files (`NNNN.pantographs.csv`) in `dir`.
fn pantograph_case_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    if !dir.is_dir() {
        return Ok(out);
    }
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if let Some(stem) = name.strip_suffix(".pantographs.csv") {
            if stem.len() >= 4 && stem.bytes().all(|b| b.is_ascii_digit()) {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Case files by index, and leftover temporaries.
type CaseDirListing = (Vec<(usize, PathBuf)>, Vec<PathBuf>);

/// Case files (`NNNN.csv`) and leftover temporaries (`.NNNN.csv.tmp.*`) in `dir`.
fn list_case_dir(dir: &Path) -> std::io::Result<CaseDirListing> {
    let mut files = Vec::new();
    let mut temps = Vec::new();
    if !dir.is_dir() {
        return Ok((files, temps));
    }
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            continue;
        };
        if name.starts_with('.') && name.contains(".csv.tmp.") {
            temps.push(path);
        } else if let Some(stem) = name.strip_suffix(".csv") {
            if stem.len() >= 4 && stem.bytes().all(|b| b.is_ascii_digit()) {
                if let Ok(i) = stem.parse() {
                    files.push((i, path));
                }
            }
        }
    }
    files.sort();
    temps.sort();
    Ok((files, temps))
}

fn read_manifest(dir: &Path) -> Result<Option<Manifest>, CliError> {
    let path = dir.join("sweep.json");
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| input(format!("{}: not a sweep manifest: {e}", path.display())))
}

/// A hand-drawn progress bar on stderr, only when stderr is a terminal.
struct Progress {
    tty: bool,
    start: Instant,
    /// Cases already finished before this invocation (resume), and the shard's total.
    before: usize,
    total: usize,
    last: Mutex<f64>,
}

impl Progress {
    fn new(before: usize, total: usize) -> Self {
        Progress {
            tty: std::io::stderr().is_terminal(),
            start: Instant::now(),
            before,
            total,
            last: Mutex::new(f64::NEG_INFINITY),
        }
    }

    fn draw(&self, ran: usize, to_run: usize, force: bool) {
        if !self.tty {
            return;
        }
        let t = self.start.elapsed().as_secs_f64();
        {
            let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
            if !force && t - *last < 0.1 && ran < to_run {
                return;
            }
            *last = t;
        }
        let done = self.before + ran;
        const W: usize = 30;
        let filled = (W * done).checked_div(self.total).unwrap_or(W);
        let eta = if ran > 0 && to_run > ran {
            format!(", ETA {:.0} s", t / ran as f64 * (to_run - ran) as f64)
        } else {
            String::new()
        };
        let mut err = std::io::stderr().lock();
        let _ = write!(
            err,
            "\r[{}{}] {done}/{} cases, {t:.1} s elapsed{eta}\x1b[K",
            "#".repeat(filled),
            ".".repeat(W - filled),
            self.total
        );
        let _ = err.flush();
    }

    fn finish(&self) {
        if self.tty {
            eprintln!();
        }
    }
}

/// Writes each finished case to its file and draws the progress bar.
struct CaseWriter<'a> {
    dir: &'a Path,
    stop_file: PathBuf,
    progress: &'a Progress,
    to_run: usize,
    error: Mutex<Option<String>>,
}

impl JobObserver<CaseResult> for CaseWriter<'_> {
    fn finished(&self, _case: usize, r: &CaseResult, done: usize, _total: usize) {
        // The pantographs' rows first: a case file on disk means its case is complete.
        if !r.pantographs.is_empty() {
            let path = pantograph_case_file(self.dir, r.case);
            let text = pantograph_rows_text(&r.pantographs);
            if let Err(e) = io::atomic_write(&path, text.as_bytes()) {
                let mut err = self.error.lock().unwrap_or_else(|e| e.into_inner());
                err.get_or_insert_with(|| format!("writing {}: {e}", path.display()));
                return;
            }
        }
        let path = case_file(self.dir, r.case);
        let text = rows_text(std::slice::from_ref(r), true);
        if let Err(e) = io::atomic_write(&path, text.as_bytes()) {
            let mut err = self.error.lock().unwrap_or_else(|e| e.into_inner());
            err.get_or_insert_with(|| format!("writing {}: {e}", path.display()));
        }
        self.progress.draw(done, self.to_run, false);
    }

    fn stop_requested(&self) -> bool {
        self.error.lock().map(|e| e.is_some()).unwrap_or(true)
            || self.stop_file.exists()
            || crate::signal::interrupted()
    }
}

/// `pcsim sweep`: expands the spec over the scenario, runs the shard's missing cases in
/// parallel, writes each case file as it finishes and `results.csv` at the end. Cases whose
/// verdict is not `ok` are rows (exit 0, with a warning); bad input is exit code 2.
pub fn sweep(args: &SweepArgs) -> Result<(), CliError> {
    let formats = args.format.formats()?;
    let spec = match &args.spec {
        Some(p) => SweepSpec::load(p).map_err(input)?,
        None => SweepSpec::default(),
    };
    let mut sets = spec.overrides().map_err(input)?;
    for a in &args.scenario.set {
        sets.push(pcs_sim::scenario::parse_set(a).map_err(input)?);
    }
    let base =
        pcs_sim::scenario::Scenario::load_with_overrides(args.scenario.scenario.as_deref(), &sets)
            .map_err(input)?;
    let shard: Shard = match &args.shard {
        Some(s) => sweep::parse_shard(s).map_err(input)?,
        None => Shard::ALL,
    };
    let all = sweep::cases(&spec, &base);
    let manifest = Manifest {
        format: FORMAT,
        cases: all.len(),
        shard: shard.to_string(),
        fingerprint: format!("{:016x}", sweep::fingerprint(&all)),
    };
    let out = &args.out;
    let cases_dir = out.join("cases");
    io::ensure_dir(&cases_dir).with_context(|| format!("creating {}", cases_dir.display()))?;
    let stop_file = out.join("stop");
    let _ = std::fs::remove_file(&stop_file);
    let (files, temps) =
        list_case_dir(&cases_dir).with_context(|| format!("listing {}", cases_dir.display()))?;
    for t in temps {
        // Half-written leftovers of an interrupted run: never a result.
        let _ = std::fs::remove_file(t);
    }
    let mut done: Vec<Option<CaseResult>> = vec![None; all.len()];
    if args.resume {
        match read_manifest(out)? {
            Some(m) if m == manifest => {}
            Some(m) => {
                return Err(input(format!(
                    "--resume: {} holds a different sweep ({} cases, shard {}, fingerprint {}) \
                     than this one ({} cases, shard {}, fingerprint {}); use another --out or \
                     drop --resume",
                    out.display(),
                    m.cases,
                    m.shard,
                    m.fingerprint,
                    manifest.cases,
                    manifest.shard,
                    manifest.fingerprint
                )))
            }
            None if !files.is_empty() => {
                return Err(input(format!(
                    "--resume: {} has case files but no sweep.json; use another --out",
                    out.display()
                )))
            }
            None => {}
        }
        for (i, path) in &files {
            // Its pantographs file, when there is one, must be whole and of this case too (the
            // sweep's pantographs.csv is assembled from it).
            let pants = pantograph_case_file(&cases_dir, *i);
            let pants_ok = !pants.exists()
                || read_pantograph_rows(&pants)
                    .is_ok_and(|p| !p.is_empty() && p.iter().all(|r| r.case == *i));
            match read_rows(path) {
                Ok(rows) if rows.len() == 1 && rows[0].case == *i && *i < all.len() && pants_ok => {
                    done[*i] = rows.into_iter().next();
                }
                _ => eprintln!(
                    "note: {} is not a valid case file; rerunning",
                    path.display()
                ),
            }
        }
    } else {
        for (_, path) in &files {
            std::fs::remove_file(path).with_context(|| format!("removing {}", path.display()))?;
        }
        // A pantographs file without its case file (a sweep stopped between the two writes)
        // would otherwise be read into this sweep's pantographs.csv.
        for p in pantograph_case_files(&cases_dir)
            .with_context(|| format!("listing {}", cases_dir.display()))?
        {
            std::fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
        }
        for name in ["results.csv", "pantographs.csv"] {
            let results = out.join(name);
            if results.exists() {
                std::fs::remove_file(&results)
                    .with_context(|| format!("removing {}", results.display()))?;
            }
        }
        remove_stale_results(out, &[])?;
    }
    io::write_json(&out.join("sweep.json"), &manifest)
        .with_context(|| format!("writing {}", out.join("sweep.json").display()))?;

    let is_done = |i: usize| done[i].is_some();
    let grid = sweep::shard_grid(shard, args.jobs)
        .resume(&is_done)
        .limit(args.limit);
    let mine = grid.members(all.len());
    let to_run = grid.selected(all.len()).len();
    let before = mine.iter().filter(|&&i| is_done(i)).count();
    let progress = Progress::new(before, mine.len());
    let writer = CaseWriter {
        dir: &cases_dir,
        stop_file,
        progress: &progress,
        to_run,
        error: Mutex::new(None),
    };
    progress.draw(0, to_run, true);
    crate::signal::install();
    let ran = sweep::run_on(&all, &grid, &writer);
    progress.finish();
    if let Some(e) = writer
        .error
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .take()
    {
        return Err(CliError::Other(anyhow::anyhow!(e)));
    }
    let finished = before + ran.len();
    if finished < mine.len() && crate::signal::interrupted() {
        return Err(CliError::Interrupted(format!(
            "interrupted: {finished} of {} cases done in {}; finish with --resume",
            mine.len(),
            out.display()
        )));
    }
    if finished < mine.len() {
        println!(
            "pcsim sweep: {finished} of {} cases done in {}; finish with --resume",
            mine.len(),
            out.display()
        );
        return Ok(());
    }
    // results.csv is assembled from the case files on disk, which are the record of the sweep.
    let mut rows = Vec::with_capacity(mine.len());
    let mut pantographs = Vec::new();
    for &i in &mine {
        let path = case_file(&cases_dir, i);
        let mut r = read_rows(&path).map_err(|e| CliError::Other(anyhow::anyhow!(e)))?;
        rows.append(&mut r);
        let path = pantograph_case_file(&cases_dir, i);
        if path.exists() {
            let mut p =
                read_pantograph_rows(&path).map_err(|e| CliError::Other(anyhow::anyhow!(e)))?;
            pantographs.append(&mut p);
        }
    }
    sweep::finalize(&mut rows);
    // results.csv last: `merge` takes a directory with it for a finished shard.
    let mut extra = write_results_binary(out, &rows.iter().collect::<Vec<_>>(), &formats)?;
    extra.extend(write_pantograph_rows(out, &pantographs)?);
    let results = out.join("results.csv");
    write_rows(&results, &rows)?;
    println!(
        "pcsim sweep: {} cases (shard {shard} of {}; verdicts: {}), ran {} now; wrote {}",
        rows.len(),
        all.len(),
        verdict_counts(rows.iter().map(|r| r.verdict)),
        ran.len(),
        std::iter::once(&results)
            .chain(&extra)
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let not_ok = rows.iter().filter(|r| !r.stable()).count();
    if not_ok > 0 {
        eprintln!(
            "warning: {not_ok} of {} cases have a verdict other than ok: their σ is not a valid measurement (column `verdict`, reason in `reason`)",
            rows.len()
        );
    }
    Ok(())
}

/// `pcsim merge`: checks that the shard directories hold slices of one sweep, joins their rows
/// in case order (the baseline, run in every shard, once), recomputes `change_pct` and writes
/// `DIR/results.csv` and `DIR/sweep.json`.
pub fn merge(args: &MergeArgs) -> Result<(), CliError> {
    let formats = args.format.formats()?;
    let mut first: Option<(PathBuf, Manifest)> = None;
    let mut parts = Vec::new();
    let mut pantographs: Vec<PantographRow> = Vec::new();
    let mut with_pantographs: Vec<(&PathBuf, bool)> = Vec::new();
    for dir in &args.shards {
        let m = read_manifest(dir)?.ok_or_else(|| {
            input(format!(
                "{} is not a sweep directory (no sweep.json)",
                dir.display()
            ))
        })?;
        let results = dir.join("results.csv");
        if !results.exists() {
            return Err(input(format!(
                "{} is unfinished (no results.csv); finish it with `pcsim sweep --resume`",
                dir.display()
            )));
        }
        match &first {
            Some((d0, m0)) if (m0.cases, &m0.fingerprint) != (m.cases, &m.fingerprint) => {
                return Err(input(format!(
                    "{} and {} hold different sweeps (fingerprints {} and {})",
                    d0.display(),
                    dir.display(),
                    m0.fingerprint,
                    m.fingerprint
                )))
            }
            Some(_) => {}
            None => first = Some((dir.clone(), m.clone())),
        }
        parts.push(read_rows(&results).map_err(input)?);
        let p = dir.join("pantographs.csv");
        if p.exists() {
            pantographs.extend(read_pantograph_rows(&p).map_err(input)?);
        }
        with_pantographs.push((dir, p.exists()));
    }
    // Every shard runs the baseline, so with several pantographs every finished shard has
    // pantographs.csv (written before its results.csv).
    if let (Some((has, _)), Some((lacks, _))) = (
        with_pantographs.iter().find(|(_, h)| *h),
        with_pantographs.iter().find(|(_, h)| !*h),
    ) {
        return Err(input(format!(
            "{} has no pantographs.csv, {} has: finish it with `pcsim sweep --resume`",
            lacks.display(),
            has.display()
        )));
    }
    let Some((_, m0)) = first else {
        return Err(input("merge: no shard directories given"));
    };
    let rows = sweep::merge(parts, m0.cases).map_err(input)?;
    io::ensure_dir(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut extra = write_results_binary(&args.out, &rows.iter().collect::<Vec<_>>(), &formats)?;
    // Each pantograph's rows in case order; the baseline, run in every shard, once.
    pantographs.sort_by_key(|r| (r.case, r.pantograph));
    pantographs.dedup_by_key(|r| (r.case, r.pantograph));
    extra.extend(write_pantograph_rows(&args.out, &pantographs)?);
    let results = args.out.join("results.csv");
    write_rows(&results, &rows)?;
    let manifest = Manifest {
        shard: Shard::ALL.to_string(),
        ..m0
    };
    io::write_json(&args.out.join("sweep.json"), &manifest)
        .with_context(|| format!("writing {}", args.out.join("sweep.json").display()))?;
    println!(
        "pcsim merge: {} cases from {} shard directories; wrote {}",
        rows.len(),
        args.shards.len(),
        std::iter::once(&results)
            .chain(&extra)
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
