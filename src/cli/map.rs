//! `gearopt map`: parameter solution domain structure (MODEL.md §6–7).

use super::{load, out_dir, Parameters, ProblemArgs, SolveArgs};
use crate::io::output::{to_json, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use serde::Serialize;
use std::time::Instant;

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
    #[arg(long = "y-range", value_name = "LO,HI", allow_hyphen_values = true)]
    pub y_range: Option<String>,
    /// Range of Ω (overrides map.x_range; default: sweep.omega_min, sweep.omega_max).
    #[arg(long = "x-range", value_name = "LO,HI", allow_hyphen_values = true)]
    pub x_range: Option<String>,
    /// Grid points in Ω and in the parameter (overrides map.grid; default 201x101).
    #[arg(long, value_name = "NXxNY")]
    pub grid: Option<String>,
    /// Extra starts per row for isolated branches, 0 to disable (overrides map.extra_starts).
    #[arg(long = "extra-starts", value_name = "K")]
    pub extra_starts: Option<usize>,
}

/// `LO,HI` → the TOML array `[LO, HI]`, with a clear error.
pub(crate) fn range_override(key: &str, flag: &str, v: &str) -> Result<String> {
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

pub fn run_map(a: &MapArgs) -> Result<i32> {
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
        "n/I over Ω × {pname} ({}, H = {}): {}",
        cfg.sweep.form.name(),
        cfg.sweep.form.harmonics(),
        problem.model.describe_except(Some(cfg.param))
    );
    // The pictures and the CSV tables are independent: build them in parallel.
    let (pictures, tables) = rayon::join(
        || {
            crate::plot::map_plot(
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
            })
        },
        || {
            Ok::<_, crate::io::output::OutputError>((
                crate::io::output::map_csv(&m, pname)?,
                crate::io::output::boundaries_csv(&m, pname)?,
            ))
        },
    );
    let (png, svg) = pictures?;
    let (map_csv, boundaries_csv) = tables?;
    let files = [
        ("map.csv", map_csv.into_bytes()),
        ("boundaries.csv", boundaries_csv.into_bytes()),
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
