//! The decision on one proposed design (docs/model.md §12): with the multi-harmonic form at
//! `design.verify_harmonics`, the safe and robust backlash ranges over every scenario, the
//! recommended backlash, and their confirmation by time integration.

use super::confirm::{Checker, IntervalCheck, TimeCheck};
use super::recommend::{binding, recommend, Binding, Recommendation};
use super::safe_range::{RangeProblem, SafeRanges};
use super::scenarios::scenarios;
use super::{Band, DesignConfig, Judge, Judged};
use crate::hbm::Form;
use crate::model::{Model, Param};
use crate::response::SweepConfig;
use rayon::prelude::*;
use serde::Serialize;

/// Agreement of the time-domain orbit with the harmonic-balance extremes required for a
/// verified design (relative).
pub const HBM_AGREEMENT: f64 = 0.01;

/// A design decided by the multi-harmonic form and confirmed in the time domain.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Decision {
    /// The form that decided every number of the decision.
    pub decided_by: Form,
    pub ranges: SafeRanges,
    pub recommendation: Option<Recommendation>,
    /// Why there is no recommendation.
    pub binding: Option<Binding>,
    /// The recommended design's nominal metrics, verdict and objective.
    pub design: Option<Judged>,
    /// Time integration inside and just outside every safe interval.
    pub intervals: Vec<IntervalCheck>,
    /// Time integration of the recommended design at the band's check points, every scenario.
    pub verification: Vec<TimeCheck>,
    /// Every verification check reached one period-1 impact-free orbit, agreeing with the
    /// harmonic-balance extremes to [`HBM_AGREEMENT`].
    pub verified: bool,
    pub notes: Vec<String>,
}

impl Decision {
    /// The recommended backlash, verified.
    pub fn verified_b(&self) -> Option<f64> {
        self.recommendation
            .as_ref()
            .filter(|_| self.verified)
            .map(|r| r.b)
    }
}

/// What to decide: the proposed design, the backlash range to scan, and a fixed backlash when
/// b is not a design variable.
pub struct Proposal<'a> {
    pub model: &'a Model,
    pub b_range: (f64, f64),
    pub fixed_b: Option<f64>,
}

/// Decide the backlash of `p` (docs/model.md §12).
pub fn decide(p: &Proposal, sweep: &SweepConfig, band: &Band, d: &DesignConfig) -> Decision {
    let judge = Judge::new(sweep, *band, d);
    let form = d.deciding_form();
    let problem = RangeProblem {
        judge: &judge,
        model: p.model,
        form,
        scenarios: scenarios(&d.tolerances, p.model),
        range: p.b_range,
        bounds: d.scan_bounds(p.b_range),
        grid: d.safe_grid,
        tol: d.safe_tol,
        b_tolerance: d.tolerances.b,
        refined: Default::default(),
    };
    let ranges = problem.solve();
    let objective_at = |b: f64| {
        judge
            .judge(&p.model.with(Param::B, b), form)
            .map(|j| j.objective)
            .unwrap_or(f64::INFINITY)
    };
    let objectives: Vec<f64> = ranges
        .robust
        .par_iter()
        .map(|r| objective_at(0.5 * (r.lo + r.hi)))
        .collect();
    let mut notes = Vec::new();
    let recommendation = match p.fixed_b {
        None => recommend(&ranges, &objectives),
        Some(b) => fixed(&ranges, &objectives, b, &mut notes),
    };
    let checker = Checker {
        judge: &judge,
        form,
        time: d.time,
    };
    let (design, verification) = match &recommendation {
        Some(r) => {
            let m = p.model.with(Param::B, r.b);
            let design = judge.judge(&m, form).ok();
            let omegas = band.points(d.verify_points);
            let checks: Vec<TimeCheck> = ranges
                .scenarios
                .par_iter()
                .flat_map_iter(|s| checker.at(&s.apply(&m), &s.name, &omegas))
                .collect();
            (design, checks)
        }
        None => (None, Vec::new()),
    };
    let verified = recommendation.is_some()
        && !verification.is_empty()
        && verification
            .iter()
            .all(|c| c.single_impact_free() && c.rel_diff_hbm.is_none_or(|r| r < HBM_AGREEMENT));
    for c in verification.iter().filter(|c| !c.single_impact_free()) {
        notes.push(format!(
            "time integration of the design at Ω = {:.4} ({}): {}",
            c.omega,
            c.scenario,
            c.describe()
        ));
    }
    let intervals = checker.confirm(&ranges, p.model, band, d.verify_points);
    let binding = recommendation.is_none().then(|| binding(&ranges));
    Decision {
        decided_by: form,
        ranges,
        recommendation,
        binding,
        design,
        intervals,
        verification,
        verified,
        notes,
    }
}

/// A fixed backlash (not a design variable) is recommended if a robust interval holds it.
fn fixed(
    ranges: &SafeRanges,
    objectives: &[f64],
    b: f64,
    notes: &mut Vec<String>,
) -> Option<Recommendation> {
    let Some(i) = ranges.robust.iter().position(|r| r.lo <= b && b <= r.hi) else {
        notes.push(format!(
            "the backlash b = {b} (not a design variable) is not in a robust safe interval"
        ));
        return None;
    };
    let mut r = recommend(
        &SafeRanges {
            robust: vec![ranges.robust[i].clone()],
            ..ranges.clone()
        },
        &objectives[i..=i],
    )?;
    let s = &ranges.safe[ranges.robust[i].safe];
    r.b = b;
    r.clearance = (b - s.lo).min(s.hi - b);
    r.clearance_in_tolerances =
        (ranges.b_tolerance > 0.0).then(|| r.clearance / ranges.b_tolerance);
    r.explanation = format!(
        "b = {b:.5} is fixed by the problem; it lies in the robust interval [{:.5}, {:.5}], \
         {:.5} from the nearer end of the safe interval [{:.5}, {:.5}]",
        ranges.robust[i].lo, ranges.robust[i].hi, r.clearance, s.lo, s.hi
    );
    Some(r)
}
