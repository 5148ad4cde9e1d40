//! Nonlinear equation solvers for the harmonic-balance equations (docs/model.md §4): Newton with the
//! analytic Jacobian, and Broyden's quasi-Newton method (the seed paper's), started from the
//! analytic Jacobian and updated by rank-one ("good" Broyden) corrections of its inverse.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// Which nonlinear solver to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    #[default]
    Newton,
    Broyden,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Newton => "newton",
            Method::Broyden => "broyden",
        }
    }
}

/// Solver settings (problem-file section `[solver]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSettings {
    pub method: Method,
    /// Convergence when the residual's max-norm is at most `tol`.
    pub tol: f64,
    /// Iteration cap (Broyden gets three times as many).
    pub max_iter: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::Newton,
            tol: 1e-10,
            max_iter: 20,
        }
    }
}

impl SolverSettings {
    /// Range checks; errors name the problem-file keys of `[solver]`.
    pub fn validate(&self) -> Result<(), crate::check::RangeError> {
        crate::check::check_range(
            "solver.tol",
            self.tol,
            |v| v > 0.0 && v <= 1e-4,
            "0 < tol <= 1e-4",
        )?;
        crate::check::check_count("solver.max_iter", self.max_iter, 1, 10_000)
    }
}

/// Why a solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("{method} did not converge in {iterations} iterations (residual {residual:.3e}, tolerance {tol:.1e})")]
    NotConverged {
        method: &'static str,
        iterations: usize,
        residual: f64,
        tol: f64,
    },
    #[error("{method}: singular Jacobian after {iterations} iterations")]
    Singular {
        method: &'static str,
        iterations: usize,
    },
    #[error("{method}: residual became non-finite or diverged after {iterations} iterations")]
    Diverged {
        method: &'static str,
        iterations: usize,
    },
}

/// What a successful solve took.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct SolveStats {
    pub iterations: usize,
    pub residual: f64,
    /// Number of Jacobian evaluations.
    pub jacobians: usize,
}

fn max_norm(v: &DVector<f64>) -> f64 {
    v.iter().fold(
        0.0f64,
        |m, x| if x.is_nan() { f64::NAN } else { m.max(x.abs()) },
    )
}

/// Buffers of one solve (residual, Jacobian, Newton step, LU factors), kept by a caller that
/// solves many systems of one size (the continuation's corrector) so that Newton's iterations
/// do not allocate.
#[derive(Clone, Debug, Default)]
pub struct SolveWork {
    r: DVector<f64>,
    jac: DMatrix<f64>,
    dx: DVector<f64>,
    lu: Vec<f64>,
}

impl SolveWork {
    /// Buffers for systems of dimension `n` (resized only when `n` changes).
    fn sized(&mut self, n: usize) {
        if self.r.len() != n {
            *self = SolveWork {
                r: DVector::zeros(n),
                jac: DMatrix::zeros(n, n),
                dx: DVector::zeros(n),
                lu: vec![0.0; n * n],
            };
        }
    }
}

/// Solve the square system `F(x) = 0` in place. `f(x, r, jac)` writes F(x) into r and, when asked,
/// the Jacobian into jac.
pub fn solve<F>(f: F, x: &mut DVector<f64>, s: &SolverSettings) -> Result<SolveStats, SolveError>
where
    F: FnMut(&DVector<f64>, &mut DVector<f64>, Option<&mut DMatrix<f64>>),
{
    solve_in(f, x, s, &mut SolveWork::default())
}

/// [`solve`] with the caller's buffers.
pub fn solve_in<F>(
    mut f: F,
    x: &mut DVector<f64>,
    s: &SolverSettings,
    work: &mut SolveWork,
) -> Result<SolveStats, SolveError>
where
    F: FnMut(&DVector<f64>, &mut DVector<f64>, Option<&mut DMatrix<f64>>),
{
    let n = x.len();
    work.sized(n);
    let SolveWork { r, jac, dx, lu } = work;
    let method = s.method.name();
    f(x, r, Some(jac));
    let mut stats = SolveStats {
        iterations: 0,
        residual: max_norm(r),
        jacobians: 1,
    };
    if !stats.residual.is_finite() {
        return Err(SolveError::Diverged {
            method,
            iterations: 0,
        });
    }
    let r0 = stats.residual.max(1e-300);
    let diverged = |res: f64| !res.is_finite() || res > 1e8 * r0.max(1.0);
    match s.method {
        Method::Newton => {
            while stats.residual > s.tol {
                if stats.iterations >= s.max_iter {
                    return Err(SolveError::NotConverged {
                        method,
                        iterations: stats.iterations,
                        residual: stats.residual,
                        tol: s.tol,
                    });
                }
                dx.copy_from(r);
                lu.copy_from_slice(jac.as_slice());
                if !crate::linalg::lu_solve(lu, n, dx.as_mut_slice()) {
                    return Err(SolveError::Singular {
                        method,
                        iterations: stats.iterations,
                    });
                }
                *x -= &*dx;
                stats.iterations += 1;
                f(x, r, Some(jac));
                stats.jacobians += 1;
                stats.residual = max_norm(r);
                if diverged(stats.residual) {
                    return Err(SolveError::Diverged {
                        method,
                        iterations: stats.iterations,
                    });
                }
            }
        }
        Method::Broyden => {
            let mut hinv = jac.clone().try_inverse().ok_or(SolveError::Singular {
                method,
                iterations: 0,
            })?;
            let mut r_new = DVector::zeros(n);
            let max_iter = 3 * s.max_iter;
            while stats.residual > s.tol {
                if stats.iterations >= max_iter {
                    return Err(SolveError::NotConverged {
                        method,
                        iterations: stats.iterations,
                        residual: stats.residual,
                        tol: s.tol,
                    });
                }
                let dx = -(&hinv * &*r);
                *x += &dx;
                stats.iterations += 1;
                f(x, &mut r_new, None);
                stats.residual = max_norm(&r_new);
                if diverged(stats.residual) {
                    return Err(SolveError::Diverged {
                        method,
                        iterations: stats.iterations,
                    });
                }
                // Sherman–Morrison update of B⁻¹ for B_new = B + (Δf − B·Δx)·Δxᵀ/(Δxᵀ·Δx).
                let df = &r_new - &*r;
                let hdf = &hinv * &df;
                let denom = dx.dot(&hdf);
                if denom.abs() > 1e-300 {
                    let u = (&dx - &hdf) / denom;
                    let vt = dx.transpose() * &hinv;
                    hinv += u * vt;
                }
                std::mem::swap(r, &mut r_new);
            }
        }
    }
    Ok(stats)
}
