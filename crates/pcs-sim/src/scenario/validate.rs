//! Range checks of a scenario: every value a user can get wrong, with the field, the value and
//! the valid range in the error.

/// Softest penalty contact accepted, N/m.
pub const MIN_CONTACT_STIFFNESS: f64 = 1000.0;
/// Slowest train speed accepted, km/h.
pub const MIN_SPEED_KMH: f64 = 1.0;
/// Stiffest penalty contact accepted, N/m.
pub const MAX_CONTACT_STIFFNESS: f64 = 1.0e10;
/// Largest gain or gain factor accepted (PID gains, fuzzy scales, gain_scale).
pub const MAX_GAIN: f64 = 1.0e6;
/// Longest DMC horizon accepted (model, prediction, control), samples.
pub const MAX_DMC_HORIZON: u32 = 10_000;
/// Longest DMC identification run accepted, samples.
pub const MAX_IDENTIFICATION_STEPS: u32 = 1_000_000;
/// Fastest train speed accepted, km/h.
pub const MAX_SPEED_KMH: f64 = 600.0;
/// Longest run accepted, plant steps (the trace is preallocated).
pub const MAX_STEPS: f64 = 5.0e7;
/// Largest sensor or actuator delay accepted, ms.
pub const MAX_DELAY_MS: f64 = 1000.0;

use super::{Scenario, ScenarioError};

pub use pcs_control::fuzzy::RuleTable;
use pcs_control::fuzzy::Term;

/// Relative tolerance of "is an integer multiple" checks (dt in Ts, delays in Ts).
const MULTIPLE_TOL: f64 = 1e-9;

/// Largest number of spans accepted (85 km of 8.5 m spans; beyond, the model would not fit in
/// memory on a workstation anyway).
pub const MAX_SPANS: u32 = 10_000;

/// Largest number of finite elements per span accepted (the mode solve grows as its cube).
pub const MAX_ELEMENTS_PER_SPAN: u32 = 64;

/// Most beam elements (spans × elements per span) the model builds.
pub const MAX_ELEMENTS: u32 = 100_000;

/// Largest static deflection of the rail the model represents, m: the supports' sag under the
/// rail's weight and the rail's sag between them (a rigid catenary's are millimetres).
pub const MAX_STATIC_SAG_M: f64 = 0.1;

/// Largest wear amplitude accepted, mm (more than a contact wire's diameter).
pub const MAX_WEAR_MM: f64 = 20.0;
/// Largest standard deviation of the busbar joints' seeded steps (mm) and kinks (mrad): a tenth of
/// a joint's valid step or kink (±100), so that a draw leaves that range with a probability of
/// about 10⁻²³.
pub const MAX_JOINT_SIGMA: f64 = 10.0;

/// Largest standard deviation of the support-height errors, mm.
pub const MAX_SUPPORT_SIGMA_MM: f64 = 100.0;

/// Largest static head-into-wire penetration of the penalty contact, m (uplift / stiffness).
pub const MAX_PENETRATION_M: f64 = 0.1;

/// Largest static uplift accepted, N.
pub const MAX_UPLIFT_N: f64 = 1000.0;

/// Fewest time steps of travel per wear wavelength (shorter wear is aliased by the time step).
pub const MIN_STEPS_PER_WEAR_WAVELENGTH: f64 = 4.0;

/// Most harmonics per period of the repetitive controller (`pcs_control::repetitive`).
pub const MAX_REPETITIVE_HARMONICS: u32 = pcs_control::repetitive::MAX_HARMONICS as u32;

type R = Result<(), ScenarioError>;

/// A number as a message shows it: plain when moderate, in exponent form when huge or tiny (so
/// that `1e300` is not printed with 300 digits).
pub fn show(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// A model error found at validation as a scenario error (the model names scenario keys).
pub(crate) fn model_error(e: pcs_model::ModelError) -> ScenarioError {
    match e {
        pcs_model::ModelError::OutOfRange { name, value, range } => {
            ScenarioError::field(&name, value, range)
        }
        other => ScenarioError::Parse {
            message: other.to_string(),
        },
    }
}

/// The first key (in alphabetical order) whose value differs between two sections.
pub(crate) fn first_difference<T: serde::Serialize>(a: &T, b: &T) -> String {
    let (Ok(toml::Value::Table(ta)), Ok(toml::Value::Table(tb))) =
        (toml::Value::try_from(a), toml::Value::try_from(b))
    else {
        return String::new();
    };
    ta.iter()
        .find(|(k, v)| tb.get(*k) != Some(*v))
        .map(|(k, _)| k.clone())
        .unwrap_or_default()
}

/// A computed number as a message shows it: four significant digits, then as [`show`].
fn show4(x: f64) -> String {
    show(format!("{x:.3e}").parse().unwrap_or(x))
}

/// Checks `lo <= v <= hi` (finite), naming the field, the value and the range with its unit.
pub(crate) fn in_range(field: &str, v: f64, lo: f64, hi: f64, unit: &str) -> R {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ScenarioError::field(
            field,
            show(v),
            format!("must be in [{}, {}]{unit}", show(lo), show(hi)),
        ))
    }
}

/// `n` if `ratio` is within [`MULTIPLE_TOL`] (relative) of the integer `n`.
/// A narrow-band feedback of the ILC, `control.ilc.{name}_hz` (`hz`), below the Nyquist frequency
/// and its bandwidth `control.ilc.{name}_bandwidth_hz` at most `hz`.
pub(crate) fn feedback_band(name: &str, hz: f64, bandwidth_hz: f64, nyquist: f64) -> R {
    if !(hz < nyquist) {
        return Err(ScenarioError::field(
            &format!("control.ilc.{name}_hz"),
            hz,
            format!("must be below half the sample rate, {nyquist} Hz"),
        ));
    }
    if !(bandwidth_hz <= hz) {
        return Err(ScenarioError::field(
            &format!("control.ilc.{name}_bandwidth_hz"),
            bandwidth_hz,
            format!("must be in (0, {name}_hz = {hz}] Hz"),
        ));
    }
    Ok(())
}

/// At most `max` frequency bands under `field`.
pub(crate) fn band_count(field: &str, bands: &[[f64; 2]], max: usize) -> R {
    if bands.len() > max {
        let unit = if max == 1 { "band" } else { "bands" };
        return Err(ScenarioError::field(
            field,
            format!("{} bands", bands.len()),
            format!("must have at most {max} {unit}"),
        ));
    }
    Ok(())
}

/// Every band `[from, to]` finite with 0 <= from < to; the error names `field_of(index)`.
pub(crate) fn bands_in_order(bands: &[[f64; 2]], field_of: impl Fn(usize) -> String) -> R {
    for (i, [a, b]) in bands.iter().enumerate() {
        if !(a.is_finite() && b.is_finite() && *a >= 0.0 && b > a) {
            return Err(ScenarioError::field(
                &field_of(i),
                format!("[{a}, {b}]"),
                "must be [from, to] with 0 <= from < to, Hz",
            ));
        }
    }
    Ok(())
}

fn as_integer(ratio: f64) -> Option<f64> {
    let n = ratio.round();
    ((ratio - n).abs() <= MULTIPLE_TOL * n.abs().max(1.0)).then_some(n)
}

pub(crate) fn fmt_list(xs: &[f64]) -> String {
    let items: Vec<String> = xs.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(", "))
}

/// Parses one custom rule table (7 strings of 7 terms, `table[e][ec]` for E, EC = NB..PB) for
/// the field `field`, into the controller crate's table; terms are NB NM NS ZO PS PM PB in any
/// case; errors name the field and the row.
pub fn parse_rule_table(field: &str, rows: &[String]) -> Result<RuleTable, ScenarioError> {
    let shown = || {
        let r: Vec<String> = rows.iter().map(|r| format!("{r:?}")).collect();
        format!("[{}]", r.join(", "))
    };
    if rows.len() != 7 {
        return Err(ScenarioError::field(
            field,
            shown(),
            format!(
                "must have 7 rows (E = NB..PB), got {}; each row 7 terms of NB NM NS ZO PS PM PB",
                rows.len()
            ),
        ));
    }
    let mut table = [[Term::ZO; 7]; 7];
    for (i, row) in rows.iter().enumerate() {
        // Exactly the seven names, any case (not the controller crate's aliases: a "Z0" here is
        // taken for a typo).
        let term = |t: &str| {
            Term::ALL
                .into_iter()
                .find(|x| x.name().eq_ignore_ascii_case(t))
        };
        let terms: Vec<Option<Term>> = row.split_whitespace().map(term).collect();
        if terms.len() != 7 || terms.contains(&None) {
            return Err(ScenarioError::field(
                &format!("{field}[{i}]"),
                format!("{row:?}"),
                "must be 7 terms separated by spaces, each one of NB NM NS ZO PS PM PB \
                 (columns EC = NB..PB)",
            ));
        }
        for (j, t) in terms.into_iter().flatten().enumerate() {
            table[i][j] = t;
        }
    }
    Ok(table)
}

impl Scenario {
    /// Whether the preset's pantograph stands on the roof through a spring and a damper that a
    /// roof motion (`train.roof`) drives: the lumped chains and the one-mass head, not the
    /// multibody frame.
    pub fn takes_roof_motion(&self) -> bool {
        self.lumped_values().is_some()
            || self.pantograph.preset == super::pantographs::PantographPreset::OneMass
    }

    /// Checks every range a user can get wrong. The first failure is returned; it names the
    /// dotted key, the value and the valid range.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        // Each key's own range, from the field table; then what relates keys to each other.
        super::schema::check_ranges(self)?;
        self.validate_catenary()?;
        self.validate_pantograph()?;
        self.validate_train_contact()?;
        self.validate_solver()?;
        self.validate_control()?;
        self.validate_stats()?;
        self.validate_plant()?;
        self.validate_pantographs()?;
        Ok(())
    }

    /// `[[train.pantographs]]` (not in the field table, which has no arrays of tables): at most
    /// `MAX_PANTOGRAPHS` entries; the first at offset 0 with no preset or controller of its own
    /// (it is `[pantograph]` and `[control]`); offsets ascending, each pantograph on the line at
    /// the start and through the whole statistics window before the leading one reaches the end
    /// of the line; with several pantographs, only the controllers that need no model of the
    /// plant; each entry's own pantograph checked as a scenario of its own.
    fn validate_pantographs(&self) -> R {
        let list = &self.train.pantographs;
        if list.is_empty() {
            return Ok(());
        }
        let max = pcs_model::plant::MAX_PANTOGRAPHS;
        if list.len() > max {
            return Err(ScenarioError::field(
                "train.pantographs",
                format!("{} entries", list.len()),
                format!("1 to {max} pantographs"),
            ));
        }
        let first = &list[0];
        if first.offset_m != 0.0 {
            return Err(ScenarioError::field(
                "train.pantographs[0].offset_m",
                first.offset_m,
                "must be 0: the first entry is the leading pantograph, the others are placed behind it",
            ));
        }
        if let Some(p) = first.preset {
            return Err(ScenarioError::field(
                "train.pantographs[0].preset",
                format!("\"{}\"", p.name()),
                "the leading pantograph is the [pantograph] section: set pantograph.preset instead",
            ));
        }
        if let Some(c) = first.controller {
            return Err(ScenarioError::field(
                "train.pantographs[0].controller",
                format!("\"{}\"", c.name()),
                "the leading pantograph's controller is control.controller: set it there",
            ));
        }
        if let Some((key, control, v)) = first.loop_keys().first() {
            return Err(ScenarioError::field(
                &format!("train.pantographs[0].{key}"),
                show(*v),
                format!(
                    "the leading pantograph's loop is the [control] section: set {control} instead"
                ),
            ));
        }
        let len = self.catenary_values().length_m();
        let (_, w1) = self.stats_window_m();
        let x0 = self.train.start_m;
        let mut prev = 0.0;
        for (i, e) in list.iter().enumerate().skip(1) {
            let key = format!("train.pantographs[{i}].offset_m");
            let d = e.offset_m;
            if !(d.is_finite() && d > prev) {
                return Err(ScenarioError::field(
                    &key,
                    d,
                    format!("offsets must ascend: more than {prev} m, the offset of the entry before it"),
                ));
            }
            let most = x0.min(len - w1);
            if d > most {
                return Err(ScenarioError::field(
                    &key,
                    d,
                    format!(
                        "must be at most {most} m: every pantograph starts on the line (train.start_m = {x0} m is the leading one's start) and passes the whole statistics window (to {w1} m) before the leading one reaches the end of the line at {len} m"
                    ),
                ));
            }
            prev = d;
        }
        self.validate_window_reach()?;
        if list.len() > 1 {
            let allowed = super::PER_PANTOGRAPH_CONTROLLERS;
            let names = allowed
                .iter()
                .map(|c| format!("\"{}\"", c.name()))
                .collect::<Vec<_>>()
                .join(", ");
            for (i, e) in list.iter().enumerate() {
                let (key, c) = match e.controller {
                    Some(c) => (format!("train.pantographs[{i}].controller"), c),
                    None => ("control.controller".to_string(), self.control.controller),
                };
                if !allowed.contains(&c) {
                    return Err(ScenarioError::field(
                        &key,
                        format!("\"{}\"", c.name()),
                        format!(
                            "with several pantographs each runs its own controller, and only those that need no model of the plant can: {names} (a DMC's identification and the repetitive controller's responses and learning trips are for one pantograph)"
                        ),
                    ));
                }
            }
            for (i, e) in list.iter().enumerate().skip(1) {
                self.validate_pantograph_loop(i, e)?;
            }
            for i in 1..list.len() {
                if list[i].preset.is_some() {
                    let one = self.for_pantograph(i);
                    if self.train.roof.moves() && !one.takes_roof_motion() {
                        return Err(ScenarioError::field(
                            &format!("train.pantographs[{i}].preset"),
                            format!("\"{}\"", one.pantograph.preset.name()),
                            "a lumped preset or \"one-mass\", or a roof at rest (train.roof.rms_mm = 0, no train.roof.psd_file or train.roof.series_file): the roof motion drives the \
                             pantograph's lowest stage through its spring and damper to the roof, \
                             and the multibody frame's base motion is not modelled",
                        ));
                    }
                    one.validate_pantograph()
                        .and_then(|_| one.validate_plant())
                        .map_err(|e| match e {
                            ScenarioError::Field {
                                field,
                                value,
                                range,
                            } => ScenarioError::Field {
                                field,
                                value,
                                range: format!(
                                    "{range} (for the pantograph of train.pantographs[{i}])"
                                ),
                            },
                            other => other,
                        })?;
                }
            }
        }
        Ok(())
    }

    /// A trailing entry's own loop settings (`sensor_delay_ms`, …): each checked as its
    /// `[control]` key is, through the field table's range and the checks that relate it to
    /// other keys (a delay a multiple of the sample time, the filter below the Nyquist
    /// frequency), on the pantograph's own scenario; an error names the entry's key.
    fn validate_pantograph_loop(&self, i: usize, e: &super::PantographEntry) -> R {
        let keys = e.loop_keys();
        if keys.is_empty() {
            return Ok(());
        }
        let one = self.for_pantograph(i);
        let checked = keys
            .iter()
            .try_for_each(|(_, control, _)| match super::schema::field(control) {
                Some(f) => f.check(&one),
                None => Ok(()),
            })
            .and_then(|_| one.validate_control());
        checked.map_err(|err| match err {
            ScenarioError::Field {
                field,
                value,
                range,
            } => {
                let own = keys.iter().find(|(_, control, _)| *control == field);
                ScenarioError::Field {
                    field: match own {
                        Some((key, _, _)) => format!("train.pantographs[{i}].{key}"),
                        None => field,
                    },
                    value,
                    range: format!("{range} (for the pantograph of train.pantographs[{i}])"),
                }
            }
            other => other,
        })
    }

    fn validate_catenary(&self) -> R {
        let c = &self.catenary;
        let v = self.catenary_values();
        let ne = self.solver.elements_per_span;
        if (2..=MAX_ELEMENTS_PER_SPAN).contains(&ne)
            && v.spans as u64 * ne as u64 > MAX_ELEMENTS as u64
        {
            return Err(ScenarioError::field(
                if c.line_file.is_empty() {
                    "catenary.spans"
                } else {
                    "catenary.line_file"
                },
                v.spans,
                format!(
                    "with solver.elements_per_span = {ne} the beam may have at most \
                     {MAX_ELEMENTS} elements (spans <= {})",
                    MAX_ELEMENTS / ne
                ),
            ));
        }
        self.validate_sections()?;
        if !c.line_file.is_empty() {
            return self.validate_line_file();
        }
        if v.properties.joint_mass_kg > 0.0 && (2..=MAX_ELEMENTS_PER_SPAN).contains(&ne) {
            let h = v.properties.span_m / ne as f64;
            if v.properties.joint_spacing_m < h {
                return Err(ScenarioError::field(
                    "catenary.joint_spacing_m",
                    show(v.properties.joint_spacing_m),
                    format!(
                        "must be at least one beam element long ({} m = span / \
                         solver.elements_per_span), or set catenary.joint_mass_kg = 0",
                        show4(h)
                    ),
                ));
            }
        }
        let len = v.length_m();
        if !(c.joint_offset_m.is_finite() && c.joint_offset_m >= 0.0 && c.joint_offset_m < len) {
            return Err(ScenarioError::field(
                "catenary.joint_offset_m",
                show(c.joint_offset_m),
                format!("must be in [0, {len}) m, the line length catenary.spans × span"),
            ));
        }
        self.validate_sag()?;
        Ok(())
    }

    /// The anchor sections and the moving window: `catenary.section_spans` on the uniform line of
    /// the keys only, not with a fixed mode count, and a window no larger than the line.
    fn validate_sections(&self) -> R {
        let c = &self.catenary;
        let Some(n) = c.section_spans else {
            return Ok(());
        };
        if !c.line_file.is_empty() {
            return Err(ScenarioError::field(
                "catenary.section_spans",
                n,
                "is not used with catenary.line_file (the file's section_ends_m cut its line \
                 into sections): leave it out",
            ));
        }
        let spans = c.spans;
        if n == 0 || n >= spans {
            return Ok(());
        }
        if let Some(m) = self.solver.modes {
            return Err(ScenarioError::field(
                "solver.modes",
                m,
                "is a count for one beam: a line cut into sections (catenary.section_spans) \
                 keeps every mode of each window below solver.mode_cutoff_hz; leave \
                 solver.modes out",
            ));
        }
        let sections = spans.div_ceil(n);
        let (behind, ahead) = self.section_window();
        let w = behind + 1 + ahead;
        if w > sections {
            // The longest sections that still fit the window, whose absent sides depend on the
            // section length (`Scenario::section_window`).
            let span_m = self.catenary_values().properties.span_m;
            let side = |set: Option<u32>, k: u32| {
                set.unwrap_or_else(|| {
                    ((super::WINDOW_REACH_M / (k as f64 * span_m)).ceil() as u32).max(1)
                })
            };
            let most = (1..spans).rev().find(|&k| {
                spans.div_ceil(k) >= side(c.sections_behind, k) + 1 + side(c.sections_ahead, k)
            });
            return Err(ScenarioError::field(
                "catenary.section_spans",
                n,
                format!(
                    "cuts the line's {spans} spans into {sections} sections, fewer than the \
                     moving window's {w} (catenary.sections_behind + 1 + \
                     catenary.sections_ahead): {}, or at least {spans} for one section",
                    match most {
                        Some(k) => format!("must be in 1..={k}"),
                        None => "the line is too short for this window".to_string(),
                    }
                ),
            ));
        }
        Ok(())
    }

    /// The shortest distance (m) that the moving window keeps behind the leading pantograph
    /// over its travel from `train.start_m`, with `behind` sections kept behind its section, on
    /// a sectioned line without overlap spans (`None`: one beam, or a line with overlaps, whose
    /// sections begin where the overlap before them ends and which the plant checks): for each
    /// section the pantograph enters, from where it enters it back to the start of the window's
    /// first section (infinite when every window starts at the line's start).
    fn window_reach_m(&self, behind: u32) -> Option<f64> {
        if self.line_file().is_some_and(|f| !f.overlaps.is_empty()) {
            return None;
        }
        let ends = self.section_ends();
        if ends.is_empty() {
            return None;
        }
        let x = self.support_positions();
        let entries: Vec<f64> = std::iter::once(x[0])
            .chain(ends.iter().map(|&k| x[k]))
            .collect();
        let (_, ahead) = self.section_window();
        let (n, width) = (entries.len(), (behind + 1 + ahead) as usize);
        use pcs_model::catenary::sections::{reach_behind_of, window_start};
        Some(reach_behind_of(
            &entries,
            x[x.len() - 1],
            self.train.start_m,
            |sec, _| window_start(sec, n, behind as usize, width),
        ))
    }

    /// Every trailing pantograph inside the moving window of a sectioned line, which follows the
    /// leading one ([`Scenario::window_reach_m`]; the plant checks the same on every line).
    fn validate_window_reach(&self) -> R {
        let Some(last) = self
            .train
            .pantographs
            .last()
            .filter(|_| self.train.pantographs.len() > 1)
        else {
            return Ok(());
        };
        let (behind, ahead) = self.section_window();
        let Some(reach) = self.window_reach_m(behind) else {
            return Ok(());
        };
        let d = last.offset_m;
        if d <= reach {
            return Ok(());
        }
        let i = self.train.pantographs.len() - 1;
        let sections = self.section_ends().len() as u32 + 1;
        let how = match self.catenary.sections_behind {
            Some(_) => "set",
            None => "unset: the default for this line's sections",
        };
        let enough = (behind + 1..=pcs_model::catenary::sections::MAX_WINDOW_SIDE as u32)
            .take_while(|b| b + 1 + ahead <= sections)
            .find(|&b| self.window_reach_m(b).is_some_and(|r| d <= r));
        let fix = match enough {
            Some(b) => format!("set catenary.sections_behind = {b} or more"),
            None => format!(
                "no window of this line's {sections} sections holds it (catenary.sections_behind \
                 + 1 + catenary.sections_ahead at most {sections}, catenary.sections_ahead = \
                 {ahead}): use longer sections, fewer pantographs or a smaller offset"
            ),
        };
        Err(ScenarioError::field(
            &format!("train.pantographs[{i}].offset_m"),
            show(d),
            format!(
                "must be at most {reach} m on this line: the moving window of sections follows \
                 the leading pantograph and keeps {behind} {sections_word} behind the leading \
                 pantograph's section (catenary.sections_behind = {behind}, {how}), which \
                 {hold} only {reach} m behind it where it enters a section; {fix}",
                reach = show((reach * 10.0).floor() / 10.0),
                sections_word = if behind == 1 { "section" } else { "sections" },
                hold = if behind == 1 { "holds" } else { "hold" }
            ),
        ))
    }

    /// The error of a line file whose `section_ends_m` gives fewer sections than the moving
    /// window (`behind` + 1 + `ahead`, each side a key's value or its default): at the file's
    /// line of `section_ends_m`, with how each side comes about and the settings that fit.
    fn window_too_large(
        &self,
        f: &crate::line_file::LineFile,
        sections: u32,
        (behind, ahead): (u32, u32),
    ) -> ScenarioError {
        let c = &self.catenary;
        let v = self.catenary_values();
        let len = v.length_m();
        let reach_m = if f.expansion_joints.is_empty() {
            super::WINDOW_REACH_M
        } else {
            super::WINDOW_REACH_EXPANSION_M
        };
        let side = |key: &str, set: Option<u32>, n: u32| match set {
            Some(_) => format!("catenary.{key} = {n} (set)"),
            None => format!(
                "catenary.{key} = {n} (unset: the fewest sections of the file's mean section, \
                 {} m, that reach {} m{})",
                show(len / sections as f64),
                show(reach_m),
                if f.expansion_joints.is_empty() {
                    ""
                } else {
                    ", as on a line with expansion joints"
                }
            ),
        };
        let ends = f
            .section_ends_m
            .iter()
            .map(|&x| show(x))
            .collect::<Vec<_>>()
            .join(", ");
        // Equal sections: the fewest that hold the window that their own length gives.
        let fits = |n: u32| {
            let side = |set: Option<u32>| {
                set.unwrap_or_else(|| ((reach_m * n as f64 / len).ceil() as u32).max(1))
            };
            n >= side(c.sections_behind) + 1 + side(c.sections_ahead)
        };
        let more = match (2..=v.spans as u32).find(|&n| fits(n)) {
            Some(n) => format!(
                "cut the line into at least {n} sections ({} ends in section_ends_m, about \
                 every {:.1} m), or ",
                n - 1,
                len / n as f64
            ),
            None => String::new(),
        };
        let (b, a) = ((sections - 1) / 2, sections / 2);
        ScenarioError::LineFile {
            path: f.path.clone(),
            line: f.section_ends_line,
            message: format!(
                "`section_ends_m` = [{ends}] cuts the line of {} m into {sections} sections, fewer \
                 than the moving window of {} sections (catenary.sections_behind + 1 + \
                 catenary.sections_ahead, with {} and {}): the window must be at most \
                 {sections} sections: {more}set catenary.sections_behind and \
                 catenary.sections_ahead (e.g. catenary.sections_behind = {b} and \
                 catenary.sections_ahead = {a}), or leave section_ends_m out for one beam",
                show(len),
                behind + 1 + ahead,
                side("sections_behind", c.sections_behind, behind),
                side("sections_ahead", c.sections_ahead, ahead),
            ),
        }
    }

    /// A line file: read from the path the key names, no key that it replaces, its layout in
    /// range (errors at the file and line of the entry), its measured profile covering the
    /// pantograph's travel, its supports carrying the rail and the rail spanning between them.
    fn validate_line_file(&self) -> R {
        let c = &self.catenary;
        let Some(f) = self.line_file() else {
            return Err(ScenarioError::field(
                "catenary.line_file",
                format!("{:?}", c.line_file),
                "was not read: a scenario with a line file is read with Scenario::load_line \
                 (as every scenario loaded from text is)",
            ));
        };
        let replaced = |key: &str, v: String| {
            ScenarioError::field(
                key,
                v,
                "is not used with catenary.line_file (the file places the supports and joints): \
                 leave it out",
            )
        };
        if let Some(v) = c.span_m {
            return Err(replaced("catenary.span_m", show(v)));
        }
        if let Some(v) = c.joint_spacing_m {
            return Err(replaced("catenary.joint_spacing_m", show(v)));
        }
        if c.joint_offset_m != 0.0 {
            return Err(replaced("catenary.joint_offset_m", show(c.joint_offset_m)));
        }
        let n = f.supports.len().saturating_sub(1);
        if c.spans as usize != n {
            return Err(ScenarioError::field(
                "catenary.spans",
                c.spans,
                format!("the line file has {n} spans (the count comes from the file)"),
            ));
        }
        let ends = f.check_section_ends()?;
        f.check_overlaps()?;
        f.check_section_ends_at_overlaps(&ends)?;
        if !ends.is_empty() {
            if let Some(m) = self.solver.modes {
                return Err(ScenarioError::field(
                    "solver.modes",
                    m,
                    "is a count for one beam: a line cut into sections (the line file's \
                     section_ends_m) keeps every mode of each window below \
                     solver.mode_cutoff_hz; leave solver.modes out",
                ));
            }
            let (behind, ahead) = self.section_window();
            let w = behind + 1 + ahead;
            let sections = ends.len() as u32 + 1;
            if w > sections {
                return Err(self.window_too_large(f, sections, (behind, ahead)));
            }
        }
        let ne = self.solver.elements_per_span;
        let layout = self.line_layout().expect("the line file was read");
        if (2..=MAX_ELEMENTS_PER_SPAN).contains(&ne) {
            layout.validate(ne as usize).map_err(|e| f.error(&e))?;
            if !layout.overlaps.is_empty() {
                self.validate_overlap_run(&layout)?;
            }
        }
        let len = layout.length_m();
        if let (Some(a), Some(b)) = (layout.profile.first(), layout.profile.last()) {
            let x0 = self.train.start_m;
            if !(a.0 <= x0 && b.0 >= len) {
                return Err(ScenarioError::LineFile {
                    path: f.profile[0].origin.file.clone(),
                    line: None,
                    message: format!(
                        "the measured profile covers [{}, {}] m; it must cover the pantograph's \
                         travel from train.start_m = {x0} m to the end of the line at {len} m \
                         (outside its range the program has no wire height to use)",
                        a.0, b.0
                    ),
                });
            }
        }
        // Each interior support carries half of each span next to it, its own mass and the
        // joints of those half spans.
        let g = pcs_model::GRAVITY;
        let v = self.catenary_values();
        let sp = layout.spacing();
        for k in 1..sp.spans() {
            let (a, b) = (
                sp.start(k) - 0.5 * sp.len(k - 1),
                sp.start(k) + 0.5 * sp.len(k),
            );
            let joints: f64 = layout
                .joints
                .iter()
                .filter(|j| j.x_m >= a && j.x_m < b)
                .map(|j| j.mass_kg)
                .sum();
            let s = &layout.supports[k];
            let load = (v.properties.rho_a_kg_per_m * (b - a) + s.m_kg + joints) * g;
            if !(load / s.k_n_per_m <= MAX_STATIC_SAG_M) {
                return Err(f.error(&pcs_model::catenary::line::LineError {
                    entry: pcs_model::catenary::line::Entry::Support(k),
                    field: "k_eq_n_per_m".into(),
                    value: show(s.k_n_per_m),
                    range: format!(
                        "the support is too soft to carry the rail: it would sag by {} m under \
                         the {} N it carries, more than the {MAX_STATIC_SAG_M} m this model \
                         represents; the stiffness must be at least {} N/m",
                        show4(load / s.k_n_per_m),
                        show4(load),
                        show4(load / MAX_STATIC_SAG_M)
                    ),
                }));
            }
        }
        let sag = pcs_model::catenary::static_sag(&crate::build::catenary_params(self));
        let shortest = (0..sp.spans())
            .map(|k| sp.len(k))
            .fold(f64::INFINITY, f64::min);
        let max = sag.max_sag(shortest / 20.0);
        if !(max <= MAX_STATIC_SAG_M) {
            return Err(ScenarioError::field(
                "catenary.ei_n_m2",
                show(v.properties.ei_n_m2),
                format!(
                    "the rail is too flexible to span between the supports of the line file: \
                     its static sag would be {} m, more than the {MAX_STATIC_SAG_M} m this \
                     model represents; raise the bending stiffness or shorten the spans",
                    show4(max)
                ),
            ));
        }
        Ok(())
    }

    /// A run on a line with overlap spans: every pantograph starts on one rail, and the train
    /// has at most half the pantographs of a line without overlaps (each meets two rails over
    /// an overlap span).
    fn validate_overlap_run(&self, layout: &pcs_model::catenary::line::LineLayout) -> R {
        let n = self.train.pantographs.len();
        let most = pcs_model::plant::MAX_PANTOGRAPHS / 2;
        if n > most {
            return Err(ScenarioError::field(
                "train.pantographs",
                format!("{n} entries"),
                format!(
                    "at most {most} pantographs on a line with overlap spans (the line file's \
                     [[overlaps]]: each pantograph meets two rails over an overlap span)"
                ),
            ));
        }
        // The leading pantograph's offset is 0 (an entry's or, without entries, its own).
        let offsets = self.train.pantographs.iter().map(|e| e.offset_m);
        let x0 = self.train.start_m;
        for (i, offset) in std::iter::once(0.0).chain(offsets.skip(1)).enumerate() {
            let x = x0 - offset;
            for o in &layout.overlaps {
                let (a, b) = (layout.supports[o.span].x_m, layout.supports[o.span + 1].x_m);
                if !(x >= a && x < b) {
                    continue;
                }
                return Err(if i == 0 {
                    ScenarioError::field(
                        "train.start_m",
                        show(x0),
                        format!(
                            "the pantograph must start on one rail, not over the overlap span \
                             from {a} to {b} m: start before or after it"
                        ),
                    )
                } else {
                    ScenarioError::field(
                        &format!("train.pantographs[{i}].offset_m"),
                        show(offset),
                        format!(
                            "every pantograph must start on one rail: at train.start_m less \
                             this offset ({} m) it would start over the overlap span from {a} \
                             to {b} m (change the offset or train.start_m)",
                            show(x)
                        ),
                    )
                });
            }
        }
        Ok(())
    }

    /// The supports must carry the rail and the rail must span between them: the model holds the
    /// rail at its nominal height on pre-adjusted supports and is linear about that state, which
    /// a rigid catenary satisfies (its static deflections are millimetres), so a static
    /// deflection beyond [`MAX_STATIC_SAG_M`] is refused with what it would be.
    fn validate_sag(&self) -> R {
        let v = self.catenary_values();
        let g = pcs_model::GRAVITY;
        let joints_per_m = if v.properties.joint_mass_kg > 0.0 {
            v.properties.joint_mass_kg / v.properties.joint_spacing_m
        } else {
            0.0
        };
        let support_load_n = (v.properties.rho_a_kg_per_m * v.properties.span_m
            + v.properties.m_eq_kg
            + joints_per_m * v.properties.span_m)
            * g;
        let support_sag = support_load_n / v.properties.k_eq_n_per_m;
        if support_sag > MAX_STATIC_SAG_M {
            return Err(ScenarioError::field(
                "catenary.k_eq_n_per_m",
                show(v.properties.k_eq_n_per_m),
                format!(
                    "the supports are too soft to carry the rail: each would sag by {} m under \
                     the {} N it carries (rail over one span, suspension mass and joints; \
                     catenary.rho_a_kg_per_m, catenary.span_m, catenary.m_eq_kg, \
                     catenary.joint_mass_kg), more than the {MAX_STATIC_SAG_M} m this model \
                     represents (a rigid catenary's supports deflect by millimetres); the \
                     stiffness must be at least {} N/m",
                    show4(support_sag),
                    show4(support_load_n),
                    show4(support_load_n / MAX_STATIC_SAG_M)
                ),
            ));
        }
        // The beam between the supports: the exact continuous-beam sag (as the model computes it)
        // under the rail's weight and the joint weights.
        let mut joints = Vec::new();
        let len = v.length_m();
        if v.properties.joint_mass_kg > 0.0 {
            let mut xj = v.joint_offset_m.rem_euclid(v.properties.joint_spacing_m);
            while xj < len {
                if xj > 0.0 {
                    joints.push((xj, v.properties.joint_mass_kg * g));
                }
                xj += v.properties.joint_spacing_m;
            }
        }
        let sag = pcs_model::catenary::sag::StaticSag::new(
            v.spans,
            v.properties.span_m,
            v.properties.ei_n_m2,
            v.properties.rho_a_kg_per_m * g,
            &joints,
        );
        let max = sag.max_sag(v.properties.span_m / 20.0);
        if !(max <= MAX_STATIC_SAG_M) {
            return Err(ScenarioError::field(
                "catenary.ei_n_m2",
                show(v.properties.ei_n_m2),
                format!(
                    "the rail is too flexible to span between its supports: its static sag \
                     would be {} m (weight catenary.rho_a_kg_per_m and busbar joints over \
                     catenary.span_m), more than the {MAX_STATIC_SAG_M} m this model represents \
                     (a rigid catenary sags by millimetres); raise the bending stiffness or \
                     shorten the span",
                    show4(max)
                ),
            ));
        }
        Ok(())
    }

    /// The pantograph table's checks (`super::pantographs::check`): the keys of the other
    /// models unset, then the preset's model's checks that relate keys.
    fn validate_pantograph(&self) -> R {
        super::pantographs::check(self)
    }

    fn validate_train_contact(&self) -> R {
        let v = self.train.speed_kmh;
        let v = match self.train.end_speed_kmh {
            // The slower end bounds the run's length in steps.
            Some(v1) => v.min(v1),
            None => v,
        };
        let len = self.catenary_values().length_m();
        // The run is preallocated: refuse runs of absurd length before they start.
        let dt = self.solver.dt_s;
        let steps = (len - self.train.start_m.max(0.0)) / (v / 3.6 * dt);
        // (An invalid dt is reported by the solver checks.)
        if dt.is_finite() && dt > 0.0 && steps.is_finite() && steps > MAX_STEPS {
            return Err(ScenarioError::field(
                "train.speed_kmh",
                v,
                format!(
                    "this run would take {steps:.3e} steps (more than {MAX_STEPS:.0e}): raise train.speed_kmh or solver.dt_s, or shorten catenary.spans"
                ),
            ));
        }
        let roof = &self.train.roof;
        // Every roof motion drives the pantograph's lowest stage through its spring and damper.
        let lumped_only = |key: &str, value: String, unset: &str| {
            if self.takes_roof_motion() {
                return Ok(());
            }
            Err(ScenarioError::field(
                key,
                value,
                format!(
                    "the roof motion drives the pantograph's lowest stage through its spring and \
                     damper to the roof (a lumped preset's, or \"one-mass\"'s); the base motion \
                     of pantograph.preset = \"{}\" is not modelled: {unset} with it, or choose \
                     a lumped preset or \"one-mass\"",
                    self.pantograph.preset.name()
                ),
            ))
        };
        if !roof.series_file.is_empty() {
            if roof.rms_mm > 0.0 || !roof.psd_file.is_empty() {
                return Err(ScenarioError::field(
                    "train.roof.series_file",
                    format!("{:?}", roof.series_file),
                    "must be the roof's only motion: with it train.roof.rms_mm must be 0 and \
                     train.roof.psd_file empty",
                ));
            }
            let series = crate::roof::read_series(&roof.series_file)?;
            // The run's duration: uniform acceleration from the start speed to the end speed.
            let v1 = self.train.end_speed_kmh.unwrap_or(self.train.speed_kmh);
            let run_s =
                2.0 * (len - self.train.start_m.max(0.0)) / ((self.train.speed_kmh + v1) / 3.6);
            let (t0, t1) = (series[0].0, series[series.len() - 1].0);
            if t0 > 0.0 || t1 < run_s {
                return Err(ScenarioError::field(
                    "train.roof.series_file",
                    format!("{:?}: {} s to {} s", roof.series_file, show(t0), show(t1)),
                    format!(
                        "must cover the run, from 0 s to {} s (train.start_m to the end of the \
                         line at the train's speed): the series is shorter than the run",
                        show(run_s)
                    ),
                ));
            }
            lumped_only(
                "train.roof.series_file",
                format!("{:?}", roof.series_file),
                "leave it empty",
            )?;
        }
        if !roof.psd_file.is_empty() {
            if roof.rms_mm > 0.0 {
                return Err(ScenarioError::field(
                    "train.roof.rms_mm",
                    show(roof.rms_mm),
                    "must be 0 with train.roof.psd_file: the PSD gives the roof motion's size",
                ));
            }
            let psd = crate::roof::read_psd(&roof.psd_file)?;
            let top = psd.last().map_or(0.0, |r| r.0);
            if dt.is_finite() && dt > 0.0 && top > 1.0 / (20.0 * dt) {
                return Err(ScenarioError::field(
                    "train.roof.psd_file",
                    format!("{:?}: a last frequency of {} Hz", roof.psd_file, show(top)),
                    format!(
                        "must be at most {} Hz: 20 time steps per period of solver.dt_s = {} s",
                        show(1.0 / (20.0 * dt)),
                        show(dt)
                    ),
                ));
            }
            lumped_only(
                "train.roof.psd_file",
                format!("{:?}", roof.psd_file),
                "leave it empty",
            )?;
        }
        if roof.rms_mm > 0.0 {
            if roof.f_max_hz <= roof.f_min_hz {
                return Err(ScenarioError::field(
                    "train.roof.f_max_hz",
                    show(roof.f_max_hz),
                    format!(
                        "must be above train.roof.f_min_hz ({} Hz)",
                        show(roof.f_min_hz)
                    ),
                ));
            }
            if dt.is_finite() && dt > 0.0 && roof.f_max_hz > 1.0 / (20.0 * dt) {
                return Err(ScenarioError::field(
                    "train.roof.f_max_hz",
                    show(roof.f_max_hz),
                    format!(
                        "must be at most {} Hz: 20 time steps per period of solver.dt_s = {} s",
                        show(1.0 / (20.0 * dt)),
                        show(dt)
                    ),
                ));
            }
            lumped_only("train.roof.rms_mm", show(roof.rms_mm), "must be 0")?;
        }
        let x0 = self.train.start_m;
        if !(x0.is_finite() && x0 >= 0.0 && x0 < len) {
            return Err(ScenarioError::field(
                "train.start_m",
                x0,
                format!("must be in [0, {len}) m, the line length catenary.spans × span"),
            ));
        }
        let kc = self.contact.stiffness;
        let uplift = self.uplift_n();
        if uplift / kc > MAX_PENETRATION_M {
            return Err(ScenarioError::field(
                "contact.stiffness_n_per_m",
                show(kc),
                format!(
                    "too soft for the static uplift of {} N (pantograph.uplift_n, or the target \
                     f0 from train.speed_kmh): the head would sink {} m into the wire, more than \
                     the {MAX_PENETRATION_M} m the penalty contact represents; must be at least {} \
                     N/m",
                    show(uplift),
                    show4(uplift / kc),
                    show4(uplift / MAX_PENETRATION_M)
                ),
            ));
        }
        let irr = &self.catenary.irregularity;
        let travel = v / 3.6 * dt;
        if irr.wear_amplitude_mm > 0.0
            && dt.is_finite()
            && irr.wear_wavelength_m < MIN_STEPS_PER_WEAR_WAVELENGTH * travel
        {
            return Err(ScenarioError::field(
                "catenary.irregularity.wear_wavelength_m",
                show(irr.wear_wavelength_m),
                format!(
                    "shorter than {MIN_STEPS_PER_WEAR_WAVELENGTH} time steps of travel \
                     ({MIN_STEPS_PER_WEAR_WAVELENGTH} × train.speed_kmh / 3.6 × solver.dt_s = {} m): \
                     the time step would alias the wear; lengthen the wavelength or reduce \
                     solver.dt_s (or set wear_amplitude_mm = 0)",
                    show4(MIN_STEPS_PER_WEAR_WAVELENGTH * travel)
                ),
            ));
        }
        Ok(())
    }

    fn validate_solver(&self) -> R {
        let s = &self.solver;
        let spans = self.catenary.spans;
        if let Some(m) = s.modes {
            if m < spans {
                return Err(ScenarioError::field(
                    "solver.modes",
                    m,
                    format!(
                        "too few modes for the span count: solver.modes = {m} but \
                         catenary.spans = {spans} needs at least {spans} (one per span)"
                    ),
                ));
            }
            // The Hermite beam mesh of pcs-model (ne elements per span, N spans, pinned at both
            // ends) has 2·(ne·N + 1) − 2 = 2·ne·N free degrees of freedom; the suspension masses
            // sit on its nodes and add none. A busbar joint that does not fall on a node adds a
            // node (and degrees of freedom), so 2·ne·N is a conservative bound on the modes.
            let max = 2u64 * s.elements_per_span as u64 * spans as u64;
            if m as u64 > max {
                return Err(ScenarioError::field(
                    "solver.modes",
                    m,
                    format!(
                        "must be at most 2 × solver.elements_per_span × catenary.spans = {max} \
                         (the beam mesh's degrees of freedom without joint nodes); raise \
                         solver.elements_per_span"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_control(&self) -> R {
        let c = &self.control;
        let ts = c.sample_time_ms * 1e-3;
        let ratio = ts / self.solver.dt_s;
        if !matches!(as_integer(ratio), Some(n) if n >= 1.0) {
            return Err(ScenarioError::field(
                "solver.dt_s",
                self.solver.dt_s,
                format!(
                    "must be <= control.sample_time_ms = {} ms and divide it (Ts/dt = {ratio} is \
                     not an integer >= 1)",
                    c.sample_time_ms
                ),
            ));
        }
        for (field, d) in [
            ("control.sensor_delay_ms", c.sensor_delay_ms),
            ("control.actuator_delay_ms", c.actuator_delay_ms),
        ] {
            if as_integer(d / c.sample_time_ms).is_none() {
                return Err(ScenarioError::field(
                    field,
                    d,
                    format!(
                        "must be a multiple of control.sample_time_ms = {} ms",
                        c.sample_time_ms
                    ),
                ));
            }
        }
        if let Some(f) = c.anti_alias_hz {
            let nyq = 0.5 / self.solver.dt_s;
            if !(f.is_finite() && f > 0.0 && f < nyq) {
                return Err(ScenarioError::field(
                    "control.anti_alias_hz",
                    f,
                    format!("must be > 0 and < 1/(2 solver.dt_s) = {nyq} Hz"),
                ));
            }
        }
        // Each controller's checks, from the controller table (`crate::controllers`).
        crate::controllers::check(self)
    }

    /// What the plant needs of the whole scenario: where the control can act, a static force
    /// the multibody air spring can make, and a time step the integrator resolves.
    fn validate_plant(&self) -> R {
        let head_mass_kg = super::pantographs::check_plant(self)?;
        let mesh = pcs_model::catenary::Mesh::of(&crate::build::catenary_params(self));
        pcs_model::plant::check_time_step(
            self.solver.dt_s,
            self.contact.stiffness,
            head_mass_kg,
            mesh.shortest_element_m(),
            self.speed_m_per_s(),
        )
        .map_err(model_error)
    }

    fn validate_stats(&self) -> R {
        let s = &self.stats;
        let c = self.catenary_values();
        if s.skip_start_spans as u64 + s.skip_end_spans as u64 >= c.spans as u64 {
            return Err(ScenarioError::field(
                "stats.skip_start_spans",
                s.skip_start_spans,
                format!(
                    "the statistics window leaves nothing: stats.skip_start_spans + \
                     stats.skip_end_spans = {} must be < catenary.spans = {}",
                    s.skip_start_spans as u64 + s.skip_end_spans as u64,
                    c.spans
                ),
            ));
        }
        let (_, w1) = self.stats_window_m();
        if self.train.start_m >= w1 {
            return Err(ScenarioError::field(
                "train.start_m",
                self.train.start_m,
                if self.catenary.line_file.is_empty() {
                    format!(
                        "the statistics window leaves nothing: it ends at (catenary.spans − \
                         stats.skip_end_spans) × span = {w1} m, so the start must be before that"
                    )
                } else {
                    format!(
                        "the statistics window leaves nothing: it ends at support catenary.spans \
                         − stats.skip_end_spans of the line file, at {w1} m, so the start must be \
                         before that"
                    )
                },
            ));
        }
        let nyq = 0.5 / self.solver.dt_s;
        if !(s.cutoff_hz.is_finite() && s.cutoff_hz > 0.0 && s.cutoff_hz < nyq) {
            return Err(ScenarioError::field(
                "stats.cutoff_hz",
                s.cutoff_hz,
                format!("must be > 0 and < 1/(2 solver.dt_s) = {nyq} Hz"),
            ));
        }
        if !(s.growth_limit >= 1.0) {
            return Err(ScenarioError::field(
                "stats.growth_limit",
                s.growth_limit,
                "must be >= 1 (inf disables the growth test)",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_ratio_tolerance() {
        assert_eq!(as_integer(10.0), Some(10.0));
        assert_eq!(as_integer(1e-3 / 1e-4), Some(10.0)); // 9.999999999999998
        assert_eq!(as_integer(10.0 + 1e-7), None);
        assert_eq!(as_integer(0.0), Some(0.0));
        assert_eq!(as_integer(3.5), None);
    }

    #[test]
    fn rule_rows_parse_to_term_indices() {
        let mut rows = vec!["PB PB PM PM PS ZO ZO".to_string(); 7];
        rows[6] = "nb nm ns zo ps pm pb".to_string();
        let t = parse_rule_table("x", &rows).unwrap();
        use pcs_control::fuzzy::Term::*;
        assert_eq!(t[0], [PB, PB, PM, PM, PS, ZO, ZO]);
        assert_eq!(t[6], [NB, NM, NS, ZO, PS, PM, PB]);
        rows[2] = "PB PB PM".to_string();
        let e = parse_rule_table("x", &rows).unwrap_err();
        assert_eq!(e.key(), Some("x[2]"));
    }
}
