//! The recommended backlash (docs/model.md §12). While the teeth stay in contact the response
//! does not depend on b, so the objective cannot choose b; the rule is geometric and does not
//! depend on where a search stopped:
//!
//! 1. among the robust intervals (nominal b whose tolerance band ±δb is safe in every
//!    scenario), those whose nominal response is genuinely best — objective at the centre
//!    within 1e-3 (relative) of the best — are kept;
//! 2. of these the widest is chosen (ties: the lower b), and the recommended b is its centre,
//!    the b farthest from every unsafe boundary and design bound.

use super::safe_range::{End, SafeRanges};
use super::safety::Constraint;
use serde::Serialize;

/// Objectives closer than this (relative) are the same response.
pub const SAME_RESPONSE: f64 = 1e-3;

/// The recommended backlash and why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recommendation {
    pub b: f64,
    /// The robust interval chosen and the safe interval it belongs to.
    pub robust: (f64, f64),
    pub safe: (f64, f64),
    /// Distance from b to the nearer end of the safe interval, and that distance in units of
    /// the backlash tolerance (`null` without one).
    pub clearance: f64,
    pub clearance_in_tolerances: Option<f64>,
    pub lo_end: End,
    pub hi_end: End,
    /// The nominal objective at the chosen centre and at every robust interval's centre.
    pub objective: f64,
    pub alternatives: Vec<Alternative>,
    /// The rule and this case, in words.
    pub rule: String,
    pub explanation: String,
}

/// A robust interval not chosen.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Alternative {
    pub lo: f64,
    pub hi: f64,
    pub objective: f64,
    pub why_not: String,
}

/// The rule in words (for reports).
pub fn rule() -> String {
    format!(
        "among the robust intervals whose nominal response is best (objective within {} \
         relative), the widest; the backlash at its centre, farthest from every unsafe \
         boundary and design bound",
        SAME_RESPONSE
    )
}

/// Apply the rule to the robust intervals of `ranges`, `objectives[i]` being the nominal
/// objective at the centre of robust interval i.
pub fn recommend(ranges: &SafeRanges, objectives: &[f64]) -> Option<Recommendation> {
    let best = objectives.iter().copied().fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return None;
    }
    let same = |f: f64| f - best <= SAME_RESPONSE * best.abs().max(1e-12);
    let width = |i: usize| ranges.robust[i].hi - ranges.robust[i].lo;
    let chosen = (0..ranges.robust.len())
        .filter(|&i| same(objectives[i]))
        .max_by(|&a, &b| {
            width(a)
                .total_cmp(&width(b))
                .then(ranges.robust[b].lo.total_cmp(&ranges.robust[a].lo))
        })?;
    let r = &ranges.robust[chosen];
    let s = &ranges.safe[r.safe];
    let b = 0.5 * (r.lo + r.hi);
    let clearance = (b - s.lo).min(s.hi - b);
    let db = ranges.b_tolerance;
    let alternatives = (0..ranges.robust.len())
        .filter(|&i| i != chosen)
        .map(|i| Alternative {
            lo: ranges.robust[i].lo,
            hi: ranges.robust[i].hi,
            objective: objectives[i],
            why_not: if same(objectives[i]) {
                "narrower".into()
            } else {
                format!(
                    "worse response (objective {:.5} > {:.5})",
                    objectives[i], best
                )
            },
        })
        .collect();
    let nearer = if b - s.lo <= s.hi - b {
        &s.lo_end
    } else {
        &s.hi_end
    };
    let explanation = format!(
        "b = {b:.5}: the band stays safe in all {} scenario(s) checked for every b from {:.5} \
         to {:.5} ({}); nearest boundary {:.5} away{}, bounded by {}",
        ranges.scenarios.len(),
        s.lo,
        s.hi,
        if db > 0.0 {
            format!("robust with ±{db:.4} for b from {:.5} to {:.5}", r.lo, r.hi)
        } else {
            "no backlash tolerance given".into()
        },
        clearance,
        if db > 0.0 {
            format!(" ({:.1} tolerances)", clearance / db)
        } else {
            String::new()
        },
        nearer.describe()
    );
    Some(Recommendation {
        b,
        robust: (r.lo, r.hi),
        safe: (s.lo, s.hi),
        clearance,
        clearance_in_tolerances: (db > 0.0).then(|| clearance / db),
        lo_end: s.lo_end.clone(),
        hi_end: s.hi_end.clone(),
        objective: objectives[chosen],
        alternatives,
        rule: rule(),
        explanation,
    })
}

/// Why no backlash can be recommended: the binding scenario and constraint.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Binding {
    pub scenario: Option<String>,
    pub constraints: Vec<Constraint>,
    pub explanation: String,
}

/// The binding scenario and constraint of ranges without a robust interval.
pub fn binding(ranges: &SafeRanges) -> Binding {
    if let Some(e) = &ranges.emptied_by {
        let list = e
            .constraints
            .iter()
            .map(|(c, n)| format!("{} violated at {n} of the b checked", c.name()))
            .collect::<Vec<_>>()
            .join(", ");
        return Binding {
            scenario: Some(e.scenario_name.clone()),
            constraints: e.constraints.iter().map(|(c, _)| *c).collect(),
            explanation: format!(
                "no backlash in [{:.5}, {:.5}] is safe in scenario {}: {}{}",
                ranges.range.0,
                ranges.range.1,
                e.scenario_name,
                if list.is_empty() {
                    "its sweeps failed".to_string()
                } else {
                    list
                },
                if e.failed > 0 {
                    format!(" ({} sweeps failed)", e.failed)
                } else {
                    String::new()
                }
            ),
        };
    }
    let widest = ranges.safe.iter().map(|s| s.width()).fold(0.0, f64::max);
    Binding {
        scenario: None,
        constraints: Vec::new(),
        explanation: format!(
            "the backlash tolerance ±{:.5} does not fit: the widest interval safe in every \
             scenario is {widest:.5} wide, less than 2 × {:.5}",
            ranges.b_tolerance, ranges.b_tolerance
        ),
    }
}
