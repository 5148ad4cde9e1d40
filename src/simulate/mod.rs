//! Time-domain integration of the non-dimensional 7-DOF equations (MODEL.md §2): steady states,
//! their impact index (§6) and Floquet multipliers (§5), the independent check of the harmonic
//! balance (§9).
//!
//! The equations are integrated as a first-order system of 14 states `[q; q']`,
//! `q = (x1, y1, z1, x2, y2, z2, λ)` ([`crate::model::COORDINATES`]), on the full structure
//! ([`Model::structure_full`]) with kh(τ) and F(τ) from [`Model::kh_coefficients`] and
//! [`Model::forcing`], by an adaptive Dormand–Prince 5(4) method with dense output. The backlash
//! switching events λ = ±b are located on the dense output and stepped onto exactly, so the kinks
//! of the piecewise-linear force cost no accuracy; period boundaries τ = k·T, T = 2π/Ω, are hit
//! exactly (stroboscopic map).
//!
//! - [`Simulator`]: one model at one Ω: [`Simulator::run`], [`Simulator::states_at`],
//!   [`Simulator::poincare`], [`Simulator::time_history`], [`Simulator::monodromy`],
//!   [`Simulator::floquet`], [`Simulator::shoot`], [`Simulator::analyse`],
//!   [`Simulator::steady_state`].
//! - [`steady_state`], [`ramp`]: convenience entry points.
//! - [`state_from_hbm`], [`static_state`]: initial states.
//!
//! No printing and no file I/O; every failure is a [`SimulateError`] naming Ω, the model and what
//! was being done.

mod integrator;
mod system;

pub use integrator::{Stats, Switch};
pub use system::{Contact, DOF, LAMBDA, LAMBDA_DOT, STATE_DIM};

use crate::hbm::basis;
use crate::impact::Impact;
use crate::linalg::{self, EigenError};
use crate::model::{Model, RangeError, COORDINATES};
use integrator::{Dense, Engine, Failure, Note};
use nalgebra::{SMatrix, SVector};
use serde::Serialize;
use std::collections::VecDeque;
use system::{Core, Extra, System};

/// A state `[x1, y1, z1, x2, y2, z2, λ, x1', …, λ']` (MODEL.md §2).
pub type State = [f64; STATE_DIM];

type Mat14 = SMatrix<f64, STATE_DIM, STATE_DIM>;
type Vec14 = SVector<f64, STATE_DIM>;

/// Error control of the integrator (MODEL.md §2).
///
/// The defaults give λ and its extremes to about 1e-9 (see `tests/simulate.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Tolerances {
    /// Relative tolerance of the local error.
    pub rtol: f64,
    /// Absolute tolerance of the local error.
    pub atol: f64,
    /// Largest step, as a fraction of the excitation period T = 2π/Ω.
    pub h_max: f64,
    /// Cap on the steps (accepted and rejected) within one period.
    pub max_steps: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
            h_max: 0.25,
            max_steps: 200_000,
        }
    }
}

impl Tolerances {
    /// Range checks (MODEL.md §2).
    pub fn validate(&self) -> Result<(), SimulateError> {
        setting(
            "tolerances.rtol",
            self.rtol,
            |v| v > 0.0 && v < 1.0,
            "0 < rtol < 1",
        )?;
        setting("tolerances.atol", self.atol, |v| v > 0.0, "atol > 0")?;
        setting(
            "tolerances.h_max",
            self.h_max,
            |v| v > 0.0 && v <= 1.0,
            "0 < h_max <= 1 (fraction of the period)",
        )?;
        setting(
            "tolerances.max_steps",
            self.max_steps as f64,
            |v| v >= 10.0,
            "max_steps >= 10",
        )
    }
}

/// Newton shooting on the periodicity condition `Φ^k(x) = x` (MODEL.md §5), with the Jacobian
/// `M − I` from the variational equations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ShootingSettings {
    /// Converged when `‖Φ^k(x) − x‖∞ ≤ tol·(1 + ‖x‖∞)`.
    pub tol: f64,
    /// Newton iterations.
    pub max_iter: usize,
    /// Largest Newton step `‖δ‖∞/(1 + ‖x‖∞)`; larger steps abandon the iteration.
    pub max_step: f64,
}

impl Default for ShootingSettings {
    fn default() -> Self {
        ShootingSettings {
            tol: 2e-11,
            max_iter: 8,
            max_step: 5.0,
        }
    }
}

impl ShootingSettings {
    /// Range checks (MODEL.md §5).
    pub fn validate(&self) -> Result<(), SimulateError> {
        setting(
            "shooting.tol",
            self.tol,
            |v| v > 0.0 && v < 1e-2,
            "0 < tol < 1e-2",
        )?;
        setting(
            "shooting.max_iter",
            self.max_iter as f64,
            |v| v >= 1.0,
            "max_iter >= 1",
        )?;
        setting(
            "shooting.max_step",
            self.max_step,
            |v| v > 0.0,
            "max_step > 0",
        )
    }
}

/// How a steady state is found (MODEL.md §5–6).
///
/// Plain integration period by period until the stroboscopic map has converged to a period-k
/// cycle (k ≤ `max_order`), optionally accelerated by Newton shooting. An accelerated result is
/// accepted only if the orbit found is stable (all Floquet multipliers inside the unit circle)
/// *and* the plain trajectory from the state where shooting started follows the linearised
/// prediction `x* + M^j·(x_n − x*)` for `verify_blocks` further cycles, so the attractor reported
/// is the one plain integration approaches from the given start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SteadySettings {
    pub tolerances: Tolerances,
    /// Convergence of the stroboscopic map: estimated distance to the periodic orbit,
    /// `‖Δx‖∞/(1 + ‖x‖∞)`.
    pub strobe_tol: f64,
    /// Cap on the periods of plain integration before the motion is called non-periodic.
    pub max_periods: usize,
    /// Largest period k detected (the state returns after k excitation periods).
    pub max_order: usize,
    /// Use Newton shooting to accelerate convergence.
    pub accelerate: bool,
    /// Plain periods before the first shooting attempt.
    pub first_attempt: usize,
    /// Cap on shooting attempts.
    pub max_attempts: usize,
    /// Cycles of plain integration that must follow the linearised prediction.
    pub verify_blocks: usize,
    pub shooting: ShootingSettings,
    /// Harmonics of λ computed by the Fourier integrals (≥ 1).
    pub harmonics: usize,
    /// Periods analysed when no period k ≤ `max_order` is found.
    pub record_periods: usize,
    /// Also compute the Floquet multipliers of a periodic steady state.
    pub floquet: bool,
}

impl Default for SteadySettings {
    fn default() -> Self {
        SteadySettings {
            tolerances: Tolerances::default(),
            strobe_tol: 1e-9,
            max_periods: 3000,
            max_order: 8,
            accelerate: true,
            first_attempt: 4,
            max_attempts: 5,
            verify_blocks: 3,
            shooting: ShootingSettings::default(),
            harmonics: 1,
            record_periods: 8,
            floquet: false,
        }
    }
}

impl SteadySettings {
    /// Range checks of every setting (MODEL.md §5–6).
    pub fn validate(&self) -> Result<(), SimulateError> {
        self.tolerances.validate()?;
        self.shooting.validate()?;
        setting(
            "steady.strobe_tol",
            self.strobe_tol,
            |v| v > 0.0 && v < 1e-2,
            "0 < strobe_tol < 1e-2",
        )?;
        setting(
            "steady.max_periods",
            self.max_periods as f64,
            |v| v >= 1.0,
            "max_periods >= 1",
        )?;
        setting(
            "steady.max_order",
            self.max_order as f64,
            |v| (1.0..=64.0).contains(&v),
            "1 <= max_order <= 64",
        )?;
        setting(
            "steady.first_attempt",
            self.first_attempt as f64,
            |v| v >= 1.0,
            "first_attempt >= 1",
        )?;
        setting(
            "steady.verify_blocks",
            self.verify_blocks as f64,
            |v| v >= 2.0,
            "verify_blocks >= 2",
        )?;
        setting(
            "steady.harmonics",
            self.harmonics as f64,
            |v| (1.0..=64.0).contains(&v),
            "1 <= harmonics <= 64",
        )?;
        setting(
            "steady.record_periods",
            self.record_periods as f64,
            |v| v >= 1.0,
            "record_periods >= 1",
        )
    }
}

/// Everything that can go wrong in the time domain (MODEL.md §2, §5).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimulateError {
    #[error("invalid setting {name} = {value} (allowed: {allowed})")]
    Setting {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    #[error("Ω = {omega}: the excitation frequency must be finite and > 0")]
    Omega { omega: f64 },
    #[error("invalid model for time integration: {0}")]
    Model(#[from] RangeError),
    #[error("Ω = {omega}: start state component {index} ({name}) = {value} is not finite")]
    State {
        omega: f64,
        index: usize,
        name: String,
        value: f64,
    },
    #[error("initial state from the harmonic balance: {reason}")]
    Seed { reason: String },
    #[error("invalid request: {what}")]
    Request { what: String },
    #[error("Ω = {omega}, {what}: step size underflow (h = {h:e}) at τ = {tau} [{model}]")]
    StepSize {
        omega: f64,
        what: String,
        tau: f64,
        h: f64,
        model: String,
    },
    #[error(
        "Ω = {omega}, {what}: more than {max_steps} steps within one period at τ = {tau} \
         (raise tolerances.max_steps or loosen rtol/atol) [{model}]"
    )]
    StepLimit {
        omega: f64,
        what: String,
        tau: f64,
        max_steps: usize,
        model: String,
    },
    #[error("Ω = {omega}, {what}: the solution became non-finite near τ = {tau} [{model}]")]
    NonFinite {
        omega: f64,
        what: String,
        tau: f64,
        model: String,
    },
    #[error(
        "Ω = {omega}, {what}: contact switching does not progress at τ = {tau} \
         (λ = {lambda}, λ' = {velocity}) [{model}]"
    )]
    Chattering {
        omega: f64,
        what: String,
        tau: f64,
        lambda: f64,
        velocity: f64,
        model: String,
    },
    #[error("Ω = {omega}: Floquet multipliers over {periods} period(s): {source}")]
    Eigen {
        omega: f64,
        periods: usize,
        #[source]
        source: EigenError,
    },
    #[error(
        "Ω = {omega}: Newton shooting over {periods} period(s) did not converge: {reason} \
         after {iterations} iteration(s), residual {residual:e} (tol {tol:e}) [{model}]"
    )]
    Shooting {
        omega: f64,
        periods: usize,
        iterations: usize,
        residual: f64,
        tol: f64,
        reason: String,
        model: String,
    },
    #[error("ramp, {direction:?} sweep, point {index} (Ω = {omega}): {source}")]
    Ramp {
        direction: Direction,
        index: usize,
        omega: f64,
        #[source]
        source: Box<SimulateError>,
    },
}

fn setting(
    name: &'static str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &'static str,
) -> Result<(), SimulateError> {
    if value.is_finite() && ok(value) {
        Ok(())
    } else {
        Err(SimulateError::Setting {
            name,
            value,
            allowed,
        })
    }
}

/// A located backlash switching event at global time τ (MODEL.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SwitchEvent {
    pub tau: f64,
    pub kind: Switch,
}

/// Result of [`Simulator::run`]: the end state and the switching events (MODEL.md §1–2).
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    /// State at the end time.
    pub state: State,
    /// End time τ.
    pub tau: f64,
    /// Every switching event, in time order.
    pub events: Vec<SwitchEvent>,
    pub stats: Stats,
}

/// One sample of a time history (MODEL.md §2).
#[derive(Clone, Debug, Serialize)]
pub struct Sample {
    /// Time τ from the start of the history (a period boundary, excitation phase 0).
    pub tau: f64,
    /// Coordinates in the order of [`COORDINATES`].
    pub q: [f64; DOF],
    /// Their velocities d/dτ.
    pub v: [f64; DOF],
    /// λ (= `q[6]`).
    pub lambda: f64,
    /// Non-dimensional mesh force p = kh(τ)·f(λ; b) + 2ξh·λ'.
    pub mesh_force: f64,
}

/// A sampled time history, from the dense output (MODEL.md §2).
#[derive(Clone, Debug, Serialize)]
pub struct TimeHistory {
    pub omega: f64,
    /// Excitation period T = 2π/Ω.
    pub period: f64,
    pub periods: usize,
    pub samples_per_period: usize,
    /// `periods·samples_per_period + 1` samples at τ = j·T/samples_per_period (both ends
    /// included).
    pub samples: Vec<Sample>,
    pub events: Vec<SwitchEvent>,
    pub final_state: State,
    pub stats: Stats,
}

/// The monodromy matrix over k periods from a state (MODEL.md §5).
#[derive(Clone, Debug, Serialize)]
pub struct Monodromy {
    pub omega: f64,
    pub periods: usize,
    /// Start state x.
    pub start: State,
    /// Φ^k(x).
    pub end: State,
    /// ∂Φ^k/∂x, 14×14 row-major.
    pub matrix: Vec<f64>,
    /// Switching events along the way.
    pub events: usize,
    pub stats: Stats,
}

/// A Floquet multiplier (MODEL.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Multiplier {
    pub re: f64,
    pub im: f64,
    /// |μ|.
    pub modulus: f64,
}

impl Multiplier {
    /// As a complex number (MODEL.md §5).
    pub fn complex(&self) -> num_complex::Complex64 {
        num_complex::Complex64::new(self.re, self.im)
    }
}

/// Floquet multipliers of a periodic orbit from the monodromy matrix (MODEL.md §5).
#[derive(Clone, Debug, Serialize)]
pub struct Floquet {
    pub omega: f64,
    /// Period k of the orbit in excitation periods (the monodromy spans k·T).
    pub periods: usize,
    /// The 14 multipliers, largest modulus first.
    pub multipliers: Vec<Multiplier>,
    /// Largest |μ|.
    pub spectral_radius: f64,
    /// All |μ| < 1.
    pub stable: bool,
    /// Periodicity residual `‖Φ^k(x) − x‖∞/(1 + ‖x‖∞)` of the state used.
    pub residual: f64,
}

/// A periodic orbit found by Newton shooting (MODEL.md §5).
#[derive(Clone, Debug, Serialize)]
pub struct Shooting {
    pub omega: f64,
    pub periods: usize,
    /// State on the orbit at τ ≡ 0 (mod T).
    pub state: State,
    pub iterations: usize,
    /// `‖Φ^k(x) − x‖∞/(1 + ‖x‖∞)`.
    pub residual: f64,
    /// Floquet multipliers of the orbit (monodromy evaluated at `state`).
    pub floquet: Floquet,
    pub stats: Stats,
}

/// Extremes, Fourier coefficients and switching counts of λ over a run of whole periods
/// (MODEL.md §6).
#[derive(Clone, Debug, Serialize)]
pub struct Analysis {
    pub periods: usize,
    /// True minimum of λ (extremes refined on the dense output by a root of λ' = 0).
    pub lambda_min: f64,
    pub lambda_max: f64,
    /// Times of the extremes, from the start of the analysed run.
    pub tau_min: f64,
    pub tau_max: f64,
    /// Fourier coefficients of λ over the run, `[mean, c1, s1, c2, s2, …]` in θ = Ωτ, from
    /// quadrature states integrated with the solution.
    pub lambda_harmonics: Vec<f64>,
    /// λ crossing +b downwards (tooth separations).
    pub separations: usize,
    /// λ crossing −b downwards (back-side contacts).
    pub back_contacts: usize,
    /// λ crossing +b upwards (drive-side contacts).
    pub drive_contacts: usize,
    /// λ crossing −b upwards (back-side releases).
    pub back_releases: usize,
    /// State at the end of each period (the last is the final state).
    pub strobes: Vec<State>,
    pub stats: Stats,
}

/// A steady state of the time integration (MODEL.md §5–6).
#[derive(Clone, Debug, Serialize)]
pub struct SteadyState {
    pub omega: f64,
    /// k for a period-k response (the state returns after k excitation periods); `None` when no
    /// k ≤ `max_order` fits within `max_periods` (quasi-periodic or chaotic).
    pub period: Option<usize>,
    pub lambda_min: f64,
    pub lambda_max: f64,
    pub lambda_mean: f64,
    /// First-harmonic amplitude of λ at Ω, `sqrt(c1² + s1²)` over the analysed periods.
    pub lambda_amp: f64,
    /// `[mean, c1, s1, …]` of λ with `harmonics` harmonics.
    pub lambda_harmonics: Vec<f64>,
    /// Impact index from the true λ extremes (MODEL.md §6).
    pub impact: Impact,
    /// Tooth separations (λ crossing +b downwards) per excitation period.
    pub separations_per_period: f64,
    /// Back-side contacts (λ crossing −b downwards) per excitation period.
    pub back_contacts_per_period: f64,
    /// Periods over which the extremes, harmonics and counts are taken (k, or `record_periods`).
    pub analysed_periods: usize,
    /// Excitation periods of plain integration (transient, verification and analysis).
    pub periods: usize,
    /// Excitation periods integrated with the variational equations (shooting).
    pub variational_periods: usize,
    pub newton_iterations: usize,
    /// The state was obtained by verified Newton shooting rather than plain convergence.
    pub accelerated: bool,
    /// `‖x_k − x_0‖∞/(1 + ‖x‖∞)` over the analysed cycle; for a non-periodic response the
    /// smallest such return distance over k ≤ `max_order`.
    pub residual: f64,
    /// State at the end (a period boundary): on the orbit for a periodic response.
    pub final_state: State,
    /// Stroboscopic samples of the analysed periods.
    pub strobes: Vec<State>,
    pub stats: Stats,
    /// Floquet multipliers over k periods, if requested.
    pub floquet: Option<Floquet>,
}

/// Direction of a ramp in Ω (MODEL.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    Up,
    Down,
}

/// One point of a ramp: the steady state reached at Ω (MODEL.md §4, §6).
#[derive(Clone, Debug, Serialize)]
pub struct RampPoint {
    pub omega: f64,
    pub direction: Direction,
    pub steady: SteadyState,
}

/// An up-sweep and a down-sweep in Ω (MODEL.md §4, §9: jumps by time integration).
#[derive(Clone, Debug, Serialize)]
pub struct Ramp {
    /// Ω ascending, each point started from the previous point's final state.
    pub up: Vec<RampPoint>,
    /// Ω descending, started from the last up-sweep state.
    pub down: Vec<RampPoint>,
}

/// `max|a − b| / (1 + max|b|)`.
fn dist(a: &[f64], b: &[f64]) -> f64 {
    let mut d: f64 = 0.0;
    let mut s: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        d = d.max((x - y).abs());
        s = s.max(y.abs());
    }
    d / (1.0 + s)
}

fn head(y: &[f64]) -> State {
    let mut x = [0.0; STATE_DIM];
    x.copy_from_slice(&y[..STATE_DIM]);
    x
}

/// One model at one excitation frequency Ω: the integrator and everything built on it
/// (MODEL.md §2, §5, §6).
#[derive(Clone, Debug)]
pub struct Simulator {
    core: Core,
    tol: Tolerances,
    model: Model,
}

impl Simulator {
    /// Validate the model, Ω and tolerances and set up the equations of MODEL.md §2.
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

    /// Excitation (mesh) frequency Ω (MODEL.md §2).
    pub fn omega(&self) -> f64 {
        self.core.omega
    }

    /// Excitation period T = 2π/Ω (MODEL.md §2).
    pub fn period(&self) -> f64 {
        self.core.period
    }

    /// The model integrated (MODEL.md §2).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The integrator's error control (MODEL.md §2).
    pub fn tolerances(&self) -> &Tolerances {
        &self.tol
    }

    /// Right-hand side of the first-order system at τ (MODEL.md §2), with the true backlash
    /// function.
    pub fn derivative(&self, tau: f64, x: &State) -> State {
        let mode = Contact::of(x[LAMBDA], x[LAMBDA_DOT], self.core.b);
        let mut dy = [0.0; STATE_DIM];
        self.core.physical(tau, x, mode, &mut dy);
        dy
    }

    /// Mesh force p = kh(τ)·f(λ; b) + 2ξh·λ' (MODEL.md §2).
    pub fn mesh_force(&self, tau: f64, x: &State) -> f64 {
        self.core.mesh_force(tau, x)
    }

    fn fail(&self, f: Failure, what: &str) -> SimulateError {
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

    fn check_start(&self, x: &State) -> Result<(), SimulateError> {
        for (index, &value) in x.iter().enumerate() {
            if !value.is_finite() {
                let c = COORDINATES[index % DOF];
                let name = if index < DOF {
                    c.to_string()
                } else {
                    format!("{c}'")
                };
                return Err(SimulateError::State {
                    omega: self.core.omega,
                    index,
                    name,
                    value,
                });
            }
        }
        Ok(())
    }

    fn engine(&self, extra: Extra, x: &State) -> Engine<'_> {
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
    fn split(&self, tau: f64) -> (usize, f64) {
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

    fn check_time(&self, tau: f64, what: &str) -> Result<(), SimulateError> {
        if tau.is_finite() && tau >= 0.0 && tau / self.core.period < 1e9 {
            Ok(())
        } else {
            Err(SimulateError::Request {
                what: format!("{what}: time τ = {tau} must be finite, >= 0 and < 1e9 periods"),
            })
        }
    }

    /// Integrate from `start` at τ = 0 (excitation phase 0) to `tau_end`, recording every
    /// switching event (MODEL.md §1–2).
    pub fn run(&self, start: &State, tau_end: f64) -> Result<Run, SimulateError> {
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
        Ok(Run {
            state: head(&eng.y),
            tau: tau_end,
            stats: eng.stats,
            events,
        })
    }

    /// States at the given non-decreasing times τ ≥ 0 from `start` at τ = 0; each time is stepped
    /// onto exactly, no interpolation (MODEL.md §2).
    pub fn states_at(&self, start: &State, times: &[f64]) -> Result<Vec<State>, SimulateError> {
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
    fn advance(
        &self,
        start: &State,
        periods: usize,
        what: &str,
    ) -> Result<(State, usize, Stats), SimulateError> {
        let mut eng = self.engine(Extra::None, start);
        let mut obs = |_: Note| {};
        for _ in 0..periods {
            eng.finish_period(&mut obs)
                .map_err(|f| self.fail(f, what))?;
        }
        Ok((head(&eng.y), eng.stats.events, eng.stats))
    }

    /// Stroboscopic (Poincaré) samples: the states at τ = T, 2T, …, `periods`·T from `start`
    /// at τ = 0 (MODEL.md §5).
    pub fn poincare(&self, start: &State, periods: usize) -> Result<Vec<State>, SimulateError> {
        self.check_start(start)?;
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
    /// `samples_per_period` times per period on the dense output (MODEL.md §2). Started from a
    /// steady state's `final_state`, these are its last periods.
    pub fn time_history(
        &self,
        start: &State,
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
        let total = periods * m;
        let mut samples = Vec::with_capacity(total + 1);
        let mut events = Vec::new();
        let core = &self.core;
        let make = |tau: f64, s: f64, y: &State| -> Sample {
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

    /// Monodromy matrix over `periods` periods from `start`: the 14×14 variational equations
    /// integrated along the trajectory (MODEL.md §5). The mesh force is continuous at λ = ±b, so
    /// no saltation matrix is needed; its Jacobian jumps there, which the event location handles.
    pub fn monodromy(&self, start: &State, periods: usize) -> Result<Monodromy, SimulateError> {
        self.check_start(start)?;
        if periods == 0 {
            return Err(SimulateError::Request {
                what: "monodromy over 0 periods".into(),
            });
        }
        let mut eng = self.engine(Extra::Variational(STATE_DIM), start);
        let mut obs = |_: Note| {};
        for _ in 0..periods {
            eng.finish_period(&mut obs)
                .map_err(|f| self.fail(f, "variational equations (monodromy)"))?;
        }
        let mut matrix = vec![0.0; STATE_DIM * STATE_DIM];
        for c in 0..STATE_DIM {
            for r in 0..STATE_DIM {
                matrix[r * STATE_DIM + c] = eng.y[STATE_DIM * (c + 1) + r];
            }
        }
        Ok(Monodromy {
            omega: self.core.omega,
            periods,
            start: *start,
            end: head(&eng.y),
            matrix,
            events: eng.stats.events,
            stats: eng.stats,
        })
    }

    fn floquet_of(&self, mono: &Monodromy, x: &State) -> Result<Floquet, SimulateError> {
        let mut a = mono.matrix.clone();
        let ev = linalg::eigenvalues(&mut a, STATE_DIM).map_err(|source| SimulateError::Eigen {
            omega: self.core.omega,
            periods: mono.periods,
            source,
        })?;
        let mut multipliers: Vec<Multiplier> = ev
            .iter()
            .map(|z| Multiplier {
                re: z.re,
                im: z.im,
                modulus: z.norm(),
            })
            .collect();
        multipliers.sort_by(|a, b| b.modulus.total_cmp(&a.modulus));
        let spectral_radius = multipliers.first().map_or(0.0, |m| m.modulus);
        Ok(Floquet {
            omega: self.core.omega,
            periods: mono.periods,
            stable: spectral_radius < 1.0,
            spectral_radius,
            multipliers,
            residual: dist(&mono.end, x),
        })
    }

    /// Floquet multipliers of the orbit through `x` over `periods` periods (x should be on a
    /// converged periodic orbit; the residual is reported) (MODEL.md §5).
    pub fn floquet(&self, x: &State, periods: usize) -> Result<Floquet, SimulateError> {
        let mono = self.monodromy(x, periods)?;
        self.floquet_of(&mono, x)
    }

    /// Newton iteration on `Φ^k(x) = x` from `x0`. Never fails for lack of convergence (the
    /// outcome says so); fails only if the integration itself fails.
    fn newton(
        &self,
        x0: &State,
        k: usize,
        st: &ShootingSettings,
        stats: &mut Stats,
        variational_periods: &mut usize,
    ) -> Result<NewtonOutcome, SimulateError> {
        let mut x = *x0;
        let mut mono = self.monodromy(&x, k)?;
        stats.add(&mono.stats);
        *variational_periods += k;
        let mut r = sub(&mono.end, &x);
        let mut iterations = 0;
        let mut affine = mono.events == 0;
        let b = self.core.b;
        loop {
            let residual = norm(&r) / (1.0 + norm(&x));
            let done = |x: State, mono: Monodromy, converged, reason: &str, affine| NewtonOutcome {
                state: x,
                iterations,
                residual,
                converged,
                reason: reason.to_string(),
                monodromy: mono,
                affine,
            };
            if residual <= st.tol {
                return Ok(done(x, mono, true, "converged", affine));
            }
            if iterations >= st.max_iter {
                return Ok(done(x, mono, false, "iteration cap", false));
            }
            let a = Mat14::from_fn(|i, j| {
                mono.matrix[i * STATE_DIM + j] - if i == j { 1.0 } else { 0.0 }
            });
            let rhs = -Vec14::from_column_slice(&r);
            let delta = match a.lu().solve(&rhs) {
                Some(d) if d.iter().all(|v| v.is_finite()) => d,
                _ => return Ok(done(x, mono, false, "singular M − I", false)),
            };
            let step = delta.amax() / (1.0 + norm(&x));
            if step > st.max_step {
                return Ok(done(x, mono, false, "Newton step too large", false));
            }
            let mode_before = Contact::of(x[LAMBDA], x[LAMBDA_DOT], b);
            for i in 0..STATE_DIM {
                x[i] += delta[i];
            }
            iterations += 1;
            let (phi, events, st_plain) = self.advance(&x, k, "Newton shooting")?;
            stats.add(&st_plain);
            r = sub(&phi, &x);
            let residual = norm(&r) / (1.0 + norm(&x));
            if residual <= st.tol {
                // The monodromy is that of the previous iterate; it is exact for this one too if
                // both trajectories stay in one contact mode (the flow is then affine).
                let same = events == 0
                    && affine
                    && mode_before == Contact::of(x[LAMBDA], x[LAMBDA_DOT], b);
                return Ok(NewtonOutcome {
                    state: x,
                    iterations,
                    residual,
                    converged: true,
                    reason: "converged".into(),
                    monodromy: mono,
                    affine: same,
                });
            }
            mono = self.monodromy(&x, k)?;
            stats.add(&mono.stats);
            *variational_periods += k;
            affine = mono.events == 0;
            r = sub(&mono.end, &x);
        }
    }

    /// Newton shooting for a periodic orbit of period `periods`·T from `x0` (MODEL.md §5),
    /// with its Floquet multipliers. Converges to unstable orbits too (that is its purpose:
    /// checking Hill's method where plain integration leaves the orbit).
    pub fn shoot(
        &self,
        x0: &State,
        periods: usize,
        st: &ShootingSettings,
    ) -> Result<Shooting, SimulateError> {
        self.check_start(x0)?;
        st.validate()?;
        if periods == 0 {
            return Err(SimulateError::Request {
                what: "shooting over 0 periods".into(),
            });
        }
        let mut stats = Stats::default();
        let mut vp = 0;
        let out = self.newton(x0, periods, st, &mut stats, &mut vp)?;
        if !out.converged {
            return Err(SimulateError::Shooting {
                omega: self.core.omega,
                periods,
                iterations: out.iterations,
                residual: out.residual,
                tol: st.tol,
                reason: out.reason,
                model: self.model.describe(),
            });
        }
        let mono = if out.monodromy.start == out.state || out.affine {
            out.monodromy
        } else {
            let m = self.monodromy(&out.state, periods)?;
            stats.add(&m.stats);
            m
        };
        let mut floquet = self.floquet_of(&mono, &out.state)?;
        floquet.residual = out.residual;
        Ok(Shooting {
            omega: self.core.omega,
            periods,
            state: out.state,
            iterations: out.iterations,
            residual: out.residual,
            floquet,
            stats,
        })
    }

    /// Integrate `periods` periods from `x` and analyse λ (MODEL.md §6): true extremes (roots of
    /// λ' = 0 on the dense output), Fourier coefficients with `harmonics` harmonics (quadrature
    /// states), switching counts and stroboscopic samples.
    pub fn analyse(
        &self,
        x: &State,
        periods: usize,
        harmonics: usize,
    ) -> Result<Analysis, SimulateError> {
        self.check_start(x)?;
        if periods == 0 || harmonics == 0 {
            return Err(SimulateError::Request {
                what: format!(
                    "analysis over {periods} period(s) with {harmonics} harmonic(s): both must \
                     be >= 1"
                ),
            });
        }
        let t = self.core.period;
        let mut ext = Extremes::new(x[LAMBDA]);
        let mut counts = [0usize; 4];
        let mut strobes = Vec::with_capacity(periods);
        let mut eng = self.engine(Extra::Quadrature(harmonics), x);
        {
            let mut obs = |n: Note| match n {
                Note::Step { period, dense } => ext.step(dense, period as f64 * t),
                Note::Switch { kind, .. } => counts[kind as usize] += 1,
            };
            for _ in 0..periods {
                eng.finish_period(&mut obs)
                    .map_err(|f| self.fail(f, "steady-state analysis"))?;
                strobes.push(head(&eng.y));
            }
        }
        let span = periods as f64 * t;
        let q = &eng.y[STATE_DIM..];
        let lambda_harmonics = q
            .iter()
            .enumerate()
            .map(|(i, v)| if i == 0 { v / span } else { 2.0 * v / span })
            .collect();
        Ok(Analysis {
            periods,
            lambda_min: ext.min,
            lambda_max: ext.max,
            tau_min: ext.tau_min,
            tau_max: ext.tau_max,
            lambda_harmonics,
            drive_contacts: counts[Switch::DriveContact as usize],
            separations: counts[Switch::Separation as usize],
            back_contacts: counts[Switch::BackContact as usize],
            back_releases: counts[Switch::BackRelease as usize],
            strobes,
            stats: eng.stats,
        })
    }

    /// Steady state from `start` (MODEL.md §5–6); see [`SteadySettings`] for the method.
    pub fn steady_state(
        &self,
        start: &State,
        settings: &SteadySettings,
    ) -> Result<SteadyState, SimulateError> {
        settings.validate()?;
        self.check_start(start)?;
        let kmax = settings.max_order;
        let tol = settings.strobe_tol;
        let cap = 3 * kmax + 1;
        let mut hist: VecDeque<State> = VecDeque::with_capacity(cap + 1);
        hist.push_back(*start);
        let mut sig: VecDeque<[usize; 4]> = VecDeque::with_capacity(cap + 1);
        let mut stats = Stats::default();
        let mut periods = 0usize;
        let mut vperiods = 0usize;
        let mut newton_iterations = 0usize;
        let mut attempts = 0usize;
        let mut next_attempt = settings.first_attempt;
        let mut gap = settings.first_attempt.max(8);
        let mut found: Option<(State, usize, bool, Option<Monodromy>)> = None;
        let mut pending: Option<(State, Monodromy)> = None;
        let mut unstable = vec![0usize; kmax + 1];
        let mut eng = self.engine(Extra::None, start);
        let what = "steady state (plain integration)";

        let plain_period = |eng: &mut Engine,
                            hist: &mut VecDeque<State>,
                            sig: &mut VecDeque<[usize; 4]>,
                            periods: &mut usize|
         -> Result<State, SimulateError> {
            let mut counts = [0usize; 4];
            eng.finish_period(&mut |n: Note| {
                if let Note::Switch { kind, .. } = n {
                    counts[kind as usize] += 1;
                }
            })
            .map_err(|f| self.fail(f, what))?;
            *periods += 1;
            let x = head(&eng.y);
            hist.push_back(x);
            if hist.len() > cap {
                hist.pop_front();
            }
            sig.push_back(counts);
            if sig.len() > cap {
                sig.pop_front();
            }
            Ok(x)
        };

        while periods < settings.max_periods {
            let x = plain_period(&mut eng, &mut hist, &mut sig, &mut periods)?;
            if let Some(k) = plain_converged(&hist, kmax, tol) {
                found = Some((x, k, false, None));
                break;
            }
            if !(settings.accelerate && periods >= next_attempt && attempts < settings.max_attempts)
            {
                continue;
            }
            let k = candidate_order(&hist, kmax);
            // Attempt only once the switching pattern repeats (past the impact transient), and
            // not for an order whose shooting twice found only unstable orbits.
            let n = sig.len();
            if n < 2 * k || sig.range(n - 2 * k..n - k).ne(sig.range(n - k..)) || unstable[k] >= 2 {
                next_attempt = periods + 1;
                continue;
            }
            attempts += 1;
            next_attempt = periods + gap;
            gap *= 2;
            // A stable orbit found earlier whose verification failed is re-verified from the
            // current state without shooting again.
            let cand = match pending.take() {
                Some(c) if c.1.periods == k => c,
                _ => {
                    let out = self.newton(&x, k, &settings.shooting, &mut stats, &mut vperiods)?;
                    newton_iterations += out.iterations;
                    if !out.converged {
                        continue;
                    }
                    let xs = out.state;
                    let mono = if out.affine || dist(&out.monodromy.start, &xs) <= 1e-7 {
                        out.monodromy
                    } else {
                        let m = self.monodromy(&xs, k)?;
                        stats.add(&m.stats);
                        vperiods += k;
                        m
                    };
                    if !self.floquet_of(&mono, &xs)?.stable {
                        unstable[k] += 1;
                        continue;
                    }
                    (xs, mono)
                }
            };
            // Verification: the plain trajectory from x follows x* + M^j·(x − x*).
            let xs = cand.0;
            let m = Mat14::from_row_slice(&cand.1.matrix);
            let e0 = Vec14::from_column_slice(&sub(&x, &xs));
            let scale = 1.0 + norm(&xs);
            let allowed = 0.05 * e0.amax() / scale + 10.0 * tol;
            let mut pred = e0;
            let mut ok = true;
            for _ in 0..settings.verify_blocks {
                let mut xj = x;
                for _ in 0..k {
                    xj = plain_period(&mut eng, &mut hist, &mut sig, &mut periods)?;
                }
                pred = m * pred;
                let dev = (0..STATE_DIM)
                    .map(|i| (xj[i] - xs[i] - pred[i]).abs())
                    .fold(0.0, f64::max)
                    / scale;
                if dev.is_nan() || dev > allowed {
                    ok = false;
                    break;
                }
            }
            if ok {
                found = Some((xs, k, true, Some(cand.1)));
                break;
            }
            pending = Some(cand);
        }

        let (x_end, k, accelerated, mono) = match found {
            Some((x, k, acc, mono)) => (x, Some(k), acc, mono),
            None => (head(&eng.y), None, false, None),
        };
        stats.add(&eng.stats);
        let analysed = k.unwrap_or(settings.record_periods);
        let an = self.analyse(&x_end, analysed, settings.harmonics)?;
        stats.add(&an.stats);
        periods += analysed;
        let (period, residual) = match k {
            Some(k) => {
                // The smallest divisor j of k over which the state returns.
                let back = |j: usize| dist(&an.strobes[j - 1], &x_end);
                let j = (1..=k)
                    .find(|j| k % j == 0 && back(*j) <= 10.0 * tol)
                    .unwrap_or(k);
                (Some(j), back(k))
            }
            None => {
                let r = (1..=kmax.min(hist.len() - 1))
                    .map(|j| dist(&hist[hist.len() - 1], &hist[hist.len() - 1 - j]))
                    .fold(f64::INFINITY, f64::min);
                (None, r)
            }
        };
        let floquet = match (period, settings.floquet) {
            (Some(j), true) => match mono {
                Some(m) if m.periods == j => Some(self.floquet_of(&m, &x_end)?),
                _ => {
                    let m = self.monodromy(&x_end, j)?;
                    stats.add(&m.stats);
                    vperiods += j;
                    Some(self.floquet_of(&m, &x_end)?)
                }
            },
            _ => None,
        };
        let h = &an.lambda_harmonics;
        let per = analysed as f64;
        Ok(SteadyState {
            omega: self.core.omega,
            period,
            lambda_min: an.lambda_min,
            lambda_max: an.lambda_max,
            lambda_mean: h[0],
            lambda_amp: basis::amplitude(h, 1),
            lambda_harmonics: h.clone(),
            impact: Impact::classify(an.lambda_min, an.lambda_max, self.core.b),
            separations_per_period: an.separations as f64 / per,
            back_contacts_per_period: an.back_contacts as f64 / per,
            analysed_periods: analysed,
            periods,
            variational_periods: vperiods,
            newton_iterations,
            accelerated,
            residual,
            final_state: an.strobes[analysed - 1],
            strobes: an.strobes,
            stats,
            floquet,
        })
    }
}

/// Outcome of the Newton iteration.
struct NewtonOutcome {
    state: State,
    iterations: usize,
    residual: f64,
    converged: bool,
    reason: String,
    /// Monodromy at the last linearisation point.
    monodromy: Monodromy,
    /// The monodromy is exact at `state` (no switching on either trajectory).
    affine: bool,
}

fn sub(a: &[f64], b: &[f64]) -> State {
    let mut d = [0.0; STATE_DIM];
    for i in 0..STATE_DIM {
        d[i] = a[i] - b[i];
    }
    d
}

fn norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Smallest k ≤ kmax for which the stroboscopic sequence has converged to a k-cycle: the
/// return distance d_k is below `tol` and so is the remaining distance estimated from the
/// contraction of successive return distances (d·ρ/(1 − ρ)).
fn plain_converged(hist: &VecDeque<State>, kmax: usize, tol: f64) -> Option<usize> {
    let n = hist.len() - 1;
    let x = &hist[n];
    for k in 1..=kmax.min(n) {
        let d = dist(x, &hist[n - k]);
        if d > tol {
            continue;
        }
        if d <= 0.01 * tol {
            return Some(k);
        }
        let mut rho: f64 = 0.0;
        let mut have = 0;
        let mut later = d;
        for j in 1..=2 {
            if n < (j + 1) * k {
                break;
            }
            let dj = dist(&hist[n - j * k], &hist[n - (j + 1) * k]);
            rho = rho.max(if dj > 0.0 { later / dj } else { 1.0 });
            later = dj;
            have += 1;
        }
        if have > 0 && rho < 1.0 && d * rho / (1.0 - rho) <= tol {
            return Some(k);
        }
    }
    None
}

/// Order of the cycle to shoot for: 1 unless the stroboscopic return distance over some m ≥ 2
/// is much smaller than over one period (a period-m motion).
fn candidate_order(hist: &VecDeque<State>, kmax: usize) -> usize {
    let n = hist.len() - 1;
    if n < 2 {
        return 1;
    }
    let d1 = dist(&hist[n], &hist[n - 1]);
    (2..=kmax.min(n))
        .find(|&m| dist(&hist[n], &hist[n - m]) <= 0.1 * d1)
        .unwrap_or(1)
}

/// Running extremes of λ over dense steps.
struct Extremes {
    min: f64,
    max: f64,
    tau_min: f64,
    tau_max: f64,
}

impl Extremes {
    fn new(lam0: f64) -> Extremes {
        Extremes {
            min: lam0,
            max: lam0,
            tau_min: 0.0,
            tau_max: 0.0,
        }
    }

    fn consider(&mut self, lam: f64, tau: f64) {
        if lam < self.min {
            self.min = lam;
            self.tau_min = tau;
        }
        if lam > self.max {
            self.max = lam;
            self.tau_max = tau;
        }
    }

    /// Endpoints of the step and every root of λ' on its dense output.
    fn step(&mut self, d: &Dense, t0: f64) {
        let at = |th: f64| t0 + d.s0 + th * d.h;
        self.consider(d.value(LAMBDA, 1.0), at(1.0));
        const SUB: usize = 4;
        let v = |th: f64| d.value(LAMBDA_DOT, th);
        let mut ta = 0.0;
        let mut va = v(0.0);
        for j in 1..=SUB {
            let tb = j as f64 / SUB as f64;
            let vb = v(tb);
            if va != 0.0 && (va > 0.0) != (vb > 0.0) {
                let th = if vb == 0.0 {
                    tb
                } else {
                    integrator::bracket_root(v, ta, va, tb, vb, 1e-15)
                };
                self.consider(d.value(LAMBDA, th), at(th));
            }
            ta = tb;
            va = vb;
        }
    }
}

/// Steady state of `model` at Ω from `start` (MODEL.md §5–6); see [`SteadySettings`].
pub fn steady_state(
    model: &Model,
    omega: f64,
    start: &State,
    settings: &SteadySettings,
) -> Result<SteadyState, SimulateError> {
    settings.validate()?;
    Simulator::new(model, omega, &settings.tolerances)?.steady_state(start, settings)
}

/// Up-sweep over the Ω values in ascending order, then down-sweep in descending order, each
/// point started from the previous point's final state (the first from `start`, the down-sweep
/// from the last up-sweep state) (MODEL.md §4, §9).
pub fn ramp(
    model: &Model,
    omegas: &[f64],
    start: &State,
    settings: &SteadySettings,
    progress: &dyn Fn(),
) -> Result<Ramp, SimulateError> {
    settings.validate()?;
    if omegas.is_empty() {
        return Err(SimulateError::Request {
            what: "ramp: no Ω values".into(),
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

/// Initial state at τ = 0 from harmonic-balance coefficients of the 7 coordinates (layout
/// `[mean, cos1, sin1, …]` in θ = Ωτ, as from [`crate::hbm::Hbm::coordinates`]): the series value
/// and the velocity Ω·dq/dθ (MODEL.md §3).
pub fn state_from_hbm(coords: &[Vec<f64>], omega: f64) -> Result<State, SimulateError> {
    if coords.len() != DOF {
        return Err(SimulateError::Seed {
            reason: format!("{} coefficient vectors given, {DOF} expected", coords.len()),
        });
    }
    if !(omega.is_finite() && omega > 0.0) {
        return Err(SimulateError::Omega { omega });
    }
    let mut x = [0.0; STATE_DIM];
    for (i, c) in coords.iter().enumerate() {
        if c.is_empty() || c.len() % 2 == 0 {
            return Err(SimulateError::Seed {
                reason: format!(
                    "coordinate {} has {} coefficients; expected 2H+1 (mean, cos, sin, …)",
                    COORDINATES[i],
                    c.len()
                ),
            });
        }
        if let Some(v) = c.iter().find(|v| !v.is_finite()) {
            return Err(SimulateError::Seed {
                reason: format!(
                    "coordinate {} has a non-finite coefficient {v}",
                    COORDINATES[i]
                ),
            });
        }
        x[i] = basis::evaluate(c, 0.0);
        x[DOF + i] = omega * basis::evaluate_derivative(c, 0.0);
    }
    Ok(x)
}

/// The static contact state (MODEL.md §2 with mean stiffness kh = 1 and no dynamic excitation):
/// p = fpm, λ = b + fpm, supports deflected by `−weight·fpm/k`, all velocities zero.
pub fn static_state(model: &Model) -> State {
    let s = model.structure_full();
    let mut x = [0.0; STATE_DIM];
    let mean_kh = model.kh_coefficients()[0];
    for (o, osc) in s.oscillators.iter().enumerate() {
        x[o] = -osc.weight * model.fpm / osc.k;
    }
    x[LAMBDA] = model.b + model.fpm / mean_kh;
    x
}
