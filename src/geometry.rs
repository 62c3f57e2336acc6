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
