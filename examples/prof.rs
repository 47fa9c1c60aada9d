use std::time::Instant;
fn main() {
    for (f, e) in [("hm1024.png", 0.001), ("hm2048.png", 0.001), ("hm2048.png", 0.0001)] {
        let bytes = std::fs::read(format!("/work/shared/data/relief/{f}")).unwrap();
        let img = hollowface::io::image::decode_grey(&bytes).unwrap();
        let z: Vec<f64> = img.samples.iter().map(|&v| v as f64 / 65535.0).collect();
        let (lo, hi) = z.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let t = Instant::now();
        let tin = hollowface::solid::triangulate(img.width, img.height, &z, e * (hi - lo), 1 << 24).unwrap();
        let (w, h) = ((img.width - 1) as f64, (img.height - 1) as f64);
        let m = tin.vertices.iter().filter(|v| v[0] == 0.0 || v[1] == 0.0 || v[0] == w || v[1] == h).count();
        println!(
            "{f} {e}: {} triangles, {} boundary vertices, err {:.2e}, {:?}; border min {:.3}",
            tin.triangles.len(),
            m,
            tin.max_error / (hi - lo),
            t.elapsed(),
            (0..img.width).map(|x| z[x]).fold(1.0, f64::min)
        );
    }
}
