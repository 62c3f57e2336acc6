//! The Voronoi cell of a particle among its neighbours (Voronoi 1908): the points nearer to it
//! than to any of them. The cells of a set of points tile the region they span, so the cell
//! areas A_i add up to that region's area whatever the particles' arrangement, and
//! V_i / A_i is a density ratio that a disordered but evenly spread set reads as 1. Taking a
//! Voronoi cell's area as a particle's volume is the tessellation hydrodynamics of Hess &
//! Springel (2010); here it serves the density-invariance term of the pressure equation
//! (`solver::ppe`, on request) and the hard cases' area measure (`diagnostics`).
//!
//! A cell is cut from a square of half-width `half` around the particle by the perpendicular
//! bisector of each neighbour (Sutherland & Hodgman 1974 clipping of a convex polygon) and is
//! taken as closed only when every vertex lies within `half` of the particle. Then every point
//! that could cut it further lies within 2·`half`, so the cell is exact as long as the
//! neighbours given include every point within that distance. A particle on the surface, or one
//! with no neighbour beyond it in some direction (a wall's fluid neighbour when only fluid is
//! given), has an open cell. The polygon lives on the stack: no allocation.

/// Most vertices a cell may have while it is cut; one with more (not met in a particle cloud,
/// where a cell has about six) is taken as open.
const MAX_VERTICES: usize = 32;

/// A convex polygon of at most [`MAX_VERTICES`] vertices, relative to its particle, cut in
/// place between two buffers.
struct Polygon {
    buf: [[[f64; 2]; MAX_VERTICES]; 2],
    /// Which buffer holds the polygon, and its vertex count.
    cur: usize,
    n: usize,
    /// The largest squared distance of a vertex from the particle.
    reach2: f64,
}

impl Polygon {
    fn square(half: f64) -> Self {
        let mut buf = [[[0.0; 2]; MAX_VERTICES]; 2];
        buf[0][..4].copy_from_slice(&[[-half, -half], [half, -half], [half, half], [-half, half]]);
        Self {
            buf,
            cur: 0,
            n: 4,
            reach2: 2.0 * half * half,
        }
    }

    fn vertices(&self) -> &[[f64; 2]] {
        &self.buf[self.cur][..self.n]
    }

    /// Keeps the part where x·d ≤ |d|²/2: the side of the bisector with the particle, d the
    /// neighbour's offset. A neighbour at least twice the reach away cannot cut (x·d ≤
    /// reach·|d| ≤ |d|²/2) and is skipped. `false` when the polygon would outgrow its storage.
    fn cut(&mut self, d: [f64; 2]) -> bool {
        let dd = d[0] * d[0] + d[1] * d[1];
        if dd >= 4.0 * self.reach2 {
            return true;
        }
        let c = 0.5 * dd;
        let side = |p: [f64; 2]| p[0] * d[0] + p[1] * d[1] - c;
        let (a, b) = self.buf.split_at_mut(1);
        let (from, to) = if self.cur == 0 {
            (&a[0], &mut b[0])
        } else {
            (&b[0], &mut a[0])
        };
        let (mut m, mut reach2) = (0, 0.0f64);
        let mut push = |p: [f64; 2], m: &mut usize| {
            if *m == MAX_VERTICES {
                return false;
            }
            to[*m] = p;
            *m += 1;
            reach2 = reach2.max(p[0] * p[0] + p[1] * p[1]);
            true
        };
        for k in 0..self.n {
            let (a, b) = (from[k], from[(k + 1) % self.n]);
            let (sa, sb) = (side(a), side(b));
            if sa <= 0.0 && !push(a, &mut m) {
                return false;
            }
            if (sa < 0.0 && sb > 0.0) || (sa > 0.0 && sb < 0.0) {
                let t = sa / (sa - sb);
                if !push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], &mut m) {
                    return false;
                }
            }
        }
        self.cur = 1 - self.cur;
        self.n = m;
        self.reach2 = reach2;
        true
    }

    /// Shoelace formula.
    fn area(&self) -> f64 {
        let v = self.vertices();
        let mut twice = 0.0;
        for k in 0..v.len() {
            let (a, b) = (v[k], v[(k + 1) % v.len()]);
            twice += a[0] * b[1] - b[0] * a[1];
        }
        0.5 * twice.abs()
    }
}

/// A particle's cell as cut from the square of half-width `half`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    pub area: f64,
    /// The distance of its farthest vertex from the particle: below `half`, the cell is
    /// closed. Both are continuous in the positions.
    pub reach: f64,
}

/// The Voronoi cell of a particle among `neighbours` (their offsets from it), cut from the
/// square of half-width `half` (module comment); `None` when it degenerates or outgrows its
/// storage. The neighbours nearer than `half` cut first, so that the cell is small before the
/// rest are looked at and most of those can be skipped.
pub fn cell<I>(neighbours: I, half: f64) -> Option<Cell>
where
    I: IntoIterator<Item = [f64; 2]>,
    I::IntoIter: Clone,
{
    let mut poly = Polygon::square(half);
    let near = |d: &[f64; 2]| d[0] * d[0] + d[1] * d[1] < half * half;
    let all = neighbours.into_iter();
    for d in all.clone().filter(near).chain(all.filter(|d| !near(d))) {
        if !poly.cut(d) {
            return None;
        }
    }
    (poly.n >= 3).then(|| Cell {
        area: poly.area(),
        reach: poly.reach2.sqrt(),
    })
}

/// The area of the Voronoi cell of a particle among `neighbours` (their offsets from it), or
/// `None` when the cell is not closed within `half` (module comment).
pub fn cell_area<I>(neighbours: I, half: f64) -> Option<f64>
where
    I: IntoIterator<Item = [f64; 2]>,
    I::IntoIter: Clone,
{
    cell(neighbours, half)
        .filter(|c| c.reach < half)
        .map(|c| c.area)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice_offsets(dx: f64, dy: f64) -> Vec<[f64; 2]> {
        let mut v = Vec::new();
        for i in -3i32..=3 {
            for j in -3i32..=3 {
                if (i, j) != (0, 0) {
                    v.push([i as f64 * dx, j as f64 * dy]);
                }
            }
        }
        v
    }

    #[test]
    fn a_lattice_cell_is_the_lattice_square() {
        let a = cell_area(lattice_offsets(0.01, 0.01), 0.015).unwrap();
        assert!((a - 1e-4).abs() < 1e-16, "{a}");
        let a = cell_area(lattice_offsets(0.01, 0.008), 0.015).unwrap();
        assert!((a - 0.8e-4).abs() < 1e-16, "{a}");
    }

    #[test]
    fn a_cell_open_on_one_side_is_not_closed() {
        // the lattice's upper half removed: a surface particle
        let below: Vec<[f64; 2]> = lattice_offsets(0.01, 0.01)
            .into_iter()
            .filter(|d| d[1] <= 0.0)
            .collect();
        assert_eq!(cell_area(below, 0.015), None);
        assert_eq!(cell_area([], 0.015), None);
    }
}
