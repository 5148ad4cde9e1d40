//! Multi-harmonic mesh force by alternating frequency–time (docs/model.md §3.2).
//!
//! λ(θ) is rebuilt on N samples per period, `kh(θ)·f(λ(θ))` is formed exactly in the time
//! domain (every harmonic of kh enters) and transformed back with a real FFT. The Jacobian is the
//! product operator of `g(θ) = kh(θ)·f'(λ(θ))`, whose harmonics come from the same FFT.

use super::basis;
use super::MeshForce;
use crate::model::{backlash, backlash_slope, Model};
use nalgebra::DMatrix;
use num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::f64::consts::PI;
use std::sync::Arc;

/// AFT mesh force with H harmonics and N samples.
#[derive(Clone)]
pub struct AftMesh {
    h: usize,
    n: usize,
    b: f64,
    kh: Vec<f64>,
    forward: Arc<dyn RealToComplex<f64>>,
    inverse: Arc<dyn ComplexToReal<f64>>,
    spectrum: Vec<Complex64>,
    lam_t: Vec<f64>,
    work_t: Vec<f64>,
    scratch_f: Vec<Complex64>,
    scratch_i: Vec<Complex64>,
    g: Vec<f64>,
}

impl std::fmt::Debug for AftMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AftMesh")
            .field("harmonics", &self.h)
            .field("samples", &self.n)
            .field("b", &self.b)
            .finish()
    }
}

/// Smallest admissible sample count for H harmonics: the Jacobian needs the harmonics of
/// `kh·f'` up to 2H, so N ≥ 4H + 2; gearopt also demands a power of two and N ≥ 16.
pub fn min_samples(h: usize) -> usize {
    (4 * h + 2).next_power_of_two().max(16)
}

impl AftMesh {
    /// # Panics
    /// If `samples` is not a power of two ≥ [`min_samples`] (the problem-file layer validates).
    pub fn new(model: &Model, harmonics: usize, samples: usize) -> Self {
        assert!(samples.is_power_of_two() && samples >= min_samples(harmonics));
        let mut planner = RealFftPlanner::<f64>::new();
        let forward = planner.plan_fft_forward(samples);
        let inverse = planner.plan_fft_inverse(samples);
        let coeffs = model.kh_coefficients();
        let kh = (0..samples)
            .map(|k| basis::evaluate(&coeffs, 2.0 * PI * k as f64 / samples as f64))
            .collect();
        let scratch_f = forward.make_scratch_vec();
        let scratch_i = inverse.make_scratch_vec();
        AftMesh {
            h: harmonics,
            n: samples,
            b: model.b,
            kh,
            spectrum: forward.make_output_vec(),
            lam_t: vec![0.0; samples],
            work_t: vec![0.0; samples],
            forward,
            inverse,
            scratch_f,
            scratch_i,
            g: vec![0.0; basis::len(2 * harmonics)],
        }
    }

    pub fn samples(&self) -> usize {
        self.n
    }

    /// λ on the N sample points θ_k = 2πk/N.
    fn synthesize(&mut self, lam: &[f64]) {
        let n = self.n as f64;
        self.spectrum.fill(Complex64::new(0.0, 0.0));
        self.spectrum[0] = Complex64::new(lam[0] * n, 0.0);
        for k in 1..=self.h {
            self.spectrum[k] = Complex64::new(0.5 * n * lam[2 * k - 1], -0.5 * n * lam[2 * k]);
        }
        // The inverse transform is unnormalised: x_j = Σ_k X_k e^{2πijk/N}.
        self.inverse
            .process_with_scratch(&mut self.spectrum, &mut self.lam_t, &mut self.scratch_i)
            .expect("spectrum of a real series has real end bins");
        for v in self.lam_t.iter_mut() {
            *v /= n;
        }
    }

    /// Real Fourier coefficients (up to `out`'s harmonics) of the samples in `work_t`.
    fn analyse(&mut self, out_h: usize, which_g: bool, p: &mut [f64]) {
        let n = self.n as f64;
        self.forward
            .process_with_scratch(&mut self.work_t, &mut self.spectrum, &mut self.scratch_f)
            .expect("buffer sizes fixed at construction");
        let out: &mut [f64] = if which_g { &mut self.g } else { p };
        out[0] = self.spectrum[0].re / n;
        for k in 1..=out_h {
            out[2 * k - 1] = 2.0 * self.spectrum[k].re / n;
            out[2 * k] = -2.0 * self.spectrum[k].im / n;
        }
    }
}

impl MeshForce for AftMesh {
    fn harmonics(&self) -> usize {
        self.h
    }

    fn eval(&mut self, lam: &[f64], p: &mut [f64], jac: Option<&mut DMatrix<f64>>) {
        self.synthesize(lam);
        for k in 0..self.n {
            self.work_t[k] = self.kh[k] * backlash(self.lam_t[k], self.b);
        }
        self.analyse(self.h, false, p);
        if let Some(j) = jac {
            for k in 0..self.n {
                self.work_t[k] = self.kh[k] * backlash_slope(self.lam_t[k], self.b);
            }
            self.analyse(2 * self.h, true, &mut []);
            basis::product_matrix(&self.g, self.h, j);
        }
    }

    fn lambda_extremes(&mut self, lam: &[f64]) -> (f64, f64) {
        self.synthesize(lam);
        let (mut imin, mut imax) = (0, 0);
        for k in 1..self.n {
            if self.lam_t[k] < self.lam_t[imin] {
                imin = k;
            }
            if self.lam_t[k] > self.lam_t[imax] {
                imax = k;
            }
        }
        let dt = 2.0 * PI / self.n as f64;
        let lo = refine_extremum(lam, imin as f64 * dt, dt, -1.0);
        let hi = refine_extremum(lam, imax as f64 * dt, dt, 1.0);
        (lo.min(self.lam_t[imin]), hi.max(self.lam_t[imax]))
    }

    /// |λ(θ_k)| − b at every sample: the contact slope f′ of a sample, and with it the
    /// Jacobian, changes where one of these changes sign.
    fn creases(&mut self, lam: &[f64], out: &mut Vec<f64>) {
        self.synthesize(lam);
        out.clear();
        out.extend(self.lam_t.iter().map(|l| l.abs() - self.b));
    }
}

/// Newton on dλ/dθ = 0 from the best sample, kept inside ±one sample spacing; returns the
/// extreme value of the trigonometric polynomial (`sign` +1 for a maximum, −1 for a minimum).
pub fn refine_extremum(v: &[f64], theta0: f64, dt: f64, sign: f64) -> f64 {
    let mut t = theta0;
    for _ in 0..8 {
        let (d1, d2) = derivatives(v, t);
        if d2 * sign >= 0.0 {
            break; // not locally concave towards the extremum: keep the sample
        }
        let step = d1 / d2;
        let tn = (t - step).clamp(theta0 - dt, theta0 + dt);
        if (tn - t).abs() < 1e-14 {
            t = tn;
            break;
        }
        t = tn;
    }
    basis::evaluate(v, t)
}

fn derivatives(v: &[f64], t: f64) -> (f64, f64) {
    let (mut d1, mut d2) = (0.0, 0.0);
    for k in 1..=basis::harmonics_of(v.len()) {
        let kf = k as f64;
        let (s, c) = (kf * t).sin_cos();
        d1 += kf * (-v[2 * k - 1] * s + v[2 * k] * c);
        d2 += -kf * kf * (v[2 * k - 1] * c + v[2 * k] * s);
    }
    (d1, d2)
}
