//! Corrector of the projection: uⁿ⁺¹ = u* − Δt ∇pⁿ⁺¹/ρ, rⁿ⁺¹ = rⁿ + Δt uⁿ⁺¹ (the position
//! update of the MLPG_R code, `UPDATE_CO`; METHOD.md §1.5).
//!
//! Why not the trapezoidal rⁿ⁺¹ = rⁿ + ½Δt(uⁿ + uⁿ⁺¹) of PySPH's ISPH integrator, which this
//! module used before: the pressure that restores a displaced free surface is found from the
//! positions rⁿ, so a surface wave of frequency ω is the oscillator v' = −ω²x stepped as
//! vⁿ⁺¹ = vⁿ − Δtω²xⁿ. With the trapezoidal position update the step's amplification matrix
//! has determinant 1 + (ωΔt)²/2: every wave grows, the shortest (4–6 Δx, ω² = gk largest)
//! fastest. With rⁿ⁺¹ = rⁿ + Δt uⁿ⁺¹ (symplectic Euler) the determinant is exactly 1. Measured
//! (`cases/hydrostatic.toml`, Δx = 10 mm): the trapezoidal update let a 7 Δx surface ripple grow
//! from round-off about tenfold a second until the run failed at 17.7 s; this update keeps the
//! tank at rest for 20 s (|u| < 1e-6 m/s). The ripples that broke up the regular waves after
//! about 5 s were the same mode.
//!
//! The pressure gradient is the kernel-gradient-corrected difference form (Bonet & Lok 1999):
//! ∇p_i = B_i⁻¹ Σ_j V_j (p_j − p_i) ∇_iW_ij with B_i = Σ_j V_j ∇_iW_ij ⊗ (x_j − x_i), which is
//! exact for linear p also where the support is truncated (free surface, walls). Where B_i is
//! near singular (a splash with few neighbours) the uncorrected sum is used.

use super::{Clock, Config, Workspace, sub};
use crate::neighbors::NeighborLists;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Smallest det B for which the correction is applied (on a full lattice det B = 1, on a flat
/// surface ≈ 0.5). Below it (splash) B⁻¹ would amplify the noise of a sparse neighbourhood and
/// the plain sum is used. 0.25 made single splash particles in the dam break calmer but broke
/// the hydrostatic tank's top corners (blow-up at 1.4 s, measured), so it stays at 0.05.
const GRADIENT_CORRECTION_MIN_DET: f64 = 0.05;

/// Corrected SPH gradient of the field `f` at particle i over its neighbours.
pub fn gradient(
    pos: &[[f64; 2]],
    vol: &[f64],
    nbr: &NeighborLists,
    cfg: &Config,
    i: usize,
    f: &[f64],
) -> [f64; 2] {
    let k = &cfg.kernel;
    let xi = pos[i];
    let (mut b00, mut b01, mut b10, mut b11) = (0.0, 0.0, 0.0, 0.0);
    let mut g = [0.0; 2];
    for &j in nbr.of(i) {
        let j = j as usize;
        let d = sub(xi, pos[j]);
        let c = k.dw_over_r((d[0] * d[0] + d[1] * d[1]).sqrt()) * vol[j];
        if c == 0.0 {
            continue;
        }
        let gw = [c * d[0], c * d[1]]; // V_j ∇_iW_ij
        let df = f[j] - f[i];
        g[0] += df * gw[0];
        g[1] += df * gw[1];
        // B += V_j ∇_iW_ij ⊗ (x_j − x_i), and x_j − x_i = −d
        b00 -= gw[0] * d[0];
        b01 -= gw[0] * d[1];
        b10 -= gw[1] * d[0];
        b11 -= gw[1] * d[1];
    }
    let det = b00 * b11 - b01 * b10;
    if det > GRADIENT_CORRECTION_MIN_DET {
        [
            (b11 * g[0] - b01 * g[1]) / det,
            (-b10 * g[0] + b00 * g[1]) / det,
        ]
    } else {
        g
    }
}

/// Applies the pressure correction to the fluid velocities, then moves the fluid particles.
pub fn correct(ps: &mut Particles, ws: &Workspace, cfg: &Config, clock: &Clock) {
    let dt = clock.dt;
    let Particles {
        pos,
        vel,
        p,
        vol,
        kind,
        ..
    } = ps;
    let (pos_r, p, vol, kind) = (&*pos, &*p, &*vol, &*kind);
    vel.par_iter_mut().enumerate().for_each(|(i, v)| {
        if kind[i] == Kind::Fluid {
            let gp = gradient(pos_r, vol, &ws.nbr, cfg, i, p);
            let vs = ws.v_star[i];
            *v = [vs[0] - dt * gp[0] / cfg.rho0, vs[1] - dt * gp[1] / cfg.rho0];
        }
    });
    pos.par_iter_mut()
        .zip(vel.par_iter())
        .enumerate()
        .for_each(|(i, (x, v))| {
            if kind[i] == Kind::Fluid {
                x[0] += dt * v[0];
                x[1] += dt * v[1];
            }
        });
}

/// MLS smoothing of the solved pressure (the MLPG_R code's `PRESSURE_SMOOTH_SHA`, Ma & Zhou
/// 2009): every interior fluid particle takes the linear-basis MLS interpolant of the pressure
/// over its neighbours (fluid, wall and dummy) at its own position; free-surface particles keep
/// p = 0 and walls keep their solved values. Linear pressure fields are left unchanged, so the
/// hydrostatic field is not biased; odd–even noise, which the ISPH_R operator (a difference of
/// smooth interpolants) controls only weakly, is removed before the gradient is taken.
pub fn smooth_pressure(ps: &mut Particles, ws: &mut Workspace, cfg: &Config) {
    use super::interp::weights;
    use super::ppe::{ROW_BLOCK, RowBlock, Scratch};
    let n = ps.len();
    ws.blocks
        .resize_with(n.div_ceil(ROW_BLOCK), RowBlock::default);
    let mut blocks = std::mem::take(&mut ws.blocks);
    let mut smoothed = std::mem::take(&mut ws.p_smooth);
    smoothed.resize(n, 0.0);
    let ps_ref: &Particles = ps;
    let nbr = &ws.nbr;
    blocks
        .par_iter_mut()
        .zip(smoothed.par_chunks_mut(ROW_BLOCK))
        .enumerate()
        .for_each(|(bk, (block, out))| {
            let Scratch { cand, w, .. } = &mut block.scratch;
            for (k, o) in out.iter_mut().enumerate() {
                let i = bk * ROW_BLOCK + k;
                *o = if ps_ref.kind[i] != Kind::Fluid || ps_ref.free_surface[i] {
                    ps_ref.p[i]
                } else {
                    cand.clear();
                    cand.push(i as u32);
                    cand.extend_from_slice(nbr.of(i));
                    if weights(
                        cfg.interp,
                        &cfg.kernel,
                        ps_ref.pos[i],
                        cand,
                        &ps_ref.pos,
                        &ps_ref.vol,
                        w,
                    ) {
                        w.iter()
                            .map(|&(s, wt)| wt * ps_ref.p[cand[s as usize] as usize])
                            .sum()
                    } else {
                        ps_ref.p[i]
                    }
                };
            }
        });
    ps.p.copy_from_slice(&smoothed);
    ws.blocks = blocks;
    ws.p_smooth = smoothed;
}
