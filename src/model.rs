//! The non-dimensional 7-DOF straight bevel gear model (docs/model.md §1–2).
//!
//! Coordinates, in the order used everywhere in gearopt:
//! `x1, y1, z1` (pinion support translations), `x2, y2, z2` (gear support translations) and
//! `lambda` (the dynamic transmission error λ along the line of action).
//!
//! The equations of motion are
//!
//! ```text
//! x_ji'' + 2ξ_ji·√k_ji·x_ji' + k_ji·x_ji = −s_j·a_i·μ_j·p(τ)
//! λ'' + (1 + μ1 + μ2)·p(τ) + Σ_i a_i·[(c_1i·x_1i' + k_1i·x_1i) − (c_2i·x_2i' + k_2i·x_2i)] = F(τ)
//! p(τ) = kh(τ)·f(λ; b) + 2ξh·λ'
//! ```
//!
//! They form a *star*: every support coordinate couples only to λ. [`Structure`] describes any
//! such star (the six physical supports, or the exactly reduced modal form with one coordinate per
//! group of identical supports), and is what the harmonic balance, stability and time-domain code
//! work on.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

/// Names of the seven coordinates, in gearopt's order (docs/model.md §1).
pub const COORDINATES: [&str; 7] = ["x1", "y1", "z1", "x2", "y2", "z2", "lambda"];

/// A higher harmonic `amplitude·cos(l·Ωτ + phase)` of the mesh stiffness or the static error
/// (docs/model.md §1, `α_l, φ_l` and `E_l, ψ_l`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Harmonic {
    /// Amplitude (`α_l` relative to km, or `e_l = E_l/bc`).
    pub amplitude: f64,
    /// Phase in degrees.
    pub phase_deg: f64,
}

/// All parameters of the non-dimensional model (docs/model.md §2).
///
/// Defaults are the seed paper's Table 1 plus the project's choices for the quantities the paper
/// does not state (μ1 = μ2 = 0.255, φ1 = 180°, ψ1 = 0°, δ1 = atan(20/30)); see docs/model.md §2.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Model {
    /// Backlash half-width b = bh/bc.
    pub b: f64,
    /// First-harmonic mesh stiffness variation α = α_1.
    pub alpha: f64,
    /// First-harmonic static transmission error fe = E_1/bc.
    pub fe: f64,
    /// Static load fpm.
    pub fpm: f64,
    /// Dynamic load amplitude fpv (forcing fpv·cos Ωτ).
    pub fpv: f64,
    /// Mesh damping ratio ξh.
    pub xi_h: f64,
    /// Mass ratio μ1 = me/m1 (pinion).
    pub mu1: f64,
    /// Mass ratio μ2 = me/m2 (gear).
    pub mu2: f64,
    /// Phase φ1 of the first mesh-stiffness harmonic, degrees.
    pub stiffness_phase_deg: f64,
    /// Phase ψ1 of the first static-error harmonic, degrees.
    pub error_phase_deg: f64,
    /// Normal pressure angle αn, degrees.
    pub pressure_angle_deg: f64,
    /// Pinion pitch-cone angle δ1, degrees.
    pub pitch_cone_angle_deg: f64,
    /// Support stiffness ratios k_ji: `[pinion, gear]`, each `[x, y, z]`.
    pub support_k: [[f64; 3]; 2],
    /// Support damping ratios ξ_ji: `[pinion, gear]`, each `[x, y, z]`.
    pub support_xi: [[f64; 3]; 2],
    /// Mesh-stiffness harmonics l = 2, 3, … (α_l, φ_l).
    pub stiffness_harmonics: Vec<Harmonic>,
    /// Static-error harmonics l = 2, 3, … (e_l, ψ_l).
    pub error_harmonics: Vec<Harmonic>,
}

impl Default for Model {
    fn default() -> Self {
        Model {
            b: 1.0,
            alpha: 0.2,
            fe: 0.2,
            fpm: 0.5,
            fpv: 0.0,
            xi_h: 0.05,
            mu1: 0.255,
            mu2: 0.255,
            stiffness_phase_deg: 180.0,
            error_phase_deg: 0.0,
            pressure_angle_deg: 20.0,
            pitch_cone_angle_deg: (20.0f64 / 30.0).atan().to_degrees(),
            support_k: [[1.0; 3]; 2],
            support_xi: [[0.01; 3]; 2],
            stiffness_harmonics: Vec::new(),
            error_harmonics: Vec::new(),
        }
    }
}

/// A scalar model parameter addressable by name (problem-file key `model.<name>`), used by
/// `--set`, parameter maps and design variables.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    B,
    Alpha,
    Fe,
    Fpm,
    Fpv,
    XiH,
    Mu1,
    Mu2,
    StiffnessPhaseDeg,
    ErrorPhaseDeg,
    PressureAngleDeg,
    PitchConeAngleDeg,
    /// All six support stiffnesses at once.
    SupportK,
    /// All six support damping ratios at once.
    SupportXi,
}

impl Param {
    /// Every scalar parameter, in documentation order.
    pub const ALL: [Param; 14] = [
        Param::B,
        Param::Alpha,
        Param::Fe,
        Param::Fpm,
        Param::Fpv,
        Param::XiH,
        Param::Mu1,
        Param::Mu2,
        Param::StiffnessPhaseDeg,
        Param::ErrorPhaseDeg,
        Param::PressureAngleDeg,
        Param::PitchConeAngleDeg,
        Param::SupportK,
        Param::SupportXi,
    ];

    /// The key's name inside `[model]`.
    pub fn name(self) -> &'static str {
        match self {
            Param::B => "b",
            Param::Alpha => "alpha",
            Param::Fe => "fe",
            Param::Fpm => "fpm",
            Param::Fpv => "fpv",
            Param::XiH => "xi_h",
            Param::Mu1 => "mu1",
            Param::Mu2 => "mu2",
            Param::StiffnessPhaseDeg => "stiffness_phase_deg",
            Param::ErrorPhaseDeg => "error_phase_deg",
            Param::PressureAngleDeg => "pressure_angle_deg",
            Param::PitchConeAngleDeg => "pitch_cone_angle_deg",
            Param::SupportK => "support_k",
            Param::SupportXi => "support_xi",
        }
    }

    /// Parse a parameter name (with or without the `model.` prefix).
    pub fn parse(s: &str) -> Option<Param> {
        let s = s.strip_prefix("model.").unwrap_or(s);
        Param::ALL.iter().copied().find(|p| p.name() == s)
    }

    /// Comma-separated list of all names, for error messages.
    pub fn all_names() -> String {
        Param::ALL
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

pub use crate::check::{check_range, RangeError};

impl Model {
    /// Direction cosines `[a1, a2, a3]` of the line of action (docs/model.md §1).
    pub fn direction_cosines(&self) -> [f64; 3] {
        let an = self.pressure_angle_deg.to_radians();
        let d1 = self.pitch_cone_angle_deg.to_radians();
        [an.sin() * d1.cos(), an.sin() * d1.sin(), an.cos()]
    }

    /// Value of a scalar parameter. For `support_k`/`support_xi` the pinion x value.
    pub fn get(&self, p: Param) -> f64 {
        match p {
            Param::B => self.b,
            Param::Alpha => self.alpha,
            Param::Fe => self.fe,
            Param::Fpm => self.fpm,
            Param::Fpv => self.fpv,
            Param::XiH => self.xi_h,
            Param::Mu1 => self.mu1,
            Param::Mu2 => self.mu2,
            Param::StiffnessPhaseDeg => self.stiffness_phase_deg,
            Param::ErrorPhaseDeg => self.error_phase_deg,
            Param::PressureAngleDeg => self.pressure_angle_deg,
            Param::PitchConeAngleDeg => self.pitch_cone_angle_deg,
            Param::SupportK => self.support_k[0][0],
            Param::SupportXi => self.support_xi[0][0],
        }
    }

    /// Set a scalar parameter (no validation; call [`Model::validate`]).
    pub fn set(&mut self, p: Param, v: f64) {
        match p {
            Param::B => self.b = v,
            Param::Alpha => self.alpha = v,
            Param::Fe => self.fe = v,
            Param::Fpm => self.fpm = v,
            Param::Fpv => self.fpv = v,
            Param::XiH => self.xi_h = v,
            Param::Mu1 => self.mu1 = v,
            Param::Mu2 => self.mu2 = v,
            Param::StiffnessPhaseDeg => self.stiffness_phase_deg = v,
            Param::ErrorPhaseDeg => self.error_phase_deg = v,
            Param::PressureAngleDeg => self.pressure_angle_deg = v,
            Param::PitchConeAngleDeg => self.pitch_cone_angle_deg = v,
            Param::SupportK => self.support_k = [[v; 3]; 2],
            Param::SupportXi => self.support_xi = [[v; 3]; 2],
        }
    }

    /// A copy with one parameter changed.
    pub fn with(&self, p: Param, v: f64) -> Model {
        let mut m = self.clone();
        m.set(p, v);
        m
    }

    /// Range checks of every parameter; the error names the problem-file key.
    pub fn validate(&self) -> Result<(), RangeError> {
        let n = self
            .stiffness_harmonics
            .len()
            .max(self.error_harmonics.len());
        if n > MAX_EXTRA_HARMONICS {
            let key = if self.stiffness_harmonics.len() == n {
                "model.stiffness_harmonics"
            } else {
                "model.error_harmonics"
            };
            return Err(RangeError::length(
                key,
                n,
                &format!(
                    "at most {MAX_EXTRA_HARMONICS} entries (orders 2 ..= {})",
                    MAX_EXTRA_HARMONICS + 1
                ),
            ));
        }
        bounded("model.b", self.b, |v| v > 0.0, "b > 0")?;
        bounded(
            "model.alpha",
            self.alpha,
            |v| v >= 0.0,
            "alpha >= 0 with kh(τ) > 0",
        )?;
        bounded(
            "model.fe",
            self.fe,
            |v| v >= 0.0,
            "fe >= 0 (use error_phase_deg for the sign)",
        )?;
        bounded("model.fpm", self.fpm, |v| v >= 0.0, "fpm >= 0")?;
        bounded("model.fpv", self.fpv, |v| v >= 0.0, "fpv >= 0")?;
        bounded("model.xi_h", self.xi_h, |v| v >= 0.0, "xi_h >= 0")?;
        bounded("model.mu1", self.mu1, |v| v >= 0.0, "mu1 >= 0")?;
        bounded("model.mu2", self.mu2, |v| v >= 0.0, "mu2 >= 0")?;
        bounded(
            "model.stiffness_phase_deg",
            self.stiffness_phase_deg,
            |_| true,
            "any finite angle",
        )?;
        bounded(
            "model.error_phase_deg",
            self.error_phase_deg,
            |_| true,
            "any finite angle",
        )?;
        bounded(
            "model.pressure_angle_deg",
            self.pressure_angle_deg,
            |v| v > 0.0 && v < 90.0,
            "0 < pressure_angle_deg < 90",
        )?;
        bounded(
            "model.pitch_cone_angle_deg",
            self.pitch_cone_angle_deg,
            |v| v > 0.0 && v < 90.0,
            "0 < pitch_cone_angle_deg < 90",
        )?;
        let dirs = ["x", "y", "z"];
        let gears = ["pinion", "gear"];
        for j in 0..2 {
            for i in 0..3 {
                bounded(
                    &format!("model.support_k ({} {})", gears[j], dirs[i]),
                    self.support_k[j][i],
                    |v| v > 0.0,
                    "support_k > 0",
                )?;
                bounded(
                    &format!("model.support_xi ({} {})", gears[j], dirs[i]),
                    self.support_xi[j][i],
                    |v| v >= 0.0,
                    "support_xi >= 0",
                )?;
            }
        }
        for (n, h) in self.stiffness_harmonics.iter().enumerate() {
            let key = format!("model.stiffness_harmonics[{n}] (order {})", n + 2);
            bounded(&key, h.amplitude, |v| v >= 0.0, "amplitude >= 0")?;
            bounded(&key, h.phase_deg, |_| true, "any finite phase")?;
        }
        for (n, h) in self.error_harmonics.iter().enumerate() {
            let key = format!("model.error_harmonics[{n}] (order {})", n + 2);
            bounded(&key, h.amplitude, |v| v >= 0.0, "amplitude >= 0")?;
            bounded(&key, h.phase_deg, |_| true, "any finite phase")?;
        }
        let kmin = self.kh_minimum();
        if kmin <= 0.0 {
            return Err(RangeError {
                key: "model.alpha".into(),
                value: self.alpha,
                allowed: "alpha (with stiffness_harmonics) such that kh(τ) > 0 for all τ; \
                          alpha + Σ α_l < 1 is sufficient"
                    .into(),
                reason: format!("the mesh stiffness kh(τ) reaches {kmin:.4} ≤ 0"),
            });
        }
        Ok(())
    }

    /// Real Fourier coefficients `[mean, c1, s1, c2, s2, …]` of kh(θ), θ = Ωτ (docs/model.md §2).
    pub fn kh_coefficients(&self) -> Vec<f64> {
        let mut c = vec![1.0];
        let mut push = |amp: f64, phase_deg: f64| {
            let ph = phase_deg.to_radians();
            c.push(amp * ph.cos());
            c.push(-amp * ph.sin());
        };
        push(self.alpha, self.stiffness_phase_deg);
        for h in &self.stiffness_harmonics {
            push(h.amplitude, h.phase_deg);
        }
        c
    }

    /// kh at phase θ = Ωτ.
    pub fn kh(&self, theta: f64) -> f64 {
        crate::hbm::basis::evaluate(&self.kh_coefficients(), theta)
    }

    /// Minimum of kh(θ) over a period (dense sampling refined by golden section).
    pub fn kh_minimum(&self) -> f64 {
        let coeffs = self.kh_coefficients();
        let n = 2048;
        let (mut best_t, mut best) = (0.0, f64::INFINITY);
        for k in 0..n {
            let t = 2.0 * PI * k as f64 / n as f64;
            let v = crate::hbm::basis::evaluate(&coeffs, t);
            if v < best {
                best = v;
                best_t = t;
            }
        }
        let h = 2.0 * PI / n as f64;
        let (mut a, mut c) = (best_t - h, best_t + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..60 {
            let x1 = c - g * (c - a);
            let x2 = a + g * (c - a);
            if crate::hbm::basis::evaluate(&coeffs, x1) < crate::hbm::basis::evaluate(&coeffs, x2) {
                c = x2;
            } else {
                a = x1;
            }
        }
        best.min(crate::hbm::basis::evaluate(&coeffs, 0.5 * (a + c)))
    }

    /// Real Fourier coefficients of the right-hand side F(τ) of the λ equation, truncated to
    /// `h` harmonics (docs/model.md §2): `fpm + fpv·cos Ωτ + Σ_l (lΩ)²·e_l·cos(lΩτ + ψ_l)`.
    /// Also returns dF/dΩ.
    pub fn forcing(&self, omega: f64, h: usize) -> (Vec<f64>, Vec<f64>) {
        let mut f = vec![0.0; 2 * h + 1];
        let mut df = vec![0.0; 2 * h + 1];
        self.forcing_into(omega, &mut f, &mut df);
        (f, df)
    }

    /// [`Model::forcing`] into the caller's buffers (of length 2h + 1, overwritten), for the
    /// residual evaluated at every corrector iteration.
    pub fn forcing_into(&self, omega: f64, f: &mut [f64], df: &mut [f64]) {
        assert!(
            f.len() % 2 == 1 && df.len() == f.len(),
            "forcing buffers of length 2h + 1 (got {} and {})",
            f.len(),
            df.len()
        );
        let h = (f.len() - 1) / 2;
        f.fill(0.0);
        df.fill(0.0);
        f[0] = self.fpm;
        let errs = std::iter::once(Harmonic {
            amplitude: self.fe,
            phase_deg: self.error_phase_deg,
        })
        .chain(self.error_harmonics.iter().copied());
        for (l0, e) in errs.enumerate() {
            let l = l0 + 1;
            if l > h {
                break;
            }
            let ph = e.phase_deg.to_radians();
            let lw = l as f64 * omega;
            let amp = lw * lw * e.amplitude;
            let damp = 2.0 * (l as f64) * lw * e.amplitude;
            f[2 * l - 1] += amp * ph.cos();
            f[2 * l] += -amp * ph.sin();
            df[2 * l - 1] += damp * ph.cos();
            df[2 * l] += -damp * ph.sin();
        }
        if h >= 1 {
            f[1] += self.fpv;
        }
    }

    /// Whether higher harmonics of stiffness or error are present (they need the AFT form).
    pub fn has_higher_harmonics(&self) -> bool {
        self.stiffness_harmonics.iter().any(|h| h.amplitude != 0.0)
            || self.error_harmonics.iter().any(|h| h.amplitude != 0.0)
    }

    /// The star structure with one oscillator per physical support coordinate (6 oscillators).
    pub fn structure_full(&self) -> Structure {
        let a = self.direction_cosines();
        let mu = [self.mu1, self.mu2];
        let sign = [1.0, -1.0];
        let mut oscillators = Vec::with_capacity(6);
        for j in 0..2 {
            for i in 0..3 {
                let k = self.support_k[j][i];
                oscillators.push(Oscillator {
                    k,
                    c: 2.0 * self.support_xi[j][i] * k.sqrt(),
                    weight: sign[j] * a[i] * mu[j],
                    coupling: sign[j] * a[i],
                });
            }
        }
        Structure::assemble(
            1.0 + self.mu1 + self.mu2,
            self.xi_h,
            oscillators,
            Vec::new(),
        )
    }

    /// The exactly reduced star: supports with identical (k, ξ) are combined into one modal
    /// coordinate `u_g = Σ s_j·a_i·x_ji` (weight `Σ a_i²·μ_j`, coupling 1); the remaining
    /// combinations of each group are unforced, uncoupled oscillators, kept in
    /// [`Structure::decoupled`] for the stability count. The λ response is identical to the full
    /// structure's.
    pub fn structure_reduced(&self) -> Structure {
        let full = self.structure_full();
        let a = self.direction_cosines();
        let mu = [self.mu1, self.mu2];
        let mut groups: Vec<(f64, f64, f64, usize)> = Vec::new(); // (k, c, weight, members)
        for j in 0..2 {
            for i in 0..3 {
                let o = &full.oscillators[3 * j + i];
                let w = a[i] * a[i] * mu[j];
                match groups.iter_mut().find(|g| g.0 == o.k && g.1 == o.c) {
                    Some(g) => {
                        g.2 += w;
                        g.3 += 1;
                    }
                    None => groups.push((o.k, o.c, w, 1)),
                }
            }
        }
        Structure::assemble(
            full.mesh_weight,
            self.xi_h,
            groups
                .iter()
                .map(|&(k, c, w, _)| Oscillator {
                    k,
                    c,
                    weight: w,
                    coupling: 1.0,
                })
                .collect(),
            groups
                .iter()
                .filter(|g| g.3 > 1)
                .map(|&(k, c, _, n)| (k, c, n - 1))
                .collect(),
        )
    }

    /// Compact description of the main parameters except `skip`, for plot titles.
    pub fn describe_except(&self, skip: Option<Param>) -> String {
        // Four significant digits are enough for a title.
        let g = |v: f64| {
            let s = format!("{v:.4}");
            let s = s.trim_end_matches('0').trim_end_matches('.');
            if s.is_empty() || s == "-" {
                "0".to_string()
            } else {
                s.to_string()
            }
        };
        let items = [
            (Param::B, format!("b={}", g(self.b))),
            (Param::Alpha, format!("α={}", g(self.alpha))),
            (Param::Fe, format!("fe={}", g(self.fe))),
            (Param::Fpm, format!("fpm={}", g(self.fpm))),
            (Param::Fpv, format!("fpv={}", g(self.fpv))),
            (Param::XiH, format!("ξh={}", g(self.xi_h))),
            (Param::Mu1, format!("μ1={}", g(self.mu1))),
            (Param::Mu2, format!("μ2={}", g(self.mu2))),
            (
                Param::StiffnessPhaseDeg,
                format!("φ1={}°", g(self.stiffness_phase_deg)),
            ),
            (
                Param::ErrorPhaseDeg,
                format!("ψ1={}°", g(self.error_phase_deg)),
            ),
        ];
        items
            .iter()
            .filter(|(p, _)| Some(*p) != skip)
            .map(|(_, s)| s.as_str())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// Short description of the fixed parameters, for titles and reports.
    pub fn describe(&self) -> String {
        // Exact values, in exponent form where plain decimals would run to hundreds of digits.
        let v = crate::check::shown;
        format!(
            "b={} α={} fe={} fpm={} fpv={} ξh={} μ1={} μ2={} φ1={}° ψ1={}°",
            v(self.b),
            v(self.alpha),
            v(self.fe),
            v(self.fpm),
            v(self.fpv),
            v(self.xi_h),
            v(self.mu1),
            v(self.mu2),
            v(self.stiffness_phase_deg),
            v(self.error_phase_deg)
        )
    }
}

/// A support oscillator of a [`Structure`]:
/// `u'' + c·u' + k·u + weight·p = 0`, entering the λ equation as `coupling·(c·u' + k·u)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oscillator {
    pub k: f64,
    pub c: f64,
    pub weight: f64,
    pub coupling: f64,
}

/// The linear part of the equations of motion as a star around λ (docs/model.md §2):
///
/// ```text
/// λ'' + mesh_weight·p + Σ_o coupling_o·(c_o·u_o' + k_o·u_o) = F(τ)
/// u_o'' + c_o·u_o' + k_o·u_o + weight_o·p = 0,      p = kh·f(λ) + 2ξh·λ'
/// ```
#[derive(Debug, PartialEq)]
pub struct Structure {
    /// Coefficient of p in the λ equation, 1 + μ1 + μ2.
    pub mesh_weight: f64,
    /// Mesh damping ratio ξh.
    pub xi_h: f64,
    pub oscillators: Vec<Oscillator>,
    /// Uncoupled, unforced oscillators `(k, c, multiplicity)` removed by the modal reduction
    /// ([`Structure::decoupled`]), fixed at construction together with their exponents.
    decoupled: Vec<(f64, f64, usize)>,
    /// Their exponents ([`Structure::decoupled_exponents`]).
    decoupled_exponents: Arc<[Complex64]>,
}

/// Blocks of the complex dynamic stiffness `D(iω)` of a [`Structure`] at one frequency ω, with the
/// mesh damping moved into the linear part (the elastic mesh force `kh·f` stays outside).
/// `q = Re(Q·e^{iωτ})`.
#[derive(Clone, Debug)]
pub struct DynamicStiffness {
    /// λ row, λ column: `−ω² + iω·2ξh·mesh_weight`.
    pub ll: Complex64,
    /// λ row, oscillator columns: `coupling·(k + iωc)`.
    pub lo: Vec<Complex64>,
    /// oscillator rows, λ column: `iω·2ξh·weight`.
    pub ol: Vec<Complex64>,
    /// oscillator diagonal: `k − ω² + iωc`.
    pub oo: Vec<Complex64>,
}

/// Largest magnitude of a nondimensional model value (docs/model.md §2): far beyond any gear
/// pair, and small enough that sums and squares of such values cannot overflow.
pub const MAX_MAGNITUDE: f64 = 1e6;

/// Most higher harmonics of kh or e a problem may give (orders 2 ..= 65, more than the AFT form
/// resolves with its H ≤ 32).
pub const MAX_EXTRA_HARMONICS: usize = 64;

/// [`check_range`], and |value| ≤ [`MAX_MAGNITUDE`].
fn bounded(
    key: &str,
    value: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<(), RangeError> {
    check_range(key, value, ok, allowed)?;
    if value.abs() > MAX_MAGNITUDE {
        return Err(RangeError {
            key: key.into(),
            value,
            allowed: format!("{allowed}, and |value| ≤ {MAX_MAGNITUDE:e}"),
            reason: "beyond any gear pair".into(),
        });
    }
    Ok(())
}

/// One oscillator's entries of [`DynamicStiffness`] (λ row, oscillator row, diagonal).
#[derive(Clone, Copy, Debug)]
struct OscillatorBlocks {
    lo: Complex64,
    ol: Complex64,
    oo: Complex64,
}

impl Clone for Structure {
    fn clone(&self) -> Structure {
        Structure {
            mesh_weight: self.mesh_weight,
            xi_h: self.xi_h,
            oscillators: self.oscillators.clone(),
            decoupled: self.decoupled.clone(),
            // Its own copy (see `decoupled_exponents`).
            decoupled_exponents: self.decoupled_exponents.iter().copied().collect(),
        }
    }
}

impl Structure {
    /// The structure with its uncoupled oscillators and their exponents
    /// ([`Structure::decoupled_exponents`]).
    fn assemble(
        mesh_weight: f64,
        xi_h: f64,
        oscillators: Vec<Oscillator>,
        decoupled: Vec<(f64, f64, usize)>,
    ) -> Structure {
        let mut exponents = Vec::with_capacity(decoupled.iter().map(|d| 2 * d.2).sum());
        for &(k, c, mult) in &decoupled {
            let disc = Complex64::new(c * c - 4.0 * k, 0.0).sqrt();
            for _ in 0..mult {
                exponents.push((-c + disc) * 0.5);
                exponents.push((-c - disc) * 0.5);
            }
        }
        Structure {
            mesh_weight,
            xi_h,
            oscillators,
            decoupled,
            decoupled_exponents: exponents.into(),
        }
    }

    /// Uncoupled, unforced oscillators `(k, c, multiplicity)` removed by the modal reduction
    /// (docs/model.md §2.7).
    pub fn decoupled(&self) -> &[(f64, f64, usize)] {
        &self.decoupled
    }

    /// The exponents of the [`decoupled`](Structure::decoupled) oscillators: the roots of
    /// `s² + c·s + k = 0` of each, as often as its multiplicity (docs/model.md §5.1). They depend
    /// on the structure alone and are shared by every point's
    /// [`Stability`](crate::stability::Stability); each copy of the structure has its own (a
    /// system copy per thread does not share a reference count with the others).
    pub fn decoupled_exponents(&self) -> &Arc<[Complex64]> {
        &self.decoupled_exponents
    }

    /// The undamped support resonance that a harmonic of Ω sits on (docs/model.md §3.1.3): the
    /// first `(h, √k)` with h ≤ `harmonics`, an oscillator with c = 0 and |(hΩ)² − k| ≤ `rel`·k.
    /// There the condensed supports are singular; a solve failure near it is explained by it.
    pub fn undamped_resonance(
        &self,
        omega: f64,
        harmonics: usize,
        rel: f64,
    ) -> Option<(usize, f64)> {
        (1..=harmonics).find_map(|h| {
            let w2 = (h as f64 * omega).powi(2);
            self.oscillators
                .iter()
                .find(|o| o.c == 0.0 && (w2 - o.k).abs() <= rel * o.k)
                .map(|o| (h, o.k.sqrt()))
        })
    }

    /// Number of degrees of freedom (λ plus the oscillators).
    pub fn dofs(&self) -> usize {
        1 + self.oscillators.len()
    }

    /// Dynamic stiffness blocks at ω, and their derivative with respect to ω: the blocks of
    /// `Z(σ)` at σ = iω (see [`Structure::dynamic_stiffness_at`]).
    pub fn dynamic_stiffness(&self, w: f64) -> (DynamicStiffness, DynamicStiffness) {
        let i = Complex64::i();
        let (d, mut dd) = self.dynamic_stiffness_at(Complex64::new(0.0, w));
        // d/dω = i·d/dσ.
        dd.ll *= i;
        for z in dd.lo.iter_mut().chain(&mut dd.ol).chain(&mut dd.oo) {
            *z *= i;
        }
        (d, dd)
    }

    /// Blocks of `Z(σ) = K + σ·C + σ²·M` for a complex σ (the response `q·e^{στ}`), and their
    /// derivative with respect to σ. At σ = iω this is the dynamic stiffness `D(iω)`; Hill's
    /// method (docs/model.md §5) evaluates it at σ = s + ikΩ.
    pub fn dynamic_stiffness_at(&self, sigma: Complex64) -> (DynamicStiffness, DynamicStiffness) {
        let n = self.oscillators.len();
        let mut d = DynamicStiffness {
            ll: self.ll_at(sigma).0,
            lo: Vec::with_capacity(n),
            ol: Vec::with_capacity(n),
            oo: Vec::with_capacity(n),
        };
        let mut dd = DynamicStiffness {
            ll: self.ll_at(sigma).1,
            lo: Vec::with_capacity(n),
            ol: Vec::with_capacity(n),
            oo: Vec::with_capacity(n),
        };
        for o in &self.oscillators {
            let (b, db) = self.oscillator_at(o, sigma);
            d.lo.push(b.lo);
            d.ol.push(b.ol);
            d.oo.push(b.oo);
            dd.lo.push(db.lo);
            dd.ol.push(db.ol);
            dd.oo.push(db.oo);
        }
        (d, dd)
    }

    /// The λ–λ block of `Z(σ)`, `σ² + σ·2ξh·mesh_weight`, and its σ-derivative.
    #[inline]
    fn ll_at(&self, sigma: Complex64) -> (Complex64, Complex64) {
        let ch = 2.0 * self.xi_h * self.mesh_weight;
        (sigma * sigma + sigma * ch, sigma * 2.0 + ch)
    }

    /// One oscillator's blocks of `Z(σ)` (see [`DynamicStiffness`]) and their σ-derivatives:
    /// the one place these entries are written, so that [`Structure::condensed_at`] can form
    /// them without allocating.
    #[inline]
    fn oscillator_at(
        &self,
        o: &Oscillator,
        sigma: Complex64,
    ) -> (OscillatorBlocks, OscillatorBlocks) {
        let ch = 2.0 * self.xi_h;
        let one = Complex64::new(1.0, 0.0);
        (
            OscillatorBlocks {
                lo: (sigma * o.c + o.k) * o.coupling,
                ol: sigma * (ch * o.weight),
                oo: sigma * sigma + sigma * o.c + o.k,
            },
            OscillatorBlocks {
                lo: one * (o.c * o.coupling),
                ol: one * (ch * o.weight),
                oo: sigma * 2.0 + o.c,
            },
        )
    }

    /// The supports condensed onto λ at frequency ω (exact Schur complement, docs/model.md §3.1):
    /// `A(ω)·Λ + B(ω)·P = F` with P the harmonic of the elastic mesh force kh·f.
    /// Returns `(A, B, dA/dω, dB/dω)`.
    pub fn condensed(&self, w: f64) -> (Complex64, Complex64, Complex64, Complex64) {
        let i = Complex64::i();
        let (a, b, da, db) = self.condensed_at(Complex64::new(0.0, w));
        (a, b, da * i, db * i)
    }

    /// The condensation of [`Structure::condensed`] for a complex σ (`Z(σ)` in place of
    /// `D(iω)`), with derivatives with respect to σ: `(a, b, da/dσ, db/dσ)`.
    pub fn condensed_at(&self, sigma: Complex64) -> (Complex64, Complex64, Complex64, Complex64) {
        // Per oscillator, without the blocks' vectors: this runs for every harmonic of every
        // residual and characteristic-matrix evaluation.
        let (mut a, mut da) = self.ll_at(sigma);
        let mut b = Complex64::new(self.mesh_weight, 0.0);
        let mut db = Complex64::new(0.0, 0.0);
        for o in &self.oscillators {
            let (d, dd) = self.oscillator_at(o, sigma);
            // The oscillator's share of both sums is g = lo/oo (times ol, or its weight), so
            // one quotient and its derivative g' = (lo' − g·oo')/oo serve all four.
            let inv = 1.0 / d.oo;
            let g = d.lo * inv;
            let dg = (dd.lo - g * dd.oo) * inv;
            a -= g * d.ol;
            da -= dg * d.ol + g * dd.ol;
            b -= g * o.weight;
            db -= dg * o.weight;
        }
        (a, b, da, db)
    }

    /// Oscillator harmonic `U_o` from the λ harmonic Λ and the elastic mesh-force harmonic P at ω.
    pub fn oscillator_response(&self, w: f64, lam: Complex64, p: Complex64) -> Vec<Complex64> {
        let (d, _) = self.dynamic_stiffness(w);
        self.oscillators
            .iter()
            .enumerate()
            .map(|(n, o)| -(d.ol[n] * lam + o.weight * p) / d.oo[n])
            .collect()
    }
}

/// The backlash function f(λ; b) (docs/model.md §1).
#[inline]
pub fn backlash(lam: f64, b: f64) -> f64 {
    if lam > b {
        lam - b
    } else if lam < -b {
        lam + b
    } else {
        0.0
    }
}

/// Derivative f'(λ; b) (1 in contact, 0 in the gap).
#[inline]
pub fn backlash_slope(lam: f64, b: f64) -> f64 {
    if lam.abs() > b {
        1.0
    } else {
        0.0
    }
}
