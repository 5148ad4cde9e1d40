//! Issue 2 target: one full first-order sweep of problems/paper.toml over [0.05, 2.0] ≤ 5 ms
//! (issue 16: ≤ 2 ms). Prints the number of branch points and corrector iterations alongside;
//! also the continuation alone (no stability, no events) for the breakdown; first the machine's
//! speed at the time (`machine_reference`, `support/reference.rs`).

use criterion::{criterion_group, criterion_main, Criterion};
use gearopt::config::load_problem;
use gearopt::response::{sweep, trace_branch};
use gearopt::solver::Method;
use std::path::Path;

#[path = "support/reference.rs"]
mod reference;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let base = load_problem(&path, &[]).expect("paper.toml");
    let mut group = c.benchmark_group("sweep_paper_df");
    for method in [Method::Newton, Method::Broyden] {
        let mut p = base.clone();
        p.sweep.solver.method = method;
        let r = sweep(&p.model, &p.sweep).expect("sweep");
        eprintln!(
            "{}: {} points, {} accepted / {} rejected steps, {} corrector iterations, {} evaluations",
            method.name(),
            r.stats.points,
            r.stats.steps,
            r.stats.rejected_steps,
            r.stats.corrector_iterations,
            r.stats.evaluations
        );
        group.bench_function(method.name(), |b| {
            b.iter(|| sweep(&p.model, &p.sweep).unwrap())
        });
    }
    // The same branch traced without stability or events: what the stability costs beside it.
    group.bench_function("continuation_only", |b| {
        b.iter(|| trace_branch(&base.model, &base.sweep).unwrap())
    });
    group.finish();
}

criterion_group!(benches, reference::machine_reference, bench);
criterion_main!(benches);
