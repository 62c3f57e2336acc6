//! Interpolation weights at an arbitrary point from scattered particles.
//!
//! * Shepard: φ_j = W_j V_j / Σ_l W_l V_l (zeroth-order consistent).
//! * Moving least squares with a linear basis (Lancaster & Salkauskas 1981; the form used by
//!   the MLPG_R code of Ma & Zhou 2009): with y_j = (x_j − x)/h and P_j = [1, y_j],
//!   M = Σ_j ω_j P_j P_jᵀ, ω_j = W_j V_j, and φ_j = ω_j (M⁻¹ e₀)·P_j. It reproduces constant
//!   and linear fields exactly. Where M is near singular (fewer than three non-collinear
//!   neighbours, as in a splash) the weights fall back to Shepard's.

use crate::case::Interpolation;
use crate::kernel::Kernel;

/// Computes interpolation weights at `x` over candidate particles `cand` (indices into `pos`,
/// `vol`), writing `(slot, weight)` into `out` where `slot` is the position in `cand`.
/// Returns false (and leaves `out` empty) when no candidate lies inside the support.
pub fn weights(
    method: Interpolation,
    kernel: &Kernel,
    x: [f64; 2],
    cand: &[u32],
    pos: &[[f64; 2]],
    vol: &[f64],
    out: &mut Vec<(u32, f64)>,
) -> bool {
    weights_by(
        method,
        kernel,
        x,
        cand.len(),
        |s| pos[cand[s] as usize],
        |s| vol[cand[s] as usize],
        out,
    )
}

/// [`weights`] over candidates already gathered into contiguous arrays (`pos[s]`, `vol[s]` of
/// slot s): the same arithmetic in the same order, so the same bits, without the indirection.
/// The pressure assembly evaluates M + 1 points over one particle's candidates and gathers
/// them once.
pub fn weights_gathered(
    method: Interpolation,
    kernel: &Kernel,
    x: [f64; 2],
    pos: &[[f64; 2]],
    vol: &[f64],
    out: &mut Vec<(u32, f64)>,
) -> bool {
    weights_by(method, kernel, x, pos.len(), |s| pos[s], |s| vol[s], out)
}

#[inline(always)]
fn weights_by(
    method: Interpolation,
    kernel: &Kernel,
    x: [f64; 2],
    n: usize,
    pos: impl Fn(usize) -> [f64; 2],
    vol: impl Fn(usize) -> f64,
    out: &mut Vec<(u32, f64)>,
) -> bool {
    out.clear();
    let inv_h = 1.0 / kernel.h;
    // Candidates certainly outside the support are skipped before the square root: past
    // r² > (2h(1 + 1e-12))² the kernel is zero whatever the rounding of r and q.
    let outside = {
        let s = kernel.support() * (1.0 + 1e-12);
        s * s
    };
    let mut sum = 0.0;
    let (mut m00, mut m01, mut m02, mut m11, mut m12, mut m22) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for slot in 0..n {
        let pj = pos(slot);
        let (dx, dy) = (pj[0] - x[0], pj[1] - x[1]);
        let r2 = dx * dx + dy * dy;
        if r2 > outside {
            continue;
        }
        let r = r2.sqrt();
        let w = kernel.w(r) * vol(slot);
        if w <= 0.0 {
            continue;
        }
        out.push((slot as u32, w));
        sum += w;
        if method != Interpolation::Shepard {
            let (a, b) = (dx * inv_h, dy * inv_h);
            m00 += w;
            m01 += w * a;
            m02 += w * b;
            m11 += w * a * a;
            m12 += w * a * b;
            m22 += w * b * b;
        }
    }
    if out.is_empty() {
        return false;
    }
    if method == Interpolation::MlsQuadratic && quadratic(kernel, x, &pos, out) {
        return true;
    }
    if method != Interpolation::Shepard {
        // c = M⁻¹ e₀ by the cofactors of the symmetric 3×3 matrix.
        let c00 = m11 * m22 - m12 * m12;
        let c01 = m02 * m12 - m01 * m22;
        let c02 = m01 * m12 - m02 * m11;
        let det = m00 * c00 + m01 * c01 + m02 * c02;
        // Conditioning guard: the moment matrix of a well-supported neighbourhood has
        // det ≈ m00³ · O(0.1–0.3); below 1e-3·m00³ the linear fit is unreliable.
        if det > 1e-3 * m00 * m00 * m00 {
            let (c0, c1, c2) = (c00 / det, c01 / det, c02 / det);
            for (slot, w) in out.iter_mut() {
                let pj = pos(*slot as usize);
                let (a, b) = ((pj[0] - x[0]) * inv_h, (pj[1] - x[1]) * inv_h);
                *w *= c0 + c1 * a + c2 * b;
            }
            return true;
        }
    }
    for (_, w) in out.iter_mut() {
        *w /= sum;
    }
    true
}

/// Quadratic-basis MLS: P = [1, a, b, a², ab, b²] with (a, b) = (x_j − x)/h; φ_j = ω_j (M⁻¹e₀)·P_j.
/// Reproduces quadratic fields exactly. `out` holds (slot, ω_j) on entry; returns false (and
/// leaves `out` untouched) when M is near singular.
fn quadratic(
    kernel: &Kernel,
    x: [f64; 2],
    pos: &impl Fn(usize) -> [f64; 2],
    out: &mut [(u32, f64)],
) -> bool {
    use nalgebra::{Matrix6, Vector6};
    let inv_h = 1.0 / kernel.h;
    let basis = |j: u32| {
        let p = pos(j as usize);
        let (a, b) = ((p[0] - x[0]) * inv_h, (p[1] - x[1]) * inv_h);
        Vector6::new(1.0, a, b, a * a, a * b, b * b)
    };
    let mut m = Matrix6::<f64>::zeros();
    for &(s, w) in out.iter() {
        let p = basis(s);
        m += w * p * p.transpose();
    }
    let scale = m[(0, 0)];
    let Some(chol) = (m / scale).cholesky() else {
        return false;
    };
    // reject ill-conditioned fits (one-sided or sparse supports): smallest pivot
    if (0..6)
        .map(|k| chol.l_dirty()[(k, k)])
        .fold(f64::INFINITY, f64::min)
        < 1e-3
    {
        return false;
    }
    let c = chol.solve(&Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)) / scale;
    for (s, w) in out.iter_mut() {
        *w *= c.dot(&basis(*s));
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::KernelKind;

    #[test]
    fn mls_reproduces_linear_fields_on_jittered_particles() {
        let dx = 0.01;
        let k = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
        let mut s = 3u64;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut pos = Vec::new();
        for i in 0..10 {
            for j in 0..10 {
                pos.push([
                    i as f64 * dx + 0.4 * dx * rnd(),
                    j as f64 * dx + 0.4 * dx * rnd(),
                ]);
            }
        }
        let vol = vec![dx * dx; pos.len()];
        let cand: Vec<u32> = (0..pos.len() as u32).collect();
        let f = |p: [f64; 2]| 3.0 + 2.0 * p[0] - 5.0 * p[1];
        let mut out = Vec::new();
        let x = [0.043, 0.051];
        assert!(weights(
            Interpolation::Mls,
            &k,
            x,
            &cand,
            &pos,
            &vol,
            &mut out
        ));
        let v: f64 = out.iter().map(|&(s, w)| w * f(pos[s as usize])).sum();
        assert!((v - f(x)).abs() < 1e-12, "{v} vs {}", f(x));
        // Shepard reproduces constants only
        assert!(weights(
            Interpolation::Shepard,
            &k,
            x,
            &cand,
            &pos,
            &vol,
            &mut out
        ));
        let one: f64 = out.iter().map(|&(_, w)| w).sum();
        assert!((one - 1.0).abs() < 1e-12);
    }
}
