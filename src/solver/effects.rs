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
/// Free-surface particles are not shifted, so the surface is not pushed outward. (Lind et al.
/// keep the tangential part there, δr ← (I − n⊗n)δr; with the normal taken from ∇C itself,
/// n = −∇C/|∇C|, as this function did until 2026-12-22, that part is zero to round-off, so
/// the projection only cost its neighbour loop.) Shifts are capped at 0.2h. Fields are not
/// Taylor-corrected after the shift (the pressure is solved afresh each step; the velocity
/// correction of Xu et al. 2009 eq. 34 is left out, a small O(δr) error).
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
            if kind[i] != Kind::Fluid || fs[i] {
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

/// Passes of [`wall_clamp`]: a reflection off one surface of a corner can carry a particle
/// through the other, so the surfaces are checked again until a pass moves nothing. In a
/// corner of interior angle θ a point needs at most ⌈π/θ⌉ reflections (the 150° slope's wedge
/// with the bed, θ = 30°: 6).
const CLAMP_PASSES: usize = 8;

/// Keeps fluid particles in the water domain (a position clamp in the spirit of the MLPG_R
/// collision model, METHOD.md §1.5). The domain is the intersection of the tank's half-planes
/// (`Config::half_planes`, the surfaces the wall particles stand half a spacing behind, see
/// [`crate::geometry`]) and, with a wave maker, the half-plane in front of the piston face at
/// tⁿ⁺¹. A fluid particle that has crossed a surface by δ is reflected to δ in front of it and
/// loses the part of its velocity, relative to that wall, that points into the wall.
///
/// Why a reflection and not a projection onto the surface: a projection maps every point
/// beyond both surfaces of a corner to the corner itself, so two particles that cross there in
/// the same step land on the same point, get the same forces ever after and never part (the
/// d/40 slope tank at CFL 0.4 collapsed so at the piston's foot, t = 3.16 s). A reflection is
/// one to one. The surfaces are checked again after a reflection, up to [`CLAMP_PASSES`]
/// times; a particle still outside after that (only in a corner sharper than 22.5°) is
/// projected onto each surface it is beyond, in a last pass. The domain being convex, the
/// analytic surfaces replace the earlier test against nearby wall particles, which missed a
/// particle that had crossed the far bed corner diagonally (the same tank, at 3.54 s).
pub fn wall_clamp(ps: &mut Particles, ws: &mut Workspace, cfg: &Config) {
    // the piston's face and velocity: its wall particles all move with it
    let piston = ws.piston_face.map(|face| {
        let u = ps.piston.first().map_or([0.0; 2], |&w| ps.vel[w as usize]);
        ([face, 0.0], [-1.0, 0.0], u)
    });
    let planes = &cfg.half_planes;
    let Particles { pos, vel, kind, .. } = ps;
    let kind = &*kind;
    let clamped: usize = pos
        .par_iter_mut()
        .zip(vel.par_iter_mut())
        .enumerate()
        .map(|(i, (x, v))| {
            if kind[i] != Kind::Fluid {
                return 0;
            }
            let mut hit = 0;
            for pass in 0..=CLAMP_PASSES {
                // a reflection moves the particle twice the way back; the last pass projects
                let back = if pass < CLAMP_PASSES { 2.0 } else { 1.0 };
                let mut moved = false;
                let surfaces = planes.iter().map(|&(q, n)| (q, n, [0.0; 2])).chain(piston);
                for (q, n, uw) in surfaces {
                    let beyond = dot(sub(*x, q), n);
                    if beyond <= 0.0 {
                        continue;
                    }
                    x[0] -= back * beyond * n[0];
                    x[1] -= back * beyond * n[1];
                    let vn = dot(sub(*v, uw), n);
                    if vn > 0.0 {
                        v[0] -= vn * n[0];
                        v[1] -= vn * n[1];
                    }
                    moved = true;
                }
                if !moved {
                    break;
                }
                hit = 1;
            }
            hit
        })
        .sum();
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
    /// The step lands on the target time.
    Target,
    /// The step goes half-way to a target that is less than two steps away, so that the next
    /// lands on it with a step of the same length rather than leaving a sliver.
    Split,
}

/// A step's size, the limit that set it, and the step the case's rules ask for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepSize {
    /// The step, s.
    pub dt: f64,
    pub limit: DtLimit,
    /// The step the case's rules give before a target cuts it (`time.dt_max`, CFL, viscous,
    /// body force, growth), s: `dt` unless the limit is [`DtLimit::Target`] or
    /// [`DtLimit::Split`]. The density term's weight scales with dt / uncut_dt
    /// ([`crate::solver::Clock::gamma`]).
    pub uncut_dt: f64,
}

/// The adaptive time step: Δt = min(dt_max, C h/|u|max, 0.125 h²/ν, 0.25 √(h/|g − a|max))
/// (METHOD.md §1.6; a the acceleration of a swaying tank, see [`Config::body_force`]),
/// growing by at most 10 % a step, and shortened to land on `t_target`: a target within one
/// step is landed on ([`DtLimit::Target`]); one within two is reached in two equal steps, the
/// first of which ends half-way ([`DtLimit::Split`]).
pub fn time_step(
    ps: &Particles,
    cfg: &Config,
    prev_dt: Option<f64>,
    t: f64,
    t_target: f64,
) -> StepSize {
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
    let g = cfg.body_force;
    if g > 0.0 {
        limit(0.25 * (h / g).sqrt(), DtLimit::BodyForce);
    }
    if let Some(p) = prev_dt {
        limit(1.1 * p, DtLimit::Growth);
    }
    let uncut_dt = dt;
    let left = t_target - t;
    if left <= dt * (1.0 + 1e-9) {
        dt = left;
        why = DtLimit::Target;
    } else if left < 2.0 * dt {
        // split the remainder evenly rather than leave a sliver
        dt = 0.5 * left;
        why = DtLimit::Split;
    }
    StepSize {
        dt,
        limit: why,
        uncut_dt,
    }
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
    -m.peak_acceleration() * (m.angular_frequency() * t).sin()
}

/// The tank-motion stage: sets the step's frame acceleration (at the step's midpoint, so the
/// body force is second-order accurate in time) before the gravity predictor uses it.
pub fn sway(ws: &mut Workspace, clock: &Clock, m: &crate::case::TankMotion) {
    ws.frame_accel = [sway_acceleration(m, clock.t + 0.5 * clock.dt), 0.0];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;
    use crate::solver::past_wall;

    /// The case's run parameters and initial particles at a 0.05 m spacing.
    fn coarse_tank(case: &str) -> (Config, Particles) {
        let scene = crate::case::load(
            std::path::Path::new(case),
            &["particles.spacing = 0.05".into()],
        )
        .unwrap();
        (Config::from_scene(&scene), crate::geometry::build(&scene))
    }

    /// Water that crosses the corner of the piston face and the bed in one step (it falls down
    /// the face faster than the step can resolve) must come back as distinct particles, each
    /// at its mirror image in the two surfaces, and so must water crossing the tank's far
    /// corner and the bed alone. Projecting onto the surfaces, as the clamp once did, put both
    /// corner particles on the corner point itself.
    #[test]
    fn particles_beyond_a_corner_come_back_distinct_at_their_mirror_images() {
        let (cfg, mut ps) = coarse_tank("cases/solitary_flume.toml");
        let dx = cfg.dx;
        let face = ps
            .piston
            .iter()
            .map(|&w| w as usize)
            .filter(|&w| ps.kind[w] == Kind::Wall)
            .map(|w| ps.pos[w][0] + ps.surface_offset[w])
            .fold(f64::NEG_INFINITY, f64::max);
        let far = cfg.bounds[1];
        // (where the particle ends up after the step, where the clamp must put it)
        let cases = [
            ([face - 0.1 * dx, -0.2 * dx], [face + 0.1 * dx, 0.2 * dx]),
            ([face - 0.3 * dx, -0.05 * dx], [face + 0.3 * dx, 0.05 * dx]),
            ([face - 0.2 * dx, 0.3 * dx], [face + 0.2 * dx, 0.3 * dx]),
            ([face + 3.0 * dx, -0.25 * dx], [face + 3.0 * dx, 0.25 * dx]),
            ([far + 0.15 * dx, -0.1 * dx], [far - 0.15 * dx, 0.1 * dx]),
            ([far + 0.05 * dx, -0.35 * dx], [far - 0.05 * dx, 0.35 * dx]),
        ];
        let first = ps.len();
        for &(x, _) in &cases {
            let id = ps.len() as u32;
            ps.push(Kind::Fluid, x, dx * dx, [0.0; 2], id);
            ps.vel[id as usize] = [-0.5, -1.0];
        }
        let mut ws = Workspace {
            piston_face: Some(face),
            ..Default::default()
        };
        wall_clamp(&mut ps, &mut ws, &cfg);
        assert_eq!(ws.n_clamped, cases.len());
        for (k, &(from, want)) in cases.iter().enumerate() {
            let got = ps.pos[first + k];
            let err = norm(sub(got, want));
            assert!(
                err < 1e-12,
                "particle {k} from {from:?}: clamped to {got:?}, its mirror image is {want:?}"
            );
        }
        // the normal velocity into each crossed wall is gone: nothing moves down or
        // (at the piston corner) left any more
        assert!(ps.vel[first][1] >= 0.0 && ps.vel[first][0] >= 0.0);
    }

    /// The 150° slope's toe is a wedge of 30° between the bed and the overhang: water driven into
    /// it beyond both surfaces must come back inside, each particle on its own point, with at most
    /// the ⌈180°/30°⌉ = 6 reflections the clamp allows for.
    #[test]
    fn particles_beyond_the_overhangs_wedge_come_back_inside_and_distinct() {
        let (cfg, mut ps) = coarse_tank("cases/solitary_slope_150.toml");
        let dx = cfg.dx;
        let toe = cfg.half_planes[2].0;
        let first = ps.len();
        let mut count = 0;
        // a fan of points beyond the bed, beyond the slope, or beyond both, near the toe
        for a in 0..6 {
            for r in 1..6 {
                let phi = (-55.0 + 29.3 * a as f64 + 7.1 * r as f64).to_radians();
                let rr = 0.13 * r as f64 * dx;
                let x = [toe[0] + rr * phi.cos(), toe[1] + rr * phi.sin()];
                if past_wall(&cfg.half_planes, x, 0.0).is_none() {
                    continue;
                }
                let id = ps.len() as u32;
                ps.push(Kind::Fluid, x, dx * dx, [0.0; 2], id);
                count += 1;
            }
        }
        assert!(count >= 15, "only {count} test points lie outside");
        let mut ws = Workspace::default();
        wall_clamp(&mut ps, &mut ws, &cfg);
        assert_eq!(ws.n_clamped, count);
        let moved = &ps.pos[first..];
        for (k, &x) in moved.iter().enumerate() {
            assert!(
                past_wall(&cfg.half_planes, x, 1e-12).is_none(),
                "particle {k} left outside at {x:?}"
            );
            for (l, &y) in moved.iter().enumerate().skip(k + 1) {
                assert!(
                    norm(sub(x, y)) > 1e-6 * dx,
                    "particles {k} and {l} both clamped to {x:?}"
                );
            }
        }
    }

    /// A step that a target cuts short reports the step the case's rules ask for beside it
    /// (the density term's weight scales with their ratio); one that `time.dt_max` or the
    /// growth limit sets is not cut.
    #[test]
    fn a_step_cut_short_by_a_target_reports_the_uncut_step() {
        let scene = crate::case::load(
            std::path::Path::new("cases/sloshing.toml"),
            &[
                "particles.spacing = 0.02".into(),
                "time.dt_max = 1.0".into(),
            ],
        )
        .unwrap();
        let cfg = Config::from_scene(&scene);
        let ps = crate::geometry::build(&scene);
        let free = time_step(&ps, &cfg, None, 0.0, 100.0);
        assert_eq!(free.limit, DtLimit::BodyForce);
        assert_eq!(free.uncut_dt, free.dt);
        let landing = time_step(&ps, &cfg, None, 0.0, 0.25 * free.dt);
        assert_eq!(landing.limit, DtLimit::Target);
        assert_eq!((landing.dt, landing.uncut_dt), (0.25 * free.dt, free.dt));
        let split = time_step(&ps, &cfg, None, 0.0, 1.5 * free.dt);
        assert_eq!(split.limit, DtLimit::Split);
        assert_eq!((split.dt, split.uncut_dt), (0.75 * free.dt, free.dt));
        let capped = Config {
            dt_max: 0.5 * free.dt,
            ..cfg.clone()
        };
        let capped = time_step(&ps, &capped, None, 0.0, 100.0);
        assert_eq!(capped.limit, DtLimit::Maximum);
        assert_eq!(capped.uncut_dt, capped.dt);
        let grown = time_step(&ps, &cfg, Some(0.1 * free.dt), 0.0, 100.0);
        assert_eq!(grown.limit, DtLimit::Growth);
        assert_eq!(grown.uncut_dt, grown.dt);
    }

    /// A swaying tank's water feels g − a, not g: the body-force limit of the time step must
    /// use the larger of the two. A tank whose sway acceleration Aω² is √3 g makes |g − a| at
    /// most 2g, so the water at rest takes steps 1/√2 of those of a fixed tank.
    #[test]
    fn the_body_force_limit_of_a_swaying_tank_is_that_of_g_minus_its_acceleration() {
        let step_at_rest = |sets: &[&str]| {
            let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            sets.extend([
                "particles.spacing = 0.02".into(),
                "time.dt_max = 1.0".into(),
            ]);
            let scene =
                crate::case::load(std::path::Path::new("cases/sloshing.toml"), &sets).unwrap();
            let cfg = Config::from_scene(&scene);
            let ps = crate::geometry::build(&scene);
            let step = time_step(&ps, &cfg, None, 0.0, 100.0);
            assert_eq!(step.limit, DtLimit::BodyForce);
            step.dt
        };
        let period: f64 = 1.2;
        let omega = 2.0 * std::f64::consts::PI / period;
        let amplitude = 3f64.sqrt() * 9.81 / (omega * omega);
        let still = step_at_rest(&["effects.tank_motion.amplitude = 1e-12"]);
        let swaying = step_at_rest(&[&format!("effects.tank_motion.amplitude = {amplitude}")]);
        assert!(
            (swaying / still - 0.5f64.sqrt()).abs() < 1e-9,
            "swaying {swaying} s against still {still} s"
        );
    }
}
