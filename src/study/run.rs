//! The analyses of one case and the runner over a set of cases (docs/model.md §12): the same
//! library calls as `gearopt sweep`, `safe-range` and `optimise`, so a case's result is the
//! single command's result.

use super::{Analysis, Case, Study};
use crate::design::{decide, metrics_of, optimise, DesignConfig, Proposal, Status};
use crate::response::sweep;
use crate::units::scales::tidy;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::time::Instant;

/// Whether a case ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseStatus {
    Ok,
    Failed,
}

/// The record of one case: its identity, its metrics (one column each in `results.csv`) and
/// its full result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    pub id: String,
    pub index: usize,
    /// The varied keys' values, in the study's key order.
    pub values: Vec<(String, Value)>,
    pub status: CaseStatus,
    pub error: Option<String>,
    pub metrics: BTreeMap<String, Value>,
    pub elapsed_ms: f64,
    /// Every analysis's full result (`sweep`, `safe_range`, `optimise`).
    pub result: Value,
}

impl CaseRecord {
    /// A metric as a number, if it is one.
    pub fn number(&self, metric: &str) -> Option<f64> {
        self.metrics.get(metric).and_then(Value::as_f64)
    }
}

/// A finite number, or null (no NaN or infinity reaches a record).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Intervals as text, `decimals` after the point (5 for b, 2 for µm).
fn intervals_text(v: &[(f64, f64)], decimals: usize) -> String {
    v.iter()
        .map(|(a, b)| format!("[{a:.decimals$}, {b:.decimals$}]"))
        .collect::<Vec<_>>()
        .join("; ")
}

/// An analysis that failed: why, and what it computed anyway.
struct Failed {
    why: String,
    partial: Option<Value>,
}

impl From<String> for Failed {
    fn from(why: String) -> Self {
        Failed { why, partial: None }
    }
}

impl From<&str> for Failed {
    fn from(why: &str) -> Self {
        Failed {
            why: why.into(),
            partial: None,
        }
    }
}

/// Run every analysis of the study on one case.
pub fn run_case(study: &Study, case: &Case) -> CaseRecord {
    let t = Instant::now();
    let mut metrics = BTreeMap::new();
    let mut result = serde_json::Map::new();
    let mut error = None;
    for a in &study.analyses {
        let r = match a {
            Analysis::Sweep => sweep_case(case, &mut metrics),
            Analysis::SafeRange => safe_range_case(study, case, &mut metrics),
            Analysis::Optimise => optimise_case(study, case, &mut metrics),
        };
        let name = a.name().to_string();
        match r {
            Ok(v) => {
                result.insert(name, v);
            }
            Err(Failed { why, partial }) => {
                if let Some(v) = partial {
                    result.insert(name.clone(), v);
                }
                error = Some(format!("{name}: {why}"));
                break;
            }
        }
    }
    CaseRecord {
        id: case.id.clone(),
        index: case.index,
        values: case
            .values
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::to_value(v).unwrap_or(Value::Null)))
            .collect(),
        status: if error.is_none() {
            CaseStatus::Ok
        } else {
            CaseStatus::Failed
        },
        error,
        metrics,
        elapsed_ms: t.elapsed().as_secs_f64() * 1e3,
        result: Value::Object(result),
    }
}

fn sweep_case(case: &Case, m: &mut BTreeMap<String, Value>) -> Result<Value, Failed> {
    let p = &case.problem;
    let r = sweep(&p.model, &p.sweep).map_err(|e| e.to_string())?;
    m.insert("folds".into(), json!(r.folds.len()));
    let jumps: Vec<(f64, f64)> = r.jumps.iter().map(|j| (j.omega_lo, j.omega_hi)).collect();
    m.insert("jumps".into(), json!(intervals_text(&jumps, 5)));
    m.insert("peak_amp".into(), num(r.peak.map_or(0.0, |q| q.lambda_amp)));
    m.insert(
        "peak_omega".into(),
        r.peak.map_or(Value::Null, |q| num(q.omega)),
    );
    let impacts: Vec<String> = r
        .impacts
        .iter()
        .filter(|i| i.stable)
        .map(|i| format!("I={} [{:.5}, {:.5}]", i.index, i.omega_lo, i.omega_hi))
        .collect();
    m.insert("impact_intervals".into(), json!(impacts.join("; ")));
    if let (Some(phys), Some(q)) = (&p.physical, r.peak) {
        let s = &phys.conversion.scales;
        m.insert("peak_amp_um".into(), num(s.um_of(q.lambda_amp)));
        m.insert("peak_rpm".into(), num(s.rpm_of(q.omega)));
    }
    if let Some(band) = &p.operating {
        let met = metrics_of(&r, band);
        let states: Vec<String> = met
            .band_states
            .iter()
            .map(|(a, b, s)| format!("{s} [{a:.4}, {b:.4}]"))
            .collect();
        m.insert("band_state".into(), json!(states.join("; ")));
        m.insert("band_safe".into(), json!(met.band_safe));
        m.insert("contact_margin".into(), num(met.contact_margin));
        m.insert("fold_margin".into(), num(met.fold_margin));
        m.insert(
            "dynamic_factor".into(),
            met.dynamic_factor.map_or(Value::Null, num),
        );
    }
    Ok(json!({
        "folds": r.folds, "jumps": r.jumps, "peak": r.peak, "impacts": r.impacts,
        "bifurcations": r.bifurcations, "stats": r.stats,
    }))
}

/// The design settings of a case with the study's safe-range options.
fn design_of(study: &Study, case: &Case) -> DesignConfig {
    let mut d = case.problem.design_settings();
    if let Some(g) = study.safe_range.grid {
        d.safe_grid = g;
    }
    if let Some(t) = study.safe_range.tol {
        d.safe_tol = t;
    }
    if let Some(s) = study.optimise.seed {
        d.seed = s;
    }
    d
}

/// The case's operating band, inside its swept range (as `safe-range` and `optimise` check).
fn band_of(case: &Case) -> Result<crate::design::Band, Failed> {
    case.problem.band().map_err(|e| e.to_string().into())
}

fn safe_range_case(
    study: &Study,
    case: &Case,
    m: &mut BTreeMap<String, Value>,
) -> Result<Value, Failed> {
    let p = &case.problem;
    let band = band_of(case)?;
    let d = design_of(study, case);
    let range = match (study.safe_range.b_range, study.safe_range.backlash_um) {
        (Some([lo, hi]), _) => (lo, hi),
        // Checked for every case when the study was loaded.
        (None, Some([lo, hi])) => p
            .b_range_of_um("safe_range.backlash_um", lo, hi)
            .map_err(|e| e.to_string())?,
        (None, None) => d.b_scan(p.model.b),
    };
    let proposal = Proposal {
        model: &p.model,
        b_range: range,
        fixed_b: None,
    };
    let dec = decide(&proposal, &p.sweep, &band, &d);
    let r = &dec.ranges;
    let safe: Vec<(f64, f64)> = r.safe.iter().map(|s| (s.lo, s.hi)).collect();
    let robust: Vec<(f64, f64)> = r.robust.iter().map(|s| (s.lo, s.hi)).collect();
    m.insert("safe_ranges".into(), json!(intervals_text(&safe, 5)));
    m.insert("robust_ranges".into(), json!(intervals_text(&robust, 5)));
    m.insert(
        "robust_width".into(),
        num(r.widest_robust().map_or(0.0, |w| w.hi - w.lo)),
    );
    let rec = dec.recommendation.as_ref();
    m.insert(
        "recommended_b".into(),
        rec.map_or(Value::Null, |x| num(x.b)),
    );
    m.insert(
        "clearance".into(),
        rec.map_or(Value::Null, |x| num(x.clearance)),
    );
    m.insert(
        "binding".into(),
        json!(dec
            .binding
            .as_ref()
            .map(|b| b.explanation.clone())
            .unwrap_or_default()),
    );
    // Nothing to agree with where no safe interval was found and nothing recommended: no
    // time-domain check ran, and the column stays empty rather than reading "agrees".
    let checked = !dec.intervals.is_empty() || rec.is_some();
    m.insert(
        "time_domain_agrees".into(),
        if checked {
            json!(dec.intervals.iter().all(|c| c.agrees) && (rec.is_none() || dec.verified))
        } else {
            Value::Null
        },
    );
    m.insert("sweeps".into(), json!(r.evaluations));
    if let Some(phys) = &p.physical {
        let s = &phys.conversion.scales;
        m.insert(
            "recommended_backlash_um".into(),
            rec.map_or(Value::Null, |x| num(tidy(s.backlash_um_of_b(x.b)))),
        );
        m.insert("torque_nm".into(), num(tidy(s.torque_of_fpm(p.model.fpm))));
        let um = |v: &[(f64, f64)]| {
            let v: Vec<(f64, f64)> = v
                .iter()
                .map(|&(lo, hi)| (s.backlash_um_of_b(lo), s.backlash_um_of_b(hi)))
                .collect();
            json!(intervals_text(&v, 2))
        };
        m.insert("safe_ranges_um".into(), um(&safe));
        m.insert("robust_ranges_um".into(), um(&robust));
    }
    let value = serde_json::to_value(&dec).map_err(|e| e.to_string())?;
    // A sweep that failed was counted unsafe: the ranges cannot be trusted, the case failed.
    if let Some(f) = r.failures.first() {
        return Err(Failed {
            why: format!(
                "{} of {} sweeps failed (counted unsafe); first at b = {} ({}): {}",
                r.failures.len(),
                r.evaluations,
                f.b,
                f.scenario,
                f.error
            ),
            partial: Some(value),
        });
    }
    Ok(value)
}

fn optimise_case(
    study: &Study,
    case: &Case,
    m: &mut BTreeMap<String, Value>,
) -> Result<Value, Failed> {
    let p = &case.problem;
    let band = band_of(case)?;
    let d = design_of(study, case);
    let out = optimise(&p.model, &p.sweep, &band, &d, &|_| {})?;
    m.insert(
        "opt_status".into(),
        json!(match out.status {
            Status::Recommended => "recommended",
            Status::Unverified => "unverified",
            Status::Infeasible => "infeasible",
        }),
    );
    for (v, x) in d.variables.iter().zip(&out.design) {
        m.insert(format!("opt_{}", v.param.name()), num(*x));
    }
    let obj = out
        .decision
        .as_ref()
        .and_then(|x| x.design.as_ref())
        .map(|j| j.objective);
    m.insert("opt_objective".into(), obj.map_or(Value::Null, num));
    Ok(serde_json::to_value(&out).map_err(|e| e.to_string())?)
}

/// Counts of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct RunCounts {
    pub done: usize,
    pub failed: usize,
}

/// Run `cases` in parallel; every record goes to `sink` as soon as its case is done (from a
/// worker thread), with the counts so far.
pub fn run_cases(
    study: &Study,
    cases: &[&Case],
    sink: &(dyn Fn(CaseRecord, RunCounts) + Sync),
) -> RunCounts {
    let counts = std::sync::Mutex::new(RunCounts::default());
    cases.par_iter().for_each(|c| {
        let r = run_case(study, c);
        let now = match counts.lock() {
            Ok(mut n) => {
                n.done += 1;
                n.failed += (r.status == CaseStatus::Failed) as usize;
                *n
            }
            Err(_) => RunCounts::default(),
        };
        sink(r, now);
    });
    counts.into_inner().unwrap_or_default()
}
