//! Measurement: on the built-in bunny at several resolutions, the occlusion jumps flagged (the plain slope
//! threshold against the rule that asks the neighbours to turn away) and the self-occlusion onsets of the
//! relief (one cell, and the angle at which 0.5 % of the object's visible area is hidden).
//!
//! `cargo run --release --example occlusion_figures -- 1024 2048 4096`

use hollowface::gradient::{GradientOptions, gradients};
use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::preview::occlusion_onset;
use hollowface::relief::{ReliefOptions, make_relief_owned};
use hollowface::solver::PoissonSolver;
use hollowface::weights::{WeightsOptions, solve_weights};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let animation = hollowface::demo::bunny_animation()?;
    let weights = solve_weights(&animation, &WeightsOptions::default())?;
    for arg in std::env::args().skip(1) {
        let resolution: usize = arg.parse()?;
        let options = RasterOptions::default().with_resolution(resolution);
        let (field, _, _) = rasterize(animation.rest(), &weights.values, &options)?;
        let plain = GradientOptions::default().with_continuation_ratio(1.0);
        let (_, old) = gradients(&field, &plain);
        for (name, gradient) in
            [("plain threshold", plain), ("neighbours turn away", GradientOptions::default())]
        {
            let mut options = ReliefOptions::default();
            options.gradient = gradient;
            let (relief, report) = make_relief_owned(field.clone(), &options, &mut PoissonSolver::new())?;
            let o = occlusion_onset(&relief.field);
            println!(
                "{resolution}² {name}: {} jumps ({} steep kept; plain threshold {}), depth {:.4}; onset yaw {:.2}° pitch {:.2}°, 0.5 % hidden from yaw {:.2}° (+{:.2} −{:.2}) pitch {:.2}° (+{:.2} −{:.2})",
                report.gradient.discontinuity_edges,
                report.gradient.steep_edges_kept,
                old.discontinuity_edges,
                report.depth,
                o.yaw_onset_degrees,
                o.pitch_onset_degrees,
                o.yaw_area_onset_degrees,
                o.yaw_positive_area_degrees,
                o.yaw_negative_area_degrees,
                o.pitch_area_onset_degrees,
                o.pitch_positive_area_degrees,
                o.pitch_negative_area_degrees,
            );
        }
    }
    Ok(())
}
