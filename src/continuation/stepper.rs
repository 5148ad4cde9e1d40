//! The predictor–corrector stepper of the pseudo-arc-length continuation (docs/model.md §4):
//! one [`Tracer`] per branch, each step predicted along the tangent, corrected in the normal
//! hyperplane, checked for turning, folds located as they are passed.

use super::locate::{locate, locate_piecewise, CreaseSearch, Creases};
use super::{Branch, ContinuationError, Point, PointKind, Residual, Settings};
use crate::solver::{solve_in, SolveError, SolveWork, SolverSettings};
use nalgebra::{DMatrix, DVector};

/// Work space for one system: evaluation buffers and counters.
pub(super) struct Ctx<'a, S: Residual> {
    pub(super) sys: &'a mut S,
    pub(super) solver: SolverSettings,
    pub(super) evaluations: usize,
    work: Work,
}

/// The buffers of the corrector and the tangent, sized for the system and reused by every
/// step, so that a step allocates only the point it returns.
struct Work {
    solve: SolveWork,
    /// The augmented unknown `y = (x, p)` of the corrector, and the predictor.
    y: DVector<f64>,
    pred: Vec<f64>,
    /// One evaluation of `R` and of `[R_x | R_p]`.
    r: Vec<f64>,
    jac: DMatrix<f64>,
    /// The bordered tangent system `[R_x | R_p; refᵀ]` (column-major) and its solution.
    bordered: Vec<f64>,
    t: Vec<f64>,
}

impl Work {
    /// Buffers for a system of `n` equations.
    fn new(n: usize) -> Self {
        Work {
            solve: SolveWork::default(),
            y: DVector::zeros(n + 1),
            pred: vec![0.0; n + 1],
            r: vec![0.0; n],
            jac: DMatrix::zeros(n, n + 1),
            bordered: vec![0.0; (n + 1) * (n + 1)],
            t: vec![0.0; n + 1],
        }
    }

    /// Unit tangent for the Jacobian `[R_x | R_p]` in `jac`: the solution of the bordered
    /// system `[R_x | R_p; referenceᵀ]·t = e_{n+1}`, normalised.
    fn tangent_of_jac(&mut self, reference: &[f64]) -> Option<Vec<f64>> {
        let n = self.jac.nrows();
        let m = n + 1;
        for c in 0..m {
            let column = &mut self.bordered[c * m..(c + 1) * m];
            column[..n].copy_from_slice(&self.jac.as_slice()[c * n..(c + 1) * n]);
            column[n] = reference[c];
        }
        self.t.fill(0.0);
        self.t[n] = 1.0;
        if !crate::linalg::lu_solve(&mut self.bordered, m, &mut self.t) {
            return None;
        }
        let norm = nalgebra::DVectorView::from_slice(&self.t, m).norm();
        if !norm.is_finite() || norm == 0.0 {
            return None;
        }
        Some(self.t.iter().map(|v| v / norm).collect())
    }
}

impl<'a, S: Residual> Ctx<'a, S> {
    pub(super) fn new(sys: &'a mut S, solver: &SolverSettings) -> Self {
        Ctx {
            work: Work::new(sys.dim()),
            sys,
            solver: *solver,
            evaluations: 0,
        }
    }

    /// Unit tangent at y, oriented so that its dot product with `reference` is positive.
    fn tangent(&mut self, y: &[f64], reference: &[f64]) -> Option<Vec<f64>> {
        let w = &mut self.work;
        self.sys.eval(y, &mut w.r, Some(&mut w.jac));
        self.evaluations += 1;
        w.tangent_of_jac(reference)
    }

    /// Correct `pred` onto the branch within the hyperplane `normalᵀ·(y − pred) = 0`: the
    /// solution (in the work space's `y`) and the iteration count, and whether the work
    /// space's Jacobian `[R_x | R_p]` is that at the solution (the solver's last evaluation
    /// computed it; Newton's method always ends with one).
    fn correct(&mut self, normal: &[f64]) -> Result<(usize, bool), SolveError> {
        let n = self.sys.dim();
        let w = &mut self.work;
        w.y.as_mut_slice().copy_from_slice(&w.pred);
        let (pred, rbuf, jbuf) = (&w.pred, &mut w.r, &mut w.jac);
        let sys = &mut *self.sys;
        let mut evals = 0;
        let mut last_with_jacobian = false;
        let stats = solve_in(
            |y: &DVector<f64>, r: &mut DVector<f64>, jac: Option<&mut DMatrix<f64>>| {
                evals += 1;
                let want = jac.is_some();
                last_with_jacobian = want;
                sys.eval(
                    y.as_slice(),
                    rbuf,
                    if want { Some(&mut *jbuf) } else { None },
                );
                r.as_mut_slice()[..n].copy_from_slice(rbuf);
                r[n] = (0..=n).map(|i| normal[i] * (y[i] - pred[i])).sum();
                if let Some(j) = jac {
                    j.view_mut((0, 0), (n, n + 1)).copy_from(&*jbuf);
                    for (c, v) in normal.iter().enumerate() {
                        j[(n, c)] = *v;
                    }
                }
            },
            &mut w.y,
            &self.solver,
            &mut w.solve,
        );
        self.evaluations += evals;
        Ok((stats?.iterations, last_with_jacobian))
    }

    /// A point at arc length `ds` from `from` along its tangent (used for event location).
    pub(super) fn point_along(&mut self, from: &Point, ds: f64) -> Result<Point, SolveError> {
        for ((p, y), t) in self.work.pred.iter_mut().zip(&from.y).zip(&from.tangent) {
            *p = y + ds * t;
        }
        let (it, at_solution) = self.correct(&from.tangent)?;
        let y: Vec<f64> = self.work.y.iter().copied().collect();
        // The tangent from the corrector's last Jacobian, at the solution already.
        let tangent = if at_solution {
            self.work.tangent_of_jac(&from.tangent)
        } else {
            self.tangent(&y, &from.tangent)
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

/// Traces one branch of `R(x, p) = 0` through a converged solution, in one direction of p,
/// until p leaves the range (the last point is then located exactly on the bound it crossed)
/// or the branch closes on itself ([`Branch::closed`], an isola). Folds are located as they
/// are passed and inserted as [`PointKind::Fold`] points.
pub struct Tracer<'a, S: Residual> {
    ctx: Ctx<'a, S>,
    settings: Settings,
    range: (f64, f64),
    /// Outside this parameter interval the tangent may turn [`COARSE_ANGLE`] times as much.
    focus: Option<(f64, f64)>,
}

/// Factor on `max_angle_deg` outside a tracer's focus (capped at [`COARSE_ANGLE_MAX`] degrees):
/// away from the parameters that are analysed, the branch is only followed (folds are still
/// located to `locate_tol` by bisection), so its points may be sparser.
pub const COARSE_ANGLE: f64 = 2.0;
pub const COARSE_ANGLE_MAX: f64 = 30.0;

/// The stepping state of one trace.
struct Walk {
    branch: Branch,
    /// Arc-length step of the next attempt.
    ds: f64,
    attempts: usize,
    last_failure: String,
    /// (step, angle) of the last step rejected for turning too much, to recognise kinks.
    rejected_angle: Option<(f64, f64)>,
    /// The largest distance of an accepted point from the start.
    farthest: f64,
}

/// An accepted step: the new point, the cosine of its turn, and the step length.
struct Accepted {
    point: Point,
    cosang: f64,
    step: f64,
}

impl<'a, S: Residual> Tracer<'a, S> {
    /// A tracer of `sys` over the parameter range `[lo, hi]`.
    pub fn new(
        sys: &'a mut S,
        settings: &Settings,
        solver: &SolverSettings,
        range: (f64, f64),
    ) -> Self {
        Tracer {
            ctx: Ctx::new(sys, solver),
            settings: *settings,
            range,
            focus: None,
        }
    }

    /// Follow the branch more coarsely where the parameter is outside `[lo, hi]`
    /// (docs/model.md §12, windowed analysis).
    pub fn with_focus(mut self, focus: Option<(f64, f64)>) -> Self {
        self.focus = focus;
        self
    }

    /// The largest tangent turn (radians) of a step from parameter `p`.
    fn max_angle_at(&self, p: f64) -> f64 {
        let a = self.settings.max_angle_deg;
        let a = match self.focus {
            Some((lo, hi)) if p < lo || p > hi => (COARSE_ANGLE * a).min(COARSE_ANGLE_MAX.max(a)),
            _ => a,
        };
        a.to_radians()
    }

    /// The branch through the converged solution `x0` at `p0`, in the direction of increasing
    /// p if `direction > 0`.
    pub fn trace(self, x0: &[f64], p0: f64, direction: f64) -> Result<Branch, ContinuationError> {
        self.trace_observed(x0, p0, direction, |_| {})
    }

    /// [`Tracer::trace`], calling `observe` with every point as it is added to the branch
    /// (points are only ever appended), so that a caller can analyse the branch while it is
    /// traced.
    pub fn trace_observed(
        mut self,
        x0: &[f64],
        p0: f64,
        direction: f64,
        mut observe: impl FnMut(&Point),
    ) -> Result<Branch, ContinuationError> {
        let start = self.start(x0, p0, direction)?;
        let mut walk = Walk {
            branch: Branch::default(),
            ds: self
                .settings
                .ds
                .clamp(self.settings.ds_min, self.settings.ds_max),
            attempts: 0,
            last_failure: String::new(),
            rejected_angle: None,
            farthest: 0.0,
        };
        observe(&start);
        walk.branch.points.push(start);
        loop {
            // The last point leaves the branch while a step from it is attempted (the walk is
            // updated meanwhile; no copy of the point is made) and is put back after.
            let last = walk.branch.points.pop().expect("branch has a start point");
            let Some(Accepted {
                point: mut p,
                cosang,
                step,
            }) = self.attempt(&mut walk, &last)?
            else {
                walk.branch.points.push(last);
                continue;
            };
            p.kind = PointKind::Regular;
            walk.branch.steps += 1;
            walk.branch.iterations += p.iterations;
            let fold = self.fold_between(&mut walk.branch, &last, &p);
            walk.branch.points.push(last);
            let last_at = walk.branch.points.len() - 1;
            // A fold between last and p is inserted, unless it lies beyond the range.
            let mut beyond = None;
            if let Some(f) = fold {
                if f.param() >= self.range.0 && f.param() <= self.range.1 {
                    observe(&f);
                    walk.branch.points.push(f);
                } else {
                    // The branch left the range and turned back within this step: it ends at
                    // the bound, between `last` and the fold.
                    beyond = Some(f);
                }
            }
            let exit = beyond.as_ref().map(|f| f.param()).unwrap_or(p.param());
            if exit > self.range.1 || exit < self.range.0 {
                let end = self.end_at_bound(
                    &walk.branch.points[last_at],
                    beyond.unwrap_or(p),
                    exit,
                    step,
                );
                observe(&end);
                walk.branch.points.push(end);
                break;
            }
            if closes_on_start(&mut walk, &p, step) {
                p.kind = PointKind::End;
                observe(&p);
                walk.branch.points.push(p);
                walk.branch.closed = true;
                break;
            }
            observe(&p);
            walk.branch.points.push(p);
            walk.ds = self.next_step(step, cosang, &walk.branch);
        }
        walk.branch.evaluations = self.ctx.evaluations;
        Ok(walk.branch)
    }

    /// The start point: the solution with its tangent, oriented by `direction`.
    fn start(&mut self, x0: &[f64], p0: f64, direction: f64) -> Result<Point, ContinuationError> {
        let n = self.ctx.sys.dim();
        let mut y0 = x0.to_vec();
        y0.push(p0);
        let mut e = vec![0.0; n + 1];
        e[n] = direction.signum();
        let tangent = self
            .ctx
            .tangent(&y0, &e)
            .ok_or(ContinuationError::Tangent { param: p0 })?;
        Ok(Point {
            y: y0,
            tangent,
            s: 0.0,
            iterations: 0,
            kind: PointKind::Start,
        })
    }

    /// One predictor–corrector attempt from `last`: the accepted step, or `None` after a
    /// rejection (the step is halved; an error once it falls below `ds_min` or the attempts
    /// exceed `max_steps`).
    fn attempt(
        &mut self,
        walk: &mut Walk,
        last: &Point,
    ) -> Result<Option<Accepted>, ContinuationError> {
        let st = &self.settings;
        let n = self.ctx.sys.dim();
        walk.attempts += 1;
        if walk.attempts > st.max_steps {
            return Err(ContinuationError::TooManySteps {
                max_steps: st.max_steps,
                param: last.param(),
                points: walk.branch.points.len() + 1, // with `last`, out while attempted
            });
        }
        // Cap the parameter change of the step.
        let tp = last.tangent[n].abs();
        let step = if tp * walk.ds > st.max_dparam {
            st.max_dparam / tp
        } else {
            walk.ds
        };
        match self.ctx.point_along(last, step) {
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
                let kink = matches!(walk.rejected_angle, Some((s0, a0)) if step < s0 && angle > 0.8 * a0)
                    && step < 1e-2 * st.ds_max;
                let max_angle = self.max_angle_at(last.param());
                if cosang >= max_angle.cos() || kink {
                    walk.branch.kinks += kink as usize;
                    walk.rejected_angle = None;
                    return Ok(Some(Accepted {
                        point: p,
                        cosang,
                        step,
                    }));
                }
                walk.rejected_angle = Some((step, angle));
                walk.last_failure = format!(
                    "tangent turned {:.2}° (max {:.2}°)",
                    angle.to_degrees(),
                    max_angle.to_degrees()
                );
            }
            Err(e) => {
                walk.last_failure = e.to_string();
                walk.rejected_angle = None;
            }
        }
        walk.branch.rejected += 1;
        walk.ds = 0.5 * step;
        if walk.ds < st.ds_min {
            return Err(ContinuationError::StepTooSmall {
                param: last.param(),
                points: walk.branch.points.len() + 1, // with `last`, out while attempted
                ds: walk.ds,
                last: walk.last_failure.clone(),
            });
        }
        Ok(None)
    }

    /// The fold between consecutive points, if the tangent's parameter component changes sign
    /// there. If its location fails, the bracket end with the smaller component stands in for
    /// it (counted in [`Branch::unlocated`]), so that fold pairs stay paired. On a
    /// piecewise-smooth residual the component may jump sign at a crease instead of passing
    /// through zero (a fold on a kink, docs/model.md §4.5): where the secant stalls on such a
    /// jump, the crease is located (a smooth root) instead of the jump by bisection.
    fn fold_between(&mut self, branch: &mut Branch, last: &Point, p: &Point) -> Option<Point> {
        let n = self.ctx.sys.dim();
        if last.tangent[n] * p.tangent[n] >= 0.0 {
            return None;
        }
        let mut creases = |s: &mut S, q: &Point, out: &mut Vec<f64>| s.creases(q.x(), out);
        let piecewise = self.ctx.sys.has_creases();
        let located = locate_piecewise(
            &mut self.ctx,
            last,
            p,
            |_, q| q.tangent[n],
            piecewise.then_some(&mut creases as Creases<'_, S>),
            CreaseSearch::OnStall,
            self.settings.locate_tol,
        );
        let mut f = located.unwrap_or_else(|| {
            branch.unlocated += 1;
            if last.tangent[n].abs() < p.tangent[n].abs() {
                last.clone()
            } else {
                p.clone()
            }
        });
        f.kind = PointKind::Fold;
        Some(f)
    }

    /// The end of the branch on the bound crossed between `last` and `p` (whose parameter, or
    /// that of the fold beyond the range, is `exit`).
    fn end_at_bound(&mut self, last: &Point, p: Point, exit: f64, step: f64) -> Point {
        let n = self.ctx.sys.dim();
        let bound = if exit > self.range.1 {
            self.range.1
        } else {
            self.range.0
        };
        let located = locate(
            &mut self.ctx,
            last,
            &p,
            |_, q| q.param() - bound,
            1e-6 * step,
        );
        let mut end = located.unwrap_or(p);
        // Put the end exactly on the bound with a natural-parameter solve.
        let mut x = end.x().to_vec();
        let solver = self.ctx.solver;
        if super::solve_at(self.ctx.sys, &mut x, bound, &solver).is_ok() {
            end.y[..n].copy_from_slice(&x);
            end.y[n] = bound;
        }
        end.kind = PointKind::End;
        end
    }

    /// Step-size adaptation: grow when the corrector was quick and the tangent barely turned,
    /// shrink towards the angle target (half the maximum) otherwise.
    fn next_step(&self, step: f64, cosang: f64, branch: &Branch) -> f64 {
        let st = &self.settings;
        let angle = cosang.clamp(-1.0, 1.0).acos().max(1e-12);
        let last = branch.points.last();
        let target = 0.5 * self.max_angle_at(last.map_or(self.range.0, |q| q.param()));
        let it = last.map(|q| q.iterations).unwrap_or(1).max(1) as f64;
        let factor = (target / angle).min(4.0 / it).clamp(0.25, 2.0);
        (step * factor).clamp(st.ds_min, st.ds_max)
    }
}

/// Back at the start, moving the same way: the branch is closed (an isola).
fn closes_on_start(walk: &mut Walk, p: &Point, step: f64) -> bool {
    let branch = &walk.branch;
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
    // Only a branch that went away and came back closes (steps below the floating-point
    // resolution of y never move it at all).
    let closes = branch.steps > 10 && walk.farthest > 10.0 * step && dist < step && same_way > 0.0;
    walk.farthest = walk.farthest.max(dist);
    closes
}
