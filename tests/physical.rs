//! Physical pairs (issue 13): the physical problem and its non-dimensional equivalent written
//! by `gearopt convert` give the same model, band, design problem, branch, map and decision;
//! physical columns and axes in the outputs.

use gearopt::config::{equivalent_model_file, load_problem, parse_problem, Problem};
use gearopt::design::safe_range::Bound;
use gearopt::design::{decide, Proposal};
use gearopt::map::domain_map;
use gearopt::model::Param;
use gearopt::response::sweep;
use std::path::Path;

fn both(sets: &[&str]) -> (Problem, Problem) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let phys = load_problem(&path, &sets).expect("differential.toml loads");
    let src = std::fs::read_to_string(&path).unwrap();
    let text = equivalent_model_file(&src, &phys).expect("a physical problem converts");
    // The same overrides on top (the physical ones of the file are converted already).
    let ov: Vec<_> = sets
        .iter()
        .filter(|s| !s.starts_with("gear."))
        .map(|s| gearopt::config::Override::set(s).unwrap())
        .collect();
    let nondim = parse_problem(&text, "converted", "converted", &ov)
        .unwrap_or_else(|e| panic!("the converted file loads: {e}\n{text}"));
    (phys, nondim)
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
        "{what}: {a} vs {b}"
    );
}

/// Every one of `parts` appears in the error text `err`.
fn mentions<S: AsRef<str>>(err: &str, parts: &[S]) {
    for part in parts {
        let part = part.as_ref();
        assert!(err.contains(part), "`{part}` missing from: {err}");
    }
}

/// `problems/differential.toml` with `--set` strings applied.
fn differential(sets: &[&str]) -> Result<Problem, gearopt::config::ProblemError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_problem(&differential_path(), &sets)
}

fn differential_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml")
}

#[test]
fn the_converted_problem_is_the_same_problem() {
    let (p, n) = both(&[]);
    assert!(p.physical.is_some() && n.physical.is_none());
    let (a, b) = (&p.model, &n.model);
    for q in Param::ALL {
        close(a.get(q), b.get(q), q.name());
    }
    for j in 0..2 {
        for i in 0..3 {
            close(a.support_k[j][i], b.support_k[j][i], "support_k");
            close(a.support_xi[j][i], b.support_xi[j][i], "support_xi");
        }
    }
    assert_eq!(a.error_harmonics.len(), b.error_harmonics.len());
    let (bp, bn) = (p.operating.unwrap(), n.operating.unwrap());
    close(bp.omega_lo, bn.omega_lo, "omega_lo");
    close(bp.omega_hi, bn.omega_hi, "omega_hi");
    let (dp, dn) = (p.design.unwrap(), n.design.unwrap());
    assert_eq!(dp.variables.len(), dn.variables.len());
    for (x, y) in dp.variables.iter().zip(&dn.variables) {
        assert_eq!(x.param, y.param);
        close(x.lower, y.lower, "lower");
        close(x.upper, y.upper, "upper");
    }
    close(dp.tolerances.b, dn.tolerances.b, "b tolerance");
    assert_eq!(dp.tolerances.scatter.len(), dn.tolerances.scatter.len());
    // The physical band is the rpm band: Ω = 2π·z1·n/60 / ω_n.
    let s = &p.physical.as_ref().unwrap().conversion.scales;
    close(s.rpm_of(bp.omega_lo), 4500.0, "rpm_lo");
    close(s.rpm_of(bp.omega_hi), 9000.0, "rpm_hi");
    // The backlash bounds are the µm bounds.
    close(s.backlash_um_of_b(dp.variables[0].lower), 76.2, "76.2 µm");
    close(s.backlash_um_of_b(dp.variables[0].upper), 200.0, "200 µm");
}

/// A design range reaching below `gear.backlash_min_um` (76.2 µm in the file) is refused,
/// naming the key, the bound and the minimum, whether given in µm or as the model's b; the
/// minimum itself is allowed, and without the minimum the same range loads.
#[test]
fn a_design_range_below_the_minimum_backlash_is_refused() {
    let load = differential;
    let err = load(&["design.variables.backlash_um=[50.0, 200.0]"])
        .expect_err("50 µm is below the minimum")
        .to_string();
    mentions(
        &err,
        &[
            "design.variables.backlash_um",
            "50",
            "gear.backlash_min_um = 76.2 µm",
            "below the stated minimum backlash",
        ],
    );
    // b = 0.5 is 50 µm here (b_c is the nominal half-width: 100 µm per unit of b).
    let err = load(&["design.variables={b=[0.5, 2.0]}"])
        .expect_err("b = 0.5 is below the minimum")
        .to_string();
    mentions(&err, &["design.variables.b", "0.5", "0.76200", "76.2 µm"]);
    assert!(load(&["design.variables={b=[0.762, 2.0]}"]).is_ok());
    assert!(load(&["design.variables.backlash_um=[76.2, 150.0]"]).is_ok());
    let p = load(&[
        "gear.backlash_min_um=40.0",
        "design.variables.backlash_um=[50.0, 200.0]",
    ])
    .expect("above a lower minimum");
    let s = &p.physical.as_ref().unwrap().conversion.scales;
    let d = p.design.as_ref().unwrap();
    close(s.backlash_um_of_b(d.variables[0].lower), 50.0, "50 µm");
}

/// When b is not a design variable, the backlash scanned (safe ranges, pictures) starts at the
/// pair's minimum, not at the default 0.1: a lower minimum lowers the start, and with the
/// variable the scan is its bounds.
#[test]
fn the_default_backlash_scan_starts_at_the_minimum_backlash() {
    let path = differential_path();
    let scan = |sets: &[&str]| {
        let p = differential(sets).expect("differential.toml loads");
        let s = p.physical.as_ref().unwrap().conversion.scales.clone();
        let (lo, hi) = p.design_settings().b_scan(p.model.b);
        (s.backlash_um_of_b(lo), hi)
    };
    let torque_only = "design.variables={torque_nm=[60.0, 120.0]}";
    // The file's load cases and a load chosen by the design exclude each other: the error
    // names the [gear] key (with its line) and the override that made the load a variable.
    let err = differential(&[torque_only])
        .expect_err("load cases")
        .to_string();
    mentions(
        &err,
        &[
            "--set design.variables=",
            "gear.load_cases_nm",
            "design.variables.torque_nm",
            "line 81",
        ],
    );
    let (lo, hi) = scan(&[torque_only, "gear.load_cases_nm=[]"]);
    close(lo, 76.2, "scan start at 76.2 µm");
    close(hi, 2.0, "default end");
    let (lo, _) = scan(&[
        torque_only,
        "gear.load_cases_nm=[]",
        "gear.backlash_min_um=40.0",
    ]);
    close(lo, 40.0, "scan start at a lower minimum");
    // Below the default start, the default start stays (b = 0.1 is 10 µm here).
    let (lo, _) = scan(&[
        torque_only,
        "gear.load_cases_nm=[]",
        "gear.backlash_min_um=5.0",
    ]);
    close(lo, 10.0, "the default start above a small minimum");
    // The converted file has no [gear]: its header states the minimum as b.
    let p = differential(&[torque_only, "gear.load_cases_nm=[]"]).unwrap();
    let src = std::fs::read_to_string(&path).unwrap();
    let text = equivalent_model_file(&src, &p).unwrap();
    assert!(
        text.contains("gear.backlash_min_um = 76.2 µm is b = 0.76200"),
        "{text}"
    );
    // With the torque a design variable in the file, an override of the torque is not what the
    // load-case error is about: the file's line of the load cases is named.
    let dir = std::env::temp_dir().join(format!("gearopt-physical-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("torque.toml");
    let edited = src.replace(
        "backlash_um = [76.2, 200.0]  #",
        "torque_nm = [60.0, 120.0]  #",
    );
    assert_ne!(
        edited, src,
        "the design variable line is where the test expects it"
    );
    std::fs::write(&f, edited).unwrap();
    let err = load_problem(&f, &["gear.torque_nm=70".to_string()])
        .expect_err("load cases with a torque variable")
        .to_string();
    assert!(
        !err.contains("--set gear.torque_nm")
            && err.contains("gear.load_cases_nm")
            && err.contains("line 81"),
        "{err}"
    );
    // Where the scan's ends come from, as the safe ranges name them.
    let ends = |sets: &[&str]| {
        let p = differential(sets).unwrap();
        let d = p.design_settings();
        d.scan_bounds(d.b_scan(p.model.b))
    };
    assert_eq!(
        ends(&[torque_only, "gear.load_cases_nm=[]"]),
        (Bound::MinimumBacklash, Bound::Scan)
    );
    assert_eq!(
        ends(&[
            torque_only,
            "gear.load_cases_nm=[]",
            "gear.backlash_min_um=5.0"
        ]),
        (Bound::Scan, Bound::Scan)
    );
    assert_eq!(ends(&[]), (Bound::DesignVariable, Bound::DesignVariable));
    // A range in µm as b: the same µm back, refused below the minimum, reversed, or without a
    // pair to convert it.
    let p = differential(&[]).unwrap();
    let s = &p.physical.as_ref().unwrap().conversion.scales;
    let (b_lo, b_hi) = p.b_range_of_um("k", 80.0, 150.0).unwrap();
    close(s.backlash_um_of_b(b_lo), 80.0, "80 µm");
    close(s.backlash_um_of_b(b_hi), 150.0, "150 µm");
    let e = p.b_range_of_um("k", 50.0, 150.0).unwrap_err().to_string();
    assert!(e.contains("k = 50") && e.contains("76.2 µm"), "{e}");
    let e = p.b_range_of_um("k", 150.0, 80.0).unwrap_err().to_string();
    assert!(e.contains("reversed"), "{e}");
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let e = load_problem(&paper, &[])
        .unwrap()
        .b_range_of_um("k", 80.0, 150.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("needs the pair's conversion"), "{e}");
    // The same rule for a range given as b: the minimum as b, the order, and each end a valid b
    // (1e6 is the largest magnitude the model takes), naming the key and the value typed.
    let f = p.physical.as_ref().unwrap().backlash_floor().unwrap();
    assert_eq!(p.b_range("k", f.b, 2.0).unwrap(), (f.b, 2.0));
    let e = p.b_range("k", 0.5, 2.0).unwrap_err().to_string();
    assert!(e.contains("k = 0.5") && e.contains("76.2 µm"), "{e}");
    let e = p.b_range("k", 2.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("reversed"), "{e}");
    let e = p.b_range("k", 1.0, 2e6).unwrap_err().to_string();
    assert!(e.contains("k = 2000000") && e.contains("a valid b"), "{e}");
    let e = p.b_range_of_um("k", 80.0, 1e12).unwrap_err().to_string();
    assert!(
        e.contains("k = 1000000000000") && e.contains("µm of a valid b"),
        "{e}"
    );
    // Without a pair there is no minimum, but the order and the values are checked alike.
    let q = load_problem(&paper, &[]).unwrap();
    assert_eq!(q.b_range("k", 0.01, 0.02).unwrap(), (0.01, 0.02));
    let e = q.b_range("k", 0.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("0 < LO < HI"), "{e}");
    let (lo, _) = scan(&[]);
    close(lo, 76.2, "the variable's bounds");
    let (lo, hi) = scan(&["design.variables.backlash_um=[90.0, 150.0]"]);
    close(lo, 90.0, "the variable's lower bound");
    close(hi, 1.5, "the variable's upper bound");
}

#[test]
fn physical_and_non_dimensional_runs_give_the_same_branch_map_and_decision() {
    let small = [
        "design.safe_grid=5",
        "design.verify_points=3",
        "sweep.omega_max=0.6",
    ];
    let (p, n) = both(&small);
    let (rp, rn) = (
        sweep(&p.model, &p.sweep).unwrap(),
        sweep(&n.model, &n.sweep).unwrap(),
    );
    assert_eq!(rp.points.len(), rn.points.len());
    for (a, b) in rp.points.iter().zip(&rn.points) {
        assert!((a.omega() - b.omega()).abs() < 1e-9 && a.stable == b.stable);
        assert!((a.lambda_amp() - b.lambda_amp()).abs() < 1e-9);
    }
    let cfg = |q: &Problem| gearopt::map::MapConfig {
        param: Param::B,
        y_range: (0.6, 1.4),
        x_range: (0.1, 0.6),
        nx: 26,
        ny: 3,
        extra: Default::default(),
        max_domega: 0.05,
        ds_max: 0.2,
        max_angle_deg: 10.0,
        sweep: q.sweep.clone(),
        trace_range: None,
        shift_rows: true,
    };
    let (mp, mn) = (
        domain_map(&p.model, &cfg(&p), &|| {}).unwrap(),
        domain_map(&n.model, &cfg(&n), &|| {}).unwrap(),
    );
    for j in 0..3 {
        for i in 0..26 {
            assert_eq!(mp.label(i, j), mn.label(i, j), "({i}, {j})");
        }
    }
    let dec = |q: &Problem| {
        let d = q.design.clone().unwrap();
        decide(
            &Proposal {
                model: &q.model,
                b_range: d.b_bounds().unwrap(),
                fixed_b: None,
            },
            &q.sweep,
            &q.operating.unwrap(),
            &d,
        )
    };
    let (dp, dn) = (dec(&p), dec(&n));
    assert_eq!(dp.ranges.safe.len(), dn.ranges.safe.len());
    for (a, b) in dp.ranges.safe.iter().zip(&dn.ranges.safe) {
        assert!((a.lo - b.lo).abs() < 1e-9 && (a.hi - b.hi).abs() < 1e-9);
    }
    let (ra, rb) = (
        dp.recommendation.as_ref().unwrap().b,
        dn.recommendation.as_ref().unwrap().b,
    );
    assert!((ra - rb).abs() < 1e-9, "{ra} vs {rb}");
    // The decision in the designer's units: the [gear] torque comes back, the backlash is the
    // robust µm range's centre (the conversion is linear), K_v is the ratio of the forces, the
    // peak lies in the rpm band; the non-dimensional problem has no physical block.
    let json = |q: &Problem, d: &gearopt::design::Decision| -> serde_json::Value {
        let text =
            gearopt::report::design::safe_range_json(q, &q.operating.unwrap(), d, 0.0).unwrap();
        serde_json::from_str(&text).unwrap()
    };
    let (jp, jn) = (json(&p, &dp), json(&n, &dn));
    assert!(jn["physical"].is_null());
    let ph = &jp["physical"];
    let f = |k: &str| ph[k].as_f64().unwrap_or_else(|| panic!("{k}: {ph}"));
    close(f("torque_nm"), 80.0, "torque_nm");
    let robust = jp["ranges"]["robust_backlash"].as_array().unwrap();
    assert_eq!(robust.len(), 1, "{robust:?}");
    let (lo, hi) = (
        robust[0]["lo_um"].as_f64().unwrap(),
        robust[0]["hi_um"].as_f64().unwrap(),
    );
    assert!((f("backlash_um") - 0.5 * (lo + hi)).abs() < 1e-9, "{ph}");
    close(
        f("dynamic_factor"),
        f("peak_mesh_force_n") / f("static_mesh_force_n"),
        "dynamic_factor",
    );
    assert!((4500.0..=9000.0).contains(&f("peak_rpm")), "{ph}");
    assert!(
        f("contact_margin_um") > 0.0 && f("peak_amp_um") > 0.0,
        "{ph}"
    );
}

/// The designer's summary of a design (terminal and report.md) states the figures of
/// report.json's `physical` block, rounded as printed, and K_v is the peak over the static mesh
/// force.
#[test]
fn the_designer_summary_states_the_physical_block() {
    use gearopt::design::Judge;
    use gearopt::report::design::{design_physical, design_physical_text};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
    let p = load_problem(&path, &[]).expect("differential.toml loads");
    let d = p.design.as_ref().expect("a design section");
    let band = p.band().expect("a band");
    let judged = Judge::new(&p.sweep, band, d)
        .judge(&p.model, d.deciding_form())
        .expect("the nominal design is judged");
    let m = design_physical(&p, p.model.b, p.model.fpm, Some(&judged)).expect("physical");
    let text = design_physical_text(&p, p.model.b, p.model.fpm, &judged).expect("physical");
    let kv = m["peak_mesh_force_n"] / m["static_mesh_force_n"];
    assert!((m["dynamic_factor"] - kv).abs() <= 1e-9 * kv, "{m:?}");
    mentions(
        &text,
        &[
            format!(
                "peak λ amplitude {:.2} µm at {:.0} rpm",
                m["peak_amp_um"], m["peak_rpm"]
            ),
            format!(
                "contact margin {:.2} µm at {:.0} rpm",
                m["contact_margin_um"], m["contact_rpm"]
            ),
            format!(
                "peak mesh force {:.0} N against {:.0} N static: K_v = {kv:.2}",
                m["peak_mesh_force_n"], m["static_mesh_force_n"]
            ),
        ],
    );
    // The band's pinion speeds bound the peak's and the margin's.
    for k in ["peak_rpm", "contact_rpm"] {
        assert!(
            (4500.0 - 1e-6..=9000.0 + 1e-6).contains(&m[k]),
            "{k} = {}",
            m[k]
        );
    }
}

/// A physical pair's scenarios are named with their designer's values too: the load cases as
/// pinion torque (120 and 150 N·m in the file), the value in N·m being the torque the case was
/// converted from.
#[test]
fn load_case_scenarios_are_named_in_newton_metres() {
    use gearopt::design::scenarios::scenarios;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
    let p = load_problem(&path, &[]).expect("differential.toml loads");
    let d = p.design.as_ref().expect("a design section");
    let names: Vec<String> = scenarios(&d.tolerances, &p.model)
        .into_iter()
        .map(|s| s.name)
        .collect();
    let s = &p.physical.as_ref().unwrap().conversion.scales;
    let fpm = |t: f64| s.fpm_of_torque(t);
    assert_eq!(
        names,
        [
            "nominal".to_string(),
            format!("fpm = {:.5} (120.0 N·m)", fpm(120.0)),
            format!("fpm = {:.5} (150.0 N·m)", fpm(150.0)),
        ]
    );
}
