//! Smoothed aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996, Computing 56:179)
//! as the preconditioner of BiCGSTAB for the pressure equation: one V-cycle per application.
//!
//! The pressure matrix is not symmetric and its rows have diagonals of both signs (interior
//! rows read as a Laplacian, −; wall and dummy rows as a difference, +), so the hierarchy is
//! built for the row-scaled matrix Â = D⁻¹A (unit diagonal) and the preconditioner is
//! M⁻¹ = V(Â) D⁻¹: without the scaling the Galerkin sums of rows of opposite sign cancel and
//! the coarse levels are useless. Setup, level by level until the matrix is small enough to
//! factorise densely:
//! * greedy aggregation on the matrix graph (Vaněk et al. §3, the three passes): a row whose
//!   neighbours are all free starts an aggregate with them; the rows left over join the
//!   aggregate of their largest neighbour |a_ij|/√|a_jj| from the first pass; what remains
//!   groups with its free neighbours. Every off-diagonal entry counts as a strong connection
//!   (their threshold θ = 0): measured on the flume's matrices, θ = 0.08 (their value) left
//!   BiCGSTAB 11 iterations at 39k particles, 0.02 six, 0.01 and 0 five, and at 144k
//!   θ = 0.01 ten against θ = 0's seven; a row with no off-diagonal entry (a free-surface
//!   p = 0) is in no aggregate and left to the smoother;
//! * the tentative prolongator P̃, piecewise constant on the aggregates (the constant is the
//!   near null space of the Neumann-like interior rows), smoothed by one damped Jacobi step:
//!   P = (I − ω D⁻¹A) P̃ with ω = 4/3 / ρ(D⁻¹A), ρ estimated by 15 power iterations. Not
//!   Gershgorin's bound: on the shipped 90° slope tank the bound grows from 2.2 to about 4 as
//!   the wave runs up the wall (a few rows of disordered particles, whose interpolation
//!   coefficients have both signs), the power estimate from 1.4 to about 2.1 (the bound stays
//!   a ceiling), and with the larger ω BiCGSTAB's mean iterations over the 9 s run fell from
//!   14.6 to 12.2;
//! * restriction R = Pᵀ and the Galerkin coarse operator A_c = R Â P (on the finest level
//!   R D⁻¹ A P, the scaling folded into R's columns; the coarse levels are not scaled again).
//!
//! The coarsest matrix is factorised densely (LU with partial pivoting). The smoother is hybrid
//! Gauss–Seidel: forward before the coarse correction, backward after, each sweep Gauss–Seidel
//! within fixed chunks of rows and Jacobi between them, so that the chunks run in parallel
//! (Gauss–Seidel on Â is Gauss–Seidel on A with the unscaled right-hand side, so the finest
//! level smooths with A itself). The chunks depend on the row count only, and everything else
//! in the setup and the cycle is serial or computed row by row, so the preconditioner — and
//! BiCGSTAB's iterates — are the same bits on any number of threads. A V-cycle with fixed
//! smoothers is a fixed linear operator, as BiCGSTAB's preconditioner must be.
//!
//! The pressure solve does not use [`Amg::apply`]'s Gauss–Seidel on the finest level: it
//! smooths that level with block ILU(0) and asks this module only for the coarse-grid
//! correction ([`Amg::coarse_correction`]; [`super::linear`] has why). Gauss–Seidel stays the
//! smoother of the coarse levels.
//!
//! The matrix changes every step (the particles move), so the hierarchy is rebuilt for every
//! solve; its buffers are kept and only grow, so once the first solves have sized them a run
//! whose matrices do not grow allocates nothing here.

use super::linear::Csr;
use rayon::prelude::*;

/// A level with at most this many rows is solved by dense LU.
const DENSE_MAX: usize = 400;
/// The hierarchy stops here even if the coarsest level is still large (then solved by
/// smoothing sweeps).
const MAX_LEVELS: usize = 12;
/// Smoothing sweeps on a coarsest level too large to factorise.
const COARSE_SWEEPS: usize = 20;
/// At most this many Gauss–Seidel chunks per level, each at least [`MIN_CHUNK`] rows.
const MAX_CHUNKS: usize = 16;
const MIN_CHUNK: usize = 4096;
/// Ranges of rows the setup's products are cut into (a fixed count: each row is computed
/// alone, so the values do not depend on it; it shares the work between threads).
const PARTS: usize = 16;
/// Power iterations estimating ρ(D⁻¹A) for the prolongator's smoothing.
const POWER_ITERATIONS: usize = 15;
const NONE: u32 = u32::MAX;
const JOINED: u32 = 1 << 31;

#[derive(Default)]
struct Level {
    /// Diagonal of this level's matrix, inverted (1 where it is zero).
    inv_diag: Vec<f64>,
    /// Aggregate of each row ([`NONE`]: none).
    agg: Vec<u32>,
    /// Prolongator, rows of this level × rows of the next.
    p: Csr,
    /// Restriction: Pᵀ, on the finest level with D⁻¹ folded into its columns (Pᵀ D⁻¹).
    r: Csr,
    /// A P, the first half of the Galerkin product.
    ap: Csr,
    /// Right-hand side and solution of the cycle on this level (level 0: the caller's).
    b: Vec<f64>,
    x: Vec<f64>,
    /// Residual, and the iterate before a sweep (the values of the other chunks).
    res: Vec<f64>,
    old: Vec<f64>,
}

/// The hierarchy and its workspace, reused from solve to solve.
#[derive(Default)]
pub struct Amg {
    levels: Vec<Level>,
    /// The coarse matrices: `mats[l]` is level l's (`mats[0]` unused: the caller's A).
    mats: Vec<Csr>,
    /// Levels in use, the coarsest included.
    used: usize,
    /// Dense LU of the coarsest level (row major) and its pivots; `dense`: its order (0: the
    /// coarsest level is smoothed instead).
    lu: Vec<f64>,
    piv: Vec<usize>,
    dense: usize,
    /// Scratch of the row-by-row products, one per range of rows.
    parts: Vec<Part>,
}

/// The rows of a matrix being built in one range of rows.
#[derive(Default)]
struct Part {
    col: Vec<u32>,
    val: Vec<f64>,
    len: Vec<u32>,
    /// Column → position in `col` of its entry in the row being built (usize::MAX: never
    /// seen; a position before the row's start: seen in an earlier row).
    marker: Vec<usize>,
}

impl Part {
    /// Adds v at column j of the row that starts at `start`.
    fn add(&mut self, start: usize, j: u32, v: f64) {
        let m = &mut self.marker[j as usize];
        if *m == usize::MAX || *m < start {
            *m = self.col.len();
            self.col.push(j);
            self.val.push(v);
        } else {
            self.val[*m] += v;
        }
    }
}

/// Rows and entries per level of a hierarchy (the finest first).
#[derive(Debug, Clone, PartialEq)]
pub struct Hierarchy {
    pub rows: Vec<usize>,
    pub nnz: Vec<usize>,
}

impl Amg {
    /// Builds the hierarchy for `a0`.
    pub fn setup(&mut self, a0: &Csr) {
        self.dense = 0;
        let mut l = 0;
        loop {
            if self.levels.len() < l + 2 {
                self.levels.resize_with(l + 2, Level::default);
            }
            if self.mats.len() < l + 2 {
                self.mats.resize_with(l + 2, Csr::default);
            }
            let (ma, mb) = self.mats.split_at_mut(l + 1);
            let a = if l == 0 { a0 } else { &ma[l] };
            let n = a.n;
            let lev = &mut self.levels[l];
            lev.inv_diag.clear();
            lev.inv_diag.par_extend((0..n).into_par_iter().map(|i| {
                let d = a.diag(i);
                if d != 0.0 { 1.0 / d } else { 1.0 }
            }));
            for v in [&mut lev.res, &mut lev.old] {
                v.clear();
                v.resize(n, 0.0);
            }
            if l > 0 {
                for v in [&mut lev.b, &mut lev.x] {
                    v.clear();
                    v.resize(n, 0.0);
                }
            }
            if n <= DENSE_MAX {
                factor_dense(a, &mut self.lu, &mut self.piv);
                self.dense = n;
                break;
            }
            if l + 1 == MAX_LEVELS {
                break;
            }
            let nc = aggregate(a, &lev.inv_diag, &mut lev.agg);
            if nc == 0 || nc * 10 > n * 9 {
                // no couplings, or the coarsening stalled: smooth on this level instead
                break;
            }
            smoothed_prolongator(a, lev, nc, &mut self.parts);
            let scale = (l == 0).then_some(&lev.inv_diag[..]);
            transpose(&lev.p, nc, scale, &mut lev.r);
            multiply(a, &lev.p, nc, &mut lev.ap, &mut self.parts);
            multiply(&lev.r, &lev.ap, nc, &mut mb[0], &mut self.parts);
            l += 1;
        }
        self.used = l + 1;
    }

    /// Rows and entries per level of the hierarchy last built for `a0`.
    pub fn hierarchy(&self, a0: &Csr) -> Hierarchy {
        let m = |l: usize| if l == 0 { a0 } else { &self.mats[l] };
        Hierarchy {
            rows: (0..self.used).map(|l| m(l).n).collect(),
            nnz: (0..self.used).map(|l| m(l).nnz()).collect(),
        }
    }

    /// z = M⁻¹ r: one V-cycle from a zero guess, with the matrix `a0` of the last setup.
    pub fn apply(&mut self, a0: &Csr, rhs: &[f64], z: &mut [f64]) {
        let coarse = Coarse {
            lu: &self.lu,
            piv: &self.piv,
            dense: self.dense,
        };
        cycle(
            &mut self.levels[..self.used],
            &self.mats[..self.used],
            &coarse,
            0,
            a0,
            rhs,
            z,
        );
    }

    /// out = P V(R r): the coarse-grid correction of the finest level, for a caller that
    /// smooths the finest level itself ([`super::linear`]'s preconditioner smooths it with
    /// block ILU(0)): r restricted, one V-cycle from a zero guess on the coarse levels (smoothed
    /// as in [`Amg::apply`]), prolonged. A hierarchy of one level (a matrix small enough to
    /// factorise) gives the exact solve.
    pub fn coarse_correction(&mut self, a0: &Csr, r: &[f64], out: &mut [f64]) {
        let coarse = Coarse {
            lu: &self.lu,
            piv: &self.piv,
            dense: self.dense,
        };
        if self.used <= 1 {
            cycle(
                &mut self.levels[..1],
                &self.mats[..1],
                &coarse,
                0,
                a0,
                r,
                out,
            );
            return;
        }
        let (lev, rest) = self.levels[..self.used].split_first_mut().unwrap();
        let mut nb = std::mem::take(&mut rest[0].b);
        let mut nx = std::mem::take(&mut rest[0].x);
        lev.r.mul(r, &mut nb);
        cycle(
            rest,
            &self.mats[..self.used],
            &coarse,
            1,
            &self.mats[1],
            &nb,
            &mut nx,
        );
        prolong(&lev.p, &nx, out, false);
        rest[0].b = nb;
        rest[0].x = nx;
    }
}

struct Coarse<'a> {
    lu: &'a [f64],
    piv: &'a [usize],
    dense: usize,
}

/// The V-cycle on levels[0] (level `l` of the hierarchy), matrix `a`.
fn cycle(
    levels: &mut [Level],
    mats: &[Csr],
    coarse: &Coarse,
    l: usize,
    a: &Csr,
    b: &[f64],
    x: &mut [f64],
) {
    let (lev, rest) = levels.split_first_mut().unwrap();
    if rest.is_empty() {
        if coarse.dense == a.n {
            x.copy_from_slice(b);
            solve_dense(coarse.lu, coarse.piv, x);
        } else {
            for k in 0..COARSE_SWEEPS {
                sweep(a, &lev.inv_diag, b, x, &mut lev.old, k > 0, k % 2 == 1);
            }
        }
        return;
    }
    sweep(a, &lev.inv_diag, b, x, &mut lev.old, false, false);
    // res = b − A x
    let res = &mut lev.res;
    res.par_iter_mut()
        .enumerate()
        .with_min_len(512)
        .for_each(|(i, r)| {
            let (c, v) = a.row(i);
            *r = b[i]
                - c.iter()
                    .zip(v)
                    .map(|(&j, &v)| v * x[j as usize])
                    .sum::<f64>();
        });
    let mut nb = std::mem::take(&mut rest[0].b);
    let mut nx = std::mem::take(&mut rest[0].x);
    lev.r.mul(res, &mut nb);
    cycle(rest, mats, coarse, l + 1, &mats[l + 1], &nb, &mut nx);
    prolong(&lev.p, &nx, x, true);
    rest[0].b = nb;
    rest[0].x = nx;
    sweep(a, &lev.inv_diag, b, x, &mut lev.old, true, true);
}

/// x = P x_c, or x += P x_c when `add`.
fn prolong(p: &Csr, xc: &[f64], x: &mut [f64], add: bool) {
    x.par_iter_mut()
        .enumerate()
        .with_min_len(512)
        .for_each(|(i, xi)| {
            let (c, v) = p.row(i);
            let s = c
                .iter()
                .zip(v)
                .map(|(&j, &v)| v * xc[j as usize])
                .sum::<f64>();
            *xi = if add { *xi + s } else { s };
        });
}

/// Rows per Gauss–Seidel chunk of an n-row level: a function of n only.
fn chunk_rows(n: usize) -> usize {
    n.div_ceil(MAX_CHUNKS).max(MIN_CHUNK)
}

/// One hybrid Gauss–Seidel sweep on A x = b, forward or `backward`: Gauss–Seidel within each
/// chunk of rows, the other chunks' values taken from before the sweep. Without `warm` the
/// sweep starts from x = 0.
fn sweep(
    a: &Csr,
    inv_diag: &[f64],
    b: &[f64],
    x: &mut [f64],
    old: &mut [f64],
    warm: bool,
    backward: bool,
) {
    let chunk = chunk_rows(a.n);
    if warm {
        old.par_iter_mut()
            .zip(x.par_iter())
            .with_min_len(4096)
            .for_each(|(o, x)| *o = *x);
    } else {
        x.fill(0.0);
    }
    let old = &old[..];
    x.par_chunks_mut(chunk).enumerate().for_each(|(k, xs)| {
        let lo = k * chunk;
        let hi = lo + xs.len();
        let mut row = |i: usize| {
            let (c, v) = a.row(i);
            let mut s = b[i];
            for (&j, &v) in c.iter().zip(v) {
                let j = j as usize;
                if j == i {
                    continue;
                }
                if (lo..hi).contains(&j) {
                    s -= v * xs[j - lo];
                } else if warm {
                    s -= v * old[j];
                }
            }
            xs[i - lo] = s * inv_diag[i];
        };
        if backward {
            (lo..hi).rev().for_each(&mut row);
        } else {
            (lo..hi).for_each(&mut row);
        }
    });
}

/// Builds `out`, `n` rows of `ncols` columns, in [`PARTS`] ranges of rows in parallel:
/// `row(i, part, start)` adds row i's entries with [`Part::add`]; they are then sorted.
fn build_rows(
    n: usize,
    ncols: usize,
    out: &mut Csr,
    parts: &mut Vec<Part>,
    row: impl Fn(usize, &mut Part, usize) + Sync,
) {
    parts.resize_with(PARTS, Part::default);
    let chunk = n.div_ceil(PARTS).max(1);
    parts.par_iter_mut().enumerate().for_each(|(k, part)| {
        part.col.clear();
        part.val.clear();
        part.len.clear();
        part.marker.clear();
        part.marker.resize(ncols, usize::MAX);
        for i in (k * chunk).min(n)..((k + 1) * chunk).min(n) {
            let start = part.col.len();
            row(i, part, start);
            sort_row(&mut part.col[start..], &mut part.val[start..]);
            part.len.push((part.col.len() - start) as u32);
        }
    });
    out.clear(n);
    for part in parts.iter() {
        out.col.extend_from_slice(&part.col);
        out.val.extend_from_slice(&part.val);
        let mut end = *out.row_ptr.last().unwrap();
        for &l in &part.len {
            end += l as usize;
            out.row_ptr.push(end);
        }
    }
}

/// Greedy aggregation in Vaněk et al.'s three passes on the graph of `a`'s off-diagonal
/// entries; returns the aggregate count.
fn aggregate(a: &Csr, inv_diag: &[f64], agg: &mut Vec<u32>) -> usize {
    let n = a.n;
    agg.clear();
    agg.resize(n, NONE);
    let neighbours = |i: usize| {
        let (c, v) = a.row(i);
        c.iter()
            .zip(v)
            .map(|(&j, &v)| (j as usize, v))
            .filter(move |e| e.0 != i)
    };
    let mut nc = 0u32;
    // 1: a free row whose neighbours are all free starts an aggregate with them
    for i in 0..n {
        if agg[i] != NONE {
            continue;
        }
        let mut any = false;
        let mut free = true;
        for (j, _) in neighbours(i) {
            any = true;
            if agg[j] != NONE {
                free = false;
                break;
            }
        }
        if any && free {
            agg[i] = nc;
            for (j, _) in neighbours(i) {
                agg[j] = nc;
            }
            nc += 1;
        }
    }
    // 2: a row left over joins the aggregate of its largest neighbour (|a_ij|/√|a_jj|)
    // aggregated in pass 1
    for i in 0..n {
        if agg[i] != NONE {
            continue;
        }
        let mut best = (0.0, NONE);
        for (j, v) in neighbours(i) {
            let g = agg[j];
            if g != NONE && g & JOINED == 0 {
                let s = v.abs() * inv_diag[j].abs().sqrt();
                if s > best.0 || best.1 == NONE {
                    best = (s, g);
                }
            }
        }
        if best.1 != NONE {
            agg[i] = best.1 | JOINED;
        }
    }
    for g in agg.iter_mut() {
        if *g != NONE {
            *g &= !JOINED;
        }
    }
    // 3: what is left (its neighbours all joined in pass 2, or none) groups with its free
    // neighbours
    for i in 0..n {
        if agg[i] != NONE {
            continue;
        }
        let mut any = false;
        for (j, _) in neighbours(i) {
            if agg[j] == NONE {
                agg[j] = nc;
                any = true;
            }
        }
        if any {
            agg[i] = nc;
            nc += 1;
        }
    }
    nc as usize
}

/// P = (I − ω D⁻¹A) P̃ (see the module comment), rows sorted by column.
fn smoothed_prolongator(a: &Csr, lev: &mut Level, nc: usize, parts: &mut Vec<Part>) {
    // ρ(D⁻¹A) ≤ max over rows of Σ_j |a_ij / a_ii| (Gershgorin); a max does not depend on the
    // order it is taken in. That bound is set by a few rows and grows to twice ρ in a developed
    // flow (see the module comment), so ρ is estimated by power iterations, the bound kept as
    // a ceiling (the ratio of norms can overshoot ρ for a nonnormal matrix)
    let gershgorin = (0..a.n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| a.row(i).1.iter().map(|v| v.abs()).sum::<f64>() * lev.inv_diag[i].abs())
        .reduce(|| 0.0, f64::max);
    let rho = spectral_radius(a, &lev.inv_diag, &mut lev.res, &mut lev.old).min(gershgorin);
    let (inv_diag, agg) = (&lev.inv_diag, &lev.agg);
    let omega = if rho > 0.0 { 4.0 / 3.0 / rho } else { 0.0 };
    build_rows(a.n, nc, &mut lev.p, parts, |i, part, start| {
        let scale = omega * inv_diag[i];
        // row i of P̃ − ω D⁻¹ A P̃
        if agg[i] != NONE {
            part.add(start, agg[i], 1.0);
        }
        let (c, v) = a.row(i);
        for (&j, &v) in c.iter().zip(v) {
            let g = agg[j as usize];
            if g != NONE {
                part.add(start, g, -scale * v);
            }
        }
    });
}

/// An estimate of ρ(D⁻¹A): the last norm ratio of [`POWER_ITERATIONS`] power iterations from
/// a fixed pseudo-random vector, `x` and `y` their scratch. The products are row by row and the
/// norms serial sums, so the estimate does not depend on the threads.
fn spectral_radius(a: &Csr, inv_diag: &[f64], x: &mut Vec<f64>, y: &mut Vec<f64>) -> f64 {
    let n = a.n;
    x.clear();
    // not a smooth vector (D⁻¹A maps those to almost 0)
    x.extend((0..n).map(|i| {
        let h = (i as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        (h >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }));
    y.clear();
    y.resize(n, 0.0);
    let norm = |v: &[f64]| v.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut nx = norm(x);
    let mut rho = 0.0;
    for _ in 0..POWER_ITERATIONS {
        a.mul(x, y);
        y.iter_mut().zip(inv_diag).for_each(|(y, d)| *y *= d);
        let ny = norm(y);
        if ny == 0.0 || nx == 0.0 {
            break;
        }
        rho = ny / nx;
        let s = 1.0 / ny;
        for (xi, yi) in x.iter_mut().zip(y.iter()) {
            *xi = yi * s;
        }
        nx = 1.0;
    }
    rho
}

/// Sorts a row's entries by column (insertion sort: the rows are short).
fn sort_row(c: &mut [u32], v: &mut [f64]) {
    for k in 1..c.len() {
        let (ck, vk) = (c[k], v[k]);
        let mut q = k;
        while q > 0 && c[q - 1] > ck {
            c[q] = c[q - 1];
            v[q] = v[q - 1];
            q -= 1;
        }
        c[q] = ck;
        v[q] = vk;
    }
}

/// out = Pᵀ S, P with `nc` columns, S = diag(`scale`) (the identity without it).
fn transpose(p: &Csr, nc: usize, scale: Option<&[f64]>, out: &mut Csr) {
    out.n = nc;
    out.row_ptr.clear();
    out.row_ptr.resize(nc + 1, 0);
    for &j in &p.col {
        out.row_ptr[j as usize + 1] += 1;
    }
    for k in 0..nc {
        out.row_ptr[k + 1] += out.row_ptr[k];
    }
    let nnz = p.nnz();
    out.col.clear();
    out.col.resize(nnz, 0);
    out.val.clear();
    out.val.resize(nnz, 0.0);
    // filled by rows of P in order, so the columns of Pᵀ come out sorted; row_ptr[k] serves as
    // row k's cursor, then is shifted back
    for i in 0..p.n {
        let (c, v) = p.row(i);
        let s = scale.map_or(1.0, |s| s[i]);
        for (&j, &v) in c.iter().zip(v) {
            let q = &mut out.row_ptr[j as usize];
            out.col[*q] = i as u32;
            out.val[*q] = v * s;
            *q += 1;
        }
    }
    for k in (1..=nc).rev() {
        out.row_ptr[k] = out.row_ptr[k - 1];
    }
    out.row_ptr[0] = 0;
}

/// out = A B (Gustavson's row-by-row product), B with `ncols` columns; rows sorted.
fn multiply(a: &Csr, b: &Csr, ncols: usize, out: &mut Csr, parts: &mut Vec<Part>) {
    build_rows(a.n, ncols, out, parts, |i, part, start| {
        let (ca, va) = a.row(i);
        for (&k, &aik) in ca.iter().zip(va) {
            let (cb, vb) = b.row(k as usize);
            for (&j, &bkj) in cb.iter().zip(vb) {
                part.add(start, j, aik * bkj);
            }
        }
    });
}

/// Dense LU with partial pivoting of `a` into `lu` (row major).
fn factor_dense(a: &Csr, lu: &mut Vec<f64>, piv: &mut Vec<usize>) {
    let n = a.n;
    lu.clear();
    lu.resize(n * n, 0.0);
    for i in 0..n {
        let (c, v) = a.row(i);
        for (&j, &v) in c.iter().zip(v) {
            lu[i * n + j as usize] = v;
        }
    }
    piv.clear();
    piv.extend(0..n);
    for k in 0..n {
        let mut best = k;
        for i in k + 1..n {
            if lu[i * n + k].abs() > lu[best * n + k].abs() {
                best = i;
            }
        }
        if best != k {
            for j in 0..n {
                lu.swap(k * n + j, best * n + j);
            }
            piv.swap(k, best);
        }
        let d = lu[k * n + k];
        if d == 0.0 {
            lu[k * n + k] = 1e-300;
            continue;
        }
        for i in k + 1..n {
            let f = lu[i * n + k] / d;
            lu[i * n + k] = f;
            if f != 0.0 {
                let (top, bottom) = lu.split_at_mut(i * n);
                let rk = &top[k * n + k + 1..k * n + n];
                let ri = &mut bottom[k + 1..n];
                for (x, y) in ri.iter_mut().zip(rk) {
                    *x -= f * y;
                }
            }
        }
    }
}

/// Solves with the factor of [`factor_dense`]; `x` holds b on entry.
fn solve_dense(lu: &[f64], piv: &[usize], x: &mut [f64]) {
    let n = x.len();
    // apply the row permutation: row k of the factor is row piv[k] of A
    // (x is small: n ≤ DENSE_MAX; a stack buffer avoids an allocation)
    let mut buf = [0.0f64; DENSE_MAX];
    for k in 0..n {
        buf[k] = x[piv[k]];
    }
    for i in 0..n {
        let mut s = buf[i];
        for j in 0..i {
            s -= lu[i * n + j] * buf[j];
        }
        buf[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = buf[i];
        for j in i + 1..n {
            s -= lu[i * n + j] * buf[j];
        }
        buf[i] = s / lu[i * n + i];
    }
    x.copy_from_slice(&buf[..n]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{LinearSolverChoice, Preconditioner};
    use crate::solver::linear::{LinearSolver, SolveStats};

    /// A flume-like nonsymmetric matrix on an m × m grid: interior rows a 5-point Laplacian
    /// with a convection making it nonsymmetric (diagonal −4, 1.1 and 0.9 along x), the top row Robin-like
    /// (1.5 p − 0.5 p_below, as p + (Δx/2) ∂p/∂n = 0), the bottom and side rows Neumann-like
    /// differences with the next row inwards (p − p_in, diagonal +1): diagonals of both signs,
    /// as in the pressure matrix.
    fn flume_matrix(m: usize) -> Csr {
        let n = m * m;
        let mut a = Csr::default();
        a.clear(n);
        let mut row = Vec::new();
        for j in 0..m {
            for i in 0..m {
                let k = (j * m + i) as u32;
                let mu = m as u32;
                row.clear();
                if j == m - 1 {
                    row.extend([(k, 1.5), (k - mu, -0.5)]);
                } else if j == 0 {
                    row.extend([(k, 1.0), (k + mu, -1.0)]);
                } else if i == 0 {
                    row.extend([(k, 1.0), (k + 1, -1.0)]);
                } else if i == m - 1 {
                    row.extend([(k, 1.0), (k - 1, -1.0)]);
                } else {
                    row.extend([
                        (k, -4.0),
                        (k - 1, 1.1),
                        (k + 1, 0.9),
                        (k - mu, 1.0),
                        (k + mu, 1.0),
                    ]);
                }
                a.push_row(&mut row);
            }
        }
        a
    }

    /// Solves A x = A x_s by BiCGSTAB with `pc` on `threads` threads: x, the statistics and
    /// the largest error against x_s.
    fn solve(a: &Csr, pc: Preconditioner, threads: usize) -> (Vec<f64>, SolveStats, f64) {
        let xs: Vec<f64> = (0..a.n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; a.n];
        a.mul(&xs, &mut b);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut x = vec![0.0; a.n];
                let st = LinearSolver::new(LinearSolverChoice::Bicgstab {
                    preconditioner: pc,
                    tolerance: 1e-10,
                    max_iterations: 2000,
                })
                .solve(a, &b, &mut x)
                .unwrap();
                let err = x
                    .iter()
                    .zip(&xs)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                (x, st, err)
            })
    }

    /// With 4× and 16× the rows, AMG's iterations grow far less than ILU(0)'s (on this model,
    /// with block ILU(0) smoothing the finest level as the pressure solve has it, 6, 7, 12
    /// against ILU(0)'s 42, 68, 121; with the hierarchy's own Gauss–Seidel there, 7, 8, 14: not
    /// quite bounded, the convection making it nonsymmetric costs the cycle some; with
    /// Gershgorin's weight, before the power estimate, the symmetric Laplacian took 7, 8, 10
    /// and the flume's own matrices 4 to 7 from 5k to 144k rows); both reach the tolerance and
    /// the solution. The test's limit is twice the coarsest count.
    #[test]
    fn amg_iterations_stay_bounded_as_the_grid_is_refined() {
        let mut amg_its = Vec::new();
        let mut ilu_its = Vec::new();
        for m in [40, 80, 160] {
            let a = flume_matrix(m);
            let (_, st, err) = solve(&a, Preconditioner::Amg, 2);
            assert!(
                st.residual <= 1e-10 && err < 1e-6,
                "{m}: {st:?}, error {err}"
            );
            let (_, st_ilu, _) = solve(&a, Preconditioner::Ilu0, 2);
            let mut amg = Amg::default();
            amg.setup(&a);
            let h = amg.hierarchy(&a);
            eprintln!(
                "{m}²: AMG {} iterations, ILU(0) {}; levels {:?}",
                st.iterations, st_ilu.iterations, h.rows
            );
            // the coarsest level is small enough to factorise, and every level coarsens
            assert!(*h.rows.last().unwrap() <= DENSE_MAX, "{h:?}");
            assert!(h.rows.windows(2).all(|w| w[1] * 3 < w[0]), "{h:?}");
            amg_its.push(st.iterations);
            ilu_its.push(st_ilu.iterations);
        }
        assert!(
            amg_its[2] <= 2 * amg_its[0] && amg_its[2] * 5 < ilu_its[2],
            "AMG {amg_its:?}, ILU(0) {ilu_its:?}"
        );
        assert!(ilu_its[2] >= 2 * ilu_its[0], "ILU(0) {ilu_its:?}");
    }

    /// The hierarchy, the cycle and so BiCGSTAB's iterates are the same bits on one thread
    /// and on two (several smoothing chunks and product ranges on the finest level).
    #[test]
    fn amg_does_not_depend_on_the_threads() {
        let a = flume_matrix(120);
        assert!(chunk_rows(a.n) < a.n / 2);
        let (x1, st1, _) = solve(&a, Preconditioner::Amg, 1);
        let (x2, st2, _) = solve(&a, Preconditioner::Amg, 2);
        assert_eq!(st1.iterations, st2.iterations);
        assert_eq!(x1, x2, "one thread and two differ");
    }

    /// The dense coarse solve is exact, and a matrix small enough is solved in one
    /// application.
    #[test]
    fn small_matrix_is_solved_directly() {
        let a = flume_matrix(12);
        let mut amg = Amg::default();
        amg.setup(&a);
        assert_eq!(amg.hierarchy(&a).rows, vec![a.n]);
        let xs: Vec<f64> = (0..a.n).map(|i| 1.0 + (i as f64).cos()).collect();
        let mut b = vec![0.0; a.n];
        a.mul(&xs, &mut b);
        let mut x = vec![0.0; a.n];
        amg.apply(&a, &b, &mut x);
        for (x, xs) in x.iter().zip(&xs) {
            assert!((x - xs).abs() < 1e-12, "{x} {xs}");
        }
    }

    /// The hierarchy's buffers are reused: a second setup on a matrix of the same shape
    /// keeps every buffer's capacity.
    #[test]
    fn setup_reuses_its_buffers() {
        let a = flume_matrix(100);
        let mut amg = Amg::default();
        amg.setup(&a);
        let caps = |amg: &Amg| {
            amg.levels
                .iter()
                .map(|l| (l.p.col.capacity(), l.ap.col.capacity(), l.r.col.capacity()))
                .chain(
                    amg.mats
                        .iter()
                        .map(|m| (m.col.capacity(), m.val.capacity(), 0)),
                )
                .collect::<Vec<_>>()
        };
        let before = caps(&amg);
        let ptr = amg.levels[0].p.col.as_ptr();
        amg.setup(&a);
        assert_eq!(before, caps(&amg));
        assert_eq!(ptr, amg.levels[0].p.col.as_ptr());
    }
}
