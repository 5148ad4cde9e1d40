//! Stability of periodic solutions by Hill's method (docs/model.md §5).
//!
//! For a perturbation `v·e^{sτ}` of the harmonic coefficients, d/dτ becomes ∇ + s, giving the
//! quadratic eigenproblem `(J + s·Δ1 + s²·Δ2)·v = 0` with J the full harmonic-balance Jacobian,
//! `Δ1 = 2M∇ + C` and `Δ2 = M` (= I here), solved as the standard eigenproblem of the companion
//! matrix `[[0, I], [−J, −Δ1]]`. It is posed on the exactly reduced [`Structure`]
//! ([`crate::model::Model::structure_reduced`]), so for isotropic supports the companion matrix
//! is 2·2·(2H+1) square instead of 2·7·(2H+1); the exponents of the uncoupled support
//! combinations are added analytically (roots of `s² + c·s + k`).
//!
//! # Exponent selection
//! The truncated problem has 2·n·(2H+1) eigenvalues, approximate copies `s + imΩ` of the 2n
//! Floquet exponents. gearopt keeps the 2n with the smallest |Im s|, **skipping every eigenvalue
//! that represents the same Floquet multiplier `exp(2πs/Ω)` as one already kept** (real parts
//! equal and imaginary parts differing by a non-zero multiple of Ω, within `copy_tol`). This one
//! rule handles
//! - the band-edge trap of docs/model.md §5: at a period doubling the critical exponent sits on
//!   |Im s| = Ω/2 where its copy `s − iΩ` is its own conjugate; the plain rule can keep both
//!   members of that conjugate pair (one multiplier, counted twice) and drop the unstable one;
//! - low Ω (Ω/2 below the natural frequencies with few harmonics), where several copies of the
//!   same exponent have smaller |Im s| than the other exponents.
//!
//! Known failure modes: when the truncation is too short for the response (strong impacts with
//! H = 1) copies are not accurate copies and the rule may keep two of one exponent; when two
//! genuinely different multipliers coincide within `copy_tol` (e.g. just before a period
//! doubling) one is replaced by a copy of the other, which leaves the stability verdict intact.
//! The selected set is checked for consistency (2n exponents, closed under conjugation modulo
//! iΩ); the check result is reported with every point, and time-domain Floquet multipliers are
//! the independent confirmation.

pub mod tracking;

use crate::hbm::{basis, full_jacobian};
use crate::linalg::eigenvalues;
use crate::model::Structure;
use nalgebra::DMatrix;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::f64::consts::PI;
use std::sync::Arc;

/// Buffers lent by this thread to one user at a time — taken at its start and given back at
/// its end, or handed on by one user to the next (a released track's roots, see
/// [`tracking::Track`]) — so that the per-point loops of a map (a few hundred thousand
/// continued steps) reuse them instead of allocating; a nested user finds none and makes its
/// own. A lent buffer is cleared or overwritten before it is read, so reuse cannot change a
/// result.
struct Spare<T: 'static>(&'static std::thread::LocalKey<std::cell::Cell<Option<T>>>);

impl<T: Default> Spare<T> {
    fn take(&self) -> T {
        self.0.with(|c| c.take()).unwrap_or_default()
    }
    fn give_back(&self, t: T) {
        self.0.with(|c| c.set(Some(t)));
    }
}

thread_local! {
    static EDGE_WORK: std::cell::Cell<Option<EdgeWork>> = const { std::cell::Cell::new(None) };
}
/// The band-edge pairs of [`real_multiplier_pairs`] and those it keeps.
type EdgeWork = (Vec<Complex64>, Vec<Complex64>);
const EDGES: Spare<EdgeWork> = Spare(&EDGE_WORK);

/// Settings of the exponent selection (problem-file section `[stability]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StabilitySettings {
    /// Two Hill eigenvalues are copies of one Floquet multiplier when
    /// `|T·(s − s') − 2πim| ≤ copy_tol` for some integer m ≠ 0 (T = 2π/Ω): a relative distance of
    /// the multipliers.
    pub copy_tol: f64,
    /// Band-edge window `||Im s| − Ω/2| ≤ edge_tol·Ω` in which conjugate pairs are examined as
    /// possible real negative multipliers (docs/model.md §5; see [`hill`]).
    pub edge_tol: f64,
    /// Harmonics of the Hill matrix, if fewer than the solution's (`None`: all). The Hill
    /// matrix of order H_s on the H-harmonic solution: the central exponents converge fast in
    /// H_s, and the cost falls as H_s³ (see the README for the measured agreement).
    pub hill_harmonics: Option<usize>,
    /// Continue the exponents from point to point along a branch by Newton's method on the
    /// condensed characteristic matrix ([`tracking`]), with the dense computation at anchors,
    /// wherever the continuation is not reliable, and as the check at the end of every run of
    /// continued points. Off: the dense computation at every point.
    pub track: bool,
    /// Branch points per run of continued exponents (a dense anchor starts each run).
    pub anchor_every: usize,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        StabilitySettings {
            copy_tol: 1e-3,
            edge_tol: 0.05,
            hill_harmonics: None,
            track: true,
            anchor_every: 192,
        }
    }
}

impl StabilitySettings {
    /// Range checks; errors name the problem-file keys of `[stability]`.
    pub fn validate(&self) -> Result<(), crate::check::RangeError> {
        use crate::check::check_range as c;
        c(
            "stability.copy_tol",
            self.copy_tol,
            |v| v > 0.0 && v < 0.5,
            "0 < copy_tol < 0.5",
        )?;
        c(
            "stability.edge_tol",
            self.edge_tol,
            |v| (0.0..0.25).contains(&v),
            "0 <= edge_tol < 0.25",
        )?;
        if let Some(h) = self.hill_harmonics {
            crate::check::check_count("stability.hill_harmonics", h, 1, 32)?;
        }
        crate::check::check_count("stability.anchor_every", self.anchor_every, 1, 1_000_000)
    }
}

/// How a periodic solution loses or gains stability (the critical Floquet multiplier).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Crossing {
    /// Real multiplier through +1 (fold or branch point).
    Fold,
    /// Real multiplier through −1 (period doubling).
    PeriodDoubling,
    /// Complex pair through the unit circle (Neimark–Sacker, torus).
    NeimarkSacker,
}

impl Crossing {
    pub fn name(self) -> &'static str {
        match self {
            Crossing::Fold => "branch_point",
            Crossing::PeriodDoubling => "period_doubling",
            Crossing::NeimarkSacker => "neimark_sacker",
        }
    }
}

/// Floquet exponents of one periodic solution.
#[derive(Clone, Debug, PartialEq)]
pub struct Stability {
    /// The selected exponents of the coupled (reduced) system, 2n of them.
    pub exponents: Vec<Complex64>,
    /// Exponents of the uncoupled support combinations (unforced; they do not affect λ), the
    /// structure's ([`Structure::decoupled_exponents`]), shared.
    pub decoupled: Arc<[Complex64]>,
    /// Largest real part among the coupled exponents.
    pub max_re: f64,
    /// The coupled exponent with the largest real part.
    pub critical: Complex64,
    /// All coupled exponents have negative real part.
    pub stable: bool,
    /// The selection passed its consistency check (count, conjugate closure modulo iΩ).
    pub consistent: bool,
    /// Number of eigenvalues skipped as copies of already selected multipliers (`None` when
    /// the exponents were continued from a neighbouring point, see [`tracking`]).
    pub skipped_copies: Option<usize>,
}

impl Stability {
    /// The placeholder of a point whose stability was not computed: no exponents, not stable.
    pub fn not_analysed() -> Stability {
        Stability {
            exponents: Vec::new(),
            decoupled: Arc::from([]),
            max_re: 0.0,
            critical: Complex64::new(0.0, 0.0),
            stable: false,
            consistent: true,
            skipped_copies: None,
        }
    }

    /// Floquet multipliers `exp(2π·s/Ω)` of the coupled exponents.
    pub fn multipliers(&self, omega: f64) -> Vec<Complex64> {
        let t = 2.0 * PI / omega;
        self.exponents.iter().map(|s| (s * t).exp()).collect()
    }

    /// Kind of the critical multiplier (for a point where stability changes).
    pub fn crossing(&self, omega: f64) -> Crossing {
        let t = 2.0 * PI / omega;
        // Angle of the multiplier, folded to [0, π].
        let ang = (self.critical.im * t).rem_euclid(2.0 * PI);
        let ang = if ang > PI { 2.0 * PI - ang } else { ang };
        if ang < 0.05 {
            Crossing::Fold
        } else if ang > PI - 0.05 {
            Crossing::PeriodDoubling
        } else {
            Crossing::NeimarkSacker
        }
    }
}

/// Why the eigenvalue computation failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("Hill eigenvalue computation did not converge at Ω = {omega} (size {size})")]
pub struct StabilityError {
    pub omega: f64,
    pub size: usize,
}

/// Same Floquet multiplier: `|T·Δs − 2πim| ≤ tol` for an integer m ≠ 0.
fn same_multiplier(a: Complex64, b: Complex64, omega: f64, tol: f64) -> bool {
    let d = a - b;
    let t = 2.0 * PI / omega;
    let m = (d.im / omega).round();
    if m == 0.0 {
        return false;
    }
    let re = d.re * t;
    let im = d.im * t - 2.0 * PI * m;
    re * re + im * im <= tol * tol
}

/// Tolerance for recognising exact conjugates (the QR returns them to rounding).
fn conj_tol(z: Complex64) -> f64 {
    1e-9 * (1.0 + z.norm())
}

/// `|d| ≤ conj_tol(z)`, the magnitudes computed only where the components leave it open
/// (the selection tests all pairs at every point): `|d| ≥ max(|Re d|, |Im d|)` and
/// `conj_tol(z) ≤ 1e-9·(1 + |Re z| + |Im z|)`, here with a factor 2 against rounding, so the
/// answer is the direct test's.
fn within_conj_tol(d: Complex64, z: Complex64) -> bool {
    let bound = 2e-9 * (1.0 + z.re.abs() + z.im.abs());
    if d.re.abs() > bound || d.im.abs() > bound {
        return false;
    }
    d.norm() <= conj_tol(z)
}

/// Upper members of the conjugate pairs near the band edge |Im s| = Ω/2 that stand for real
/// negative multipliers. Such multipliers come in pairs (the monodromy determinant is positive),
/// and truncation moves their exponents off the edge, so two edge pairs with different real
/// parts are two real multipliers, each counted once. An edge pair whose mirror partner has the
/// same real part is a genuine complex pair with its copy, and a lone edge pair is a genuine
/// complex pair whose copy the truncation lacks: both count twice.
fn real_multiplier_pairs<'a>(
    eig: &[Complex64],
    omega: f64,
    st: &StabilitySettings,
    (edge, out): &'a mut EdgeWork,
) -> &'a [Complex64] {
    let t = 2.0 * PI / omega;
    edge.clear();
    edge.extend(eig.iter().copied().filter(|z| {
        z.im > 0.0
            && (z.im - 0.5 * omega).abs() <= st.edge_tol * omega
            && eig.iter().any(|&w| within_conj_tol(w - z.conj(), *z))
    }));
    out.clear();
    for (i, &p) in edge.iter().enumerate() {
        let partner = edge
            .iter()
            .enumerate()
            .any(|(j, &q)| j != i && ((p.re - q.re) * t).abs() > st.copy_tol);
        if partner {
            out.push(p);
        }
    }
    out
}

/// The part of ∂P/∂λ that enters Hill's matrix: all of it, or its leading block of
/// 2·H_s + 1 harmonics when `hill_harmonics` = H_s is below the solution's H.
pub fn hill_block<'a>(dp: &'a DMatrix<f64>, settings: &StabilitySettings) -> Cow<'a, DMatrix<f64>> {
    match settings.hill_harmonics {
        Some(hs) if basis::len(hs) < dp.nrows() => {
            let n = basis::len(hs);
            Cow::Owned(dp.view((0, 0), (n, n)).into_owned())
        }
        _ => Cow::Borrowed(dp),
    }
}

/// Floquet exponents by Hill's method at Ω, for the structure `s` and the mesh-force Jacobian
/// `dp = ∂P/∂λ` of the harmonic-balance form.
pub fn hill(
    s: &Structure,
    omega: f64,
    dp: &DMatrix<f64>,
    settings: &StabilitySettings,
) -> Result<Stability, StabilityError> {
    let mut eig = hill_eigenvalues(s, omega, dp)?;
    let sel = select(&mut eig, omega, 2 * s.dofs(), settings);
    Ok(Stability::new(
        s,
        sel.exponents,
        sel.consistent,
        Some(sel.skipped),
    ))
}

/// All eigenvalues of Hill's companion matrix (docs/model.md §5), in no particular order; closed
/// under conjugation.
pub(crate) fn hill_eigenvalues(
    s: &Structure,
    omega: f64,
    dp: &DMatrix<f64>,
) -> Result<Vec<Complex64>, StabilityError> {
    let nh = dp.nrows();
    let h = basis::harmonics_of(nh);
    let dofs = s.dofs();
    let n = dofs * nh;
    let mut j = DMatrix::zeros(n, n);
    full_jacobian(s, omega, dp, &mut j);
    // Damping matrix C = Im D(ω=1) (D = K − ω²M + iωC), placed on every harmonic, plus 2∇.
    let (d1, _) = s.dynamic_stiffness(1.0);
    let mut c = DMatrix::zeros(dofs, dofs);
    c[(0, 0)] = d1.ll.im;
    for o in 0..s.oscillators.len() {
        c[(0, o + 1)] = d1.lo[o].im;
        c[(o + 1, 0)] = d1.ol[o].im;
        c[(o + 1, o + 1)] = d1.oo[o].im;
    }
    // Companion matrix, row-major, 2n × 2n.
    let m = 2 * n;
    let mut a = vec![0.0; m * m];
    for i in 0..n {
        a[i * m + n + i] = 1.0;
    }
    for r in 0..n {
        for col in 0..n {
            a[(n + r) * m + col] = -j[(r, col)];
        }
    }
    for p in 0..dofs {
        for q in 0..dofs {
            if c[(p, q)] != 0.0 {
                for k in 0..nh {
                    a[(n + p * nh + k) * m + n + q * nh + k] -= c[(p, q)];
                }
            }
        }
        for k in 1..=h {
            let w = 2.0 * k as f64 * omega;
            let (ic, is) = (n + p * nh + 2 * k - 1, n + p * nh + 2 * k);
            // −2∇: ∇ maps (c, s) → (hΩ·s, −hΩ·c).
            a[ic * m + is] -= w;
            a[is * m + ic] += w;
        }
    }
    eigenvalues(&mut a, m).map_err(|_| StabilityError { omega, size: m })
}

/// The outcome of the selection rule (module documentation).
pub(crate) struct Selection {
    /// The selected exponents, in the reporting order.
    pub exponents: Vec<Complex64>,
    pub consistent: bool,
    /// Eigenvalues skipped as copies.
    pub skipped: usize,
    /// The largest |Im s| among the eigenvalues the rule examined (infinite when fewer than
    /// `want` exponents were found): the rule's result depends on no eigenvalue beyond it,
    /// except through the band-edge window.
    pub reach: f64,
}

/// The exponent selection of the module documentation, applied to all eigenvalues `eig`
/// (reordered by |Im s|, then by real part, largest first); `want` = 2n exponents. The one
/// place of the rule: the dense computation and the continued exponents
/// ([`tracking`]) both use it.
pub(crate) fn select(
    eig: &mut [Complex64],
    omega: f64,
    want: usize,
    settings: &StabilitySettings,
) -> Selection {
    eig.sort_by(|x, y| {
        x.im.abs()
            .total_cmp(&y.im.abs())
            .then(y.re.total_cmp(&x.re))
    });
    // The band-edge bookkeeping in this thread's spare buffers.
    let mut work = EDGES.take();
    let real_type = real_multiplier_pairs(eig, omega, settings, &mut work);
    let mut selected: Vec<Complex64> = Vec::with_capacity(want);
    let mut skipped = 0;
    let mut reach = f64::INFINITY;
    for &z in eig.iter() {
        if selected.len() == want {
            break;
        }
        reach = z.im.abs();
        // The lower member of a band-edge pair that stands for one real negative multiplier.
        let edge_twin = z.im < 0.0 && real_type.iter().any(|&q| within_conj_tol(q - z.conj(), z));
        if edge_twin
            || selected
                .iter()
                .any(|&q| same_multiplier(z, q, omega, settings.copy_tol))
        {
            skipped += 1;
            continue;
        }
        selected.push(z);
    }
    // Consistency: 2n exponents, closed under conjugation modulo iΩ (a real-multiplier band-edge
    // exponent is its own conjugate as a multiplier).
    let consistent = selected.len() == want
        && selected.iter().all(|&z| {
            let zc = z.conj();
            real_type.iter().any(|&q| within_conj_tol(q - z, z))
                || selected.iter().any(|&q| {
                    within_conj_tol(q - zc, z) || same_multiplier(q, zc, omega, settings.copy_tol)
                })
        });
    if selected.len() < want {
        reach = f64::INFINITY;
    }
    EDGES.give_back(work);
    tracking::sort_exponents(&mut selected);
    Selection {
        exponents: selected,
        consistent,
        skipped,
        reach,
    }
}

impl Stability {
    /// The stability of a selected set of coupled exponents, with the exponents of the
    /// uncoupled support combinations added analytically.
    fn new(
        s: &Structure,
        exponents: Vec<Complex64>,
        consistent: bool,
        skipped_copies: Option<usize>,
    ) -> Self {
        let decoupled = Arc::clone(s.decoupled_exponents());
        let critical = exponents
            .iter()
            .copied()
            .max_by(|x, y| x.re.total_cmp(&y.re))
            .unwrap_or(Complex64::new(f64::NAN, 0.0));
        let max_re = critical.re;
        Stability {
            exponents,
            decoupled,
            max_re,
            critical,
            stable: max_re < 0.0,
            consistent,
            skipped_copies,
        }
    }
}
