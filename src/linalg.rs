//! Eigenvalues of a general real matrix, the kernel of Hill's method (docs/model.md §5).
//!
//! Balancing (diagonal similarity by powers of two), Householder reduction to upper Hessenberg
//! form, then the Francis implicit double-shift QR iteration with deflation, computing
//! eigenvalues only (no Schur vectors are accumulated, which roughly halves the work compared
//! with a full Schur decomposition). Each eigenvalue block gets an iteration cap; exceeding it is
//! an error, never an endless loop. Also the small complex solves of the continued exponents
//! (docs/model.md §5; [`crate::stability::tracking`]).

use num_complex::Complex64;

/// Whether this CPU has AVX2 and FMA (x86-64; std detects them once, then a relaxed load).
#[inline]
pub(crate) fn has_wide() -> bool {
    #[cfg(test)]
    if tests::PORTABLE.with(|p| p.get()) {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `$e` evaluated by code compiled for AVX2 + FMA where the CPU has them ([`has_wide`]), else by
/// the portable build. The same operations in the same order, so the same values to the bit:
/// the loops vectorise over independent elements only, and Rust never fuses `a·b + c` into one
/// rounding on its own (docs/model.md §5.1). `$e` is expanded twice and runs inside a closure
/// in the wide build, so it must not `return`, `break` or use `?`; the kernels it wraps are
/// `#[inline(always)]` so that they are compiled into the wide function.
macro_rules! wide {
    // At order `n`: the wide build only from `WIDE_MIN_ORDER` on.
    (order $n:expr, $e:expr) => {{
        if $n < $crate::linalg::WIDE_MIN_ORDER {
            $e
        } else {
            $crate::linalg::wide!($e)
        }
    }};
    ($e:expr) => {{
        #[cfg(target_arch = "x86_64")]
        {
            #[target_feature(enable = "avx2,fma")]
            fn run<R>(f: impl FnOnce() -> R) -> R {
                f()
            }
            if $crate::linalg::has_wide() {
                // SAFETY: `run` needs AVX2 and FMA, which this CPU has (checked just now).
                unsafe { run(|| $e) }
            } else {
                $e
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            $e
        }
    }};
}
pub(crate) use wide;

/// The order from which the small dense kernels take the wide build (`wide!(order n, …)`): below
/// it (the first-order form's order 3) the dispatch costs more than the wider code saves
/// (measured: +1.4 % instructions on the first-order map).
pub(crate) const WIDE_MIN_ORDER: usize = 8;

/// The QR iteration did not converge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("QR iteration did not converge for a {n}×{n} matrix")]
pub struct EigenError {
    pub n: usize,
}

/// Eigenvalues of the `n × n` row-major matrix `a` (overwritten).
pub fn eigenvalues(a: &mut [f64], n: usize) -> Result<Vec<Complex64>, EigenError> {
    assert_eq!(a.len(), n * n);
    let mut out = Vec::with_capacity(n);
    if n == 0 {
        return Ok(out);
    }
    wide!({
        balance(a, n);
        hessenberg(a, n);
        hqr(a, n, &mut out)
    })?;
    Ok(out)
}

/// Solves `a·x = b` for the `n × n` complex row-major matrix `a` by Gaussian elimination with
/// partial pivoting, in place (`a` is overwritten by its factors, with the inverse pivots on
/// the diagonal, `b` by `x`): the inner solve of the continued Hill exponents. `false` when a
/// pivot is zero or not finite (singular to working precision).
pub fn solve_complex(a: &mut [Complex64], n: usize, b: &mut [Complex64]) -> bool {
    solve_complex_many(a, n, b, 1)
}

/// [`solve_complex`] for `m` right-hand sides at once: `b` is `n × m`, row-major. It runs a few
/// million times per map (orders 2H+1; 2H+2 where Newton's step falls back to the bordered
/// system), so it neither allocates nor takes square roots (pivots by `|re|² + |im|²`).
pub fn solve_complex_many(a: &mut [Complex64], n: usize, b: &mut [Complex64], m: usize) -> bool {
    // The orders 2H+1 of the Newton solves (first order; AFT H = 5, 9) compiled for their
    // size, so that the loops unroll: the same operations in the same order, hence the same
    // results.
    wide!(order n, match (n, m) {
        (3, 1) => eliminate_one::<3>(a, b),
        (11, 1) => eliminate_one::<11>(a, b),
        (19, 1) => eliminate_one::<19>(a, b),
        _ => eliminate(a, n, b, m).is_some(),
    })
}

/// The LU factors of a complex matrix by the elimination of [`solve_complex`], kept for more
/// right-hand sides: the chord steps of the continued exponents solve with the factors of the
/// last Newton step (docs/model.md §5.3). Real and imaginary parts are held apart, as in the
/// fixed-order solves; [`Self::factor`] followed by [`Self::solve`] performs the operations of
/// [`solve_complex`] in its order, so it gives the same solution to the bit (but where a
/// multiplier is zero: `solve_complex` skips it, the solve here subtracts an exact zero, so
/// that its loop vectorises, which can change at most the sign of a zero).
#[derive(Clone, Debug, Default)]
pub struct ComplexLu {
    n: usize,
    /// Row-major: U on and above the diagonal (the inverse pivots on it; what is below is not
    /// read).
    re: Vec<f64>,
    im: Vec<f64>,
    /// The multipliers, column by column (those of step k at k·n + r), for the solve.
    lre: Vec<f64>,
    lim: Vec<f64>,
    /// The row swapped with row k at step k.
    swap: Vec<usize>,
}

impl ComplexLu {
    /// Factor the `n × n` row-major matrix `a` (not modified); `false` when a pivot is zero or
    /// not finite (singular to working precision), the factors then unusable.
    pub fn factor(&mut self, a: &[Complex64], n: usize) -> bool {
        assert_eq!(a.len(), n * n);
        self.n = n;
        self.re.clear();
        self.re.extend(a.iter().map(|z| z.re));
        self.im.clear();
        self.im.extend(a.iter().map(|z| z.im));
        self.swap.resize(n, 0);
        self.lre.resize(n * n, 0.0);
        self.lim.resize(n * n, 0.0);
        // Compiled for the orders of the chord steps, so that the loops unroll.
        wide!(match n {
            15 => factor_rows(self, 15),
            19 => factor_rows(self, 19),
            _ => factor_rows(self, n),
        })
    }

    /// Solve `a·x = b` in place with the factors; `false` if x is not finite.
    pub fn solve(&self, b: &mut [Complex64]) -> bool {
        assert_eq!(b.len(), self.n);
        wide!(match self.n {
            15 => self.solve_rows(b, 15),
            19 => self.solve_rows(b, 19),
            n => self.solve_rows(b, n),
        })
    }

    #[inline(always)]
    fn solve_rows(&self, b: &mut [Complex64], n: usize) -> bool {
        let (re, im) = (&self.re[..n * n], &self.im[..n * n]);
        let (mut br, mut bi): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        let (br, bi) = if n <= 32 {
            // The orders of the continued exponents: on the stack.
            (&mut [0.0; 32][..n], &mut [0.0; 32][..n])
        } else {
            br.resize(n, 0.0);
            bi.resize(n, 0.0);
            (&mut br[..], &mut bi[..])
        };
        for (k, z) in b.iter().enumerate() {
            (br[k], bi[k]) = (z.re, z.im);
        }
        for k in 0..n {
            let p = self.swap[k];
            if p != k {
                br.swap(k, p);
                bi.swap(k, p);
            }
            let (bkr, bki) = (br[k], bi[k]);
            let (lr, li) = (
                &self.lre[k * n + k + 1..k * n + n],
                &self.lim[k * n + k + 1..k * n + n],
            );
            let (xr, xi) = (&mut br[k + 1..], &mut bi[k + 1..]);
            for (((xr, xi), &fr), &fi) in xr.iter_mut().zip(xi.iter_mut()).zip(lr).zip(li) {
                *xr -= fr * bkr - fi * bki;
                *xi -= fr * bki + fi * bkr;
            }
        }
        for k in (0..n).rev() {
            let (mut sr, mut si) = (br[k], bi[k]);
            for c in k + 1..n {
                let (ar, ai) = (re[k * n + c], im[k * n + c]);
                sr -= ar * br[c] - ai * bi[c];
                si -= ar * bi[c] + ai * br[c];
            }
            let (vr, vi) = (re[k * n + k], im[k * n + k]);
            (br[k], bi[k]) = (sr * vr - si * vi, sr * vi + si * vr);
        }
        for ((z, &x), &y) in b.iter_mut().zip(br.iter()).zip(bi.iter()) {
            *z = Complex64::new(x, y);
        }
        b.iter().all(|z| z.re.is_finite() && z.im.is_finite())
    }
}

/// The elimination of [`ComplexLu::factor`] on its parts (n × n, row-major).
#[inline(always)]
fn factor_rows(lu: &mut ComplexLu, n: usize) -> bool {
    let ComplexLu {
        re,
        im,
        lre,
        lim,
        swap,
        ..
    } = lu;
    let (re, im) = (&mut re[..n * n], &mut im[..n * n]);
    for k in 0..n {
        let (mut p, mut best) = (
            k,
            re[k * n + k] * re[k * n + k] + im[k * n + k] * im[k * n + k],
        );
        for r in k + 1..n {
            let v = re[r * n + k] * re[r * n + k] + im[r * n + k] * im[r * n + k];
            if v > best {
                (p, best) = (r, v);
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        swap[k] = p;
        // Only U's part: each multiplier stays where its row was when it was formed, which is
        // where the solve, swapping b step by step, applies it.
        if p != k {
            for c in k..n {
                re.swap(k * n + c, p * n + c);
                im.swap(k * n + c, p * n + c);
            }
        }
        let q = 1.0 / best;
        let (vr, vi) = (re[k * n + k] * q, -im[k * n + k] * q);
        (re[k * n + k], im[k * n + k]) = (vr, vi);
        let (re_top, re_rest) = re.split_at_mut((k + 1) * n);
        let (im_top, im_rest) = im.split_at_mut((k + 1) * n);
        let (pr, pi) = (
            &re_top[k * n + k + 1..k * n + n],
            &im_top[k * n + k + 1..k * n + n],
        );
        let rows = re_rest.chunks_exact_mut(n).zip(im_rest.chunks_exact_mut(n));
        for (j, (xr, xi)) in rows.enumerate() {
            let (fr, fi) = (xr[k] * vr - xi[k] * vi, xr[k] * vi + xi[k] * vr);
            (lre[k * n + k + 1 + j], lim[k * n + k + 1 + j]) = (fr, fi);
            if fr == 0.0 && fi == 0.0 {
                continue;
            }
            let row = xr[k + 1..].iter_mut().zip(xi[k + 1..].iter_mut());
            for ((xr, xi), (&yr, &yi)) in row.zip(pr.iter().zip(pi)) {
                *xr -= fr * yr - fi * yi;
                *xi -= fr * yi + fi * yr;
            }
        }
    }
    true
}

/// [`eliminate`] for one right-hand side at a fixed order N, on the real and imaginary parts
/// held apart (so that a row update is plain vector arithmetic, without the shuffles that
/// interleaved complex numbers need) and fixed-size rows (no bounds checks, short loops
/// unrolled): the same operations in the same order, so the same solution to the bit
/// (checked against it in the tests). `a` is left as it came in.
#[inline(always)]
fn eliminate_one<const N: usize>(a: &[Complex64], b: &mut [Complex64]) -> bool {
    let (rows, []) = a.as_chunks::<N>() else {
        unreachable!("solve_complex: a is not n × n")
    };
    if rows.len() != N || b.len() != N {
        unreachable!("solve_complex: a is not n × n or b not n × 1");
    }
    // Built in place (not zeroed first: the zeroing was an eighth of the solve at order 20).
    let mut re: [[f64; N]; N] = std::array::from_fn(|r| std::array::from_fn(|c| rows[r][c].re));
    let mut im: [[f64; N]; N] = std::array::from_fn(|r| std::array::from_fn(|c| rows[r][c].im));
    let mut br: [f64; N] = std::array::from_fn(|r| b[r].re);
    let mut bi: [f64; N] = std::array::from_fn(|r| b[r].im);
    for k in 0..N {
        // |a_rk|² as `norm_sqr` forms it.
        let (mut p, mut best) = (k, re[k][k] * re[k][k] + im[k][k] * im[k][k]);
        for r in k + 1..N {
            let v = re[r][k] * re[r][k] + im[r][k] * im[r][k];
            if v > best {
                (p, best) = (r, v);
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if p != k {
            re.swap(k, p);
            im.swap(k, p);
            br.swap(k, p);
            bi.swap(k, p);
        }
        // inv = conj(a_kk)·(1/|a_kk|²), kept on the diagonal for the back substitution.
        let q = 1.0 / best;
        let (vr, vi) = (re[k][k] * q, -im[k][k] * q);
        (re[k][k], im[k][k]) = (vr, vi);
        let (re_top, re_rest) = re.split_at_mut(k + 1);
        let (im_top, im_rest) = im.split_at_mut(k + 1);
        let (pr, pi) = (&re_top[k], &im_top[k]);
        let (bkr, bki) = (br[k], bi[k]);
        for (j, (xr, xi)) in re_rest.iter_mut().zip(im_rest.iter_mut()).enumerate() {
            // f = a_rk·inv; then row −= f·(pivot row), as complex products and differences.
            let (fr, fi) = (xr[k] * vr - xi[k] * vi, xr[k] * vi + xi[k] * vr);
            if fr == 0.0 && fi == 0.0 {
                continue;
            }
            // At order ≤ 4 the whole row, one vector: the columns up to k are eliminated (never
            // read again), so what is written there does not matter, and every live entry gets
            // the same operations. (At the larger orders the exact range is faster.)
            let from = if N <= 4 { 0 } else { k + 1 };
            for c in from..N {
                let (yr, yi) = (pr[c], pi[c]);
                xr[c] -= fr * yr - fi * yi;
                xi[c] -= fr * yi + fi * yr;
            }
            let r = k + 1 + j;
            br[r] -= fr * bkr - fi * bki;
            bi[r] -= fr * bki + fi * bkr;
        }
    }
    for k in (0..N).rev() {
        let (mut sr, mut si) = (br[k], bi[k]);
        for c in k + 1..N {
            let (ar, ai) = (re[k][c], im[k][c]);
            sr -= ar * br[c] - ai * bi[c];
            si -= ar * bi[c] + ai * br[c];
        }
        let (vr, vi) = (re[k][k], im[k][k]);
        (br[k], bi[k]) = (sr * vr - si * vi, sr * vi + si * vr);
    }
    for ((z, &x), &y) in b.iter_mut().zip(br.iter()).zip(bi.iter()) {
        *z = Complex64::new(x, y);
    }
    b.iter().all(|z| z.re.is_finite() && z.im.is_finite())
}

/// The partial pivoting of the complex eliminations at step k of the `n × n` row-major `a`:
/// the first row at or below k with the largest |a_rk|² (`norm_sqr`, no square root), and that
/// value; `None` if it is zero or not finite (singular to working precision).
#[inline(always)]
fn pivot(a: &[Complex64], n: usize, k: usize) -> Option<(usize, f64)> {
    let (mut p, mut best) = (k, a[k * n + k].norm_sqr());
    for r in k + 1..n {
        let v = a[r * n + k].norm_sqr();
        if v > best {
            (p, best) = (r, v);
        }
    }
    (best > 0.0 && best.is_finite()).then_some((p, best))
}

/// [`solve_complex_many`] at any order; `Some(odd)` on success, `odd` the parity of the row
/// swaps (for [`determinant_complex`]).
#[inline(always)]
fn eliminate(a: &mut [Complex64], n: usize, b: &mut [Complex64], m: usize) -> Option<bool> {
    assert_eq!(a.len(), n * n);
    assert_eq!(b.len(), n * m);
    let mut odd = false;
    for k in 0..n {
        let (p, best) = pivot(a, n, k)?;
        if p != k {
            odd = !odd;
            for c in k..n {
                a.swap(k * n + c, p * n + c);
            }
            for c in 0..m {
                b.swap(k * m + c, p * m + c);
            }
        }
        // One division per pivot (latency-bound at these orders); the factor stays on the
        // diagonal for the back substitution.
        let inv = a[k * n + k].conj() * (1.0 / best);
        a[k * n + k] = inv;
        let (a_top, a_rest) = a.split_at_mut((k + 1) * n);
        let (b_top, b_rest) = b.split_at_mut((k + 1) * m);
        let (a_pivot, b_pivot) = (&a_top[k * n + k + 1..k * n + n], &b_top[k * m..]);
        for r in 0..n - k - 1 {
            let row = &mut a_rest[r * n + k..r * n + n];
            let f = row[0] * inv;
            if f.re == 0.0 && f.im == 0.0 {
                continue;
            }
            for (x, &y) in row[1..].iter_mut().zip(a_pivot) {
                *x -= f * y;
            }
            for (x, &y) in b_rest[r * m..r * m + m].iter_mut().zip(b_pivot) {
                *x -= f * y;
            }
        }
    }
    for k in (0..n).rev() {
        let inv = a[k * n + k];
        for j in 0..m {
            let mut s = b[k * m + j];
            for c in k + 1..n {
                s -= a[k * n + c] * b[c * m + j];
            }
            b[k * m + j] = s * inv;
        }
    }
    b.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(odd)
}

/// `(det A)'/det A = tr(A⁻¹·A')` for the `n × n` complex row-major matrix `a` with derivative
/// `d` (both overwritten), by Gaussian elimination with partial pivoting carried through the
/// derivative (forward mode): det A is the product of the pivots, so the logarithmic
/// derivative is the sum of the pivots' derivatives over the pivots. n³ complex products
/// against 4n³/3 for the solve with the n columns of A'. `None` when a pivot is zero or not
/// finite.
pub fn log_det_derivative(a: &mut [Complex64], d: &mut [Complex64], n: usize) -> Option<Complex64> {
    wide!(order n, log_det_derivative_of(a, d, n))
}

#[inline(always)]
fn log_det_derivative_of(a: &mut [Complex64], d: &mut [Complex64], n: usize) -> Option<Complex64> {
    assert_eq!(a.len(), n * n);
    assert_eq!(d.len(), n * n);
    let mut sum = Complex64::new(0.0, 0.0);
    for k in 0..n {
        let (p, best) = pivot(a, n, k)?;
        if p != k {
            for c in k..n {
                a.swap(k * n + c, p * n + c);
                d.swap(k * n + c, p * n + c);
            }
        }
        let inv = a[k * n + k].conj() * (1.0 / best);
        let dk = d[k * n + k];
        sum += dk * inv;
        let (a_top, a_rest) = a.split_at_mut((k + 1) * n);
        let (d_top, d_rest) = d.split_at_mut((k + 1) * n);
        let (ap, dp) = (
            &a_top[k * n + k + 1..k * n + n],
            &d_top[k * n + k + 1..k * n + n],
        );
        let rows = a_rest.chunks_exact_mut(n).zip(d_rest.chunks_exact_mut(n));
        for (ar, dr) in rows {
            // f = a_rk/a_kk and f' = (d_rk − f·d_kk)/a_kk; row −= f·(pivot row), and its
            // derivative −= f'·(pivot row) + f·(pivot row)'.
            let f = ar[k] * inv;
            let df = (dr[k] - f * dk) * inv;
            let (ar, dr) = (&mut ar[k + 1..], &mut dr[k + 1..]);
            for (((x, y), &pa), &pd) in ar.iter_mut().zip(dr.iter_mut()).zip(ap).zip(dp) {
                *x -= f * pa;
                *y -= df * pa + f * pd;
            }
        }
    }
    (sum.re.is_finite() && sum.im.is_finite()).then_some(sum)
}

/// The determinant of the `n × n` complex row-major matrix `a` (overwritten by its factors),
/// by the elimination of [`solve_complex`]: the product of the pivots, signed by the row swaps.
/// `None` when a pivot is zero or not finite.
pub fn determinant_complex(a: &mut [Complex64], n: usize) -> Option<Complex64> {
    let odd = eliminate(a, n, &mut [], 0)?;
    // The diagonal holds the inverse pivots.
    let inverse = (0..n).fold(Complex64::new(1.0, 0.0), |p, k| p * a[k * n + k]);
    let det = 1.0 / inverse;
    (det.re.is_finite() && det.im.is_finite()).then_some(if odd { -det } else { det })
}

/// `adj(a)·b` and `det a` for the 3 × 3 complex row-major matrix `a`, by cofactors: the
/// solution of `a·x = b` is their quotient, but the pair stays finite and smooth where `a` is
/// singular, which Newton's method for a null vector of `a` approaches by design (the
/// first-order form's characteristic matrix, docs/model.md §5.3). About 40 % fewer
/// instructions than the pivoted elimination at this order (measured: 400 against 700).
pub fn adjugate_apply3(a: &[Complex64], b: &[Complex64]) -> ([Complex64; 3], Complex64) {
    let &[a00, a01, a02, a10, a11, a12, a20, a21, a22] = a else {
        unreachable!("adjugate_apply3: a is not 3 × 3")
    };
    // Cofactors C_rc; adj(a) is their transpose.
    let c00 = a11 * a22 - a12 * a21;
    let c01 = a12 * a20 - a10 * a22;
    let c02 = a10 * a21 - a11 * a20;
    let c10 = a02 * a21 - a01 * a22;
    let c11 = a00 * a22 - a02 * a20;
    let c12 = a01 * a20 - a00 * a21;
    let c20 = a01 * a12 - a02 * a11;
    let c21 = a02 * a10 - a00 * a12;
    let c22 = a00 * a11 - a01 * a10;
    let det = a00 * c00 + a01 * c01 + a02 * c02;
    let x = [
        c00 * b[0] + c10 * b[1] + c20 * b[2],
        c01 * b[0] + c11 * b[1] + c21 * b[2],
        c02 * b[0] + c12 * b[1] + c22 * b[2],
    ];
    (x, det)
}

/// Solves `a·x = b` for the `n × n` real column-major matrix `a` (nalgebra's layout) by LU
/// factorisation with partial pivoting, in place (`a` is overwritten by its factors, `b` by
/// `x`): the Newton and tangent solves of the continuation (docs/model.md §4), which run for
/// every corrector iteration and so must not allocate. The same operations in the same order
/// as nalgebra's `a.lu().solve_mut(b)` (pivot: the first largest |a|; multipliers by the
/// reciprocal pivot; updates `a − l·u` as `a + (−l)·u`), so the results are identical to the
/// last bit. `false` when a pivot is zero (singular).
pub fn lu_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    // The first-order form's orders (its corrector and tangent systems, 3 and 4 unknowns)
    // compiled for their size: the loops unroll, the operations and their order stay.
    wide!(order n, match n {
        3 => lu_solve_of(a, 3, b),
        4 => lu_solve_of(a, 4, b),
        n => lu_solve_of(a, n, b),
    })
}

#[inline(always)]
fn lu_solve_of(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    assert_eq!(a.len(), n * n);
    assert_eq!(b.len(), n);
    for i in 0..n {
        let col = &a[i * n..(i + 1) * n];
        let (mut piv, mut best) = (i, col[i].abs());
        for (r, v) in col.iter().enumerate().skip(i + 1) {
            if v.abs() > best {
                (piv, best) = (r, v.abs());
            }
        }
        let diag = col[piv];
        if diag == 0.0 {
            continue;
        }
        if piv != i {
            for c in 0..n {
                a.swap(c * n + i, c * n + piv);
            }
            b.swap(i, piv);
        }
        let inv = 1.0 / diag;
        let (left, right) = a.split_at_mut((i + 1) * n);
        let l = &mut left[i * n + i + 1..];
        for x in l.iter_mut() {
            *x *= inv;
        }
        for k in 0..n - i - 1 {
            let column = &mut right[k * n..(k + 1) * n];
            let u = -column[i];
            for (x, &y) in column[i + 1..].iter_mut().zip(l.iter()) {
                *x += u * y;
            }
        }
    }
    // Forward substitution with the unit lower factor, then back substitution.
    for i in 0..n.saturating_sub(1) {
        let c = -b[i];
        for (x, &y) in b[i + 1..].iter_mut().zip(&a[i * n + i + 1..(i + 1) * n]) {
            *x += c * y;
        }
    }
    for i in (0..n).rev() {
        let d = a[i * n + i];
        if d == 0.0 {
            return false;
        }
        let c = b[i] / d;
        b[i] = c;
        for (x, &y) in b[..i].iter_mut().zip(&a[i * n..i * n + i]) {
            *x += -c * y;
        }
    }
    true
}

/// Diagonal similarity scaling by powers of two so that rows and columns have comparable norms.
#[inline(always)]
fn balance(a: &mut [f64], n: usize) {
    const RADIX: f64 = 2.0;
    let sqrdx = RADIX * RADIX;
    let mut done = false;
    while !done {
        done = true;
        for i in 0..n {
            let (mut r, mut c) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += a[j * n + i].abs();
                    r += a[i * n + j].abs();
                }
            }
            if c != 0.0 && r != 0.0 {
                let mut g = r / RADIX;
                let mut f = 1.0;
                let s = c + r;
                while c < g {
                    f *= RADIX;
                    c *= sqrdx;
                }
                g = r * RADIX;
                while c > g {
                    f /= RADIX;
                    c /= sqrdx;
                }
                if (c + r) / f < 0.95 * s {
                    done = false;
                    let g = 1.0 / f;
                    for j in 0..n {
                        a[i * n + j] *= g;
                    }
                    for j in 0..n {
                        a[j * n + i] *= f;
                    }
                }
            }
        }
    }
}

/// Householder reduction to upper Hessenberg form (similarity transform).
#[inline(always)]
fn hessenberg(a: &mut [f64], n: usize) {
    let mut v = vec![0.0; n];
    let mut w = vec![0.0; n];
    for k in 0..n.saturating_sub(2) {
        let mut norm = 0.0;
        for i in k + 1..n {
            norm += a[i * n + k] * a[i * n + k];
        }
        let norm = norm.sqrt();
        if norm == 0.0 {
            continue;
        }
        let x0 = a[(k + 1) * n + k];
        let alpha = if x0 > 0.0 { -norm } else { norm };
        for i in k + 1..n {
            v[i] = a[i * n + k];
        }
        v[k + 1] -= alpha;
        let vv: f64 = (k + 1..n).map(|i| v[i] * v[i]).sum();
        if vv == 0.0 {
            continue;
        }
        let beta = 2.0 / vv;
        // A ← (I − βvvᵀ)·A on rows k+1.., columns k.. (w = β·vᵀA accumulated row by row,
        // so that every pass runs along contiguous rows).
        w[k..].fill(0.0);
        for i in k + 1..n {
            let vi = v[i];
            for (wj, &aij) in w[k..].iter_mut().zip(&a[i * n + k..(i + 1) * n]) {
                *wj += vi * aij;
            }
        }
        for i in k + 1..n {
            let vi = beta * v[i];
            for (aij, &wj) in a[i * n + k..(i + 1) * n].iter_mut().zip(&w[k..]) {
                *aij -= vi * wj;
            }
        }
        // A ← A·(I − βvvᵀ) on all rows, columns k+1..
        let vk = &v[k + 1..n];
        for row in a.chunks_exact_mut(n) {
            let row = &mut row[k + 1..];
            let s: f64 = row.iter().zip(vk).map(|(x, y)| x * y).sum::<f64>() * beta;
            for (x, &y) in row.iter_mut().zip(vk) {
                *x -= s * y;
            }
        }
        // Exact zeros below the subdiagonal.
        a[(k + 1) * n + k] = alpha;
        for i in k + 2..n {
            a[i * n + k] = 0.0;
        }
    }
}

#[inline]
fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 {
        a.abs()
    } else {
        -a.abs()
    }
}

/// Francis double-shift QR on an upper Hessenberg matrix; eigenvalues appended to `out`.
///
/// Long (≈ 150 lines) on purpose: deflation search, exceptional shifts, the double-shift bulge
/// chase and the 2 × 2 block solve share the active-window indices of one iteration; split
/// apart they would pass half a dozen indices and the matrix between them.
#[inline(always)]
fn hqr(a: &mut [f64], n: usize, out: &mut Vec<Complex64>) -> Result<(), EigenError> {
    let idx = |i: usize, j: usize| i * n + j;
    let eps = f64::EPSILON;
    let mut anorm = 0.0;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            anorm += a[idx(i, j)].abs();
        }
    }
    let mut nn = n as isize - 1;
    let mut t = 0.0;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let nu = nn as usize;
            // Look for a single small subdiagonal element.
            let mut l = nu;
            while l >= 1 {
                let mut s = a[idx(l - 1, l - 1)].abs() + a[idx(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[idx(l, l - 1)].abs() <= eps * s {
                    a[idx(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[idx(nu, nu)];
            if l == nu {
                out.push(Complex64::new(x + t, 0.0));
                nn -= 1;
                break;
            }
            let mut y = a[idx(nu - 1, nu - 1)];
            let mut w = a[idx(nu, nu - 1)] * a[idx(nu - 1, nu)];
            if l == nu - 1 {
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let mut z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    z = p + sign(z, p);
                    let r1 = x + z;
                    let r2 = if z != 0.0 { x - w / z } else { r1 };
                    out.push(Complex64::new(r1, 0.0));
                    out.push(Complex64::new(r2, 0.0));
                } else {
                    out.push(Complex64::new(x + p, z));
                    out.push(Complex64::new(x + p, -z));
                }
                nn -= 2;
                break;
            }
            if its >= 30 * n.max(10) {
                return Err(EigenError { n });
            }
            if its > 0 && its % 10 == 0 {
                // Exceptional shift.
                t += x;
                for i in 0..=nu {
                    a[idx(i, i)] -= x;
                }
                let s = a[idx(nu, nu - 1)].abs() + a[idx(nu - 1, nu - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Form the shift and look for two consecutive small subdiagonal elements.
            let mut m = nu - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = a[idx(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[idx(m + 1, m)] + a[idx(m, m + 1)];
                q = a[idx(m + 1, m + 1)] - z - rr - ss;
                r = a[idx(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = a[idx(m, m - 1)].abs() * (q.abs() + r.abs());
                let v =
                    p.abs() * (a[idx(m - 1, m - 1)].abs() + z.abs() + a[idx(m + 1, m + 1)].abs());
                if u <= eps * v {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=nu {
                a[idx(i, i - 2)] = 0.0;
                if i != m + 2 {
                    a[idx(i, i - 3)] = 0.0;
                }
            }
            // Double QR step on rows l..=nu and columns m..=nu.
            for k in m..nu {
                if k != m {
                    p = a[idx(k, k - 1)];
                    q = a[idx(k + 1, k - 1)];
                    r = if k != nu - 1 {
                        a[idx(k + 2, k - 1)]
                    } else {
                        0.0
                    };
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let s = sign((p * p + q * q + r * r).sqrt(), p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            a[idx(k, k - 1)] = -a[idx(k, k - 1)];
                        }
                    } else {
                        a[idx(k, k - 1)] = -s * x;
                    }
                    p += s;
                    x = p / s;
                    y = q / s;
                    let z = r / s;
                    q /= p;
                    r /= p;
                    // Rows k, k+1 (and k+2) as slices of the active columns, the columns' three
                    // entries of each row together: no index is checked in these loops, which
                    // are most of the iteration's work. The same operations in the same order.
                    let three = k != nu - 1;
                    let (r0, rest) = a[k * n..].split_at_mut(n);
                    let (r1, rest) = rest.split_at_mut(n);
                    let (r0, r1) = (&mut r0[k..=nu], &mut r1[k..=nu]);
                    if three {
                        let r2 = &mut rest[k..=nu];
                        for ((a0, a1), a2) in r0.iter_mut().zip(r1.iter_mut()).zip(r2.iter_mut()) {
                            let mut pp = *a0 + q * *a1;
                            pp += r * *a2;
                            *a2 -= pp * z;
                            *a1 -= pp * y;
                            *a0 -= pp * x;
                        }
                    } else {
                        for (a0, a1) in r0.iter_mut().zip(r1.iter_mut()) {
                            let pp = *a0 + q * *a1;
                            *a1 -= pp * y;
                            *a0 -= pp * x;
                        }
                    }
                    let mmin = nu.min(k + 3);
                    for i in l..=mmin {
                        let row = &mut a[i * n + k..];
                        let mut pp = x * row[0] + y * row[1];
                        if three {
                            pp += z * row[2];
                            row[2] -= pp * r;
                        }
                        row[1] -= pp * q;
                        row[0] -= pp;
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    std::thread_local! {
        /// This thread takes the portable code of every [`wide!`] kernel.
        pub(crate) static PORTABLE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }

    /// `f()` by the portable build of the kernels and by the AVX2 + FMA build, on this thread
    /// (`f` must not hand kernels to other threads). On a processor without AVX2 both are the
    /// portable build, and the comparisons check nothing: they are for the AVX2 machines this
    /// is built and tested on (the CI machine is one).
    pub(crate) fn both_builds<R>(f: impl Fn() -> R) -> (R, R) {
        /// Back to the default even if `f` panics (the thread runs other tests after).
        struct Reset;
        impl Drop for Reset {
            fn drop(&mut self) {
                PORTABLE.with(|p| p.set(false));
            }
        }
        let _reset = Reset;
        PORTABLE.with(|p| p.set(true));
        let portable = f();
        PORTABLE.with(|p| p.set(false));
        (portable, f())
    }

    pub(crate) fn bits_of(v: &[Complex64]) -> Vec<(u64, u64)> {
        v.iter().map(|z| (z.re.to_bits(), z.im.to_bits())).collect()
    }

    /// Every kernel with a wide build gives the portable build's values to the bit
    /// (docs/model.md §5.1): the eigenvalues, the complex solves at the fixed orders and
    /// another (one and several right-hand sides), the kept factors, the logarithmic
    /// derivative of the determinant and the real LU solve.
    #[test]
    fn the_wide_kernels_are_the_portable_ones_to_the_bit() {
        let mut seed = 11u64;
        let mut cmat = |n: usize| -> Vec<Complex64> {
            (0..n)
                .map(|_| Complex64::new(lcg(&mut seed), lcg(&mut seed)))
                .collect()
        };
        for n in [3, 7, 8, 11, 15, 19, 23] {
            let a = cmat(n * n);
            let d = cmat(n * n);
            let b = cmat(n * 3);
            let (p, w) = both_builds(|| {
                let mut one = b[..n].to_vec();
                let ok1 = solve_complex(&mut a.clone(), n, &mut one);
                let mut many = b.clone();
                let ok3 = solve_complex_many(&mut a.clone(), n, &mut many, 3);
                let mut lu = ComplexLu::default();
                let mut kept = b[..n].to_vec();
                let okk = lu.factor(&a, n) && lu.solve(&mut kept);
                let ld = log_det_derivative(&mut a.clone(), &mut d.clone(), n);
                (
                    ok1,
                    ok3,
                    okk,
                    bits_of(&one),
                    bits_of(&many),
                    bits_of(&kept),
                    ld.map(|z| bits_of(&[z])),
                )
            });
            assert!(
                p.0 && p.1 && p.2 && p.6.is_some(),
                "n = {n}: a random matrix is regular"
            );
            assert_eq!(p, w, "n = {n}");
        }
        for n in [6, 8, 20, 76] {
            let a: Vec<f64> = (0..n * n).map(|_| lcg(&mut seed)).collect();
            let b: Vec<f64> = (0..n).map(|_| lcg(&mut seed)).collect();
            let (p, w) = both_builds(|| {
                let eig = eigenvalues(&mut a.clone(), n).map(|e| bits_of(&e));
                let mut x = b.clone();
                let ok = lu_solve(&mut a.clone(), n, &mut x);
                (eig, ok, x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            });
            assert!(p.0.as_ref().is_ok_and(|e| e.len() == n) && p.1, "n = {n}");
            assert_eq!(p, w, "n = {n}");
        }
    }

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    /// Factors kept and solved with: the solution of `solve_complex` to the bit, at the fixed
    /// orders and another, for matrices that pivot, skip zero multipliers, and are singular.
    #[test]
    fn kept_factors_solve_as_solve_complex_to_the_bit() {
        let mut seed = 5u64;
        let mut lu = ComplexLu::default();
        let bits = bits_of;
        for n in [3, 7, 11, 19] {
            for case in 0..3 {
                let mut a: Vec<Complex64> = (0..n * n)
                    .map(|_| Complex64::new(lcg(&mut seed), lcg(&mut seed)))
                    .collect();
                match case {
                    1 => (1..n).for_each(|r| a[r * n] = Complex64::new(0.0, 0.0)),
                    2 => {
                        let row: Vec<Complex64> = a[..n].to_vec();
                        a[n..2 * n].copy_from_slice(&row);
                    }
                    _ => {}
                }
                let ok = lu.factor(&a, n);
                // Two right-hand sides with the same factors.
                for _ in 0..2 {
                    let b: Vec<Complex64> = (0..n)
                        .map(|_| Complex64::new(lcg(&mut seed), lcg(&mut seed)))
                        .collect();
                    let mut want = b.clone();
                    let solved = solve_complex(&mut a.clone(), n, &mut want);
                    assert_eq!(ok, solved, "n = {n}, case {case}");
                    if ok {
                        let mut got = b.clone();
                        assert!(lu.solve(&mut got));
                        assert_eq!(bits(&got), bits(&want), "n = {n}, case {case}");
                    }
                }
            }
        }
    }

    /// The logarithmic derivative of det(A + s·B) at s = 0 against tr(A⁻¹·B) from the solve
    /// with B's columns, and against a central difference of log det (nalgebra's determinant).
    #[test]
    fn log_det_derivative_is_the_trace_of_the_solve() {
        let mut seed = 23u64;
        for n in [1, 3, 11, 19] {
            let a: Vec<Complex64> = (0..n * n)
                .map(|_| Complex64::new(lcg(&mut seed), lcg(&mut seed)))
                .collect();
            let b: Vec<Complex64> = (0..n * n)
                .map(|_| Complex64::new(lcg(&mut seed), lcg(&mut seed)))
                .collect();
            let got = log_det_derivative(&mut a.clone(), &mut b.clone(), n).expect("regular");
            let mut x = b.clone();
            assert!(solve_complex_many(&mut a.clone(), n, &mut x, n));
            let trace: Complex64 = (0..n).map(|i| x[i * n + i]).sum();
            assert!(
                (got - trace).norm() <= 1e-10 * (1.0 + trace.norm()),
                "n = {n}: {got} vs {trace}"
            );
            let h = 1e-6;
            let det = |s: f64| {
                let m: Vec<Complex64> = a.iter().zip(&b).map(|(p, q)| p + q * s).collect();
                nalgebra::DMatrix::from_row_slice(n, n, &m).determinant()
            };
            let fd = (det(h).ln() - det(-h).ln()) / (2.0 * h);
            assert!(
                (got - fd).norm() <= 1e-6 * (1.0 + fd.norm()),
                "n = {n}: {got} vs {fd}"
            );
        }
    }

    /// The complex determinant against nalgebra's (an independent LU), on random matrices of
    /// the orders used, a permutation (sign of the row swaps alone) and a singular matrix.
    #[test]
    fn complex_determinant_is_nalgebras() {
        let mut seed = 11u64;
        for n in [1, 3, 7, 19] {
            let a: Vec<Complex64> = (0..n * n)
                .map(|_| Complex64::new(lcg(&mut seed), lcg(&mut seed)))
                .collect();
            let want = nalgebra::DMatrix::from_row_slice(n, n, &a).determinant();
            let got = determinant_complex(&mut a.clone(), n).expect("regular");
            assert!(
                (got - want).norm() <= 1e-11 * want.norm(),
                "n = {n}: {got} vs {want}"
            );
        }
        // Rows in the order 1, 2, 0 (one cycle of three: even) and 1, 0, 2 (one swap: odd).
        let one = Complex64::new(1.0, 0.0);
        let perm = |order: [usize; 3]| {
            let mut a = vec![Complex64::new(0.0, 0.0); 9];
            for (r, &c) in order.iter().enumerate() {
                a[r * 3 + c] = one;
            }
            determinant_complex(&mut a, 3)
        };
        assert_eq!(perm([1, 2, 0]), Some(one));
        assert_eq!(perm([1, 0, 2]), Some(-one));
        let mut singular = vec![one; 4];
        assert_eq!(determinant_complex(&mut singular, 2), None);
    }

    /// adj(a)·b and det a at order 3 against the pivoted solve and nalgebra's determinant on
    /// random matrices, and at a singular matrix (rank 2): det 0 and adj(a)·b in its null space.
    #[test]
    fn the_adjugate_is_the_solve_times_the_determinant() {
        let mut seed = 5u64;
        let rand = |seed: &mut u64| Complex64::new(lcg(seed), lcg(seed));
        for _ in 0..20 {
            let a: Vec<Complex64> = (0..9).map(|_| rand(&mut seed)).collect();
            let b: Vec<Complex64> = (0..3).map(|_| rand(&mut seed)).collect();
            let (adj_b, det) = adjugate_apply3(&a, &b);
            let want = nalgebra::DMatrix::from_row_slice(3, 3, &a).determinant();
            assert!(
                (det - want).norm() <= 1e-13 * (1.0 + want.norm()),
                "{det} vs {want}"
            );
            let mut x = b.clone();
            assert!(solve_complex(&mut a.clone(), 3, &mut x));
            for (p, q) in adj_b.iter().zip(&x) {
                assert!(
                    (p - q * det).norm() <= 1e-12 * (1.0 + (q * det).norm()),
                    "{p} vs {q}"
                );
            }
        }
        // Third row = first + second: singular (rank 2).
        let mut a: Vec<Complex64> = (0..6).map(|_| rand(&mut seed)).collect();
        let third: Vec<Complex64> = (0..3).map(|c| a[c] + a[3 + c]).collect();
        a.extend(third);
        let b: Vec<Complex64> = (0..3).map(|_| rand(&mut seed)).collect();
        let (y, det) = adjugate_apply3(&a, &b);
        assert!(det.norm() <= 1e-14, "{det}");
        let ay: Vec<Complex64> = (0..3)
            .map(|r| (0..3).map(|c| a[r * 3 + c] * y[c]).sum())
            .collect();
        let scale = y.iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert!(scale > 1e-3, "adj(a)·b vanished: {y:?}");
        assert!(ay.iter().all(|z| z.norm() <= 1e-13 * scale), "{ay:?}");
        // Nearly singular (as T near a root): Newton's step δs = −1/(uᴴx), x = a⁻¹b, and its
        // vector x/(uᴴx), formed from the pivoted solve and from the adjugate (δs ≈ ε).
        for eps in [1e-6, 1e-10] {
            let mut near = a.clone();
            near[8] += Complex64::new(eps, 0.5 * eps);
            let u: Vec<Complex64> = (0..3).map(|_| rand(&mut seed)).collect();
            let dot =
                |p: &[Complex64]| -> Complex64 { u.iter().zip(p).map(|(a, b)| a.conj() * b).sum() };
            let mut x = b.clone();
            assert!(solve_complex(&mut near.clone(), 3, &mut x));
            let (xt, det) = adjugate_apply3(&near, &b);
            let (ds_lu, ds_adj) = (-1.0 / dot(&x), -det / dot(&xt));
            // Both to the working precision of the root, |a|·1e-16 (relative to δs itself
            // both lose cond(a)·1e-16).
            assert!(
                (ds_lu - ds_adj).norm() <= 1e-14,
                "ε = {eps}: {ds_lu} vs {ds_adj}"
            );
            for (p, q) in x.iter().zip(&xt) {
                let (p, q) = (p / dot(&x), q / dot(&xt));
                assert!(
                    (p - q).norm() <= 1e-6 * (1.0 + p.norm()),
                    "ε = {eps}: {p} vs {q}"
                );
            }
        }
    }

    /// The real LU solve against nalgebra's `LU`, bit for bit: random matrices (pivoting at
    /// every step), one with a zero column (singular) and a permutation with exact zeros.
    #[test]
    fn lu_solve_is_nalgebras_lu_to_the_bit() {
        let mut seed = 11u64;
        // 3 and 4 are compiled for their size (the first-order form's corrector and tangent).
        for &n in &[1usize, 2, 3, 4, 5, 7, 8, 23, 40] {
            for trial in 0..6 {
                let mut m = nalgebra::DMatrix::from_fn(n, n, |_, _| lcg(&mut seed));
                if trial == 5 && n > 2 {
                    // A permutation-like matrix: exact zeros below the pivots.
                    m = nalgebra::DMatrix::from_fn(n, n, |i, j| ((i + 1) % n == j) as u8 as f64);
                }
                let b = nalgebra::DVector::from_fn(n, |_, _| lcg(&mut seed));
                let mut expected = b.clone();
                let ok = m.clone().lu().solve_mut(&mut expected);
                let (mut a, mut x) = (m.as_slice().to_vec(), b.as_slice().to_vec());
                assert_eq!(lu_solve(&mut a, n, &mut x), ok);
                assert!(ok);
                let same = x
                    .iter()
                    .zip(expected.iter())
                    .all(|(u, v)| u.to_bits() == v.to_bits());
                assert!(same, "n = {n}, trial {trial}: {x:?} vs {expected:?}");
            }
        }
        for n in [3, 4, 5] {
            let mut m = nalgebra::DMatrix::from_fn(n, n, |_, _| lcg(&mut seed));
            m.column_mut(2).fill(0.0);
            let (mut a, mut x) = (m.as_slice().to_vec(), vec![1.0; n]);
            assert!(!m
                .clone()
                .lu()
                .solve_mut(&mut nalgebra::DVector::from_element(n, 1.0)));
            assert!(!lu_solve(&mut a, n, &mut x));
        }
    }

    #[test]
    fn matches_nalgebra_on_random_matrices() {
        let mut seed = 7u64;
        for &n in &[1usize, 2, 3, 5, 12, 18, 40, 76] {
            for _ in 0..5 {
                let data: Vec<f64> = (0..n * n).map(|_| lcg(&mut seed)).collect();
                let m = nalgebra::DMatrix::from_row_slice(n, n, &data);
                let reference = sorted(m.complex_eigenvalues().iter().copied().collect());
                let mut a = data.clone();
                let ours = sorted(eigenvalues(&mut a, n).unwrap());
                assert_eq!(ours.len(), n);
                // Match each reference eigenvalue to the nearest of ours.
                for z in &reference {
                    let d = ours
                        .iter()
                        .map(|w| (w - z).norm())
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        d < 1e-9 * (1.0 + z.norm()),
                        "n={n}: {z} missing (distance {d})"
                    );
                }
            }
        }
    }

    #[test]
    fn companion_of_known_polynomial() {
        // (s − 1)(s + 2)(s² + 2s + 5): roots 1, −2, −1 ± 2i.
        // s⁴ + 3s³ + 5s² + s − 10.
        let c = [3.0, 5.0, 1.0, -10.0];
        let n = 4;
        let mut a = vec![0.0; 16];
        for j in 0..n {
            a[j] = -c[j];
        }
        for i in 1..n {
            a[i * n + i - 1] = 1.0;
        }
        let e = sorted(eigenvalues(&mut a, n).unwrap());
        let want = sorted(vec![
            Complex64::new(1.0, 0.0),
            Complex64::new(-2.0, 0.0),
            Complex64::new(-1.0, 2.0),
            Complex64::new(-1.0, -2.0),
        ]);
        for (x, y) in e.iter().zip(&want) {
            assert!((x - y).norm() < 1e-12, "{x} vs {y}");
        }
    }

    #[test]
    fn complex_solve_against_residual_and_pivoting() {
        // A matrix whose (0,0) entry is zero needs pivoting; the solution is checked through
        // the residual of the original system.
        let n = 7;
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let a0: Vec<Complex64> = (0..n * n)
            .map(|k| {
                if k == 0 {
                    Complex64::new(0.0, 0.0)
                } else {
                    Complex64::new(rnd(), rnd())
                }
            })
            .collect();
        let b0: Vec<Complex64> = (0..n).map(|_| Complex64::new(rnd(), rnd())).collect();
        let mut x = b0.clone();
        assert!(solve_complex(&mut a0.clone(), n, &mut x));
        for r in 0..n {
            let ax: Complex64 = (0..n).map(|c| a0[r * n + c] * x[c]).sum();
            assert!((ax - b0[r]).norm() < 1e-12, "row {r}: {ax} vs {}", b0[r]);
        }
        // Three right-hand sides at once, each against its own residual.
        let m = 3;
        let b3: Vec<Complex64> = (0..n * m).map(|_| Complex64::new(rnd(), rnd())).collect();
        let mut x3 = b3.clone();
        assert!(solve_complex_many(&mut a0.clone(), n, &mut x3, m));
        for r in 0..n {
            for j in 0..m {
                let ax: Complex64 = (0..n).map(|c| a0[r * n + c] * x3[c * m + j]).sum();
                assert!((ax - b3[r * m + j]).norm() < 1e-12, "row {r}, rhs {j}");
            }
        }
        // A singular matrix is reported, not solved.
        let mut s = vec![Complex64::new(1.0, 1.0); 4];
        let mut y = vec![Complex64::new(1.0, 0.0); 2];
        assert!(!solve_complex(&mut s, 2, &mut y));
    }

    /// The fixed-order solves are the general elimination to the bit (same operations, same
    /// order), with and without pivoting, zero multipliers included, and singular alike.
    #[test]
    fn fixed_order_solves_are_the_general_elimination_to_the_bit() {
        let mut seed = 11u64;
        let mut rnd = || lcg(&mut seed);
        for n in [3usize, 11, 19] {
            for case in 0..6 {
                let mut a0: Vec<Complex64> =
                    (0..n * n).map(|_| Complex64::new(rnd(), rnd())).collect();
                match case {
                    // Diagonally dominant: no row swaps.
                    0 => (0..n).for_each(|k| a0[k * n + k] += Complex64::new(4.0 * n as f64, 0.0)),
                    // Zeros below the first pivot: multipliers that are skipped.
                    1 => (1..n).for_each(|r| a0[r * n] = Complex64::new(0.0, 0.0)),
                    // Singular: two equal rows.
                    2 => {
                        let row: Vec<Complex64> = a0[..n].to_vec();
                        a0[n..2 * n].copy_from_slice(&row);
                    }
                    _ => {}
                }
                let b0: Vec<Complex64> = (0..n).map(|_| Complex64::new(rnd(), rnd())).collect();
                let (mut a1, mut b1) = (a0.clone(), b0.clone());
                let (mut a2, mut b2) = (a0.clone(), b0.clone());
                let ok1 = solve_complex(&mut a1, n, &mut b1);
                let ok2 = eliminate(&mut a2, n, &mut b2, 1).is_some();
                assert_eq!(ok1, ok2, "n = {n}, case {case}");
                let bits = bits_of;
                if ok1 {
                    assert_eq!(bits(&b1), bits(&b2), "n = {n}, case {case}");
                }
            }
        }
    }
}
