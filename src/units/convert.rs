//! The conversion of a `[gear]` pair to the non-dimensional model, stage by stage in the order
//! of the derivation in docs/model.md §11:
//!
//! ```text
//! stage                derives                               function
//! cone geometry        δ1, δ2, d_ej, R_e, R_m, d_mj, m_mt    cone_geometry
//! torque arms          r_bj = (d_mj/2)·cos αn                torque_arms
//! masses and inertias  m_j, J_j (given, or solid blanks)     masses_and_inertias
//!                      m_e = 1/(r_b1²/J1 + r_b2²/J2)         equivalent_mass
//! mesh stiffness       k_m (given, c_γ·b_F, or ISO 6336-1)   mesh_stiffness
//! ratios               ω_n = √(k_m/m_e), f_n, n_1(Ω=1)       natural_frequency
//!                      μ_j = m_e/m_j                         mass_ratios
//!                      k̄_ji = k_ji/(m_j·ω_n²), ξ_ji          supports
//!                      ξh, c_h = 2ξh·m_e·ω_n                 mesh_damping
//! backlash             j_n,m, b_h, b_c, b = b_h/b_c          backlash
//! static load          k_m·b_c, T2, F_m = T1/r_b1, fpm       static_load
//! static error         fe = E1/b_c, e_l = E_l/b_c            static_error
//!                      α, α_l (given as ratios)              stiffness_variation
//! outputs              Model, Scales, AGMA range             GearPair::convert, agma_check
//! ```
//!
//! The backlash comes before the static load because fpm = F_m/(k_m·b_c) needs the length
//! scale b_c that the backlash sets. Each stage checks the `[gear]` keys it reads, in the order
//! it reads them, and records every quantity it derives, with formula and inputs, in the trace.

use super::agma::{agma_backlash, AgmaCheck};
use super::blank::{self, Frustum};
use super::conversion::{Conversion, LoadCase, Trace};
use super::pair::{
    checked, conflict, first_given, fmt_list, harmonic_list, in_range, integer, key, or_default,
    required, required_in, triple, value_err, GearPair, Range,
};
use super::scales::{BacklashAt, BacklashMeasure, Scales};
use super::stiffness::{self, IsoEstimate, VirtualGears};
use super::{UnitsError, DEFAULT_MESH_DAMPING, DEFAULT_SUPPORT_DAMPING};
use crate::check::shown;
use crate::model::{Harmonic, Model};
use std::f64::consts::PI;

/// The members: index j = 0 is the pinion (subscript 1), j = 1 the gear (subscript 2).
const MEMBERS: [(&str, &str); 2] = [("1", "pinion"), ("2", "gear")];

/// The support directions, shared by both members (docs/model.md §11): x the pinion's radial,
/// y the pinion's axial and z the tangential direction.
const DIRECTIONS: [(&str, &str); 3] = [
    ("x", "x: pinion radial"),
    ("y", "y: pinion axial"),
    ("z", "z: tangential"),
];

impl GearPair {
    /// Validate and convert to the non-dimensional model (docs/model.md §11), in the stages of
    /// the derivation: cone geometry, torque arms, masses and inertias, mesh stiffness, the
    /// frequency, mass and stiffness ratios, backlash, static load, static error, and the
    /// outputs (model, scales, AGMA range).
    ///
    /// Errors name the key as `gear.<key>` with the value and the allowed range; the returned
    /// model passes [`Model::validate`].
    pub fn convert(&self) -> Result<Conversion, UnitsError> {
        let mut tr = Trace::default();
        let input = Inputs::read(self)?;
        let cone = cone_geometry(&input, &mut tr)?;
        let r_b = torque_arms(&input, &cone, &mut tr);
        let inertia = masses_and_inertias(self, &input, &cone, &mut tr)?;
        let m_e = equivalent_mass(&r_b, &inertia, &mut tr);
        let k_m = mesh_stiffness(self, &input, &cone, &mut tr)?;
        let omega_n = natural_frequency(k_m, m_e, &input, &mut tr);
        let [mu1, mu2] = mass_ratios(m_e, &inertia, &mut tr);
        let supports = supports(self, &inertia, omega_n, &mut tr)?;
        let xi_h = mesh_damping(self, m_e, omega_n, &mut tr)?;
        let backlash = backlash(self, &input, &cone, &mut tr)?;
        let load_cases = static_load(self, &r_b, k_m, backlash.b_c, &mut tr)?;
        let (fe, error_harmonics) = static_error(self, backlash.b_c, &mut tr)?;
        let (alpha, stiffness_harmonics) = stiffness_variation(self)?;
        let stiffness_phase_deg = phase("stiffness_phase_deg", self.stiffness_phase_deg)?;
        let error_phase_deg = phase(
            "transmission_error_phase_deg",
            self.transmission_error_phase_deg,
        )?;
        let quality = quality_class(self)?;

        let model = Model {
            b: backlash.b,
            alpha,
            fe,
            fpm: load_cases[0].fpm,
            fpv: 0.0,
            xi_h,
            mu1,
            mu2,
            stiffness_phase_deg,
            error_phase_deg,
            pressure_angle_deg: input.alpha_n,
            pitch_cone_angle_deg: cone.delta[0],
            support_k: supports.k_bar,
            support_xi: supports.xi,
            stiffness_harmonics,
            error_harmonics,
        };
        model.validate().map_err(UnitsError::Model)?;

        let [rb1, rb2] = r_b.m();
        let scales = Scales {
            omega_n_rad_s: omega_n,
            z1: input.z[0],
            z2: input.z[1],
            length_scale_um: backlash.b_c,
            mesh_stiffness_n_per_m: k_m,
            equivalent_mass_kg: m_e,
            base_radius_pinion_m: rb1,
            base_radius_gear_m: rb2,
            masses_kg: inertia.m,
            pressure_angle_deg: input.alpha_n,
            cone_ratio: cone.ratio(),
            module_mm: input.m_et,
            backlash_measure: backlash.measure,
            backlash_at: backlash.at,
        };
        let agma = quality.and_then(|q| agma_check(q, &scales, model.b, &mut tr));

        Ok(Conversion {
            model,
            scales,
            derived: tr.derived,
            load_cases,
            agma,
            warnings: tr.warnings,
            backlash_min_um: self.backlash_min_um,
        })
    }
}

// ---- Cone geometry (docs/model.md §11) ------------------------------------------------------

/// The inputs that fix the geometry (docs/model.md §11): teeth, module, face width, angles.
struct Inputs {
    /// Teeth z1, z2.
    z: [u32; 2],
    /// Outer transverse module m_et, mm.
    m_et: f64,
    /// Face width b_F, mm.
    b_f: f64,
    /// Normal pressure angle αn, degrees.
    alpha_n: f64,
    /// Shaft angle Σ, degrees.
    sigma: f64,
}

impl Inputs {
    /// Read and check `gear.z1`, `z2`, `module_mm`, `pressure_angle_deg`, `shaft_angle_deg`,
    /// `face_width_mm`.
    fn read(g: &GearPair) -> Result<Inputs, UnitsError> {
        let teeth = |k: &str, v: Option<i64>| {
            let z = required(v, k, "number of teeth, an integer >= 5")?;
            integer(k, z, 5..=10_000, "an integer 5 … 10000")
        };
        let z = [teeth("z1", g.z1)?, teeth("z2", g.z2)?];
        let m_et = required_in(
            "module_mm",
            g.module_mm,
            "outer transverse module in mm, > 0",
            Range::Positive,
        )?;
        let alpha_n = required_in(
            "pressure_angle_deg",
            g.pressure_angle_deg,
            "normal pressure angle in degrees, 0 < αn < 45",
            Range::Open(0.0, 45.0),
        )?;
        let sigma = or_default(
            "shaft_angle_deg",
            g.shaft_angle_deg,
            90.0,
            Range::Open(0.0, 180.0),
        )?;
        let b_f = required_in(
            "face_width_mm",
            g.face_width_mm,
            "face width in mm, > 0",
            Range::Positive,
        )?;
        Ok(Inputs {
            z,
            m_et,
            b_f,
            alpha_n,
            sigma,
        })
    }

    /// The teeth z1, z2 as numbers.
    fn zf(&self) -> [f64; 2] {
        [self.z[0] as f64, self.z[1] as f64]
    }
}

/// The cone geometry (docs/model.md §11): lengths in mm, angles in degrees.
struct Cone {
    /// Pitch-cone angles δ1, δ2.
    delta: [f64; 2],
    /// Outer cone distance R_e.
    r_e: f64,
    /// Mean cone distance R_m.
    r_m: f64,
    /// Mean pitch diameters d_m1, d_m2.
    d_m: [f64; 2],
    /// Mean transverse module m_mt.
    m_mt: f64,
}

impl Cone {
    /// R_m/R_e.
    fn ratio(&self) -> f64 {
        self.r_m / self.r_e
    }
}

/// tan δ1 = sin Σ/(z2/z1 + cos Σ), δ2 = Σ − δ1, d_ej = m_et·z_j, R_e = d_e1/(2 sin δ1),
/// R_m = R_e − b_F/2, d_mj = d_ej·R_m/R_e, m_mt = m_et·R_m/R_e. Errors for δ1 ≥ 90° and
/// b_F ≥ R_e; a warning for b_F > R_e/3.
fn cone_geometry(p: &Inputs, tr: &mut Trace) -> Result<Cone, UnitsError> {
    let z = p.zf();
    let s = p.sigma.to_radians();
    // atan2 keeps δ1 in (0°, 180°) for any Σ in (0°, 180°).
    let d1 = tr.push(
        "δ1",
        "pinion pitch-cone angle",
        s.sin().atan2(z[1] / z[0] + s.cos()).to_degrees(),
        "deg",
        "tan δ1 = sin Σ/(z2/z1 + cos Σ)",
        &[("z1", z[0]), ("z2", z[1]), ("Σ [deg]", p.sigma)],
    );
    if d1 >= 90.0 {
        return Err(value_err(
            "shaft_angle_deg",
            p.sigma,
            "a shaft angle with pinion pitch-cone angle δ1 < 90° (z2/z1 + cos Σ > 0)",
            &format!("δ1 = {d1}° for z1 = {}, z2 = {}", p.z[0], p.z[1]),
        ));
    }
    let d2 = tr.push(
        "δ2",
        "gear pitch-cone angle",
        p.sigma - d1,
        "deg",
        "δ2 = Σ − δ1",
        &[("Σ [deg]", p.sigma), ("δ1 [deg]", d1)],
    );
    let mut d_e = [0.0; 2];
    for (j, (n, who)) in MEMBERS.iter().enumerate() {
        d_e[j] = tr.push(
            &format!("d_e{n}"),
            &format!("{who} outer pitch diameter"),
            p.m_et * z[j],
            "mm",
            &format!("d_e{n} = m_et·z{n}"),
            &[("m_et [mm]", p.m_et), (&format!("z{n}"), z[j])],
        );
    }
    let re = tr.push(
        "R_e",
        "outer cone distance",
        d_e[0] / (2.0 * d1.to_radians().sin()),
        "mm",
        "R_e = d_e1/(2·sin δ1)",
        &[("d_e1 [mm]", d_e[0]), ("δ1 [deg]", d1)],
    );
    check_face_width(p.b_f, re, tr)?;
    let rm = tr.push(
        "R_m",
        "mean cone distance",
        re - p.b_f / 2.0,
        "mm",
        "R_m = R_e − b_F/2",
        &[("R_e [mm]", re), ("b_F [mm]", p.b_f)],
    );
    let ratio = rm / re;
    let mut d_m = [0.0; 2];
    for (j, (n, who)) in MEMBERS.iter().enumerate() {
        d_m[j] = tr.push(
            &format!("d_m{n}"),
            &format!("{who} mean pitch diameter"),
            d_e[j] * ratio,
            "mm",
            &format!("d_m{n} = d_e{n}·R_m/R_e"),
            &[
                (&format!("d_e{n} [mm]"), d_e[j]),
                ("R_m [mm]", rm),
                ("R_e [mm]", re),
            ],
        );
    }
    let m_mt = tr.push(
        "m_mt",
        "mean transverse module",
        p.m_et * ratio,
        "mm",
        "m_mt = m_et·R_m/R_e",
        &[("m_et [mm]", p.m_et), ("R_m [mm]", rm), ("R_e [mm]", re)],
    );
    Ok(Cone {
        delta: [d1, d2],
        r_e: re,
        r_m: rm,
        d_m,
        m_mt,
    })
}

/// 0 < b_F < R_e is required; b_F ≤ R_e/3 is the usual design limit (a warning).
fn check_face_width(face: f64, re: f64, tr: &mut Trace) -> Result<(), UnitsError> {
    if face >= re {
        return Err(value_err(
            "face_width_mm",
            face,
            &format!(
                "0 < face_width_mm < R_e = {} mm (usually ≤ R_e/3 = {} mm)",
                shown(re),
                shown(re / 3.0)
            ),
            "face width not below the outer cone distance",
        ));
    }
    if face > re / 3.0 {
        tr.warn(format!(
            "gear.face_width_mm = {face} exceeds R_e/3 = {} mm, the usual design limit for \
             bevel gears",
            re / 3.0
        ));
    }
    Ok(())
}

// ---- Torque arms (docs/model.md §11) --------------------------------------------------------

/// The torque arms of the mesh force, r_b1 and r_b2, in mm.
struct TorqueArms {
    mm: [f64; 2],
}

impl TorqueArms {
    /// r_b1, r_b2 in m.
    fn m(&self) -> [f64; 2] {
        [self.mm[0] * 1e-3, self.mm[1] * 1e-3]
    }
}

/// r_bj = (d_mj/2)·cos αn: the base radius at the mean cone distance, the arm of the
/// tangential component Fn·a3 = Fn·cos αn of the mesh force.
fn torque_arms(p: &Inputs, cone: &Cone, tr: &mut Trace) -> TorqueArms {
    let ca = p.alpha_n.to_radians().cos();
    let mut mm = [0.0; 2];
    for (j, (n, who)) in MEMBERS.iter().enumerate() {
        mm[j] = tr.push(
            &format!("r_b{n}"),
            &format!("{who} base radius at the mean cone distance"),
            cone.d_m[j] / 2.0 * ca,
            "mm",
            &format!("r_b{n} = (d_m{n}/2)·cos αn"),
            &[
                (&format!("d_m{n} [mm]"), cone.d_m[j]),
                ("αn [deg]", p.alpha_n),
            ],
        );
    }
    TorqueArms { mm }
}

// ---- Masses and inertias (docs/model.md §11) ------------------------------------------------

/// Translating masses and polar moments of inertia of pinion and gear.
struct Inertia {
    /// m1, m2, kg.
    m: [f64; 2],
    /// J1, J2, kg·m².
    j: [f64; 2],
}

impl Inertia {
    /// From `[m1, m2, J1, J2]`.
    fn of([m1, m2, j1, j2]: [f64; 4]) -> Inertia {
        Inertia {
            m: [m1, m2],
            j: [j1, j2],
        }
    }
}

/// The four quantities m1, m2, J1, J2: symbol, symbol of the blank estimate, name, unit.
const MASSES: [(&str, &str, &str, &str); 4] = [
    ("m1", "m_b1", "pinion translating mass", "kg"),
    ("m2", "m_b2", "gear translating mass", "kg"),
    ("J1", "J_b1", "pinion polar moment of inertia", "kg·m²"),
    ("J2", "J_b2", "gear polar moment of inertia", "kg·m²"),
];

/// m_j and J_j: the four given `mass_*`/`inertia_*` keys, or solid blanks of `density_kg_m3`
/// plus the `added_*` keys (never both).
fn masses_and_inertias(
    g: &GearPair,
    p: &Inputs,
    cone: &Cone,
    tr: &mut Trace,
) -> Result<Inertia, UnitsError> {
    let given = [
        ("mass_pinion_kg", g.mass_pinion_kg),
        ("mass_gear_kg", g.mass_gear_kg),
        ("inertia_pinion_kg_m2", g.inertia_pinion_kg_m2),
        ("inertia_gear_kg_m2", g.inertia_gear_kg_m2),
    ];
    let added = [
        ("added_mass_pinion_kg", g.added_mass_pinion_kg),
        ("added_mass_gear_kg", g.added_mass_gear_kg),
        ("added_inertia_pinion_kg_m2", g.added_inertia_pinion_kg_m2),
        ("added_inertia_gear_kg_m2", g.added_inertia_gear_kg_m2),
    ];
    match g.density_kg_m3 {
        Some(rho) => {
            if let Some((k, v)) = first_given(&given) {
                return Err(conflict(
                    ["density_kg_m3", k],
                    format!(
                        "gear.density_kg_m3 = {} and gear.{k} = {} given (allowed: \
                         either the density, masses and inertias then estimated from solid \
                         blanks, or all four masses and inertias)",
                        shown(rho),
                        shown(v)
                    ),
                ));
            }
            solid_blanks(rho, &added, p, cone, tr)
        }
        None => {
            if let Some((k, v)) = first_given(&added) {
                return Err(conflict(
                    [k, "density_kg_m3"],
                    format!(
                        "gear.{k} = {} given without gear.density_kg_m3 (allowed: the \
                         added_* keys only add to the solid-blank estimate; with given \
                         masses and inertias include them there)",
                        shown(v)
                    ),
                ));
            }
            given_masses(&given, tr)
        }
    }
}

/// The given m1, m2, J1, J2 (all four required, each > 0).
fn given_masses(given: &[(&str, Option<f64>); 4], tr: &mut Trace) -> Result<Inertia, UnitsError> {
    let mut v = [0.0; 4];
    for (x, &(k, value)) in v.iter_mut().zip(given) {
        *x = required_in(
            k,
            value,
            "all four of mass_pinion_kg, mass_gear_kg, inertia_pinion_kg_m2, \
             inertia_gear_kg_m2 (> 0), or density_kg_m3 instead",
            Range::Positive,
        )?;
    }
    for (q, &(s, _, name, unit)) in MASSES.iter().enumerate() {
        tr.push(
            s,
            name,
            v[q],
            unit,
            &format!("given: gear.{}", given[q].0),
            &[],
        );
    }
    Ok(Inertia::of(v))
}

/// Solid pitch-cone frustums of density ρ ([`blank`]) plus the added masses and inertias:
/// m_j = m_bj + added, J_j = J_bj + added.
fn solid_blanks(
    rho: f64,
    added: &[(&str, Option<f64>); 4],
    p: &Inputs,
    cone: &Cone,
    tr: &mut Trace,
) -> Result<Inertia, UnitsError> {
    let rho = in_range("density_kg_m3", rho, Range::Positive)?;
    if cone.delta[1] >= 90.0 {
        return Err(value_err(
            "density_kg_m3",
            rho,
            "the solid-blank estimate needs a gear pitch-cone angle δ2 < 90°",
            &format!("δ2 = {}°", cone.delta[1]),
        ));
    }
    let mut add = [0.0; 4];
    for (a, &(k, v)) in add.iter_mut().zip(added) {
        if let Some(v) = v {
            *a = in_range(k, v, Range::NonNegative)?;
        }
    }
    let mut blanks = Vec::with_capacity(2);
    for (j, &delta) in cone.delta.iter().enumerate() {
        let f = blank::pitch_cone_blank(cone.r_e, p.b_f, delta, rho);
        trace_blank(j, &f, rho, cone.r_e, p.b_f, delta, tr);
        blanks.push(f);
    }
    let est = [
        blanks[0].mass_kg,
        blanks[1].mass_kg,
        blanks[0].inertia_kg_m2,
        blanks[1].inertia_kg_m2,
    ];
    let mut v = [0.0; 4];
    for (q, &(s, s_b, name, unit)) in MASSES.iter().enumerate() {
        v[q] = tr.push(
            s,
            name,
            est[q] + add[q],
            unit,
            &format!("{s} = {s_b} + {}", added[q].0),
            &[
                (&format!("{s_b} [{unit}]"), est[q]),
                (&format!("added [{unit}]"), add[q]),
            ],
        );
    }
    Ok(Inertia::of(v))
}

/// The trace of the frustum blank `f` of member `j` (pitch-cone angle `delta`).
fn trace_blank(j: usize, f: &Frustum, rho: f64, re: f64, face: f64, delta: f64, tr: &mut Trace) {
    let (n, who) = MEMBERS[j];
    let (ri, ro, h) = (f.r_inner_m * 1e3, f.r_outer_m * 1e3, f.length_m * 1e3);
    tr.push(
        &format!("r_i{n}"),
        &format!("{who} blank radius at the inner cone distance"),
        ri,
        "mm",
        "r_i = (R_e − b_F)·sin δ",
        &[("R_e [mm]", re), ("b_F [mm]", face), ("δ [deg]", delta)],
    );
    tr.push(
        &format!("r_e{n}"),
        &format!("{who} blank radius at the outer cone distance"),
        ro,
        "mm",
        "r_e = R_e·sin δ",
        &[("R_e [mm]", re), ("δ [deg]", delta)],
    );
    tr.push(
        &format!("h{n}"),
        &format!("{who} blank axial length"),
        h,
        "mm",
        "h = b_F·cos δ",
        &[("b_F [mm]", face), ("δ [deg]", delta)],
    );
    let dims = [
        ("ρ [kg/m³]", rho),
        ("h [mm]", h),
        ("r_i [mm]", ri),
        ("r_e [mm]", ro),
    ];
    tr.push(
        &format!("m_b{n}"),
        &format!("{who} solid frustum blank mass"),
        f.mass_kg,
        "kg",
        "m_b = ρ·π·h·(r_i² + r_i·r_e + r_e²)/3",
        &dims,
    );
    tr.push(
        &format!("J_b{n}"),
        &format!("{who} solid frustum blank inertia"),
        f.inertia_kg_m2,
        "kg·m²",
        "J_b = ρ·π·h/10·(r_e⁵ − r_i⁵)/(r_e − r_i)",
        &dims,
    );
}

/// m_e = 1/(r_b1²/J1 + r_b2²/J2).
fn equivalent_mass(r_b: &TorqueArms, inertia: &Inertia, tr: &mut Trace) -> f64 {
    let [rb1, rb2] = r_b.m();
    let [j1, j2] = inertia.j;
    tr.push(
        "m_e",
        "equivalent mesh mass",
        1.0 / (rb1 * rb1 / j1 + rb2 * rb2 / j2),
        "kg",
        "m_e = 1/(r_b1²/J1 + r_b2²/J2)",
        &[
            ("r_b1 [mm]", r_b.mm[0]),
            ("J1 [kg·m²]", j1),
            ("r_b2 [mm]", r_b.mm[1]),
            ("J2 [kg·m²]", j2),
        ],
    )
}

// ---- Mesh stiffness (docs/model.md §11) -----------------------------------------------------

/// k_m in N/m: given (`mesh_stiffness_n_per_m`), per unit face width
/// (`mesh_stiffness_n_per_mm_um`, k_m = c_γ·b_F), or estimated (`mesh_stiffness = "iso"`);
/// exactly one of the three.
fn mesh_stiffness(
    g: &GearPair,
    p: &Inputs,
    cone: &Cone,
    tr: &mut Trace,
) -> Result<f64, UnitsError> {
    one_mesh_stiffness_key(g)?;
    if g.mesh_stiffness.is_none() {
        let iso_only = [
            ("profile_shift_pinion", g.profile_shift_pinion),
            ("profile_shift_gear", g.profile_shift_gear),
            ("addendum_coefficient", g.addendum_coefficient),
            ("rack_dedendum_coefficient", g.rack_dedendum_coefficient),
        ];
        if let Some((k, v)) = first_given(&iso_only) {
            return Err(conflict(
                [k, "mesh_stiffness"],
                format!(
                    "gear.{k} = {} given without gear.mesh_stiffness (allowed: only with \
                     the estimate mesh_stiffness = \"iso\", which uses it)",
                    shown(v)
                ),
            ));
        }
    }
    if let Some(k) = g.mesh_stiffness_n_per_m {
        let k = in_range("mesh_stiffness_n_per_m", k, Range::Positive)?;
        Ok(tr.push(
            "k_m",
            "mean mesh stiffness",
            k,
            "N/m",
            "given: gear.mesh_stiffness_n_per_m",
            &[],
        ))
    } else if let Some(c) = g.mesh_stiffness_n_per_mm_um {
        let c = in_range("mesh_stiffness_n_per_mm_um", c, Range::Positive)?;
        Ok(tr.push(
            "k_m",
            "mean mesh stiffness",
            c * p.b_f * 1e6,
            "N/m",
            "k_m = c_γ·b_F (N/(mm·µm)·mm = 10⁶ N/m)",
            &[("c_γ [N/(mm·µm)]", c), ("b_F [mm]", p.b_f)],
        ))
    } else if let Some(method) = &g.mesh_stiffness {
        iso_mesh_stiffness(g, method, p, cone, tr)
    } else {
        Err(UnitsError::Missing {
            key: key("mesh_stiffness_n_per_m"),
            needed: "one of gear.mesh_stiffness_n_per_m, gear.mesh_stiffness_n_per_mm_um, \
                     gear.mesh_stiffness = \"iso\""
                .into(),
        })
    }
}

/// At most one of the three mesh-stiffness keys.
fn one_mesh_stiffness_key(g: &GearPair) -> Result<(), UnitsError> {
    let given: Vec<(String, String)> = [
        (
            "mesh_stiffness_n_per_m",
            g.mesh_stiffness_n_per_m.map(shown),
        ),
        (
            "mesh_stiffness_n_per_mm_um",
            g.mesh_stiffness_n_per_mm_um.map(shown),
        ),
        (
            "mesh_stiffness",
            g.mesh_stiffness.as_ref().map(|v| format!("{v:?}")),
        ),
    ]
    .into_iter()
    .filter_map(|(k, v)| v.map(|v| (key(k), v)))
    .collect();
    if given.len() <= 1 {
        return Ok(());
    }
    Err(UnitsError::Conflict {
        keys: given.iter().map(|p| p.0.clone()).collect(),
        reason: format!(
            "{} given (allowed: exactly one of gear.mesh_stiffness_n_per_m, \
             gear.mesh_stiffness_n_per_mm_um, gear.mesh_stiffness = \"iso\")",
            given
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })
}

/// `mesh_stiffness = "iso"`: ISO 6336-1's single stiffness on the virtual cylindrical gears at
/// the mean point ([`stiffness`]), with profile shifts x1, x2, addendum h_a* and basic-rack
/// dedendum h_fP/m.
fn iso_mesh_stiffness(
    g: &GearPair,
    method: &str,
    p: &Inputs,
    cone: &Cone,
    tr: &mut Trace,
) -> Result<f64, UnitsError> {
    if method != "iso" {
        return Err(value_err(
            "mesh_stiffness",
            format!("{method:?}"),
            "\"iso\" (or give mesh_stiffness_n_per_m or mesh_stiffness_n_per_mm_um)",
            "unknown estimate",
        ));
    }
    if cone.delta[1] >= 90.0 {
        return Err(value_err(
            "mesh_stiffness",
            "\"iso\"",
            "the virtual-gear estimate needs a gear pitch-cone angle δ2 < 90°",
            &format!("δ2 = {}°", cone.delta[1]),
        ));
    }
    let shift = Range::Closed(-1.0, 1.0);
    let x = [
        or_default("profile_shift_pinion", g.profile_shift_pinion, 0.0, shift)?,
        or_default("profile_shift_gear", g.profile_shift_gear, 0.0, shift)?,
    ];
    let coefficient = Range::OpenClosed(0.0, 2.0);
    let ha = or_default(
        "addendum_coefficient",
        g.addendum_coefficient,
        1.0,
        coefficient,
    )?;
    let hfp = or_default(
        "rack_dedendum_coefficient",
        g.rack_dedendum_coefficient,
        1.25,
        coefficient,
    )?;
    let vg = stiffness::virtual_gears(p.zf(), cone.delta, cone.d_m, cone.m_mt, p.alpha_n, ha, x);
    trace_virtual_gears(&vg, p, cone, ha, x, tr);
    if !(vg.eps_alpha.is_finite() && vg.eps_alpha > 0.0) {
        return Err(value_err(
            "mesh_stiffness",
            "\"iso\"",
            "a geometry with a positive virtual contact ratio",
            &format!("ε_vα = {}", vg.eps_alpha),
        ));
    }
    if vg.eps_alpha < 1.2 {
        tr.warn(format!(
            "mesh_stiffness = \"iso\": virtual contact ratio ε_vα = {} is below 1.2, \
             outside the range of the c_γ formula",
            vg.eps_alpha
        ));
    }
    let est = stiffness::iso_estimate(vg, x, hfp, p.alpha_n, p.b_f);
    Ok(trace_iso_estimate(&est, x, hfp, p, tr))
}

/// The trace of the virtual gears: z_vj, d_vj, d_vaj, d_vbj, a_v, g_vα, ε_vα.
fn trace_virtual_gears(
    vg: &VirtualGears,
    p: &Inputs,
    cone: &Cone,
    ha: f64,
    x: [f64; 2],
    tr: &mut Trace,
) {
    let (z, m_mt, alpha_n) = (p.zf(), cone.m_mt, p.alpha_n);
    for (j, (n, _)) in MEMBERS.iter().enumerate() {
        let delta = (format!("δ{n} [deg]"), cone.delta[j]);
        let d_v = (format!("d_v{n} [mm]"), vg.d_v[j]);
        tr.push(
            &format!("z_v{n}"),
            "virtual number of teeth",
            vg.z_v[j],
            "-",
            &format!("z_v{n} = z{n}/cos δ{n}"),
            &[(&format!("z{n}"), z[j]), (&delta.0, delta.1)],
        );
        tr.push(
            &format!("d_v{n}"),
            "virtual reference diameter",
            vg.d_v[j],
            "mm",
            &format!("d_v{n} = d_m{n}/cos δ{n}"),
            &[(&format!("d_m{n} [mm]"), cone.d_m[j]), (&delta.0, delta.1)],
        );
        tr.push(
            &format!("d_va{n}"),
            "virtual tip diameter",
            vg.d_va[j],
            "mm",
            &format!("d_va{n} = d_v{n} + 2·m_mt·(h_a* + x{n})"),
            &[
                (&d_v.0, d_v.1),
                ("m_mt [mm]", m_mt),
                ("h_a*", ha),
                (&format!("x{n}"), x[j]),
            ],
        );
        tr.push(
            &format!("d_vb{n}"),
            "virtual base diameter",
            vg.d_vb[j],
            "mm",
            &format!("d_vb{n} = d_v{n}·cos αn"),
            &[(&d_v.0, d_v.1), ("αn [deg]", alpha_n)],
        );
    }
    tr.push(
        "a_v",
        "virtual centre distance",
        vg.a_v,
        "mm",
        "a_v = (d_v1 + d_v2)/2",
        &[("d_v1 [mm]", vg.d_v[0]), ("d_v2 [mm]", vg.d_v[1])],
    );
    tr.push(
        "g_vα",
        "virtual length of the path of contact",
        vg.g_alpha,
        "mm",
        "g_vα = ½·[√(d_va1² − d_vb1²) + √(d_va2² − d_vb2²)] − a_v·sin αn",
        &[
            ("d_va1 [mm]", vg.d_va[0]),
            ("d_vb1 [mm]", vg.d_vb[0]),
            ("d_va2 [mm]", vg.d_va[1]),
            ("d_vb2 [mm]", vg.d_vb[1]),
            ("a_v [mm]", vg.a_v),
            ("αn [deg]", alpha_n),
        ],
    );
    tr.push(
        "ε_vα",
        "virtual transverse contact ratio",
        vg.eps_alpha,
        "-",
        "ε_vα = g_vα/(π·m_mt·cos αn)",
        &[
            ("g_vα [mm]", vg.g_alpha),
            ("m_mt [mm]", m_mt),
            ("αn [deg]", alpha_n),
        ],
    );
}

/// The trace of the ISO 6336-1 estimate: q′, c′_th, C_B, c′, c_γ and k_m (returned, N/m).
fn trace_iso_estimate(est: &IsoEstimate, x: [f64; 2], hfp: f64, p: &Inputs, tr: &mut Trace) -> f64 {
    let vg = &est.virtual_gears;
    tr.push(
        "q′",
        "minimum tooth-pair flexibility (ISO 6336-1)",
        est.q_prime,
        "mm·µm/N",
        "q′ = C1 + C2/z_v1 + C3/z_v2 + C4·x1 + C5·x1/z_v1 + C6·x2 + C7·x2/z_v2 + C8·x1² \
         + C9·x2²",
        &[
            ("z_v1", vg.z_v[0]),
            ("z_v2", vg.z_v[1]),
            ("x1", x[0]),
            ("x2", x[1]),
        ],
    );
    tr.push(
        "c′_th",
        "theoretical single stiffness",
        est.c_th,
        "N/(mm·µm)",
        "c′_th = 1/q′",
        &[("q′ [mm·µm/N]", est.q_prime)],
    );
    tr.push(
        "C_B",
        "basic rack factor",
        est.c_b,
        "-",
        "C_B = [1 + 0.5·(1.2 − h_fP/m)]·[1 − 0.02·(20° − αn)]",
        &[("h_fP/m", hfp), ("αn [deg]", p.alpha_n)],
    );
    tr.push(
        "c′",
        "single stiffness",
        est.c_prime,
        "N/(mm·µm)",
        "c′ = c′_th·C_M·C_R·C_B (C_M = 0.8, C_R = 1, cos β = 1)",
        &[("c′_th [N/(mm·µm)]", est.c_th), ("C_B", est.c_b)],
    );
    tr.push(
        "c_γ",
        "mesh stiffness per unit face width",
        est.c_gamma,
        "N/(mm·µm)",
        "c_γ = c′·(0.75·ε_vα + 0.25)",
        &[("c′ [N/(mm·µm)]", est.c_prime), ("ε_vα", vg.eps_alpha)],
    );
    tr.push(
        "k_m",
        "mean mesh stiffness (ISO 6336-1 single stiffness on the virtual gears)",
        est.k_m_n_per_m,
        "N/m",
        "k_m = c_γ·b_F",
        &[("c_γ [N/(mm·µm)]", est.c_gamma), ("b_F [mm]", p.b_f)],
    )
}

// ---- Mass, frequency and stiffness ratios (docs/model.md §11) -------------------------------

/// ω_n = √(k_m/m_e), with f_n = ω_n/2π and the pinion speed n_1 = 60·f_n/z1 at which Ω = 1.
fn natural_frequency(k_m: f64, m_e: f64, p: &Inputs, tr: &mut Trace) -> f64 {
    let z1 = p.zf()[0];
    let wn = tr.push(
        "ω_n",
        "mesh natural frequency",
        (k_m / m_e).sqrt(),
        "rad/s",
        "ω_n = √(k_m/m_e)",
        &[("k_m [N/m]", k_m), ("m_e [kg]", m_e)],
    );
    tr.push(
        "f_n",
        "mesh natural frequency",
        wn / (2.0 * PI),
        "Hz",
        "f_n = ω_n/2π",
        &[("ω_n [rad/s]", wn)],
    );
    tr.push(
        "n_1(Ω=1)",
        "pinion speed at which the mesh frequency equals f_n",
        60.0 * wn / (2.0 * PI) / z1,
        "rpm",
        "n_1 = 60·f_n/z1",
        &[("ω_n [rad/s]", wn), ("z1", z1)],
    );
    wn
}

/// μ_j = m_e/m_j.
fn mass_ratios(m_e: f64, inertia: &Inertia, tr: &mut Trace) -> [f64; 2] {
    let mut mu = [0.0; 2];
    for (j, (n, who)) in MEMBERS.iter().enumerate() {
        mu[j] = tr.push(
            &format!("μ{n}"),
            &format!("{who} mass ratio"),
            m_e / inertia.m[j],
            "-",
            &format!("μ{n} = m_e/m{n}"),
            &[("m_e [kg]", m_e), (&format!("m{n} [kg]"), inertia.m[j])],
        );
    }
    mu
}

/// The supports in the model: stiffness ratios and damping ratios, `[pinion, gear]` × `[x, y, z]`.
struct Supports {
    k_bar: [[f64; 3]; 2],
    xi: [[f64; 3]; 2],
}

/// k̄_ji = k_ji/(m_j·ω_n²) in the global directions x, y, z shared by both members, and the
/// damping ratios ξ_ji (default 0.01).
fn supports(
    g: &GearPair,
    inertia: &Inertia,
    wn: f64,
    tr: &mut Trace,
) -> Result<Supports, UnitsError> {
    let stiffness = |k: &str, v: &Option<Vec<f64>>, member: &str| {
        let needed = format!("[x, y, z] support stiffness of the {member} in N/m, each > 0");
        triple(k, required(v.as_deref(), k, &needed)?, Range::Positive)
    };
    let damping = |k: &str, v: &Option<Vec<f64>>| match v {
        Some(v) => triple(k, v, Range::NonNegative),
        None => Ok([DEFAULT_SUPPORT_DAMPING; 3]),
    };
    let k = [
        stiffness(
            "support_stiffness_pinion_n_per_m",
            &g.support_stiffness_pinion_n_per_m,
            "pinion",
        )?,
        stiffness(
            "support_stiffness_gear_n_per_m",
            &g.support_stiffness_gear_n_per_m,
            "gear",
        )?,
    ];
    let xi = [
        damping(
            "support_damping_ratio_pinion",
            &g.support_damping_ratio_pinion,
        )?,
        damping("support_damping_ratio_gear", &g.support_damping_ratio_gear)?,
    ];
    let mut k_bar = [[0.0; 3]; 2];
    for (j, (n, who)) in MEMBERS.iter().enumerate() {
        let m = inertia.m[j];
        for (i, (dir, direction)) in DIRECTIONS.iter().enumerate() {
            k_bar[j][i] = tr.push(
                &format!("k̄_{n}{dir}"),
                &format!("{who} support stiffness ratio ({direction})"),
                k[j][i] / (m * wn * wn),
                "-",
                &format!("k̄_{n}{dir} = k_{n}{dir}/(m{n}·ω_n²)"),
                &[
                    (&format!("k_{n}{dir} [N/m]"), k[j][i]),
                    (&format!("m{n} [kg]"), m),
                    ("ω_n [rad/s]", wn),
                ],
            );
        }
    }
    Ok(Supports { k_bar, xi })
}

/// ξh (default 0.05), traced with the physical c_h = 2·ξh·m_e·ω_n.
fn mesh_damping(g: &GearPair, m_e: f64, wn: f64, tr: &mut Trace) -> Result<f64, UnitsError> {
    let xi_h = or_default(
        "mesh_damping_ratio",
        g.mesh_damping_ratio,
        DEFAULT_MESH_DAMPING,
        Range::NonNegative,
    )?;
    tr.push(
        "c_h",
        "mesh damping coefficient",
        2.0 * xi_h * m_e * wn,
        "N·s/m",
        "c_h = 2·ξh·m_e·ω_n",
        &[("ξh", xi_h), ("m_e [kg]", m_e), ("ω_n [rad/s]", wn)],
    );
    Ok(xi_h)
}

// ---- Backlash (docs/model.md §11) -----------------------------------------------------------

/// The backlash in the model: the user's measure, the length scale and b.
struct Backlash {
    measure: BacklashMeasure,
    at: BacklashAt,
    /// Length scale b_c, µm.
    b_c: f64,
    /// b = b_h/b_c.
    b: f64,
}

/// j_n,m = j·[cos αn if circumferential]·[R_m/R_e if at the outer cone], b_h = j_n,m/2,
/// b_c = b_h unless given, b = b_h/b_c.
fn backlash(g: &GearPair, p: &Inputs, cone: &Cone, tr: &mut Trace) -> Result<Backlash, UnitsError> {
    let measure = match &g.backlash_measure {
        None => BacklashMeasure::Normal,
        Some(s) => BacklashMeasure::parse(s).ok_or_else(|| {
            value_err(
                "backlash_measure",
                format!("{s:?}"),
                "\"normal\" or \"circumferential\"",
                "unknown measure",
            )
        })?,
    };
    let at = match &g.backlash_at {
        None => BacklashAt::Outer,
        Some(s) => BacklashAt::parse(s).ok_or_else(|| {
            value_err(
                "backlash_at",
                format!("{s:?}"),
                "\"outer\" or \"mean\"",
                "unknown place",
            )
        })?,
    };
    let j = required_in(
        "backlash_um",
        g.backlash_um,
        "nominal backlash in µm (0 < backlash_um <= 100000, i.e. up to 100 mm), measured as \
         backlash_measure/backlash_at say",
        Range::OpenClosed(0.0, 1e5),
    )?;
    if let Some(jmin) = g.backlash_min_um {
        let jmin = in_range("backlash_min_um", jmin, Range::NonNegative)?;
        if j < jmin {
            return Err(value_err(
                "backlash_um",
                j,
                &format!("backlash_um >= gear.backlash_min_um = {jmin}"),
                "below the stated minimum backlash",
            ));
        }
    }
    let f_measure = measure.normal_factor(p.alpha_n);
    let f_at = at.mean_factor(cone.ratio());
    let jn_mean = tr.push(
        "j_n,m",
        "normal backlash at the mean cone distance",
        j * f_measure * f_at,
        "µm",
        &format!(
            "j_n,m = j·{}·{} (j {} at the {} cone)",
            if f_measure == 1.0 { "1" } else { "cos αn" },
            if f_at == 1.0 { "1" } else { "R_m/R_e" },
            measure.name(),
            at.name()
        ),
        &[
            ("j [µm]", j),
            ("αn [deg]", p.alpha_n),
            ("R_m [mm]", cone.r_m),
            ("R_e [mm]", cone.r_e),
        ],
    );
    let bh = tr.push(
        "b_h",
        "backlash half-width along the line of action",
        jn_mean / 2.0,
        "µm",
        "b_h = j_n,m/2",
        &[("j_n,m [µm]", jn_mean)],
    );
    let b_c = length_scale(g, bh, tr)?;
    let b = tr.push(
        "b",
        "non-dimensional backlash half-width",
        bh / b_c,
        "-",
        "b = b_h/b_c",
        &[("b_h [µm]", bh), ("b_c [µm]", b_c)],
    );
    Ok(Backlash {
        measure,
        at,
        b_c,
        b,
    })
}

/// b_c = `length_scale_um`, by default the nominal backlash half-width b_h (so b = 1).
fn length_scale(g: &GearPair, bh: f64, tr: &mut Trace) -> Result<f64, UnitsError> {
    Ok(match g.length_scale_um {
        Some(v) => {
            let v = in_range("length_scale_um", v, Range::OpenClosed(0.0, 1e5))?;
            tr.push(
                "b_c",
                "length scale",
                v,
                "µm",
                "given: gear.length_scale_um",
                &[],
            )
        }
        None => tr.push(
            "b_c",
            "length scale",
            bh,
            "µm",
            "b_c = b_h (default: nominal b = 1)",
            &[("b_h [µm]", bh)],
        ),
    })
}

// ---- Static load (docs/model.md §11) --------------------------------------------------------

/// fpm = F_m/(k_m·b_c) with F_m = T1/r_b1, for `torque_nm` and each of `load_cases_nm`.
fn static_load(
    g: &GearPair,
    r_b: &TorqueArms,
    k_m: f64,
    b_c: f64,
    tr: &mut Trace,
) -> Result<Vec<LoadCase>, UnitsError> {
    let force_scale = tr.push(
        "k_m·b_c",
        "force scale",
        k_m * b_c * 1e-6,
        "N",
        "k_m·b_c",
        &[("k_m [N/m]", k_m), ("b_c [µm]", b_c)],
    );
    let t1 = required_in(
        "torque_nm",
        g.torque_nm,
        "pinion torque in N·m, >= 0",
        Range::NonNegative,
    )?;
    let [rb1, rb2] = r_b.m();
    // F_m = m_e·(r_b1·T1/J1 + r_b2·T2/J2) with the static gear torque T2 = T1·r_b2/r_b1:
    //     = m_e·(T1/r_b1)·(r_b1²/J1 + r_b2²/J2) = T1/r_b1.
    tr.push(
        "T2",
        "gear torque in static equilibrium",
        t1 * rb2 / rb1,
        "N·m",
        "T2 = T1·r_b2/r_b1",
        &[
            ("T1 [N·m]", t1),
            ("r_b1 [mm]", r_b.mm[0]),
            ("r_b2 [mm]", r_b.mm[1]),
        ],
    );
    let fm = tr.push(
        "F_m",
        "static mesh force along the line of action",
        t1 / rb1,
        "N",
        "F_m = m_e·(r_b1·T1/J1 + r_b2·T2/J2) = T1/r_b1",
        &[("T1 [N·m]", t1), ("r_b1 [mm]", r_b.mm[0])],
    );
    let fpm = tr.push(
        "fpm",
        "non-dimensional static load",
        fm / force_scale,
        "-",
        "fpm = F_m/(k_m·b_c)",
        &[("F_m [N]", fm), ("k_m [N/m]", k_m), ("b_c [µm]", b_c)],
    );
    let mut load_cases = vec![LoadCase { torque_nm: t1, fpm }];
    for (n, &t) in g.load_cases_nm.iter().flatten().enumerate() {
        if !(t.is_finite() && t >= 0.0) {
            return Err(value_err(
                "load_cases_nm",
                fmt_list(g.load_cases_nm.as_deref().unwrap_or(&[])),
                "torques in N·m, each >= 0",
                &format!("entry {n} is out of range"),
            ));
        }
        let fpm = tr.push(
            &format!("fpm[{}]", n + 1),
            "non-dimensional static load of a load case",
            t / rb1 / force_scale,
            "-",
            "fpm = (T/r_b1)/(k_m·b_c)",
            &[
                ("T [N·m]", t),
                ("r_b1 [mm]", r_b.mm[0]),
                ("k_m [N/m]", k_m),
                ("b_c [µm]", b_c),
            ],
        );
        load_cases.push(LoadCase { torque_nm: t, fpm });
    }
    Ok(load_cases)
}

// ---- Static transmission error and stiffness variation (docs/model.md §11) ------------------

/// fe = E1/b_c and the higher harmonics e_l = E_l/b_c with their phases.
fn static_error(
    g: &GearPair,
    b_c: f64,
    tr: &mut Trace,
) -> Result<(f64, Vec<Harmonic>), UnitsError> {
    let e1 = required_in(
        "transmission_error_um",
        g.transmission_error_um,
        "first-harmonic static transmission error amplitude in µm, >= 0",
        Range::NonNegative,
    )?;
    let fe = tr.push(
        "fe",
        "non-dimensional static transmission error (first harmonic)",
        e1 / b_c,
        "-",
        "fe = E1/b_c",
        &[("E1 [µm]", e1), ("b_c [µm]", b_c)],
    );
    let higher = harmonic_list(
        "transmission_error_harmonics_um",
        &g.transmission_error_harmonics_um,
        "transmission_error_harmonic_phases_deg",
        &g.transmission_error_harmonic_phases_deg,
    )?;
    let mut harmonics = Vec::with_capacity(higher.len());
    for (l, (e_l, phase_deg)) in (2..).zip(higher) {
        let amplitude = tr.push(
            &format!("e_{l}"),
            "non-dimensional static transmission error harmonic",
            e_l / b_c,
            "-",
            &format!("e_{l} = E_{l}/b_c"),
            &[(&format!("E_{l} [µm]"), e_l), ("b_c [µm]", b_c)],
        );
        harmonics.push(Harmonic {
            amplitude,
            phase_deg,
        });
    }
    Ok((fe, harmonics))
}

/// The relative mesh-stiffness variation α (≥ 0) and its higher harmonics α_l with phases;
/// already non-dimensional.
fn stiffness_variation(g: &GearPair) -> Result<(f64, Vec<Harmonic>), UnitsError> {
    let alpha = checked(
        "stiffness_variation",
        required(
            g.stiffness_variation,
            "stiffness_variation",
            "first-harmonic relative mesh-stiffness variation α, >= 0",
        )?,
        |v| v >= 0.0,
        "stiffness_variation >= 0 (with kh(τ) > 0)",
    )?;
    let harmonics = harmonic_list(
        "stiffness_harmonics",
        &g.stiffness_harmonics,
        "stiffness_harmonic_phases_deg",
        &g.stiffness_harmonic_phases_deg,
    )?
    .into_iter()
    .map(|(amplitude, phase_deg)| Harmonic {
        amplitude,
        phase_deg,
    })
    .collect();
    Ok((alpha, harmonics))
}

/// A phase in degrees (default 0).
fn phase(k: &str, v: Option<f64>) -> Result<f64, UnitsError> {
    or_default(k, v, 0.0, Range::Angle)
}

// ---- Outputs: the AGMA range (docs/model.md §11) --------------------------------------------

/// The AGMA quality class, if given (3 … 13).
fn quality_class(g: &GearPair) -> Result<Option<u32>, UnitsError> {
    g.quality_class
        .map(|q| {
            integer(
                "quality_class",
                q,
                3..=13,
                "an AGMA quality class, integer 3 … 13",
            )
        })
        .transpose()
}

/// The AGMA recommended backlash range for quality class `quality` in model b (taken as
/// normal backlash at the outer cone), traced; warnings when b lies outside it or the module
/// outside the table.
fn agma_check(quality: u32, scales: &Scales, b: f64, tr: &mut Trace) -> Option<AgmaCheck> {
    let (m_et, ratio, bc) = (scales.module_mm, scales.cone_ratio, scales.length_scale_um);
    let Some(range) = agma_backlash(m_et, quality) else {
        tr.warn(format!(
            "gear.quality_class: module {m_et} mm (P = {:.3}/in) is outside the AGMA \
             backlash table",
            25.4 / m_et
        ));
        return None;
    };
    let check = AgmaCheck::new(range, scales);
    tr.push(
        "P",
        "diametral pitch (AGMA table row)",
        check.range.diametral_pitch,
        "1/in",
        "P = 25.4/m_et",
        &[("m_et [mm]", m_et)],
    );
    for (end, which, b_end, um) in [
        ("min", "smallest", check.b_min, check.range.min_um),
        ("max", "largest", check.b_max, check.range.max_um),
    ] {
        tr.push(
            &format!("b_AGMA,{end}"),
            &format!("model b of the {which} AGMA recommended backlash (normal, outer cone)"),
            b_end,
            "-",
            "b = (j·R_m/R_e/2)/b_c",
            &[("j [µm]", um), ("R_m/R_e", ratio), ("b_c [µm]", bc)],
        );
    }
    if !check.contains_b(b) {
        tr.warn(format!(
            "gear.backlash_um: the nominal backlash (b = {b}) is outside the AGMA \
             recommended range {:.1}–{:.1} µm (normal, outer cone; b = {:.4}–{:.4}) \
             for P = {:.3}/in, quality class {quality}",
            check.range.min_um,
            check.range.max_um,
            check.b_min,
            check.b_max,
            check.range.diametral_pitch
        ));
    }
    Some(check)
}
