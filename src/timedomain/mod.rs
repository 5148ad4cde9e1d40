//! Time-domain integration of the non-dimensional 7-DOF equations (docs/model.md §2): steady states,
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

mod floquet;
mod integrator;
mod ramp;
mod simulator;
mod steady;
mod system;

pub use integrator::{Stats, Switch};

/// Largest time history, in samples (periods × samples per period): each sample is 17 numbers
/// in memory (≈ 140 B) and a `time.csv` row of ≈ 300 B, so 5·10⁶ samples are ≈ 0.7 GB of
/// memory and ≈ 1.5 GB of CSV.
pub const MAX_HISTORY_SAMPLES: usize = 5_000_000;
/// Largest number of stroboscopic periods: a period costs ≈ 0.1 ms to integrate on one core,
/// so 10⁶ periods take ≈ 2 minutes.
pub const MAX_POINCARE_PERIODS: usize = 1_000_000;
/// Largest number of Ω points of a ramp: each point is a steady state (≈ 2 ms and up to tens
/// of ms near resonances), up and down, so 10⁵ points take minutes to an hour.
pub const MAX_RAMP_POINTS: usize = 100_000;
pub use ramp::{ramp, Direction, Hysteresis, Ramp, RampPoint};
pub use simulator::Simulator;
pub use steady::{state_from_hbm, static_state, steady_state};
pub use system::{Contact, DOF, LAMBDA, LAMBDA_DOT, STATE_DIM};

use crate::impact::Impact;
use crate::linalg::EigenError;
use crate::model::RangeError;
use nalgebra::{SMatrix, SVector};
use serde::Serialize;

/// A state `[x1, y1, z1, x2, y2, z2, λ, x1', …, λ']` (docs/model.md §2).
pub type StateVector = [f64; STATE_DIM];

pub(crate) type Mat14 = SMatrix<f64, STATE_DIM, STATE_DIM>;
pub(crate) type Vec14 = SVector<f64, STATE_DIM>;

/// Error control of the integrator (docs/model.md §2).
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
    /// Range checks (docs/model.md §2).
    pub fn validate(&self) -> Result<(), SimulateError> {
        setting(
            "simulate.rtol",
            self.rtol,
            |v| (1e-14..1.0).contains(&v),
            "1e-14 <= rtol < 1 (below that the double precision cannot follow)",
        )?;
        setting("simulate.atol", self.atol, |v| v > 0.0, "atol > 0")?;
        setting(
            "simulate.h_max",
            self.h_max,
            |v| v > 0.0 && v <= 1.0,
            "0 < h_max <= 1 (fraction of the period)",
        )?;
        setting(
            "simulate.max_steps",
            self.max_steps as f64,
            |v| (10.0..=1e8).contains(&v),
            "10 <= max_steps <= 1e8",
        )
    }
}

/// Newton shooting on the periodicity condition `Φ^k(x) = x` (docs/model.md §5), with the Jacobian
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
    /// Range checks (docs/model.md §5).
    pub fn validate(&self) -> Result<(), SimulateError> {
        setting(
            "simulate.shooting_tol",
            self.tol,
            |v| v > 0.0 && v < 1e-2,
            "0 < tol < 1e-2",
        )?;
        setting(
            "simulate.shooting_max_iter",
            self.max_iter as f64,
            |v| v >= 1.0,
            "max_iter >= 1",
        )?;
        setting(
            "simulate.shooting_max_step",
            self.max_step,
            |v| v > 0.0,
            "max_step > 0",
        )
    }
}

/// How a steady state is found (docs/model.md §5–6).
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
    /// Range checks of every setting (docs/model.md §5–6).
    pub fn validate(&self) -> Result<(), SimulateError> {
        self.tolerances.validate()?;
        self.shooting.validate()?;
        setting(
            "simulate.strobe_tol",
            self.strobe_tol,
            |v| v > 0.0 && v < 1e-2,
            "0 < strobe_tol < 1e-2",
        )?;
        setting(
            "simulate.max_periods",
            self.max_periods as f64,
            |v| (1.0..=1e5).contains(&v),
            "1 <= max_periods <= 100000 (≈ 0.1 ms of integration per period)",
        )?;
        setting(
            "simulate.max_order",
            self.max_order as f64,
            |v| (1.0..=64.0).contains(&v),
            "1 <= max_order <= 64",
        )?;
        setting(
            "simulate.first_attempt",
            self.first_attempt as f64,
            |v| v >= 1.0,
            "first_attempt >= 1",
        )?;
        setting(
            "simulate.verify_blocks",
            self.verify_blocks as f64,
            |v| v >= 2.0,
            "verify_blocks >= 2",
        )?;
        setting(
            "simulate.harmonics",
            self.harmonics as f64,
            |v| (1.0..=64.0).contains(&v),
            "1 <= harmonics <= 64",
        )?;
        setting(
            "simulate.record_periods",
            self.record_periods as f64,
            |v| v >= 1.0,
            "record_periods >= 1",
        )
    }
}

/// Everything that can go wrong in the time domain (docs/model.md §2, §5).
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
    StateVector {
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

/// A located backlash switching event at global time τ (docs/model.md §1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SwitchEvent {
    pub tau: f64,
    pub kind: Switch,
}

/// Result of [`Simulator::run`]: the end state and the switching events (docs/model.md §1–2).
#[derive(Clone, Debug, Serialize)]
pub struct Trajectory {
    /// StateVector at the end time.
    pub state: StateVector,
    /// End time τ.
    pub tau: f64,
    /// Every switching event, in time order.
    pub events: Vec<SwitchEvent>,
    pub stats: Stats,
}

/// One sample of a time history (docs/model.md §2).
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

/// A sampled time history, from the dense output (docs/model.md §2).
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
    pub final_state: StateVector,
    pub stats: Stats,
}

/// The monodromy matrix over k periods from a state (docs/model.md §5).
#[derive(Clone, Debug, Serialize)]
pub struct Monodromy {
    pub omega: f64,
    pub periods: usize,
    /// Start state x.
    pub start: StateVector,
    /// Φ^k(x).
    pub end: StateVector,
    /// ∂Φ^k/∂x, 14×14 row-major.
    pub matrix: Vec<f64>,
    /// Switching events along the way.
    pub events: usize,
    pub stats: Stats,
}

/// A Floquet multiplier (docs/model.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Multiplier {
    pub re: f64,
    pub im: f64,
    /// |μ|.
    pub modulus: f64,
}

impl Multiplier {
    /// As a complex number (docs/model.md §5).
    pub fn complex(&self) -> num_complex::Complex64 {
        num_complex::Complex64::new(self.re, self.im)
    }
}

/// Floquet multipliers of a periodic orbit from the monodromy matrix (docs/model.md §5).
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

/// A periodic orbit found by Newton shooting (docs/model.md §5).
#[derive(Clone, Debug, Serialize)]
pub struct Shooting {
    pub omega: f64,
    pub periods: usize,
    /// StateVector on the orbit at τ ≡ 0 (mod T).
    pub state: StateVector,
    pub iterations: usize,
    /// `‖Φ^k(x) − x‖∞/(1 + ‖x‖∞)`.
    pub residual: f64,
    /// Floquet multipliers of the orbit (monodromy evaluated at `state`).
    pub floquet: Floquet,
    pub stats: Stats,
}

/// Extremes, Fourier coefficients and switching counts of λ over a run of whole periods
/// (docs/model.md §6).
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
    /// StateVector at the end of each period (the last is the final state).
    pub strobes: Vec<StateVector>,
    pub stats: Stats,
}

/// A steady state of the time integration (docs/model.md §5–6).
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
    /// Impact index from the true λ extremes (docs/model.md §6).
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
    /// StateVector at the end (a period boundary): on the orbit for a periodic response.
    pub final_state: StateVector,
    /// Stroboscopic samples of the analysed periods.
    pub strobes: Vec<StateVector>,
    pub stats: Stats,
    /// Floquet multipliers over k periods, if requested.
    pub floquet: Option<Floquet>,
}

/// `max|a − b| / (1 + max|b|)`.
pub(crate) fn dist(a: &[f64], b: &[f64]) -> f64 {
    let mut d: f64 = 0.0;
    let mut s: f64 = 0.0;
    for (x, y) in a.iter().zip(b) {
        d = d.max((x - y).abs());
        s = s.max(y.abs());
    }
    d / (1.0 + s)
}

pub(crate) fn head(y: &[f64]) -> StateVector {
    let mut x = [0.0; STATE_DIM];
    x.copy_from_slice(&y[..STATE_DIM]);
    x
}

pub(crate) fn sub(a: &[f64], b: &[f64]) -> StateVector {
    let mut d = [0.0; STATE_DIM];
    for i in 0..STATE_DIM {
        d[i] = a[i] - b[i];
    }
    d
}

pub(crate) fn norm(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}
