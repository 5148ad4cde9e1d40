//! Parameter-plane maps (docs/model.md §6–7).

mod common;
use gearopt::impact::{Impact, State};
use gearopt::map::{domain_map, DomainMap, MapConfig};
use gearopt::model::{Model, Param};
use gearopt::response::{sweep, FrequencyResponse};

fn config(param: Param, y: (f64, f64), nx: usize, ny: usize) -> MapConfig {
    let p = common::paper_with(&[
        &format!("map.param={}", param.name()),
        &format!("map.y_range=[{}, {}]", y.0, y.1),
        &format!("map.grid=\"{nx}x{ny}\""),
    ]);
    p.map.unwrap()
}

fn compute(model: &Model, cfg: &MapConfig) -> DomainMap {
    domain_map(model, cfg, &|| {}).unwrap()
}

/// States along Ω read from a separately computed sweep (finer continuation steps than the map
/// rows): at each grid Ω, every branch segment covering it contributes a solution, stable if the
/// segment is (event points are marginal), with the impact index of the interpolated extremes.
fn states_from_sweep(r: &FrequencyResponse, xs: &[f64], b: f64) -> Vec<State> {
    xs.iter()
        .map(|&w| {
            let mut sols = Vec::new();
            for k in 0..r.points.len() - 1 {
                let (p, q) = (&r.points[k], &r.points[k + 1]);
                let (lo, hi) = (p.omega().min(q.omega()), p.omega().max(q.omega()));
                let last = k + 2 == r.points.len();
                if !((w >= lo && w < hi) || (last && w == hi)) {
                    continue;
                }
                let ok = |x: &gearopt::response::SweepPoint| x.stable || x.event.is_some();
                if !(ok(p) && ok(q) && (p.stable || q.stable)) {
                    continue;
                }
                let t = (w - p.omega()) / (q.omega() - p.omega());
                let lmin = p.lambda_min + t * (q.lambda_min - p.lambda_min);
                let lmax = p.lambda_max + t * (q.lambda_max - p.lambda_max);
                sols.push(Impact::classify(lmin, lmax, b));
            }
            State::from_solutions(sols)
        })
        .collect()
}

#[test]
fn a_row_equals_the_states_of_an_independent_sweep() {
    let p = common::paper();
    for b in [0.3, 1.0, 1.7] {
        let cfg = config(Param::B, (b, b), 801, 1);
        let m = compute(&p.model, &cfg);
        let r = sweep(&p.model.with(Param::B, b), &p.sweep).unwrap();
        let independent = states_from_sweep(&r, &m.xs, b);
        // Boundaries of the map row: mismatches may only occur within one grid spacing of one.
        let dx = m.xs[1] - m.xs[0];
        let events: Vec<f64> = r
            .points
            .iter()
            .filter(|q| q.event.is_some())
            .map(|q| q.omega())
            .collect();
        let mut mismatches = 0;
        for (i, &w) in m.xs.iter().enumerate() {
            let a = m.rows[0].states[i].unwrap();
            if a != independent[i] {
                mismatches += 1;
                assert!(
                    events.iter().any(|e| (e - w).abs() <= dx),
                    "b = {b}, Ω = {w}: map {} vs sweep {}",
                    a.label(),
                    independent[i].label()
                );
            }
        }
        assert!(mismatches <= 4, "b = {b}: {mismatches} mismatches");
        // Every boundary of the row is a located event of the independent sweep (the map uses
        // coarser steps, so compare to the fold/graze tolerance of the two continuations).
        for bd in &m.rows[0].boundaries {
            let d = events
                .iter()
                .map(|e| (e - bd.omega).abs())
                .fold(f64::INFINITY, f64::min);
            assert!(
                d < 1e-6,
                "b = {b}: boundary {bd:?} is {d:e} from the sweep's events"
            );
        }
    }
}

#[test]
fn an_aft_map_row_equals_an_independent_aft_sweep() {
    // The map works with either harmonic-balance form.
    let mut p = common::paper();
    let form = gearopt::hbm::Form::Aft {
        harmonics: 3,
        samples: 512,
    };
    p.sweep.form = form;
    let mut cfg = config(Param::B, (0.8, 0.8), 401, 1);
    cfg.sweep.form = form;
    let m = compute(&p.model, &cfg);
    let r = sweep(&p.model.with(Param::B, 0.8), &p.sweep).unwrap();
    let independent = states_from_sweep(&r, &m.xs, 0.8);
    let dx = m.xs[1] - m.xs[0];
    let events: Vec<f64> = r
        .points
        .iter()
        .filter(|q| q.event.is_some())
        .map(|q| q.omega())
        .collect();
    for (i, &w) in m.xs.iter().enumerate() {
        let a = m.rows[0].states[i].unwrap();
        if a != independent[i] {
            assert!(
                events.iter().any(|e| (e - w).abs() <= dx),
                "Ω = {w}: {} vs {}",
                a.label(),
                independent[i].label()
            );
        }
    }
    assert!(m.rows[0].boundaries.len() >= 2);
}

#[test]
fn linear_region_is_single_valued_without_impact() {
    let model = Model {
        alpha: 0.05,
        fe: 0.01,
        ..Model::default()
    };
    let cfg = config(Param::Fpm, (2.0, 5.0), 201, 7);
    let m = compute(&model, &cfg);
    assert_eq!(m.counts(), vec![("1/0".to_string(), 201 * 7)]);
    assert!(m.rows.iter().all(|r| r.boundaries.is_empty()));
}

#[test]
fn rows_differing_only_in_an_ignored_parameter_are_identical() {
    // With isotropic supports the pitch-cone angle does not enter the λ response (docs/model.md §2),
    // and with fe = 0 the phase of the static error does not either.
    let p = common::paper();
    let cases = [
        (
            p.model.clone(),
            config(Param::PitchConeAngleDeg, (15.0, 70.0), 401, 5),
        ),
        (
            Model {
                fe: 0.0,
                fpv: 0.1,
                ..p.model.clone()
            },
            config(Param::ErrorPhaseDeg, (0.0, 270.0), 401, 4),
        ),
    ];
    for (model, cfg) in cases {
        let m = compute(&model, &cfg);
        for row in &m.rows[1..] {
            assert_eq!(
                row.states, m.rows[0].states,
                "{:?} row {}",
                cfg.param, row.y
            );
            assert_eq!(row.boundaries.len(), m.rows[0].boundaries.len());
            for (a, b) in row.boundaries.iter().zip(&m.rows[0].boundaries) {
                assert!((a.omega - b.omega).abs() < 1e-8 && a.kind == b.kind);
            }
        }
        assert!(m.rows[0].boundaries.len() >= 2, "a non-trivial row");
    }
}

#[test]
fn parallel_map_equals_serial_map() {
    let p = common::paper();
    let cfg = config(Param::B, (0.1, 2.0), 301, 24);
    let serial = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| compute(&p.model, &cfg));
    let parallel = rayon::ThreadPoolBuilder::new()
        .num_threads(4)
        .build()
        .unwrap()
        .install(|| compute(&p.model, &cfg));
    for (a, b) in serial.rows.iter().zip(&parallel.rows) {
        assert_eq!(a.states, b.states);
        assert_eq!(a.boundaries, b.boundaries);
    }
}

#[test]
fn mesh_resonance_jump_appears_in_the_b_plane() {
    // The row at b = 1 has two stable solutions over the first-order jump [0.5515, 0.6338].
    let p = common::paper();
    let cfg = config(Param::B, (1.0, 1.0), 391, 1);
    let m = compute(&p.model, &cfg);
    for (i, &w) in m.xs.iter().enumerate() {
        let s = m.rows[0].states[i].unwrap();
        if w > 0.556 && w < 0.63 {
            assert!(s.n >= 2, "Ω = {w}: {}", s.label());
        }
        if w < 0.5 {
            assert_eq!(s.label(), "1/0", "Ω = {w}");
        }
    }
}

#[test]
fn bad_parameter_ranges_are_rejected() {
    let p = common::paper();
    let mut cfg = config(Param::Alpha, (0.0, 0.5), 11, 3);
    cfg.y_range = (0.0, 1.5);
    let e = domain_map(&p.model, &cfg, &|| {}).unwrap_err();
    assert!(
        e.to_string().contains("map.y_range") && e.to_string().contains("kh"),
        "{e}"
    );
    cfg.y_range = (0.5, 0.1);
    assert!(domain_map(&p.model, &cfg, &|| {}).is_err());
}

/// The map of `cfg` with continued exponents (the fast path) against the map with the dense
/// Hill computation at every point: every label and every state boundary the same (issue 16).
/// Returns the boundary kinds compared.
fn assert_continued_equals_dense(
    model: &Model,
    mut cfg: MapConfig,
) -> std::collections::BTreeSet<&'static str> {
    // Every row traced in full (rows that share a branch compute no exponents of it).
    cfg.shift_rows = false;
    cfg.sweep.stability.track = true;
    let fast = compute(model, &cfg);
    cfg.sweep.stability.track = false;
    let dense = compute(model, &cfg);
    let mut kinds = std::collections::BTreeSet::new();
    for (a, b) in fast.rows.iter().zip(&dense.rows) {
        // The fast path is taken, and counted; the dense map continues nothing.
        assert!(
            a.hill_continued > 0 && a.hill_continued <= a.points,
            "row {}: {} of {} continued",
            a.y,
            a.hill_continued,
            a.points
        );
        assert_eq!(
            (b.hill_continued, b.hill_runs_redone),
            (0, 0),
            "row {}",
            b.y
        );
        assert_eq!(a.states, b.states, "labels of the row {}", a.y);
        assert_eq!(a.boundaries.len(), b.boundaries.len(), "row {}", a.y);
        for (x, y) in a.boundaries.iter().zip(&b.boundaries) {
            assert_eq!((x.kind, &x.below, &x.above), (y.kind, &y.below, &y.above));
            assert!((x.omega - y.omega).abs() <= 1e-9, "{x:?} vs {y:?}");
            kinds.insert(x.kind);
        }
    }
    kinds
}

/// Continued against dense exponents on the b plane, which crosses the folds, impacts and
/// period doublings of the paper's problem.
#[test]
fn continued_and_dense_exponents_give_the_same_map() {
    let p = common::paper();
    let kinds = assert_continued_equals_dense(&p.model, config(Param::B, (0.1, 2.0), 401, 120));
    // The comparison covers stability changes, not only impact boundaries.
    assert!(
        kinds.contains("fold") && kinds.contains("period_doubling"),
        "{kinds:?}"
    );
}

/// The same on rows of the bundled fpm plane around fpm = 0.8168, where a complex pair of
/// exponents meets on the real axis and splits into two real ones between two branch points
/// (Ω ≈ 0.6535) of a branch that folds twice just above: a cluster solve there once landed on
/// an exponent near 2Ω that another root already continued (caught only by the distinctness
/// test) and, with spectators refined less, gave 4/1-2 where the dense computation gives 3/1-2.
#[test]
fn continued_exponents_through_a_coalescence_on_the_axis() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/plane_fpm.toml");
    let p = gearopt::config::load_problem(
        &path,
        &[
            "map.y_range=[0.8112, 0.8224]".into(),
            "map.grid=\"801x3\"".into(),
        ],
    )
    .unwrap();
    let cfg = p.map.unwrap();
    assert!(cfg.ys().iter().any(|y| (y - 0.8168).abs() < 1e-12));
    let kinds = assert_continued_equals_dense(&p.model, cfg);
    assert!(kinds.contains("fold"), "{kinds:?}");
}

/// The label counts of a map with many states (paper b plane, 121 × 9, a failed row added)
/// equal a plain count of every grid point's label.
#[test]
fn label_counts_equal_a_count_point_by_point() {
    let p = common::paper();
    let mut m = compute(&p.model, &config(Param::B, (0.1, 2.0), 121, 9));
    let mut failed = m.rows[0].clone();
    failed.states.iter_mut().for_each(|s| *s = None);
    m.rows.push(failed);
    m.ys.push(2.5);
    let mut naive = std::collections::BTreeMap::<String, usize>::new();
    for j in 0..m.rows.len() {
        for i in 0..m.xs.len() {
            *naive.entry(m.label(i, j)).or_insert(0) += 1;
        }
    }
    assert!(naive.len() >= 5, "{naive:?}");
    assert_eq!(m.counts(), naive.into_iter().collect::<Vec<_>>());
}
