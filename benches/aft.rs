//! Issue 4 target: full multi-harmonic (AFT) sweep of problems/paper.toml with H = 9 ≤ 50 ms.
//! Also H = 1, 5, 15, the dense Hill computation at every point (`stability.track = false`) and
//! the continuation alone (no stability) for the breakdown; first the machine's speed at the
//! time (`machine_reference`, `support/reference.rs`).

use criterion::{criterion_group, criterion_main, Criterion};
use gearopt::config::load_problem;
use gearopt::hbm::Form;
use gearopt::response::{sweep, trace_branch};
use std::path::Path;
use std::time::Duration;

#[path = "support/reference.rs"]
mod reference;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let base = load_problem(&path, &[]).expect("paper.toml");
    let mut group = c.benchmark_group("sweep_paper_aft");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(10));
    for h in [1usize, 5, 9, 15] {
        let mut p = base.clone();
        p.sweep.form = Form::Aft {
            harmonics: h,
            samples: Form::default_samples(h),
        };
        let r = sweep(&p.model, &p.sweep).expect("sweep");
        eprintln!(
            "H = {h}: {} points, {} steps ({} rejected), {} corrector iterations, \
             exponents continued at {} points",
            r.stats.points,
            r.stats.steps,
            r.stats.rejected_steps,
            r.stats.corrector_iterations,
            r.stats.hill_continued
        );
        group.bench_function(format!("H{h}_full"), |b| {
            b.iter(|| sweep(&p.model, &p.sweep).unwrap())
        });
        // The dense Hill computation at every point (no continued exponents), for the ratio.
        let mut d = p.clone();
        d.sweep.stability.track = false;
        group.bench_function(format!("H{h}_full_dense_hill"), |b| {
            b.iter(|| sweep(&d.model, &d.sweep).unwrap())
        });
        if h == 9 {
            let mut q = p.clone();
            q.sweep.stability.hill_harmonics = Some(4);
            group.bench_function(format!("H{h}_full_hill4"), |b| {
                b.iter(|| sweep(&q.model, &q.sweep).unwrap())
            });
        }
        group.bench_function(format!("H{h}_continuation_only"), |b| {
            b.iter(|| trace_branch(&p.model, &p.sweep).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, reference::machine_reference, bench);
criterion_main!(benches);
