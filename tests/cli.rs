//! The command line: bad problem files exit non-zero with a message naming the problem (never a
//! panic); a good one writes the documented files with finite numbers only.

use std::path::PathBuf;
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
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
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
