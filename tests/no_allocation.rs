//! The per-period and per-step loops allocate nothing: a counting global
//! allocator shows that designing a schedule, alone or eight in lanes,
//! allocates nothing and that a simulation's allocations (its result
//! vectors) do not grow with the number of control periods.
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use armsweep_core::{design, design_batch, DesignBatchWorkspace, DesignWorkspace, Schedule};
use armsweep_core::{simulate, Workspace};

struct Counting;

thread_local! {
    /// Allocations by this thread (tests run on threads of their own, and
    /// the harness allocates on its own while they run).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

fn counted() {
    // `try_with`: nothing to count while the thread is being torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        counted();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        counted();
        System.realloc(ptr, layout, size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The shipped Panda (7 joints, URDF).
const PANDA: &str = concat!(
    "robot=",
    env!("CARGO_MANIFEST_DIR"),
    "/robots/panda/panda.urdf"
);

/// (allocations while designing, allocations while simulating).
fn count(sets: &[&str]) -> (usize, usize) {
    let case = common::case(sets);
    let n = case.dof();
    let mut schedule = Schedule::for_case(&case);
    let mut dws = DesignWorkspace::new(n);
    let mut ws = Workspace::new(n);
    let before = allocations();
    design(&case, &mut dws, &mut schedule).unwrap();
    let designed = allocations();
    let outcome = simulate(&case, &schedule, &mut ws, None);
    let simulated = allocations();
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
    // The counter sees this thread's allocations.
    let before = allocations();
    let probe = std::hint::black_box(vec![1u8; 10]);
    assert_eq!(allocations(), before + 1, "{probe:?}");
    for extra in [
        &[][..],
        &["actuator=ideal"],
        &["plant.inductance=true"],
        &["control.delay=0"],
        &["control.prediction=false"],
        &["robot=puma560", "trajectory.velocity_amplitude=1"],
        // 7 joints: the fused spatial kernel at 7, and faer's exponential.
        &[PANDA],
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
        // The outcome list and its vectors: the peak command, three
        // currents (rms, peak, final), three bandwidths and, for an arm
        // with joint limits (the Panda), two limit ratios.
        assert!(
            s_long <= 10,
            "{extra:?}: {s_long} allocations for the result vectors"
        );
    }
}

#[test]
fn designs_in_lanes_do_not_allocate() {
    for robot in ["planar2r", "planar3r", "puma560", &PANDA["robot=".len()..]] {
        let cases: Vec<_> = (0..8)
            .map(|i| {
                common::case(&[
                    format!("robot={robot}"),
                    format!("motor.gear_ratio={}", 20 + 10 * i),
                    format!("control.period={}", [0.05, 0.02][i % 2]),
                    format!("duration={}", 30.0 * [0.05, 0.02][i % 2]),
                ])
            })
            .collect();
        let refs: Vec<_> = cases.iter().collect();
        let mut out: Vec<Schedule> = cases.iter().map(Schedule::for_case).collect();
        let mut errors = vec![None; 8];
        let mut ws = DesignBatchWorkspace::new(cases[0].dof());
        let before = allocations();
        design_batch(&refs, &mut ws, &mut out, &mut errors);
        let after = allocations();
        assert!(errors.iter().all(Option::is_none), "{robot}: {errors:?}");
        assert_eq!(after - before, 0, "{robot}: designing in lanes allocated");
    }
}
