//! The line file (`catenary.line_file`, `docs/lines.md`): a line's supports, busbar joints and
//! measured wire heights, as TOML with optional CSV tables for long lists.
//!
//! Reading keeps where each entry came from (file and line), so that a value out of range is
//! reported at its line. The values a support or joint leaves out are taken from the scenario
//! when the line is laid out ([`LineFile::layout`]), so changing `catenary.k_eq_n_per_m` changes
//! every support that does not give its own.

use crate::scenario::ScenarioError;
use pcs_model::catenary::line::{
    Entry, ExpansionJointSpec, JointSpec, LineError, LineLayout, OverlapSpec, SupportSpec,
};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// The format version this program reads.
pub const FORMAT: i64 = 1;

/// Where an entry was written: the file and its line (from 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Origin {
    /// The file, as given (the line file or one of its CSV tables).
    pub file: String,
    /// Its line, from 1.
    pub line: usize,
}

/// A support as written (absent values from the scenario).
#[derive(Debug, Clone, PartialEq)]
pub struct SupportEntry {
    /// Where it was written.
    pub origin: Origin,
    /// Position, m.
    pub x_m: f64,
    /// Suspension stiffness, N/m (absent: `catenary.k_eq_n_per_m`).
    pub k_eq_n_per_m: Option<f64>,
    /// Suspension mass, kg (absent: `catenary.m_eq_kg`).
    pub m_eq_kg: Option<f64>,
    /// Height offset, mm.
    pub height_offset_mm: f64,
}

/// A busbar joint as written.
#[derive(Debug, Clone, PartialEq)]
pub struct JointEntry {
    /// Where it was written.
    pub origin: Origin,
    /// Position, m.
    pub x_m: f64,
    /// Mass, kg (absent: `catenary.joint_mass_kg`).
    pub mass_kg: Option<f64>,
    /// Height step, mm.
    pub step_mm: f64,
    /// Kink angle, mrad.
    pub kink_mrad: f64,
}

/// A point of the measured profile as written.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileEntry {
    /// Where it was written.
    pub origin: Origin,
    /// Position, m.
    pub x_m: f64,
    /// Wire height relative to nominal, mm (positive up).
    pub height_mm: f64,
}

/// An expansion joint as written (absent values: the defaults of [`LineFile::layout`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ExpansionEntry {
    /// Where it was written.
    pub origin: Origin,
    /// Position, m.
    pub x_m: f64,
    /// Vertical stiffness between the rail ends, N/m.
    pub vertical_stiffness_n_per_m: Option<f64>,
    /// Rotational stiffness between the rail ends, N m/rad.
    pub rotational_stiffness_n_m_per_rad: Option<f64>,
    /// Mass, kg.
    pub mass_kg: Option<f64>,
}

/// An overlap span as written (absent values: the defaults of [`LineFile::layout`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OverlapEntry {
    /// Where it was written.
    pub origin: Origin,
    /// Position of the overlap span's first support, m.
    pub start_m: f64,
    /// Rise of the ending rail at its end, mm.
    pub ending_rise_mm: Option<f64>,
    /// Length of the ending rail's ramp, m.
    pub ending_ramp_length_m: Option<f64>,
    /// Rise of the starting rail at its start, mm.
    pub starting_rise_mm: Option<f64>,
    /// Length of the starting rail's ramp, m.
    pub starting_ramp_length_m: Option<f64>,
}

/// Default rise of a rail's end at an overlap span, mm (a choice, see `docs/lines.md`).
pub const OVERLAP_RISE_MM: f64 = 20.0;

/// Default length of a rail's end ramp at an overlap span, as a fraction of the span (a choice).
pub const OVERLAP_RAMP_FRACTION: f64 = 0.7;

/// Default vertical stiffness of an expansion joint, N/m: rigid against the rest of the loop
/// (a support's k_eq is of order 1e5–1e7 N/m, the contact's 5e4 N/m).
pub const EXPANSION_VERTICAL_N_PER_M: f64 = 1.0e9;

/// Default flexibility length of an expansion joint, m: its rotational stiffness is the rail's
/// EI over this length (the joint bends like this much of the rail).
pub const EXPANSION_FLEX_LENGTH_M: f64 = 1.0;

/// A read line file.
#[derive(Debug, Clone, PartialEq)]
pub struct LineFile {
    /// The path it was read from, as given.
    pub path: String,
    /// Supports in file order.
    pub supports: Vec<SupportEntry>,
    /// Joints in file order.
    pub joints: Vec<JointEntry>,
    /// Profile points in file order.
    pub profile: Vec<ProfileEntry>,
    /// Expansion joints in file order.
    pub expansion_joints: Vec<ExpansionEntry>,
    /// Overlap spans in file order.
    pub overlaps: Vec<OverlapEntry>,
    /// Where anchor sections end (`section_ends_m`, positions of interior supports, m), and the
    /// line of the key; empty: one section.
    pub section_ends_m: Vec<f64>,
    /// The line of `section_ends_m` in the file.
    pub section_ends_line: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    #[serde(default)]
    format: Option<toml::Spanned<i64>>,
    #[serde(default)]
    supports_csv: Option<String>,
    #[serde(default)]
    joints_csv: Option<String>,
    #[serde(default)]
    profile_csv: Option<String>,
    #[serde(default)]
    supports: Vec<toml::Spanned<SupportRow>>,
    #[serde(default)]
    joints: Vec<toml::Spanned<JointRow>>,
    #[serde(default)]
    profile: Vec<toml::Spanned<ProfileRow>>,
    #[serde(default)]
    expansion_joints: Vec<toml::Spanned<ExpansionRow>>,
    #[serde(default)]
    overlaps: Vec<toml::Spanned<OverlapRow>>,
    #[serde(default)]
    section_ends_m: Option<toml::Spanned<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct OverlapRow {
    start_m: f64,
    ending_rise_mm: Option<f64>,
    ending_ramp_length_m: Option<f64>,
    starting_rise_mm: Option<f64>,
    starting_ramp_length_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExpansionRow {
    x_m: f64,
    vertical_stiffness_n_per_m: Option<f64>,
    rotational_stiffness_n_m_per_rad: Option<f64>,
    mass_kg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SupportRow {
    x_m: f64,
    k_eq_n_per_m: Option<f64>,
    m_eq_kg: Option<f64>,
    #[serde(default)]
    height_offset_mm: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointRow {
    x_m: f64,
    mass_kg: Option<f64>,
    #[serde(default)]
    step_mm: f64,
    #[serde(default)]
    kink_mrad: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileRow {
    x_m: f64,
    height_mm: f64,
}

fn line_of(text: &str, offset: usize) -> usize {
    1 + text[..offset.min(text.len())]
        .bytes()
        .filter(|&b| b == b'\n')
        .count()
}

fn err(path: &str, line: Option<usize>, message: impl Into<String>) -> ScenarioError {
    ScenarioError::LineFile {
        path: path.to_string(),
        line,
        message: message.into(),
    }
}

impl LineFile {
    /// Reads the line file at `path` (CSV tables it names are relative to its directory).
    pub fn read(path: &str) -> Result<LineFile, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(path, None, format!("cannot read it: {e}")))?;
        let dir = Path::new(path)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        Self::parse(&text, path, &dir)
    }

    /// Parses line-file text read from `path`; CSV tables are read from `dir`.
    pub fn parse(text: &str, path: &str, dir: &Path) -> Result<LineFile, ScenarioError> {
        let doc: Doc = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start));
            // serde names Rust types; say what to write instead.
            let msg = e
                .message()
                .trim_end()
                .replace("expected f64", "expected a number")
                .replace("expected i64", "expected an integer")
                .replace("expected a string", "expected a text in quotes");
            err(path, line, msg)
        })?;
        if let Some(f) = &doc.format {
            if *f.get_ref() != FORMAT {
                return Err(err(
                    path,
                    Some(line_of(text, f.span().start)),
                    format!(
                        "`format` = {} is not a line-file format this program reads: it reads format {FORMAT}",
                        f.get_ref()
                    ),
                ));
            }
        }
        let at = |sp: std::ops::Range<usize>| Origin {
            file: path.to_string(),
            line: line_of(text, sp.start),
        };
        let supports = table(
            path,
            dir,
            "supports",
            &doc.supports,
            doc.supports_csv.as_deref(),
            (&["x_m"], &["k_eq_n_per_m", "m_eq_kg", "height_offset_mm"]),
            |s| {
                let r = s.get_ref();
                SupportEntry {
                    origin: at(s.span()),
                    x_m: r.x_m,
                    k_eq_n_per_m: r.k_eq_n_per_m,
                    m_eq_kg: r.m_eq_kg,
                    height_offset_mm: r.height_offset_mm,
                }
            },
            |origin, v| SupportEntry {
                origin,
                x_m: v[0].unwrap_or(f64::NAN),
                k_eq_n_per_m: v[1],
                m_eq_kg: v[2],
                height_offset_mm: v[3].unwrap_or(0.0),
            },
        )?;
        let joints = table(
            path,
            dir,
            "joints",
            &doc.joints,
            doc.joints_csv.as_deref(),
            (&["x_m"], &["mass_kg", "step_mm", "kink_mrad"]),
            |s| {
                let r = s.get_ref();
                JointEntry {
                    origin: at(s.span()),
                    x_m: r.x_m,
                    mass_kg: r.mass_kg,
                    step_mm: r.step_mm,
                    kink_mrad: r.kink_mrad,
                }
            },
            |origin, v| JointEntry {
                origin,
                x_m: v[0].unwrap_or(f64::NAN),
                mass_kg: v[1],
                step_mm: v[2].unwrap_or(0.0),
                kink_mrad: v[3].unwrap_or(0.0),
            },
        )?;
        let profile = table(
            path,
            dir,
            "profile",
            &doc.profile,
            doc.profile_csv.as_deref(),
            (&["x_m", "height_mm"], &[]),
            |s| {
                let r = s.get_ref();
                ProfileEntry {
                    origin: at(s.span()),
                    x_m: r.x_m,
                    height_mm: r.height_mm,
                }
            },
            |origin, v| ProfileEntry {
                origin,
                x_m: v[0].unwrap_or(f64::NAN),
                height_mm: v[1].unwrap_or(f64::NAN),
            },
        )?;
        let expansion_joints = doc
            .expansion_joints
            .iter()
            .map(|s| {
                let r = s.get_ref();
                ExpansionEntry {
                    origin: at(s.span()),
                    x_m: r.x_m,
                    vertical_stiffness_n_per_m: r.vertical_stiffness_n_per_m,
                    rotational_stiffness_n_m_per_rad: r.rotational_stiffness_n_m_per_rad,
                    mass_kg: r.mass_kg,
                }
            })
            .collect();
        let overlaps = doc
            .overlaps
            .iter()
            .map(|s| {
                let r = s.get_ref();
                OverlapEntry {
                    origin: at(s.span()),
                    start_m: r.start_m,
                    ending_rise_mm: r.ending_rise_mm,
                    ending_ramp_length_m: r.ending_ramp_length_m,
                    starting_rise_mm: r.starting_rise_mm,
                    starting_ramp_length_m: r.starting_ramp_length_m,
                }
            })
            .collect();
        if supports.is_empty() {
            return Err(err(
                path,
                None,
                "the line has no supports: give [[supports]] entries or `supports_csv` (at least two supports, the first at 0 m)",
            ));
        }
        Ok(LineFile {
            path: path.to_string(),
            supports,
            joints,
            profile,
            expansion_joints,
            overlaps,
            section_ends_m: doc
                .section_ends_m
                .as_ref()
                .map_or_else(Vec::new, |v| v.get_ref().clone()),
            section_ends_line: doc
                .section_ends_m
                .as_ref()
                .map(|v| line_of(text, v.span().start)),
        })
    }

    /// The supports (indices) where the file's anchor sections end: each `section_ends_m` value
    /// is the position of an interior support, to 1 µm, in ascending order; the error names the
    /// file, the line, the entry, its value and the supports it lies between.
    pub fn check_section_ends(&self) -> Result<Vec<usize>, ScenarioError> {
        let xs: Vec<f64> = self.supports.iter().map(|s| s.x_m).collect();
        let n = xs.len();
        let mut out: Vec<usize> = Vec::with_capacity(self.section_ends_m.len());
        for (i, &x) in self.section_ends_m.iter().enumerate() {
            let k = xs.partition_point(|&s| s < x - 1e-6);
            let at_support = k < n && (xs[k] - x).abs() <= 1e-6;
            let interior = k >= 1 && k + 1 < n;
            let ascending = out.last().is_none_or(|&p| k > p);
            if !(x.is_finite() && at_support && interior && ascending) {
                let near = if k == 0 || k >= n {
                    String::new()
                } else {
                    format!(
                        "; it lies between the supports at {} m and {} m",
                        xs[k - 1],
                        xs[k]
                    )
                };
                let prev = out
                    .last()
                    .map_or(String::new(), |&p| format!(", after {} m", xs[p]));
                return Err(err(
                    &self.path,
                    self.section_ends_line,
                    format!(
                        "`section_ends_m[{i}]` = {x} is out of range: must be the position of an \
                         interior support of the line (in ({}, {}) m), in ascending order{prev}{near}",
                        xs[0],
                        xs[n.max(1) - 1]
                    ),
                ));
            }
            out.push(k);
        }
        Ok(out)
    }

    /// The first support (index) of each overlap span: each `start_m` is the position of a
    /// support to 1 µm; the error names the file, the line, the entry, its value and the supports
    /// it lies between. The other checks (interior, ascending, no joint in the span, the rises
    /// and ramps) are the layout's.
    pub fn check_overlaps(&self) -> Result<Vec<usize>, ScenarioError> {
        let xs: Vec<f64> = self.supports.iter().map(|s| s.x_m).collect();
        let n = xs.len();
        let mut out = Vec::with_capacity(self.overlaps.len());
        for (i, o) in self.overlaps.iter().enumerate() {
            let x = o.start_m;
            let k = xs.partition_point(|&s| s < x - 1e-6);
            if !(x.is_finite() && k < n && (xs[k] - x).abs() <= 1e-6) {
                let near = if k == 0 || k >= n {
                    format!(
                        "; the line's supports run from {} to {} m",
                        xs[0],
                        xs[n - 1]
                    )
                } else {
                    format!(
                        "; it lies between the supports at {} m and {} m",
                        xs[k - 1],
                        xs[k]
                    )
                };
                return Err(err(
                    &o.origin.file,
                    Some(o.origin.line),
                    format!(
                        "`overlaps[{i}].start_m` = {x} is out of range: must be the position of the support where the overlap span starts{near}"
                    ),
                ));
            }
            out.push(k);
        }
        Ok(out)
    }

    /// The anchor sections' ends `ends` (supports, from [`Self::check_section_ends`]) against
    /// the overlap spans: an end at either support of an overlap span is that overlap's break
    /// (the section before ends with the ending rail, the next begins with the starting rail),
    /// so one overlap span takes at most one end; the error names the file, the line, both
    /// entries and the span. Call after [`Self::check_overlaps`].
    pub fn check_section_ends_at_overlaps(&self, ends: &[usize]) -> Result<(), ScenarioError> {
        let starts = self.check_overlaps()?;
        let xs: Vec<f64> = self.supports.iter().map(|s| s.x_m).collect();
        for &k in &starts {
            let i = ends.iter().position(|&e| e == k);
            let j = ends.iter().position(|&e| e == k + 1);
            if let (Some(i), Some(j), Some(&x1)) = (i, j, xs.get(k + 1)) {
                return Err(err(
                    &self.path,
                    self.section_ends_line,
                    format!(
                        "`section_ends_m[{i}]` = {} and `section_ends_m[{j}]` = {x1} are out of range: an end at either support of the overlap span from {} to {x1} m is the overlap's break (the section before ends with the ending rail, the next begins with the starting rail); give one of the two",
                        xs[k], xs[k]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The supports where the file's anchor sections end (see [`Self::check_section_ends`];
    /// values that are not supports are left out: call on a validated file).
    pub fn section_end_supports(&self) -> Vec<usize> {
        self.check_section_ends().unwrap_or_default()
    }

    /// The layout of the line (SI), with the scenario's values for what an entry leaves out:
    /// a support's stiffness and mass, a joint's mass, and an expansion joint's vertical
    /// stiffness [`EXPANSION_VERTICAL_N_PER_M`], rotational stiffness `ei_n_m2 /`
    /// [`EXPANSION_FLEX_LENGTH_M`] and mass `joint_mass_kg`; an overlap's rises
    /// [`OVERLAP_RISE_MM`] and ramps [`OVERLAP_RAMP_FRACTION`] of its span (an overlap whose
    /// start is not a support is placed at the support before it: call on a checked file,
    /// [`Self::check_overlaps`]).
    pub fn layout(
        &self,
        k_eq_n_per_m: f64,
        m_eq_kg: f64,
        joint_mass_kg: f64,
        ei_n_m2: f64,
    ) -> LineLayout {
        let xs: Vec<f64> = self.supports.iter().map(|s| s.x_m).collect();
        let overlaps = self
            .overlaps
            .iter()
            .map(|o| {
                let k = xs
                    .partition_point(|&s| s < o.start_m - 1e-6)
                    .min(xs.len().saturating_sub(1));
                let span = xs.get(k + 1).map_or(f64::NAN, |x1| x1 - xs[k]);
                let ramp = OVERLAP_RAMP_FRACTION * span;
                OverlapSpec {
                    span: k,
                    ending_rise_m: o.ending_rise_mm.unwrap_or(OVERLAP_RISE_MM) * 1e-3,
                    ending_ramp_m: o.ending_ramp_length_m.unwrap_or(ramp),
                    starting_rise_m: o.starting_rise_mm.unwrap_or(OVERLAP_RISE_MM) * 1e-3,
                    starting_ramp_m: o.starting_ramp_length_m.unwrap_or(ramp),
                }
            })
            .collect();
        LineLayout {
            overlaps,
            expansion_joints: self
                .expansion_joints
                .iter()
                .map(|e| ExpansionJointSpec {
                    x_m: e.x_m,
                    vertical_n_per_m: e
                        .vertical_stiffness_n_per_m
                        .unwrap_or(EXPANSION_VERTICAL_N_PER_M),
                    rotational_n_m_per_rad: e
                        .rotational_stiffness_n_m_per_rad
                        .unwrap_or(ei_n_m2 / EXPANSION_FLEX_LENGTH_M),
                    mass_kg: e.mass_kg.unwrap_or(joint_mass_kg),
                })
                .collect(),
            supports: self
                .supports
                .iter()
                .map(|s| SupportSpec {
                    x_m: s.x_m,
                    k_n_per_m: s.k_eq_n_per_m.unwrap_or(k_eq_n_per_m),
                    m_kg: s.m_eq_kg.unwrap_or(m_eq_kg),
                    height_offset_m: s.height_offset_mm * 1e-3,
                })
                .collect(),
            joints: self
                .joints
                .iter()
                .map(|j| JointSpec {
                    x_m: j.x_m,
                    mass_kg: j.mass_kg.unwrap_or(joint_mass_kg),
                    step_m: j.step_mm * 1e-3,
                    kink_rad: j.kink_mrad * 1e-3,
                })
                .collect(),
            profile: self
                .profile
                .iter()
                .map(|p| (p.x_m, p.height_mm * 1e-3))
                .collect(),
        }
    }

    /// Where an entry was written.
    pub fn origin(&self, entry: Entry) -> Option<&Origin> {
        match entry {
            Entry::Line => None,
            Entry::Support(i) => self.supports.get(i).map(|e| &e.origin),
            Entry::Joint(i) => self.joints.get(i).map(|e| &e.origin),
            Entry::Profile(i) => self.profile.get(i).map(|e| &e.origin),
            Entry::ExpansionJoint(i) => self.expansion_joints.get(i).map(|e| &e.origin),
            Entry::Overlap(i) => self.overlaps.get(i).map(|e| &e.origin),
        }
    }

    /// The error of a layout check, at the file and line of its entry.
    pub fn error(&self, e: &LineError) -> ScenarioError {
        let what = match e.entry {
            Entry::Line => format!("`{}`", e.field),
            entry => format!("`{entry}.{}`", e.field),
        };
        let message = format!("{what} = {} is out of range: {}", e.value, e.range);
        match self.origin(e.entry) {
            Some(o) => err(&o.file, Some(o.line), message),
            None => err(&self.path, None, message),
        }
    }
}

/// One table of the line file, given as `[[name]]` entries or as the CSV file `csv` (the key
/// `name_csv`), not both: the entries (`inline` turns a TOML entry into one, `row` a CSV row,
/// its values in the order of the `columns`, required then optional), in the file's order.
#[allow(clippy::too_many_arguments)]
fn table<R, E>(
    path: &str,
    dir: &Path,
    name: &str,
    entries: &[toml::Spanned<R>],
    csv: Option<&str>,
    (required, optional): (&[&str], &[&str]),
    inline: impl Fn(&toml::Spanned<R>) -> E,
    row: impl Fn(Origin, &[Option<f64>]) -> E,
) -> Result<Vec<E>, ScenarioError> {
    let Some(csv) = csv else {
        return Ok(entries.iter().map(inline).collect());
    };
    if !entries.is_empty() {
        return Err(err(
            path,
            None,
            format!("give the {name} either as [[{name}]] entries or as `{name}_csv`, not both"),
        ));
    }
    let t = Csv::read(dir, csv, required, optional)?;
    Ok(t.rows
        .iter()
        .map(|(line, v)| {
            let origin = Origin {
                file: t.path.clone(),
                line: *line,
            };
            row(origin, v)
        })
        .collect())
}

/// A CSV table of numbers: a header naming the columns, one row per line, `#` comments and
/// blank lines skipped, empty cells absent.
struct Csv {
    path: String,
    /// (line, values in the order required then optional columns).
    rows: Vec<(usize, Vec<Option<f64>>)>,
}

impl Csv {
    fn read(
        dir: &Path,
        name: &str,
        required: &[&str],
        optional: &[&str],
    ) -> Result<Csv, ScenarioError> {
        let p: PathBuf = if Path::new(name).is_relative() {
            dir.join(name)
        } else {
            PathBuf::from(name)
        };
        let path = p.to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&p)
            .map_err(|e| err(&path, None, format!("cannot read it: {e}")))?;
        let options = crate::table::ReadOptions {
            comments: true,
            trim: true,
        };
        let table = crate::table::CsvTable::parse(&text, options)
            .map_err(|e| err(&path, e.line, e.message))?;
        let hline = table.header_line;
        let names = &table.header;
        let all: Vec<&str> = required.iter().chain(optional).copied().collect();
        let mut col = vec![None; all.len()];
        for (c, n) in names.iter().enumerate() {
            match all.iter().position(|a| *a == n) {
                Some(k) if col[k].is_none() => col[k] = Some(c),
                Some(_) => {
                    return Err(err(
                        &path,
                        Some(hline),
                        format!("column `{n}` appears twice"),
                    ))
                }
                None => {
                    return Err(err(
                        &path,
                        Some(hline),
                        format!("unknown column `{n}`: the columns are {}", all.join(", ")),
                    ))
                }
            }
        }
        for (k, r) in required.iter().enumerate() {
            if col[k].is_none() {
                return Err(err(
                    &path,
                    Some(hline),
                    format!("the header lacks the required column `{r}`"),
                ));
            }
        }
        let mut rows = Vec::new();
        for (line, cells) in &table.rows {
            let line = *line;
            if cells.len() != names.len() {
                return Err(err(
                    &path,
                    Some(line),
                    format!("{} cells, the header has {}", cells.len(), names.len()),
                ));
            }
            let mut v = vec![None; all.len()];
            for (k, c) in col.iter().enumerate() {
                let Some(c) = c else { continue };
                let cell = &cells[*c];
                if cell.is_empty() {
                    if k < required.len() {
                        return Err(err(
                            &path,
                            Some(line),
                            format!("`{}` is empty; it is required", all[k]),
                        ));
                    }
                    continue;
                }
                v[k] = Some(cell.parse::<f64>().map_err(|_| {
                    err(
                        &path,
                        Some(line),
                        format!("`{}` = {cell:?} is not a number", all[k]),
                    )
                })?);
            }
            rows.push((line, v));
        }
        Ok(Csv { path, rows })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each table is read from its CSV file with the CSV's lines as origins, and a table given
    /// both ways is refused by name.
    #[test]
    fn tables_from_csv_files_and_both_ways_refused() {
        let dir = std::env::temp_dir().join(format!("pcsim-line-file-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("s.csv"), "x_m,m_eq_kg\n0,7\n8.5,\n").unwrap();
        std::fs::write(dir.join("j.csv"), "x_m,step_mm\n4,1.5\n").unwrap();
        std::fs::write(dir.join("p.csv"), "x_m,height_mm\n2,0.5\n").unwrap();
        let text = "supports_csv = \"s.csv\"\njoints_csv = \"j.csv\"\nprofile_csv = \"p.csv\"\n";
        let f = LineFile::parse(text, "l.toml", &dir).unwrap();
        assert_eq!(f.supports.len(), 2);
        assert_eq!(f.supports[1].origin.line, 3);
        assert!(f.supports[1].origin.file.ends_with("s.csv"));
        assert_eq!(
            (f.supports[0].m_eq_kg, f.supports[1].m_eq_kg),
            (Some(7.0), None)
        );
        assert_eq!(f.supports[1].height_offset_mm, 0.0);
        assert_eq!(
            (f.joints[0].x_m, f.joints[0].step_mm, f.joints[0].kink_mrad),
            (4.0, 1.5, 0.0)
        );
        assert_eq!((f.profile[0].x_m, f.profile[0].height_mm), (2.0, 0.5));
        for (table, entry) in [
            ("supports", "x_m = 0"),
            ("joints", "x_m = 1"),
            ("profile", "x_m = 1\nheight_mm = 0"),
        ] {
            let text = format!("{text}[[{table}]]\n{entry}\n");
            let e = LineFile::parse(&text, "l.toml", &dir)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains(&format!(
                    "[[{table}]] entries or as `{table}_csv`, not both"
                )),
                "{e}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn entries_keep_their_lines() {
        let text = "format = 1\n\n[[supports]]\nx_m = 0\n\n[[supports]]\nx_m = 8.5\nk_eq_n_per_m = 1e5\n\n[[joints]]\nx_m = 4.0\nstep_mm = 1.5\n";
        let f = LineFile::parse(text, "l.toml", Path::new("")).unwrap();
        assert_eq!(f.supports.len(), 2);
        assert_eq!(f.supports[1].origin.line, 6);
        assert_eq!(f.supports[1].k_eq_n_per_m, Some(1e5));
        assert_eq!(f.joints[0].origin.line, 10);
        let l = f.layout(6e5, 7.0, 2.0, 2.7e5);
        let e = LineFile::parse("format = 1.5\n", "l.toml", Path::new("")).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("line 1") && m.contains("expected an integer"),
            "{m}"
        );
        let e = LineFile::parse("[[supports]]\nx_m = \"a\"\n", "l.toml", Path::new(""))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 2") && e.contains("expected a number"),
            "{e}"
        );
        assert_eq!(l.supports[0].k_n_per_m, 6e5);
        assert_eq!(l.joints[0].mass_kg, 2.0);
        assert!((l.joints[0].step_m - 1.5e-3).abs() < 1e-18);
    }
}
