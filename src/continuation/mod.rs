//! Pseudo-arc-length continuation (docs/model.md §4).
//!
//! Generic over any system `R(x, p) = 0` with n equations in n unknowns x and one parameter p
//! (Ω for a frequency response, any model parameter otherwise). Tangent predictor; corrector on
//! the augmented system `[R(y); tᵀ·(y − y_pred)] = 0` with Newton or Broyden; adaptive step with
//! a cap on |Δp|, rejection on corrector failure or excessive turning of the tangent; folds
//! (sign changes of the tangent's p-component) located on the branch.

mod locate;
mod stepper;

pub use locate::{locate_event, Creases};
pub use stepper::Tracer;

use crate::solver::{solve, SolveError, SolverSettings};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A system `R(y) = 0`, `y = [x; p]`, with `dim()` equations.
pub trait Residual {
    /// Number of equations (= number of unknowns x, excluding the parameter).
    fn dim(&self) -> usize;
    /// Write R(y) into `r` and, if requested, the Jacobian `[∂R/∂x | ∂R/∂p]` (dim × (dim+1)).
    /// Every entry of both must be written: the callers reuse their buffers from one
    /// evaluation to the next.
    fn eval(&mut self, y: &[f64], r: &mut [f64], jac: Option<&mut DMatrix<f64>>);
    /// The values at the unknowns `x` of smooth functions whose sign changes are the only
    /// places where the Jacobian may jump (docs/model.md §4.5): the creases of a
    /// piecewise-smooth residual, none (the default) for a smooth one.
    fn creases(&mut self, _x: &[f64], out: &mut Vec<f64>) {
        out.clear();
    }
    /// Whether [`Self::creases`] may report any.
    fn has_creases(&self) -> bool {
        false
    }
}

/// Step control (problem-file section `[continuation]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// First arc-length step.
    pub ds: f64,
    pub ds_min: f64,
    pub ds_max: f64,
    /// Largest change of the parameter in one step.
    pub max_dparam: f64,
    /// Largest angle (degrees) between consecutive tangents; a step turning more is rejected.
    pub max_angle_deg: f64,
    /// Cap on accepted plus rejected steps.
    pub max_steps: usize,
    /// Location tolerance for folds and events, on the parameter.
    pub locate_tol: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            ds: 0.01,
            ds_min: 1e-9,
            ds_max: 0.1,
            max_dparam: 0.02,
            max_angle_deg: 8.0,
            max_steps: 50_000,
            locate_tol: 1e-9,
        }
    }
}

impl Settings {
    /// Range checks; errors name the problem-file keys of `[continuation]`.
    pub fn validate(&self) -> Result<(), crate::check::RangeError> {
        self.validate_caps("continuation")?;
        use crate::check::check_range as c;
        c("continuation.ds", self.ds, |v| v > 0.0, "ds > 0")?;
        c(
            "continuation.ds_min",
            self.ds_min,
            |v| v > 0.0,
            "ds_min > 0",
        )?;
        crate::check::check_count("continuation.max_steps", self.max_steps, 10, 10_000_000)
    }

    /// Range checks of the step caps (`max_domega`, `ds_max`, `max_angle_deg`), named as keys
    /// of `section` (`[continuation]`, or `[map]` for the rows of a map).
    pub fn validate_caps(&self, section: &str) -> Result<(), crate::check::RangeError> {
        use crate::check::check_range as c;
        c(
            &format!("{section}.ds_max"),
            self.ds_max,
            |v| v >= self.ds_min,
            &format!("ds_max >= ds_min = {}", self.ds_min),
        )?;
        c(
            &format!("{section}.max_domega"),
            self.max_dparam,
            |v| v >= 1e-9,
            "max_domega >= 1e-9",
        )?;
        c(
            &format!("{section}.max_angle_deg"),
            self.max_angle_deg,
            |v| v > 0.0 && v < 90.0,
            "0 < max_angle_deg < 90",
        )
    }
}

/// One point of a branch.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// `[x; p]`.
    pub y: Vec<f64>,
    /// Unit tangent, oriented along the direction of travel.
    pub tangent: Vec<f64>,
    /// Arc length from the start of the branch.
    pub s: f64,
    /// Corrector iterations spent on this point.
    pub iterations: usize,
    /// What this point is.
    pub kind: PointKind,
}

impl Point {
    pub fn param(&self) -> f64 {
        self.y[self.y.len() - 1]
    }
    pub fn x(&self) -> &[f64] {
        &self.y[..self.y.len() - 1]
    }

    /// The point without its vectors `y` and `tangent` (arc length, iterations and kind
    /// kept): a placeholder the owner of the vectors fills by moving them in, instead of a
    /// copy of them.
    pub(crate) fn shell(&self) -> Point {
        Point {
            y: Vec::new(),
            tangent: Vec::new(),
            s: self.s,
            iterations: self.iterations,
            kind: self.kind,
        }
    }
}

/// Role of a branch point.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointKind {
    Start,
    Regular,
    /// Located fold (limit point): the tangent's parameter component vanishes.
    Fold,
    /// Located end of the branch at a parameter bound.
    End,
    /// A point located by the caller for an event function (grazing, stability change, …).
    Event,
}

/// A continuation failure, with where it happened and what was tried.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ContinuationError {
    #[error("no solution at the start (parameter {param}): {source}")]
    Start { param: f64, source: SolveError },
    #[error(
        "continuation stalled at parameter {param:.8} after {points} points: step halved to \
         {ds:.2e} (< ds_min) without a converged corrector and an acceptable tangent turn; \
         last failure: {last}"
    )]
    StepTooSmall {
        param: f64,
        points: usize,
        ds: f64,
        last: String,
    },
    #[error("continuation hit max_steps = {max_steps} at parameter {param:.8} ({points} points)")]
    TooManySteps {
        max_steps: usize,
        param: f64,
        points: usize,
    },
    #[error("singular augmented Jacobian for the tangent at parameter {param:.8}")]
    Tangent { param: f64 },
}

impl ContinuationError {
    /// The parameter value where the continuation failed.
    pub fn param(&self) -> f64 {
        match *self {
            ContinuationError::Start { param, .. }
            | ContinuationError::StepTooSmall { param, .. }
            | ContinuationError::TooManySteps { param, .. }
            | ContinuationError::Tangent { param } => param,
        }
    }
}

/// A traced branch and what it cost.
#[derive(Clone, Debug, Default)]
pub struct Branch {
    pub points: Vec<Point>,
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (corrector failure or excessive turn).
    pub rejected: usize,
    /// Corrector iterations, all points included.
    pub iterations: usize,
    /// Residual/Jacobian evaluations.
    pub evaluations: usize,
    /// Kinks of a piecewise-smooth residual stepped across.
    pub kinks: usize,
    /// The branch closed on itself (an isola) instead of leaving the parameter range.
    pub closed: bool,
    /// Folds whose location failed (a bracket end stands in for each).
    pub unlocated: usize,
}

impl Branch {
    /// Indices of fold points.
    pub fn folds(&self) -> impl Iterator<Item = usize> + '_ {
        self.points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.kind == PointKind::Fold)
            .map(|(i, _)| i)
    }
}

/// Solve `R(x, p) = 0` at fixed p from the guess x (natural-parameter Newton/Broyden).
pub fn solve_at<S: Residual>(
    sys: &mut S,
    x: &mut [f64],
    p: f64,
    solver: &SolverSettings,
) -> Result<usize, SolveError> {
    let n = sys.dim();
    let mut y = vec![0.0; n + 1];
    let mut jbuf = DMatrix::zeros(n, n + 1);
    let mut xv = DVector::from_column_slice(x);
    let stats = solve(
        |xv: &DVector<f64>, r: &mut DVector<f64>, jac: Option<&mut DMatrix<f64>>| {
            y[..n].copy_from_slice(xv.as_slice());
            y[n] = p;
            let want = jac.is_some();
            sys.eval(
                &y,
                r.as_mut_slice(),
                if want { Some(&mut jbuf) } else { None },
            );
            if let Some(j) = jac {
                j.copy_from(&jbuf.view((0, 0), (n, n)));
            }
        },
        &mut xv,
        solver,
    )?;
    x.copy_from_slice(xv.as_slice());
    Ok(stats.iterations)
}
