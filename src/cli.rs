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
    /// Parameter solution domain structure: the state n/I (number of stable solutions / their
    /// impact indices) of every point of a plane Ω × PARAM.
    ///
    /// One continuation in Ω per value of PARAM (rows in parallel), extra starts for isolated
    /// branches, boundaries located on the branches. Writes DIR/map.csv, DIR/boundaries.csv,
    /// DIR/summary.json, DIR/map.png and DIR/map.svg. Plane settings come from the problem
    /// file's [map] section; these options override them.
    Map(MapArgs),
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

#[derive(Args, Debug)]
pub struct MapArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Parameter on the y axis (overrides map.param): b, alpha, fe, fpm, fpv, xi_h, mu1, mu2,
    /// stiffness_phase_deg, error_phase_deg, pressure_angle_deg, pitch_cone_angle_deg,
    /// support_k, support_xi.
    #[arg(long = "y", value_name = "PARAM")]
    pub y: Option<String>,
    /// Range of the y parameter (overrides map.y_range).
    #[arg(long = "y-range", value_name = "LO,HI")]
    pub y_range: Option<String>,
    /// Range of Ω (overrides map.x_range; default: sweep.omega_min, sweep.omega_max).
    #[arg(long = "x-range", value_name = "LO,HI")]
    pub x_range: Option<String>,
    /// Grid points in Ω and in the parameter (overrides map.grid; default 201x101).
    #[arg(long, value_name = "NXxNY")]
    pub grid: Option<String>,
    /// Extra starts per row for isolated branches, 0 to disable (overrides map.extra_starts).
    #[arg(long = "extra-starts", value_name = "K")]
    pub extra_starts: Option<usize>,
}

/// `LO,HI` → the TOML array `[LO, HI]`, with a clear error.
fn range_override(key: &str, flag: &str, v: &str) -> Result<String> {
    let parts: Vec<&str> = v.split(',').map(|s| s.trim()).collect();
    let nums: Option<Vec<f64>> = parts.iter().map(|p| p.parse::<f64>().ok()).collect();
    match nums {
        Some(n) if n.len() == 2 && n.iter().all(|x| x.is_finite()) => Ok(format!(
            "{key}=[{}, {}]",
            crate::io::output::fmt_num(n[0]),
            crate::io::output::fmt_num(n[1])
        )),
        _ => anyhow::bail!("{flag} {v}: expected two finite numbers LO,HI (e.g. 0.1,2.0)"),
    }
}

impl MapArgs {
    fn overrides(&self) -> Result<Vec<String>> {
        let mut v = self.solve.overrides();
        if let Some(y) = &self.y {
            if crate::model::Param::parse(y).is_none() {
                anyhow::bail!(
                    "--y {y}: unknown parameter; allowed: {}",
                    crate::model::Param::all_names()
                );
            }
            v.push(format!("map.param={}", y.trim_start_matches("model.")));
        }
        if let Some(r) = &self.y_range {
            v.push(range_override("map.y_range", "--y-range", r)?);
        }
        if let Some(r) = &self.x_range {
            v.push(range_override("map.x_range", "--x-range", r)?);
        }
        if let Some(g) = &self.grid {
            if crate::io::problem::parse_grid(g).is_none() {
                anyhow::bail!("--grid {g}: expected NXxNY with positive integers, e.g. 801x501");
            }
            v.push(format!("map.grid=\"{g}\""));
        }
        if let Some(k) = self.extra_starts {
            v.push(format!("map.extra_starts={k}"));
        }
        Ok(v)
    }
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
        Command::Map(a) => run_map(&a),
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
    let title = format!(
        "{}: {} (H = {}), {}",
        problem.name,
        problem.sweep.form.name(),
        problem.sweep.form.harmonics(),
        problem.model.describe()
    );
    let (png, svg) = crate::plot::sweep_plot(
        &crate::io::output::sweep_plot_data(&resp, problem.model.b, title, None),
        1200,
        800,
    )
    .map_err(|e| crate::io::output::OutputError::Plot {
        what: "sweep.png".into(),
        source: e,
    })?;
    let files = [
        ("branch.csv", csv.into_bytes()),
        ("summary.json", json.into_bytes()),
        ("sweep.png", png),
        ("sweep.svg", svg.into_bytes()),
    ];
    for (name, bytes) in &files {
        write_atomic(&dir.join(name), bytes)?;
    }
    if !a.problem.quiet {
        print!("{}", describe_sweep(&problem, &resp, elapsed));
        println!(
            "wrote {}/{{branch.csv, summary.json, sweep.png, sweep.svg}}",
            dir.display()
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

#[derive(Serialize)]
struct MapSummary<'a> {
    problem: &'a str,
    param: &'static str,
    grid: MapGrid,
    parameters: Parameters<'a>,
    counts: std::collections::BTreeMap<String, usize>,
    extra_branches: usize,
    extra_starts_per_row: usize,
    failed_rows: Vec<FailedRow>,
    branch_points: usize,
    boundaries: usize,
    elapsed_ms: f64,
    threads: usize,
}

#[derive(Serialize)]
struct MapGrid {
    nx: usize,
    ny: usize,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

#[derive(Serialize)]
struct FailedRow {
    y: f64,
    error: String,
}

fn run_map(a: &MapArgs) -> Result<i32> {
    let problem = load(&a.problem, a.overrides()?)?;
    let Some(cfg) = problem.map.clone() else {
        anyhow::bail!(
            "{}: no map plane: give --y PARAM and --y-range LO,HI, or a [map] section with \
             param and y_range",
            a.problem.problem.display()
        );
    };
    let dir = out_dir(&a.problem, &problem);
    let bar = if a.problem.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(cfg.ny as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} rows, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("map {} × Ω", cfg.param.name()));
    let t = Instant::now();
    let m = crate::map::domain_map(&problem.model, &cfg, &|| bar.inc(1))
        .with_context(|| format!("map of {} failed", a.problem.problem.display()))?;
    let elapsed = t.elapsed().as_secs_f64() * 1e3;
    bar.finish_and_clear();
    let pname = cfg.param.name();
    let failed: Vec<FailedRow> = m
        .rows
        .iter()
        .filter_map(|r| {
            r.error.as_ref().map(|e| FailedRow {
                y: r.y,
                error: e.clone(),
            })
        })
        .collect();
    let summary = MapSummary {
        problem: &problem.name,
        param: pname,
        grid: MapGrid {
            nx: cfg.nx,
            ny: cfg.ny,
            x_range: cfg.x_range,
            y_range: cfg.y_range,
        },
        parameters: Parameters::of(&problem),
        counts: m.counts().into_iter().collect(),
        extra_branches: m.rows.iter().map(|r| r.extra_branches).sum(),
        extra_starts_per_row: cfg.extra.per_row,
        failed_rows: failed,
        branch_points: m.rows.iter().map(|r| r.points).sum(),
        boundaries: m.rows.iter().map(|r| r.boundaries.len()).sum(),
        elapsed_ms: elapsed,
        threads: rayon::current_num_threads(),
    };
    let title = format!(
        "n/I over Ω × {pname} ({}, H = {}); fixed: {}",
        cfg.sweep.form.name(),
        cfg.sweep.form.harmonics(),
        problem.model.describe()
    );
    let (png, svg) = crate::plot::map_plot(
        &crate::io::output::map_plot_data(
            &m,
            "Ω (mesh frequency / natural frequency)",
            pname,
            title,
        ),
        1200,
        900,
    )
    .map_err(|e| crate::io::output::OutputError::Plot {
        what: "map.png".into(),
        source: e,
    })?;
    let files = [
        (
            "map.csv",
            crate::io::output::map_csv(&m, pname)?.into_bytes(),
        ),
        (
            "boundaries.csv",
            crate::io::output::boundaries_csv(&m, pname)?.into_bytes(),
        ),
        (
            "summary.json",
            to_json("summary.json", &summary)?.into_bytes(),
        ),
        ("map.png", png),
        ("map.svg", svg.into_bytes()),
    ];
    for (name, bytes) in &files {
        write_atomic(&dir.join(name), bytes)?;
    }
    if !a.problem.quiet {
        println!(
            "gearopt map: {} × Ω on a {}x{} grid ({}, H = {}) in {:.0} ms, {} branch points, {} extra branches",
            pname,
            cfg.nx,
            cfg.ny,
            cfg.sweep.form.name(),
            cfg.sweep.form.harmonics(),
            elapsed,
            summary.branch_points,
            summary.extra_branches
        );
        for (label, n) in &summary.counts {
            println!("  {label:>8}: {n} points");
        }
        println!(
            "wrote {}/{{map.csv, boundaries.csv, summary.json, map.png, map.svg}}",
            dir.display()
        );
    }
    if !summary.failed_rows.is_empty() {
        eprintln!(
            "warning: {} rows failed (label `?`); see summary.json failed_rows; first: {}",
            summary.failed_rows.len(),
            summary.failed_rows[0].error
        );
    }
    Ok(0)
}
