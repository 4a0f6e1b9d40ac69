//! The integration loop does not allocate: the number of heap allocations of one
//! simulation does not grow with its number of steps, events and output points.
//!
//! Counted with a counting global allocator (this test binary only), per thread: the
//! test harness's own threads allocate at times of their choosing, and a simulation runs
//! on the calling thread. Each count is of one `simulate_prepared` on a prepared case,
//! `record_rows` off (a recorded trajectory allocates one row per output point by design).

use dfl_runtime::case::Case;
use dfl_runtime::integrator::Method;
use dfl_runtime::network_dae::NetworkForm;
use dfl_runtime::plant::{Law, ModelKind};
use dfl_runtime::scenario::{SimSpec, prepare, simulate_prepared};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations made by this thread (const-initialised, no destructor: usable from
    /// inside the allocator).
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn tick() {
    // `try_with`: the slot may be gone while a thread is being torn down.
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        tick();
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was returned by `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        tick();
        // SAFETY: as for `alloc`/`dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations of one simulation of the study fault (op II, lambda 0.005, t1 = 0.64 s)
/// up to `t_end` with `method` on the `network` form, and its step and limiter-switch counts.
fn count(
    law: Law,
    plant: ModelKind,
    method: Method,
    network: NetworkForm,
    t_end: f64,
) -> (usize, usize, usize) {
    let case = Case::default_study();
    let mut fault = case.fault("near-h1-0.66").unwrap().clone();
    fault.t1_s = 0.64;
    let mut spec = SimSpec::new(&case, "II", fault, law, plant);
    spec.t_end = t_end;
    spec.record_rows = false;
    spec.method = method;
    spec.network = network;
    let prep = prepare(&case, &spec).unwrap();
    // Warm-up (lazy statics, first-use buffers).
    simulate_prepared(&prep, &spec).unwrap();
    let before = allocs();
    let r = simulate_prepared(&prep, &spec).unwrap();
    let n = allocs() - before;
    (n, r.stats.steps, r.limiter_switches)
}

#[test]
fn allocations_do_not_grow_with_steps() {
    use NetworkForm::{Reduced, Unreduced};
    for (law, plant, method, network) in [
        (Law::None, ModelKind::OneAxis, Method::Radau5, Reduced),
        (Law::Proposed, ModelKind::OneAxis, Method::Radau5, Reduced),
        (Law::Existing, ModelKind::TwoAxis, Method::Radau5, Reduced),
        (Law::None, ModelKind::OneAxis, Method::Rodas5P, Reduced),
        (Law::Proposed, ModelKind::OneAxis, Method::Rodas5P, Reduced),
        (Law::Existing, ModelKind::TwoAxis, Method::Rodas5P, Reduced),
        // The unreduced form: sparse Jacobian and faer's sparse LU in the step loop.
        (Law::None, ModelKind::OneAxis, Method::Radau5, Unreduced),
        (Law::None, ModelKind::TwoAxis, Method::Radau5, Unreduced),
        (Law::None, ModelKind::OneAxis, Method::Rodas5P, Unreduced),
        (Law::None, ModelKind::TwoAxis, Method::Rodas5P, Unreduced),
        (Law::None, ModelKind::OneAxis, Method::Bdf, Reduced),
        (Law::Proposed, ModelKind::OneAxis, Method::Bdf, Reduced),
        (Law::Existing, ModelKind::TwoAxis, Method::Bdf, Reduced),
        (Law::None, ModelKind::OneAxis, Method::Bdf, Unreduced),
        (Law::None, ModelKind::TwoAxis, Method::Bdf, Unreduced),
        // The laws in the unreduced form (current and bus-voltage rates as unknowns).
        (Law::Proposed, ModelKind::OneAxis, Method::Radau5, Unreduced),
        (Law::Existing, ModelKind::TwoAxis, Method::Radau5, Unreduced),
        (
            Law::Proposed,
            ModelKind::TwoAxis,
            Method::Rodas5P,
            Unreduced,
        ),
        (Law::Proposed, ModelKind::OneAxis, Method::Bdf, Unreduced),
    ] {
        let (a_short, steps_short, sw_short) = count(law, plant, method, network, 1.5);
        let (a_long, steps_long, sw_long) = count(law, plant, method, network, 5.0);
        assert!(
            steps_long > steps_short + 50,
            "{} on {} ({}): the long run should take many more steps ({steps_short} vs {steps_long})",
            law.name(),
            plant.name(),
            method.name()
        );
        assert_eq!(
            a_short,
            a_long,
            "{} on {} ({}, {network:?}): {a_short} allocations in 1.5 s ({steps_short} steps, {sw_short} limiter switches) but {a_long} in 5 s ({steps_long} steps, {sw_long} switches)",
            law.name(),
            plant.name(),
            method.name()
        );
    }
}

/// Allocations of a bus-fault run of the full Kundur system (GENROU, EXDC2 exciters,
/// TGOV1 governors) up to `t_end` in the `network` form, and its step count.
fn count_components(method: Method, network: NetworkForm, t_end: f64) -> (usize, usize) {
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("cases/kundur/kundur_full.toml");
    let case = Case::load(path).unwrap();
    let o = dfl_runtime::study::RunOptions {
        t_end: Some(t_end),
        bus_fault: Some(dfl_runtime::study::BusFaultOptions {
            bus: "7".into(),
            r_f: 0.0,
            x_f: 0.0,
            open: Vec::new(),
        }),
        network,
        ..Default::default()
    };
    let op = case.operating_points[0].name.clone();
    let mut spec = dfl_runtime::study::spec_from(&case, &op, &o, None, 1.0, &|_| "field").unwrap();
    spec.record_rows = false;
    spec.method = method;
    let prep = prepare(&case, &spec).unwrap();
    assert_eq!(prep.unreduced.is_some(), network == NetworkForm::Unreduced);
    simulate_prepared(&prep, &spec).unwrap();
    let before = allocs();
    let r = simulate_prepared(&prep, &spec).unwrap();
    (allocs() - before, r.stats.steps)
}

/// The same with control components, in both network forms: their evaluation (external
/// signals, dense or sparse derivative rows, limits) allocates nothing per step.
#[test]
fn allocations_with_components_do_not_grow_with_steps() {
    for (method, network) in [
        (Method::Radau5, NetworkForm::Reduced),
        (Method::Radau5, NetworkForm::Unreduced),
        (Method::Rodas5P, NetworkForm::Unreduced),
    ] {
        let (a_short, steps_short) = count_components(method, network, 3.0);
        let (a_long, steps_long) = count_components(method, network, 8.0);
        assert!(
            steps_long > steps_short + 20,
            "{} {network:?}: the long run should take more steps ({steps_short} vs {steps_long})",
            method.name()
        );
        assert_eq!(
            a_short,
            a_long,
            "{} {network:?}: {a_short} allocations in 3 s ({steps_short} steps) but {a_long} in 8 s ({steps_long} steps)",
            method.name()
        );
    }
}
