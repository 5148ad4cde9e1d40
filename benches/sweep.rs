//! Issue 2 target: one full first-order sweep of problems/paper.toml over [0.05, 2.0] ≤ 5 ms.
//! Prints the number of branch points and corrector iterations alongside; first the machine's
//! speed at the time (`machine_reference`, `support/reference.rs`).

use criterion::{criterion_group, criterion_main, Criterion};
use gearopt::config::load_problem;
use gearopt::response::sweep;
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
    group.finish();
}

criterion_group!(benches, reference::machine_reference, bench);
criterion_main!(benches);
