//! Hill's exponents continued along a branch (docs/model.md §5), the fast path of [`super::hill`].
//!
//! Condensing the supports out of Hill's quadratic eigenproblem harmonic by harmonic (the exact
//! Schur complement of docs/model.md §3.1, now at the complex frequencies `s ± ikΩ`) leaves the
//! characteristic matrix of λ alone,
//!
//! ```text
//! T(s) = A(s) + B(s)·∂P/∂λ        (2H+1) × (2H+1), complex,
//! ```
//!
//! whose roots `det T(s) = 0` are exactly the eigenvalues of the Hill companion matrix. A root
//! known at one branch point is continued to the next by Newton's method on `T(s)·v = 0` with
//! a normalisation (one complex LU of order 2H+1 per iteration, through the Schur complement of
//! the bordered system; from order 15 on, chord steps with the LU of the last Newton step
//! follow it — instead of a dense eigenvalue computation of order 2·n·(2H+1)).
//!
//! # What is continued, and when it stands for the dense selection
//! Not the selected exponents alone but every Hill eigenvalue the selection rule of
//! [`super::hill`] can examine: those of the *extended strip* `|Im s| ≤ (½ + edge_tol)·Ω`
//! (stored as the roots with `Im s ≥ 0`; conjugates are implied), continued from a dense start.
//! The one selection function (`stability::select`) is then applied to this set, so the result is
//! the dense result whenever the set is complete. Completeness is kept by
//! - *mirrors*: an eigenvalue can enter the extended strip only at its top, as the mirror
//!   `conj(s) + iΩ` of a root s approaching the band edge (a copy of its conjugate); every root
//!   with `Im s ≥ (½ − 3/2·edge_tol)·Ω` has its mirror found by Newton's method from that point,
//!   and roots beyond `(½ + 3/2·edge_tol)·Ω` are dropped (their mirrors stand for them);
//! - *band-edge roots*: a real negative multiplier is a root that is its own mirror. Such roots
//!   appear and disappear two at a time, where a root and its mirror meet at the edge; a root
//!   that reaches the edge alone (its mirror not yet in the set: a pair that split between two
//!   points) is not accepted;
//! - *clusters*: roots (and conjugates) closer than `CLUSTER/T` — a pair meeting on the real axis
//!   or at the band edge and splitting into two real multipliers, or the reverse — are solved
//!   together by the Aberth–Ehrlich iteration on `det T`, which separates close roots where
//!   Newton's method for one root cannot; a root that Newton's method does not find alone is
//!   retried in a cluster with its nearest neighbour;
//! - the result: all eigenvalues distinct, the selection consistent, and complete before it
//!   reaches beyond the extended strip.
//!
//! Small Hill problems (at most [`WHOLE_MAX`] eigenvalues: the first-order form) are continued
//! whole instead ([`Coverage::All`], docs/model.md §5.3): no strip and no mirrors, completeness
//! by the count 2·n·(2H+1). With H = 1 the selection at low Ω reaches eigenvalues far outside
//! the strip, which the strip could not continue. Roots of a whole set beyond the selection's
//! reach are *spectators*, refined only until they are surely continuous, and fully (with the
//! selection made again) when they come within reach. Larger problems (up to
//! [`WHOLE_FALLBACK_MAX`]) are continued whole where the strip cannot hold the selection, and
//! go back to the strip (its part of the complete set) once the selection fits in it again.
//! The predictor moves each copy `s0 + ikΩ` by `ik·ΔΩ` where a root has no slope yet, k read
//! from its null vector ([`copy_shift`]).
//!
//! A step that fails is retried in two halves where the dense problem is large ([`step`]).
//! Otherwise the caller falls back to the dense computation, which also starts every run of
//! points and is compared with the continued set at the end of each run ([`same_exponents`]).

use super::{conj_tol, Spare, StabilitySettings};
use super::{hill_eigenvalues, select, Stability, StabilityError};
use crate::hbm::basis;
use crate::linalg::{
    adjugate_apply3, determinant_complex, log_det_derivative, solve_complex, ComplexLu,
};
use crate::model::Structure;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;

/// How far (in units of `T·Δs`) the mirror root `conj(s) + iΩ` of a root `s` may lie from that
/// point: the accuracy of the copies in the truncated Hill problem.
const MIRROR_TOL: f64 = 0.1;

/// Eigenvalues closer than this (in units of `T·Δs`) are solved together as a cluster.
const CLUSTER: f64 = 0.05;

/// How far (in units of `T·Δs`) a cluster's roots may lie from its guesses.
const CLUSTER_REACH: f64 = 0.5;

/// Eigenvalues closer than this (in units of `T·Δs`) are not resolved as two.
const DISTINCT: f64 = 1e-6;

/// The same for a pair with a spectator in it (refined to about 1e-6 relative, see
/// [`SPECTATOR_STEP`]): two roots this close would have been solved as a cluster, so a pair
/// this close is one root that two continued roots converged to.
const DISTINCT_COARSE: f64 = 1e-3;

/// Iterations allowed for a cluster.
const MAX_ABERTH: usize = 12;

/// Newton iterations allowed for one root.
const MAX_NEWTON: usize = 8;

/// Iterations a root may take beyond [`MAX_NEWTON`], for the chord steps (each O(n²); see
/// [`Characteristic::refine_to`]).
const MAX_CHORD: usize = 8;

/// The smallest order at which chord steps pay: below it a factorisation costs little more
/// than the residual and the solve of a chord step, which converges only linearly (at the
/// first-order form's order 3 they cost 34 % more in the map's continued steps).
const CHORD_MIN_ORDER: usize = 15;

/// The largest rate of convergence of the chord steps that keeps them going; slower, a Newton
/// step (a new factorisation) follows.
const CHORD_RATE: f64 = 0.03;

/// A root the selection cannot reach (a *spectator* of a whole set) is accepted after a Newton
/// step below this (relative): its error is then of order the square of it (1e-6), a thousandth
/// of the distances that keep it continuous (a cluster at `CLUSTER/T`, a copy at Ω/2; two roots
/// that run together are solved as a cluster at the next step), and it is refined fully if it
/// comes within reach. Most spectators then take one iteration (1e-5 took two: −40 % of their
/// iterations, measured on the b-plane map).
const SPECTATOR_STEP: f64 = 1e-3;

/// Spectators are the roots with |Im s| beyond the previous selection's reach by this many Ω
/// (and outside the band-edge window): a root moves less than Ω/2 per step (see [`isolated`]).
const SPECTATOR_MARGIN: f64 = 0.5;

/// Hill problems with at most this many eigenvalues are always continued whole (see
/// [`Coverage::All`]): with few copies of each exponent (H = 1), the selection at low Ω needs
/// eigenvalues far outside the strip, and continuing all of them costs a few small solves per
/// root against one dense eigenproblem.
const WHOLE_MAX: usize = 24;

/// Up to this many eigenvalues, the whole set is continued where the strip cannot hold the
/// selection (low Ω, where the copies that would land in the strip are poor ones). Measured on
/// the paper's problem: at AFT H = 5 (44 eigenvalues) it carries the low-Ω points (436 → 553 of
/// 583 continued, the sweep 15 % faster); at H = 9 (76) it carries the six points below
/// Ω ≈ 0.17, each a dense computation before (−2.7 % instructions for the sweep, 2026-12-23;
/// an earlier version of the continuation did not carry them and was slower with it).
const WHOLE_FALLBACK_MAX: usize = 80;

thread_local! {
    static NEWTON_WORK: std::cell::Cell<Option<NewtonWork>> = const { std::cell::Cell::new(None) };
    static CLUSTER_WORK: std::cell::Cell<Option<ClusterWork>> = const { std::cell::Cell::new(None) };
    static EIGENVALUE_WORK: std::cell::Cell<Option<Vec<Complex64>>> = const { std::cell::Cell::new(None) };
    static GUESS_WORK: std::cell::Cell<Option<Vec<Guess>>> = const { std::cell::Cell::new(None) };
    static RELEASED_ROOT_WORK: std::cell::Cell<Option<Vec<Root>>> = const { std::cell::Cell::new(None) };
    static RELEASED_VECTOR_WORK: std::cell::Cell<Option<Vectors>> = const { std::cell::Cell::new(None) };
}
const NEWTON: Spare<NewtonWork> = Spare(&NEWTON_WORK);
const CLUSTERS: Spare<ClusterWork> = Spare(&CLUSTER_WORK);
const EIGENVALUES: Spare<Vec<Complex64>> = Spare(&EIGENVALUE_WORK);
const GUESSES: Spare<Vec<Guess>> = Spare(&GUESS_WORK);
const RELEASED_ROOTS: Spare<Vec<Root>> = Spare(&RELEASED_ROOT_WORK);
const RELEASED_VECTORS: Spare<Vectors> = Spare(&RELEASED_VECTOR_WORK);

/// The bookkeeping of [`solve_roots`]: the guesses with the conjugates of the complex ones
/// (guess index, conjugate?, value), their cluster labels, the number of points of each label,
/// the members of one cluster, and which points are done.
#[derive(Default)]
struct ClusterWork {
    pts: Vec<(usize, bool, Complex64)>,
    label: Vec<usize>,
    size: Vec<usize>,
    members: Vec<usize>,
    done: Vec<bool>,
}

/// What [`Characteristic::eval_into`] returns besides T: `dT/ds`, or `T·v`.
enum Derivative<'a> {
    /// As a matrix laid out as T is.
    Matrix(&'a mut [Complex64]),
    /// `dT/ds·v` only: the vector v, `∂P/∂λ·v`, the output.
    Applied(&'a [Complex64], &'a [Complex64], &'a mut [Complex64]),
    /// No derivative but the residual `T·v` (same arguments), in O(n) once `∂P/∂λ·v` is known:
    /// for the chord steps, which need T itself only in factored form.
    Value(&'a [Complex64], &'a [Complex64], &'a mut [Complex64]),
    /// Not wanted.
    Skip,
}

/// The buffers of [`Characteristic::refine`], [`Characteristic::log_derivative`] and the
/// start vectors of roots known without one, reused by every root of a step and lent by the
/// thread from one characteristic to the next (they run a few million times per map and must
/// not allocate per iteration).
#[derive(Default)]
struct NewtonWork {
    /// The order the buffers are sized for.
    n: usize,
    /// In one allocation: the normalisation u, `∂P/∂λ·v`, `dT/ds·v` (n each), the bordered
    /// matrix (row-major, (n+1)², T written into it in place) and its right-hand side (n+1,
    /// overwritten by the step).
    newton: Vec<Complex64>,
    /// T and dT/ds row-major for the solve of the logarithmic derivative, T for a start
    /// vector and for `det T` on the real axis (sized at their first use).
    rows: Vec<Complex64>,
    /// The factors of T at the last Schur step, for the chord steps after it.
    lu: ComplexLu,
}

impl NewtonWork {
    /// This thread's spare buffers if they have order `n`, else new ones.
    fn lent(n: usize) -> Self {
        let w = NEWTON.take();
        // The order is 2H + 1 ≥ 1, so the empty default (n = 0) never matches.
        if w.n == n {
            return w;
        }
        let zero = Complex64::new(0.0, 0.0);
        NewtonWork {
            n,
            newton: vec![zero; 3 * n + (n + 1) * (n + 2)],
            rows: Vec::new(),
            lu: ComplexLu::default(),
        }
    }
}

/// What one Newton step of [`Characteristic::refine_to`] reads (the normalisation u and
/// `∂P/∂λ·v`) and the workspace it writes (`dT/ds·v`, the matrix, the step), for either form of
/// the step ([`Characteristic::schur_step`], [`Characteristic::bordered_step`]).
struct StepWork<'a> {
    u: &'a [Complex64],
    pv: &'a [Complex64],
    dtv: &'a mut [Complex64],
    /// (n+1)² values: T, or the bordered matrix.
    m: &'a mut [Complex64],
    /// n+1 values; after a Schur step from order [`CHORD_MIN_ORDER`] on its first n hold
    /// x = T⁻¹·T'v, for the chord steps.
    step: &'a mut [Complex64],
    /// The factors of T at the last Schur step.
    lu: &'a mut ComplexLu,
}

/// The characteristic matrix `T(s) = A(s) + B(s)·∂P/∂λ` of one periodic solution.
pub struct Characteristic<'a> {
    structure: &'a Structure,
    omega: f64,
    dp: &'a DMatrix<f64>,
    work: std::cell::RefCell<NewtonWork>,
}

impl<'a> Characteristic<'a> {
    /// For the structure, Ω and the mesh-force Jacobian `∂P/∂λ` (real Fourier basis) of the
    /// solution; the same inputs as [`hill`](super::hill).
    pub fn new(structure: &'a Structure, omega: f64, dp: &'a DMatrix<f64>) -> Self {
        // ∂P/∂λ is read by column-major index (`eval_into`, `refine_to`).
        assert_eq!(dp.nrows(), dp.ncols(), "∂P/∂λ must be square");
        Characteristic {
            structure,
            omega,
            dp,
            work: std::cell::RefCell::new(NewtonWork::lent(dp.nrows())),
        }
    }

    /// Order 2H+1.
    pub fn order(&self) -> usize {
        self.dp.nrows()
    }

    /// `T(s)` and `dT/ds` in the real Fourier basis `[m, c1, s1, …]` (docs/model.md §5.3), as
    /// new matrices (the Newton iteration fills its own buffers instead).
    ///
    /// On harmonic k the operator `Z(d/dτ)` acting on `e^{sτ}(c·cos kΩτ + s·sin kΩτ)` has the
    /// eigen-directions `c ∓ i·s` with `Z(s ± ikΩ)`; back in (c, s) components a scalar
    /// function z gives the block `½[[z₊ + z₋, −i(z₊ − z₋)], [i(z₊ − z₋), z₊ + z₋]]`.
    pub fn eval(&self, s: Complex64, t: &mut DMatrix<Complex64>, dt: &mut DMatrix<Complex64>) {
        let n = self.order();
        let zero = Complex64::new(0.0, 0.0);
        let (mut a, mut b) = (vec![zero; n * n], vec![zero; n * n]);
        self.eval_into(s, &mut a, n, Derivative::Matrix(&mut b));
        *t = DMatrix::from_row_slice(n, n, &a);
        *dt = DMatrix::from_row_slice(n, n, &b);
    }

    /// `T(s)` into `t`, row-major with row stride `w` (so that it can fill the bordered
    /// matrix of Newton's method in place; nothing when `t` is empty, for a chord step's
    /// residual), and `dT/ds` as a matrix of the same layout or only applied to a vector
    /// (`dT/ds·v = A'·v + B'·(∂P/∂λ·v)` costs O(n²) once and O(n) per harmonic, which is all
    /// Newton's method needs), or instead `T·v` the same way.
    fn eval_into(&self, s: Complex64, t: &mut [Complex64], w: usize, d: Derivative<'_>) {
        // The orders of the first-order form and AFT H = 5, 9 compiled for their size (the
        // loops unroll; the same operations in the same order, hence the same values), and
        // for AVX2 too from `WIDE_MIN_ORDER` on.
        let n = self.order();
        crate::linalg::wide!(order n, match n {
            3 => self.eval_sized(3, s, t, w, d),
            11 => self.eval_sized(11, s, t, w, d),
            19 => self.eval_sized(19, s, t, w, d),
            n => self.eval_sized(n, s, t, w, d),
        })
    }

    /// [`Self::eval_into`] at order `n` (a constant where it is inlined).
    #[inline(always)]
    fn eval_sized(
        &self,
        n: usize,
        s: Complex64,
        t: &mut [Complex64],
        w: usize,
        mut d: Derivative<'_>,
    ) {
        let dp = self.dp.as_slice();
        let h = basis::harmonics_of(n);
        for k in 0..=h {
            if k == 0 {
                let (a, b, da, db) = self.structure.condensed_at(s);
                if !t.is_empty() {
                    for c in 0..n {
                        t[c] = b * dp[c * n];
                    }
                    t[0] += a;
                }
                match &mut d {
                    Derivative::Matrix(dt) => {
                        for c in 0..n {
                            dt[c] = db * dp[c * n];
                        }
                        dt[0] += da;
                    }
                    Derivative::Applied(v, pv, out) => out[0] = da * v[0] + db * pv[0],
                    Derivative::Value(v, pv, out) => out[0] = a * v[0] + b * pv[0],
                    Derivative::Skip => {}
                }
                continue;
            }
            let kw = Complex64::new(0.0, k as f64 * self.omega);
            let (ap, bp, dap, dbp) = self.structure.condensed_at(s + kw);
            let (am, bm, dam, dbm) = self.structure.condensed_at(s - kw);
            let (ba, bb, bda, bdb) = (
                block(ap, am),
                block(bp, bm),
                block(dap, dam),
                block(dbp, dbm),
            );
            let r = [2 * k - 1, 2 * k];
            if !t.is_empty() {
                harmonic_rows(t, w, n, dp, r, &ba, &bb);
            }
            match &mut d {
                Derivative::Matrix(dt) => harmonic_rows(dt, w, n, dp, r, &bda, &bdb),
                Derivative::Applied(v, pv, out) => harmonic_applied(out, v, pv, r, &bda, &bdb),
                Derivative::Value(v, pv, out) => harmonic_applied(out, v, pv, r, &ba, &bb),
                Derivative::Skip => {}
            }
        }
    }

    /// Newton's method for a root of `T(s)·v = 0` from `(s0, v0)`, with the normalisation
    /// `v0ᴴ·v = 1`: the bordered system `[[T, T'v], [v0ᴴ, 0]]·(δv, δs) = −(T·v, v0ᴴv − 1)`,
    /// solved through its Schur complement (docs/model.md §5.3).
    /// `None` when it does not converge in a few iterations.
    pub fn refine(
        &self,
        s0: Complex64,
        v0: &DVector<Complex64>,
    ) -> Option<(Complex64, DVector<Complex64>)> {
        let mut v = vec![Complex64::new(0.0, 0.0); self.order()];
        self.refine_to(s0, Some(v0.as_slice()), None, false, &mut v)
            .map(|s| (s, DVector::from_vec(v)))
    }

    /// [`Self::refine`] from the predicted vector `v0 + ratio·dv` if `shift = (dv, ratio)`
    /// (formed in the workspace), stopping after a step below [`SPECTATOR_STEP`] if
    /// `spectator`. The null vector is returned in `v` (n entries: a slot of the track's
    /// [`Vectors`]), which also holds the start when `v0` is `None`; it is clobbered on failure.
    fn refine_to(
        &self,
        s0: Complex64,
        v0: Option<&[Complex64]>,
        shift: Option<(&[Complex64], f64)>,
        spectator: bool,
        v: &mut [Complex64],
    ) -> Option<Complex64> {
        // The first-order form's order compiled for its size, as in `eval_into`.
        match self.order() {
            3 => self.refine_sized(3, s0, v0, shift, spectator, v),
            n => self.refine_sized(n, s0, v0, shift, spectator, v),
        }
    }

    /// [`Self::refine_to`] at order `n` (a constant where it is inlined).
    #[inline(always)]
    fn refine_sized(
        &self,
        n: usize,
        s0: Complex64,
        v0: Option<&[Complex64]>,
        shift: Option<(&[Complex64], f64)>,
        spectator: bool,
        v: &mut [Complex64],
    ) -> Option<Complex64> {
        let mut guard = self.work.borrow_mut();
        let NewtonWork { newton, lu, .. } = &mut *guard;
        let (u, rest) = newton.split_at_mut(n);
        let (pv, rest) = rest.split_at_mut(n);
        let (dtv, rest) = rest.split_at_mut(n);
        let (m, step) = rest.split_at_mut((n + 1) * (n + 1));
        u.copy_from_slice(v0.unwrap_or(v));
        if let Some((dv, ratio)) = shift {
            for (ur, &d) in u.iter_mut().zip(dv.iter()) {
                *ur += d * ratio;
            }
        }
        let norm = u.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        let inv = 1.0 / norm;
        u.iter_mut().for_each(|z| *z *= inv);
        v.copy_from_slice(u);
        let mut s = s0;
        let zero = Complex64::new(0.0, 0.0);
        // Newton steps (Schur form), each factoring T; after one whose factors are kept, chord
        // steps with them (Newton's method with the Jacobian of that step frozen): O(n²)
        // instead of O(n³), converging linearly at a rate of the order of the distance from
        // that step's s to the root, so far below one step's error already. A slow chord
        // step (rate above CHORD_RATE) hands back to a Newton step.
        let (mut last, mut last_newton) = (0.0, 0.0);
        let (mut newton_steps, mut chord) = (0, false);
        for _ in 0..MAX_NEWTON + MAX_CHORD {
            // ∂P/∂λ·v, for the derivative (or the residual) applied to v.
            let dp = self.dp.as_slice();
            for (r, p) in pv.iter_mut().enumerate() {
                let mut acc = zero;
                for c in 0..n {
                    acc += v[c] * dp[c * n + r];
                }
                *p = acc;
            }
            let mut w = StepWork {
                u,
                pv,
                dtv: &mut *dtv,
                m: &mut *m,
                step: &mut *step,
                lu: &mut *lu,
            };
            // A chord step that fails (its solve or step not finite) hands back to Newton.
            let chord_ds = if chord {
                self.chord_step(n, s, v, &mut w)
            } else {
                None
            };
            let was_chord = chord_ds.is_some();
            let ds = if let Some(ds) = chord_ds {
                ds
            } else {
                newton_steps += 1;
                if newton_steps > MAX_NEWTON {
                    return None;
                }
                // Chord steps follow a Schur step only: the bordered step keeps no factors
                // (and overwrites the kept x).
                let (ds, kept) = match self.schur_step(n, s, v, &mut w) {
                    Some(ds) => (ds, n >= CHORD_MIN_ORDER),
                    None => (self.bordered_step(n, s, v, &mut w)?, false),
                };
                chord = kept;
                ds
            };
            s += ds;
            if !(s.re.is_finite() && s.im.is_finite()) {
                return None;
            }
            let d = abs(ds);
            let scale = 1.0 + abs(s);
            let done = if was_chord {
                // Linear convergence at the rate q = d/last: the error left is about
                // d·q/(1 − q); a step of 1e-11 leaves about q·1e-11.
                let q = d / last;
                chord = q <= CHORD_RATE;
                // The next Newton step's K would not be δ₂/δ₁² with chord steps between.
                last_newton = 0.0;
                d <= 1e-11 * scale || (q <= 0.5 && d * q <= 1e-12 * scale * (1.0 - q))
            } else {
                // Quadratic convergence: after a step of 1e-9 the error is of order
                // 1e-18/gap. Earlier, two Newton steps δ₁, δ₂ in the quadratic regime estimate
                // the constant K = |δ₂|/|δ₁|², so the error left after δ₂ is
                // K·|δ₂|² = |δ₂|³/|δ₁|².
                let quadratic_done = last_newton > 0.0
                    && d <= 0.1 * last_newton
                    && d * d * d <= 1e-12 * scale * last_newton * last_newton;
                last_newton = d;
                d <= 1e-9 * scale || quadratic_done
            };
            if done || (spectator && d <= SPECTATOR_STEP * scale) {
                return Some(s);
            }
            last = d;
        }
        None
    }

    /// A chord step for [`Self::refine_to`]: the bordered system of the last Schur step
    /// (factors of T and x = T⁻¹·T'v kept from it) with the residual at the current (s, v):
    /// with y = T⁻¹·(T(s)·v), δs = (uᴴv − 1 − uᴴy)/(uᴴx), δv = −(y + x·δs). `None`, with v
    /// untouched, when the solve or the step is not finite.
    #[inline(always)]
    fn chord_step(
        &self,
        n: usize,
        s: Complex64,
        v: &mut [Complex64],
        w: &mut StepWork,
    ) -> Option<Complex64> {
        let StepWork {
            u,
            pv,
            dtv,
            step,
            lu,
            ..
        } = w;
        self.eval_into(s, &mut [], n, Derivative::Value(v, pv, dtv));
        if !lu.solve(dtv) {
            return None;
        }
        let x = &step[..n];
        let (uv, uy, ux) = (conj_dot(u, v), conj_dot(u, dtv), conj_dot(u, x));
        let ds = (uv - 1.0 - uy) / ux;
        if !(ds.re.is_finite() && ds.im.is_finite()) {
            return None;
        }
        for ((vr, &y), &xr) in v.iter_mut().zip(dtv.iter()).zip(x.iter()) {
            *vr -= y + xr * ds;
        }
        Some(ds)
    }

    /// Newton's step for [`Self::refine_to`] on the bordered system (see [`Self::bordered_step`])
    /// solved by its Schur complement, one order smaller: with x = T⁻¹·T'v its solution is
    /// δs = −1/(uᴴx), v + δv = x/(uᴴx) (T·v drops out). T is nearly singular there by design
    /// (inverse iteration); `None`, with v untouched, where it is singular to working precision
    /// (s a root to the last bit), for the bordered step to take over. At order 3 through
    /// `adj T = det T·T⁻¹` instead (docs/model.md §5.3), which stays finite there.
    #[inline(always)]
    fn schur_step(
        &self,
        n: usize,
        s: Complex64,
        v: &mut [Complex64],
        w: &mut StepWork,
    ) -> Option<Complex64> {
        let StepWork {
            u,
            pv,
            dtv,
            m,
            step,
            lu,
        } = w;
        let zero = Complex64::new(0.0, 0.0);
        self.eval_into(s, m, n, Derivative::Applied(v, pv, dtv));
        // x = T⁻¹·T'v up to a scale: at order 3 (the first-order form) x̃ = adj(T)·T'v =
        // det T·x, so δs = −det T/(uᴴx̃) and v + δv = x̃/(uᴴx̃), finite where T is singular (s a
        // root to the last bit); otherwise by elimination, the scale 1.
        let x = &mut step[..n];
        let scale = if n == 3 {
            let (xt, det) = adjugate_apply3(&m[..9], dtv);
            x.copy_from_slice(&xt);
            det
        } else {
            x.copy_from_slice(dtv);
            // The factors are kept where chord steps follow (the solve is `solve_complex`'s to
            // the bit either way).
            let solved = if n >= CHORD_MIN_ORDER {
                lu.factor(&m[..n * n], n) && lu.solve(x)
            } else {
                solve_complex(&mut m[..n * n], n, x)
            };
            if !solved {
                return None;
            }
            Complex64::new(1.0, 0.0)
        };
        let ux = conj_dot(u, x);
        if !(ux != zero && ux.re.is_finite() && ux.im.is_finite()) {
            return None;
        }
        let inv = 1.0 / ux;
        let ds = -scale * inv;
        if !(ds.re.is_finite() && ds.im.is_finite()) {
            return None;
        }
        for (vr, &xr) in v.iter_mut().zip(x.iter()) {
            *vr = xr * inv;
        }
        Some(ds)
    }

    /// Newton's step for [`Self::refine_to`] on the bordered system
    /// `[[T, T'v], [uᴴ, 0]]·(δv, δs) = −(T·v, uᴴv − 1)`, for where T(s) is singular to working
    /// precision: v is updated in place and δs returned (`None` if the bordered matrix is
    /// singular too).
    fn bordered_step(
        &self,
        n: usize,
        s: Complex64,
        v: &mut [Complex64],
        w: &mut StepWork,
    ) -> Option<Complex64> {
        let StepWork {
            u,
            pv,
            dtv,
            m,
            step,
            ..
        } = w;
        let k = n + 1;
        let zero = Complex64::new(0.0, 0.0);
        self.eval_into(s, m, k, Derivative::Applied(v, pv, dtv));
        let mut uv = zero;
        for r in 0..n {
            let mut tv = zero;
            for c in 0..n {
                tv += m[r * k + c] * v[c];
            }
            m[r * k + n] = dtv[r];
            m[n * k + r] = u[r].conj();
            step[r] = -tv;
            uv += u[r].conj() * v[r];
        }
        m[n * k + n] = zero;
        step[n] = Complex64::new(1.0, 0.0) - uv;
        if !solve_complex(m, k, step) {
            return None;
        }
        for r in 0..n {
            v[r] += step[r];
        }
        Some(step[n])
    }

    /// An approximate eigenvector at s0 by two steps of inverse iteration (for roots known
    /// from the dense computation, which gives eigenvalues only).
    fn start_vector(&self, s0: Complex64) -> Option<DVector<Complex64>> {
        let n = self.order();
        // T(s0) in the workspace's rows (released before the refinement borrows them).
        let lu = {
            let mut guard = self.work.borrow_mut();
            let rows = &mut guard.rows;
            rows.resize(rows.len().max(n * n), Complex64::new(0.0, 0.0));
            self.eval_into(s0, &mut rows[..n * n], n, Derivative::Skip);
            DMatrix::from_row_slice(n, n, &rows[..n * n]).lu()
        };
        // A fixed, generic start (deterministic; not orthogonal to any eigenvector in practice).
        let mut v = DVector::from_fn(n, |r, _| Complex64::new(1.0 + 0.37 * r as f64, 0.1));
        for _ in 0..2 {
            if !lu.solve_mut(&mut v) {
                return None;
            }
            let nv = v.norm();
            if !(nv > 0.0 && nv.is_finite()) {
                return None;
            }
            v /= Complex64::new(nv, 0.0);
        }
        Some(v)
    }

    /// `det T(x)` at a real x, where T is real (in the real Fourier basis the blocks of
    /// `z(x ± ikΩ)`, a conjugate pair, are real): its sign tells two real roots from a complex
    /// pair ([`self_conjugate`]). `None` where T is singular to working precision.
    fn real_det(&self, x: f64) -> Option<f64> {
        let n = self.order();
        let mut guard = self.work.borrow_mut();
        let NewtonWork { rows, .. } = &mut *guard;
        rows.resize(2 * n * n, Complex64::new(0.0, 0.0));
        let a = &mut rows[..n * n];
        self.eval_into(Complex64::new(x, 0.0), a, n, Derivative::Skip);
        determinant_complex(a, n).map(|d| d.re)
    }

    /// The logarithmic derivative `(det T)'/det T = tr(T⁻¹·T')` at s, for the cluster
    /// iteration ([`aberth`]); `None` where T is singular to working precision.
    fn log_derivative(&self, s: Complex64) -> Option<Complex64> {
        let n = self.order();
        let mut guard = self.work.borrow_mut();
        let NewtonWork { rows, .. } = &mut *guard;
        rows.resize(2 * n * n, Complex64::new(0.0, 0.0));
        let (a, x) = rows.split_at_mut(n * n);
        self.eval_into(s, a, n, Derivative::Matrix(x));
        log_det_derivative(a, x, n)
    }
}

impl Drop for Characteristic<'_> {
    fn drop(&mut self) {
        NEWTON.give_back(std::mem::take(self.work.get_mut()));
    }
}

/// A 2 × 2 block of T(s) or dT/ds on one harmonic, in its (c, s) components.
type Block = [[Complex64; 2]; 2];

/// The block of harmonic k for the values `p = z(s + ikΩ)`, `m = z(s − ikΩ)` of a scalar
/// function z (see [`Characteristic::eval`]).
#[inline(always)]
fn block(p: Complex64, m: Complex64) -> Block {
    let (sum, dif) = ((p + m) * 0.5, (p - m) * 0.5);
    // i·dif as a rotation (the product with i costs four multiplications).
    let idif = Complex64::new(-dif.im, dif.re);
    [[sum, -idif], [idif, sum]]
}

/// Rows r of  a·I + b·∂P/∂λ  for 2 × 2 blocks a, b (T, and its derivative), into the row-major
/// `m` of row stride w; ∂P/∂λ column-major of order n.
#[inline(always)]
fn harmonic_rows(
    m: &mut [Complex64],
    w: usize,
    n: usize,
    dp: &[f64],
    r: [usize; 2],
    a: &Block,
    b: &Block,
) {
    for c in 0..n {
        let g = [dp[c * n + r[0]], dp[c * n + r[1]]];
        for x in 0..2 {
            m[r[x] * w + c] = b[x][0] * g[0] + b[x][1] * g[1];
        }
    }
    for x in 0..2 {
        for y in 0..2 {
            m[r[x] * w + r[y]] += a[x][y];
        }
    }
}

/// Rows r of  (a·I + b·∂P/∂λ)·v  from v and ∂P/∂λ·v.
#[inline(always)]
fn harmonic_applied(
    out: &mut [Complex64],
    v: &[Complex64],
    pv: &[Complex64],
    r: [usize; 2],
    a: &Block,
    b: &Block,
) {
    for x in 0..2 {
        let mut acc = Complex64::new(0.0, 0.0);
        for y in 0..2 {
            acc += a[x][y] * v[r[y]] + b[x][y] * pv[r[y]];
        }
        out[r[x]] = acc;
    }
}

/// `aᴴ·b`.
fn conj_dot(a: &[Complex64], b: &[Complex64]) -> Complex64 {
    a.iter()
        .zip(b.iter())
        .fold(Complex64::new(0.0, 0.0), |acc, (p, q)| acc + p.conj() * q)
}

/// |z| as the square root of |z|², not by `hypot` (which guards against overflow at several
/// times the cost): for the tests of every Newton iteration, on values far from overflow.
#[inline]
fn abs(z: Complex64) -> f64 {
    z.norm_sqr().sqrt()
}

/// One continued root of `det T(s) = 0` in the closed upper half plane (a real root has
/// `Im s = 0` exactly; the conjugate of a complex root is implied).
#[derive(Clone, Debug)]
struct Root {
    s: Complex64,
    /// The null vector of `T(s)` and its change, in the track's [`Vectors`] (`None` for roots
    /// found as part of a cluster, where it is ill-determined; it is computed when the root is
    /// next continued on its own).
    v: Option<NullVector>,
    /// The root at the previous point of the continuation, for the linear predictor.
    before: Option<Complex64>,
    /// Refined only as a spectator (to about the square of [`SPECTATOR_STEP`]).
    coarse: bool,
    /// A band-edge root that is its own mirror `conj(s) + iΩ` (a real negative multiplier).
    /// Established by the dense computation or by a cluster solve at a coalescence, never by
    /// a root arriving at the edge alone: a pair that splits into two such roots between two
    /// points would otherwise leave one of them out of the strip's set. (A whole set,
    /// [`Coverage::All`], is complete by its count: neither band-edge rule applies to it, and
    /// its flags only choose a band-edge cluster's second start; they are set anew when the
    /// set goes back to the strip.)
    edge: bool,
}

/// Where a root's null vector v (n entries) and, when known, its change Δv from the previous
/// point (the next n) lie in the track's [`Vectors`]. Δv is for the predictor: Newton's method
/// converges on (s, v) together, so a predicted s with the previous v would start it with an
/// error of the order of the step.
#[derive(Clone, Copy, Debug)]
struct NullVector {
    at: usize,
    n: usize,
    changed: bool,
}

impl NullVector {
    fn v(self, vectors: &Vectors) -> &[Complex64] {
        &vectors.0[self.at..self.at + self.n]
    }

    fn change(self, vectors: &Vectors) -> Option<&[Complex64]> {
        self.changed
            .then(|| &vectors.0[self.at + self.n..self.at + 2 * self.n])
    }
}

/// The null vectors of a track's roots and their changes, in one allocation per point rather
/// than one per root (see [`NullVector`]). Slots of roots that were dropped or failed stay
/// unused.
#[derive(Clone, Debug, Default)]
struct Vectors(Vec<Complex64>);

impl Vectors {
    /// Room for `roots` roots of order n with their changes: the buffer of a released track
    /// ([`Track::release`]) if this thread has one.
    fn for_roots(roots: usize, n: usize) -> Self {
        let mut v = RELEASED_VECTORS.take();
        v.0.clear();
        v.0.reserve(2 * n * (roots + 2));
        v
    }

    /// A new slot of n entries (zero), for [`Characteristic::refine_to`] to fill.
    fn slot(&mut self, n: usize) -> (usize, &mut [Complex64]) {
        let at = self.0.len();
        self.0.resize(at + n, Complex64::new(0.0, 0.0));
        (at, &mut self.0[at..])
    }

    /// The vector of the last slot (at `at`) with its change from `previous` appended.
    fn append_change(&mut self, at: usize, previous: &[Complex64]) {
        debug_assert_eq!(self.0.len(), at + previous.len());
        for (k, &p) in previous.iter().enumerate() {
            let d = self.0[at + k] - p;
            self.0.push(d);
        }
    }
}

/// On the band edge: the mirror point `conj(s) + iΩ` is closer than `CLUSTER/T`, so a distinct
/// mirror root would be solved together with s.
fn on_edge(s: Complex64, omega: f64) -> bool {
    (omega - 2.0 * s.im).abs() * 2.0 * PI / omega < CLUSTER
}

/// The roots among `roots` that are their own mirrors: on the edge, with no other root at
/// the mirror point.
fn own_mirrors(roots: &[Complex64], omega: f64) -> Vec<bool> {
    let t = 2.0 * PI / omega;
    let w = Complex64::new(0.0, omega);
    roots
        .iter()
        .enumerate()
        .map(|(k, &z)| {
            on_edge(z, omega)
                && !roots
                    .iter()
                    .enumerate()
                    .any(|(j, &q)| j != k && (q - (z.conj() + w)).norm() * t <= MIRROR_TOL)
        })
        .collect()
}

/// The band-edge roots of a complete set marked as such: those without a distinct mirror.
fn mark_band_edge(roots: &mut [Root], omega: f64) {
    let at: Vec<Complex64> = roots.iter().map(|r| r.s).collect();
    for (r, e) in roots.iter_mut().zip(own_mirrors(&at, omega)) {
        r.edge = e;
    }
}

/// Which Hill eigenvalues a [`Track`] continues.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Coverage {
    /// Those of the extended strip, kept complete by their mirrors (module documentation).
    Strip,
    /// All 2·n·(2H+1) of them: complete by their count, wherever the selection reaches.
    All,
}

/// The exponents of one point together with what is needed to continue them
/// (docs/model.md §5.3).
#[derive(Clone, Debug)]
pub struct Track {
    /// The point's stability; its `exponents` are empty once moved out by
    /// [`Track::take_stability`] (the verdict, largest real part and critical exponent stay).
    pub stability: Stability,
    /// The continued Hill eigenvalues with `Im s ≥ 0` (see `coverage`): for
    /// [`Coverage::Strip`] every one with `0 ≤ Im s ≤ (½ + 3/2·edge_tol)·Ω` (the upper half of
    /// the extended strip, with a margin). Empty when the exponents cannot be continued from
    /// this point (the next point is then computed densely).
    roots: Vec<Root>,
    /// The roots' null vectors.
    vectors: Vectors,
    coverage: Coverage,
    /// The largest |Im s| the selection examined (infinite when not known).
    reach: f64,
    /// Position on the branch (arc length) and of the previous point of the continuation.
    at: f64,
    before: Option<f64>,
    /// Ω of the point.
    omega: f64,
    /// The point's ∂P/∂λ, kept where a dense fallback costs far more than a few continued
    /// steps (more than [`WHOLE_MAX`] eigenvalues): a step that fails is retried in two
    /// halves, along the straight line between the two points' (Ω, ∂P/∂λ).
    dp: Option<DMatrix<f64>>,
}

impl Track {
    /// A point whose exponents are not continued from or to (not analysed): the next point is
    /// computed densely.
    pub fn detached(stability: Stability, at: f64) -> Self {
        Track {
            stability,
            roots: Vec::new(),
            vectors: Vectors::default(),
            coverage: Coverage::Strip,
            reach: f64::INFINITY,
            at,
            before: None,
            omega: f64::NAN,
            dp: None,
        }
    }

    /// The same exponents without the history of the continuation: the next step starts from
    /// these roots as they are (for points visited in no particular order, as the iterates of
    /// an event location).
    pub fn restarted(mut self) -> Self {
        self.before = None;
        for r in &mut self.roots {
            r.before = None;
        }
        self
    }

    /// The point's position on the branch (arc length).
    pub fn position(&self) -> f64 {
        self.at
    }

    /// Whether the exponents can be continued from this point.
    pub fn continuable(&self) -> bool {
        !self.roots.is_empty()
    }

    /// Gives the roots and their vectors to this thread's next continued step (their buffers,
    /// instead of a new allocation per point): for a track that nothing continues from and
    /// no event is located from. It is then not continuable; its stability stays. (A track
    /// without roots has no buffer to give, and leaves this thread's spare one in place.)
    pub(crate) fn release(&mut self) {
        if self.roots.capacity() > 0 {
            RELEASED_ROOTS.give_back(std::mem::take(&mut self.roots));
        }
        if self.vectors.0.capacity() > 0 {
            RELEASED_VECTORS.give_back(std::mem::take(&mut self.vectors));
        }
    }

    /// The point's stability moved out to the caller (a sweep point keeps it), rather than
    /// copied for every point: the track keeps the verdict, the largest real part and the
    /// critical exponent but not the list of exponents, which continuing from it does not
    /// read (a step continues the roots, docs/model.md §5.3).
    pub fn take_stability(&mut self) -> Stability {
        let exponents = std::mem::take(&mut self.stability.exponents);
        Stability {
            exponents,
            ..self.stability.clone()
        }
    }
}

/// The extended strip `|Im s| ≤ (½ + edge_tol)·Ω`: it holds the band-edge window, and a
/// selection whose `reach` stays inside it depends on no other eigenvalue.
fn strip_limit(omega: f64, st: &StabilitySettings) -> f64 {
    (0.5 + st.edge_tol) * omega
}

/// Roots above this keep their mirror `conj(s) + iΩ` in the set (the mirror is then inside the
/// extended strip, with a margin of half the window so that it is not re-found every step).
fn mirror_from(omega: f64, st: &StabilitySettings) -> f64 {
    (0.5 - 1.5 * st.edge_tol) * omega
}

/// Roots above this are dropped (their mirrors stand for them).
fn drop_above(omega: f64, st: &StabilitySettings) -> f64 {
    (0.5 + 1.5 * st.edge_tol) * omega
}

/// Which copy `s0 + ikΩ` of its Floquet exponent a Hill eigenvalue with null vector `v` (real
/// Fourier basis `[m, c1, s1, …]`) is: the mean harmonic −k of its vector, whose coefficient
/// of `e^{ijΩτ}` is `(c_j − i·s_j)/2` and of `e^{−ijΩτ}` is `(c_j + i·s_j)/2` (the exponent's own
/// frequency `s + ijΩ ≈ s0` carries the response). A copy moves by `ik·ΔΩ` when Ω changes.
fn copy_shift(v: &[Complex64]) -> f64 {
    let i = Complex64::i();
    let (mut moment, mut total) = (0.0, v[0].norm_sqr());
    for j in 1..=basis::harmonics_of(v.len()) {
        let (c, s) = (v[2 * j - 1], v[2 * j]);
        let (up, down) = (
            ((c - i * s) * 0.5).norm_sqr(),
            ((c + i * s) * 0.5).norm_sqr(),
        );
        moment += j as f64 * (up - down);
        total += up + down;
    }
    if total > 0.0 {
        -moment / total
    } else {
        0.0
    }
}

/// The roots with the conjugates of the complex ones: the Hill eigenvalues of the strip.
fn eigenvalues_of(roots: &[Root]) -> Vec<Complex64> {
    let mut out = Vec::with_capacity(2 * roots.len());
    eigenvalues_into(roots, &mut out);
    out
}

/// [`eigenvalues_of`] into `out` (cleared first).
fn eigenvalues_into(roots: &[Root], out: &mut Vec<Complex64>) {
    out.clear();
    for r in roots {
        out.push(r.s);
        if r.s.im != 0.0 {
            out.push(r.s.conj());
        }
    }
}

/// No two eigenvalues (the roots and their conjugates) closer than `DISTINCT/T`, or
/// `DISTINCT_COARSE/T` where one of them is a spectator's: two continued roots that converged
/// to one eigenvalue (or onto a double root, where neither method resolves them) are not two.
fn distinct(roots: &[Root], omega: f64) -> bool {
    let t = 2.0 * PI / omega;
    let apart = |a: Complex64, b: Complex64, coarse: bool| {
        let d = if coarse { DISTINCT_COARSE } else { DISTINCT };
        (a - b).norm_sqr() * t * t >= d * d
    };
    let images = |r: &Root| [Some(r.s), (r.s.im != 0.0).then(|| r.s.conj())];
    roots.iter().enumerate().all(|(k, a)| {
        // A complex root and its own conjugate (a pair meeting on the axis), then the others.
        (a.s.im == 0.0 || apart(a.s, a.s.conj(), a.coarse))
            && roots[k + 1..].iter().all(|b| {
                images(a).into_iter().flatten().all(|x| {
                    images(b)
                        .into_iter()
                        .flatten()
                        .all(|y| apart(x, y, a.coarse || b.coarse))
                })
            })
    })
}

/// The number of Hill eigenvalues, 2·n·(2H+1) (docs/model.md §5).
fn hill_count(s: &Structure, order: usize) -> usize {
    2 * s.dofs() * order
}

/// The selection rule of [`hill`](super::hill) on the continued eigenvalues, if its result
/// cannot depend on an eigenvalue outside the set: distinct, consistent, and complete where
/// the selection reaches (inside the extended strip, or everywhere for [`Coverage::All`]:
/// then all 2·n·(2H+1) eigenvalues are there, distinct, so they are the dense set).
fn selection_of(
    s: &Structure,
    roots: &[Root],
    coverage: Coverage,
    omega: f64,
    order: usize,
    st: &StabilitySettings,
) -> Option<(Stability, f64)> {
    if !distinct(roots, omega) {
        return None;
    }
    // The eigenvalues in this thread's spare buffer (the selection sorts them in place).
    let mut eig = EIGENVALUES.take();
    eigenvalues_into(roots, &mut eig);
    let complete = match coverage {
        Coverage::Strip => true,
        Coverage::All => eig.len() == hill_count(s, order),
    };
    let sel = select(&mut eig, omega, 2 * s.dofs(), st);
    EIGENVALUES.give_back(eig);
    let reach = match coverage {
        Coverage::Strip => strip_limit(omega, st),
        Coverage::All => f64::INFINITY,
    };
    (complete && sel.consistent && sel.reach <= reach)
        .then(|| (Stability::new(s, sel.exponents, true, None), sel.reach))
}

/// The order used for reporting exponents.
pub(super) fn sort_exponents(z: &mut [Complex64]) {
    z.sort_by(|x, y| {
        x.im.abs()
            .total_cmp(&y.im.abs())
            .then(y.re.total_cmp(&x.re))
            .then(y.im.total_cmp(&x.im))
    });
}

/// Dense Hill computation ([`hill`](super::hill)) at one point, prepared for continuation;
/// `at` is the point's position on the branch (arc length), used by the predictor of
/// [`step`], and `previous` the neighbouring point's exponents, if known, which give the
/// predictor its first slope.
pub fn start(
    s: &Structure,
    at: f64,
    omega: f64,
    dp: &DMatrix<f64>,
    st: &StabilitySettings,
    previous: Option<&Track>,
) -> Result<Track, StabilityError> {
    let mut eig = hill_eigenvalues(s, omega, dp)?;
    let sel = select(&mut eig, omega, 2 * s.dofs(), st);
    let stability = Stability::new(s, sel.exponents, sel.consistent, Some(sel.skipped));
    // The strip where the selection stays inside it, else the whole set if it is small;
    // nothing to prepare when the exponents are not continued (`stability.track = false`).
    let coverage = if eig.len() <= WHOLE_MAX {
        Some(Coverage::All)
    } else if sel.reach <= strip_limit(omega, st) {
        Some(Coverage::Strip)
    } else {
        (eig.len() <= WHOLE_FALLBACK_MAX).then_some(Coverage::All)
    };
    let (mut roots, vectors) = match coverage {
        Some(c) if st.track && sel.consistent => {
            roots_of(&eig, &stability, c, s, omega, dp, st).unwrap_or_default()
        }
        _ => Default::default(),
    };
    if let Some(p) = previous {
        // The previous root of each root: the nearest previous eigenvalue, if it is close. Only
        // the predictor uses it; a wrong guess costs a rejected step, never a wrong result.
        // The copies `s0 + ikΩ` move by `ik·ΔΩ`: the previous root is sought where the copy
        // was (at low Ω a high-k copy moves by more than the copies' spacing in one step).
        let t = 2.0 * PI / omega;
        let prev = eigenvalues_of(&p.roots);
        let d_omega = omega - p.omega;
        for r in &mut roots {
            let k = r.v.map_or(0.0, |v| copy_shift(v.v(&vectors)));
            let was = r.s - Complex64::new(0.0, k * d_omega);
            r.before = prev
                .iter()
                .map(|&q| ((q - was).norm(), q))
                .min_by(|x, y| x.0.total_cmp(&y.0))
                .filter(|(d, _)| d * t <= 1.0)
                .map(|(_, q)| q);
        }
    }
    // Only a track that is continued from needs ∂P/∂λ (not a dense-only or stuck start).
    let keep_dp = (eig.len() > WHOLE_MAX && !roots.is_empty()).then(|| dp.clone());
    Ok(Track {
        stability,
        roots,
        vectors,
        coverage: coverage.unwrap_or(Coverage::Strip),
        reach: sel.reach,
        at,
        before: previous.map(|p| p.at),
        omega,
        dp: keep_dp,
    })
}

/// The dense eigenvalues with `Im s ≥ 0` that `coverage` continues (for the strip, those of
/// its upper half with the margin), each confirmed as a root of `T(s)`; `None` unless the
/// selection rule on them reproduces the dense selection.
fn roots_of(
    eig: &[Complex64],
    dense: &Stability,
    coverage: Coverage,
    s: &Structure,
    omega: f64,
    dp: &DMatrix<f64>,
    st: &StabilitySettings,
) -> Option<(Vec<Root>, Vectors)> {
    let ch = Characteristic::new(s, omega, dp);
    let kept: Vec<Complex64> = eig
        .iter()
        .filter_map(|&z| {
            let real = z.im.abs() <= conj_tol(z);
            let keep = (z.im >= 0.0 || real)
                && (coverage == Coverage::All || z.im <= drop_above(omega, st));
            keep.then(|| if real { Complex64::new(z.re, 0.0) } else { z })
        })
        .collect();
    // The dense set is complete: its band-edge roots are those without a distinct mirror.
    let guesses: Vec<Guess> = kept
        .iter()
        .zip(own_mirrors(&kept, omega))
        .map(|(&z, edge)| Guess {
            s: z,
            back: z,
            v: None,
            v_step: None,
            spectator: false,
            edge,
        })
        .collect();
    let mut vectors = Vectors::for_roots(guesses.len(), ch.order());
    let strip = coverage == Coverage::Strip;
    let none = Vectors::default();
    let mut roots = solve_roots(&ch, &guesses, &none, omega, strip, &mut vectors)?;
    mark_band_edge(&mut roots, omega);
    // Every root of T must be an eigenvalue the dense computation found.
    let found = roots.iter().all(|r| {
        eig.iter()
            .any(|&z| (z - r.s).norm() <= 1e-7 * (1.0 + z.norm()))
    });
    let (again, _) = selection_of(s, &roots, coverage, omega, ch.order(), st)?;
    (found
        && again.stable == dense.stable
        && same_exponents(&again.exponents, &dense.exponents, 1e-7))
    .then_some((roots, vectors))
}

/// A starting point for one root: the predicted position, the previous root (tried if Newton
/// fails from the prediction) and its null vector if known.
///
/// The vectors are the previous point's, in its [`Vectors`] (`known` where guesses are
/// solved), so that a step's guesses live in this thread's spare buffer.
#[derive(Clone, Copy)]
struct Guess {
    s: Complex64,
    back: Complex64,
    edge: bool,
    v: Option<NullVector>,
    /// The ratio of the steps, for the predicted v from v's previous change (`None` without
    /// one, or where the prediction crossed the real axis).
    v_step: Option<f64>,
    /// Beyond the selection's reach: refined as a spectator.
    spectator: bool,
}

/// The roots of `T` near the guesses (upper half plane; the conjugates are implied). Guesses
/// (with their conjugates) closer than `CLUSTER/T` to one another form a cluster, which is
/// solved for all its roots at once ([`aberth`]): near a coalescence (a complex pair meeting
/// on the real axis or at the band edge and splitting into two real multipliers) Newton's
/// method for one root converges slowly or to the neighbour. The others are refined one by one.
/// `None` when a root is not found. `strip`: the roots are the strip's (band-edge roles kept,
/// see [`isolated`]), not a whole set. About 130 lines: the cluster grouping, the Aberth solve
/// and the one-by-one refinement share the guess bookkeeping.
fn solve_roots(
    ch: &Characteristic,
    guesses: &[Guess],
    known: &Vectors,
    omega: f64,
    strip: bool,
    vectors: &mut Vectors,
) -> Option<Vec<Root>> {
    let mut work = CLUSTERS.take();
    let roots = solve_roots_in(&mut work, ch, (guesses, known), omega, strip, vectors);
    CLUSTERS.give_back(work);
    roots
}

/// [`solve_roots`] with this thread's bookkeeping buffers.
fn solve_roots_in(
    work: &mut ClusterWork,
    ch: &Characteristic,
    (guesses, known): (&[Guess], &Vectors),
    omega: f64,
    strip: bool,
    vectors: &mut Vectors,
) -> Option<Vec<Root>> {
    let t = 2.0 * PI / omega;
    let ClusterWork {
        pts,
        label,
        size,
        members,
        done,
    } = work;
    // The guesses and the conjugates of the complex ones, labelled by cluster.
    pts.clear();
    for (i, g) in guesses.iter().enumerate() {
        pts.push((i, false, g.s));
        if g.s.im != 0.0 {
            pts.push((i, true, g.s.conj()));
        }
    }
    label.clear();
    label.extend(0..pts.len());
    let merge = |label: &mut [usize], a: usize, b: usize| {
        let (lo, hi) = (label[a].min(label[b]), label[a].max(label[b]));
        label.iter_mut().filter(|l| **l == hi).for_each(|l| *l = lo);
    };
    // Single linkage (a handful of points).
    for a in 0..pts.len() {
        for b in a + 1..pts.len() {
            // Squared distances: this runs over all pairs at every step.
            if (pts[a].2 - pts[b].2).norm_sqr() * t * t < CLUSTER * CLUSTER {
                merge(label, a, b);
            }
        }
    }
    // A root that Newton's method does not find on its own is usually at a coalescence that the
    // step jumped into (a pair that split into two reals, or the reverse): it is solved again
    // together with its nearest neighbour, a few times at most.
    let unused = vectors.0.len();
    // A released track's buffer, if this thread has one.
    let mut roots = RELEASED_ROOTS.take();
    roots.reserve(guesses.len() + 1);
    'attempt: for _ in 0..4 {
        vectors.0.truncate(unused);
        roots.clear();
        done.clear();
        done.resize(pts.len(), false);
        // Most points are clusters of one: those need no search for their members.
        size.clear();
        size.resize(pts.len(), 0);
        label.iter().for_each(|&l| size[l] += 1);
        for k in 0..pts.len() {
            if done[k] {
                continue;
            }
            members.clear();
            if size[label[k]] == 1 {
                members.push(k);
            } else {
                members.extend((0..pts.len()).filter(|&j| label[j] == label[k]));
            }
            members.iter().for_each(|&j| done[j] = true);
            let has_conj = members.iter().any(|&j| pts[j].1);
            if members.iter().all(|&j| pts[j].1) {
                // The mirror image of a cluster of upper roots, solved with it.
                continue;
            }
            if members.len() == 1 {
                if let Some(r) = isolated(ch, &guesses[pts[k].0], known, omega, strip, vectors) {
                    roots.push(r);
                    continue;
                }
                let near = (0..pts.len()).filter(|&j| j != k).min_by(|&x, &y| {
                    let d = |j: usize| (pts[j].2 - pts[k].2).norm();
                    d(x).total_cmp(&d(y))
                })?;
                merge(label, k, near);
                // Keep the conjugate images together too, so that they stay a mirror cluster.
                let image = |i: usize, c: bool| pts.iter().position(|q| q.0 == i && q.1 == c);
                if let (Some(a), Some(b)) =
                    (image(pts[k].0, true), image(pts[near].0, !pts[near].1))
                {
                    merge(label, a, b);
                }
                continue 'attempt;
            }
            let idx: Vec<usize> = members.iter().map(|&j| pts[j].0).collect();
            // Real roots close to each other are a cluster on the axis too.
            let on_axis = has_conj || idx.iter().all(|&i| guesses[i].s.im == 0.0);
            if !on_axis {
                // Roots of one half plane close to each other (e.g. a root and its mirror at
                // the band edge): all of them together.
                let start: Vec<Complex64> = idx.iter().map(|&i| guesses[i].s).collect();
                let solve = |mut z: Vec<Complex64>| {
                    (aberth(ch, &mut z, Mode::General) && z.iter().all(|w| w.im > 0.0)).then_some(z)
                };
                // Two roots at the band edge behave there as a pair at the real axis does
                // (mirror symmetry for conjugation): two band-edge roots a, b may have become a
                // root and its mirror c ± i·|a − b|/2 about the edge, or the reverse.
                let other = |z: &[Complex64]| -> Option<Vec<Complex64>> {
                    let [a, b] = z else { return None };
                    if !(on_edge(*a, omega) && on_edge(*b, omega)) {
                        return None;
                    }
                    let half = Complex64::new(0.0, 0.5 * omega);
                    let c = 0.5 * (a.re + b.re);
                    Some(if idx.iter().all(|&i| guesses[i].edge) {
                        let d = 0.5 * (a.re - b.re).abs();
                        vec![half + Complex64::new(c, -d), half + Complex64::new(c, d)]
                    } else {
                        let d = 0.5 * (a.im - b.im).abs();
                        vec![
                            half + Complex64::new(c - d, 0.0),
                            half + Complex64::new(c + d, 0.0),
                        ]
                    })
                };
                let z = solve(start.clone()).or_else(|| other(&start).and_then(solve))?;
                // The cluster's roots are where its guesses were, not roots found elsewhere.
                if !z.iter().all(|w| near_guesses(*w, &start, omega)) {
                    return None;
                }
                // In the strip, band-edge roots appear or disappear two at a time, from a root
                // and its mirror meeting at the edge (the cluster of the two), or the reverse
                // (a whole set is complete by its count instead, see `isolated`).
                let edge = own_mirrors(&z, omega);
                let (e_in, e_out) = (
                    idx.iter().filter(|&&i| guesses[i].edge).count(),
                    edge.iter().filter(|&&e| e).count(),
                );
                if strip && e_in != e_out && !(z.len() == 2 && e_in.abs_diff(e_out) == 2) {
                    return None;
                }
                roots.extend(z.into_iter().zip(edge).map(|(s, edge)| Root {
                    s,
                    v: None,
                    before: None,
                    coarse: false,
                    edge,
                }));
            } else {
                let found = self_conjugate(ch, &idx, guesses)?;
                roots.extend(found.into_iter().map(|s| Root {
                    s,
                    v: None,
                    before: None,
                    coarse: false,
                    edge: false,
                }));
            }
        }
        return Some(roots);
    }
    None
}

/// Whether a root a cluster yielded lies within `CLUSTER_REACH/T` of one of its guesses or of
/// their conjugates (for roots and guesses of the upper half plane the conjugates are never
/// nearer): a cluster's roots are where its guesses were, not roots found elsewhere.
fn near_guesses(w: Complex64, guesses: &[Complex64], omega: f64) -> bool {
    let t = 2.0 * PI / omega;
    guesses
        .iter()
        .any(|g| (g - w).norm().min((g.conj() - w).norm()) * t <= CLUSTER_REACH)
}

/// A cluster on the real axis: one complex root near its conjugate, or two real roots near
/// each other. Both configurations are tried (first the one the sign of det T on the axis
/// indicates): the iteration keeps the symmetry of its start, so it finds the pair only from a
/// pair, the reals only from reals.
/// As for any cluster, the roots found must lie where the guesses were (within
/// `CLUSTER_REACH/T`): the pair iteration can converge to a root far away (seen: a pair at the
/// axis landing on a root near 2iΩ, which another root already continued).
fn self_conjugate(ch: &Characteristic, idx: &[usize], guesses: &[Guess]) -> Option<Vec<Complex64>> {
    let zs: Vec<Complex64> = {
        let mut v: Vec<usize> = idx.to_vec();
        v.dedup();
        v.iter().map(|&i| guesses[i].s).collect()
    };
    let near_start = |w: &Complex64| near_guesses(*w, &zs, ch.omega);
    let as_pair = |c: Complex64, h: f64| -> Option<Vec<Complex64>> {
        let mut z = vec![Complex64::new(c.re, h.abs())];
        (aberth(ch, &mut z, Mode::ConjugatePair)
            && z[0].im > 1e-9 * (1.0 + z[0].norm())
            && z.iter().all(near_start))
        .then_some(z)
    };
    let as_reals = |a: f64, b: f64| -> Option<Vec<Complex64>> {
        let mut z = vec![Complex64::new(a, 0.0), Complex64::new(b, 0.0)];
        (aberth(ch, &mut z, Mode::Real) && z.iter().all(near_start)).then_some(z)
    };
    // Which configuration is there now: det T is real on the real axis, and two real roots
    // about the centre c, one on each side within L, make its sign at c differ from the
    // (equal) signs at c ± L, where a pair leaves all three equal. That one is tried first (a
    // failed attempt costs all MAX_ABERTH iterations); where the signs at c ± L differ (an odd
    // number of real roots or a pole between them) or T is singular, the previous one.
    let reals_now = |c: f64, half: f64| -> Option<bool> {
        let l = half.abs() + 0.5 * CLUSTER * ch.omega / (2.0 * PI);
        let (lo, mid, hi) = (ch.real_det(c - l)?, ch.real_det(c)?, ch.real_det(c + l)?);
        (lo * hi > 0.0).then_some(mid * lo < 0.0)
    };
    match zs.as_slice() {
        [z] if z.im != 0.0 => {
            let pair = || as_pair(*z, z.im);
            let reals = || as_reals(z.re - z.im, z.re + z.im);
            if reals_now(z.re, z.im) == Some(true) {
                reals().or_else(pair)
            } else {
                pair().or_else(reals)
            }
        }
        [a, b] if a.im == 0.0 && b.im == 0.0 => {
            let (c, half) = (0.5 * (a.re + b.re), 0.5 * (a.re - b.re));
            let reals = || as_reals(a.re, b.re);
            let pair = || as_pair(Complex64::new(c, 0.0), half);
            if reals_now(c, half) == Some(false) {
                pair().or_else(reals)
            } else {
                reals().or_else(pair)
            }
        }
        _ => None,
    }
}

/// How the members of a cluster relate.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Independent complex roots.
    General,
    /// Real roots (kept on the axis: T is real there).
    Real,
    /// One root whose conjugate is the other member.
    ConjugatePair,
}

/// The Aberth–Ehrlich iteration for the roots `z` of `det T` in a cluster: Newton's method on
/// `det T(s) / Π_{j≠i} (s − z_j)` for each member in turn, which converges to distinct roots
/// however close they are. `false` when it does not converge.
fn aberth(ch: &Characteristic, z: &mut [Complex64], mode: Mode) -> bool {
    let one = Complex64::new(1.0, 0.0);
    for _ in 0..MAX_ABERTH {
        let mut largest: f64 = 0.0;
        for i in 0..z.len() {
            let Some(l) = ch.log_derivative(z[i]) else {
                return false;
            };
            let mut others = Complex64::new(0.0, 0.0);
            for (j, &w) in z.iter().enumerate() {
                if j != i {
                    others += one / (z[i] - w);
                }
            }
            if mode == Mode::ConjugatePair {
                others += one / (z[i] - z[i].conj());
            }
            let mut d = one / (l - others);
            if mode == Mode::Real {
                d.im = 0.0;
            }
            if !(d.re.is_finite() && d.im.is_finite()) {
                return false;
            }
            z[i] -= d;
            largest = largest.max(d.norm() / (1.0 + z[i].norm()));
        }
        if largest <= 1e-10 {
            return true;
        }
    }
    false
}

/// One root on its own: bordered Newton from the prediction, or from the previous root if that
/// fails; a complex root must stay off the real axis and a real one on it.
fn isolated(
    ch: &Characteristic,
    g: &Guess,
    known: &Vectors,
    omega: f64,
    strip: bool,
    vectors: &mut Vectors,
) -> Option<Root> {
    let real = g.s.im == 0.0;
    let fresh;
    let v0 = match g.v {
        Some(v) => v.v(known),
        None => {
            fresh = ch.start_vector(g.s)?;
            fresh.as_slice()
        }
    };
    let shift = match (g.v, g.v_step) {
        (Some(v), Some(ratio)) if ratio != 0.0 => v.change(known).map(|d| (d, ratio)),
        _ => None,
    };
    let n = ch.order();
    let (at, v) = vectors.slot(n);
    let root = ch
        .refine_to(g.s, Some(v0), shift, g.spectator, v)
        .or_else(|| {
            (g.back != g.s)
                .then(|| ch.refine_to(g.back, Some(v0), None, g.spectator, v))
                .flatten()
        })?;
    // A jump to a copy shifted by iΩ (half the spacing of the copies) is not a continuation.
    // A landing on another eigenvalue of the strip duplicates it (`distinct`), and one on an
    // eigenvalue beyond the strip, whose mirror is in the set already, leaves a multiplier
    // without a root, so that the selection does not complete inside the strip.
    let t = 2.0 * PI / omega;
    if abs(root - g.s).min(abs(root.conj() - g.s)) * t > PI {
        return None;
    }
    let on_axis = root.im.abs() <= 1e-9 * (1.0 + abs(root));
    let (s, before, v_step) = match (real, on_axis) {
        (true, true) => (Complex64::new(root.re, 0.0), g.back, true),
        // A real root leaving the axis or a complex one reaching it, while no neighbour is
        // close enough for a cluster: not a continuation.
        (true, false) | (false, true) => return None,
        // A pair that crossed the real axis: its upper member is now the conjugate.
        (false, false) if root.im < 0.0 => {
            v.iter_mut().for_each(|z| *z = z.conj());
            (root.conj(), g.back.conj(), false)
        }
        (false, false) => (root, g.back, true),
    };
    // In the strip a root keeps its band-edge role: one arriving at the edge alone may have
    // left a partner behind (see [`Root::edge`]), and a band-edge root leaves the edge only
    // with its partner. A whole set is complete by its count instead (and its truncated Hill
    // matrix need not hold a root's mirror at all): there a root passes the edge alone.
    if strip && on_edge(s, omega) != g.edge {
        return None;
    }
    let changed = match (g.v, v_step) {
        (Some(p), true) => {
            vectors.append_change(at, p.v(known));
            true
        }
        _ => false,
    };
    Some(Root {
        s,
        v: Some(NullVector { at, n, changed }),
        before: Some(before),
        coarse: g.spectator,
        edge: g.edge,
    })
}

/// Continue the exponents of `prev` to the solution `(Ω, ∂P/∂λ)` of the same branch; `None`
/// when the step is not accepted, in one piece or in two halves (see the module documentation
/// and docs/model.md §5.3).
pub fn step(
    prev: &Track,
    s: &Structure,
    at: f64,
    omega: f64,
    dp: &DMatrix<f64>,
    st: &StabilitySettings,
) -> Option<Track> {
    step_once(prev, s, at, omega, dp, st).or_else(|| {
        // In two halves, through the characteristic matrix at the midpoint of the straight
        // line between the two points' (Ω, ∂P/∂λ): the roots move half as far in each (a
        // coalescence or a band-edge pair passed in one step). Where the dense computation
        // costs many steps; its checks apply to the second half as to any step.
        let dp0 = prev.dp.as_ref().filter(|d| d.shape() == dp.shape())?;
        let half = (dp0 + dp) * 0.5;
        let (at_h, omega_h) = (0.5 * (prev.at + at), 0.5 * (prev.omega + omega));
        let mid = step_once(prev, s, at_h, omega_h, &half, st)?;
        step_once(&mid, s, at, omega, dp, st)
    })
}

/// One step of [`step`].
fn step_once(
    prev: &Track,
    s: &Structure,
    at: f64,
    omega: f64,
    dp: &DMatrix<f64>,
    st: &StabilitySettings,
) -> Option<Track> {
    if !prev.continuable() {
        return None;
    }
    let ch = Characteristic::new(s, omega, dp);
    // Linear extrapolation along the branch from the last two points (constant at the first).
    let ratio = match prev.before {
        Some(b) if prev.at != b => (at - prev.at) / (prev.at - b),
        _ => 0.0,
    };
    // Roots of a whole set beyond the selection's reach (with a margin for the step) and
    // outside the band-edge window (which the selection examines at any reach) are spectators.
    let watch = match prev.coverage {
        Coverage::All => prev.reach + SPECTATOR_MARGIN * omega,
        Coverage::Strip => f64::INFINITY,
    };
    let near_edge = |z: Complex64| (z.im.abs() - 0.5 * omega).abs() <= 2.0 * st.edge_tol * omega;
    // The guesses in this thread's spare buffer.
    let mut guesses = GUESSES.take();
    guesses.clear();
    guesses.extend(prev.roots.iter().map(|r| {
        let mut g = match r.before {
            Some(b) if ratio != 0.0 => r.s + (r.s - b) * ratio,
            // No slope yet: the copy's own shift.
            _ => r.v.map_or(r.s, |v| {
                let k = copy_shift(v.v(&prev.vectors));
                r.s + Complex64::new(0.0, k * (omega - prev.omega))
            }),
        };
        let mut v_step = r.v.and_then(|v| v.change(&prev.vectors)).map(|_| ratio);
        if r.s.im == 0.0 {
            g.im = 0.0;
        } else if g.im <= 0.0 {
            // An extrapolation across the axis: the conjugate is the upper member.
            g = g.conj();
            v_step = None;
        }
        Guess {
            s: g,
            back: r.s,
            v: r.v,
            v_step,
            spectator: r.s.im.abs() > watch && !near_edge(r.s),
            edge: r.edge,
        }
    }));
    let mut vectors = Vectors::for_roots(guesses.len(), ch.order());
    let strip = prev.coverage == Coverage::Strip;
    let roots = solve_roots(&ch, &guesses, &prev.vectors, omega, strip, &mut vectors);
    GUESSES.give_back(guesses);
    let mut roots = roots?;
    if strip {
        add_mirrors(&ch, &mut roots, &mut vectors, omega, st)?;
        let limit = drop_above(omega, st);
        roots.retain(|r| r.s.im <= limit);
    }
    let (mut stability, mut reach) = selection_of(s, &roots, prev.coverage, omega, ch.order(), st)?;
    // A spectator that came within reach (or near the band edge) is refined fully and the
    // selection made again, so that it depends on fully refined roots only.
    let within = |r: &Root| r.s.im.abs() <= reach + 1e-3 * omega || near_edge(r.s);
    if roots.iter().any(|r| r.coarse && within(r)) {
        refine_spectators(&ch, &mut roots, &mut vectors, omega)?;
        (stability, reach) = selection_of(s, &roots, prev.coverage, omega, ch.order(), st)?;
    }
    // A whole set taken over where the strip could not hold the selection (the fallback, not a
    // small problem) goes back to the strip once the selection fits in it again, with a margin
    // against going back and forth: the strip's part of a complete set is the strip complete,
    // and a few of its roots (AFT H = 5 at low Ω: about 3 of 22).
    let mut coverage = prev.coverage;
    if coverage == Coverage::All
        && hill_count(s, ch.order()) > WHOLE_MAX
        && reach <= (0.5 - st.edge_tol) * omega
    {
        if let Some((kept, narrow, r)) = strip_of(&ch, s, &roots, &stability, st) {
            (roots, stability, reach, coverage) = (kept, narrow, r, Coverage::Strip);
        }
    }
    Some(Track {
        stability,
        roots,
        vectors,
        coverage,
        reach,
        at,
        before: Some(prev.at),
        omega,
        dp: prev.dp.as_ref().map(|_| dp.clone()),
    })
}

/// The strip's part of a complete whole set `roots` (band-edge roots recognised as a dense
/// start does), if all of it is fully refined and the selection on it is the whole set's
/// `whole`. (A spectator lies beyond the selection's reach by Ω/2 and off the band edge, so
/// none is in the strip when the selection fits in it; the test is a guard.)
fn strip_of(
    ch: &Characteristic,
    s: &Structure,
    roots: &[Root],
    whole: &Stability,
    st: &StabilitySettings,
) -> Option<(Vec<Root>, Stability, f64)> {
    let omega = ch.omega;
    let limit = drop_above(omega, st);
    let mut kept: Vec<Root> = roots.iter().filter(|r| r.s.im <= limit).cloned().collect();
    if kept.iter().any(|r| r.coarse) {
        return None;
    }
    mark_band_edge(&mut kept, omega);
    let (narrow, reach) = selection_of(s, &kept, Coverage::Strip, omega, ch.order(), st)?;
    (narrow.stable == whole.stable && same_exponents(&narrow.exponents, &whole.exponents, 1e-12))
        .then_some((kept, narrow, reach))
}

/// The mirrors `conj(s) + iΩ` of the strip's roots near the band edge: the eigenvalues entering
/// the extended strip from above (module documentation). `None` when one is not found where it
/// must be.
fn add_mirrors(
    ch: &Characteristic,
    roots: &mut Vec<Root>,
    vectors: &mut Vectors,
    omega: f64,
    st: &StabilitySettings,
) -> Option<()> {
    let t = 2.0 * PI / omega;
    let w = Complex64::new(0.0, omega);
    for k in 0..roots.len() {
        let z = roots[k].s;
        if z.im < mirror_from(omega, st) {
            continue;
        }
        if z.im >= omega {
            return None;
        }
        let g = z.conj() + w;
        // Its own mirror (a real negative multiplier), or already in the set.
        if roots[k].edge
            || roots
                .iter()
                .enumerate()
                .any(|(j, r)| j != k && (r.s - g).norm() * t <= MIRROR_TOL)
        {
            continue;
        }
        let v0 = ch.start_vector(g)?;
        let n = ch.order();
        let (at, v) = vectors.slot(n);
        let m = ch.refine_to(g, Some(v0.as_slice()), None, false, v)?;
        // Not z itself, near the mirror point, and not a band-edge root (those come in pairs).
        if (m - z).norm() <= 1e-9 * (1.0 + z.norm())
            || (m - g).norm() * t > MIRROR_TOL
            || m.im <= 1e-9 * (1.0 + m.norm())
            || on_edge(m, omega)
        {
            return None;
        }
        roots.push(Root {
            s: m,
            v: Some(NullVector {
                at,
                n,
                changed: false,
            }),
            before: None,
            coarse: false,
            edge: false,
        });
    }
    Some(())
}

/// Every spectator refined fully from where it stands (its vector refined in place; the change
/// from the previous point stays the predictor's); `None` if one moves to another root or
/// across the real axis.
fn refine_spectators(
    ch: &Characteristic,
    roots: &mut [Root],
    vectors: &mut Vectors,
    omega: f64,
) -> Option<()> {
    let t = 2.0 * PI / omega;
    for r in roots.iter_mut().filter(|r| r.coarse) {
        let nv = r.v?;
        let z = ch.refine_to(r.s, None, None, false, &mut vectors.0[nv.at..nv.at + nv.n])?;
        let on_axis = z.im.abs() <= 1e-9 * (1.0 + z.norm());
        if (z - r.s).norm() * t > CLUSTER || on_axis != (r.s.im == 0.0) {
            return None;
        }
        r.s = if on_axis {
            Complex64::new(z.re, 0.0)
        } else {
            z
        };
        r.coarse = false;
    }
    Some(())
}

/// Whether two exponent sets are the same to `tol` (relative), as multisets.
pub fn same_exponents(a: &[Complex64], b: &[Complex64], tol: f64) -> bool {
    if a.len() != b.len() {
        return false;
    }
    let mut used = vec![false; b.len()];
    a.iter().all(|&z| {
        let hit = b
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, &w)| (j, (w - z).norm()))
            .min_by(|x, y| x.1.total_cmp(&y.1));
        match hit {
            Some((j, d)) if d <= tol * (1.0 + z.norm()) => {
                used[j] = true;
                true
            }
            _ => false,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    /// The paper's branch (`problems/paper.toml`) traced in `form`, with its system and
    /// stability settings.
    fn paper_branch(
        form: crate::hbm::Form,
    ) -> (
        crate::hbm::Hbm,
        crate::continuation::Branch,
        StabilitySettings,
    ) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/paper.toml");
        let p = crate::config::load_problem(&path, &[]).unwrap();
        let mut cfg = p.sweep.clone();
        cfg.form = form;
        let (sys, branch) = crate::response::trace_branch(&p.model, &cfg).unwrap();
        (sys, branch, cfg.stability)
    }

    /// The paper's forms with continued exponents of the orders 3, 11 and 19.
    fn paper_forms() -> [crate::hbm::Form; 3] {
        use crate::hbm::Form;
        [Form::Df, Form::aft(5), Form::aft(9)]
    }

    /// The structure and ∂P/∂λ of a branch point, owned.
    fn linearised(
        sys: &mut crate::hbm::Hbm,
        q: &crate::continuation::Point,
    ) -> (Structure, DMatrix<f64>) {
        let (s, dp) = sys.linearisation(q.x());
        (s.clone(), dp.clone())
    }

    /// The characteristic matrix, a dense start and a continued step give the same values to
    /// the bit by the portable and the AVX2 + FMA build of the kernels (docs/model.md §5.1),
    /// along the paper's first-order, AFT H = 5 and H = 9 branches.
    #[test]
    fn both_builds_of_the_kernels_continue_the_same_exponents() {
        let bits = crate::linalg::tests::bits_of;
        let mut steps = 0;
        for form in paper_forms() {
            let (mut sys, branch, st) = paper_branch(form);
            for w in branch.points.windows(2).step_by(41) {
                let (s0, dp0) = linearised(&mut sys, &w[0]);
                let (s1, dp1) = linearised(&mut sys, &w[1]);
                let (p, wide) = crate::linalg::tests::both_builds(|| {
                    let ch = Characteristic::new(&s1, w[1].param(), &dp1);
                    let n = ch.order();
                    let (mut t, mut dt) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
                    ch.eval(Complex64::new(-0.03, 0.2 * w[1].param()), &mut t, &mut dt);
                    let first = start(&s0, w[0].s, w[0].param(), &dp0, &st, None).unwrap();
                    let next = step(&first, &s1, w[1].s, w[1].param(), &dp1, &st);
                    (
                        bits(t.as_slice()),
                        bits(dt.as_slice()),
                        bits(&first.stability.exponents),
                        next.map(|t| bits(&t.stability.exponents)),
                    )
                });
                steps += p.3.is_some() as usize;
                assert_eq!(p, wide, "{form:?} at Ω = {}", w[1].param());
            }
        }
        assert!(steps >= 20, "only {steps} continued steps compared");
    }

    /// Newton's step through the Schur complement ([`Characteristic::schur_step`]) is the
    /// bordered step ([`Characteristic::bordered_step`]) it replaces: from a perturbed exponent
    /// and vector (relative error 1e-3), the same δs and new vector to 1e-9, at points along
    /// the paper's first-order and AFT H = 5 branches; and the iteration converges to the dense
    /// exponent it started near.
    #[test]
    fn the_schur_step_is_the_bordered_step() {
        let zero = Complex64::new(0.0, 0.0);
        let mut compared = 0;
        // Orders 3, 11 (Newton steps only) and 19 (chord steps after the first Newton step).
        for form in paper_forms() {
            let (mut sys, branch, st) = paper_branch(form);
            for q in branch.points.iter().step_by(37) {
                let (s, dp) = linearised(&mut sys, q);
                let ch = Characteristic::new(&s, q.param(), &dp);
                let n = ch.order();
                let dense = crate::stability::hill(&s, q.param(), &dp, &st).unwrap();
                for &z in dense.exponents.iter().filter(|z| z.im >= 0.0) {
                    let Some(v0) = ch.start_vector(z) else {
                        continue;
                    };
                    let s0 = z + Complex64::new(1e-3, 7e-4) * (1.0 + z.norm());
                    let mut u: Vec<Complex64> = v0
                        .iter()
                        .enumerate()
                        .map(|(k, &c)| c + Complex64::new(1e-3 * k as f64, -5e-4))
                        .collect();
                    let nu = u.iter().map(|c| c.norm_sqr()).sum::<f64>().sqrt();
                    u.iter_mut().for_each(|c| *c /= nu);
                    let pv: Vec<Complex64> = (0..n)
                        .map(|r| (0..n).fold(zero, |a, c| a + u[c] * dp[(r, c)]))
                        .collect();
                    let mut m = vec![zero; (n + 1) * (n + 1)];
                    let (mut step, mut dtv) = (vec![zero; n + 1], vec![zero; n]);
                    let mut lu = ComplexLu::default();
                    let mut w = StepWork {
                        u: &u,
                        pv: &pv,
                        dtv: &mut dtv,
                        m: &mut m,
                        step: &mut step,
                        lu: &mut lu,
                    };
                    let mut v1 = u.clone();
                    let d1 = ch.schur_step(n, s0, &mut v1, &mut w);
                    if n >= CHORD_MIN_ORDER {
                        chord_is_the_frozen_newton_step(&ch, s0, &u, d1.unwrap(), &v1, &mut w);
                    }
                    let mut v2 = u.clone();
                    let d2 = ch.bordered_step(n, s0, &mut v2, &mut w);
                    let (d1, d2) = (d1.unwrap(), d2.unwrap());
                    assert!(
                        (d1 - d2).norm() <= 1e-9 * d2.norm().max(1e-12),
                        "Ω = {}, s = {z}: δs {d1} vs {d2}",
                        q.param()
                    );
                    let dv = v1
                        .iter()
                        .zip(&v2)
                        .map(|(a, b)| (a - b).norm())
                        .fold(0.0, f64::max);
                    assert!(
                        dv <= 1e-9,
                        "Ω = {}, s = {z}: vectors differ by {dv}",
                        q.param()
                    );
                    let mut v = vec![zero; n];
                    let root = ch.refine_to(s0, Some(&u), None, false, &mut v).unwrap();
                    assert!(
                        (root - z).norm() <= 1e-7 * (1.0 + z.norm()),
                        "Ω = {}: converged to {root}, not {z}",
                        q.param()
                    );
                    compared += 1;
                }
            }
        }
        assert!(compared >= 50, "only {compared} exponents compared");
    }

    /// T(x) is real on the real axis (which the configuration test of a cluster there relies
    /// on), and det T changes sign across every real Hill eigenvalue (from the dense
    /// computation): first-order and AFT H = 5 points of the paper's branch.
    #[test]
    fn det_t_is_real_on_the_axis_and_changes_sign_at_real_eigenvalues() {
        let mut crossings = 0;
        for form in [crate::hbm::Form::Df, crate::hbm::Form::aft(5)] {
            let (mut sys, branch, _) = paper_branch(form);
            for q in branch.points.iter().step_by(11) {
                let (s, dp) = linearised(&mut sys, q);
                let ch = Characteristic::new(&s, q.param(), &dp);
                let n = ch.order();
                let (mut t, mut dt) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
                ch.eval(Complex64::new(-0.37, 0.0), &mut t, &mut dt);
                assert!(
                    t.iter().all(|z| z.im == 0.0),
                    "T(x) not real at Ω = {}",
                    q.param()
                );
                let eig = hill_eigenvalues(&s, q.param(), &dp).unwrap();
                for (k, r) in eig.iter().enumerate() {
                    if r.im.abs() > 1e-12 * (1.0 + r.norm()) {
                        continue;
                    }
                    let gap = eig
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j != k)
                        .map(|(_, z)| (z - r).norm())
                        .fold(f64::INFINITY, f64::min);
                    let delta = 1e-3 * gap;
                    let (lo, hi) = (ch.real_det(r.re - delta), ch.real_det(r.re + delta));
                    let (lo, hi) = (lo.unwrap(), hi.unwrap());
                    assert!(lo * hi < 0.0, "Ω = {}: no sign change at {r}", q.param());
                    crossings += 1;
                }
            }
        }
        assert!(crossings >= 30, "only {crossings} real eigenvalues checked");
    }

    /// After a Schur step from (s0, u) to (s0 + d1, v1), the chord step at (s1, v1) against the
    /// bordered system of the first step solved densely by nalgebra:
    /// `[[T(s0), T'(s0)·u], [uᴴ, 0]]·(δv, δs) = −(T(s1)·v1, uᴴv1 − 1)`.
    fn chord_is_the_frozen_newton_step(
        ch: &Characteristic,
        s0: Complex64,
        u: &[Complex64],
        d1: Complex64,
        v1: &[Complex64],
        w: &mut StepWork,
    ) {
        let n = ch.order();
        let zero = Complex64::new(0.0, 0.0);
        let (mut t0, mut dt0) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        ch.eval(s0, &mut t0, &mut dt0);
        let s1 = s0 + d1;
        let (mut t1, mut dt1) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        ch.eval(s1, &mut t1, &mut dt1);
        let uv = DVector::from_column_slice(u);
        let v = DVector::from_column_slice(v1);
        let mut j = DMatrix::zeros(n + 1, n + 1);
        j.view_mut((0, 0), (n, n)).copy_from(&t0);
        j.view_mut((0, n), (n, 1)).copy_from(&(&dt0 * &uv));
        j.view_mut((n, 0), (1, n)).copy_from(&uv.adjoint());
        let mut rhs = DVector::zeros(n + 1);
        rhs.rows_mut(0, n).copy_from(&(-(&t1 * &v)));
        rhs[n] = -(uv.dotc(&v) - Complex64::new(1.0, 0.0));
        let want = j.lu().solve(&rhs).expect("the bordered matrix is regular");
        // The chord step reads ∂P/∂λ·v at the current v from the workspace.
        let dp = ch.dp.as_slice();
        let pv: Vec<Complex64> = (0..n)
            .map(|r| (0..n).fold(zero, |a, c| a + v1[c] * dp[c * n + r]))
            .collect();
        let StepWork {
            dtv, step, lu, m, ..
        } = w;
        let mut w2 = StepWork {
            u,
            pv: &pv,
            dtv,
            m,
            step,
            lu,
        };
        let mut v2 = v1.to_vec();
        let ds = ch
            .chord_step(n, s1, &mut v2, &mut w2)
            .expect("a chord step");
        // δs is small (the first step's error squared), and formed with the cancellation of
        // uᴴv − 1: to rounding relative to s.
        assert!(
            (ds - want[n]).norm() <= 1e-13 * (1.0 + s1.norm()),
            "δs {ds} vs {}",
            want[n]
        );
        let dv = (0..n)
            .map(|k| (v2[k] - v1[k] - want[k]).norm())
            .fold(0.0, f64::max);
        assert!(dv <= 1e-9, "δv differs by {dv}");
    }

    /// A step that fails in one piece and is taken in two halves ([`step`]) gives the dense
    /// exponents and verdict at its end point. Along the paper's AFT H = 9 branch with the
    /// exponents continued from point to point (a dense start where a step fails), as a sweep
    /// does; the halves must rescue at least one step there (seen: 2 of 564), and every step must
    /// agree with the dense computation.
    #[test]
    fn a_step_taken_in_halves_gives_the_dense_exponents() {
        let (mut sys, branch, st) = paper_branch(crate::hbm::Form::aft(9));
        let pts = &branch.points;
        let (s0, dp0) = linearised(&mut sys, &pts[0]);
        let mut t = start(&s0, pts[0].s, pts[0].param(), &dp0, &st, None).unwrap();
        let (mut rescued, mut compared) = (0, 0);
        for q in &pts[1..] {
            let (s, dp) = linearised(&mut sys, q);
            let whole = step_once(&t, &s, q.s, q.param(), &dp, &st);
            let stepped = step(&t, &s, q.s, q.param(), &dp, &st);
            let halves = whole.is_none() && stepped.is_some();
            let next = match stepped {
                Some(n) => n,
                None => start(&s, q.s, q.param(), &dp, &st, Some(&t)).unwrap(),
            };
            let dense = super::super::hill(&s, q.param(), &dp, &st).unwrap();
            if next.continuable() && dense.consistent && t.continuable() {
                assert_eq!(next.stability.stable, dense.stable, "Ω = {}", q.param());
                assert!(
                    same_exponents(&next.stability.exponents, &dense.exponents, 1e-7),
                    "Ω = {}: {:?} vs {:?}",
                    q.param(),
                    next.stability.exponents,
                    dense.exponents
                );
                compared += 1;
                rescued += halves as usize;
            }
            t = next;
        }
        eprintln!(
            "{rescued} steps taken in halves, {compared} of {} compared",
            pts.len()
        );
        assert!(
            rescued >= 1,
            "no step taken in halves ({compared} compared)"
        );
        assert!(
            compared * 10 >= pts.len() * 9,
            "{compared} of {}",
            pts.len()
        );
    }

    /// With a time-invariant mesh stiffness (∂P/∂λ = k̄·I) the Hill eigenvalues are exact
    /// copies `s0 + ikΩ` of the 2n exponents and each null vector lies on one harmonic, so
    /// [`copy_shift`] must give an integer k for every eigenvalue, and the shifted-back values
    /// `z − ikΩ` must collapse onto the 2n exponents themselves.
    #[test]
    fn copy_shift_is_the_copy_index_of_exact_copies() {
        let s = Model::default().structure_reduced();
        let (h, omega) = (3, 0.37);
        let n = 2 * h + 1;
        let dp = DMatrix::<f64>::identity(n, n) * 1.3;
        let ch = Characteristic::new(&s, omega, &dp);
        let eig = hill_eigenvalues(&s, omega, &dp).unwrap();
        assert_eq!(eig.len(), hill_count(&s, n));
        let mut bases: Vec<Complex64> = Vec::new();
        for &z in &eig {
            let v0 = ch.start_vector(z).unwrap();
            let (root, v) = ch.refine(z, &v0).unwrap();
            assert!(
                (root - z).norm() <= 1e-9 * (1.0 + z.norm()),
                "{z} refined to {root}"
            );
            let k = copy_shift(v.as_slice());
            assert!(
                (k - k.round()).abs() <= 1e-9,
                "{z}: copy index {k} is not an integer"
            );
            assert!(k.abs() <= h as f64 + 1e-9);
            let base = root - Complex64::new(0.0, k.round() * omega);
            if !bases.iter().any(|b| (b - base).norm() <= 1e-8) {
                bases.push(base);
            }
        }
        assert_eq!(bases.len(), 2 * s.dofs(), "shifted back: {bases:?}");
        // What is left are the exponents of the time-invariant system: the roots of its scalar
        // characteristic function a(s) + b(s)·k̄ (the condensed mean-harmonic equation).
        for b in &bases {
            let (a, bb, da, db) = s.condensed_at(*b);
            let slope = (da + db * 1.3).norm() * (1.0 + b.norm());
            assert!(
                (a + bb * 1.3).norm() <= 1e-9 * slope,
                "{b} is not an exponent"
            );
        }
    }
}
