//! Outputs of a study: `results.csv` (one row per case), the line per case of `results.jsonl`,
//! `summary.json`, `report.md` and the trade-off pictures (a coloured grid of a metric over two
//! varied keys, a scatter of two metrics with the non-dominated cases marked).

use super::{fmt_num, to_json, OutputError};
use crate::plot::{
    heatmap_plot, map_plot, scatter_plot, GridLabels, HeatmapPlot, MapPlot, ScatterPlot,
    ScatterPoint,
};
use crate::study::outcome::{larger_is_better, metric_names, non_dominated, ranked, Completeness};
use crate::study::run::{CaseRecord, CaseStatus};
use crate::study::{Analysis, Study};
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write as _;

/// The columns of `results.csv`: case index and id, every varied key, every metric of the
/// study's analyses, status and error.
pub fn columns(study: &Study) -> Vec<String> {
    let mut c = vec!["case".to_string(), "id".to_string()];
    c.extend(study.keys.iter().cloned());
    c.extend(metric_names(&study.analyses).iter().map(|s| s.to_string()));
    if study.analyses.contains(&Analysis::Optimise) {
        if let Some(d) = study.cases.first().and_then(|c| c.problem.design.as_ref()) {
            c.extend(
                d.variables
                    .iter()
                    .map(|v| format!("opt_{}", v.param.name())),
            );
        }
    }
    c.extend(["status", "error", "elapsed_ms"].map(String::from));
    c
}

/// A CSV field: numbers exactly, text quoted when it holds a separator or a quote.
fn field(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::Number(n)) => n.as_f64().map(fmt_num).unwrap_or_default(),
        Some(Value::Bool(b)) => (*b as u8).to_string(),
        Some(Value::String(s)) => quoted(s),
        Some(other) => quoted(&other.to_string()),
    }
}

fn quoted(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

/// The header line of `results.csv`.
pub fn csv_header(study: &Study) -> String {
    columns(study).join(",")
}

/// The `results.csv` line of a record.
pub fn csv_line(study: &Study, r: &CaseRecord) -> String {
    let mut cells = vec![r.index.to_string(), r.id.clone()];
    for k in &study.keys {
        cells.push(field(study.value_of(&r.values, k)));
    }
    let n_fixed = 2 + study.keys.len();
    for c in &columns(study)[n_fixed..] {
        cells.push(match c.as_str() {
            "status" => match r.status {
                CaseStatus::Ok => "ok".into(),
                CaseStatus::Failed => "failed".into(),
            },
            "error" => quoted(r.error.as_deref().unwrap_or("")),
            "elapsed_ms" => format!("{:.0}", r.elapsed_ms),
            m => field(r.metrics.get(m)),
        });
    }
    cells.join(",")
}

/// The whole `results.csv` of records (in case order).
pub fn results_csv(study: &Study, records: &[CaseRecord]) -> String {
    let mut s = csv_header(study);
    s.push('\n');
    for r in records {
        s.push_str(&csv_line(study, r));
        s.push('\n');
    }
    s
}

/// The `results.jsonl` line of a record (no non-finite number: the record holds none).
pub fn json_line(r: &CaseRecord) -> Result<String, OutputError> {
    super::finite::check(r).map_err(|e| OutputError::NonFinite {
        what: "results.jsonl".into(),
        column: e.0,
        row: r.index,
    })?;
    serde_json::to_string(r).map_err(|e| OutputError::Serialise {
        what: "results.jsonl".into(),
        message: e.to_string(),
    })
}

/// The metric the report sorts by: the study's choice, else the first numeric one.
pub fn main_metric(study: &Study) -> String {
    if !study.report.metric.is_empty() {
        return study.report.metric.clone();
    }
    if study.analyses.contains(&Analysis::SafeRange) {
        "robust_width".into()
    } else if study.analyses.contains(&Analysis::Sweep) {
        "peak_amp".into()
    } else {
        "opt_objective".into()
    }
}

/// `summary.json`.
pub fn summary_json(
    study: &Study,
    records: &[CaseRecord],
    c: &Completeness,
    elapsed_ms: f64,
) -> Result<String, OutputError> {
    #[derive(Serialize)]
    struct Range {
        min: f64,
        max: f64,
    }
    #[derive(Serialize)]
    struct Summary<'a> {
        study: &'a str,
        fingerprint: &'a str,
        analyses: &'a [Analysis],
        keys: &'a [String],
        completeness: &'a Completeness,
        metric: String,
        best: Vec<&'a str>,
        non_dominated: Vec<&'a str>,
        ranges: std::collections::BTreeMap<&'static str, Range>,
        elapsed_ms: f64,
    }
    let metric = main_metric(study);
    let mut ranges = std::collections::BTreeMap::new();
    for m in metric_names(&study.analyses) {
        let v: Vec<f64> = records.iter().filter_map(|r| r.number(m)).collect();
        if !v.is_empty() {
            ranges.insert(
                m,
                Range {
                    min: v.iter().copied().fold(f64::INFINITY, f64::min),
                    max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                },
            );
        }
    }
    let best = ranked(records, &metric)
        .into_iter()
        .filter(|r| r.number(&metric).is_some())
        .take(study.report.best)
        .map(|r| r.id.as_str())
        .collect();
    let nd = scatter_points(study, records)
        .map(|(pts, flags)| {
            pts.iter()
                .zip(flags)
                .filter(|(_, f)| *f)
                .map(|(p, _)| p.0.id.as_str())
                .collect()
        })
        .unwrap_or_default();
    to_json(
        "summary.json",
        &Summary {
            study: &study.name,
            fingerprint: &study.fingerprint,
            analyses: &study.analyses,
            keys: &study.keys,
            completeness: c,
            metric,
            best,
            non_dominated: nd,
            ranges,
            elapsed_ms,
        },
    )
}

/// The scatter's two metrics (the study's choice, else two defaults that exist).
fn scatter_metrics(study: &Study) -> Option<[String; 2]> {
    if let Some(s) = &study.report.scatter {
        return Some(s.clone());
    }
    let has = |a| study.analyses.contains(&a);
    match (has(Analysis::Sweep), has(Analysis::SafeRange)) {
        (true, true) => Some(["peak_amp".into(), "robust_width".into()]),
        (false, true) => Some(["clearance".into(), "robust_width".into()]),
        (true, false) => Some(["peak_amp".into(), "contact_margin".into()]),
        _ => None,
    }
}

type Scatter<'a> = (Vec<(&'a CaseRecord, f64, f64)>, Vec<bool>);

/// The records with both scatter metrics, and their non-dominated flags.
fn scatter_points<'a>(study: &Study, records: &'a [CaseRecord]) -> Option<Scatter<'a>> {
    let [mx, my] = scatter_metrics(study)?;
    let pts: Vec<(&CaseRecord, f64, f64)> = records
        .iter()
        .filter_map(|r| Some((r, r.number(&mx)?, r.number(&my)?)))
        .collect();
    if pts.is_empty() {
        return None;
    }
    let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.1, p.2)).collect();
    let flags = non_dominated(&xy, (larger_is_better(&mx), larger_is_better(&my)));
    Some((pts, flags))
}

/// The study's pictures: (file name, PNG bytes, caption).
pub fn pictures(
    study: &Study,
    records: &[CaseRecord],
) -> Result<Vec<(String, Vec<u8>, String)>, OutputError> {
    let plot_err = |what: String| move |e| OutputError::Plot { what, source: e };
    let mut out = Vec::new();
    for (k, (name, plot)) in grid_plots(study, records).into_iter().enumerate() {
        let file = format!("grid_{}.png", k + 1);
        let png = match plot {
            GridPlot::Numeric(h) => {
                heatmap_plot(&h, 1000, 800)
                    .map_err(plot_err(file.clone()))?
                    .0
            }
            GridPlot::Labels(m) => map_plot(&m, 1000, 800).map_err(plot_err(file.clone()))?.0,
        };
        out.push((file, png, name));
    }
    if let (Some((pts, flags)), Some([mx, my])) =
        (scatter_points(study, records), scatter_metrics(study))
    {
        let p = ScatterPlot {
            title: format!("{}: {my} against {mx}", study.name),
            x_label: mx.clone(),
            y_label: my.clone(),
            points: coincident_merged(
                pts.iter()
                    .zip(&flags)
                    .map(|((r, x, y), &h)| (r.index, *x, *y, h)),
            ),
            front_label: "non-dominated".into(),
        };
        let png = scatter_plot(&p, 1000, 800)
            .map_err(plot_err("scatter.png".into()))?
            .0;
        out.push((
            "scatter.png".into(),
            png,
            format!("{my} against {mx}, non-dominated cases marked"),
        ));
    }
    Ok(out)
}

/// Scatter points, cases at the same point (and marking) drawn once and labelled together
/// ("cases 0, 1, 2, … (26)"), so that their labels do not overprint.
fn coincident_merged(cases: impl Iterator<Item = (usize, f64, f64, bool)>) -> Vec<ScatterPoint> {
    let mut groups: Vec<(f64, f64, bool, Vec<usize>)> = Vec::new();
    for (i, x, y, h) in cases {
        match groups.iter_mut().find(|g| g.0 == x && g.1 == y && g.2 == h) {
            Some(g) => g.3.push(i),
            None => groups.push((x, y, h, vec![i])),
        }
    }
    groups
        .into_iter()
        .map(|(x, y, highlighted, ids)| {
            let label = match ids.as_slice() {
                [i] => format!("case {i}"),
                [a, b] => format!("cases {a}, {b}"),
                [a, b, c] => format!("cases {a}, {b}, {c}"),
                [a, b, c, ..] => format!("cases {a}, {b}, {c}, … ({})", ids.len()),
                [] => String::new(),
            };
            ScatterPoint {
                x,
                y,
                label,
                highlighted,
            }
        })
        .collect()
}

enum GridPlot {
    Numeric(HeatmapPlot),
    Labels(MapPlot),
}

/// One grid picture of the main metric over the two grid keys per combination of the other
/// varied keys. Keys with non-numeric values, or fewer than two keys, give none.
fn grid_plots(study: &Study, records: &[CaseRecord]) -> Vec<(String, GridPlot)> {
    let [kx, ky] = match &study.report.grid {
        Some(g) => g.clone(),
        None if study.keys.len() >= 2 => [study.keys[0].clone(), study.keys[1].clone()],
        None => return Vec::new(),
    };
    let value = |r: &CaseRecord, k: &str| study.value_of(&r.values, k).and_then(|v| v.as_f64());
    let axis = |k: &str| {
        let mut v: Vec<f64> = records.iter().filter_map(|r| value(r, k)).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (xs, ys) = (axis(&kx), axis(&ky));
    if xs.is_empty() || ys.is_empty() {
        return Vec::new();
    }
    let others: Vec<&String> = study
        .keys
        .iter()
        .filter(|k| **k != kx && **k != ky)
        .collect();
    let fixed_of = |r: &CaseRecord| -> Vec<String> {
        others
            .iter()
            .map(|k| {
                let v = study.value_of(&r.values, k).map(|v| v.to_string());
                format!("{k} = {}", v.unwrap_or_else(|| "default".into()))
            })
            .collect()
    };
    let mut groups: Vec<Vec<String>> = records.iter().map(fixed_of).collect();
    groups.sort();
    groups.dedup();
    let metric = main_metric(study);
    groups
        .into_iter()
        .map(|g| {
            let cell = |i: usize, j: usize| {
                records.iter().find(|r| {
                    value(r, &kx) == Some(xs[i]) && value(r, &ky) == Some(ys[j]) && fixed_of(r) == g
                })
            };
            let title = if g.is_empty() {
                format!("{}: {metric}", study.name)
            } else {
                format!("{}: {metric} at {}", study.name, g.join(", "))
            };
            let numeric = records.iter().any(|r| r.number(&metric).is_some());
            let mut idx = Vec::with_capacity(xs.len() * ys.len());
            for j in 0..ys.len() {
                for i in 0..xs.len() {
                    idx.push(cell(i, j));
                }
            }
            let plot = if numeric {
                GridPlot::Numeric(HeatmapPlot {
                    title: title.clone(),
                    x_label: kx.clone(),
                    y_label: ky.clone(),
                    x: xs.clone(),
                    y: ys.clone(),
                    values: idx
                        .iter()
                        .map(|r| r.and_then(|r| r.number(&metric)))
                        .collect(),
                    value_label: metric.clone(),
                    marked: Vec::new(),
                })
            } else {
                let labels: GridLabels = idx
                    .iter()
                    .map(|r| {
                        r.and_then(|r| r.metrics.get(&metric))
                            .and_then(Value::as_str)
                            .map(|s| s.split(" [").next().unwrap_or(s).to_string())
                            .filter(|s| !s.is_empty())
                            .unwrap_or_else(|| "?".into())
                    })
                    .collect();
                GridPlot::Labels(MapPlot::new(
                    title.clone(),
                    kx.clone(),
                    ky.clone(),
                    xs.clone(),
                    ys.clone(),
                    labels,
                ))
            };
            (title, plot)
        })
        .collect()
}

/// `report.md`.
pub fn report_md(
    study: &Study,
    records: &[CaseRecord],
    c: &Completeness,
    pictures: &[(String, String)],
    elapsed_ms: f64,
) -> String {
    let metric = main_metric(study);
    let mut s = format!(
        "# gearopt study: {}\n\n{} cases ({} varied key(s): {}), analyses {}; {} recorded, {} \
         failed, {} missing{}; {:.1} s.\n\nEvery safe range and recommendation is decided by the \
         multi-harmonic form with the same definition of safe as `gearopt safe-range` and \
         `optimise` (docs/model.md §12).\n",
        study.name,
        c.expected,
        study.keys.len(),
        study.keys.join(", "),
        study
            .analyses
            .iter()
            .map(|a| a.name())
            .collect::<Vec<_>>()
            .join(", "),
        c.recorded,
        c.failed,
        c.missing.len(),
        if c.duplicated.is_empty() {
            String::new()
        } else {
            format!(", {} duplicated", c.duplicated.len())
        },
        elapsed_ms / 1e3
    );
    let show: Vec<&str> = [
        "robust_ranges",
        "recommended_b",
        "robust_width",
        "peak_amp",
        "band_state",
        "opt_status",
    ]
    .into_iter()
    .filter(|m| metric_names(&study.analyses).contains(m) && *m != metric)
    .collect();
    let _ = writeln!(
        s,
        "\n## Cases by {metric} ({} first)\n\n| case | {} | {metric} | {} |\n|{}",
        if larger_is_better(&metric) {
            "largest"
        } else {
            "smallest"
        },
        study.keys.join(" | "),
        show.join(" | "),
        "---|".repeat(2 + study.keys.len() + show.len())
    );
    for r in ranked(records, &metric) {
        let vals: Vec<String> = study
            .keys
            .iter()
            .map(|k| {
                study
                    .value_of(&r.values, k)
                    .map(|v| v.to_string())
                    .unwrap_or_else(|| "default".into())
            })
            .collect();
        let cell = |m: &str| match r.metrics.get(m) {
            Some(Value::Number(n)) => n.as_f64().map(|x| format!("{x:.4}")).unwrap_or_default(),
            Some(Value::String(t)) => t.clone(),
            Some(Value::Bool(b)) => b.to_string(),
            _ => "—".into(),
        };
        let rest: Vec<String> = show.iter().map(|m| cell(m)).collect();
        let status = if r.status == CaseStatus::Failed {
            format!(" (failed: {})", r.error.as_deref().unwrap_or(""))
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "| {}{status} | {} | {} | {} |",
            r.index,
            vals.join(" | "),
            cell(&metric),
            rest.join(" | ")
        );
    }
    if !c.missing.is_empty() {
        let _ = writeln!(s, "\nMissing cases (not recorded yet): {:?}.", c.missing);
    }
    if !pictures.is_empty() {
        let _ = writeln!(s, "\n## Pictures\n");
        for (file, caption) in pictures {
            let _ = writeln!(s, "{caption}:\n\n![{file}]({file})\n");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::coincident_merged;

    #[test]
    fn coincident_cases_share_one_point_and_label() {
        let cases = [
            (0, 1.0, 2.0, true),
            (1, 1.0, 2.0, true),
            (2, 0.5, 2.0, false),
            (3, 1.0, 2.0, true),
            (4, 1.0, 2.0, true),
            (5, 1.0, 2.0, false),
        ];
        let p = coincident_merged(cases.into_iter());
        assert_eq!(p.len(), 3);
        assert_eq!(p[0].label, "cases 0, 1, 3, … (4)");
        assert!(p[0].highlighted);
        assert_eq!(p[1].label, "case 2");
        assert_eq!((p[2].label.as_str(), p[2].highlighted), ("case 5", false));
    }
}
