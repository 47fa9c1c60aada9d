//! Placing a face space on a surface without landmarks or vertex correspondence: any face mesh, in any
//! vertex order, resolution or crop.
//!
//! The face space's mean is rendered as seen by the relief's viewer (its triangles that face +z, on a grid
//! over its own outline; where it turns away, slope above 1.5, it is left out), and the
//! render's **slopes** are compared with the surface's over a set of scales, rolls about the view axis and
//! translations ([`search_placement`]): a similarity turns slopes with the roll and keeps their size, and
//! neither the height offset nor the smooth bend of a relief's perceived surface Ŝ (the source bent by its
//! flattened outline, tens of millimetres on the Surrey smile example) changes them much, while the face's
//! features (nose, eyes, mouth) fix scale and place. Each point's squared slope difference is capped (a
//! crop's edge or a flattened mouth does not decide), and a point off the surface costs a fifth of the cap,
//! so that the face does not hang off the surface, nor shrink into it (a shrunk face's slopes do not
//! match). At least [`SearchOptions::min_coverage`] of the render must land on the surface. The best
//! candidates are refined by a pattern search; the height fit ([`crate::face::project::fit_face_space`],
//! with a quadratic bend of the surface beside the face) then refines the pose with the scale kept within
//! [`SearchOptions::scale_tolerance`] of the search's.
//!
//! [`is_instance`] tells whether a mesh really is an instance of the face space (its vertices the face
//! space's, one for one): the same vertex count, the same triangles, and positions within a tenth of the
//! face's size of the mean after a similarity.

use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;

use super::align::{Similarity, umeyama};
use super::error::{FaceSpaceError, arg_err};
use super::space::FaceSpace;
use crate::heightfield::{Grid, depth_onto};
use crate::math::{Real, Vec3};

/// Settings of [`search_placement`].
#[derive(Clone, Debug)]
pub struct SearchOptions {
    /// Scales tried, relative to the ratio of the surface's and the render's sizes (square roots of their
    /// outline areas). Default `[0.35, 3.0]`: a crop of a face makes the surface smaller than the face, a
    /// scan with hair, neck or shoulders larger.
    pub scale_span: [Real; 2],
    /// Scales per octave (default 4).
    pub scales_per_octave: usize,
    /// Rolls about the view axis, in degrees (default −20, 0, 20).
    pub rolls_deg: Vec<Real>,
    /// Translations per side of the surface's bounding box (default 25).
    pub translation_steps: usize,
    /// Fraction of the render's points that must fall on the surface (default 0.3).
    pub min_coverage: Real,
    /// The cap of a point's slope mismatch (the length of the difference of the slopes; default 1).
    pub cap: Real,
    /// The scale may move by this factor from the search's during the fit (default 1.25).
    pub scale_tolerance: Real,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            scale_span: [0.35, 3.0],
            scales_per_octave: 4,
            rolls_deg: vec![-20.0, 0.0, 20.0],
            translation_steps: 25,
            min_coverage: 0.3,
            cap: 1.0,
            scale_tolerance: 1.4,
        }
    }
}

/// What [`search_placement`] found.
#[derive(Clone, Debug)]
pub struct Placement {
    /// Face space → surface.
    pub transform: Similarity,
    /// RMS slope mismatch of the render's points on the surface (each capped at [`SearchOptions::cap`]).
    pub mismatch: Real,
    /// Fraction of the render's points on the surface.
    pub coverage: Real,
    /// The range the fit's scale is kept in.
    pub scale_range: [Real; 2],
    /// Candidates scored.
    pub candidates: usize,
}

/// What a render point off the surface costs, as a fraction of the cap (measured on the Surrey mean,
/// its front crop and eos' reference mesh at 256²: at 0.5 a crop's face shrank to a quarter; at 0 a whole
/// head's grew by 1.9 with only its middle on the surface; at 0.2 all three land within 5 % of their scale).
const OFF_SURFACE_COST: Real = 0.2;

/// The steepest slope of the render that [`front_points`] keeps (a normal within about 56° of the view).
const MAX_FRONT_SLOPE: Real = 1.5;

/// Points of the mean face's render from +z (the relief's viewer) where it faces the viewer (slope up to
/// 1.5), about `count` of them, evenly spread, in the face space's frame.
/// Each point is `[x, y, z, ∂z/∂x, ∂z/∂y]`.
pub fn front_points(vertices: &[[Real; 3]], triangles: &[[u32; 3]], count: usize) -> Vec<[Real; 5]> {
    let Some((lo, hi)) = super::align::bounding_box(vertices) else { return Vec::new() };
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    if !(w > 0.0 && h > 0.0) {
        return Vec::new();
    }
    // About 2.5 × count cells over the bounding box (the outline covers less), then thinned to `count`.
    let cell = (w * h / (2.5 * count.max(1) as Real)).sqrt();
    let grid = Grid {
        width: (w / cell).ceil() as usize + 1,
        height: (h / cell).ceil() as usize + 1,
        cell_size: cell,
        origin_x: lo[0] - 0.5 * cell,
        origin_y: hi[1] + 0.5 * cell,
    };
    let positions: Vec<Vec3> = vertices.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
    let depth = depth_onto(&grid, &positions, &super::prior::facing_viewer(&positions, triangles));
    // Only where the face turns towards the viewer: its sides seen edge-on (the cheeks' outline, the ears)
    // are where a relief flattens the source's slopes, so they would pull the scale.
    let max_slope2 = MAX_FRONT_SLOPE * MAX_FRONT_SLOPE;
    let mut out = Vec::new();
    for i in 1..grid.height.saturating_sub(1) {
        for j in 1..grid.width.saturating_sub(1) {
            let at = |r: usize, c: usize| depth[grid.index(r, c)];
            let (z, l, r, u, d) = (at(i, j), at(i, j - 1), at(i, j + 1), at(i - 1, j), at(i + 1, j));
            if [z, l, r, u, d].iter().all(|v| v.is_finite()) {
                // Rows run down, y up: the row above is the larger y.
                let (gx, gy) = ((r - l) / (2.0 * cell), (u - d) / (2.0 * cell));
                if gx * gx + gy * gy <= max_slope2 {
                    let (x, y) = grid.center(i, j);
                    out.push([x, y, z, gx, gy]);
                }
            }
        }
    }
    let stride = out.len().div_ceil(count.max(1)).max(1);
    out.into_iter().step_by(stride).collect()
}

/// A candidate pose: scale, roll (radians), and where the render's centre goes.
#[derive(Clone, Copy, Debug)]
struct Pose {
    log_scale: Real,
    roll: Real,
    at: [Real; 2],
}

struct Scorer<'a, F> {
    points: &'a [[Real; 5]],
    centre: [Real; 2],
    /// The step of the surface's slopes (central differences).
    step: Real,
    height: &'a F,
    cap2: Real,
    min_coverage: Real,
}

impl<F: Fn(Real, Real) -> Option<Real> + Sync> Scorer<'_, F> {
    /// The similarity of a pose, with the vertical offset `tz`.
    fn similarity(&self, p: &Pose, tz: Real) -> Similarity {
        let s = p.log_scale.exp();
        let rotation =
            Matrix3::new(p.roll.cos(), -p.roll.sin(), 0.0, p.roll.sin(), p.roll.cos(), 0.0, 0.0, 0.0, 1.0);
        let c = rotation * Vector3::new(self.centre[0], self.centre[1], 0.0) * s;
        Similarity { scale: s, rotation, translation: Vector3::new(p.at[0] - c.x, p.at[1] - c.y, tz) }
    }
    /// `(mean capped squared mismatch, tz, coverage)`, `None` below the coverage.
    fn score(&self, p: &Pose, points: &[[Real; 5]]) -> Option<(Real, Real, Real)> {
        let t = self.similarity(p, 0.0);
        // The slopes: a similarity turns them with the roll and keeps their size, and neither the height
        // offset nor a smooth bend of the surface changes them much (the perceived surface is the source
        // bent by its flattened outline), while the face's features (nose, eyes, mouth) fix scale and place.
        let e = self.step;
        let (cos, sin) = (p.roll.cos(), p.roll.sin());
        let mut offsets = Vec::with_capacity(points.len());
        let mut cost = 0.0;
        for q in points {
            let m = t.apply([q[0], q[1], q[2]]);
            let h = |dx: Real, dy: Real| (self.height)(m[0] + dx, m[1] + dy).filter(|h| h.is_finite());
            let (Some(h0), Some(l), Some(r), Some(d), Some(u)) =
                (h(0.0, 0.0), h(-e, 0.0), h(e, 0.0), h(0.0, -e), h(0.0, e))
            else {
                continue;
            };
            let (gx, gy) = ((r - l) / (2.0 * e), (u - d) / (2.0 * e));
            let (mx, my) = (cos * q[3] - sin * q[4], sin * q[3] + cos * q[4]);
            cost += ((gx - mx).powi(2) + (gy - my).powi(2)).min(self.cap2);
            offsets.push(h0 - m[2]);
        }
        let coverage = offsets.len() as Real / points.len().max(1) as Real;
        if offsets.len() < 8 || coverage < self.min_coverage {
            return None;
        }
        // A point off the surface costs half the cap: a face that hangs off the surface is worse than one
        // on it, but a crop may leave part of the face without a surface.
        let off = (points.len() - offsets.len()) as Real;
        let cost = (cost + OFF_SURFACE_COST * self.cap2 * off) / points.len() as Real;
        let mid = offsets.len() / 2;
        let tz = *offsets.select_nth_unstable_by(mid, Real::total_cmp).1;
        Some((cost, tz, coverage))
    }
    /// A pattern search from a pose: each parameter stepped both ways, steps halved when nothing improves.
    fn refine(&self, mut p: Pose, mut best: Real, steps: [Real; 4]) -> (Pose, Real) {
        let mut steps = steps;
        for _ in 0..6 {
            let mut improved = true;
            while improved {
                improved = false;
                for k in 0..4 {
                    for sign in [-1.0, 1.0] {
                        let mut q = p;
                        match k {
                            0 => q.log_scale += sign * steps[0],
                            1 => q.roll += sign * steps[1],
                            2 => q.at[0] += sign * steps[2],
                            _ => q.at[1] += sign * steps[3],
                        }
                        if let Some((c, _, _)) = self.score(&q, self.points)
                            && c < best * (1.0 - 1e-9)
                        {
                            (p, best, improved) = (q, c, true);
                        }
                    }
                }
            }
            steps = steps.map(|s| 0.5 * s);
        }
        (p, best)
    }
}

/// Searches the pose of the face space's mean on a surface: `height(x, y)` its heights (`None` off it),
/// `surface` points of it (for its extent). See the module's documentation.
pub fn search_placement<F: Fn(Real, Real) -> Option<Real> + Sync>(
    space: &FaceSpace,
    height: &F,
    surface: &[[Real; 3]],
    options: &SearchOptions,
) -> Result<Placement, FaceSpaceError> {
    let front = front_points(&space.mean_vertices(), &space.triangles, 1500);
    let (Some((ml, mh)), Some((tl, th))) = (
        super::align::bounding_box(&front.iter().map(|q| [q[0], q[1], q[2]]).collect::<Vec<_>>()),
        super::align::bounding_box(surface),
    ) else {
        return Err(arg_err(
            "the face space's mean shows nothing from the front (+z), or the surface is empty",
        ));
    };
    let model_area = (mh[0] - ml[0]) * (mh[1] - ml[1]);
    let target_area = (th[0] - tl[0]) * (th[1] - tl[1]);
    if !(model_area > 0.0 && target_area > 0.0) {
        return Err(arg_err("the face space's front or the surface has no extent"));
    }
    let ratio = (target_area / model_area).sqrt();
    let centre = [0.5 * (ml[0] + mh[0]), 0.5 * (ml[1] + mh[1])];
    let coarse: Vec<[Real; 5]> = front.iter().step_by(front.len().div_ceil(300).max(1)).copied().collect();
    let scorer = Scorer {
        points: &front,
        centre,
        step: 0.004 * target_area.sqrt(),
        height,
        cap2: options.cap * options.cap,
        min_coverage: options.min_coverage,
    };
    // The candidates: scales × rolls × translations of the render's centre over the surface's box.
    let per_octave = options.scales_per_octave.max(1) as Real;
    let [lo, hi] = options.scale_span.map(|s| s.max(1e-6).log2() * per_octave);
    let scales: Vec<Real> = (lo.floor() as i64..=hi.ceil() as i64)
        .map(|k| ratio.ln() + k as Real / per_octave * 2f64.ln())
        .collect();
    let n = options.translation_steps.max(2);
    let step = [(th[0] - tl[0]) / (n - 1) as Real, (th[1] - tl[1]) / (n - 1) as Real];
    let mut poses = Vec::new();
    for &log_scale in &scales {
        for &roll in &options.rolls_deg {
            for i in 0..n {
                for j in 0..n {
                    let at = [tl[0] + i as Real * step[0], tl[1] + j as Real * step[1]];
                    poses.push(Pose { log_scale, roll: roll.to_radians(), at });
                }
            }
        }
    }
    let mut scored: Vec<(Real, Pose)> =
        poses.par_iter().filter_map(|p| scorer.score(p, &coarse).map(|(c, _, _)| (c, *p))).collect();
    if scored.is_empty() {
        return Err(arg_err(format!(
            "no pose of the face space puts {:.0} % of its front on the surface",
            100.0 * options.min_coverage
        )));
    }
    scored.sort_by(|a, b| a.0.total_cmp(&b.0));
    // The best few, each at least a grid step or a scale step from the better ones, refined on every point.
    let mut starts: Vec<Pose> = Vec::new();
    for (_, p) in &scored {
        let apart = |q: &Pose| {
            (p.log_scale - q.log_scale).abs() > 0.5 / per_octave
                || (p.at[0] - q.at[0]).abs() > 1.5 * step[0]
                || (p.at[1] - q.at[1]).abs() > 1.5 * step[1]
        };
        if starts.iter().all(apart) {
            starts.push(*p);
        }
        if starts.len() == 6 {
            break;
        }
    }
    let steps = [0.5 / per_octave * 2f64.ln(), 5f64.to_radians(), 0.5 * step[0], 0.5 * step[1]];
    let refined: Vec<(Pose, Real)> = starts
        .par_iter()
        .filter_map(|p| scorer.score(p, &front).map(|(c, _, _)| scorer.refine(*p, c, steps)))
        .collect();
    let (pose, _) = refined
        .into_iter()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| arg_err("no refined pose keeps the face space on the surface"))?;
    let (cost, tz, coverage) =
        scorer.score(&pose, &front).ok_or_else(|| arg_err("the refined pose left the surface"))?;
    let transform = scorer.similarity(&pose, tz);
    let s = transform.scale;
    let tol = options.scale_tolerance.max(1.0);
    Ok(Placement {
        transform,
        mismatch: cost.sqrt(),
        coverage,
        scale_range: [s / tol, s * tol],
        candidates: poses.len(),
    })
}

/// Whether a mesh is an instance of the face space, vertex for vertex: the same vertex count, the same
/// triangles (in any order, each in any rotation of its corners), and positions within a tenth of the face's
/// size of the mean after a similarity (a sculpted or scaled instance passes, vertices in another order do
/// not).
pub fn is_instance(space: &FaceSpace, positions: &[[Real; 3]], triangles: &[[u32; 3]]) -> bool {
    if positions.len() != space.vertex_count() || triangles.len() != space.triangles.len() {
        return false;
    }
    let canonical = |t: &[u32; 3]| {
        let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
        [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
    };
    let mut a: Vec<[u32; 3]> = triangles.iter().map(canonical).collect();
    let mut b: Vec<[u32; 3]> = space.triangles.iter().map(canonical).collect();
    a.sort_unstable();
    b.sort_unstable();
    if a != b {
        return false;
    }
    let mean = space.mean_vertices();
    let Ok(t) = umeyama(&mean, positions, None, true) else { return false };
    let Some((lo, hi)) = super::align::bounding_box(positions) else { return false };
    let size = (0..3).map(|k| (hi[k] - lo[k]).powi(2)).sum::<Real>().sqrt();
    let rms = (mean
        .iter()
        .zip(positions)
        .map(|(m, p)| (0..3).map(|k| (t.apply(*m)[k] - p[k]).powi(2)).sum::<Real>())
        .sum::<Real>()
        / mean.len() as Real)
        .sqrt();
    t.scale > 0.0 && rms <= 0.1 * size
}
