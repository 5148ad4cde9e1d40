//! The `gearopt` command line: a thin clap front end over the library.

use crate::hbm::{Form, Hbm};
use crate::io::output::{branch_csv, to_json, write_atomic};
use crate::io::problem::{load_problem, Problem};
use crate::sweep::{sweep, FrequencyResponse};
use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use serde::Serialize;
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
    /// Writes DIR/branch.csv (one row per branch point) and DIR/summary.json, and prints a
    /// short summary.
    Sweep(SweepArgs),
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
    #[arg(long, value_name = "H")]
    pub harmonics: Option<usize>,
    /// AFT time samples per period, a power of two (overrides sweep.samples).
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
}

impl SolveArgs {
    /// The options as `--set` overrides, so they go through the problem file's validation.
    fn overrides(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let Some(s) = self.solver {
            v.push(format!(
                "solver.method={}",
                match s {
                    SolverArg::Newton => "newton",
                    SolverArg::Broyden => "broyden",
                }
            ));
        }
        if let Some(m) = self.method {
            v.push(format!(
                "sweep.method={}",
                match m {
                    MethodArg::Df => "df",
                    MethodArg::Aft => "aft",
                }
            ));
        }
        if let Some(h) = self.harmonics {
            v.push(format!("sweep.harmonics={h}"));
        }
        if let Some(n) = self.samples {
            v.push(format!("sweep.samples={n}"));
        }
        v
    }
}

/// Load the problem with `--set` and command-line overrides applied.
pub fn load(args: &ProblemArgs, extra: Vec<String>) -> Result<Problem> {
    let mut set = args.set.clone();
    set.extend(extra);
    Ok(load_problem(&args.problem, &set)?)
}

/// Output directory: `--out` or `out/<problem name>/`.
pub fn out_dir(args: &ProblemArgs, problem: &Problem) -> PathBuf {
    args.out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&problem.name))
}

/// Run the command line; returns the process exit code.
pub fn run(cli: Cli) -> Result<i32> {
    match cli.command {
        Command::Sweep(a) => run_sweep(&a),
    }
}

/// The parameters block of a summary file.
#[derive(Serialize)]
pub struct Parameters<'a> {
    pub model: &'a crate::model::Model,
    pub omega_min: f64,
    pub omega_max: f64,
    pub method: &'static str,
    pub harmonics: usize,
    pub samples: Option<usize>,
    pub solver: &'a crate::solver::SolverSettings,
    pub continuation: &'a crate::continuation::Settings,
}

impl<'a> Parameters<'a> {
    pub fn of(p: &'a Problem) -> Self {
        let cfg = &p.sweep;
        Parameters {
            model: &p.model,
            omega_min: cfg.omega_min,
            omega_max: cfg.omega_max,
            method: cfg.form.name(),
            harmonics: cfg.form.harmonics(),
            samples: match cfg.form {
                Form::Aft { samples, .. } => Some(samples),
                Form::Df => None,
            },
            solver: &cfg.solver,
            continuation: &cfg.continuation,
        }
    }
}

#[derive(Serialize)]
struct SweepSummary<'a> {
    problem: &'a str,
    parameters: Parameters<'a>,
    folds: &'a [crate::sweep::Fold],
    jumps: &'a [crate::sweep::Jump],
    peak: Option<crate::sweep::Peak>,
    impacts: &'a [crate::sweep::ImpactInterval],
    bifurcations: &'a [crate::sweep::Bifurcation],
    stats: crate::sweep::SweepStats,
    elapsed_ms: f64,
}

fn run_sweep(a: &SweepArgs) -> Result<i32> {
    let problem = load(&a.problem, a.solve.overrides())?;
    let dir = out_dir(&a.problem, &problem);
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
    let mut sys = Hbm::new(&problem.model, &problem.sweep.form);
    let csv = branch_csv(&resp, &mut sys)?;
    let summary = SweepSummary {
        problem: &problem.name,
        parameters: Parameters::of(&problem),
        folds: &resp.folds,
        jumps: &resp.jumps,
        peak: resp.peak,
        impacts: &resp.impacts,
        bifurcations: &resp.bifurcations,
        stats: resp.stats,
        elapsed_ms: elapsed,
    };
    let json = to_json("summary.json", &summary)?;
    let branch_path = dir.join("branch.csv");
    let summary_path = dir.join("summary.json");
    write_atomic(&branch_path, csv.as_bytes())?;
    write_atomic(&summary_path, json.as_bytes())?;
    if !a.problem.quiet {
        print!("{}", describe_sweep(&problem, &resp, elapsed));
        println!(
            "wrote {} and {}",
            branch_path.display(),
            summary_path.display()
        );
    }
    Ok(0)
}

/// The human-readable summary printed by `gearopt sweep`.
pub fn describe_sweep(problem: &Problem, r: &FrequencyResponse, elapsed_ms: f64) -> String {
    use std::fmt::Write;
    let cfg = &problem.sweep;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "gearopt sweep: {} ({}, H = {}, {}), Ω ∈ [{}, {}]: {} points in {:.1} ms",
        problem.name,
        cfg.form.name(),
        cfg.form.harmonics(),
        cfg.solver.method.name(),
        cfg.omega_min,
        cfg.omega_max,
        r.stats.points,
        elapsed_ms
    );
    let list = |v: Vec<String>| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(
        s,
        "  folds:        {}",
        list(
            r.folds
                .iter()
                .map(|f| format!("Ω = {:.6} (λa {:.4})", f.omega, f.lambda_amp))
                .collect()
        )
    );
    let _ = writeln!(
        s,
        "  jumps:        {}",
        list(
            r.jumps
                .iter()
                .map(|j| format!("[{:.6}, {:.6}]", j.omega_lo, j.omega_hi))
                .collect()
        )
    );
    match r.peak {
        Some(p) => {
            let _ = writeln!(
                s,
                "  peak:         λa = {:.4} at Ω = {:.6} (stable solutions)",
                p.lambda_amp, p.omega
            );
        }
        None => {
            let _ = writeln!(s, "  peak:         no stable solution on the branch");
        }
    }
    let _ = writeln!(
        s,
        "  impacts:      {}",
        list(
            r.impacts
                .iter()
                .map(|i| format!(
                    "I = {} on [{:.6}, {:.6}]{}",
                    i.index,
                    i.omega_lo,
                    i.omega_hi,
                    if i.stable { "" } else { " (unstable)" }
                ))
                .collect()
        )
    );
    let _ = writeln!(
        s,
        "  bifurcations: {}",
        list(
            r.bifurcations
                .iter()
                .map(|b| format!("{} at Ω = {:.6}", b.kind.name(), b.omega))
                .collect()
        )
    );
    if r.stats.hill_inconsistent > 0 {
        let _ = writeln!(
            s,
            "  warning: Hill exponent selection failed its consistency check at {} points",
            r.stats.hill_inconsistent
        );
    }
    s
}
