//! A co-simulation step and the getters a master calls every step allocate nothing (the hot
//! loop rule), with delays on and the window statistics running.

use pcsim_fmu::instance::{Instance, Outcome};
use pcsim_fmu::model::vr;

mod common;

/// The allocation counter of the controllers' step tests.
#[path = "../../pcs-control/tests/common/mod.rs"]
mod counting;

#[test]
fn stepping_and_reading_outputs_allocate_nothing() {
    let dir = common::resources(
        "steps",
        &[
            ("catenary.spans", "12"),
            ("train.start_m", "17"),
            ("stats.skip_start_spans", "1"),
            ("stats.skip_end_spans", "1"),
            ("control.sensor_noise_n", "1"),
            ("control.actuator_time_constant_ms", "3"),
        ],
    );
    let mut i = Instance::new("a", Some(dir)).unwrap();
    i.enter_initialization();
    i.set_real(vr::SENSOR_DELAY_MS, 4.0).unwrap();
    i.set_real(vr::ACTUATOR_DELAY_MS, 3.0).unwrap();
    assert_eq!(i.exit_initialization(), Outcome::Ok);
    let ts = i.get_real(vr::SAMPLE_TIME_S).unwrap();
    let before = counting::allocations();
    let mut sum = 0.0;
    for _ in 0..1000 {
        let e = i.get_real(vr::FORCE_ERROR_N).unwrap();
        i.set_real(vr::TORQUE_NM, -0.1 * e).unwrap();
        assert!(i.do_step(i.time_s(), ts) == Outcome::Ok);
        sum += i.get_real(vr::WINDOW_STD_N).unwrap() + i.get_real(vr::HEAD_DISPLACEMENT_M).unwrap();
        sum += i.get_boolean(vr::CONTACT_LOSS).unwrap() as u8 as f64;
    }
    let after = counting::allocations();
    assert!(sum.is_finite());
    assert_eq!(after - before, 0, "allocations in 1000 steps");
}
