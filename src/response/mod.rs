//! Frequency response (docs/model.md §4–6): the sweep pipeline from the contact solution at
//! Ω_min through every fold to Ω_max — continuation ([`crate::continuation`]), stability of
//! every point ([`crate::stability`]), λ extremes and impact index, located events
//! ([`events`]) — and the summaries a designer reads ([`summary`]: folds, jumps, peak, impact
//! intervals, bifurcations). The result, [`FrequencyResponse`], carries the model, form and Ω
//! range it was computed for, and answers the one query everything downstream needs: the
//! solutions at a given Ω ([`FrequencyResponse::solutions_at`]), and from them the states
//! `n/I` ([`state_at`], [`interval_states`]).

pub mod events;
mod pipeline;
mod query;
mod share;
mod summary;

pub use events::Event;
pub use query::{interval_states, segment_at, segment_impact, segment_stable, state_at, Solution};
pub use share::{sweep_sharing, BACK_FLANK_CLEARANCE};

use crate::continuation::{self, Branch, Point, Settings};
use crate::hbm::{basis, Form, Hbm};
use crate::impact::Impact;
use crate::model::{Model, RangeError};
use crate::solver::{SolveError, SolverSettings};
use crate::stability::{Crossing, Stability, StabilityError, StabilitySettings};
use serde::Serialize;

/// Everything that defines one frequency sweep besides the model.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    pub omega_min: f64,
    pub omega_max: f64,
    pub form: Form,
    pub continuation: Settings,
    pub solver: SolverSettings,
    pub stability: StabilitySettings,
    /// Analyse the branch points in parallel (off when the caller already runs sweeps in
    /// parallel, as the map does with its rows).
    pub parallel: bool,
    /// Analyse only the branch segments that overlap this Ω window (the design layer's band):
    /// the continuation covers the whole range (folds everywhere), but stability, grazing and
    /// stability-change events are computed only there; other points count as not stable
    /// ([`SweepPoint::analysed`] false). `None`: the whole branch.
    pub window: Option<(f64, f64)>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            omega_min: 0.05,
            omega_max: 2.0,
            form: Form::Df,
            continuation: Settings::default(),
            solver: SolverSettings::default(),
            stability: StabilitySettings::default(),
            parallel: true,
            window: None,
        }
    }
}

impl SweepConfig {
    /// Where the continuation follows the branch at full resolution: the analysis window
    /// widened by its width (at least 0.05) on both sides, so that folds near it are bracketed
    /// by short steps; elsewhere the tangent may turn more per step (docs/model.md §12).
    pub fn focus(&self) -> Option<(f64, f64)> {
        self.window.map(|(lo, hi)| {
            let w = (hi - lo).max(0.05);
            (lo - w, hi + w)
        })
    }

    /// Range checks of the sweep and of its continuation, solver and stability settings;
    /// errors name the problem-file key.
    pub fn validate(&self) -> Result<(), RangeError> {
        use crate::check::check_range as c;
        c(
            "sweep.omega_min",
            self.omega_min,
            |v| v > 0.0,
            "omega_min > 0",
        )?;
        c(
            "sweep.omega_max",
            self.omega_max,
            |v| v > self.omega_min,
            &format!("omega_max > omega_min = {}", self.omega_min),
        )?;
        self.form.validate("sweep")?;
        self.continuation.validate()?;
        self.solver.validate()?;
        self.stability.validate()
    }
}

/// One point of the frequency response.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    /// The continuation point: `y = [λ harmonics; Ω]`, tangent, arc length.
    pub point: Point,
    pub lambda_min: f64,
    pub lambda_max: f64,
    pub stability: Stability,
    /// Asymptotically stable (false at folds and bifurcation points, which are marginal).
    pub stable: bool,
    pub impact: Impact,
    pub event: Option<Event>,
    /// Stability was computed (false outside the analysis window, [`SweepConfig::window`]).
    pub analysed: bool,
}

impl SweepPoint {
    pub fn omega(&self) -> f64 {
        self.point.param()
    }
    pub fn lambda(&self) -> &[f64] {
        self.point.x()
    }
    pub fn lambda_mean(&self) -> f64 {
        self.point.y[0]
    }
    /// First-harmonic amplitude of λ (the paper's λa).
    pub fn lambda_amp(&self) -> f64 {
        basis::amplitude(self.lambda(), 1)
    }
}

/// A fold of the branch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Fold {
    pub omega: f64,
    pub lambda_amp: f64,
}

/// A multi-valued interval between a pair of folds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Jump {
    pub omega_lo: f64,
    pub omega_hi: f64,
}

/// Largest λ amplitude of the stable solutions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Peak {
    pub omega: f64,
    pub lambda_amp: f64,
}

/// A stretch of the branch with one impact index I ≥ 1 (or no drive contact) and one stability.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImpactInterval {
    pub omega_lo: f64,
    pub omega_hi: f64,
    pub index: Impact,
    pub stable: bool,
}

/// A stability change away from folds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bifurcation {
    pub omega: f64,
    pub lambda_amp: f64,
    pub kind: Crossing,
}

/// Work counters of a sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SweepStats {
    pub points: usize,
    pub steps: usize,
    pub rejected_steps: usize,
    pub corrector_iterations: usize,
    pub evaluations: usize,
    /// Points whose Hill exponent selection failed its consistency check.
    pub hill_inconsistent: usize,
    /// Events (folds, grazing, stability changes) whose location failed.
    pub unlocated_events: usize,
    /// Branch points whose Floquet exponents were continued from the previous point instead
    /// of computed densely (`stability.track`).
    pub hill_continued: usize,
    /// Runs of continued exponents that disagreed with the dense check and were recomputed.
    pub hill_runs_redone: usize,
    /// Set when the AFT continuation stalled on the configured time grid and the response is
    /// the one traced on a finer grid (its samples are in [`FrequencyResponse::form`]).
    pub refined_samples: Option<RefinedSamples>,
}

/// Where an AFT continuation stalled, and on how many samples per period.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RefinedSamples {
    pub stalled_at: f64,
    pub samples: usize,
}

/// The result of [`sweep`].
#[derive(Clone, Debug)]
pub struct FrequencyResponse {
    /// The model, harmonic-balance form and Ω range the response was computed for.
    pub model: Model,
    pub form: Form,
    pub omega_range: (f64, f64),
    pub points: Vec<SweepPoint>,
    pub folds: Vec<Fold>,
    pub jumps: Vec<Jump>,
    pub peak: Option<Peak>,
    pub impacts: Vec<ImpactInterval>,
    pub bifurcations: Vec<Bifurcation>,
    pub stats: SweepStats,
    /// The branch closed on itself (an isola).
    pub closed: bool,
    /// The part of the Ω range the branch reached (docs/model.md §4.4).
    pub coverage: Coverage,
}

/// The part of the Ω range a branch covers: a branch that turns at a fold and leaves through
/// the bound it started from, or an isola, leaves the rest of the range without an answer.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// The Ω extent of the branch.
    pub covered: (f64, f64),
    /// The parts of the range not reached (empty when the whole range is covered).
    pub missing: Vec<(f64, f64)>,
}

impl Coverage {
    /// The whole range is covered.
    pub fn complete(&self) -> bool {
        self.missing.is_empty()
    }
}

/// Why a sweep failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error(transparent)]
    Range(#[from] RangeError),
    #[error("no harmonic-balance solution at the start Ω = {omega} ({model}): {source}")]
    Start {
        omega: f64,
        model: String,
        source: SolveError,
    },
    #[error("continuation failed ({model}): {source}")]
    Continuation {
        model: String,
        source: continuation::ContinuationError,
    },
    #[error(
        "{source}: at Ω = {omega} harmonic {harmonic} is on the undamped support resonance \
         hΩ = √k = {support_omega} (support_xi = 0), where the condensed supports are singular \
         (docs/model.md §3.1.3); give that support_xi > 0 or start the sweep at another Ω"
    )]
    UndampedResonance {
        omega: f64,
        harmonic: usize,
        support_omega: f64,
        source: Box<SweepError>,
    },
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error("{source}; tried again with {tried:?} AFT samples per period, which stalled too")]
    Stalled {
        source: Box<SweepError>,
        tried: Vec<usize>,
    },
}

/// Trace the frequency response of `model` (docs/model.md §4): start from the contact solution at
/// Ω_min, continue through every fold to Ω_max, analyse every point, locate events.
///
/// An AFT continuation that stalls (the step shrinks below ds_min at a crease of the sampled
/// residual) is run again on a time grid 2 and then 4 times finer (docs/model.md §4.5); the
/// result says so in [`SweepStats::refined_samples`], and the error lists what was tried.
pub fn sweep(model: &Model, cfg: &SweepConfig) -> Result<FrequencyResponse, SweepError> {
    let once = |cfg: &SweepConfig| {
        let (mut sys, x) = start_solution(model, cfg)?;
        sweep_from(&mut sys, &x, cfg.omega_min, 1.0, cfg)
    };
    let first = once(cfg);
    let Form::Aft { harmonics, samples } = cfg.form else {
        return first;
    };
    let stall = |r: &Result<FrequencyResponse, SweepError>| match r {
        Err(SweepError::Continuation {
            source: continuation::ContinuationError::StepTooSmall { param, .. },
            ..
        }) => Some(*param),
        _ => None,
    };
    let (Some(omega), Err(first_error)) = (stall(&first), &first) else {
        return first;
    };
    let mut tried = Vec::new();
    for factor in [2, 4] {
        let n = factor * samples;
        tried.push(n);
        let finer = SweepConfig {
            form: Form::Aft {
                harmonics,
                samples: n,
            },
            ..cfg.clone()
        };
        let r = once(&finer);
        if stall(&r).is_none() {
            return r.map(|mut r| {
                r.stats.refined_samples = Some(RefinedSamples {
                    stalled_at: omega,
                    samples,
                });
                r
            });
        }
    }
    Err(SweepError::Stalled {
        source: Box::new(first_error.clone()),
        tried,
    })
}

/// The system and the contact solution at Ω_min, the start of [`sweep`].
fn start_solution(model: &Model, cfg: &SweepConfig) -> Result<(Hbm, Vec<f64>), SweepError> {
    model.validate()?;
    cfg.validate()?;
    let mut sys = Hbm::new(model, &cfg.form);
    let mut x = sys.linear_guess(cfg.omega_min);
    continuation::solve_at(&mut sys, &mut x, cfg.omega_min, &cfg.solver).map_err(|e| {
        explained(
            &sys,
            cfg.omega_min,
            SweepError::Start {
                omega: cfg.omega_min,
                model: model.describe(),
                source: e,
            },
        )
    })?;
    Ok((sys, x))
}

/// `e`, explained by the undamped support resonance at Ω = `omega` where there is one
/// (docs/model.md §3.1.3).
fn explained(sys: &Hbm, omega: f64, e: SweepError) -> SweepError {
    match sys
        .structure()
        .undamped_resonance(omega, sys.harmonics(), 1e-6)
    {
        Some((harmonic, support_omega)) => SweepError::UndampedResonance {
            omega,
            harmonic,
            support_omega,
            source: Box::new(e),
        },
        None => e,
    }
}

/// The continuation part of [`sweep`] alone (no stability, no events besides folds): the
/// system and the branch from the contact solution at Ω_min to Ω_max.
pub fn trace_branch(model: &Model, cfg: &SweepConfig) -> Result<(Hbm, Branch), SweepError> {
    let (mut sys, x) = start_solution(model, cfg)?;
    let branch = trace_from(&mut sys, &x, cfg.omega_min, 1.0, cfg, |_| {})?;
    Ok((sys, branch))
}

/// The branch through `x` at Ω = `omega` over the configured range; `observe` sees every point
/// as it is traced.
pub(crate) fn trace_from(
    sys: &mut Hbm,
    x: &[f64],
    omega: f64,
    direction: f64,
    cfg: &SweepConfig,
    observe: impl FnMut(&Point),
) -> Result<Branch, SweepError> {
    continuation::Tracer::new(
        sys,
        &cfg.continuation,
        &cfg.solver,
        (cfg.omega_min, cfg.omega_max),
    )
    .with_focus(cfg.focus())
    .trace_observed(x, omega, direction, observe)
    .map_err(|e| {
        let at = e.param();
        let e = SweepError::Continuation {
            model: sys.model().describe(),
            source: e,
        };
        explained(sys, at, e)
    })
}

/// Continue and analyse the branch through the solution `x` at Ω = `omega`, in the direction of
/// increasing Ω if `direction > 0`, until Ω leaves the configured range or the branch closes.
pub fn sweep_from(
    sys: &mut Hbm,
    x: &[f64],
    omega: f64,
    direction: f64,
    cfg: &SweepConfig,
) -> Result<FrequencyResponse, SweepError> {
    if cfg.parallel {
        pipeline::trace_and_analyse(sys, x, omega, direction, cfg)
    } else {
        let branch = trace_from(sys, x, omega, direction, cfg, |_| {})?;
        pipeline::analyse_branch(sys, branch, cfg)
    }
}

impl FrequencyResponse {
    /// The backlash half-width b of the model.
    pub fn b(&self) -> f64 {
        self.model.b
    }
}
