//! The scales that translate the non-dimensional model back to physical units
//! (docs/model.md §11).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How a backlash value is measured (docs/model.md §11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BacklashMeasure {
    /// Normal backlash: the shortest distance between the non-working flanks, normal to the
    /// tooth surfaces. For straight teeth this is the gap along the line of action.
    Normal,
    /// Circumferential (transverse) backlash: the arc on the pitch circle through which one
    /// member turns with the other held fixed. For straight teeth `j_n = j_t·cos αn`.
    Circumferential,
}

impl BacklashMeasure {
    /// Parse the problem-file value (`"normal"` or `"circumferential"`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "normal" => Some(BacklashMeasure::Normal),
            "circumferential" => Some(BacklashMeasure::Circumferential),
            _ => None,
        }
    }

    /// The problem-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            BacklashMeasure::Normal => "normal",
            BacklashMeasure::Circumferential => "circumferential",
        }
    }

    /// The factor that turns a backlash of this measure into normal backlash at the same cone
    /// distance: 1, or cos αn for circumferential backlash (straight teeth).
    pub(crate) fn normal_factor(self, pressure_angle_deg: f64) -> f64 {
        match self {
            BacklashMeasure::Normal => 1.0,
            BacklashMeasure::Circumferential => pressure_angle_deg.to_radians().cos(),
        }
    }
}

/// Where along the face a backlash value is measured (docs/model.md §11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BacklashAt {
    /// At the outer cone distance R_e (the heel; the usual bevel-gear convention).
    Outer,
    /// At the mean cone distance R_m (the model's reference point).
    Mean,
}

impl BacklashAt {
    /// Parse the problem-file value (`"outer"` or `"mean"`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "outer" => Some(BacklashAt::Outer),
            "mean" => Some(BacklashAt::Mean),
            _ => None,
        }
    }

    /// The problem-file spelling.
    pub fn name(self) -> &'static str {
        match self {
            BacklashAt::Outer => "outer",
            BacklashAt::Mean => "mean",
        }
    }

    /// The factor that moves a backlash measured here to the mean cone distance: R_m/R_e from
    /// the outer cone (backlash scales with the cone distance), 1 at the mean.
    pub(crate) fn mean_factor(self, cone_ratio: f64) -> f64 {
        match self {
            BacklashAt::Outer => cone_ratio,
            BacklashAt::Mean => 1.0,
        }
    }
}

/// Everything needed to translate model quantities back to physical ones
/// (docs/model.md §11). Serialisable, so that it can go into output JSON next to the results.
///
/// Conventions: Ω = ωh/ωn with ωh = 2π·f_mesh and f_mesh = z1·n1/60 (n1 pinion speed in rpm);
/// lengths λ, b, fe are in units of the length scale b_c; forces p in units of k_m·b_c.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// Mesh natural frequency ωn = sqrt(k_m/m_e), rad/s.
    pub omega_n_rad_s: f64,
    /// Pinion teeth z1 (sets the mesh frequency of a pinion speed).
    pub z1: u32,
    /// Gear teeth z2.
    pub z2: u32,
    /// Length scale b_c, µm.
    pub length_scale_um: f64,
    /// Mean mesh stiffness k_m, N/m.
    pub mesh_stiffness_n_per_m: f64,
    /// Equivalent mesh mass m_e, kg.
    pub equivalent_mass_kg: f64,
    /// Pinion base radius at the mean cone distance r_b1, m.
    pub base_radius_pinion_m: f64,
    /// Gear base radius at the mean cone distance r_b2, m.
    pub base_radius_gear_m: f64,
    /// Translating masses `[m1, m2]`, kg (the support stiffness ratios refer to them).
    pub masses_kg: [f64; 2],
    /// Normal pressure angle αn, degrees.
    pub pressure_angle_deg: f64,
    /// R_m/R_e, the ratio of mean to outer cone distance.
    pub cone_ratio: f64,
    /// Outer transverse module m_et, mm.
    pub module_mm: f64,
    /// The measure of the user's backlash input (used by [`Scales::b_of_backlash_um`]).
    pub backlash_measure: BacklashMeasure,
    /// Where the user's backlash input is measured.
    pub backlash_at: BacklashAt,
}

impl Scales {
    /// Natural frequency f_n = ωn/2π, Hz.
    pub fn natural_frequency_hz(&self) -> f64 {
        self.omega_n_rad_s / (2.0 * PI)
    }

    /// Mesh frequency in Hz of a non-dimensional frequency Ω: f_mesh = Ω·ωn/2π.
    pub fn mesh_hz_of(&self, omega: f64) -> f64 {
        omega * self.omega_n_rad_s / (2.0 * PI)
    }

    /// Ω of a mesh frequency in Hz.
    pub fn omega_of_mesh_hz(&self, hz: f64) -> f64 {
        2.0 * PI * hz / self.omega_n_rad_s
    }

    /// Pinion speed in rpm at which the mesh frequency is Ω·ωn: n1 = 60·f_mesh/z1.
    pub fn rpm_of(&self, omega: f64) -> f64 {
        60.0 * self.mesh_hz_of(omega) / self.z1 as f64
    }

    /// Ω of a pinion speed in rpm: Ω = 2π·(z1·n1/60)/ωn.
    pub fn omega_of_rpm(&self, rpm: f64) -> f64 {
        self.omega_of_mesh_hz(self.z1 as f64 * rpm / 60.0)
    }

    /// A model length (λ, b, fe, a harmonic amplitude, …) in µm along the line of action:
    /// `λ·b_c`.
    pub fn um_of(&self, lambda_like: f64) -> f64 {
        lambda_like * self.length_scale_um
    }

    /// A length in µm along the line of action in model units: `um/b_c`.
    pub fn lambda_of_um(&self, um: f64) -> f64 {
        um / self.length_scale_um
    }

    /// A model mesh force p in newtons: `k_m·b_c·p`.
    pub fn newton_of(&self, p: f64) -> f64 {
        p * self.force_scale_n()
    }

    /// The force scale k_m·b_c, N.
    pub fn force_scale_n(&self) -> f64 {
        self.mesh_stiffness_n_per_m * self.length_scale_um * 1e-6
    }

    /// fpm of a pinion torque T1 in N·m: `(T1/r_b1)/(k_m·b_c)` (docs/model.md §11).
    pub fn fpm_of_torque(&self, torque_nm: f64) -> f64 {
        torque_nm / self.base_radius_pinion_m / self.force_scale_n()
    }

    /// Pinion torque in N·m of a static load fpm.
    pub fn torque_of_fpm(&self, fpm: f64) -> f64 {
        fpm * self.force_scale_n() * self.base_radius_pinion_m
    }

    /// Factor `f` with `j_n(R_m) = f·j` for a backlash `j` of the given measure and place:
    /// `cos αn` for circumferential, `R_m/R_e` for the outer cone (docs/model.md §11).
    pub fn backlash_factor(&self, measure: BacklashMeasure, at: BacklashAt) -> f64 {
        measure.normal_factor(self.pressure_angle_deg) * at.mean_factor(self.cone_ratio)
    }

    /// Model b of a backlash in µm of the given measure: `b = (f·j/2)/b_c`, the gap 2·b_h being
    /// the normal backlash at the mean cone distance.
    pub fn b_of_backlash(&self, um: f64, measure: BacklashMeasure, at: BacklashAt) -> f64 {
        0.5 * um * self.backlash_factor(measure, at) / self.length_scale_um
    }

    /// Backlash in µm of the given measure of a model b (inverse of [`Scales::b_of_backlash`]).
    pub fn backlash_of_b(&self, b: f64, measure: BacklashMeasure, at: BacklashAt) -> f64 {
        2.0 * b * self.length_scale_um / self.backlash_factor(measure, at)
    }

    /// Model b of a backlash in µm in the user's measure (`gear.backlash_measure`,
    /// `gear.backlash_at`).
    pub fn b_of_backlash_um(&self, um: f64) -> f64 {
        self.b_of_backlash(um, self.backlash_measure, self.backlash_at)
    }

    /// Backlash in µm, in the user's measure, of a model b.
    pub fn backlash_um_of_b(&self, b: f64) -> f64 {
        self.backlash_of_b(b, self.backlash_measure, self.backlash_at)
    }

    /// Dynamic factor K_v = p_max/fpm: the largest dynamic mesh force over the static one.
    pub fn dynamic_factor(&self, p_max: f64, fpm: f64) -> f64 {
        p_max / fpm
    }

    /// Support stiffness ratio k̄ = k/(m_j·ωn²) of a physical support stiffness in N/m;
    /// `member` 0 = pinion, 1 = gear.
    pub fn support_ratio_of(&self, member: usize, k_n_per_m: f64) -> f64 {
        k_n_per_m / (self.masses_kg[member] * self.omega_n_rad_s * self.omega_n_rad_s)
    }

    /// Physical support stiffness in N/m of a ratio k̄; `member` 0 = pinion, 1 = gear.
    pub fn support_stiffness_of(&self, member: usize, kbar: f64) -> f64 {
        kbar * self.masses_kg[member] * self.omega_n_rad_s * self.omega_n_rad_s
    }

    /// Physical mesh damping coefficient c_h = 2·ξh·m_e·ωn in N·s/m.
    pub fn mesh_damping_n_s_per_m(&self, xi_h: f64) -> f64 {
        2.0 * xi_h * self.equivalent_mass_kg * self.omega_n_rad_s
    }
}

/// `x` rounded to 12 significant digits, for physical values written back to the user: a
/// torque given as 80 N·m comes back through fpm as 80.00000000000001 N·m; the round-off
/// below 1e-12 relative carries no information (docs/model.md §11).
pub fn tidy(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let digits = 11 - x.abs().log10().floor() as i32;
    let p = 10f64.powi(digits.clamp(-300, 300));
    (x * p).round() / p
}

#[cfg(test)]
mod tests {
    use super::tidy;

    #[test]
    fn tidy_removes_round_off_only() {
        assert_eq!(tidy(80.000_000_000_000_01), 80.0);
        assert_eq!(tidy(-0.003_141_592_653_589_79), -0.003_141_592_653_59);
        assert_eq!(tidy(123_456.789_012_345), 123_456.789_012);
        assert_eq!(tidy(0.0), 0.0);
    }
}
