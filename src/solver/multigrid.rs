//! Geometric multigrid hierarchy and symmetric V-cycle for the masked 5-point operator.
//!
//! The V-cycle is the preconditioner of the conjugate gradient driver in `poisson.rs`,
//! so everything here is built to be a symmetric positive definite operator.
//!
//! Based on:
//! - W. L. Briggs, V. E. Henson, S. F. McCormick, *A Multigrid Tutorial*, 2nd ed., SIAM, 2000
//!   (V-cycle, red-black Gauss–Seidel, cell-centred transfers).
//! - U. Trottenberg, C. W. Oosterlee, A. Schüller, *Multigrid*, Academic Press, 2001
//!   (red-black smoothing, symmetric multigrid as a CG preconditioner).
//! - D. Braess, "Towards algebraic multigrid for elliptic problems of second order",
//!   *Computing* 55 (1995) 379–393 (piecewise-constant aggregation and the factor-two
//!   scaling of its Galerkin coarse operator).
//! - P. Wesseling, "Cell-centered multigrid for interface problems",
//!   *J. Comput. Phys.* 79 (1988) 85–91, and M. Mohr, R. Wienands, "Cell-centred
//!   multigrid revisited", *Comput. Visual. Sci.* 7 (2004) 129–140 (transfer orders on
//!   cell-centred grids).
//! - A. McAdams, E. Sifakis, J. Teran, "A parallel multigrid Poisson solver for fluids
//!   simulation on large grids", *SCA* 2010 (extra smoothing in a band along irregular
//!   boundaries).
//! - O. Tatebe, "The multigrid preconditioned conjugate gradient method",
//!   Copper Mountain Conference on Multigrid Methods, 1993.
//!
//! Every level is a padded grid: a ring of cells that are never unknowns surrounds the
//! stored interior, and the interior has an even size, so stencils and transfers never
//! test the grid border.
//! Each coarse level stores a variable-coefficient 5-point operator in `f32`: a diagonal
//! and the weights of the edges to the right (`east`) and lower (`south`) neighbours.
//! The finest level has unit edge weights and stores only its diagonal: because the
//! solution is kept at zero outside the mask, every neighbour can be weighted by 1.
//! A cell is an unknown exactly when its inverse diagonal is non-zero.
//!
//! Coarse operators: 2×2 blocks are aggregated, and a coarse cell is an unknown when any
//! of its children is. The Laplacian part of the operator is half the Galerkin product
//! with piecewise-constant prolongation (edge weight: half the sum of the fine edges
//! crossing between the blocks). Its Dirichlet part (the diagonal in excess of the edge
//! weights) is in addition scaled by `(1 + 2^(1−l)) / (1 + 2^(−l))` on level `l`, which
//! keeps the boundary where the finest operator puts it (one finest cell outside the
//! mask) instead of letting it drift outwards by half a coarse cell per level; without it
//! the V-cycle diverges on a square from six levels on. The screening term is a mass term
//! and is summed over the children (its exact Galerkin product).

use rayon::prelude::*;

/// Unknown count at or below which a level is solved exactly by dense Cholesky.
const COARSEST_MAX_UNKNOWNS: usize = 256;

/// Cell count of a level below which its sweeps run on the calling thread only.
const PARALLEL_MIN_CELLS: usize = 1 << 15;

/// Cells that one rayon task should at least handle in a row-parallel sweep.
const TASK_MIN_CELLS: usize = 1 << 13;

/// Distance in cells (Chebyshev) from a non-unknown within which an unknown belongs to
/// the boundary band that gets extra smoothing.
///
/// The aggregated coarse operators are least accurate next to the mask's boundary, so the
/// error the V-cycle leaves is concentrated there. A band of 4 cells smoothed 4 times (against
/// 2 and 2) takes conjugate gradients from 8 to 7 iterations on the 1024² ellipse benchmark,
/// from 9 to 8 at 2048², and from 11 to 9 on the bunny relief; the band is a thin strip, so
/// its sweeps cost a few per cent of a cycle.
const BAND_WIDTH: usize = 4;

/// Extra red-black sweeps on the boundary band after the pre-smoothing (and, mirrored,
/// before the post-smoothing).
const BAND_SWEEPS: usize = 4;

/// Factor applied to the summed screening (mass) term of the children of a coarse cell.
const MASS_SCALE: f32 = 1.0;

/// Columns processed per block in the vectorised row kernels.
const BLOCK: usize = 256;

/// Colour of the cells with an even `row + column` in red-black Gauss–Seidel.
const RED: usize = 0;

/// Colour of the cells with an odd `row + column` in red-black Gauss–Seidel.
const BLACK: usize = 1;

/// The grid transfer operators between two multigrid levels.
///
/// Both choices keep the V-cycle symmetric: the restriction is the transpose of the
/// prolongation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
#[non_exhaustive]
pub enum Transfer {
    /// Piecewise-constant prolongation (a fine cell takes its parent's value) and, as its
    /// transpose, restriction by summing the four children's residuals.
    ///
    /// This is the cheapest transfer and the default.
    #[default]
    Constant,
    /// Cell-centred bilinear prolongation (weights 9/16, 3/16, 3/16, 1/16 from the four
    /// nearest coarse cells) and, as its transpose, the 4×4 full-weighting restriction.
    Bilinear,
}

/// The size of one padded level grid.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Shape {
    /// Stored interior width in cells (always even); interior columns are `1..=width`.
    pub(crate) width: usize,
    /// Stored interior height in cells (always even); interior rows are `1..=height`.
    pub(crate) height: usize,
    /// Row stride of the padded array: `width + 2`.
    pub(crate) stride: usize,
    /// Row count of the padded array: `height + 2`.
    pub(crate) rows: usize,
}

impl Shape {
    /// Returns the padded shape whose interior holds `width × height` cells.
    ///
    /// Both sizes must be at least 1; they are rounded up to even.
    pub(crate) fn new(width: usize, height: usize) -> Self {
        let width = width + (width & 1);
        let height = height + (height & 1);
        Self { width, height, stride: width + 2, rows: height + 2 }
    }

    /// Returns the number of cells of the padded array.
    pub(crate) fn len(&self) -> usize {
        self.stride * self.rows
    }

    /// Returns whether the sweeps over a grid of this shape are worth running in parallel.
    pub(crate) fn parallel(&self) -> bool {
        self.len() >= PARALLEL_MIN_CELLS
    }

    /// Returns the minimum number of rows one rayon task should handle.
    pub(crate) fn task_rows(&self) -> usize {
        TASK_MIN_CELLS.div_ceil(self.stride).max(1)
    }
}

/// One level of the hierarchy: its operator and its work vectors.
#[derive(Default)]
struct Level {
    /// The padded grid shape of this level.
    shape: Shape,
    /// Whether the edges have unit weight (the finest level); `east` and `south` are then
    /// empty.
    unit: bool,
    /// Diagonal of the operator; zero on cells that are not unknowns.
    diag: Vec<f32>,
    /// Reciprocal of the diagonal; zero on cells that are not unknowns.
    inv_diag: Vec<f32>,
    /// Screening (mass) part of the diagonal, kept for building the next level; empty on a finest
    /// level without screening (every mass is 0 there), which saves a buffer of the grid's size.
    mass: Vec<f32>,
    /// Weight of the edge between a cell and its right neighbour (coarse levels).
    east: Vec<f32>,
    /// Weight of the edge between a cell and its lower neighbour (coarse levels).
    south: Vec<f32>,
    /// Right-hand side of this level (the restricted residual below the finest level).
    rhs: Vec<f32>,
    /// Approximate solution of this level (the correction below the finest level).
    sol: Vec<f32>,
    /// Residual scratch used by the bilinear restriction.
    res: Vec<f32>,
    /// Unknowns of the boundary band, by colour.
    band: [Vec<u32>; 2],
    /// Number of unknowns of this level.
    unknown_count: usize,
}

impl Level {
    /// Returns the weight of the edge between cell `k` and its right neighbour.
    fn east_at(&self, k: usize) -> f32 {
        if self.unit {
            if self.diag[k] > 0.0 && self.diag[k + 1] > 0.0 { 1.0 } else { 0.0 }
        } else {
            self.east[k]
        }
    }

    /// Returns the weight of the edge between cell `k` and its lower neighbour.
    fn south_at(&self, k: usize) -> f32 {
        if self.unit {
            if self.diag[k] > 0.0 && self.diag[k + self.shape.stride] > 0.0 { 1.0 } else { 0.0 }
        } else {
            self.south[k]
        }
    }

    /// Returns the screening (mass) part of the diagonal of cell `k`.
    fn mass_at(&self, k: usize) -> f32 {
        if self.mass.is_empty() { 0.0 } else { self.mass[k] }
    }

    /// Returns the Dirichlet part of the diagonal of cell `k`: the diagonal less the mass
    /// and the weights of its four edges.
    fn dirichlet_at(&self, k: usize) -> f32 {
        if self.diag[k] == 0.0 {
            return 0.0;
        }
        let s = self.shape.stride;
        self.diag[k]
            - self.mass_at(k)
            - self.east_at(k)
            - self.east_at(k - 1)
            - self.south_at(k)
            - self.south_at(k - s)
    }
}

/// Dense Cholesky factor of the coarsest level.
#[derive(Default)]
struct CoarseSolver {
    /// Padded-grid index of each unknown of the coarsest level, ascending.
    cells: Vec<usize>,
    /// Lower-triangular factor, row-major, `n × n`.
    factor: Vec<f64>,
    /// Right-hand side and solution scratch.
    work: Vec<f64>,
}

/// A multigrid hierarchy whose buffers are reused from one setup to the next.
#[derive(Default)]
pub(crate) struct Hierarchy {
    /// Levels, finest first; only the first `level_count` are in use.
    levels: Vec<Level>,
    /// Number of levels in use.
    level_count: usize,
    /// Exact solver of the coarsest level in use.
    coarse: CoarseSolver,
    /// Transfer operators between levels.
    transfer: Transfer,
    /// Red-black sweeps before and after each coarse-grid correction.
    sweeps: usize,
}

/// The finest level's buffers that the conjugate gradient driver reads and writes.
pub(crate) struct FineBuffers<'a> {
    /// Right-hand side of the next V-cycle; must be zero on cells that are not unknowns.
    pub(crate) rhs: &'a mut [f32],
}

/// Sets `v` to `len` zeros, reusing its allocation; large vectors are zeroed by several
/// threads.
pub(crate) fn reset<T: Copy + Default + Send + Sync>(v: &mut Vec<T>, len: usize) {
    if v.capacity() < len && len >= HUGE_PAGE_MIN_CELLS {
        *v = Vec::with_capacity(len);
        advise_huge_pages(v);
    }
    v.truncate(len);
    if len < PARALLEL_MIN_CELLS {
        v.fill(T::default());
        v.resize(len, T::default());
        return;
    }
    v.par_chunks_mut(TASK_MIN_CELLS).for_each(|c| c.fill(T::default()));
    let extra = len - v.len();
    v.par_extend(rayon::iter::repeat_n(T::default(), extra));
}

/// Buffers of at least this many cells are backed by huge pages where the kernel offers them.
const HUGE_PAGE_MIN_CELLS: usize = 1 << 20;

/// Asks the kernel to back the (not yet touched) allocation of `v` with transparent huge pages.
///
/// A fresh 2048² solve fills about 200 MB of new buffers; with 4 KiB pages that is some 50,000
/// page faults, a fifth of the solve's time on a virtual machine. The advice changes no value,
/// and where it is refused (no transparent huge pages, another OS) nothing happens.
fn advise_huge_pages<T>(v: &mut Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_mut_ptr() as usize;
        let end = start + v.capacity() * std::mem::size_of::<T>();
        let (first, last) = (start.div_ceil(HUGE) * HUGE, end / HUGE * HUGE);
        if last > first {
            // SAFETY: `[first, last)` lies inside the allocation of `v`, which this process owns;
            // `madvise` with `MADV_HUGEPAGE` only changes how the kernel backs those pages.
            unsafe {
                libc::madvise(first as *mut libc::c_void, last - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// Returns whether cell `(i, j)` is red.
#[inline(always)]
pub(crate) fn is_red(i: usize, j: usize) -> bool {
    (i + j) & 1 == RED
}

/// Runs `f(row_index, row)` over the rows of `data`, in parallel when `parallel` is set.
fn for_rows<T: Send>(
    data: &mut [T],
    shape: Shape,
    parallel: bool,
    f: impl Fn(usize, &mut [T]) + Send + Sync,
) {
    if parallel {
        data.par_chunks_mut(shape.stride)
            .with_min_len(shape.task_rows())
            .enumerate()
            .for_each(|(i, row)| f(i, row));
    } else {
        data.chunks_mut(shape.stride).enumerate().for_each(|(i, row)| f(i, row));
    }
}

/// A raw view of a `f32` slice that several threads access at disjoint places.
///
/// It exists only for the in-place Gauss–Seidel sweeps; the functions that use it state
/// why their accesses do not overlap.
#[derive(Clone, Copy)]
struct SharedCells<'a> {
    /// Start of the slice.
    ptr: *mut f32,
    /// Length of the slice.
    len: usize,
    /// The borrow of the slice.
    _borrow: std::marker::PhantomData<&'a mut [f32]>,
}

// SAFETY: `SharedCells` is only a pointer; every use (`sweep`, `band_sweep`) guarantees
// that no memory is written by one thread while another thread reads or writes it.
unsafe impl Send for SharedCells<'_> {}
// SAFETY: as above.
unsafe impl Sync for SharedCells<'_> {}

impl<'a> SharedCells<'a> {
    /// Returns a view of `data`.
    fn new(data: &'a mut [f32]) -> Self {
        Self { ptr: data.as_mut_ptr(), len: data.len(), _borrow: std::marker::PhantomData }
    }

    /// Returns `len` cells from `start` as a shared slice.
    ///
    /// # Safety
    /// `start + len ≤ self.len`, and no thread writes these cells while the slice lives.
    #[inline(always)]
    unsafe fn slice(self, start: usize, len: usize) -> &'a [f32] {
        debug_assert!(start + len <= self.len);
        // SAFETY: guaranteed by the caller.
        unsafe { std::slice::from_raw_parts(self.ptr.add(start), len) }
    }

    /// Returns `len` cells from `start` as an exclusive slice.
    ///
    /// # Safety
    /// `start + len ≤ self.len`, and no other thread reads or writes these cells while the
    /// slice lives.
    #[inline(always)]
    #[allow(clippy::mut_from_ref)]
    unsafe fn slice_mut(self, start: usize, len: usize) -> &'a mut [f32] {
        debug_assert!(start + len <= self.len);
        // SAFETY: guaranteed by the caller.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(start), len) }
    }

    /// Reads cell `i`.
    ///
    /// # Safety
    /// `i < len`, and no other thread writes cell `i` during the call.
    #[inline(always)]
    unsafe fn read(self, i: usize) -> f32 {
        debug_assert!(i < self.len);
        // SAFETY: guaranteed by the caller.
        unsafe { self.ptr.add(i).read() }
    }

    /// Writes cell `i`.
    ///
    /// # Safety
    /// `i < len`, and no other thread reads or writes cell `i` during the call.
    #[inline(always)]
    unsafe fn write(self, i: usize, value: f32) {
        debug_assert!(i < self.len);
        // SAFETY: guaranteed by the caller.
        unsafe { self.ptr.add(i).write(value) }
    }
}

/// Coefficient rows of one grid row, each sliced to `stride` cells.
#[derive(Clone, Copy)]
struct Coefficients<'a> {
    /// Diagonal of the row.
    diag: &'a [f32],
    /// Inverse diagonal of the row.
    inv_diag: &'a [f32],
    /// East weights of the row (empty on a unit level).
    east: &'a [f32],
    /// South weights of the row (empty on a unit level).
    south: &'a [f32],
    /// South weights of the row above (empty on a unit level).
    south_up: &'a [f32],
    /// Right-hand side of the row.
    rhs: &'a [f32],
}

impl Level {
    /// Returns the coefficient rows of interior row `i`.
    fn coefficients(&self, i: usize) -> Coefficients<'_> {
        let s = self.shape.stride;
        let row = i * s..(i + 1) * s;
        let (east, south, south_up): (&[f32], &[f32], &[f32]) = if self.unit {
            (&[], &[], &[])
        } else {
            (&self.east[row.clone()], &self.south[row.clone()], &self.south[(i - 1) * s..i * s])
        };
        Coefficients {
            diag: &self.diag[row.clone()],
            inv_diag: &self.inv_diag[row.clone()],
            east,
            south,
            south_up,
            rhs: &self.rhs[row],
        }
    }
}

/// Writes into `out[m]` the sum `rhs + Σ w_n z_n` over the neighbours of cell `j0 + m`.
///
/// `up`, `mid` and `down` are the solution rows above, at and below the row.
#[inline(always)]
fn neighbour_sum<const UNIT: bool>(
    c: Coefficients<'_>,
    up: &[f32],
    mid: &[f32],
    down: &[f32],
    j0: usize,
    out: &mut [f32],
) {
    let n = out.len();
    let rhs = &c.rhs[j0..j0 + n];
    let left = &mid[j0 - 1..j0 - 1 + n];
    let right = &mid[j0 + 1..j0 + 1 + n];
    let up = &up[j0..j0 + n];
    let down = &down[j0..j0 + n];
    if UNIT {
        for m in 0..n {
            out[m] = rhs[m] + left[m] + right[m] + up[m] + down[m];
        }
    } else {
        let we = &c.east[j0..j0 + n];
        let ww = &c.east[j0 - 1..j0 - 1 + n];
        let ws = &c.south[j0..j0 + n];
        let wn = &c.south_up[j0..j0 + n];
        for m in 0..n {
            out[m] = rhs[m] + we[m] * right[m] + ww[m] * left[m] + ws[m] * down[m] + wn[m] * up[m];
        }
    }
}

/// Writes into `out[m]` the residual of cell `j0 + m`, zero on cells that are not unknowns.
#[inline(always)]
fn residual_row<const UNIT: bool>(
    c: Coefficients<'_>,
    up: &[f32],
    mid: &[f32],
    down: &[f32],
    j0: usize,
    out: &mut [f32],
) {
    neighbour_sum::<UNIT>(c, up, mid, down, j0, out);
    let n = out.len();
    let d = &c.diag[j0..j0 + n];
    let z = &mid[j0..j0 + n];
    let inv = &c.inv_diag[j0..j0 + n];
    for m in 0..n {
        let v = out[m] - d[m] * z[m];
        out[m] = if inv[m] != 0.0 { v } else { 0.0 };
    }
}

impl Hierarchy {
    /// Returns the number of levels in use.
    pub(crate) fn level_count(&self) -> usize {
        self.level_count
    }

    /// Returns the finest level's buffers.
    pub(crate) fn fine_buffers(&mut self) -> FineBuffers<'_> {
        let level = &mut self.levels[0];
        FineBuffers { rhs: &mut level.rhs }
    }

    /// Returns the finest level's buffers and its inverse diagonal (non-zero on the unknowns).
    pub(crate) fn fine_buffers_and_inverse(&mut self) -> (FineBuffers<'_>, &[f32]) {
        let level = &mut self.levels[0];
        (FineBuffers { rhs: &mut level.rhs }, &level.inv_diag)
    }

    /// Whether the finest level was set up from a diagonal equal to `diag64` in `f32` (so that
    /// the hierarchy built then serves this one as it is).
    pub(crate) fn built_from(&self, diag64: &[f64]) -> bool {
        let Some(fine) = self.levels.first() else { return false };
        if fine.diag.len() != diag64.len() {
            return false;
        }
        let chunk = TASK_MIN_CELLS * 8;
        fine.diag
            .par_chunks(chunk)
            .zip(diag64.par_chunks(chunk))
            .all(|(a, b)| a.iter().zip(b).all(|(&a, &b)| a == b as f32))
    }

    /// Returns the finest solution and inverse diagonal.
    pub(crate) fn fine_view(&self) -> (&[f32], &[f32]) {
        (&self.levels[0].sol, &self.levels[0].inv_diag)
    }

    /// Returns the output of the last `vcycle` on the finest level; it is zero on cells
    /// that are not unknowns.
    pub(crate) fn fine_solution(&self) -> &[f32] {
        &self.levels[0].sol
    }

    /// Builds the hierarchy for the finest operator whose diagonal is `diag`.
    ///
    /// `diag` has `shape.len()` values: `4 + screen` on unknowns and zero elsewhere,
    /// including the padding ring; the finest edges have weight 1 between two unknowns.
    pub(crate) fn setup(
        &mut self,
        shape: Shape,
        diag: &[f64],
        unknown_count: usize,
        transfer: Transfer,
        sweeps: usize,
    ) -> Result<(), &'static str> {
        self.transfer = transfer;
        self.sweeps = sweeps.max(1);
        if self.levels.is_empty() {
            self.levels.push(Level::default());
        }
        self.setup_finest(shape, diag, unknown_count);
        let mut count = 1;
        loop {
            let fine = &self.levels[count - 1];
            if fine.unknown_count <= COARSEST_MAX_UNKNOWNS
                || (fine.shape.width <= 2 && fine.shape.height <= 2)
            {
                break;
            }
            if self.levels.len() == count {
                self.levels.push(Level::default());
            }
            let (head, tail) = self.levels.split_at_mut(count);
            coarsen(&head[count - 1], &mut tail[0], transfer, count);
            count += 1;
        }
        self.level_count = count;
        let last = count - 1;
        for (l, level) in self.levels[..count].iter_mut().enumerate() {
            build_band(level, if l == last { 0 } else { BAND_WIDTH });
        }
        self.factor_coarsest()
    }

    /// Fills the finest level from the `f64` diagonal; its mass buffer only when some unknown is
    /// screened (a diagonal other than 4).
    fn setup_finest(&mut self, shape: Shape, diag64: &[f64], unknown_count: usize) {
        let level = &mut self.levels[0];
        level.shape = shape;
        level.unit = true;
        level.unknown_count = unknown_count;
        let n = shape.len();
        let chunk = TASK_MIN_CELLS * 8;
        let screened = diag64.par_chunks(chunk).any(|c| c.iter().any(|&d| d > 0.0 && d != 4.0));
        for v in [&mut level.diag, &mut level.inv_diag, &mut level.rhs, &mut level.sol] {
            reset(v, n);
        }
        if screened {
            reset(&mut level.mass, n);
        } else {
            level.mass = Vec::new();
        }
        level.east.clear();
        level.south.clear();
        if self.transfer == Transfer::Bilinear {
            reset(&mut level.res, n);
        }
        let s = shape.stride;
        let fill = |i: usize, (diag, inv_diag): (&mut [f32], &mut [f32])| {
            if i == 0 || i + 1 == shape.rows {
                return;
            }
            let d64 = &diag64[i * s..(i + 1) * s];
            for j in 1..=shape.width {
                let d = d64[j];
                if d > 0.0 {
                    diag[j] = d as f32;
                    inv_diag[j] = (1.0 / d) as f32;
                }
            }
        };
        let fill_mass = |i: usize, mass: &mut [f32]| {
            let d64 = &diag64[i * s..(i + 1) * s];
            if i == 0 || i + 1 == shape.rows {
                return;
            }
            for j in 1..=shape.width {
                if d64[j] > 0.0 {
                    mass[j] = (d64[j] - 4.0) as f32;
                }
            }
        };
        let parallel = shape.parallel();
        if parallel {
            let rows = level.diag.par_chunks_mut(s).zip(level.inv_diag.par_chunks_mut(s));
            rows.with_min_len(shape.task_rows()).enumerate().for_each(|(i, r)| fill(i, r));
        } else {
            level
                .diag
                .chunks_mut(s)
                .zip(level.inv_diag.chunks_mut(s))
                .enumerate()
                .for_each(|(i, r)| fill(i, r));
        }
        for_rows(&mut level.mass, shape, parallel, fill_mass);
    }

    /// Gathers and factors the dense matrix of the coarsest level.
    fn factor_coarsest(&mut self) -> Result<(), &'static str> {
        let level = &self.levels[self.level_count - 1];
        let coarse = &mut self.coarse;
        let shape = level.shape;
        let s = shape.stride;
        coarse.cells.clear();
        for i in 1..=shape.height {
            for j in 1..=shape.width {
                let k = i * s + j;
                if level.inv_diag[k] != 0.0 {
                    coarse.cells.push(k);
                }
            }
        }
        let n = coarse.cells.len();
        coarse.factor.clear();
        coarse.factor.resize(n * n, 0.0);
        coarse.work.clear();
        coarse.work.resize(n, 0.0);
        // The cells are sorted, so a binary search finds a neighbour's unknown number.
        let index_of = |k: usize| coarse.cells.binary_search(&k).ok();
        let a = &mut coarse.factor;
        for (row, &k) in coarse.cells.iter().enumerate() {
            a[row * n + row] = f64::from(level.diag[k]);
            for (nb, w) in [
                (k + 1, level.east_at(k)),
                (k - 1, level.east_at(k - 1)),
                (k + s, level.south_at(k)),
                (k - s, level.south_at(k - s)),
            ] {
                if let (true, Some(col)) = (w != 0.0, index_of(nb)) {
                    a[row * n + col] = -f64::from(w);
                }
            }
        }
        // In-place Cholesky of the lower triangle: A = L Lᵀ.
        for j in 0..n {
            let mut d = a[j * n + j];
            for p in 0..j {
                d -= a[j * n + p] * a[j * n + p];
            }
            if d <= 0.0 || !d.is_finite() {
                return Err("the coarsest multigrid operator is not positive definite");
            }
            let d = d.sqrt();
            a[j * n + j] = d;
            for i in j + 1..n {
                let mut v = a[i * n + j];
                for p in 0..j {
                    v -= a[i * n + p] * a[j * n + p];
                }
                a[i * n + j] = v / d;
            }
        }
        Ok(())
    }

    /// Applies one V-cycle to the finest right-hand side, writing the finest solution.
    ///
    /// The caller must have filled the finest right-hand side (see [`FineBuffers::rhs`]);
    /// the cycle starts from zero and reads no other input. It is a fixed symmetric
    /// positive definite linear operator of the right-hand side, up to `f32` rounding.
    pub(crate) fn vcycle(&mut self) {
        self.cycle(0);
    }

    /// Runs the V-cycle from level `l` down, from a zero initial guess.
    fn cycle(&mut self, l: usize) {
        self.cycle_from(l, false);
    }

    /// Runs the V-cycle from level `l` down; from the solution already in level `l` when
    /// `guess` is set, else from zero (the levels below always start from zero).
    fn cycle_from(&mut self, l: usize, guess: bool) {
        if l + 1 == self.level_count {
            self.solve_coarsest();
            return;
        }
        let sweeps = self.sweeps;
        let transfer = self.transfer;
        let (head, tail) = self.levels.split_at_mut(l + 1);
        let fine = &mut head[l];
        // Pre-smoothing: (red, black)^ν, then the band.
        if guess {
            sweep(fine, RED);
            sweep(fine, BLACK);
        } else {
            first_sweeps(fine);
        }
        for _ in 1..sweeps {
            sweep(fine, RED);
            sweep(fine, BLACK);
        }
        for _ in 0..BAND_SWEEPS {
            band_sweep(fine, RED);
            band_sweep(fine, BLACK);
        }
        restrict(fine, &mut tail[0], transfer);
        self.cycle(l + 1);
        let (head, tail) = self.levels.split_at_mut(l + 1);
        let fine = &mut head[l];
        prolongate(&tail[0], fine, transfer);
        // Post-smoothing: the adjoint of the pre-smoothing, in reverse order.
        for _ in 0..BAND_SWEEPS {
            band_sweep(fine, BLACK);
            band_sweep(fine, RED);
        }
        for _ in 0..sweeps {
            sweep(fine, BLACK);
            sweep(fine, RED);
        }
    }

    /// Full multigrid (nested iteration) from the finest right-hand side: restricts it
    /// down the hierarchy, solves the coarsest level exactly, then on each finer level
    /// prolongates the coarser solution and improves it by one V-cycle.
    ///
    /// The caller must have filled the finest right-hand side (see [`FineBuffers::rhs`]);
    /// the result, an approximate solution of the finest system, is left in
    /// [`Hierarchy::fine_solution`]. Every level's right-hand side is overwritten.
    pub(crate) fn full_multigrid(&mut self) {
        let count = self.level_count;
        for l in 0..count - 1 {
            let (head, tail) = self.levels.split_at_mut(l + 1);
            restrict_rhs(&head[l], &mut tail[0], self.transfer);
        }
        self.solve_coarsest();
        for l in (0..count - 1).rev() {
            let (head, tail) = self.levels.split_at_mut(l + 1);
            let fine = &mut head[l];
            reset(&mut fine.sol, fine.shape.len());
            prolongate(&tail[0], fine, self.transfer);
            self.cycle_from(l, true);
        }
    }

    /// Solves the coarsest level exactly with the Cholesky factor.
    fn solve_coarsest(&mut self) {
        let level = &mut self.levels[self.level_count - 1];
        let coarse = &mut self.coarse;
        let n = coarse.cells.len();
        let l = &coarse.factor;
        let y = &mut coarse.work;
        for (yi, &k) in y.iter_mut().zip(&coarse.cells) {
            *yi = f64::from(level.rhs[k]);
        }
        for i in 0..n {
            let row = &l[i * n..i * n + i];
            let v = y[i] - row.iter().zip(&y[..i]).map(|(a, b)| a * b).sum::<f64>();
            y[i] = v / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut v = y[i];
            for p in i + 1..n {
                v -= l[p * n + i] * y[p];
            }
            y[i] = v / l[i * n + i];
        }
        level.sol.fill(0.0);
        for (&yi, &k) in y.iter().zip(&coarse.cells) {
            level.sol[k] = yi as f32;
        }
    }
}

/// The rows of a coarse level that `coarsen` fills: diagonal, inverse diagonal, mass,
/// east and south weights.
type CoarseRows<'a> = (((&'a mut [f32], &'a mut [f32]), &'a mut [f32]), (&'a mut [f32], &'a mut [f32]));

/// Builds the coarse level `coarse` (level number `index`) from `fine` by 2×2 aggregation.
fn coarsen(fine: &Level, coarse: &mut Level, transfer: Transfer, index: usize) {
    let fs = fine.shape.stride;
    let real_width = fine.shape.width / 2;
    let real_height = fine.shape.height / 2;
    let shape = Shape::new(real_width, real_height);
    coarse.shape = shape;
    coarse.unit = false;
    let n = shape.len();
    for v in [
        &mut coarse.diag,
        &mut coarse.inv_diag,
        &mut coarse.mass,
        &mut coarse.east,
        &mut coarse.south,
        &mut coarse.rhs,
        &mut coarse.sol,
    ] {
        reset(v, n);
    }
    if transfer == Transfer::Bilinear {
        reset(&mut coarse.res, n);
    }
    let l = index as i32;
    let rho = (1.0 + 2f32.powi(1 - l)) / (1.0 + 2f32.powi(-l));
    let fill = |ci: usize, (((diag, inv_diag), mass), (east, south)): CoarseRows<'_>| -> usize {
        if ci == 0 || ci > real_height {
            return 0;
        }
        let mut count = 0;
        for cj in 1..=real_width {
            let a = (2 * ci - 1) * fs + 2 * cj - 1;
            let children = [a, a + 1, a + fs, a + fs + 1];
            if children.iter().all(|&k| fine.diag[k] == 0.0) {
                continue;
            }
            let (b, c, d) = (a + 1, a + fs, a + fs + 1);
            let inner = fine.east_at(a) + fine.east_at(c) + fine.south_at(a) + fine.south_at(b);
            let mut laplace = 0.0;
            let mut dirichlet = 0.0;
            let mut m = 0.0;
            for &k in &children {
                laplace += fine.diag[k] - fine.mass_at(k);
                dirichlet += fine.dirichlet_at(k);
                m += fine.mass_at(k);
            }
            let dg = 0.5 * (laplace - 2.0 * inner) + 0.5 * (rho - 1.0) * dirichlet + MASS_SCALE * m;
            diag[cj] = dg;
            inv_diag[cj] = 1.0 / dg;
            mass[cj] = MASS_SCALE * m;
            east[cj] = 0.5 * (fine.east_at(b) + fine.east_at(d));
            south[cj] = 0.5 * (fine.south_at(c) + fine.south_at(d));
            count += 1;
        }
        count
    };
    let s = shape.stride;
    let count = if shape.parallel() {
        coarse
            .diag
            .par_chunks_mut(s)
            .zip(coarse.inv_diag.par_chunks_mut(s))
            .zip(coarse.mass.par_chunks_mut(s))
            .zip(coarse.east.par_chunks_mut(s).zip(coarse.south.par_chunks_mut(s)))
            .with_min_len(shape.task_rows())
            .enumerate()
            .map(|(i, r)| fill(i, r))
            .sum()
    } else {
        coarse
            .diag
            .chunks_mut(s)
            .zip(coarse.inv_diag.chunks_mut(s))
            .zip(coarse.mass.chunks_mut(s))
            .zip(coarse.east.chunks_mut(s).zip(coarse.south.chunks_mut(s)))
            .enumerate()
            .map(|(i, r)| fill(i, r))
            .sum()
    };
    coarse.unknown_count = count;
}

/// Lists the unknowns within `width` cells (Chebyshev) of a non-unknown, by colour.
fn build_band(level: &mut Level, width: usize) {
    level.band[0].clear();
    level.band[1].clear();
    if width == 0 {
        return;
    }
    let shape = level.shape;
    let s = shape.stride;
    let inv = &level.inv_diag;
    // Per row: the distance to the nearest non-unknown along the row, capped at width + 1.
    // Then a cell is in the band if any row within `width` has a near non-unknown column.
    let mut near_col = vec![0u8; shape.len()];
    let cap = (width + 1) as u8;
    for_rows(&mut near_col, shape, shape.parallel(), |i, out| {
        let row = &inv[i * s..(i + 1) * s];
        let mut d = 0u8;
        for j in 0..s {
            d = if row[j] == 0.0 { 0 } else { (d + 1).min(cap) };
            out[j] = d;
        }
        d = 0;
        for j in (0..s).rev() {
            d = if row[j] == 0.0 { 0 } else { (d + 1).min(cap) };
            out[j] = out[j].min(d);
        }
    });
    let near_col = &near_col;
    let scan = |mut acc: [Vec<u32>; 2], i: usize| {
        // The smallest distance along the rows within `width` of row `i`, per column.
        let mut near = [u8::MAX; BLOCK];
        let (lo, hi) = (i.saturating_sub(width), (i + width).min(shape.rows - 1));
        let mut j0 = 1;
        while j0 <= shape.width {
            let n = BLOCK.min(shape.width + 1 - j0);
            let near = &mut near[..n];
            near.fill(u8::MAX);
            for r in lo..=hi {
                let row = &near_col[r * s + j0..r * s + j0 + n];
                for (a, &b) in near.iter_mut().zip(row) {
                    *a = (*a).min(b);
                }
            }
            for (m, &d) in near.iter().enumerate() {
                let (j, k) = (j0 + m, i * s + j0 + m);
                if d as usize <= width && inv[k] != 0.0 {
                    acc[if is_red(i, j) { RED } else { BLACK }].push(k as u32);
                }
            }
            j0 += n;
        }
        acc
    };
    let parts: Vec<[Vec<u32>; 2]> = if shape.parallel() {
        (1..shape.height + 1)
            .into_par_iter()
            .with_min_len(shape.task_rows())
            .fold(|| [Vec::new(), Vec::new()], scan)
            .collect()
    } else {
        vec![(1..shape.height + 1).fold([Vec::new(), Vec::new()], scan)]
    };
    for part in parts {
        for (band, cells) in level.band.iter_mut().zip(part) {
            band.extend(cells);
        }
    }
}

/// One red-black Gauss–Seidel half-sweep: updates the cells of `colour` in place.
fn sweep(level: &mut Level, colour: usize) {
    if level.unit {
        sweep_impl::<true>(level, colour);
    } else {
        sweep_impl::<false>(level, colour);
    }
}

/// [`sweep`] for a unit (`UNIT`) or weighted level.
fn sweep_impl<const UNIT: bool>(level: &mut Level, colour: usize) {
    let shape = level.shape;
    let s = shape.stride;
    let mut sol = std::mem::take(&mut level.sol);
    let z = SharedCells::new(&mut sol);
    let level_ref = &*level;
    let row = |i: usize| {
        let level = level_ref;
        let c = level.coefficients(i);
        // SAFETY: rows are processed in two phases, odd rows then even rows. Within a
        // phase each task writes only its own row `i` and reads only the rows `i ± 1`,
        // which belong to the other phase and are not written during this one, so no
        // memory is written by one task while another reads or writes it. Row `i` is an
        // interior row, so rows `i − 1` and `i + 1` exist.
        let (up, mid, down) =
            unsafe { (z.slice((i - 1) * s, s), z.slice_mut(i * s, s), z.slice((i + 1) * s, s)) };
        let mut t = [0.0f32; BLOCK];
        let mut j0 = 1;
        while j0 <= shape.width {
            let n = BLOCK.min(shape.width + 1 - j0);
            let t = &mut t[..n];
            neighbour_sum::<UNIT>(c, up, mid, down, j0, t);
            let inv = &c.inv_diag[j0..j0 + n];
            let out = &mut mid[j0..j0 + n];
            // Cell `j0 + m` has colour `colour` when `(i + j0 + m) % 2 == colour`.
            let first = (i + j0 + colour) & 1;
            for m in 0..n {
                if m & 1 == first {
                    out[m] = t[m] * inv[m];
                }
            }
            j0 += n;
        }
    };
    // Odd rows first (i = 2m + 1), then even rows (i = 2m + 2).
    for start in [1, 2] {
        let half = shape.height / 2;
        if shape.parallel() {
            (0..half)
                .into_par_iter()
                .with_min_len(shape.task_rows().div_ceil(2))
                .for_each(|m| row(2 * m + start));
        } else {
            (0..half).for_each(|m| row(2 * m + start));
        }
    }
    level.sol = sol;
}

/// Gauss–Seidel half-sweep on the boundary band cells of one colour.
fn band_sweep(level: &mut Level, colour: usize) {
    if level.band[colour].is_empty() {
        return;
    }
    let s = level.shape.stride;
    let mut sol = std::mem::take(&mut level.sol);
    let z = SharedCells::new(&mut sol);
    let level_ref = &*level;
    let unit = level.unit;
    let update = |&k: &u32| {
        let level = level_ref;
        let k = k as usize;
        // SAFETY: `k` is an interior unknown, so `k ± 1` and `k ± stride` are in bounds.
        // Every cell of the list has colour `colour` and its neighbours have the other
        // colour, so tasks write only cells of `colour`, each at most once, and read only
        // cells of the other colour: no cell is read by one task while another writes it.
        unsafe {
            let (e, w, so, n) = if unit {
                (1.0, 1.0, 1.0, 1.0)
            } else {
                (level.east[k], level.east[k - 1], level.south[k], level.south[k - s])
            };
            let sum =
                level.rhs[k] + e * z.read(k + 1) + w * z.read(k - 1) + so * z.read(k + s) + n * z.read(k - s);
            z.write(k, sum * level.inv_diag[k]);
        }
    };
    let list = &level_ref.band[colour];
    if list.len() >= TASK_MIN_CELLS {
        list.par_iter().with_min_len(TASK_MIN_CELLS / 2).for_each(update);
    } else {
        list.iter().for_each(update);
    }
    level.sol = sol;
}

/// Restricts the residual of `fine` into the right-hand side of `coarse`.
fn restrict(fine: &mut Level, coarse: &mut Level, transfer: Transfer) {
    match (transfer, fine.unit) {
        (Transfer::Constant, true) => restrict_constant::<true>(fine, coarse),
        (Transfer::Constant, false) => restrict_constant::<false>(fine, coarse),
        (Transfer::Bilinear, true) => restrict_bilinear::<true>(fine, coarse),
        (Transfer::Bilinear, false) => restrict_bilinear::<false>(fine, coarse),
    }
}

/// Restricts the right-hand side (not the residual) of `fine` into that of `coarse`,
/// with the transpose of the prolongation of `transfer`.
fn restrict_rhs(fine: &Level, coarse: &mut Level, transfer: Transfer) {
    let fshape = fine.shape;
    let fs = fshape.stride;
    let cshape = coarse.shape;
    let real_width = fshape.width / 2;
    let real_height = fshape.height / 2;
    let rhs = &fine.rhs;
    let inv_diag = &coarse.inv_diag;
    let cs = cshape.stride;
    for_rows(&mut coarse.rhs, cshape, fshape.parallel(), |ci, row| {
        row.fill(0.0);
        if ci == 0 || ci > real_height {
            return;
        }
        match transfer {
            Transfer::Constant => {
                let (ra, rb) = (&rhs[(2 * ci - 1) * fs..2 * ci * fs], &rhs[2 * ci * fs..(2 * ci + 1) * fs]);
                let children =
                    ra[1..=2 * real_width].chunks_exact(2).zip(rb[1..=2 * real_width].chunks_exact(2));
                for (o, (a, b)) in row[1..=real_width].iter_mut().zip(children) {
                    *o = a[0] + a[1] + b[0] + b[1];
                }
            }
            Transfer::Bilinear => full_weighting_row(rhs, fs, ci, real_width, &inv_diag[ci * cs..], row),
        }
    });
}

/// Sum-of-children restriction of the residual.
fn restrict_constant<const UNIT: bool>(fine: &Level, coarse: &mut Level) {
    let fshape = fine.shape;
    let fs = fshape.stride;
    let cshape = coarse.shape;
    let real_width = fshape.width / 2;
    let real_height = fshape.height / 2;
    let z = &fine.sol;
    for_rows(&mut coarse.rhs, cshape, fshape.parallel(), |ci, row| {
        if ci == 0 || ci > real_height {
            return;
        }
        let (ia, ib) = (2 * ci - 1, 2 * ci);
        let ca = fine.coefficients(ia);
        let cb = fine.coefficients(ib);
        let zr = |i: usize| &z[i * fs..(i + 1) * fs];
        let mut ta = [0.0f32; BLOCK];
        let mut tb = [0.0f32; BLOCK];
        let mut j0 = 1;
        while j0 <= fshape.width {
            let n = BLOCK.min(fshape.width + 1 - j0);
            residual_row::<UNIT>(ca, zr(ia - 1), zr(ia), zr(ib), j0, &mut ta[..n]);
            residual_row::<UNIT>(cb, zr(ia), zr(ib), zr(ib + 1), j0, &mut tb[..n]);
            let cj0 = j0.div_ceil(2);
            let out = &mut row[cj0..cj0 + n / 2];
            for (m, o) in out.iter_mut().enumerate() {
                *o = ta[2 * m] + ta[2 * m + 1] + tb[2 * m] + tb[2 * m + 1];
            }
            j0 += n;
        }
        debug_assert!(real_width * 2 == fshape.width);
    });
}

/// Full-weighting restriction of the residual (transpose of bilinear prolongation).
fn restrict_bilinear<const UNIT: bool>(fine: &mut Level, coarse: &mut Level) {
    let fshape = fine.shape;
    let fs = fshape.stride;
    let cshape = coarse.shape;
    let cs = cshape.stride;
    let real_width = fshape.width / 2;
    let real_height = fshape.height / 2;
    let mut res = std::mem::take(&mut fine.res);
    {
        let fine = &*fine;
        let z = &fine.sol;
        for_rows(&mut res, fshape, fshape.parallel(), |i, row| {
            if i == 0 || i + 1 == fshape.rows {
                return;
            }
            let c = fine.coefficients(i);
            let zr = |i: usize| &z[i * fs..(i + 1) * fs];
            residual_row::<UNIT>(c, zr(i - 1), zr(i), zr(i + 1), 1, &mut row[1..=fshape.width]);
        });
    }
    let inv_diag = &coarse.inv_diag;
    let res_ref = &res;
    for_rows(&mut coarse.rhs, cshape, fshape.parallel(), |ci, row| {
        if ci == 0 || ci > real_height {
            return;
        }
        full_weighting_row(res_ref, fs, ci, real_width, &inv_diag[ci * cs..], row);
    });
    fine.res = res;
}

/// One coarse row `ci` of the full-weighting restriction (weights 1, 3, 3, 1 in each direction, over 16) of
/// a fine field with row stride `fs`; coarse cells whose `inv_diag` is 0 (not unknowns) are left alone.
fn full_weighting_row(
    fine: &[f32],
    fs: usize,
    ci: usize,
    real_width: usize,
    inv_diag: &[f32],
    row: &mut [f32],
) {
    let r = |a: usize| &fine[(2 * ci - 2 + a) * fs..(2 * ci - 1 + a) * fs];
    let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
    for cj in 1..=real_width {
        if inv_diag[cj] == 0.0 {
            continue;
        }
        let j = 2 * cj - 2;
        let h = |r: &[f32]| r[j] + 3.0 * (r[j + 1] + r[j + 2]) + r[j + 3];
        row[cj] = (h(r0) + 3.0 * (h(r1) + h(r2)) + h(r3)) * (1.0 / 16.0);
    }
}

/// Sets the solution of `level` to the first two half-sweeps from zero, red then black:
/// `rhs / diag` on red cells, then the black update from those red values.
///
/// It reads only the right-hand side and writes every cell of the solution, so it needs
/// no earlier pass over the solution.
fn first_sweeps(level: &mut Level) {
    if level.unit {
        first_sweeps_impl::<true>(level);
    } else {
        first_sweeps_impl::<false>(level);
    }
}

/// [`first_sweeps`] for a unit (`UNIT`) or weighted level.
fn first_sweeps_impl<const UNIT: bool>(level: &mut Level) {
    let shape = level.shape;
    let s = shape.stride;
    let mut sol = std::mem::take(&mut level.sol);
    let level_ref = &*level;
    for_rows(&mut sol, shape, shape.parallel(), |i, row| {
        row.fill(0.0);
        if i == 0 || i + 1 == shape.rows {
            return;
        }
        let level = level_ref;
        let c = level.coefficients(i);
        let (rhs, inv) = (&level.rhs, &level.inv_diag);
        // Every neighbour of a black cell is red, so its red half-sweep value is
        // `rhs × inv_diag` there.
        let n = shape.width;
        let (b, u, d) = (i * s + 1, (i - 1) * s + 1, (i + 1) * s + 1);
        let (r, iv) = (&rhs[b..b + n], &inv[b..b + n]);
        let (rl, il) = (&rhs[b - 1..b - 1 + n], &inv[b - 1..b - 1 + n]);
        let (rr, ir) = (&rhs[b + 1..b + 1 + n], &inv[b + 1..b + 1 + n]);
        let (ru, iu, rd, id) = (&rhs[u..u + n], &inv[u..u + n], &rhs[d..d + n], &inv[d..d + n]);
        let out = &mut row[1..1 + n];
        // Cell `1 + m` is black when `m` has the parity of `i + 1 + BLACK`.
        let black = (i + 1 + BLACK) & 1;
        if UNIT {
            for m in 0..n {
                let t = r[m] + rl[m] * il[m] + rr[m] * ir[m] + ru[m] * iu[m] + rd[m] * id[m];
                out[m] = if m & 1 == black { t * iv[m] } else { r[m] * iv[m] };
            }
        } else {
            let (we, ww) = (&c.east[1..1 + n], &c.east[..n]);
            let (ws, wn) = (&c.south[1..1 + n], &c.south_up[1..1 + n]);
            for m in 0..n {
                let t = r[m]
                    + we[m] * (rr[m] * ir[m])
                    + ww[m] * (rl[m] * il[m])
                    + ws[m] * (rd[m] * id[m])
                    + wn[m] * (ru[m] * iu[m]);
                out[m] = if m & 1 == black { t * iv[m] } else { r[m] * iv[m] };
            }
        }
    });
    level.sol = sol;
}

/// Adds the prolongated coarse solution to the fine solution, on fine unknowns only.
fn prolongate(coarse: &Level, fine: &mut Level, transfer: Transfer) {
    let fshape = fine.shape;
    let fs = fshape.stride;
    let cs = coarse.shape.stride;
    let half = fshape.width / 2;
    let zc = &coarse.sol;
    let inv_diag = &fine.inv_diag;
    for_rows(&mut fine.sol, fshape, fshape.parallel(), |i, row| {
        if i == 0 || i + 1 == fshape.rows {
            return;
        }
        let ci = i.div_ceil(2);
        let mask = &inv_diag[i * fs..(i + 1) * fs];
        match transfer {
            Transfer::Constant => {
                let crow = &zc[ci * cs..ci * cs + half + 1];
                for (cj, &v) in crow.iter().enumerate().skip(1) {
                    for j in [2 * cj - 1, 2 * cj] {
                        row[j] += if mask[j] != 0.0 { v } else { 0.0 };
                    }
                }
            }
            Transfer::Bilinear => {
                let cv = if i % 2 == 1 { ci - 1 } else { ci + 1 };
                let near = &zc[ci * cs..ci * cs + half + 2];
                let far = &zc[cv * cs..cv * cs + half + 2];
                for cj in 1..=half {
                    let (c, f) = (near[cj], far[cj]);
                    // Left child: its outer neighbour is cj − 1; right child: cj + 1.
                    let left = 9.0 * c + 3.0 * (f + near[cj - 1]) + far[cj - 1];
                    let right = 9.0 * c + 3.0 * (f + near[cj + 1]) + far[cj + 1];
                    let (jl, jr) = (2 * cj - 1, 2 * cj);
                    row[jl] += if mask[jl] != 0.0 { left * (1.0 / 16.0) } else { 0.0 };
                    row[jr] += if mask[jr] != 0.0 { right * (1.0 / 16.0) } else { 0.0 };
                }
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Builds a hierarchy on an `n × n` grid whose mask is `mask(i, j)` (1-based).
    fn hierarchy(n: usize, mask: impl Fn(usize, usize) -> bool, transfer: Transfer) -> Hierarchy {
        let shape = Shape::new(n, n);
        let s = shape.stride;
        let mut d = vec![0.0; shape.len()];
        let mut count = 0;
        for i in 1..=n {
            for j in 1..=n {
                if mask(i, j) {
                    d[i * s + j] = 4.0 + 0.1 * ((i * 7 + j * 3) % 5) as f64;
                    count += 1;
                }
            }
        }
        let mut h = Hierarchy::default();
        h.setup(shape, &d, count, transfer, 1).unwrap();
        h
    }

    /// Applies the V-cycle to `r` (zero outside the mask) and returns the finest solution.
    fn apply(h: &mut Hierarchy, r: &[f32]) -> Vec<f32> {
        let level = &mut h.levels[0];
        for (k, rhs) in level.rhs.iter_mut().enumerate() {
            *rhs = if level.inv_diag[k] != 0.0 { r[k] } else { 0.0 };
        }
        h.vcycle();
        h.fine_solution().to_vec()
    }

    /// Returns a deterministic pseudo-random vector in [-0.5, 0.5).
    fn noise(len: usize, seed: u64) -> Vec<f32> {
        let mut state = seed;
        (0..len)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                ((state >> 40) as f32 / (1u64 << 24) as f32) - 0.5
            })
            .collect()
    }

    /// The V-cycle is symmetric, `(M a, b) = (a, M b)`, and positive, `(M a, a) > 0`, on
    /// an irregular mask (a disc with a slot), for both transfers.
    #[test]
    fn vcycle_is_symmetric_positive() {
        for transfer in [Transfer::Constant, Transfer::Bilinear] {
            let n = 70;
            let mask = |i: usize, j: usize| {
                let (x, y) = (j as f64 - 35.0, i as f64 - 33.0);
                x * x + y * y < 900.0 && !(j == 30 && i > 20)
            };
            let mut h = hierarchy(n, mask, transfer);
            assert!(h.level_count() >= 3);
            let len = h.levels[0].shape.len();
            let (a, b) = (noise(len, 1), noise(len, 2));
            let (ma, mb) = (apply(&mut h, &a), apply(&mut h, &b));
            let inv = &h.levels[0].inv_diag;
            let dot = |u: &[f32], v: &[f32]| -> f64 {
                (0..len).filter(|&k| inv[k] != 0.0).map(|k| f64::from(u[k]) * f64::from(v[k])).sum()
            };
            let (mab, amb) = (dot(&ma, &b), dot(&a, &mb));
            assert!((mab - amb).abs() <= 1e-5 * mab.abs().max(amb.abs()), "{transfer:?}: {mab} vs {amb}");
            assert!(dot(&ma, &a) > 0.0);
        }
    }

    /// The coarse operator of a full block interior is the unit 5-point stencil.
    #[test]
    fn coarse_interior_is_unit_stencil() {
        let mut d = vec![0.0; Shape::new(16, 16).len()];
        let shape = Shape::new(16, 16);
        for i in 1..=16 {
            for j in 1..=16 {
                d[i * shape.stride + j] = 4.0;
            }
        }
        let mut h = Hierarchy::default();
        h.setup(shape, &d, 256, Transfer::Constant, 1).unwrap();
        // 256 unknowns is at the coarsest threshold: force one coarsening by hand.
        h.levels.push(Level::default());
        let (head, tail) = h.levels.split_at_mut(1);
        coarsen(&head[0], &mut tail[0], Transfer::Constant, 1);
        let c = &tail[0];
        let k = 4 * c.shape.stride + 4;
        assert_eq!((c.diag[k], c.east[k], c.south[k]), (4.0, 1.0, 1.0));
        assert_eq!(c.unknown_count, 64);
    }
}
