//! Location of events on a branch: one root finder (Illinois regula falsi on the arc length)
//! for folds, range ends, grazing points and stability changes (docs/model.md §4).

use super::stepper::Ctx;
use super::{Point, Residual};
use crate::solver::SolverSettings;

/// The kinks of a piecewise-smooth event function (docs/model.md §4.5): `fill(sys, p, out)`
/// writes the values at `p` of smooth functions whose sign changes are the only places where
/// the event function may jump (the AFT samples entering or leaving contact).
pub type Creases<'c, S> = &'c mut dyn FnMut(&mut S, &Point, &mut Vec<f64>);

/// Locate a root of `g` on the arc from `from` to `to` (a point computed from `from` by
/// [`Ctx::point_along`]) by the Illinois
/// variant of regula falsi on the arc length, until the bracket is shorter than `tol` in arc
/// length (near a fold the parameter error is then of order tol²). Returns `None` if `g` does
/// not change sign or the corrector fails inside the bracket.
pub(super) fn locate<S: Residual>(
    ctx: &mut Ctx<'_, S>,
    from: &Point,
    to: &Point,
    g: impl FnMut(&mut S, &Point) -> f64,
    tol: f64,
) -> Option<Point> {
    locate_piecewise(ctx, from, to, g, None, CreaseSearch::OnStall, tol)
}

/// When [`locate_piecewise`] looks for a crease between the bracket ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum CreaseSearch {
    /// As soon as an iterate makes no progress on its side: for an event function that jumps
    /// at creases as a rule (the largest real part of the exponents).
    Early,
    /// Only where the secant stalls, where the iteration would otherwise bisect: the iterates
    /// before are those of the smooth iteration, so a smooth root is located as without
    /// creases, and where the bracket holds several sign changes (a long step across a fold
    /// among kinks) the same one is found (the fold's tangent component).
    OnStall,
}

/// [`locate`] for an event function that may jump where one of `creases` changes sign. When
/// the secant iterates creep up on a jump, and exactly one crease function changes sign in the
/// bracket, that crease is located instead (a smooth root, by the same Illinois iteration,
/// without evaluating `g`), and `g` is evaluated just on both sides of it: a sign change there
/// is the event (the point on the side where g > 0 is returned); otherwise the root is in the
/// part of the bracket on one side of the crease, where g is smooth. With several crease
/// functions changing sign, or none, the bracket is bisected. `search` says when creeping
/// counts.
pub(super) fn locate_piecewise<S: Residual>(
    ctx: &mut Ctx<'_, S>,
    from: &Point,
    to: &Point,
    mut g: impl FnMut(&mut S, &Point) -> f64,
    mut creases: Option<Creases<'_, S>>,
    search: CreaseSearch,
    tol: f64,
) -> Option<Point> {
    let (fa, fb) = (g(ctx.sys, from), g(ctx.sys, to));
    if fa == 0.0 {
        return Some(from.clone());
    }
    if fa * fb > 0.0 {
        return None;
    }
    let mut br = Bracket::new((0.0, fa, from.clone()), (to.s - from.s, fb, to.clone()));
    // With creases, a jump also shows as no progress (see `Least`).
    let mut slow = false;
    let mut sides = Least::of(fa, fb);
    for _ in 0..200 {
        if br.width() <= tol {
            break;
        }
        let stalled = br.stalled() || (slow && creases.is_some() && search == CreaseSearch::Early);
        if stalled {
            if let Some(cr) = creases.as_mut() {
                let a = (br.a, &br.pa);
                if let Some(((u, pu), (v, pv))) =
                    crease_between(ctx, from, a, (br.b, &br.pb), cr, tol)
                {
                    let (fu, fv) = (g(ctx.sys, &pu), g(ctx.sys, &pv));
                    if fu * fv <= 0.0 {
                        // The jump is the event.
                        return Some(if fu > 0.0 { pu } else { pv });
                    }
                    // The root is on one side of the crease, where g is smooth.
                    br = if fu * br.fa < 0.0 {
                        Bracket::new((br.a, br.fa, br.pa), (u, fu, pu))
                    } else {
                        Bracket::new((v, fv, pv), (br.b, br.fb, br.pb))
                    };
                    slow = false;
                    sides = Least::of(br.fa, br.fb);
                    continue;
                }
            }
        }
        let c = br.next(stalled);
        let pc = ctx.point_along(from, c).ok()?;
        let fc = g(ctx.sys, &pc);
        if fc == 0.0 {
            return Some(pc);
        }
        slow = sides.stuck(fc);
        br.take(c, fc, pc);
    }
    Some(br.pb)
}

/// A bracket of the Illinois variant of regula falsi on the arc length: g of opposite signs at
/// the latest iterate `b` and the other end `a`, with what each end carries (`P`).
struct Bracket<P> {
    a: f64,
    fa: f64,
    pa: P,
    b: f64,
    fb: f64,
    pb: P,
    /// Iterates in a row that left `a` in place.
    same_side: usize,
}

impl<P> Bracket<P> {
    fn new((a, fa, pa): (f64, f64, P), (b, fb, pb): (f64, f64, P)) -> Self {
        Bracket {
            a,
            fa,
            pa,
            b,
            fb,
            pb,
            same_side: 0,
        }
    }

    fn width(&self) -> f64 {
        (self.b - self.a).abs()
    }

    /// Two iterates in a row left the far end in place: how a secant method creeps up on a
    /// jump of g (or on a strongly curved g).
    fn stalled(&self) -> bool {
        self.same_side >= 2
    }

    /// The next iterate: the secant point, or the midpoint if that leaves the bracket or
    /// `bisect`.
    fn next(&self, bisect: bool) -> f64 {
        let (a, b) = (self.a, self.b);
        let c = (a * self.fb - b * self.fa) / (self.fb - self.fa);
        if !(c > a.min(b) && c < a.max(b)) || bisect {
            0.5 * (a + b)
        } else {
            c
        }
    }

    /// Take the iterate c (g(c) = fc ≠ 0) as the new latest end; the end left in place has its
    /// value halved (the Illinois modification). Returns what the end dropped carried.
    fn take(&mut self, c: f64, fc: f64, pc: P) -> P {
        let pb = std::mem::replace(&mut self.pb, pc);
        let dropped = if fc * self.fb < 0.0 {
            self.same_side = 0;
            (self.a, self.fa) = (self.b, self.fb);
            std::mem::replace(&mut self.pa, pb)
        } else {
            self.fa *= 0.5;
            self.same_side += 1;
            pb
        };
        (self.b, self.fb) = (c, fc);
        dropped
    }
}

/// The least |g| so far on each side of the root. An iterate whose |g| is not below half the
/// least on its side made no progress: a smooth root's |g| falls superlinearly, the one-sided
/// limits of a jump stay.
struct Least([f64; 2]);

impl Least {
    fn of(fa: f64, fb: f64) -> Least {
        let mut l = Least([f64::INFINITY; 2]);
        l.stuck(fa);
        l.stuck(fb);
        l
    }

    fn stuck(&mut self, f: f64) -> bool {
        let side = &mut self.0[usize::from(f > 0.0)];
        let stuck = f.abs() > 0.5 * *side;
        *side = side.min(f.abs());
        stuck
    }
}

/// The bracket `[u, v]` (shorter than `tol`, u on a's side) around the one crease between the
/// bracket ends a and b, if exactly one crease function changes sign between them and the
/// crease patterns at u and v are those at a and b.
fn crease_between<S: Residual>(
    ctx: &mut Ctx<'_, S>,
    from: &Point,
    (a, pa): (f64, &Point),
    (b, pb): (f64, &Point),
    creases: &mut Creases<'_, S>,
    tol: f64,
) -> Option<((f64, Point), (f64, Point))> {
    let (mut ca, mut cb) = (Vec::new(), Vec::new());
    creases(ctx.sys, pa, &mut ca);
    creases(ctx.sys, pb, &mut cb);
    let flipped = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .enumerate()
            .filter(|(_, (p, q))| (**p > 0.0) != (**q > 0.0))
            .map(|(k, _)| k)
            .collect::<Vec<usize>>()
    };
    let [k] = flipped(&ca, &cb)[..] else {
        return None;
    };
    if ca.len() != cb.len() {
        return None;
    }
    // The same iteration on the crease function k alone; each end keeps its pattern. A zero
    // counts as negative, as in the patterns.
    let side = |h: f64| if h == 0.0 { -f64::MIN_POSITIVE } else { h };
    let a_side = ca[k] > 0.0;
    let ends = ((pa.clone(), ca.clone()), (pb.clone(), cb.clone()));
    let mut br = Bracket::new((a, side(ca[k]), ends.0), (b, side(cb[k]), ends.1));
    let mut cc = Vec::new();
    for _ in 0..200 {
        if br.width() <= tol {
            break;
        }
        let c = br.next(br.stalled());
        let pc = ctx.point_along(from, c).ok()?;
        creases(ctx.sys, &pc, &mut cc);
        let hc = side(cc[k]);
        (_, cc) = br.take(c, hc, (pc, cc));
    }
    let (ends_a, ends_b) = ((br.a, br.pa), (br.b, br.pb));
    let ((u, (pu, cu)), (v, (pv, cv))) = if (br.fa > 0.0) == a_side {
        (ends_a, ends_b)
    } else {
        (ends_b, ends_a)
    };
    // Nothing else may have changed inside: the patterns at u and v are those at a and b.
    (flipped(&cu, &ca).is_empty() && flipped(&cv, &cb).is_empty()).then_some(((u, pu), (v, pv)))
}

/// Locate a root of an event function `g` on the arc between consecutive branch points `a` and
/// `b` (for callers outside this module: grazing, stability changes), `creases` the kinks of a
/// piecewise-smooth `g` (see [`Creases`]). The arc is re-traced from `a` along `a`'s tangent,
/// so `b` must be the next point of the same branch.
pub fn locate_event<S: Residual>(
    sys: &mut S,
    a: &Point,
    b: &Point,
    g: impl FnMut(&mut S, &Point) -> f64,
    creases: Option<Creases<'_, S>>,
    solver: &SolverSettings,
    tol: f64,
) -> Option<Point> {
    let mut ctx = Ctx::new(sys, solver);
    // b is re-derived from a so that the bracket end lies on the same predictor line.
    let end = ctx.point_along(a, b.s - a.s).ok()?;
    locate_piecewise(&mut ctx, a, &end, g, creases, CreaseSearch::Early, tol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuation::PointKind;
    use nalgebra::DMatrix;

    /// The branch x = p of R(x, p) = x − p.
    struct Diagonal;

    impl Residual for Diagonal {
        fn dim(&self) -> usize {
            1
        }
        fn eval(&mut self, y: &[f64], r: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
            r[0] = y[0] - y[1];
            if let Some(j) = jac {
                j[(0, 0)] = 1.0;
                j[(0, 1)] = -1.0;
            }
        }
    }

    fn point(p: f64) -> Point {
        let h = std::f64::consts::FRAC_1_SQRT_2;
        Point {
            y: vec![p, p],
            tangent: vec![h, h],
            s: p / h,
            iterations: 0,
            kind: PointKind::Regular,
        }
    }

    /// Event function `g` of p on [0, 1] with crease functions p − c for c in `at` (none:
    /// no creases given): the root and the number of evaluations of g.
    fn run(g: impl Fn(f64) -> f64, at: &[f64]) -> (f64, usize) {
        let mut n = 0;
        let mut crease = |_: &mut Diagonal, q: &Point, out: &mut Vec<f64>| {
            out.clear();
            out.extend(at.iter().map(|c| q.param() - c));
        };
        let p = locate_event(
            &mut Diagonal,
            &point(0.0),
            &point(1.0),
            |_, q| {
                n += 1;
                g(q.param())
            },
            (!at.is_empty()).then_some(&mut crease as Creases<'_, Diagonal>),
            &SolverSettings::default(),
            1e-10,
        )
        .expect("a sign change");
        (p.param(), n)
    }

    #[test]
    fn a_jump_at_a_crease_is_located_as_the_crease_root() {
        // Stable (−1) below p = 0.3, unstable (+0.5) above: no root, a jump.
        let jump = |p: f64| if p > 0.3 { 0.5 } else { -1.0 };
        let (bisected, n_bisected) = run(jump, &[]);
        let (creased, n_creased) = run(jump, &[0.3]);
        assert!((bisected - 0.3).abs() < 1e-9, "{bisected}");
        // On the unstable side, within the tolerance.
        assert!(creased > 0.3 && creased - 0.3 < 1e-9, "{creased}");
        // Bisection halves ≈ 33 times; the crease costs two evaluations of g past the stall.
        assert!(
            n_creased <= 8 && n_bisected >= 30,
            "{n_creased} vs {n_bisected}"
        );
        // Two creases change sign in the bracket: bisection until one is left, then the
        // crease step.
        let jump = |p: f64| if p > 0.8 { 1.0 } else { -1.0 };
        let (root, n) = run(jump, &[0.3, 0.8]);
        assert!(root > 0.8 && root - 0.8 < 1e-9, "{root}");
        assert!(n <= 12, "{n} evaluations of g");
    }

    #[test]
    fn a_smooth_root_beside_a_crease_is_still_found() {
        // A jump at the crease that does not change the sign, and a smooth root at 0.57.
        let g = |p: f64| p - 0.62 + if p > 0.3 { 0.05 } else { -0.05 };
        for at in [&[][..], &[0.3], &[0.3, 0.9]] {
            let (root, _) = run(g, at);
            assert!((root - 0.57).abs() < 1e-9, "{root} ({at:?})");
        }
    }
}
