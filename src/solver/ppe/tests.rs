//! METHOD.md §8.1–8.3: the Rankine-source row on jittered particles.
use super::*;
use crate::case::{FreeSurfaceMethod, Interpolation, KernelKind};
use crate::kernel::Kernel;

pub(crate) fn test_config(dx: f64, interp: Interpolation, centre: CentreTerm) -> Config {
    let kernel = Kernel::new(KernelKind::WendlandC2, 1.3 * dx);
    let r_i = 0.5 * dx;
    Config {
        kernel,
        dx,
        rho0: 1000.0,
        gravity: [0.0, -9.81],
        body_force: 9.81,
        r_i,
        m_points: 8,
        voronoi_density: false,
        gamma: 0.0,
        centre,
        interp,
        free_surface: FreeSurfaceMethod::PositionDivergence { threshold: 1.5 },
        lattice_sum: kernel.lattice_sum(dx),
        lattice_count: kernel.lattice_count(dx),
        search_radius: kernel.support() + r_i,
        cfl: 0.2,
        dt_max: 1e-3,
        dt_min: 1e-9,
        nu: None,
        bounds: [-1.0, 2.0, -1.0, 2.0],
        half_planes: Vec::new(),
        wall_extrapolated: false,
        surface_extrapolated: false,
    }
}

/// A jittered square lattice of fluid particles on [0, 1]², spacing dx, jitter ±0.2dx.
fn cloud(dx: f64, seed: u64) -> Particles {
    let mut s = seed;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let n = (0.3 / dx).round() as usize;
    let mut ps = Particles {
        dx,
        ..Default::default()
    };
    for j in 0..n {
        for i in 0..n {
            let p = [
                (i as f64 + 0.5) * dx + 0.4 * dx * rnd(),
                (j as f64 + 0.5) * dx + 0.4 * dx * rnd(),
            ];
            let id = ps.len() as u32;
            ps.push(Kind::Fluid, p, dx * dx, [0.0; 2], id);
        }
    }
    ps
}

fn setup(ps: &Particles, cfg: &Config) -> Workspace {
    let mut ws = Workspace::default();
    ws.grid.build(&ps.pos, cfg.search_radius);
    ws.nbr.rebuild(&ws.grid, &ps.pos, cfg.search_radius);
    ws.v_star = vec![[0.0; 2]; ps.len()];
    ws.u_div = vec![[0.0; 2]; ps.len()];
    ws.interior = vec![true; ps.len()];
    ws.alpha_star = vec![1.0; ps.len()];
    ws
}

/// Particle nearest the centre of the cloud.
fn centre_particle(ps: &Particles) -> usize {
    (0..ps.len())
        .min_by(|&a, &b| {
            norm(sub(ps.pos[a], [0.15, 0.15])).total_cmp(&norm(sub(ps.pos[b], [0.15, 0.15])))
        })
        .unwrap()
}

/// The step the tests assemble for: Δt = 1 ms, the case's γ.
fn row_clock(cfg: &Config) -> Clock {
    Clock {
        t: 0.0,
        dt: 1e-3,
        step: 1,
        gamma: cfg.gamma,
    }
}

fn apply_row(
    ps: &Particles,
    cfg: &Config,
    ws: &Workspace,
    i: usize,
    f: impl Fn([f64; 2]) -> f64,
) -> (f64, f64) {
    let mut row = Vec::new();
    let b = rankine_row(
        ps,
        ws,
        cfg,
        &row_clock(cfg),
        i,
        &mut Scratch::default(),
        &mut row,
    );
    (row.iter().map(|&(j, c)| c * f(ps.pos[j as usize])).sum(), b)
}

#[test]
fn linear_pressure_gives_zero_row_on_jittered_particles() {
    for seed in 1..5 {
        let dx = 0.01;
        let cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
        let ps = cloud(dx, seed);
        let ws = setup(&ps, &cfg);
        let i = centre_particle(&ps);
        let (v, _) = apply_row(&ps, &cfg, &ws, i, |p| 1000.0 + 3.0e4 * p[0] - 7.0e4 * p[1]);
        // round-off relative to the row's largest term (|c| ~ 1/dx², |p| ~ 1e4)
        assert!(
            v.abs() < 1e-6 * 1e4 / (dx * dx),
            "seed {seed}: row of a linear field = {v}"
        );
        // constants too, in both centre-term variants
        let cfg2 = test_config(dx, Interpolation::Mls, CentreTerm::Particle);
        let (c, _) = apply_row(&ps, &cfg2, &ws, i, |_| 5.0);
        assert!(c.abs() < 1e-6 / (dx * dx));
    }
}

#[test]
fn quadratic_pressure_row_converges_to_the_laplacian() {
    // With the quadratic-basis MLS the row of p = x² + y² is the Laplacian, 4, to round-off
    // on jittered particles; the row of a smooth non-polynomial field converges as dx falls.
    let dx = 0.01;
    let cfg = test_config(dx, Interpolation::MlsQuadratic, CentreTerm::Interpolated);
    let ps = cloud(dx, 11);
    let ws = setup(&ps, &cfg);
    for i in (0..ps.len()).filter(|&i| norm(sub(ps.pos[i], [0.15, 0.15])) < 0.05) {
        let (v, _) = apply_row(&ps, &cfg, &ws, i, |p| p[0] * p[0] + p[1] * p[1]);
        assert!((v - 4.0).abs() < 1e-6, "particle {i}: {v}");
    }
    // p = sin(10x) cos(8y): ∇²p = −164 p
    let f = |p: [f64; 2]| (10.0 * p[0]).sin() * (8.0 * p[1]).cos();
    let mut errs = Vec::new();
    for &dx in &[0.02, 0.01, 0.005] {
        let cfg = test_config(dx, Interpolation::MlsQuadratic, CentreTerm::Interpolated);
        let ps = cloud(dx, 11);
        let ws = setup(&ps, &cfg);
        let idx: Vec<usize> = (0..ps.len())
            .filter(|&i| norm(sub(ps.pos[i], [0.15, 0.15])) < 0.05)
            .collect();
        let e = idx
            .iter()
            .map(|&i| (apply_row(&ps, &cfg, &ws, i, f).0 + 164.0 * f(ps.pos[i])).abs())
            .sum::<f64>()
            / idx.len() as f64;
        errs.push(e / 164.0);
    }
    eprintln!("sin·cos row: mean relative error at dx = 0.02, 0.01, 0.005: {errs:?}");
    // first order in dx on jittered particles (quadratic-MLS error O(h³) over the signal O(R_I²))
    assert!(
        errs[1] < 0.65 * errs[0] && errs[2] < 0.65 * errs[1],
        "no convergence: {errs:?}"
    );
    // The linear-basis MLS does not converge for a quadratic: its smoothing error scales with
    // dx² like the signal R_I². Measured, so that the choice of basis stays informed.
    let cfg = test_config(0.01, Interpolation::Mls, CentreTerm::Interpolated);
    let ps = cloud(0.01, 11);
    let ws = setup(&ps, &cfg);
    let i = centre_particle(&ps);
    let (v, _) = apply_row(&ps, &cfg, &ws, i, |p| p[0] * p[0] + p[1] * p[1]);
    eprintln!("linear-basis MLS row of x² + y² at the centre: {v} (exact 4)");
}

#[test]
fn semi_analytic_divergence_term_is_exact_for_linear_velocity() {
    let dx = 0.01;
    let cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
    let ps = cloud(dx, 5);
    let mut ws = setup(&ps, &cfg);
    for (v, p) in ws.u_div.iter_mut().zip(&ps.pos) {
        *v = [2.0 * p[0] + 0.3 * p[1], -0.5 * p[0] + 1.0 * p[1]];
    }
    let i = centre_particle(&ps);
    let (_, b) = apply_row(&ps, &cfg, &ws, i, |_| 0.0);
    // (ρ/Δt) ∇·u* = 1000/1e-3 * 3
    let expect = 1000.0 / 1e-3 * 3.0;
    assert!((b - expect).abs() < 1e-9 * expect, "{b} vs {expect}");
}

#[test]
fn interior_rows_sum_to_zero() {
    let dx = 0.01;
    for interp in [Interpolation::Mls, Interpolation::Shepard] {
        let cfg = test_config(dx, interp, CentreTerm::Interpolated);
        let ps = cloud(dx, 3);
        let ws = setup(&ps, &cfg);
        let i = centre_particle(&ps);
        let mut row = Vec::new();
        let clock = row_clock(&cfg);
        rankine_row(&ps, &ws, &cfg, &clock, i, &mut Scratch::default(), &mut row);
        let s: f64 = row.iter().map(|e| e.1).sum();
        let big = row.iter().map(|e| e.1.abs()).fold(0.0, f64::max);
        assert!(
            s.abs() < 1e-10 * big,
            "{interp:?}: row sum {s}, largest {big}"
        );
        assert!(row.len() > 20, "row has {} entries", row.len());
    }
}

/// A closed box filled with water, so that no particle is on the free surface: every row of
/// the pressure matrix (Rankine, Neumann wall, dummy) sums to zero and the matrix is singular,
/// and a u* that diverges from the box's centre makes its equations inconsistent as well, so
/// the iterative solve fails. This is what a detached blob that the free-surface test missed
/// looks like to the matrix (the H/80 wide dam break's spray pair against its wall was one).
/// The pressure solve then puts the box's highest particle on the surface, re-assembles and
/// solves, without the direct fallback.
#[test]
fn a_cluster_that_no_surface_row_reaches_is_anchored_at_its_top_and_solved() {
    use crate::case::{LinearSolverChoice, Preconditioner};
    use crate::solver::linear::LinearSolver;
    let dx = 0.01;
    let n = 8;
    let side = n as f64 * dx;
    let cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
    let mut ps = Particles {
        dx,
        ..Default::default()
    };
    for j in 0..n {
        for i in 0..n {
            let id = ps.len() as u32;
            let p = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx];
            ps.push(Kind::Fluid, p, dx * dx, [0.0; 2], id);
        }
    }
    let fluid = ps.len();
    // each side: wall particles on the surface, two dummies behind each (corners left empty)
    for (origin, along, normal) in [
        ([0.0, 0.0], [1.0, 0.0], [0.0, -1.0]),
        ([0.0, side], [1.0, 0.0], [0.0, 1.0]),
        ([0.0, 0.0], [0.0, 1.0], [-1.0, 0.0]),
        ([side, 0.0], [0.0, 1.0], [1.0, 0.0]),
    ] {
        for k in 0..n {
            let t = (k as f64 + 0.5) * dx;
            let at = |depth: f64| {
                [
                    origin[0] + t * along[0] + depth * normal[0],
                    origin[1] + t * along[1] + depth * normal[1],
                ]
            };
            let w = ps.len() as u32;
            ps.push(Kind::Wall, at(0.0), dx * dx, normal, w);
            for layer in 1..=2 {
                ps.push(Kind::Dummy, at(layer as f64 * dx), dx * dx, normal, w);
            }
        }
    }
    let mut ws = setup(&ps, &cfg);
    for i in 0..fluid {
        ws.v_star[i] = [ps.pos[i][0] - 0.5 * side, ps.pos[i][1] - 0.5 * side];
    }
    let clock = row_clock(&cfg);
    ws.v_old = vec![[0.0; 2]; ps.len()];
    wall_values(&ps, &mut ws, &cfg, &clock);
    assemble(&ps, &mut ws, &cfg, &clock);
    let everything: Vec<usize> = (0..ps.len()).collect();
    assert_eq!(ws.matrix.unanchored_components(), vec![everything]);
    let mut solver = LinearSolver::new(LinearSolverChoice::Bicgstab {
        preconditioner: Preconditioner::Ilu0,
        tolerance: 1e-8,
        max_iterations: 200,
    });
    let mut x = vec![0.0; ps.len()];
    let bare = solver.solve(&ws.matrix, &ws.rhs, &mut x);
    assert!(bare.is_err(), "the singular system solved: {bare:?}");

    let s = crate::solver::pipeline::solve_pressure(&mut solver, &mut ps, &mut ws, &cfg, &clock)
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(s.residual <= 1e-8, "{s:?}");
    assert_eq!(ws.floating_particles_anchored, 1);
    assert_eq!(ws.fallback_solves, 0, "the direct solver was needed");
    let top: Vec<usize> = (0..fluid).filter(|&i| ps.free_surface[i]).collect();
    assert_eq!(top.len(), 1);
    assert!(
        (ps.pos[top[0]][1] - (side - 0.5 * dx)).abs() < 1e-12,
        "anchored at {:?}, not in the top row",
        ps.pos[top[0]]
    );
    assert_eq!(ws.solution[top[0]], 0.0);
    assert!(ws.solution.iter().all(|p| p.is_finite()));
    assert!(ws.matrix.unanchored_components().is_empty());
}

/// The surface row p_i + (Δx/2) n·∇p_i = 0 takes, where there is no pressure gradient yet (the
/// first step), the normal of water at rest under the gravity the water feels: in a swaying
/// tank's frame g − a, not g. The row is exact for linear fields, so applied to p = x and
/// p = y it gives the normal's components.
#[test]
fn the_surface_rows_fallback_normal_is_that_of_the_frames_gravity() {
    let dx = 0.01;
    let cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
    let ps = cloud(dx, 7);
    let mut ws = setup(&ps, &cfg);
    let accel = 9.81 * 20f64.to_radians().tan();
    ws.frame_accel = [accel, 0.0];
    // a particle of the top row, near the middle: its support is cut off above
    let i = (0..ps.len())
        .filter(|&i| (ps.pos[i][0] - 0.15).abs() < 0.02)
        .max_by(|&a, &b| ps.pos[a][1].total_cmp(&ps.pos[b][1]))
        .unwrap();
    let scale = 1.0 / (dx * dx);
    let mut row = Vec::new();
    assert!(surface_row(&ps, &ws, &cfg, i, scale, &mut row));
    let apply = |f: &dyn Fn([f64; 2]) -> f64| {
        row.iter()
            .map(|&(j, c)| c * f(ps.pos[j as usize]))
            .sum::<f64>()
            / scale
    };
    let delta = 0.5 * dx;
    let n = [
        (apply(&|p| p[0]) - ps.pos[i][0]) / delta,
        (apply(&|p| p[1]) - ps.pos[i][1]) / delta,
    ];
    let ge = [-accel, -9.81];
    let gl = norm(ge);
    let expect = [-ge[0] / gl, -ge[1] / gl];
    assert!(
        norm(sub(n, expect)) < 1e-9,
        "normal {n:?}, expected {expect:?} (20° from the vertical)"
    );
}

/// `pressure.density_measure = "voronoi"`: the jittered cloud at rest (its particles spread
/// evenly, ±0.2 Δx off the lattice) is read as neither compressed nor expanded by its cells,
/// where the kernel sum reads it compressed; a uniform compression is read by both; the
/// cloud's edge has open cells and keeps the kernel sum.
#[test]
fn voronoi_density_reads_disorder_as_rest_and_compression_as_compression() {
    let dx = 0.01;
    let mut cfg = test_config(dx, Interpolation::Mls, CentreTerm::Interpolated);
    cfg.gamma = 0.1;
    cfg.voronoi_density = true;
    let clock = row_clock(&cfg);
    let ps = cloud(dx, 3);
    let mut ws = setup(&ps, &cfg);
    // the cloud's middle: away from its edge by more than the kernel support
    let inner: Vec<usize> = (0..ps.len())
        .filter(|&i| ps.pos[i].iter().all(|&c| c > 0.05 && c < 0.25))
        .collect();
    let mean = |v: &[f64]| inner.iter().map(|&i| v[i]).sum::<f64>() / inner.len() as f64;
    predicted_density(&ps, &mut ws, &cfg, &clock);
    assert!(inner.iter().all(|&i| ws.cell_weight[i] == 1.0));
    // the density term's mean error over the middle: (A − V)/V for a closed cell
    let volume_error = |ws: &Workspace| mean(&ws.cell_error);
    assert!(
        volume_error(&ws).abs() < 2e-3,
        "volume error {}",
        volume_error(&ws)
    );
    // while 1 − V/A would read the spread of the cells as compression
    let density: Vec<f64> = ws.cell_error.iter().map(|e| 1.0 / (1.0 + e)).collect();
    let voronoi = mean(&density);
    assert!(voronoi > 1.008, "mean V/A {voronoi}");
    let kernel = mean(&ws.alpha_star);
    assert!(kernel > 1.008, "kernel sum {kernel}");
    // the corner particle's cell is open: it keeps the kernel sum
    predicted_density(&ps, &mut ws, &cfg, &clock);
    let corner = (0..ps.len())
        .min_by(|&a, &b| norm(ps.pos[a]).total_cmp(&norm(ps.pos[b])))
        .unwrap();
    assert_eq!(ws.cell_weight[corner], 0.0);
    // u* that converges on the middle at 1 % of the spacing a step per spacing: a uniform
    // compression of the cloud by (1 − 0.01)² in area
    let c = [0.15, 0.15];
    ws.u_div = ps
        .pos
        .iter()
        .map(|p| [-10.0 * (p[0] - c[0]), -10.0 * (p[1] - c[1])])
        .collect();
    let rest = volume_error(&ws);
    predicted_density(&ps, &mut ws, &cfg, &clock);
    let compressed = volume_error(&ws);
    let expected = (1.0 + rest) * 0.99 * 0.99 - 1.0;
    assert!(
        (compressed - expected).abs() < 1e-9,
        "{compressed} against {expected}"
    );
}
