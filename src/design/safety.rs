//! The one definition of a safe design (docs/model.md §12), used by the search, the safe
//! backlash ranges, the recommendation, the verification and the studies: the whole band is
//! `1/0` (single-valued, no tooth impact) and every margin constraint of the problem holds.

use super::{Band, Constraints, Metrics};
use serde::Serialize;

/// Violations up to this are feasible: the local search lands on active constraints to the
/// accuracy of its finite-difference linearisation.
pub const FEASIBILITY_TOL: f64 = 1e-6;

/// One constraint of the definition of safe.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Constraint {
    /// The whole band is `1/0` (`design.band_state = "1/0"`).
    BandState,
    /// `design.peak_amp_max`.
    PeakAmpMax,
    /// `design.contact_margin_min`.
    ContactMarginMin,
    /// `design.fold_margin_min`.
    FoldMarginMin,
}

impl Constraint {
    /// The constraint as the problem file names it.
    pub fn name(self) -> &'static str {
        match self {
            Constraint::BandState => "band_state = 1/0",
            Constraint::PeakAmpMax => "peak_amp_max",
            Constraint::ContactMarginMin => "contact_margin_min",
            Constraint::FoldMarginMin => "fold_margin_min",
        }
    }
}

/// A violated constraint: by how much (in the constraint's own units; the band state counts
/// the non-`1/0` length relative to the band width plus a floor of 0.05, so that any unsafe
/// band is a violation), the metric's value and the limit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Violation {
    pub constraint: Constraint,
    pub amount: f64,
    pub value: f64,
    /// The limit (none for the band state).
    pub limit: Option<f64>,
}

/// Whether a design is safe and, if not, every violated constraint in declaration order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub safe: bool,
    pub violations: Vec<Violation>,
}

impl Verdict {
    /// Sum of the violation amounts (the penalty of the search).
    pub fn total(&self) -> f64 {
        self.violations.iter().map(|v| v.amount).sum()
    }

    /// The violated constraints.
    pub fn constraints(&self) -> Vec<Constraint> {
        self.violations.iter().map(|v| v.constraint).collect()
    }

    /// "contact_margin_min (0.0435 < 0.05), …" — for reports.
    pub fn describe(&self, band: &Band, m: &Metrics) -> String {
        self.violations
            .iter()
            .map(|v| match (v.constraint, v.limit) {
                (Constraint::BandState, _) => format!(
                    "band_state = 1/0 (not 1/0 over {:.0}% of the band: {})",
                    100.0 * m.unsafe_width / band.width(),
                    m.band_states
                        .iter()
                        .filter(|(_, _, s)| s != "1/0")
                        .map(|(a, b, s)| format!("{s} on [{a:.4}, {b:.4}]"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                (Constraint::PeakAmpMax, Some(l)) => {
                    format!("peak_amp_max ({} > {l})", distinct_from(v.value, l))
                }
                (c, Some(l)) => format!("{} ({} < {l})", c.name(), distinct_from(v.value, l)),
                (c, None) => c.name().to_string(),
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// `value` with enough decimals (4 to 8) that it does not print as its limit: a fold margin
/// of 0.009996 against 0.01 reads "0.009996 < 0.01", not "0.0100 < 0.01".
fn distinct_from(value: f64, limit: f64) -> String {
    (4..=8)
        .map(|d| format!("{value:.d$}"))
        .find(|s| s.parse::<f64>().is_ok_and(|x| x != limit))
        .unwrap_or_else(|| format!("{value:e}"))
}

/// Judge the metrics of a design against the constraints.
pub fn judge(m: &Metrics, c: &Constraints, band: &Band) -> Verdict {
    let mut v = Vec::new();
    let mut push = |constraint, amount: f64, value, limit| {
        if amount > FEASIBILITY_TOL {
            v.push(Violation {
                constraint,
                amount,
                value,
                limit,
            });
        }
    };
    if c.band_safe && !m.band_safe {
        let amount = 0.05 + m.unsafe_width / band.width();
        push(Constraint::BandState, amount, m.unsafe_width, None);
    }
    if let Some(max) = c.peak_amp_max {
        push(
            Constraint::PeakAmpMax,
            (m.peak_amp - max).max(0.0),
            m.peak_amp,
            Some(max),
        );
    }
    if let Some(min) = c.contact_margin_min {
        push(
            Constraint::ContactMarginMin,
            (min - m.contact_margin).max(0.0),
            m.contact_margin,
            Some(min),
        );
    }
    if let Some(min) = c.fold_margin_min {
        push(
            Constraint::FoldMarginMin,
            (min - m.fold_margin).max(0.0),
            m.fold_margin,
            Some(min),
        );
    }
    Verdict {
        safe: v.is_empty(),
        violations: v,
    }
}

#[cfg(test)]
mod tests {
    use super::distinct_from;

    #[test]
    fn a_violation_never_prints_as_its_limit() {
        assert_eq!(distinct_from(0.009_997, 0.01), "0.009997");
        assert_eq!(distinct_from(0.004_2, 0.01), "0.0042");
        assert_eq!(distinct_from(1.250_03, 1.25), "1.25003");
    }
}
