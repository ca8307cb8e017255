//! The held-out study of the trip-learning controller with the settings you give, for comparing
//! approaches (docs/beyond.md, "Approaches compared"): learns once on the nominal line (the
//! multibody pantograph, 20 ms sensor + 20 ms actuator delay, 200 N m torque limit, sensor noise
//! 0.5 N), then runs every held-out condition with the learned maps and prints one line per
//! condition and a summary line.
//!
//! ```sh
//! cargo run --release -p pcs-sim --example heldout_study -- [relearn] [validation] [lineprofile] [KEY=VALUE]...
//! ```
//!
//! `KEY=VALUE`: any scenario key (e.g. `control.ilc.speed_step_kmh=0` for one map learned at the
//! nominal speed, `control.ilc.feedback_gain_nm_per_n=0` without the feedback part,
//! `control.ilc.online_correction=true`); `relearn`: add the figure re-learned on each condition;
//! `validation`: the validation conditions (the ones the defaults were chosen on) instead of the
//! reported ones; `lineprofile`: learn the line profile instead of the speed bands.
use pcs_sim::heldout;

mod support;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut sets = support::nominal_sets();
    let mut relearn = false;
    let mut validation = false;
    let mut lineprofile = false;
    for a in &args {
        if a == "relearn" {
            relearn = true;
            continue;
        }
        if a == "validation" {
            validation = true;
            continue;
        }
        if a == "lineprofile" {
            lineprofile = true;
            continue;
        }
        let (k, v) = support::key_value(a, "relearn, validation, lineprofile or KEY=VALUE");
        sets.push((k.into(), v.into()));
    }
    let support::Nominal {
        base,
        cat,
        settings,
        ..
    } = support::nominal(&sets)?;
    let conds = if validation {
        heldout::validation_conditions(&base)
    } else {
        heldout::conditions(&base, 3)
    };
    let t = std::time::Instant::now();
    let st = if lineprofile {
        let freqs: Vec<f64> = (1..=100).map(|i| i as f64 * 0.25).collect();
        let h = pcs_sim::tuning::irregularity_response(&base, cat.clone(), &freqs, 1e-4)?;
        for p in h.iter().step_by(4) {
            eprintln!(
                "H {:.2} Hz {:.0} N/m {:.1}°",
                p.freq_hz, p.gain_n_per_nm, p.phase_deg
            );
        }
        let range = heldout::speed_range(&base, &conds)?;
        let (l, _prof) = pcs_sim::learn::learn_line_profile(
            &base,
            cat.clone(),
            &settings,
            &h,
            base.mean_speed_kmh(),
            range,
            base.control.ilc.speed_step_kmh,
        )?;
        heldout::run_heldout_with(&base, cat, std::sync::Arc::new(l), &conds, None)?
    } else {
        heldout::run_heldout(&base, cat, &settings, &conds, relearn)?
    };
    eprintln!(
        "study {:.1} s, {} learning trips",
        t.elapsed().as_secs_f64(),
        st.learned.trips.len()
    );
    let mut worst = 0.0f64;
    for b in 0..st.learned.maps.speeds_kmh().len() {
        if let Some((w, l)) = st.learned.worst_against_no_control(b) {
            worst = worst.max(w);
            if l {
                println!("band {b} lost contact more");
            }
        }
    }
    let fb = st.learned.guard_fall_backs();
    println!("worst learning trip / no control: {worst:.3}; guard fell back on {fb} trips");
    let worst = st
        .rows
        .iter()
        .map(|r| r.change_pct)
        .fold(f64::NEG_INFINITY, f64::max);
    let mean = st.rows.iter().map(|r| r.change_pct).sum::<f64>() / st.rows.len() as f64;
    let met = st.rows.iter().filter(|r| r.meets_goal()).count();
    println!(
        "SUMMARY {args:?}: worst {worst:+.1}% mean {mean:+.1}% met {met}/{}",
        st.rows.len()
    );
    for r in &st.rows {
        println!(
            "{:70} none {:7.3} ctl {:7.3} ({:+6.1}%) loss {:.2} {} relearned {:7.3} ({:+6.1}%) {}",
            r.condition.name,
            r.sigma_none_n,
            r.sigma_n,
            r.change_pct,
            r.contact_loss_pct,
            r.verdict,
            r.sigma_relearned_n,
            r.relearned_change_pct,
            if r.meets_goal() { "MET" } else { "missed" }
        );
    }
    Ok(())
}
