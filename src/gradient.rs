//! Gradients on cell edges, with silhouette and occlusion jumps removed (DESIGN §4.3).
//!
//! `gx(i, j) = (h(i, j+1) − h(i, j)) / s` lives on the edge from a cell to its right neighbour and
//! `gy(i, j) = (h(i+1, j) − h(i, j)) / s` on the edge to the lower neighbour (row `i + 1` is below).
//! As in digital bas-relief (Weyrich et al., *Digital bas-relief from 3D scenes*, 2007), an edge that crosses
//! the silhouette, or that crosses an occlusion (an ear in front of a head), gets gradient 0, so the relief
//! rises from the background plane and occluding parts do not stand on each other.
//!
//! An occlusion is a jump in depth between two surfaces, not a steep surface: an edge is a jump when its
//! slope is large against the cell (above [`GradientOptions::discontinuity_slope`]) *and* the jump is not
//! continued by its neighbours along the same line: the edges just before and just after it (inside the
//! mask) rise in the jump's direction by less than [`GradientOptions::continuation_ratio`] times its slope,
//! i.e. the surfaces on both sides turn away from it. A jump of height `Δ` has slope `Δ / s`, which grows as
//! the cells shrink while its neighbours keep the surfaces' own slopes, so every jump is found once the
//! cells are fine enough, one edge per cell of its contour (the count doubles when the resolution does). A
//! steep but continuous surface (a rim, a ramp, a wall a few cells wide) has neighbours about as steep as
//! itself and keeps its gradients, at any resolution; so does the last edge before a round silhouette,
//! whose slope is at most 1 + √2 ≈ 2.4 times the edge's before it (`h ∝ √d` at the rim). Edges next to the
//! silhouette count the outside as not continuing the jump. A surface steeper than
//! [`GradientOptions::vertical_slope`] (50, 88.9°) is seen edge-on: an occluding contour that the raster
//! spreads over a few cells (each continuing the next), flagged whatever its neighbours; kept, such walls
//! would take most of a print's depth and hide the relief behind them from a degree off axis.

use crate::heightfield::{Grid, HeightField};
use crate::math::Real;
use rayon::prelude::*;

/// Slopes on the edges of a grid (unitless), one right and one lower edge per cell (0 where there is none).
#[derive(Clone, Debug, PartialEq)]
pub struct EdgeField {
    /// Slope on the edge from cell `k` to its right neighbour.
    pub gx: Vec<Real>,
    /// Slope on the edge from cell `k` to its lower neighbour.
    pub gy: Vec<Real>,
}

/// Options of [`gradients`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct GradientOptions {
    /// Slopes (unitless) above this may be occlusion jumps: those not continued by their neighbours are set to
    /// 0. Default value: [`GradientOptions::DEFAULT_DISCONTINUITY_SLOPE`] (about 79°).
    pub discontinuity_slope: Real,
    /// A neighbouring edge continues a steep edge (which then is no jump) when it rises in the same direction
    /// by more than this times the steep edge's slope. Default value:
    /// [`GradientOptions::DEFAULT_CONTINUATION_RATIO`]; 0 flags only edges whose neighbours are level or
    /// turn back, and any ratio of 1 or more flags every steep edge (the plain threshold).
    pub continuation_ratio: Real,
    /// Slopes above this are jumps whatever their neighbours: a surface this steep is seen edge-on, an
    /// occluding contour spread over a few cells of the raster (the side of an ear), not a rim to keep.
    /// Default value: [`GradientOptions::DEFAULT_VERTICAL_SLOPE`] (about 88.9°).
    pub vertical_slope: Real,
}

impl GradientOptions {
    /// Default discontinuity threshold.
    pub const DEFAULT_DISCONTINUITY_SLOPE: Real = 5.0;
    /// Default continuation ratio: a jump's neighbours must be at least three times less steep. The last
    /// edge of a round silhouette is at most 2.4 times as steep as the one before it, so it is kept.
    pub const DEFAULT_CONTINUATION_RATIO: Real = 1.0 / 3.0;
    /// Default vertical slope. Near a round outline of radius `R` the slope exceeds `S` only within
    /// `R / (2 S²)` of it, less than a cell of the demo at 4096² for `S` = 50, so these edges follow the
    /// outline too.
    pub const DEFAULT_VERTICAL_SLOPE: Real = 50.0;

    /// Sets the discontinuity threshold.
    pub fn with_discontinuity_slope(mut self, slope: Real) -> Self {
        self.discontinuity_slope = slope;
        self
    }

    /// Sets the vertical slope.
    pub fn with_vertical_slope(mut self, slope: Real) -> Self {
        self.vertical_slope = slope;
        self
    }

    /// Sets the continuation ratio.
    pub fn with_continuation_ratio(mut self, ratio: Real) -> Self {
        self.continuation_ratio = ratio;
        self
    }
}

impl Default for GradientOptions {
    fn default() -> Self {
        GradientOptions {
            discontinuity_slope: Self::DEFAULT_DISCONTINUITY_SLOPE,
            continuation_ratio: Self::DEFAULT_CONTINUATION_RATIO,
            vertical_slope: Self::DEFAULT_VERTICAL_SLOPE,
        }
    }
}

/// What [`gradients`] measured.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct GradientReport {
    /// Edges between a masked and an unmasked cell (gradient 0).
    pub silhouette_edges: usize,
    /// Edges inside the mask found to be occlusion jumps (gradient 0).
    pub discontinuity_edges: usize,
    /// Edges inside the mask steeper than the threshold but continued by a neighbour (kept: steep surfaces).
    pub steep_edges_kept: usize,
    /// Largest kept slope.
    pub max_slope: Real,
}

/// Whether the steep edge from `a` to `b` (slope `slope`) is an occlusion jump: neither the edge into `a`
/// from `before` nor the edge from `b` to `after` (each `None` off the grid) continues it.
fn is_jump(
    field: &HeightField,
    before: Option<usize>,
    (a, b): (usize, usize),
    after: Option<usize>,
    slope: Real,
    options: &GradientOptions,
) -> bool {
    if options.continuation_ratio >= 1.0 {
        return true;
    }
    let inv = 1.0 / field.grid.cell_size;
    let limit = options.continuation_ratio * slope.abs();
    let continues = |p: usize, q: usize| {
        field.mask[p] && field.mask[q] && (field.height[q] - field.height[p]) * inv * slope.signum() > limit
    };
    !(before.is_some_and(|p| continues(p, a)) || after.is_some_and(|q| continues(b, q)))
}

/// How [`gradients`] treats the edge from `a` to `b` (the cells `before` `a` and `after` `b` along its line,
/// `None` off the grid).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Edge {
    /// Between two cells outside the mask.
    Outside,
    /// Between a masked and an unmasked cell.
    Silhouette,
    /// Steeper than the threshold and not continued (or steeper than vertical): an occlusion.
    Jump,
    /// Kept, with its slope and whether it is steeper than the threshold.
    Kept(Real, bool),
}

fn classify(
    field: &HeightField,
    before: Option<usize>,
    (a, b): (usize, usize),
    after: Option<usize>,
    options: &GradientOptions,
) -> Edge {
    match (field.mask[a], field.mask[b]) {
        (true, true) => {
            let slope = (field.height[b] - field.height[a]) * (1.0 / field.grid.cell_size);
            let steep = slope.abs() > options.discontinuity_slope;
            if steep
                && (slope.abs() > options.vertical_slope
                    || is_jump(field, before, (a, b), after, slope, options))
            {
                Edge::Jump
            } else {
                Edge::Kept(slope, steep)
            }
        }
        (false, false) => Edge::Outside,
        _ => Edge::Silhouette,
    }
}

/// Calls `visit(a, to_right, before, (a, b), after)` for every edge of the grid, rows in order.
fn for_each_edge(g: &Grid, mut visit: impl FnMut(usize, bool, Option<usize>, (usize, usize), Option<usize>)) {
    let w = g.width;
    for i in 0..g.height {
        for j in 0..w {
            let a = g.index(i, j);
            if j + 1 < w {
                visit(a, true, (j > 0).then(|| a - 1), (a, a + 1), (j + 2 < w).then(|| a + 2));
            }
            if i + 1 < g.height {
                visit(a, false, (i > 0).then(|| a - w), (a, a + w), (i + 2 < g.height).then(|| a + 2 * w));
            }
        }
    }
}

/// The edge gradients of a height field, with jumps removed.
pub fn gradients(field: &HeightField, options: &GradientOptions) -> (EdgeField, GradientReport) {
    let g = &field.grid;
    let n = g.cell_count();
    let mut out = EdgeField { gx: vec![0.0; n], gy: vec![0.0; n] };
    let mut report = GradientReport::default();
    for_each_edge(g, |a, right, before, edge, after| match classify(field, before, edge, after, options) {
        Edge::Kept(slope, steep) => {
            if steep {
                report.steep_edges_kept += 1;
            }
            if right {
                out.gx[a] = slope;
            } else {
                out.gy[a] = slope;
            }
            report.max_slope = report.max_slope.max(slope.abs());
        }
        Edge::Jump => report.discontinuity_edges += 1,
        Edge::Silhouette => report.silhouette_edges += 1,
        Edge::Outside => {}
    });
    (out, report)
}

/// Bit of [`flattened_edges`]: the edge to the right neighbour was flattened.
pub const FLAT_RIGHT: u8 = 1;
/// Bit of [`flattened_edges`]: the edge to the lower neighbour was flattened.
pub const FLAT_DOWN: u8 = 2;

/// The edges [`gradients`] sets to 0 as jumps (a silhouette: one cell outside the mask; an occlusion: a slope
/// above the threshold that its neighbours along the line do not continue, or one above vertical), per
/// cell: [`FLAT_RIGHT`] and [`FLAT_DOWN`] bits. Edges at the grid's border and between two cells outside the
/// mask are not jumps; steep edges that [`gradients`] keeps are not either.
pub fn flattened_edges(field: &HeightField, options: &GradientOptions) -> Vec<u8> {
    let mut out = vec![0u8; field.grid.cell_count()];
    for_each_edge(&field.grid, |a, right, before, edge, after| {
        if matches!(classify(field, before, edge, after, options), Edge::Jump | Edge::Silhouette) {
            out[a] |= if right { FLAT_RIGHT } else { FLAT_DOWN };
        }
    });
    out
}

/// Multiplies every edge by the mean λ of its two cells (eq. 4: `g' = λ g`). Rows in parallel.
pub fn scale_by_lambda(grid: &Grid, g: &mut EdgeField, lambda: &[Real]) {
    let w = grid.width;
    if w == 0 {
        return;
    }
    g.gx.par_chunks_mut(w).zip(g.gy.par_chunks_mut(w)).enumerate().for_each(|(i, (gx, gy))| {
        let row = i * w;
        for j in 0..w {
            let a = row + j;
            if j + 1 < w {
                gx[j] *= 0.5 * (lambda[a] + lambda[a + 1]);
            }
            if i + 1 < grid.height {
                gy[j] *= 0.5 * (lambda[a] + lambda[a + w]);
            }
        }
    });
}

/// Eq. 11 in one pass, smooth across λ = 0: `g' = (λ / |λ|) ∇s` on the edges between two masked cells that
/// the source kept, 0 on the others (the edges the source flattened: silhouettes, occlusions; with
/// `flattened`, its [`FLAT_RIGHT`] and [`FLAT_DOWN`] bits, else the edges where `support` is 0). `support`
/// is eq. 10's `|λ| g`; each edge takes the sign of its λ (the mean of its two cells). Where that λ is
/// within `band` of 0 the sign is blended: `g' = λ g + σ(λ) (∇s − |λ| g)` with `σ(λ) = sign(λ) ·
/// smoothstep(|λ| / band)`. Eq. 11 writes the perceived surface's gradient `∇s = |λ| g + c` as `λ g +
/// sign(λ) c`, and the correction `c` (the pull towards the face, and what the least-squares integration of
/// `|λ| g` could not follow) would otherwise flip its sign along the λ = 0 curve and leave a crease there.
/// Outside the band (and everywhere with `band = 0`) this is eq. 11 exactly. Rows in parallel.
pub fn signed_gradients(
    grid: &Grid,
    mask: &[bool],
    s: &[Real],
    support: &EdgeField,
    lambda: &[Real],
    flattened: Option<&[u8]>,
    band: Real,
) -> EdgeField {
    let (w, n) = (grid.width, grid.cell_count());
    let inv = 1.0 / grid.cell_size;
    let edge = |a: usize, b: usize, kept: Real, bit: u8| {
        let flat = flattened.map_or(kept == 0.0, |f| f[a] & bit != 0);
        if flat || !(mask[a] && mask[b]) {
            return 0.0;
        }
        let l = 0.5 * (lambda[a] + lambda[b]);
        let slope = (s[b] - s[a]) * inv;
        if l.abs() >= band {
            return sign(l) * slope;
        }
        // |λ| g on this edge is `kept`; λ g is (λ / mean |λ|) of it.
        let magnitude = 0.5 * (lambda[a].abs() + lambda[b].abs());
        let plain = if magnitude > 0.0 { l / magnitude * kept } else { 0.0 };
        let t = l.abs() / band;
        plain + sign(l) * t * t * (3.0 - 2.0 * t) * (slope - kept)
    };
    let mut out = EdgeField { gx: vec![0.0; n], gy: vec![0.0; n] };
    if w == 0 {
        return out;
    }
    out.gx.par_chunks_mut(w).zip(out.gy.par_chunks_mut(w)).enumerate().for_each(|(i, (gx, gy))| {
        let row = i * w;
        for j in 0..w {
            let a = row + j;
            if j + 1 < w {
                gx[j] = edge(a, a + 1, support.gx[a], FLAT_RIGHT);
            }
            if i + 1 < grid.height {
                gy[j] = edge(a, a + w, support.gy[a], FLAT_DOWN);
            }
        }
    });
    out
}

fn sign(l: Real) -> Real {
    if l > 0.0 {
        1.0
    } else if l < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The right-hand side of the normal equations of eq. 5, in height units:
/// `b_c = s (Σ_{edges a→c} g − Σ_{edges c→b} g)` on masked cells, 0 elsewhere.
pub fn divergence(grid: &Grid, mask: &[bool], g: &EdgeField) -> Vec<Real> {
    let (s, w) = (grid.cell_size, grid.width);
    let mut b = vec![0.0; grid.cell_count()];
    if w == 0 {
        return b;
    }
    b.par_chunks_mut(w).enumerate().for_each(|(i, row)| {
        for (j, v) in row.iter_mut().enumerate() {
            let c = i * w + j;
            if !mask[c] {
                continue;
            }
            let mut d = -g.gx[c] - g.gy[c];
            if j > 0 {
                d += g.gx[c - 1];
            }
            if i > 0 {
                d += g.gy[c - w];
            }
            *v = s * d;
        }
    });
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A square grid over [−1, 1]² at `n` cells a side, every cell masked, heights from `h(x, y)`.
    fn field(n: usize, h: &dyn Fn(Real, Real) -> Real) -> HeightField {
        let s = 2.0 / n as Real;
        let grid = Grid { width: n, height: n, cell_size: s, origin_x: -1.0, origin_y: 1.0 };
        let mut f = HeightField::empty(grid);
        for i in 0..n {
            for j in 0..n {
                let (x, y) = grid.center(i, j);
                let k = grid.index(i, j);
                f.mask[k] = true;
                f.height[k] = h(x, y);
            }
        }
        f
    }

    #[test]
    fn a_step_is_a_jump_and_its_count_follows_its_contour() {
        // A disc of radius 0.5 raised by 0.3 on a gentle slope: an occluding outline of length π.
        let disc = |x: Real, y: Real| 0.2 * x + if x * x + y * y < 0.25 { 0.3 } else { 0.0 };
        let count = |n: usize| gradients(&field(n, &disc), &GradientOptions::default()).1;
        let (a, b) = (count(256), count(512));
        assert!(a.discontinuity_edges > 0 && a.steep_edges_kept == 0, "{a:?}");
        // Edges crossing a circle: about 8 r / s (4 r / s each way).
        let expected = |n: usize| 8.0 * 0.5 * n as Real / 2.0;
        for (r, n) in [(&a, 256), (&b, 512)] {
            let ratio = r.discontinuity_edges as Real / expected(n);
            assert!((0.97..1.03).contains(&ratio), "{n}: {} edges, {ratio}", r.discontinuity_edges);
        }
        let growth = b.discontinuity_edges as Real / a.discontinuity_edges as Real;
        assert!((1.9..2.1).contains(&growth), "doubling the resolution: × {growth}");
        // The jump is gone from the gradients; the slope around it is kept.
        let (g, report) = gradients(&field(256, &disc), &GradientOptions::default());
        assert!((report.max_slope - 0.2).abs() < 1e-9, "{report:?}");
        assert!(g.gx.iter().chain(&g.gy).all(|v| v.abs() <= 0.2 + 1e-9));
    }

    #[test]
    fn a_steep_smooth_rim_is_kept_at_every_resolution() {
        // A smooth wall rising by 1.6 with slope up to 8 over about 0.3 (a tanh), and a round dome whose
        // rim is vertical at the outline (h = √(r² − ρ²) inside the mask only).
        let wall = |x: Real, _: Real| 0.8 * (10.0 * x).tanh();
        for n in [128, 512, 2048] {
            let (g, report) = gradients(&field(n, &wall), &GradientOptions::default());
            assert_eq!(report.discontinuity_edges, 0, "{n}: {report:?}");
            assert!(report.steep_edges_kept > 0, "{n}: the wall must be steeper than the threshold");
            assert!(report.max_slope > 7.5, "{n}: {report:?}");
            assert!(g.gx.iter().any(|v| *v > 7.5));
        }
        // (Its last edge before the outline steepens as √(1 / s), to 30 at 1024²: past the vertical slope at
        // finer cells, where it is flagged as the outline it is.)
        for n in [256, 1024] {
            let mut f = field(n, &|x, y| (0.81 - x * x - y * y).max(0.0).sqrt());
            for (m, h) in f.mask.iter_mut().zip(&f.height) {
                *m = *h > 0.0;
            }
            let report = gradients(&f, &GradientOptions::default()).1;
            assert_eq!(report.discontinuity_edges, 0, "{n}: {report:?}");
            assert!(report.steep_edges_kept > 0, "{n}: {report:?}");
        }
        // The plain threshold (a ratio of 1) flags the wall, and more of it at finer cells.
        let plain =
            GradientOptions::default().with_continuation_ratio(1.0).with_vertical_slope(Real::INFINITY);
        let (a, b) = (
            gradients(&field(512, &wall), &plain).1.discontinuity_edges,
            gradients(&field(1024, &wall), &plain).1.discontinuity_edges,
        );
        assert!(a > 0 && b as Real > 3.5 * a as Real, "{a} → {b}");
    }

    #[test]
    fn the_flattened_edges_are_those_the_gradients_zero() {
        // The steep wall is kept (not flattened), the disc's step and the outline are flattened: the same
        // edges as `gradients` sets to 0, where the source's own slope is not 0.
        let wall_and_disc = |x: Real, y: Real| {
            0.8 * (10.0 * x).tanh() + if (x - 0.5).powi(2) + y * y < 0.04 { 0.3 } else { 0.0 }
        };
        let mut f = field(256, &wall_and_disc);
        for (c, m) in f.mask.iter_mut().enumerate() {
            *m = c % 256 > 3;
        }
        let options = GradientOptions::default();
        let (g, report) = gradients(&f, &options);
        assert!(report.steep_edges_kept > 0 && report.discontinuity_edges > 0, "{report:?}");
        let flat = flattened_edges(&f, &options);
        let w = 256;
        for (a, &flags) in flat.iter().enumerate() {
            let (i, j) = (a / w, a % w);
            for (bit, b, slot, inside) in [
                (FLAT_RIGHT, a + 1, g.gx[a], j + 1 < w),
                (FLAT_DOWN, a + w, g.gy.get(a).copied().unwrap_or(0.0), i + 1 < w),
            ] {
                if !inside || !(f.mask[a] || f.mask[b]) {
                    assert_eq!(flags & bit, 0);
                    continue;
                }
                let zeroed = slot == 0.0 && f.height[b] != f.height[a] || f.mask[a] != f.mask[b];
                assert_eq!(flags & bit != 0, zeroed, "edge {a} → {b}");
            }
        }
    }

    #[test]
    fn a_one_cell_fin_is_a_jump_on_both_sides() {
        // A fin one cell wide, high above a flat surface: both its edges are jumps, though they are steep
        // neighbours of each other (they turn back, they do not continue).
        let mut f = field(64, &|_, _| 0.0);
        for i in 0..64 {
            f.height[i * 64 + 30] = 1.0;
        }
        let report = gradients(&f, &GradientOptions::default()).1;
        assert_eq!(report.discontinuity_edges, 2 * 64, "{report:?}");
    }

    #[test]
    fn signed_gradients_are_eq_11_step_by_step() {
        let grid = Grid { width: 37, height: 29, cell_size: 0.25, origin_x: -1.0, origin_y: 3.0 };
        let n = grid.cell_count();
        let hash = |c: usize, k: usize| ((c * 2_654_435_761 + k * 40_503) % 1000) as Real / 1000.0;
        let mask: Vec<bool> = (0..n).map(|c| hash(c, 1) > 0.15).collect();
        let s: Vec<Real> = (0..n).map(|c| 3.0 * hash(c, 2) - 1.0).collect();
        // λ of both signs, and exact zeros (an edge whose two λ cancel, and cells with λ = 0).
        let lambda: Vec<Real> = (0..n)
            .map(|c| match c % 7 {
                0 => 0.0,
                1 => 0.5,
                2 => -0.5,
                _ => 2.0 * hash(c, 3) - 0.8,
            })
            .collect();
        let support = EdgeField {
            gx: (0..n).map(|c| if hash(c, 4) < 0.2 { 0.0 } else { 1.0 }).collect(),
            gy: (0..n).map(|c| if hash(c, 5) < 0.2 { 0.0 } else { -0.3 }).collect(),
        };
        let fused = signed_gradients(&grid, &mask, &s, &support, &lambda, None, 0.0);
        // Eq. 11 step by step, as the paper writes it: the gradients of `s` with no slope threshold, 0 where
        // `support` is 0, each edge times the sign of the sum of its two λ.
        let field = HeightField { grid, height: s.clone(), mask, weight: vec![0.0; n], albedo: None };
        let keep_all = GradientOptions::default().with_discontinuity_slope(Real::INFINITY);
        let (raw, _) = gradients(&field, &keep_all);
        let w = grid.width;
        let sign =
            |a: usize, b: usize| (lambda[a] + lambda[b]).signum() * Real::from(lambda[a] + lambda[b] != 0.0);
        let mut reference = raw.clone();
        for a in 0..n {
            reference.gx[a] =
                if support.gx[a] == 0.0 || (a + 1) % w == 0 { 0.0 } else { raw.gx[a] * sign(a, a + 1) };
            reference.gy[a] =
                if support.gy[a] == 0.0 || a + w >= n { 0.0 } else { raw.gy[a] * sign(a, a + w) };
        }
        assert_eq!(fused, reference);
        // The cases occur: edges kept, edges whose sign λ flips, edges the support zeroes.
        let edges = |f: &EdgeField| f.gx.iter().chain(&f.gy).copied().collect::<Vec<Real>>();
        let (fused, raw, kept) = (edges(&fused), edges(&raw), edges(&support));
        assert!(fused.iter().filter(|v| **v != 0.0).count() > n / 2);
        assert!(fused.iter().zip(&raw).any(|(f, r)| f * r < 0.0));
        assert!(fused.iter().zip(&raw).zip(&kept).any(|((f, r), k)| *k == 0.0 && *r != 0.0 && *f == 0.0));
    }

    #[test]
    fn the_blended_sign_is_continuous_across_lambda_zero() {
        // One row, λ from −1 to 1, source slope 1, and a perceived surface whose slope is |λ| + 0.3 (the
        // correction c = 0.3 of a pull): eq. 11 jumps by 2c where λ changes sign, the blend does not, and
        // outside the band the two agree.
        let w = 201;
        let grid = Grid { width: w, height: 1, cell_size: 1.0, origin_x: 0.0, origin_y: 0.0 };
        let lambda: Vec<Real> = (0..w).map(|j| j as Real / 100.0 - 1.0).collect();
        let magnitude = |j: usize| 0.5 * (lambda[j].abs() + lambda[j + 1].abs());
        let support = EdgeField {
            gx: (0..w).map(|j| if j + 1 < w { magnitude(j) } else { 0.0 }).collect(),
            gy: vec![0.0; w],
        };
        let mut s = vec![0.0; w];
        for j in 1..w {
            s[j] = s[j - 1] + support.gx[j - 1] + 0.3;
        }
        let mask = vec![true; w];
        let exact = signed_gradients(&grid, &mask, &s, &support, &lambda, None, 0.0);
        let blended = signed_gradients(&grid, &mask, &s, &support, &lambda, None, 0.5);
        let jump = |g: &[Real]| g.windows(2).take(w - 2).map(|p| (p[1] - p[0]).abs()).fold(0.0, Real::max);
        assert!(jump(&exact.gx) > 0.5, "eq. 11 flips the correction: {}", jump(&exact.gx));
        assert!(jump(&blended.gx) < 0.05, "the blend is smooth: {}", jump(&blended.gx));
        for j in 0..w - 1 {
            let l = 0.5 * (lambda[j] + lambda[j + 1]);
            if l.abs() >= 0.5 {
                assert_eq!(blended.gx[j], exact.gx[j], "edge {j}");
            }
        }
    }
}
