//! The per-period and per-step loops allocate nothing: a counting global
//! allocator shows that designing a schedule allocates nothing (after faer's
//! one-time per-thread set-up) and that
//! a simulation's allocations (its result vectors) do not grow with the
//! number of control periods.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use armsweep_core::{design, DesignWorkspace, Schedule};
use armsweep_core::{simulate, Workspace};
use armsweep_study::params::{parse_assignment, resolve, Settings};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        System.realloc(ptr, layout, size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// (allocations while designing, allocations while simulating).
fn count(sets: &[&str]) -> (usize, usize) {
    let mut settings = Settings::new();
    for s in sets {
        let (spec, v) = parse_assignment(s).unwrap();
        settings.insert(spec.name, v);
    }
    let case = resolve(&settings).unwrap().case;
    let n = case.dof();
    let mut schedule = Schedule::for_case(&case);
    let mut dws = DesignWorkspace::new(n);
    let mut ws = Workspace::new(n);
    // Warm-up: faer's matrix kernels set up a per-thread buffer once, on first use.
    design(&case, &mut dws, &mut schedule).unwrap();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    design(&case, &mut dws, &mut schedule).unwrap();
    let designed = ALLOCATIONS.load(Ordering::Relaxed);
    let outcome = simulate(&case, &schedule, &mut ws, None);
    let simulated = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(
        outcome.status,
        armsweep_core::Status::Ok,
        "{}",
        outcome.message
    );
    (designed - before, simulated - designed)
}

#[test]
fn loops_do_not_allocate() {
    for extra in [
        &[][..],
        &["actuator=ideal"],
        &["plant.inductance=true"],
        &["control.delay=0"],
        &["control.prediction=false"],
        &["robot=puma560", "trajectory.velocity_amplitude=1"],
        &[
            "robot=planar3r",
            "trajectory.kind=tip",
            "trajectory.move_time=0.4",
        ],
        &[
            "robot=planar2r",
            "trajectory.kind=tip",
            "trajectory.move_time=0.4",
        ],
        &["trajectory.kind=joint", "trajectory.move_time=0.4"],
    ] {
        let short: Vec<&str> = extra.iter().copied().chain(["duration=0.5"]).collect();
        let long: Vec<&str> = extra.iter().copied().chain(["duration=3"]).collect();
        let (d_short, s_short) = count(&short);
        let (d_long, s_long) = count(&long);
        assert_eq!(d_short, 0, "{extra:?}: design allocated");
        assert_eq!(d_long, 0, "{extra:?}: design allocated");
        assert_eq!(
            s_short, s_long,
            "{extra:?}: simulation allocations grow with the periods ({s_short} vs {s_long})"
        );
        assert!(
            s_long <= 8,
            "{extra:?}: {s_long} allocations for the result vectors"
        );
    }
}
