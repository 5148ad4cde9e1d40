//! Issue 5 target: `gearopt map problems/paper.toml --y b --y-range 0.1,2.0 --grid 801x501`
//! with the first-order method ≤ 1 s wall on this 2-core machine (memory is measured with
//! /usr/bin/time on the command, see the README). Also the single-core time, and (issue 16)
//! what the `gearopt map problems/plane_b.toml` command does after the computation: its files
//! built, and built and written as one output set; and the AFT H = 5 map of
//! `problems/plane_b.toml` (issue 16 target: ≤ 3 s for the command), with the rows sharing the
//! largest b's branch (docs/model.md §7.1) and with every row traced in full. First the
//! machine's speed at the time (`machine_reference`, `support/reference.rs`).

use criterion::{criterion_group, criterion_main, Criterion};
use gearopt::config::load_problem;
use gearopt::io::OutputSet;
use gearopt::map::domain_map;
use gearopt::report::map::{map_files, MapSummary};
use std::path::Path;
use std::time::Duration;

#[path = "support/reference.rs"]
mod reference;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let set: Vec<String> = [
        "map.param=b",
        "map.y_range=[0.1, 2.0]",
        "map.grid=\"801x501\"",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let p = load_problem(&path, &set).expect("paper.toml with a map plane");
    let cfg = p.map.clone().expect("map plane");
    let m = domain_map(&p.model, &cfg, &|| {}).unwrap();
    eprintln!(
        "801x501: {} branch points, {} boundaries, {} extra branches, {} threads",
        m.rows.iter().map(|r| r.points).sum::<usize>(),
        m.rows.iter().map(|r| r.boundaries.len()).sum::<usize>(),
        m.rows.iter().map(|r| r.extra_branches).sum::<usize>(),
        rayon::current_num_threads()
    );
    let mut g = c.benchmark_group("map_b_801x501_df");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("all_cores", |b| {
        b.iter(|| domain_map(&p.model, &cfg, &|| {}).unwrap())
    });
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("one_core", |b| {
        b.iter(|| one.install(|| domain_map(&p.model, &cfg, &|| {}).unwrap()))
    });
    g.finish();

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_b.toml");
    let p = load_problem(&path, &[]).expect("plane_b.toml");
    let mut cfg = p.map.clone().expect("map plane");
    cfg.sweep.form = gearopt::hbm::Form::aft(5);
    let mut g = c.benchmark_group("map_b_801x501_aft5");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("all_cores", |b| {
        b.iter(|| domain_map(&p.model, &cfg, &|| {}).unwrap())
    });
    cfg.shift_rows = false;
    g.bench_function("rows_traced_in_full", |b| {
        b.iter(|| domain_map(&p.model, &cfg, &|| {}).unwrap())
    });
    g.finish();

    let cfg = p.map.clone().expect("map plane");
    let m = domain_map(&p.model, &cfg, &|| {}).unwrap();
    let summary = MapSummary::of(&p, &cfg, &m, 0.0);
    let dir = std::env::temp_dir().join(format!("gearopt-bench-map-{}", std::process::id()));
    let mut g = c.benchmark_group("map_plane_b_outputs");
    g.sample_size(20);
    g.bench_function("files", |b| {
        b.iter(|| map_files(&p, &cfg, &m, &summary).unwrap())
    });
    g.bench_function("files_written", |b| {
        b.iter(|| {
            let files = map_files(&p, &cfg, &m, &summary).unwrap();
            OutputSet::write_all(&dir, "map", &files).unwrap()
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, reference::machine_reference, bench);
criterion_main!(benches);
