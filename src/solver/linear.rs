//! Sparse linear solvers for the pressure equation, behind one interface.
//!
//! * [`Method::Bicgstab`]: BiCGSTAB (van der Vorst 1992, SIAM J. Sci. Stat. Comput. 13:631),
//!   right-preconditioned with Jacobi, ILU(0) (Saad 2003, *Iterative Methods for Sparse
//!   Linear Systems*, §10.3) or block ILU(0) (block Jacobi with ILU(0) blocks, Saad 2003
//!   §12.1: the default, its blocks factorised and applied in parallel) or a two-grid cycle
//!   of smoothed aggregation algebraic multigrid (Vaněk, Mandel & Brezina 1996, Computing
//!   56:179; [`super::amg`]) whose finest level is smoothed by block ILU(0), once before and
//!   once after the coarse correction, and whose coarse levels are one V-cycle of the
//!   hierarchy (ILU smoothing: Trottenberg, Oosterlee & Schüller 2001, *Multigrid*). Measured on
//!   the shipped 90° slope tank (20 474 particles, 9 s): the hierarchy's own Gauss–Seidel on
//!   the finest level needed 12.5 iterations a solve on average and up to 52 once the wave ran
//!   up the wall, with a solve 1.40× as long as block ILU(0)'s (24.0, up to 34); with ILU(0)
//!   smoothing 6.8 and up to 12, and the solve as long as block ILU(0)'s. Warm-started from
//!   the caller's initial guess. Convergence is judged on the true relative residual
//!   ‖b − Ax‖/‖b‖. The ILU(0) factors are computed in double precision and applied from a
//!   single-precision copy of their values (mixed-precision preconditioning, as surveyed by
//!   Higham & Mary 2022, Acta Numerica 31:347): the triangular solves stream 8 bytes per entry
//!   (value and column index) instead of 12, and the preconditioner, an approximation anyway,
//!   changes BiCGSTAB's iteration count by 1–2 % (the step bench, 20k–200k particles).
//! * [`Method::Lu`]: faer's sparse LU with fill-reducing ordering (direct).
//!
//! A solve that does not reach its tolerance is an error carrying the iteration count and
//! the residual reached, never a silent bad answer.

use super::amg::Amg;
use crate::case::{AppliedPreconditioner, LinearSolverChoice, Preconditioner};
use rayon::prelude::*;

/// A sparse matrix in compressed-row form, columns sorted within each row: square for the
/// pressure system, `n` rows of a rectangular one for AMG's transfer operators.
#[derive(Debug, Clone, Default)]
pub struct Csr {
    pub n: usize,
    pub row_ptr: Vec<usize>,
    pub col: Vec<u32>,
    pub val: Vec<f64>,
}

impl Csr {
    pub fn clear(&mut self, n: usize) {
        self.n = n;
        self.row_ptr.clear();
        self.row_ptr.push(0);
        self.col.clear();
        self.val.clear();
    }

    /// Appends a row from (column, value) pairs; duplicate columns are summed and columns
    /// sorted. `scratch` is reordered.
    pub fn push_row(&mut self, entries: &mut [(u32, f64)]) {
        entries.sort_unstable_by_key(|e| e.0);
        let mut last = u32::MAX;
        for &(c, v) in entries.iter() {
            if c == last {
                *self.val.last_mut().unwrap() += v;
            } else {
                self.col.push(c);
                self.val.push(v);
                last = c;
            }
        }
        self.row_ptr.push(self.col.len());
    }

    /// Appends rows already sorted by column without duplicates: `len[k]` entries of
    /// `entries` for each row k, in order.
    pub fn extend_rows(&mut self, entries: &[(u32, f64)], len: &[u32]) {
        self.col.extend(entries.iter().map(|e| e.0));
        self.val.extend(entries.iter().map(|e| e.1));
        let mut end = *self.row_ptr.last().unwrap();
        for &l in len {
            end += l as usize;
            self.row_ptr.push(end);
        }
        debug_assert_eq!(end, self.col.len());
    }

    pub fn nnz(&self) -> usize {
        self.col.len()
    }

    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col[r.clone()], &self.val[r])
    }

    /// y = A x, in parallel over rows (one entry of `y` per row) from [`SERIAL_BELOW`] rows.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        let row = |(i, yi): (usize, &mut f64)| {
            let (c, v) = self.row(i);
            *yi = c.iter().zip(v).map(|(&j, &a)| a * x[j as usize]).sum();
        };
        if self.n < SERIAL_BELOW {
            y.iter_mut().enumerate().for_each(row);
        } else {
            y.par_iter_mut().enumerate().with_min_len(512).for_each(row);
        }
    }

    pub fn diag(&self, i: usize) -> f64 {
        let (c, v) = self.row(i);
        c.binary_search(&(i as u32)).map(|k| v[k]).unwrap_or(0.0)
    }

    /// The components of A's pattern (i and j joined where a_ij ≠ 0 or a_ji ≠ 0) in which no
    /// row is an anchor, each as its rows in increasing order, ordered by their first row. A
    /// row is an anchor when its entries do not sum to zero (|Σ_j a_ij| > 1e-9 Σ_j |a_ij|), as
    /// a Dirichlet row's do not. On a component C without one, A·1_C = 0 (each row of C sums
    /// to zero over its columns, all in C; no row outside C has a column in C), so A is
    /// singular: the pressure equation's Rankine, wall and dummy rows all sum to zero, and a
    /// cluster of them alone holds no pressure level of its own. Union–find with path
    /// halving, O(nnz).
    pub fn unanchored_components(&self) -> Vec<Vec<usize>> {
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                let up = parent[parent[i as usize] as usize];
                parent[i as usize] = up;
                i = up;
            }
            i
        }
        let mut parent: Vec<u32> = (0..self.n as u32).collect();
        for i in 0..self.n {
            for &j in self.row(i).0 {
                let (a, b) = (root(&mut parent, i as u32), root(&mut parent, j));
                if a != b {
                    // the smaller index is the root, so a component's root is its first row
                    parent[a.max(b) as usize] = a.min(b);
                }
            }
        }
        let mut anchored = vec![false; self.n];
        for i in 0..self.n {
            let (_, v) = self.row(i);
            let sum: f64 = v.iter().sum();
            let size: f64 = v.iter().map(|a| a.abs()).sum();
            if sum.abs() > 1e-9 * size {
                anchored[root(&mut parent, i as u32) as usize] = true;
            }
        }
        let mut components: Vec<Vec<usize>> = Vec::new();
        let mut slot = vec![usize::MAX; self.n];
        for i in 0..self.n {
            let r = root(&mut parent, i as u32) as usize;
            if anchored[r] {
                continue;
            }
            if slot[r] == usize::MAX {
                slot[r] = components.len();
                components.push(Vec::new());
            }
            components[slot[r]].push(i);
        }
        components
    }
}

/// What a solve achieved.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct SolveStats {
    pub iterations: usize,
    /// Relative residual ‖b − Ax‖/‖b‖ of the returned solution.
    pub residual: f64,
}

#[derive(Debug, Clone, Copy, thiserror::Error)]
#[error(
    "{method} did not converge: relative residual {residual:.3e} after {iterations} iterations"
)]
pub struct SolveError {
    pub method: &'static str,
    pub iterations: usize,
    pub residual: f64,
}

/// The configured solver with its reusable workspace.
pub struct LinearSolver {
    choice: LinearSolverChoice,
    /// BiCGSTAB's vectors r, r̂₀, p, v, s, t, z.
    work: [Vec<f64>; 7],
    ilu: Csr,
    ilu_diag: Vec<usize>,
    /// The factor's values rounded to single precision, which the triangular solves read:
    /// factorised in double, applied with two thirds of the bytes per entry (a
    /// preconditioner need not be exact; BiCGSTAB's own vectors and the true-residual test
    /// stay in double).
    ilu_val32: Vec<f32>,
    /// For the row being factorised: position + 1 of each of its columns (0: not in the row).
    /// (one per block)
    ilu_slot: Vec<Vec<usize>>,
    inv_diag: Vec<f64>,
    /// Block ILU(0): each row's coordinate along the axis the blocks cut (set by
    /// [`Self::set_row_keys`]; rows in index order when it is not set).
    keys: Vec<f64>,
    /// Rows by key (a scratch for the partition).
    order: Vec<u32>,
    /// Block ILU(0): row of the factor → row of A, and its inverse. The factor's rows are A's
    /// grouped by block, in A's order within a block.
    perm: Vec<u32>,
    inv: Vec<u32>,
    /// The next free row of each block while `perm` is filled.
    next: Vec<usize>,
    /// Right-hand side and solution in the factor's row order.
    permuted: [Vec<f64>; 2],
    /// The multigrid hierarchy (rebuilt for each matrix, its buffers kept).
    amg: Amg,
    /// The residual and the correction of [`Self::amg_cycle`].
    amg_work: [Vec<f64>; 2],
}

/// Blocks of the block ILU(0) that smooths the finest level of [`Preconditioner::Amg`] (as
/// `solver.blocks` defaults to for block ILU(0): one per core here, and the same bits on any
/// number of threads).
const AMG_SMOOTHER_BLOCKS: usize = 2;

impl LinearSolver {
    pub fn new(choice: LinearSolverChoice) -> Self {
        Self {
            choice,
            work: Default::default(),
            ilu: Csr::default(),
            ilu_diag: Vec::new(),
            ilu_val32: Vec::new(),
            ilu_slot: Vec::new(),
            inv_diag: Vec::new(),
            keys: Vec::new(),
            order: Vec::new(),
            perm: Vec::new(),
            inv: Vec::new(),
            next: Vec::new(),
            permuted: [Vec::new(), Vec::new()],
            amg: Amg::default(),
            amg_work: [Vec::new(), Vec::new()],
        }
    }

    /// Whether the preconditioner is cut into blocks (and so wants [`Self::set_row_keys`]).
    pub fn is_blocked(&self) -> bool {
        matches!(
            self.choice,
            LinearSolverChoice::Bicgstab {
                preconditioner: Preconditioner::BlockIlu0 { .. }
                    | Preconditioner::Amg
                    | Preconditioner::Auto { .. },
                ..
            }
        )
    }

    /// The coordinate of each row's particle along which block ILU(0) cuts its blocks: the
    /// blocks are slabs of equal row counts, so that each couples to its neighbours only
    /// across a short interface. Without keys the blocks are ranges of row indices.
    pub fn set_row_keys(&mut self, keys: impl Iterator<Item = f64>) {
        self.keys.clear();
        self.keys.extend(keys);
    }

    pub fn name(&self) -> &'static str {
        match self.choice {
            LinearSolverChoice::Lu => "faer sparse LU",
            LinearSolverChoice::Bicgstab {
                preconditioner: Preconditioner::Jacobi,
                ..
            } => "BiCGSTAB + Jacobi",
            LinearSolverChoice::Bicgstab {
                preconditioner: Preconditioner::Ilu0,
                ..
            } => "BiCGSTAB + ILU(0)",
            LinearSolverChoice::Bicgstab {
                preconditioner: Preconditioner::BlockIlu0 { .. },
                ..
            } => "BiCGSTAB + block ILU(0)",
            LinearSolverChoice::Bicgstab {
                preconditioner: Preconditioner::Amg,
                ..
            } => "BiCGSTAB + AMG (smoothed aggregation)",
            LinearSolverChoice::Bicgstab {
                preconditioner: Preconditioner::Auto { .. },
                ..
            } => "BiCGSTAB + auto (block ILU(0) for small systems, AMG for large)",
        }
    }

    /// Solves A x = b; `x` holds the initial guess on entry.
    pub fn solve(&mut self, a: &Csr, b: &[f64], x: &mut [f64]) -> Result<SolveStats, SolveError> {
        match self.choice {
            LinearSolverChoice::Lu => lu_solve(a, b, x),
            LinearSolverChoice::Bicgstab {
                preconditioner,
                tolerance,
                max_iterations,
            } => {
                let preconditioner = preconditioner.for_rows(a.n);
                match preconditioner {
                    AppliedPreconditioner::Jacobi => self.setup_jacobi(a),
                    AppliedPreconditioner::Ilu0 => self.setup_ilu0(a, 1),
                    AppliedPreconditioner::BlockIlu0 { blocks } => self.setup_ilu0(a, blocks),
                    AppliedPreconditioner::Amg => {
                        self.amg.setup(a);
                        self.setup_ilu0(a, AMG_SMOOTHER_BLOCKS);
                    }
                }
                self.bicgstab(a, b, x, preconditioner, tolerance, max_iterations)
            }
        }
    }

    /// Direct solve, used as a fallback when the iterative method fails.
    pub fn solve_direct(a: &Csr, b: &[f64], x: &mut [f64]) -> Result<SolveStats, SolveError> {
        lu_solve(a, b, x)
    }

    fn setup_jacobi(&mut self, a: &Csr) {
        self.inv_diag.clear();
        self.inv_diag.extend((0..a.n).map(|i| {
            let d = a.diag(i);
            if d != 0.0 { 1.0 / d } else { 1.0 }
        }));
    }

    /// ILU(0): incomplete LU on the pattern of A (Saad 2003, Algorithm 10.4), of the whole
    /// matrix (`blocks` = 1) or of `blocks` diagonal blocks, the entries between blocks
    /// dropped (block Jacobi with ILU(0) blocks, Saad 2003 §12.1): the blocks factorise and
    /// solve in parallel. A block is a slab of equal row count along the row keys, so it
    /// couples to the next only across a short interface (blocks of row indices would cut the
    /// tank along its length: the lattice is numbered row by row). The block count, not the
    /// thread count, fixes the preconditioner, so results do not depend on the threads.
    fn setup_ilu0(&mut self, a: &Csr, blocks: usize) {
        let n = a.n;
        let chunk = block_rows(n, blocks);
        // copied column by column into the kept buffers (a derived clone_from would allocate)
        let m = &mut self.ilu;
        m.n = n;
        if blocks == 1 {
            m.row_ptr.clone_from(&a.row_ptr);
            m.col.clone_from(&a.col);
            m.val.clone_from(&a.val);
        } else {
            // block of each row: its rank along the keys (ties by index), or its index
            let (order, perm, inv, next) = (
                &mut self.order,
                &mut self.perm,
                &mut self.inv,
                &mut self.next,
            );
            order.clear();
            order.extend(0..n as u32);
            if self.keys.len() == n {
                let keys = &self.keys;
                order.par_sort_unstable_by(|&i, &j| {
                    keys[i as usize]
                        .total_cmp(&keys[j as usize])
                        .then(i.cmp(&j))
                });
            }
            // inv first holds each row's block, then its row in the factor
            inv.clear();
            inv.resize(n, 0);
            for (rank, &i) in order.iter().enumerate() {
                inv[i as usize] = (rank / chunk) as u32;
            }
            next.clear();
            next.extend((0..blocks).map(|b| b * chunk));
            perm.clear();
            perm.resize(n, 0);
            for (i, slot) in inv.iter_mut().enumerate() {
                let b = *slot as usize;
                perm[next[b]] = i as u32;
                *slot = next[b] as u32;
                next[b] += 1;
            }
            // the entries of each row that lie in its own block, renumbered; within a block
            // the renumbering keeps A's order, so the columns stay sorted
            m.clear(n);
            for (r, &i) in perm.iter().enumerate() {
                let b = r / chunk;
                let (c, v) = a.row(i as usize);
                for (&j, &v) in c.iter().zip(v) {
                    let rj = inv[j as usize];
                    if rj as usize / chunk == b {
                        m.col.push(rj);
                        m.val.push(v);
                    }
                }
                m.row_ptr.push(m.col.len());
            }
        }
        self.ilu_diag.clear();
        self.ilu_diag.extend((0..n).map(|i| {
            let (c, _) = m.row(i);
            m.row_ptr[i]
                + c.binary_search(&(i as u32))
                    .expect("ILU(0) needs a stored diagonal")
        }));
        self.ilu_slot.resize_with(blocks, Vec::new);
        let layout = Blocks {
            row_ptr: &m.row_ptr,
            col: &m.col,
            diag: &self.ilu_diag,
            chunk,
            n,
        };
        layout.factor(0, blocks, &mut m.val, &mut self.ilu_slot);
        self.ilu_val32.clear();
        self.ilu_val32.extend(m.val.iter().map(|&v| v as f32));
    }

    /// z = M⁻¹ r.
    fn precondition(&mut self, kind: AppliedPreconditioner, a: &Csr, rhs: &[f64], z: &mut [f64]) {
        match kind {
            AppliedPreconditioner::Jacobi => {
                z.par_iter_mut()
                    .zip(rhs.par_iter())
                    .zip(self.inv_diag.par_iter())
                    .with_min_len(VECTOR_TASK)
                    .for_each(|((z, r), d)| *z = r * d);
            }
            AppliedPreconditioner::Ilu0 => self.ilu_solve(1, rhs, z),
            AppliedPreconditioner::BlockIlu0 { blocks } => self.ilu_solve(blocks, rhs, z),
            AppliedPreconditioner::Amg => self.amg_cycle(a, rhs, z),
        }
    }

    /// z = M⁻¹ r for [`AppliedPreconditioner::Amg`]: the multigrid's coarse levels around block
    /// ILU(0) as the finest level's smoother (see the module comment), from z = 0:
    /// z = S r; z += P V(R (r − A z)); z += S (r − A z), S the factor's triangular solves.
    fn amg_cycle(&mut self, a: &Csr, rhs: &[f64], z: &mut [f64]) {
        let [mut res, mut dz] = std::mem::take(&mut self.amg_work);
        res.resize(a.n, 0.0);
        dz.resize(a.n, 0.0);
        let residual = |res: &mut Vec<f64>, z: &[f64]| {
            a.mul(z, res);
            res.par_iter_mut()
                .zip(rhs.par_iter())
                .with_min_len(VECTOR_TASK)
                .for_each(|(r, b)| *r = b - *r);
        };
        let add = |z: &mut [f64], dz: &[f64]| {
            z.par_iter_mut()
                .zip(dz.par_iter())
                .with_min_len(VECTOR_TASK)
                .for_each(|(z, d)| *z += d);
        };
        self.ilu_solve(AMG_SMOOTHER_BLOCKS, rhs, z);
        residual(&mut res, z);
        self.amg.coarse_correction(a, &res, &mut dz);
        add(z, &dz);
        residual(&mut res, z);
        self.ilu_solve(AMG_SMOOTHER_BLOCKS, &res, &mut dz);
        add(z, &dz);
        self.amg_work = [res, dz];
    }

    /// z = (LU)⁻¹ r with the factor of [`Self::setup_ilu0`], block by block (in parallel from
    /// [`SERIAL_BELOW`] rows).
    fn ilu_solve(&mut self, blocks: usize, rhs: &[f64], z: &mut [f64]) {
        if blocks == 1 {
            self.ilu_solve_blocks(1, rhs, z);
            return;
        }
        let [mut pr, mut pz] = std::mem::take(&mut self.permuted);
        pr.clear();
        pr.extend(self.perm.iter().map(|&i| rhs[i as usize]));
        pz.resize(rhs.len(), 0.0);
        self.ilu_solve_blocks(blocks, &pr, &mut pz);
        let inv = &self.inv;
        z.par_iter_mut()
            .zip(inv.par_iter())
            .with_min_len(VECTOR_TASK)
            .for_each(|(z, &r)| *z = pz[r as usize]);
        self.permuted = [pr, pz];
    }

    /// The triangular solves on the factor's own row order, with the factor's values in
    /// single precision ([`Self::ilu_val32`]) and the sums in double.
    fn ilu_solve_blocks(&self, blocks: usize, rhs: &[f64], z: &mut [f64]) {
        let m = &self.ilu;
        let val = &self.ilu_val32;
        let chunk = block_rows(m.n, blocks);
        let solve = |(b, z): (usize, &mut [f64])| {
            let lo = b * chunk;
            let rhs = &rhs[lo..lo + z.len()];
            // forward: L y = r (unit lower); each row's terms in column order, as slices
            for (k, &r) in rhs.iter().enumerate() {
                let i = lo + k;
                let span = m.row_ptr[i]..self.ilu_diag[i];
                let mut s = r;
                for (&c, &v) in m.col[span.clone()].iter().zip(&val[span]) {
                    s -= f64::from(v) * z[c as usize - lo];
                }
                z[k] = s;
            }
            // backward: U z = y
            for k in (0..z.len()).rev() {
                let i = lo + k;
                let d = self.ilu_diag[i];
                let span = d + 1..m.row_ptr[i + 1];
                let mut s = z[k];
                for (&c, &v) in m.col[span.clone()].iter().zip(&val[span]) {
                    s -= f64::from(v) * z[c as usize - lo];
                }
                z[k] = s / f64::from(val[d]);
            }
        };
        if blocks == 1 {
            solve((0, z));
        } else if m.n >= SERIAL_BELOW {
            z.par_chunks_mut(chunk).enumerate().for_each(solve);
        } else {
            z.chunks_mut(chunk).enumerate().for_each(solve);
        }
    }

    fn bicgstab(
        &mut self,
        a: &Csr,
        b: &[f64],
        x: &mut [f64],
        pc: AppliedPreconditioner,
        tol: f64,
        max_it: usize,
    ) -> Result<SolveStats, SolveError> {
        let n = a.n;
        for w in &mut self.work {
            w.clear();
            w.resize(n, 0.0);
        }
        let mut work = std::mem::take(&mut self.work);
        let result = (|| {
            let [r, r0, p, v, s, t, z] = &mut work;
            let bnorm = norm(b);
            if bnorm == 0.0 {
                x.iter_mut().for_each(|v| *v = 0.0);
                return Ok(SolveStats {
                    iterations: 0,
                    residual: 0.0,
                });
            }
            a.mul(x, r);
            r.par_iter_mut()
                .zip(b.par_iter())
                .with_min_len(VECTOR_TASK)
                .for_each(|(r, b)| *r = b - *r);
            let mut res = norm(r) / bnorm;
            if res <= tol {
                return Ok(SolveStats {
                    iterations: 0,
                    residual: res,
                });
            }
            r0.copy_from_slice(r);
            let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
            let mut restarts = 0;
            for it in 1..=max_it {
                let rho_new = dot(r0, r);
                if rho_new == 0.0 || !rho_new.is_finite() {
                    return Err(SolveError {
                        method: "BiCGSTAB",
                        iterations: it,
                        residual: res,
                    });
                }
                let beta = (rho_new / rho) * (alpha / omega);
                rho = rho_new;
                p.par_iter_mut()
                    .zip(r.par_iter())
                    .zip(v.par_iter())
                    .with_min_len(VECTOR_TASK)
                    .for_each(|((p, r), v)| *p = r + beta * (*p - omega * v));
                self.precondition(pc, a, p, z);
                a.mul(z, v);
                alpha = rho / dot(r0, v);
                // x += alpha z (z = M⁻¹p), s = r − alpha v
                x.par_iter_mut()
                    .zip(z.par_iter())
                    .with_min_len(VECTOR_TASK)
                    .for_each(|(x, z)| *x += alpha * z);
                s.par_iter_mut()
                    .zip(r.par_iter())
                    .zip(v.par_iter())
                    .with_min_len(VECTOR_TASK)
                    .for_each(|((s, r), v)| *s = r - alpha * v);
                res = norm(s) / bnorm;
                // the half step may already have converged; else the stabilising half
                let mut converged = res <= tol;
                if !converged {
                    self.precondition(pc, a, s, z);
                    a.mul(z, t);
                    let tt = dot(t, t);
                    omega = if tt > 0.0 { dot(t, s) / tt } else { 0.0 };
                    x.par_iter_mut()
                        .zip(z.par_iter())
                        .with_min_len(VECTOR_TASK)
                        .for_each(|(x, z)| *x += omega * z);
                    r.par_iter_mut()
                        .zip(s.par_iter())
                        .zip(t.par_iter())
                        .with_min_len(VECTOR_TASK)
                        .for_each(|((r, s), t)| *r = s - omega * t);
                    res = norm(r) / bnorm;
                    if !res.is_finite() || omega == 0.0 {
                        return Err(SolveError {
                            method: "BiCGSTAB",
                            iterations: it,
                            residual: res,
                        });
                    }
                    converged = res <= tol;
                }
                if converged {
                    match verified(a, b, x, t, r, tol, &mut restarts) {
                        Verdict::Converged(true_res) => {
                            return Ok(SolveStats {
                                iterations: it,
                                residual: true_res,
                            });
                        }
                        Verdict::Restart(true_res) => {
                            res = true_res;
                            r0.copy_from_slice(r);
                            (rho, alpha, omega) = (1.0, 1.0, 1.0);
                            p.fill(0.0);
                            v.fill(0.0);
                        }
                        Verdict::Stalled(true_res) => {
                            return Err(SolveError {
                                method: "BiCGSTAB",
                                iterations: it,
                                residual: true_res,
                            });
                        }
                    }
                }
            }
            Err(SolveError {
                method: "BiCGSTAB",
                iterations: max_it,
                residual: res,
            })
        })();
        self.work = work;
        result
    }
}

/// The factor's pattern, cut into blocks of `chunk` rows.
struct Blocks<'a> {
    row_ptr: &'a [usize],
    col: &'a [u32],
    diag: &'a [usize],
    chunk: usize,
    n: usize,
}

impl Blocks<'_> {
    fn start(&self, b: usize) -> usize {
        (b * self.chunk).min(self.n)
    }

    /// Factorises blocks `b0..b1`, whose values `val` are (from `row_ptr[start(b0)]`), halving
    /// the range into parallel tasks (`rayon::join`, which does not allocate), one slot
    /// scratch per block.
    fn factor(&self, b0: usize, b1: usize, val: &mut [f64], slots: &mut [Vec<usize>]) {
        if b1 - b0 == 1 {
            let (lo, hi) = (self.start(b0), self.start(b1));
            factor_rows(
                self.row_ptr,
                self.col,
                self.diag,
                lo,
                hi,
                val,
                &mut slots[0],
            );
            return;
        }
        let mid = (b0 + b1) / 2;
        let split = self.row_ptr[self.start(mid)] - self.row_ptr[self.start(b0)];
        let (va, vb) = val.split_at_mut(split);
        let (sa, sb) = slots.split_at_mut(mid - b0);
        if self.n >= SERIAL_BELOW {
            rayon::join(
                || self.factor(b0, mid, va, sa),
                || self.factor(mid, b1, vb, sb),
            );
        } else {
            self.factor(b0, mid, va, sa);
            self.factor(mid, b1, vb, sb);
        }
    }
}

/// Rows per block when `n` rows are cut into `blocks` ranges (the last may be shorter).
fn block_rows(n: usize, blocks: usize) -> usize {
    n.div_ceil(blocks).max(1)
}

/// Factorises rows `lo..hi` in place, looking only at columns in `lo..hi` (the rows' whole
/// pattern when there is one block). `val` holds the values of these rows, from
/// `row_ptr[lo]`. Row i's columns are scattered into `slot` (position + 1; the pointer array
/// `iw` of Saad's ILU0 routine, 2003, §10.3) so that each update row_i[j] -= l_ik row_k[j]
/// finds j in row i by one look-up instead of a merge of the two sorted rows: the same
/// updates in the same order (k ascending, then j), so the same bits, without the merge's
/// unpredictable branches.
fn factor_rows(
    row_ptr: &[usize],
    col: &[u32],
    diag: &[usize],
    lo: usize,
    hi: usize,
    val: &mut [f64],
    slot: &mut Vec<usize>,
) {
    let base = row_ptr[lo];
    slot.clear();
    slot.resize(hi - lo, 0);
    for i in lo..hi {
        let (start, end) = (row_ptr[i], row_ptr[i + 1]);
        for p in start..end {
            slot[col[p] as usize - lo] = p - base + 1;
        }
        for kk in start..end {
            let k = col[kk] as usize;
            if k >= i {
                break;
            }
            let dk = val[diag[k] - base];
            if dk == 0.0 {
                continue;
            }
            let lik = val[kk - base] / dk;
            val[kk - base] = lik;
            // row_i[j] -= lik * row_k[j] for j > k in both patterns
            for q in diag[k] + 1..row_ptr[k + 1] {
                let p = slot[col[q] as usize - lo];
                if p != 0 {
                    val[p - 1] -= lik * val[q - base];
                }
            }
        }
        for p in start..end {
            slot[col[p] as usize - lo] = 0;
        }
        if val[diag[i] - base] == 0.0 {
            val[diag[i] - base] = 1e-30;
        }
    }
}

/// What the true residual says when BiCGSTAB's recursive residual has met the tolerance.
enum Verdict {
    /// ‖b − Ax‖/‖b‖ ≤ tol: done.
    Converged(f64),
    /// The recursive residual has drifted from the true one (as it does on a singular or
    /// nearly singular system): start again from the true residual, now in `r`.
    Restart(f64),
    /// Drifted again after [`MAX_RESTARTS`] restarts: the system cannot be solved to tol.
    Stalled(f64),
}

/// Restarts from the true residual that one solve may make before it gives up.
const MAX_RESTARTS: usize = 2;

/// Checks the true residual of `x` once the recursive one has met `tol`. The recursively
/// updated residual may drift from b − Ax (Sleijpen & van der Vorst 1996, "Reliable updated
/// residuals in hybrid Bi-CG methods"); accepting it returned, on a singular system (the
/// closed box of `ppe::tests`), a pressure field whose true residual was 3.3e-2. A drifted
/// solve restarts from the true residual (residual replacement), left in `r`; `tmp` is
/// scratch.
fn verified(
    a: &Csr,
    b: &[f64],
    x: &[f64],
    tmp: &mut [f64],
    r: &mut [f64],
    tol: f64,
    restarts: &mut usize,
) -> Verdict {
    let true_res = true_residual(a, b, x, tmp);
    if true_res <= tol {
        return Verdict::Converged(true_res);
    }
    if *restarts == MAX_RESTARTS || !true_res.is_finite() {
        return Verdict::Stalled(true_res);
    }
    *restarts += 1;
    // true_residual leaves A x in tmp
    for ((r, b), ax) in r.iter_mut().zip(b).zip(tmp.iter()) {
        *r = b - ax;
    }
    Verdict::Restart(true_res)
}

fn true_residual(a: &Csr, b: &[f64], x: &[f64], tmp: &mut [f64]) -> f64 {
    a.mul(x, tmp);
    let num = deterministic_sum(b.len(), |lo, hi| {
        tmp[lo..hi]
            .iter()
            .zip(&b[lo..hi])
            .map(|(ax, b)| (b - ax) * (b - ax))
            .sum()
    })
    .sqrt();
    num / norm(b)
}

/// The fewest elements of a vector operation (axpy, copy, scaling) given to one task. Such
/// an operation costs about a nanosecond an element and a task about as much as a few
/// thousand, so shorter vectors are done in place: at 1 570 unknowns (the a/20 dam break)
/// the two-thread solve was slower than the one-thread one. Elementwise, so the result
/// does not depend on it.
const VECTOR_TASK: usize = 4096;

/// Systems with fewer rows than this are solved on the calling thread alone: their
/// matrix–vector products and block ILU(0) sweeps (20–60 µs each at 1 500–4 000 rows) were
/// slower split across two threads than done in place, the other thread's wake-up and the
/// hand-over costing more than the half they saved (measured on the dam breaks, 2 threads:
/// the solve 1.3–1.6× faster in place at 1 570–3 890 rows; at 6 290 rows, the 90° slope
/// at d/10, the split is 10 % faster and kept). The same blocks in the same order, so the
/// result is the same to the bit either way.
const SERIAL_BELOW: usize = 5000;

/// A parallel sum whose result does not depend on the thread count or the scheduling: the
/// range is cut into at most `PARTS` fixed blocks, each summed serially, and the partial
/// sums are added in order. Runs are reproducible bit for bit (checkpoint/resume relies on it).
fn deterministic_sum(n: usize, block: impl Fn(usize, usize) -> f64 + Sync) -> f64 {
    const PARTS: usize = 64;
    let chunk = n.div_ceil(PARTS).max(4096);
    let mut partial = [0.0f64; PARTS];
    // only the blocks that hold elements become tasks: a short vector is summed in place
    partial[..n.div_ceil(chunk)]
        .par_iter_mut()
        .enumerate()
        .for_each(|(k, p)| {
            let lo = k * chunk;
            *p = block(lo, (lo + chunk).min(n));
        });
    partial.iter().sum()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    deterministic_sum(a.len(), |lo, hi| {
        a[lo..hi].iter().zip(&b[lo..hi]).map(|(x, y)| x * y).sum()
    })
}

fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

fn lu_solve(a: &Csr, b: &[f64], x: &mut [f64]) -> Result<SolveStats, SolveError> {
    use faer::prelude::*;
    use faer::sparse::{SparseColMat, Triplet};
    let fail = |residual| SolveError {
        method: "faer sparse LU",
        iterations: 1,
        residual,
    };
    let mut trip = Vec::with_capacity(a.nnz());
    for i in 0..a.n {
        let (c, v) = a.row(i);
        trip.extend(
            c.iter()
                .zip(v)
                .map(|(&j, &v)| Triplet::new(i, j as usize, v)),
        );
    }
    let m = SparseColMat::<usize, f64>::try_new_from_triplets(a.n, a.n, &trip)
        .map_err(|_| fail(f64::NAN))?;
    let lu = m.sp_lu().map_err(|_| fail(f64::NAN))?;
    let rhs = Mat::<f64>::from_fn(a.n, 1, |i, _| b[i]);
    let sol = lu.solve(&rhs);
    for (i, xi) in x.iter_mut().enumerate() {
        *xi = sol[(i, 0)];
    }
    let mut tmp = vec![0.0; a.n];
    let bn = norm(b);
    let residual = if bn > 0.0 {
        true_residual(a, b, x, &mut tmp)
    } else {
        0.0
    };
    if !residual.is_finite() || residual > 1e-6 {
        return Err(fail(residual));
    }
    Ok(SolveStats {
        iterations: 1,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three blocks: a 1D Laplacian chain held by a Dirichlet row at its start; a cycle of
    /// differences p_k − p_{k+1}, whose rows all sum to zero (a constant solves it); and a
    /// lone row of weight zero. The last two are unanchored; the first is not.
    #[test]
    fn unanchored_components_are_those_without_a_row_that_does_not_sum_to_zero() {
        let mut a = Csr::default();
        a.clear(9);
        // rows 0..4: p0 = 0, then −p_{k−1} + 2p_k − p_{k+1} = 0, the last one-sided
        a.push_row(&mut [(0, 1.0)]);
        a.push_row(&mut [(0, -1.0), (1, 2.0), (2, -1.0)]);
        a.push_row(&mut [(1, -1.0), (2, 2.0), (3, -1.0)]);
        a.push_row(&mut [(2, -1.0), (3, 1.0)]);
        // rows 4..8: p_k − p_{k+1} = b_k, the last p_7 − p_4
        a.push_row(&mut [(4, 1.0), (5, -1.0)]);
        a.push_row(&mut [(5, 1.0), (6, -1.0)]);
        a.push_row(&mut [(6, 1.0), (7, -1.0)]);
        a.push_row(&mut [(7, 1.0), (4, -1.0)]);
        // row 8: 0 · p_8 (a row that sums to zero by being empty of weight)
        a.push_row(&mut [(8, 0.0)]);
        assert_eq!(a.unanchored_components(), vec![vec![4, 5, 6, 7], vec![8]]);
        // anchoring one row of the cycle (p_5 fixed) leaves only the lone row
        let mut b = Csr::default();
        b.clear(9);
        for i in 0..9 {
            let (c, v) = a.row(i);
            let mut row: Vec<(u32, f64)> = if i == 5 {
                vec![(5, 1.0)]
            } else {
                c.iter().copied().zip(v.iter().copied()).collect()
            };
            b.push_row(&mut row);
        }
        assert_eq!(b.unanchored_components(), vec![vec![8]]);
    }

    /// A nonsymmetric, diagonally dominant 2D convection–diffusion matrix.
    fn test_matrix(m: usize) -> Csr {
        let n = m * m;
        let mut a = Csr::default();
        a.clear(n);
        let mut row = Vec::new();
        for j in 0..m {
            for i in 0..m {
                let k = (j * m + i) as u32;
                row.clear();
                row.push((k, -4.0));
                if i > 0 {
                    row.push((k - 1, 1.3));
                }
                if i + 1 < m {
                    row.push((k + 1, 0.7));
                }
                if j > 0 {
                    row.push((k - m as u32, 1.0));
                }
                if j + 1 < m {
                    row.push((k + m as u32, 1.0));
                }
                a.push_row(&mut row);
            }
        }
        a
    }

    #[test]
    fn all_methods_agree() {
        let a = test_matrix(30);
        let xs: Vec<f64> = (0..a.n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; a.n];
        a.mul(&xs, &mut b);
        for pc in [Preconditioner::Jacobi, Preconditioner::Ilu0] {
            let mut s = LinearSolver::new(LinearSolverChoice::Bicgstab {
                preconditioner: pc,
                tolerance: 1e-10,
                max_iterations: 2000,
            });
            let mut x = vec![0.0; a.n];
            let st = s.solve(&a, &b, &mut x).unwrap();
            assert!(st.residual <= 1e-10, "{pc:?} {st:?}");
            let err = x
                .iter()
                .zip(&xs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-7, "{pc:?}: max error {err}");
        }
        let mut x = vec![0.0; a.n];
        let st = LinearSolver::new(LinearSolverChoice::Lu)
            .solve(&a, &b, &mut x)
            .unwrap();
        assert!(st.residual < 1e-12);
        // ILU(0) needs far fewer iterations than Jacobi on the same system
        let it = |pc| {
            let mut x = vec![0.0; a.n];
            LinearSolver::new(LinearSolverChoice::Bicgstab {
                preconditioner: pc,
                tolerance: 1e-10,
                max_iterations: 2000,
            })
            .solve(&a, &b, &mut x)
            .unwrap()
            .iterations
        };
        assert!(it(Preconditioner::Ilu0) < it(Preconditioner::Jacobi));
    }

    /// Block ILU(0) converges, needs at least the whole ILU(0)'s iterations but fewer than
    /// Jacobi's, and gives the same bits on one thread and on two (the blocks, not the
    /// threads, define it).
    #[test]
    fn block_ilu0_converges_and_does_not_depend_on_the_threads() {
        let a = test_matrix(40);
        let xs: Vec<f64> = (0..a.n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut b = vec![0.0; a.n];
        a.mul(&xs, &mut b);
        let solve = |pc, threads| {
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
                    .solve(&a, &b, &mut x)
                    .unwrap();
                    (x, st)
                })
        };
        let (whole, st_whole) = solve(Preconditioner::Ilu0, 1);
        let (jacobi, st_jacobi) = solve(Preconditioner::Jacobi, 1);
        assert!(jacobi.iter().all(|v| v.is_finite()));
        // 1600 rows in 7 blocks leaves a shorter last block
        for blocks in [2, 3, 7] {
            let pc = Preconditioner::BlockIlu0 { blocks };
            let (x1, st1) = solve(pc, 1);
            let (x2, st2) = solve(pc, 2);
            assert_eq!(x1, x2, "{blocks} blocks: one thread and two differ");
            assert_eq!(st1.iterations, st2.iterations);
            assert!(st1.residual <= 1e-10, "{blocks} blocks: {st1:?}");
            let err = x1
                .iter()
                .zip(&xs)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-7, "{blocks} blocks: max error {err}");
            assert!(
                st1.iterations >= st_whole.iterations && st1.iterations < st_jacobi.iterations,
                "{blocks} blocks: {} iterations; ILU(0) {}, Jacobi {}",
                st1.iterations,
                st_whole.iterations,
                st_jacobi.iterations
            );
        }
        // auto is block ILU(0) below its row count and AMG from it, the same bits as each
        let amg = solve(Preconditioner::Amg, 2);
        let block = solve(Preconditioner::BlockIlu0 { blocks: 3 }, 2);
        assert_ne!(amg.0, block.0);
        for (amg_from, want) in [(a.n, &amg), (a.n + 1, &block)] {
            let (x, st) = solve(
                Preconditioner::Auto {
                    amg_from,
                    blocks: 3,
                },
                2,
            );
            assert_eq!(&x, &want.0, "auto from {amg_from} rows, {} rows", a.n);
            assert_eq!(st.iterations, want.1.iterations);
        }
        // the factor drops exactly the entries outside the diagonal blocks
        let mut blocked = LinearSolver::new(LinearSolverChoice::Lu);
        blocked.setup_ilu0(&a, 3);
        let chunk = block_rows(a.n, 3);
        let inside = (0..a.n)
            .map(|i| {
                a.row(i)
                    .0
                    .iter()
                    .filter(|&&j| j as usize / chunk == i / chunk)
                    .count()
            })
            .sum::<usize>();
        assert!(inside < a.nnz());
        assert_eq!(blocked.ilu.nnz(), inside);
        // and the whole ILU(0) too gives the same bits on one thread and on two
        assert_eq!(whole, solve(Preconditioner::Ilu0, 2).0);
    }

    #[test]
    fn failure_is_an_error_with_the_residual() {
        let a = test_matrix(30);
        let b = vec![1.0; a.n];
        let mut x = vec![0.0; a.n];
        let e = LinearSolver::new(LinearSolverChoice::Bicgstab {
            preconditioner: Preconditioner::Jacobi,
            tolerance: 1e-14,
            max_iterations: 2,
        })
        .solve(&a, &b, &mut x)
        .unwrap_err();
        assert_eq!(e.iterations, 2);
        assert!(e.residual > 1e-14 && e.residual.is_finite());
    }
}
