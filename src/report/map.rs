//! Outputs of a solution-domain map: `map.csv`, `boundaries.csv`, `map_summary.json`, the
//! picture's data and the text summary.

use super::response::Parameters;
use super::units::Units;
use super::{fmt_num, Cell, OutputError, Table};
use crate::config::Problem;
use crate::map::{DomainMap, MapConfig};
use crate::model::Param;
use serde::Serialize;
use std::fmt::Write as _;

/// `map.csv`: one row per grid point, `omega, <param>, n, impacts, label` (README); for a
/// physical pair also `pinion_rpm` and the parameter's physical value (e.g. `backlash_um`).
pub fn map_csv(m: &DomainMap, param: Param, u: Units) -> Result<String, OutputError> {
    let phys = u.param_physical(param);
    let param = param.name();
    use std::collections::HashMap;
    let check = |v: f64, column: &str| {
        if v.is_finite() {
            Ok(fmt_num(v))
        } else {
            Err(OutputError::NonFinite {
                what: "map.csv".into(),
                column: column.into(),
                row: 0,
            })
        }
    };
    // Grid values and state cells are formatted once and reused.
    let xs: Vec<String> =
        m.xs.iter()
            .map(|&v| check(v, "omega"))
            .collect::<Result<_, _>>()?;
    let mut cells: HashMap<Option<crate::impact::State>, String> = HashMap::new();
    let mut text = String::with_capacity(m.xs.len() * m.ys.len() * 32);
    let _ = write!(text, "omega,{param},n,impacts,label");
    // The physical columns: the speed of every grid Ω, the parameter's value of every row.
    let mut rpm = vec![String::new(); m.xs.len()];
    if let Some(sc) = u.0 {
        let _ = write!(text, ",pinion_rpm");
        for (r, &w) in rpm.iter_mut().zip(&m.xs) {
            *r = format!(",{}", check(sc.rpm_of(w), "pinion_rpm")?);
        }
    }
    if let Some((name, _, _)) = &phys {
        let _ = write!(text, ",{name}");
    }
    text.push('\n');
    for (j, row) in m.rows.iter().enumerate() {
        let y = check(m.ys[j], param)?;
        let yp = match &phys {
            Some((name, _, f)) => format!(",{}", check(f(m.ys[j]), name)?),
            None => String::new(),
        };
        let mut last: Option<(Option<crate::impact::State>, &str)> = None;
        for (i, st) in row.states.iter().enumerate() {
            let cell = match last {
                Some((s, c)) if s == *st => c,
                _ => {
                    let c = cells.entry(*st).or_insert_with(|| match st {
                        Some(s) => format!("{},{},{}", s.n, s.impacts_label(), s.label()),
                        None => "-1,?,?".to_string(),
                    });
                    last = Some((*st, c.as_str()));
                    c.as_str()
                }
            };
            // 400 000 lines: pieces appended, not formatted.
            for piece in [xs[i].as_str(), ",", &y, ",", cell, &rpm[i], &yp, "\n"] {
                text.push_str(piece);
            }
        }
    }
    Ok(text)
}

/// `boundaries.csv`: every state change along every row, located on the branch (for a
/// physical pair also `pinion_rpm`).
pub fn boundaries_csv(m: &DomainMap, param: &str, u: Units) -> Result<String, OutputError> {
    let mut header: Vec<String> = [param, "omega", "kind", "below", "above"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    if u.0.is_some() {
        header.push("pinion_rpm".into());
    }
    let mut t = Table::new("boundaries.csv", header);
    for row in &m.rows {
        for b in &row.boundaries {
            let mut cells = vec![
                Cell::Num(b.y),
                Cell::Num(b.omega),
                Cell::Text(b.kind.to_string()),
                Cell::Text(b.below.clone()),
                Cell::Text(b.above.clone()),
            ];
            if let Some(sc) = u.0 {
                cells.push(Cell::Num(sc.rpm_of(b.omega)));
            }
            t.push(&cells)?;
        }
    }
    Ok(t.into_string())
}

/// The map picture's data.
pub fn map_plot_data(
    m: &DomainMap,
    x_label: &str,
    y_label: &str,
    title: String,
) -> crate::plot::MapPlot {
    let mut labels = crate::plot::GridLabels::with_capacity(m.xs.len() * m.ys.len());
    // A label is made where the state changes along a row, not at every point.
    let mut last: Option<(Option<crate::impact::State>, String)> = None;
    for row in &m.rows {
        for st in &row.states {
            match &last {
                Some((s, l)) if s == st => labels.push(l),
                _ => {
                    let l = st.map(|s| s.label()).unwrap_or_else(|| "?".into());
                    labels.push(&l);
                    last = Some((*st, l));
                }
            }
        }
    }
    let mut p =
        crate::plot::MapPlot::new(title, x_label, y_label, m.xs.clone(), m.ys.clone(), labels);
    // Located boundaries as dots when rows are few enough for dots to read as dots; on dense
    // grids the region edges show them at pixel resolution.
    if m.ys.len() > 1 && m.ys.len() <= 100 {
        p.boundary = m
            .rows
            .iter()
            .flat_map(|r| r.boundaries.iter().map(|b| (b.omega, b.y)))
            .collect();
    }
    p
}

#[derive(Serialize)]
pub struct MapSummary<'a> {
    problem: &'a str,
    param: &'static str,
    grid: MapGrid,
    parameters: Parameters<'a>,
    counts: std::collections::BTreeMap<String, usize>,
    extra_branches: usize,
    extra_starts_per_row: usize,
    pub failed_rows: Vec<FailedRow>,
    branch_points: usize,
    shared_points: usize,
    rows_sharing: usize,
    hill_continued: usize,
    hill_runs_redone: usize,
    boundaries: usize,
    elapsed_ms: f64,
    threads: usize,
}

#[derive(Serialize)]
pub struct MapGrid {
    nx: usize,
    ny: usize,
    x_range: (f64, f64),
    y_range: (f64, f64),
}

#[derive(Serialize)]
pub struct FailedRow {
    pub y: f64,
    pub error: String,
}

impl<'a> MapSummary<'a> {
    /// The summary of a computed map (fields in the README).
    pub fn of(problem: &'a Problem, cfg: &MapConfig, m: &DomainMap, elapsed_ms: f64) -> Self {
        MapSummary {
            problem: &problem.name,
            param: cfg.param.name(),
            grid: MapGrid {
                nx: cfg.nx,
                ny: cfg.ny,
                x_range: cfg.x_range,
                y_range: cfg.y_range,
            },
            parameters: Parameters::of(problem),
            counts: m.counts().into_iter().collect(),
            extra_branches: m.rows.iter().map(|r| r.extra_branches).sum(),
            extra_starts_per_row: cfg.extra.per_row,
            failed_rows: m
                .rows
                .iter()
                .filter_map(|r| {
                    r.error.as_ref().map(|e| FailedRow {
                        y: r.y,
                        error: e.clone(),
                    })
                })
                .collect(),
            branch_points: m.rows.iter().map(|r| r.points).sum(),
            shared_points: m.rows.iter().map(|r| r.shared_points).sum(),
            rows_sharing: m.rows.iter().filter(|r| r.shared_from.is_some()).count(),
            hill_continued: m.rows.iter().map(|r| r.hill_continued).sum(),
            hill_runs_redone: m.rows.iter().map(|r| r.hill_runs_redone).sum(),
            boundaries: m.rows.iter().map(|r| r.boundaries.len()).sum(),
            elapsed_ms,
            threads: rayon::current_num_threads(),
        }
    }

    /// The text summary printed by `gearopt map`.
    pub fn text(&self, cfg: &MapConfig) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "gearopt map: {} × Ω on a {}x{} grid ({}, H = {}) in {:.0} ms, {} branch points \
             computed ({} shared between rows), {} extra branches",
            self.param,
            cfg.nx,
            cfg.ny,
            cfg.sweep.form.name(),
            cfg.sweep.form.harmonics(),
            self.elapsed_ms,
            self.branch_points,
            self.shared_points,
            self.extra_branches
        );
        for (label, n) in &self.counts {
            let _ = writeln!(s, "  {label:>8}: {n} points");
        }
        s
    }
}

/// `map.csv` and `boundaries.csv`.
pub fn map_tables(
    problem: &Problem,
    m: &DomainMap,
    param: Param,
) -> Result<(String, String), OutputError> {
    let u = Units::of(problem);
    Ok((map_csv(m, param, u)?, boundaries_csv(m, param.name(), u)?))
}

/// Every file of `gearopt map` in its order (`map.csv`, `boundaries.csv`, `map_summary.json`,
/// `map.png`, `map.svg`), the pictures and the tables built in parallel.
pub fn map_files(
    problem: &Problem,
    cfg: &MapConfig,
    m: &DomainMap,
    summary: &MapSummary<'_>,
) -> Result<Vec<(&'static str, Vec<u8>)>, OutputError> {
    let (pictures, tables) = rayon::join(
        || map_pictures(problem, cfg, m),
        || map_tables(problem, m, cfg.param),
    );
    let (png, svg) = pictures?;
    let (map_csv, boundaries_csv) = tables?;
    Ok(vec![
        ("map.csv", map_csv.into_bytes()),
        ("boundaries.csv", boundaries_csv.into_bytes()),
        (
            "map_summary.json",
            super::to_json("map_summary.json", summary)?.into_bytes(),
        ),
        ("map.png", png),
        ("map.svg", svg.into_bytes()),
    ])
}

/// The map pictures of `gearopt map` (PNG, SVG).
pub fn map_pictures(
    problem: &Problem,
    cfg: &MapConfig,
    m: &DomainMap,
) -> Result<(Vec<u8>, String), OutputError> {
    let pname = cfg.param.name();
    let title = format!(
        "n/I over Ω × {pname} ({}, H = {}): {}",
        cfg.sweep.form.name(),
        cfg.sweep.form.harmonics(),
        problem.model.describe_except(Some(cfg.param))
    );
    let mut data = map_plot_data(m, "Ω (mesh frequency / natural frequency)", pname, title);
    super::units::Units::of(problem).map_plot(&mut data, cfg.param);
    crate::plot::map_plot(&data, 1200, 900).map_err(|e| OutputError::Plot {
        what: "map.png".into(),
        source: e,
    })
}
