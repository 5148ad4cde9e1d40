//! The problem-file format: one serde struct per section, with the library's defaults, unknown
//! keys rejected. These structs hold what the user wrote; [`super::build`] turns them into the
//! library's types and the one validation pass names the file keys (README, "Problem files").

use crate::continuation::Settings as ContinuationSettings;
use crate::model::{Model, Param};
use crate::solver::SolverSettings;
use crate::stability::StabilitySettings;
use serde::Deserialize;
use std::collections::BTreeMap;

/// A whole problem file.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    pub model: Option<ModelSection>,
    /// A physical gear pair (read by [`crate::units::GearPair::from_table`], which names its
    /// keys), the alternative to `[model]`.
    pub gear: Option<toml::Table>,
    #[serde(default)]
    pub sweep: SweepSection,
    #[serde(default)]
    pub continuation: ContinuationSection,
    #[serde(default)]
    pub solver: SolverSettings,
    #[serde(default)]
    pub stability: StabilitySettings,
    #[serde(default)]
    pub map: MapSection,
    #[serde(default)]
    pub simulate: SimulateSection,
    pub operating: Option<OperatingSection>,
    pub design: Option<DesignSection>,
}

/// `[model]`: the non-dimensional parameters (docs/model.md §2).
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSection {
    pub b: f64,
    pub alpha: f64,
    pub fe: f64,
    pub fpm: f64,
    pub fpv: f64,
    pub xi_h: f64,
    pub mu1: f64,
    pub mu2: f64,
    pub stiffness_phase_deg: f64,
    pub error_phase_deg: f64,
    pub pressure_angle_deg: f64,
    pub pitch_cone_angle_deg: f64,
    pub support_k: Option<f64>,
    pub support_xi: Option<f64>,
    pub support_k_pinion: Option<Vec<f64>>,
    pub support_k_gear: Option<Vec<f64>>,
    pub support_xi_pinion: Option<Vec<f64>>,
    pub support_xi_gear: Option<Vec<f64>>,
    pub stiffness_harmonics: Vec<f64>,
    pub stiffness_harmonic_phases_deg: Option<Vec<f64>>,
    pub error_harmonics: Vec<f64>,
    pub error_harmonic_phases_deg: Option<Vec<f64>>,
}

impl Default for ModelSection {
    fn default() -> Self {
        let m = Model::default();
        ModelSection {
            b: m.b,
            alpha: m.alpha,
            fe: m.fe,
            fpm: m.fpm,
            fpv: m.fpv,
            xi_h: m.xi_h,
            mu1: m.mu1,
            mu2: m.mu2,
            stiffness_phase_deg: m.stiffness_phase_deg,
            error_phase_deg: m.error_phase_deg,
            pressure_angle_deg: m.pressure_angle_deg,
            pitch_cone_angle_deg: m.pitch_cone_angle_deg,
            support_k: None,
            support_xi: None,
            support_k_pinion: None,
            support_k_gear: None,
            support_xi_pinion: None,
            support_xi_gear: None,
            stiffness_harmonics: Vec::new(),
            stiffness_harmonic_phases_deg: None,
            error_harmonics: Vec::new(),
            error_harmonic_phases_deg: None,
        }
    }
}

/// Harmonic-balance form keys (`method`, `harmonics`, `samples`), of `[sweep]` and `[design]`.
#[derive(Deserialize, Default, Clone, Copy, PartialEq, Eq, Debug)]
#[serde(rename_all = "lowercase")]
pub enum MethodKey {
    #[default]
    Df,
    Aft,
}

/// `[sweep]`.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepSection {
    pub omega_min: f64,
    pub omega_max: f64,
    pub method: MethodKey,
    pub harmonics: Option<usize>,
    pub samples: Option<usize>,
}

impl Default for SweepSection {
    fn default() -> Self {
        let d = crate::response::SweepConfig::default();
        SweepSection {
            omega_min: d.omega_min,
            omega_max: d.omega_max,
            method: MethodKey::Df,
            harmonics: None,
            samples: None,
        }
    }
}

/// `[continuation]` (the location tolerance is not a file key).
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContinuationSection {
    pub ds: f64,
    pub ds_min: f64,
    pub ds_max: f64,
    pub max_domega: f64,
    pub max_angle_deg: f64,
    pub max_steps: usize,
}

impl Default for ContinuationSection {
    fn default() -> Self {
        let d = ContinuationSettings::default();
        ContinuationSection {
            ds: d.ds,
            ds_min: d.ds_min,
            ds_max: d.ds_max,
            max_domega: d.max_dparam,
            max_angle_deg: d.max_angle_deg,
            max_steps: d.max_steps,
        }
    }
}

/// `[map]`.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapSection {
    pub param: Option<Param>,
    pub y_range: Option<Vec<f64>>,
    pub x_range: Option<Vec<f64>>,
    pub grid: String,
    pub extra_starts: usize,
    pub extra_amplitude_factors: Vec<f64>,
    pub max_domega: f64,
    pub ds_max: f64,
    pub max_angle_deg: f64,
    pub shift_rows: bool,
}

impl Default for MapSection {
    fn default() -> Self {
        let e = crate::map::ExtraStarts::default();
        MapSection {
            param: None,
            y_range: None,
            x_range: None,
            grid: "201x101".into(),
            extra_starts: e.per_row,
            extra_amplitude_factors: e.amplitude_factors,
            max_domega: crate::map::MapConfig::MAX_DOMEGA,
            ds_max: crate::map::MapConfig::DS_MAX,
            max_angle_deg: crate::map::MapConfig::MAX_ANGLE_DEG,
            shift_rows: true,
        }
    }
}

/// `[simulate]`: the integrator tolerances and the steady-state search.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulateSection {
    pub rtol: f64,
    pub atol: f64,
    pub strobe_tol: f64,
    pub max_periods: usize,
}

impl Default for SimulateSection {
    fn default() -> Self {
        let d = crate::timedomain::SteadySettings::default();
        SimulateSection {
            rtol: d.tolerances.rtol,
            atol: d.tolerances.atol,
            strobe_tol: d.strobe_tol,
            max_periods: d.max_periods,
        }
    }
}

/// `[operating]`: the band, as Ω or (with `[gear]`) as pinion speeds.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OperatingSection {
    pub omega_lo: Option<f64>,
    pub omega_hi: Option<f64>,
    pub rpm_lo: Option<f64>,
    pub rpm_hi: Option<f64>,
}

/// `[design.weights]`.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WeightsSection {
    pub peak_amp: f64,
    pub jump_width: f64,
    pub impact_width: f64,
}

impl Default for WeightsSection {
    fn default() -> Self {
        let w = crate::design::Weights::default();
        WeightsSection {
            peak_amp: w.peak_amp,
            jump_width: w.jump_width,
            impact_width: w.impact_width,
        }
    }
}

/// `[design]`.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignSection {
    pub method: MethodKey,
    pub harmonics: Option<usize>,
    pub samples: Option<usize>,
    pub seed: u64,
    pub particles: usize,
    pub iterations: usize,
    pub sqp_iterations: usize,
    pub radius: f64,
    pub verify_harmonics: usize,
    pub verify_points: usize,
    pub candidates: usize,
    pub safe_grid: usize,
    pub safe_tol: f64,
    pub map_grid: String,
    pub chart_grid: String,
    pub band_state: String,
    pub peak_amp_max: Option<f64>,
    pub contact_margin_min: Option<f64>,
    pub fold_margin_min: Option<f64>,
    pub weights: WeightsSection,
    /// `<param> = [lower, upper]` (with `[gear]` also `backlash_um`, `torque_nm`).
    pub variables: BTreeMap<String, Vec<f64>>,
    /// `<param> = ±δ | [lo, hi]`, `load_cases = [..]` (with `[gear]` also physical names).
    pub tolerances: BTreeMap<String, toml::Value>,
}

impl Default for DesignSection {
    fn default() -> Self {
        let d = crate::design::DesignConfig::defaults();
        DesignSection {
            method: MethodKey::Df,
            harmonics: None,
            samples: None,
            seed: d.seed,
            particles: d.particles,
            iterations: d.iterations,
            sqp_iterations: d.sqp_iterations,
            radius: d.radius,
            verify_harmonics: d.verify_harmonics,
            verify_points: d.verify_points,
            candidates: d.candidates,
            safe_grid: d.safe_grid,
            safe_tol: d.safe_tol,
            map_grid: format!("{}x{}", d.map_grid.0, d.map_grid.1),
            chart_grid: format!("{}x{}", d.chart_grid.0, d.chart_grid.1),
            band_state: "1/0".into(),
            peak_amp_max: None,
            contact_margin_min: None,
            fold_margin_min: None,
            weights: WeightsSection::default(),
            variables: BTreeMap::new(),
            tolerances: BTreeMap::new(),
        }
    }
}
