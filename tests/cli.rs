//! The command line: bad problem files exit non-zero with a message naming the problem (never a
//! panic); a good one writes the documented files with finite numbers only.

use std::path::{Path, PathBuf};
use std::process::Command;

fn gearopt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearopt"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearopt-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `gearopt sweep` on a problem text; returns (success, stderr).
fn sweep_text(name: &str, text: &str, extra: &[&str]) -> (bool, String) {
    let d = temp_dir(name);
    let f = d.join("p.toml");
    std::fs::write(&f, text).unwrap();
    let out = gearopt()
        .arg("sweep")
        .arg(&f)
        .arg("--out")
        .arg(d.join("out"))
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "panic: {err}");
    (out.status.success(), err)
}

#[test]
fn unknown_key_is_rejected_with_its_name_and_line() {
    let (ok, err) = sweep_text("unknown", "[model]\nb = 1.0\nbacklash_mm = 0.2\n", &[]);
    assert!(!ok);
    assert!(
        err.contains("backlash_mm") && err.contains("line 3") && err.contains("p.toml"),
        "{err}"
    );
}

#[test]
fn negative_backlash_is_rejected_with_key_value_and_range() {
    let (ok, err) = sweep_text("negb", "[model]\nb = -0.5\n", &[]);
    assert!(!ok);
    assert!(
        err.contains("model.b")
            && err.contains("-0.5")
            && err.contains("b > 0")
            && err.contains("line 2"),
        "{err}"
    );
}

#[test]
fn reversed_omega_range_is_rejected() {
    let (ok, err) = sweep_text("omega", "[sweep]\nomega_min = 1.5\nomega_max = 0.5\n", &[]);
    assert!(!ok);
    assert!(
        err.contains("sweep.omega_max") && err.contains("0.5") && err.contains("omega_min"),
        "{err}"
    );
}

#[test]
fn malformed_toml_is_rejected() {
    let (ok, err) = sweep_text("malformed", "[model\nb = 1.0\n", &[]);
    assert!(!ok);
    assert!(err.contains("p.toml") && err.contains("line 1"), "{err}");
}

#[test]
fn bad_override_names_the_argument() {
    let (ok, err) = sweep_text("override", "", &["--set", "model.xi_h=-1"]);
    assert!(!ok);
    assert!(
        err.contains("--set model.xi_h=-1") && err.contains("xi_h >= 0"),
        "{err}"
    );
    let (ok, err) = sweep_text("override2", "", &["--set", "solver.method=secant"]);
    assert!(!ok);
    assert!(err.contains("secant") && err.contains("newton"), "{err}");
    let (ok, err) = sweep_text("override3", "", &["--set", "simulate.rtol=2"]);
    assert!(
        !ok && err.contains("simulate.rtol") && err.contains("rtol < 1"),
        "{err}"
    );
    let (ok, err) = sweep_text("override4", "", &["--set", "design.weights.peak=1"]);
    assert!(!ok && err.contains("peak"), "{err}");
}

#[test]
fn missing_file_is_reported() {
    let out = gearopt()
        .args(["sweep", "/nonexistent/problem.toml"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/problem.toml") && !err.contains("panicked"),
        "{err}"
    );
}

#[test]
fn sweep_writes_documented_outputs() {
    let d = temp_dir("ok");
    let problem = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
    let out = gearopt()
        .arg("sweep")
        .arg(&problem)
        .arg("--out")
        .arg(&d)
        .args(["--set", "model.b=0.5", "--solver", "broyden"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("folds:") && stdout.contains("jumps:") && stdout.contains("peak:"));
    let csv = std::fs::read_to_string(d.join("branch.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(
        &header[..7],
        &[
            "omega",
            "lambda_mean",
            "lambda_amp",
            "lambda_min",
            "lambda_max",
            "stable",
            "impact"
        ]
    );
    assert!(
        header.contains(&"x1_m") && header.contains(&"lambda_sin1") && header.contains(&"z2_cos1")
    );
    let mut distinct = std::collections::HashSet::new();
    assert!(
        header.iter().all(|h| distinct.insert(*h)),
        "duplicate column names"
    );
    for line in csv.lines().skip(1) {
        assert_eq!(line.split(',').count(), header.len());
        assert!(!line.contains("NaN") && !line.contains("inf"));
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("sweep_summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["parameters"]["model"]["b"], 0.5);
    assert_eq!(json["parameters"]["solver"]["method"], "broyden");
    for key in ["folds", "jumps", "impacts"] {
        assert!(json[key].is_array(), "{key}");
    }
    assert!(json["peak"]["omega"].is_number() && json["peak"]["lambda_amp"].is_number());
    // Jump intervals are bracketed by folds listed in the same file.
    let folds: Vec<f64> = json["folds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["omega"].as_f64().unwrap())
        .collect();
    for j in json["jumps"].as_array().unwrap() {
        for end in ["omega_lo", "omega_hi"] {
            let w = j[end].as_f64().unwrap();
            assert!(folds.iter().any(|f| (f - w).abs() < 1e-12));
        }
    }
}

fn paper_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml")
}

fn run(args: &[&str]) -> (bool, String, String) {
    let out = gearopt().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "panic: {err}");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        err,
    )
}

/// The command fails, without a panic, with every part in its error.
fn refused(args: &[&str], parts: &[&str]) {
    let (ok, _, err) = run(args);
    assert!(!ok, "{args:?} ran: {err}");
    for part in parts {
        assert!(err.contains(part), "`{part}` missing from: {err}");
    }
}

#[test]
fn map_rejects_bad_parameters_and_ranges() {
    let p = paper_path();
    let p = p.to_str().unwrap();
    let (ok, _, err) = run(&["map", p, "--y", "backlash", "--y-range", "0.1,2"]);
    assert!(
        !ok && err.contains("backlash") && err.contains("alpha") && err.contains("fpm"),
        "{err}"
    );
    let (ok, _, err) = run(&["map", p, "--y", "b", "--y-range", "0.1"]);
    assert!(
        !ok && err.contains("--y-range") && err.contains("LO,HI"),
        "{err}"
    );
    let (ok, _, err) = run(&["map", p, "--y", "b", "--y-range", "-1,2"]);
    assert!(
        !ok && err.contains("--y-range -1,2") && err.contains("b > 0"),
        "{err}"
    );
    let (ok, _, err) = run(&["map", p, "--y", "b", "--y-range", "0.1,2", "--grid", "80"]);
    assert!(!ok && err.contains("--grid"), "{err}");
    let (ok, _, err) = run(&["map", p]);
    assert!(!ok && err.contains("--y PARAM"), "{err}");
}

#[test]
fn map_writes_documented_outputs() {
    let d = temp_dir("map");
    let p = paper_path();
    let (ok, stdout, err) = run(&[
        "map",
        p.to_str().unwrap(),
        "--y",
        "fpm",
        "--y-range",
        "0.2,1.2",
        "--grid",
        "61x7",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("1/0"));
    let csv = std::fs::read_to_string(d.join("map.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "omega,fpm,n,impacts,label");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 61 * 7);
    for r in &rows {
        let f: Vec<&str> = r.split(',').collect();
        assert_eq!(f.len(), 5);
        assert_eq!(f[4], format!("{}/{}", f[2], f[3]));
    }
    let b = std::fs::read_to_string(d.join("boundaries.csv")).unwrap();
    assert_eq!(b.lines().next().unwrap(), "fpm,omega,kind,below,above");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("map_summary.json")).unwrap())
            .unwrap();
    let total: u64 = json["counts"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(total, 61 * 7);
    assert_eq!(json["grid"]["nx"], 61);
    assert!(json["failed_rows"].as_array().unwrap().is_empty());
    // The stability work is counted: continued points among the branch points.
    let (continued, points) = (
        json["hill_continued"].as_u64().unwrap(),
        json["branch_points"].as_u64().unwrap(),
    );
    assert!(
        continued > 0 && continued <= points,
        "{continued} of {points}"
    );
    assert!(json["hill_runs_redone"].as_u64().is_some());
    let png = std::fs::read(d.join("map.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(d.join("map.svg")).unwrap();
    assert!(svg.contains("fpm") && svg.contains("1/0"));
}

#[test]
fn simulate_checks_its_arguments() {
    let p = paper_path();
    let p = p.to_str().unwrap();
    let (ok, _, err) = run(&["simulate", p]);
    assert!(!ok && err.contains("--omega"), "{err}");
    let (ok, _, err) = run(&["simulate", p, "--omega", "-0.5"]);
    assert!(!ok && err.contains("-0.5"), "{err}");
    let (ok, _, err) = run(&[
        "simulate",
        p,
        "--omega",
        "0.8",
        "--from-branch",
        "7",
        "--quiet",
    ]);
    assert!(
        !ok && err.contains("--from-branch 7") && err.contains("solution"),
        "{err}"
    );
    // Counts that go into allocations are bounded before any work (no overflow, no abort).
    let huge = "18446744073709551615";
    for (args, named) in [
        (vec!["--samples-per-period", huge], "--samples-per-period"),
        (
            vec![
                "--periods",
                "4294967296",
                "--samples-per-period",
                "4294967296",
            ],
            "--periods",
        ),
        (vec!["--poincare-periods", huge], "--poincare-periods"),
        (vec!["--sweep", "--points", huge], "--points"),
    ] {
        let mut all = vec!["simulate", p, "--omega", "0.8", "--quiet"];
        all.extend(args);
        let t = std::time::Instant::now();
        let (ok, _, err) = run(&all);
        assert!(
            !ok && err.contains(named) && (err.contains("at most") || err.contains("..=")),
            "{err}"
        );
        assert!(t.elapsed().as_secs() < 10, "checked before any work");
    }
}

#[test]
fn simulate_writes_documented_outputs() {
    let d = temp_dir("sim");
    let p = paper_path();
    let (ok, stdout, err) = run(&[
        "simulate",
        p.to_str().unwrap(),
        "--omega",
        "0.8",
        "--periods",
        "2",
        "--samples-per-period",
        "32",
        "--from-branch",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("period-1") && stdout.contains("Floquet"));
    let time = std::fs::read_to_string(d.join("time.csv")).unwrap();
    let header = time.lines().next().unwrap();
    assert_eq!(header.split(',').count(), 1 + 14 + 1);
    assert!(
        header.starts_with("tau,x1,") && header.contains("lambda_dot") && header.ends_with(",p")
    );
    assert_eq!(time.lines().count(), 1 + 2 * 32 + 1);
    assert!(
        std::fs::read_to_string(d.join("poincare.csv"))
            .unwrap()
            .lines()
            .count()
            > 10
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("steady.json")).unwrap()).unwrap();
    for k in [
        "lambda_min",
        "lambda_max",
        "lambda_mean",
        "lambda_amp1",
        "separations_per_period",
    ] {
        assert!(j[k].is_number(), "{k}");
    }
    assert_eq!(j["period"], 1);
    assert_eq!(j["impact"], 0);
    assert_eq!(j["stable"], true);
    assert_eq!(j["floquet_multipliers"].as_array().unwrap().len(), 14);
    assert!(j["lambda_min"].as_f64().unwrap() < j["lambda_max"].as_f64().unwrap());
}

#[test]
fn simulate_ramp_and_sweep_validation() {
    let d = temp_dir("ramp");
    let p = paper_path();
    let (ok, _, err) = run(&[
        "simulate",
        p.to_str().unwrap(),
        "--sweep",
        "--points",
        "6",
        "--quiet",
        "--set",
        "sweep.omega_min=0.3",
        "--set",
        "sweep.omega_max=0.5",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let ramp = std::fs::read_to_string(d.join("ramp.csv")).unwrap();
    assert!(ramp.starts_with("direction,omega,period,lambda_min,lambda_max"));
    assert_eq!(ramp.lines().count(), 1 + 12);
    let (ok, stdout, err) = run(&[
        "sweep",
        p.to_str().unwrap(),
        "--validate",
        "4",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(stdout.contains("validation (4 points"), "{stdout}");
    let v = std::fs::read_to_string(d.join("validation.csv")).unwrap();
    assert!(v.starts_with("omega,hbm_lambda_min,hbm_lambda_max,hbm_lambda_amp,td_lambda_min"));
    assert_eq!(v.lines().count(), 5);
    assert!(d.join("sweep.png").exists() && d.join("sweep.svg").exists());
}

#[test]
fn optimise_writes_a_verified_report() {
    let d = temp_dir("opt");
    let p = paper_path();
    let out = gearopt()
        .args([
            "optimise",
            p.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
            "--seed",
            "1",
            "--set",
            "design.map_grid=\"41x7\"",
            "--set",
            "design.chart_grid=\"7x4\"",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("recommended: b = ") && stdout.contains("safe b ∈"),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(j["status"], "recommended");
    for v in ["b", "fpm"] {
        assert!(j["recommended"][v].is_number(), "{v}");
    }
    // Which form decided, which proposed.
    assert_eq!(j["decided_by"]["method"], "aft");
    assert_eq!(j["decided_by"]["harmonics"], 9);
    assert_eq!(j["proposed_by"]["method"], "df");
    assert!(j["metrics"]["verdict"]["safe"].as_bool().unwrap());
    assert!(!j["ranges"]["intervals"].as_array().unwrap().is_empty());
    assert_eq!(j["ranges"]["scenarios"].as_array().unwrap().len(), 5);
    // 5 band points in each of the 5 scenarios.
    assert_eq!(j["verification"].as_array().unwrap().len(), 25);
    assert!(j["verified"].as_bool().unwrap());
    assert!(j["recommendation"]["explanation"]
        .as_str()
        .unwrap()
        .contains("nearest boundary"));
    assert!(!j["history"].as_array().unwrap().is_empty());
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(
        md.contains("## Recommendation")
            && md.contains("## Safe backlash")
            && md.contains("![design_map.png](design_map.png)")
            && md.contains("![design_chart.png](design_chart.png)"),
        "{md}"
    );
    for f in [
        "design_map.png",
        "design_chart.png",
        "design_response.png",
        "design_response.svg",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    // Its own names: no other command's outputs are written.
    assert!(!d.join("sweep.png").exists() && !d.join("map.png").exists());
}

#[test]
fn optimise_reports_infeasibility_with_its_own_exit_code() {
    let d = temp_dir("infeasible");
    let f = d.join("p.toml");
    std::fs::write(
        &f,
        "[operating]\nomega_lo = 0.60\nomega_hi = 0.66\n[design]\nparticles = 4\niterations = 2\n\
         candidates = 1\nmap_grid = \"21x3\"\nchart_grid = \"3x3\"\n[design.variables]\nb = [0.95, 1.0]\nfpm = [0.45, 0.5]\n",
    )
    .unwrap();
    let out = gearopt()
        .args([
            "optimise",
            f.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(3),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("infeasible") && stdout.contains("band_state"),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(j["status"], "infeasible");
    assert!(j["recommended"].is_null());
    assert!(j["binding"]["explanation"]
        .as_str()
        .unwrap()
        .contains("band_state"));
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("No design meets the constraints"));
}

#[test]
fn design_problems_are_validated() {
    let (ok, err) = sweep_text("nodesign", "[design.variables]\nb = [0.1, 2.0]\n", &[]);
    assert!(!ok && err.contains("operating"), "{err}");
    let (ok, err) = sweep_text(
        "badvar",
        "[operating]\nomega_lo = 0.5\nomega_hi = 0.6\n[design.variables]\nbacklash = [0.1, 2.0]\n",
        &[],
    );
    assert!(
        !ok && err.contains("backlash") && err.contains("fpm"),
        "{err}"
    );
    let (ok, err) = sweep_text(
        "badbound",
        "[operating]\nomega_lo = 0.5\nomega_hi = 0.6\n[design.variables]\nb = [-0.1, 2.0]\n",
        &[],
    );
    assert!(
        !ok && err.contains("design.variables.b") && err.contains("-0.1"),
        "{err}"
    );
    // A sweep that does not cover its range says so (and in sweep_summary.json); a step cap that
    // cannot move the branch is rejected, its value shown as typed.
    let (ok, err) = sweep_text("cover", "", &["--set", "sweep.omega_min=0.6"]);
    assert!(
        ok && err.contains("warning:") && err.contains("not covered: [0.633"),
        "{err}"
    );
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(
            std::env::temp_dir()
                .join(format!("gearopt-cli-cover-{}", std::process::id()))
                .join("out/sweep_summary.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(s["coverage"]["missing"][0][1], 2.0);
    let (ok, err) = sweep_text("cap", "", &["--set", "continuation.max_domega=1e-300"]);
    assert!(
        !ok && err.contains("continuation.max_domega = 1e-300") && err.contains(">= 1e-9"),
        "{err}"
    );
    // A check across keys broken by a --set names the --set first, then the file's key.
    let f = temp_dir("crosskey").join("p.toml");
    std::fs::write(&f, "[operating]\nomega_lo = 0.5\nomega_hi = 0.6\n").unwrap();
    let (ok, _, err) = run(&[
        "safe-range",
        f.to_str().unwrap(),
        "--set",
        "operating.omega_lo=0.7",
    ]);
    assert!(
        !ok && err.contains("--set operating.omega_lo=0.7: operating.omega_hi = 0.6")
            && err.contains("line 3"),
        "{err}"
    );
    // Speeds in rpm need a physical pair to convert them.
    let (ok, _, err) = run(&[
        "safe-range",
        f.to_str().unwrap(),
        "--set",
        "operating.rpm_lo=100",
    ]);
    assert!(
        !ok && err.contains("--set operating.rpm_lo=100") && err.contains("no [gear] section"),
        "{err}"
    );
    // A reversed pair is shown whole; a list of the wrong length says how long it is.
    let (ok, err) = sweep_text(
        "reversed",
        "[operating]\nomega_lo = 0.5\nomega_hi = 0.6\n[design.variables]\nb = [2.0, 0.1]\n",
        &[],
    );
    assert!(
        !ok && err.contains("design.variables.b") && err.contains("[2, 0.1] is reversed"),
        "{err}"
    );
    let (ok, err) = sweep_text(
        "length",
        "[model]\nsupport_k_pinion = [1.0, 2.0, 3.0, 4.0]\n",
        &[],
    );
    assert!(
        !ok && err.contains("model.support_k_pinion")
            && err.contains("a list of 4 entries")
            && err.contains("3 values"),
        "{err}"
    );
    let d = temp_dir("band");
    let f = d.join("p.toml");
    std::fs::write(&f, "[operating]\nomega_lo = 0.5\nomega_hi = 2.5\n").unwrap();
    let (ok, _, err) = run(&["safe-range", f.to_str().unwrap()]);
    assert!(!ok && err.contains("swept range"), "{err}");
}

#[test]
fn safe_range_prints_and_writes_intervals() {
    let d = temp_dir("safe");
    let p = paper_path();
    let (ok, stdout, err) = run(&[
        "safe-range",
        p.to_str().unwrap(),
        "--fpm",
        "0.6",
        "--b-range",
        "0.1,1.5",
        "--set",
        "design.tolerances={}",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        stdout.contains("safe b ∈ [")
            && stdout.contains("min contact margin")
            && stdout.contains("decided by aft H = 9")
            && stdout.contains("time integration:"),
        "{stdout}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("safe_range.json")).unwrap()).unwrap();
    assert_eq!(j["fpm"], 0.6);
    assert_eq!(j["ranges"]["b_range"][1], 1.5);
    assert_eq!(j["ranges"]["decided_by"]["method"], "aft");
    let iv = j["ranges"]["intervals"].as_array().unwrap();
    assert!(!iv.is_empty());
    assert!(iv[0]["lo_bounded_by"].is_string() && iv[0]["hi_end"]["kind"].is_string());
    // The scan's ends are named for where they come from: here the --b-range given.
    assert_eq!(iv[0]["lo_end"]["kind"], "design_bound", "{}", iv[0]);
    assert_eq!(iv[0]["lo_end"]["by"], "scan");
    assert!(
        stdout.contains("from: end of the scan b = 0.10000"),
        "{stdout}"
    );
    assert!(!j["ranges"]["time_domain"].as_array().unwrap().is_empty());
    // The error names the flag as typed (not the key it sets).
    let (ok, _, err) = run(&["safe-range", p.to_str().unwrap(), "--b-range", "2,1"]);
    assert!(
        !ok && err.contains("--b-range 2,1") && err.contains("0 < LO < HI"),
        "{err}"
    );
    let (ok, _, err) = run(&["safe-range", p.to_str().unwrap(), "--b-range", "0.5,2e6"]);
    assert!(
        !ok && err.contains("--b-range = 2000000") && err.contains("a valid b"),
        "{err}"
    );
    // A scan reaching below the pair's minimum backlash is refused before any work; without b
    // as a design variable the default scan starts at the minimum, and says so.
    let diff = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
    // A small safe-range of the differential with the given flags: its stdout and JSON.
    let small = |name: &str, flags: &[&str]| {
        let out = d.join(name);
        let mut args = vec!["safe-range", diff.to_str().unwrap()];
        args.extend_from_slice(flags);
        args.extend_from_slice(&[
            "--set",
            "gear.load_cases_nm=[]",
            "--set",
            "design.tolerances={}",
            "--set",
            "design.verify_points=3",
            "--grid",
            "3",
            "--tol",
            "1e-2",
            "--out",
            out.to_str().unwrap(),
        ]);
        let (ok, stdout, err) = run(&args);
        assert!(ok, "{err}");
        let text = std::fs::read_to_string(out.join("safe_range.json")).unwrap();
        (
            stdout,
            serde_json::from_str::<serde_json::Value>(&text).unwrap(),
        )
    };
    let (stdout, j) = small(
        "floor",
        &["--set", "design.variables={torque_nm=[60.0, 120.0]}"],
    );
    let iv = &j["ranges"]["intervals"][0];
    assert_eq!(iv["lo_end"]["by"], "minimum_backlash", "{iv}");
    assert!((iv["lo"].as_f64().unwrap() - 0.762).abs() < 1e-9, "{iv}");
    assert!(
        stdout.contains("from: minimum backlash b = 0.76200 (gear.backlash_min_um)"),
        "{stdout}"
    );
    // The scan in µm, the pair's measure: its b range is the µm range converted (b_c = 100 µm
    // per unit of b here); below the minimum, or with --b-range, refused.
    let (_, j) = small("um", &["--backlash-um", "80,150"]);
    let r = &j["ranges"]["b_range"];
    assert!(
        (r[0].as_f64().unwrap() - 0.8).abs() < 1e-9 && (r[1].as_f64().unwrap() - 1.5).abs() < 1e-9,
        "{r}"
    );
    let diff = diff.to_str().unwrap();
    let um = ["--backlash-um", "50,200"];
    refused(
        &["safe-range", diff, um[0], um[1]],
        &["--backlash-um = 50", "76.2 µm"],
    );
    refused(
        &["safe-range", p.to_str().unwrap(), um[0], um[1]],
        &["needs the pair's conversion"],
    );
    refused(
        &["safe-range", diff, "--b-range", "0.5,2"],
        &["--b-range = 0.5", "76.2 µm"],
    );
    // Negative numbers reach the range check (not clap's "unexpected argument").
    for (flag, v) in [("--tol", "-1"), ("--grid", "-5")] {
        let (ok, _, err) = run(&["safe-range", p.to_str().unwrap(), flag, v]);
        assert!(
            !ok && err.contains(flag) && !err.contains("unexpected argument"),
            "{err}"
        );
    }
    // Without static load there is no contact solution at Ω_min: every deciding sweep fails,
    // so the ranges written cannot be trusted and the exit code says so.
    let out = d.join("unloaded");
    let r = gearopt()
        .args([
            "safe-range",
            p.to_str().unwrap(),
            "--fpm",
            "0",
            "--grid",
            "3",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(1), "{err}");
    assert!(
        err.contains("3 of 3 deciding sweeps failed") && err.contains("Ω = 0.05"),
        "{err}"
    );
    assert!(out.join("safe_range.json").exists());
}

#[test]
fn convert_and_physical_outputs() {
    let d = temp_dir("convert");
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
    let (ok, stdout, err) = run(&["convert", p.to_str().unwrap(), "--out", d.to_str().unwrap()]);
    assert!(ok, "{err}");
    for q in [
        "δ1",
        "r_b1",
        "m_e",
        "k_m",
        "ω_n",
        "fpm",
        "AGMA recommended backlash",
    ] {
        assert!(stdout.contains(q), "{q}: {stdout}");
    }
    let model = std::fs::read_to_string(d.join("differential.model.toml")).unwrap();
    assert!(
        model.contains("[model]") && !model.lines().any(|l| l.trim() == "[gear]"),
        "{model}"
    );
    assert!(
        model.contains("omega_lo") && !model.contains("rpm_lo"),
        "{model}"
    );
    // The converted file runs as a non-dimensional problem.
    let (ok, _, err) = run(&[
        "sweep",
        d.join("differential.model.toml").to_str().unwrap(),
        "--set",
        "sweep.omega_max=0.3",
        "--quiet",
        "--out",
        d.join("nondim").to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    // The physical problem's outputs carry physical columns beside the non-dimensional ones.
    let (ok, _, err) = run(&[
        "sweep",
        p.to_str().unwrap(),
        "--set",
        "sweep.omega_max=0.3",
        "--quiet",
        "--out",
        d.join("phys").to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let csv = std::fs::read_to_string(d.join("phys/branch.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for c in [
        "omega",
        "pinion_rpm",
        "mesh_hz",
        "lambda_amp_um",
        "mesh_force_max_n",
        "dynamic_factor",
    ] {
        assert!(header.split(',').any(|h| h == c), "{c}: {header}");
    }
    let plain = std::fs::read_to_string(d.join("nondim/branch.csv")).unwrap();
    assert!(!plain.lines().next().unwrap().contains("pinion_rpm"));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("phys/sweep_summary.json")).unwrap())
            .unwrap();
    assert!(j["physical"]["max_dynamic_factor"].as_f64().unwrap() > 1.0);
    // The printed summary gives the peak's pinion speed and amplitude in µm beside Ω and λa:
    // the values of sweep_summary.json (its `peak` and its `physical` block).
    let (ok, stdout, err) = run(&[
        "sweep",
        p.to_str().unwrap(),
        "--set",
        "sweep.omega_max=0.3",
        "--out",
        d.join("phys2").to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let f = |v: &serde_json::Value| v.as_f64().unwrap();
    let want = format!(
        "λa = {:.4} ({:.2} µm) at Ω = {:.6} ({:.0} rpm)",
        f(&j["peak"]["lambda_amp"]),
        f(&j["physical"]["peak_lambda_amp_um"]),
        f(&j["peak"]["omega"]),
        f(&j["physical"]["peak_rpm"])
    );
    assert!(stdout.contains(&want), "`{want}` missing from:\n{stdout}");
    // A non-dimensional problem has nothing to convert.
    let (ok, _, err) = run(&["convert", paper_path().to_str().unwrap()]);
    assert!(!ok && err.contains("[gear]"), "{err}");
}

#[test]
fn out_is_checked_before_any_work() {
    let d = temp_dir("outfile");
    let f = d.join("a-file");
    std::fs::write(&f, "x").unwrap();
    let p = paper_path();
    for cmd in [
        &["sweep"][..],
        &["safe-range"],
        &["optimise"],
        &["map", "--y", "b", "--y-range", "0.5,1"],
    ] {
        let t = std::time::Instant::now();
        let mut args = vec![cmd[0], p.to_str().unwrap(), "--out", f.to_str().unwrap()];
        args.extend(&cmd[1..]);
        let (ok, _, err) = run(&args);
        assert!(
            !ok && err.contains("--out") && err.contains("not a directory"),
            "{cmd:?}: {err}"
        );
        assert!(
            t.elapsed().as_secs_f64() < 2.0,
            "{cmd:?}: checked before computing"
        );
    }
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "x");
}

/// Commands sharing a folder write disjoint names; each run's set is listed in its manifest,
/// written last, which stops matching when a file of the set is replaced (issue 15, item 6).
#[test]
fn commands_share_a_folder_and_each_run_has_a_manifest() {
    use gearopt::io::read_manifest;
    let d = temp_dir("manifest");
    let p = paper_path();
    let p = p.to_str().unwrap();
    let o = d.to_str().unwrap();
    let (ok, _, err) = run(&["sweep", p, "--out", o, "--quiet"]);
    assert!(ok, "{err}");
    let sweep = read_manifest(&d, "sweep").unwrap();
    let (ok, _, err) = run(&[
        "map",
        p,
        "--y",
        "b",
        "--y-range",
        "0.5,1.5",
        "--grid",
        "21x3",
        "--out",
        o,
        "--quiet",
    ]);
    assert!(ok, "{err}");
    let map = read_manifest(&d, "map").unwrap();
    // The map did not touch the sweep's files: its manifest still matches them.
    assert_eq!(read_manifest(&d, "sweep").unwrap(), sweep);
    let names = |m: &gearopt::io::Manifest| -> Vec<String> {
        m.files.iter().map(|f| f.name.clone()).collect()
    };
    assert!(names(&sweep).contains(&"sweep_summary.json".to_string()));
    assert!(names(&map).contains(&"map_summary.json".to_string()));
    assert!(names(&sweep).iter().all(|n| !names(&map).contains(n)));
    // Every file the commands wrote is in a manifest (besides the manifests).
    for e in std::fs::read_dir(&d).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        if !n.ends_with(".manifest.json") {
            assert!(
                names(&sweep).contains(&n) || names(&map).contains(&n),
                "{n}"
            );
        }
    }
    // A file changed in one byte, its size kept, is caught by its hash.
    let csv = d.join("boundaries.csv");
    let mut bytes = std::fs::read(&csv).unwrap();
    let entry = map
        .files
        .iter()
        .find(|f| f.name == "boundaries.csv")
        .unwrap();
    assert_eq!(entry.bytes, bytes.len() as u64);
    assert_eq!(entry.xxh3, format!("{:016x}", gearopt::io::xxh3(&bytes)));
    let last = bytes.len() - 2;
    bytes[last] ^= 1;
    std::fs::write(&csv, &bytes).unwrap();
    assert!(read_manifest(&d, "map").is_err());
    bytes[last] ^= 1;
    std::fs::write(&csv, &bytes).unwrap();
    assert_eq!(read_manifest(&d, "map").unwrap(), map);
    std::fs::write(d.join("map.csv"), "omega,b,n,impacts,label\n").unwrap();
    assert!(read_manifest(&d, "map").is_err());
    // A manifest of an older gearopt (FNV-1a hashes) is refused, saying so.
    let old = r#"{"command": "map", "gearopt": "0.1.0", "files": [{"name": "map.csv", "bytes": 1, "fnv1a": "0000000000000000"}]}"#;
    std::fs::write(d.join("map.manifest.json"), old).unwrap();
    let e = read_manifest(&d, "map").unwrap_err().to_string();
    assert!(e.contains("older gearopt") && e.contains("rerun"), "{e}");
}

/// The manifests' hash is XXH3-64 as the reference C implementation computes it (values from
/// Python's `xxhash` 4.1, which wraps it; inputs of 0, 1, 7, 16, 25, 200, 1 280 and 100 000
/// bytes, each length class a different code path), the value `xxhsum -H3` prints.
#[test]
fn manifest_hash_is_xxh3_64() {
    use gearopt::io::xxh3;
    assert_eq!(xxh3(b""), 0x2d06_8005_38d3_94c2);
    assert_eq!(xxh3(b"a"), 0xe6c6_32b6_1e96_4e1f);
    assert_eq!(xxh3(b"abcdefg"), 0x5a40_dc3f_d44c_052f);
    assert_eq!(xxh3(b"omega,b,n,impact"), 0x8223_f613_7894_2b6d);
    let short: Vec<u8> = (0..200u8).collect();
    assert_eq!(xxh3(&short), 0xf42a_8864_feaf_0703);
    assert_eq!(xxh3(b"omega,b,n,impacts,label\n"), 0xa351_972f_05b5_f912);
    let ramp: Vec<u8> = (0..5).flat_map(|_| 0..=255u8).collect();
    assert_eq!(xxh3(&ramp), 0x4844_b009_e164_352e);
    let long: Vec<u8> = (0..100_000u32).map(|i| ((i * 7 + 3) % 251) as u8).collect();
    assert_eq!(xxh3(&long), 0xd449_c3d3_e190_d6d6);
}

/// A closed stdout (`gearopt sweep … | head -1` after head has exited) is not a panic: the
/// summary is dropped, the files are written and the exit code is that of the work.
#[test]
fn closed_stdout_is_not_a_panic() {
    let dir = temp_dir("closed_stdout");
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = gearopt()
        .args(["sweep", paper_path().to_str().unwrap(), "--out"])
        .arg(&dir)
        .stdout(writer)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
    assert!(dir.join("branch.csv").exists() && dir.join("sweep.manifest.json").exists());
}
