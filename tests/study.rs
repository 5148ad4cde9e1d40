//! Trade studies (issue 14): a case's result is the single command's, a run killed with
//! SIGKILL at any moment resumes to exactly the full set of whole records, shards merge to the
//! unsharded run, bad case values are rejected before anything runs, failed cases are
//! recorded.

use gearopt::config::load_problem;
use gearopt::design::{decide, DesignConfig, Proposal};
use gearopt::study::run::{run_case, CaseRecord, CaseStatus};
use gearopt::study::Study;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

fn gearopt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gearopt"))
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearopt-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn paper() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml")
}

/// A study of `n_fe × 2` safe-range cases on the paper problem (quick settings).
fn study_file(dir: &Path, fe: &[f64], extra: &str) -> PathBuf {
    let f = dir.join("s.toml");
    let fe: Vec<String> = fe.iter().map(|v| format!("{v}")).collect();
    std::fs::write(
        &f,
        format!(
            "[study]\nbase = \"{}\"\nanalyses = [\"safe_range\"]\n\
             set = [\"design.tolerances={{}}\", \"design.verify_points=3\"]\n\
             [grid]\n\"model.fe\" = [{}]\n\"model.fpm\" = [0.3, 0.6]\n\
             [safe_range]\ngrid = 7\ntol = 1e-2\n{extra}",
            paper().display(),
            fe.join(", ")
        ),
    )
    .unwrap();
    f
}

fn records(dir: &Path) -> Vec<CaseRecord> {
    let text = std::fs::read_to_string(dir.join("results.jsonl")).unwrap_or_default();
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "an unterminated record"
    );
    text.lines()
        .map(|l| serde_json::from_str(l).expect("a whole record"))
        .collect()
}

#[test]
fn a_case_is_the_single_command() {
    let d = temp_dir("single");
    let f = study_file(&d, &[0.2], "");
    let study = Study::load(&f).unwrap();
    assert_eq!(study.cases.len(), 2);
    for case in &study.cases {
        let rec = run_case(&study, case);
        assert_eq!(rec.status, CaseStatus::Ok, "{:?}", rec.error);
        // The same problem through the problem-file path and `--set`, decided directly.
        let fpm = case
            .values
            .iter()
            .find(|(k, _)| k == "model.fpm")
            .unwrap()
            .1
            .clone();
        let p = load_problem(
            &paper(),
            &[
                "design.tolerances={}".into(),
                "design.verify_points=3".into(),
                "model.fe=0.2".into(),
                format!("model.fpm={fpm}"),
            ],
        )
        .unwrap();
        let mut d = p.design.clone().unwrap_or_else(DesignConfig::defaults);
        d.safe_grid = 7;
        d.safe_tol = 1e-2;
        let dec = decide(
            &Proposal {
                model: &p.model,
                b_range: d.b_bounds().unwrap(),
                fixed_b: None,
            },
            &p.sweep,
            &p.operating.unwrap(),
            &d,
        );
        assert_eq!(
            rec.result["safe_range"],
            serde_json::to_value(&dec).unwrap()
        );
    }
}

#[test]
fn a_killed_run_resumes_to_exactly_the_full_set_of_records() {
    let d = temp_dir("resume");
    let f = study_file(&d, &[0.1, 0.2, 0.3], "");
    let out = d.join("out");
    // Kill the study at several moments, each time resuming it.
    for ms in [150u64, 700, 1500] {
        let mut child = gearopt()
            .args([
                "study",
                f.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(ms));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // Whatever is on disk is whole records of distinct cases.
        let r = records(&out);
        let mut ids: Vec<&str> = r.iter().map(|x| x.id.as_str()).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(
            ids.len(),
            r.len(),
            "a duplicated record after a kill at {ms} ms"
        );
    }
    let before = records(&out).len();
    let run = gearopt()
        .args(["study", f.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let err = String::from_utf8_lossy(&run.stderr);
    if before > 0 {
        // The rerun computed only the missing cases.
        assert!(
            err.contains(&format!(
                "{before} cases recorded already, {} to run",
                6 - before
            )),
            "{err}"
        );
    }
    let r = records(&out);
    assert_eq!(r.len(), 6);
    let mut idx: Vec<usize> = r.iter().map(|x| x.index).collect();
    idx.sort();
    assert_eq!(idx, (0..6).collect::<Vec<_>>());
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    // A changed study is refused unless --force.
    let g = study_file(&d, &[0.1, 0.2, 0.25], "");
    let run = gearopt()
        .args([
            "study",
            g.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--force"));
}

#[test]
fn shards_merge_to_the_unsharded_run_and_a_missing_shard_is_reported() {
    let d = temp_dir("shards");
    let f = study_file(&d, &[0.1, 0.3], "");
    let whole = d.join("whole");
    let run = |args: &[&str]| gearopt().args(args).output().unwrap();
    let r = run(&[
        "study",
        f.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let arr = d.join("array");
    for k in 1..=3 {
        let shard = format!("{k}/3");
        let r = run(&[
            "study",
            f.to_str().unwrap(),
            "--out",
            arr.to_str().unwrap(),
            "--shard",
            &shard,
            "--quiet",
        ]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert!(arr.join(format!("shard-{k}-of-3/results.jsonl")).exists());
    }
    let merged = d.join("merged");
    let r = run(&[
        "study",
        "merge",
        arr.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let (mut a, mut b) = (records(&whole), records(&merged));
    a.sort_by_key(|x| x.index);
    b.sort_by_key(|x| x.index);
    assert_eq!(a.len(), 4);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (&x.id, &x.metrics, &x.result),
            (&y.id, &y.metrics, &y.result)
        );
    }
    let strip = |s: String| {
        s.lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        strip(std::fs::read_to_string(whole.join("results.csv")).unwrap()),
        strip(std::fs::read_to_string(merged.join("results.csv")).unwrap()),
        "the tables agree but for the elapsed time"
    );
    // Shards 1 and 2 only: the missing shard's cases are reported.
    let part = d.join("part");
    let r = run(&[
        "study",
        "merge",
        arr.join("shard-1-of-3").to_str().unwrap(),
        arr.join("shard-2-of-3").to_str().unwrap(),
        "--out",
        part.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(4));
    let out = String::from_utf8_lossy(&r.stdout);
    assert!(out.contains("missing: [2]"), "{out}");
}

#[test]
fn bad_case_values_are_rejected_before_the_run_and_failed_cases_are_recorded() {
    let d = temp_dir("bad");
    let f = study_file(&d, &[0.2], "[[cases]]\n\"model.b\" = -1.0\n");
    let r = gearopt()
        .args([
            "study",
            f.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("case 2") && err.contains("model.b"),
        "{err}"
    );
    assert!(!d.join("o/results.jsonl").exists(), "nothing ran");
    // A case whose continuation cannot finish is recorded as failed; the others go on.
    let f = study_file(&d, &[0.2], "[[cases]]\n\"continuation.max_steps\" = 10\n");
    let out = d.join("o2");
    let r = gearopt()
        .args([
            "study",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert_eq!(
        r.status.code(),
        Some(4),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    let recs = records(&out);
    assert_eq!(recs.len(), 3);
    let failed: Vec<&CaseRecord> = recs
        .iter()
        .filter(|x| x.status == CaseStatus::Failed)
        .collect();
    assert_eq!(failed.len(), 1);
    assert_eq!(failed[0].index, 2);
    assert!(failed[0]
        .error
        .as_deref()
        .unwrap_or("")
        .contains("max_steps"));
}

#[test]
fn cases_are_deterministic_whatever_the_thread_count() {
    let d = temp_dir("threads");
    let f = study_file(&d, &[0.3], "");
    let study = Study::load(&f).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    for c in &study.cases {
        let a = run_case(&study, c);
        let b = one.install(|| run_case(&study, c));
        assert_eq!((&a.metrics, &a.result), (&b.metrics, &b.result));
    }
}

/// A study of a physical pair reports backlash in µm and load in N·m beside the
/// non-dimensional columns; each value follows from the definitions of docs/model.md §11
/// (b_c = the nominal backlash half-width, so b = 1 is the nominal 100 µm; n1 = 60·Ω·ωn/(2π·z1)).
#[test]
fn a_physical_study_reports_micrometres_newton_metres_and_rpm() {
    let d = temp_dir("physical");
    let f = d.join("s.toml");
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
    std::fs::write(
        &f,
        format!(
            "[study]\nbase = \"{}\"\nanalyses = [\"sweep\", \"safe_range\"]\n\
             set = [\"design.tolerances={{}}\", \"design.verify_points=3\"]\n\
             [grid]\n\"gear.torque_nm\" = [60.0]\n\
             [safe_range]\ngrid = 5\ntol = 1e-2\n",
            base.display()
        ),
    )
    .unwrap();
    let study = Study::load(&f).unwrap();
    let case = &study.cases[0];
    let rec = run_case(&study, case);
    assert_eq!(rec.status, CaseStatus::Ok, "{:?}", rec.error);
    let m = |k: &str| {
        rec.number(k)
            .unwrap_or_else(|| panic!("{k}: {:?}", rec.metrics))
    };
    let text = |k: &str| rec.metrics[k].as_str().unwrap().to_string();
    assert_eq!(m("torque_nm"), 60.0, "the torque given comes back");
    // Nominal backlash 100 µm is b = 1 (the length scale is its half-width).
    let b = m("recommended_b");
    assert!((m("recommended_backlash_um") - 100.0 * b).abs() < 1e-9 * 100.0);
    let scale = |s: String, k: f64| -> Vec<f64> {
        s.split(|c: char| !(c.is_ascii_digit() || c == '.'))
            .filter(|t| !t.is_empty())
            .map(|t| k * t.parse::<f64>().unwrap())
            .collect()
    };
    let (nd, um) = (
        scale(text("robust_ranges"), 100.0),
        scale(text("robust_ranges_um"), 1.0),
    );
    assert!(!nd.is_empty() && nd.len() == um.len(), "{nd:?} {um:?}");
    for (a, b) in nd.iter().zip(&um) {
        assert!(
            (a - b).abs() < 0.006,
            "robust ranges in µm: {nd:?} vs {um:?}"
        );
    }
    // Pinion speed of the peak from the mesh natural frequency: f_mesh = z1·n1/60 = Ω·ωn/2π.
    let s = &case.problem.physical.as_ref().unwrap().conversion.scales;
    let rpm = 60.0 * m("peak_omega") * s.omega_n_rad_s / (2.0 * std::f64::consts::PI * 15.0);
    assert!(
        (m("peak_rpm") - rpm).abs() < 1e-9 * rpm,
        "{} vs {rpm}",
        m("peak_rpm")
    );
    assert!((m("peak_amp_um") - s.length_scale_um * m("peak_amp")).abs() < 1e-9);
    // The study with the given `[safe_range]` scan, loaded.
    let g = d.join("low.toml");
    let um = |extra: &str| {
        std::fs::write(
            &g,
            format!(
                "[study]\nbase = \"{}\"\nanalyses = [\"safe_range\"]\n\
                 set = [\"design.tolerances={{}}\", \"design.verify_points=3\"]\n\
                 [grid]\n\"gear.torque_nm\" = [60.0]\n[safe_range]\ngrid = 3\ntol = 1e-2\n{extra}",
                base.display()
            ),
        )
        .unwrap();
        Study::load(&g)
    };
    // Refused at load, the error holding every one of `needles`.
    let refused = |extra: &str, needles: &[&str]| {
        let err = um(extra).expect_err(extra).to_string();
        assert!(needles.iter().all(|n| err.contains(n)), "{extra}: {err}");
    };
    // A scan of the study reaching below the pair's minimum backlash, naming case and key.
    let case = "case 0 (gear.torque_nm = 60.0)";
    refused(
        "b_range = [0.5, 2.0]\n",
        &[case, "safe_range.b_range = 0.5", "76.2 µm"],
    );
    // The b range is checked as a backlash scan of each case: its ends valid values of b.
    refused(
        "b_range = [0.8, 2e6]\n",
        &[case, "safe_range.b_range = 2000000", "a valid b"],
    );
    // The range in µm: converted per case, refused below the minimum and beside b_range.
    refused(
        "backlash_um = [50.0, 200.0]\n",
        &["safe_range.backlash_um = 50", "76.2 µm"],
    );
    refused(
        "backlash_um = [80.0, 200.0]\nb_range = [0.8, 2.0]\n",
        &["not both"],
    );
    let study = um("backlash_um = [80.0, 150.0]\n").unwrap();
    let rec = run_case(&study, &study.cases[0]);
    assert_eq!(rec.status, CaseStatus::Ok, "{:?}", rec.error);
    let range = &rec.result["safe_range"]["ranges"]["range"];
    assert!(
        (range[0].as_f64().unwrap() - 0.8).abs() < 1e-9
            && (range[1].as_f64().unwrap() - 1.5).abs() < 1e-9,
        "{range}"
    );
}

/// The table's columns are unique whatever the analyses (the optimise status is not the case
/// status), and a key a listed case does not set shows the base problem's value.
#[test]
fn columns_are_unique_and_unset_keys_show_the_base_value() {
    let d = temp_dir("columns");
    let f = d.join("s.toml");
    std::fs::write(
        &f,
        format!(
            "[study]\nbase = \"{}\"\nanalyses = [\"sweep\", \"safe_range\", \"optimise\"]\n\
             [[cases]]\n\"model.alpha\" = 0.1\n[[cases]]\n\"model.fpv\" = 0.05\n",
            paper().display()
        ),
    )
    .unwrap();
    let study = Study::load(&f).unwrap();
    let cols = gearopt::report::study::columns(&study);
    let mut sorted = cols.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted.len(), cols.len(), "{cols:?}");
    assert!(cols.contains(&"opt_status".to_string()));
    // paper.toml: alpha = 0.2, fpv = 0.
    assert_eq!(study.base_values["model.alpha"], serde_json::json!(0.2));
    assert_eq!(study.base_values["model.fpv"], serde_json::json!(0.0));
    let v = &study.cases[1].values;
    let json: Vec<(String, serde_json::Value)> = v
        .iter()
        .map(|(k, x)| (k.clone(), serde_json::to_value(x).unwrap()))
        .collect();
    assert_eq!(
        study.value_of(&json, "model.alpha"),
        Some(&serde_json::json!(0.2))
    );
    assert_eq!(
        study.value_of(&json, "model.fpv"),
        Some(&serde_json::json!(0.05))
    );
}
