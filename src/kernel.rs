//! SPH smoothing kernels in 2D, W(r, h) with compact support 2h.
//!
//! * Wendland C2 (Wendland 1995; 2D normalisation from Dehnen & Aly 2012):
//!   W = 7/(4πh²) (1 − q/2)⁴ (2q + 1), q = r/h ∈ [0, 2].
//! * Cubic B-spline (Monaghan & Lattanzio 1985): W = 10/(7πh²) f(q) with
//!   f = 1 − 1.5q² + 0.75q³ (q < 1), 0.25(2 − q)³ (1 ≤ q < 2).
//!
//! Both integrate to one over the plane; the tests below check that and the gradient.

use crate::case::KernelKind;
use std::f64::consts::PI;

/// A kernel of a given smoothing length h (m).
#[derive(Debug, Clone, Copy)]
pub struct Kernel {
    pub kind: KernelKind,
    pub h: f64,
    alpha: f64,
}

impl Kernel {
    pub fn new(kind: KernelKind, h: f64) -> Self {
        let alpha = match kind {
            KernelKind::WendlandC2 => 7.0 / (4.0 * PI * h * h),
            KernelKind::CubicSpline => 10.0 / (7.0 * PI * h * h),
        };
        Self { kind, h, alpha }
    }

    /// The normalisation α of W = α f(q), 1/m².
    #[inline]
    pub fn alpha(&self) -> f64 {
        self.alpha
    }

    /// Support radius, m (2h for both kernels).
    #[inline]
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r), 1/m².
    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        match self.kind {
            KernelKind::WendlandC2 => {
                let t = 1.0 - 0.5 * q;
                let t2 = t * t;
                self.alpha * t2 * t2 * (2.0 * q + 1.0)
            }
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    self.alpha * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
                } else {
                    let t = 2.0 - q;
                    self.alpha * 0.25 * t * t * t
                }
            }
        }
    }

    /// dW/dr divided by r, 1/m⁴; ∇_i W(x_i − x_j) = dw_dr_over_r · (x_i − x_j).
    /// Finite at r = 0 (both kernels are smooth there).
    #[inline]
    pub fn dw_over_r(&self, r: f64) -> f64 {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        let h2 = self.h * self.h;
        match self.kind {
            // dW/dr = −5 α q (1 − q/2)³ / h  ⇒  (dW/dr)/r = −5 α (1 − q/2)³ / h²
            KernelKind::WendlandC2 => {
                let t = 1.0 - 0.5 * q;
                -5.0 * self.alpha * t * t * t / h2
            }
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    // df/dq = −3q + 2.25q²  ⇒ /q = −3 + 2.25q
                    self.alpha * (-3.0 + 2.25 * q) / h2
                } else {
                    let t = 2.0 - q;
                    // df/dq = −0.75(2 − q)²
                    -0.75 * self.alpha * t * t / (q * h2)
                }
            }
        }
    }

    /// ∇_i W(x_i − x_j) for d = x_i − x_j.
    #[inline]
    pub fn grad(&self, d: [f64; 2]) -> [f64; 2] {
        let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
        let f = self.dw_over_r(r);
        [f * d[0], f * d[1]]
    }

    /// Σ_j W(x_j) Δx² over a perfect square lattice of spacing dx that contains the origin:
    /// the kernel sum a fully supported particle has at rest. Density ratios are taken
    /// against this, so an undisturbed interior particle has ratio exactly 1.
    pub fn lattice_sum(&self, dx: f64) -> f64 {
        self.lattice_distances(dx)
            .fold(0.0, |s, r| s + self.w(r) * dx * dx)
    }

    /// How many neighbours a particle of a perfect square lattice of spacing dx has inside
    /// the support (itself not counted): 20 for the support 2.6Δx of h = 1.3Δx.
    pub fn lattice_count(&self, dx: f64) -> usize {
        self.lattice_distances(dx)
            .filter(|&r| r > 0.0 && r < self.support())
            .count()
    }

    /// The distances from the origin of the points of a square lattice of spacing dx around
    /// it, out to a spacing beyond the support, row by row.
    fn lattice_distances(&self, dx: f64) -> impl Iterator<Item = f64> {
        let n = (self.support() / dx).ceil() as i64 + 1;
        (-n..=n).flat_map(move |i| (-n..=n).map(move |j| ((i * i + j * j) as f64).sqrt() * dx))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kernels() -> [Kernel; 2] {
        [
            Kernel::new(KernelKind::WendlandC2, 0.013),
            Kernel::new(KernelKind::CubicSpline, 0.013),
        ]
    }

    #[test]
    fn integrates_to_one() {
        for k in kernels() {
            // radial quadrature: ∫ W 2πr dr
            let n = 20000;
            let dr = k.support() / n as f64;
            let s: f64 = (0..n)
                .map(|i| (i as f64 + 0.5) * dr)
                .map(|r| k.w(r) * 2.0 * PI * r * dr)
                .sum();
            assert!((s - 1.0).abs() < 1e-6, "{:?}: ∫W = {s}", k.kind);
            // lattice sum close to one for h/dx = 1.3
            let ls = k.lattice_sum(k.h / 1.3);
            assert!((ls - 1.0).abs() < 0.02, "{:?}: lattice sum {ls}", k.kind);
        }
    }

    #[test]
    fn gradient_matches_finite_difference() {
        for k in kernels() {
            for &r in &[0.001, 0.005, 0.012, 0.013, 0.02, 0.025] {
                let e = 1e-7;
                let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
                let an = k.dw_over_r(r) * r;
                assert!(
                    (fd - an).abs() < 1e-5 * k.w(0.0) / k.h,
                    "{:?} r={r}: {fd} vs {an}",
                    k.kind
                );
            }
            assert_eq!(k.w(k.support()), 0.0);
            assert_eq!(k.grad([k.support() * 1.01, 0.0]), [0.0, 0.0]);
            // gradient points from j to i times a negative slope: antisymmetric
            let g1 = k.grad([0.004, -0.003]);
            let g2 = k.grad([-0.004, 0.003]);
            assert!((g1[0] + g2[0]).abs() < 1e-12 && (g1[1] + g2[1]).abs() < 1e-12);
            assert!(g1[0] < 0.0 && g1[1] > 0.0);
        }
    }
}
