//! Initial particle layout from a scene: the tank's walls with their dummy layers, and the
//! fluid blocks on a square lattice.
//!
//! Walls are lines of wall particles at spacing ≈ Δx (exactly dividing each wall), with
//! `boundary_layers` layers of dummy particles behind them on the same spacing, and the
//! corner quadrants filled so that a fluid particle in a corner sees full kernel support.

use crate::case::{Scene, Tank};
use crate::particles::{Kind, Particles};

/// Builds the particles of `scene` at t = 0 (fluid at rest, pressures zero).
pub fn build(scene: &Scene) -> Particles {
    let dx = scene.particles.spacing;
    let mut ps = Particles {
        dx,
        ..Default::default()
    };
    match scene.tank {
        Tank::Slope {
            length,
            height,
            angle,
        } => sloped_walls(
            &mut ps,
            scene,
            length,
            height,
            angle,
            dx,
            scene.particles.boundary_layers,
        ),
        Tank::Box { length, height } => {
            box_walls(&mut ps, length, height, dx, scene.particles.boundary_layers)
        }
    }
    if let Some(wm) = &scene.wave_maker {
        piston(
            &mut ps,
            wm.x,
            scene.tank.bounds().y[1],
            dx,
            scene.particles.boundary_layers,
        );
    }
    let planes = scene.tank.half_planes();
    for b in &scene.fluid_blocks {
        let (w, h) = (b.x[1] - b.x[0], b.y[1] - b.y[0]);
        let nx = (w / dx).round().max(1.0) as usize;
        let ny = (h / dx).round().max(1.0) as usize;
        let (sx, sy) = (w / nx as f64, h / ny as f64);
        for j in 0..ny {
            for i in 0..nx {
                let p = [
                    b.x[0] + (i as f64 + 0.5) * sx,
                    b.y[0] + (j as f64 + 0.5) * sy,
                ];
                // keep the water half a spacing inside every wall surface (a sloping wall
                // cuts the block)
                let depth =
                    |(q, n): &([f64; 2], [f64; 2])| (p[0] - q[0]) * n[0] + (p[1] - q[1]) * n[1];
                // (with slack: a block whose width is not a whole number of spacings is filled at
                // a slightly smaller spacing, so its first column sits a little closer)
                if planes.iter().any(|hp| depth(hp) > 0.0) {
                    continue;
                }
                let id = ps.len() as u32;
                ps.push(Kind::Fluid, p, sx * sy, [0.0; 2], id);
            }
        }
    }
    ps
}

/// An open-topped box [0, length] × [0, height]: bottom, left and right walls.
///
/// The wall particles stand half a spacing outside the wall surface, so that together with
/// the fluid (whose first layer is half a spacing inside) they continue one square lattice:
/// a fluid particle at the wall then has the kernel sum of the interior, and the water's
/// volume ends exactly at the wall surface (the convention of Adami et al. 2012 for boundary
/// particles). The Neumann condition is imposed at the wall particles.
fn box_walls(ps: &mut Particles, length: f64, height: f64, dx: f64, layers: usize) {
    let nb = (length / dx).round().max(1.0) as usize;
    let sb = length / nb as f64;
    let nv = (height / dx).round().max(1.0) as usize;
    let sv = height / nv as f64;
    let s2 = std::f64::consts::FRAC_1_SQRT_2;
    let vol = sb * sv;
    let (y0, xl, xr) = (-0.5 * sv, -0.5 * sb, length + 0.5 * sb);
    // Bottom wall from corner to corner (nb + 2 particles), dummies straight below.
    for k in 0..=nb + 1 {
        let x = xl + k as f64 * sb;
        let normal = if k == 0 {
            [-s2, -s2]
        } else if k == nb + 1 {
            [s2, -s2]
        } else {
            [0.0, -1.0]
        };
        let w = ps.len() as u32;
        ps.push(Kind::Wall, [x, y0], vol, normal, w);
        ps.surface_offset[w as usize] = 0.5 * sv;
        for l in 1..=layers {
            ps.push(Kind::Dummy, [x, y0 - l as f64 * sv], vol, normal, w);
        }
        // corner quadrants below-outside, owned by the corner particle
        if k == 0 || k == nb + 1 {
            let side = if k == 0 { -1.0 } else { 1.0 };
            for i in 1..=layers {
                for l in 0..=layers {
                    ps.push(
                        Kind::Dummy,
                        [x + side * i as f64 * sb, y0 - l as f64 * sv],
                        vol,
                        normal,
                        w,
                    );
                }
            }
        }
    }
    // Side walls above the corners, up to the tank's height, with dummies outside.
    for (x, nx) in [(xl, -1.0), (xr, 1.0)] {
        for k in 1..=nv {
            let y = y0 + k as f64 * sv;
            let w = ps.len() as u32;
            ps.push(Kind::Wall, [x, y], vol, [nx, 0.0], w);
            ps.surface_offset[w as usize] = 0.5 * sb;
            for l in 1..=layers {
                ps.push(Kind::Dummy, [x + nx * l as f64 * sb, y], vol, [nx, 0.0], w);
            }
        }
    }
}

/// The piston of a wave maker whose face rests at `x_face`: a vertical line of wall particles
/// half a spacing behind the face (from half a spacing above the bed up to the tank's height),
/// outward normal −x, with `layers` dummy layers behind. The bed runs on underneath, so the
/// corner between piston and bed is closed whatever the piston's position.
fn piston(ps: &mut Particles, x_face: f64, height: f64, dx: f64, layers: usize) {
    let nv = (height / dx).round().max(1.0) as usize;
    let sv = height / nv as f64;
    let x = x_face - 0.5 * dx;
    for k in 0..nv {
        let y = (k as f64 + 0.5) * sv;
        let w = ps.len() as u32;
        ps.push(Kind::Wall, [x, y], dx * sv, [-1.0, 0.0], w);
        ps.surface_offset[w as usize] = 0.5 * dx;
        ps.piston.push(w);
        for l in 1..=layers {
            let d = ps.len() as u32;
            ps.push(Kind::Dummy, [x - l as f64 * dx, y], dx * sv, [-1.0, 0.0], w);
            ps.piston.push(d);
        }
    }
}

/// A flat bed and a straight sloping wall rising from the toe at x = `length` at `angle`
/// degrees (with the left wall at x = 0). Wall particles lie along each wall half a spacing
/// behind its surface, at a spacing that divides the wall evenly; the dummy particles fill the
/// band of `layers` spacings behind the walls on the square lattice of the water (so a
/// straight wall's dummies continue the water's lattice), each tied to its nearest wall
/// particle.
fn sloped_walls(
    ps: &mut Particles,
    scene: &Scene,
    length: f64,
    height: f64,
    angle: f64,
    dx: f64,
    layers: usize,
) {
    let a = angle.to_radians();
    let dir = [a.cos(), a.sin()];
    let top = [length + height / a.tan(), height];
    // (start, end, outward normal)
    let segments = [
        ([0.0, height], [0.0, 0.0], [-1.0, 0.0]),
        ([0.0, 0.0], [length, 0.0], [0.0, -1.0]),
        ([length, 0.0], top, [dir[1], -dir[0]]),
    ];
    let first_wall = ps.len();
    for &(s, e, n) in &segments {
        let len = (e[0] - s[0]).hypot(e[1] - s[1]);
        let m = (len / dx).round().max(1.0) as usize;
        let ds = len / m as f64;
        let t = [(e[0] - s[0]) / len, (e[1] - s[1]) / len];
        for k in 0..m {
            let u = (k as f64 + 0.5) * ds;
            let p = [
                s[0] + u * t[0] + 0.5 * dx * n[0],
                s[1] + u * t[1] + 0.5 * dx * n[1],
            ];
            let w = ps.len() as u32;
            ps.push(Kind::Wall, p, ds * dx, n, w);
            ps.surface_offset[w as usize] = 0.5 * dx;
        }
    }
    let walls: Vec<usize> = (first_wall..ps.len()).collect();
    // The slope's dummies: layers parallel to it, (k + ½)Δx behind its surface, each behind
    // its wall particle (a lattice cut by a slanted line leaves gaps and pairs along it).
    let slope_walls: Vec<usize> = walls
        .iter()
        .copied()
        .filter(|&w| ps.normal[w] == segments[2].2)
        .collect();
    let n_slope = segments[2].2;
    for &w in &slope_walls {
        for k in 1..=layers {
            let p = [
                ps.pos[w][0] + k as f64 * dx * n_slope[0],
                ps.pos[w][1] + k as f64 * dx * n_slope[1],
            ];
            if p[1] > height + 0.5 * dx || p[1] < -(layers as f64 + 0.5) * dx {
                continue;
            }
            let vol = ps.vol[w];
            ps.push(Kind::Dummy, p, vol, n_slope, w as u32);
        }
    }
    let placed: Vec<[f64; 2]> = ps.pos[first_wall..].to_vec();
    // The other dummies: lattice points outside the water, within the band behind the bed or
    // the left wall (not nearer the slope), and not on top of a particle already placed.
    let planes = scene.tank.half_planes();
    let band = (layers as f64 + 0.5) * dx;
    let seg_dist = |p: [f64; 2], s: [f64; 2], e: [f64; 2]| {
        let (vx, vy) = (e[0] - s[0], e[1] - s[1]);
        let l2 = vx * vx + vy * vy;
        let u = (((p[0] - s[0]) * vx + (p[1] - s[1]) * vy) / l2).clamp(0.0, 1.0);
        (p[0] - s[0] - u * vx).hypot(p[1] - s[1] - u * vy)
    };
    let b = scene.tank.bounds();
    let (i0, i1) = (
        ((b.x[0] - band) / dx).floor() as i64 - 1,
        ((b.x[1] + band) / dx).ceil() as i64 + 1,
    );
    let (j0, j1) = (
        ((b.y[0] - band) / dx).floor() as i64 - 1,
        ((b.y[1] + band) / dx).ceil() as i64 + 1,
    );
    for j in j0..=j1 {
        for i in i0..=i1 {
            let p = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx];
            if p[1] > height + 0.5 * dx {
                continue;
            }
            let outside = planes
                .iter()
                .any(|(q, n)| (p[0] - q[0]) * n[0] + (p[1] - q[1]) * n[1] > 0.0);
            if !outside {
                continue;
            }
            let d: Vec<f64> = segments
                .iter()
                .map(|&(s, e, _)| seg_dist(p, s, e))
                .collect();
            let d_flat = d[0].min(d[1]);
            if d_flat > band || d[2] < d_flat {
                continue;
            }
            if placed
                .iter()
                .any(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < 0.6 * dx)
            {
                continue;
            }
            let (mut near, mut nd) = (walls[0], f64::INFINITY);
            for &w in &walls {
                let r = (ps.pos[w][0] - p[0]).hypot(ps.pos[w][1] - p[1]);
                if r < nd {
                    nd = r;
                    near = w;
                }
            }
            let n = ps.normal[near];
            ps.push(Kind::Dummy, p, dx * dx, n, near as u32);
        }
    }
}
