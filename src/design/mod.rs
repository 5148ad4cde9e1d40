//! Design of backlash and load (docs/model.md §12): choose the design variables so that the
//! operating band [Ω_lo, Ω_hi] is safe — single-valued without tooth impact (`1/0`) with every
//! margin constraint met — in every scenario of the tolerances, with a small response.
//!
//! The stages, each in its module:
//! * [`config`](DesignConfig): the problem (band, variables, weights, constraints,
//!   tolerances, settings);
//! * [`metrics_of`]: the design metrics of a frequency response over the band;
//! * [`safety`]: the one definition of safe ([`safety::judge`]);
//! * [`scenarios`]: the nominal design and the corners of the tolerance box;
//! * [`Judge`]: one design judged with one harmonic-balance form;
//! * [`search`]: the proposals — particle swarm and trust-region SQP with the search form;
//! * [`safe_range`]: the safe and robust backlash ranges, decided by the multi-harmonic form;
//! * [`recommend`]: the backlash rule;
//! * [`confirm`]: time integration of every statement;
//! * [`decide`]: one proposal decided; [`optimise`]: the whole workflow; [`pictures`]: the
//!   data of the report's pictures.

mod config;
pub mod confirm;
pub mod decide;
mod judge;
mod metrics;
pub mod optimise;
pub mod pictures;
pub mod recommend;
pub mod safe_range;
pub mod safety;
pub mod scenarios;
pub mod search;

pub use config::{
    BacklashFloor, Band, Constraints, DesignConfig, Spread, Tolerances, Variable, Weights,
};
pub use decide::{decide, Decision, Proposal};
pub use judge::{Judge, Judged};
pub use metrics::{metrics, metrics_of, objective, Metrics};
pub use optimise::{optimise, Outcome, Status};
pub use safe_range::{SafeInterval, SafeRanges};

use crate::model::Model;

impl DesignConfig {
    /// The model at design x (the variables' values, in `variables` order).
    pub fn model_at(&self, model: &Model, x: &[f64]) -> Model {
        let mut m = model.clone();
        for (v, &xi) in self.variables.iter().zip(x) {
            m.set(v.param, xi);
        }
        m
    }
}
