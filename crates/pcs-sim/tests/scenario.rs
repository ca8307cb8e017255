//! Scenario files: defaults, the commented TOML round trip, `--set` overrides, unknown keys,
//! wrong types, every validation error, and the preset tables.

use std::collections::BTreeSet;

use pcs_sim::scenario::{
    apply_overrides, parse_set, target_force_n, CatenaryPreset, ControllerKind, FuzzyRules,
    PantographPreset, Scenario, ScenarioError, StatsConfig, DEFAULT_DT_S, DEFAULT_SKIP_END_SPANS,
    DEFAULT_SKIP_START_SPANS, DEFAULT_SPANS, DEFAULT_START_M,
};

mod common;

/// Span length of the default catenary preset `hu2025-case2`, m.
const DEFAULT_SPAN_M: f64 = 8.5;

fn with(sets: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_with_overrides(None, sets)
}

fn err(sets: &[(&str, &str)]) -> ScenarioError {
    match with(sets) {
        Ok(_) => panic!("{sets:?} was accepted"),
        Err(e) => e,
    }
}

/// The error is a range error on `field`, and its message names the field.
fn field_err(sets: &[(&str, &str)], field: &str) -> String {
    let e = err(sets);
    let msg = e.to_string();
    assert_eq!(e.key(), Some(field), "{sets:?}: {msg}");
    assert!(
        msg.starts_with(&format!("scenario field `{field}` = ")),
        "{msg}"
    );
    msg
}

#[test]
fn defaults_are_valid_and_round_trip_through_empty_text() {
    let d = Scenario::default();
    d.validate().unwrap();
    assert_eq!(Scenario::from_toml_str("").unwrap(), d);
    // Serialize the defaults and read them back.
    let text = toml::to_string(&d).unwrap();
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), d);
}

#[test]
fn defaults_match_the_schema() {
    let d = Scenario::default();
    assert_eq!(d.catenary.preset, CatenaryPreset::Hu2025Case2);
    // The documented defaults (docs/scenario.md, after the convergence study).
    assert_eq!(d.catenary.spans, 72);
    assert_eq!(d.train.start_m, 204.0);
    assert_eq!(d.train.start_m, 24.0 * DEFAULT_SPAN_M);
    assert_eq!((d.stats.skip_start_spans, d.stats.skip_end_spans), (40, 8));
    assert_eq!(d.pantograph.preset, PantographPreset::Dsa250);
    assert_eq!(d.train.speed_kmh, 200.0);
    assert_eq!(d.contact.stiffness, 82_300.0);
    assert_eq!(d.contact.damping, 0.0);
    assert_eq!(d.solver.dt_s, 5.0e-4);
    assert_eq!(d.solver.modes, None);
    assert_eq!(d.solver.mode_cutoff_hz, 60.0);
    assert_eq!(d.solver.elements_per_span, 10);
    assert_eq!(d.stats.cutoff_hz, 20.0);
    assert_eq!(d.stats.filter_order, 6);
    assert!(!d.stats.zero_phase);
    assert_eq!(d.control.controller, ControllerKind::None);
    assert_eq!(
        (
            d.control.sample_time_ms,
            d.control.kp,
            d.control.ki,
            d.control.kd
        ),
        (1.0, 3.7, 7.5, 0.0049)
    );
    assert_eq!(d.control.fuzzy.rules, FuzzyRules::Improved);
    assert_eq!(d.catenary.irregularity.wear_wavelength_m, 0.8);
    assert_eq!(d.output.trace_every, 1);
    // f0 = 70 + 0.00097 · 200² = 108.8 N (paper §3.2).
    assert!((d.uplift_n() - 108.8).abs() < 1e-12);
    assert!((target_force_n(120.0) - 83.968).abs() < 1e-12);
    // Ts / dt = 1 ms / 0.5 ms.
    assert_eq!(d.steps_per_sample(), 2);
    // The constants are the defaults.
    assert_eq!(
        (
            d.catenary.spans,
            d.train.start_m,
            d.stats.skip_start_spans,
            d.stats.skip_end_spans,
            d.solver.dt_s
        ),
        (
            DEFAULT_SPANS,
            DEFAULT_START_M,
            DEFAULT_SKIP_START_SPANS,
            DEFAULT_SKIP_END_SPANS,
            DEFAULT_DT_S
        )
    );
    // Default window: [40 × 8.5, (72 − 8) × 8.5] m, after the start at 204 m.
    assert_eq!(d.stats_window_m(), (340.0, 544.0));
}

#[test]
fn stats_config_maps_onto_the_metrics_filter_settings() {
    let s = StatsConfig {
        skip_start_spans: 3,
        skip_end_spans: 2,
        cutoff_hz: 25.0,
        filter_order: 4,
        zero_phase: true,
        ..StatsConfig::default()
    };
    assert_eq!(
        s.metrics(),
        pcs_sim::metrics::ForceFilter {
            cutoff_hz: 25.0,
            order: 4,
            zero_phase: true,
        }
    );
    let d = StatsConfig::default().metrics();
    assert_eq!((d.cutoff_hz, d.order, d.zero_phase), (20.0, 6, false));
}

#[test]
fn catenary_presets_match_their_sources() {
    // (preset, span m, ρA kg/m, EI N m², k_eq N/m)
    let table = [
        (
            CatenaryPreset::Hu2025Case1,
            "hu2025-case1",
            8.0,
            8.1,
            1.7e5,
            6.7e7,
        ),
        (
            CatenaryPreset::Hu2025Case2,
            "hu2025-case2",
            8.5,
            7.1,
            2.7e5,
            6.0e5,
        ),
        (
            CatenaryPreset::Chen2024,
            "chen2024",
            8.0,
            7.25,
            2.69e5,
            6.0e4,
        ),
    ];
    for (p, name, span, rho_a, ei, k_eq) in table {
        let s = with(&[("catenary.preset", name)]).unwrap();
        assert_eq!(s.catenary.preset, p);
        let v = s.catenary_values().properties;
        assert_eq!(
            (v.span_m, v.rho_a_kg_per_m, v.ei_n_m2, v.k_eq_n_per_m),
            (span, rho_a, ei, k_eq),
            "{name}"
        );
        assert_eq!(
            (
                v.m_eq_kg,
                v.joint_mass_kg,
                v.joint_spacing_m,
                v.rayleigh_alpha_per_s,
                v.rayleigh_beta_s
            ),
            (7.0, 2.84, 12.0, 0.0125, 1.0e-4),
            "{name}"
        );
    }
    assert!(CatenaryPreset::Hu2025Case1
        .source()
        .contains("Engineering Structures 343 (2025) 121221, case 1"));
    assert!(CatenaryPreset::Chen2024.source().contains("Chen Long"));
    // Every preset names the kind of its primary source, or says that none is established.
    use pcs_sim::scenario::PantographPreset;
    let kinds = [
        "journal:",
        "thesis:",
        "standard:",
        "structure:",
        "source not established",
    ];
    for s in CatenaryPreset::ALL
        .iter()
        .map(|p| p.source())
        .chain(PantographPreset::ALL.iter().map(|p| p.source()))
    {
        assert!(kinds.iter().any(|k| s.starts_with(k)), "{s}");
        assert!(
            s.starts_with("source not established") || s.contains("(20") || s.contains(":20"),
            "a source names its year: {s}"
        );
    }
    // The model's default line is the default preset's.
    assert_eq!(
        CatenaryPreset::default().values(),
        pcs_sim::scenario::CatenaryProperties::default()
    );
}

#[test]
fn pantograph_presets_match_their_sources() {
    type Row = (&'static str, &'static [f64], &'static [f64], &'static [f64]);
    let table: [Row; 4] = [
        (
            "dsa250",
            &[7.51, 5.855, 4.645],
            &[8380.0, 6200.0, 80.0],
            &[0.0, 0.0, 70.0],
        ),
        (
            "dsa380",
            &[7.12, 6.0, 5.8],
            &[9430.0, 14100.0, 0.1],
            &[0.0, 0.0, 70.0],
        ),
        (
            "tsg18f",
            &[10.31, 6.15, 15.30],
            &[53415.8, 6754.2, 40687.0],
            &[29.60, 0.20, 1.14],
        ),
        ("en50318", &[7.2, 15.0], &[4200.0, 50.0], &[10.0, 90.0]),
    ];
    for (name, m, k, c) in table {
        let s = with(&[("pantograph.preset", name)]).unwrap();
        let l = s.lumped_values().unwrap();
        assert_eq!(l.masses_kg, m, "{name}");
        assert_eq!(l.stiffness_n_per_m, k, "{name}");
        assert_eq!(l.damping_n_s_per_m, c, "{name}");
    }
    let mb = with(&[("pantograph.preset", "multibody")]).unwrap();
    assert_eq!(mb.pantograph.preset, PantographPreset::Multibody);
    assert!(mb.lumped_values().is_none());
}

#[test]
fn commented_toml_parses_back_to_the_same_scenario() {
    let d = Scenario::default();
    let text = d.to_commented_toml();
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), d);

    // A scenario with every optional key set and non-default values everywhere.
    let rows = |t: &str| format!("[{}]", vec![format!("\"{t}\""); 7].join(","));
    let full = with(&[
        ("catenary.preset", "chen2024"),
        ("catenary.spans", "31"),
        ("catenary.span_m", "7.75"),
        ("catenary.rho_a_kg_per_m", "7.3"),
        ("catenary.ei_n_m2", "2.5e5"),
        ("catenary.k_eq_n_per_m", "1e6"),
        ("catenary.m_eq_kg", "0"),
        ("catenary.joint_mass_kg", "3.1"),
        ("catenary.joint_spacing_m", "11.9"),
        ("catenary.joint_offset_m", "0.3"),
        ("catenary.section_spans", "40"),
        ("catenary.sections_behind", "2"),
        ("catenary.sections_ahead", "3"),
        ("catenary.rayleigh_alpha_per_s", "0.01"),
        ("catenary.rayleigh_beta_s", "2e-5"),
        ("catenary.irregularity.wear_amplitude_mm", "0.7"),
        ("catenary.irregularity.wear_wavelength_m", "0.45"),
        ("catenary.irregularity.support_height_sigma_mm", "1.5"),
        ("catenary.irregularity.seed", "99"),
        ("pantograph.uplift_n", "110"),
        ("pantograph.masses_kg", "[7, 6, 5.5]"),
        ("pantograph.stiffness_n_per_m", "[8000, 6000, 100]"),
        ("pantograph.damping_n_s_per_m", "[1, 2, 3]"),
        ("train.speed_kmh", "160.5"),
        ("train.end_speed_kmh", "170.25"),
        ("train.start_m", "0.1"),
        ("contact.stiffness_n_per_m", "50000"),
        ("contact.damping_n_s_per_m", "5"),
        ("solver.dt_s", "5e-5"),
        ("solver.modes", "64"),
        ("solver.mode_cutoff_hz", "200"),
        ("solver.elements_per_span", "4"),
        ("stats.skip_start_spans", "3"),
        ("stats.skip_end_spans", "2"),
        ("stats.cutoff_hz", "25"),
        ("stats.filter_order", "4"),
        ("stats.zero_phase", "true"),
        ("control.controller", "dmc-fuzzy-pid"),
        ("control.sample_time_ms", "2"),
        ("control.sensor_delay_ms", "20"),
        ("control.actuator_delay_ms", "10"),
        ("control.gain_scale", "0.5"),
        ("control.kp", "1.1"),
        ("control.ki", "2.2"),
        ("control.kd", "0.001"),
        ("control.derivative_filter_ms", "3"),
        ("control.acts_on", "upper-frame"),
        ("control.lever_m", "0.8"),
        ("control.actuator_time_constant_ms", "4"),
        ("control.torque_limit_nm", "200"),
        ("control.sensor_noise_n", "0.5"),
        ("control.noise_seed", "5"),
        ("control.anti_alias_hz", "100"),
        ("control.delay_start", "zero"),
        ("control.fuzzy.rules", "custom"),
        ("control.fuzzy.membership", "triangles"),
        ("control.fuzzy.defuzz", "exact"),
        ("control.fuzzy.query_table", "true"),
        ("control.fuzzy.query_table_n", "31"),
        ("control.fuzzy.ke", "0.1"),
        ("control.fuzzy.kec", "0.01"),
        ("control.fuzzy.k_dp", "0.3"),
        ("control.fuzzy.k_di", "0.4"),
        ("control.fuzzy.k_dd", "0.0001"),
        ("control.fuzzy.custom_dkp", &rows("PB PB PM PM PS ZO ZO")),
        ("control.fuzzy.custom_dki", &rows("NB NB NM NM NS ZO ZO")),
        ("control.fuzzy.custom_dkd", &rows("PS NS NB NB NB NM PS")),
        ("control.dmc.model_horizon", "80"),
        ("control.dmc.prediction_horizon", "40"),
        ("control.dmc.control_horizon", "5"),
        ("control.dmc.control_weight", "0.2"),
        ("control.dmc.wiring", "literal"),
        ("control.dmc.identification_steps", "500"),
        ("control.repetitive.learning_gain", "0.35"),
        ("control.repetitive.forgetting", "0.05"),
        ("control.repetitive.harmonics", "64"),
        ("control.repetitive.max_freq_hz", "12.5"),
        ("control.repetitive.periods", "span-and-joint"),
        ("control.repetitive.feedback_gain", "0.1"),
        ("control.ilc.feedback_phase_deg", "123.5"),
        ("control.ilc.second_feedback_phase_deg", "-20.5"),
        ("output.trace_every", "10"),
    ])
    .unwrap();
    let (text, mut schema) = echo_and_keys(&full);
    assert_eq!(full.catenary_values().properties.m_eq_kg, 0.0);
    assert_eq!(full.sensor_delay_samples(), 10);
    assert_eq!(full.actuator_delay_samples(), 5);
    assert_eq!(full.steps_per_sample(), 40);

    // Every key the schema has appears in the commented output, each after a comment.
    // `catenary.line_file` is serialized only when set (so that a scenario without one echoes
    // as before); the template prints it with its default "".
    schema.insert("catenary.line_file".to_string());
    schema.insert("train.roof.psd_file".to_string());
    schema.insert("train.roof.series_file".to_string());
    // The multibody overrides exist for the multibody preset only: a second full scenario.
    let multibody = with(&[
        ("pantograph.preset", "multibody"),
        ("pantograph.multibody.head_mass_kg", "8"),
        ("pantograph.multibody.head_stiffness_n_per_m", "9000"),
        ("pantograph.multibody.head_damping_n_s_per_m", "2"),
        ("pantograph.multibody.lower_arm_mass_kg", "19"),
        ("pantograph.multibody.upper_arm_mass_kg", "9.5"),
        ("pantograph.multibody.push_rod_mass_kg", "3.2"),
    ])
    .unwrap();
    let (_, mkeys) = echo_and_keys(&multibody);
    schema.extend(
        mkeys
            .into_iter()
            .filter(|k| k.starts_with("pantograph.multibody.")),
    );
    let printed = printed_keys(&text);
    assert_eq!(schema, printed);
    // ... and also in the default output, where the optional ones are commented out.
    assert_eq!(printed_keys(&d.to_commented_toml()), schema);
    for line in text.lines() {
        assert!(line.chars().count() <= 100, "long line: {line}");
    }
}

/// The commented TOML of `s` (checked to read back as `s`) and the keys its serialization has.
fn echo_and_keys(s: &Scenario) -> (String, BTreeSet<String>) {
    let text = s.to_commented_toml();
    assert_eq!(&Scenario::from_toml_str(&text).unwrap(), s);
    let mut keys = BTreeSet::new();
    collect_keys(&toml::Value::try_from(s).unwrap(), "", &mut keys);
    (text, keys)
}

fn collect_keys(v: &toml::Value, prefix: &str, out: &mut BTreeSet<String>) {
    if let toml::Value::Table(t) = v {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            if v.is_table() {
                collect_keys(v, &path, out);
            } else {
                out.insert(path);
            }
        }
    }
}

/// Keys of `key = ...` and `# key = ...` lines, under their `[section]`; each must follow a
/// comment line.
fn printed_keys(text: &str) -> BTreeSet<String> {
    let mut section = String::new();
    let mut keys = BTreeSet::new();
    let mut prev_comment = false;
    for line in text.lines() {
        let l = line.trim();
        if let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) {
            section = h.to_string();
        } else if let Some((k, _)) = l.trim_start_matches("# ").split_once(" = ") {
            let k = k.trim();
            let is_key = !k.is_empty()
                && k.chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
            if is_key && !section.is_empty() {
                assert!(
                    prev_comment,
                    "`{k}` in [{section}] has no comment before it"
                );
                keys.insert(format!("{section}.{k}"));
            }
        }
        prev_comment = l.starts_with('#');
    }
    keys
}

#[test]
fn each_preset_override_key_works_via_set() {
    let s = with(&[
        ("catenary.preset", "hu2025-case1"),
        ("catenary.spans", "30"),
        ("pantograph.preset", "dsa380"),
        ("train.speed_kmh", "250"),
        ("solver.modes", "90"),
        ("solver.dt_s", "5e-5"),
        ("train.start_m", "0"),
        ("catenary.joint_offset_m", "6"),
        ("stats.skip_start_spans", "8"),
        ("stats.skip_end_spans", "8"),
    ])
    .unwrap();
    assert_eq!(s.catenary.preset, CatenaryPreset::Hu2025Case1);
    assert_eq!(s.catenary.spans, 30);
    assert_eq!(s.pantograph.preset, PantographPreset::Dsa380);
    assert_eq!(s.train.speed_kmh, 250.0);
    assert_eq!(s.solver.modes, Some(90));
    assert_eq!(s.solver.dt_s, 5e-5);
    assert_eq!(s.train.start_m, 0.0);
    assert_eq!(s.catenary.joint_offset_m, 6.0);
    assert_eq!((s.stats.skip_start_spans, s.stats.skip_end_spans), (8, 8));
    // The bare convention: 30 spans of 8 m, skip 8 each end → [64, 176] m.
    assert_eq!(s.stats_window_m(), (64.0, 176.0));
    assert_eq!(s.steps_per_sample(), 20);
    // Quoted strings work too, and later --set wins.
    let s = with(&[
        ("pantograph.preset", "\"tsg18f\""),
        ("train.speed_kmh", "120"),
        ("train.speed_kmh", "140"),
    ])
    .unwrap();
    assert_eq!(s.pantograph.preset, PantographPreset::Tsg18f);
    assert_eq!(s.train.speed_kmh, 140.0);
}

#[test]
fn set_overrides_a_file_and_parse_set_splits_arguments() {
    // Span counts above the default, so the default start and window stay valid.
    let (n_file, n_set) = (DEFAULT_SPANS + 1, DEFAULT_SPANS + 2);
    let file = format!("[catenary]\nspans = {n_file}\n[train]\nspeed_kmh = 120\n");
    let file = file.as_str();
    let (k, v) = parse_set(&format!("catenary.spans={n_set}")).unwrap();
    let s = Scenario::from_toml_with_overrides(Some(file), &[(k, v)]).unwrap();
    assert_eq!((s.catenary.spans, s.train.speed_kmh), (n_set, 120.0));
    let s = Scenario::from_toml_str(file).unwrap();
    assert_eq!(s.catenary.spans, n_file);
    let mut table: toml::Table = file.parse().unwrap();
    apply_overrides(&mut table, &[("stats.zero_phase", "true")]).unwrap();
    assert_eq!(table["stats"]["zero_phase"].as_bool(), Some(true));
    let e = parse_set("catenary.spans").unwrap_err();
    assert!(e.to_string().contains("expected KEY=VALUE"), "{e}");
}

#[test]
fn load_reads_a_file_and_reports_a_missing_one() {
    let dir = common::scratch("load");
    let path = dir.join("s.toml");
    std::fs::write(&path, "[train]\nspeed_kmh = 160\n").unwrap();
    assert_eq!(Scenario::load(&path).unwrap().train.speed_kmh, 160.0);
    let missing = dir.join("missing.toml");
    let e = Scenario::load(&missing).unwrap_err();
    assert!(matches!(e, ScenarioError::Io { .. }), "{e}");
    assert!(e.to_string().contains("missing.toml"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_keys_are_named_with_their_full_path() {
    let msg = err(&[("catenary.spams", "3")]).to_string();
    assert!(msg.contains("`catenary.spams`: unknown key"), "{msg}");
    assert!(msg.contains("--set catenary.spams=3"), "{msg}");
    let msg = err(&[("control.fuzzy.rulez", "x")]).to_string();
    assert!(msg.contains("`control.fuzzy.rulez`: unknown key"), "{msg}");
    let msg = err(&[("catenery.spans", "3")]).to_string();
    assert!(msg.contains("`catenery`: unknown key"), "{msg}");
    // In a file: the key path and the line and column.
    let file = "[train]\nspeed_kmh = 200\n\n[catenary]\nspans = 30\n  spams = 3\n";
    let msg = Scenario::from_toml_str(file).unwrap_err().to_string();
    assert!(msg.contains("`catenary.spams`: unknown key"), "{msg}");
    assert!(msg.contains("at line 6, column 3"), "{msg}");
}

#[test]
fn wrong_types_name_the_key() {
    // (key, value, what the message says), a section given a value and a value given a
    // section among them.
    #[rustfmt::skip]
    let cases = [
        ("catenary.spans", "abc", "`catenary.spans`: invalid type"),
        ("catenary.spans", "2.5", "`catenary.spans`: invalid type"),
        ("train.speed_kmh", "fast", "`train.speed_kmh`: invalid type"),
        ("catenary.spans", "-3", "`catenary.spans`: invalid value"),
        ("pantograph.preset", "dsa999", "`pantograph.preset`: unknown variant `dsa999`"),
        ("stats.zero_phase", "yes", "`stats.zero_phase`: invalid type"),
        ("pantograph.masses_kg", "[1, \"a\", 3]", "`pantograph.masses_kg"),
        ("catenary", "3", "`catenary`: invalid type"),
        ("catenary.spans.x", "3", "`catenary.spans`: invalid type"),
    ];
    for (key, value, says) in cases {
        let msg = err(&[(key, value)]).to_string();
        assert!(msg.contains(says), "{key} = {value}: {msg}");
    }
    // In a file, with the position.
    let msg = Scenario::from_toml_str("[solver]\ndt_s = \"small\"\n")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("`solver.dt_s`: invalid type"), "{msg}");
    assert!(msg.contains("at line 2, column 1"), "{msg}");
    // Integers are accepted for floats.
    assert_eq!(
        with(&[("train.speed_kmh", "250")]).unwrap().train.speed_kmh,
        250.0
    );
}

#[test]
fn toml_syntax_errors_keep_line_and_column() {
    let e = Scenario::from_toml_str("[train]\nspeed_kmh = = 3\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, ScenarioError::Parse { .. }));
    assert!(msg.contains("line 2, column"), "{msg}");
}

#[test]
fn spans_and_modes() {
    let m = field_err(&[("catenary.spans", "1")], "catenary.spans");
    assert_eq!(
        m,
        "scenario field `catenary.spans` = 1 is out of range: must be an integer in 2..=10000"
    );
    field_err(&[("catenary.spans", "0")], "catenary.spans");
    let m = field_err(&[("catenary.spans", "10001")], "catenary.spans");
    assert!(m.ends_with("must be an integer in 2..=10000"), "{m}");
    with(&[("catenary.spans", "10000")]).unwrap();
    let m = field_err(&[("solver.modes", "10")], "solver.modes");
    let n = DEFAULT_SPANS;
    assert!(
        m.contains(&format!(
            "too few modes for the span count: solver.modes = 10 but catenary.spans = {n} needs \
             at least {n} (one per span)"
        )),
        "{m}"
    );
    // Exactly one per span is enough; 2 · elements_per_span · spans is the most the mesh has.
    let max = 2 * Scenario::default().solver.elements_per_span * n;
    with(&[("solver.modes", &n.to_string())]).unwrap();
    field_err(&[("solver.modes", &(n - 1).to_string())], "solver.modes");
    with(&[("solver.modes", &max.to_string())]).unwrap();
    field_err(&[("solver.modes", &(max + 1).to_string())], "solver.modes");
    // Hand-computed: 30 spans of 4 elements have 2·(4·30 + 1) − 2 = 240 free degrees of freedom.
    let small = [
        ("catenary.spans", "30"),
        ("solver.elements_per_span", "4"),
        ("train.start_m", "0"),
        ("stats.skip_start_spans", "8"),
        ("stats.skip_end_spans", "8"),
    ];
    let mut v = small.to_vec();
    v.push(("solver.modes", "240"));
    with(&v).unwrap();
    v[5] = ("solver.modes", "241");
    let m = field_err(&v, "solver.modes");
    assert!(
        m.contains("2 × solver.elements_per_span × catenary.spans = 240"),
        "{m}"
    );
    v[5] = ("solver.modes", "29");
    field_err(&v, "solver.modes");
    field_err(
        &[("solver.elements_per_span", "0")],
        "solver.elements_per_span",
    );
    field_err(&[("solver.mode_cutoff_hz", "0")], "solver.mode_cutoff_hz");
}

#[test]
fn non_positive_or_non_finite_physical_values() {
    for (key, bad) in [
        ("catenary.span_m", "0"),
        ("catenary.span_m", "-8.5"),
        ("catenary.span_m", "nan"),
        ("catenary.rho_a_kg_per_m", "0"),
        ("catenary.ei_n_m2", "-1"),
        ("catenary.ei_n_m2", "inf"),
        ("catenary.k_eq_n_per_m", "0"),
        ("catenary.m_eq_kg", "-7"),
        ("catenary.joint_mass_kg", "-1"),
        ("catenary.joint_spacing_m", "0"),
        ("catenary.rayleigh_alpha_per_s", "-0.1"),
        ("catenary.rayleigh_beta_s", "-1e-4"),
        ("train.speed_kmh", "0"),
        ("train.speed_kmh", "-200"),
        ("train.speed_kmh", "nan"),
        ("contact.stiffness_n_per_m", "0"),
        ("contact.damping_n_s_per_m", "-1"),
        ("solver.dt_s", "0"),
        ("solver.dt_s", "-1e-4"),
        ("pantograph.uplift_n", "0"),
        ("catenary.irregularity.wear_amplitude_mm", "-0.1"),
        ("catenary.irregularity.wear_wavelength_m", "0"),
        ("catenary.irregularity.support_height_sigma_mm", "-1"),
        ("control.sample_time_ms", "0"),
        ("control.kp", "-1"),
        ("control.gain_scale", "-1"),
        ("control.sensor_noise_n", "-1"),
        ("control.torque_limit_nm", "0"),
        ("control.lever_m", "0"),
        ("control.derivative_filter_ms", "0"),
        ("control.actuator_time_constant_ms", "-1"),
        ("control.fuzzy.ke", "0"),
        ("control.fuzzy.query_table_n", "1"),
        ("control.fuzzy.query_table_n", "1002"),
        ("output.trace_every", "0"),
    ] {
        field_err(&[(key, bad)], key);
    }
    // Zero suspension and joint masses are allowed (no mass there).
    with(&[("catenary.m_eq_kg", "0"), ("catenary.joint_mass_kg", "0")]).unwrap();
}

#[test]
fn lumped_arrays() {
    let m = field_err(
        &[("pantograph.masses_kg", "[7.5, 5.8]")],
        "pantograph.masses_kg",
    );
    assert!(m.contains("must have 3 values"), "{m}");
    // A wrong length for the preset, a value out of range (named with its index), an array
    // under the multibody preset: each refused, naming the key.
    #[rustfmt::skip]
    let cases: [(&[(&str, &str)], &str); 7] = [
        (&[("pantograph.preset", "en50318"), ("pantograph.stiffness_n_per_m", "[1, 2, 3]")],
            "pantograph.stiffness_n_per_m"),
        (&[("pantograph.damping_n_s_per_m", "[0, 0]")], "pantograph.damping_n_s_per_m"),
        (&[("pantograph.masses_kg", "[7.5, 0, 4]")], "pantograph.masses_kg[1]"),
        (&[("pantograph.stiffness_n_per_m", "[1, 2, -3]")], "pantograph.stiffness_n_per_m[2]"),
        (&[("pantograph.damping_n_s_per_m", "[-1, 0, 0]")], "pantograph.damping_n_s_per_m[0]"),
        (&[("pantograph.preset", "multibody"), ("pantograph.masses_kg", "[1, 2, 3]")],
            "pantograph.masses_kg"),
        (&[("pantograph.preset", "one-mass"), ("pantograph.masses_kg", "[1]")],
            "pantograph.masses_kg"),
    ];
    for (sets, field) in cases {
        field_err(sets, field);
    }
    // Overrides replace the preset's arrays.
    let s = with(&[("pantograph.masses_kg", "[8, 6, 5]")]).unwrap();
    assert_eq!(s.lumped_values().unwrap().masses_kg, [8.0, 6.0, 5.0]);
    assert_eq!(
        s.lumped_values().unwrap().stiffness_n_per_m,
        [8380.0, 6200.0, 80.0]
    );
    // acts_on = "hinge" with a lumped pantograph is accepted (mapped by the loop).
    with(&[("control.acts_on", "hinge"), ("control.controller", "pid")]).unwrap();
}

#[test]
fn time_step_sample_time_and_delays() {
    // 1 ms / 3e-4 s = 3.33...: dt does not divide Ts.
    let m = field_err(&[("solver.dt_s", "3e-4")], "solver.dt_s");
    assert!(
        m.contains("must be <= control.sample_time_ms = 1 ms and divide it"),
        "{m}"
    );
    // dt larger than Ts.
    field_err(&[("solver.dt_s", "2e-3")], "solver.dt_s");
    // Ts/dt = 10 within rounding: accepted.
    with(&[("solver.dt_s", "1e-4"), ("control.sample_time_ms", "1")]).unwrap();
    with(&[("solver.dt_s", "2.5e-5")]).unwrap();
    field_err(
        &[("control.sensor_delay_ms", "2.5")],
        "control.sensor_delay_ms",
    );
    field_err(
        &[("control.actuator_delay_ms", "0.3")],
        "control.actuator_delay_ms",
    );
    field_err(
        &[("control.sensor_delay_ms", "-1")],
        "control.sensor_delay_ms",
    );
    let s = with(&[
        ("control.sensor_delay_ms", "20"),
        ("control.actuator_delay_ms", "30"),
    ])
    .unwrap();
    assert_eq!(
        (s.sensor_delay_samples(), s.actuator_delay_samples()),
        (20, 30)
    );
    // Nyquist 1/(2 dt): 5000 Hz at dt = 1e-4 s; 1000 Hz at the default dt = 5e-4 s.
    let dt = ("solver.dt_s", "1e-4");
    field_err(
        &[dt, ("control.anti_alias_hz", "5000")],
        "control.anti_alias_hz",
    );
    with(&[dt, ("control.anti_alias_hz", "4999")]).unwrap();
    let m = field_err(
        &[("control.anti_alias_hz", "1000")],
        "control.anti_alias_hz",
    );
    assert!(m.ends_with("< 1/(2 solver.dt_s) = 1000 Hz"), "{m}");
    with(&[("control.anti_alias_hz", "999")]).unwrap();
}

#[test]
fn start_position_and_statistics_window() {
    // The default line: N spans of 8.5 m.
    let n = DEFAULT_SPANS;
    let len = n as f64 * DEFAULT_SPAN_M;
    field_err(&[("train.start_m", "-1")], "train.start_m");
    let m = field_err(&[("train.start_m", &len.to_string())], "train.start_m");
    assert!(m.contains(&format!("[0, {len}) m")), "{m}");
    field_err(
        &[("catenary.joint_offset_m", "-1")],
        "catenary.joint_offset_m",
    );
    // Skipping every span leaves nothing; one fewer leaves one span (past the default start).
    let (a, b) = (n / 2, n - n / 2);
    let m = field_err(
        &[
            ("stats.skip_start_spans", &a.to_string()),
            ("stats.skip_end_spans", &b.to_string()),
        ],
        "stats.skip_start_spans",
    );
    assert!(m.contains("leaves nothing"), "{m}");
    with(&[
        ("stats.skip_start_spans", &a.to_string()),
        ("stats.skip_end_spans", &(b - 1).to_string()),
    ])
    .unwrap();
    // The window is [skip_start × span, (N − skip_end) × span], cut to x >= start_m.
    let w0 = DEFAULT_SKIP_START_SPANS as f64 * DEFAULT_SPAN_M;
    let w1 = (n - DEFAULT_SKIP_END_SPANS) as f64 * DEFAULT_SPAN_M;
    // A start at the end of the window measures nothing.
    let m = field_err(&[("train.start_m", &w1.to_string())], "train.start_m");
    assert!(m.contains(&format!("{w1} m")), "{m}");
    let s = with(&[("train.start_m", "0")]).unwrap();
    assert_eq!(s.stats_window_m(), (w0, w1));
    let mid = 0.5 * (w0 + w1);
    let s = with(&[("train.start_m", &mid.to_string())]).unwrap();
    assert_eq!(s.stats_window_m(), (mid, w1));
    // Hand-computed: 30 spans of 8.5 m, skip 8 and 8, start at 100 m → [100, 187] m.
    let s = with(&[
        ("catenary.spans", "30"),
        ("stats.skip_start_spans", "8"),
        ("stats.skip_end_spans", "8"),
        ("train.start_m", "100"),
    ])
    .unwrap();
    assert_eq!(s.stats_window_m(), (100.0, 187.0));
    // Cutoff at or above half the sample rate 1/(2 dt) (1000 Hz at the default 5e-4 s).
    let nyq = 0.5 / DEFAULT_DT_S;
    let m = field_err(&[("stats.cutoff_hz", &nyq.to_string())], "stats.cutoff_hz");
    assert!(m.contains(&format!("{nyq} Hz")), "{m}");
    field_err(&[("stats.cutoff_hz", "0")], "stats.cutoff_hz");
    field_err(&[("stats.filter_order", "0")], "stats.filter_order");
    field_err(&[("stats.filter_order", "13")], "stats.filter_order");
    with(&[("stats.filter_order", "12")]).unwrap();
}

#[test]
fn fuzzy_and_dmc_settings() {
    let row = "\"PB PB PM PM PS ZO ZO\"";
    let seven = format!("[{}]", [row; 7].join(","));
    let six = format!("[{}]", [row; 6].join(","));
    let custom = |t: &str| {
        vec![
            ("control.fuzzy.rules", "custom".to_string()),
            ("control.fuzzy.custom_dkp", t.to_string()),
            ("control.fuzzy.custom_dki", seven.clone()),
            ("control.fuzzy.custom_dkd", seven.clone()),
        ]
    };
    let run = |v: Vec<(&str, String)>| {
        let v: Vec<(&str, &str)> = v.iter().map(|(k, s)| (*k, s.as_str())).collect();
        with(&v)
    };
    let s = run(custom(&seven)).unwrap();
    let t = s.control.fuzzy.custom_tables().unwrap().unwrap();
    {
        use pcs_control::fuzzy::Term::*;
        assert_eq!(t[0][0], [PB, PB, PM, PM, PS, ZO, ZO]);
    }
    assert_eq!(
        run(custom(&six)).unwrap_err().key(),
        Some("control.fuzzy.custom_dkp")
    );
    let bad_term = seven.replacen("ZO\"", "ZZ\"", 1);
    assert_eq!(
        run(custom(&bad_term)).unwrap_err().key(),
        Some("control.fuzzy.custom_dkp[0]")
    );
    field_err(
        &[("control.fuzzy.rules", "custom")],
        "control.fuzzy.custom_dkp",
    );
    field_err(
        &[("control.fuzzy.custom_dki", &seven)],
        "control.fuzzy.custom_dki",
    );

    field_err(
        &[("control.dmc.model_horizon", "0")],
        "control.dmc.model_horizon",
    );
    field_err(
        &[
            ("control.controller", "dmc"),
            ("control.dmc.control_horizon", "10"),
            ("control.dmc.prediction_horizon", "5"),
        ],
        "control.dmc.control_horizon",
    );
    field_err(
        &[
            ("control.controller", "dmc"),
            ("control.dmc.prediction_horizon", "50"),
            ("control.dmc.model_horizon", "40"),
        ],
        "control.dmc.prediction_horizon",
    );
    // P must exceed (20 + 20) ms / 1 ms = 40 samples for a DMC controller.
    let delays = [
        ("control.controller", "dmc-fuzzy-pid"),
        ("control.sensor_delay_ms", "20"),
        ("control.actuator_delay_ms", "20"),
    ];
    let mut v = delays.to_vec();
    v.push(("control.dmc.prediction_horizon", "40"));
    field_err(&v, "control.dmc.prediction_horizon");
    v[3] = ("control.dmc.prediction_horizon", "41");
    with(&v).unwrap();
    field_err(
        &[("control.dmc.control_weight", "-1")],
        "control.dmc.control_weight",
    );
}

/// The checks of the DMC's prediction and control horizons apply to the controllers that read
/// them (those that predict with the DMC): a Smith PI, which reads the step response and the
/// model horizon only, takes a prediction horizon beyond the model horizon or within the loop
/// delay, as the controllers without a model do; DMC and DMC-Fuzzy-PID refuse them.
#[test]
fn dmc_horizon_checks_apply_to_the_controllers_that_read_them() {
    let cases: [&[(&str, &str)]; 3] = [
        // P > N.
        &[
            ("control.dmc.prediction_horizon", "50"),
            ("control.dmc.model_horizon", "40"),
        ],
        // M > P.
        &[
            ("control.dmc.control_horizon", "10"),
            ("control.dmc.prediction_horizon", "5"),
        ],
        // P within the loop delay of 40 samples (the model horizon beyond it, for the Smith PI).
        &[
            ("control.sensor_delay_ms", "20"),
            ("control.actuator_delay_ms", "20"),
            ("control.dmc.prediction_horizon", "40"),
        ],
    ];
    for case in cases {
        for (controller, refused) in [
            ("dmc", true),
            ("dmc-fuzzy-pid", true),
            ("smith-pi", false),
            ("pid", false),
        ] {
            let mut sets = vec![("control.controller", controller)];
            sets.extend_from_slice(case);
            let r = with(&sets);
            assert_eq!(r.is_err(), refused, "{sets:?}: {r:?}");
            if let Err(e) = r {
                assert!(e.key().unwrap().starts_with("control.dmc."), "{e}");
            }
        }
    }
}

#[test]
fn repetitive_settings() {
    use pcs_sim::scenario::{RepetitiveConfig, RepetitivePeriods};
    // The documented defaults (docs/scenario.md, docs/beyond.md).
    let d = Scenario::default().control.repetitive;
    assert_eq!(
        d,
        RepetitiveConfig {
            learning_gain: 0.2,
            forgetting: 0.01,
            harmonics: 128,
            max_freq_hz: 15.0,
            periods: RepetitivePeriods::Lcm,
            feedback_gain: 0.0,
        }
    );
    let s = with(&[
        ("control.controller", "repetitive"),
        ("control.repetitive.periods", "span"),
        ("control.repetitive.harmonics", "4096"),
        ("control.repetitive.learning_gain", "2"),
        ("control.repetitive.forgetting", "0"),
        ("control.repetitive.max_freq_hz", "1e4"),
    ])
    .unwrap();
    assert_eq!(s.control.controller, ControllerKind::Repetitive);
    assert_eq!(s.control.repetitive.periods, RepetitivePeriods::Span);
    assert_eq!(s.control.repetitive.harmonics, 4096);
    let s = with(&[("control.repetitive.periods", "span-and-joint")]).unwrap();
    assert_eq!(
        s.control.repetitive.periods,
        RepetitivePeriods::SpanAndJoint
    );
    let s = with(&[("control.repetitive.periods", "lcm")]).unwrap();
    assert_eq!(s.control.repetitive.periods, RepetitivePeriods::Lcm);
    for (key, bad) in [
        ("learning_gain", "0"),
        ("learning_gain", "2.0001"),
        ("learning_gain", "nan"),
        ("forgetting", "1"),
        ("forgetting", "-0.01"),
        ("harmonics", "0"),
        ("harmonics", "4097"),
        ("max_freq_hz", "0"),
        ("max_freq_hz", "10001"),
        ("feedback_gain", "-1"),
        ("feedback_gain", "inf"),
    ] {
        let field = format!("control.repetitive.{key}");
        let msg = field_err(&[(field.as_str(), bad)], &field);
        let shown: f64 = bad.parse().unwrap();
        assert!(msg.contains(&format!("= {shown} ")), "{msg}");
    }
    // Unknown keys and unknown period names are refused, naming the key.
    let e = err(&[("control.repetitive.gamma", "0.2")]).to_string();
    assert!(e.contains("gamma"), "{e}");
    let e = err(&[("control.repetitive.periods", "joint")]).to_string();
    assert!(e.contains("periods"), "{e}");
    // The section is in the commented output, with its choices.
    let text = Scenario::default().to_commented_toml();
    assert!(text.contains("[control.repetitive]"));
    assert!(
        text.contains("\"lcm\" | \"span\" | \"span-and-joint\""),
        "{text}"
    );
}

#[test]
fn ilc_settings() {
    use pcs_sim::scenario::{IlcConfig, RepetitiveLearning, Schedule};
    // The documented defaults (docs/scenario.md, docs/beyond.md): trip learning in speed bands
    // with the safeguard and the narrow-band feedback on.
    let d = Scenario::default().control.ilc;
    assert_eq!(
        d,
        IlcConfig {
            learning: RepetitiveLearning::Trips,
            trips: 6,
            speed_step_kmh: 1.25,
            maps_csv: String::new(),
            schedule_by: Schedule::AveragedSpeed,
            speed_average_s: 3.25,
            averaged_band_hz: vec![],
            time_locked_hz: vec![],
            phase_interpolation: true,
            speed_trim: true,
            speed_trim_range_pct: 2.0,
            speed_trim_threshold_pct: 15.0,
            speed_trim_cutoff_hz: 12.5,
            speed_trim_max_change_kmh: 1.25,
            ramp_accel_m_s2: 0.378,
            online_correction: false,
            feedback_gain_nm_per_n: 0.5,
            feedback_hz: 3.5,
            feedback_bandwidth_hz: 1.5,
            feedback_phase_deg: None,
            second_feedback_gain_nm_per_n: 0.0,
            second_feedback_hz: 17.5,
            second_feedback_bandwidth_hz: 1.0,
            second_feedback_phase_deg: None,
            trip_gain: 0.5,
            low_cut_hz: 0.5,
            pass_hz: 15.0,
            stop_hz: 20.0,
            notches_hz: vec![],
            grid_m: 0.1,
            phase_guard_deg: 60.0,
            safeguard: true,
            safeguard_tolerance: 0.02,
            trip_guard: true,
            trip_guard_window_s: 1.0,
            trip_guard_tolerance: 0.0,
            safeguard_halvings: 4,
        }
    );
    // Online learning stays reachable; the safeguard can be switched off.
    let s = with(&[
        ("control.controller", "repetitive"),
        ("control.ilc.learning", "online"),
        ("control.ilc.safeguard", "false"),
        ("control.ilc.safeguard_tolerance", "1"),
        ("control.ilc.safeguard_halvings", "20"),
    ])
    .unwrap();
    assert_eq!(s.control.ilc.learning, RepetitiveLearning::Online);
    assert!(!s.control.ilc.safeguard);
    assert_eq!(
        (
            s.control.ilc.safeguard_tolerance,
            s.control.ilc.safeguard_halvings
        ),
        (1.0, 20)
    );
    #[rustfmt::skip]
    let cases = [
        ("safeguard_tolerance", "-0.01", "must be in [0, 1]"),
        ("safeguard_tolerance", "1.5", "must be in [0, 1]"),
        ("safeguard_tolerance", "nan", "must be in [0, 1]"),
        ("safeguard_halvings", "21", "must be an integer in 0..=20"),
        ("trip_gain", "0", "must be in (0, 2]"),
        ("trips", "1001", "must be an integer in 0..=1000"),
        ("speed_step_kmh", "-1", "must be in [0, 50] km/h"),
        ("speed_step_kmh", "51", "must be in [0, 50] km/h"),
        ("feedback_gain_nm_per_n", "-0.5", "must be in [0, 1e6] N m per N"),
        ("feedback_hz", "600", "below half the sample rate, 500 Hz"),
        ("feedback_hz", "0", "must be in (0, 10000] Hz"),
        ("feedback_bandwidth_hz", "4", "must be in (0, feedback_hz = 3.5] Hz"),
        ("feedback_phase_deg", "inf", "must be in [-3600, 3600] degrees"),
        ("trip_guard_window_s", "0", "must be in (0, 10] s"),
        ("trip_guard_tolerance", "2", "must be in [0, 1]"),
        ("second_feedback_gain_nm_per_n", "-1", "must be in [0, 1e6] N m per N"),
        ("second_feedback_hz", "600", "below half the sample rate, 500 Hz"),
        ("second_feedback_bandwidth_hz", "18", "must be in (0, second_feedback_hz = 17.5] Hz"),
    ];
    for (key, bad, range) in cases {
        let field = format!("control.ilc.{key}");
        let msg = field_err(&[(field.as_str(), bad)], &field);
        let shown: f64 = bad.parse().unwrap();
        assert!(
            msg.contains(&format!("= {shown} ")) && msg.contains(range),
            "{msg}"
        );
    }
    let e = err(&[("control.ilc.learning", "offline")]).to_string();
    assert!(e.contains("learning"), "{e}");
    let e = err(&[("control.ilc.safeguard", "2")]).to_string();
    assert!(e.contains("safeguard"), "{e}");
    // The time-locked band: one band at most, 0 <= from < to.
    let e = err(&[("control.ilc.time_locked_hz", "[[19, 16]]")]).to_string();
    assert!(
        e.contains("control.ilc.time_locked_hz") && e.contains("0 <= from < to"),
        "{e}"
    );
    let e = err(&[("control.ilc.time_locked_hz", "[[1, 2], [3, 4]]")]).to_string();
    assert!(e.contains("at most 1 band"), "{e}");
    assert!(with(&[("control.ilc.time_locked_hz", "[[16, 19]]")]).is_ok());
    // The averaged band: the same rules, and not with a time-locked band.
    let e = err(&[("control.ilc.averaged_band_hz", "[[19, 16]]")]).to_string();
    assert!(
        e.contains("control.ilc.averaged_band_hz") && e.contains("0 <= from < to"),
        "{e}"
    );
    let e = err(&[("control.ilc.averaged_band_hz", "[[1, 2], [3, 4]]")]).to_string();
    assert!(e.contains("at most 1 band"), "{e}");
    let e = err(&[
        ("control.ilc.averaged_band_hz", "[[16, 19]]"),
        ("control.ilc.time_locked_hz", "[[16, 19]]"),
    ])
    .to_string();
    assert!(
        e.contains("control.ilc.averaged_band_hz") && e.contains("time_locked_hz"),
        "{e}"
    );
    assert!(with(&[("control.ilc.averaged_band_hz", "[[16, 19]]")]).is_ok());
    // The scheduling speed's time constant and the speed trim's keys name themselves.
    for (key, bad) in [
        ("speed_average_s", "0"),
        ("speed_average_s", "1001"),
        ("speed_trim_threshold_pct", "100"),
        ("speed_trim_cutoff_hz", "0"),
        ("speed_trim_max_change_kmh", "0"),
        ("ramp_accel_m_s2", "-0.1"),
        ("ramp_accel_m_s2", "10.5"),
    ] {
        let field = format!("control.ilc.{key}");
        let e = err(&[(field.as_str(), bad)]).to_string();
        assert!(e.contains(&field), "{e}");
    }
    let s = with(&[("control.ilc.schedule_by", "speed")]).unwrap();
    assert_eq!(s.control.ilc.schedule_by, Schedule::Speed);
    // The section is in the commented output, with the new keys.
    let text = Scenario::default().to_commented_toml();
    assert!(text.contains("[control.ilc]"));
    for k in [
        "learning = \"trips\"",
        "safeguard = true",
        "safeguard_tolerance",
        "safeguard_halvings = 4",
        "speed_step_kmh = 1.25",
        "schedule_by = \"averaged-speed\"",
        "maps_csv = \"\"",
        "feedback_gain_nm_per_n = 0.5",
        "# feedback_phase_deg = <number>",
        "phase_interpolation = true",
        "second_feedback_gain_nm_per_n = 0",
    ] {
        assert!(text.contains(k), "{k}: {text}");
    }
}

#[test]
fn every_controller_name_parses() {
    for c in ControllerKind::ALL {
        let s = with(&[("control.controller", c.name())]).unwrap();
        assert_eq!(s.control.controller, c);
    }
}

/// The messages quoted in `docs/scenario.md` (table of bad inputs), exactly.
#[test]
fn documented_messages_are_exact() {
    let table: &[(&[(&str, &str)], &str)] = &[
        (
            &[("catenary.spams", "3")],
            "invalid scenario: `catenary.spams`: unknown key, expected one of `preset`, `spans`, \
             `span_m`, `rho_a_kg_per_m`, `ei_n_m2`, `k_eq_n_per_m`, `m_eq_kg`, `joint_mass_kg`, \
             `joint_spacing_m`, `joint_offset_m`, `rayleigh_alpha_per_s`, `rayleigh_beta_s`, \
             `irregularity`, `line_file`, `section_spans`, `sections_behind`, `sections_ahead` \
             (from `--set catenary.spams=3`)",
        ),
        (
            &[("catenary.spans", "abc")],
            "invalid scenario: `catenary.spans`: invalid type: string \"abc\", expected an \
             integer >= 0 (from `--set catenary.spans=abc`)",
        ),
        (
            &[("catenary.spans", "1")],
            "scenario field `catenary.spans` = 1 is out of range: must be an integer in 2..=10000",
        ),
        (
            &[("control.repetitive.learning_gain", "0")],
            "scenario field `control.repetitive.learning_gain` = 0 is out of range: must be in \
             (0, 2]",
        ),
        (
            &[("pantograph.masses_kg", "[7.5, 0, 4]")],
            "scenario field `pantograph.masses_kg[1]` = 0 is out of range: must be in [0.01, 10000] kg",
        ),
        (
            &[("solver.dt_s", "3e-4")],
            "scenario field `solver.dt_s` = 0.0003 is out of range: must be <= \
             control.sample_time_ms = 1 ms and divide it (Ts/dt = 3.3333333333333335 is not an \
             integer >= 1)",
        ),
        (
            &[("solver.modes", "10")],
            "scenario field `solver.modes` = 10 is out of range: too few modes for the span \
             count: solver.modes = 10 but catenary.spans = 72 needs at least 72 (one per span)",
        ),
        (
            &[("solver.modes", "1441")],
            "scenario field `solver.modes` = 1441 is out of range: must be at most 2 × \
             solver.elements_per_span × catenary.spans = 1440 (the beam mesh's degrees of \
             freedom without joint nodes); raise solver.elements_per_span",
        ),
        (
            &[("train.start_m", "612")],
            "scenario field `train.start_m` = 612 is out of range: must be in [0, 612) m, the \
             line length catenary.spans × span",
        ),
        (
            &[
                ("stats.skip_start_spans", "36"),
                ("stats.skip_end_spans", "36"),
            ],
            "scenario field `stats.skip_start_spans` = 36 is out of range: the statistics window \
             leaves nothing: stats.skip_start_spans + stats.skip_end_spans = 72 must be < \
             catenary.spans = 72",
        ),
        (
            &[("train.start_m", "544")],
            "scenario field `train.start_m` = 544 is out of range: the statistics window leaves \
             nothing: it ends at (catenary.spans − stats.skip_end_spans) × span = 544 m, so the \
             start must be before that",
        ),
        (
            &[("stats.cutoff_hz", "1000")],
            "scenario field `stats.cutoff_hz` = 1000 is out of range: must be > 0 and < \
             1/(2 solver.dt_s) = 1000 Hz",
        ),
        (
            &[("pantograph.masses_kg", "[7.5, 5.8]")],
            "scenario field `pantograph.masses_kg` = [7.5, 5.8] is out of range: must have 3 \
             values, one per mass of pantograph.preset = \"dsa250\" (got 2)",
        ),
    ];
    for (sets, expected) in table {
        assert_eq!(err(sets).to_string(), *expected);
    }
    let file = "[train]\nspeed_kmh = 200\n\n[catenary]\nspans = 30\n  spams = 3\n";
    let msg = Scenario::from_toml_str(file).unwrap_err().to_string();
    assert!(
        msg.ends_with("`sections_ahead` at line 6, column 3:\n  6 |   spams = 3"),
        "{msg}"
    );
}

#[test]
fn multibody_keys_reach_the_model_and_are_validated() {
    use pcs_model::pantograph::multibody::MultibodyParams;
    let mb = |sets: &[(&str, &str)]| {
        let mut v = vec![("pantograph.preset", "multibody")];
        v.extend_from_slice(sets);
        Scenario::from_toml_with_overrides(None, &v)
    };
    // Defaults: exactly the model's default design (bit for bit).
    let s = mb(&[]).unwrap();
    let p = pcs_sim::build::multibody_params(&s);
    let d = MultibodyParams::default();
    let aero = pcs_sim::build::aero_force_n(s.train.speed_kmh);
    assert_eq!(
        p,
        MultibodyParams {
            head_force_n: aero,
            static_force_n: s.uplift_n() - aero,
            ..d
        }
    );
    // A key set in the scenario reaches the model, degrees become radians (once, in the model).
    let s = mb(&[
        ("pantograph.multibody.head_mass_kg", "9.5"),
        ("pantograph.multibody.max_lower_arm_angle_deg", "30"),
    ])
    .unwrap();
    let p = pcs_sim::build::multibody_params(&s);
    assert_eq!(p.design.head_mass_kg, 9.5);
    let m = pcs_sim::build::multibody(&s).unwrap();
    assert_eq!(m.angle_range_rad().1, 30f64.to_radians());
    // Ranges and the model's geometry checks, at validation, naming the key.
    let angle = "pantograph.multibody.max_lower_arm_angle_deg";
    for (k, v, key, want) in [
        (
            "pantograph.multibody.head_mass_kg",
            "0",
            "",
            "[0.01, 1000] kg",
        ),
        (
            "pantograph.multibody.lower_arm_com_m",
            "5",
            "",
            "on the body",
        ),
        (angle, "95", "", "90) degrees"),
        (
            "pantograph.multibody.working_height_m",
            "5",
            "",
            "reach of the frame",
        ),
        // A push rod too short to close the loop: the range of the angle is what fails.
        (
            "pantograph.multibody.push_rod_length_m",
            "1.2",
            angle,
            "four-bar closes",
        ),
    ] {
        let e = mb(&[(k, v)]).unwrap_err();
        assert_eq!(e.key(), Some(if key.is_empty() { k } else { key }), "{e}");
        assert!(e.to_string().contains(want), "{e}");
    }
    // Multibody keys on a lumped preset are an error, not silently unused.
    let e =
        Scenario::from_toml_with_overrides(None, &[("pantograph.multibody.head_mass_kg", "9.5")])
            .unwrap_err();
    assert_eq!(e.key(), Some("pantograph.multibody.head_mass_kg"), "{e}");
}

#[test]
fn the_field_table_has_every_key_once_and_only_keys_that_exist() {
    use pcs_sim::scenario::schema::{self, FIELDS};
    // A scenario with every optional key set serializes every key.
    let rows = |t: &str| format!("[{}]", vec![format!("\"{t}\""); 7].join(","));
    let (dkp, dki, dkd) = (
        rows("PB PB PM PM PS ZO ZO"),
        rows("NB NB NM NM NS ZO ZO"),
        rows("PS NS NB NB NB NM PS"),
    );
    let sets: Vec<(&str, &str)> = vec![
        ("catenary.span_m", "8.5"),
        ("catenary.rho_a_kg_per_m", "7.1"),
        ("catenary.ei_n_m2", "2.7e5"),
        ("catenary.k_eq_n_per_m", "6e5"),
        ("catenary.m_eq_kg", "7"),
        ("catenary.joint_mass_kg", "2.84"),
        ("catenary.joint_spacing_m", "12"),
        ("catenary.rayleigh_alpha_per_s", "0.0125"),
        ("catenary.rayleigh_beta_s", "1e-4"),
        ("pantograph.uplift_n", "110"),
        ("pantograph.masses_kg", "[7, 6, 5.5]"),
        ("pantograph.stiffness_n_per_m", "[8000, 6000, 100]"),
        ("pantograph.damping_n_s_per_m", "[1, 2, 3]"),
        ("solver.modes", "300"),
        ("control.derivative_filter_ms", "3"),
        ("control.lever_m", "0.8"),
        ("control.torque_limit_nm", "200"),
        ("control.anti_alias_hz", "100"),
        ("control.delay_start", "zero"),
        ("control.fuzzy.rules", "custom"),
        ("control.fuzzy.query_table_n", "31"),
        ("control.fuzzy.ke", "0.1"),
        ("control.fuzzy.kec", "0.01"),
        ("control.fuzzy.k_dp", "0.3"),
        ("control.fuzzy.k_di", "0.4"),
        ("control.fuzzy.k_dd", "0.0001"),
        ("control.fuzzy.custom_dkp", &dkp),
        ("control.fuzzy.custom_dki", &dki),
        ("control.fuzzy.custom_dkd", &dkd),
        ("control.dmc.model_horizon", "80"),
        ("control.dmc.prediction_horizon", "40"),
        ("control.dmc.control_horizon", "5"),
        ("control.dmc.control_weight", "0.2"),
        ("control.dmc.identification_steps", "500"),
        ("train.end_speed_kmh", "210"),
        ("control.ilc.feedback_phase_deg", "45"),
        ("control.ilc.second_feedback_phase_deg", "90"),
        ("catenary.section_spans", "400"),
        ("catenary.sections_behind", "2"),
        ("catenary.sections_ahead", "3"),
    ];
    let full = Scenario::from_toml_with_overrides(None, &sets).unwrap();
    let mut serialized = BTreeSet::new();
    collect_keys(&toml::Value::try_from(&full).unwrap(), "", &mut serialized);
    // Serialized only when set (a line file is tested in tests/line_file.rs).
    serialized.insert("catenary.line_file".to_string());
    serialized.insert("train.roof.psd_file".to_string());
    serialized.insert("train.roof.series_file".to_string());
    let table: BTreeSet<String> = FIELDS.iter().map(|f| f.key.to_string()).collect();
    assert_eq!(table.len(), FIELDS.len(), "a key is in the table twice");
    assert_eq!(
        serialized, table,
        "the field table and the scenario's keys differ"
    );
    // Every section of the table is a section of the template, and every field's value reads.
    for f in FIELDS {
        assert!(
            schema::SECTIONS.iter().any(|(s, _)| *s == f.section()),
            "{}",
            f.key
        );
        assert!(!f.doc.is_empty(), "{} has no doc", f.key);
        if !f.optional {
            assert_ne!((f.get)(&full), schema::Value::Absent, "{}", f.key);
        }
    }
    // Every choice the table lists is accepted by the parser.
    for f in FIELDS {
        if let schema::Ty::Choice(names) = f.ty {
            for n in names {
                let r = Scenario::from_toml_with_overrides(None, &[(f.key, *n)]);
                if let Err(e) = r {
                    assert!(!e.to_string().contains("unknown variant"), "{}: {e}", f.key);
                }
            }
        }
    }
}

/// Checks that the text between `start` and `end` in `docs/NAME` is `generated` (or, with
/// `PCSIM_UPDATE_DOCS` set, rewrites it).
fn doc_holds_generated(name: &str, start: &str, end: &str, generated: &str, test: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let a = text
        .find(start)
        .unwrap_or_else(|| panic!("docs/{name} has {start}"))
        + start.len();
    let b = text
        .find(end)
        .unwrap_or_else(|| panic!("docs/{name} has {end}"));
    if std::env::var_os("PCSIM_UPDATE_DOCS").is_some() {
        let new = format!("{}{generated}{}", &text[..a], &text[b..]);
        std::fs::write(&path, new).unwrap();
        return;
    }
    assert!(
        text[a..b] == *generated,
        "docs/{name} is stale: run `PCSIM_UPDATE_DOCS=1 cargo test --release -p pcs-sim \
         --test scenario {test}` and commit it"
    );
}

#[test]
fn docs_scenario_md_holds_the_generated_key_reference() {
    doc_holds_generated(
        "scenario.md",
        "<!-- keys:start -->\n",
        "<!-- keys:end -->",
        &pcs_sim::scenario::schema::markdown(),
        "docs_scenario_md",
    );
}

/// `docs/pantographs.md` lists the controllers several pantographs can each have, generated
/// from the controller table (those that need nothing).
#[test]
fn docs_pantographs_md_lists_the_per_pantograph_controllers() {
    let names: Vec<String> = pcs_sim::scenario::PER_PANTOGRAPH_CONTROLLERS
        .iter()
        .map(|k| format!("`\"{}\"`", k.name()))
        .collect();
    doc_holds_generated(
        "pantographs.md",
        "<!-- per-pantograph:start -->",
        "<!-- per-pantograph:end -->",
        &names.join(", "),
        "docs_pantographs_md",
    );
}

#[test]
fn lead_lag_keys_are_checked_and_build_the_compensator() {
    let msg = field_err(
        &[
            ("control.controller", "\"lead-lag\""),
            ("control.sample_time_ms", "2"),
            ("control.lead_lag.design_freq_hz", "250"),
        ],
        "control.lead_lag.design_freq_hz",
    );
    assert!(msg.contains("Nyquist frequency 1/(2 Ts) = 250 Hz"), "{msg}");
    field_err(
        &[("control.lead_lag.phase_deg", "90")],
        "control.lead_lag.phase_deg",
    );
    field_err(&[("control.lead_lag.gain", "-1")], "control.lead_lag.gain");
    // The scenario's compensator is the controller crate's, with the scenario's sample time,
    // torque limit and gain scale: the same outputs sample for sample.
    let s = with(&[
        ("control.controller", "\"lead-lag\""),
        ("control.lead_lag.gain", "1.5"),
        ("control.lead_lag.phase_deg", "-20"),
        ("control.torque_limit_nm", "4"),
        ("control.gain_scale", "0.5"),
    ])
    .unwrap();
    let mut built = pcs_sim::build::controller(&s, None).unwrap();
    let mut direct =
        pcs_control::lead_lag::LeadLag::try_new(pcs_control::lead_lag::LeadLagParams {
            gain: 1.5,
            design_freq_hz: s.control.lead_lag.design_freq_hz,
            phase_deg: -20.0,
            sample_time_s: 1e-3,
            output_limit_nm: Some(4.0),
            gain_scale: 0.5,
        })
        .unwrap();
    use pcs_control::{ControlInput, Controller};
    for k in 0..50 {
        let i = ControlInput {
            error_n: (k as f64 * 0.3).sin() * 20.0,
            ..Default::default()
        };
        assert_eq!(built.step(&i).to_bits(), direct.step(&i).to_bits());
    }
}

/// The roof motion's keys: its band must be a band resolved by the time step, and it drives a
/// lumped pantograph only; each refusal names the key, the value and what is valid. A valid
/// roof motion changes the run, and the defaults leave the roof still.
#[test]
fn roof_motion_is_checked_and_drives_a_lumped_pantograph() {
    let lumped = ("pantograph.preset", "dsa250");
    let on = ("train.roof.rms_mm", "0.1");
    let m = field_err(
        &[lumped, on, ("train.roof.f_max_hz", "0.4")],
        "train.roof.f_max_hz",
    );
    assert!(
        m.contains("0.4") && m.contains("above train.roof.f_min_hz"),
        "{m}"
    );
    let m = field_err(
        &[lumped, on, ("train.roof.f_max_hz", "150")],
        "train.roof.f_max_hz",
    );
    assert!(m.contains("150") && m.contains("at most 100 Hz"), "{m}");
    let m = field_err(
        &[("pantograph.preset", "multibody"), on],
        "train.roof.rms_mm",
    );
    assert!(m.contains("0.1") && m.contains("lumped"), "{m}");
    let m = field_err(&[lumped, ("train.roof.rms_mm", "-1")], "train.roof.rms_mm");
    assert!(m.contains("-1"), "{m}");
    // A trailing pantograph is refused with the multibody preset while the roof moves.
    let two = (
        "train.pantographs",
        "[{offset_m = 0.0}, {offset_m = 31.0, preset = \"multibody\"}]",
    );
    let m = field_err(&[lumped, on, two], "train.pantographs[1].preset");
    assert!(
        m.contains("multibody") && m.contains("train.roof.rms_mm"),
        "{m}"
    );
    with(&[lumped, two]).unwrap();
    // Off (the default) with any band: accepted, and the multibody preset too.
    with(&[
        ("pantograph.preset", "multibody"),
        ("train.roof.f_max_hz", "0.1"),
    ])
    .unwrap();
    assert_eq!(with(&[]).unwrap().train.roof.rms_mm, 0.0);
    with(&[lumped, on]).unwrap();
}
