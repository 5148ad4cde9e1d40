//! The `[gear]` section of a problem file (docs/model.md §11): the physical gear pair as read
//! from TOML, and the checks of its keys that every conversion stage uses. Every error names the
//! key as `gear.<key>`; value errors also give the value and the allowed range.

use super::UnitsError;
use serde::{Deserialize, Serialize};

/// The `[gear]` section of a problem file: a straight bevel gear pair in physical units
/// (docs/model.md §11). Every key is optional at the parsing stage; [`GearPair::convert`]
/// reports the missing required ones. Units are in the key names.
///
/// The support arrays are `[x, y, z]` in the model's global directions, shared by both gears
/// (docs/model.md §11): x the pinion's radial direction, y the pinion's axial direction, z the
/// tangential direction at the mean pitch point — the directions of the direction cosines
/// a1 = sin αn·cos δ1, a2 = sin αn·sin δ1, a3 = cos αn. They are not each gear's own radial and
/// axial directions: for a 90° shaft angle the gear's x entry is its *axial* and its y entry its
/// *radial* support.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GearPair {
    /// Pinion teeth z1 (required; integer ≥ 5).
    pub z1: Option<i64>,
    /// Gear teeth z2 (required; integer ≥ 5).
    pub z2: Option<i64>,
    /// Outer transverse module m_et, mm (required; > 0).
    pub module_mm: Option<f64>,
    /// Face width b_F, mm (required; 0 < b_F < R_e; b_F ≤ R_e/3 is the usual design limit and a
    /// larger one gives a warning).
    pub face_width_mm: Option<f64>,
    /// Normal pressure angle αn, degrees (required; 0 < αn < 45).
    pub pressure_angle_deg: Option<f64>,
    /// Shaft angle Σ, degrees (default 90; 0 < Σ < 180).
    pub shaft_angle_deg: Option<f64>,

    /// Translating mass of the pinion m1 (blank plus what moves with it on its supports), kg.
    /// Give all four of `mass_*`/`inertia_*`, or `density_kg_m3` instead.
    pub mass_pinion_kg: Option<f64>,
    /// Translating mass of the gear m2, kg.
    pub mass_gear_kg: Option<f64>,
    /// Polar moment of inertia of the pinion J1 about its axis, kg·m².
    pub inertia_pinion_kg_m2: Option<f64>,
    /// Polar moment of inertia of the gear J2 about its axis, kg·m².
    pub inertia_gear_kg_m2: Option<f64>,
    /// Density of solid blanks, kg/m³ (e.g. 7850 for steel): masses and inertias are then
    /// estimated from the pitch-cone frustum of each gear ([`blank`](super::blank)); excludes
    /// the four `mass_*`/`inertia_*` keys.
    pub density_kg_m3: Option<f64>,
    /// Mass added to the pinion blank estimate (shaft, hub), kg (only with `density_kg_m3`;
    /// default 0).
    pub added_mass_pinion_kg: Option<f64>,
    /// Mass added to the gear blank estimate, kg (only with `density_kg_m3`; default 0).
    pub added_mass_gear_kg: Option<f64>,
    /// Inertia added to the pinion blank estimate, kg·m² (only with `density_kg_m3`; default 0).
    pub added_inertia_pinion_kg_m2: Option<f64>,
    /// Inertia added to the gear blank estimate, kg·m² (only with `density_kg_m3`; default 0).
    pub added_inertia_gear_kg_m2: Option<f64>,

    /// Mean mesh stiffness k_m, N/m. Exactly one of the three mesh-stiffness keys is required.
    pub mesh_stiffness_n_per_m: Option<f64>,
    /// Mesh stiffness per unit face width c_γ, N/(mm·µm): k_m = c_γ·b_F (typical steel gears:
    /// about 20).
    pub mesh_stiffness_n_per_mm_um: Option<f64>,
    /// `"iso"`: estimate k_m from the virtual cylindrical gears with ISO 6336-1's single
    /// stiffness ([`stiffness`](super::stiffness)).
    pub mesh_stiffness: Option<String>,
    /// Mean profile-shift coefficient of the pinion x1 (only for `mesh_stiffness = "iso"`;
    /// default 0).
    pub profile_shift_pinion: Option<f64>,
    /// Mean profile-shift coefficient of the gear x2 (only for `mesh_stiffness = "iso"`;
    /// default 0).
    pub profile_shift_gear: Option<f64>,
    /// Addendum coefficient h_a* of the teeth (only for `"iso"`; default 1.0).
    pub addendum_coefficient: Option<f64>,
    /// Basic-rack dedendum coefficient h_fP/m for ISO's C_B (only for `"iso"`; default 1.25).
    pub rack_dedendum_coefficient: Option<f64>,

    /// First-harmonic relative mesh-stiffness variation α = α_1 (required; ≥ 0, with kh > 0).
    pub stiffness_variation: Option<f64>,
    /// Its phase φ1, degrees (default 0).
    pub stiffness_phase_deg: Option<f64>,
    /// Relative stiffness harmonics α_l for l = 2, 3, … (default none).
    pub stiffness_harmonics: Option<Vec<f64>>,
    /// Their phases φ_l, degrees (default all 0; one per harmonic).
    pub stiffness_harmonic_phases_deg: Option<Vec<f64>>,
    /// Mesh damping ratio ξh (default 0.05, the seed paper's value; docs/model.md §2).
    pub mesh_damping_ratio: Option<f64>,

    /// Support stiffness of the pinion `[k_1x, k_1y, k_1z]`, N/m (required; exactly three
    /// values, each positive), in the global directions shared by both gears
    /// (docs/model.md §11): x the pinion's radial direction, y the pinion's axial direction,
    /// z tangential (the directions of a1 = sin αn·cos δ1, a2 = sin αn·sin δ1, a3 = cos αn).
    /// For the pinion these are its own radial, axial and tangential supports.
    pub support_stiffness_pinion_n_per_m: Option<Vec<f64>>,
    /// Support stiffness of the gear `[k_2x, k_2y, k_2z]`, N/m (required; exactly three
    /// values, each positive), in the same global directions as the pinion's
    /// (docs/model.md §11): x the *pinion's* radial direction, y the *pinion's* axial
    /// direction, z tangential (the directions of a1 = sin αn·cos δ1, a2 = sin αn·sin δ1,
    /// a3 = cos αn). So for a 90° shaft angle x is the gear's *axial* support stiffness and y
    /// its *radial* one. (For another shaft angle the gear's axis lies in the x–y plane at Σ
    /// from the pinion's axis; the entries are still the stiffnesses along x, y, z, not along
    /// the gear's own axes.)
    pub support_stiffness_gear_n_per_m: Option<Vec<f64>>,
    /// Support damping ratios of the pinion `[ξ_1x, ξ_1y, ξ_1z]`, directions as for
    /// `support_stiffness_pinion_n_per_m` (default 0.01 each, the seed paper's value;
    /// docs/model.md §2).
    pub support_damping_ratio_pinion: Option<Vec<f64>>,
    /// Support damping ratios of the gear `[ξ_2x, ξ_2y, ξ_2z]` in the global directions of
    /// `support_stiffness_gear_n_per_m` (docs/model.md §11): x the pinion's radial direction,
    /// y the pinion's axial direction, z tangential — so for a 90° shaft angle x is the
    /// damping of the gear's *axial* support and y that of its *radial* one (default 0.01
    /// each).
    pub support_damping_ratio_gear: Option<Vec<f64>>,

    /// Pinion torque T1, N·m (required; ≥ 0): sets the model's fpm.
    pub torque_nm: Option<f64>,
    /// Further pinion torques (load cases), N·m, each converted to an fpm (default none).
    pub load_cases_nm: Option<Vec<f64>>,

    /// First-harmonic static transmission error amplitude E1 along the line of action, µm
    /// (required; ≥ 0).
    pub transmission_error_um: Option<f64>,
    /// Its phase ψ1, degrees (default 0).
    pub transmission_error_phase_deg: Option<f64>,
    /// Higher STE harmonics E_l, l = 2, 3, …, µm (default none).
    pub transmission_error_harmonics_um: Option<Vec<f64>>,
    /// Their phases ψ_l, degrees (default all 0; one per harmonic).
    pub transmission_error_harmonic_phases_deg: Option<Vec<f64>>,

    /// Nominal backlash j, µm, in the measure given by `backlash_measure` and `backlash_at`
    /// (required; > 0).
    pub backlash_um: Option<f64>,
    /// `"normal"` (default) or `"circumferential"` (transverse, on the pitch circle).
    pub backlash_measure: Option<String>,
    /// `"outer"` (default: at the outer cone distance) or `"mean"`.
    pub backlash_at: Option<String>,
    /// Smallest acceptable backlash, µm, same measure as `backlash_um` (optional): a nominal
    /// backlash below it is an error.
    pub backlash_min_um: Option<f64>,
    /// Length scale b_c, µm (default: the nominal backlash half-width b_h, so that b = 1).
    pub length_scale_um: Option<f64>,
    /// AGMA quality class 3 … 13 (optional): selects the AGMA recommended backlash range.
    pub quality_class: Option<i64>,
}

impl GearPair {
    /// The keys of `[gear]`, sorted.
    pub fn keys() -> Vec<String> {
        match serde_json::to_value(GearPair::default()) {
            Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
            _ => Vec::new(),
        }
    }

    /// Read the `[gear]` section of a problem file (other sections are ignored). Unknown keys
    /// and wrongly typed values are errors naming `gear.<key>`.
    pub fn from_toml_str(doc: &str) -> Result<GearPair, UnitsError> {
        let table: toml::Table = doc
            .parse()
            .map_err(|e: toml::de::Error| UnitsError::Parse {
                key: "gear".into(),
                message: e.to_string(),
            })?;
        let gear = table.get("gear").ok_or_else(|| UnitsError::Missing {
            key: "gear".into(),
            needed: "a [gear] section".into(),
        })?;
        let t = gear.as_table().ok_or_else(|| UnitsError::Parse {
            key: "gear".into(),
            message: "must be a table ([gear])".into(),
        })?;
        GearPair::from_table(t)
    }

    /// Read a `[gear]` table.
    pub fn from_table(t: &toml::Table) -> Result<GearPair, UnitsError> {
        let known = GearPair::keys();
        for (k, v) in t {
            if !known.iter().any(|n| n == k) {
                return Err(UnitsError::Unknown {
                    key: key(k),
                    value: v.to_string(),
                    allowed: known.join(", "),
                });
            }
        }
        // Key by key first, so that a type error names its key.
        for (k, v) in t {
            let mut one = toml::Table::new();
            one.insert(k.clone(), v.clone());
            if let Err(e) = toml::Value::Table(one).try_into::<GearPair>() {
                // The first line is serde's message; toml appends "in `key`".
                let msg = e.to_string();
                return Err(UnitsError::Parse {
                    key: key(k),
                    message: format!(
                        "{}: {}",
                        match v {
                            toml::Value::Float(f) => crate::check::shown(*f),
                            other => other.to_string(),
                        },
                        crate::check::serde_message(msg.lines().next().unwrap_or("").trim())
                    ),
                });
            }
        }
        toml::Value::Table(t.clone())
            .try_into::<GearPair>()
            .map_err(|e| UnitsError::Parse {
                key: "gear".into(),
                message: e.to_string().trim().to_string(),
            })
    }
}

// ---- Key checks ---------------------------------------------------------------------------

/// The problem-file name of a `[gear]` key: `gear.<k>`.
pub(super) fn key(k: &str) -> String {
    format!("gear.{k}")
}

/// A value error naming `gear.<k>`, its value and the allowed range.
pub(super) fn value_err(
    k: &str,
    value: impl std::fmt::Display,
    allowed: &str,
    reason: &str,
) -> UnitsError {
    // A number is shown as the user would type it (1e308, not 309 digits).
    let value = value.to_string();
    let value = value
        .parse::<f64>()
        .map(crate::check::shown)
        .unwrap_or(value);
    UnitsError::Value {
        key: key(k),
        value,
        allowed: allowed.into(),
        reason: reason.into(),
    }
}

/// Two keys that must not be given together (or one given without the other it needs).
pub(super) fn conflict(keys: [&str; 2], reason: String) -> UnitsError {
    UnitsError::Conflict {
        keys: keys.iter().map(|k| key(k)).collect(),
        reason,
    }
}

/// The value of a required key, or a missing-key error saying what is `needed`.
pub(super) fn required<T>(v: Option<T>, k: &str, needed: &str) -> Result<T, UnitsError> {
    v.ok_or_else(|| UnitsError::Missing {
        key: key(k),
        needed: needed.into(),
    })
}

/// `v` if finite and `ok(v)`, else a value error naming `gear.<k>` with `allowed`.
pub(super) fn checked(
    k: &str,
    v: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<f64, UnitsError> {
    if !v.is_finite() {
        Err(value_err(k, v, allowed, "not a finite number"))
    } else if !ok(v) {
        Err(value_err(k, v, allowed, "out of range"))
    } else {
        Ok(v)
    }
}

/// The allowed values of a `[gear]` number; errors state it as written by [`Range::allowed`].
#[derive(Clone, Copy, Debug)]
pub(super) enum Range {
    /// `v > 0`.
    Positive,
    /// `v >= 0`.
    NonNegative,
    /// `lo < v < hi`.
    Open(f64, f64),
    /// `lo < v <= hi`.
    OpenClosed(f64, f64),
    /// `lo <= v <= hi`.
    Closed(f64, f64),
    /// Any finite angle.
    Angle,
}

impl Range {
    /// Whether the (finite) value `v` is allowed.
    pub(super) fn contains(self, v: f64) -> bool {
        match self {
            Range::Positive => v > 0.0,
            Range::NonNegative => v >= 0.0,
            Range::Open(lo, hi) => v > lo && v < hi,
            Range::OpenClosed(lo, hi) => v > lo && v <= hi,
            Range::Closed(lo, hi) => v >= lo && v <= hi,
            Range::Angle => true,
        }
    }

    /// The allowed range of key `k` as the error message states it, e.g. `module_mm > 0`,
    /// `0 < pressure_angle_deg < 45`.
    pub(super) fn allowed(self, k: &str) -> String {
        match self {
            Range::Positive => format!("{k} > 0"),
            Range::NonNegative => format!("{k} >= 0"),
            Range::Open(lo, hi) => format!("{lo} < {k} < {hi}"),
            Range::OpenClosed(lo, hi) => format!("{lo} < {k} <= {hi}"),
            Range::Closed(lo, hi) => format!("{lo} <= {k} <= {hi}"),
            Range::Angle => "a finite angle".into(),
        }
    }

    /// The condition on each entry of an array, e.g. `> 0`.
    fn each(self) -> String {
        self.allowed("").trim().to_string()
    }
}

/// An integer key in `range` (e.g. a number of teeth), else a value error with `allowed`.
pub(super) fn integer(
    k: &str,
    v: i64,
    range: std::ops::RangeInclusive<i64>,
    allowed: &str,
) -> Result<u32, UnitsError> {
    match u32::try_from(v) {
        Ok(n) if range.contains(&v) => Ok(n),
        _ => Err(value_err(k, v, allowed, "out of range")),
    }
}

/// `v` if finite and in `range`, else a value error naming `gear.<k>`.
pub(super) fn in_range(k: &str, v: f64, range: Range) -> Result<f64, UnitsError> {
    checked(k, v, |x| range.contains(x), &range.allowed(k))
}

/// A required number in `range`: missing-key error (saying what is `needed`) or value error.
pub(super) fn required_in(
    k: &str,
    v: Option<f64>,
    needed: &str,
    range: Range,
) -> Result<f64, UnitsError> {
    in_range(k, required(v, k, needed)?, range)
}

/// An optional number in `range`, `default` when absent.
pub(super) fn or_default(
    k: &str,
    v: Option<f64>,
    default: f64,
    range: Range,
) -> Result<f64, UnitsError> {
    in_range(k, v.unwrap_or(default), range)
}

/// The first of `keys` that is given, with its value.
pub(super) fn first_given<'a>(keys: &[(&'a str, Option<f64>)]) -> Option<(&'a str, f64)> {
    keys.iter().find_map(|&(k, v)| v.map(|v| (k, v)))
}

/// A list of numbers as an error message shows it.
pub(super) fn fmt_list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

/// A support array `[x, y, z]` (the global directions of docs/model.md §11): exactly three
/// values, each in `range`.
pub(super) fn triple(k: &str, v: &[f64], range: Range) -> Result<[f64; 3], UnitsError> {
    let allowed = format!(
        "exactly 3 values [x, y, z] (x: the pinion's radial, y: the pinion's axial, \
         z: the tangential direction, for both gears), each {}",
        range.each()
    );
    if v.len() != 3 {
        let reason = format!("{} values given", v.len());
        return Err(value_err(k, fmt_list(v), &allowed, &reason));
    }
    if v.iter().any(|&x| !x.is_finite() || !range.contains(x)) {
        return Err(value_err(
            k,
            fmt_list(v),
            &allowed,
            "a value is out of range",
        ));
    }
    Ok([v[0], v[1], v[2]])
}

/// Harmonic amplitudes (each >= 0) with their phases (default 0; one per amplitude).
pub(super) fn harmonic_list(
    amp_key: &str,
    amps: &Option<Vec<f64>>,
    phase_key: &str,
    phases: &Option<Vec<f64>>,
) -> Result<Vec<(f64, f64)>, UnitsError> {
    let amps = amps.clone().unwrap_or_default();
    if amps.iter().any(|&a| !a.is_finite() || a < 0.0) {
        return Err(value_err(
            amp_key,
            fmt_list(&amps),
            "amplitudes >= 0",
            "a value is out of range",
        ));
    }
    let phases = phases.clone().unwrap_or_else(|| vec![0.0; amps.len()]);
    if phases.len() != amps.len() {
        return Err(value_err(
            phase_key,
            fmt_list(&phases),
            &format!(
                "one phase per entry of gear.{amp_key} ({} entries)",
                amps.len()
            ),
            &format!("{} phases given", phases.len()),
        ));
    }
    if phases.iter().any(|p| !p.is_finite()) {
        return Err(value_err(
            phase_key,
            fmt_list(&phases),
            "finite angles",
            "not a finite number",
        ));
    }
    Ok(amps.into_iter().zip(phases).collect())
}
