//! Heat maps of per-cell values (the motion weight w, the bas-relief factor λ) as RGB pictures.

use crate::heightfield::Grid;
use crate::io::image::RgbImage;
use crate::math::Real;

/// A colour scale for [`heat_map`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorScale {
    /// Sequential, dark blue → teal → yellow (viridis-like), for values in [lo, hi] such as w.
    Sequential,
    /// Diverging, blue (lo) → white (middle) → red (hi), for signed values such as λ.
    Diverging,
}

const VIRIDIS: [[f32; 3]; 5] = [
    [0.267, 0.005, 0.329],
    [0.230, 0.322, 0.546],
    [0.128, 0.567, 0.551],
    [0.369, 0.789, 0.383],
    [0.993, 0.906, 0.144],
];
const DIVERGING: [[f32; 3]; 3] = [[0.230, 0.299, 0.754], [0.865, 0.865, 0.865], [0.706, 0.016, 0.150]];

fn ramp(stops: &[[f32; 3]], t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * (stops.len() - 1) as f32;
    let k = (t.floor() as usize).min(stops.len() - 2);
    let f = t - k as f32;
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = ((stops[k][c] * (1.0 - f) + stops[k + 1][c] * f) * 255.0).round() as u8;
    }
    out
}

/// The colour of a value on a scale from `lo` to `hi`.
pub fn color(scale: ColorScale, lo: Real, hi: Real, value: Real) -> [u8; 3] {
    let t = if hi > lo { ((value - lo) / (hi - lo)) as f32 } else { 0.5 };
    match scale {
        ColorScale::Sequential => ramp(&VIRIDIS, t),
        ColorScale::Diverging => ramp(&DIVERGING, t),
    }
}

/// Paints one value per cell (cells outside the mask are white), one pixel per cell.
pub fn heat_map(
    grid: &Grid,
    values: &[Real],
    mask: &[bool],
    scale: ColorScale,
    lo: Real,
    hi: Real,
) -> RgbImage {
    let pixels = values
        .iter()
        .zip(mask)
        .map(|(&v, &m)| if m { color(scale, lo, hi, v) } else { [255, 255, 255] })
        .collect();
    RgbImage { width: grid.width, height: grid.height, pixels }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_ends() {
        assert_eq!(color(ColorScale::Diverging, -1.0, 1.0, 1.0), [180, 4, 38]);
        assert_eq!(color(ColorScale::Diverging, -1.0, 1.0, -1.0), [59, 76, 192]);
        assert_eq!(color(ColorScale::Sequential, 0.0, 1.0, 2.0), [253, 231, 37]);
    }
}
