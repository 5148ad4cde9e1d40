//! Outputs of a frequency sweep: `branch.csv`, `sweep_summary.json`, the picture's data, the text
//! summary, and `validation.csv` of `sweep --validate`.

use super::units::Units;
use super::{to_json, Cell, OutputError, Table};
use crate::config::Problem;
use crate::crosscheck::{CrossCheck, Validation, Worst};
use crate::hbm::{basis, mesh_force_range, Form, Hbm};
use crate::model::COORDINATES;
use crate::response::FrequencyResponse;
use serde::Serialize;

/// Column names of the harmonic coefficients of a coordinate with `h` harmonics.
pub fn harmonic_columns(name: &str, h: usize) -> Vec<String> {
    let mut v = vec![format!("{name}_m")];
    for k in 1..=h {
        v.push(format!("{name}_cos{k}"));
        v.push(format!("{name}_sin{k}"));
    }
    v
}

/// `branch.csv`: one row per branch point (columns documented in the README); with a physical
/// pair also the speeds, lengths in µm and the mesh force in N.
pub fn branch_csv(
    resp: &FrequencyResponse,
    sys: &mut Hbm,
    u: Units,
) -> Result<String, OutputError> {
    let h = sys.harmonics();
    let mut header: Vec<String> = [
        "omega",
        "lambda_mean",
        "lambda_amp",
        "lambda_min",
        "lambda_max",
        "stable",
        "impact",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for c in COORDINATES {
        header.extend(harmonic_columns(c, h));
    }
    for k in 1..=h {
        header.push(format!("lambda_h{k}"));
    }
    for c in [
        "max_re_exponent",
        "hill_consistent",
        "event",
        "arclength",
        "iterations",
        "mesh_force_max",
        "dynamic_factor",
    ] {
        header.push(c.to_string());
    }
    if u.0.is_some() {
        header.extend(PHYSICAL_BRANCH.iter().map(|c| c.to_string()));
    }
    let mut t = Table::new("branch.csv", header);
    let fpm = resp.model.fpm;
    for p in &resp.points {
        let mut cells = vec![
            Cell::Num(p.omega()),
            Cell::Num(p.lambda_mean()),
            Cell::Num(p.lambda_amp()),
            Cell::Num(p.lambda_min),
            Cell::Num(p.lambda_max),
            Cell::Int(p.stable as i64),
            Cell::Text(p.impact.label().to_string()),
        ];
        for coord in sys.coordinates(p.lambda(), p.omega()) {
            cells.extend(coord.into_iter().map(Cell::Num));
        }
        for k in 1..=h {
            cells.push(Cell::Num(basis::amplitude(p.lambda(), k)));
        }
        cells.push(Cell::Num(p.stability.max_re));
        cells.push(Cell::Int(p.stability.consistent as i64));
        cells.push(Cell::Text(
            p.event.map(|e| e.name()).unwrap_or("").to_string(),
        ));
        cells.push(Cell::Num(p.point.s));
        cells.push(Cell::Int(p.point.iterations as i64));
        let (_, pmax) = mesh_force_range(&resp.model, p.lambda(), p.omega());
        cells.push(Cell::Num(pmax));
        cells.push(match fpm > 0.0 {
            true => Cell::Num(pmax / fpm),
            false => Cell::Text(String::new()),
        });
        if let Some(sc) = u.0 {
            cells.extend(
                [
                    sc.rpm_of(p.omega()),
                    sc.mesh_hz_of(p.omega()),
                    sc.um_of(p.lambda_amp()),
                    sc.um_of(p.lambda_min),
                    sc.um_of(p.lambda_max),
                    sc.newton_of(pmax),
                ]
                .map(Cell::Num),
            );
        }
        t.push(&cells)?;
    }
    Ok(t.into_string())
}

/// The physical columns of `branch.csv`.
pub const PHYSICAL_BRANCH: [&str; 6] = [
    "pinion_rpm",
    "mesh_hz",
    "lambda_amp_um",
    "lambda_min_um",
    "lambda_max_um",
    "mesh_force_max_n",
];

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

/// The sweep summary in physical units (a physical pair).
#[derive(Serialize)]
struct PhysicalSummary<'a> {
    scales: &'a crate::units::Scales,
    folds_rpm: Vec<f64>,
    jumps_rpm: Vec<RpmInterval>,
    peak_rpm: Option<f64>,
    peak_lambda_amp_um: Option<f64>,
    impacts_rpm: Vec<RpmImpact>,
    /// Largest dynamic factor K_v over the stable solutions of the branch.
    max_dynamic_factor: Option<f64>,
    /// Largest mesh force over the stable solutions, N.
    max_mesh_force_n: f64,
}

/// A jump's pinion-speed interval (the `jumps` entry in rpm).
#[derive(Serialize)]
struct RpmInterval {
    rpm_lo: f64,
    rpm_hi: f64,
}

/// An impact stretch in pinion rpm (the `impacts` entry in rpm).
#[derive(Serialize)]
struct RpmImpact {
    rpm_lo: f64,
    rpm_hi: f64,
    index: crate::impact::Impact,
    stable: bool,
}

#[derive(Serialize)]
struct SweepSummary<'a> {
    problem: &'a str,
    parameters: Parameters<'a>,
    physical: Option<PhysicalSummary<'a>>,
    folds: &'a [crate::response::Fold],
    jumps: &'a [crate::response::Jump],
    peak: Option<crate::response::Peak>,
    impacts: &'a [crate::response::ImpactInterval],
    bifurcations: &'a [crate::response::Bifurcation],
    coverage: &'a crate::response::Coverage,
    stats: crate::response::SweepStats,
    elapsed_ms: f64,
}

/// `sweep_summary.json` of a sweep (fields in the README).
pub fn sweep_summary_json(
    problem: &Problem,
    r: &FrequencyResponse,
    elapsed_ms: f64,
) -> Result<String, OutputError> {
    let u = Units::of(problem);
    let physical = u.0.map(|sc| {
        let pmax = r
            .points
            .iter()
            .filter(|p| p.stable)
            .map(|p| mesh_force_range(&r.model, p.lambda(), p.omega()).1)
            .fold(0.0, f64::max);
        PhysicalSummary {
            scales: sc,
            folds_rpm: r.folds.iter().map(|f| sc.rpm_of(f.omega)).collect(),
            jumps_rpm: r
                .jumps
                .iter()
                .map(|j| RpmInterval {
                    rpm_lo: sc.rpm_of(j.omega_lo),
                    rpm_hi: sc.rpm_of(j.omega_hi),
                })
                .collect(),
            peak_rpm: r.peak.map(|p| sc.rpm_of(p.omega)),
            peak_lambda_amp_um: r.peak.map(|p| sc.um_of(p.lambda_amp)),
            impacts_rpm: r
                .impacts
                .iter()
                .map(|i| RpmImpact {
                    rpm_lo: sc.rpm_of(i.omega_lo),
                    rpm_hi: sc.rpm_of(i.omega_hi),
                    index: i.index,
                    stable: i.stable,
                })
                .collect(),
            max_dynamic_factor: (r.model.fpm > 0.0).then(|| pmax / r.model.fpm),
            max_mesh_force_n: sc.newton_of(pmax),
        }
    });
    to_json(
        "sweep_summary.json",
        &SweepSummary {
            problem: &problem.name,
            parameters: Parameters::of(problem),
            physical,
            folds: &r.folds,
            jumps: &r.jumps,
            peak: r.peak,
            impacts: &r.impacts,
            bifurcations: &r.bifurcations,
            coverage: &r.coverage,
            stats: r.stats,
            elapsed_ms,
        },
    )
}

/// The frequency-response picture's data.
pub fn sweep_plot_data(
    r: &FrequencyResponse,
    title: String,
    band: Option<(f64, f64)>,
) -> crate::plot::SweepPlot {
    let b = r.b();
    use crate::plot::{FoldPoint, ImpactRegion, SweepPlot, SweepPoint};
    SweepPlot {
        title,
        points: r
            .points
            .iter()
            .map(|p| SweepPoint {
                omega: p.omega(),
                lambda_amp: p.lambda_amp(),
                lambda_max: p.lambda_max,
                lambda_min: p.lambda_min,
                stable: p.stable,
            })
            .collect(),
        folds: r
            .folds
            .iter()
            .map(|f| FoldPoint {
                omega: f.omega,
                lambda_amp: f.lambda_amp,
            })
            .collect(),
        // Shade where stable solutions impact (unstable ones are not seen in operation).
        impacts: r
            .impacts
            .iter()
            .filter(|i| i.stable && i.omega_hi > i.omega_lo)
            .map(|i| ImpactRegion {
                omega_lo: i.omega_lo,
                omega_hi: i.omega_hi,
                label: i.index.label().to_string(),
            })
            .collect(),
        band,
        backlash: Some(b),
        ..SweepPlot::default()
    }
}

/// `validation.csv` (columns in the README).
pub fn validation_csv(v: &[CrossCheck], u: Units) -> Result<String, OutputError> {
    let header = [
        "omega",
        "hbm_lambda_min",
        "hbm_lambda_max",
        "hbm_lambda_amp",
        "td_lambda_min",
        "td_lambda_max",
        "td_lambda_amp",
        "period",
        "rel_diff_min",
        "rel_diff_max",
        "rel_diff_amp",
        "hbm_impact",
        "td_impact",
        "hill_stable",
        "floquet_stable",
        "spectral_radius",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut header: Vec<String> = header;
    if u.0.is_some() {
        header.push("pinion_rpm".into());
    }
    let mut t = Table::new("validation.csv", header);
    for p in v {
        let mut cells = vec![
            Cell::Num(p.omega),
            Cell::Num(p.hbm_lambda_min),
            Cell::Num(p.hbm_lambda_max),
            Cell::Num(p.hbm_lambda_amp),
            Cell::Num(p.td_lambda_min),
            Cell::Num(p.td_lambda_max),
            Cell::Num(p.td_lambda_amp),
            Cell::Text(p.period.map(|k| k.to_string()).unwrap_or_default()),
            Cell::Num(p.rel_diff_min),
            Cell::Num(p.rel_diff_max),
            Cell::Num(p.rel_diff_amp),
            Cell::Text(p.hbm_impact.label().into()),
            Cell::Text(p.td_impact.label().into()),
            Cell::Int(p.hill_stable as i64),
            Cell::Text(
                p.floquet_stable
                    .map(|s| (s as u8).to_string())
                    .unwrap_or_default(),
            ),
            match p.spectral_radius {
                Some(r) => Cell::Num(r),
                None => Cell::Text(String::new()),
            },
        ];
        if let Some(sc) = u.0 {
            cells.push(Cell::Num(sc.rpm_of(p.omega)));
        }
        t.push(&cells)?;
    }
    Ok(t.into_string())
}

/// The line printed after `sweep --validate`.
pub fn validation_text(val: &Validation, elapsed_ms: f64, file: &str) -> String {
    let w = Worst::of(&val.points);
    format!(
        "validation ({} points, {:.0} ms): worst relative difference λmin {:.2e}, λmax {:.2e}, \
         amplitude {:.2e}; impact index differs at {}, not period-1 at {}, Hill/Floquet \
         stability differs at {}; wrote {file}",
        val.points.len(),
        elapsed_ms,
        w.rel_diff_min,
        w.rel_diff_max,
        w.rel_diff_amp,
        w.impact_mismatches,
        w.not_period_one,
        w.stability_mismatches,
    )
}

/// The human-readable summary printed by `gearopt sweep`.
pub fn sweep_text(problem: &Problem, r: &FrequencyResponse, elapsed_ms: f64) -> String {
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
    // A physical pair's speeds in pinion rpm and amplitudes in µm beside the model's values.
    let sc = Units::of(problem).0;
    let w = |omega: f64| match sc {
        Some(sc) => format!("{omega:.6} ({:.0} rpm)", sc.rpm_of(omega)),
        None => format!("{omega:.6}"),
    };
    let amp = |a: f64| match sc {
        Some(sc) => format!("{a:.4} ({:.2} µm)", sc.um_of(a)),
        None => format!("{a:.4}"),
    };
    let _ = writeln!(
        s,
        "  folds:        {}",
        list(
            r.folds
                .iter()
                .map(|f| match sc {
                    // Without nested brackets: the values carry their physical ones already.
                    Some(_) => format!("Ω = {} with λa {}", w(f.omega), amp(f.lambda_amp)),
                    None => format!("Ω = {} (λa {})", w(f.omega), amp(f.lambda_amp)),
                })
                .collect()
        )
    );
    let _ = writeln!(
        s,
        "  jumps:        {}",
        list(
            r.jumps
                .iter()
                .map(|j| format!("[{}, {}]", w(j.omega_lo), w(j.omega_hi)))
                .collect()
        )
    );
    match r.peak {
        Some(p) => {
            let _ = writeln!(
                s,
                "  peak:         λa = {} at Ω = {} (stable solutions)",
                amp(p.lambda_amp),
                w(p.omega)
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
                    "I = {} on [{}, {}]{}",
                    i.index,
                    w(i.omega_lo),
                    w(i.omega_hi),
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
                .map(|b| format!("{} at Ω = {}", b.kind.name(), w(b.omega)))
                .collect()
        )
    );
    if let (Some(f), Form::Aft { samples, .. }) = (r.stats.refined_samples, r.form) {
        let _ = writeln!(
            s,
            "  note:         the continuation stalled at Ω = {:.6} on {} samples per period \
             (a crease of the sampled residual); traced on {samples} samples",
            f.stalled_at, f.samples
        );
    }
    if r.stats.hill_inconsistent > 0 {
        let _ = writeln!(
            s,
            "  warning: Hill exponent selection failed its consistency check at {} points",
            r.stats.hill_inconsistent
        );
    }
    s
}

/// The frequency-response pictures of `gearopt sweep` (PNG, SVG).
pub fn sweep_pictures(
    problem: &Problem,
    r: &FrequencyResponse,
) -> Result<(Vec<u8>, String), OutputError> {
    let title = format!(
        "{}: {} (H = {}), {}",
        problem.name,
        r.form.name(),
        r.form.harmonics(),
        r.model.describe()
    );
    let mut data = sweep_plot_data(r, title, None);
    Units::of(problem).sweep_plot(&mut data);
    crate::plot::sweep_plot(&data, 1200, 800).map_err(|e| OutputError::Plot {
        what: "sweep.png".into(),
        source: e,
    })
}
