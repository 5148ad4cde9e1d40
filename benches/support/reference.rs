//! The machine's speed at the time of a benchmark run (issue 16): a fixed piece of work that
//! does not depend on gearopt — sorting 400 000 pseudo-random integers (3.2 MB, branchy, in
//! the caches) — on one core, and on both cores at once. On this shared virtual machine the
//! cores' speed changes from minute to minute by up to 2× (a pure chain of floating-point
//! operations keeps its speed while this reference, a Python loop and the solver slow down
//! together: the host's other work competes, presumably, for caches and memory), so a target's
//! figure is read beside the reference measured in the same run; the README gives its nominal
//! values (≈ 7.4 ms on one core, ≈ 8.2 ms on both).
//! Included by the map, sweep and AFT benchmarks.

use criterion::Criterion;
use std::hint::black_box;

/// Integers sorted per core.
const LEN: usize = 400_000;

/// Fill `v` with a xorshift sequence from `seed`, sort it, and return its median.
fn sorted_median(v: &mut [u64], seed: u64) -> u64 {
    let mut s = seed | 1;
    for x in v.iter_mut() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        *x = s;
    }
    v.sort_unstable();
    v[v.len() / 2]
}

/// `machine_reference/one_core` and `machine_reference/two_cores` (the same work on each of
/// two threads at once: as fast as one core's when both cores are the machine's).
pub fn machine_reference(c: &mut Criterion) {
    let mut g = c.benchmark_group("machine_reference");
    g.sample_size(20);
    let (mut a, mut b) = (vec![0u64; LEN], vec![0u64; LEN]);
    g.bench_function("one_core", |bench| {
        bench.iter(|| sorted_median(&mut a, black_box(12_345)))
    });
    g.bench_function("two_cores", |bench| {
        bench.iter(|| {
            rayon::join(
                || sorted_median(&mut a, black_box(12_345)),
                || sorted_median(&mut b, black_box(67_890)),
            )
        })
    });
    g.finish();
}
