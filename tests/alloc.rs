//! No allocation inside a step (issue 8, part 3): once the buffers have grown, a step of the
//! physics pipeline allocates nothing, whatever the particle count and the number of steps.
//!
//! A counting `#[global_allocator]` wraps the system allocator and counts every allocation
//! (alloc, alloc_zeroed, realloc) on every thread while counting is switched on. The scenes
//! are stepped inside a local rayon pool's `install`, as a front end that owns its pool does:
//! there the step's loops are pushed onto the worker's own deque, whose buffer keeps its
//! capacity, and rayon allocates nothing. A front end that steps from its own thread (the
//! CLI, the FMU, the ROS 2 node) has the whole step queued to the global pool by
//! `Simulation::step_towards`, through rayon's global injector queue, a crossbeam `Injector`
//! that allocates a new block of 63 job slots every 63 injections: one block per 63 steps,
//! which the last test checks (before the step was moved into the pool each of its hundred or
//! more loops was queued on its own: 23 allocations in 9 steps of the coarse flume).
//!
//! What still allocates, on purpose, and is asserted exactly here: a step's `StepReport`
//! carries the readings of the scene's sensors in a `Vec` the caller takes (one allocation a
//! step when the scene has sensors, none without). The direct LU fallback (faer's sparse LU,
//! taken only when BiCGSTAB fails) allocates its factorisation; it does not run in these
//! scenes, which the test checks.

use isph_r::Simulation;
use isph_r::case;
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static COUNT: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            COUNT.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The count is process-wide and the harness runs tests on threads, so each test holds this
/// for its whole body (building a scene allocates too).
fn turn() -> std::sync::MutexGuard<'static, ()> {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// Allocations over `steps` steps after `warm` warm-up steps, on a 2-thread pool; with
/// `moving`, every counted step must have iterated in the pressure solve (the BiCGSTAB loop
/// ran).
fn allocations(scene: case::Scene, warm: usize, steps: usize, moving: bool) -> usize {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| count_steps(scene, warm, steps, moving))
}

/// [`allocations`] on the calling thread, whatever pool (if any) it belongs to.
fn count_steps(scene: case::Scene, warm: usize, steps: usize, moving: bool) -> usize {
    let mut sim = Simulation::new(scene);
    for _ in 0..warm {
        sim.step_towards(f64::INFINITY).unwrap();
    }
    let mut reports = Vec::with_capacity(steps);
    COUNT.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..steps {
        reports.push(sim.step_towards(f64::INFINITY).unwrap());
    }
    COUNTING.store(false, Ordering::SeqCst);
    assert_eq!(sim.fallback_solves(), 0, "the LU fallback ran");
    assert!(
        !moving || reports.iter().all(|r| r.solver_iterations > 0),
        "a step without a pressure solve: the scene is too quiet to test"
    );
    drop(reports);
    COUNT.load(Ordering::SeqCst)
}

/// The solitary flume with every optional stage on (viscosity, damping, shifting, collision,
/// the piston), at spacing `dx`, with or without its wave gauge.
fn flume(dx: f64, sensors: bool) -> case::Scene {
    let mut set = vec![
        format!("particles.spacing={dx}"),
        "tank.length=2.0".into(),
        "fluid_block.0.x=[0.1, 2.0]".into(),
        "sensor.0.x=1.0".into(),
        r#"effects.viscosity={ kind = "laminar", nu = 1.0e-6 }"#.into(),
        r#"effects.collision={ kind = "ma_zhou_2009", distance = 0.5, restitution = 1.0 }"#.into(),
        r#"effects.damping={ kind = "sponge", x_start = 1.5, x_end = 2.0, strength = 10.0 }"#
            .into(),
    ];
    if !sensors {
        set.push("sensor=[]".into());
    }
    case::load(Path::new("cases/solitary_flume.toml"), &set).unwrap()
}

#[test]
fn a_step_allocates_nothing_at_any_size_or_length() {
    let _turn = turn();
    for dx in [0.025, 0.0125] {
        let scene = flume(dx, false);
        assert!(scene.sensors.is_empty());
        for steps in [3, 9] {
            let n = allocations(scene.clone(), 10, steps, true);
            assert_eq!(n, 0, "{n} allocations in {steps} steps at spacing {dx} m");
        }
    }
}

#[test]
fn with_sensors_only_the_report_allocates() {
    let _turn = turn();
    // the flume's wave gauge, and the hydrostatic tank's pressure probe (the tank is at rest:
    // its solves converge on the warm start without iterating)
    let flume = flume(0.025, true);
    let tank = case::load(
        Path::new("cases/hydrostatic.toml"),
        &["particles.spacing=0.02".into(), "time.dt_max=1e-3".into()],
    )
    .unwrap();
    for (scene, moving) in [(flume, true), (tank, false)] {
        assert_eq!(scene.sensors.len(), 1);
        for steps in [3, 9] {
            let n = allocations(scene.clone(), 10, steps, moving);
            assert_eq!(
                n, steps,
                "{n} allocations in {steps} steps of '{}': one a step (the report's readings) expected",
                scene.name
            );
        }
    }
}

/// The AMG preconditioner (not the default) keeps its hierarchy's buffers from step to step:
/// once they have grown, its steps allocate nothing either.
#[test]
fn an_amg_step_allocates_nothing() {
    let _turn = turn();
    let mut scene = flume(0.025, false);
    let case::LinearSolverChoice::Bicgstab { preconditioner, .. } = &mut scene.solver else {
        panic!("the flume solves by BiCGSTAB");
    };
    *preconditioner = case::Preconditioner::Amg;
    for steps in [3, 9] {
        let n = allocations(scene.clone(), 10, steps, true);
        assert_eq!(n, 0, "{n} allocations in {steps} AMG steps");
    }
}

/// Stepped from a thread outside any rayon pool, as the CLI, the FMU and the ROS 2 node step
/// it: `Simulation::step_towards` moves the whole step onto a thread of the global pool, so
/// only the step itself goes through the global injector queue (a new block of 63 slots every
/// 63 steps), not each of its parallel loops (23 allocations in 9 steps, measured before:
/// every loop was queued on its own and the caller slept and woke for it, which made the
/// 1 570-particle dam break 1.55× slower, `benches/results/step_outside_pool.md`).
#[test]
fn a_step_driven_from_outside_the_pool_queues_only_itself() {
    let _turn = turn();
    assert!(
        rayon::current_thread_index().is_none(),
        "the test thread is in a pool"
    );
    let scene = flume(0.025, false);
    for steps in [9, 30] {
        let n = count_steps(scene.clone(), 10, steps, true);
        let blocks = steps.div_ceil(63);
        assert!(
            n <= blocks,
            "{n} allocations in {steps} steps stepped from outside the pool (at most {blocks}: the global queue's blocks for the steps themselves)"
        );
    }
}
