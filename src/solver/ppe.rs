//! Assembly of the ISPH_R pressure equation (seed Eq. 3; Ma 2005; Ma & Zhou 2009; Zheng,
//! Ma & Duan 2014), one row per particle.
//!
//! **Interior fluid particle I.** Multiplying ∇²p = f by the Rankine source
//! φ = ln(r/R_I)/2π (which vanishes on the circle Γ_I of radius R_I) and integrating over the
//! disc gives, with no derivative of p left (METHOD.md §1.2):
//!
//!   p̄_Γ − p_I = (1 − γ)(ρ/Δt) ∫_Ω u*·∇φ dΩ + γ (R_I²/4)(ρ₀ − ρ*_I)/Δt²,
//!
//! where p̄_Γ is the mean of p on Γ_I. The circle mean uses M equally spaced points
//! x_k = x_I + R_I n_k (trapezoidal rule); p at x_k and u* at x_k come from the interpolant of
//! [`super::interp`] over the neighbours; the domain integral uses the semi-analytical form
//! (R_I/(2M)) Σ_k u*(x_k)·n_k (METHOD.md §1.3 item 5a, exact for u* linear on the disc). By
//! default −p_I is also taken from the interpolant at x_I, as the MLPG_R code does, so that
//! the interpolant's smoothing error cancels (METHOD.md §1.3 item 3). Rows are scaled by
//! 4/R_I², so they read as a Laplacian: Σ_j c_Ij p_j with c_Ij = (4/R_I²)[(1/M)Σ_k φ_kj − φ_Ij].
//! Where the kernel sum may be truncated (within the support of a free-surface particle) the
//! density term acts on compression only, since a truncated sum reads as a spurious expansion;
//! clearly interior particles get it both ways.
//!
//! The velocity interpolated at the circle points is the fluid's u*; wall and dummy particles
//! lend it the fluid's u* extrapolated to the wall (the Shepard average of the fluid around
//! the wall particle), not the wall velocity: the wall enters through its Neumann row only,
//! and a uniform u* has no divergence next to a wall.
//!
//! **Free-surface particle:** p = 0 (Dirichlet).
//!
//! **A fluid particle within 0.05Δx of one of lower index** takes its pressure, p_i = p_j
//! ([`TWIN`]): two Rankine rows that near coincide make the matrix nearly singular.
//!
//! **Wall particle w** (Ma & Zhou 2009 via seed Eq. 5): n·∇p = (ρ/Δt) n·(ũ* − U), with n the
//! outward normal, ũ* the Shepard average of the fluid's u* around w and U the wall velocity.
//! n·∇p is discretised by the weighted-least-squares gradient over the fluid and wall
//! neighbours (MLPG_R `WEIGHTGRADF1_SHA`): n·∇p_w ≈ Σ_j g_j (p_j − p_w), g_j = ω_j nᵀA⁻¹x_jw,
//! A = Σ_j ω_j x_jw x_jwᵀ. A wall particle with no fluid within the support is dry: p = 0.
//!
//! **Dummy particle d** behind wall particle w: p_d = p_w + ρ(g − a_w)·(x_d − x_w), the
//! extrapolation of METHOD.md §3 (a), with a_w = (Uⁿ⁺¹ − Uⁿ)/Δt for a moving wall (the piston);
//! p_d = 0 behind a dry wall.
//!
//! All rows are scaled to units of Pa/m² so that one residual norm weighs them alike.

use super::interp::Gathered;
use super::{Clock, Config, Workspace, dot, norm, sub};
use crate::case::CentreTerm;
use crate::particles::{Kind, Particles};
use crate::voronoi;
use rayon::prelude::*;

/// Half-width of the square a particle's Voronoi cell is cut from, in spacings (a lattice
/// cell reaches 0.71 Δx), for `pressure.density_measure = "voronoi"`.
const CELL_HALF: f64 = 1.2;
/// Most fluid neighbours within twice that half-width a cell is cut by (about 18 on the
/// lattice).
const CELL_NEIGHBOURS: usize = 64;
/// The cell's weight in the density term rises from 0 to 1 as its farthest vertex comes in
/// from the square's half-width to this much inside it, in spacings.
const CELL_RAMP: f64 = 0.25;

/// Rows per assembly block: a block is assembled by one thread into its own buffers.
pub const ROW_BLOCK: usize = 256;

/// Scratch of one row: the candidates (the particle and its neighbours), gathered positions
/// and volumes, interpolation weights and accumulated coefficients.
#[derive(Default)]
pub struct Scratch {
    pub cand: Vec<u32>,
    /// The candidates' positions and volumes, and the dense weights at one point.
    pub gathered: Gathered,
    /// The candidates' u* (the field whose divergence the row integrates).
    pub u: Vec<[f64; 2]>,
    pub w: Vec<(u32, f64)>,
    pub coef: Vec<f64>,
    /// The unit normals n_k of the M circle points (computed once, not per row).
    pub circle: Vec<[f64; 2]>,
}

/// One block of [`ROW_BLOCK`] consecutive rows, kept in the workspace from step to step so
/// the assembly allocates nothing once the buffers have grown: the rows' entries back to back
/// (sorted by column, duplicates summed) with their lengths, and the block's scratch.
#[derive(Default)]
pub struct RowBlock {
    pub entries: Vec<(u32, f64)>,
    pub len: Vec<u32>,
    /// Rows of this block that tie a particle to its twin.
    pub tied: usize,
    pub scratch: Scratch,
}

/// Sorts the entries of one row (`entries[start..]`) by column and sums duplicates in place,
/// as [`super::linear::Csr::push_row`] does.
fn compact_row(entries: &mut Vec<(u32, f64)>, start: usize) {
    entries[start..].sort_unstable_by_key(|e| e.0);
    let mut out = start;
    for k in start..entries.len() {
        let e = entries[k];
        if out > start && entries[out - 1].0 == e.0 {
            entries[out - 1].1 += e.1;
        } else {
            entries[out] = e;
            out += 1;
        }
    }
    entries.truncate(out);
}

/// Fills `ws.alpha_star`: the kernel-sum density ratio at the predicted positions
/// r* = rⁿ + Δt u*. Needs [`wall_values`] first.
///
/// A particle with a slanted wall (a slope other than 90°) in its support gets 1, i.e. no
/// density term: the slope's wall layers run along it and meet the water's square lattice at
/// a seam, where the kernel sum of water at rest is a few per cent off 1 and varies along the
/// slope. Read as compression or expansion it drove a flow along a 30° slope from the first
/// step (|u| ≈ 0.25 m/s after 1 s of still water); without it the water there is held
/// divergence-free by the Rankine rows alone and still water stays at rest.
pub fn predicted_density(ps: &Particles, ws: &mut Workspace, cfg: &Config, clock: &Clock) {
    let k = &cfg.kernel;
    let dt = clock.dt;
    // Walls and dummies move with the fluid's extrapolated u* here, as in the divergence
    // term: the wall's own motion is the Neumann row's business, and a fluid layer falling
    // onto a wall must not read as compressed twice.
    let star = |i: usize| {
        [
            ps.pos[i][0] + dt * ws.u_div[i][0],
            ps.pos[i][1] + dt * ws.u_div[i][1],
        ]
    };
    let w0 = k.w(0.0);
    let support = k.support();
    // With Voronoi cells: a cell is exact when it closes within `half` of its particle at r*,
    // since every fluid particle that could cut it is then within 2·half at r*, so within the
    // lists' reach at rⁿ once the step's largest displacement is allowed for at both ends.
    let half = if cfg.voronoi_density {
        let moved = ps
            .fluid()
            .map(|i| dt * norm(ws.u_div[i]))
            .fold(0.0f64, f64::max);
        (0.5 * (ws.nbr.radius - 2.0 * moved)).min(CELL_HALF * cfg.dx)
    } else {
        0.0
    };
    let ramp = CELL_RAMP * cfg.dx;
    let mut out = std::mem::take(&mut ws.alpha_star);
    let mut cell_error = std::mem::take(&mut ws.cell_error);
    let mut cell_weight = std::mem::take(&mut ws.cell_weight);
    out.resize(ps.len(), 0.0);
    cell_error.resize(ps.len(), 0.0);
    cell_weight.resize(ps.len(), 0.0);
    let nbr = &ws.nbr;
    let cells = cell_error.par_iter_mut().zip(cell_weight.par_iter_mut());
    out.par_iter_mut()
        .zip(cells)
        .enumerate()
        .for_each(|(i, (a, (e, w)))| {
            *w = 0.0;
            if ps.kind[i] != Kind::Fluid {
                *a = 1.0;
                return;
            }
            let xi = star(i);
            let mut s = w0 * ps.vol[i];
            for &j in nbr.of(i) {
                let j = j as usize;
                let r = norm(sub(star(j), xi));
                if r < support && ps.on_slanted_wall(j) {
                    *a = 1.0;
                    return;
                }
                s += k.w(r) * ps.vol[j];
            }
            *a = s / cfg.lattice_sum;
            if half > 0.0 {
                // only a neighbour within 2·half can cut a cell that closes within half; a
                // cell with more such neighbours than the buffer holds (water packed to more
                // than twice the lattice's density) keeps the kernel sum
                let mut near = [[0.0; 2]; CELL_NEIGHBOURS];
                let mut count = 0;
                for &j in nbr.of(i) {
                    let j = j as usize;
                    if ps.kind[j] != Kind::Fluid {
                        continue;
                    }
                    let d = sub(star(j), xi);
                    if d[0] * d[0] + d[1] * d[1] < 4.0 * half * half {
                        if count == CELL_NEIGHBOURS {
                            return;
                        }
                        near[count] = d;
                        count += 1;
                    }
                }
                if let Some(cell) = voronoi::cell(near[..count].iter().copied(), half) {
                    *e = cell.area / ps.vol[i] - 1.0;
                    *w = ((half - cell.reach) / ramp).clamp(0.0, 1.0);
                }
            }
        });
    ws.alpha_star = out;
    ws.cell_error = cell_error;
    ws.cell_weight = cell_weight;
}

/// Assembles the pressure system into `ws.matrix` and `ws.rhs`: rows in parallel, block by
/// block into the workspace's [`RowBlock`]s, then copied into the compressed-row matrix.
pub fn assemble(ps: &Particles, ws: &mut Workspace, cfg: &Config, clock: &Clock) {
    let n = ps.len();
    let dt = clock.dt;
    ws.rhs.resize(n, 0.0);
    ws.blocks
        .resize_with(n.div_ceil(ROW_BLOCK), RowBlock::default);
    let mut blocks = std::mem::take(&mut ws.blocks);
    let mut rhs = std::mem::take(&mut ws.rhs);
    let ws_ref: &Workspace = ws;
    let scale_dirichlet = 1.0 / (cfg.dx * cfg.dx);
    blocks
        .par_iter_mut()
        .zip(rhs.par_chunks_mut(ROW_BLOCK))
        .enumerate()
        .for_each(|(bk, (block, rhs))| {
            let RowBlock {
                entries,
                len,
                tied,
                scratch: sc,
            } = block;
            entries.clear();
            len.clear();
            *tied = 0;
            for (k, b) in rhs.iter_mut().enumerate() {
                let i = bk * ROW_BLOCK + k;
                let start = entries.len();
                match ps.kind[i] {
                    Kind::Fluid if ps.free_surface[i] => {
                        if !(cfg.surface_extrapolated
                            && surface_row(ps, ws_ref, cfg, i, scale_dirichlet, entries))
                        {
                            entries.truncate(start);
                            entries.push((i as u32, scale_dirichlet));
                        }
                        *b = 0.0;
                    }
                    Kind::Fluid if let Some(j) = twin(ps, ws_ref, cfg, i) => {
                        entries.push((i as u32, scale_dirichlet));
                        entries.push((j as u32, -scale_dirichlet));
                        *b = 0.0;
                        *tied += 1;
                    }
                    Kind::Fluid => {
                        *b = rankine_row(ps, ws_ref, cfg, clock, i, sc, entries);
                        if !diagonal_is_sound(&entries[start..], i) {
                            entries.truncate(start);
                            entries.push((i as u32, scale_dirichlet));
                            *b = 0.0;
                        }
                    }
                    Kind::Wall => *b = wall_row(ps, ws_ref, cfg, i, entries),
                    Kind::Dummy => {
                        let w = ps.parent[i] as usize;
                        entries.push((i as u32, scale_dirichlet));
                        if ws_ref.wet[w] {
                            entries.push((w as u32, -scale_dirichlet));
                            // p_d = p_w + ρ(g − a_w)·(x_d − x_w), a_w the wall's acceleration
                            let (u1, u0) = (ps.vel[w], ws_ref.v_old[w]);
                            let g = sub(
                                ws_ref.gravity(cfg),
                                [(u1[0] - u0[0]) / dt, (u1[1] - u0[1]) / dt],
                            );
                            *b = scale_dirichlet * cfg.rho0 * dot(g, sub(ps.pos[i], ps.pos[w]));
                        } else {
                            *b = 0.0;
                        }
                    }
                }
                compact_row(entries, start);
                len.push((entries.len() - start) as u32);
            }
        });
    let m = &mut ws.matrix;
    m.clear(n);
    for block in &blocks {
        m.extend_rows(&block.entries, &block.len);
    }
    ws.n_tied = blocks.iter().map(|b| b.tied).sum();
    ws.blocks = blocks;
    ws.rhs = rhs;
}

/// A fluid particle closer than this to a fluid particle of lower index, in spacings, takes
/// that particle's pressure (the row p_i − p_j = 0) instead of a Rankine row of its own.
///
/// Two particles a few thousandths of a spacing apart have Rankine rows that are near
/// duplicates: the same circle, the same interpolant, the partner's coefficient about equal
/// to the diagonal (0.97 and 1.03, measured), and right-hand sides that differ through their
/// Voronoi cells. In the a/80 dam break two interior particles 0.003Δx apart got −383 kPa in
/// one converged step (t = 0.6117 s) and the water gained 0.74 of its potential energy; with
/// the tie that step went through. Nothing in the scheme parts such a pair (p = 0 on the
/// surface, where they form; the kernel's gradient vanishes at r = 0); the collision model
/// (`effects.collision`) keeps them from forming, and the tie alone is not enough: without
/// collision the a/80 dam break was still stopped at t = 0.346 s, by three interior particles
/// in the froth, two of them 0.11Δx apart, at 8–11 kPa (docs/hard_cases.md). In still water a
/// pair at 0.003Δx put the pressure 978 Pa off hydrostatic with a row each and 85 Pa tied
/// (`tests/hydrostatic.rs`).
const TWIN: f64 = 0.05;

/// The fluid particle of lowest index within [`TWIN`]·Δx of fluid particle `i`, if it is
/// lower than `i`.
fn twin(ps: &Particles, ws: &Workspace, cfg: &Config, i: usize) -> Option<usize> {
    let near = TWIN * cfg.dx;
    ws.nbr
        .of(i)
        .iter()
        .map(|&j| j as usize)
        .filter(|&j| j < i && ps.kind[j] == Kind::Fluid && norm(sub(ps.pos[j], ps.pos[i])) < near)
        .min()
}

/// Anchors each unanchored component of the assembled matrix
/// ([`super::linear::Csr::unanchored_components`]): a cluster of Rankine, wall and dummy
/// rows, all summing to zero, that no free-surface row reaches, so that its pressure level is
/// undetermined and the matrix singular. Such a cluster is water joined to no free surface in
/// the matrix: a detached blob that the free-surface test missed (the H/80 wide dam break's
/// spray pair was one), or a tank with no free surface at all. Its highest fluid particle
/// (along −g, in the frame of the step) is put on the free surface, p = 0, which fixes the
/// level and leaves the rest of the cluster's equations as they were. Returns how many
/// particles it flagged; the caller re-assembles when that is not zero. O(nnz), so it is run
/// after a failed solve, not every step.
pub fn anchor_floating_clusters(ps: &mut Particles, ws: &Workspace, cfg: &Config) -> usize {
    let g = ws.gravity(cfg);
    let mut flagged = 0;
    for cluster in ws.matrix.unanchored_components() {
        let top = cluster
            .into_iter()
            .filter(|&i| ps.kind[i] == Kind::Fluid && !ps.free_surface[i])
            .min_by(|&a, &b| dot(g, ps.pos[a]).total_cmp(&dot(g, ps.pos[b])));
        if let Some(i) = top {
            ps.free_surface[i] = true;
            flagged += 1;
        }
    }
    flagged
}

/// The row of a free-surface particle with p = 0 imposed half a spacing beyond it along the
/// outward normal rather than at its centre: p_i + (Δx/2) n·∇p_i = 0, linear extrapolation
/// to the surface of the water the particle stands for (a particle on a lattice fills the
/// square of side Δx around it; the seed imposes p = 0 at its centre, which puts the
/// pressure ρgΔx/2 low everywhere below a resting surface). The gradient is the corrected one
/// of the corrector, ∇p_i = B_i⁻¹ Σ_j V_j (p_j − p_i) ∇_iW_ij (Bonet & Lok 1999), so a linear
/// field satisfies the row exactly. The normal is that of the surface as an isobar,
/// n = −∇p/|∇p| with the last step's pressure: the kernel-sum gradient, the usual surface
/// normal, tilts at a wall (the wall's own particles stand above the water) and that tilt
/// set the resting tank's top corners moving. Where the last step's gradient is below 1 % of
/// ρg — the first step, when p = 0 everywhere, or falling water, where p ≈ 0 anyway — the
/// normal of water at rest, −g/|g|, stands in, with g less the tank's acceleration in a
/// swaying tank's frame (without gravity, the kernel-sum normal −Σ_j V_j ∇_iW_ij/|…|).
/// With p = 0 at the centre there instead, the first step solved another problem than the
/// second and the whole field jumped by ρgΔx/2 between them; with the kernel-sum normal, the
/// first step kicked the resting tank's top corners (measured: 1.5 mm/s after 20 s). False — and the caller imposes p_i = 0 — where B_i is near singular (a
/// splash). The row is appended to `row`.
fn surface_row(
    ps: &Particles,
    ws: &Workspace,
    cfg: &Config,
    i: usize,
    scale: f64,
    row: &mut Vec<(u32, f64)>,
) -> bool {
    let k = &cfg.kernel;
    let xi = ps.pos[i];
    let (mut b00, mut b01, mut b10, mut b11) = (0.0, 0.0, 0.0, 0.0);
    let mut g = [0.0; 2];
    let mut sg = [0.0; 2];
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        let d = sub(xi, ps.pos[j]);
        let c = k.dw_over_r(norm(d)) * ps.vol[j];
        if c == 0.0 {
            continue;
        }
        let gw = [c * d[0], c * d[1]];
        sg[0] += gw[0];
        sg[1] += gw[1];
        let dp = ps.p[j] - ps.p[i];
        g[0] += dp * gw[0];
        g[1] += dp * gw[1];
        b00 -= gw[0] * d[0];
        b01 -= gw[0] * d[1];
        b10 -= gw[1] * d[0];
        b11 -= gw[1] * d[1];
    }
    let det = b00 * b11 - b01 * b10;
    if det <= 0.25 {
        return false;
    }
    // the last step's pressure gradient; the surface is its isobar p = 0
    let gp = [
        (b11 * g[0] - b01 * g[1]) / det,
        (-b10 * g[0] + b00 * g[1]) / det,
    ];
    let gn = norm(gp);
    // the gravity the water feels: minus the tank's acceleration in a swaying tank's frame
    let ge = ws.gravity(cfg);
    let g0 = norm(ge);
    let n = if gn >= 0.01 * cfg.rho0 * g0 {
        [-gp[0] / gn, -gp[1] / gn]
    } else if g0 > 0.0 {
        // no pressure yet (the first step) or falling water: the surface of water at rest
        [-ge[0] / g0, -ge[1] / g0]
    } else {
        let sn = norm(sg);
        if sn == 0.0 {
            return false;
        }
        [-sg[0] / sn, -sg[1] / sn]
    };
    // m = δ Bᵀ⁻¹ n, so that δ n·B⁻¹ v = m·v
    let delta = 0.5 * cfg.dx;
    let m = [
        delta * (b11 * n[0] - b10 * n[1]) / det,
        delta * (-b01 * n[0] + b00 * n[1]) / det,
    ];
    let start = row.len();
    let mut diag = 1.0;
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        let d = sub(xi, ps.pos[j]);
        let c = k.dw_over_r(norm(d)) * ps.vol[j];
        if c == 0.0 {
            continue;
        }
        let w = m[0] * c * d[0] + m[1] * c * d[1];
        row.push((j as u32, scale * w));
        diag -= w;
    }
    if diag <= 1.0 {
        row.truncate(start);
        return false;
    }
    row.push((i as u32, scale * diag));
    true
}

/// Guard on an interior row: the diagonal must be negative and carry at least 30 % of the
/// off-diagonal weight (a fully supported particle has 84–89 %, measured). A weaker or
/// positive diagonal means the particle's circle points are mostly extrapolated — a surface
/// particle the free-surface test missed — and its row would give wild pressures (−160 kPa
/// was seen in the wide dam break); such a row becomes p = 0, like the surface.
fn diagonal_is_sound(row: &[(u32, f64)], i: usize) -> bool {
    let (mut diag, mut off) = (0.0, 0.0);
    for &(j, c) in row {
        if j as usize == i {
            diag += c;
        } else {
            off += c.abs();
        }
    }
    diag < -0.3 * off
}

/// The scaled Rankine-source row of interior fluid particle `i` for the step `clock` (its Δt
/// and density-term weight [`Clock::gamma`]); returns its right-hand side.
fn rankine_row(
    ps: &Particles,
    ws: &Workspace,
    cfg: &Config,
    clock: &Clock,
    i: usize,
    sc: &mut Scratch,
    row: &mut Vec<(u32, f64)>,
) -> f64 {
    let Scratch {
        cand,
        gathered: g,
        u: u_cand,
        coef,
        circle,
        ..
    } = sc;
    cand.clear();
    cand.push(i as u32);
    cand.extend_from_slice(ws.nbr.of(i));
    g.clear();
    for &j in cand.iter() {
        g.push(ps.pos[j as usize], ps.vol[j as usize]);
    }
    u_cand.clear();
    u_cand.extend(cand.iter().map(|&j| ws.u_div[j as usize]));
    coef.clear();
    coef.resize(cand.len(), 0.0);
    let m = cfg.m_points;
    let r = cfg.r_i;
    let xi = ps.pos[i];
    let inv_m = 1.0 / m as f64;
    if circle.len() != m {
        circle.clear();
        circle.extend((0..m).map(|k| {
            let th = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) * inv_m;
            [th.cos(), th.sin()]
        }));
    }
    let mut div = 0.0;
    for &nk in circle.iter() {
        let xk = [xi[0] + r * nk[0], xi[1] + r * nk[1]];
        if !g.weights_dense(cfg.interp, &cfg.kernel, xk) {
            continue;
        }
        // Slots outside the support have weight zero and add exact zeros.
        let mut u = [0.0; 2];
        for ((c, &wt), v) in coef.iter_mut().zip(&g.w).zip(u_cand.iter()) {
            *c += wt * inv_m;
            u[0] += wt * v[0];
            u[1] += wt * v[1];
        }
        div += dot(u, nk);
    }
    match cfg.centre {
        CentreTerm::Interpolated => {
            g.weights_dense(cfg.interp, &cfg.kernel, xi);
            for (c, &wt) in coef.iter_mut().zip(&g.w) {
                *c -= wt;
            }
        }
        CentreTerm::Particle => coef[0] -= 1.0,
    }
    let scale = 4.0 / (r * r);
    row.extend(
        cand.iter()
            .zip(coef.iter())
            .filter(|(_, c)| **c != 0.0)
            .map(|(&j, &c)| (j, c * scale)),
    );
    let Clock { dt, gamma, .. } = *clock;
    // (4/R²)(1−γ)(ρ/Δt)(R/(2M))Σ_k u*_k·n_k = (1−γ)(ρ/Δt)(2/(R M))Σ_k u*_k·n_k
    let mut b = (1.0 - gamma) * (cfg.rho0 / dt) * 2.0 / (r * m as f64) * div;
    if gamma > 0.0 {
        // Near the surface the kernel sum is truncated, so a density ratio below 1 there is
        // not an expansion; a ratio above 1 is compression wherever it is.
        let kernel = if ws.interior[i] {
            1.0 - ws.alpha_star[i]
        } else {
            (1.0 - ws.alpha_star[i]).min(0.0)
        };
        // A closed Voronoi cell is not truncated. Its error is taken in volume, (A* − V)/V,
        // the same to first order as 1 − V/A*, and its mean over the particles is the relative
        // change of their whole area however unevenly it is shared (the mean of 1 − V/A reads
        // an uneven share as compression, by the cell areas' relative variance: 1.4 % on a
        // lattice jittered by ±0.2 Δx, the unit test). The weight passes from the kernel sum
        // to the cell over a ramp as the cell closes, so that no row's source jumps when a
        // particle's cell closes or opens.
        let w = ws.cell_weight.get(i).copied().unwrap_or(0.0);
        let err = if w > 0.0 {
            w * ws.cell_error[i] + (1.0 - w) * kernel
        } else {
            kernel
        };
        b += gamma * cfg.rho0 * err / (dt * dt);
    }
    b
}

/// Computes each wall particle's wetness, the fluid's u* extrapolated to it (`ws.u_div`, also
/// lent to its dummies) and its Neumann value (ρ/Δt) n·(ũ* − U) of seed Eq. 5.
pub fn wall_values(ps: &Particles, ws: &mut Workspace, cfg: &Config, clock: &Clock) {
    let dt = clock.dt;
    let n = ps.len();
    let mut dpdn = std::mem::take(&mut ws.wall_dpdn);
    let mut wet = std::mem::take(&mut ws.wet);
    let mut u_div = std::mem::take(&mut ws.u_div);
    dpdn.resize(n, 0.0);
    wet.resize(n, false);
    u_div.resize(n, [0.0; 2]);
    let k = &cfg.kernel;
    let support = k.support();
    let ws_ref: &Workspace = ws;
    dpdn.par_iter_mut()
        .zip(wet.par_iter_mut())
        .zip(u_div.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((g, wt), ud))| {
            *g = 0.0;
            *wt = false;
            *ud = ws_ref.v_star[i];
            if ps.kind[i] != Kind::Wall {
                return;
            }
            let xi = ps.pos[i];
            let (mut s, mut u) = (0.0, [0.0; 2]);
            for &j in ws_ref.nbr.of(i) {
                let j = j as usize;
                if ps.kind[j] != Kind::Fluid {
                    continue;
                }
                let r = norm(sub(ps.pos[j], xi));
                if r < support {
                    let w = k.w(r) * ps.vol[j];
                    s += w;
                    u[0] += w * ws_ref.v_star[j][0];
                    u[1] += w * ws_ref.v_star[j][1];
                }
            }
            // Wet when any fluid particle is within the support. A wall particle just above the
            // water line then carries the hydrostatic line continued above the surface (slightly
            // negative): that is what keeps the surface particle beside the wall in balance. Setting
            // it to 0 instead (tried) puts a kink in p at the wall–surface corner, and the resting
            // tank starts to move from its corners (KE ~1e-4 ρgd³ after 2 s, growing); with the
            // continued line the resting tank is an equilibrium to round-off (KE ~1e-19 ρgd³).
            if s > 0.0 {
                let uf = [u[0] / s, u[1] / s];
                *ud = uf;
                *wt = true;
                *g = cfg.rho0 / dt * dot(ps.normal[i], sub(uf, ps.vel[i]));
            }
        });
    // dummies carry their wall particle's extrapolated fluid velocity
    let kind = &ps.kind;
    let parent = &ps.parent;
    for i in 0..n {
        if kind[i] == Kind::Dummy {
            u_div[i] = u_div[parent[i] as usize];
        }
    }
    ws.wall_dpdn = dpdn;
    ws.wet = wet;
    ws.u_div = u_div;
}

/// The scaled Neumann row of wall particle `i`; returns its right-hand side.
fn wall_row(
    ps: &Particles,
    ws: &Workspace,
    cfg: &Config,
    i: usize,
    row: &mut Vec<(u32, f64)>,
) -> f64 {
    let scale = -1.0 / cfg.dx;
    if !ws.wet[i] {
        row.push((i as u32, 1.0 / (cfg.dx * cfg.dx)));
        return 0.0;
    }
    if cfg.wall_extrapolated {
        return wall_row_extrapolated(ps, ws, cfg, i, row);
    }
    let k = &cfg.kernel;
    let xi = ps.pos[i];
    let nrm = ps.normal[i];
    let (mut a00, mut a01, mut a11) = (0.0, 0.0, 0.0);
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        if ps.kind[j] == Kind::Dummy {
            continue;
        }
        let d = sub(ps.pos[j], xi);
        let w = k.w(norm(d));
        a00 += w * d[0] * d[0];
        a01 += w * d[0] * d[1];
        a11 += w * d[1] * d[1];
    }
    let det = a00 * a11 - a01 * a01;
    // nᵀA⁻¹ as a row vector
    let q = [
        (a11 * nrm[0] - a01 * nrm[1]) / det,
        (a00 * nrm[1] - a01 * nrm[0]) / det,
    ];
    let mut diag = 0.0;
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        if ps.kind[j] == Kind::Dummy {
            continue;
        }
        let d = sub(ps.pos[j], xi);
        let w = k.w(norm(d));
        if w == 0.0 {
            continue;
        }
        let g = w * dot(q, d);
        row.push((j as u32, g * scale));
        diag -= g;
    }
    row.push((i as u32, diag * scale));
    ws.wall_dpdn[i] * scale
}

/// The Neumann condition of seed Eq. 5 in the extrapolated form of Adami, Hu & Adams (2012):
/// p_w = Σ_f φ_wf [p_f + ρ g·(x_w − x_f)] + (Σ_f φ_wf d_wf)(ρ/Δt) n·(ũⁿ − U), with φ the Shepard
/// weights of the fluid neighbours and d_wf = (x_w − x_f)·n. Its normal part is
/// n·∇p = (ρ/Δt) n·(ũ* − U) (Eq. 5, with ũ* = ũⁿ + Δt g), its tangential part hydrostatic.
/// The row has a unit diagonal and non-positive off-diagonals summing to −1.
fn wall_row_extrapolated(
    ps: &Particles,
    ws: &Workspace,
    cfg: &Config,
    i: usize,
    row: &mut Vec<(u32, f64)>,
) -> f64 {
    let k = &cfg.kernel;
    let xi = ps.pos[i];
    let n = ps.normal[i];
    let s2 = 1.0 / (cfg.dx * cfg.dx);
    let g = ws.gravity(cfg);
    let (mut sum, mut hyd, mut dn) = (0.0, 0.0, 0.0);
    let start = row.len();
    for &j in ws.nbr.of(i) {
        let j = j as usize;
        if ps.kind[j] != Kind::Fluid {
            continue;
        }
        let d = sub(xi, ps.pos[j]);
        let w = k.w(norm(d)) * ps.vol[j];
        if w == 0.0 {
            continue;
        }
        sum += w;
        hyd += w * cfg.rho0 * dot(g, d);
        dn += w * dot(d, n);
        row.push((j as u32, -w));
    }
    for e in &mut row[start..] {
        e.1 *= s2 / sum;
    }
    row.push((i as u32, s2));
    // (ρ/Δt) n·(ũ* − U) − ρ n·g = (ρ/Δt) n·(ũⁿ − U)
    let dyn_part = ws.wall_dpdn[i] - cfg.rho0 * dot(n, g);
    s2 * (hyd + dn * dyn_part) / sum
}

#[cfg(test)]
pub(crate) mod tests;
