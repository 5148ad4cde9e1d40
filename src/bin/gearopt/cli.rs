//! The `gearopt` command line: a thin clap front end over the library.

use crate::{map, optimise, simulate, study};
use gearopt::config::{load_problem_with, Override, Problem};
use gearopt::hbm::Hbm;
use gearopt::io::OutputSet;
use gearopt::report::response;
use gearopt::response::sweep;

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Nonlinear dynamics and design of straight bevel gear pairs with backlash.
///
/// gearopt solves the 7-DOF straight bevel gear model (backlash, time-varying mesh stiffness,
/// static transmission error, elastic supports) for periodic responses by harmonic balance,
/// follows them with pseudo-arc-length continuation through folds, and classifies every
/// solution by stability (Hill's method) and tooth-impact index.
#[derive(Parser, Debug)]
#[command(name = "gearopt", version, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Frequency response over [omega_min, omega_max]: one continuation branch through every
    /// fold, with stability, impact index, jumps, peak and impact intervals.
    ///
    /// Writes DIR/branch.csv (one row per branch point) and DIR/sweep_summary.json, and prints a
    /// short summary.
    Sweep(SweepArgs),
    /// Parameter solution domain structure: the state n/I (number of stable solutions / their
    /// impact indices) of every point of a plane Ω × PARAM.
    ///
    /// One continuation in Ω per value of PARAM (rows in parallel), extra starts for isolated
    /// branches, boundaries located on the branches. Writes DIR/map.csv, DIR/boundaries.csv,
    /// DIR/map_summary.json, DIR/map.png and DIR/map.svg. Plane settings come from the problem
    /// file's [map] section; these options override them.
    Map(map::MapArgs),
    /// Direct time integration of the 7-DOF equations: steady state at one Ω (from rest or from
    /// a harmonic-balance solution), its time history, Poincaré section and Floquet multipliers;
    /// or, with --sweep, up- and down-ramps in Ω that expose jumps and hysteresis.
    ///
    /// Writes DIR/time.csv, DIR/poincare.csv and DIR/steady.json (or DIR/ramp.csv).
    Simulate(simulate::SimulateArgs),
    /// Design optimisation: choose the [design.variables] (backlash, load, …) so that the
    /// [operating] band is single-valued without tooth impact (state 1/0), with the smallest
    /// weighted peak amplitude, jump and impact widths.
    ///
    /// Particle swarm (seeded) on a penalised objective, trust-region SQP with a clarabel
    /// subproblem, then verification by the multi-harmonic form and time integration; safe
    /// backlash ranges at the recommended load. Writes DIR/report.json, DIR/report.md and
    /// pictures. Exit code 3 when no design can be recommended.
    Optimise(optimise::OptimiseArgs),
    /// Safe and robust backlash ranges at the problem's load: every backlash interval in which
    /// the [operating] band is safe (1/0 with every margin constraint of [design]) in every
    /// scenario of [design.tolerances], decided by the multi-harmonic form, ends located by
    /// bisection and confirmed by time integration, with the recommended backlash.
    ///
    /// Writes DIR/safe_range.json.
    #[command(name = "safe-range")]
    SafeRange(optimise::SafeRangeArgs),
    /// Convert a physical gear pair ([gear]: teeth, mm, N·m, µm) to the non-dimensional model:
    /// prints every derived quantity with its formula and inputs, and writes the equivalent
    /// problem file in non-dimensional form.
    ///
    /// Writes DIR/<problem>.model.toml and DIR/conversion.json.
    Convert(ConvertArgs),
    /// Batch design trade study: run sweep metrics, safe-range and/or optimise on every case
    /// of a grid or list of variants of a base problem, cases in parallel, results appended as
    /// each case finishes (a rerun resumes; a changed study is refused unless --force), shards
    /// of a Slurm job array; `gearopt study merge` joins shard outputs.
    ///
    /// Writes DIR/results.csv, DIR/results.jsonl, DIR/summary.json, DIR/report.md, pictures and
    /// DIR/study.json (what ran into the folder, for resume and merge).
    Study(study::StudyArgs),
}

/// Options shared by every command that reads a problem file.
#[derive(Args, Debug, Clone)]
pub struct ProblemArgs {
    /// Problem file (TOML). See problems/paper.toml for every key with its default.
    pub problem: PathBuf,
    /// Output directory [default: out/<problem file stem>/].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override a problem-file key, e.g. --set model.b=0.5 (repeatable; same validation as the
    /// file).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Newton's method with the analytic Jacobian.
    Newton,
    /// Broyden's quasi-Newton method (rank-one updates; the seed paper's solver).
    Broyden,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// First-order describing-function harmonic balance (the paper's method).
    Df,
    /// Multi-harmonic alternating frequency-time harmonic balance.
    Aft,
}

/// Options that choose the harmonic-balance form and the solver.
#[derive(Args, Debug, Clone)]
pub struct SolveArgs {
    /// Nonlinear solver (overrides solver.method).
    #[arg(long, value_enum)]
    pub solver: Option<SolverArg>,
    /// Harmonic-balance form (overrides sweep.method).
    #[arg(long, value_enum)]
    pub method: Option<MethodArg>,
    /// Number of harmonics for --method aft (overrides sweep.harmonics; 1..=32).
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    pub harmonics: Option<usize>,
    /// AFT time samples per period, a power of two (overrides sweep.samples).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub samples: Option<usize>,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    /// After the sweep, integrate in time from N harmonic-balance solutions spread over the
    /// stable parts of the branch and compare (writes DIR/validation.csv); 1 ..= 10000, at most
    /// every stable point.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub validate: Option<usize>,
}

impl SolveArgs {
    /// The options as overrides of their problem-file keys (errors name the flag).
    pub(crate) fn overrides(&self) -> Vec<Override> {
        let mut v = Vec::new();
        if let Some(s) = self.solver {
            let name = match s {
                SolverArg::Newton => "newton",
                SolverArg::Broyden => "broyden",
            };
            v.push(Override::flag(
                "--solver",
                name,
                "solver.method",
                name.into(),
            ));
        }
        if let Some(m) = self.method {
            let name = match m {
                MethodArg::Df => "df",
                MethodArg::Aft => "aft",
            };
            v.push(Override::flag(
                "--method",
                name,
                "sweep.method",
                name.into(),
            ));
        }
        if let Some(h) = self.harmonics {
            v.push(count_flag("--harmonics", h, "sweep.harmonics"));
        }
        if let Some(n) = self.samples {
            v.push(count_flag("--samples", n, "sweep.samples"));
        }
        v
    }
}

/// A count typed as a flag, as an override of `key`.
pub fn count_flag(flag: &str, n: usize, key: &str) -> Override {
    // Beyond i64 a count is out of every range anyway: checked as the largest TOML integer.
    let value = toml::Value::Integer(i64::try_from(n).unwrap_or(i64::MAX));
    Override::flag(flag, &n.to_string(), key, value)
}

/// `LO,HI` typed as `flag`, as an override of the `[lo, hi]` key `key`.
pub fn range_flag(flag: &str, typed: &str, key: &str) -> Result<Override> {
    match two_numbers(typed) {
        Some((lo, hi)) => Ok(Override::flag(
            flag,
            typed,
            key,
            toml::Value::Array(vec![lo.into(), hi.into()]),
        )),
        None => anyhow::bail!("{flag} {typed}: expected two finite numbers LO,HI (e.g. 0.1,2.0)"),
    }
}

/// `LO,HI` as two finite numbers.
pub fn two_numbers(typed: &str) -> Option<(f64, f64)> {
    let n: Vec<f64> = typed
        .split(',')
        .map(|p| p.trim().parse().ok())
        .collect::<Option<_>>()?;
    match n[..] {
        [lo, hi] if lo.is_finite() && hi.is_finite() => Some((lo, hi)),
        _ => None,
    }
}

/// Load the problem with `--set` and the command's flags applied (flags last).
pub fn load(args: &ProblemArgs, flags: Vec<Override>) -> Result<Problem> {
    let mut all = args
        .set
        .iter()
        .map(|s| Override::set(s))
        .collect::<Result<Vec<_>, _>>()?;
    all.extend(flags);
    Ok(load_problem_with(&args.problem, &all)?)
}

/// Output directory: `--out` or `out/<problem name>/`.
/// The output folder, checked to be a writable directory before any work.
pub fn out_dir(args: &ProblemArgs, problem: &Problem) -> Result<PathBuf> {
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&problem.name));
    gearopt::io::writable_dir(&dir).with_context(|| {
        format!(
            "{} {}: cannot write the outputs there",
            if args.out.is_some() {
                "--out"
            } else {
                "the default output folder"
            },
            dir.display()
        )
    })?;
    Ok(dir)
}

/// Most time-domain checks `sweep --validate` may ask for (each is a steady-state integration).
const MAX_VALIDATE: usize = 10_000;

/// Run the command line; returns the process exit code.
pub fn run(cli: Cli) -> Result<i32> {
    match cli.command {
        Command::Sweep(a) => run_sweep(&a),
        Command::Map(a) => map::run_map(&a),
        Command::Simulate(a) => simulate::run_simulate(&a),
        Command::Optimise(a) => optimise::run_optimise(&a),
        Command::SafeRange(a) => optimise::run_safe_range(&a),
        Command::Convert(a) => run_convert(&a),
        Command::Study(a) => study::run_study(&a),
    }
}

fn run_sweep(a: &SweepArgs) -> Result<i32> {
    if let Some(n) = a.validate.filter(|n| !(1..=MAX_VALIDATE).contains(n)) {
        bail!("--validate {n}: must be an integer 1 ..= {MAX_VALIDATE}");
    }
    let problem = load(&a.problem, a.solve.overrides())?;
    let dir = out_dir(&a.problem, &problem)?;
    let t = Instant::now();
    let resp = sweep(&problem.model, &problem.sweep).with_context(|| {
        format!(
            "sweep of {} failed (method {}, solver {})",
            a.problem.problem.display(),
            problem.sweep.form.name(),
            problem.sweep.solver.method.name()
        )
    })?;
    let elapsed = t.elapsed().as_secs_f64() * 1e3;
    let mut sys = Hbm::new(&problem.model, &resp.form);
    // The pictures and the table are independent and, for a first-order sweep, cost more than
    // the sweep itself: built in parallel.
    let units = gearopt::report::units::Units::of(&problem);
    let (pictures, csv) = rayon::join(
        || response::sweep_pictures(&problem, &resp),
        || response::branch_csv(&resp, &mut sys, units),
    );
    let (png, svg) = pictures?;
    let files = [
        ("branch.csv", csv?.into_bytes()),
        (
            "sweep_summary.json",
            response::sweep_summary_json(&problem, &resp, elapsed)?.into_bytes(),
        ),
        ("sweep.png", png),
        ("sweep.svg", svg.into_bytes()),
    ];
    let mut set = OutputSet::begin(&dir, "sweep")?;
    for (name, bytes) in &files {
        set.write(name, bytes)?;
    }
    if !a.problem.quiet {
        say!("{}", response::sweep_text(&problem, &resp, elapsed));
        sayln!(
            "wrote {}/{{branch.csv, sweep_summary.json, sweep.png, sweep.svg}}",
            dir.display()
        );
    }
    // An incomplete answer is never silent (the summary holds the coverage too).
    let c = &resp.coverage;
    if !c.complete() {
        let (lo, hi) = resp.omega_range;
        let missing: Vec<String> = c
            .missing
            .iter()
            .map(|(a, b)| format!("[{a:.6}, {b:.6}]"))
            .collect();
        let why = format!(
            "the branch from Ω = {lo} covers Ω ∈ [{:.6}, {:.6}] of [{lo}, {hi}] only{}; not \
             covered: {} (start the sweep elsewhere, e.g. --set sweep.omega_min=…, or use a map)",
            c.covered.0,
            c.covered.1,
            if resp.closed {
                " (it closed on itself)"
            } else {
                " (it turned at a fold and left through the bound it started from)"
            },
            missing.join(", ")
        );
        if c.covered.1 - c.covered.0 <= 1e-9 * (hi - lo) {
            bail!("nothing usable: {why}");
        }
        eprintln!("warning: {why}");
    }
    if let Some(n) = a.validate {
        let t = Instant::now();
        let val = gearopt::crosscheck::validate(&problem.model, &sys, &resp, n, &problem.simulate);
        let file = set.path("validation.csv");
        set.write(
            "validation.csv",
            response::validation_csv(&val.points, gearopt::report::units::Units::of(&problem))?
                .as_bytes(),
        )?;
        let checked = val.points.len() + val.failures.len();
        if checked < n {
            eprintln!(
                "warning: --validate {n}: the branch has {checked} stable points; all were checked"
            );
        }
        for (omega, why) in &val.failures {
            eprintln!("warning: validation at Ω = {omega} failed: {why}");
        }
        let ms = t.elapsed().as_secs_f64() * 1e3;
        sayln!(
            "{}",
            response::validation_text(&val, ms, &file.display().to_string())
        );
    }
    set.finish()?;
    Ok(0)
}

/// A progress bar on stderr (hidden with --quiet): `len` items of `unit`.
pub fn progress_bar(quiet: bool, len: u64, prefix: &str, unit: &str) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(len)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{prefix}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} (eta {{eta}})"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    bar
}

#[derive(Args, Debug)]
pub struct ConvertArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
}

fn run_convert(a: &ConvertArgs) -> Result<i32> {
    let problem = load(&a.problem, Vec::new())?;
    let Some(phys) = &problem.physical else {
        anyhow::bail!(
            "{}: no [gear] section: the problem is non-dimensional already",
            a.problem.problem.display()
        );
    };
    let src = std::fs::read_to_string(&a.problem.problem)
        .with_context(|| format!("cannot read {}", a.problem.problem.display()))?;
    let file = gearopt::config::equivalent_model_file(&src, &problem)
        .context("cannot write the equivalent problem file")?;
    let dir = out_dir(&a.problem, &problem)?;
    let model_name = format!("{}.model.toml", problem.name);
    let model_file = dir.join(&model_name);
    let json = gearopt::report::to_json("conversion.json", &phys.conversion)?;
    OutputSet::write_all(
        &dir,
        "convert",
        &[
            (&model_name, file.into_bytes()),
            ("conversion.json", json.into_bytes()),
        ],
    )?;
    if !a.problem.quiet {
        say!(
            "{}",
            gearopt::report::units::conversion_text(&problem, &phys.conversion)
        );
        sayln!(
            "wrote {} and {}",
            model_file.display(),
            dir.join("conversion.json").display()
        );
    }
    Ok(0)
}
