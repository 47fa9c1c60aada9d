//! Colour quantisation: a few filament colours for an image (median cut, then k-means), deterministic.
//!
//! Median cut after Heckbert, *Color image quantization for frame buffer display* (SIGGRAPH 1982); the
//! palette is then refined by Lloyd's k-means iterations on the same weighted colours.
//! The image's colours are first binned at 5 bits per channel (each bin keeps the mean of its pixels),
//! so the work does not grow with the image beyond one pass over its pixels.

/// A palette of colours, the most used first.
#[derive(Clone, Debug, PartialEq)]
pub struct Palette {
    /// The colours, sRGB, 8 bits per channel; the first covers the most pixels.
    pub colours: Vec<[u8; 3]>,
}

/// A colour seen in the image: its mean (0 to 255 per channel) and how many pixels it stands for.
#[derive(Clone, Copy, Debug)]
struct Entry {
    colour: [f64; 3],
    weight: f64,
}

/// Lloyd iterations after the median cut.
const KMEANS_ROUNDS: usize = 10;

impl Palette {
    /// At most `count` colours (at least 1) for the pixels (sRGB, 8 bits per channel); fewer when the image
    /// has fewer distinct colours (after binning at 5 bits per channel). An empty image gives black.
    ///
    /// The same pixels always give the same palette.
    pub fn quantise(pixels: &[[u8; 3]], count: usize) -> Palette {
        let entries = histogram(pixels);
        if entries.is_empty() {
            return Palette { colours: vec![[0, 0, 0]] };
        }
        let mut centres = median_cut(&entries, count.max(1));
        let weights = kmeans(&entries, &mut centres);
        let mut order: Vec<usize> = (0..centres.len()).filter(|&k| weights[k] > 0.0).collect();
        // The most used first; ties by colour, so the order is total.
        order.sort_by(|&a, &b| weights[b].total_cmp(&weights[a]).then(rgb(centres[a]).cmp(&rgb(centres[b]))));
        let mut colours: Vec<[u8; 3]> = order.iter().map(|&k| rgb(centres[k])).collect();
        let mut seen = std::collections::HashSet::new();
        colours.retain(|c| seen.insert(*c));
        Palette { colours }
    }

    /// The index of the palette colour nearest to `colour` (RGB in 0 to 1), by squared distance in sRGB;
    /// the first of equally near ones.
    pub fn nearest(&self, colour: [f32; 3]) -> usize {
        let c = colour.map(|v| v as f64 * 255.0);
        let mut best = (f64::INFINITY, 0);
        for (k, p) in self.colours.iter().enumerate() {
            let d = distance2(c, p.map(f64::from));
            if d < best.0 {
                best = (d, k);
            }
        }
        best.1
    }
}

fn rgb(c: [f64; 3]) -> [u8; 3] {
    c.map(|v| v.round().clamp(0.0, 255.0) as u8)
}

fn distance2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum()
}

/// The non-empty 5-bit bins in bin order, each with the mean of its pixels.
fn histogram(pixels: &[[u8; 3]]) -> Vec<Entry> {
    let mut bins = vec![(0u64, [0u64; 3]); 1 << 15];
    for p in pixels {
        let k = ((p[0] as usize >> 3) << 10) | ((p[1] as usize >> 3) << 5) | (p[2] as usize >> 3);
        bins[k].0 += 1;
        for (sum, &v) in bins[k].1.iter_mut().zip(p) {
            *sum += v as u64;
        }
    }
    bins.iter()
        .filter(|(n, _)| *n > 0)
        .map(|&(n, sum)| Entry { colour: sum.map(|s| s as f64 / n as f64), weight: n as f64 })
        .collect()
}

/// The weighted mean of some entries.
fn mean(entries: &[Entry]) -> [f64; 3] {
    let total: f64 = entries.iter().map(|e| e.weight).sum();
    let mut m = [0.0; 3];
    for e in entries {
        for (m, c) in m.iter_mut().zip(e.colour) {
            *m += c * e.weight / total;
        }
    }
    m
}

/// The widest channel of some entries and its range.
fn widest(entries: &[Entry]) -> (usize, f64) {
    (0..3)
        .map(|ch| {
            let (lo, hi) = entries.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), e| {
                (lo.min(e.colour[ch]), hi.max(e.colour[ch]))
            });
            (ch, hi - lo)
        })
        .fold((0, -1.0), |best, c| if c.1 > best.1 { c } else { best })
}

/// Median cut: the box whose widest channel spans the most (times its pixel count) is split at its
/// weighted median along that channel, until there are `count` boxes or none can be split; their means.
fn median_cut(entries: &[Entry], count: usize) -> Vec<[f64; 3]> {
    let mut boxes: Vec<Vec<Entry>> = vec![entries.to_vec()];
    while boxes.len() < count {
        let score = |b: &Vec<Entry>| {
            if b.len() < 2 {
                return 0.0;
            }
            widest(b).1 * b.iter().map(|e| e.weight).sum::<f64>()
        };
        let Some((k, s)) =
            boxes.iter().map(score).enumerate().fold(None, |best: Option<(usize, f64)>, (k, s)| match best {
                Some((_, bs)) if bs >= s => best,
                _ => Some((k, s)),
            })
        else {
            break;
        };
        if s <= 0.0 {
            break;
        }
        let mut b = boxes.swap_remove(k);
        let (ch, _) = widest(&b);
        b.sort_by(|x, y| x.colour[ch].total_cmp(&y.colour[ch]));
        let half = b.iter().map(|e| e.weight).sum::<f64>() / 2.0;
        let (mut acc, mut cut) = (0.0, 1);
        for (i, e) in b.iter().enumerate() {
            acc += e.weight;
            if acc >= half {
                cut = (i + 1).clamp(1, b.len() - 1);
                break;
            }
        }
        let upper = b.split_off(cut);
        boxes.push(b);
        boxes.push(upper);
    }
    boxes.iter().map(|b| mean(b)).collect()
}

/// Lloyd's iterations on the weighted entries; a centre that loses all its entries keeps its place.
/// Returns the weight each centre holds at the end.
fn kmeans(entries: &[Entry], centres: &mut [[f64; 3]]) -> Vec<f64> {
    let nearest = |c: [f64; 3], centres: &[[f64; 3]]| {
        let mut best = (f64::INFINITY, 0);
        for (k, m) in centres.iter().enumerate() {
            let d = distance2(c, *m);
            if d < best.0 {
                best = (d, k);
            }
        }
        best.1
    };
    let mut weights = vec![0.0; centres.len()];
    for round in 0..=KMEANS_ROUNDS {
        let mut sums = vec![([0.0; 3], 0.0); centres.len()];
        for e in entries {
            let k = nearest(e.colour, centres);
            for (sum, c) in sums[k].0.iter_mut().zip(e.colour) {
                *sum += c * e.weight;
            }
            sums[k].1 += e.weight;
        }
        weights = sums.iter().map(|s| s.1).collect();
        if round == KMEANS_ROUNDS {
            break;
        }
        for (m, (s, w)) in centres.iter_mut().zip(&sums) {
            if *w > 0.0 {
                *m = s.map(|v| v / w);
            }
        }
    }
    weights
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distinct_colours_come_back_most_used_first() {
        // Three flat colours in 6, 3 and 1 pixels: three colours asked, those three.
        let mut pixels = vec![[200, 10, 10]; 6];
        pixels.extend([[10, 200, 10]; 3]);
        pixels.push([10, 10, 200]);
        let p = Palette::quantise(&pixels, 3);
        assert_eq!(p.colours, [[200, 10, 10], [10, 200, 10], [10, 10, 200]]);
        assert_eq!(p.nearest([0.1, 0.7, 0.1]), 1);
    }

    #[test]
    fn fewer_colours_than_asked_and_an_empty_image() {
        assert_eq!(Palette::quantise(&[[5, 5, 5]; 4], 8).colours, [[5, 5, 5]]);
        assert_eq!(Palette::quantise(&[], 4).colours, [[0, 0, 0]]);
    }

    #[test]
    fn a_gradient_splits_into_even_steps() {
        // A grey ramp in 4 colours: the centres spread over the range, in a stable order.
        let pixels: Vec<[u8; 3]> = (0..=255u8).map(|v| [v, v, v]).collect();
        let p = Palette::quantise(&pixels, 4);
        assert_eq!(p.colours.len(), 4);
        let mut greys: Vec<u8> = p.colours.iter().map(|c| c[0]).collect();
        greys.sort();
        for (g, expected) in greys.iter().zip([32, 96, 160, 224]) {
            assert!((*g as i32 - expected).abs() <= 8, "{greys:?}");
        }
        assert_eq!(Palette::quantise(&pixels, 4), p);
    }
}
