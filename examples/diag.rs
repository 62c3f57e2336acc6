//! Diagnostics of a run: hydrostatic error, kinetic energy and free-surface flags over time.
use isph_r::case;
use isph_r::particles::Kind;
use isph_r::Simulation;
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = case::load(Path::new(&args[0]), &args[1..]).unwrap_or_else(|e| panic!("{e}"));
    let depth = scene.fluid_blocks[0].y[1];
    let end = scene.time.end;
    let rho = scene.fluid.density;
    let g = 9.81;
    let mut sim = Simulation::new(scene);
    let mut next = 0.0;
    sim.run_until(end, |sim, r| {
        if sim.time() + 1e-12 < next { return; }
        next += end / 20.0;
        let ps = sim.particles();
        let (mut num, mut den, mut ke, mut n) = (0.0, 0.0, 0.0, 0);
        let mut fs_wrong = 0;
        let mut ymax: f64 = 0.0;
        for i in ps.fluid() { ymax = ymax.max(ps.pos[i][1]); }
        for i in ps.fluid() {
            let y = ps.pos[i][1];
            let ex = rho * g * (depth - y);
            ke += 0.5 * rho * ps.vol[i] * (ps.vel[i][0].powi(2) + ps.vel[i][1].powi(2));
            if !ps.free_surface[i] { num += (ps.p[i] - ex).powi(2); den += ex * ex; n += 1; }
            let top = y > depth - ps.dx;
            if ps.free_surface[i] != top { fs_wrong += 1; }
        }
        let w = ps.count(Kind::Wall);
        let pw: f64 = (0..ps.len()).filter(|&i| ps.kind[i]==Kind::Wall && ps.pos[i][1] == 0.0).map(|i| ps.p[i]).sum::<f64>() / w as f64;
        println!("t={:.3} step={} dt={:.2e} it={} L2err={:.4} KE/(rho g d^3)={:.2e} fs={} fs_wrong={} clamped={} ymax={:.4} mean_bed_wall_p={:.0}",
            sim.time(), r.step, r.dt, r.solver_iterations, (num/den).sqrt(), ke/(rho*g*depth.powi(3)), r.free_surface_particles, fs_wrong, r.clamped_particles, ymax, pw);
    }).unwrap_or_else(|e| panic!("{e}"));
}
