//! The scenario's field table: one entry per key (dotted key, type, unit, valid range, doc, how
//! to read it from a [`Scenario`]). It drives the range checks of validation
//! ([`check_ranges`]), the commented template of `pcsim scenario` ([`template`]), the key
//! reference in `docs/scenario.md` ([`markdown`]) and the keys the fuzz target generates.
//!
//! The storage and the defaults are the serde structs of [`super`] (each `Default` impl); a test
//! (`tests/scenario.rs`) checks that every key the structs serialize has exactly one entry here
//! and that every entry names a key the structs have, so no key can be added to one and not the
//! other. Checks that relate several keys (a delay that must be a multiple of the sample time,
//! a window that must leave spans, the static sag) stay in `validate.rs`; each entry's `also`
//! says them in words.

use super::{target_force_n, Scenario, ScenarioError};

/// The value of one key in a scenario, as the table reads it.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A number.
    Float(f64),
    /// An integer.
    Int(u64),
    /// A boolean.
    Bool(bool),
    /// A string or a choice's name.
    Text(String),
    /// A list of numbers.
    Floats(Vec<f64>),
    /// A list of strings (fuzzy rule rows).
    Rows(Vec<String>),
    /// A list of `[from, to]` bands.
    Bands(Vec<[f64; 2]>),
    /// An optional key that is not set.
    Absent,
}

impl From<f64> for Value {
    fn from(x: f64) -> Self {
        Value::Float(x)
    }
}
impl From<u32> for Value {
    fn from(x: u32) -> Self {
        Value::Int(x as u64)
    }
}
impl From<u64> for Value {
    fn from(x: u64) -> Self {
        Value::Int(x)
    }
}
impl From<bool> for Value {
    fn from(x: bool) -> Self {
        Value::Bool(x)
    }
}
impl From<&str> for Value {
    fn from(x: &str) -> Self {
        Value::Text(x.to_string())
    }
}
impl<T: Into<Value> + Clone> From<&Option<T>> for Value {
    fn from(x: &Option<T>) -> Self {
        x.clone().map_or(Value::Absent, Into::into)
    }
}
impl From<Vec<f64>> for Value {
    fn from(x: Vec<f64>) -> Self {
        Value::Floats(x)
    }
}
impl From<Vec<String>> for Value {
    fn from(x: Vec<String>) -> Self {
        Value::Rows(x)
    }
}

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ty {
    /// A number (TOML float or integer).
    Float,
    /// A non-negative integer.
    Int,
    /// `true` or `false`.
    Bool,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A string (a path).
    Text,
    /// A list of numbers, one per lumped mass.
    Floats,
    /// Seven strings of seven fuzzy terms.
    Rows,
    /// A list of `[from, to]` bands.
    Bands,
}

/// The valid range of a key on its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// No range of its own (choices, booleans, seeds, strings, tables).
    Any,
    /// A finite number in `lo..hi`, each end open or closed.
    Float {
        /// Lower end.
        lo: f64,
        /// Whether `lo` itself is excluded.
        lo_open: bool,
        /// Upper end.
        hi: f64,
        /// Whether `hi` itself is excluded.
        hi_open: bool,
    },
    /// An integer in `lo..=hi`.
    Int {
        /// Smallest value.
        lo: u64,
        /// Largest value.
        hi: u64,
    },
}

/// `[lo, hi]`.
pub const fn closed(lo: f64, hi: f64) -> Range {
    Range::Float {
        lo,
        lo_open: false,
        hi,
        hi_open: false,
    }
}
/// `(lo, hi]`.
pub const fn open_closed(lo: f64, hi: f64) -> Range {
    Range::Float {
        lo,
        lo_open: true,
        hi,
        hi_open: false,
    }
}
/// `[lo, hi)`.
pub const fn closed_open(lo: f64, hi: f64) -> Range {
    Range::Float {
        lo,
        lo_open: false,
        hi,
        hi_open: true,
    }
}
/// `lo..=hi`.
pub const fn ints(lo: u64, hi: u64) -> Range {
    Range::Int { lo, hi }
}

impl Range {
    /// The range in words, with the unit, e.g. `in [0.5, 1000] m`.
    pub fn words(&self, unit: &str) -> String {
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        match *self {
            Range::Any => String::new(),
            Range::Float {
                lo,
                lo_open,
                hi,
                hi_open,
            } => format!(
                "in {}{}, {}{}{u}",
                if lo_open { "(" } else { "[" },
                super::validate::show(lo),
                super::validate::show(hi),
                if hi_open { ")" } else { "]" }
            ),
            Range::Int { lo, hi } => format!("an integer in {lo}..={hi}"),
        }
    }

    fn contains(&self, v: &Value) -> bool {
        match (*self, v) {
            (Range::Any, _) | (_, Value::Absent) => true,
            (
                Range::Float {
                    lo,
                    lo_open,
                    hi,
                    hi_open,
                },
                Value::Float(x),
            ) => {
                x.is_finite()
                    && if lo_open { *x > lo } else { *x >= lo }
                    && if hi_open { *x < hi } else { *x <= hi }
            }
            (Range::Int { lo, hi }, Value::Int(n)) => (lo..=hi).contains(n),
            _ => true,
        }
    }
}

/// One key of the scenario.
#[derive(Clone, Copy)]
pub struct Field {
    /// Dotted key as the user writes it, e.g. `catenary.span_m`.
    pub key: &'static str,
    /// What it holds.
    pub ty: Ty,
    /// Unit in words (empty: dimensionless or none).
    pub unit: &'static str,
    /// The valid range of the key on its own (of each item, for a list of numbers).
    pub range: Range,
    /// Whether the key may be absent (an optional override).
    pub optional: bool,
    /// What the key is.
    pub doc: &'static str,
    /// Conditions that involve other keys, in words (checked in `validate.rs`); may be empty.
    pub also: &'static str,
    /// What applies when an optional key is absent, in words.
    pub absent: &'static str,
    /// The key's value in a scenario.
    pub get: fn(&Scenario) -> Value,
    /// The value that applies when an optional key is absent (printed commented out).
    pub applies: Option<fn(&Scenario) -> Value>,
}

impl std::fmt::Debug for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Field").field("key", &self.key).finish()
    }
}

impl Field {
    /// The section (dotted path) the key is in.
    pub fn section(&self) -> &'static str {
        self.key.rsplit_once('.').map_or("", |(s, _)| s)
    }

    /// The key's name within its section.
    pub fn name(&self) -> &'static str {
        self.key.rsplit_once('.').map_or(self.key, |(_, n)| n)
    }

    /// The type in words.
    pub fn type_words(&self) -> String {
        match self.ty {
            Ty::Float => "number".into(),
            Ty::Int => "integer".into(),
            Ty::Bool => "true | false".into(),
            Ty::Choice(names) => names
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect::<Vec<_>>()
                .join(" | "),
            Ty::Text => "string".into(),
            Ty::Floats => "list of numbers".into(),
            Ty::Rows => "7 strings of 7 terms".into(),
            Ty::Bands => "list of [from, to]".into(),
        }
    }

    /// The range and the conditions on other keys in words (may be empty).
    pub fn valid_words(&self) -> String {
        let mut parts = Vec::new();
        let r = self.range.words(self.unit);
        if !r.is_empty() {
            parts.push(if self.ty == Ty::Floats {
                format!("each {r}")
            } else {
                r
            });
        }
        if !self.also.is_empty() {
            parts.push(self.also.to_string());
        }
        parts.join("; ")
    }

    /// The default in words: the value of the default scenario, or what applies when absent.
    pub fn default_words(&self) -> String {
        let d = Scenario::default();
        match (self.get)(&d) {
            Value::Absent => match self.applies.map(|a| toml_value(&a(&d))) {
                Some(v) if !v.is_empty() && v != "[]" => {
                    format!("{} ({v} in the default scenario)", self.absent)
                }
                _ => self.absent.to_string(),
            },
            v => toml_value(&v),
        }
    }

    /// Checks the key's own range in `s`, naming the key, the value and the range.
    pub fn check(&self, s: &Scenario) -> Result<(), ScenarioError> {
        let v = (self.get)(s);
        let bad = |value: String, key: String| {
            Err(ScenarioError::field(
                &key,
                value,
                format!("must be {}", self.range.words(self.unit)),
            ))
        };
        match &v {
            Value::Floats(xs) => {
                for (i, x) in xs.iter().enumerate() {
                    if !self.range.contains(&Value::Float(*x)) {
                        return bad(super::validate::show(*x), format!("{}[{i}]", self.key));
                    }
                }
                Ok(())
            }
            Value::Float(x) if !self.range.contains(&v) => {
                bad(super::validate::show(*x), self.key.to_string())
            }
            Value::Int(n) if !self.range.contains(&v) => bad(n.to_string(), self.key.to_string()),
            _ => Ok(()),
        }
    }
}

/// A section: its dotted path and what it is.
type Section = (&'static str, &'static str);

/// The sections in the order of the template, with what each is: those before the pantograph
/// models', each model's in the order of the pantograph table (`super::pantographs`), those
/// before the controllers', each controller's in the order of the controller table
/// (`crate::controllers`), then the rest.
pub const SECTIONS: &[(&str, &str)] = &SECTIONS_ARRAY;

const SECTIONS_ARRAY: [Section; count(SECTION_GROUPS)] = concat(SECTION_GROUPS);

/// The groups of sections, in template order.
const SECTION_GROUPS: &[&[&[Section]]] = &[
    &[SECTIONS_BEFORE_PANTOGRAPHS],
    super::pantographs::SECTION_PARTS,
    &[SECTIONS_BEFORE_CONTROLLERS],
    crate::controllers::SECTION_PARTS,
    &[SECTIONS_AFTER_CONTROLLERS],
];

/// The sections before the pantograph models', in template order.
const SECTIONS_BEFORE_PANTOGRAPHS: &[Section] = &[
    (
        "catenary",
        "Rigid catenary (paper §2.2, Fig. 2, Eq. 2): conductor rail as one Euler–Bernoulli beam over \
         `spans` spans, pinned at both ends, on suspensions (m_eq, k_eq) at every interior support. \
         The preset gives the values below that are commented out; a key set here overrides it. \
         The supports must carry the rail and the rail must span between them: a static sag above \
         0.1 m is refused with what it would be.",
    ),
    (
        "catenary.irregularity",
        "Contact-wire irregularities added to the wire height the pantograph meets (off by default): \
         wear W(x) = (A_w/2)(1 − cos 2πx/λ_w) and seeded Gaussian support-height errors.",
    ),
    (
        "pantograph",
        "Pantograph. Lumped presets: masses in series, index 1 = head, the last on a spring and \
         damper to the roof, the static uplift on the lowest mass.",
    ),
];

/// The sections between the pantograph models' and the controllers', in template order.
const SECTIONS_BEFORE_CONTROLLERS: &[Section] = &[
    ("train", "The train: it runs from start_m towards the far end."),
    (
        "train.roof",
        "Vertical motion of the car roof under the pantograph (off by default): a flat displacement \
         spectrum of RMS rms_mm between f_min_hz and f_max_hz or the spectrum of a measured PSD \
         (psd_file), 64 sines with seeded phases, or a measured series (series_file), taken \
         relative to the roof's position at the start; it drives the lowest stage of a lumped pantograph or of \
         \"one-mass\" through its spring and damper to the roof (not the multibody frame).",
    ),
    (
        "contact",
        "Penalty contact (paper Eq. 3), one-sided: Fc = kc (yp − yc) + cc (ẏp − ẏc) in contact, else 0.",
    ),
    (
        "solver",
        "Numerics. The time step must resolve the head-on-contact mode (20 steps a period) and \
         must not let the pantograph cross a beam element in one step.",
    ),
    (
        "stats",
        "EN 50317 statistics over the window [skip_start_spans × span, (spans − skip_end_spans) × \
         span] of the line (cut to the part after train.start_m); with catenary.line_file, from \
         support skip_start_spans to support spans − skip_end_spans.",
    ),
    (
        "control",
        "Active control (paper Fig. 1): the controller samples the delayed contact force every \
         sample_time_ms; its torque reaches the pantograph after the actuator delay. Sign: e = Fc − \
         f0; a positive torque raises the head; positive gains act against e.",
    ),
];

/// The sections after the controllers', in template order.
const SECTIONS_AFTER_CONTROLLERS: &[Section] = &[("output", "Outputs.")];

pub(crate) const fn req(
    key: &'static str,
    ty: Ty,
    unit: &'static str,
    range: Range,
    doc: &'static str,
    also: &'static str,
    get: fn(&Scenario) -> Value,
) -> Field {
    Field {
        key,
        ty,
        unit,
        range,
        optional: false,
        doc,
        also,
        absent: "",
        get,
        applies: None,
    }
}

#[allow(clippy::too_many_arguments)]
pub(crate) const fn opt(
    key: &'static str,
    ty: Ty,
    unit: &'static str,
    range: Range,
    doc: &'static str,
    also: &'static str,
    absent: &'static str,
    get: fn(&Scenario) -> Value,
    applies: Option<fn(&Scenario) -> Value>,
) -> Field {
    Field {
        key,
        ty,
        unit,
        range,
        optional: true,
        doc,
        also,
        absent,
        get,
        applies,
    }
}

/// The dotted key of a scenario field's path: `dotted_key!(a.b.c)` is `"a.b.c"`.
macro_rules! dotted_key {
    ($first:ident $(. $rest:ident)*) => {
        concat!(stringify!($first) $(, ".", stringify!($rest))*)
    };
}
pub(crate) use dotted_key;

/// A required row read from the scenario's field of the same dotted path:
/// `req_field!(a.b.c, ty, unit, range, doc, also)` is
/// `req("a.b.c", ty, unit, range, doc, also, |s| s.a.b.c.into())`, so that a key is stated once.
macro_rules! req_field {
    ($first:ident $(. $rest:ident)*, $ty:expr, $unit:expr, $range:expr, $doc:expr, $also:expr $(,)?) => {
        $crate::scenario::schema::req(
            $crate::scenario::schema::dotted_key!($first $(. $rest)*),
            $ty,
            $unit,
            $range,
            $doc,
            $also,
            |s| s.$first $(.$rest)*.into(),
        )
    };
}
pub(crate) use req_field;

/// An optional row read from the scenario's `Option` field of the same dotted path:
/// `opt_field!(a.b.c, ty, unit, range, doc, also, absent)` is
/// `opt("a.b.c", ty, unit, range, doc, also, absent, |s| (&s.a.b.c).into(), None)`; a last
/// argument `applies` (the value that applies when absent) stands for that `None`.
macro_rules! opt_field {
    ($first:ident $(. $rest:ident)*, $ty:expr, $unit:expr, $range:expr, $doc:expr, $also:expr,
     $absent:expr $(,)?) => {
        $crate::scenario::schema::opt_field!(
            $first $(. $rest)*, $ty, $unit, $range, $doc, $also, $absent, None
        )
    };
    ($first:ident $(. $rest:ident)*, $ty:expr, $unit:expr, $range:expr, $doc:expr, $also:expr,
     $absent:expr, $applies:expr $(,)?) => {
        $crate::scenario::schema::opt(
            $crate::scenario::schema::dotted_key!($first $(. $rest)*),
            $ty,
            $unit,
            $range,
            $doc,
            $also,
            $absent,
            |s| (&s.$first $(.$rest)*).into(),
            $applies,
        )
    };
}
pub(crate) use opt_field;

use super::validate::{
    MAX_CONTACT_STIFFNESS as KC_MAX, MAX_GAIN as G, MAX_JOINT_SIGMA, MAX_SPANS,
    MAX_SUPPORT_SIGMA_MM, MAX_UPLIFT_N, MAX_WEAR_MM, MIN_CONTACT_STIFFNESS as KC_MIN,
};

const PRESET: &str = "the preset's value";

/// A catenary value that overrides the preset's (`catenary.NAME`, a number; absent: the
/// preset's, which the resolved values hold): `preset_row!(NAME, unit, range, doc, also)`.
macro_rules! preset_row {
    ($name:ident, $unit:expr, $range:expr, $doc:expr, $also:expr) => {
        opt_field!(
            catenary.$name,
            Ty::Float,
            $unit,
            $range,
            $doc,
            $also,
            PRESET,
            Some(|s| cat(s).properties.$name.into())
        )
    };
}
/// What applies when an optional controller key is absent.
pub(crate) const CTRL: &str = "the controller's default";

fn cat(s: &Scenario) -> super::CatenaryValues {
    s.catenary_values()
}

const CHOICES_CATENARY: &[&str] = &["hu2025-case1", "hu2025-case2", "chen2024"];
const CHOICES_PANTOGRAPH: &[&str] = &super::PantographPreset::NAMES;
const CHOICES_CONTROLLER: &[&str] = &super::ControllerKind::NAMES;
const CHOICES_ACTS_ON: &[&str] = &["hinge", "head", "upper-frame", "lower-frame"];

/// Every key of the scenario, in template order: the keys before the pantograph models' keys,
/// each model's rows in the order of the pantograph table (`super::pantographs`), the keys
/// before the controllers' sections, each controller's rows in the order of the controller
/// table (`crate::controllers`), then the rest.
pub const FIELDS: &[Field] = &FIELDS_ARRAY;

static FIELDS_ARRAY: [Field; count(FIELD_GROUPS)] = concat(FIELD_GROUPS);

/// The groups of rows, in template order.
const FIELD_GROUPS: &[&[&[Field]]] = &[
    &[FIELDS_BEFORE_PANTOGRAPHS],
    super::pantographs::FIELD_PARTS,
    &[FIELDS_BEFORE_CONTROLLERS],
    crate::controllers::FIELD_PARTS,
    &[FIELDS_AFTER_CONTROLLERS],
];

/// The number of items in every part of every group.
const fn count<T>(groups: &[&[&[T]]]) -> usize {
    let mut n = 0;
    let mut g = 0;
    while g < groups.len() {
        let mut i = 0;
        while i < groups[g].len() {
            n += groups[g][i].len();
            i += 1;
        }
        g += 1;
    }
    n
}

/// Every part of every group, one after the other (`N` is their [`count`]; the first part is
/// not empty).
const fn concat<T: Copy, const N: usize>(groups: &[&[&[T]]]) -> [T; N] {
    let mut out = [groups[0][0][0]; N];
    let mut n = 0;
    let mut g = 0;
    while g < groups.len() {
        let mut i = 0;
        while i < groups[g].len() {
            let mut j = 0;
            while j < groups[g][i].len() {
                out[n] = groups[g][i][j];
                n += 1;
                j += 1;
            }
            i += 1;
        }
        g += 1;
    }
    out
}

/// The keys before the pantograph models' keys, in template order.
#[rustfmt::skip]
const FIELDS_BEFORE_PANTOGRAPHS: &[Field] = &[
    // [catenary]
    req("catenary.preset", Ty::Choice(CHOICES_CATENARY), "", Range::Any,
        "Parameter set (see `pcsim presets`).", "",
        |s| s.catenary.preset.name().into()),
    req_field!(catenary.spans, Ty::Int, "", ints(2, MAX_SPANS as u64),
        "Number of spans N; the beam runs from 0 to N·span, pinned at both ends.",
        "spans × solver.elements_per_span <= 100000"),
    preset_row!(span_m, "m", closed(0.5, 1000.0),
        "Span length (distance between supports).", ""),
    preset_row!(rho_a_kg_per_m, "kg/m", closed(0.01, 1.0e4),
        "Mass per unit length of rail and wire ρA.", ""),
    preset_row!(ei_n_m2, "N m²", closed(1.0, 1.0e12),
        "Bending stiffness EI.", "the rail's static sag between the supports at most 0.1 m"),
    preset_row!(k_eq_n_per_m, "N/m", open_closed(0.0, 1.0e13),
        "Equivalent stiffness of one suspension k_eq.",
        "each support's sag under the weight it carries at most 0.1 m"),
    preset_row!(m_eq_kg, "kg", closed(0.0, 1.0e5),
        "Equivalent mass of one suspension m_eq.", ""),
    preset_row!(joint_mass_kg, "kg", closed(0.0, 1.0e4),
        "Mass of one busbar joint (0: no joints).", ""),
    preset_row!(joint_spacing_m, "m", closed(0.01, 1.0e5),
        "Distance between busbar joints.",
        "at least one beam element (span / solver.elements_per_span) when joints have mass"),
    req_field!(catenary.joint_offset_m, Ty::Float, "m", Range::Any,
        "Position of the first busbar joint.", "in [0, spans × span)"),
    preset_row!(rayleigh_alpha_per_s, "1/s", closed(0.0, 1.0e3),
        "Rayleigh damping C = αM + βK: α.", ""),
    preset_row!(rayleigh_beta_s, "s", closed(0.0, 1.0),
        "Rayleigh damping β.", ""),
    req("catenary.line_file", Ty::Text, "", Range::Any,
        "Line file describing the line's own supports (positions, suspension values, height \
         offsets), busbar joints (positions, masses, height steps, kinks) and measured wire \
         heights; see docs/lines.md. Relative to this file's directory (to the working directory \
         with --set). \"\": the uniform line of the keys above.",
        "with a line file, catenary.spans is the file's span count, catenary.span_m, \
         joint_spacing_m and joint_offset_m are left out, and k_eq_n_per_m, m_eq_kg and \
         joint_mass_kg are the values of entries that give none",
        |s| s.catenary.line_file.as_str().into()),
    opt_field!(catenary.section_spans, Ty::Int, "", ints(1, MAX_SPANS as u64),
        "Cut the uniform line into anchor sections of this many spans of continuous rail (no \
         expansion joint at a section end; the last section takes the remaining spans). The \
         pantograph then runs in a moving window of sections, each window one beam with its own \
         modes; cost linear in the line's length (see docs/catenary.md). A count of at least \
         catenary.spans is one section.",
        "not with catenary.line_file (its section_ends_m cut it) nor with solver.modes",
        "one section: the whole line is one beam"),
    opt_field!(catenary.sections_behind, Ty::Int, "", ints(0, 8),
        "Sections the moving window keeps behind the pantograph's section.",
        "the window, sections_behind + 1 + sections_ahead, at most the line's sections",
        "the fewest sections that reach 500 m (1000 m on a line file with expansion joints), at least 1"),
    opt_field!(catenary.sections_ahead, Ty::Int, "", ints(1, 8),
        "Sections the moving window holds ahead of the pantograph's section.",
        "the window, sections_behind + 1 + sections_ahead, at most the line's sections",
        "the fewest sections that reach 500 m (1000 m on a line file with expansion joints), at least 1"),
    // [catenary.irregularity]
    req_field!(catenary.irregularity.wear_amplitude_mm, Ty::Float, "mm", closed(0.0, MAX_WEAR_MM),
        "Wear amplitude A_w (0: off; typical 0.2–3).", ""),
    req_field!(catenary.irregularity.wear_wavelength_m, Ty::Float, "m", closed(0.01, 1.0e4),
        "Wear wavelength λ_w (typical 0.4–1.2).",
        "with wear, at least 4 time steps of travel (4 × speed × solver.dt_s)"),
    req_field!(catenary.irregularity.support_height_sigma_mm, Ty::Float, "mm",
        closed(0.0, MAX_SUPPORT_SIGMA_MM),
        "Standard deviation of the support-height errors (0: off).", ""),
    req_field!(catenary.irregularity.seed, Ty::Int, "", Range::Any,
        "Seed of the support-height errors and of the busbar joints' steps and kinks.", ""),
    req_field!(catenary.irregularity.joint_step_sigma_mm, Ty::Float, "mm",
        closed(0.0, MAX_JOINT_SIGMA),
        "Standard deviation of a seeded height step at every busbar joint (0: off; added to a line file's steps).",
        ""),
    req_field!(catenary.irregularity.joint_kink_sigma_mrad, Ty::Float, "mrad",
        closed(0.0, MAX_JOINT_SIGMA),
        "Standard deviation of a seeded kink at every busbar joint (0: off; added to a line file's kinks).",
        ""),
    // [pantograph]
    req("pantograph.preset", Ty::Choice(CHOICES_PANTOGRAPH), "", Range::Any,
        "Model (see `pcsim presets`).", "",
        |s| s.pantograph.preset.name().into()),
    opt_field!(pantograph.uplift_n, Ty::Float, "N", open_closed(0.0, MAX_UPLIFT_N),
        "Static uplift force (on the multibody frame: the air spring's, plus the aerodynamic force).",
        "uplift / contact.stiffness_n_per_m <= 0.1 m; multibody: >= the aerodynamic force 0.00097 v²",
        "the target f0 = 70 + 0.00097 v² (v in km/h)",
        Some(|s| target_force_n(s.mean_speed_kmh()).into())),
];

/// The rows between the pantograph models' and the controllers', in template order.
#[rustfmt::skip]
const FIELDS_BEFORE_CONTROLLERS: &[Field] = &[
    // [train]
    req_field!(train.speed_kmh, Ty::Float, "km/h",
        closed(super::validate::MIN_SPEED_KMH, super::validate::MAX_SPEED_KMH),
        "Speed.", "the run at most 5e7 time steps"),
    req_field!(train.start_m, Ty::Float, "m", Range::Any,
        "Start position of the pantograph.",
        "in [0, spans × span) and before the end of the statistics window"),
    opt_field!(train.end_speed_kmh, Ty::Float, "km/h",
        closed(super::validate::MIN_SPEED_KMH, super::validate::MAX_SPEED_KMH),
        "Speed at the end of the line: the train accelerates (or brakes) uniformly from speed_kmh \
         at start_m to it. The aerodynamic uplift and the target f0 are those of the mean of the \
         two speeds.", "", "constant speed: speed_kmh",
        Some(|s| s.train.speed_kmh.into())),
    req_field!(train.roof.rms_mm, Ty::Float, "mm", closed(0.0, crate::roof::RMS_MAX_MM),
        "RMS of the roof's vertical displacement (0: off).",
        "a lumped preset or \"one-mass\" only"),
    req_field!(train.roof.f_min_hz, Ty::Float, "Hz", closed(0.01, 1000.0),
        "Lowest frequency of the roof motion's spectrum.", "below train.roof.f_max_hz"),
    req_field!(train.roof.f_max_hz, Ty::Float, "Hz", closed(0.01, 1000.0),
        "Highest frequency of the roof motion's spectrum.",
        "at least 20 time steps per period (1 / (20 × solver.dt_s))"),
    req_field!(train.roof.seed, Ty::Int, "", Range::Any,
        "Seed of the roof motion's phases.", ""),
    req("train.roof.psd_file", Ty::Text, "", Range::Any,
        "A measured displacement PSD of the roof instead of the flat band: a CSV with the header \
         frequency_hz,psd_m2_per_hz (# comments allowed), at least 2 rows, frequencies above 0 and \
         ascending, PSD in m²/Hz >= 0, linear between rows. The 64 sines span its first to its \
         last frequency in equal bins, each of amplitude √(2 ∫ PSD df) over its bin, phases from \
         seed; empty: the flat band of rms_mm. A relative path is relative to the scenario file's \
         directory.",
        "train.roof.rms_mm = 0; its last frequency at most 1 / (20 × solver.dt_s); its RMS \
         √(∫ PSD df) at most 50 mm (as rms_mm); a lumped preset or \"one-mass\" only",
        |s| s.train.roof.psd_file.as_str().into()),
    req("train.roof.series_file", Ty::Text, "", Range::Any,
        "A measured time series of the roof's displacement instead of the flat band or a PSD: a \
         CSV with the header time_s,displacement_m (# comments allowed), at least 2 rows, times \
         strictly ascending, linear between rows (the velocity is each segment's slope), taken \
         relative to its value at 0 s; the same for every pantograph. Empty: none. A relative \
         path is relative to the scenario file's directory.",
        "from 0 s or earlier to the end of the run or later; train.roof.rms_mm = 0 and no \
         train.roof.psd_file; a lumped preset or \"one-mass\" only",
        |s| s.train.roof.series_file.as_str().into()),
    // [contact]
    req("contact.stiffness_n_per_m", Ty::Float, "N/m", closed(KC_MIN, KC_MAX),
        "Contact stiffness kc.", "the static penetration uplift / kc at most 0.1 m",
        |s| s.contact.stiffness.into()),
    req("contact.damping_n_s_per_m", Ty::Float, "N s/m", closed(0.0, 1.0e6),
        "Contact damping cc.", "", |s| s.contact.damping.into()),
    // [solver]
    req_field!(solver.dt_s, Ty::Float, "s", open_closed(0.0, 0.01),
        "Integration time step.",
        "divides control.sample_time_ms; at most 1/20 of the head-on-contact period and one beam \
         element of travel"),
    opt_field!(solver.modes, Ty::Int, "", ints(1, u32::MAX as u64),
        "Number of catenary modes NM.",
        "at least catenary.spans, at most 2 × elements_per_span × spans",
        "all modes below mode_cutoff_hz"),
    req_field!(solver.mode_cutoff_hz, Ty::Float, "Hz", open_closed(0.0, 1.0e5),
        "Keep the modes below this frequency when `modes` is absent.",
        "keeps at least catenary.spans modes (checked when the modes are built)"),
    req_field!(solver.elements_per_span, Ty::Int, "",
        ints(2, super::validate::MAX_ELEMENTS_PER_SPAN as u64),
        "Finite elements per span.", ""),
    // [stats]
    req_field!(stats.skip_start_spans, Ty::Int, "", Range::Any,
        "Spans skipped at the start of the line.", "skip_start_spans + skip_end_spans < spans"),
    req_field!(stats.skip_end_spans, Ty::Int, "", Range::Any,
        "Spans skipped at the end of the line.", ""),
    req_field!(stats.cutoff_hz, Ty::Float, "Hz", Range::Any,
        "Low-pass cutoff of the filtered force.", "> 0 and < 1/(2 solver.dt_s)"),
    req_field!(stats.filter_order, Ty::Int, "", ints(1, 12),
        "Butterworth filter order.", ""),
    req_field!(stats.zero_phase, Ty::Bool, "", Range::Any,
        "Filter forwards and backwards (zero phase) instead of one causal pass.", ""),
    req_field!(stats.contact_loss_limit_pct, Ty::Float, "%", closed(0.0, 100.0),
        "Largest loss of contact over the window that still gives the verdict `ok`; more is the \
         verdict `contact-loss` (0: any loss of contact counts).", ""),
    req_field!(stats.growth_limit, Ty::Float, "", Range::Any,
        "Growth test: the verdict is `growing` when σ of the 20 Hz force over the window's last \
         third exceeds σ over its first third by more than this factor, both on its own and \
         relative to the same line without control.", ">= 1; inf disables the test"),
    // [control]
    req("control.controller", Ty::Choice(CHOICES_CONTROLLER), "", Range::Any,
        "Controller.", "", |s| s.control.controller.name().into()),
    req_field!(control.sample_time_ms, Ty::Float, "ms", open_closed(0.0, 1000.0),
        "Controller sample time Ts.", "a multiple of solver.dt_s"),
    req_field!(control.sensor_delay_ms, Ty::Float, "ms",
        closed(0.0, super::validate::MAX_DELAY_MS),
        "Sensor (input) delay.", "a multiple of sample_time_ms"),
    req_field!(control.actuator_delay_ms, Ty::Float, "ms",
        closed(0.0, super::validate::MAX_DELAY_MS),
        "Actuator (output) delay.", "a multiple of sample_time_ms"),
    req_field!(control.gain_scale, Ty::Float, "", closed(0.0, G),
        "Factor on the controller output (dimensionless).", ""),
    req_field!(control.kp, Ty::Float, "N m per N", closed(0.0, G),
        "Proportional gain Kp.", ""),
    req_field!(control.ki, Ty::Float, "N m per (N s)", closed(0.0, G),
        "Integral gain Ki.", ""),
    req_field!(control.kd, Ty::Float, "N m per (N/s)", closed(0.0, G),
        "Derivative gain Kd.", ""),
    opt_field!(control.derivative_filter_ms, Ty::Float, "ms", open_closed(0.0, 1.0e4),
        "Time constant of the derivative's first-order filter.", "", CTRL),
    req("control.acts_on", Ty::Choice(CHOICES_ACTS_ON), "", Range::Any,
        "Where the control acts. \"hinge\": torque on the multibody lower-arm hinge; on a lumped \
         pantograph it becomes a force torque / lever_m on the lowest (lower-frame) mass. The \
         others: a force torque / lever_m on that lumped mass. On the one-mass pantograph every \
         choice but \"upper-frame\" is a force torque / lever_m on its head.",
        "the multibody pantograph takes \"hinge\" only; \"upper-frame\" needs three masses",
        |s| s.control.acts_on.name().into()),
    opt_field!(control.lever_m, Ty::Float, "m", open_closed(0.0, 100.0),
        "Lever converting torque to force on a lumped or one-mass pantograph's mass.", "",
        "∂y_head/∂θ of the multibody model"),
    req_field!(control.actuator_time_constant_ms, Ty::Float, "ms", closed(0.0, 1.0e4),
        "First-order actuator lag (0: off).", ""),
    opt_field!(control.torque_limit_nm, Ty::Float, "N m", open_closed(0.0, 1.0e6),
        "Saturation of the control torque.", "", "no limit"),
    req_field!(control.sensor_noise_n, Ty::Float, "N", closed(0.0, 1.0e4),
        "Standard deviation of Gaussian sensor noise (0: off).", ""),
    req_field!(control.noise_seed, Ty::Int, "", Range::Any,
        "Seed of the sensor noise.", ""),
    opt_field!(control.anti_alias_hz, Ty::Float, "Hz", Range::Any,
        "Cutoff of the sensor's anti-alias low-pass.", "> 0 and < 1/(2 solver.dt_s)",
        "no anti-alias filter"),
    opt("control.delay_start", Ty::Choice(&["static", "zero"]), "", Range::Any,
        "What the sensor delay line holds before its first measurement arrives: \"static\" the \
         static force (error 0: the loop at rest before the start), \"zero\" a measured force of \
         0 N (error -f0, as a Simulink Transport Delay starts). The actuator line starts at \
         torque 0 either way.", "", "\"static\"",
        |s| match s.control.delay_start {
            Some(d) => d.name().into(),
            None => Value::Absent,
        },
        Some(|_| "static".into())),
];

/// The keys after the controllers' sections, in template order.
#[rustfmt::skip]
const FIELDS_AFTER_CONTROLLERS: &[Field] = &[
    // [output]
    req_field!(output.trace_every, Ty::Int, "", ints(1, 1_000_000),
        "Record every n-th plant step in the trace of `pcsim run` (trace.csv, .npz or .mat; 1: \
         every step; `--trace-every N` sets it, `--trace none` records no trace).", ""),
];

/// The field of a dotted key.
pub fn field(key: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.key == key)
}

/// Checks every key's own range, in table order; the first failure names the key.
pub fn check_ranges(s: &Scenario) -> Result<(), ScenarioError> {
    FIELDS.iter().try_for_each(|f| f.check(s))
}

/// A value as TOML text that parses back to the same value.
pub fn toml_value(v: &Value) -> String {
    fn f(x: f64) -> String {
        if x.is_nan() {
            "nan".to_string()
        } else if x.is_infinite() {
            if x > 0.0 { "inf" } else { "-inf" }.to_string()
        } else {
            format!("{x:?}")
        }
    }
    let q = |s: &str| toml::Value::String(s.to_string()).to_string();
    match v {
        Value::Float(x) => f(*x),
        Value::Int(n) => n.to_string(),
        Value::Bool(b) => b.to_string(),
        Value::Text(s) => q(s),
        Value::Floats(xs) => format!(
            "[{}]",
            xs.iter().map(|x| f(*x)).collect::<Vec<_>>().join(", ")
        ),
        Value::Rows(rows) => {
            let mut s = String::from("[\n");
            for r in rows {
                s.push_str("    ");
                s.push_str(&q(r));
                s.push_str(",\n");
            }
            s.push(']');
            s
        }
        Value::Bands(b) => format!(
            "[{}]",
            b.iter()
                .map(|[a, c]| format!("[{}, {}]", f(*a), f(*c)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        Value::Absent => String::new(),
    }
}

/// Width to which the template's comments are wrapped, characters.
const WIDTH: usize = 96;

fn comment(out: &mut String, text: &str) {
    let mut line = String::from("#");
    for word in text.split_whitespace() {
        if line.chars().count() + 1 + word.chars().count() > WIDTH && line.len() > 1 {
            out.push_str(&line);
            out.push('\n');
            line = String::from("#");
        }
        line.push(' ');
        line.push_str(word);
    }
    out.push_str(&line);
    out.push('\n');
}

/// The sentence after a key's doc in the template: unit, type or range, default.
fn facts(f: &Field) -> String {
    let mut s = String::new();
    let valid = f.valid_words();
    match f.ty {
        Ty::Choice(_) | Ty::Bool => s.push_str(&format!("Choices: {}. ", f.type_words())),
        Ty::Int if matches!(f.range, Range::Any) => s.push_str("Integer >= 0. "),
        _ => {}
    }
    if !f.unit.is_empty() && !matches!(f.range, Range::Float { .. }) && f.ty != Ty::Floats {
        s.push_str(&format!("Unit: {}. ", f.unit));
    }
    if !valid.is_empty() {
        let mut v = valid;
        if let Some(c) = v.get(0..1) {
            v = c.to_uppercase() + &v[1..];
        }
        s.push_str(&format!("{v}. "));
    }
    s.push_str(&format!("Default: {}.", f.default_words()));
    s
}

/// The complete scenario `s` as commented TOML: every key, each after a comment with what it is,
/// its unit, valid range, conditions on other keys and default. Absent optional keys are printed
/// commented out with the value that applies. The text parses back to `s`.
pub fn template(s: &Scenario) -> String {
    let mut out = String::from(
        "# pcsim scenario. Every key is optional; a missing key takes the default given in its\n\
         # comment and unknown keys are errors. Units are SI unless the key name says otherwise.\n\
         # Commented-out keys (`# key = ...`) are optional and absent; the value shown is the one\n\
         # that applies. Override any key on the command line with --set section.key=VALUE.\n",
    );
    for (section, doc) in SECTIONS {
        out.push('\n');
        comment(&mut out, doc);
        out.push_str(&format!("[{section}]\n"));
        for f in FIELDS.iter().filter(|f| f.section() == *section) {
            comment(&mut out, &format!("{} {}", f.doc, facts(f)));
            match (f.get)(s) {
                Value::Absent => {
                    let applies = f
                        .applies
                        .map(|a| toml_value(&a(s)))
                        .filter(|t| !t.is_empty() && t != "[]");
                    match applies {
                        Some(v) => out.push_str(&format!("# {} = {v}\n", f.name())),
                        None => out.push_str(&format!(
                            "# {} = <{}>   # absent: {}\n",
                            f.name(),
                            match f.ty {
                                Ty::Int => "integer",
                                Ty::Rows => "7 rows",
                                _ => "number",
                            },
                            f.absent
                        )),
                    }
                }
                v => out.push_str(&format!("{} = {}\n", f.name(), toml_value(&v))),
            }
        }
    }
    out
}

/// The key reference of `docs/scenario.md`: one table per section (key, type, unit, default,
/// valid range and conditions, what it is).
pub fn markdown() -> String {
    let mut out = String::from(
        "<!-- generated from the scenario's field table by `cargo test -p pcs-sim --test \
         scenario` (PCSIM_UPDATE_DOCS=1 rewrites it); do not edit by hand -->\n",
    );
    let cell = |s: &str| s.replace('|', "\\|").replace('\n', " ");
    for (section, doc) in SECTIONS {
        out.push_str(&format!("\n### `[{section}]`\n\n{}\n\n", cell(doc)));
        out.push_str(
            "| key | type | unit | default | valid | what it is |\n|---|---|---|---|---|---|\n",
        );
        for f in FIELDS.iter().filter(|f| f.section() == *section) {
            let mut default = f.default_words().replace('\n', " ");
            if (f.get)(&Scenario::default()) != Value::Absent {
                default = format!("`{default}`");
            }
            out.push_str(&format!(
                "| `{}` | {} | {} | {} | {} | {} |\n",
                f.name(),
                cell(&f.type_words()),
                cell(f.unit),
                cell(&default),
                cell(&f.valid_words()),
                cell(f.doc)
            ));
        }
    }
    out
}
