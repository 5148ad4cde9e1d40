//! Periodic solutions by harmonic balance (docs/model.md §3).
//!
//! Two forms of the elastic mesh force `kh(τ)·f(λ(τ))` share one interface, [`MeshForce`]:
//! the first-order describing-function form ([`df::DfMesh`], §3.1) and the multi-harmonic
//! alternating frequency–time form ([`aft::AftMesh`], §3.2). Everything else — the linear
//! structure, the condensation of the supports, continuation, stability, impact and output —
//! is written once on top of it.
//!
//! The unknowns of the fast path ([`Hbm`]) are the harmonics of λ alone: the six linear supports
//! are eliminated exactly, harmonic by harmonic ([`Structure::condensed`]). [`FullHbm`] keeps
//! every coordinate and is the reference for that condensation.

pub mod aft;
pub mod basis;
pub mod df;

use crate::continuation::Residual;
use crate::model::{Model, Structure, COORDINATES};
use nalgebra::DMatrix;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// The harmonic representation of the elastic mesh force `p_el = kh(τ)·f(λ(τ); b)`.
pub trait MeshForce {
    /// Number of harmonics H of the unknowns.
    fn harmonics(&self) -> usize;
    /// Harmonic coefficients `p` of `kh·f(λ)` for the λ coefficients `lam`, and optionally the
    /// Jacobian `∂p/∂lam` (a (2H+1)² matrix).
    fn eval(&mut self, lam: &[f64], p: &mut [f64], jac: Option<&mut DMatrix<f64>>);
    /// Minimum and maximum of λ over one period (docs/model.md §6).
    fn lambda_extremes(&mut self, lam: &[f64]) -> (f64, f64);
    /// The crease functions of the residual at `lam` (docs/model.md §4.5): smooth functions
    /// whose sign changes are the only places where the Jacobian jumps. Empty for a residual
    /// with a continuous Jacobian.
    fn creases(&mut self, _lam: &[f64], out: &mut Vec<f64>) {
        out.clear();
    }
}

/// Which harmonic-balance form to use (problem-file `sweep.method`, `sweep.harmonics`,
/// `sweep.samples`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Form {
    /// First-order describing functions (docs/model.md §3.1).
    Df,
    /// Alternating frequency–time with `harmonics` harmonics and `samples` time samples per
    /// period (docs/model.md §3.2).
    Aft { harmonics: usize, samples: usize },
}

impl Form {
    pub fn harmonics(&self) -> usize {
        match self {
            Form::Df => 1,
            Form::Aft { harmonics, .. } => *harmonics,
        }
    }

    pub fn name(&self) -> &'static str {
        match self {
            Form::Df => "df",
            Form::Aft { .. } => "aft",
        }
    }

    /// Default number of AFT samples for H harmonics (see the README's convergence table).
    pub fn default_samples(harmonics: usize) -> usize {
        (32 * harmonics).next_power_of_two().max(512)
    }

    /// The AFT form with H harmonics and the default number of samples.
    pub fn aft(harmonics: usize) -> Form {
        Form::Aft {
            harmonics,
            samples: Form::default_samples(harmonics),
        }
    }

    /// Range checks of the harmonics and samples, named as keys of `section`.
    pub fn validate(&self, section: &str) -> Result<(), crate::check::RangeError> {
        use crate::check::check_range as c;
        if let Form::Aft { harmonics, samples } = *self {
            c(
                &format!("{section}.harmonics"),
                harmonics as f64,
                |v| (1.0..=32.0).contains(&v),
                "1 <= harmonics <= 32",
            )?;
            let min = aft::min_samples(harmonics);
            c(
                &format!("{section}.samples"),
                samples as f64,
                |_| samples.is_power_of_two() && (min..=1 << 16).contains(&samples),
                &format!("a power of two >= {min} (and <= 65536) for {harmonics} harmonics"),
            )?;
        }
        Ok(())
    }
}

/// Samples per period of [`mesh_force_range`].
pub const FORCE_SAMPLES: usize = 512;

thread_local! {
    /// The grid of [`mesh_force_range`] (its sines and cosines computed once per thread, not
    /// per solution: they were most of a sweep command's time, one call per branch point) and
    /// the samples of λ, dλ/dθ and kh.
    static FORCE_GRID: std::cell::RefCell<(basis::UniformGrid, Vec<f64>)> =
        std::cell::RefCell::new((basis::UniformGrid::new(FORCE_SAMPLES), Vec::new()));
}

/// The extremes of the non-dimensional mesh force p(τ) = kh(τ)·f(λ; b) + 2ξh·λ' over a period of
/// the solution with λ harmonics `lam` at Ω (docs/model.md §2), from the series on
/// [`FORCE_SAMPLES`] samples. The dynamic factor of a solution is `p_max / fpm`; in newtons the
/// force is `k_m·b_c·p` (docs/model.md §11).
pub fn mesh_force_range(model: &Model, lam: &[f64], omega: f64) -> (f64, f64) {
    let kh = model.kh_coefficients();
    FORCE_GRID.with_borrow_mut(|(grid, buf)| {
        let n = grid.len();
        buf.resize(3 * n, 0.0);
        let (l, rest) = buf.split_at_mut(n);
        let (dl, k) = rest.split_at_mut(n);
        grid.values(lam, l);
        grid.derivatives(lam, dl);
        grid.values(&kh, k);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for ((&l, &dl), &k) in l.iter().zip(dl.iter()).zip(k.iter()) {
            let p = k * crate::model::backlash(l, model.b) + 2.0 * model.xi_h * (omega * dl);
            lo = lo.min(p);
            hi = hi.max(p);
        }
        (lo, hi)
    })
}

/// A mesh force of either form, chosen at run time.
#[derive(Clone, Debug)]
pub enum Mesh {
    Df(df::DfMesh),
    Aft(aft::AftMesh),
}

impl Mesh {
    pub fn new(model: &Model, form: &Form) -> Self {
        match *form {
            Form::Df => Mesh::Df(df::DfMesh::new(model)),
            Form::Aft { harmonics, samples } => {
                Mesh::Aft(aft::AftMesh::new(model, harmonics, samples))
            }
        }
    }
}

impl MeshForce for Mesh {
    fn harmonics(&self) -> usize {
        match self {
            Mesh::Df(m) => m.harmonics(),
            Mesh::Aft(m) => m.harmonics(),
        }
    }
    fn eval(&mut self, lam: &[f64], p: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        match self {
            Mesh::Df(m) => m.eval(lam, p, jac),
            Mesh::Aft(m) => m.eval(lam, p, jac),
        }
    }
    fn lambda_extremes(&mut self, lam: &[f64]) -> (f64, f64) {
        match self {
            Mesh::Df(m) => m.lambda_extremes(lam),
            Mesh::Aft(m) => m.lambda_extremes(lam),
        }
    }
    fn creases(&mut self, lam: &[f64], out: &mut Vec<f64>) {
        match self {
            Mesh::Df(m) => m.creases(lam, out),
            Mesh::Aft(m) => m.creases(lam, out),
        }
    }
}

/// Add complex number z acting on harmonic h (rows from `r0`, columns from `c0`) to `m`.
/// For h = 0 only the real part acts on the mean.
#[inline]
fn add_complex(m: &mut DMatrix<f64>, r0: usize, c0: usize, h: usize, z: Complex64) {
    if h == 0 {
        m[(r0, c0)] += z.re;
    } else {
        let b = basis::complex_block(z);
        let (r, c) = (r0 + 2 * h - 1, c0 + 2 * h - 1);
        m[(r, c)] += b[0][0];
        m[(r, c + 1)] += b[0][1];
        m[(r + 1, c)] += b[1][0];
        m[(r + 1, c + 1)] += b[1][1];
    }
}

/// The linear part `L(Ω)` of the full harmonic-balance equations of a [`Structure`] with `h`
/// harmonics: unknowns ordered `[λ, u_1, …]`, each a block of 2h+1 coefficients. The full
/// residual is `L·q + e·P(λ) − F` with `e = (mesh_weight, weight_1, …)`. Optionally also
/// `dL/dΩ`.
pub fn linear_operator(
    s: &Structure,
    omega: f64,
    h: usize,
    out: &mut DMatrix<f64>,
    mut dout: Option<&mut DMatrix<f64>>,
) {
    let n = basis::len(h);
    out.fill(0.0);
    if let Some(d) = dout.as_deref_mut() {
        d.fill(0.0);
    }
    for k in 0..=h {
        let (d, dd) = s.dynamic_stiffness(k as f64 * omega);
        add_complex(out, 0, 0, k, d.ll);
        for o in 0..s.oscillators.len() {
            let off = (o + 1) * n;
            add_complex(out, 0, off, k, d.lo[o]);
            add_complex(out, off, 0, k, d.ol[o]);
            add_complex(out, off, off, k, d.oo[o]);
        }
        if let Some(dm) = dout.as_deref_mut() {
            let kf = k as f64;
            add_complex(dm, 0, 0, k, dd.ll * kf);
            for o in 0..s.oscillators.len() {
                let off = (o + 1) * n;
                add_complex(dm, 0, off, k, dd.lo[o] * kf);
                add_complex(dm, off, 0, k, dd.ol[o] * kf);
                add_complex(dm, off, off, k, dd.oo[o] * kf);
            }
        }
    }
}

/// Weights of the mesh force in each equation of a [`Structure`], `(mesh_weight, weight_1, …)`.
pub fn mesh_weights(s: &Structure) -> Vec<f64> {
    std::iter::once(s.mesh_weight)
        .chain(s.oscillators.iter().map(|o| o.weight))
        .collect()
}

/// The full (uncondensed) Jacobian `L(Ω) + e·∂P/∂λ` of a [`Structure`], given `∂P/∂λ`.
/// This is the matrix J of Hill's method (docs/model.md §5).
pub fn full_jacobian(s: &Structure, omega: f64, dp: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = dp.nrows();
    let h = basis::harmonics_of(n);
    linear_operator(s, omega, h, out, None);
    for (d, w) in mesh_weights(s).into_iter().enumerate() {
        for i in 0..n {
            for j in 0..n {
                out[(d * n + i, j)] += w * dp[(i, j)];
            }
        }
    }
}

/// The condensed harmonic-balance system in λ alone (the fast path):
/// `R_h = A(hΩ)·Λ_h + B(hΩ)·P_h − F_h` for every harmonic h (docs/model.md §3.1, exact Schur
/// complement of the linear supports). Unknowns: the 2H+1 coefficients of λ; continuation
/// parameter: Ω.
#[derive(Clone, Debug)]
pub struct Hbm {
    model: Model,
    form: Form,
    structure: Structure,
    mesh: Mesh,
    h: usize,
    p: Vec<f64>,
    dp: DMatrix<f64>,
    /// The forcing's coefficients and their Ω-derivatives (buffers of [`Hbm::residual`]).
    f: Vec<f64>,
    df: Vec<f64>,
}

impl Hbm {
    pub fn new(model: &Model, form: &Form) -> Self {
        let mesh = Mesh::new(model, form);
        let h = mesh.harmonics();
        let n = basis::len(h);
        Hbm {
            model: model.clone(),
            form: *form,
            structure: model.structure_reduced(),
            mesh,
            h,
            p: vec![0.0; n],
            dp: DMatrix::zeros(n, n),
            f: vec![0.0; n],
            df: vec![0.0; n],
        }
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn form(&self) -> &Form {
        &self.form
    }

    /// The (reduced) structure the system is built on.
    pub fn structure(&self) -> &Structure {
        &self.structure
    }

    pub fn harmonics(&self) -> usize {
        self.h
    }

    /// Number of unknowns, 2H+1.
    pub fn len(&self) -> usize {
        basis::len(self.h)
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// Residual at (λ, Ω); optionally the Jacobian `[∂R/∂λ | ∂R/∂Ω]` (n × (n+1)).
    pub fn residual(
        &mut self,
        lam: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: Option<&mut DMatrix<f64>>,
    ) {
        let n = self.len();
        let want_jac = jac.is_some();
        self.mesh.eval(
            lam,
            &mut self.p,
            if want_jac { Some(&mut self.dp) } else { None },
        );
        self.model.forcing_into(omega, &mut self.f, &mut self.df);
        let (f, df) = (&self.f, &self.df);
        let mut jac = jac;
        if let Some(j) = jac.as_deref_mut() {
            j.fill(0.0);
        }
        for k in 0..=self.h {
            let (a, b, da, db) = self.structure.condensed(k as f64 * omega);
            let lk = basis::complex(lam, k);
            let pk = basis::complex(&self.p, k);
            let fk = basis::complex(f, k);
            basis::set_complex(r, k, a * lk + b * pk - fk);
            if let Some(j) = jac.as_deref_mut() {
                add_complex(j, 0, 0, k, a);
                // B acting on the rows of ∂P/∂λ belonging to harmonic k.
                let rows: &[usize] = if k == 0 { &[0] } else { &[2 * k - 1, 2 * k] };
                let blk = basis::complex_block(b);
                for col in 0..n {
                    if k == 0 {
                        j[(0, col)] += b.re * self.dp[(0, col)];
                    } else {
                        let (p0, p1) = (self.dp[(rows[0], col)], self.dp[(rows[1], col)]);
                        j[(rows[0], col)] += blk[0][0] * p0 + blk[0][1] * p1;
                        j[(rows[1], col)] += blk[1][0] * p0 + blk[1][1] * p1;
                    }
                }
                let kf = k as f64;
                let dfk = basis::complex(df, k);
                let dr = (da * lk + db * pk) * kf - dfk;
                if k == 0 {
                    j[(0, n)] = dr.re;
                } else {
                    j[(2 * k - 1, n)] = dr.re;
                    j[(2 * k, n)] = -dr.im;
                }
            }
        }
    }

    /// The solution with the teeth in permanent contact and constant stiffness,
    /// `f(λ) = λ − b`, `kh = 1`: the start of every branch.
    pub fn linear_guess(&self, omega: f64) -> Vec<f64> {
        let (f, _) = self.model.forcing(omega, self.h);
        let mut lam = vec![0.0; self.len()];
        for k in 0..=self.h {
            let (a, b, _, _) = self.structure.condensed(k as f64 * omega);
            let mut rhs = basis::complex(&f, k);
            if k == 0 {
                rhs += b * self.model.b;
            }
            basis::set_complex(&mut lam, k, rhs / (a + b));
        }
        lam
    }

    /// Harmonic coefficients of the elastic mesh force and ∂P/∂λ at λ (for Hill's method).
    pub fn mesh_force(&mut self, lam: &[f64]) -> (&[f64], &DMatrix<f64>) {
        self.mesh.eval(lam, &mut self.p, Some(&mut self.dp));
        (&self.p, &self.dp)
    }

    /// The linearisation Hill's method needs at λ (docs/model.md §5): the structure and the
    /// mesh-force Jacobian ∂P/∂λ.
    pub fn linearisation(&mut self, lam: &[f64]) -> (&Structure, &DMatrix<f64>) {
        self.mesh.eval(lam, &mut self.p, Some(&mut self.dp));
        (&self.structure, &self.dp)
    }

    /// λ min and max over a period.
    pub fn lambda_extremes(&mut self, lam: &[f64]) -> (f64, f64) {
        self.mesh.lambda_extremes(lam)
    }

    /// The crease functions of the residual at `lam` ([`MeshForce::creases`]).
    pub fn creases(&mut self, lam: &[f64], out: &mut Vec<f64>) {
        self.mesh.creases(lam, out)
    }

    /// Whether the residual has creases (the AFT form; the describing functions are smooth).
    pub fn has_creases(&self) -> bool {
        matches!(self.mesh, Mesh::Aft(_))
    }

    /// Harmonic coefficients of all seven coordinates (order of [`COORDINATES`]) recovered
    /// from λ through the physical supports.
    pub fn coordinates(&mut self, lam: &[f64], omega: f64) -> Vec<Vec<f64>> {
        let n = self.len();
        self.mesh.eval(lam, &mut self.p, None);
        let full = self.model.structure_full();
        let mut out = vec![vec![0.0; n]; COORDINATES.len()];
        for k in 0..=self.h {
            let u = full.oscillator_response(
                k as f64 * omega,
                basis::complex(lam, k),
                basis::complex(&self.p, k),
            );
            for (o, z) in u.into_iter().enumerate() {
                basis::set_complex(&mut out[o], k, z);
            }
        }
        out[6].copy_from_slice(lam);
        out
    }
}

impl Residual for Hbm {
    fn dim(&self) -> usize {
        self.len()
    }

    fn eval(&mut self, y: &[f64], r: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        let n = self.len();
        self.residual(&y[..n], y[n], r, jac);
    }

    fn creases(&mut self, x: &[f64], out: &mut Vec<f64>) {
        Hbm::creases(self, x, out)
    }

    fn has_creases(&self) -> bool {
        Hbm::has_creases(self)
    }
}

/// The full harmonic-balance system: every coordinate of a [`Structure`] is an unknown
/// (7·(2H+1) for the physical structure). The reference for the condensed [`Hbm`].
#[derive(Clone, Debug)]
pub struct FullHbm {
    model: Model,
    structure: Structure,
    mesh: Mesh,
    h: usize,
    lin: DMatrix<f64>,
    dlin: DMatrix<f64>,
    p: Vec<f64>,
    dp: DMatrix<f64>,
}

impl FullHbm {
    /// Full system on the physical structure (six supports).
    pub fn new(model: &Model, form: &Form) -> Self {
        let mesh = Mesh::new(model, form);
        let h = mesh.harmonics();
        let n = basis::len(h);
        let structure = model.structure_full();
        let m = structure.dofs() * n;
        FullHbm {
            model: model.clone(),
            structure,
            mesh,
            h,
            lin: DMatrix::zeros(m, m),
            dlin: DMatrix::zeros(m, m),
            p: vec![0.0; n],
            dp: DMatrix::zeros(n, n),
        }
    }

    /// Number of unknowns, 7·(2H+1).
    pub fn len(&self) -> usize {
        self.structure.dofs() * basis::len(self.h)
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// Unknown vector in this system's layout (`[λ, x1, y1, z1, x2, y2, z2]`) from the seven
    /// coordinate vectors in [`COORDINATES`] order.
    pub fn pack(&self, coords: &[Vec<f64>]) -> Vec<f64> {
        let mut q = coords[6].clone();
        for c in coords.iter().take(6) {
            q.extend_from_slice(c);
        }
        q
    }

    /// Residual `L(Ω)·q + e·P(λ) − F` and optionally `[∂R/∂q | ∂R/∂Ω]`.
    pub fn residual(
        &mut self,
        q: &[f64],
        omega: f64,
        r: &mut [f64],
        jac: Option<&mut DMatrix<f64>>,
    ) {
        let n = basis::len(self.h);
        let m = self.len();
        let want = jac.is_some();
        linear_operator(
            &self.structure,
            omega,
            self.h,
            &mut self.lin,
            if want { Some(&mut self.dlin) } else { None },
        );
        self.mesh.eval(
            &q[..n],
            &mut self.p,
            if want { Some(&mut self.dp) } else { None },
        );
        let (f, df) = self.model.forcing(omega, self.h);
        let w = mesh_weights(&self.structure);
        for i in 0..m {
            let mut s: f64 = (0..m).map(|j| self.lin[(i, j)] * q[j]).sum();
            s += w[i / n] * self.p[i % n];
            if i < n {
                s -= f[i];
            }
            r[i] = s;
        }
        if let Some(j) = jac {
            full_jacobian(&self.structure, omega, &self.dp, &mut self.lin);
            for a in 0..m {
                for b in 0..m {
                    j[(a, b)] = self.lin[(a, b)];
                }
                let mut d: f64 = (0..m).map(|b| self.dlin[(a, b)] * q[b]).sum();
                if a < n {
                    d -= df[a];
                }
                j[(a, m)] = d;
            }
        }
    }
}

impl Residual for FullHbm {
    fn dim(&self) -> usize {
        self.len()
    }

    fn eval(&mut self, y: &[f64], r: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        let m = self.len();
        self.residual(&y[..m], y[m], r, jac);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mesh force's extremes as the pointwise series give them (the formula restated
    /// sample by sample), to the bit, for a first-order and a 9-harmonic solution with
    /// contact loss and a stiffness harmonic; and in permanent contact with a constant λ the
    /// analytic extremes (1 ± α)(λ0 − b) of kh·(λ0 − b), reached at θ = 0 and π, grid points.
    #[test]
    fn mesh_force_range_is_the_sampled_formula() {
        let mut m = Model {
            stiffness_harmonics: vec![crate::model::Harmonic {
                amplitude: 0.05,
                phase_deg: 30.0,
            }],
            ..Model::default()
        };
        let pointwise = |m: &Model, lam: &[f64], omega: f64| {
            let kh = m.kh_coefficients();
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for i in 0..FORCE_SAMPLES {
                let t = 2.0 * std::f64::consts::PI * i as f64 / FORCE_SAMPLES as f64;
                let l = basis::evaluate(lam, t);
                let dl = omega * basis::evaluate_derivative(lam, t);
                let p =
                    basis::evaluate(&kh, t) * crate::model::backlash(l, m.b) + 2.0 * m.xi_h * dl;
                (lo, hi) = (lo.min(p), hi.max(p));
            }
            (lo, hi)
        };
        let df = [1.1, 0.9, -0.4];
        let h9: Vec<f64> = (0..basis::len(9))
            .map(|j| if j == 0 { 1.2 } else { 0.8 / (j * j) as f64 })
            .collect();
        for (lam, omega) in [(&df[..], 0.6), (&h9[..], 1.2), (&df[..], 1.7)] {
            let (a, b) = (mesh_force_range(&m, lam, omega), pointwise(&m, lam, omega));
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits())
            );
            assert!(a.0 < a.1 && a.1 > 0.0, "{a:?}");
        }
        m.stiffness_harmonics.clear();
        m.stiffness_phase_deg = 0.0;
        let (lo, hi) = mesh_force_range(&m, &[m.b + 0.5], 1.0);
        let d = 0.5;
        assert!((hi - (1.0 + m.alpha) * d).abs() < 1e-15, "{hi}");
        assert!((lo - (1.0 - m.alpha) * d).abs() < 1e-15, "{lo}");
    }
}
