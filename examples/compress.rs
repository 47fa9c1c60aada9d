//! Compares the compression methods on one relief at the same depth: the detail each keeps against linear
//! scaling, the cells that crossed the background plane, and the time.
//!
//! `cargo run --release --example compress -- RELIEF_DIR|HEIGHTMAP.png HEIGHT_MM DEPTH_MM [BASE_SIGMA_MM] [GAIN] [RIM]`
//! A relief folder is scaled so that its object is `HEIGHT_MM` tall; a height map gets `HEIGHT_MM` as its
//! width and a quarter of it as its uncompressed depth. Both are then compressed to `DEPTH_MM`.

use hollowface::compress::{CompressOptions, CompressionMethod, compress_to_depth};
use hollowface::solver::PoissonSolver;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 3,
        "usage: compress RELIEF_DIR|HEIGHTMAP.png HEIGHT_MM DEPTH_MM [BASE_SIGMA_MM] [GAIN] [RIM]"
    );
    let (size, depth): (f64, f64) = (args[1].parse()?, args[2].parse()?);
    let path = std::path::Path::new(&args[0]);
    let mut relief = if path.is_dir() {
        let (mut r, _) = hollowface::io::relief_dir::load_relief(path)?;
        let rows = (0..r.field.grid.height)
            .filter(|&i| (0..r.field.grid.width).any(|j| r.field.mask[r.field.grid.index(i, j)]))
            .count();
        let scale = size / (rows.max(2) - 1) as f64 / r.field.grid.cell_size;
        r.field.grid.cell_size *= scale;
        r.field.height.iter_mut().for_each(|h| *h *= scale);
        r
    } else {
        let image = hollowface::io::image::decode_grey(&std::fs::read(path)?)?;
        let cell = size / (image.width - 1) as f64;
        hollowface::print::height_map_relief(
            &image.samples,
            image.width,
            image.height,
            65535.0,
            size / 4.0,
            cell,
        )?
    };
    relief.field.albedo = None;
    let g = relief.field.grid;
    let (lo, hi) = relief.field.height_range();
    println!(
        "{}: {} × {} cells of {:.3} mm, depth {:.2} mm → {depth} mm",
        path.display(),
        g.width,
        g.height,
        g.cell_size,
        hi - lo
    );
    let base_sigma: Option<f64> = args.get(3).map(|s| s.parse()).transpose()?;
    let gain: Option<f64> = args.get(4).map(|s| s.parse()).transpose()?;
    let rim: Option<f64> = args.get(5).map(|s| s.parse()).transpose()?;
    for method in CompressionMethod::ALL {
        let mut solver = PoissonSolver::new();
        let mut options = CompressOptions::new(depth).with_method(method);
        if let Some(s) = base_sigma {
            options = options.with_base_sigma(s);
        }
        if let Some(k) = gain {
            options = options.with_detail_gain(k);
        }
        if let Some(k) = rim {
            options.detail.rim = k;
        }
        let t = Instant::now();
        let (out, r) = compress_to_depth(&relief, &options, &mut solver)?;
        if let Ok(dir) = std::env::var("SHADE_DIR") {
            // A grey shading of the result, lit from the upper left, to look at.
            let g = out.field.grid;
            let shade = hollowface::relief::painted_shading(&out.field);
            let grey: Vec<u8> = shade.iter().map(|c| (c[0].clamp(0.0, 1.0) * 255.0) as u8).collect();
            let png = hollowface::io::image::encode_grey8(g.width, g.height, &grey)?;
            std::fs::write(format!("{dir}/{}.png", method.name()), png)?;
        }
        println!(
            "{:>6}: detail retained {:.3} (gain {:.2}), depth {:.3} mm, β {:.3e}, {} solves, reversed {} ({:.3} %, base {:.3} %), plane crossings {}, {:.2} s",
            method.name(),
            r.detail_retained,
            r.detail_gain,
            r.depth,
            r.beta,
            r.solves,
            r.reversed_slopes,
            100.0 * r.reversed_share,
            100.0 * r.base_reversed_share,
            r.plane_crossings,
            t.elapsed().as_secs_f64()
        );
    }
    Ok(())
}
