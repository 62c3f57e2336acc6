use isph_r::case;
use isph_r::Simulation;
use std::path::Path;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let t: f64 = args[1].parse().unwrap();
    let scene = case::load(Path::new(&args[0]), &args[2..]).unwrap_or_else(|e| panic!("{e}"));
    let mut sim = Simulation::new(scene);
    sim.run_until(t, |_, _| {}).unwrap();
    let ps = sim.particles();
    let mut idx: Vec<usize> = ps.fluid().collect();
    idx.sort_by(|&a, &b| (ps.vel[b][0].hypot(ps.vel[b][1])).total_cmp(&ps.vel[a][0].hypot(ps.vel[a][1])));
    for &i in idx.iter().take(15) {
        println!("i={i} pos=({:.4},{:.4}) v=({:.2e},{:.2e}) p={:.1} fs={}", ps.pos[i][0], ps.pos[i][1], ps.vel[i][0], ps.vel[i][1], ps.p[i], ps.free_surface[i] as u8);
    }
    let x: Vec<f64> = ps.pos.iter().map(|p| p[0]).collect();
    let y: Vec<f64> = ps.pos.iter().map(|p| p[1]).collect();
    let vy: Vec<f64> = ps.vel.iter().map(|v| v[1]).collect();
    let p: Vec<f64> = (0..ps.len()).map(|i| ps.p[i] - 9810.0 * (0.295 - ps.pos[i][1])).collect();
    let grey: Vec<bool> = ps.kind.iter().map(|&k| k != isph_r::particles::Kind::Fluid).collect();
    let fsg: Vec<bool> = (0..ps.len()).map(|i| ps.free_surface[i]).collect();
    let b = [-0.03, 0.15, 0.18, 0.33];
    isph_r::plot::Snapshot { title: "vy", x: &x, y: &y, value: &vy, value_label: "vy m/s", bounds: b, radius_m: 0.004, value_range: None, grey: Some(&grey) }.save_png(Path::new("/tmp/where_vy.png"), 1000).unwrap();
    isph_r::plot::Snapshot { title: "p - hydrostatic", x: &x, y: &y, value: &p, value_label: "Pa", bounds: b, radius_m: 0.004, value_range: Some((-100.0, 100.0)), grey: Some(&fsg) }.save_png(Path::new("/tmp/where_p.png"), 1000).unwrap();
}
