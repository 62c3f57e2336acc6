//! Interpolation weights at an arbitrary point from scattered particles.
//!
//! * Shepard: φ_j = W_j V_j / Σ_l W_l V_l (zeroth-order consistent).
//! * Moving least squares with a linear basis (Lancaster & Salkauskas 1981; the form used by
//!   the MLPG_R code of Ma & Zhou 2009): with y_j = (x_j − x)/h and P_j = [1, y_j],
//!   M = Σ_j ω_j P_j P_jᵀ, ω_j = W_j V_j, and φ_j = ω_j (M⁻¹ e₀)·P_j. It reproduces constant
//!   and linear fields exactly. Where M is near singular (fewer than three non-collinear
//!   neighbours, as in a splash) the weights fall back to Shepard's.

use crate::case::{Interpolation, KernelKind};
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

/// Candidates gathered once for many evaluation points (the pressure assembly evaluates M + 1
/// points over one particle's candidates), as separate coordinate arrays so that the kernel
/// loop of [`Gathered::weights_dense`] vectorises.
#[derive(Default)]
pub struct Gathered {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vol: Vec<f64>,
    /// Per slot: the unscaled kernel weight ω_s, then the weight φ_s (dense, zero outside).
    pub w: Vec<f64>,
    /// Per slot: (x_s − x)/h and (y_s − y)/h of the last evaluation point.
    a: Vec<f64>,
    b: Vec<f64>,
    sparse: Vec<(u32, f64)>,
}

impl Gathered {
    /// Empties the candidate arrays.
    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.vol.clear();
    }

    /// Appends one candidate.
    pub fn push(&mut self, p: [f64; 2], vol: f64) {
        self.x.push(p[0]);
        self.y.push(p[1]);
        self.vol.push(vol);
    }

    /// The weights of [`weights`] at `x` over the gathered candidates, dense: `self.w[s]` for
    /// every slot s, zero outside the support. Returns false when no candidate lies inside it.
    ///
    /// For the linear MLS with the Wendland kernel (the default) the kernel values are taken in
    /// one branch-free pass over all slots, which the compiler vectorises, and the sums run in
    /// slot order as in [`weights`]: a slot outside the support adds an exact zero to each of
    /// them, so the weights are the same to the bit (tested against [`weights`]). Other
    /// methods and kernels go through [`weights`] and are scattered.
    pub fn weights_dense(&mut self, method: Interpolation, kernel: &Kernel, x: [f64; 2]) -> bool {
        let n = self.x.len();
        self.w.clear();
        self.w.resize(n, 0.0);
        if method != Interpolation::Mls || kernel.kind != KernelKind::WendlandC2 {
            let (px, py, vol) = (&self.x, &self.y, &self.vol);
            let mut sparse = std::mem::take(&mut self.sparse);
            let inside = weights_by(
                method,
                kernel,
                x,
                n,
                |s| [px[s], py[s]],
                |s| vol[s],
                &mut sparse,
            );
            for &(s, w) in &sparse {
                self.w[s as usize] = w;
            }
            self.sparse = sparse;
            return inside;
        }
        self.a.resize(n, 0.0);
        self.b.resize(n, 0.0);
        wendland_pass(kernel, x, self);
        let mut inside = false;
        let mut sum = 0.0;
        let (mut m00, mut m01, mut m02, mut m11, mut m12, mut m22) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for ((&w, &a), &b) in self.w.iter().zip(&self.a).zip(&self.b) {
            inside |= w > 0.0;
            sum += w;
            m00 += w;
            m01 += w * a;
            m02 += w * b;
            m11 += w * a * a;
            m12 += w * a * b;
            m22 += w * b * b;
        }
        if !inside {
            return false;
        }
        if let Some([c0, c1, c2]) = linear_fit([m00, m01, m02, m11, m12, m22]) {
            for ((w, &a), &b) in self.w.iter_mut().zip(&self.a).zip(&self.b) {
                *w *= c0 + c1 * a + c2 * b;
            }
        } else {
            for w in self.w.iter_mut() {
                *w /= sum;
            }
        }
        true
    }
}

/// ω_s = W(|x_s − x|) V_s for every slot of `g` into `g.w` (Wendland C2, zero at and past
/// q = 2), and the scaled offsets a_s, b_s. Branch-free: the same operations as
/// [`Kernel::w`] inside the support, an exact zero outside it.
#[inline(always)]
fn wendland_pass_body(kernel: &Kernel, x: [f64; 2], g: &mut Gathered) {
    let (h, inv_h, alpha) = (kernel.h, 1.0 / kernel.h, kernel.alpha());
    let n = g.w.len();
    let (px, py, vol) = (&g.x[..n], &g.y[..n], &g.vol[..n]);
    let (w, a, b) = (&mut g.w[..n], &mut g.a[..n], &mut g.b[..n]);
    for s in 0..n {
        let (dx, dy) = (px[s] - x[0], py[s] - x[1]);
        let q = (dx * dx + dy * dy).sqrt() / h;
        let t = (1.0 - 0.5 * q).max(0.0);
        let t2 = t * t;
        w[s] = alpha * t2 * t2 * (2.0 * q + 1.0) * vol[s];
        a[s] = dx * inv_h;
        b[s] = dy * inv_h;
    }
}

fn wendland_pass(kernel: &Kernel, x: [f64; 2], g: &mut Gathered) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2 (checked just above). AVX2 changes the width of the
            // vector operations, not their results (no fused multiply-add is enabled).
            unsafe { wendland_pass_avx2(kernel, x, g) };
            return;
        }
    }
    wendland_pass_body(kernel, x, g);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn wendland_pass_avx2(kernel: &Kernel, x: [f64; 2], g: &mut Gathered) {
    wendland_pass_body(kernel, x, g);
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
    if method != Interpolation::Shepard
        && let Some([c0, c1, c2]) = linear_fit([m00, m01, m02, m11, m12, m22])
    {
        for (slot, w) in out.iter_mut() {
            let pj = pos(*slot as usize);
            let (a, b) = ((pj[0] - x[0]) * inv_h, (pj[1] - x[1]) * inv_h);
            *w *= c0 + c1 * a + c2 * b;
        }
        return true;
    }
    for (_, w) in out.iter_mut() {
        *w /= sum;
    }
    true
}

/// c = M⁻¹ e₀ for the symmetric 3×3 moment matrix M = [m00 m01 m02; · m11 m12; · · m22] of
/// the linear MLS, by its cofactors; None when M is near singular. Conditioning guard: the
/// moment matrix of a well-supported neighbourhood has det ≈ m00³ · O(0.1–0.3); below
/// 1e-3·m00³ the linear fit is unreliable.
#[inline(always)]
fn linear_fit([m00, m01, m02, m11, m12, m22]: [f64; 6]) -> Option<[f64; 3]> {
    let c00 = m11 * m22 - m12 * m12;
    let c01 = m02 * m12 - m01 * m22;
    let c02 = m01 * m12 - m02 * m11;
    let det = m00 * c00 + m01 * c01 + m02 * c02;
    (det > 1e-3 * m00 * m00 * m00).then(|| [c00 / det, c01 / det, c02 / det])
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

    /// Knuth's MMIX linear congruential generator: uniform in [−0.5, 0.5).
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// An n × n square lattice of spacing dx, each point moved by up to ±jitter/2 · dx.
    fn jittered_lattice(rng: &mut Lcg, n: usize, dx: f64, jitter: f64) -> Vec<[f64; 2]> {
        let mut pos = Vec::new();
        for i in 0..n {
            for j in 0..n {
                pos.push([
                    i as f64 * dx + jitter * dx * rng.next(),
                    j as f64 * dx + jitter * dx * rng.next(),
                ]);
            }
        }
        pos
    }

    #[test]
    fn mls_reproduces_linear_fields_on_jittered_particles() {
        let dx = 0.01;
        let k = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
        let pos = jittered_lattice(&mut Lcg(3), 10, dx, 0.4);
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

    /// The dense weights of the pressure assembly are those of [`weights`], bit for bit, for
    /// every method and kernel, at interior, edge and unsupported points and on a line of
    /// particles (where the linear fit falls back to Shepard's).
    #[test]
    fn dense_weights_are_the_sparse_weights_to_the_bit() {
        let dx = 0.01;
        let mut rng = Lcg(7);
        let cloud = jittered_lattice(&mut rng, 8, dx, 0.3);
        let mut rnd = move || rng.next();
        let line: Vec<[f64; 2]> = (0..8).map(|i| [i as f64 * dx, 0.02]).collect();
        let mut checked = [0usize; 2];
        for pos in [&cloud, &line] {
            let vol: Vec<f64> = (0..pos.len())
                .map(|_| dx * dx * (1.0 + 0.1 * rnd()))
                .collect();
            let cand: Vec<u32> = (0..pos.len() as u32).collect();
            let mut g = Gathered::default();
            for (&p, &v) in pos.iter().zip(&vol) {
                g.push(p, v);
            }
            for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
                let k = Kernel::new(kind, 1.3 * dx);
                for method in [
                    Interpolation::Mls,
                    Interpolation::Shepard,
                    Interpolation::MlsQuadratic,
                ] {
                    for x in [[0.035, 0.041], [0.0, 0.0], [0.07, 0.02], [0.5, 0.5]] {
                        let mut sparse = Vec::new();
                        let inside = weights(method, &k, x, &cand, pos, &vol, &mut sparse);
                        assert_eq!(
                            g.weights_dense(method, &k, x),
                            inside,
                            "{method:?} at {x:?}"
                        );
                        let mut want = vec![0.0; pos.len()];
                        for &(s, w) in &sparse {
                            want[s as usize] = w;
                        }
                        for (s, (&got, &want)) in g.w.iter().zip(&want).enumerate() {
                            assert_eq!(
                                got.to_bits() & !(1 << 63),
                                want.to_bits() & !(1 << 63),
                                "{kind:?} {method:?} at {x:?}, slot {s}: {got:e} against {want:e}"
                            );
                        }
                        checked[inside as usize] += 1;
                    }
                }
            }
        }
        assert!(checked[0] > 0 && checked[1] > 0, "{checked:?}");
    }
}
