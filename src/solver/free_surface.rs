//! Free-surface particle identification, and the kernel-sum density ratio it uses.
//!
//! **Five-condition sequence** of the seed (§2.4, after Zheng, Duan & Ma 2012), as
//! reconstructed in METHOD.md §2.1 — the 2012 paper's exact auxiliary functions could not be
//! read, so this is a documented reading, not a transcription. For fluid particle i with
//! neighbours j (fluid, wall and dummy) inside the kernel support 2h:
//!
//! * α_i = Σ_j V_j W_ij / S₀, the density ratio (S₀: the kernel sum on the initial lattice);
//! * f_sp_a(i) = 1 when the neighbourhood is off-centre: |Σ_j V_j W_ij x_ji| / (h Σ_j V_j W_ij)
//!   exceeds `offcentre`; its direction gives the outward normal n = −Σ_j V_j W_ij x_ji / |…|;
//! * f_sp_b / NumB: the umbrella region of Marrone et al. (2010) along n (a disc of radius Δx
//!   whose rim touches x_i, with its square core near x_i); NumB counts particles in it and
//!   f_sp_b = (NumB > 0);
//! * f_sp_c / NumC: the slab of the MLPG_R code (Ma & Zhou 2009, `JUDGEFREESURFACE_SHA`) along n,
//!   of length 2h and half-width 0.4 · 2h; NumC counts particles in it and f_sp_c = (NumC > 0).
//!
//! i is on the free surface when any of these holds:
//! (a) no fluid neighbour; (b) α ≤ α₀ and f_sp_a; (c) α > α₀, f_sp_a and not f_sp_b;
//! (d) α > α₀, f_sp_a and not f_sp_c; (e) α ≤ α₀, NumB ≤ k and NumC ≤ k.
//! Defaults α₀ = 0.90 and k = 2 are the seed's; `offcentre` is chosen by measurement.
//! A floor under the five is ours: (f) fewer neighbours inside the support than half a resting
//! lattice particle's, a count after Tanaka & Masunaga (2010), which a cluster cannot fool
//! (see [`SPARSE`]).
//!
//! **Position divergence** (Lee et al. 2008; Lind et al. 2012): ∇·r_i = −Σ_j V_j x_ij·∇_iW_ij is
//! ≈ 2 inside a 2D fluid and falls at the surface; i is on the surface when it is below the
//! threshold (1.5 by default), or when it has no fluid neighbour.

use super::{Config, Workspace, dot, norm, sub};
use crate::case::FreeSurfaceMethod;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Marks which particles the free-surface test sees (`ws.visible`): every fluid particle, the
/// wall particles that face water (see [`faces_water`]), and the dummies of those. Boundary
/// particles far from any water (a side wall above the water line) stand for air, not for
/// water; counting them would hide the surface particles that touch the wall.
pub fn visibility(ps: &Particles, ws: &mut Workspace, cfg: &Config) {
    let n = ps.len();
    let mut vis = std::mem::take(&mut ws.visible);
    vis.resize(n, false);
    vis.par_iter_mut().enumerate().for_each(|(i, v)| {
        *v = match ps.kind[i] {
            Kind::Fluid => true,
            Kind::Wall => {
                let (n, g) = (ps.normal[i], cfg.gravity);
                // a wall facing down (an overhang) takes no water in front of it, below
                let front = dot(n, g) >= -1e-6 * norm(g);
                ws.nbr.of(i).iter().any(|&j| {
                    ps.kind[j as usize] == Kind::Fluid
                        && faces_water(sub(ps.pos[j as usize], ps.pos[i]), n, front, cfg.dx)
                })
            }
            Kind::Dummy => false,
        };
    });
    for i in 0..n {
        if ps.kind[i] == Kind::Dummy {
            vis[i] = vis[ps.parent[i] as usize];
        }
    }
    ws.visible = vis;
}

/// Within this distance of a fluid particle a wall particle stands for water, Δx.
const WATER_NEAR: f64 = 1.2;
/// A wall particle also stands for water when a fluid particle is in front of it: at most
/// this far along its inward normal, Δx, …
const WATER_IN_FRONT: f64 = 2.0;
/// … and at most this far across it, Δx.
const WATER_ACROSS: f64 = 0.6;

/// Whether a wall particle with outward normal `n` stands for water, given a fluid particle at
/// `d` from it: within [`WATER_NEAR`]·Δx, or, when `front` (the wall does not face down), in
/// front of it, within [`WATER_IN_FRONT`]·Δx along the inward normal and [`WATER_ACROSS`]·Δx
/// across.
///
/// The near test alone keeps a side wall above the water line dry: its first dry particle is
/// a full spacing above the top fluid particle beside it, ≈ 1.4Δx away. But it also made a
/// wall dry wherever the water beside it thinned to a gap of a fraction of a spacing, which
/// the disordered layer at a bed or at a piston decelerating at the end of its stroke does
/// all the time (the lowest particle of a column 1.3–2.3Δx above the bed's wall particles,
/// measured). The fluid particles beside that wall then saw an empty half-space, were taken
/// for surface and given p = 0 inside the water, and the low pressure drew water in: the
/// d/40 slope tank at CFL 0.4 collapsed so at the piston's foot (t = 2.94 s); METHOD.md §6
/// lists the hazard ("never flag particles adjacent to walls from wall asymmetry"). A gap of a
/// spacing in front of a bed or a side wall is no surface, so water straight in front counts
/// up to 2Δx (the second fluid column's nominal distance); across, 0.6Δx keeps the dry wall
/// above the water line as dry as the near test does. A wall that faces down (the 150°
/// slope's overhang) keeps the near test alone: under it a gap is where the water's surface
/// is, and counting the dry overhang above the still water line as water set still water
/// moving at 0.29 m/s (measured).
fn faces_water(d: [f64; 2], n: [f64; 2], front: bool, dx: f64) -> bool {
    if norm(d) < WATER_NEAR * dx {
        return true;
    }
    let depth = -dot(d, n);
    let across = (d[0] * n[1] - d[1] * n[0]).abs();
    front && depth > 0.0 && depth < WATER_IN_FRONT * dx && across < WATER_ACROSS * dx
}

/// Fills `ws.alpha` with the kernel-sum density ratio of every particle over the particles
/// the free-surface test sees (see [`visibility`]).
pub fn density_ratio(ps: &Particles, ws: &mut Workspace, cfg: &Config) {
    let k = &cfg.kernel;
    let w0 = k.w(0.0);
    let mut alpha = std::mem::take(&mut ws.alpha);
    alpha.resize(ps.len(), 0.0);
    let ws_ref: &Workspace = ws;
    alpha.par_iter_mut().enumerate().for_each(|(i, a)| {
        let xi = ps.pos[i];
        let s: f64 = ws_ref
            .nbr
            .of(i)
            .iter()
            .filter(|&&j| ws_ref.visible[j as usize])
            .map(|&j| k.w(norm(sub(ps.pos[j as usize], xi))) * ps.vol[j as usize])
            .sum();
        *a = (s + w0 * ps.vol[i]) / cfg.lattice_sum;
    });
    ws.alpha = alpha;
}

/// Flags the free-surface fluid particles into `ps.free_surface` and the clearly interior
/// ones into `ws.interior`.
pub fn identify(ps: &mut Particles, ws: &mut Workspace, cfg: &Config) {
    let n = ps.len();
    let mut flags = std::mem::take(&mut ps.free_surface);
    flags.resize(n, false);
    {
        let ps: &Particles = ps;
        let ws: &Workspace = ws;
        flags.par_iter_mut().enumerate().for_each(|(i, f)| {
            *f = ps.kind[i] == Kind::Fluid
                && match cfg.free_surface {
                    FreeSurfaceMethod::FiveCondition {
                        alpha,
                        offcentre,
                        sparse_count,
                    } => five_condition(ps, ws, cfg, i, alpha, offcentre, sparse_count),
                    FreeSurfaceMethod::PositionDivergence { threshold } => {
                        position_divergence(ps, ws, cfg, i) < threshold
                    }
                };
        });
    }
    ps.free_surface = flags;
    ws.n_free_surface = ps.free_surface.iter().filter(|&&f| f).count();
    // Clearly interior: fluid, not on the surface, no surface particle within the support.
    let support = cfg.kernel.support();
    ws.interior.resize(n, false);
    let ps: &Particles = ps;
    ws.interior.par_iter_mut().enumerate().for_each(|(i, int)| {
        *int = ps.kind[i] == Kind::Fluid
            && !ps.free_surface[i]
            && !ws.nbr.of(i).iter().any(|&j| {
                let j = j as usize;
                ps.free_surface[j] && norm(sub(ps.pos[j], ps.pos[i])) < support
            });
    });
}

/// A particle with fewer neighbours inside the support than this fraction of a resting
/// lattice particle's ([`Config::lattice_count`]: 20 at h = 1.3Δx) is on the surface, whatever
/// its density ratio and moment say. Half a lattice's is fewer than a particle on a flat
/// surface has (12 of 20), and half the density of water is no interior.
///
/// The density ratio and the moment are weighted sums, and a pair of particles that almost
/// coincide fools both: each counts the other at the full W(0) weight and at no moment. In the
/// a/80 dam break to T = 10 two spray particles 4 µm apart (0.006Δx), with 6 neighbours each,
/// read α = 0.903 (above α₀ = 0.90) and an off-centre measure of 0.097 (below 0.1), so the five
/// conditions took them for interior; their Rankine rows gave them 23 kPa, 40 times the
/// column's hydrostatic pressure, and the pair shot off at 241 m/s (t = 0.5757 s). Counting
/// neighbours instead of weighing them is the surface test of Tanaka & Masunaga (2010, J.
/// Comput. Phys. 229, 4279–4290), chosen there because a count is not fooled by clustering;
/// here it is only a floor under the five conditions.
const SPARSE: f64 = 0.5;

fn five_condition(
    ps: &Particles,
    ws: &Workspace,
    cfg: &Config,
    i: usize,
    alpha0: f64,
    offcentre: f64,
    k: usize,
) -> bool {
    let kern = &cfg.kernel;
    let support = kern.support();
    let xi = ps.pos[i];
    let mut fluid_nbrs = 0usize;
    let mut count = 0usize;
    let mut wsum = kern.w(0.0) * ps.vol[i];
    let mut m = [0.0; 2];
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        let d = sub(ps.pos[j], xi);
        let r = norm(d);
        if r >= support || !ws.visible[j] {
            continue;
        }
        if ps.kind[j] == Kind::Fluid {
            fluid_nbrs += 1;
        }
        count += 1;
        let w = kern.w(r) * ps.vol[j];
        wsum += w;
        m[0] += w * d[0];
        m[1] += w * d[1];
    }
    // (a) no inner particle in the influence domain except i
    if fluid_nbrs == 0 {
        return true;
    }
    // (f) fewer neighbours than half a resting lattice's: see [`SPARSE`]
    if (count as f64) < SPARSE * cfg.lattice_count as f64 {
        return true;
    }
    let a = ws.alpha[i];
    let mlen = norm(m);
    let f_a = mlen / (kern.h * wsum) > offcentre;
    if !f_a && a > alpha0 {
        return false; // none of (b)–(e) can hold
    }
    if mlen <= 1e-12 * kern.h * wsum {
        // No direction to test (b)–(e) along. Dense and centred is interior; sparse without a
        // direction is a particle whose neighbours carry no weight: a fluid neighbour at the
        // very edge of the support (measured: r = 0.99995 · 2h, W V = 7.8e-18) counts for (a)
        // but not for the moment. Taken for interior, two such particles in the spray of the
        // H/80 wide dam break got Rankine rows that, with the wall rows they touched, held a
        // constant pressure in the matrix's null space: BiCGSTAB and LU both failed.
        return a <= alpha0;
    }
    let nrm = [-m[0] / mlen, -m[1] / mlen];
    let tau = [-nrm[1], nrm[0]];
    let hm = cfg.dx;
    let t = [xi[0] + hm * nrm[0], xi[1] + hm * nrm[1]];
    let (mut num_b, mut num_c) = (0usize, 0usize);
    let mut wall_in_b = false;
    let slab_half = 0.4 * support;
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        if !ws.visible[j] {
            continue;
        }
        let xj = ps.pos[j];
        let d = sub(xj, xi);
        let r = norm(d);
        // umbrella (Marrone et al. 2010)
        let dt = sub(xj, t);
        let in_b = if r >= std::f64::consts::SQRT_2 * hm {
            norm(dt) < hm
        } else {
            dot(nrm, dt).abs() + dot(tau, dt).abs() < hm
        };
        if in_b {
            num_b += 1;
            wall_in_b |= ps.on_slanted_wall(j);
        }
        // slab (MLPG_R)
        let along = dot(nrm, d);
        if along > 0.0 && along < support && dot(tau, d).abs() < slab_half {
            num_c += 1;
        }
    }
    // A particle that faces a slanted wall (a slope other than 90°) is against the wall, not
    // on the surface: where the slope's layers meet the water's lattice its neighbourhood is
    // sparse and off-centre, which (b) and (e) alone take for a surface (still water against a
    // 30° slope then blew up within 1 s). Walls on the lattice do not need the rule and are
    // left to the five conditions as they were.
    if wall_in_b {
        return false;
    }
    let (f_b, f_c) = (num_b > 0, num_c > 0);
    (a <= alpha0 && f_a)                    // (b)
        || (a > alpha0 && f_a && !f_b)      // (c)
        || (a > alpha0 && f_a && !f_c)      // (d)
        || (a <= alpha0 && num_b <= k && num_c <= k) // (e)
}

/// ∇·r_i = −Σ_j V_j x_ij·∇_iW_ij; returns 0 for a particle without fluid neighbours.
pub fn position_divergence(ps: &Particles, ws: &Workspace, cfg: &Config, i: usize) -> f64 {
    let xi = ps.pos[i];
    let mut div = 0.0;
    let mut fluid = false;
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        let d = sub(xi, ps.pos[j]);
        let r = norm(d);
        if r >= cfg.kernel.support() || !ws.visible[j] {
            continue;
        }
        fluid |= ps.kind[j] == Kind::Fluid;
        div -= ps.vol[j] * cfg.kernel.dw_over_r(r) * r * r;
    }
    if fluid { div } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{CentreTerm, Interpolation};
    use crate::solver::ppe::tests::test_config;

    /// Neighbour lists, visibility, density ratios and the free-surface flags of `ps`.
    fn flagged(ps: &mut Particles, cfg: &Config) -> Workspace {
        let mut ws = Workspace::default();
        ws.grid.build(&ps.pos, cfg.search_radius);
        ws.nbr.rebuild(&ws.grid, &ps.pos, cfg.search_radius);
        visibility(ps, &mut ws, cfg);
        density_ratio(ps, &mut ws, cfg);
        identify(ps, &mut ws, cfg);
        ws
    }

    /// Two fluid particles just inside each other's support, so each has a fluid neighbour
    /// whose kernel weight is next to nothing, and nothing else: both are on the surface (the
    /// splash of the H/80 wide dam break, where taking them for interior made the pressure
    /// matrix singular). A resting lattice's centre stays interior.
    #[test]
    fn a_particle_whose_neighbours_carry_no_weight_is_on_the_surface() {
        let dx = 0.0075;
        let mut cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
        cfg.free_surface = crate::case::FreeSurfaceMethod::FiveCondition {
            alpha: 0.9,
            offcentre: 0.1,
            sparse_count: 2,
        };
        let r = 0.99995 * cfg.kernel.support();
        let mut ps = Particles {
            dx,
            ..Default::default()
        };
        ps.push(Kind::Fluid, [0.5, 0.5], dx * dx, [0.0; 2], 0);
        ps.push(
            Kind::Fluid,
            [0.5 + 0.2 * r, 0.5 + (1.0f64 - 0.04).sqrt() * r],
            dx * dx,
            [0.0; 2],
            1,
        );
        // and a resting 9 × 9 lattice far away
        for j in 0..9 {
            for i in 0..9 {
                let id = ps.len() as u32;
                ps.push(
                    Kind::Fluid,
                    [1.0 + i as f64 * dx, 1.0 + j as f64 * dx],
                    dx * dx,
                    [0.0; 2],
                    id,
                );
            }
        }
        let centre = 2 + 4 * 9 + 4;
        flagged(&mut ps, &cfg);
        let w = cfg.kernel.w(r) * dx * dx;
        assert!(w > 0.0 && w < 1e-12, "the neighbour's weight {w:e}");
        assert!(
            ps.free_surface[0] && ps.free_surface[1],
            "the pair: {:?}",
            &ps.free_surface[..2]
        );
        assert!(!ps.free_surface[centre], "the lattice's centre");
    }

    /// The spray cluster of the a/80 dam break to T = 10 at t = 0.5757 s, above the left wall's
    /// top (no wall particles there), in spacings from particle 9831; 9831 and 9907 are 4 µm
    /// apart. The five conditions alone took the pair for interior (α = 0.903 > 0.90, off-centre
    /// 0.097 < 0.1), and the run blew up from it; with 6 neighbours each of the 20 a lattice
    /// particle has, the pair is on the surface. So is every particle of the cluster.
    #[test]
    fn a_nearly_coincident_pair_in_the_spray_is_on_the_surface() {
        let dx = 0.000714375;
        let mut cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
        cfg.free_surface = crate::case::FreeSurfaceMethod::FiveCondition {
            alpha: 0.9,
            offcentre: 0.1,
            sparse_count: 2,
        };
        assert_eq!(cfg.lattice_count, 20);
        let cluster = [
            [0.0, 0.0],
            [0.0005, 0.0062],
            [0.1467, -0.8507],
            [1.1551, 0.4514],
            [-0.0039, 1.7443],
            [-0.0039, 1.7448],
            [-0.0016, -2.2108],
            [2.8940, -1.9234],
            [1.1939, -3.7876],
            [1.1322, 4.1592],
            [0.7771, -4.3781],
            [0.0239, -4.4538],
        ];
        let mut ps = Particles {
            dx,
            ..Default::default()
        };
        for (id, [x, y]) in cluster.into_iter().enumerate() {
            let at = [0.0007 + x * dx, 0.146 + y * dx];
            ps.push(Kind::Fluid, at, dx * dx, [0.0; 2], id as u32);
        }
        let ws = flagged(&mut ps, &cfg);
        assert!(
            ws.alpha[0] > 0.9 && ws.alpha[1] > 0.9,
            "{:?}",
            &ws.alpha[..2]
        );
        let interior: Vec<usize> = (0..ps.len()).filter(|&i| !ps.free_surface[i]).collect();
        assert!(interior.is_empty(), "taken for interior: {interior:?}");
    }

    /// Still water lifted off the bed by 0.3Δx (its bottom row 0.8Δx above the bed surface,
    /// 1.3Δx from the bed's wall particles, a gap the disordered layer at a bed opens all the
    /// time): the bed still stands for water, so no bottom particle is taken for surface, and
    /// the side walls above the water line stay dry, so the top row's end particles still are.
    /// With the distance test alone the bed went dry and the whole bottom row was surface.
    #[test]
    fn water_a_fraction_of_a_spacing_off_the_bed_is_not_surface_there() {
        let scene = crate::case::load(
            std::path::Path::new("cases/hydrostatic.toml"),
            &["particles.spacing = 0.05".into()],
        )
        .unwrap();
        let cfg = Config::from_scene(&scene);
        let mut ps = crate::geometry::build(&scene);
        let dx = cfg.dx;
        let fluid: Vec<usize> = ps.fluid().collect();
        for &i in &fluid {
            ps.pos[i][1] += 0.3 * dx;
        }
        flagged(&mut ps, &cfg);
        let y = |i: usize| ps.pos[i][1];
        let bottom = fluid.iter().map(|&i| y(i)).fold(f64::INFINITY, f64::min);
        let top = fluid
            .iter()
            .map(|&i| y(i))
            .fold(f64::NEG_INFINITY, f64::max);
        let row = |at: f64| -> Vec<usize> {
            fluid
                .iter()
                .copied()
                .filter(|&i| (y(i) - at).abs() < 1e-9)
                .collect()
        };
        let (low, high) = (row(bottom), row(top));
        assert!(low.len() >= 10 && high.len() == low.len());
        let flagged: Vec<[f64; 2]> = low
            .iter()
            .filter(|&&i| ps.free_surface[i])
            .map(|&i| ps.pos[i])
            .collect();
        assert!(
            flagged.is_empty(),
            "bottom-row particles taken for surface: {flagged:?}"
        );
        assert!(
            high.iter().all(|&i| ps.free_surface[i]),
            "the top row, ends by the dry side walls included, is the surface"
        );
    }
}
