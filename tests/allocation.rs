//! Issue 16: no allocation in the per-point hot loops of the continuation, the condensation,
//! the forcing and the stability. A counting allocator around whole sweeps: what a branch
//! point allocates is its own storage (the point and its exponents; the continued roots and
//! their null vectors, in buffers handed on from a track no event needs), a constant per point,
//! while the work per point is tens of Newton iterations (corrector, continued exponents) and
//! harmonic evaluations — an allocation in any of those loops would multiply the count. This
//! file holds one test, so that no other test allocates while it counts.

mod common;
use gearopt::hbm::Form;
use gearopt::response::{sweep, SweepConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts the calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// Allocations per branch point of one sweep (after a first run, which sizes the threads'
/// reusable buffers), with the corrector and evaluation counts per point for the message.
fn per_point(model: &gearopt::model::Model, cfg: &SweepConfig) -> (f64, f64, f64) {
    sweep(model, cfg).expect("sweep");
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let r = sweep(model, cfg).expect("sweep");
    let n = ALLOCATIONS.load(Ordering::Relaxed) - before;
    let pts = r.stats.points as f64;
    (
        n as f64 / pts,
        r.stats.corrector_iterations as f64 / pts,
        r.stats.evaluations as f64 / pts,
    )
}

#[test]
fn allocations_per_branch_point_are_a_small_constant() {
    let p = common::paper();
    // The paper's sweep (first order and AFT H = 5) and a row of the b-plane map (first
    // order, the map's coarser steps), each with stability at every point. Measured on
    // 2026-12-24 (third sitting): 11.2, 18.0 and 7.5 per point (the bounds leave ≈ 8 % for
    // the threads' buffers, which depend on the scheduling), after a run's points stopped
    // being copies of the branch's, the step's guesses, the band-edge lists and T for a start
    // vector moved to per-thread buffers (its two solves done in place), and a track no event
    // is located from gives its roots and null vectors to the next step (before, the same
    // day: 17.1, 24.2 and 13.6, after the continuation stopped copying the point it steps
    // from; 19.0, 26.2 and 15.5 after the structure's decoupled exponents were shared and a
    // point's stability moved from its track instead of copied; 2026-12-23: 22.2, 30.1 and
    // 18.6; 2026-12-20: 23.0, 31.3 and 22.4); before the null vectors shared one buffer per
    // point, a row took 30.
    let mut aft = p.sweep.clone();
    aft.form = Form::Aft {
        harmonics: 5,
        samples: Form::default_samples(5),
    };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_b.toml");
    let b = gearopt::config::load_problem(&path, &[]).expect("plane_b.toml");
    let row = b.map.as_ref().expect("map plane").row_sweep();
    let cases = [
        ("paper, first order", &p.model, p.sweep.clone(), 12.1),
        ("paper, AFT H = 5", &p.model, aft, 19.4),
        ("b-plane map row at b = 1", &b.model, row, 8.1),
    ];
    for (name, model, cfg, bound) in cases {
        let (allocs, corrector, evaluations) = per_point(model, &cfg);
        eprintln!("{name}: {allocs:.1} allocations, {corrector:.1} corrector iterations, {evaluations:.1} evaluations per point");
        assert!(
            allocs <= bound,
            "{name}: {allocs:.1} allocations per branch point (bound {bound}); \
             {corrector:.1} corrector iterations and {evaluations:.1} evaluations per point"
        );
    }
}
