//! `gearopt simulate`: direct time integration (steady state, time history, Poincaré section,
//! Floquet multipliers, up/down ramps in Ω).

use crate::cli::{load, out_dir, ProblemArgs, SolveArgs};
use anyhow::{bail, Context, Result};
use clap::Args;
use gearopt::hbm::{basis, Hbm};
use gearopt::io::OutputSet;
use gearopt::report::timedomain as report;
use gearopt::response::sweep;
use gearopt::timedomain::{self, ramp, state_from_hbm, static_state, Simulator, SteadySettings};
use std::time::Instant;

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    /// Excitation frequency Ω (mesh frequency / natural frequency); required unless --sweep.
    #[arg(long, value_name = "W", allow_hyphen_values = true)]
    pub omega: Option<f64>,
    /// Periods of the steady state written to time.csv.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 4,
        allow_hyphen_values = true
    )]
    pub periods: usize,
    /// Samples per period in time.csv.
    #[arg(
        long = "samples-per-period",
        value_name = "M",
        default_value_t = 128,
        allow_hyphen_values = true
    )]
    pub samples_per_period: usize,
    /// Periods of the stroboscopic (Poincaré) section written to poincare.csv.
    #[arg(
        long = "poincare-periods",
        value_name = "N",
        default_value_t = 128,
        allow_hyphen_values = true
    )]
    pub poincare_periods: usize,
    /// Start from harmonic-balance solution K at Ω (0-based, in branch order; a sweep of the
    /// problem is run first and its solutions at Ω are listed) instead of the static contact
    /// state. Without K: the first.
    #[arg(long = "from-branch", value_name = "K", num_args = 0..=1, default_missing_value = "0")]
    pub from_branch: Option<usize>,
    /// Up-sweep then down-sweep in Ω over [sweep.omega_min, sweep.omega_max] by time
    /// integration alone, each point started from the previous final state; writes ramp.csv.
    #[arg(long)]
    pub sweep: bool,
    /// Number of Ω points of --sweep.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 100,
        allow_hyphen_values = true
    )]
    pub points: usize,
}

pub fn run_simulate(a: &SimulateArgs) -> Result<i32> {
    let problem = load(&a.problem, a.solve.overrides())?;
    let dir = out_dir(&a.problem, &problem)?;
    let model = &problem.model;
    let settings = SteadySettings {
        floquet: true,
        ..problem.simulate
    };
    if a.sweep {
        return run_ramp(a, &problem, &settings, &dir);
    }
    let w = checked_point_args(a)?;
    // The start: the static contact state, or a harmonic-balance solution at Ω.
    let (start, label) = match a.from_branch {
        None => (static_state(model), "static contact state".to_string()),
        Some(k) => {
            let mut cfg = problem.sweep.clone();
            cfg.omega_min = cfg.omega_min.min(w * 0.999);
            cfg.omega_max = cfg.omega_max.max(w * 1.001);
            let resp = sweep(model, &cfg).context("harmonic-balance sweep for --from-branch")?;
            let mut sys = Hbm::new(model, &problem.sweep.form);
            let sols = solutions_at(&resp, &mut sys, w, &cfg.solver);
            if !a.problem.quiet {
                sayln!("harmonic-balance solutions at Ω = {w}:");
                for (i, (lam, stable)) in sols.iter().enumerate() {
                    sayln!(
                        "  {i}: λa = {:.6}, λm = {:.6} ({})",
                        basis::amplitude(lam, 1),
                        lam[0],
                        if *stable { "stable" } else { "unstable" }
                    );
                }
            }
            let Some((lam, stable)) = sols.get(k) else {
                bail!(
                    "--from-branch {k}: the branch has {} solution(s) at Ω = {w} (0-based)",
                    sols.len()
                );
            };
            let x = state_from_hbm(&sys.coordinates(lam, w), w)?;
            (
                x,
                format!(
                    "harmonic-balance solution {k} ({}, λa = {:.6}, {})",
                    problem.sweep.form.name(),
                    basis::amplitude(lam, 1),
                    if *stable { "stable" } else { "unstable" }
                ),
            )
        }
    };
    let t = Instant::now();
    let sim = Simulator::new(model, w, &settings.tolerances)?;
    let steady = sim
        .steady_state(&start, &settings)
        .with_context(|| format!("time integration at Ω = {w} from the {label}"))?;
    let hist = sim.time_history(&steady.final_state, a.periods, a.samples_per_period)?;
    let strobes = sim.poincare(&steady.final_state, a.poincare_periods)?;
    let elapsed = t.elapsed().as_secs_f64() * 1e3;

    let units = gearopt::report::units::Units::of(&problem);
    let time = report::time_csv(&hist, units)?;
    let poin = report::poincare_csv(&strobes, sim.period())?;
    let files = [
        ("time.csv", time.into_bytes()),
        ("poincare.csv", poin.into_bytes()),
        (
            "steady.json",
            report::steady_json(&steady, label.clone(), units)?.into_bytes(),
        ),
    ];
    OutputSet::write_all(&dir, "simulate", &files)?;
    if !a.problem.quiet {
        sayln!(
            "gearopt simulate: Ω = {w} from the {label}: {} in {:.1} ms ({} periods, {} variational)",
            match steady.period {
                Some(k) => format!("period-{k} steady state"),
                None => "no period ≤ 8 (quasi-periodic or chaotic)".into(),
            },
            elapsed,
            steady.periods,
            steady.variational_periods
        );
        sayln!(
            "  λ ∈ [{:.6}, {:.6}], mean {:.6}, first-harmonic amplitude {:.6}, impact I = {}, {:.2} separations/period",
            steady.lambda_min,
            steady.lambda_max,
            steady.lambda_mean,
            steady.lambda_amp,
            steady.impact,
            steady.separations_per_period
        );
        if let Some(f) = &steady.floquet {
            sayln!(
                "  Floquet: largest |μ| = {:.6} ({})",
                f.spectral_radius,
                if f.stable { "stable" } else { "unstable" }
            );
        }
        sayln!(
            "wrote {}/{{time.csv, poincare.csv, steady.json}}",
            dir.display()
        );
    }
    Ok(0)
}

/// The arguments of a single-Ω run, checked before any work (the counts go into allocations
/// and integration time); returns Ω.
fn checked_point_args(a: &SimulateArgs) -> Result<f64> {
    let Some(w) = a.omega else {
        bail!("--omega W is required (or use --sweep for a ramp over the problem's Ω range)");
    };
    if !(w.is_finite() && w > 0.0) {
        bail!("--omega {w}: must be a finite number > 0");
    }
    if a.periods == 0 || a.samples_per_period < 2 {
        bail!("--periods must be >= 1 and --samples-per-period >= 2");
    }
    let max = timedomain::MAX_HISTORY_SAMPLES;
    if a.periods
        .checked_mul(a.samples_per_period)
        .is_none_or(|n| n > max)
    {
        bail!(
            "--periods {} × --samples-per-period {}: at most {max} samples in time.csv \
             (≈ 300 B per row)",
            a.periods,
            a.samples_per_period
        );
    }
    if a.poincare_periods > timedomain::MAX_POINCARE_PERIODS {
        bail!(
            "--poincare-periods {}: at most {} (≈ 0.1 ms of integration per period)",
            a.poincare_periods,
            timedomain::MAX_POINCARE_PERIODS
        );
    }
    Ok(w)
}

/// The harmonic-balance solutions of a branch at Ω, interpolated on the branch and corrected by
/// Newton at Ω, in branch order, with the stability of their segment.
fn solutions_at(
    resp: &gearopt::response::FrequencyResponse,
    sys: &mut Hbm,
    w: f64,
    solver: &gearopt::solver::SolverSettings,
) -> Vec<(Vec<f64>, bool)> {
    resp.solutions_at(w)
        .map(|s| (resp.solve(sys, &s, w, solver).0, s.stable))
        .collect()
}

fn run_ramp(
    a: &SimulateArgs,
    problem: &gearopt::config::Problem,
    settings: &SteadySettings,
    dir: &std::path::Path,
) -> Result<i32> {
    if !(2..=timedomain::MAX_RAMP_POINTS).contains(&a.points) {
        bail!(
            "--points {}: must be 2 ..= {} (each point is two steady states)",
            a.points,
            timedomain::MAX_RAMP_POINTS
        );
    }
    let (lo, hi) = (problem.sweep.omega_min, problem.sweep.omega_max);
    let omegas: Vec<f64> = (0..a.points)
        .map(|i| lo + (hi - lo) * i as f64 / (a.points - 1) as f64)
        .collect();
    let bar = if a.problem.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(2 * a.points as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "ramp [{bar:40}] {pos}/{len} steady states, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let t = Instant::now();
    let r = ramp(
        &problem.model,
        &omegas,
        &static_state(&problem.model),
        settings,
        &|| bar.inc(1),
    )
    .context("time-integration ramp")?;
    bar.finish_and_clear();
    let elapsed = t.elapsed().as_secs_f64();
    OutputSet::write_all(
        dir,
        "simulate_ramp",
        &[(
            "ramp.csv",
            report::ramp_csv(&r, gearopt::report::units::Units::of(problem))?.into_bytes(),
        )],
    )?;
    if !a.problem.quiet {
        let h = r.hysteresis();
        sayln!(
            "gearopt simulate --sweep: {} Ω points up and down in {:.1} s; the ramps differ (hysteresis) at {} points{}",
            a.points,
            elapsed,
            h.omegas.len(),
            h.range()
                .map(|(f, l)| format!(", Ω ∈ [{f:.4}, {l:.4}]"))
                .unwrap_or_default()
        );
        sayln!("wrote {}/ramp.csv", dir.display());
    }
    Ok(0)
}
