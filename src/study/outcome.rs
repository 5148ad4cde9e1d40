//! What a study's records add up to: the metric columns of every analysis, which direction is
//! better for each, the non-dominated cases of two metrics, the cases ranked by a metric, and the
//! completeness of a set of records against the study's cases.

use super::run::{CaseRecord, CaseStatus};
use super::{Analysis, Study};
use serde::Serialize;
use std::collections::BTreeMap;

/// The metric columns of an analysis, in column order.
pub fn analysis_metrics(a: Analysis) -> &'static [&'static str] {
    match a {
        Analysis::Sweep => &[
            "folds",
            "jumps",
            "peak_amp",
            "peak_omega",
            "impact_intervals",
            "band_state",
            "band_safe",
            "contact_margin",
            "fold_margin",
            "dynamic_factor",
            "peak_amp_um",
            "peak_rpm",
        ],
        Analysis::SafeRange => &[
            "safe_ranges",
            "robust_ranges",
            "robust_width",
            "recommended_b",
            "clearance",
            "binding",
            "time_domain_agrees",
            "sweeps",
            "recommended_backlash_um",
            "torque_nm",
            "safe_ranges_um",
            "robust_ranges_um",
        ],
        Analysis::Optimise => &["opt_status", "opt_objective"],
    }
}

/// Every metric name of the analyses.
pub fn metric_names(analyses: &[Analysis]) -> Vec<&'static str> {
    analyses
        .iter()
        .flat_map(|a| analysis_metrics(*a).iter().copied())
        .collect()
}

/// Whether larger values of a numeric metric are better (margins, widths, clearances).
pub fn larger_is_better(metric: &str) -> bool {
    matches!(
        metric,
        "contact_margin"
            | "fold_margin"
            | "robust_width"
            | "clearance"
            | "band_safe"
            | "time_domain_agrees"
    )
}

/// The records ranked by `metric` (best first; records without the metric last, then by case
/// index).
pub fn ranked<'a>(records: &'a [CaseRecord], metric: &str) -> Vec<&'a CaseRecord> {
    let sign = if larger_is_better(metric) { -1.0 } else { 1.0 };
    let mut v: Vec<&CaseRecord> = records.iter().collect();
    v.sort_by(|a, b| {
        let key = |r: &CaseRecord| r.number(metric).map(|x| sign * x);
        match (key(a), key(b)) {
            (Some(x), Some(y)) => x.total_cmp(&y),
            (Some(_), None) => std::cmp::Ordering::Less,
            (None, Some(_)) => std::cmp::Ordering::Greater,
            (None, None) => std::cmp::Ordering::Equal,
        }
        .then(a.index.cmp(&b.index))
    });
    v
}

/// Non-dominated flags of the points `(x, y)` when each metric is better smaller or larger as
/// `better` says: a point is dominated if another is at least as good in both and better in one.
pub fn non_dominated(points: &[(f64, f64)], larger_better: (bool, bool)) -> Vec<bool> {
    let s = (
        if larger_better.0 { -1.0 } else { 1.0 },
        if larger_better.1 { -1.0 } else { 1.0 },
    );
    points
        .iter()
        .map(|&(x, y)| {
            let (x, y) = (s.0 * x, s.1 * y);
            !points.iter().any(|&(u, v)| {
                let (u, v) = (s.0 * u, s.1 * v);
                u <= x && v <= y && (u < x || v < y)
            })
        })
        .collect()
}

/// Records against the study's cases: which are missing and which are recorded twice.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Completeness {
    pub expected: usize,
    pub recorded: usize,
    pub failed: usize,
    /// Case indices without a record.
    pub missing: Vec<usize>,
    /// Case ids recorded more than once, and how often.
    pub duplicated: Vec<(String, usize)>,
    /// Records whose id is not a case of the study (a different study).
    pub foreign: Vec<String>,
}

impl Completeness {
    pub fn complete(&self) -> bool {
        self.missing.is_empty() && self.foreign.is_empty()
    }
}

/// Check `records` (possibly from several shards) against `study`'s cases.
pub fn completeness(study: &Study, records: &[CaseRecord]) -> Completeness {
    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
    for r in records {
        *seen.entry(r.id.as_str()).or_insert(0) += 1;
    }
    let ids: std::collections::BTreeSet<&str> = study.cases.iter().map(|c| c.id.as_str()).collect();
    Completeness {
        expected: study.cases.len(),
        recorded: seen.keys().filter(|k| ids.contains(*k)).count(),
        failed: records
            .iter()
            .filter(|r| r.status == CaseStatus::Failed)
            .count(),
        missing: study
            .cases
            .iter()
            .filter(|c| !seen.contains_key(c.id.as_str()))
            .map(|c| c.index)
            .collect(),
        duplicated: seen
            .iter()
            .filter(|(_, &n)| n > 1)
            .map(|(k, &n)| (k.to_string(), n))
            .collect(),
        foreign: seen
            .keys()
            .filter(|k| !ids.contains(*k))
            .map(|k| k.to_string())
            .collect(),
    }
}

/// One record per case id (the first), in case order.
pub fn unique(mut records: Vec<CaseRecord>) -> Vec<CaseRecord> {
    records.sort_by(|a, b| a.index.cmp(&b.index).then(a.id.cmp(&b.id)));
    records.dedup_by(|a, b| a.id == b.id);
    records
}
