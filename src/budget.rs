//! The work a request asks for, estimated from its counts and checked before any work starts
//! (docs/model.md §13): every count is bounded on its own, and their products are bounded by an
//! estimate of the time they take.

use crate::check::RangeError;
use crate::hbm::Form;

/// The most work one command may ask for: a day of one core of the reference machine (the
/// 2-core VM of the README's benchmarks). A study splits more work into cases and shards.
pub const MAX_CORE_SECONDS: f64 = 86_400.0;

/// Continuation points of one sweep over a design band, a generous average (the paper's sweep
/// takes 274 points in the first-order form and 580 in the AFT form with H = 9).
pub const POINTS_PER_SWEEP: f64 = 600.0;

/// Analysed continuation points per map grid cell (97 679 branch points for the 801 × 501 cells
/// of problems/plane_b.toml, rounded up).
pub const POINTS_PER_MAP_CELL: f64 = 0.3;

/// Seconds of one analysed continuation point (solve, stability, impact) in `form` on the
/// reference machine, as `gearopt sweep problems/paper.toml` measures it: 35 µs for the
/// first-order form; the AFT form's 0.15, 0.20, 0.59 and 2.7 ms at H = 5, 9, 16, 32 follow
/// (2H+1)^1.2 to within 25 %, and the cost grows with the samples beyond 512.
pub fn point_seconds(form: &Form) -> f64 {
    let first_order = 35e-6;
    match *form {
        Form::Df => first_order,
        Form::Aft { harmonics, samples } => {
            let size = (2 * harmonics + 1) as f64 / 3.0;
            let grid = (samples as f64 / 512.0).max(1.0);
            first_order * size.powf(1.2) * grid
        }
    }
}

/// Error unless `core_seconds` of work is within [`MAX_CORE_SECONDS`]; `key` names the counts
/// (as the user typed them) that make the work and `value` their product.
pub fn check(key: &str, value: f64, core_seconds: f64) -> Result<(), RangeError> {
    if core_seconds <= MAX_CORE_SECONDS {
        return Ok(());
    }
    Err(RangeError {
        key: key.into(),
        value,
        allowed: format!(
            "work estimated at ≤ {MAX_CORE_SECONDS} core-seconds (a day of one core); lower the \
             counts, or split the work into a study (gearopt study) over shards"
        ),
        reason: format!(
            "estimated {:.3e} core-seconds of work ({:.1} days on one core)",
            core_seconds,
            core_seconds / 86_400.0
        ),
    })
}

/// [`check`] for `sweeps` sweeps in `form`.
pub fn check_sweeps(key: &str, sweeps: f64, form: &Form) -> Result<(), RangeError> {
    check(key, sweeps, sweeps * POINTS_PER_SWEEP * point_seconds(form))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_grow_with_the_form_and_bound_the_work() {
        assert!(point_seconds(&Form::aft(9)) > 5.0 * point_seconds(&Form::Df));
        assert!(point_seconds(&Form::aft(32)) > point_seconds(&Form::aft(9)));
        // 10 000 first-order sweeps are a few minutes; 10⁷ AFT H = 32 sweeps are not allowed.
        assert!(check_sweeps("k", 1e4, &Form::Df).is_ok());
        let e =
            check_sweeps("design.particles × design.iterations", 1e7, &Form::aft(32)).unwrap_err();
        assert!(e.to_string().contains("core-seconds"), "{e}");
    }
}
