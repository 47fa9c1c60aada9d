//! Band-pass detail of a relief: how much fine shading detail its heights carry (DESIGN §4.5).
//!
//! The detail of a height field is the RMS, over its mask, of a difference of Gaussians of its heights,
//! `G_fine * h − G_coarse * h`, both as means over the mask ([`crate::blur::masked_mean`]), so that the step
//! from the relief down to the plane outside it is not counted as detail. The two widths are lengths in the
//! relief's units (mm once fitted to a profile), so the measure means the same at any grid resolution; by
//! default 0.5 mm and 2 mm, the features a print keeps and a raking light shows. The measure is linear in
//! the heights: the detail *retained* by a compression, its result's detail over that of the relief scaled
//! linearly to the same depth, is exactly 1 for linear scaling.
//!
//! Where the fine width is more than [`COARSEN_ABOVE`] cells, the measure is taken on cells merged 2 × 2
//! (repeatedly), which changes it by well under a percent and costs a quarter as much.

use crate::blur::masked_mean;
use crate::heightfield::HeightField;
use crate::math::Real;

/// The widths of the band, in the relief's units.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DetailBand {
    /// The fine Gaussian's σ (mm once fitted). Default value: 0.5.
    pub fine: Real,
    /// The coarse Gaussian's σ (mm once fitted). Default value: 2.
    pub coarse: Real,
}

impl Default for DetailBand {
    fn default() -> Self {
        DetailBand { fine: 0.5, coarse: 2.0 }
    }
}

/// The fine width in cells above which the measure merges cells 2 × 2 first.
pub const COARSEN_ABOVE: Real = 4.0;

impl DetailBand {
    /// The two widths in cells of side `cell_size`: the coarse one at least one cell and twice the fine one,
    /// so that the band is never empty on a coarse grid.
    pub fn in_cells(&self, cell_size: Real) -> (Real, Real) {
        let fine = (self.fine / cell_size).max(0.0);
        let coarse = (self.coarse / cell_size).max(2.0 * fine).max(1.0);
        (fine, coarse)
    }
}

/// The band-pass RMS of a height field's heights over its mask (0 for an empty mask).
pub fn band_pass_rms(field: &HeightField, band: &DetailBand) -> Real {
    let g = field.grid;
    let (mut w, mut h, mut cell) = (g.width, g.height, g.cell_size);
    let mut coarse: Option<(Vec<Real>, Vec<bool>)> = None;
    while band.fine / cell > COARSEN_ABOVE && w >= 4 && h >= 4 {
        let (heights, mask) = coarse.as_ref().map_or((&field.height[..], &field.mask[..]), |(a, b)| (a, b));
        let merged = merge_cells(w, h, heights, mask);
        (w, h, cell) = (w / 2, h / 2, cell * 2.0);
        coarse = Some(merged);
    }
    let (heights, mask) = coarse.as_ref().map_or((&field.height[..], &field.mask[..]), |(a, b)| (a, b));
    let (fine, wide) = band.in_cells(cell);
    let a = masked_mean(w, h, heights, mask, fine);
    let b = masked_mean(w, h, heights, mask, wide);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for ((&x, &y), &m) in a.iter().zip(&b).zip(mask) {
        if m {
            sum += ((x - y) as f64).powi(2);
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { (sum / n as f64).sqrt() }
}

/// The field's cells merged 2 × 2 (a last odd row or column dropped): the mean height of the masked cells
/// of each block, masked where at least half of them are.
fn merge_cells(w: usize, h: usize, heights: &[Real], mask: &[bool]) -> (Vec<Real>, Vec<bool>) {
    let (w2, h2) = (w / 2, h / 2);
    let mut out = vec![0.0; w2 * h2];
    let mut out_mask = vec![false; w2 * h2];
    for i in 0..h2 {
        for j in 0..w2 {
            let (mut s, mut n) = (0.0, 0);
            for (di, dj) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let k = (2 * i + di) * w + 2 * j + dj;
                if mask[k] {
                    s += heights[k];
                    n += 1;
                }
            }
            if n >= 2 {
                out[i * w2 + j] = s / n as Real;
                out_mask[i * w2 + j] = true;
            }
        }
    }
    (out, out_mask)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;

    fn ripples(cell: Real, amplitude: Real, wavelength: Real, size: Real) -> HeightField {
        let n = (size / cell) as usize;
        let grid = Grid { width: n, height: n, cell_size: cell, origin_x: 0.0, origin_y: size };
        let mut f = HeightField::empty(grid);
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (j as Real * cell, i as Real * cell);
                let k = i * n + j;
                f.mask[k] = true;
                f.height[k] = 10.0 + amplitude * (std::f64::consts::TAU * (x + 0.5 * y) / wavelength).sin();
            }
        }
        f
    }

    #[test]
    fn the_measure_is_linear_sees_ripples_in_the_band_and_not_a_plateau_and_does_not_depend_on_the_cell() {
        let band = DetailBand::default();
        let a = band_pass_rms(&ripples(0.1, 0.2, 4.0, 40.0), &band);
        let mut doubled = ripples(0.1, 0.2, 4.0, 40.0);
        doubled.height.iter_mut().for_each(|h| *h *= 2.0);
        let b = band_pass_rms(&doubled, &band);
        assert!(a > 0.02, "ripples of 4 mm are in the band: {a}");
        assert!((b / a - 2.0).abs() < 1e-4, "linear: {a} {b}");
        let plane = band_pass_rms(&ripples(0.1, 0.0, 4.0, 40.0), &band);
        assert!(plane < 1e-4 * a, "a plateau has no detail: {plane}");
        let far = band_pass_rms(&ripples(0.1, 0.2, 60.0, 40.0), &band);
        assert!(far < 0.1 * a, "a 60 mm wave is not detail: {far}");
        // The same surface on cells 4× smaller (merged twice for the measure): the same detail.
        let fine = band_pass_rms(&ripples(0.025, 0.2, 4.0, 40.0), &band);
        assert!((fine / a - 1.0).abs() < 0.03, "{a} vs {fine}");
    }
}
