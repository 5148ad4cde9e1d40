//! Ramps in Ω by time integration (docs/model.md §4, §9): each point started from the previous
//! final state, up then down, exposing jumps and hysteresis independently of harmonic balance.

use super::{steady_state, SimulateError, StateVector, SteadySettings, SteadyState};
use crate::model::Model;
use serde::Serialize;

/// Direction of a ramp in Ω (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Up,
    Down,
}

/// One point of a ramp: the steady state reached at Ω (docs/model.md §4, §6).
#[derive(Clone, Debug, Serialize)]
pub struct RampPoint {
    pub omega: f64,
    pub direction: Direction,
    pub steady: SteadyState,
}

/// An up-sweep and a down-sweep in Ω (docs/model.md §4, §9: jumps by time integration).
#[derive(Clone, Debug, Serialize)]
pub struct Ramp {
    /// Ω ascending, each point started from the previous point's final state.
    pub up: Vec<RampPoint>,
    /// Ω descending, started from the last up-sweep state.
    pub down: Vec<RampPoint>,
}

/// Up-sweep over the Ω values in ascending order, then down-sweep in descending order, each
/// point started from the previous point's final state (the first from `start`, the down-sweep
/// from the last up-sweep state) (docs/model.md §4, §9).
pub fn ramp(
    model: &Model,
    omegas: &[f64],
    start: &StateVector,
    settings: &SteadySettings,
    progress: &dyn Fn(),
) -> Result<Ramp, SimulateError> {
    settings.validate()?;
    if omegas.is_empty() || omegas.len() > super::MAX_RAMP_POINTS {
        return Err(SimulateError::Request {
            what: format!(
                "ramp: {} Ω values (1 ..= {})",
                omegas.len(),
                super::MAX_RAMP_POINTS
            ),
        });
    }
    if let Some(&omega) = omegas.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
        return Err(SimulateError::Omega { omega });
    }
    let mut up_omegas = omegas.to_vec();
    up_omegas.sort_by(f64::total_cmp);
    up_omegas.dedup();
    let mut x = *start;
    let mut sweep = |list: &[f64], direction: Direction| -> Result<Vec<RampPoint>, SimulateError> {
        let mut out = Vec::with_capacity(list.len());
        for (index, &omega) in list.iter().enumerate() {
            let steady =
                steady_state(model, omega, &x, settings).map_err(|e| SimulateError::Ramp {
                    direction,
                    index,
                    omega,
                    source: Box::new(e),
                })?;
            x = steady.final_state;
            progress();
            out.push(RampPoint {
                omega,
                direction,
                steady,
            });
        }
        Ok(out)
    };
    let up = sweep(&up_omegas, Direction::Up)?;
    let down_omegas: Vec<f64> = up_omegas.iter().rev().copied().collect();
    let down = sweep(&down_omegas, Direction::Down)?;
    Ok(Ramp { up, down })
}

/// Where the up- and down-ramps reached different steady states (a jump and its hysteresis):
/// the Ω values at which the first-harmonic amplitudes of λ differ by more than
/// 1e-3·(1 + amplitude).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Hysteresis {
    pub omegas: Vec<f64>,
}

impl Hysteresis {
    /// The Ω range spanned, if any point differs.
    pub fn range(&self) -> Option<(f64, f64)> {
        Some((*self.omegas.first()?, *self.omegas.last()?))
    }
}

impl Ramp {
    /// The points where the two ramps disagree.
    pub fn hysteresis(&self) -> Hysteresis {
        let omegas = self
            .up
            .iter()
            .filter_map(|up| {
                let down = self.down.iter().find(|d| d.omega == up.omega)?;
                let d = (up.steady.lambda_amp - down.steady.lambda_amp).abs();
                (d > 1e-3 * (1.0 + up.steady.lambda_amp)).then_some(up.omega)
            })
            .collect();
        Hysteresis { omegas }
    }
}
