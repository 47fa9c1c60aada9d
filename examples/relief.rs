//! Library use: an OBJ and its poses in, a relief folder and a relief OBJ out.
//!
//! `cargo run --release --example relief -- REST.obj POSE.obj [POSE.obj ...] OUT_DIR`

use hollowface::heightfield::{GridMeshOptions, RasterOptions, grid_to_mesh, rasterize};
use hollowface::io::obj::{encode_obj, load_obj, load_obj_positions};
use hollowface::io::output::OutputSet;
use hollowface::io::relief_dir::encode_relief;
use hollowface::mesh::{Animation, Pose};
use hollowface::relief::{ReliefOptions, make_relief};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<PathBuf> = std::env::args_os().skip(1).map(PathBuf::from).collect();
    if args.len() < 3 {
        eprintln!("usage: relief REST.obj POSE.obj [POSE.obj ...] OUT_DIR");
        std::process::exit(1);
    }
    let (rest_path, poses_paths, out_path) = (&args[0], &args[1..args.len() - 1], &args[args.len() - 1]);

    let (rest, warnings) = load_obj(rest_path)?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let mut poses = Vec::new();
    for p in poses_paths {
        poses.push(Pose { name: p.display().to_string(), positions: load_obj_positions(p)? });
    }
    let animation = Animation::new(rest, poses)?;

    let weights = solve_weights(&animation, &WeightsOptions::default())?;
    for pose in &weights.report.poses {
        println!("{}: turns {:.1}° about {:?}", pose.name, pose.angle_degrees, pose.axis);
    }
    let (field, raster, _) = rasterize(animation.rest(), &weights.values, &RasterOptions::default())?;
    println!("grid {}×{}, {} cells covered", raster.width, raster.height, raster.covered_cells);
    let (relief, report) = make_relief(&field, &ReliefOptions::default(), &mut PoissonSolver::new())?;
    println!(
        "relief depth {:.3}, λ in [{:.2}, {:.2}], {} solver iterations",
        report.depth, report.lambda_range[0], report.lambda_range[1], report.solver.iterations
    );

    let mut out = OutputSet::folder(out_path, "example")?;
    let source = serde_json::json!({ "mesh": rest_path.display().to_string() });
    for (name, bytes) in encode_relief(&relief, "source", source, serde_json::json!({}))? {
        out.write(&name, &bytes)?;
    }
    let mesh = grid_to_mesh(&relief.field, &GridMeshOptions::default())?;
    out.write("relief.obj", encode_obj(&mesh, "relief", None).as_bytes())?;
    out.commit()?;
    println!("written {}", out_path.display());
    Ok(())
}
