//! Pseudo-arc-length continuation (MODEL.md §4).
//!
//! Generic over any system `R(x, p) = 0` with n equations in n unknowns x and one parameter p
//! (Ω for a frequency response, any model parameter otherwise). Tangent predictor; corrector on
//! the augmented system `[R(y); tᵀ·(y − y_pred)] = 0` with Newton or Broyden; adaptive step with
//! a cap on |Δp|, rejection on corrector failure or excessive turning of the tangent; folds
//! (sign changes of the tangent's p-component) located on the branch.

use crate::solver::{solve, SolveError, SolverSettings};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// A system `R(y) = 0`, `y = [x; p]`, with `dim()` equations.
pub trait Residual {
    /// Number of equations (= number of unknowns x, excluding the parameter).
    fn dim(&self) -> usize;
    /// Write R(y) into `r` and, if requested, the Jacobian `[∂R/∂x | ∂R/∂p]` (dim × (dim+1)).
    fn eval(&mut self, y: &[f64], r: &mut [f64], jac: Option<&mut DMatrix<f64>>);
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

/// Work space for one system: evaluation buffers and counters.
struct Ctx<'a, S: Residual> {
    sys: &'a mut S,
    solver: SolverSettings,
    evaluations: usize,
}

/// A corrected point: the solution, the iteration count, and the Jacobian `[R_x | R_p]` at the
/// solution if the solver's last evaluation computed it.
type Corrected = (Vec<f64>, usize, Option<DMatrix<f64>>);

impl<S: Residual> Ctx<'_, S> {
    /// Full Jacobian `[R_x | R_p]` at y.
    fn jacobian(&mut self, y: &[f64]) -> DMatrix<f64> {
        let n = self.sys.dim();
        let mut r = vec![0.0; n];
        let mut j = DMatrix::zeros(n, n + 1);
        self.sys.eval(y, &mut r, Some(&mut j));
        self.evaluations += 1;
        j
    }

    /// Unit tangent at y, oriented so that its dot product with `reference` is positive.
    fn tangent(&mut self, y: &[f64], reference: &[f64]) -> Option<Vec<f64>> {
        let j = self.jacobian(y);
        Self::tangent_of(&j, reference)
    }

    /// Unit tangent for the Jacobian `[R_x | R_p]` of a point.
    fn tangent_of(j: &DMatrix<f64>, reference: &[f64]) -> Option<Vec<f64>> {
        let n = j.nrows();
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n + 1)).copy_from(j);
        for (c, v) in reference.iter().enumerate() {
            a[(n, c)] = *v;
        }
        let mut rhs = DVector::zeros(n + 1);
        rhs[n] = 1.0;
        let t = a.lu().solve(&rhs)?;
        let norm = t.norm();
        if !norm.is_finite() || norm == 0.0 {
            return None;
        }
        Some(t.iter().map(|v| v / norm).collect())
    }

    /// Correct `pred` onto the branch within the hyperplane `normalᵀ·(y − pred) = 0`; with the
    /// solution and the iteration count, the Jacobian `[R_x | R_p]` at the solution when the
    /// solver's last evaluation computed it (Newton's method always ends with one).
    fn correct(&mut self, pred: &[f64], normal: &[f64]) -> Result<Corrected, SolveError> {
        let n = self.sys.dim();
        let mut y = DVector::from_column_slice(pred);
        let mut rbuf = vec![0.0; n];
        let mut jbuf = DMatrix::zeros(n, n + 1);
        let sys = &mut *self.sys;
        let mut evals = 0;
        let mut last_with_jacobian = false;
        let stats = solve(
            |y: &DVector<f64>, r: &mut DVector<f64>, jac: Option<&mut DMatrix<f64>>| {
                evals += 1;
                let want = jac.is_some();
                last_with_jacobian = want;
                sys.eval(
                    y.as_slice(),
                    &mut rbuf,
                    if want { Some(&mut jbuf) } else { None },
                );
                r.as_mut_slice()[..n].copy_from_slice(&rbuf);
                r[n] = (0..=n).map(|i| normal[i] * (y[i] - pred[i])).sum();
                if let Some(j) = jac {
                    j.view_mut((0, 0), (n, n + 1)).copy_from(&jbuf);
                    for (c, v) in normal.iter().enumerate() {
                        j[(n, c)] = *v;
                    }
                }
            },
            &mut y,
            &self.solver,
        );
        self.evaluations += evals;
        let stats = stats?;
        let jac = last_with_jacobian.then_some(jbuf);
        Ok((y.iter().copied().collect(), stats.iterations, jac))
    }

    /// A point at arc length `ds` from `from` along its tangent (used for event location).
    fn point_along(&mut self, from: &Point, ds: f64) -> Result<Point, SolveError> {
        let pred: Vec<f64> = from
            .y
            .iter()
            .zip(&from.tangent)
            .map(|(y, t)| y + ds * t)
            .collect();
        let (y, it, jac) = self.correct(&pred, &from.tangent)?;
        // The tangent from the corrector's last Jacobian, at the solution already.
        let tangent = match jac {
            Some(j) => Self::tangent_of(&j, &from.tangent),
            None => self.tangent(&y, &from.tangent),
        }
        .ok_or(SolveError::Singular {
            method: "tangent",
            iterations: it,
        })?;
        Ok(Point {
            y,
            tangent,
            s: from.s + ds,
            iterations: it,
            kind: PointKind::Event,
        })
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

/// Trace the branch through the converged solution `x0` at `p0`, in the direction of increasing
/// p if `direction > 0`, until p leaves `[p_lo, p_hi]` (the last point is then located exactly
/// on the bound it crossed) or the branch closes on itself ([`Branch::closed`], an isola). Folds
/// are located and inserted as [`PointKind::Fold`] points.
pub fn trace<S: Residual>(
    sys: &mut S,
    x0: &[f64],
    p0: f64,
    direction: f64,
    range: (f64, f64),
    settings: &Settings,
    solver: &SolverSettings,
) -> Result<Branch, ContinuationError> {
    trace_observed(sys, x0, p0, direction, range, settings, solver, |_| {})
}

/// [`trace`], calling `observe` with every point as it is added to the branch (points are only
/// ever appended), so that a caller can analyse the branch while it is traced.
#[allow(clippy::too_many_arguments)]
pub fn trace_observed<S: Residual>(
    sys: &mut S,
    x0: &[f64],
    p0: f64,
    direction: f64,
    (p_lo, p_hi): (f64, f64),
    settings: &Settings,
    solver: &SolverSettings,
    mut observe: impl FnMut(&Point),
) -> Result<Branch, ContinuationError> {
    let n = sys.dim();
    let mut ctx = Ctx {
        sys,
        solver: *solver,
        evaluations: 0,
    };
    let mut y0 = x0.to_vec();
    y0.push(p0);
    let mut e = vec![0.0; n + 1];
    e[n] = direction.signum();
    let t0 = ctx
        .tangent(&y0, &e)
        .ok_or(ContinuationError::Tangent { param: p0 })?;
    let mut branch = Branch::default();
    let start = Point {
        y: y0,
        tangent: t0,
        s: 0.0,
        iterations: 0,
        kind: PointKind::Start,
    };
    observe(&start);
    branch.points.push(start);
    let cos_max = settings.max_angle_deg.to_radians().cos();
    let mut ds = settings.ds.clamp(settings.ds_min, settings.ds_max);
    let mut attempts = 0usize;
    let mut last_failure = String::new();
    // Angle of the last step rejected for turning too much, to recognise kinks.
    let mut rejected_angle: Option<(f64, f64)> = None; // (step, angle)
    loop {
        attempts += 1;
        let last = branch
            .points
            .last()
            .expect("branch has a start point")
            .clone();
        if attempts > settings.max_steps {
            return Err(ContinuationError::TooManySteps {
                max_steps: settings.max_steps,
                param: last.param(),
                points: branch.points.len(),
            });
        }
        // Cap the parameter change of the step.
        let tp = last.tangent[n].abs();
        let step = if tp * ds > settings.max_dparam {
            settings.max_dparam / tp
        } else {
            ds
        };
        let trial = ctx.point_along(&last, step);
        let accepted = match trial {
            Ok(p) => {
                let cosang: f64 = p
                    .tangent
                    .iter()
                    .zip(&last.tangent)
                    .map(|(a, b)| a * b)
                    .sum();
                let angle = cosang.clamp(-1.0, 1.0).acos();
                // A kink of a piecewise-smooth residual (AFT: a time sample crossing ±b makes
                // the Jacobian jump) turns the tangent by a finite angle however short the
                // step; smooth curvature turns it in proportion to the step. If halving the
                // step did not reduce the turn, step across the kink.
                let kink = matches!(rejected_angle, Some((s0, a0)) if step < s0 && angle > 0.8 * a0)
                    && step < 1e-2 * settings.ds_max;
                if cosang >= cos_max || kink {
                    if kink {
                        branch.kinks += 1;
                    }
                    rejected_angle = None;
                    Some((p, cosang))
                } else {
                    rejected_angle = Some((step, angle));
                    last_failure = format!(
                        "tangent turned {:.2}° (max {}°)",
                        cosang.clamp(-1.0, 1.0).acos().to_degrees(),
                        settings.max_angle_deg
                    );
                    None
                }
            }
            Err(e) => {
                last_failure = e.to_string();
                rejected_angle = None;
                None
            }
        };
        let Some((mut p, cosang)) = accepted else {
            branch.rejected += 1;
            ds = 0.5 * step;
            if ds < settings.ds_min {
                return Err(ContinuationError::StepTooSmall {
                    param: last.param(),
                    points: branch.points.len(),
                    ds,
                    last: last_failure,
                });
            }
            continue;
        };
        p.kind = PointKind::Regular;
        branch.steps += 1;
        branch.iterations += p.iterations;
        // Fold between last and p? If its location fails, the bracket end with the smaller
        // tangent component stands in for it (counted), so fold pairs stay paired.
        let mut outside = None;
        if last.tangent[n] * p.tangent[n] < 0.0 {
            let f = locate(
                &mut ctx,
                &last,
                &p,
                |_, q| q.tangent[n],
                settings.locate_tol,
            );
            let mut f = f.unwrap_or_else(|| {
                branch.unlocated += 1;
                if last.tangent[n].abs() < p.tangent[n].abs() {
                    last.clone()
                } else {
                    p.clone()
                }
            });
            if f.param() >= p_lo && f.param() <= p_hi {
                f.kind = PointKind::Fold;
                observe(&f);
                branch.points.push(f);
            } else {
                // The branch left the range and turned back within this step: it ends at the
                // bound, between `last` and the fold.
                outside = Some(f);
            }
        }
        // Left the parameter range: locate the bound and stop.
        let pp = outside.as_ref().map(|f| f.param()).unwrap_or(p.param());
        if pp > p_hi || pp < p_lo {
            let p = outside.take().unwrap_or(p);
            let bound = if pp > p_hi { p_hi } else { p_lo };
            let endp = locate(&mut ctx, &last, &p, |_, q| q.param() - bound, 1e-6 * step);
            let mut endp = endp.unwrap_or(p);
            // Put the end exactly on the bound with a natural-parameter solve.
            let mut x = endp.x().to_vec();
            if solve_at(ctx.sys, &mut x, bound, solver).is_ok() {
                endp.y[..n].copy_from_slice(&x);
                endp.y[n] = bound;
            }
            endp.kind = PointKind::End;
            observe(&endp);
            branch.points.push(endp);
            break;
        }
        // Back at the start, moving the same way: a closed branch (isola). Stop.
        let start = &branch.points[0];
        let dist: f64 =
            p.y.iter()
                .zip(&start.y)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
        let same_way: f64 = p
            .tangent
            .iter()
            .zip(&start.tangent)
            .map(|(a, b)| a * b)
            .sum();
        if branch.steps > 10 && dist < step && same_way > 0.0 {
            p.kind = PointKind::End;
            observe(&p);
            branch.points.push(p);
            branch.closed = true;
            break;
        }
        observe(&p);
        branch.points.push(p);
        // Step-size adaptation: grow when the corrector was quick and the tangent barely
        // turned, shrink towards the angle target otherwise.
        let angle = cosang.clamp(-1.0, 1.0).acos().max(1e-12);
        let target = 0.5 * settings.max_angle_deg.to_radians();
        let it = branch
            .points
            .last()
            .map(|q| q.iterations)
            .unwrap_or(1)
            .max(1) as f64;
        let factor = (target / angle).min(4.0 / it).clamp(0.25, 2.0);
        ds = (step * factor).clamp(settings.ds_min, settings.ds_max);
    }
    branch.evaluations = ctx.evaluations;
    Ok(branch)
}

/// Locate a root of `g` on the arc from `from` to `to` (a point computed from `from` by
/// [`Ctx::point_along`]) by the Illinois
/// variant of regula falsi on the arc length, until the bracket is shorter than `tol` in arc
/// length (near a fold the parameter error is then of order tol²). Returns `None` if `g` does
/// not change sign or the corrector fails inside the bracket.
fn locate<S: Residual>(
    ctx: &mut Ctx<'_, S>,
    from: &Point,
    to: &Point,
    mut g: impl FnMut(&mut S, &Point) -> f64,
    tol: f64,
) -> Option<Point> {
    let (mut a, mut fa) = (0.0, g(ctx.sys, from));
    let (mut b, mut fb, mut pb) = (to.s - from.s, g(ctx.sys, to), to.clone());
    if fa == 0.0 {
        return Some(from.clone());
    }
    if fa * fb > 0.0 {
        return None;
    }
    // Illinois steps; after two in a row that leave the far end in place (which is how a
    // secant method creeps up on a jump of g, as the selection of Floquet exponents can make),
    // a bisection step.
    let mut same_side = 0;
    for _ in 0..200 {
        if (b - a).abs() <= tol {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        let (lo, hi) = (a.min(b), a.max(b));
        if !(c > lo && c < hi) || same_side >= 2 {
            c = 0.5 * (a + b);
        }
        let pc = ctx.point_along(from, c).ok()?;
        let fc = g(ctx.sys, &pc);
        if fc == 0.0 {
            return Some(pc);
        }
        if fc * fb < 0.0 {
            a = b;
            fa = fb;
            same_side = 0;
        } else {
            fa *= 0.5;
            same_side += 1;
        }
        b = c;
        fb = fc;
        pb = pc;
    }
    Some(pb)
}

/// Locate a root of an event function `g` on the arc between consecutive branch points `a` and
/// `b` (for callers outside this module: grazing, stability changes). The arc is re-traced from
/// `a` along `a`'s tangent, so `b` must be the next point of the same branch.
pub fn locate_event<S: Residual>(
    sys: &mut S,
    a: &Point,
    b: &Point,
    g: impl FnMut(&mut S, &Point) -> f64,
    solver: &SolverSettings,
    tol: f64,
) -> Option<Point> {
    let mut ctx = Ctx {
        sys,
        solver: *solver,
        evaluations: 0,
    };
    // b is re-derived from a so that the bracket end lies on the same predictor line.
    let end = ctx.point_along(a, b.s - a.s).ok()?;
    locate(&mut ctx, a, &end, g, tol)
}
