//! Nothing in the per-sample path allocates: the session's `observe` and `step`, a controller's
//! step and the run's recorder (its buffers are sized for the whole line up front), on a line
//! of anchor sections the hand-over from one window of sections to the next, and with two
//! pantographs the coupled contact solve and the trailing pantograph's loop, and on a line with
//! an overlap span the steps on its two rails, with one pantograph and with two (whose contact
//! points change in number as each enters and leaves the span). Counted
//! with a global allocator of this test binary, so this file holds this one test only. Only the
//! test's own thread is counted: the worker threads of the rayon pool, started lazily by the
//! catenary's build, may still be setting themselves up (two allocations of 2 304 bytes each,
//! seen in about one run in ten on a loaded machine) while the loop runs; that is not the loop.

use pcs_sim::build;
use pcs_sim::run::{self, Recording, RunRecorder};
use pcs_sim::session::{Observer, Session};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;
use common::twelve_spans;

struct Counting;

thread_local! {
    /// Whether this thread's allocations are counted (const-initialised: no allocation).
    static COUNT: Cell<bool> = const { Cell::new(false) };
}
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNT.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNT.with(Cell::get) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static A: Counting = Counting;

#[test]
fn stepping_a_session_never_allocates() {
    // The counter counts (the test can fail).
    COUNT.with(|c| c.set(true));
    let b = std::hint::black_box(Box::new(1u64));
    COUNT.with(|c| c.set(false));
    drop(b);
    assert_eq!(ALLOCS.load(Ordering::Relaxed), 1);
    let sectioned = [
        ("catenary.spans", "48"),
        ("catenary.section_spans", "6"),
        ("catenary.sections_behind", "1"),
        ("catenary.sections_ahead", "1"),
        ("stats.skip_start_spans", "4"),
        ("stats.skip_end_spans", "4"),
    ];
    let two = [
        ("catenary.spans", "24"),
        (
            "train.pantographs",
            "[{offset_m = 0.0}, {offset_m = 12.0, controller = \"pid\"}]",
        ),
    ];
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/examples/lines/overlap.toml"
    );
    let overlap = [
        ("catenary.line_file", example),
        ("catenary.spans", "40"),
        ("train.speed_kmh", "100"),
    ];
    let overlap_two = [
        ("catenary.line_file", example),
        ("catenary.spans", "40"),
        ("train.speed_kmh", "100"),
        ("train.start_m", "34"),
        ("stats.skip_end_spans", "4"),
        (
            "train.pantographs",
            "[{offset_m = 0.0}, {offset_m = 31.0, controller = \"pid\"}]",
        ),
    ];
    type Case<'a> = (&'a str, Recording, &'a [(&'a str, &'a str)]);
    let cases: [Case; 6] = [
        ("pid", Recording::Minimal, &[]),
        ("improved-fuzzy-pid", Recording::Full, &[]),
        ("pid", Recording::Minimal, &sectioned),
        ("pid", Recording::Full, &two),
        ("pid", Recording::Full, &overlap),
        ("pid", Recording::Full, &overlap_two),
    ];
    for (controller, recording, line) in cases {
        let mut sets = vec![
            ("control.controller", controller),
            ("control.gain_scale", "0.2"),
            ("control.sensor_delay_ms", "5"),
            ("control.actuator_delay_ms", "5"),
            ("control.sensor_noise_n", "1"),
            ("control.anti_alias_hz", "150"),
            ("control.actuator_time_constant_ms", "2"),
            ("control.torque_limit_nm", "100"),
        ];
        sets.extend_from_slice(line);
        let s = twelve_spans(&sets);
        let plant = build::plant(&s, build::catenary(&s).unwrap()).unwrap();
        let mut session = Session::new(&plant, run::loop_config(&s)).unwrap();
        let mut c = build::controller(&s, None).unwrap();
        let mut behind = build::trailing_controllers(&s).unwrap();
        let mut us = vec![0.0; behind.len()];
        let mut rec = RunRecorder::new(&s, &session, c.as_ref(), recording);
        ALLOCS.store(0, Ordering::Relaxed);
        COUNT.with(|c| c.set(true));
        while !session.done() {
            let input = session.observe();
            let u = c.step(&input);
            rec.sample(&input, u, c.as_ref());
            for (i, t) in behind.iter_mut().enumerate() {
                us[i] = t.step(&session.observe_trailing(i));
            }
            session.step_all(u, &us, &mut rec).unwrap();
        }
        COUNT.with(|c| c.set(false));
        assert_eq!(
            ALLOCS.load(Ordering::Relaxed),
            0,
            "{controller}, {} spans, {} pantographs: allocations in the loop",
            s.catenary.spans,
            s.pantograph_count()
        );
        let out = rec.finish(&s, &session, 0.0).unwrap();
        assert_eq!(out.steps, session.end_step());
    }
}
