//! What the FMU declares: its variables (value reference, name, type, causality, unit), its
//! units, its GUID and the `modelDescription.xml` that `pcsim fmu` writes. The binary and the
//! command share this table, so the value references the binary answers to are the ones the
//! model description names.

use pcs_sim::scenario::Scenario;
use std::fmt::Write as _;

/// The model identifier: the binary is `binaries/<platform>/pcsim_plant.<so|dll|dylib>`.
pub const MODEL_IDENTIFIER: &str = "pcsim_plant";

/// The scenario file in `resources/`, the start value of the `scenario` parameter.
pub const SCENARIO_FILE: &str = "scenario.toml";

/// The FMI type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer`.
    Integer,
    /// `fmi2Boolean`.
    Boolean,
    /// `fmi2String`.
    String,
}

/// The causality of a variable (and with it the variability the model description states).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before `fmi2ExitInitializationMode`, fixed after (variability `fixed`).
    Parameter,
    /// Computed from the parameters (variability `fixed`).
    CalculatedParameter,
    /// Set before each `fmi2DoStep`.
    Input,
    /// Read after each `fmi2DoStep`.
    Output,
}

/// One variable of the FMU.
#[derive(Debug, Clone, Copy)]
pub struct Var {
    /// Value reference.
    pub vr: u32,
    /// Name.
    pub name: &'static str,
    /// Type.
    pub kind: Kind,
    /// Causality.
    pub causality: Causality,
    /// Unit (one of [`UNITS`]), for Real variables.
    pub unit: Option<&'static str>,
    /// What it is, for the model description.
    pub description: &'static str,
}

/// Value references.
pub mod vr {
    /// Parameter: train speed, km/h.
    pub const SPEED_KMH: u32 = 1;
    /// Parameter: sensor delay, ms.
    pub const SENSOR_DELAY_MS: u32 = 2;
    /// Parameter: actuator delay, ms.
    pub const ACTUATOR_DELAY_MS: u32 = 3;
    /// Parameter: actuator torque limit, N m (0 = none).
    pub const TORQUE_LIMIT_NM: u32 = 4;
    /// Parameter: the scenario file.
    pub const SCENARIO: u32 = 5;
    /// Input: the torque command before the actuator delay, N m.
    pub const TORQUE_NM: u32 = 10;
    /// Output: the contact force the sensor delivers, N.
    pub const CONTACT_FORCE_N: u32 = 20;
    /// Output: the force error the sensor delivers (`contact_force_n − f0`), N.
    pub const FORCE_ERROR_N: u32 = 21;
    /// Output: the plant's contact force, N.
    pub const CONTACT_FORCE_TRUE_N: u32 = 22;
    /// Output: the 20 Hz low-pass of the plant's contact force, N.
    pub const CONTACT_FORCE_FILTERED_N: u32 = 23;
    /// Output: pantograph position along the line, m.
    pub const POSITION_M: u32 = 24;
    /// Output: pan-head displacement, m.
    pub const HEAD_DISPLACEMENT_M: u32 = 25;
    /// Output: wire displacement at the contact point, m.
    pub const WIRE_DISPLACEMENT_M: u32 = 26;
    /// Output: the torque applied on the hinge, N m.
    pub const APPLIED_TORQUE_NM: u32 = 27;
    /// Output: whether contact was lost in the last communication step.
    pub const CONTACT_LOSS: u32 = 30;
    /// Output: whether the pantograph is in the statistics window.
    pub const IN_WINDOW: u32 = 31;
    /// Output: plant steps in the statistics window so far.
    pub const WINDOW_SAMPLES: u32 = 32;
    /// Output: mean of the 20 Hz force over the window so far, N.
    pub const WINDOW_MEAN_N: u32 = 33;
    /// Output: σ of the 20 Hz force over the window so far, N.
    pub const WINDOW_STD_N: u32 = 34;
    /// Output: σ of the raw force over the window so far, N.
    pub const WINDOW_STD_RAW_N: u32 = 35;
    /// Output: share of the window's plant steps without contact so far, %.
    pub const WINDOW_CONTACT_LOSS_PCT: u32 = 36;
    /// Calculated parameter: target force f0, N.
    pub const TARGET_FORCE_N: u32 = 40;
    /// Calculated parameter: start of the statistics window, m.
    pub const WINDOW_START_M: u32 = 41;
    /// Calculated parameter: end of the statistics window, m.
    pub const WINDOW_END_M: u32 = 42;
    /// Calculated parameter: controller sample period Ts, s.
    pub const SAMPLE_TIME_S: u32 = 43;
}

const fn var(
    vr: u32,
    name: &'static str,
    kind: Kind,
    causality: Causality,
    unit: Option<&'static str>,
    description: &'static str,
) -> Var {
    Var {
        vr,
        name,
        kind,
        causality,
        unit,
        description,
    }
}

use Causality::{CalculatedParameter as Calc, Input, Output, Parameter};
use Kind::{Boolean, Integer, Real};

/// Every variable, in the order of the model description.
pub const VARIABLES: &[Var] = &[
    var(vr::SPEED_KMH, "speed_kmh", Real, Parameter, Some("km/h"),
        "Train speed (scenario key train.speed_kmh); also sets the target force f0 = 70 + 0.00097 v^2"),
    var(vr::SENSOR_DELAY_MS, "sensor_delay_ms", Real, Parameter, Some("ms"),
        "Sensor delay, a whole number of sample periods (control.sensor_delay_ms)"),
    var(vr::ACTUATOR_DELAY_MS, "actuator_delay_ms", Real, Parameter, Some("ms"),
        "Actuator delay, a whole number of sample periods (control.actuator_delay_ms)"),
    var(vr::TORQUE_LIMIT_NM, "torque_limit_nm", Real, Parameter, Some("N.m"),
        "Actuator torque limit; 0 = no limit (control.torque_limit_nm)"),
    var(vr::SCENARIO, "scenario", Kind::String, Parameter, None,
        "Scenario file (TOML): a name in the FMU's resources folder or a path"),
    var(vr::TORQUE_NM, "torque_nm", Real, Input, Some("N.m"),
        "Torque command on the lower-arm hinge before the actuator delay (positive raises the head), held over the communication step"),
    var(vr::CONTACT_FORCE_N, "contact_force_n", Real, Output, Some("N"),
        "Contact force as the sensor delivers it at the last sample instant: after the anti-alias filter, the noise and the sensor delay"),
    var(vr::FORCE_ERROR_N, "force_error_n", Real, Output, Some("N"),
        "The sensor's force error e = Fc - f0 (after filter, noise and delay): the input of the built-in controllers"),
    var(vr::CONTACT_FORCE_TRUE_N, "contact_force_true_n", Real, Output, Some("N"),
        "Contact force of the plant at the communication point"),
    var(vr::CONTACT_FORCE_FILTERED_N, "contact_force_filtered_n", Real, Output, Some("N"),
        "The plant's contact force through the statistics low-pass filter (20 Hz by default, causal)"),
    var(vr::POSITION_M, "position_m", Real, Output, Some("m"),
        "Pantograph position along the line"),
    var(vr::HEAD_DISPLACEMENT_M, "head_displacement_m", Real, Output, Some("m"),
        "Vertical position of the pan-head's contact surface relative to the nominal wire level at the supports (positive up)"),
    var(vr::WIRE_DISPLACEMENT_M, "wire_displacement_m", Real, Output, Some("m"),
        "Vertical position of the wire at the contact point relative to the nominal wire level at the supports (positive up)"),
    var(vr::APPLIED_TORQUE_NM, "applied_torque_nm", Real, Output, Some("N.m"),
        "Torque applied on the hinge over the last plant step (after the actuator delay, limit and lag)"),
    var(vr::CONTACT_LOSS, "contact_loss", Boolean, Output, None,
        "True when the contact force was zero (contact lost) at any plant step of the last communication step"),
    var(vr::IN_WINDOW, "in_window", Boolean, Output, None,
        "True while the pantograph is inside the statistics window [window_start_m, window_end_m)"),
    var(vr::WINDOW_SAMPLES, "window_samples", Integer, Output, None,
        "Plant steps inside the statistics window so far"),
    var(vr::WINDOW_MEAN_N, "window_mean_n", Real, Output, Some("N"),
        "Mean of contact_force_filtered_n over the statistics window so far (0 before the window)"),
    var(vr::WINDOW_STD_N, "window_std_n", Real, Output, Some("N"),
        "Standard deviation of contact_force_filtered_n over the statistics window so far, every plant step (0 before the window)"),
    var(vr::WINDOW_STD_RAW_N, "window_std_raw_n", Real, Output, Some("N"),
        "Standard deviation of contact_force_true_n over the statistics window so far, every plant step (0 before the window)"),
    var(vr::WINDOW_CONTACT_LOSS_PCT, "window_contact_loss_pct", Real, Output, Some("%"),
        "Share of the window's plant steps so far with the contact lost"),
    var(vr::TARGET_FORCE_N, "target_force_n", Real, Calc, Some("N"),
        "Target mean contact force f0 at speed_kmh"),
    var(vr::WINDOW_START_M, "window_start_m", Real, Calc, Some("m"),
        "Start of the statistics window"),
    var(vr::WINDOW_END_M, "window_end_m", Real, Calc, Some("m"),
        "End of the statistics window"),
    var(vr::SAMPLE_TIME_S, "sample_time_s", Real, Calc, Some("s"),
        "Controller sample period Ts: communication steps must be whole multiples of it"),
];

/// The variable with value reference `vr`.
pub fn variable(vr: u32) -> Option<&'static Var> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// A unit: its name and its expression in SI base units (`factor`·kg^kg·m^m·s^s).
#[derive(Debug, Clone, Copy)]
pub struct Unit {
    /// Name as the variables use it.
    pub name: &'static str,
    /// Exponent of kg.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Factor to the SI base units.
    pub factor: f64,
}

/// Every unit the variables use.
pub const UNITS: &[Unit] = &[
    Unit {
        name: "N",
        kg: 1,
        m: 1,
        s: -2,
        factor: 1.0,
    },
    Unit {
        name: "N.m",
        kg: 1,
        m: 2,
        s: -2,
        factor: 1.0,
    },
    Unit {
        name: "m",
        kg: 0,
        m: 1,
        s: 0,
        factor: 1.0,
    },
    Unit {
        name: "s",
        kg: 0,
        m: 0,
        s: 1,
        factor: 1.0,
    },
    Unit {
        name: "ms",
        kg: 0,
        m: 0,
        s: 1,
        factor: 1e-3,
    },
    Unit {
        name: "km/h",
        kg: 0,
        m: 1,
        s: -1,
        factor: 1.0 / 3.6,
    },
    Unit {
        name: "%",
        kg: 0,
        m: 0,
        s: 0,
        factor: 0.01,
    },
];

/// The FMU's GUID: a hash of the crate version and the variable table, so a model description
/// and a binary of different variable tables refuse each other (`fmi2Instantiate` checks it).
pub fn guid() -> String {
    let mut text = format!("pcsim-fmu {}\n", env!("CARGO_PKG_VERSION"));
    for v in VARIABLES {
        let _ = writeln!(
            text,
            "{} {} {:?} {:?} {:?}",
            v.vr, v.name, v.kind, v.causality, v.unit
        );
    }
    // Two FNV-1a 64-bit hashes with different offsets make the 128 bits.
    let fnv = |basis: u64| {
        text.bytes().fold(basis, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    let (a, b) = (fnv(0xcbf2_9ce4_8422_2325), fnv(0x6c62_272e_07bb_0142));
    format!(
        "{{{:08x}-{:04x}-{:04x}-{:04x}-{:012x}}}",
        a >> 32,
        (a >> 16) & 0xffff,
        a & 0xffff,
        b >> 48,
        b & 0xffff_ffff_ffff
    )
}

/// The parameter values of a scenario: speed (km/h), sensor and actuator delay (ms), torque
/// limit (N m, 0 = none).
pub fn parameter_starts(s: &Scenario) -> [f64; 4] {
    [
        s.train.speed_kmh,
        s.control.sensor_delay_ms,
        s.control.actuator_delay_ms,
        s.control.torque_limit_nm.unwrap_or(0.0),
    ]
}

/// The time of the last whole controller sample before the pantograph reaches the end of the
/// line, s: the default stop time (a co-simulation step beyond it ends the line).
pub fn stop_time_s(s: &Scenario) -> f64 {
    let length = s.catenary_values().length_m();
    let dx = s.speed_m_per_s() * s.dt_s();
    // As the plant counts its steps to the end of the line.
    let steps = (((length - 1e-9).min(length) - s.train.start_m).max(0.0) / dx).floor() as u64;
    let sps = s.steps_per_sample().max(1) as u64;
    (steps / sps) as f64 * s.sample_time_s()
}

/// Escapes `& < > " '` for XML text and attribute values; drops control characters other than
/// tab and newline (the others are not allowed in XML 1.0; a carriage return is, but a parser
/// reads it as a newline or a space anyway) and the non-characters U+FFFE and U+FFFF (not
/// allowed either). The one escape of the workspace: the model description here, and the charts
/// and the report of the command line.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => {}
            '\u{fffe}' | '\u{ffff}' => {}
            c => out.push(c),
        }
    }
    out
}

/// A float as the model description writes it (the shortest text that reads back to the same
/// bits).
fn num(x: f64) -> String {
    format!("{x:?}")
}

/// The `modelDescription.xml` of the FMU built from scenario `s` (start values and the default
/// experiment from `s`).
pub fn model_description(s: &Scenario) -> String {
    let starts = parameter_starts(s);
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="pcsim_plant" guid="{}" description="{}" generationTool="pcsim {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        guid(),
        xml_escape(
            "Pantograph on a rigid catenary with delayed sensor and actuator (pcsim): the \
             contact-force plant for an external controller"
        ),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
    );
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in UNITS {
        let mut base = String::new();
        for (k, e) in [("kg", u.kg), ("m", u.m), ("s", u.s)] {
            if e != 0 {
                let _ = write!(base, r#" {k}="{e}""#);
            }
        }
        if u.factor != 1.0 {
            let _ = write!(base, r#" factor="{}""#, num(u.factor));
        }
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
            xml_escape(u.name)
        );
    }
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(x, "  <LogCategories>");
    for (name, what) in LOG_CATEGORIES {
        let _ = writeln!(x, r#"    <Category name="{name}" description="{what}"/>"#);
    }
    let _ = writeln!(x, "  </LogCategories>");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0.0" stopTime="{}" stepSize="{}"/>"#,
        num(stop_time_s(s)),
        num(s.sample_time_s())
    );
    let _ = writeln!(x, "  <ModelVariables>");
    for (i, v) in VARIABLES.iter().enumerate() {
        let (causality, variability) = match (v.causality, v.kind) {
            (Causality::Parameter, _) => ("parameter", "fixed"),
            (Causality::CalculatedParameter, _) => ("calculatedParameter", "fixed"),
            (Causality::Input, _) => ("input", "continuous"),
            (Causality::Output, Kind::Real) => ("output", "continuous"),
            (Causality::Output, _) => ("output", "discrete"),
        };
        let _ = writeln!(x, r#"    <!-- index {} -->"#, i + 1);
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" description="{}" causality="{causality}" variability="{variability}">"#,
            v.name,
            v.vr,
            xml_escape(v.description)
        );
        let start = match v.vr {
            vr::SPEED_KMH => Some(num(starts[0])),
            vr::SENSOR_DELAY_MS => Some(num(starts[1])),
            vr::ACTUATOR_DELAY_MS => Some(num(starts[2])),
            vr::TORQUE_LIMIT_NM => Some(num(starts[3])),
            vr::SCENARIO => Some(SCENARIO_FILE.to_string()),
            vr::TORQUE_NM => Some(num(0.0)),
            _ => None,
        };
        let start = start
            .map(|s| format!(r#" start="{}""#, xml_escape(&s)))
            .unwrap_or_default();
        let unit = v
            .unit
            .map(|u| format!(r#" unit="{}""#, xml_escape(u)))
            .unwrap_or_default();
        let tag = match v.kind {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
        };
        let _ = writeln!(x, r#"      <{tag}{unit}{start}/>"#);
        let _ = writeln!(x, "    </ScalarVariable>");
    }
    let _ = writeln!(x, "  </ModelVariables>");
    let _ = writeln!(x, "  <ModelStructure>");
    let index = |c: Causality| {
        VARIABLES
            .iter()
            .enumerate()
            .filter(move |(_, v)| v.causality == c)
            .map(|(i, _)| i + 1)
    };
    let _ = writeln!(x, "    <Outputs>");
    for i in index(Causality::Output) {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    let _ = writeln!(x, "    </Outputs>");
    let _ = writeln!(x, "    <InitialUnknowns>");
    let mut initial: Vec<usize> = index(Causality::Output)
        .chain(index(Causality::CalculatedParameter))
        .collect();
    initial.sort_unstable();
    for i in initial {
        let _ = writeln!(x, r#"      <Unknown index="{i}"/>"#);
    }
    let _ = writeln!(x, "    </InitialUnknowns>");
    let _ = writeln!(x, "  </ModelStructure>");
    let _ = writeln!(x, "</fmiModelDescription>");
    x
}

/// The log categories `fmi2SetDebugLogging` accepts.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logEvents",
        "Instantiation, initialisation, the end of the line, resets",
    ),
    ("logStatusWarning", "Warnings"),
    (
        "logStatusDiscard",
        "Steps that could not be completed (the end of the line)",
    ),
    (
        "logStatusError",
        "Errors: bad input, misuse of the API, a numerical failure of the plant",
    ),
    ("logAll", "Everything"),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xml_escape_escapes_markup_and_drops_control_characters() {
        assert_eq!(
            xml_escape("a<b & \"c\"'>"),
            "a&lt;b &amp; &quot;c&quot;&apos;&gt;"
        );
        assert_eq!(xml_escape("t\tn\nr\r\u{1}x\u{7f}é"), "t\tn\nrx\u{7f}é");
        // U+FFFE and U+FFFF are not XML 1.0 characters either; U+FFFD and U+10000 are.
        assert_eq!(
            xml_escape("a\u{fffe}b\u{ffff}c\u{fffd}\u{10000}"),
            "abc\u{fffd}\u{10000}"
        );
    }

    #[test]
    fn value_references_and_names_are_unique_and_units_defined() {
        for (i, a) in VARIABLES.iter().enumerate() {
            for b in &VARIABLES[i + 1..] {
                assert_ne!(a.vr, b.vr, "{} and {}", a.name, b.name);
                assert_ne!(a.name, b.name);
            }
            if let Some(u) = a.unit {
                assert!(UNITS.iter().any(|d| d.name == u), "{u} undefined");
            }
            assert_eq!(a.unit.is_some(), a.kind == Kind::Real, "{}", a.name);
        }
    }

    #[test]
    fn guid_is_stable_and_well_formed() {
        let g = guid();
        assert_eq!(g, guid());
        assert_eq!(g.len(), 38, "{g}");
        assert!(g.starts_with('{') && g.ends_with('}'));
    }

    #[test]
    fn the_description_has_the_scenario_start_values_and_ts() {
        let s = Scenario::from_toml_with_overrides(
            None,
            &[
                ("train.speed_kmh", "250"),
                ("control.torque_limit_nm", "40"),
            ],
        )
        .unwrap();
        let x = model_description(&s);
        assert!(x.contains(r#"name="speed_kmh""#));
        assert!(x.contains(r#"<Real unit="km/h" start="250.0"/>"#), "{x}");
        assert!(x.contains(r#"<Real unit="N.m" start="40.0"/>"#));
        assert!(x.contains(r#"stepSize="0.001""#));
        assert!(x.contains(&guid()));
        // Stop time: a whole number of samples, before the end of the line.
        let t = stop_time_s(&s);
        let ts = s.sample_time_s();
        assert!((t / ts - (t / ts).round()).abs() < 1e-6);
        let length = s.catenary_values().length_m();
        assert!(s.train.start_m + t * s.speed_m_per_s() < length);
        assert!(s.train.start_m + (t + 2.0 * ts) * s.speed_m_per_s() > length);
    }
}
