//! The relief stage (eqs. 3–5): exactness of the integration and its invariants.

use hollowface::gradient::{GradientOptions, divergence, gradients, scale_by_lambda};
use hollowface::heightfield::{Grid, HeightField, RasterOptions, rasterize};
use hollowface::relief::{Relief, ReliefMode, ReliefOptions, lambda_field, make_relief};
use hollowface::solver::{PoissonSolver, apply_operator};
use hollowface::weights::{WeightsOptions, solve_weights};

/// A masked field: an ellipse covering about 60 % of the grid, and a smooth bump whose support lies inside
/// a smaller ellipse, so no edge of the field is a discontinuity. `weight(x, y)` sets w per cell.
fn ellipse_field(width: usize, height: usize, weight: &dyn Fn(f64, f64) -> f64) -> HeightField {
    let grid = Grid {
        width,
        height,
        cell_size: 0.5,
        origin_x: -(width as f64) * 0.25,
        origin_y: height as f64 * 0.25,
    };
    // π a b = 0.6 × the grid area (0.5 w × 0.5 h).
    let (a, b) = (0.2185 * width as f64, 0.2185 * height as f64);
    let mut f = HeightField::empty(grid);
    for i in 0..height {
        for j in 0..width {
            let (x, y) = grid.center(i, j);
            let k = grid.index(i, j);
            let r2 = (x / a).powi(2) + (y / b).powi(2);
            f.mask[k] = r2 < 1.0;
            if f.mask[k] {
                let q = (x / (0.8 * a)).powi(2) + (y / (0.8 * b)).powi(2);
                f.height[k] = if q < 1.0 { 4.0 * (1.0 - 1.0 / (1.0 - q)).exp() } else { 0.0 };
                f.height[k] += if q < 1.0 { 0.5 * (x * 0.3).cos() * (1.0 - q).powi(3) } else { 0.0 };
                f.weight[k] = weight(x, y);
            }
        }
    }
    f
}

fn solve(field: &HeightField, mode: ReliefMode, tolerance: f64) -> Relief {
    let options = ReliefOptions::default().with_mode(mode).with_tolerance(tolerance);
    make_relief(field, &options, &mut PoissonSolver::new()).unwrap().0
}

/// Checks `relief = sign · source` to `1e-6` of the depth range.
fn check_scaled(field: &HeightField, relief: &Relief, sign: f64) {
    let (lo, hi) = field.height_range();
    let max =
        field.height.iter().zip(&relief.field.height).map(|(a, b)| (sign * a - b).abs()).fold(0.0, f64::max);
    assert!(max <= 1e-6 * (hi - lo), "max error {max} of range {}", hi - lo);
}

#[test]
fn coverage_is_about_sixty_percent() {
    let f = ellipse_field(128, 96, &|_, _| 0.0);
    let c = f.masked_count() as f64 / f.grid.cell_count() as f64;
    assert!((0.55..0.65).contains(&c), "{c}");
}

#[test]
fn lambda_one_gives_back_the_source() {
    for (w, h) in [(64, 64), (128, 96), (97, 131)] {
        let f = ellipse_field(w, h, &|_, _| 0.0);
        check_scaled(&f, &solve(&f, ReliefMode::Object, 1e-12), 1.0);
    }
}

#[test]
fn lambda_minus_one_gives_the_hollow_mask() {
    let f = ellipse_field(128, 96, &|_, _| 1.0);
    check_scaled(&f, &solve(&f, ReliefMode::Object, 1e-12), -1.0);
    check_scaled(&f, &solve(&f, ReliefMode::Flat, 1e-12), -1.0);
}

#[test]
fn flat_mode_with_no_motion_is_the_plane() {
    let f = ellipse_field(80, 80, &|_, _| 0.0);
    let r = solve(&f, ReliefMode::Flat, 1e-8);
    assert!(r.field.height.iter().all(|&h| h == 0.0));
}

#[test]
fn mirror_symmetric_input_gives_mirror_symmetric_output() {
    let (w, h) = (128, 90);
    let f = ellipse_field(w, h, &|x, _| hollowface::math::smoothstep(2.0, 10.0, x.abs()));
    let r = solve(&f, ReliefMode::Object, 1e-10);
    let (lo, hi) = r.field.height_range();
    for i in 0..h {
        for j in 0..w {
            let a = r.field.height[i * w + j];
            let b = r.field.height[i * w + (w - 1 - j)];
            assert!((a - b).abs() <= 1e-7 * (hi - lo), "({i}, {j}): {a} vs {b}");
        }
    }
}

#[test]
fn zero_outside_the_mask_and_residual_met() {
    let f = ellipse_field(150, 100, &|x, y| hollowface::math::smoothstep(-5.0, 5.0, x + 0.3 * y));
    for tolerance in [1e-6, 1e-8, 1e-10] {
        let options = ReliefOptions::default().with_tolerance(tolerance);
        let (r, report) = make_relief(&f, &options, &mut PoissonSolver::new()).unwrap();
        assert!(r.field.height.iter().zip(&f.mask).all(|(&h, &m)| m || h == 0.0));
        // Recompute the residual independently of the solver.
        let lambda = lambda_field(&f, ReliefMode::Object);
        let (mut g, _) = gradients(&f, &options.gradient);
        scale_by_lambda(&f.grid, &mut g, &lambda);
        let b = divergence(&f.grid, &f.mask, &g);
        let mut ax = vec![0.0; b.len()];
        apply_operator(f.grid.width, f.grid.height, &f.mask, None, &r.field.height, &mut ax);
        let num: f64 = b.iter().zip(&ax).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
        let den: f64 = b.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(num / den <= tolerance * 1.0001, "residual {} for tolerance {tolerance}", num / den);
        assert!(report.solver.relative_residual <= tolerance);
        assert!(report.lambda_range[0] < -0.99 && report.lambda_range[1] > 0.99);
    }
}

#[test]
fn occlusion_jumps_are_flattened() {
    // A step of height 10 across a column inside the mask: an occluding edge.
    let mut f = ellipse_field(64, 64, &|_, _| 0.0);
    for k in 0..f.height.len() {
        if f.mask[k] && k % 64 >= 32 {
            f.height[k] += 10.0;
        }
    }
    let options = ReliefOptions::default();
    let (r, report) = make_relief(&f, &options, &mut PoissonSolver::new()).unwrap();
    // One jump edge per row the step crosses (the ellipse spans about 28 of the 64 rows).
    let rows = (0..64).filter(|i| f.mask[i * 64 + 31] && f.mask[i * 64 + 32]).count();
    assert_eq!(report.gradient.discontinuity_edges, rows);
    assert!(report.depth < 5.0, "the step is gone: depth {}", report.depth);
    assert!(r.field.max_slope() < options.gradient.discontinuity_slope);
}

#[test]
fn a_steep_smooth_ramp_keeps_its_slope() {
    // A mesa 12 high whose smooth rim (a tanh over about 3 units, 6 cells of 0.5) at radius 8 rises with
    // slopes up to 8: steeper than the threshold, but continuous, so λ ≡ 1 gives it back exactly.
    let mut f = ellipse_field(96, 96, &|_, _| 0.0);
    let g = f.grid;
    for i in 0..g.height {
        for j in 0..g.width {
            let (x, y) = g.center(i, j);
            let r = (x * x + y * y).sqrt();
            f.height[g.index(i, j)] += 6.0 * (1.0 - ((r - 8.0) / 0.75).tanh());
        }
    }
    let r = solve(&f, ReliefMode::Object, 1e-12);
    let options = ReliefOptions::default();
    let (_, report) = make_relief(&f, &options, &mut PoissonSolver::new()).unwrap();
    assert_eq!(report.gradient.discontinuity_edges, 0, "{:?}", report.gradient);
    assert!(report.gradient.steep_edges_kept > 0, "the ramp must be steeper than the threshold");
    check_scaled(&f, &r, 1.0);
    assert!(r.field.max_slope() > 7.0, "the ramp keeps its slope: {}", r.field.max_slope());
}

#[test]
fn the_jump_count_follows_the_outline_on_the_bunny() {
    // The built-in bunny's jumps (its ears and head in front of its body) form lines: doubling the
    // resolution doubles their edges (2,222 → 4,844 → 10,825 from 1024² to 4096²; × 2.6 from 512², where
    // some jumps are still a few cells wide). The plain threshold also flags its steep rims, an area that
    // quadruples (17,101 → 68,223 → 271,939).
    let animation = hollowface::demo::bunny_animation().unwrap();
    let w = solve_weights(&animation, &WeightsOptions::default()).unwrap().values;
    let count = |resolution: usize, options: &GradientOptions| {
        let raster = RasterOptions::default().with_resolution(resolution);
        let (field, _, _) = rasterize(animation.rest(), &w, &raster).unwrap();
        gradients(&field, options).1
    };
    let (a, b) = (count(1024, &GradientOptions::default()), count(2048, &GradientOptions::default()));
    let growth = b.discontinuity_edges as f64 / a.discontinuity_edges as f64;
    assert!(a.discontinuity_edges > 100, "{a:?}");
    assert!((1.8..2.4).contains(&growth), "{a:?} → {b:?}: × {growth}");
    let plain = GradientOptions::default().with_continuation_ratio(1.0);
    let (pa, pb) = (count(1024, &plain), count(2048, &plain));
    assert!(pb.discontinuity_edges as f64 > 3.5 * pa.discontinuity_edges as f64, "{pa:?} → {pb:?}");
}
