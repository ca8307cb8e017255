//! Fuzz target for the scenario parser and validator.
//!
//! A seeded generator (`pcs_model::rng::SplitMix64`, no new dependency: cargo-fuzz needs
//! nightly) writes arbitrary and near-valid TOML: a valid scenario with one field mutated (wrong
//! type, negative, zero, NaN/inf, huge, empty string, unknown key or section, wrong array
//! length, bad enum, bad rule-table token, duplicate key), a truncated file, random bytes, or a
//! random structure of tables. Each input goes to `Scenario::from_toml_str`, and a mutated
//! field also as a `--set` override to `Scenario::from_toml_with_overrides(None, &[(k, v)])`.
//! Inputs that validate are shrunk to at most 6 spans and built (`build::catenary`,
//! `build::pantograph`, `build::plant`, the initial state and a few plant steps).
//!
//! Asserted, for every input: no panic (`catch_unwind`); every rejected input's message names a
//! field (a dotted key such as `catenary.spans`, or the `--set` argument) or says where the TOML
//! is malformed (line and column); no Rust type name (`u32`, `f64`, `struct`) leaks into a
//! message. The corpus in `tests/fuzz_corpus/` is replayed with its expected outcome.
//!
//! Fast run (in the normal suite): `cargo test --release -p pcs-sim --test fuzz_scenario`.
//! Long run: `PCSIM_FUZZ_SECONDS=600 cargo test --release -p pcs-sim --test fuzz_scenario --
//! --ignored --nocapture` (also `PCSIM_FUZZ_CASES` and `PCSIM_FUZZ_SEED`); figures are in
//! `docs/reliability.md`.

use pcs_model::rng::SplitMix64;
use pcs_sim::build;
use pcs_sim::run;
use pcs_sim::scenario::{Scenario, ScenarioError};
use pcs_sim::session::Session;
use pcs_sim::SimError;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The scenario's sections, from the field table (`pcs_sim::scenario::schema::SECTIONS`).
static SECTIONS: std::sync::LazyLock<Vec<&'static str>> = std::sync::LazyLock::new(|| {
    pcs_sim::scenario::schema::SECTIONS
        .iter()
        .map(|(s, _)| *s)
        .collect()
});

/// What a key holds, for generating valid and mutated values.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Kind {
    /// A float in [lo, hi].
    Float(f64, f64),
    /// An unsigned integer in [lo, hi].
    UInt(u64, u64),
    /// A boolean.
    Bool,
    /// One of these names.
    Enum(&'static [&'static str]),
    /// An array of floats (the lumped pantograph arrays).
    FloatArray,
    /// A fuzzy rule table (7 strings of 7 terms).
    Rules,
    /// A list of `[from, to]` frequency bands.
    Bands,
    /// A string (a path).
    Text,
}

/// Every key of the scenario, from the field table (`pcs_sim::scenario::schema::FIELDS`), with
/// its kind and the range of a harmless valid value. A handful of keys get a narrower range than
/// the table's (so that most generated scenarios stay small and fast to build); every other key
/// is drawn around its default within the table's range. The test
/// `every_key_of_the_table_is_generated` checks that no key escapes.
fn keys() -> &'static [(&'static str, Kind)] {
    use pcs_sim::scenario::schema::{Range, Ty, Value, FIELDS};
    static KEYS: std::sync::OnceLock<Vec<(&'static str, Kind)>> = std::sync::OnceLock::new();
    KEYS.get_or_init(|| {
        let narrow: &[(&str, Kind)] = &[
            ("catenary.spans", Kind::UInt(2, 12)),
            ("catenary.k_eq_n_per_m", Kind::Float(1.0e4, 1.0e8)),
            ("catenary.joint_offset_m", Kind::Float(0.0, 5.0)),
            ("train.speed_kmh", Kind::Float(80.0, 300.0)),
            ("train.end_speed_kmh", Kind::Float(80.0, 300.0)),
            ("train.start_m", Kind::Float(0.0, 1.0)),
            ("contact.stiffness_n_per_m", Kind::Float(2.0e4, 2.0e5)),
            ("solver.dt_s", Kind::Float(1.0e-4, 1.0e-3)),
            ("solver.modes", Kind::UInt(12, 40)),
            ("solver.mode_cutoff_hz", Kind::Float(40.0, 200.0)),
            ("solver.elements_per_span", Kind::UInt(2, 12)),
            ("stats.skip_start_spans", Kind::UInt(0, 1)),
            ("stats.skip_end_spans", Kind::UInt(0, 1)),
            ("stats.cutoff_hz", Kind::Float(5.0, 40.0)),
            ("control.sample_time_ms", Kind::Float(1.0, 1.0)),
            ("control.sensor_delay_ms", Kind::UInt(0, 0)),
            ("control.actuator_delay_ms", Kind::UInt(0, 0)),
            ("control.anti_alias_hz", Kind::Float(50.0, 400.0)),
            ("control.dmc.model_horizon", Kind::UInt(40, 200)),
            ("control.dmc.prediction_horizon", Kind::UInt(10, 40)),
            ("control.dmc.control_horizon", Kind::UInt(1, 10)),
            ("control.dmc.identification_steps", Kind::UInt(50, 400)),
            ("control.repetitive.harmonics", Kind::UInt(1, 256)),
            ("control.ilc.trips", Kind::UInt(0, 2)),
            ("control.ilc.low_cut_hz", Kind::Float(0.0, 0.9)),
            ("control.ilc.pass_hz", Kind::Float(1.0, 15.0)),
            ("control.ilc.stop_hz", Kind::Float(16.0, 40.0)),
            ("output.trace_every", Kind::UInt(1, 10)),
        ];
        let d = Scenario::default();
        FIELDS
            .iter()
            .map(|f| {
                if let Some((_, k)) = narrow.iter().find(|(k, _)| *k == f.key) {
                    return (f.key, *k);
                }
                let kind = match f.ty {
                    Ty::Choice(names) => Kind::Enum(names),
                    Ty::Bool => Kind::Bool,
                    Ty::Floats => Kind::FloatArray,
                    Ty::Rows => Kind::Rules,
                    Ty::Bands => Kind::Bands,
                    Ty::Text => Kind::Text,
                    Ty::Int => {
                        let (lo, hi) = match f.range {
                            Range::Int { lo, hi } => (lo, hi),
                            _ => (0, 1000),
                        };
                        let def = match (f.get)(&d) {
                            Value::Int(n) => n,
                            _ => lo,
                        };
                        Kind::UInt(lo.max(def / 2), hi.min(def.saturating_mul(2).max(lo + 1)))
                    }
                    Ty::Float => {
                        // Around the default (or the preset's value), inside the table's range.
                        let def = match (f.get)(&d) {
                            Value::Float(x) => x,
                            _ => f
                                .applies
                                .and_then(|a| match a(&d) {
                                    Value::Float(x) => Some(x),
                                    _ => None,
                                })
                                .unwrap_or(1.0),
                        };
                        let (lo, hi) = match f.range {
                            Range::Float { lo, hi, .. } => (lo, hi),
                            _ => (f64::MIN, f64::MAX),
                        };
                        let (a, b) = if def == 0.0 {
                            (0.0, hi.min(1.0))
                        } else {
                            let (x, y) = (def * 0.7, def * 1.4);
                            (x.min(y), x.max(y))
                        };
                        Kind::Float(a.max(lo), b.min(hi))
                    }
                };
                (f.key, kind)
            })
            .collect()
    })
}

const TERMS: [&str; 7] = ["NB", "NM", "NS", "ZO", "PS", "PM", "PB"];

fn kind_of(key: &str) -> Option<Kind> {
    keys().iter().find(|(k, _)| *k == key).map(|(_, k)| *k)
}

/// A small wrapper over SplitMix64 with the draws the generator needs.
struct Gen(SplitMix64);

impl Gen {
    fn below(&mut self, n: usize) -> usize {
        (self.0.next_u64() % n.max(1) as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.0.uniform() < p
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.uniform()
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

/// A TOML float literal for `x` (always with a `.` or an exponent, so it stays a float).
fn float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        let s = format!("{x:?}");
        if s.contains(['.', 'e', 'E']) {
            s
        } else {
            format!("{s}.0")
        }
    }
}

fn float_array(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|&x| float(x)).collect();
    format!("[{}]", items.join(", "))
}

fn rule_rows(g: &mut Gen) -> Vec<String> {
    (0..7)
        .map(|_| {
            (0..7)
                .map(|_| *g.pick(&TERMS))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect()
}

fn rules_value(rows: &[String]) -> String {
    let items: Vec<String> = rows.iter().map(|r| format!("{r:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// A valid value of `kind` as TOML text.
fn valid_value(g: &mut Gen, kind: Kind) -> String {
    match kind {
        Kind::Float(lo, hi) => float(g.range(lo, hi)),
        Kind::UInt(lo, hi) => (lo + g.0.next_u64() % (hi - lo + 1)).to_string(),
        Kind::Bool => g.chance(0.5).to_string(),
        Kind::Enum(names) => format!("{:?}", g.pick(names)),
        Kind::FloatArray => float_array(&[7.0, 6.0, 5.0]),
        Kind::Rules => rules_value(&rule_rows(g)),
        Kind::Text => "\"\"".into(),
        Kind::Bands => {
            let n = g.below(3);
            let bands: Vec<String> = (0..n)
                .map(|_| {
                    let a = g.range(0.0, 30.0);
                    format!("[{}, {}]", float(a), float(a + g.range(0.1, 5.0)))
                })
                .collect();
            format!("[{}]", bands.join(", "))
        }
    }
}

/// A scenario as ordered (dotted key, TOML value text) entries.
type Entries = Vec<(String, String)>;

/// A small valid line file (2 to 6 spans of 0.9 to 1.1 × `span`, a joint or two, sometimes with
/// a step, a kink, an expansion joint or a measured profile) written to the test's temporary directory and named
/// by `catenary.line_file`; the keys it replaces are removed and the window keys fitted to it.
/// The file is one of 64 per span length (its content from a seed drawn from `g0`), named by
/// its content's hash, so concurrent cases never write one file twice with different content.
fn line_file_entries(g0: &mut Gen, e: &mut Entries, span: f64) {
    // One of 64 files per span length, so a long run writes a few files, not one per input.
    let g = &mut Gen(SplitMix64::new(g0.below(64) as u64 ^ span.to_bits()));
    let n = 2 + g.below(5);
    let mut x = vec![0.0];
    for _ in 0..n {
        let l = span * (0.9 + 0.1 * g.below(3) as f64);
        x.push(x.last().unwrap() + l);
    }
    let mut t = String::from("format = 1\n");
    for (k, xk) in x.iter().enumerate() {
        t += &format!("\n[[supports]]\nx_m = {}\n", float(*xk));
        if k > 0 && k < n && g.chance(0.3) {
            t += &format!("k_eq_n_per_m = {}\n", float(g.range(1.0e5, 1.0e7)));
        }
        if g.chance(0.2) {
            t += &format!("height_offset_mm = {}\n", float(g.range(-2.0, 2.0)));
        }
    }
    for k in 0..g.below(3) {
        let xj = 0.5 * (x[k] + x[k + 1]);
        t += &format!("\n[[joints]]\nx_m = {}\n", float(xj));
        if g.chance(0.3) {
            t += &format!("step_mm = {}\n", float(g.range(-1.0, 1.0)));
        }
        if g.chance(0.3) {
            t += &format!("kink_mrad = {}\n", float(g.range(-2.0, 2.0)));
        }
    }
    if g.chance(0.2) {
        let k = n - 1;
        t += &format!(
            "\n[[expansion_joints]]\nx_m = {}\n",
            float(x[k] + 0.3 * (x[k + 1] - x[k]))
        );
        if g.chance(0.5) {
            t += &format!(
                "rotational_stiffness_n_m_per_rad = {}\n",
                float(g.range(0.0, 1.0e6))
            );
        }
    }
    if g.chance(0.3) {
        let len = *x.last().unwrap();
        for xp in [0.0, 0.5 * len, len] {
            t += &format!(
                "\n[[profile]]\nx_m = {}\nheight_mm = {}\n",
                float(xp),
                float(g.range(-1.0, 1.0))
            );
        }
    }
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    t.hash(&mut h);
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("fuzz-line-{:016x}.toml", h.finish()));
    if !path.exists() {
        // Tests run on several threads of one process and may write the same file at once:
        // each writer has its own temporary name (process and a counter), and a rename onto an
        // existing file of the same content is harmless.
        static WRITER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let n = WRITER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = path.with_extension(format!("{}.{n}.tmp", std::process::id()));
        std::fs::write(&tmp, &t).unwrap();
        std::fs::rename(&tmp, &path).unwrap();
    }
    e.retain(|(k, _)| {
        !matches!(
            k.as_str(),
            "catenary.span_m" | "catenary.joint_spacing_m" | "catenary.joint_offset_m"
        )
    });
    set(e, "catenary.spans", n.to_string());
    set(e, "stats.skip_start_spans", "0".into());
    set(e, "stats.skip_end_spans", "0".into());
    set(e, "train.start_m", float(g0.range(0.0, 0.5) * span));
    set(
        e,
        "catenary.line_file",
        format!("{:?}", path.to_string_lossy()),
    );
    if let Some(slot) = e.iter_mut().find(|(k, _)| k == "solver.modes") {
        slot.1 = (2 * n).to_string();
    }
}

fn set(e: &mut Entries, key: &str, value: String) {
    match e.iter_mut().find(|(k, _)| k == key) {
        Some(slot) => slot.1 = value,
        None => e.push((key.to_string(), value)),
    }
}

/// A random valid scenario: every value consistent with the others (spans, window, start, dt and
/// sample time, delays, arrays of the preset's length, custom tables, DMC horizons).
fn base_scenario(g: &mut Gen) -> Entries {
    let mut e = Entries::new();
    let cat = *g.pick(&["hu2025-case1", "hu2025-case2", "chen2024"]);
    let span = if cat == "hu2025-case2" { 8.5 } else { 8.0 };
    set(&mut e, "catenary.preset", format!("{cat:?}"));
    let spans = 2 + g.below(11) as u64;
    set(&mut e, "catenary.spans", spans.to_string());
    let skip_end = g.below(spans as usize / 2) as u64;
    let skip_start = g.below((spans - skip_end) as usize) as u64;
    if g.chance(0.8) {
        set(&mut e, "stats.skip_start_spans", skip_start.to_string());
        set(&mut e, "stats.skip_end_spans", skip_end.to_string());
        let w1 = (spans - skip_end) as f64 * span;
        set(&mut e, "train.start_m", float(g.range(0.0, 0.9) * w1));
    } else {
        // Without the window keys the defaults (40 and 8 spans) need a long line.
        set(&mut e, "catenary.spans", (49 + g.below(30)).to_string());
        set(&mut e, "train.start_m", float(g.range(0.0, 300.0)));
    }
    // Every preset of the pantograph table, so a new model is fuzzed from the day it is added.
    let preset = *g.pick(&pcs_sim::scenario::PantographPreset::ALL);
    set(&mut e, "pantograph.preset", format!("{:?}", preset.name()));
    if let Some(l) = preset.lumped().filter(|_| g.chance(0.3)) {
        let n = l.masses_kg.len();
        let arr = |g: &mut Gen, lo: f64, hi: f64| {
            float_array(&(0..n).map(|_| g.range(lo, hi)).collect::<Vec<_>>())
        };
        let m = arr(g, 3.0, 15.0);
        let k = arr(g, 50.0, 1.0e4);
        let c = arr(g, 0.0, 80.0);
        set(&mut e, "pantograph.masses_kg", m);
        set(&mut e, "pantograph.stiffness_n_per_m", k);
        set(&mut e, "pantograph.damping_n_s_per_m", c);
    }
    set(&mut e, "train.speed_kmh", float(g.range(80.0, 300.0)));
    let ts = *g.pick(&[1.0, 2.0, 0.5]);
    let per = *g.pick(&[1u32, 2, 4, 5, 10]);
    set(&mut e, "control.sample_time_ms", float(ts));
    set(&mut e, "solver.dt_s", float(ts * 1e-3 / per as f64));
    // Every controller of the table, so a new one is fuzzed from the day it is added.
    let controller = *g.pick(&pcs_sim::scenario::ControllerKind::NAMES);
    set(&mut e, "control.controller", format!("{controller:?}"));
    let ds = g.below(4) as f64 * ts;
    let da = g.below(4) as f64 * ts;
    set(&mut e, "control.sensor_delay_ms", float(ds));
    set(&mut e, "control.actuator_delay_ms", float(da));
    if g.chance(0.2) {
        set(&mut e, "control.fuzzy.rules", "\"custom\"".into());
        for t in ["custom_dkp", "custom_dki", "custom_dkd"] {
            let rows = rule_rows(g);
            set(&mut e, &format!("control.fuzzy.{t}"), rules_value(&rows));
        }
    }
    if g.chance(0.3) {
        let delay = (ds / ts + da / ts) as u64;
        let p = delay + 1 + g.below(20) as u64;
        let m = 1 + g.below(p as usize) as u64;
        let n = p + g.below(100) as u64;
        set(&mut e, "control.dmc.prediction_horizon", p.to_string());
        set(&mut e, "control.dmc.control_horizon", m.to_string());
        set(&mut e, "control.dmc.model_horizon", n.to_string());
    }
    // Independent keys, each present with probability 0.25.
    const DEPENDENT: [&str; 17] = [
        "catenary.spans",
        "catenary.line_file",
        "catenary.span_m",
        "catenary.joint_offset_m",
        "train.start_m",
        "stats.skip_start_spans",
        "stats.skip_end_spans",
        "stats.cutoff_hz",
        "solver.dt_s",
        "solver.modes",
        "control.sample_time_ms",
        "control.sensor_delay_ms",
        "control.actuator_delay_ms",
        "control.anti_alias_hz",
        "control.acts_on",
        "control.dmc.prediction_horizon",
        "control.dmc.control_horizon",
    ];
    for &(key, kind) in keys() {
        let dependent = DEPENDENT.contains(&key)
            || key.starts_with("pantograph.")
            || key.starts_with("control.fuzzy.custom")
            || key == "control.fuzzy.rules"
            || key == "control.dmc.model_horizon"
            || key == "catenary.preset"
            || key == "control.controller";
        if !dependent && g.chance(0.25) {
            let v = valid_value(g, kind);
            set(&mut e, key, v);
        }
    }
    if g.chance(0.25) {
        set(&mut e, "pantograph.uplift_n", float(g.range(60.0, 160.0)));
    }
    // The keys of the preset's model's own sections (`[pantograph.multibody]`, ...).
    for (section, _) in preset.sections() {
        for &(key, kind) in keys() {
            if key.starts_with(&format!("{section}.")) && g.chance(0.15) {
                let v = valid_value(g, kind);
                set(&mut e, key, v);
            }
        }
    }
    if g.chance(0.2) {
        set(&mut e, "solver.modes", (spans * 2).to_string());
    }
    if g.chance(0.2) {
        set(&mut e, "stats.cutoff_hz", float(g.range(5.0, 40.0)));
    }
    if g.chance(0.1) {
        set(&mut e, "control.acts_on", "\"head\"".into());
    }
    // Keys whose valid values depend on others: a longer span keeps the start inside the window,
    // the first joint lies on the shortest line, the anti-alias cutoff below Nyquist.
    if g.chance(0.2) {
        set(&mut e, "catenary.span_m", float(span * g.range(1.0, 1.2)));
    }
    if g.chance(0.2) {
        set(&mut e, "catenary.joint_offset_m", float(g.range(0.0, 5.0)));
    }
    if g.chance(0.2) {
        let nyquist = 0.5 / (ts * 1e-3 / per as f64);
        set(
            &mut e,
            "control.anti_alias_hz",
            float(g.range(20.0, 0.9 * nyquist)),
        );
    }
    if g.chance(0.1) {
        line_file_entries(g, &mut e, span);
    }
    e
}

/// How the entries are written: `[section]` tables, dotted keys at the top, or inline tables.
#[derive(Debug, Clone, Copy)]
enum Layout {
    Sections,
    Dotted,
    Inline,
}

fn render(e: &Entries, layout: Layout, g: &mut Gen) -> String {
    let mut by_section: BTreeMap<usize, Vec<(String, String)>> = BTreeMap::new();
    let mut top = Vec::new();
    for (k, v) in e {
        let sec = SECTIONS
            .iter()
            .enumerate()
            .filter(|(_, s)| k.starts_with(&format!("{s}.")) && !k[s.len() + 1..].contains('.'))
            .map(|(i, _)| i)
            .next();
        match sec {
            Some(i) => by_section
                .entry(i)
                .or_default()
                .push((k[SECTIONS[i].len() + 1..].to_string(), v.clone())),
            None => top.push((k.clone(), v.clone())),
        }
    }
    let mut out = String::new();
    if g.chance(0.3) {
        out.push_str("# generated by the fuzz target\n");
    }
    for (k, v) in &top {
        let _ = writeln!(out, "{k} = {v}");
    }
    match layout {
        Layout::Sections => {
            for (i, kvs) in &by_section {
                let _ = writeln!(out, "\n[{}]", SECTIONS[*i]);
                for (k, v) in kvs {
                    let pad = if g.chance(0.2) { "  " } else { "" };
                    let _ = writeln!(out, "{pad}{k} = {v}");
                }
            }
        }
        Layout::Dotted => {
            for (i, kvs) in &by_section {
                for (k, v) in kvs {
                    let _ = writeln!(out, "{}.{k} = {v}", SECTIONS[*i]);
                }
            }
        }
        Layout::Inline => {
            // One inline table per top-level section; nested sections as nested inline tables.
            let mut tops: BTreeMap<&str, Vec<String>> = BTreeMap::new();
            for (i, kvs) in &by_section {
                let sec = SECTIONS[*i];
                let (head, rest) = sec.split_once('.').unwrap_or((sec, ""));
                let body: Vec<String> = kvs.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                let item = if rest.is_empty() {
                    body.join(", ")
                } else {
                    format!("{rest} = {{ {} }}", body.join(", "))
                };
                tops.entry(head).or_default().push(item);
            }
            for (head, items) in tops {
                let _ = writeln!(out, "{head} = {{ {} }}", items.join(", "));
            }
        }
    }
    out
}

/// The classes of input the generator writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Class {
    Valid,
    WrongType,
    Negative,
    Zero,
    NonFinite,
    Huge,
    EmptyString,
    UnknownKey,
    UnknownSection,
    ArrayLength,
    BadEnum,
    BadRuleToken,
    DuplicateKey,
    Truncated,
    RandomBytes,
    RandomStructure,
}

const MUTATIONS: [Class; 16] = [
    Class::Valid,
    Class::WrongType,
    Class::Negative,
    Class::Zero,
    Class::NonFinite,
    Class::Huge,
    Class::EmptyString,
    Class::UnknownKey,
    Class::UnknownSection,
    Class::ArrayLength,
    Class::BadEnum,
    Class::BadRuleToken,
    Class::DuplicateKey,
    Class::Truncated,
    Class::RandomBytes,
    Class::RandomStructure,
];

/// One generated input: the TOML text and, for field mutations, the `--set` override that
/// carries the same mutation.
struct Input {
    class: Class,
    text: String,
    set: Option<(String, String)>,
}

fn wrong_type(g: &mut Gen, kind: Option<Kind>) -> String {
    let choices: &[&str] = match kind {
        Some(Kind::Float(..)) | Some(Kind::UInt(..)) => &[
            "\"3\"",
            "true",
            "[1.0, 2.0]",
            "{ x = 1 }",
            "1979-05-27T07:32:00Z",
            "'abc'",
        ],
        Some(Kind::Bool) => &["1", "\"true\"", "1.5", "[true]"],
        Some(Kind::Enum(_)) => &["3", "true", "[\"pid\"]", "{ name = \"pid\" }"],
        Some(Kind::FloatArray) => &[
            "7.5",
            "[\"a\", \"b\", \"c\"]",
            "[[1.0], [2.0]]",
            "\"7,6,5\"",
        ],
        Some(Kind::Rules) => &["\"PB PB PB\"", "[1, 2, 3, 4, 5, 6, 7]", "42"],
        Some(Kind::Text) => &["3", "true", "[\"a\"]", "{ x = 1 }"],
        Some(Kind::Bands) => &[
            "[1.0, 2.0]",
            "[[1.0]]",
            "[[\"a\", 2.0]]",
            "3.0",
            "[[1.0, 2.0, 3.0]]",
        ],
        None => &["\"x\"", "1", "[]"],
    };
    let mut v = g.pick(choices).to_string();
    if kind == Some(Kind::UInt(0, 0)) || matches!(kind, Some(Kind::UInt(..))) && g.chance(0.3) {
        v = float(g.range(0.5, 9.5)); // a float where an integer belongs
    }
    v
}

fn mutate_value(g: &mut Gen, class: Class, key: &str) -> String {
    let kind = kind_of(key);
    match class {
        Class::WrongType => wrong_type(g, kind),
        Class::Negative => match kind {
            Some(Kind::FloatArray) => float_array(&[7.0, -6.0, 5.0]),
            Some(Kind::Bands) => "[[-2.0, 3.0]]".into(),
            Some(Kind::UInt(..)) => format!("-{}", 1 + g.below(100)),
            _ => float(-g.range(1e-6, 1e6)),
        },
        Class::Zero => match kind {
            Some(Kind::FloatArray) => float_array(&[0.0, 6.0, 5.0]),
            Some(Kind::Bands) => g
                .pick(&["[[0.0, 0.0]]", "[[3.0, 3.0]]", "[[0.0, 1.0]]"])
                .to_string(),
            Some(Kind::UInt(..)) => "0".into(),
            _ => g.pick(&["0.0", "-0.0", "0"]).to_string(),
        },
        Class::NonFinite => match kind {
            Some(Kind::FloatArray) => "[nan, 6.0, inf]".into(),
            Some(Kind::Bands) => g.pick(&["[[nan, 2.0]]", "[[1.0, inf]]"]).to_string(),
            _ => g
                .pick(&["nan", "inf", "-inf", "+nan", "-nan", "+inf"])
                .to_string(),
        },
        Class::Huge => match kind {
            Some(Kind::UInt(..)) => g
                .pick(&[
                    "4294967295",
                    "4294967296",
                    "9223372036854775807",
                    "18446744073709551615",
                    "99999999999999999999999",
                    "100000",
                ])
                .to_string(),
            Some(Kind::FloatArray) => float_array(&[1e308, 1e300, 1e-300]),
            Some(Kind::Bands) => "[[1e-300, 1e308]]".into(),
            _ => g
                .pick(&[
                    "1e308",
                    "1.7976931348623157e308",
                    "1e-320",
                    "1e400",
                    "5e-324",
                    "1e30",
                ])
                .to_string(),
        },
        Class::EmptyString => g.pick(&["\"\"", "''", "\"\"\"\"\"\"", "[]"]).to_string(),
        Class::ArrayLength => {
            let n = *g.pick(&[0usize, 1, 2, 4, 5, 7, 8, 50]);
            match kind {
                Some(Kind::Rules) => {
                    let rows: Vec<String> = rule_rows(g).into_iter().cycle().take(n).collect();
                    rules_value(&rows)
                }
                Some(Kind::Bands) => format!("[{}]", vec!["[16.0, 19.0]"; n].join(", ")),
                _ => float_array(&vec![5.0; n]),
            }
        }
        Class::BadEnum => g
            .pick(&[
                "\"PID\"",
                "\"Dsa250\"",
                "\"\"",
                "\"none \"",
                "\"fuzzy_pid\"",
                "\"hu2025\"",
                "\"dmc-fuzzy\"",
                "\"x\\u0000y\"",
                "\"ünïcödé\"",
            ])
            .to_string(),
        Class::BadRuleToken => {
            let mut rows = rule_rows(g);
            let r = g.below(7);
            let mut terms: Vec<String> = rows[r].split(' ').map(str::to_string).collect();
            let t = g.below(7);
            terms[t] = g
                .pick(&[
                    "XX", "P B", "PBB", "", "0", "pb,", "ZE", "Z0", "–NB", "NB\tNB",
                ])
                .to_string();
            if g.chance(0.3) {
                terms.truncate(g.below(7)); // a short row
            }
            rows[r] = terms.join(" ");
            rules_value(&rows)
        }
        _ => float(1.0),
    }
}

/// A key to mutate that fits the class.
fn key_for(g: &mut Gen, class: Class) -> String {
    let fits = |k: &Kind| match class {
        Class::ArrayLength => matches!(k, Kind::FloatArray | Kind::Rules | Kind::Bands),
        Class::BadEnum => matches!(k, Kind::Enum(_)),
        Class::BadRuleToken => matches!(k, Kind::Rules),
        Class::Negative | Class::Zero | Class::NonFinite | Class::Huge => {
            matches!(
                k,
                Kind::Float(..) | Kind::UInt(..) | Kind::FloatArray | Kind::Bands
            )
        }
        _ => true,
    };
    let keys: Vec<&str> = keys()
        .iter()
        .filter(|(_, k)| fits(k))
        .map(|(k, _)| *k)
        .collect();
    g.pick(&keys).to_string()
}

fn random_bytes(g: &mut Gen) -> String {
    let n = g.below(300);
    let alphabet = b"[]{}=.,\"'#\n\t 0123456789abcdefxyz_-+eE:TZ\\";
    let bytes: Vec<u8> = (0..n)
        .map(|_| {
            if g.chance(0.8) {
                *g.pick(alphabet)
            } else {
                (g.0.next_u64() & 0xff) as u8
            }
        })
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// A random tree of tables and values whose keys are drawn from the scenario's names (so
/// deserialization gets deep into the schema) and a few strangers.
fn random_structure(g: &mut Gen, depth: usize) -> String {
    let names: Vec<&str> = SECTIONS
        .iter()
        .flat_map(|s| s.split('.'))
        .chain(
            keys()
                .iter()
                .map(|(k, _)| k.rsplit('.').next().unwrap_or(k)),
        )
        .chain(["x", "\"quoted key\"", "1", "spans.spans"])
        .collect();
    let mut out = String::new();
    let n = 1 + g.below(6);
    for _ in 0..n {
        let key = *g.pick(&names);
        let value = match g.below(8) {
            0 => format!("{}", g.0.next_u64() as i64 % 1000),
            1 => float(g.range(-1e3, 1e3)),
            2 => format!("{:?}", g.pick(&["dsa250", "pid", "custom", "", "NB NB"])),
            3 => "true".into(),
            4 => "[1, 2.0, \"x\"]".into(),
            5 => "[]".into(),
            _ if depth < 3 => format!(
                "{{ {} }}",
                random_structure(g, depth + 1).trim().replace('\n', ", ")
            ),
            _ => "{}".into(),
        };
        let _ = writeln!(out, "{key} = {value}");
    }
    out
}

fn generate(g: &mut Gen) -> Input {
    let class = *g.pick(&MUTATIONS);
    let mut e = base_scenario(g);
    let layout = match g.below(10) {
        0 => Layout::Dotted,
        1 => Layout::Inline,
        _ => Layout::Sections,
    };
    let mut set_arg = None;
    match class {
        Class::Valid => {}
        Class::WrongType
        | Class::Negative
        | Class::Zero
        | Class::NonFinite
        | Class::Huge
        | Class::EmptyString
        | Class::ArrayLength
        | Class::BadEnum
        | Class::BadRuleToken => {
            let key = key_for(g, class);
            let value = mutate_value(g, class, &key);
            if class == Class::BadRuleToken || key.starts_with("control.fuzzy.custom") {
                set(&mut e, "control.fuzzy.rules", "\"custom\"".into());
            }
            set(&mut e, &key, value.clone());
            set_arg = Some((key, value));
        }
        Class::UnknownKey => {
            let sec = *g.pick(&SECTIONS);
            let name = *g.pick(&["spams", "speed_kph", "dt", "Spans", "modes_", "ütf", "x-y"]);
            let key = format!("{sec}.{name}");
            set(&mut e, &key, "1".into());
            set_arg = Some((key, "1".into()));
        }
        Class::UnknownSection => {
            let sec = *g.pick(&[
                "catenery",
                "solvers",
                "Control",
                "train.wagon",
                "stats.window",
            ]);
            let key = format!("{sec}.value");
            set(&mut e, &key, "2".into());
            set_arg = Some((key, "2".into()));
        }
        Class::DuplicateKey | Class::Truncated | Class::RandomBytes | Class::RandomStructure => {}
    }
    let mut text = render(&e, layout, g);
    match class {
        Class::DuplicateKey => {
            let lines: Vec<&str> = text.lines().collect();
            let kv: Vec<usize> = (0..lines.len())
                .filter(|&i| lines[i].contains(" = ") || lines[i].starts_with('['))
                .collect();
            if let Some(&i) = kv.get(g.below(kv.len())) {
                let dup = lines[i].to_string();
                let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                out.insert(i + 1, dup);
                text = out.join("\n");
            }
        }
        Class::Truncated => {
            let mut cut = g.below(text.len().max(1));
            while !text.is_char_boundary(cut) {
                cut -= 1;
            }
            text.truncate(cut);
        }
        Class::RandomBytes => text = random_bytes(g),
        Class::RandomStructure => text = random_structure(g, 0),
        _ => {}
    }
    Input {
        class,
        text,
        set: set_arg,
    }
}

/// Whether a rejection message names a field or says where the TOML is malformed.
fn names_a_field(msg: &str) -> bool {
    if msg.contains("line ") && msg.contains(", column ") {
        return true;
    }
    if msg.contains("`--set ") {
        return true;
    }
    // Backticked tokens: a dotted key under a known section, or an unknown key named as such.
    let ticked: Vec<&str> = msg.split('`').skip(1).step_by(2).collect();
    ticked.iter().any(|t| {
        let head = t.split(['.', '[']).next().unwrap_or("");
        SECTIONS.contains(&head)
    }) || (msg.contains("unknown key") && !ticked.is_empty())
}

/// A Rust type name in a user message is a leak of the implementation.
fn leaks_rust_types(msg: &str) -> bool {
    // toml echoes the offending source line (`2 | …`) under the message: that is the user's
    // text, not ours.
    msg.lines().filter(|l| !l.contains(" | ")).any(|l| {
        [
            "u32", "u64", "i64", "f64", "usize", "struct ", "Option<", "enum ",
        ]
        .iter()
        .any(|t| l.contains(t))
    })
}

/// Whether a build/run error is acceptable: a named field or a numerical failure.
fn build_error_ok(e: &SimError) -> bool {
    e.is_numerical() || names_a_field(&e.to_string()) || {
        // ModelError/ControlError name the key bare: `catenary.spans = 1 is out of range`.
        let m = e.to_string();
        let head = m.split(['.', ' ', '[']).next().unwrap_or("");
        SECTIONS.contains(&head)
    }
}

/// What happened to one input.
#[derive(Debug, Default)]
struct Tally {
    tried: u64,
    accepted: u64,
    rejected: u64,
    built: u64,
    build_rejected: u64,
    numerical: u64,
    by_class: BTreeMap<String, (u64, u64)>,
    /// Errors after validation (the model refused a built input), by the key they name.
    build_errors: BTreeMap<String, u64>,
    findings: Vec<String>,
}

impl Tally {
    fn finding(&mut self, what: String) {
        if self.findings.len() < 50 {
            self.findings.push(what);
        }
    }
}

fn check_rejection(t: &mut Tally, origin: &str, input: &str, e: &ScenarioError) {
    let msg = e.to_string();
    if !names_a_field(&msg) {
        t.finding(format!(
            "{origin}: message names no field: {msg:?}\n  input: {input:?}"
        ));
    }
    if leaks_rust_types(&msg) {
        t.finding(format!(
            "{origin}: message leaks a Rust type: {msg:?}\n  input: {input:?}"
        ));
    }
}

/// Shrinks a valid scenario to at most 6 spans (and 16 elements per span) so building stays
/// cheap; `None` when the shrunk scenario no longer validates.
fn shrink(s: &Scenario) -> Option<Scenario> {
    let mut s = s.clone();
    if s.catenary.spans > 6 {
        s.catenary.spans = 6;
        s.stats.skip_start_spans = s.stats.skip_start_spans.min(2);
        s.stats.skip_end_spans = s.stats.skip_end_spans.min(2);
        s.train.start_m = s.train.start_m.min(s.stats.skip_start_spans as f64 * 8.0);
        if let Some(m) = s.solver.modes {
            s.solver.modes = Some(m.max(6));
        }
    }
    s.solver.elements_per_span = s.solver.elements_per_span.min(16);
    // Learning trips are whole runs of the line: two of them show that the learner builds.
    s.control.ilc.trips = s.control.ilc.trips.min(2);
    if let Some(m) = s.solver.modes {
        let max = 2 * s.solver.elements_per_span * s.catenary.spans;
        s.solver.modes = Some(m.min(max));
    }
    s.validate().ok().map(|_| s)
}

/// Builds the plant and the controller of a (shrunk) scenario and runs the closed loop for at
/// the controller samples that cover the first [`LOOP_STEPS`] plant steps. The controllers' models come from cheap stand-ins instead of
/// identification runs (a first-order step response behind the loop delay, a flat frequency
/// response), so every controller and every key of its section is built.
fn build_and_step(s: &Scenario) -> Result<(), SimError> {
    let cat = build::catenary(s)?;
    build::pantograph(s)?;
    let plant = build::plant(s, cat)?;
    let delay = s.sensor_delay_samples() + s.actuator_delay_samples();
    let n = s
        .control
        .dmc
        .model_horizon
        .map_or(delay + 120, |n| n as usize)
        .max(delay + 2);
    let step: Vec<f64> = (0..n)
        .map(|i| {
            if i < delay {
                0.0
            } else {
                0.3 * (1.0 - (-((i - delay + 1) as f64) / 15.0).exp())
            }
        })
        .collect();
    let response: Vec<_> = build::response_freqs_hz(s)
        .into_iter()
        .map(|f| pcs_control::repetitive::ResponsePoint {
            freq_hz: f,
            gain_n_per_nm: 0.3,
            phase_deg: -10.0 * f,
        })
        .collect();
    // Stand-in learned maps (zero torque) over the bands the run would learn.
    let speeds = pcs_sim::learn::band_speeds_kmh(
        s.mean_speed_kmh(),
        pcs_sim::learn::run_speeds_kmh(s),
        s.control.ilc.speed_step_kmh,
    )
    .unwrap_or_else(|_| vec![s.train.speed_kmh]);
    let ip = pcs_sim::tuning::ilc_params(s, &build::ilc_settings(s, &response));
    let nodes = ip.nodes().clamp(2, 1 << 16);
    let maps = std::sync::Arc::new(pcs_control::line_maps::LineMaps::try_new(
        ip.start_m,
        ip.grid_m,
        speeds.clone(),
        vec![vec![0.0; nodes]; speeds.len()],
    )?);
    let mut controller = build::controller_with(s, Some(&step), Some(&response), Some(&maps))?;
    let mut session = Session::new(&plant, run::loop_config(s))?;
    while !session.done() && session.plant_state().step < LOOP_STEPS {
        let u = controller.step(&session.observe());
        session.step(u, &mut ())?;
    }
    Ok(())
}

/// Plant steps of the closed loop run on each input that validates.
const LOOP_STEPS: u64 = 200;

fn verbose() -> bool {
    std::env::var_os("PCSIM_FUZZ_VERBOSE").is_some()
}

/// The input being fed and when it started, for the hang watchdog.
static CURRENT: std::sync::Mutex<Option<(std::time::Instant, String)>> =
    std::sync::Mutex::new(None);

/// Inputs tried so far in this process (for the watchdog's report).
static TRIED: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

fn set_current(what: String) {
    TRIED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    if let Ok(mut c) = CURRENT.lock() {
        *c = Some((std::time::Instant::now(), what));
    }
}

/// A hang cannot be caught like a panic: a watchdog thread prints the input that has run longer
/// than `PCSIM_FUZZ_HANG_S` (default 10 s) and ends the process with a failure.
fn start_watchdog() {
    static STARTED: std::sync::Once = std::sync::Once::new();
    STARTED.call_once(|| {
        let limit: f64 = std::env::var("PCSIM_FUZZ_HANG_S")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(10.0);
        std::thread::spawn(move || loop {
            std::thread::sleep(std::time::Duration::from_millis(500));
            let hung = CURRENT.lock().ok().and_then(|c| {
                c.as_ref()
                    .filter(|(t, _)| t.elapsed().as_secs_f64() > limit)
                    .map(|(_, w)| w.clone())
            });
            if let Some(what) = hung {
                let n = TRIED.load(std::sync::atomic::Ordering::Relaxed);
                eprintln!("FINDING HANG (> {limit} s) after {n} inputs, on input: {what}");
                std::process::exit(3);
            }
        });
    });
}

/// Feeds one input through every entry point; records findings instead of panicking.
fn feed(t: &mut Tally, input: &Input) {
    set_current(format!(
        "{:?} {:?} {:?}",
        input.class, input.text, input.set
    ));
    if verbose() {
        eprintln!("INPUT {:?} {:?} {:?}", input.class, input.text, input.set);
    }
    t.tried += 1;
    let class = format!("{:?}", input.class);
    let text = input.text.as_str();
    let parsed = catch_unwind(AssertUnwindSafe(|| Scenario::from_toml_str(text)));
    let entry = t.by_class.entry(class).or_default();
    entry.0 += 1;
    match parsed {
        Err(_) => t.finding(format!("PANIC in from_toml_str on {text:?}")),
        Ok(Err(e)) => {
            t.rejected += 1;
            check_rejection(t, "from_toml_str", text, &e);
        }
        Ok(Ok(s)) => {
            t.accepted += 1;
            entry.1 += 1;
            if let Some(small) = shrink(&s) {
                match catch_unwind(AssertUnwindSafe(|| build_and_step(&small))) {
                    Err(_) => t.finding(format!("PANIC in build on {text:?}")),
                    Ok(Ok(())) => t.built += 1,
                    Ok(Err(e)) => {
                        if e.is_numerical() {
                            t.numerical += 1;
                        } else {
                            t.build_rejected += 1;
                            let m = e.to_string();
                            let key = m
                                .split(" = ")
                                .next()
                                .unwrap_or("")
                                .replace("scenario field ", "");
                            *t.build_errors.entry(key).or_default() += 1;
                        }
                        if !build_error_ok(&e) {
                            t.finding(format!(
                                "build error names no field: {e}\n  input: {text:?}"
                            ));
                        }
                    }
                }
            }
        }
    }
    if let Some((k, v)) = &input.set {
        let r = catch_unwind(AssertUnwindSafe(|| {
            Scenario::from_toml_with_overrides(None, &[(k.as_str(), v.as_str())])
        }));
        match r {
            Err(_) => t.finding(format!(
                "PANIC in from_toml_with_overrides on --set {k}={v}"
            )),
            Ok(Err(e)) => check_rejection(t, "--set", &format!("{k}={v}"), &e),
            Ok(Ok(_)) => {}
        }
    }
}

/// Arbitrary `--set` arguments: junk keys and values straight through `parse_set`.
fn feed_raw_set(t: &mut Tally, g: &mut Gen) {
    let keys = [
        "",
        ".",
        "a..b",
        "catenary.",
        ".spans",
        "catenary.spans.x",
        "catenary spans",
        "ü.x",
        "catenary.preset.name",
        "control.fuzzy",
        "control",
        "catenary.irregularity",
        "solver.modes",
        "control.fuzzy.custom_dkp",
        "stats.filter_order",
    ];
    let values = [
        "",
        "=",
        "==",
        "\"",
        "[",
        "{",
        "[1,",
        "1\n2",
        "\u{0}",
        "nan",
        "1e999",
        "-0",
        "0x10",
        "0b101",
        "1_000",
        "'''",
        "{ a = 1 }",
        "[[1]]",
        "true",
        "\"\\u00e9\"",
    ];
    let arg = format!("{}={}", g.pick(&keys), g.pick(&values));
    let arg = if g.chance(0.1) {
        arg.replace('=', "")
    } else {
        arg
    };
    t.tried += 1;
    set_current(format!("raw --set {arg:?}"));
    let r = catch_unwind(AssertUnwindSafe(|| {
        pcs_sim::scenario::parse_set(&arg).and_then(|(k, v)| {
            Scenario::from_toml_with_overrides(None, &[(k.as_str(), v.as_str())])
        })
    }));
    match r {
        Err(_) => t.finding(format!("PANIC on --set {arg:?}")),
        Ok(Err(e)) => check_rejection(t, "raw --set", &arg, &e),
        Ok(Ok(_)) => {}
    }
}

fn fuzz(seed: u64, cases: Option<u64>, seconds: Option<f64>) -> Tally {
    start_watchdog();
    let mut g = Gen(SplitMix64::new(seed));
    let mut t = Tally::default();
    let t0 = std::time::Instant::now();
    loop {
        if cases.is_some_and(|n| t.tried >= n)
            || seconds.is_some_and(|s| t0.elapsed().as_secs_f64() >= s)
        {
            break;
        }
        if g.chance(0.05) {
            feed_raw_set(&mut t, &mut g);
        } else {
            let input = generate(&mut g);
            feed(&mut t, &input);
        }
    }
    t
}

fn report(t: &Tally, seed: u64, wall_s: f64) -> String {
    let mut s = format!(
        "fuzz seed {seed}: {} inputs in {wall_s:.1} s; accepted {}, rejected {}; built {} \
         (build rejected {}, numerical {}); findings {}\n",
        t.tried,
        t.accepted,
        t.rejected,
        t.built,
        t.build_rejected,
        t.numerical,
        t.findings.len()
    );
    for (class, (n, ok)) in &t.by_class {
        let _ = writeln!(s, "  {class:<16} {n:>9} inputs, {ok:>9} accepted");
    }
    for (key, n) in &t.build_errors {
        let _ = writeln!(s, "  refused at build, naming {key}: {n}");
    }
    for f in &t.findings {
        let _ = writeln!(s, "FINDING {f}");
    }
    if !t.findings.is_empty() {
        let _ = writeln!(
            s,
            "replay exactly: PCSIM_FUZZ_SEED={seed} PCSIM_FUZZ_CASES={} cargo test --release -p \
             pcs-sim --test fuzz_scenario long_fuzz_run -- --ignored --nocapture",
            t.tried
        );
    }
    s
}

fn silent_panics<T>(f: impl FnOnce() -> T) -> T {
    // Panics are caught and reported as findings; the default hook would print each one.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let r = f();
    std::panic::set_hook(hook);
    r
}

#[test]
fn generated_inputs_never_panic_and_name_the_field() {
    let t0 = std::time::Instant::now();
    let t = fuzz(0x5EED_0001, Some(2000), None);
    let wall = t0.elapsed().as_secs_f64();
    let text = report(&t, 0x5EED_0001, wall);
    println!("{text}");
    assert!(t.findings.is_empty(), "{text}");
    // The generator reaches both sides: a fuzzer that only writes garbage tests nothing deep.
    assert!(t.accepted > 100 && t.rejected > 500, "{text}");
    assert!(t.built > 50, "{text}");
}

#[test]
#[ignore = "long fuzz run: PCSIM_FUZZ_SECONDS (default 600) or PCSIM_FUZZ_CASES, PCSIM_FUZZ_SEED"]
fn long_fuzz_run() {
    let env = |k: &str| std::env::var(k).ok();
    let seed = env("PCSIM_FUZZ_SEED")
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5EED_1000);
    let cases = env("PCSIM_FUZZ_CASES").and_then(|s| s.parse().ok());
    let seconds = env("PCSIM_FUZZ_SECONDS")
        .and_then(|s| s.parse().ok())
        .or(if cases.is_none() { Some(600.0) } else { None });
    let t0 = std::time::Instant::now();
    let t = silent_panics(|| fuzz(seed, cases, seconds));
    let text = report(&t, seed, t0.elapsed().as_secs_f64());
    println!("{text}");
    assert!(t.findings.is_empty(), "{text}");
}

/// The corpus: each file's first line says what must happen, `# expect: ok` or
/// `# expect: error <text the message must contain>`.
#[test]
fn corpus_replays_with_the_expected_outcome() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_corpus");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("the corpus directory exists")
        .map(|e| e.expect("readable entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let mut failures = Vec::new();
    for path in &files {
        let bytes = std::fs::read(path).expect("readable corpus file");
        let text = String::from_utf8_lossy(&bytes);
        let first = text.lines().next().unwrap_or("");
        let expect = first
            .strip_prefix("# expect: ")
            .unwrap_or_else(|| panic!("{} lacks an `# expect:` line", path.display()));
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let r = catch_unwind(AssertUnwindSafe(|| Scenario::from_toml_str(&text)));
        let outcome = match r {
            Err(_) => Err("PANIC".to_string()),
            Ok(Err(e)) => Err(e.to_string()),
            Ok(Ok(s)) => {
                let small = shrink(&s);
                match small.map(|s| catch_unwind(AssertUnwindSafe(|| build_and_step(&s)))) {
                    Some(Err(_)) => Err("PANIC in build".to_string()),
                    Some(Ok(Err(e))) => Err(e.to_string()),
                    _ => Ok(()),
                }
            }
        };
        let ok = match (expect.split_once(' ').unwrap_or((expect, "")), &outcome) {
            (("ok", _), Ok(())) => true,
            (("error", want), Err(msg)) => {
                !msg.starts_with("PANIC")
                    && msg.contains(want.trim())
                    && (names_a_field(msg) || build_error_ok_text(msg))
            }
            _ => false,
        };
        if !ok {
            failures.push(format!("{name}: expected {expect:?}, got {outcome:?}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn build_error_ok_text(msg: &str) -> bool {
    let head = msg.split(['.', ' ', '[']).next().unwrap_or("");
    SECTIONS.contains(&head) || msg.starts_with("numerical failure")
}

#[test]
fn every_key_of_the_table_is_generated() {
    use pcs_sim::scenario::schema::FIELDS;
    let mut g = Gen(SplitMix64::new(7));
    let mut seen = std::collections::BTreeSet::new();
    for _ in 0..20_000 {
        for (k, _) in base_scenario(&mut g) {
            seen.insert(k);
        }
    }
    let missing: Vec<&str> = FIELDS
        .iter()
        .map(|f| f.key)
        .filter(|k| !seen.contains(*k))
        .collect();
    assert!(
        missing.is_empty(),
        "never generated with a valid value: {missing:?}"
    );
}

#[test]
fn names_a_field_accepts_keys_and_positions_and_refuses_the_rest() {
    assert!(names_a_field(
        "scenario field `catenary.spans` = 1 is out of range: must be an integer >= 2"
    ));
    assert!(names_a_field(
        "invalid scenario: TOML parse error at line 2, column 13"
    ));
    assert!(names_a_field(
        "invalid scenario: `catenery`: unknown key, expected one of `catenary`"
    ));
    assert!(names_a_field(
        "invalid scenario: `--set x`: expected KEY=VALUE"
    ));
    assert!(!names_a_field(
        "invalid scenario: the scenario: invalid type: integer `3`"
    ));
    assert!(!names_a_field("invalid scenario: expected a number"));
    assert!(leaks_rust_types("invalid type: string \"a\", expected u32"));
    assert!(!leaks_rust_types("expected an integer >= 0"));
    assert!(!leaks_rust_types(
        "parse error at line 1\n1 | u64 = \n  | ^"
    ));
}

// ---- Regression tests of the bugs the fuzz target found (docs/reliability.md, findings) ------

fn small_line(extra: &[(&str, &str)]) -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = [
        ("catenary.spans", "6"),
        ("train.start_m", "0"),
        ("stats.skip_start_spans", "1"),
        ("stats.skip_end_spans", "1"),
    ]
    .iter()
    .chain(extra)
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect();
    // A later override wins (as with repeated --set).
    v.reverse();
    let mut seen = std::collections::BTreeSet::new();
    v.retain(|(k, _)| seen.insert(k.clone()));
    v
}

#[test]
fn tiny_joint_spacing_is_refused_naming_the_field() {
    // Refused by the scenario validation or, at the latest, by the catenary model.
    let r = Scenario::from_toml_with_overrides(
        None,
        &small_line(&[("catenary.joint_spacing_m", "1e-9")]),
    );
    let e = match r {
        Err(e) => e.to_string(),
        Ok(s) => build::catenary(&s)
            .expect_err("a joint every nanometre must be refused")
            .to_string(),
    };
    assert!(e.contains("catenary.joint_spacing_m"), "{e}");
}

/// Refused by validation with the key; `key` must appear in the message.
fn refused(sets: &[(&str, &str)], key: &str) -> String {
    let e = Scenario::from_toml_with_overrides(None, &small_line(sets))
        .expect_err("validation must refuse this")
        .to_string();
    assert!(e.contains(key), "{e}");
    e
}

#[test]
fn near_singular_beam_is_refused_naming_the_field() {
    refused(
        &[
            ("catenary.preset", "chen2024"),
            ("catenary.ei_n_m2", "1e-10"),
        ],
        "catenary.ei_n_m2",
    );
    // Inside the range but too flexible to span 8 m: the static sag is stated.
    let e = refused(&[("catenary.ei_n_m2", "10")], "catenary.ei_n_m2");
    assert!(e.contains("static sag would be"), "{e}");
}

#[test]
fn soft_supports_are_refused_with_the_sag_they_would_have() {
    let e = refused(
        &[("catenary.k_eq_n_per_m", "1e-4")],
        "catenary.k_eq_n_per_m",
    );
    assert!(e.contains("would sag by"), "{e}");
    // 0.1 m of sag under the rail's weight is the limit: just above it is accepted.
    let v = Scenario::default().catenary_values();
    let load = (v.properties.rho_a_kg_per_m * v.properties.span_m
        + v.properties.m_eq_kg
        + v.properties.joint_mass_kg / v.properties.joint_spacing_m * v.properties.span_m)
        * pcs_model::GRAVITY;
    let k_ok = format!("{}", load / 0.1 * 1.001);
    Scenario::from_toml_with_overrides(None, &small_line(&[("catenary.k_eq_n_per_m", &k_ok)]))
        .expect("a support sagging by just under 0.1 m is accepted");
}

#[test]
fn subnormal_wear_wavelength_is_refused_naming_the_field() {
    for w in ["1e-320", "5e-324", "0.001"] {
        refused(
            &[
                ("catenary.irregularity.wear_amplitude_mm", "1"),
                ("catenary.irregularity.wear_wavelength_m", w),
            ],
            "catenary.irregularity.wear_wavelength_m",
        );
    }
    // Shorter than 4 steps of travel: aliased by the time step.
    let e = refused(
        &[
            ("catenary.irregularity.wear_amplitude_mm", "1"),
            ("catenary.irregularity.wear_wavelength_m", "0.05"),
        ],
        "catenary.irregularity.wear_wavelength_m",
    );
    assert!(e.contains("alias"), "{e}");
}

#[test]
fn soft_contact_for_the_uplift_is_refused_naming_the_field() {
    let e = refused(
        &[
            ("pantograph.uplift_n", "500"),
            ("contact.stiffness_n_per_m", "2000"),
        ],
        "contact.stiffness_n_per_m",
    );
    assert!(e.contains("sink"), "{e}");
}

#[test]
fn crawling_speed_is_refused_naming_the_field() {
    // Checked at validation so that this test cannot abort the test binary.
    let e = Scenario::from_toml_with_overrides(None, &small_line(&[("train.speed_kmh", "1e-10")]))
        .expect_err("a run of 1e13 steps must be refused before it starts");
    assert!(e.to_string().contains("train.speed_kmh"), "{e}");
}

#[test]
fn elements_per_span_range_agrees_with_the_model() {
    let r =
        Scenario::from_toml_with_overrides(None, &small_line(&[("solver.elements_per_span", "1")]));
    assert!(r.is_err(), "validation accepts a value the model refuses");
}

#[test]
fn huge_support_stiffness_is_refused_naming_the_field() {
    refused(
        &[
            ("catenary.k_eq_n_per_m", "1e308"),
            ("pantograph.preset", "multibody"),
        ],
        "catenary.k_eq_n_per_m",
    );
}

#[test]
fn vanishing_mass_per_length_is_refused_naming_the_field() {
    refused(
        &[
            ("catenary.spans", "4"),
            ("catenary.rho_a_kg_per_m", "5e-324"),
            ("solver.modes", "8"),
        ],
        "catenary.rho_a_kg_per_m",
    );
}

/// The generated line files are valid inputs, most of the time with the rest of a generated
/// scenario, and such scenarios build and step.
#[test]
fn generated_line_files_mostly_validate_and_build() {
    let mut g = Gen(SplitMix64::new(11));
    let (mut tried, mut valid, mut built) = (0, 0, 0);
    while tried < 200 {
        let mut e = base_scenario(&mut g);
        line_file_entries(&mut g, &mut e, 8.0);
        e.retain(|(k, _)| k != "catenary.preset");
        tried += 1;
        if let Ok(s) = Scenario::from_toml_with_overrides(None, &e) {
            assert!(s.line_file().is_some());
            valid += 1;
            if let Some(small) = shrink(&s) {
                if build_and_step(&small).is_ok() {
                    built += 1;
                }
            }
        }
    }
    assert!(valid >= tried / 4, "{valid} of {tried} validate");
    assert!(built >= valid / 2, "{built} of {valid} build");
}
