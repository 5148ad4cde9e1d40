//! `gearopt map`: parameter solution domain structure (docs/model.md §6–7).

use crate::cli::{count_flag, load, out_dir, progress_bar, range_flag, ProblemArgs, SolveArgs};
use anyhow::{Context, Result};
use clap::Args;
use gearopt::config::Override;
use gearopt::io::OutputSet;
use gearopt::report::map as report;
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
    #[arg(long, value_name = "NXxNY", allow_hyphen_values = true)]
    pub grid: Option<String>,
    /// Extra starts per row for isolated branches, 0 to disable (overrides map.extra_starts).
    #[arg(long = "extra-starts", value_name = "K", allow_hyphen_values = true)]
    pub extra_starts: Option<usize>,
}

impl MapArgs {
    fn overrides(&self) -> Result<Vec<Override>> {
        let mut v = self.solve.overrides();
        if let Some(y) = &self.y {
            if gearopt::model::Param::parse(y).is_none() {
                anyhow::bail!(
                    "--y {y}: unknown parameter; allowed: {}",
                    gearopt::model::Param::all_names()
                );
            }
            let name = y.trim_start_matches("model.");
            v.push(Override::flag("--y", y, "map.param", name.into()));
        }
        if let Some(r) = &self.y_range {
            v.push(range_flag("--y-range", r, "map.y_range")?);
        }
        if let Some(r) = &self.x_range {
            v.push(range_flag("--x-range", r, "map.x_range")?);
        }
        if let Some(g) = &self.grid {
            if gearopt::grid::parse_grid(g).is_none() {
                anyhow::bail!("--grid {g}: expected NXxNY with positive integers, e.g. 801x501");
            }
            v.push(Override::flag("--grid", g, "map.grid", g.as_str().into()));
        }
        if let Some(k) = self.extra_starts {
            v.push(count_flag("--extra-starts", k, "map.extra_starts"));
        }
        Ok(v)
    }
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
    let dir = out_dir(&a.problem, &problem)?;
    let bar = progress_bar(
        a.problem.quiet,
        cfg.ny as u64,
        &format!("map {} × Ω", cfg.param.name()),
        "rows",
    );
    let t = Instant::now();
    let m = gearopt::map::domain_map(&problem.model, &cfg, &|| bar.inc(1))
        .with_context(|| format!("map of {} failed", a.problem.problem.display()))?;
    let elapsed = t.elapsed().as_secs_f64() * 1e3;
    bar.finish_and_clear();
    let summary = report::MapSummary::of(&problem, &cfg, &m, elapsed);
    let files = report::map_files(&problem, &cfg, &m, &summary)?;
    OutputSet::write_all(&dir, "map", &files)?;
    if !a.problem.quiet {
        say!("{}", summary.text(&cfg));
        sayln!(
            "wrote {}/{{map.csv, boundaries.csv, map_summary.json, map.png, map.svg}}",
            dir.display()
        );
    }
    if let Some(first) = summary.failed_rows.first() {
        eprintln!(
            "warning: {} rows failed (label `?`); see map_summary.json failed_rows; first: {}",
            summary.failed_rows.len(),
            first.error
        );
    }
    Ok(0)
}
