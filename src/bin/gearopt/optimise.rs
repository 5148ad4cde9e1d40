//! `gearopt optimise` and `gearopt safe-range`: design of backlash and load for a safe
//! operating band.

use crate::cli::{load, out_dir, two_numbers, ProblemArgs};
use anyhow::{bail, Result};
use clap::Args;
use gearopt::config::Override;
use gearopt::design::{decide, Proposal, Status};
use gearopt::io::OutputSet;
use gearopt::report::{design as report, design_md};
use std::time::Instant;

/// Exit code when no design can be recommended (infeasible, or none passed verification).
pub const EXIT_NO_DESIGN: i32 = 3;

#[derive(Args, Debug)]
pub struct OptimiseArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// Seed of the global search, 0 ..= 9223372036854775807 (overrides design.seed); equal seeds
    /// give equal results.
    #[arg(long, value_name = "S", allow_hyphen_values = true,
          value_parser = clap::value_parser!(u64).range(0..=i64::MAX as u64))]
    pub seed: Option<u64>,
}

#[derive(Args, Debug)]
pub struct SafeRangeArgs {
    #[command(flatten)]
    pub problem: ProblemArgs,
    /// Static load at which to scan (overrides model.fpm).
    #[arg(long, value_name = "V", allow_hyphen_values = true)]
    pub fpm: Option<f64>,
    /// Backlash range to scan, as b [default: the bounds of design variable b, else 0.1,2.0
    /// starting no lower than gear.backlash_min_um]; a range below that minimum is refused.
    #[arg(long = "b-range", value_name = "LO,HI", allow_hyphen_values = true)]
    pub b_range: Option<String>,
    /// Backlash range to scan in µm, the measure of gear.backlash_um (a [gear] problem only;
    /// instead of --b-range); not below gear.backlash_min_um.
    #[arg(
        long = "backlash-um",
        value_name = "LO,HI",
        allow_hyphen_values = true,
        conflicts_with = "b_range"
    )]
    pub backlash_um: Option<String>,
    /// Scan points (overrides design.safe_grid).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub grid: Option<usize>,
    /// Bisection tolerance of the boundaries (overrides design.safe_tol).
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub tol: Option<f64>,
}

pub fn run_safe_range(a: &SafeRangeArgs) -> Result<i32> {
    let mut extra = Vec::new();
    if let Some(f) = a.fpm {
        extra.push(Override::flag(
            "--fpm",
            &gearopt::check::shown(f),
            "model.fpm",
            f.into(),
        ));
    }
    let b_range = match &a.b_range {
        Some(r) => match two_numbers(r) {
            Some((lo, hi)) if 0.0 < lo && lo < hi => Some((lo, hi)),
            _ => bail!("--b-range {r}: must be LO,HI with 0 < LO < HI (finite numbers)"),
        },
        None => None,
    };
    let problem = load(&a.problem, extra)?;
    let band = problem.band()?;
    let mut d = problem.design_settings();
    if let Some(g) = a.grid {
        if !(3..=10_001).contains(&g) {
            bail!("--grid {g}: must be 3 ..= 10001");
        }
        d.safe_grid = g;
    }
    if let Some(t) = a.tol {
        if !(t.is_finite() && t >= 1e-12) {
            bail!("--tol {t}: must be a finite number >= 1e-12");
        }
        d.safe_tol = t;
    }
    let range = match (b_range, &a.backlash_um) {
        (Some((lo, hi)), _) => problem
            .b_range("--b-range", lo, hi)
            .map_err(|e| anyhow::anyhow!("{e}"))?,
        (None, Some(r)) => {
            let Some((lo, hi)) = two_numbers(r) else {
                bail!("--backlash-um {r}: must be LO,HI in µm (two finite numbers)");
            };
            problem
                .b_range_of_um("--backlash-um", lo, hi)
                .map_err(|e| anyhow::anyhow!("{e}"))?
        }
        (None, None) => d.b_scan(problem.model.b),
    };
    let dir = out_dir(&a.problem, &problem)?;
    let bar = spinner(a.problem.quiet, "safe-range");
    bar.set_message(format!(
        "safe backlash ranges (AFT, H = {}) and time integration",
        d.verify_harmonics
    ));
    let t = Instant::now();
    let proposal = Proposal {
        model: &problem.model,
        b_range: range,
        fixed_b: None,
    };
    let dec = decide(&proposal, &problem.sweep, &band, &d);
    let elapsed = t.elapsed().as_secs_f64() * 1e3;
    bar.finish_and_clear();
    OutputSet::write_all(
        &dir,
        "safe_range",
        &[(
            "safe_range.json",
            report::safe_range_json(&problem, &band, &dec, elapsed)?.into_bytes(),
        )],
    )?;
    if !a.problem.quiet {
        say!(
            "{}",
            report::safe_range_text(&problem, &band, &dec, elapsed)
        );
        sayln!("wrote {}", dir.join("safe_range.json").display());
    }
    Ok(if failed_sweeps(&dec.ranges) { 1 } else { 0 })
}

/// A failed sweep was counted unsafe, so the ranges written cannot be trusted (a study counts
/// the case failed): say so on stderr; whether any failed.
fn failed_sweeps(r: &gearopt::design::safe_range::SafeRanges) -> bool {
    let Some(f) = r.failures.first() else {
        return false;
    };
    eprintln!(
        "error: {} of {} deciding sweeps failed (counted unsafe, so the ranges cannot be \
         trusted); first at b = {} ({}): {}",
        r.failures.len(),
        r.evaluations,
        f.b,
        f.scenario,
        f.error
    );
    true
}

/// A spinner with a message (hidden with --quiet).
fn spinner(quiet: bool, what: &str) -> indicatif::ProgressBar {
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new_spinner()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{spinner}} {what}: {{msg}} ({{elapsed}})"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

pub fn run_optimise(a: &OptimiseArgs) -> Result<i32> {
    let mut extra = Vec::new();
    if let Some(s) = a.seed {
        extra.push(Override::flag(
            "--seed",
            &s.to_string(),
            "design.seed",
            (s as i64).into(),
        ));
    }
    let problem = load(&a.problem, extra)?;
    let band = problem.band()?;
    let Some(design) = problem.design.clone() else {
        bail!(
            "{}: no design problem: add a [design] section with [design.variables]",
            a.problem.problem.display()
        );
    };
    let dir = out_dir(&a.problem, &problem)?;
    let bar = spinner(a.problem.quiet, "optimise");
    let t = Instant::now();
    let out = gearopt::design::optimise(&problem.model, &problem.sweep, &band, &design, &|m| {
        bar.set_message(m.to_string())
    })
    .map_err(|e| {
        anyhow::anyhow!(
            "optimisation of {} failed: {e}",
            a.problem.problem.display()
        )
    })?;
    bar.set_message(format!("pictures (AFT, H = {})", design.verify_harmonics));
    let data = gearopt::design::pictures::pictures(
        &design.model_at(&problem.model, &out.design),
        &problem.sweep,
        &band,
        &design,
        out.decision.as_ref(),
    );
    let pictures = design_md::design_pictures(&problem, &band, &out, &data)?;
    let elapsed = t.elapsed().as_secs_f64() * 1e3;
    bar.finish_and_clear();
    let names: Vec<String> = pictures.iter().map(|(n, _)| n.clone()).collect();
    let md = design_md::report_md(&problem, &band, &design, &out, &names, elapsed);
    let json = report::report_json(&problem, &band, &design, &out, elapsed)?;
    let mut set = OutputSet::begin(&dir, "optimise")?;
    for (name, bytes) in &pictures {
        set.write(name, bytes)?;
    }
    set.write("report.json", json.as_bytes())?;
    set.write("report.md", md.as_bytes())?;
    set.finish()?;
    if !a.problem.quiet {
        say!(
            "{}",
            report::optimise_text(&problem, &design, &out, elapsed)
        );
        sayln!(
            "wrote {}/{{report.json, report.md, {}}}",
            dir.display(),
            names.join(", ")
        );
    }
    if out
        .decision
        .as_ref()
        .is_some_and(|d| failed_sweeps(&d.ranges))
    {
        return Ok(1);
    }
    Ok(if out.status == Status::Recommended {
        0
    } else {
        EXIT_NO_DESIGN
    })
}
