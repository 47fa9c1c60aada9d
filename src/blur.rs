//! Gaussian blurs of grid fields in `f32`, and the mean of a field over a mask (DESIGN §4.5).
//!
//! A blur of σ cells is separable: a pass along the rows, then one along the columns, both zero beyond the
//! grid. Up to [`BOX_SIGMA`] it is the sampled Gaussian (truncated at 3σ); above, three box filters of about
//! the same variance (Wells 1986), O(1) per cell whatever σ, with their running sums in `f64`. The columns
//! are blurred in strips copied out contiguously, so both passes read memory in order; rows and strips run in
//! parallel. The blurs here serve the detail measure and the detail compression, whose scales are a few
//! millimetres and so up to a few hundred cells.

use crate::math::Real;
use rayon::prelude::*;

/// Widths (σ in cells) above which [`gaussian_blur`] uses three box filters instead of the sampled kernel.
pub const BOX_SIGMA: Real = 2.5;

/// Columns copied out together for the column pass.
const STRIP: usize = 32;

/// One blur along a line, as [`gaussian_blur`] applies it to rows and columns.
#[derive(Clone, Debug, PartialEq)]
enum Pass {
    /// No blur (σ under 0.1 cell).
    None,
    /// The sampled, normalised kernel, centred.
    Kernel(Vec<f32>),
    /// Three boxes of these radii, one after the other.
    Boxes([usize; 3]),
}

impl Pass {
    fn new(sigma: Real) -> Pass {
        if !(sigma.is_finite() && sigma >= 0.1) {
            return Pass::None;
        }
        if sigma <= BOX_SIGMA {
            let r = (3.0 * sigma).ceil() as isize;
            let k: Vec<Real> = (-r..=r).map(|t| (-(t * t) as Real / (2.0 * sigma * sigma)).exp()).collect();
            let sum: Real = k.iter().sum();
            return Pass::Kernel(k.iter().map(|v| (v / sum) as f32).collect());
        }
        Pass::Boxes(box_radii(sigma))
    }

    /// Blurs `line` in place, with `scratch` (at least as long) to work in.
    fn apply(&self, line: &mut [f32], scratch: &mut Vec<f32>) {
        let n = line.len();
        scratch.resize(n, 0.0);
        match self {
            Pass::None => {}
            Pass::Kernel(k) => {
                scratch.copy_from_slice(line);
                let r = k.len() / 2;
                for (i, out) in line.iter_mut().enumerate() {
                    let (lo, hi) = (i.saturating_sub(r), (i + r + 1).min(n));
                    let taps = &k[lo + r - i..hi + r - i];
                    *out = scratch[lo..hi].iter().zip(taps).map(|(v, t)| v * t).sum();
                }
            }
            Pass::Boxes(radii) => {
                for &r in radii {
                    box_line(line, scratch, r);
                }
            }
        }
    }
}

/// Radii of three equal boxes whose variances sum to about σ² (a box of radius r has variance
/// `r (r + 1) / 3`), the middle one adjusted so the sum is as near as whole radii allow.
fn box_radii(sigma: Real) -> [usize; 3] {
    let var = |r: usize| (r * (r + 1)) as Real / 3.0;
    let r = ((1.0 + 4.0 * sigma * sigma).sqrt() - 1.0) / 2.0;
    let (lo, hi) = (r.floor().max(0.0) as usize, r.ceil().max(1.0) as usize);
    let target = sigma * sigma;
    let mut best = [hi; 3];
    let mut err = Real::INFINITY;
    for k in 0..=3 {
        let radii = [if k > 0 { lo } else { hi }, if k > 1 { lo } else { hi }, if k > 2 { lo } else { hi }];
        let e = (radii.iter().map(|&r| var(r)).sum::<Real>() - target).abs();
        if e < err {
            (best, err) = (radii, e);
        }
    }
    best
}

/// A box mean of radius `r` along a line, in place, zero beyond its ends (the running sum in `f64`).
fn box_line(line: &mut [f32], scratch: &mut [f32], r: usize) {
    if r == 0 {
        return;
    }
    let n = line.len();
    scratch[..n].copy_from_slice(line);
    let inv = 1.0 / (2 * r + 1) as f64;
    let mut sum: f64 = scratch[..n.min(r)].iter().map(|&v| v as f64).sum();
    for i in 0..n {
        if i + r < n {
            sum += scratch[i + r] as f64;
        }
        if i > r {
            sum -= scratch[i - r - 1] as f64;
        }
        line[i] = (sum * inv) as f32;
    }
}

/// Blurs a `width × height` field (row-major) in place by a Gaussian of σ `sigma` cells, zero beyond the
/// grid.
pub fn gaussian_blur(width: usize, height: usize, values: &mut [f32], sigma: Real) {
    assert_eq!(values.len(), width * height, "a field of the grid's size");
    let pass = Pass::new(sigma);
    if pass == Pass::None || width == 0 || height == 0 {
        return;
    }
    values.par_chunks_mut(width).for_each_init(Vec::new, |scratch, row| pass.apply(row, scratch));
    // The columns, a strip of them at a time: copied out column by column, blurred, copied back.
    let strips: Vec<usize> = (0..width).step_by(STRIP).collect();
    let blurred: Vec<(usize, Vec<f32>)> = strips
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(line, scratch), j0| {
                let cols = STRIP.min(width - j0);
                let mut out = vec![0.0f32; cols * height];
                for c in 0..cols {
                    line.clear();
                    line.extend((0..height).map(|i| values[i * width + j0 + c]));
                    pass.apply(line, scratch);
                    out[c * height..(c + 1) * height].copy_from_slice(line);
                }
                (j0, out)
            },
        )
        .collect();
    for (j0, out) in blurred {
        let cols = out.len() / height;
        for c in 0..cols {
            for i in 0..height {
                values[i * width + j0 + c] = out[c * height + i];
            }
        }
    }
}

/// The Gaussian-weighted mean of `values` over the cells of `mask`, at every cell of the mask (0 elsewhere):
/// `G * (m v) / G * m`, so the plane outside the mask does not pull the mean towards 0.
pub fn masked_mean(width: usize, height: usize, values: &[Real], mask: &[bool], sigma: Real) -> Vec<f32> {
    let mut sum: Vec<f32> = values.iter().zip(mask).map(|(&v, &m)| if m { v as f32 } else { 0.0 }).collect();
    let mut weight: Vec<f32> = mask.iter().map(|&m| if m { 1.0 } else { 0.0 }).collect();
    gaussian_blur(width, height, &mut sum, sigma);
    gaussian_blur(width, height, &mut weight, sigma);
    sum.par_iter_mut().zip(weight.par_iter()).zip(mask.par_iter()).for_each(|((s, &w), &m)| {
        *s = if m && w > 0.0 { *s / w } else { 0.0 };
    });
    sum
}

/// The Gaussian blur of `values` with the cells outside `mask` on the plane at 0 (as a solved relief meets
/// it), at every cell of the mask (0 elsewhere). Beyond the grid there is nothing: the blur is a mean over
/// the grid's cells (`G * (m v) / G * 1`), so a relief that runs off the grid's edge (a height map) keeps its
/// height there.
pub fn blur_on_plane(width: usize, height: usize, values: &[Real], mask: &[bool], sigma: Real) -> Vec<f32> {
    let mut sum: Vec<f32> = values.iter().zip(mask).map(|(&v, &m)| if m { v as f32 } else { 0.0 }).collect();
    gaussian_blur(width, height, &mut sum, sigma);
    let mut grid = vec![1.0f32; width * height];
    gaussian_blur(width, height, &mut grid, sigma);
    sum.par_iter_mut().zip(grid.par_iter()).zip(mask.par_iter()).for_each(|((s, &w), &m)| {
        *s = if m && w > 0.0 { *s / w } else { 0.0 };
    });
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    fn variance_of_impulse(sigma: Real) -> (Real, Real) {
        let n = 401;
        let mut v = vec![0.0f32; n];
        v[n / 2] = 1.0;
        Pass::new(sigma).apply(&mut v, &mut Vec::new());
        let total: Real = v.iter().map(|&x| x as Real).sum();
        let var: Real =
            v.iter().enumerate().map(|(i, &x)| x as Real * (i as Real - (n / 2) as Real).powi(2)).sum();
        (total, var / total)
    }

    #[test]
    fn a_blur_keeps_the_mass_and_has_the_asked_width() {
        for sigma in [0.5, 1.0, 2.0, 2.5, 3.0, 7.3, 20.0, 40.0] {
            let (total, var) = variance_of_impulse(sigma);
            assert!((total - 1.0).abs() < 1e-5, "σ = {sigma}: mass {total}");
            // Whole box radii: within 12 % of σ; the sampled kernel within 2 % (10 % under a cell, where its
            // truncation at 3σ shows).
            let rel = (var.sqrt() - sigma).abs() / sigma;
            let bound = if sigma < 1.0 {
                0.1
            } else if sigma <= BOX_SIGMA {
                0.02
            } else {
                0.12
            };
            assert!(rel < bound, "σ = {sigma}: {}", var.sqrt());
        }
    }

    #[test]
    fn the_two_dimensional_blur_is_separable_and_zero_beyond_the_grid() {
        let (w, h) = (70, 45);
        let mut v = vec![0.0f32; w * h];
        v[20 * w + 33] = 1.0;
        gaussian_blur(w, h, &mut v, 4.0);
        let mut row = vec![0.0f32; w];
        row[33] = 1.0;
        Pass::new(4.0).apply(&mut row, &mut Vec::new());
        let mut col = vec![0.0f32; h];
        col[20] = 1.0;
        Pass::new(4.0).apply(&mut col, &mut Vec::new());
        for i in 0..h {
            for j in 0..w {
                assert!((v[i * w + j] - row[j] * col[i]).abs() < 1e-6);
            }
        }
        // Mass near a corner leaks beyond the grid.
        let mut c = vec![0.0f32; w * h];
        c[0] = 1.0;
        gaussian_blur(w, h, &mut c, 4.0);
        let kept: f32 = c.iter().sum();
        assert!(kept < 0.5 && kept > 0.1, "{kept}");
    }

    #[test]
    fn the_blur_on_the_plane_falls_to_it_at_the_rim_and_not_at_the_grids_edge() {
        let (w, h) = (60, 40);
        let mask: Vec<bool> = (0..w * h).map(|k| (k % w) < 40).collect();
        let values: Vec<Real> = mask.iter().map(|&m| if m { 2.0 } else { -50.0 }).collect();
        let b = blur_on_plane(w, h, &values, &mask, 3.0);
        let at = |i: usize, j: usize| b[i * w + j];
        assert!((at(20, 0) - 2.0).abs() < 1e-5 && (at(0, 0) - 2.0).abs() < 1e-5, "the grid's edge");
        assert!((at(20, 39) - 1.0).abs() < 0.2, "half way down to the plane at the rim: {}", at(20, 39));
        assert!(at(20, 45) == 0.0, "outside the mask");
    }

    #[test]
    fn the_masked_mean_of_a_constant_is_the_constant_up_to_the_rim() {
        let (w, h) = (50, 40);
        let mask: Vec<bool> = (0..w * h).map(|k| (k % w) > 10 && (k / w) < 30).collect();
        let values: Vec<Real> = mask.iter().map(|&m| if m { 3.5 } else { -100.0 }).collect();
        let mean = masked_mean(w, h, &values, &mask, 6.0);
        for k in 0..w * h {
            let expected = if mask[k] { 3.5 } else { 0.0 };
            assert!((mean[k] - expected).abs() < 1e-5, "cell {k}: {}", mean[k]);
        }
    }
}
