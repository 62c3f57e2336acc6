//! Cell-linked-list neighbour search (Hockney & Eastwood 1988; the standard SPH "linked cell").
//!
//! Particles are binned into square cells of side ≥ the search radius; a particle's
//! neighbours lie in its own and the eight surrounding cells. The grid is rebuilt every step
//! (a counting sort, O(N)); neighbour lists are filled in parallel, block by block, into
//! vectors that keep their capacity, so a step allocates nothing once the lists have grown.
//!
//! The grid spans every particle, up to [`MAX_CELLS`] cells: past that (a particle flung far
//! away by a blown-up step, or read from a crafted file) the outermost cells also hold every
//! particle beyond them. The search stays exact, because a particle's cell coordinates are
//! clamped into the grid alike when it is binned and when it is searched from, and clamping
//! moves two coordinates no further apart.

use rayon::prelude::*;

/// The most cells a grid has (64 MiB of cell offsets); a tank of 200k particles needs about
/// 10⁵.
pub const MAX_CELLS: usize = 1 << 23;

/// Particles binned into cells, for queries at particles or at arbitrary points.
#[derive(Debug, Default)]
pub struct CellGrid {
    cell: f64,
    origin: [f64; 2],
    nx: usize,
    ny: usize,
    /// `start[c]..start[c+1]` indexes `sorted` for cell c.
    start: Vec<u32>,
    sorted: Vec<u32>,
    cell_of: Vec<u32>,
    fill: Vec<u32>,
}

impl CellGrid {
    /// Bins `pos` into cells of side `cell` (m, > 0).
    pub fn build(&mut self, pos: &[[f64; 2]], cell: f64) {
        assert!(cell > 0.0);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in pos {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        if pos.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        self.cell = cell;
        self.origin = lo;
        // in f64 first: a far-away particle gives spans no integer holds
        let max = MAX_CELLS as f64;
        let span = |d: usize| (((hi[d] - lo[d]) / cell).floor() + 1.0).clamp(1.0, max);
        let (mut fx, mut fy) = (span(0), span(1));
        if fx * fy > max {
            if fx >= fy {
                fx = (max / fy).floor().max(1.0);
            } else {
                fy = (max / fx).floor().max(1.0);
            }
        }
        self.nx = fx as usize;
        self.ny = fy as usize;
        let ncell = self.nx * self.ny;
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend(pos.iter().map(|p| self.cell_index(p) as u32));
        self.cell_of = cell_of;
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.sorted.clear();
        self.sorted.resize(pos.len(), 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.start[..ncell]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[self.fill[c as usize] as usize] = i as u32;
            self.fill[c as usize] += 1;
        }
    }

    #[inline]
    fn cell_coords(&self, p: &[f64; 2]) -> (i64, i64) {
        (
            ((p[0] - self.origin[0]) / self.cell).floor() as i64,
            ((p[1] - self.origin[1]) / self.cell).floor() as i64,
        )
    }

    /// The cell coordinates of `p`, clamped into the grid.
    #[inline]
    fn clamped_coords(&self, p: &[f64; 2]) -> (i64, i64) {
        let (cx, cy) = self.cell_coords(p);
        (
            cx.clamp(0, self.nx as i64 - 1),
            cy.clamp(0, self.ny as i64 - 1),
        )
    }

    #[inline]
    fn cell_index(&self, p: &[f64; 2]) -> usize {
        let (cx, cy) = self.clamped_coords(p);
        cy as usize * self.nx + cx as usize
    }

    /// Calls `f(j)` for every particle j with |x_j − p| < radius (radius ≤ the cell size).
    #[inline]
    pub fn for_each_near(
        &self,
        pos: &[[f64; 2]],
        p: [f64; 2],
        radius: f64,
        mut f: impl FnMut(usize),
    ) {
        debug_assert!(radius <= self.cell * (1.0 + 1e-12));
        let r2 = radius * radius;
        let (cx, cy) = self.clamped_coords(&p);
        for yy in (cy - 1).max(0)..=(cy + 1).min(self.ny as i64 - 1) {
            for xx in (cx - 1).max(0)..=(cx + 1).min(self.nx as i64 - 1) {
                let c = yy as usize * self.nx + xx as usize;
                for &j in &self.sorted[self.start[c] as usize..self.start[c + 1] as usize] {
                    let q = pos[j as usize];
                    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                    if dx * dx + dy * dy < r2 {
                        f(j as usize);
                    }
                }
            }
        }
    }
}

/// Particles per block of the neighbour lists: each block's lists are stored back to back in
/// one vector that keeps its capacity from step to step.
const BLOCK: usize = 256;

/// Neighbour lists within a fixed radius, one per particle, excluding the particle itself.
///
/// Stored in blocks of [`BLOCK`] consecutive particles: block b's lists lie back to back in
/// `data[b]`, particle i's at `data[i / BLOCK][begin[i]..end[i]]`. A block is filled by one
/// thread, so the rebuild is parallel without a counting pass, the lists of neighbouring
/// particles are contiguous in memory (one stream for the loops that walk them), and the
/// storage grows only when a block's total exceeds every earlier step's (not when one
/// particle's list does).
#[derive(Debug, Default)]
pub struct NeighborLists {
    pub radius: f64,
    data: Vec<Vec<u32>>,
    begin: Vec<u32>,
    end: Vec<u32>,
}

impl NeighborLists {
    /// Rebuilds all lists for `pos` within `radius` using `grid` (built with cell ≥ radius).
    pub fn rebuild(&mut self, grid: &CellGrid, pos: &[[f64; 2]], radius: f64) {
        self.radius = radius;
        let n = pos.len();
        self.data.resize_with(n.div_ceil(BLOCK), Vec::new);
        self.begin.resize(n, 0);
        self.end.resize(n, 0);
        self.data
            .par_iter_mut()
            .zip(self.begin.par_chunks_mut(BLOCK))
            .zip(self.end.par_chunks_mut(BLOCK))
            .enumerate()
            .for_each(|(b, ((list, begin), end))| {
                list.clear();
                for (k, (s, e)) in begin.iter_mut().zip(end.iter_mut()).enumerate() {
                    let i = b * BLOCK + k;
                    *s = list.len() as u32;
                    grid.for_each_near(pos, pos[i], radius, |j| {
                        if j != i {
                            list.push(j as u32);
                        }
                    });
                    *e = list.len() as u32;
                }
            });
    }

    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.data[i / BLOCK][self.begin[i] as usize..self.end[i] as usize]
    }

    pub fn len(&self) -> usize {
        self.begin.len()
    }

    pub fn is_empty(&self) -> bool {
        self.begin.is_empty()
    }

    /// Total number of (directed) neighbour pairs.
    pub fn pairs(&self) -> usize {
        self.begin
            .iter()
            .zip(&self.end)
            .map(|(b, e)| (e - b) as usize)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize, seed: u64) -> Vec<[f64; 2]> {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n).map(|_| [rnd() * 1.3 - 0.2, rnd() * 0.7]).collect()
    }

    /// Particles far outside the bulk (1e300 m, NaN) cap the grid at [`MAX_CELLS`] instead of
    /// asking for more cells than memory holds, and the lists stay those of a brute search.
    #[test]
    fn far_away_particles_cap_the_grid_and_the_search_stays_exact() {
        let mut pos = cloud(500, 3);
        pos.push([0.5, 1e300]);
        pos.push([0.5, 1e300 * (1.0 + 1e-16)]);
        pos.push([1e300, 1e300]);
        pos.push([-3e300, 0.3]);
        pos.push([f64::NAN, 0.2]);
        let radius = 0.05;
        let mut grid = CellGrid::default();
        grid.build(&pos, radius);
        assert!(grid.nx * grid.ny <= MAX_CELLS, "{} x {}", grid.nx, grid.ny);
        let mut lists = NeighborLists::default();
        lists.rebuild(&grid, &pos, radius);
        for (i, p) in pos.iter().enumerate() {
            let mut brute: Vec<u32> = (0..pos.len())
                .filter(|&j| {
                    let (dx, dy) = (pos[j][0] - p[0], pos[j][1] - p[1]);
                    j != i && dx * dx + dy * dy < radius * radius
                })
                .map(|j| j as u32)
                .collect();
            let mut got = lists.of(i).to_vec();
            brute.sort_unstable();
            got.sort_unstable();
            assert_eq!(got, brute, "particle {i} at {p:?}");
        }
        // the two high particles are one another's neighbours
        assert_eq!(lists.of(500), &[501]);
    }

    #[test]
    fn identical_to_brute_force() {
        let pos = cloud(3000, 7);
        let radius = 0.037;
        let mut grid = CellGrid::default();
        grid.build(&pos, radius);
        let mut nl = NeighborLists::default();
        nl.rebuild(&grid, &pos, radius);
        for i in 0..pos.len() {
            let mut fast: Vec<u32> = nl.of(i).to_vec();
            fast.sort_unstable();
            let brute: Vec<u32> = (0..pos.len())
                .filter(|&j| j != i)
                .filter(|&j| {
                    let (dx, dy) = (pos[j][0] - pos[i][0], pos[j][1] - pos[i][1]);
                    dx * dx + dy * dy < radius * radius
                })
                .map(|j| j as u32)
                .collect();
            assert_eq!(fast, brute, "particle {i}");
        }
        // a point query agrees as well
        let p = [0.5, 0.3];
        let mut q = Vec::new();
        grid.for_each_near(&pos, p, radius, |j| q.push(j));
        q.sort_unstable();
        let b: Vec<usize> = (0..pos.len())
            .filter(|&j| (pos[j][0] - p[0]).hypot(pos[j][1] - p[1]) < radius)
            .collect();
        assert_eq!(q, b);
    }
}
