//! Reference-image comparison (after resvg's test suite): per-channel threshold, count of differing pixels,
//! and on failure an expected | difference | actual strip in `tests/diffs/`. `MAKE_REF=1` rewrites the
//! references instead of comparing.

use hollowface::io::image::{RgbImage, decode_picture, encode_rgb8};
use std::path::PathBuf;

/// A channel differing by more than this counts as a differing pixel.
pub const CHANNEL_THRESHOLD: u8 = 12;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests")
}

/// Compares an image with `tests/golden/png/<stage>/<case>.png`; at most `max_fraction` of the pixels may
/// differ by more than [`CHANNEL_THRESHOLD`] in a channel.
pub fn check_png(stage: &str, case: &str, actual: &RgbImage, max_fraction: f64) {
    let path = root().join("golden").join("png").join(stage).join(format!("{case}.png"));
    if std::env::var_os("MAKE_REF").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, encode_rgb8(actual).unwrap()).unwrap();
        eprintln!("wrote the reference {}", path.display());
        return;
    }
    let bytes = std::fs::read(&path).unwrap_or_else(|_| {
        panic!("missing reference {} (run the tests with MAKE_REF=1 to create it)", path.display())
    });
    let expected = decode_picture(&bytes).unwrap();
    let same_size = (expected.width, expected.height) == (actual.width, actual.height);
    let differing = if same_size {
        expected
            .pixels
            .iter()
            .zip(&actual.pixels)
            .filter(|(a, b)| (0..3).any(|c| a[c].abs_diff(b[c]) > CHANNEL_THRESHOLD))
            .count()
    } else {
        usize::MAX
    };
    let allowed = (max_fraction * actual.pixels.len() as f64) as usize;
    if differing > allowed {
        let diffs = root().join("diffs");
        std::fs::create_dir_all(&diffs).unwrap();
        let strip = diff_strip(&expected, actual);
        let out = diffs.join(format!("{stage}-{case}.png"));
        std::fs::write(&out, encode_rgb8(&strip).unwrap()).unwrap();
        // The three parts also on their own, for image viewers that compare files.
        let third = |k: usize| RgbImage {
            width: strip.width / 3,
            height: strip.height,
            pixels: (0..strip.height)
                .flat_map(|y| {
                    strip.pixels[y * strip.width + k * strip.width / 3..][..strip.width / 3].to_vec()
                })
                .collect(),
        };
        for (k, part) in ["expected", "diff", "actual"].iter().enumerate() {
            std::fs::write(diffs.join(format!("{stage}-{case}.{part}.png")), encode_rgb8(&third(k)).unwrap())
                .unwrap();
        }
        panic!(
            "{stage}/{case}: {} pixels differ (at most {allowed} allowed); expected | difference | actual written to {}",
            if same_size { differing.to_string() } else { "all (size differs)".into() },
            out.display()
        );
    }
}

fn diff_strip(expected: &RgbImage, actual: &RgbImage) -> RgbImage {
    let (w, h) = (expected.width.max(actual.width), expected.height.max(actual.height));
    let mut out = RgbImage { width: 3 * w, height: h, pixels: vec![[255; 3]; 3 * w * h] };
    let at = |img: &RgbImage, x: usize, y: usize| {
        (x < img.width && y < img.height).then(|| img.pixels[y * img.width + x])
    };
    for y in 0..h {
        for x in 0..w {
            let (e, a) = (at(expected, x, y), at(actual, x, y));
            if let Some(e) = e {
                out.pixels[y * 3 * w + x] = e;
            }
            let d = match (e, a) {
                (Some(e), Some(a)) => {
                    let m = (0..3).map(|c| e[c].abs_diff(a[c])).max().unwrap_or(0);
                    if m > CHANNEL_THRESHOLD { [255, 0, 0] } else { [m * 4, m * 4, m * 4] }
                }
                _ => [255, 0, 255],
            };
            out.pixels[y * 3 * w + w + x] = d;
            if let Some(a) = a {
                out.pixels[y * 3 * w + 2 * w + x] = a;
            }
        }
    }
    out
}
