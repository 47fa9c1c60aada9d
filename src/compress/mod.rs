//! Thickness compression to a target depth (DESIGN §4.5; the paper's §4.4, eq. 8).
//!
//! Three methods ([`CompressionMethod`]), all of which keep the background plane at 0:
//! - `detail` (the default): the relief split into a *base*, its heights blurred by a Gaussian of
//!   [`DetailOptions::base_sigma`] (4 mm) with the plane around the relief at 0, and the *detail* above it
//!   (`h − base`). The base's slopes are compressed by eq. 8, the detail's scaled by a constant, and their
//!   sum is integrated (eq. 5): the large shape is flattened as eq. 8 flattens it, while the fine relief keeps
//!   [`DetailOptions::gain`] times the height linear scaling would leave it (the multi-scale idea of Kerber
//!   et al. 2009, in the gradient domain of Weyrich et al. 2007, whose unsharp masking of the gradients it
//!   resembles). β is then searched as for eq. 8. Both parts are positive multiples of the relief's own base
//!   and detail, so each keeps λ's sign: a hollow part stays hollow at every scale, while a small bump on a
//!   steep flank may now turn its back slope downhill, as a sculptor's bas-relief does (reported as
//!   [`CompressReport::reversed_slopes`]; [`CompressReport::base_reversed_share`] checks the large shape).
//! - `log`, the paper's eq. 8: `Compress(d) = log(1 + β d) / β` on the gradient magnitude `d` (the gradient
//!   keeps its direction): small slopes are kept, steep ones flattened.
//! - `linear`: every height scaled by `target / depth`.
//!
//! For `detail` and `log`, β is found by regula falsi on `log β` so that the relief's depth (max − min
//! height) lands on the target within a tolerance. Every method reports the band-pass detail it keeps
//! against linear scaling to the same depth ([`crate::detail`]), the slopes that came out against the
//! relief's after integration, and the cells that crossed the background plane.

mod measure;
mod targets;

use crate::blur::blur_on_plane;
use crate::detail::{DetailBand, band_pass_rms};
use crate::error::{Error, ErrorKind, Result};
use crate::gradient::EdgeField;
use crate::heightfield::HeightField;
use crate::math::{Illinois, Real};
use crate::relief::Relief;
use crate::solver::{PoissonOptions, PoissonSolver};
use targets::{Detail, Eq8, Slopes, divergence_of, eq8_factor, median_detail_slope};

/// How [`compress_to_depth`] makes a relief shallower.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CompressionMethod {
    /// Base and detail compressed apart (the module's docs): the most fine detail at a given depth.
    #[default]
    Detail,
    /// The paper's eq. 8 on the relief's slopes.
    Log,
    /// Every height scaled alike.
    Linear,
}

impl CompressionMethod {
    /// Every method, in the order the command line lists them.
    pub const ALL: [CompressionMethod; 3] =
        [CompressionMethod::Detail, CompressionMethod::Log, CompressionMethod::Linear];

    /// The method's name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            CompressionMethod::Detail => "detail",
            CompressionMethod::Log => "log",
            CompressionMethod::Linear => "linear",
        }
    }
}

/// Parameters of [`CompressionMethod::Detail`].
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DetailOptions {
    /// The Gaussian width of the base, in the relief's units (mm once fitted): relief finer than this is
    /// detail and keeps its height. Default value: 4, twice the detail measure's coarse width, so the whole
    /// measured band lies in the detail.
    pub base_sigma: Real,
    /// How much more the detail is scaled than linear scaling to the same depth would scale it (about the
    /// detail retained). The detail alone may take at most 85 % of the depth, so that the base keeps the
    /// shape: where it would take more, the gain is lowered (the report gives the one used). Default value:
    /// 3.5.
    pub gain: Real,
    /// Where detail ends and a rim begins, as a multiple of the median detail slope: detail steeper than
    /// this (the steep rims where one part stands in front of another, whose step is all "detail" against a
    /// blurred base) keeps that slope as detail and gives the rest of its step to the base, which eq. 8
    /// flattens, so that a relief whose depth is mostly in its rims still keeps its fine relief. Infinite
    /// for none. Default value: 10.
    pub rim: Real,
}

impl Default for DetailOptions {
    fn default() -> Self {
        DetailOptions { base_sigma: 4.0, gain: 3.5, rim: 10.0 }
    }
}

/// Options of [`compress_to_depth`].
#[non_exhaustive]
#[derive(Clone, Debug)]
pub struct CompressOptions {
    /// The depth to reach (max − min height), in the relief's units (mm once fitted to a profile).
    pub target_depth: Real,
    /// Relative tolerance on the depth. Default value: [`CompressOptions::DEFAULT_TOLERANCE`] (1 %, inside the
    /// 2 % the print command promises).
    pub tolerance: Real,
    /// Most bisection steps. Default value: 60.
    pub max_steps: usize,
    /// Options of the Poisson solves.
    pub solver: PoissonOptions,
    /// The method. Default value: [`CompressionMethod::Detail`].
    pub method: CompressionMethod,
    /// Parameters of the detail method.
    pub detail: DetailOptions,
    /// The band of the detail measure reported ([`CompressReport::detail_retained`]).
    pub band: DetailBand,
}

impl CompressOptions {
    /// Default relative tolerance on the depth.
    pub const DEFAULT_TOLERANCE: Real = 0.01;

    /// Options reaching a target depth with the defaults.
    pub fn new(target_depth: Real) -> CompressOptions {
        CompressOptions {
            target_depth,
            tolerance: Self::DEFAULT_TOLERANCE,
            max_steps: 60,
            solver: PoissonOptions::default(),
            method: CompressionMethod::default(),
            detail: DetailOptions::default(),
            band: DetailBand::default(),
        }
    }

    /// Sets the method.
    pub fn with_method(mut self, method: CompressionMethod) -> Self {
        self.method = method;
        self
    }

    /// Sets the detail method's base width (the relief's units).
    pub fn with_base_sigma(mut self, base_sigma: Real) -> Self {
        self.detail.base_sigma = base_sigma;
        self
    }

    /// Sets the detail method's parameters.
    pub fn with_detail(mut self, detail: DetailOptions) -> Self {
        self.detail = detail;
        self
    }

    /// Sets the detail method's gain over linear scaling.
    pub fn with_detail_gain(mut self, gain: Real) -> Self {
        self.detail.gain = gain;
        self
    }
}

/// What [`compress_to_depth`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CompressReport {
    /// The method used.
    pub method: CompressionMethod,
    /// The compression factor β of eq. 8 (of both parts for the detail method; unitless; 0 means none, as
    /// for linear scaling).
    pub beta: Real,
    /// The depth asked for.
    pub target_depth: Real,
    /// The depth reached.
    pub depth: Real,
    /// The depth before compression.
    pub uncompressed_depth: Real,
    /// Largest slope between neighbouring masked cells after compression.
    pub max_slope: Real,
    /// Poisson solves done.
    pub solves: usize,
    /// Band-pass detail ([`crate::detail`]) of the result over that of the relief scaled linearly to the
    /// same depth: 1 for linear scaling, more where compression keeps more fine detail.
    pub detail_retained: Real,
    /// The band of that measure, in the relief's units.
    pub detail_band: DetailBand,
    /// The detail method's gain over linear scaling that was used ([`DetailOptions::gain`], or less where
    /// the detail would have taken more than half the depth); 0 for the other methods.
    pub detail_gain: Real,
    /// Edges steeper than a tenth of the mean slope whose slope came out against the relief's after
    /// integration (a least-squares fit is not exact), and their share of such edges.
    pub reversed_slopes: usize,
    /// The share of those edges that came out reversed.
    pub reversed_share: Real,
    /// The share of the edges steeper than a tenth of the mean slope of the relief's base (its heights
    /// blurred at the base width, for every method) whose base slope came out against the relief's: the
    /// large shape's orientation, and so λ's sign on the parts, kept (0 for linear scaling).
    pub base_reversed_share: Real,
    /// Cells more than 1 % of the depth off the plane that came out on its other side (eq. 8 and the detail
    /// method keep slopes, not heights, so a part may sink through the plane as a whole).
    pub plane_crossings: usize,
}

/// Applies eq. 8 to every edge: the magnitude `d` is the edge's own slope combined with the mean of the
/// four perpendicular edges around it.
pub fn compress_gradients(width: usize, height: usize, g: &EdgeField, beta: Real) -> EdgeField {
    if beta <= 0.0 {
        return g.clone();
    }
    let mut out = g.clone();
    for i in 0..height {
        for j in 0..width {
            let a = i * width + j;
            if j + 1 < width && g.gx[a] != 0.0 {
                let mut perp = g.gy[a] + g.gy[a + 1];
                if i > 0 {
                    perp += g.gy[a - width] + g.gy[a + 1 - width];
                }
                let d = (g.gx[a].powi(2) + (perp / 4.0).powi(2)).sqrt();
                out.gx[a] = g.gx[a] * eq8_factor(beta, d);
            }
            if i + 1 < height && g.gy[a] != 0.0 {
                let mut perp = g.gx[a] + g.gx[a + width];
                if j > 0 {
                    perp += g.gx[a - 1] + g.gx[a + width - 1];
                }
                let d = (g.gy[a].powi(2) + (perp / 4.0).powi(2)).sqrt();
                out.gy[a] = g.gy[a] * eq8_factor(beta, d);
            }
        }
    }
    out
}

/// The right-hand side of eq. 5 for a relief's own slopes compressed by eq. 8: the same values as
/// `divergence(grid, unknown, &compress_gradients(w, h, &gradients(field, no threshold), beta))`, formed row
/// by row from the heights (rows in parallel), without the two edge fields of the grid's size.
pub fn compressed_divergence(field: &HeightField, unknown: &[bool], beta: Real) -> Vec<Real> {
    let targets = Eq8 { slopes: Slopes::of(field), heights: &field.height, beta };
    divergence_of(field.grid.width, field.grid.cell_size, unknown, &targets)
}

/// Compresses a relief to a target depth. A relief already within the tolerance of the target, or shallower,
/// is returned unchanged with β = 0 (compression cannot deepen a relief). This keeps the relief and works on
/// a copy; [`compress_to_depth_owned`] takes it and needs less memory.
pub fn compress_to_depth(
    relief: &Relief,
    options: &CompressOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, CompressReport)> {
    compress_to_depth_owned(relief.clone(), options, solver)
}

/// [`compress_to_depth`] on a relief it takes: the compressed relief reuses its buffers, and each solve's
/// right-hand side is formed from the heights directly (no edge fields are held; the detail method holds
/// its base in `f32`, and the weights, which no solve reads, in `f32` while the solves run: they come back
/// rounded to 24 bits, more than a weight map's file keeps).
pub fn compress_to_depth_owned(
    mut relief: Relief,
    options: &CompressOptions,
    solver: &mut PoissonSolver,
) -> Result<(Relief, CompressReport)> {
    let target = options.target_depth;
    if !(target.is_finite() && target > 0.0) {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!("the target depth {target} must be positive"),
        ));
    }
    let method = options.method;
    let DetailOptions { base_sigma, gain, rim } = options.detail;
    if method == CompressionMethod::Detail
        && !(base_sigma.is_finite() && base_sigma > 0.0 && gain.is_finite() && gain >= 0.0 && rim > 0.0)
    {
        return Err(Error::new(
            ErrorKind::InvalidOptions,
            format!(
                "the detail method's base width {base_sigma} (--detail-width-mm) and rim {rim} (--detail-rim) must be positive and its gain {gain} (--detail-gain) not negative"
            ),
        ));
    }
    // The solves read no weight (the flat print's solve mask is made first): they are held in f32 meanwhile,
    // a twelfth of the print's peak memory, and come back rounded to 24 bits (a weight map's file has 16).
    let unknown = relief.solve_mask();
    let weight: Vec<f32> = relief.field.weight.iter().map(|&w| w as f32).collect();
    relief.field.weight = Vec::new(); // (collected apart: an in-place collect would keep the f64 allocation)
    let field = &relief.field;
    let (lo, hi) = field.height_range();
    let uncompressed = hi - lo;
    let detail_before = band_pass_rms(field, &options.band);
    let mut solves = 0usize;
    let mut detail_gain = 0.0;
    let (beta, depth, h) = if uncompressed <= target * (1.0 + options.tolerance) {
        (0.0, uncompressed, field.height.clone())
    } else if method == CompressionMethod::Linear {
        let k = target / uncompressed;
        let h = field.height.iter().zip(&field.mask).map(|(&v, &m)| if m { v * k } else { 0.0 }).collect();
        (0.0, target, h)
    } else {
        let g = field.grid;
        let base = (method == CompressionMethod::Detail)
            .then(|| blur_on_plane(g.width, g.height, &field.height, &field.mask, base_sigma / g.cell_size));
        let rim = match &base {
            Some(b) => rim * median_detail_slope(&Slopes::of(field), &field.height, b),
            None => Real::INFINITY,
        };
        let mut s = Solves { field, unknown, base, solver, options, count: 0, rim };
        let mut h = field.height.clone();
        let scale = if s.base.is_some() {
            detail_gain = s.detail_gain(gain, uncompressed, &mut h)?;
            detail_gain * target / uncompressed
        } else {
            0.0
        };
        let (beta, depth) =
            match search_beta(uncompressed, options, &mut h, &mut |b, h| s.solve(b, scale, h))? {
                Some(found) => found,
                None => {
                    // The base whole and the detail scaled as asked stay under the target: scale the detail up
                    // instead (to 1 / gain over linear scaling, the relief itself), the base kept whole.
                    let (k, depth) = search_detail_scale(&mut s, scale, uncompressed, &mut h)?;
                    detail_gain = k * uncompressed / target;
                    (0.0, depth)
                }
            };
        solves = s.count;
        // The measures below blur two fields of the grid's size: free what the solves held first.
        s.solver.release_work_buffers();
        (beta, depth, h)
    };
    let (reversed_slopes, reversed_share) = measure::reversed_slopes(field, &h);
    let base_reversed_share = measure::base_reversed_share(field, &h, base_sigma);
    let plane_crossings = measure::plane_crossings(field, &h, 0.01 * uncompressed);
    relief.field.height = h;
    relief.field.weight = weight.into_iter().map(Real::from).collect();
    let out = relief;
    let detail_after = band_pass_rms(&out.field, &options.band);
    let linear = detail_before * depth / uncompressed.max(Real::MIN_POSITIVE);
    let detail_retained = if linear > 0.0 { detail_after / linear } else { 1.0 };
    let max_slope = out.field.max_slope();
    Ok((
        out,
        CompressReport {
            method,
            beta,
            target_depth: target,
            depth,
            uncompressed_depth: uncompressed,
            max_slope,
            solves,
            detail_retained,
            detail_band: options.band,
            detail_gain,
            reversed_slopes,
            reversed_share,
            base_reversed_share,
            plane_crossings,
        },
    ))
}

/// The most of the depth the detail method gives the detail at β → ∞ (the base flat); the rest is the
/// base's, so that the relief keeps its shape.
const MAX_DETAIL_SHARE: Real = 0.85;

/// The solves of one compression: the relief, the cells solved for, the detail method's base.
struct Solves<'a> {
    field: &'a HeightField,
    unknown: Vec<bool>,
    base: Option<Vec<f32>>,
    solver: &'a mut PoissonSolver,
    options: &'a CompressOptions,
    count: usize,
    /// The detail slope beyond which the detail is a rim ([`DetailOptions::rim`] times the median).
    rim: Real,
}

impl Solves<'_> {
    /// Integrates the slopes asked for at `beta` (with the detail scaled by `scale`, for the detail method)
    /// into `h`, and returns its depth.
    fn solve(&mut self, beta: Real, scale: Real, h: &mut [Real]) -> Result<Real> {
        let (field, g) = (self.field, self.field.grid);
        let slopes = Slopes::of(field);
        let b = match &self.base {
            Some(base) => {
                let t = Detail { slopes, heights: &field.height, base, beta, gain: scale, rim: self.rim };
                divergence_of(g.width, g.cell_size, &self.unknown, &t)
            }
            None => divergence_of(
                g.width,
                g.cell_size,
                &self.unknown,
                &Eq8 { slopes, heights: &field.height, beta },
            ),
        };
        self.solver.solve(g.width, g.height, &self.unknown, None, &b, h, &self.options.solver).map_err(
            |e| Error::with_source(ErrorKind::Solver, "the Poisson integration failed during compression", e),
        )?;
        self.count += 1;
        Ok(plane_outside(h, &self.unknown, &field.mask))
    }

    /// The detail gain to use: the one asked for, lowered where the detail alone (the base flat, β = ∞)
    /// would take more than [`MAX_DETAIL_SHARE`] of the depth.
    fn detail_gain(&mut self, gain: Real, uncompressed: Real, h: &mut [Real]) -> Result<Real> {
        let target = self.options.target_depth;
        let flat_base = self.solve(Real::INFINITY, target / uncompressed, h)?;
        Ok(gain.min(MAX_DETAIL_SHARE * target / flat_base.max(Real::MIN_POSITIVE)))
    }
}

/// Puts the cells that are not unknowns (outside, or a still cell of a flat print) on the plane, and returns
/// the depth (max − min) of the masked cells.
fn plane_outside(h: &mut [Real], unknown: &[bool], mask: &[bool]) -> Real {
    let (mut lo, mut hi) = (Real::INFINITY, Real::NEG_INFINITY);
    for ((v, &u), &m) in h.iter_mut().zip(unknown).zip(mask) {
        if !u {
            *v = 0.0;
        }
        if m {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if lo <= hi { hi - lo } else { 0.0 }
}

/// Finds β whose solve (`solve_with`, which leaves its heights in `h`) lands on the target depth, by regula
/// falsi (Illinois) on `f(x) = ln depth(e^x) − ln target`, `x = ln β`, from a bracket found by steps of 8×:
/// the depth falls smoothly and monotonically with β, so few solves are needed. Leaves `h` solved for the
/// β returned, with its depth. `None` where even a β under [`MIN_BETA`] (next to no compression) leaves the
/// relief shallower than the target, as the detail method's scaled detail can (a relief whose depth is
/// mostly steps narrower than the base width).
fn search_beta(
    uncompressed: Real,
    options: &CompressOptions,
    h: &mut [Real],
    solve_with: &mut impl FnMut(Real, &mut [Real]) -> Result<Real>,
) -> Result<Option<(Real, Real)>> {
    let target = options.target_depth;
    let f = |depth: Real| (depth.max(Real::MIN_POSITIVE) / target).ln();
    let mut x_hi = 0.0f64;
    let mut f_hi = f(solve_with(1.0, h)?);
    let (mut x_lo, mut f_lo) = (Real::NEG_INFINITY, f(uncompressed));
    let (mut steps, mut last) = (1, x_hi);
    while f_hi > 0.0 && steps < options.max_steps {
        (x_lo, f_lo) = (x_hi, f_hi);
        x_hi += 8f64.ln();
        f_hi = f(solve_with(x_hi.exp(), h)?);
        (steps, last) = (steps + 1, x_hi);
        if f_hi > 0.0 && f_lo - f_hi < 1e-4 {
            return Err(Error::new(
                ErrorKind::Solver,
                format!(
                    "compression cannot reach the depth {target:.4}: it stays at {:.4} however strong",
                    target * f_hi.exp()
                ),
            ));
        }
    }
    while x_lo == Real::NEG_INFINITY && steps < options.max_steps {
        // β = 1 already compresses too much: step down until the depth exceeds the target.
        let x = x_hi - 8f64.ln();
        let fx = f(solve_with(x.exp(), h)?);
        (steps, last) = (steps + 1, x);
        if fx > 0.0 {
            (x_lo, f_lo) = (x, fx);
        } else if x.exp() < MIN_BETA {
            return Ok(None);
        } else {
            (x_hi, f_hi) = (x, fx);
        }
    }
    let bracket = [(x_lo, f_lo), (x_hi, f_hi)];
    let (x, depth) = illinois(bracket, options, (steps, last), &mut |x| solve_with(x.exp(), h))?;
    Ok(Some((x.exp(), depth)))
}

/// For a relief the detail method cannot bring down to the target with the detail scaled by `scale` (the
/// depth stays under the target even with the base whole), the detail's scale between `scale` and 1 (the
/// relief as it is) whose solve with the base whole lands on the target, and its depth.
fn search_detail_scale(
    s: &mut Solves,
    scale: Real,
    uncompressed: Real,
    h: &mut [Real],
) -> Result<(Real, Real)> {
    let target = s.options.target_depth;
    let f = |depth: Real| (depth.max(Real::MIN_POSITIVE) / target).ln();
    let low = f(s.solve(0.0, scale, h)?);
    if low > 0.0 {
        return Err(Error::new(
            ErrorKind::Solver,
            format!(
                "compression did not reach the depth {target:.4}: it jumps past it between β = 0 and {MIN_BETA:e}"
            ),
        ));
    }
    let bracket = [(1.0, f(uncompressed)), (scale, low)];
    let options = s.options;
    illinois(bracket, options, (s.count, scale), &mut |k| s.solve(0.0, k, h))
}

/// The β under which compression is taken for none.
const MIN_BETA: Real = 1e-6;

/// Regula falsi (Illinois) on `f(x) = ln depth(x) − ln target` between two points where `f` is positive
/// (the first) and negative (the second), in either order on `x`, after `steps` solves of which the last
/// was at `last`. Returns `x` and its depth, with the last solve `depth(x)`'s.
fn illinois(
    bracket: [(Real, Real); 2],
    options: &CompressOptions,
    (mut steps, mut last): (usize, Real),
    depth_at: &mut impl FnMut(Real) -> Result<Real>,
) -> Result<(Real, Real)> {
    let target = options.target_depth;
    let mut b = Illinois::new(bracket[0], bracket[1]);
    let (mut best, mut depth) = (bracket[1].0, target * bracket[1].1.exp());
    while (depth - target).abs() > options.tolerance * target && steps < options.max_steps {
        let x = b.guess();
        depth = depth_at(x)?;
        (best, last) = (x, x);
        steps += 1;
        b.update(x, (depth.max(Real::MIN_POSITIVE) / target).ln());
    }
    if last != best {
        // The last solve was another point of the bracket: solve again for the chosen one.
        depth = depth_at(best)?;
    }
    if (depth - target).abs() > 2.0 * options.tolerance * target {
        return Err(Error::new(
            ErrorKind::Solver,
            format!("compression did not reach the depth {target:.4} (got {depth:.4} at {best:.4e})"),
        ));
    }
    Ok((best, depth))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gradient::{GradientOptions, divergence, gradients};
    use crate::heightfield::Grid;

    /// The fused right-hand side equals, bit for bit, the divergence of the compressed edge fields.
    #[test]
    fn compressed_divergence_matches_the_edge_fields() {
        let (w, h) = (37, 23);
        let grid = Grid { width: w, height: h, cell_size: 0.7, origin_x: 0.0, origin_y: 0.0 };
        let hash = |k: usize, salt: u64| {
            let x = (k as u64 ^ salt).wrapping_mul(0x9e37_79b9_7f4a_7c15);
            ((x >> 11) as f64) / (1u64 << 53) as f64
        };
        let mask: Vec<bool> = (0..w * h).map(|k| hash(k, 1) > 0.2).collect();
        let height = (0..w * h).map(|k| if mask[k] { 5.0 * hash(k, 2) - 1.0 } else { 0.0 }).collect();
        let field = HeightField { grid, height, mask: mask.clone(), weight: vec![0.0; w * h], albedo: None };
        let unknown: Vec<bool> = (0..w * h).map(|k| mask[k] && hash(k, 3) > 0.1).collect();
        let keep_all = GradientOptions::default().with_discontinuity_slope(Real::INFINITY);
        let (g, _) = gradients(&field, &keep_all);
        for beta in [0.0, 0.3, 4.0] {
            let expected = divergence(&grid, &unknown, &compress_gradients(w, h, &g, beta));
            let fused = compressed_divergence(&field, &unknown, beta);
            assert!(expected.iter().zip(&fused).all(|(a, b)| a.to_bits() == b.to_bits()), "β = {beta}");
        }
    }
}
