use std::time::Instant;
fn main() {
    for (f, e) in [("hm1024.png", 0.001), ("hm2048.png", 0.001), ("hm2048.png", 0.0001)] {
        let bytes = std::fs::read(format!("/work/shared/data/relief/{f}")).unwrap();
        let t = Instant::now();
        let img = hollowface::io::image::decode_grey(&bytes).unwrap();
        let t_dec = t.elapsed();
        let relief =
            hollowface::print::height_map_relief(&img.samples, img.width, img.height, 65535.0, 10.0, 0.1)
                .unwrap();
        let t = Instant::now();
        let (solid, rep) = hollowface::solid::build_solid(
            &relief.field,
            &hollowface::solid::SolidOptions::new(e * 10.0, 2.0),
        )
        .unwrap();
        let t_solid = t.elapsed();
        let t = Instant::now();
        let z: Vec<f64> = relief.field.height.clone();
        let tin = hollowface::solid::triangulate(img.width, img.height, &z, e * 10.0, 1 << 24).unwrap();
        println!("tin alone {:?} {}", t.elapsed(), tin.triangles.len());
        let t = Instant::now();
        let c = hollowface::solid::check_solid(&solid.positions, &solid.triangles, 1e-12);
        let t_check = t.elapsed();
        let t = Instant::now();
        let stl = hollowface::io::stl::encode_stl(&solid).unwrap();
        println!(
            "{f} {e}: decode {t_dec:?} solid {t_solid:?} (check {t_check:?}) stl {:?}; {} tris {}",
            t.elapsed(),
            rep.triangle_count,
            c.is_valid() as u8 + stl.len() as u8 * 0
        );
    }
}
