//! Location of events on a branch: one root finder (Illinois regula falsi on the arc length)
//! for folds, range ends, grazing points and stability changes (docs/model.md §4).

use super::stepper::Ctx;
use super::{Point, Residual};
use crate::solver::SolverSettings;

/// Locate a root of `g` on the arc from `from` to `to` (a point computed from `from` by
/// [`Ctx::point_along`]) by the Illinois
/// variant of regula falsi on the arc length, until the bracket is shorter than `tol` in arc
/// length (near a fold the parameter error is then of order tol²). Returns `None` if `g` does
/// not change sign or the corrector fails inside the bracket.
pub(super) fn locate<S: Residual>(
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
    let mut ctx = Ctx::new(sys, solver);
    // b is re-derived from a so that the bracket end lies on the same predictor line.
    let end = ctx.point_along(a, b.s - a.s).ok()?;
    locate(&mut ctx, a, &end, g, tol)
}
