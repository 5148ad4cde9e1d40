//! One model at one Ω: the integrator set up for the equations of docs/model.md §2, plain runs,
//! sampled histories and stroboscopic (Poincaré) sections.

use super::integrator::{Engine, Failure, Note, Stats};
use super::system::{Core, Extra, System};
use super::{
    head, Contact, Sample, SimulateError, StateVector, SwitchEvent, TimeHistory, Tolerances,
    Trajectory, DOF, LAMBDA, LAMBDA_DOT, STATE_DIM,
};
use crate::model::{Model, COORDINATES};

/// One model at one excitation frequency Ω: the integrator and everything built on it
/// (docs/model.md §2, §5, §6).
#[derive(Clone, Debug)]
pub struct Simulator {
    pub(super) core: Core,
    pub(super) tol: Tolerances,
    model: Model,
}

impl Simulator {
    /// Validate the model, Ω and tolerances and set up the equations of docs/model.md §2.
    pub fn new(model: &Model, omega: f64, tol: &Tolerances) -> Result<Simulator, SimulateError> {
        if !(omega.is_finite() && omega > 0.0) {
            return Err(SimulateError::Omega { omega });
        }
        model.validate()?;
        tol.validate()?;
        Ok(Simulator {
            core: Core::new(model, omega),
            tol: *tol,
            model: model.clone(),
        })
    }

    /// Excitation (mesh) frequency Ω (docs/model.md §2).
    pub fn omega(&self) -> f64 {
        self.core.omega
    }

    /// Excitation period T = 2π/Ω (docs/model.md §2).
    pub fn period(&self) -> f64 {
        self.core.period
    }

    /// The model integrated (docs/model.md §2).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The integrator's error control (docs/model.md §2).
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }

    /// Right-hand side of the first-order system at τ (docs/model.md §2), with the true backlash
    /// function.
    pub fn derivative(&self, tau: f64, x: &StateVector) -> StateVector {
        let mode = Contact::of(x[LAMBDA], x[LAMBDA_DOT], self.core.b);
        let mut dy = [0.0; STATE_DIM];
        self.core.physical(tau, x, mode, &mut dy);
        dy
    }

    /// Mesh force p = kh(τ)·f(λ; b) + 2ξh·λ' (docs/model.md §2).
    pub fn mesh_force(&self, tau: f64, x: &StateVector) -> f64 {
        self.core.mesh_force(tau, x)
    }

    pub(super) fn fail(&self, f: Failure, what: &str) -> SimulateError {
        let omega = self.core.omega;
        let model = self.model.describe();
        let what = what.to_string();
        match f {
            Failure::StepSize { tau, h } => SimulateError::StepSize {
                omega,
                what,
                tau,
                h,
                model,
            },
            Failure::StepLimit { tau, .. } => SimulateError::StepLimit {
                omega,
                what,
                tau,
                max_steps: self.tol.max_steps,
                model,
            },
            Failure::NonFinite { tau } => SimulateError::NonFinite {
                omega,
                what,
                tau,
                model,
            },
            Failure::Chattering {
                tau,
                lambda,
                velocity,
            } => SimulateError::Chattering {
                omega,
                what,
                tau,
                lambda,
                velocity,
                model,
            },
        }
    }

    pub(super) fn check_start(&self, x: &StateVector) -> Result<(), SimulateError> {
        for (index, &value) in x.iter().enumerate() {
            if !value.is_finite() {
                let c = COORDINATES[index % DOF];
                let name = if index < DOF {
                    c.to_string()
                } else {
                    format!("{c}'")
                };
                return Err(SimulateError::StateVector {
                    omega: self.core.omega,
                    index,
                    name,
                    value,
                });
            }
        }
        Ok(())
    }

    pub(super) fn engine(&self, extra: Extra, x: &StateVector) -> Engine<'_> {
        let sys = System {
            core: &self.core,
            extra,
        };
        let mut y = vec![0.0; sys.dim()];
        y[..STATE_DIM].copy_from_slice(x);
        if let Extra::Variational(n) = extra {
            for c in 0..n {
                y[STATE_DIM * (c + 1) + c] = 1.0;
            }
        }
        Engine::new(sys, &self.tol, &y)
    }

    /// Split a global time into (whole periods, local time).
    pub(super) fn split(&self, tau: f64) -> (usize, f64) {
        let t = self.core.period;
        let p = (tau / t).floor().max(0.0);
        let mut s = tau - p * t;
        let mut p = p as usize;
        if s >= t {
            p += 1;
            s = 0.0;
        }
        (p, s.max(0.0))
    }

    pub(super) fn check_time(&self, tau: f64, what: &str) -> Result<(), SimulateError> {
        if tau.is_finite() && tau >= 0.0 && tau / self.core.period < 1e9 {
            Ok(())
        } else {
            Err(SimulateError::Request {
                what: format!("{what}: time τ = {tau} must be finite, >= 0 and < 1e9 periods"),
            })
        }
    }

    /// Integrate from `start` at τ = 0 (excitation phase 0) to `tau_end`, recording every
    /// switching event (docs/model.md §1–2).
    pub fn run(&self, start: &StateVector, tau_end: f64) -> Result<Trajectory, SimulateError> {
        self.check_start(start)?;
        self.check_time(tau_end, "run")?;
        let (p_end, s_end) = self.split(tau_end);
        let t = self.core.period;
        let mut events = Vec::new();
        let mut eng = self.engine(Extra::None, start);
        let mut obs = |n: Note| {
            if let Note::Switch { period, s, kind } = n {
                events.push(SwitchEvent {
                    tau: period as f64 * t + s,
                    kind,
                });
            }
        };
        let what = "run";
        while eng.period < p_end {
            eng.finish_period(&mut obs)
                .map_err(|f| self.fail(f, what))?;
        }
        eng.advance_to(s_end, &mut obs)
            .map_err(|f| self.fail(f, what))?;
        Ok(Trajectory {
            state: head(&eng.y),
            tau: tau_end,
            stats: eng.stats,
            events,
        })
    }

    /// States at the given non-decreasing times τ ≥ 0 from `start` at τ = 0; each time is stepped
    /// onto exactly, no interpolation (docs/model.md §2).
    pub fn states_at(
        &self,
        start: &StateVector,
        times: &[f64],
    ) -> Result<Vec<StateVector>, SimulateError> {
        self.check_start(start)?;
        let mut out = Vec::with_capacity(times.len());
        let mut eng = self.engine(Extra::None, start);
        let mut last = 0.0;
        let mut obs = |_: Note| {};
        for &tau in times {
            self.check_time(tau, "states_at")?;
            if tau < last {
                return Err(SimulateError::Request {
                    what: format!("states_at: times must be non-decreasing ({tau} after {last})"),
                });
            }
            last = tau;
            let (p, s) = self.split(tau);
            while eng.period < p {
                eng.finish_period(&mut obs)
                    .map_err(|f| self.fail(f, "states_at"))?;
            }
            eng.advance_to(s, &mut obs)
                .map_err(|f| self.fail(f, "states_at"))?;
            out.push(head(&eng.y));
        }
        Ok(out)
    }

    /// Plain integration over `periods` periods; returns the final state, the number of
    /// switching events and the work.
    pub(super) fn advance(
        &self,
        start: &StateVector,
        periods: usize,
        what: &str,
    ) -> Result<(StateVector, usize, Stats), SimulateError> {
        let mut eng = self.engine(Extra::None, start);
        let mut obs = |_: Note| {};
        for _ in 0..periods {
            eng.finish_period(&mut obs)
                .map_err(|f| self.fail(f, what))?;
        }
        Ok((head(&eng.y), eng.stats.events, eng.stats))
    }

    /// Stroboscopic (Poincaré) samples: the states at τ = T, 2T, …, `periods`·T from `start`
    /// at τ = 0 (docs/model.md §5).
    pub fn poincare(
        &self,
        start: &StateVector,
        periods: usize,
    ) -> Result<Vec<StateVector>, SimulateError> {
        self.check_start(start)?;
        if periods > super::MAX_POINCARE_PERIODS {
            return Err(SimulateError::Request {
                what: format!(
                    "Poincaré samples: {periods} periods (at most {})",
                    super::MAX_POINCARE_PERIODS
                ),
            });
        }
        let mut eng = self.engine(Extra::None, start);
        let mut out = Vec::with_capacity(periods);
        let mut obs = |_: Note| {};
        for _ in 0..periods {
            eng.finish_period(&mut obs)
                .map_err(|f| self.fail(f, "Poincaré samples"))?;
            out.push(head(&eng.y));
        }
        Ok(out)
    }

    /// Time history over `periods` periods from `start` (a period boundary, phase 0), sampled
    /// `samples_per_period` times per period on the dense output (docs/model.md §2). Started from a
    /// steady state's `final_state`, these are its last periods.
    pub fn time_history(
        &self,
        start: &StateVector,
        periods: usize,
        samples_per_period: usize,
    ) -> Result<TimeHistory, SimulateError> {
        self.check_start(start)?;
        if periods == 0 || samples_per_period == 0 {
            return Err(SimulateError::Request {
                what: format!(
                    "time history: periods = {periods} and samples_per_period = \
                     {samples_per_period} must both be >= 1"
                ),
            });
        }
        let t = self.core.period;
        let m = samples_per_period;
        let total = match periods.checked_mul(m) {
            Some(n) if n <= super::MAX_HISTORY_SAMPLES => n,
            _ => {
                return Err(SimulateError::Request {
                    what: format!(
                        "time history: {periods} periods × {m} samples per period (at most {} \
                         samples)",
                        super::MAX_HISTORY_SAMPLES
                    ),
                })
            }
        };
        let mut samples = Vec::with_capacity(total + 1);
        let mut events = Vec::new();
        let core = &self.core;
        let make = |tau: f64, s: f64, y: &StateVector| -> Sample {
            let mut q = [0.0; DOF];
            let mut v = [0.0; DOF];
            q.copy_from_slice(&y[..DOF]);
            v.copy_from_slice(&y[DOF..]);
            Sample {
                tau,
                q,
                v,
                lambda: y[LAMBDA],
                mesh_force: core.mesh_force(s, y),
            }
        };
        let mut next = 0usize;
        let mut eng = self.engine(Extra::None, start);
        {
            let mut obs = |n: Note| match n {
                Note::Step { period, dense } => {
                    let end = dense.s0 + dense.h;
                    while next < total && next / m == period {
                        let s = (next % m) as f64 * t / m as f64;
                        if s > end {
                            break;
                        }
                        let theta = ((s - dense.s0) / dense.h).clamp(0.0, 1.0);
                        let y = dense.state(theta);
                        samples.push(make(period as f64 * t + s, s, &y));
                        next += 1;
                    }
                }
                Note::Switch { period, s, kind } => events.push(SwitchEvent {
                    tau: period as f64 * t + s,
                    kind,
                }),
            };
            for _ in 0..periods {
                eng.finish_period(&mut obs)
                    .map_err(|f| self.fail(f, "time history"))?;
            }
        }
        let final_state = head(&eng.y);
        // Samples the steps did not reach (only possible through rounding at period ends).
        while samples.len() < total {
            let j = samples.len();
            let s = (j % m) as f64 * t / m as f64;
            samples.push(make((j / m) as f64 * t + s, s, &final_state));
        }
        samples.push(make(periods as f64 * t, 0.0, &final_state));
        Ok(TimeHistory {
            omega: self.core.omega,
            period: t,
            periods,
            samples_per_period: m,
            samples,
            events,
            final_state,
            stats: eng.stats,
        })
    }
}
