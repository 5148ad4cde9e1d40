//! Time-domain integration (docs/model.md §2, §5, §6), each test against an independent truth:
//! the linear frequency response and the eigenvalues of the linear 14×14 state matrix, both
//! assembled here from the equations of motion; the exact piecewise-linear solution of free
//! flight and contact (matrix exponentials, switching times by bisection); the first-order
//! harmonic balance where it is exact (α = 0, no impact); Hill's method; plain integration as the
//! truth for the accelerated steady state.

mod common;

use gearopt::hbm::{Form, Hbm};
use gearopt::impact::Impact;
use gearopt::model::Model;
use gearopt::response::{sweep, SweepPoint};
use gearopt::timedomain::*;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64 as C;
use std::f64::consts::PI;

/// Direction cosines, mass ratios and signs straight from docs/model.md §1–2.
fn geometry(m: &Model) -> ([f64; 3], [f64; 2], [f64; 2]) {
    let an = m.pressure_angle_deg.to_radians();
    let d1 = m.pitch_cone_angle_deg.to_radians();
    (
        [an.sin() * d1.cos(), an.sin() * d1.sin(), an.cos()],
        [m.mu1, m.mu2],
        [1.0, -1.0],
    )
}

/// The linear system of one contact mode (`mode` = 1 drive, 0 gap, −1 back; kh = 1, no dynamic
/// forcing) as an augmented 15×15 matrix `[[A, c], [0, 0]]`: `y' = A·y + c`.
fn mode_matrix(m: &Model, mode: i32) -> DMatrix<f64> {
    let (a, mu, s) = geometry(m);
    let kc = if mode == 0 { 0.0 } else { 1.0 };
    let shift = -(mode as f64) * m.b; // p = kc·λ + shift + 2ξh·λ'
    let ch = 2.0 * m.xi_h;
    let mw = 1.0 + m.mu1 + m.mu2;
    let mut g = DMatrix::zeros(15, 15);
    for j in 0..2 {
        for d in 0..3 {
            let r = 3 * j + d;
            let kk = m.support_k[j][d];
            let c = 2.0 * m.support_xi[j][d] * kk.sqrt();
            let w = s[j] * a[d] * mu[j];
            g[(r, 7 + r)] = 1.0;
            g[(7 + r, r)] = -kk;
            g[(7 + r, 7 + r)] = -c;
            g[(7 + r, 6)] = -w * kc;
            g[(7 + r, 13)] = -w * ch;
            g[(7 + r, 14)] = -w * shift;
            g[(13, r)] = -s[j] * a[d] * kk;
            g[(13, 7 + r)] = -s[j] * a[d] * c;
        }
    }
    g[(6, 13)] = 1.0;
    g[(13, 6)] = -mw * kc;
    g[(13, 13)] = -mw * ch;
    g[(13, 14)] = m.fpm - mw * shift;
    g
}

/// Eigenvalues of the 14×14 block A.
fn state_eigenvalues(m: &Model, mode: i32) -> Vec<C> {
    let g = mode_matrix(m, mode);
    g.view((0, 0), (14, 14))
        .into_owned()
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect()
}

/// Largest distance between two multisets of complex numbers, paired greedily by nearness.
fn match_sets(a: &[C], b: &[C]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mut used = vec![false; b.len()];
    let mut worst: f64 = 0.0;
    for &x in a {
        let (j, d) = b
            .iter()
            .enumerate()
            .filter(|(j, _)| !used[*j])
            .map(|(j, y)| (j, (x - y).norm()))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .expect("same length");
        used[j] = true;
        worst = worst.max(d);
    }
    worst
}

fn multipliers(f: &Floquet) -> Vec<C> {
    f.multipliers.iter().map(|m| m.complex()).collect()
}

fn linear_models() -> Vec<(&'static str, Model)> {
    vec![
        (
            "isotropic",
            Model {
                alpha: 0.0,
                fpm: 5.0,
                fe: 0.02,
                fpv: 0.05,
                error_phase_deg: 30.0,
                ..Model::default()
            },
        ),
        (
            "anisotropic",
            Model {
                alpha: 0.0,
                fpm: 5.0,
                fe: 0.02,
                mu1: 0.3,
                mu2: 0.2,
                support_k: [[0.8, 1.3, 2.1], [1.1, 0.6, 1.7]],
                support_xi: [[0.02, 0.01, 0.03], [0.015, 0.01, 0.025]],
                ..Model::default()
            },
        ),
    ]
}

/// docs/model.md §2 linear limit: steady λ mean, first harmonic, extremes and the whole state equal
/// the analytic frequency response; the Floquet multipliers equal exp(T·s) for the eigenvalues s
/// of the linear 14×14 system (including the five-fold multipliers of the uncoupled isotropic
/// support combinations).
#[test]
fn linear_steady_state_and_floquet_match_analytic() {
    let settings = SteadySettings {
        floquet: true,
        ..SteadySettings::default()
    };
    let (mut worst_resp, mut worst_mult): (f64, f64) = (0.0, 0.0);
    for (name, m) in linear_models() {
        let eig = state_eigenvalues(&m, 1);
        for &w in &[0.3, 0.75, 1.3, 1.9] {
            let r = steady_state(&m, w, &static_state(&m), &settings).expect("steady state");
            let (mean, amp) = common::linear_response(&m, w);
            assert_eq!(r.period, Some(1), "{name} Ω = {w}");
            assert_eq!(r.impact, Impact::None);
            assert_eq!(r.separations_per_period, 0.0);
            let lam = amp[6];
            let dev = [
                r.lambda_mean - mean[6],
                r.lambda_harmonics[1] - lam.re,
                r.lambda_harmonics[2] + lam.im,
                r.lambda_amp - lam.norm(),
                r.lambda_min - (mean[6] - lam.norm()),
                r.lambda_max - (mean[6] + lam.norm()),
            ];
            let mut d = dev.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            // The whole state at τ = 0: q = mean + Re Q, q' = Re(iΩQ).
            for c in 0..7 {
                d = d.max((r.final_state[c] - mean[c] - amp[c].re).abs());
                d = d.max((r.final_state[7 + c] - (C::i() * w * amp[c]).re).abs());
            }
            assert!(d < 1e-7, "{name} Ω = {w}: deviation {d:e} ({dev:?})");
            worst_resp = worst_resp.max(d);
            let f = r.floquet.as_ref().expect("floquet requested");
            let t = 2.0 * PI / w;
            let expect: Vec<C> = eig.iter().map(|s| (s * t).exp()).collect();
            let dm = match_sets(&expect, &multipliers(f));
            assert!(dm < 1e-8, "{name} Ω = {w}: multipliers off by {dm:e}");
            assert!(f.stable);
            worst_mult = worst_mult.max(dm);
        }
    }
    // The plain path (no shooting) reaches the same orbit.
    let (_, m) = &linear_models()[1];
    let plain = SteadySettings {
        accelerate: false,
        ..SteadySettings::default()
    };
    let w = 1.3;
    let r = steady_state(m, w, &static_state(m), &plain).expect("plain steady state");
    let (mean, amp) = common::linear_response(m, w);
    assert!(!r.accelerated && r.period == Some(1));
    assert!((r.lambda_mean - mean[6]).abs() < 1e-7);
    assert!((r.lambda_amp - amp[6].norm()).abs() < 1e-7);
    println!(
        "linear: worst response deviation {worst_resp:.1e}, worst multiplier deviation \
         {worst_mult:.1e}; plain path {} periods, amp deviation {:.1e}",
        r.periods,
        (r.lambda_amp - amp[6].norm()).abs()
    );
}

/// The exact piecewise-linear solution of an unforced model (fpm = fe = fpv = 0, α = 0):
/// matrix exponentials per contact mode, switching times by bisection on the exact solution.
struct Exact {
    g: [DMatrix<f64>; 3],
    b: f64,
}

impl Exact {
    fn new(m: &Model) -> Exact {
        Exact {
            g: [mode_matrix(m, -1), mode_matrix(m, 0), mode_matrix(m, 1)],
            b: m.b,
        }
    }

    fn propagate(&self, mode: i32, z: &DVector<f64>, dt: f64) -> DVector<f64> {
        (&self.g[(mode + 1) as usize] * dt).exp() * z
    }

    /// Margin inside the region of `mode` (negative outside) and the switch it would make.
    fn margin(&self, mode: i32, lam: f64) -> (f64, Switch, i32) {
        let b = self.b;
        match mode {
            1 => (lam - b, Switch::Separation, 0),
            -1 => (-b - lam, Switch::BackRelease, 0),
            _ if b - lam <= lam + b => (b - lam, Switch::DriveContact, 1),
            _ => (lam + b, Switch::BackContact, -1),
        }
    }

    /// Switching events up to `t_end`, and a function for the exact state at any time.
    fn events(&self, y0: &StateVector, t_end: f64) -> Vec<(f64, Switch, i32, DVector<f64>)> {
        let mut z = DVector::from_fn(15, |i, _| if i < 14 { y0[i] } else { 1.0 });
        let mut mode = if y0[6] > self.b {
            1
        } else if y0[6] < -self.b {
            -1
        } else {
            0
        };
        let mut t = 0.0;
        let mut out = vec![(0.0, Switch::DriveContact, mode, z.clone())];
        let dt = 0.01;
        while t < t_end {
            let e = (&self.g[(mode + 1) as usize] * dt).exp();
            let mut tj = t;
            let mut zj = z.clone();
            loop {
                let zn = &e * &zj;
                let (g, kind, next) = self.margin(mode, zn[6]);
                if g < 0.0 {
                    // Bisection on [tj, tj + dt] of the exact margin.
                    let (mut lo, mut hi) = (0.0, dt);
                    while hi - lo > 1e-15 {
                        let mid = 0.5 * (lo + hi);
                        let zm = self.propagate(mode, &zj, mid);
                        let gm = match mode {
                            1 => zm[6] - self.b,
                            -1 => -self.b - zm[6],
                            _ if kind == Switch::DriveContact => self.b - zm[6],
                            _ => zm[6] + self.b,
                        };
                        if gm >= 0.0 {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let te = 0.5 * (lo + hi);
                    z = self.propagate(mode, &zj, te);
                    t = tj + te;
                    mode = next;
                    out.push((t, kind, mode, z.clone()));
                    break;
                }
                zj = zn;
                tj += dt;
                if tj >= t_end {
                    return out;
                }
            }
        }
        out
    }
}

/// Event location (docs/model.md §1): free flight inside the gap, drive-side contact, separation and
/// back-side contact of an unforced pair. The trajectory and every switching time are compared
/// with the exact piecewise solution (matrix exponentials; times by bisection).
#[test]
fn free_flight_and_switching_times_match_exact_solution() {
    let m = Model {
        alpha: 0.0,
        fpm: 0.0,
        fe: 0.0,
        fpv: 0.0,
        b: 1.0,
        support_k: [[0.8, 1.3, 2.1], [1.1, 0.6, 1.7]],
        support_xi: [[0.02, 0.01, 0.03], [0.015, 0.01, 0.025]],
        ..Model::default()
    };
    let mut y0 = [0.0; 14];
    y0[6] = 0.2; // inside the gap
    y0[13] = 0.9;
    y0[0] = 0.02;
    y0[4] = -0.01;
    y0[9] = 0.03;
    let t_end = 60.0;
    let exact = Exact::new(&m);
    let ev = exact.events(&y0, t_end);
    let kinds: Vec<Switch> = ev[1..].iter().map(|e| e.1).collect();
    assert!(
        kinds.len() >= 3
            && kinds.contains(&Switch::DriveContact)
            && kinds.contains(&Switch::Separation)
            && kinds.contains(&Switch::BackContact),
        "the test case must exercise free flight and both contacts: {kinds:?}"
    );
    let state_at = |t: f64| -> DVector<f64> {
        let k = ev.iter().rposition(|e| e.0 <= t).expect("t >= 0");
        exact.propagate(ev[k].2, &ev[k].3, t - ev[k].0)
    };
    for (label, tol, t_tol, x_tol) in [
        (
            "tight",
            Tolerances {
                rtol: 1e-13,
                atol: 1e-15,
                ..Tolerances::default()
            },
            1e-10,
            1e-10,
        ),
        ("default", Tolerances::default(), 1e-8, 1e-8),
    ] {
        // Ω only sets the period boundaries the integrator must also step onto.
        let sim = Simulator::new(&m, 0.7, &tol).expect("simulator");
        let run = sim.run(&y0, t_end).expect("run");
        assert_eq!(
            run.events.iter().map(|e| e.kind).collect::<Vec<_>>(),
            kinds,
            "{label}: event sequence"
        );
        let dt = run
            .events
            .iter()
            .zip(&ev[1..])
            .map(|(a, b)| (a.tau - b.0).abs())
            .fold(0.0, f64::max);
        assert!(dt < t_tol, "{label}: switching times off by {dt:e}");
        // The trajectory, in free flight (before the first event) and after several switches.
        let times: Vec<f64> = (1..=40).map(|i| i as f64 * 1.5).collect();
        let got = sim.states_at(&y0, &times).expect("states");
        let dx = times
            .iter()
            .zip(&got)
            .map(|(&t, x)| {
                let e = state_at(t);
                (0..14).map(|i| (x[i] - e[i]).abs()).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        assert!(dx < x_tol, "{label}: trajectory off by {dx:e}");
        println!(
            "{label}: {} events, switching times within {dt:.1e}, trajectory within {dx:.1e}, \
             {} steps",
            run.events.len(),
            run.stats.steps
        );
    }
}

fn paper_sweep(set: &[&str]) -> (Model, Vec<SweepPoint>) {
    let p = common::paper_with(set);
    let r = sweep(&p.model, &p.sweep).expect("sweep");
    (p.model, r.points)
}

/// Sweep points for comparisons: no located event, and non-impacting with a margin if asked.
fn pick(points: &[SweepPoint], b: f64, every: usize, non_impacting: bool) -> Vec<&SweepPoint> {
    points
        .iter()
        .enumerate()
        .filter(|(i, p)| {
            i % every == 0
                && p.event.is_none()
                && (!non_impacting || (p.impact == Impact::None && p.lambda_min > b + 0.02))
        })
        .map(|(_, p)| p)
        .collect()
}

fn seed(model: &Model, p: &SweepPoint) -> StateVector {
    let mut hbm = Hbm::new(model, &Form::Df);
    state_from_hbm(&hbm.coordinates(p.lambda(), p.omega()), p.omega()).expect("seed")
}

/// docs/model.md §9: with α = 0 and no impact the first-order solution is exact, so time integration
/// started from it must reproduce its mean, first harmonic and extremes.
#[test]
fn time_integration_reproduces_exact_first_order_solution() {
    let (model, points) = paper_sweep(&["model.alpha=0"]);
    let chosen = pick(&points, model.b, 17, true);
    assert!(chosen.len() >= 6, "{} points", chosen.len());
    let settings = SteadySettings::default();
    let mut worst: f64 = 0.0;
    for p in &chosen {
        assert!(p.stable);
        let w = p.omega();
        let r = steady_state(&model, w, &seed(&model, p), &settings).expect("steady");
        assert_eq!(r.period, Some(1));
        let d = [
            r.lambda_mean - p.lambda_mean(),
            r.lambda_amp - p.lambda_amp(),
            r.lambda_min - p.lambda_min,
            r.lambda_max - p.lambda_max,
        ]
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(d < 1e-6, "Ω = {w}: deviation {d:e}");
        assert_eq!(r.impact, p.impact);
        worst = worst.max(d);
    }
    println!(
        "α = 0: {} points, largest deviation from the first-order HBM {worst:.1e}",
        chosen.len()
    );
}

/// docs/model.md §5: Hill's method and Floquet multipliers agree. Asserted where the first-order
/// orbit is the true orbit (α = 0, no impact: multiplier by multiplier) and at non-impacting
/// stable points with α = 0.2 (verdict); at impacting points, where the first-order solution is
/// not exact and plain integration may leave it, the Floquet multipliers of the orbit found by
/// shooting from the HBM seed are only reported.
#[test]
fn floquet_agrees_with_hill() {
    let (model0, points0) = paper_sweep(&["model.alpha=0"]);
    let mut worst: f64 = 0.0;
    for p in pick(&points0, model0.b, 29, true) {
        let w = p.omega();
        let sim = Simulator::new(&model0, w, &Tolerances::default()).expect("sim");
        let f = sim.floquet(&seed(&model0, p), 1).expect("floquet");
        assert!(f.residual < 1e-9, "Ω = {w}: the HBM seed is periodic");
        assert_eq!(f.stable, p.stable, "Ω = {w}");
        let t = 2.0 * PI / w;
        let hill: Vec<C> = p
            .stability
            .exponents
            .iter()
            .chain(p.stability.decoupled.iter())
            .map(|s| (s * t).exp())
            .collect();
        let d = match_sets(&hill, &multipliers(&f));
        assert!(
            d < 1e-6,
            "Ω = {w}: Hill and Floquet multipliers differ by {d:e}"
        );
        worst = worst.max(d);
    }
    println!("α = 0, no impact: Hill and Floquet multipliers within {worst:.1e}");

    let (model, points) = paper_sweep(&[]);
    let settings = SteadySettings {
        floquet: true,
        ..SteadySettings::default()
    };
    let mut checked = 0;
    for p in pick(&points, model.b, 13, true) {
        if !p.stable || p.stability.max_re > -1e-3 {
            continue;
        }
        let w = p.omega();
        let r = steady_state(&model, w, &seed(&model, p), &settings).expect("steady");
        assert_eq!(r.period, Some(1), "Ω = {w}");
        // The first-order orbit is only approximate here (α ≠ 0): compare where the steady
        // state is recognisably the same orbit.
        let rel = (r.lambda_amp - p.lambda_amp()).abs() / p.lambda_amp();
        if rel > 0.1 {
            println!("Ω = {w:.4}: steady amplitude differs by {rel:.2} from the HBM, skipped");
            continue;
        }
        let f = r.floquet.expect("requested");
        assert_eq!(f.stable, p.stable, "Ω = {w}");
        println!(
            "Ω = {w:.4}: α = 0.2, no impact: Hill and Floquet stable (ρ = {:.4}, Hill {:.4}); \
             amplitude {:.5} vs HBM {:.5}",
            f.spectral_radius,
            hill_radius(p),
            r.lambda_amp,
            p.lambda_amp()
        );
        checked += 1;
    }
    assert!(checked >= 5, "{checked} stable non-impacting points");

    // Report only: impacting points, stable and unstable, away from folds.
    for p in pick(&points, model.b, 6, false) {
        if p.impact == Impact::None || p.stability.max_re.abs() < 0.01 {
            continue;
        }
        let w = p.omega();
        let sim = Simulator::new(&model, w, &Tolerances::default()).expect("sim");
        match sim.shoot(&seed(&model, p), 1, &ShootingSettings::default()) {
            Ok(s) => {
                let an = sim.analyse(&s.state, 1, 1).expect("analysis");
                let amp = an.lambda_harmonics[1].hypot(an.lambda_harmonics[2]);
                println!(
                    "Ω = {w:.4}: impacting; Hill {} (ρ = {:.3}), Floquet of the orbit shot from \
                     the HBM seed {} (ρ = {:.3}); λ amplitude HBM {:.3}, shot orbit {:.3}",
                    if p.stable { "stable" } else { "unstable" },
                    hill_radius(p),
                    if s.floquet.stable {
                        "stable"
                    } else {
                        "unstable"
                    },
                    s.floquet.spectral_radius,
                    p.lambda_amp(),
                    amp
                );
            }
            Err(SimulateError::Shooting { reason, .. }) => println!(
                "Ω = {w:.4}: impacting; Hill {}; no periodic orbit near the HBM seed \
                 (shooting: {reason})",
                if p.stable { "stable" } else { "unstable" }
            ),
            Err(e) => panic!("Ω = {w}: {e}"),
        }
    }
}

/// Spectral radius implied by Hill's exponents, uncoupled support combinations included.
fn hill_radius(p: &SweepPoint) -> f64 {
    let t = 2.0 * PI / p.omega();
    p.stability
        .exponents
        .iter()
        .chain(p.stability.decoupled.iter())
        .map(|s| (s.re * t).exp())
        .fold(0.0, f64::max)
}

/// docs/model.md §5: where the first-order method reports period doubling (Ω ≈ 1.37–1.41 and the
/// unstable stretch before it), the true motion at Ω = 1.34 is period-2. Checked against plain
/// integration (no shooting): its stroboscopic samples alternate between the two points of the
/// reported 2-cycle. The period-1 orbit there exists and has a real multiplier below −1 (flip).
#[test]
fn period_two_response_near_parametric_resonance() {
    let model = common::paper().model;
    let w = 1.34;
    let start = static_state(&model);
    let settings = SteadySettings {
        floquet: true,
        ..SteadySettings::default()
    };
    let r = steady_state(&model, w, &start, &settings).expect("steady");
    assert_eq!(r.period, Some(2), "period-2 response");
    assert!(r.residual < 1e-8);
    let f = r.floquet.as_ref().expect("floquet");
    assert!(f.stable && f.periods == 2);
    let a = r.final_state;
    let b = r.strobes[0];
    let sep = (0..14).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
    assert!(sep > 1e-2, "the two points of the cycle differ ({sep:e})");

    let sim = Simulator::new(&model, w, &settings.tolerances).expect("sim");
    let plain = sim.poincare(&start, 500).expect("plain integration");
    let d =
        |x: &StateVector, y: &StateVector| (0..14).map(|i| (x[i] - y[i]).abs()).fold(0.0, f64::max);
    let tail = &plain[480..];
    let parity_a = d(&tail[0], &a) < d(&tail[0], &b);
    for (j, x) in tail.iter().enumerate() {
        let target = if (j % 2 == 0) == parity_a { &a } else { &b };
        let dev = d(x, target);
        assert!(
            dev < 1e-6,
            "plain strobe {j}: {dev:e} from the reported 2-cycle"
        );
    }

    let mut mid = [0.0; 14];
    for i in 0..14 {
        mid[i] = 0.5 * (a[i] + b[i]);
    }
    let p1 = sim
        .shoot(&mid, 1, &ShootingSettings::default())
        .expect("period-1 orbit");
    let flip = p1
        .floquet
        .multipliers
        .iter()
        .any(|m| m.im.abs() < 1e-9 && m.re < -1.0);
    assert!(flip && !p1.floquet.stable, "{:?}", p1.floquet.multipliers);
    println!(
        "Ω = {w}: 2-cycle λ ∈ [{:.6}, {:.6}] (ρ = {:.3}, {} periods, {} variational), period-1 \
         orbit multiplier {:.4}",
        r.lambda_min,
        r.lambda_max,
        f.spectral_radius,
        r.periods,
        r.variational_periods,
        p1.floquet.multipliers[0].re
    );
}

/// Time history, Poincaré samples and ramp (docs/model.md §2): the dense-output samples equal states
/// stepped onto exactly; the mesh force follows its definition; on a linear model every ramp
/// point in both directions equals the frequency response.
#[test]
fn time_history_poincare_and_ramp() {
    let model = common::paper().model;
    let w = 0.8;
    let r =
        steady_state(&model, w, &static_state(&model), &SteadySettings::default()).expect("steady");
    let sim = Simulator::new(&model, w, &Tolerances::default()).expect("sim");
    let n = 64;
    let th = sim.time_history(&r.final_state, 2, n).expect("history");
    assert_eq!(th.samples.len(), 2 * n + 1);
    let times: Vec<f64> = th.samples.iter().map(|s| s.tau).collect();
    let exact = sim.states_at(&r.final_state, &times).expect("states");
    let mut worst: f64 = 0.0;
    for (s, x) in th.samples.iter().zip(&exact) {
        for i in 0..7 {
            worst = worst
                .max((s.q[i] - x[i]).abs())
                .max((s.v[i] - x[7 + i]).abs());
        }
        let kh = model.kh(w * s.tau);
        let p = kh * gearopt::model::backlash(s.lambda, model.b) + 2.0 * model.xi_h * s.v[6];
        assert!((s.mesh_force - p).abs() < 1e-12);
        assert_eq!(s.lambda, s.q[6]);
    }
    assert!(worst < 1e-8, "dense output off by {worst:e}");
    let strobes = sim.poincare(&r.final_state, 3).expect("poincaré");
    for x in &strobes {
        let d = (0..14)
            .map(|i| (x[i] - r.final_state[i]).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-8, "period-1 strobe {d:e}");
    }
    let mx = th.samples.iter().map(|s| s.lambda).fold(f64::MIN, f64::max);
    assert!(mx <= r.lambda_max + 1e-9 && mx > r.lambda_max - 1e-3);

    let (_, lin) = &linear_models()[0];
    let omegas = [1.3, 0.5, 0.9];
    let ramp = ramp(
        lin,
        &omegas,
        &static_state(lin),
        &SteadySettings::default(),
        &|| {},
    )
    .expect("ramp");
    let up: Vec<f64> = ramp.up.iter().map(|p| p.omega).collect();
    let down: Vec<f64> = ramp.down.iter().map(|p| p.omega).collect();
    assert_eq!(up, vec![0.5, 0.9, 1.3]);
    assert_eq!(down, vec![1.3, 0.9, 0.5]);
    for p in ramp.up.iter().chain(&ramp.down) {
        let (mean, amp) = common::linear_response(lin, p.omega);
        assert!((p.steady.lambda_mean - mean[6]).abs() < 1e-7);
        assert!((p.steady.lambda_amp - amp[6].norm()).abs() < 1e-7);
    }
    println!("time history vs exact stepping: {worst:.1e}");
}

/// Errors are typed and carry their context; nothing panics on bad input.
#[test]
fn bad_input_is_an_error() {
    let m = Model::default();
    let x = static_state(&m);
    let s = SteadySettings::default();
    assert!(matches!(
        steady_state(&m, -1.0, &x, &s),
        Err(SimulateError::Omega { .. })
    ));
    assert!(matches!(
        steady_state(&m, f64::NAN, &x, &s),
        Err(SimulateError::Omega { .. })
    ));
    let mut bad = x;
    bad[13] = f64::INFINITY;
    let e = steady_state(&m, 0.8, &bad, &s).unwrap_err();
    assert!(e.to_string().contains("lambda'"), "{e}");
    let loose = SteadySettings {
        tolerances: Tolerances {
            rtol: 0.0,
            ..Tolerances::default()
        },
        ..s
    };
    assert!(matches!(
        steady_state(&m, 0.8, &x, &loose),
        Err(SimulateError::Setting { .. })
    ));
    let neg = Model {
        b: -1.0,
        ..m.clone()
    };
    assert!(matches!(
        steady_state(&neg, 0.8, &x, &s),
        Err(SimulateError::Model(_))
    ));
    assert!(matches!(
        state_from_hbm(&vec![vec![0.0; 3]; 6], 0.8),
        Err(SimulateError::Seed { .. })
    ));
    assert!(matches!(
        state_from_hbm(&vec![vec![0.0; 2]; 7], 0.8),
        Err(SimulateError::Seed { .. })
    ));
    let tiny = Tolerances {
        max_steps: 10,
        ..Tolerances::default()
    };
    let sim = Simulator::new(&m, 0.8, &tiny).expect("sim");
    let e = sim.poincare(&x, 1).unwrap_err();
    assert!(matches!(e, SimulateError::StepLimit { .. }), "{e}");
    assert!(e.to_string().contains("Ω = 0.8"), "{e}");
    assert!(ramp(&m, &[], &x, &s, &|| {}).is_err());
    let sim = Simulator::new(&m, 0.8, &Tolerances::default()).expect("sim");
    assert!(sim.states_at(&x, &[2.0, 1.0]).is_err());
    assert!(sim.time_history(&x, 0, 10).is_err());
}
