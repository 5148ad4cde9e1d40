//! The real truncated Fourier basis used by every harmonic-balance form (docs/model.md §3).
//!
//! A periodic signal with H harmonics is stored as `[q0, c1, s1, c2, s2, …, cH, sH]`,
//! `q(θ) = q0 + Σ_h (c_h·cos hθ + s_h·sin hθ)`, θ = Ωτ. Harmonic h ≥ 1 corresponds to the complex
//! amplitude `Q_h = c_h − i·s_h` (so `q = Re(Q_h·e^{ihθ})`).

use nalgebra::DMatrix;
use num_complex::Complex64;

/// Length of a coefficient vector with `h` harmonics.
#[inline]
pub fn len(h: usize) -> usize {
    2 * h + 1
}

/// Number of harmonics held in a coefficient vector of length `n`.
#[inline]
pub fn harmonics_of(n: usize) -> usize {
    (n - 1) / 2
}

/// Complex amplitude `c_h − i·s_h` of harmonic `h ≥ 1` (h = 0: the mean).
#[inline]
pub fn complex(v: &[f64], h: usize) -> Complex64 {
    if h == 0 {
        Complex64::new(v[0], 0.0)
    } else {
        Complex64::new(v[2 * h - 1], -v[2 * h])
    }
}

/// Store a complex amplitude into `(c_h, s_h)` (h = 0: the real part into the mean).
#[inline]
pub fn set_complex(v: &mut [f64], h: usize, z: Complex64) {
    if h == 0 {
        v[0] = z.re;
    } else {
        v[2 * h - 1] = z.re;
        v[2 * h] = -z.im;
    }
}

/// The real 2×2 block that multiplies `(c_h, s_h)` by the complex number z:
/// `[[Re z, Im z], [−Im z, Re z]]`.
#[inline]
pub fn complex_block(z: Complex64) -> [[f64; 2]; 2] {
    [[z.re, z.im], [-z.im, z.re]]
}

/// Evaluate the series at θ.
pub fn evaluate(v: &[f64], theta: f64) -> f64 {
    let mut s = v[0];
    for h in 1..=harmonics_of(v.len()) {
        let (sn, cs) = (h as f64 * theta).sin_cos();
        s += v[2 * h - 1] * cs + v[2 * h] * sn;
    }
    s
}

/// Derivative dq/dθ of the series at θ.
pub fn evaluate_derivative(v: &[f64], theta: f64) -> f64 {
    let mut s = 0.0;
    for h in 1..=harmonics_of(v.len()) {
        let hf = h as f64;
        let (sn, cs) = (hf * theta).sin_cos();
        s += hf * (-v[2 * h - 1] * sn + v[2 * h] * cs);
    }
    s
}

/// Series evaluated at every point of the uniform grid θ_i = 2πi/n (i < n) at once: the same
/// numbers as [`evaluate`] and [`evaluate_derivative`] at each θ_i (the same products summed in
/// the same order), with each sin hθ_i and cos hθ_i computed once and shared by every series
/// evaluated on the grid, instead of once per series and point (a period's samples of a
/// solution, docs/model.md §3).
#[derive(Clone, Debug, Default)]
pub struct UniformGrid {
    n: usize,
    /// Row h − 1 holds (sin hθ_i, cos hθ_i) for i < n; rows are added as series need them.
    trig: Vec<(f64, f64)>,
}

impl UniformGrid {
    /// The grid of `n` points over one period.
    pub fn new(n: usize) -> Self {
        UniformGrid {
            n,
            trig: Vec::new(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the grid has no points.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// θ_i.
    pub fn theta(&self, i: usize) -> f64 {
        2.0 * std::f64::consts::PI * i as f64 / self.n as f64
    }

    /// The rows of harmonics 1..=h, computed where missing.
    fn rows(&mut self, h: usize) -> &[(f64, f64)] {
        for k in self.trig.len() / self.n.max(1) + 1..=h {
            for i in 0..self.n {
                let theta = self.theta(i);
                self.trig.push((k as f64 * theta).sin_cos());
            }
        }
        &self.trig[..h * self.n]
    }

    /// `q(θ_i)` of the series `v` (at least its mean) into `out[i]`, i < n.
    pub fn values(&mut self, v: &[f64], out: &mut [f64]) {
        assert!(!v.is_empty(), "a series holds at least its mean");
        let (n, h) = (self.n, harmonics_of(v.len()));
        let trig = self.rows(h);
        let out = &mut out[..n];
        out.fill(v[0]);
        for k in 1..=h {
            let (c, s) = (v[2 * k - 1], v[2 * k]);
            for (o, &(sn, cs)) in out.iter_mut().zip(&trig[(k - 1) * n..k * n]) {
                *o += c * cs + s * sn;
            }
        }
    }

    /// `dq/dθ(θ_i)` of the series `v` (at least its mean) into `out[i]`, i < n.
    pub fn derivatives(&mut self, v: &[f64], out: &mut [f64]) {
        assert!(!v.is_empty(), "a series holds at least its mean");
        let (n, h) = (self.n, harmonics_of(v.len()));
        let trig = self.rows(h);
        let out = &mut out[..n];
        out.fill(0.0);
        for k in 1..=h {
            let (kf, c, s) = (k as f64, v[2 * k - 1], v[2 * k]);
            for (o, &(sn, cs)) in out.iter_mut().zip(&trig[(k - 1) * n..k * n]) {
                *o += kf * (-c * sn + s * cs);
            }
        }
    }
}

/// Amplitude `sqrt(c_h² + s_h²)` of harmonic h ≥ 1.
#[inline]
pub fn amplitude(v: &[f64], h: usize) -> f64 {
    v[2 * h - 1].hypot(v[2 * h])
}

/// The matrix of "multiply by the periodic function g, then truncate to `h` harmonics":
/// `proj_h(g·x) = P·x`. Exact for any number of harmonics of g (those above 2h do not reach the
/// kept harmonics). Used for kh·f in the describing-function form and for the Jacobian
/// `kh·f'(λ)` of the AFT form.
pub fn product_matrix(g: &[f64], h: usize, out: &mut DMatrix<f64>) {
    let n = len(h);
    debug_assert_eq!(out.nrows(), n);
    debug_assert_eq!(out.ncols(), n);
    let gh = harmonics_of(g.len());
    // Complex coefficients G_m of e^{imθ}, m = −2h..=2h (those are all the products reach),
    // tabulated once: this runs at every Jacobian evaluation.
    let span = 2 * h as i64;
    let table: Vec<Complex64> = (-span..=span)
        .map(|m| {
            let a = m.unsigned_abs() as usize;
            if a > gh {
                Complex64::new(0.0, 0.0)
            } else if a == 0 {
                Complex64::new(g[0], 0.0)
            } else {
                let z = Complex64::new(0.5 * g[2 * a - 1], -0.5 * g[2 * a]);
                if m > 0 {
                    z
                } else {
                    z.conj()
                }
            }
        })
        .collect();
    let gc = |m: i64| table[(m + span) as usize];
    // Column for each basis function of x: its complex coefficients X_{±k}.
    for col in 0..n {
        let (k, xk) = if col == 0 {
            (0i64, Complex64::new(1.0, 0.0))
        } else if col % 2 == 1 {
            (col.div_ceil(2) as i64, Complex64::new(0.5, 0.0))
        } else {
            ((col / 2) as i64, Complex64::new(0.0, -0.5))
        };
        for m in 0..=h as i64 {
            // Y_m = Σ_n G_{m−n} X_n over n = ±k.
            let y = if k == 0 {
                gc(m) * xk
            } else {
                gc(m - k) * xk + gc(m + k) * xk.conj()
            };
            if m == 0 {
                out[(0, col)] = y.re;
            } else {
                let mu = m as usize;
                out[(2 * mu - 1, col)] = 2.0 * y.re;
                out[(2 * mu, col)] = -2.0 * y.im;
            }
        }
    }
}

/// Apply the derivative operator d/dτ = Ω·d/dθ to a coefficient vector.
pub fn derivative(v: &[f64], omega: f64, out: &mut [f64]) {
    out[0] = 0.0;
    for h in 1..=harmonics_of(v.len()) {
        let w = h as f64 * omega;
        out[2 * h - 1] = w * v[2 * h];
        out[2 * h] = -w * v[2 * h - 1];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_matrix_matches_sampled_product() {
        let g = [0.7, 0.3, -0.2, 0.1, 0.05, -0.04, 0.02];
        let x = [0.4, -1.1, 0.6, 0.25, -0.3];
        let h = 2;
        let mut p = DMatrix::zeros(5, 5);
        product_matrix(&g, h, &mut p);
        let y = &p * nalgebra::DVector::from_row_slice(&x);
        // Project the sampled product numerically (exact for trigonometric polynomials).
        let n = 64;
        let mut proj = [0.0; 5];
        for k in 0..n {
            let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            let v = evaluate(&g, t) * evaluate(&x, t);
            proj[0] += v / n as f64;
            for hh in 1..=h {
                proj[2 * hh - 1] += 2.0 * v * (hh as f64 * t).cos() / n as f64;
                proj[2 * hh] += 2.0 * v * (hh as f64 * t).sin() / n as f64;
            }
        }
        for i in 0..5 {
            assert!(
                (y[i] - proj[i]).abs() < 1e-13,
                "{i}: {} vs {}",
                y[i],
                proj[i]
            );
        }
    }

    /// The grid's values and derivatives are the pointwise ones to the bit (the outputs that
    /// use them are unchanged), with series of different lengths extending its rows in a mixed
    /// order (longer, shorter, longer again); and both agree with the complex form
    /// Re Σ Q_h·e^{ihθ} (an independent sum).
    #[test]
    fn uniform_grid_gives_the_pointwise_series_to_the_bit() {
        let series = |h: usize, seed: f64| -> Vec<f64> {
            (0..len(h))
                .map(|j| (seed * (j as f64 + 1.0)).sin() / (1.0 + j as f64))
                .collect()
        };
        for n in [7, 512] {
            let mut grid = UniformGrid::new(n);
            let (mut val, mut der) = (vec![0.0; n], vec![0.0; n]);
            for (h, seed) in [(3, 0.7), (12, 1.3), (0, 2.1), (1, 0.2), (12, 3.3), (5, 1.9)] {
                let v = series(h, seed);
                grid.values(&v, &mut val);
                grid.derivatives(&v, &mut der);
                for i in 0..n {
                    let t = grid.theta(i);
                    assert_eq!(
                        val[i].to_bits(),
                        evaluate(&v, t).to_bits(),
                        "n {n} h {h} i {i}"
                    );
                    assert_eq!(
                        der[i].to_bits(),
                        evaluate_derivative(&v, t).to_bits(),
                        "n {n} h {h} i {i}"
                    );
                    let e = |k: usize| Complex64::from_polar(1.0, k as f64 * t);
                    let z: Complex64 = (1..=h).map(|k| complex(&v, k) * e(k)).sum();
                    let dz: Complex64 = (1..=h)
                        .map(|k| complex(&v, k) * e(k) * Complex64::new(0.0, k as f64))
                        .sum();
                    assert!((val[i] - (v[0] + z.re)).abs() < 1e-13, "n {n} h {h} i {i}");
                    assert!((der[i] - dz.re).abs() < 1e-12, "n {n} h {h} i {i}");
                }
            }
        }
    }

    /// An empty series is refused, not read as 2⁶³ harmonics.
    #[test]
    #[should_panic(expected = "at least its mean")]
    fn uniform_grid_refuses_an_empty_series() {
        UniformGrid::new(8).values(&[], &mut [0.0; 8]);
    }

    #[test]
    fn complex_block_multiplies() {
        let z = Complex64::new(0.3, -1.7);
        let v = [0.0, 0.8, -0.4];
        let q = complex(&v, 1) * z;
        let m = complex_block(z);
        let c = m[0][0] * v[1] + m[0][1] * v[2];
        let s = m[1][0] * v[1] + m[1][1] * v[2];
        assert!((c - q.re).abs() < 1e-15 && (s + q.im).abs() < 1e-15);
    }
}
