use isph_r::case;
use isph_r::Simulation;
use std::path::Path;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let steps: u64 = args[1].parse().unwrap();
    let scene = case::load(Path::new(&args[0]), &args[2..]).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(scene);
    for _ in 0..steps { sim.step_towards(10.0).unwrap(); }
    let ps = sim.particles();
    let ws = sim.workspace();
    let mut col: Vec<usize> = (0..ps.len()).filter(|&i| (ps.pos[i][0] - 0.305).abs() < 0.004).collect();
    col.sort_by(|&a, &b| ps.pos[a][1].total_cmp(&ps.pos[b][1]));
    for i in col {
        let y = ps.pos[i][1];
        println!("{:?} y={:.4} p={:9.2} exact={:9.2} fs={} vy={:.2e} alpha={:.4} astar={:.4} rhs={:.3e}", ps.kind[i], y, ps.p[i], 1000.0*9.81*(0.3-y), ps.free_surface[i] as u8, ps.vel[i][1], ws.alpha.get(i).copied().unwrap_or(0.0), ws.alpha_star.get(i).copied().unwrap_or(0.0), ws.rhs[i]);
    }
}
