//! The explicit parts of the step: predictor forces, particle shifting, the wall clamp,
//! the adaptive time step and the sanity checks.

use super::{Clock, Config, Workspace, dot, norm, sub};
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Predictor, body force: u* = uⁿ + Δt g for fluid (g − a_tank in a moving tank's frame, see
/// [`sway`]); walls keep their own velocity.
pub fn predict_gravity(ps: &Particles, ws: &mut Workspace, cfg: &Config, clock: &Clock) {
    let n = ps.len();
    ws.v_old.clear();
    ws.v_old.extend_from_slice(&ps.vel);
    ws.v_star.resize(n, [0.0; 2]);
    let g = ws.gravity(cfg);
    let dt = clock.dt;
    ws.v_star.par_iter_mut().enumerate().for_each(|(i, v)| {
        let u = ps.vel[i];
        *v = if ps.kind[i] == Kind::Fluid {
            [u[0] + dt * g[0], u[1] + dt * g[1]]
        } else {
            u
        };
    });
}

/// Laminar viscosity of Morris, Fox & Zhu (1997): (ν∇²u)_i = Σ_j 2ν V_j (x_ij·∇_iW_ij) u_ij /
/// (r_ij² + 0.01h²), added to u* of fluid particles. Walls and dummies carry the wall
/// velocity, which makes the walls no-slip.
pub fn predict_viscosity(ps: &Particles, ws: &mut Workspace, cfg: &Config, clock: &Clock, nu: f64) {
    let k = &cfg.kernel;
    let eps = 0.01 * k.h * k.h;
    let dt = clock.dt;
    let nbr = &ws.nbr;
    ws.v_star.par_iter_mut().enumerate().for_each(|(i, vs)| {
        if ps.kind[i] != Kind::Fluid {
            return;
        }
        let (xi, ui) = (ps.pos[i], ps.vel[i]);
        let mut lap = [0.0; 2];
        for &j in nbr.of(i) {
            let j = j as usize;
            let d = sub(xi, ps.pos[j]);
            let r2 = dot(d, d);
            let f = k.dw_over_r(r2.sqrt()) * r2; // x_ij·∇_iW_ij
            if f == 0.0 {
                continue;
            }
            let c = 2.0 * nu * ps.vol[j] * f / (r2 + eps);
            let uij = sub(ui, ps.vel[j]);
            lap[0] += c * uij[0];
            lap[1] += c * uij[1];
        }
        vs[0] += dt * lap[0];
        vs[1] += dt * lap[1];
    });
}

/// Fickian particle shifting of Lind, Xu, Stansby & Rogers (2012), with the diffusion
/// coefficient of Skillen et al. (2013): δr_i = −D ∇C_i, D = A h |u_i| Δt, ∇C_i = Σ_j V_j ∇_iW_ij.
/// On free-surface particles only the tangential part is kept, δr ← (I − n⊗n)δr with
/// n = −∇C/|∇C| (Lind et al. 2012), so the surface is not pushed outward. Shifts are capped at
/// 0.2h. Fields are not Taylor-corrected after the shift (the pressure is solved afresh each
/// step; the velocity correction of Xu et al. 2009 eq. 34 is left out, a small O(δr) error).
pub fn shift(
    ps: &mut Particles,
    ws: &mut Workspace,
    cfg: &Config,
    clock: &Clock,
    coefficient: f64,
) {
    let k = &cfg.kernel;
    let support = k.support();
    let dt = clock.dt;
    let cap = 0.2 * k.h;
    let Particles {
        pos,
        vel,
        vol,
        kind,
        free_surface,
        ..
    } = ps;
    let (vel, vol, kind, fs) = (&*vel, &*vol, &*kind, &*free_surface);
    // the shifts into a workspace buffer (reused from step to step)
    let mut deltas = std::mem::take(&mut ws.delta);
    deltas.resize(pos.len(), [0.0; 2]);
    let pos_r: &[[f64; 2]] = pos;
    deltas.par_iter_mut().enumerate().for_each(|(i, out)| {
        let pos = pos_r;
        *out = 'shift: {
            if kind[i] != Kind::Fluid {
                break 'shift [0.0; 2];
            }
            let xi = pos[i];
            let mut gc = [0.0; 2];
            for &j in ws.nbr.of(i) {
                let j = j as usize;
                let d = sub(xi, pos[j]);
                let r = norm(d);
                if r >= support {
                    continue;
                }
                let c = k.dw_over_r(r) * vol[j];
                gc[0] += c * d[0];
                gc[1] += c * d[1];
            }
            let dcoef = coefficient * k.h * norm(vel[i]) * dt;
            let mut dr = [-dcoef * gc[0], -dcoef * gc[1]];
            if fs[i] {
                let g = norm(gc);
                if g > 0.0 {
                    let n = [-gc[0] / g, -gc[1] / g];
                    let dn = dot(dr, n);
                    dr = [dr[0] - dn * n[0], dr[1] - dn * n[1]];
                }
            }
            let len = norm(dr);
            if len > cap {
                dr = [dr[0] * cap / len, dr[1] * cap / len];
            }
            dr
        };
    });
    pos.par_iter_mut()
        .zip(deltas.par_iter())
        .for_each(|(x, d)| {
            x[0] += d[0];
            x[1] += d[1];
        });
    ws.delta = deltas;
}

/// Keeps fluid particles in front of the wall surface (a position clamp in the spirit of the
/// MLPG_R collision model, METHOD.md §1.5). Wall particles stand a half spacing behind the wall
/// surface (see [`crate::geometry`]). For every wall particle within 2Δx that the fluid
/// particle stands in front of (tangential offset below 0.75Δx), a fluid particle closer than
/// that offset, measured along the wall normal, is moved back onto the surface and loses the
/// part of its velocity (relative to the wall) that points into the wall. Checking every such
/// wall particle, not just the nearest, keeps corners tight.
pub fn wall_clamp(ps: &mut Particles, ws: &mut Workspace, cfg: &Config) {
    let reach = 2.0 * cfg.dx;
    let side = 0.75 * cfg.dx;
    let Particles {
        pos,
        vel,
        kind,
        normal,
        surface_offset,
        ..
    } = ps;
    let (kind, normal, offset) = (&*kind, &*normal, &*surface_offset);
    // The clamp moves fluid particles only, so the walls' state is read from a copy kept in
    // the workspace (reused from step to step, no allocation once it has grown).
    let mut walls = std::mem::take(&mut ws.wall_state);
    walls.clear();
    walls.extend(pos.iter().copied().zip(vel.iter().copied()));
    let clamped: usize = pos
        .par_iter_mut()
        .zip(vel.par_iter_mut())
        .enumerate()
        .map(|(i, (x, v))| {
            if kind[i] != Kind::Fluid {
                return 0;
            }
            let mut hit = 0;
            for &w in ws.nbr.of(i) {
                let w = w as usize;
                if kind[w] != Kind::Wall {
                    continue;
                }
                let (xw, uw) = walls[w];
                let d = sub(*x, xw);
                if norm(d) > reach {
                    continue;
                }
                let n = normal[w];
                let depth = -dot(d, n); // distance in front of the wall particle
                let tangential = norm([d[0] + depth * n[0], d[1] + depth * n[1]]);
                let gap = offset[w];
                if tangential > side || depth >= gap {
                    continue;
                }
                let push = gap - depth;
                x[0] -= push * n[0];
                x[1] -= push * n[1];
                let vn = dot(sub(*v, uw), n);
                if vn > 0.0 {
                    v[0] -= vn * n[0];
                    v[1] -= vn * n[1];
                }
                hit = 1;
            }
            hit
        })
        .sum();
    ws.wall_state = walls;
    ws.n_clamped = clamped;
}

/// The damping zone: in the sponge layer the fluid velocity relaxes as du/dt = −σ(x) u,
/// σ = strength·s², s = (x − x_start)/(x_end − x_start), integrated exactly over the step
/// (u ← u e^(−σΔt)) so that no strength makes it unstable (Israeli & Orszag 1981).
pub fn damp(ps: &mut Particles, clock: &Clock, d: &crate::case::Damping) {
    let len = d.x_end - d.x_start;
    let Particles { pos, vel, kind, .. } = ps;
    vel.par_iter_mut()
        .zip(pos.par_iter())
        .zip(kind.par_iter())
        .for_each(|((v, x), k)| {
            if *k == Kind::Fluid && x[0] > d.x_start {
                let s = ((x[0] - d.x_start) / len).min(1.0);
                let f = (-d.strength * s * s * clock.dt).exp();
                v[0] *= f;
                v[1] *= f;
            }
        });
}

/// Which limit set the time step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DtLimit {
    Cfl,
    Viscous,
    BodyForce,
    Maximum,
    Growth,
    Target,
}

/// The adaptive time step: Δt = min(dt_max, C h/|u|max, 0.125 h²/ν, 0.25 √(h/|g|))
/// (METHOD.md §1.6), growing by at most 10 % a step, and shortened to land on `t_target`.
pub fn time_step(
    ps: &Particles,
    cfg: &Config,
    prev_dt: Option<f64>,
    t: f64,
    t_target: f64,
) -> (f64, DtLimit) {
    let h = cfg.kernel.h;
    let umax = ps.vel.par_iter().map(|v| norm(*v)).reduce(|| 0.0, f64::max);
    let mut dt = cfg.dt_max;
    let mut why = DtLimit::Maximum;
    let mut limit = |v: f64, w: DtLimit| {
        if v < dt {
            dt = v;
            why = w;
        }
    };
    if umax > 0.0 {
        limit(cfg.cfl * h / umax, DtLimit::Cfl);
    }
    if let Some(nu) = cfg.nu {
        limit(0.125 * h * h / nu, DtLimit::Viscous);
    }
    let g = norm(cfg.gravity);
    if g > 0.0 {
        limit(0.25 * (h / g).sqrt(), DtLimit::BodyForce);
    }
    if let Some(p) = prev_dt {
        limit(1.1 * p, DtLimit::Growth);
    }
    let left = t_target - t;
    if left <= dt * (1.0 + 1e-9) {
        dt = left;
        why = DtLimit::Target;
    } else if left < 2.0 * dt {
        // split the remainder evenly rather than leave a sliver
        dt = 0.5 * left;
        why = DtLimit::Target;
    }
    (dt, why)
}

/// The particle collision model of the MLPG_R code (Ma & Zhou 2009; `collision_v1.f95`):
/// two fluid particles closer than `distance`·Δx whose relative velocity brings them together
/// exchange the approaching normal part of it, scaled by (1 + e)/2 (e = 1: the normal
/// components are swapped, as in an elastic collision of equal masses). Contributions are
/// computed from the velocities before the stage, so the result does not depend on order,
/// and momentum is conserved pair by pair.
pub fn collide(
    ps: &mut Particles,
    ws: &mut Workspace,
    cfg: &Config,
    distance: f64,
    restitution: f64,
) {
    let dmin = distance * cfg.dx;
    let f = 0.5 * (1.0 + restitution);
    let Particles { pos, vel, kind, .. } = ps;
    let (pos, kind) = (&*pos, &*kind);
    let old: &[[f64; 2]] = vel;
    // the velocity changes into a workspace buffer (reused from step to step)
    let mut dv = std::mem::take(&mut ws.delta);
    dv.resize(pos.len(), [0.0; 2]);
    dv.par_iter_mut().enumerate().for_each(|(i, out)| {
        *out = 'dv: {
            let mut acc = [0.0; 2];
            if kind[i] != Kind::Fluid {
                break 'dv acc;
            }
            for &j in ws.nbr.of(i) {
                let j = j as usize;
                if kind[j] != Kind::Fluid {
                    continue;
                }
                let d = sub(pos[i], pos[j]);
                let r = norm(d);
                if r >= dmin || r == 0.0 {
                    continue;
                }
                let n = [d[0] / r, d[1] / r];
                let vn = dot(sub(old[i], old[j]), n);
                if vn < 0.0 {
                    acc[0] -= f * vn * n[0];
                    acc[1] -= f * vn * n[1];
                }
            }
            acc
        };
    });
    vel.par_iter_mut().zip(dv.par_iter()).for_each(|(v, d)| {
        v[0] += d[0];
        v[1] += d[1];
    });
    ws.delta = dv;
}

/// Horizontal acceleration of a swaying tank, x_T(t) = A sin(2πt/T): ẍ_T = −A ω² sin ωt, m/s².
/// The tank's velocity at t = 0 (Aω) plays no part: the step is solved in the tank's frame,
/// where only the acceleration is felt (as −ẍ_T, a body force), so the water starts at rest
/// relative to the tank and the walls stay where they are. This is the non-inertial-frame
/// treatment of forced sloshing used with SPH by Souto-Iglesias et al. (2006, Comput. Phys.
/// Commun. 175) and, earlier, for finite differences by Faltinsen (1978).
pub fn sway_acceleration(m: &crate::case::TankMotion, t: f64) -> f64 {
    let omega = 2.0 * std::f64::consts::PI / m.period;
    -m.amplitude * omega * omega * (omega * t).sin()
}

/// The tank-motion stage: sets the step's frame acceleration (at the step's midpoint, so the
/// body force is second-order accurate in time) before the gravity predictor uses it.
pub fn sway(ws: &mut Workspace, clock: &Clock, m: &crate::case::TankMotion) {
    ws.frame_accel = [sway_acceleration(m, clock.t + 0.5 * clock.dt), 0.0];
}
