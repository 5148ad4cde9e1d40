//! The result of a conversion (docs/model.md §11): the model, the scales, the trace of every
//! derived quantity with its formula and inputs, the load cases, the AGMA check and the
//! warnings; and its output as a `[model]` section and as a plain-text table.

use super::agma::AgmaCheck;
use super::scales::Scales;
use crate::model::Model;
use serde::Serialize;
use std::fmt::Write as _;

/// A derived quantity with its formula and the input values used (for a traceable table).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Derived {
    /// Symbol, e.g. `δ1`, `k̄_1x`.
    pub symbol: String,
    /// What it is, in words.
    pub name: String,
    /// Value, in `unit`.
    pub value: f64,
    /// Unit (`-` for none).
    pub unit: String,
    /// The formula as text.
    pub formula: String,
    /// The inputs used, `(symbol [unit], value)`.
    pub inputs: Vec<(String, f64)>,
}

/// One load case: a pinion torque and its fpm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoadCase {
    /// Pinion torque T1, N·m.
    pub torque_nm: f64,
    /// Static load fpm = (T1/r_b1)/(k_m·b_c).
    pub fpm: f64,
}

/// The result of [`GearPair::convert`](super::GearPair::convert).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conversion {
    /// The non-dimensional model (passes [`Model::validate`]).
    pub model: Model,
    /// The way back to physical units.
    pub scales: Scales,
    /// Every derived quantity, in evaluation order.
    pub derived: Vec<Derived>,
    /// `gear.torque_nm` followed by `gear.load_cases_nm`, each with its fpm.
    pub load_cases: Vec<LoadCase>,
    /// The AGMA recommended backlash range in model units (when `gear.quality_class` is given
    /// and the module is inside the table).
    pub agma: Option<AgmaCheck>,
    /// Warnings: design limits exceeded that are not errors.
    pub warnings: Vec<String>,
    /// `gear.backlash_min_um`, the smallest acceptable backlash (µm, the user's measure), when
    /// given: no nominal backlash and no design range may go below it (docs/model.md §11.6).
    pub backlash_min_um: Option<f64>,
}

/// The derived-quantity trace of a conversion under construction, with its warnings.
#[derive(Default)]
pub(super) struct Trace {
    /// The derived quantities, in evaluation order.
    pub(super) derived: Vec<Derived>,
    /// Design limits exceeded that are not errors.
    pub(super) warnings: Vec<String>,
}

impl Trace {
    /// Record the derived quantity `symbol` (`name`, `value` in `unit`, `formula`, the
    /// `inputs` used) and return its value.
    pub(super) fn push(
        &mut self,
        symbol: &str,
        name: &str,
        value: f64,
        unit: &str,
        formula: &str,
        inputs: &[(&str, f64)],
    ) -> f64 {
        self.derived.push(Derived {
            symbol: symbol.into(),
            name: name.into(),
            value,
            unit: unit.into(),
            formula: formula.into(),
            inputs: inputs.iter().map(|&(s, v)| (s.to_string(), v)).collect(),
        });
        value
    }

    /// Record a warning.
    pub(super) fn warn(&mut self, warning: String) {
        self.warnings.push(warning);
    }
}

/// An f64 as TOML that parses back to the same bits (Rust's shortest round-trip form; always
/// with a decimal point or an exponent).
fn toml_f64(v: f64) -> String {
    format!("{v:?}")
}

fn toml_list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter()
            .map(|&x| toml_f64(x))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

impl Conversion {
    /// The derived quantity with `symbol`, if any.
    pub fn derived(&self, symbol: &str) -> Option<&Derived> {
        self.derived.iter().find(|d| d.symbol == symbol)
    }

    /// The equivalent non-dimensional `[model]` section: valid TOML whose numbers read back
    /// bit-exactly.
    pub fn model_toml(&self) -> String {
        let m = &self.model;
        let s = &self.scales;
        let mut t = String::new();
        let _ = writeln!(
            t,
            "# Non-dimensional model converted from [gear] (docs/model.md §11):\n\
             # f_n = {:.6} Hz, b_c = {:.6} µm, k_m·b_c = {:.6} N; Ω = 1 at n1 = {:.3} rpm.",
            s.natural_frequency_hz(),
            s.length_scale_um,
            s.force_scale_n(),
            s.rpm_of(1.0)
        );
        let _ = writeln!(t, "[model]");
        for (k, v) in [
            ("b", m.b),
            ("alpha", m.alpha),
            ("fe", m.fe),
            ("fpm", m.fpm),
            ("fpv", m.fpv),
            ("xi_h", m.xi_h),
            ("mu1", m.mu1),
            ("mu2", m.mu2),
            ("stiffness_phase_deg", m.stiffness_phase_deg),
            ("error_phase_deg", m.error_phase_deg),
            ("pressure_angle_deg", m.pressure_angle_deg),
            ("pitch_cone_angle_deg", m.pitch_cone_angle_deg),
        ] {
            let _ = writeln!(t, "{k} = {}", toml_f64(v));
        }
        for (k, v) in [
            ("support_k_pinion", &m.support_k[0]),
            ("support_k_gear", &m.support_k[1]),
            ("support_xi_pinion", &m.support_xi[0]),
            ("support_xi_gear", &m.support_xi[1]),
        ] {
            let _ = writeln!(t, "{k} = {}", toml_list(v));
        }
        for (k, kp, h) in [
            (
                "stiffness_harmonics",
                "stiffness_harmonic_phases_deg",
                &m.stiffness_harmonics,
            ),
            (
                "error_harmonics",
                "error_harmonic_phases_deg",
                &m.error_harmonics,
            ),
        ] {
            if !h.is_empty() {
                let a: Vec<f64> = h.iter().map(|x| x.amplitude).collect();
                let p: Vec<f64> = h.iter().map(|x| x.phase_deg).collect();
                let _ = writeln!(t, "{k} = {}", toml_list(&a));
                let _ = writeln!(t, "{kp} = {}", toml_list(&p));
            }
        }
        t
    }

    /// The derived quantities as a plain-text table (symbol, value, unit, formula, inputs).
    pub fn table(&self) -> String {
        let mut t = String::new();
        for d in &self.derived {
            let inputs = d
                .inputs
                .iter()
                .map(|(s, v)| format!("{s} = {v:.6e}"))
                .collect::<Vec<_>>()
                .join(", ");
            let _ = writeln!(
                t,
                "{:<12} {:>16.8e} {:<10} {}{}",
                d.symbol,
                d.value,
                d.unit,
                d.formula,
                if inputs.is_empty() {
                    String::new()
                } else {
                    format!("   [{inputs}]")
                }
            );
        }
        t
    }
}
