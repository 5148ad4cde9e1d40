//! Hill's exponents continued along a branch (MODEL.md §5), the fast path of [`super::hill`].
//!
//! Condensing the supports out of Hill's quadratic eigenproblem harmonic by harmonic (the exact
//! Schur complement of MODEL.md §3.1, now at the complex frequencies `s ± ikΩ`) leaves the
//! characteristic matrix of λ alone,
//!
//! ```text
//! T(s) = A(s) + B(s)·∂P/∂λ        (2H+1) × (2H+1), complex,
//! ```
//!
//! whose roots `det T(s) = 0` are exactly the eigenvalues of the Hill companion matrix. A root
//! known at one branch point is continued to the next by Newton's method on `T(s)·v = 0` with
//! a normalisation (one (2H+2)-square complex LU per iteration instead of a dense eigenvalue
//! computation of order 2·n·(2H+1)).
//!
//! # When a continued set stands for the dense selection
//! The continued exponents equal what [`super::hill`] would select only while each is the
//! unique, well-separated representative of its Floquet multiplier. A set is *admissible* when
//! - it came from a consistent dense selection;
//! - every member is a complex exponent with `0 < Im s < Ω/2` whose conjugate is also selected
//!   (a *pair*), or a real exponent, or an upper band-edge exponent that the band-edge rule counts
//!   once (a real negative multiplier, with an edge partner of different real part);
//! - the multipliers are separated: `|T·(s_i − s_j) − 2πim| ≥ sep_min` for all distinct
//!   multipliers (conjugates of pairs included), so no coalescence (a complex pair meeting on
//!   the real axis or at the band edge, where it splits into two real multipliers) is near;
//! - every pair lies outside the band-edge window `||Im s| − Ω/2| ≤ edge_tol·Ω`, where the dense
//!   rule may count a pair as two real negative multipliers.
//!
//! A step is accepted when Newton converges for every member and the new set is admissible: a
//! root that jumped to a neighbour's exponent duplicates a multiplier, and one that jumped to a
//! copy leaves the strip, so both are rejected by the same test. Otherwise the caller falls back
//! to the dense computation, which is also run at anchor points and whose agreement with the
//! continued set is checked there ([`same_exponents`]).

use super::{conj_tol, StabilitySettings};
use super::{hill, Stability, StabilityError};
use crate::hbm::basis;
use crate::model::Structure;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use std::f64::consts::PI;

/// Smallest separation of distinct Floquet multipliers, in units of `T·Δs` (radians of the
/// multiplier's angle when the moduli are equal), for a continued set to be admissible.
pub const SEP_MIN: f64 = 0.01;

/// Newton iterations allowed for one root.
const MAX_NEWTON: usize = 8;

/// The characteristic matrix `T(s) = A(s) + B(s)·∂P/∂λ` of one periodic solution.
pub struct Characteristic<'a> {
    structure: &'a Structure,
    omega: f64,
    dp: &'a DMatrix<f64>,
}

impl<'a> Characteristic<'a> {
    /// For the structure, Ω and the mesh-force Jacobian `∂P/∂λ` (real Fourier basis) of the
    /// solution; the same inputs as [`hill`].
    pub fn new(structure: &'a Structure, omega: f64, dp: &'a DMatrix<f64>) -> Self {
        Characteristic {
            structure,
            omega,
            dp,
        }
    }

    /// Order 2H+1.
    pub fn order(&self) -> usize {
        self.dp.nrows()
    }

    /// `T(s)` and `dT/ds` in the real Fourier basis `[m, c1, s1, …]`.
    ///
    /// On harmonic k the operator `Z(d/dτ)` acting on `e^{sτ}(c·cos kΩτ + s·sin kΩτ)` has the
    /// eigen-directions `c ∓ i·s` with `Z(s ± ikΩ)`; back in (c, s) components a scalar
    /// function z gives the block `½[[z₊ + z₋, −i(z₊ − z₋)], [i(z₊ − z₋), z₊ + z₋]]`.
    pub fn eval(&self, s: Complex64, t: &mut DMatrix<Complex64>, dt: &mut DMatrix<Complex64>) {
        let n = self.order();
        let h = basis::harmonics_of(n);
        let i = Complex64::i();
        let block = |p: Complex64, m: Complex64| -> [[Complex64; 2]; 2] {
            let (sum, dif) = ((p + m) * 0.5, (p - m) * 0.5);
            [[sum, -i * dif], [i * dif, sum]]
        };
        for k in 0..=h {
            if k == 0 {
                let (a, b, da, db) = self.structure.condensed_at(s);
                for c in 0..n {
                    let g = self.dp[(0, c)];
                    t[(0, c)] = b * g;
                    dt[(0, c)] = db * g;
                }
                t[(0, 0)] += a;
                dt[(0, 0)] += da;
                continue;
            }
            let w = Complex64::new(0.0, k as f64 * self.omega);
            let (ap, bp, dap, dbp) = self.structure.condensed_at(s + w);
            let (am, bm, dam, dbm) = self.structure.condensed_at(s - w);
            let (ba, bb, bda, bdb) = (
                block(ap, am),
                block(bp, bm),
                block(dap, dam),
                block(dbp, dbm),
            );
            let r = [2 * k - 1, 2 * k];
            for c in 0..n {
                let g = [self.dp[(r[0], c)], self.dp[(r[1], c)]];
                for x in 0..2 {
                    t[(r[x], c)] = bb[x][0] * g[0] + bb[x][1] * g[1];
                    dt[(r[x], c)] = bdb[x][0] * g[0] + bdb[x][1] * g[1];
                }
            }
            for x in 0..2 {
                for y in 0..2 {
                    t[(r[x], r[y])] += ba[x][y];
                    dt[(r[x], r[y])] += bda[x][y];
                }
            }
        }
    }

    /// Newton's method for a root of `T(s)·v = 0` from `(s0, v0)`, with the normalisation
    /// `v0ᴴ·v = 1`: the bordered system `[[T, T'v], [v0ᴴ, 0]]·(δv, δs) = −(T·v, v0ᴴv − 1)`.
    /// `None` when it does not converge in a few iterations.
    pub fn refine(
        &self,
        s0: Complex64,
        v0: &DVector<Complex64>,
    ) -> Option<(Complex64, DVector<Complex64>)> {
        let n = self.order();
        let norm = v0.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            return None;
        }
        let u = v0 / Complex64::new(norm, 0.0);
        let mut v = u.clone();
        let mut s = s0;
        let mut t = DMatrix::zeros(n, n);
        let mut dt = DMatrix::zeros(n, n);
        let mut m = DMatrix::<Complex64>::zeros(n + 1, n + 1);
        let mut rhs = DVector::<Complex64>::zeros(n + 1);
        for _ in 0..MAX_NEWTON {
            self.eval(s, &mut t, &mut dt);
            let tv = &t * &v;
            let dtv = &dt * &v;
            m.view_mut((0, 0), (n, n)).copy_from(&t);
            for r in 0..n {
                m[(r, n)] = dtv[r];
                m[(n, r)] = u[r].conj();
                rhs[r] = -tv[r];
            }
            m[(n, n)] = Complex64::new(0.0, 0.0);
            rhs[n] = Complex64::new(1.0, 0.0) - u.dotc(&v);
            let step = m.clone().lu().solve(&rhs)?;
            for r in 0..n {
                v[r] += step[r];
            }
            s += step[n];
            if !(s.re.is_finite() && s.im.is_finite()) {
                return None;
            }
            // Quadratic convergence: after a step of 1e-9 the error is of order 1e-18/gap.
            if step[n].norm() <= 1e-9 * (1.0 + s.norm()) {
                return Some((s, v));
            }
        }
        None
    }

    /// An approximate eigenvector at s0 by two steps of inverse iteration (for roots known
    /// from the dense computation, which gives eigenvalues only).
    fn start_vector(&self, s0: Complex64) -> Option<DVector<Complex64>> {
        let n = self.order();
        let mut t = DMatrix::zeros(n, n);
        let mut dt = DMatrix::zeros(n, n);
        self.eval(s0, &mut t, &mut dt);
        let lu = t.lu();
        // A fixed, generic start (deterministic; not orthogonal to any eigenvector in practice).
        let mut v = DVector::from_fn(n, |r, _| Complex64::new(1.0 + 0.37 * r as f64, 0.1));
        for _ in 0..2 {
            v = lu.solve(&v)?;
            let nv = v.norm();
            if !(nv > 0.0 && nv.is_finite()) {
                return None;
            }
            v /= Complex64::new(nv, 0.0);
        }
        Some(v)
    }
}

/// What a continued exponent stands for in the selection of [`hill`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Role {
    /// `0 < Im s < Ω/2`, its conjugate also selected (two exponents).
    Pair,
    /// A real exponent (one).
    Real,
    /// An upper band-edge exponent of a real negative multiplier (one).
    Edge,
}

#[derive(Clone, Debug)]
struct Member {
    s: Complex64,
    v: DVector<Complex64>,
    role: Role,
    /// The root at the previous point of the continuation, for the linear predictor.
    before: Option<Complex64>,
}

/// The exponents of one point together with what is needed to continue them.
#[derive(Clone, Debug)]
pub struct Track {
    pub stability: Stability,
    /// Empty when the set is not admissible (the next point is then computed densely).
    members: Vec<Member>,
    /// Position on the branch (arc length) and of the previous point of the continuation.
    at: f64,
    before: Option<f64>,
}

impl Track {
    /// Whether the exponents can be continued from this point.
    pub fn continuable(&self) -> bool {
        !self.members.is_empty()
    }
}

/// `T·(a − b)` with its imaginary part wrapped to (−π, π]: zero for copies of one multiplier.
fn log_multiplier_distance(a: Complex64, b: Complex64, omega: f64) -> f64 {
    let t = 2.0 * PI / omega;
    let d = (a - b) * t;
    let im = d.im - 2.0 * PI * (d.im / (2.0 * PI)).round();
    d.re.hypot(im)
}

/// Separation of every member's multiplier from the others (conjugates of pairs included).
fn separations(members: &[Member], omega: f64) -> Vec<f64> {
    members
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let mut d = f64::INFINITY;
            for (j, q) in members.iter().enumerate() {
                if j != k {
                    d = d.min(log_multiplier_distance(m.s, q.s, omega));
                }
                if q.role == Role::Pair {
                    d = d.min(log_multiplier_distance(m.s, q.s.conj(), omega));
                }
            }
            d
        })
        .collect()
}

/// Whether the members stand for the dense selection (see the module documentation).
fn admissible(members: &[Member], omega: f64, st: &StabilitySettings) -> bool {
    let t = 2.0 * PI / omega;
    let roles_ok = members.iter().enumerate().all(|(k, m)| match m.role {
        // Inside the band-edge window the dense rule may count a pair as two real negative
        // multipliers (with a neighbouring copy): leave that window to it.
        Role::Pair => m.s.im > 0.0 && m.s.im < 0.5 * omega * (1.0 - 2.0 * st.edge_tol),
        Role::Real => m.s.im == 0.0,
        Role::Edge => {
            m.s.im > 0.0
                && (m.s.im - 0.5 * omega).abs() <= st.edge_tol * omega
                && members.iter().enumerate().any(|(j, q)| {
                    j != k && q.role == Role::Edge && ((q.s.re - m.s.re) * t).abs() > st.copy_tol
                })
        }
    });
    roles_ok && separations(members, omega).iter().all(|&d| d >= SEP_MIN)
}

/// The exponents of the selection, conjugates of pairs restored, in the order of [`hill`]
/// (by |Im s|, then by real part, largest first; upper member first).
fn exponents_of(members: &[Member]) -> Vec<Complex64> {
    let mut out = Vec::with_capacity(2 * members.len());
    for m in members {
        out.push(m.s);
        if m.role == Role::Pair {
            out.push(m.s.conj());
        }
    }
    sort_exponents(&mut out);
    out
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

/// Dense Hill computation ([`hill`]) at one point, prepared for continuation; `at` is the
/// point's position on the branch (arc length), used by the predictor of [`step`], and
/// `previous` the neighbouring point's exponents, if known, which give the predictor its
/// first slope.
pub fn start(
    s: &Structure,
    at: f64,
    omega: f64,
    dp: &DMatrix<f64>,
    st: &StabilitySettings,
    previous: Option<&Track>,
) -> Result<Track, StabilityError> {
    let stability = hill(s, omega, dp, st)?;
    let mut members = if stability.consistent {
        members_of(&stability, s, omega, dp, st).unwrap_or_default()
    } else {
        Vec::new()
    };
    let before = previous.map(|p| p.at);
    if let Some(p) = previous {
        // The previous root of each exponent: the nearest multiplier among the previous
        // exponents, taken on the copy nearest to the new root. Only the predictor uses it; a
        // wrong guess costs a rejected step, never a wrong result.
        for m in &mut members {
            m.before = p
                .stability
                .exponents
                .iter()
                .map(|&q| (log_multiplier_distance(m.s, q, omega), q))
                .min_by(|x, y| x.0.total_cmp(&y.0))
                .map(|(_, q)| {
                    let shift = ((m.s.im - q.im) / omega).round() * omega;
                    q + Complex64::new(0.0, shift)
                });
        }
    }
    Ok(Track {
        stability,
        members,
        at,
        before,
    })
}

/// The members for a dense selection, each root confirmed on `T(s)` and given its vector;
/// `None` when the set is not admissible.
fn members_of(
    stab: &Stability,
    s: &Structure,
    omega: f64,
    dp: &DMatrix<f64>,
    st: &StabilitySettings,
) -> Option<Vec<Member>> {
    let ex = &stab.exponents;
    let ch = Characteristic::new(s, omega, dp);
    let mut members = Vec::new();
    for &z in ex {
        let has_conj = ex
            .iter()
            .any(|&q| q != z && (q - z.conj()).norm() <= conj_tol(z));
        let role = if z.im.abs() <= conj_tol(z) {
            Role::Real
        } else if z.im < 0.0 {
            // Lower members of pairs are restored by conjugation; a lone lower member is not
            // a configuration the continuation handles.
            if has_conj {
                continue;
            }
            return None;
        } else if has_conj {
            Role::Pair
        } else {
            // An upper exponent selected without its conjugate: the band-edge rule counted it
            // once as a real negative multiplier (admissible checks its window and partner).
            Role::Edge
        };
        let z0 = if role == Role::Real {
            Complex64::new(z.re, 0.0)
        } else {
            z
        };
        let v0 = ch.start_vector(z0)?;
        let (root, v) = ch.refine(z0, &v0)?;
        // The root of T must be the eigenvalue the dense computation found.
        if (root - z0).norm() > 1e-7 * (1.0 + z0.norm()) {
            return None;
        }
        let root = if role == Role::Real {
            Complex64::new(root.re, 0.0)
        } else {
            root
        };
        members.push(Member {
            s: root,
            v,
            role,
            before: None,
        });
    }
    admissible(&members, omega, st).then_some(members)
}

/// Continue the exponents of `prev` to the solution `(Ω, ∂P/∂λ)` of the same branch; `None`
/// when the step is not accepted (see the module documentation).
pub fn step(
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
    let mut members = Vec::with_capacity(prev.members.len());
    for m in &prev.members {
        let mut guess = m.s + (m.s - m.before.unwrap_or(m.s)) * ratio;
        if m.role == Role::Real {
            guess.im = 0.0;
        }
        // The extrapolated guess, or the previous root if Newton fails from there.
        let (root, v) = ch
            .refine(guess, &m.v)
            .or_else(|| (ratio != 0.0).then(|| ch.refine(m.s, &m.v)).flatten())?;
        if m.role == Role::Real && root.im.abs() > 1e-9 * (1.0 + root.norm()) {
            return None;
        }
        let (root, v, before) = match m.role {
            Role::Real => (Complex64::new(root.re, 0.0), v, m.s),
            // A pair that crossed the real axis: its upper member is now the conjugate.
            Role::Pair if root.im < 0.0 => (root.conj(), v.map(|z| z.conj()), m.s.conj()),
            _ => (root, v, m.s),
        };
        members.push(Member {
            s: root,
            v,
            role: m.role,
            before: Some(before),
        });
    }
    // No test of how far each root moved: a root that converged to a neighbour's exponent
    // duplicates a multiplier, and one that converged to a copy leaves the strip, both of which
    // the admissibility test rejects. An admissible set has one distinct, separated member for
    // each of the 2n multipliers, each on its representative in the strip, which is what the
    // dense selection keeps.
    if !admissible(&members, omega, st) {
        return None;
    }
    let stability = Stability::new(s, exponents_of(&members), true, None);
    Some(Track {
        stability,
        members,
        at,
        before: Some(prev.at),
    })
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
