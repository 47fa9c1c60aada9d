//! An RGB texture image with bilinear, wrapping lookup.

/// An RGB8 image used as a diffuse texture; row 0 is the top of the image.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
}

impl Texture {
    /// A texture from its pixels (row-major, `width * height` entries), or `None` when the sizes disagree or are 0.
    pub fn new(width: usize, height: usize, rgb: Vec<[u8; 3]>) -> Option<Texture> {
        (width > 0 && height > 0 && rgb.len() == width * height).then_some(Texture { width, height, rgb })
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major from the top.
    pub fn pixels(&self) -> &[[u8; 3]] {
        &self.rgb
    }

    /// Bilinear lookup at texture coordinates (OBJ convention: v = 0 at the bottom).
    ///
    /// Coordinates outside [0, 1] repeat (tiling); the filter does not blend across the image's edges, so
    /// texture atlases do not bleed.
    ///
    /// Returns RGB in [0, 1]. Non-finite coordinates give the colour of the first pixel.
    pub fn sample(&self, u: f32, v: f32) -> [f32; 3] {
        let (u, v) = if u.is_finite() && v.is_finite() { (u, v) } else { (0.0, 1.0) };
        // Repeat outside [0, 1], keeping 1.0 itself at the right or top edge.
        let repeat = |t: f32| if (0.0..=1.0).contains(&t) { t } else { t - t.floor() };
        let x = repeat(u) * self.width as f32 - 0.5;
        let y = (1.0 - repeat(v)) * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let clamp = |i: f32, n: usize| (i.max(0.0) as usize).min(n - 1);
        let (xa, xb) = (clamp(x0, self.width), clamp(x0 + 1.0, self.width));
        let (ya, yb) = (clamp(y0, self.height), clamp(y0 + 1.0, self.height));
        let px = |x: usize, y: usize| self.rgb[y * self.width + x];
        let mut out = [0.0f32; 3];
        for (ch, o) in out.iter_mut().enumerate() {
            let top = px(xa, ya)[ch] as f32 * (1.0 - fx) + px(xb, ya)[ch] as f32 * fx;
            let bottom = px(xa, yb)[ch] as f32 * (1.0 - fx) + px(xb, yb)[ch] as f32 * fx;
            *o = (top * (1.0 - fy) + bottom * fy) / 255.0;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_centres_and_orientation() {
        // A 2×2 texture: top row red, green; bottom row blue, white.
        let tex = Texture::new(2, 2, vec![[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]).unwrap();
        assert_eq!(tex.sample(0.25, 0.75), [1.0, 0.0, 0.0]);
        assert_eq!(tex.sample(0.75, 0.75), [0.0, 1.0, 0.0]);
        assert_eq!(tex.sample(0.25, 0.25), [0.0, 0.0, 1.0]);
        assert_eq!(tex.sample(1.25, 1.75), [1.0, 0.0, 0.0]);
        // The corners do not blend across the edges.
        assert_eq!(tex.sample(0.0, 0.0), [0.0, 0.0, 1.0]);
        assert_eq!(tex.sample(1.0, 1.0), [0.0, 1.0, 0.0]);
    }
}
