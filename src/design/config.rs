//! What a design problem is (problem-file sections `[operating]` and `[design]`,
//! docs/model.md §12): the band, the variables, the objective, the constraints that define
//! "safe", the scatter the design must survive, and the settings of the search, the decision
//! and the verification.

use super::safe_range::Bound;
use crate::check::{check_count, check_ordered, check_range as c, RangeError};
use crate::hbm::Form;
use crate::model::{Model, Param};
use crate::response::SweepConfig;
use crate::timedomain::SteadySettings;
use serde::Serialize;

/// The operating band Ω ∈ [omega_lo, omega_hi] (problem-file section `[operating]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Band {
    pub omega_lo: f64,
    pub omega_hi: f64,
}

impl Band {
    pub fn width(&self) -> f64 {
        self.omega_hi - self.omega_lo
    }

    /// Length of the intersection of [a, b] with the band.
    pub fn overlap(&self, a: f64, b: f64) -> f64 {
        (b.min(self.omega_hi) - a.max(self.omega_lo)).max(0.0)
    }

    /// `n` Ω values evenly spread over the band, both edges included.
    pub fn points(&self, n: usize) -> Vec<f64> {
        crate::grid::linspace((self.omega_lo, self.omega_hi), n)
    }

    /// Range checks; errors name the keys of `[operating]`.
    pub fn validate(&self) -> Result<(), RangeError> {
        c(
            "operating.omega_lo",
            self.omega_lo,
            |v| v > 0.0,
            "omega_lo > 0",
        )?;
        c(
            "operating.omega_hi",
            self.omega_hi,
            |v| v > self.omega_lo,
            &format!("omega_hi > omega_lo = {}", self.omega_lo),
        )
    }

    /// The band must lie inside the swept range (folds just outside it are seen).
    pub fn check_inside(&self, sweep: &SweepConfig) -> Result<(), RangeError> {
        let allowed = format!(
            "a band inside the swept range [sweep.omega_min, sweep.omega_max] = [{}, {}]",
            sweep.omega_min, sweep.omega_max
        );
        c(
            "operating.omega_lo",
            self.omega_lo,
            |v| v >= sweep.omega_min,
            &allowed,
        )?;
        c(
            "operating.omega_hi",
            self.omega_hi,
            |v| v <= sweep.omega_max,
            &allowed,
        )
    }
}

/// A design variable and its bounds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Variable {
    pub param: Param,
    pub lower: f64,
    pub upper: f64,
}

/// Objective weights: `peak_amp·w1 + jump_width·w2 + impact_width·w3`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Weights {
    pub peak_amp: f64,
    pub jump_width: f64,
    pub impact_width: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            peak_amp: 1.0,
            jump_width: 10.0,
            impact_width: 10.0,
        }
    }
}

/// The constraints that together define a safe design ([`super::safety`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Constraints {
    /// The whole band must be `1/0` (hard by default).
    pub band_safe: bool,
    pub peak_amp_max: Option<f64>,
    pub contact_margin_min: Option<f64>,
    pub fold_margin_min: Option<f64>,
}

impl Default for Constraints {
    fn default() -> Self {
        Constraints {
            band_safe: true,
            peak_amp_max: None,
            contact_margin_min: None,
            fold_margin_min: None,
        }
    }
}

/// How one model parameter scatters (`[design.tolerances]`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Spread {
    /// ± this absolute amount around the nominal (design) value.
    PlusMinus(f64),
    /// Anywhere in [lo, hi] (absolute values).
    Range(f64, f64),
    /// Exactly these values (load cases).
    Cases(Vec<f64>),
}

impl Spread {
    /// The extreme values a scenario takes for this parameter at nominal value `x`.
    pub fn extremes(&self, x: f64) -> Vec<f64> {
        match self {
            Spread::PlusMinus(d) => vec![x - d, x + d],
            Spread::Range(lo, hi) => vec![*lo, *hi],
            Spread::Cases(v) => v.clone(),
        }
    }
}

/// The scatter a design must survive (docs/model.md §12): the backlash tolerance ±`b` (the
/// robust safe range is the set of nominal b whose whole tolerance band is safe) and the
/// scatter of other parameters (fe, α, the load, …), whose extremes form the scenarios.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tolerances {
    /// ± absolute tolerance of the backlash b (0: none).
    pub b: f64,
    pub scatter: Vec<(Param, Spread)>,
    /// For a physical pair, the designer's value of a scattered parameter, `factor`·value in
    /// `unit` (the load as pinion torque in N·m, fe in µm): shown in the scenarios' names.
    #[serde(skip)]
    pub physical: Vec<(Param, f64, &'static str)>,
}

impl Tolerances {
    /// Range checks; errors name the keys of `[design.tolerances]`.
    pub fn validate(&self, model: &Model, variables: &[Variable]) -> Result<(), RangeError> {
        c(
            "design.tolerances.b",
            self.b,
            |v| (0.0..1e3).contains(&v),
            "0 <= b tolerance",
        )?;
        for (param, spread) in &self.scatter {
            let key = if matches!(spread, Spread::Cases(_)) {
                "design.tolerances.load_cases".to_string()
            } else {
                format!("design.tolerances.{}", param.name())
            };
            let is_variable = variables.iter().any(|v| v.param == *param);
            let values = match spread {
                Spread::PlusMinus(d) => {
                    c(&key, *d, |v| v >= 0.0, "a tolerance >= 0")?;
                    spread.extremes(model.get(*param))
                }
                Spread::Range(lo, hi) => {
                    check_ordered(&key, *lo, *hi, false)?;
                    vec![*lo, *hi]
                }
                Spread::Cases(v) => {
                    check_count(&key, v.len(), 1, 64)?;
                    v.clone()
                }
            };
            if is_variable && !matches!(spread, Spread::PlusMinus(_)) {
                return Err(RangeError {
                    key,
                    value: f64::NAN,
                    allowed: "± a number for a design variable (its scatter around the chosen \
                              value)"
                        .into(),
                    reason: format!("{} is a design variable", param.name()),
                });
            }
            for v in values {
                model.with(*param, v).validate().map_err(|e| RangeError {
                    key: key.clone(),
                    value: v,
                    allowed: e.allowed.clone(),
                    reason: format!("this scenario makes {} invalid: {}", e.key, e.reason),
                })?;
            }
        }
        Ok(())
    }
}

/// The smallest backlash the pair allows, `gear.backlash_min_um`, in µm and as the model's b
/// (docs/model.md §11.6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BacklashFloor {
    pub um: f64,
    pub b: f64,
}

impl BacklashFloor {
    /// Refuses a range of the backlash whose lower bound (`lo` as written under `key`, in µm when
    /// `in_um`; `lower` the same bound as b) lies below the floor: the answer would offer backlash
    /// the pair does not allow (docs/model.md §11.6). Compared in b, where the floor carries the
    /// conversion's rounding: a bound equal to it to 1e-9 is the floor itself.
    pub fn check(&self, key: &str, lo: f64, lower: f64, in_um: bool) -> Result<(), RangeError> {
        if lower >= self.b * (1.0 - 1e-9) {
            return Ok(());
        }
        let um = crate::check::shown(self.um);
        Err(RangeError {
            key: key.to_string(),
            value: lo,
            allowed: if in_um {
                format!("a lower bound >= gear.backlash_min_um = {um} µm")
            } else {
                // Rounded up (past the accepted rounding), so that the bound shown is accepted.
                let shown = (self.b * (1.0 - 1e-9) * 1e5).ceil() / 1e5;
                format!("a lower bound >= {shown:.5} (b of gear.backlash_min_um = {um} µm)")
            },
            reason: "the range reaches below the stated minimum backlash".into(),
        })
    }
}

/// Everything the design layer needs besides the model and the sweep settings (problem-file
/// section `[design]`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignConfig {
    pub variables: Vec<Variable>,
    pub weights: Weights,
    pub constraints: Constraints,
    /// Harmonic-balance form of the search, which only proposes candidates.
    pub form: Form,
    pub seed: u64,
    pub particles: usize,
    pub iterations: usize,
    pub sqp_iterations: usize,
    /// Initial trust-region radius, in units of each variable's bound width.
    pub radius: f64,
    /// Harmonics of the multi-harmonic form that decides (≥ 7).
    pub verify_harmonics: usize,
    /// Band Ω values of every time-domain check (≥ 3, both edges included).
    pub verify_points: usize,
    /// Candidates of the search tried in turn.
    pub candidates: usize,
    /// Scan points of the safe backlash ranges and the bisection tolerance of their ends.
    pub safe_grid: usize,
    pub safe_tol: f64,
    /// Grids of the report's pictures: the Ω × b map and the b × (load) chart.
    pub map_grid: (usize, usize),
    pub chart_grid: (usize, usize),
    pub tolerances: Tolerances,
    /// Time-integration settings of the checks (problem-file section `[simulate]`).
    pub time: SteadySettings,
    /// The pair's smallest backlash, when it states one: the default scan starts no lower.
    #[serde(skip)]
    pub backlash_floor: Option<BacklashFloor>,
}

impl DesignConfig {
    /// Defaults of every setting (no variables).
    pub fn defaults() -> DesignConfig {
        DesignConfig {
            variables: Vec::new(),
            weights: Weights::default(),
            constraints: Constraints::default(),
            form: Form::Df,
            seed: 1,
            particles: 12,
            iterations: 12,
            sqp_iterations: 15,
            radius: 0.1,
            verify_harmonics: 9,
            verify_points: 5,
            candidates: 3,
            safe_grid: 41,
            safe_tol: 1e-4,
            map_grid: (161, 49),
            chart_grid: (21, 11),
            tolerances: Tolerances::default(),
            time: SteadySettings::default(),
            backlash_floor: None,
        }
    }

    /// The deciding form: AFT with `verify_harmonics` harmonics.
    pub fn deciding_form(&self) -> Form {
        Form::aft(self.verify_harmonics)
    }

    /// The backlash variable's bounds, if b is a design variable.
    pub fn b_bounds(&self) -> Option<(f64, f64)> {
        self.variables
            .iter()
            .find(|v| v.param == Param::B)
            .map(|v| (v.lower, v.upper))
    }

    /// The backlash range scanned by the safe ranges and the pictures (docs/model.md §12): the
    /// bounds of design variable b, else 0.1 … 2.0 (b/2 … 2b for a b outside it), starting no
    /// lower than the pair's smallest backlash and reaching at least twice it.
    pub fn b_scan(&self, b: f64) -> (f64, f64) {
        if let Some(r) = self.b_bounds() {
            return r;
        }
        let (lo, hi) = if (0.1..=2.0).contains(&b) {
            (0.1, 2.0)
        } else {
            (0.5 * b, 2.0 * b)
        };
        match self.backlash_floor {
            // At least up to twice the floor: a floor near the default end leaves a real scan.
            Some(f) => (lo.max(f.b), hi.max(2.0 * f.b)),
            None => (lo, hi),
        }
    }

    /// Where the ends of a scanned backlash range come from: the bounds of design variable b,
    /// the pair's smallest backlash (the default scan raised to it), or the scan's own ends.
    pub fn scan_bounds(&self, range: (f64, f64)) -> (Bound, Bound) {
        if self.b_bounds() == Some(range) {
            return (Bound::DesignVariable, Bound::DesignVariable);
        }
        let lo = match self.backlash_floor {
            Some(f) if f.b == range.0 => Bound::MinimumBacklash,
            _ => Bound::Scan,
        };
        (lo, Bound::Scan)
    }

    /// Range checks; errors name the problem-file key.
    pub fn validate(&self, model: &Model) -> Result<(), RangeError> {
        if self.variables.is_empty() {
            return Err(RangeError {
                key: "design.variables".into(),
                value: f64::NAN,
                allowed: format!("at least one of {}", Param::all_names()),
                reason: "no design variable".into(),
            });
        }
        for v in &self.variables {
            let key = format!("design.variables.{}", v.param.name());
            check_ordered(&key, v.lower, v.upper, true)?;
            for x in [v.lower, v.upper] {
                model.with(v.param, x).validate().map_err(|e| RangeError {
                    key: key.clone(),
                    value: x,
                    allowed: e.allowed.clone(),
                    reason: format!("this bound makes {} invalid: {}", e.key, e.reason),
                })?;
            }
        }
        for (k, w) in [
            ("design.weights.peak_amp", self.weights.peak_amp),
            ("design.weights.jump_width", self.weights.jump_width),
            ("design.weights.impact_width", self.weights.impact_width),
        ] {
            c(k, w, |v| v >= 0.0, "weights >= 0")?;
        }
        let cons = &self.constraints;
        for (k, v) in [
            ("design.peak_amp_max", cons.peak_amp_max),
            ("design.contact_margin_min", cons.contact_margin_min),
            ("design.fold_margin_min", cons.fold_margin_min),
        ] {
            if let Some(v) = v {
                c(k, v, |_| true, "a finite number")?;
            }
        }
        self.form.validate("design")?;
        check_count("design.particles", self.particles, 2, 1000)?;
        check_count("design.iterations", self.iterations, 1, 10_000)?;
        check_count("design.sqp_iterations", self.sqp_iterations, 0, 10_000)?;
        c(
            "design.radius",
            self.radius,
            |v| v > 0.0 && v <= 1.0,
            "0 < radius <= 1",
        )?;
        check_count("design.verify_harmonics", self.verify_harmonics, 7, 32)?;
        check_count("design.verify_points", self.verify_points, 3, 101)?;
        check_count("design.candidates", self.candidates, 1, 100)?;
        check_count("design.safe_grid", self.safe_grid, 3, 10_001)?;
        c(
            "design.safe_tol",
            self.safe_tol,
            |v| v >= 1e-12,
            "safe_tol >= 1e-12",
        )?;
        for (k, (nx, ny)) in [
            ("design.map_grid", self.map_grid),
            ("design.chart_grid", self.chart_grid),
        ] {
            check_count(k, nx, 2, 4001)?;
            check_count(k, ny, 2, 4001)?;
        }
        self.tolerances.validate(model, &self.variables)?;
        self.check_work(model)
    }

    /// The work the counts ask for, bounded before any starts (docs/model.md §13): the search's
    /// sweeps in the design form, the safe ranges' over every tolerance scenario in the deciding
    /// form, and the report's map (cells) and chart (one deciding sweep per cell).
    fn check_work(&self, model: &Model) -> Result<(), RangeError> {
        use crate::budget::{check, check_sweeps, point_seconds, POINTS_PER_MAP_CELL};
        let scenarios = crate::design::scenarios::scenarios(&self.tolerances, model).len() as f64;
        let search = (self.particles * self.iterations) as f64;
        check_sweeps("design.particles × design.iterations", search, &self.form)?;
        let deciding = self.deciding_form();
        check_sweeps(
            "design.safe_grid × tolerance scenarios",
            self.safe_grid as f64 * scenarios,
            &deciding,
        )?;
        let cells = (self.map_grid.0 * self.map_grid.1) as f64;
        check(
            "design.map_grid",
            cells,
            cells * POINTS_PER_MAP_CELL * point_seconds(&deciding),
        )?;
        let chart = (self.chart_grid.0 * self.chart_grid.1) as f64;
        check_sweeps("design.chart_grid", chart, &deciding)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default scan and its floor (docs/model.md §11.6): from no lower than the floor, to
    /// no less than twice it; a b outside 0.1 … 2 scans b/2 … 2b.
    #[test]
    fn the_default_scan_is_raised_to_the_floor() {
        let mut d = DesignConfig::defaults();
        assert_eq!(d.b_scan(1.0), (0.1, 2.0));
        assert_eq!(d.b_scan(4.0), (2.0, 8.0));
        d.backlash_floor = Some(BacklashFloor { um: 76.2, b: 0.762 });
        assert_eq!(d.b_scan(1.0), (0.762, 2.0));
        d.backlash_floor = Some(BacklashFloor { um: 250.0, b: 2.5 });
        assert_eq!(d.b_scan(3.0), (2.5, 6.0));
        d.backlash_floor = Some(BacklashFloor { um: 200.0, b: 2.0 });
        assert_eq!(d.b_scan(2.0), (2.0, 4.0));
        d.backlash_floor = Some(BacklashFloor { um: 199.0, b: 1.99 });
        assert_eq!(d.b_scan(2.0), (1.99, 3.98));
        // The bound shown is one that is accepted, also for a floor between two shown digits.
        let f = BacklashFloor {
            um: 76.2004,
            b: 0.762004,
        };
        let e = f.check("k", 0.7, 0.7, false).unwrap_err().to_string();
        assert!(e.contains(">= 0.76201"), "{e}");
        assert!(f.check("k", 0.76201, 0.76201, false).is_ok());
        let f = BacklashFloor { um: 76.2, b: 0.762 };
        assert!(f.check("k", 0.762, 0.762 * (1.0 - 1e-10), false).is_ok());
        let e = f.check("k", 0.7, 0.7, false).unwrap_err().to_string();
        assert!(
            e.contains("k = 0.7") && e.contains("0.76200") && e.contains("76.2 µm"),
            "{e}"
        );
        let e = f.check("k", 70.0, 0.7, true).unwrap_err().to_string();
        assert!(
            e.contains("k = 70") && e.contains(">= gear.backlash_min_um = 76.2 µm"),
            "{e}"
        );
    }
}
