//! Robustness of the command line (issue 15): generated problem files, `--set` values and command
//! lines never make gearopt panic, abort or run past a time bound; an error names the key or flag
//! the user typed (or, for a solver failure, the Ω where it happened); no output file holds a
//! non-finite token. Every reproducer of the issue is kept as a fixed case. The random cases are
//! seeded, so a run is reproducible; a failure prints the shrunk command line.

use gearopt::io::non_finite_token;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// No run may take longer (the debug-profile binary on a busy 2-core machine).
const TIME_LIMIT: Duration = Duration::from_secs(90);

fn paper() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems/paper.toml")
        .display()
        .to_string()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gearopt-fuzz-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What one run did.
struct Outcome {
    /// Exit code; `None` when a signal ended it (an abort).
    code: Option<i32>,
    stderr: String,
}

/// Run gearopt with `args` and `--out out --quiet`; panics (failing the property) on a hang, a
/// signal, a panic message, an unknown exit code or a non-finite token in any file written.
fn run(args: &[String], out: &Path) -> Outcome {
    let _ = std::fs::remove_dir_all(out);
    let mut child = Command::new(env!("CARGO_BIN_EXE_gearopt"))
        .args(args)
        .arg("--out")
        .arg(out)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    });
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > TIME_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("hang: gearopt {} ran past {TIME_LIMIT:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = reader.join().unwrap();
    let line = args.join(" ");
    assert!(
        status.code().is_some(),
        "killed by a signal (abort?): gearopt {line}\n{stderr}"
    );
    assert!(
        !stderr.contains("panicked"),
        "panic: gearopt {line}\n{stderr}"
    );
    let code = status.code();
    assert!(
        matches!(code, Some(0..=4)),
        "exit {code:?}: gearopt {line}\n{stderr}"
    );
    if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            let bytes = std::fs::read(e.path()).unwrap_or_default();
            if let Some((n, token)) = non_finite_token(&bytes) {
                panic!(
                    "`{token}` on line {n} of {}: gearopt {line}",
                    e.path().display()
                );
            }
        }
    }
    // FUZZ_TRACE=1 cargo test --test fuzz -- --nocapture lists every run and its first error line.
    if std::env::var_os("FUZZ_TRACE").is_some() {
        eprintln!(
            "exit {code:?} {:.2}s: {}\n   => {}",
            t.elapsed().as_secs_f64(),
            line.chars().take(140).collect::<String>(),
            stderr
                .lines()
                .next()
                .unwrap_or("")
                .chars()
                .take(260)
                .collect::<String>()
        );
    }
    Outcome { code, stderr }
}

/// An exit-1 error names one of `names`, or is a solver failure that says where (Ω).
fn assert_named(o: &Outcome, names: &[&str], line: &str) {
    if o.code == Some(1) {
        assert!(
            names.iter().any(|n| o.stderr.contains(n)) || o.stderr.contains("Ω"),
            "the error names none of {names:?}: gearopt {line}\n{}",
            o.stderr
        );
    }
}

fn args(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

// ---------------------------------------------------------------------------------------------
// The reproducers of issue 15, each with the exit code and a text the answer must contain.

#[test]
fn every_reproducer_of_the_issue_is_answered_clearly() {
    let p = paper();
    let plane = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems/plane_b.toml")
        .display()
        .to_string();
    let huge = "18446744073709551615";
    let many = format!("model.error_harmonics=[{}]", vec!["0.01"; 5000].join(","));
    fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        base.iter().chain(extra).copied().collect()
    }
    let base = ["simulate", p.as_str(), "--omega", "0.8"];
    let sim = |extra: &[&'static str]| with(&base, extra);
    let cases: Vec<(Vec<&str>, i32, &str)> = vec![
        // 1. counts that went straight into allocations, or ran for ever
        (
            sim(&["--samples-per-period", huge]),
            1,
            "--samples-per-period",
        ),
        (sim(&["--periods", huge]), 1, "--periods"),
        (sim(&["--poincare-periods", huge]), 1, "--poincare-periods"),
        (sim(&["--periods", "1000000000000"]), 1, "--periods"),
        (
            sim(&[
                "--periods",
                "4294967296",
                "--samples-per-period",
                "4294967296",
            ]),
            1,
            "--samples-per-period",
        ),
        (
            vec!["simulate", &p, "--sweep", "--points", huge],
            1,
            "--points",
        ),
        (vec!["safe-range", &p, "--grid", huge], 1, "--grid"),
        (vec!["safe-range", &p, "--grid", "1000000"], 1, "--grid"),
        (
            vec!["map", &plane, "--extra-starts", "1000000"],
            1,
            "--extra-starts",
        ),
        (
            vec![
                "optimise",
                &p,
                "--set",
                "design.iterations=9223372036854775000",
            ],
            1,
            "--set design.iterations=",
        ),
        (
            vec![
                "optimise",
                &p,
                "--set",
                "design.particles=1000",
                "--set",
                "design.iterations=10000",
            ],
            1,
            "core-seconds",
        ),
        (
            vec!["optimise", &p, "--set", "design.chart_grid=\"4001x4001\""],
            1,
            "design.chart_grid",
        ),
        (
            vec!["sweep", &p, "--set", "sweep.samples=1073741824"],
            1,
            "--set sweep.samples=",
        ),
        (
            vec!["sweep", &p, "--set", &many],
            1,
            "model.error_harmonics",
        ),
        // 2. truncated answers
        (
            vec!["sweep", &p, "--set", "sweep.omega_min=0.6"],
            0,
            "not covered",
        ),
        (
            vec!["sweep", &p, "--set", "continuation.max_domega=1e-300"],
            1,
            "continuation.max_domega",
        ),
        // 4. invalid values
        (
            vec!["optimise", &p, "--set", "design.contact_margin_min=nan"],
            1,
            "--set design.contact_margin_min=nan",
        ),
        (
            vec!["optimise", &p, "--set", "design.contact_margin_min=-inf"],
            1,
            "design.contact_margin_min",
        ),
        (
            vec!["optimise", &p, "--set", "design.peak_amp_max=nan"],
            1,
            "design.peak_amp_max",
        ),
        (
            vec!["sweep", &p, "--set", "map.max_angle_deg=nan"],
            1,
            "map.max_angle_deg",
        ),
        (
            vec!["sweep", &p, "--set", "map.extra_amplitude_factors=[-1]"],
            1,
            "map.extra_amplitude_factors",
        ),
        (
            vec!["map", &p, "--y", "xi_h", "--y-range", "0.5,1e308"],
            1,
            "--y-range",
        ),
        // 5. messages that named the wrong thing
        (
            vec!["optimise", &p, "--set", "operating.omega_hi=3"],
            1,
            "--set operating.omega_hi=3",
        ),
        (
            vec!["safe-range", &p, "--set", "sweep.omega_max=0.55"],
            1,
            "--set sweep.omega_max=0.55",
        ),
        (vec!["simulate", &p, "--omega", "-inf"], 1, "--omega -inf"),
        (vec!["map", &plane, "--grid", "-5x3"], 1, "--grid -5x3"),
        (
            vec!["map", &plane, "--y-range", "0.5,0.2"],
            1,
            "--y-range 0.5,0.2",
        ),
        (
            vec!["sweep", &p, "--method", "aft", "--harmonics", "40"],
            1,
            "--harmonics 40",
        ),
        // 7. undamped supports: the singular Ω is named
        (
            vec![
                "sweep",
                &p,
                "--set",
                "model.support_xi=0",
                "--set",
                "sweep.omega_min=1",
            ],
            1,
            "undamped support resonance",
        ),
    ];
    let out = scratch("repro");
    for (v, code, text) in &cases {
        let a = args(v);
        let t = Instant::now();
        let o = run(&a, &out.join("o"));
        let line = a.join(" ");
        assert_eq!(o.code, Some(*code), "gearopt {line}\n{}", o.stderr);
        assert!(
            o.stderr.contains(text),
            "gearopt {line}: no `{text}` in\n{}",
            o.stderr
        );
        // Refusals are immediate: checked before any work.
        if *code == 1 {
            assert!(
                t.elapsed() < Duration::from_secs(20),
                "gearopt {line}: slow refusal"
            );
        }
        assert!(
            !o.stderr.contains("unexpected argument"),
            "{line}: {}",
            o.stderr
        );
    }
    // 3. fixed-length lists: the key and the length, blamed on the file even with a --set.
    let d = scratch("lists");
    for (text, key) in [
        ("[model]\nsupport_k_pinion = [1.0, 2.0, 3.0, 4.0]\n", "model.support_k_pinion"),
        (
            "[operating]\nomega_lo = 0.5\nomega_hi = 0.58\n[design.variables]\nb = [0.1, 1.0, 2.0]\n",
            "design.variables.b",
        ),
    ] {
        let f = d.join("p.toml");
        std::fs::write(&f, text).unwrap();
        let a = args(&["sweep", f.to_str().unwrap(), "--set", "model.b=1"]);
        let o = run(&a, &d.join("o"));
        assert_eq!(o.code, Some(1), "{}", o.stderr);
        assert!(
            o.stderr.contains(key) && o.stderr.contains("p.toml") && !o.stderr.contains("--set"),
            "{}",
            o.stderr
        );
    }
    // 5. --out that is a file, or cannot be created: named, before any work.
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    for bad in [file.clone(), file.join("below")] {
        let o = Command::new(env!("CARGO_BIN_EXE_gearopt"))
            .args(["sweep", &p, "--out"])
            .arg(&bad)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("--out"), "{err}");
    }
}

// ---------------------------------------------------------------------------------------------
// Generated inputs.

/// Keys of every section, with lists and strings among them, and keys that do not exist.
const KEYS: &[&str] = &[
    "model.b",
    "model.alpha",
    "model.fe",
    "model.fpm",
    "model.fpv",
    "model.xi_h",
    "model.mu1",
    "model.support_k",
    "model.support_xi",
    "model.support_k_pinion",
    "model.stiffness_harmonics",
    "model.error_harmonics",
    "model.pressure_angle_deg",
    "model.stiffness_phase_deg",
    "sweep.omega_min",
    "sweep.omega_max",
    "sweep.method",
    "sweep.harmonics",
    "sweep.samples",
    "continuation.ds",
    "continuation.ds_min",
    "continuation.ds_max",
    "continuation.max_domega",
    "continuation.max_steps",
    "solver.max_iter",
    "solver.method",
    "stability.hill_harmonics",
    "map.grid",
    "map.max_angle_deg",
    "map.extra_starts",
    "map.extra_amplitude_factors",
    "operating.omega_lo",
    "operating.omega_hi",
    "design.iterations",
    "design.particles",
    "design.contact_margin_min",
    "design.peak_amp_max",
    "design.safe_grid",
    "design.verify_harmonics",
    "design.variables.b",
    "design.weights.peak_amp",
    "simulate.rtol",
    "model.backlash_mm",
    "nosuch.key",
];

/// Values of the families the fuzz campaign used: huge, negative, tiny, non-finite, of the
/// wrong type, lists of the wrong length or size.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => Just("18446744073709551615".to_string()),
        1 => Just("9223372036854775807".to_string()),
        1 => Just("4294967296".to_string()),
        1 => Just("1e308".to_string()),
        1 => Just("-1e308".to_string()),
        1 => Just("1e-300".to_string()),
        1 => Just("nan".to_string()),
        1 => Just("inf".to_string()),
        1 => Just("-inf".to_string()),
        1 => Just("\"text\"".to_string()),
        1 => Just("true".to_string()),
        1 => Just("[]".to_string()),
        1 => Just("[-1]".to_string()),
        1 => Just("[1.0, 2.0, 3.0, 4.0]".to_string()),
        1 => Just(format!("[{}]", vec!["0.01"; 2000].join(","))),
        // Values inside (or at the edge of) most keys' ranges, so that real work runs too.
        4 => (-1i64..12).prop_map(|v| v.to_string()),
        8 => (0.0f64..2.5).prop_map(|v| format!("{v:.3}")),
        2 => (0.0f64..1.0).prop_map(|v| format!("[{v:.3}, {:.3}, {:.3}]", 2.0 * v, 0.5 + v)),
    ]
}

/// A command of each kind, cheap when its input is valid.
fn command(p: &str) -> impl Strategy<Value = Vec<String>> {
    let p = p.to_string();
    prop_oneof![
        3 => Just(args(&["sweep", &p])),
        1 => Just(args(&["map", &p, "--y", "b", "--y-range", "0.5,1.5", "--grid", "11x3"])),
        1 => Just(args(&[
            "simulate", &p, "--omega", "0.8", "--periods", "2", "--samples-per-period", "8",
            "--poincare-periods", "2",
        ])),
        1 => Just(args(&["safe-range", &p, "--grid", "3"])),
    ]
}

fn config(cases: u32, seed: u64) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        failure_persistence: None,
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config(48, 15))]
    /// `--set KEY=VALUE` (one or two) on any command.
    #[test]
    fn set_values_never_crash_and_errors_name_the_set(
        cmd in command(&paper()),
        sets in proptest::collection::vec((proptest::sample::select(KEYS), value()), 1..3),
    ) {
        let mut a = cmd;
        let mut names = Vec::new();
        for (k, v) in &sets {
            a.push("--set".into());
            a.push(format!("{k}={v}"));
            names.push(format!("--set {k}="));
        }
        let out = scratch("set");
        let o = run(&a, &out);
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        assert_named(&o, &names, &a.join(" "));
        let _ = std::fs::remove_dir_all(&out);
    }
}

proptest! {
    #![proptest_config(config(32, 1515))]
    /// A problem file of one or two generated `key = value` lines.
    #[test]
    fn problem_files_never_crash_and_errors_name_the_key(
        lines in proptest::collection::vec((proptest::sample::select(KEYS), value()), 1..3),
    ) {
        let d = scratch("file");
        let mut text = String::new();
        // The file is named by every error (checked below); besides, the error names a key
        // or section written, or is a TOML error with its line.
        let mut names = vec!["TOML parse error".to_string()];
        for (k, v) in &lines {
            let (section, key) = k.rsplit_once('.').unwrap();
            text.push_str(&format!("[{section}]\n{key} = {v}\n"));
            // The dotted key as the messages write it, or an unknown field as serde quotes it.
            names.push(k.to_string());
            names.push(format!("`{key}`"));
            names.extend(section.split('.').map(|s| format!("[{s}]")));
        }
        let f = d.join("p.toml");
        std::fs::write(&f, &text).unwrap();
        let a = args(&["sweep", f.to_str().unwrap()]);
        let o = run(&a, &d.join("o"));
        if o.code == Some(1) {
            // Every error of a file names the file (a duplicated section is a TOML error).
            prop_assert!(o.stderr.contains("p.toml") || o.stderr.contains("Ω"), "{text}\n{}", o.stderr);
        }
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        assert_named(&o, &names, &text);
        let _ = std::fs::remove_dir_all(&d);
    }
}

/// Flags of every command and their values.
const FLAGS: &[(&str, &str)] = &[
    ("simulate", "--omega"),
    ("simulate", "--periods"),
    ("simulate", "--samples-per-period"),
    ("simulate", "--poincare-periods"),
    ("simulate", "--from-branch"),
    ("map", "--grid"),
    ("map", "--y-range"),
    ("map", "--x-range"),
    ("map", "--extra-starts"),
    ("map", "--harmonics"),
    ("safe-range", "--grid"),
    ("safe-range", "--fpm"),
    ("safe-range", "--b-range"),
    ("safe-range", "--tol"),
    ("sweep", "--harmonics"),
    ("sweep", "--samples"),
    ("sweep", "--validate"),
];

fn flag_value() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("18446744073709551615".to_string()),
        Just("-inf".to_string()),
        Just("nan".to_string()),
        Just("1e308".to_string()),
        Just("-5x3".to_string()),
        Just("0x0".to_string()),
        Just("4001x3".to_string()),
        Just("0.5,1e308".to_string()),
        Just("2,1".to_string()),
        Just("1,nan".to_string()),
        Just("".to_string()),
        Just("-1".to_string()),
        (0u32..4).prop_map(|v| v.to_string()),
    ]
}

proptest! {
    #![proptest_config(config(32, 151515))]
    /// Command lines with a generated flag value: exit 2 (usage) or an error naming the flag.
    #[test]
    fn flags_never_crash_and_errors_name_the_flag(
        i in 0..FLAGS.len(),
        v in flag_value(),
    ) {
        let (cmd, flag) = FLAGS[i];
        let p = paper();
        let mut a = args(&[cmd, &p, flag, &v]);
        match cmd {
            "simulate" if flag != "--omega" => a.extend(args(&["--omega", "0.8"])),
            "simulate" => {}
            "map" => a.extend(args(&["--y", "b"])),
            "safe-range" if flag != "--grid" => a.extend(args(&["--grid", "3"])),
            _ => {}
        }
        if cmd == "map" && flag != "--y-range" {
            a.extend(args(&["--y-range", "0.5,1.5"]));
        }
        if cmd == "map" && flag != "--grid" {
            a.extend(args(&["--grid", "11x3"]));
        }
        if cmd == "simulate" {
            for (f, d) in [("--periods", "2"), ("--samples-per-period", "8"), ("--poincare-periods", "2")] {
                if flag != f {
                    a.extend(args(&[f, d]));
                }
            }
        }
        if cmd == "sweep" && flag != "--validate" {
            a.extend(args(&["--method", "aft"]));
        }
        let out = scratch("flag");
        let o = run(&a, &out);
        assert_named(&o, &[flag], &a.join(" "));
        if o.code == Some(2) {
            prop_assert!(o.stderr.contains(flag), "usage error not naming {flag}: {}", o.stderr);
        }
        let _ = std::fs::remove_dir_all(&out);
    }
}

/// Keys of a physical pair's `[gear]` section (docs/model.md §11).
const GEAR_KEYS: &[&str] = &[
    "gear.z1",
    "gear.z2",
    "gear.module_mm",
    "gear.face_width_mm",
    "gear.pressure_angle_deg",
    "gear.shaft_angle_deg",
    "gear.backlash_um",
    "gear.length_scale_um",
    "gear.torque_nm",
    "gear.load_cases_nm",
    "gear.transmission_error_um",
    "gear.mesh_damping_ratio",
    "gear.support_stiffness_pinion_n_per_m",
    "gear.quality_class",
    "gear.mass_pinion_kg",
    "gear.no_such_key",
];

proptest! {
    #![proptest_config(config(24, 15151515))]
    /// `--set` on the physical differential: errors name the `[gear]` key as typed.
    #[test]
    fn gear_values_never_crash_and_errors_name_the_key(
        k in proptest::sample::select(GEAR_KEYS),
        v in value(),
    ) {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/differential.toml");
        let a = args(&["sweep", p.to_str().unwrap(), "--set", &format!("{k}={v}")]);
        let out = scratch("gear");
        let o = run(&a, &out);
        assert_named(&o, &[&format!("--set {k}=")], &a.join(" "));
        let _ = std::fs::remove_dir_all(&out);
    }
}
