//! Scenarios of a tolerance box (docs/model.md §12): the nominal design and every corner of the
//! box of the scattered parameters (the backlash tolerance excepted, which erodes the safe
//! backlash range instead).
//!
//! Why corners are checked: the band state and the margins respond monotonically to the
//! static error, the stiffness variation and the load over the usual tolerance widths, so the
//! worst case lies at a corner; the nominal is added because a design is stated at it. A
//! response that is not monotone inside the box (a resonance passing through the band as a
//! parameter varies) can be worst in the interior; the report says what was checked.

use super::{Spread, Tolerances};
use crate::model::{Model, Param};
use serde::Serialize;

/// One scenario: the parameters that differ from the nominal design, with their values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    pub name: String,
    pub values: Vec<(Param, f64)>,
}

impl Scenario {
    /// The nominal design.
    pub fn nominal() -> Scenario {
        Scenario {
            name: "nominal".into(),
            values: Vec::new(),
        }
    }

    /// The model of this scenario.
    pub fn apply(&self, m: &Model) -> Model {
        let mut m = m.clone();
        for &(p, v) in &self.values {
            m.set(p, v);
        }
        m
    }
}

/// The nominal scenario followed by every corner of the tolerance box around `nominal`, in a
/// fixed order (the first parameter varies slowest). Cases (load cases) count as corners.
pub fn scenarios(tol: &Tolerances, nominal: &Model) -> Vec<Scenario> {
    let axes: Vec<(Param, Vec<f64>)> = tol
        .scatter
        .iter()
        .map(|(p, s): &(Param, Spread)| (*p, s.extremes(nominal.get(*p))))
        .collect();
    let mut out = vec![Scenario::nominal()];
    if axes.is_empty() {
        return out;
    }
    let mut index = vec![0usize; axes.len()];
    loop {
        let values: Vec<(Param, f64)> = axes
            .iter()
            .zip(&index)
            .map(|((p, vals), &i)| (*p, vals[i]))
            .collect();
        let name = values
            .iter()
            .map(
                |&(p, v)| match tol.physical.iter().find(|(q, _, _)| *q == p) {
                    Some((_, f, unit)) => format!("{} = {v:.5} ({:.1} {unit})", p.name(), f * v),
                    None => format!("{} = {v:.5}", p.name()),
                },
            )
            .collect::<Vec<_>>()
            .join(", ");
        out.push(Scenario { name, values });
        // Next corner (odometer, last axis fastest).
        let mut k = axes.len();
        loop {
            if k == 0 {
                return out;
            }
            k -= 1;
            index[k] += 1;
            if index[k] < axes[k].1.len() {
                break;
            }
            index[k] = 0;
        }
    }
}
