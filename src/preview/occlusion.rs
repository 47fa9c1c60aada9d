//! Where a careful viewer sees through the illusion: the viewing angles at which the relief starts to hide
//! part of itself.
//!
//! The surface is the relief with its background plane (height 0 around the object), piecewise linear
//! between cell centres along each row and column, as it is rendered; the view is orthographic, turned by θ
//! about one axis. Two measures:
//!
//! - **The single-cell onset.** For a viewer turned by θ towards +x, a surface point is hidden when the
//!   surface between it and the viewer rises faster than `cot θ`: `(h(q) − h(p)) / (x_q − x_p) > cot θ` for
//!   some `q` on the viewer's side. The largest such secant slope is the largest slope between neighbouring
//!   cells in that direction (mean value theorem), so the onset is `atan(1 / S)` with `S` the largest rising
//!   slope towards the viewer. One steep edge decides it, so it falls as the cells shrink wherever the
//!   surface has a step (at an outline, the step's slope grows with the resolution).
//! - **The area onset**: the smallest θ at which a given share of the object's visible area
//!   ([`OcclusionOptions::hidden_share`], 0.5 % by default) is hidden. Along one line of cells (a row for
//!   yaw, a column for pitch), with `t` the position towards the viewer, the line of sight through a point
//!   is `h sin θ − t cos θ = const`, so with `f = h sin θ − t cos θ` a point is hidden exactly when some
//!   point nearer the viewer has a larger `f`: a running maximum of `f` from the viewer's side. `f` is linear
//!   on each segment between two cell centres; a segment faces the viewer where `f` falls away from the
//!   viewer, its projected length on the view plane is its fall in `f`, and the part of it below the running
//!   maximum of the cells nearer the viewer is hidden (exact, not sampled). The share is measured on the
//!   object alone: its hidden projected area over its projected area that faces the viewer, where the
//!   object is its cells' squares (a segment between two cell centres crosses half of each cell, and each
//!   half counts where its cell is in the mask); each line's area is its projected length times the cell
//!   size across it, so both are areas in the model's units, whatever the cell size. The background plane
//!   hidden behind a raised outline is not counted: a real object hides what lies behind it too, and the
//!   rim of a smooth body seen edge-on (the last cells at its outline, steep and growing steeper as the
//!   cells shrink) would make that area grow with the resolution. The angle is found by stepping θ from the
//!   single-cell onset (below which nothing is hidden) to the first step whose share reaches the target, the
//!   steps [`AREA_SCAN_STEP_DEGREES`] at first and doubling up to [`AREA_SCAN_MAX_STEP_DEGREES`] (what is
//!   hidden at θ stays hidden at any larger θ, the sight lines only getting lower, so only the facing area's
//!   change can make the share fall), then within that step to [`AREA_ONSET_TOLERANCE_DEGREES`] by
//!   regula falsi. As the cells shrink, a step at an outline keeps its area, so this angle converges where
//!   the single-cell onset falls.

use crate::heightfield::HeightField;
use crate::math::{Illinois, Real};
use rayon::prelude::*;

/// The first step of the area onset's scan over θ, in degrees.
pub const AREA_SCAN_STEP_DEGREES: Real = 1.0;

/// The largest step of the area onset's scan over θ, in degrees.
pub const AREA_SCAN_MAX_STEP_DEGREES: Real = 4.0;

/// How closely the area onset is found, in degrees.
pub const AREA_ONSET_TOLERANCE_DEGREES: Real = 0.01;

/// Options of [`occlusion_onset_with`].
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OcclusionOptions {
    /// The share of the object's visible area (0 to 1) whose hiding marks the area onset. Default value:
    /// [`OcclusionOptions::DEFAULT_HIDDEN_SHARE`].
    pub hidden_share: Real,
}

impl OcclusionOptions {
    /// The default share: 0.5 % of the visible area.
    pub const DEFAULT_HIDDEN_SHARE: Real = 0.005;

    /// Sets the share.
    pub fn with_hidden_share(mut self, share: Real) -> Self {
        self.hidden_share = share;
        self
    }
}

impl Default for OcclusionOptions {
    fn default() -> Self {
        OcclusionOptions { hidden_share: Self::DEFAULT_HIDDEN_SHARE }
    }
}

/// The four directions a viewer can turn in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewSide {
    /// Turned towards +x (positive yaw).
    YawPositive,
    /// Turned towards −x (negative yaw).
    YawNegative,
    /// Raised, towards +y (positive pitch; row 0 is the top).
    PitchPositive,
    /// Lowered, towards −y (negative pitch).
    PitchNegative,
}

/// Onset angles of self-occlusion, in degrees in (0, 90]; 90 means never (the surface does not rise
/// towards that side, or never hides the share).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct OcclusionReport {
    /// Viewer turned towards +x (positive yaw).
    pub yaw_positive_degrees: Real,
    /// Viewer turned towards −x (negative yaw).
    pub yaw_negative_degrees: Real,
    /// Viewer raised (positive pitch, towards +y).
    pub pitch_positive_degrees: Real,
    /// Viewer lowered (negative pitch).
    pub pitch_negative_degrees: Real,
    /// The smaller of the two yaw onsets: turn the view further than this about the vertical axis and part of
    /// the relief hides behind itself.
    pub yaw_onset_degrees: Real,
    /// The smaller of the two pitch onsets.
    pub pitch_onset_degrees: Real,
    /// The largest slope (unitless) between neighbouring cells of the surface, background included.
    pub max_slope: Real,
    /// The share of the visible area the area onsets are measured at (0 to 1).
    pub hidden_share: Real,
    /// The area onset for a viewer turned towards +x: the angle at which `hidden_share` of the object's
    /// visible area is hidden.
    pub yaw_positive_area_degrees: Real,
    /// The area onset turned towards −x.
    pub yaw_negative_area_degrees: Real,
    /// The area onset raised.
    pub pitch_positive_area_degrees: Real,
    /// The area onset lowered.
    pub pitch_negative_area_degrees: Real,
    /// The smaller of the two yaw area onsets.
    pub yaw_area_onset_degrees: Real,
    /// The smaller of the two pitch area onsets.
    pub pitch_area_onset_degrees: Real,
}

fn onset(slope: Real) -> Real {
    if slope > 0.0 { (1.0 / slope).atan().to_degrees() } else { 90.0 }
}

/// The self-occlusion onsets of a height field seen with its background plane, at the default share.
pub fn occlusion_onset(field: &HeightField) -> OcclusionReport {
    occlusion_onset_with(field, &OcclusionOptions::default())
}

/// The self-occlusion onsets of a height field seen with its background plane.
pub fn occlusion_onset_with(field: &HeightField, options: &OcclusionOptions) -> OcclusionReport {
    let g = &field.grid;
    let h = |k: usize| if field.mask[k] { field.height[k] } else { 0.0 };
    let (mut right, mut left, mut up, mut down) = (0.0 as Real, 0.0 as Real, 0.0 as Real, 0.0 as Real);
    for i in 0..g.height {
        for j in 0..g.width {
            let a = g.index(i, j);
            if j + 1 < g.width {
                let d = h(a + 1) - h(a);
                right = right.max(d);
                left = left.max(-d);
            }
            if i + 1 < g.height {
                // Row i + 1 is below row i: rising upwards is h(i) − h(i + 1).
                let d = h(a) - h(a + g.width);
                up = up.max(d);
                down = down.max(-d);
            }
        }
    }
    let s = g.cell_size;
    let (right, left, up, down) = (right / s, left / s, up / s, down / s);
    let q = options.hidden_share;
    let area = |side: ViewSide, slope: Real| area_onset(field, side, onset(slope), q);
    let report = OcclusionReport {
        yaw_positive_degrees: onset(right),
        yaw_negative_degrees: onset(left),
        pitch_positive_degrees: onset(up),
        pitch_negative_degrees: onset(down),
        yaw_onset_degrees: 0.0,
        pitch_onset_degrees: 0.0,
        max_slope: right.max(left).max(up).max(down),
        hidden_share: q,
        yaw_positive_area_degrees: area(ViewSide::YawPositive, right),
        yaw_negative_area_degrees: area(ViewSide::YawNegative, left),
        pitch_positive_area_degrees: area(ViewSide::PitchPositive, up),
        pitch_negative_area_degrees: area(ViewSide::PitchNegative, down),
        yaw_area_onset_degrees: 0.0,
        pitch_area_onset_degrees: 0.0,
    };
    OcclusionReport {
        yaw_onset_degrees: report.yaw_positive_degrees.min(report.yaw_negative_degrees),
        pitch_onset_degrees: report.pitch_positive_degrees.min(report.pitch_negative_degrees),
        yaw_area_onset_degrees: report.yaw_positive_area_degrees.min(report.yaw_negative_area_degrees),
        pitch_area_onset_degrees: report.pitch_positive_area_degrees.min(report.pitch_negative_area_degrees),
        ..report
    }
}

/// The smallest angle at which `share` of the visible area is hidden, scanning up from `start` (the
/// single-cell onset, below which nothing is hidden).
fn area_onset(field: &HeightField, side: ViewSide, start: Real, share: Real) -> Real {
    if start >= 90.0 || !(share.is_finite() && share > 0.0) {
        return if share <= 0.0 { start } else { 90.0 };
    }
    let excess = |theta: Real| hidden_share(field, side, theta) - share;
    // At `start` nothing is hidden.
    let (mut lo, mut hi, mut e_lo) = (start, start, -share);
    let mut step = AREA_SCAN_STEP_DEGREES;
    let e_hi = loop {
        let next = (hi + step).min(89.999);
        if next <= hi {
            return 90.0;
        }
        let e = excess(next);
        if e >= 0.0 {
            hi = next;
            break e;
        }
        (lo, hi, e_lo) = (next, next, e);
        step = (2.0 * step).min(AREA_SCAN_MAX_STEP_DEGREES);
    };
    refine_onset((lo, e_lo), (hi, e_hi), &excess)
}

/// The angle within `lo .. hi` (where `excess` is negative and not) at which `excess` crosses 0, to
/// [`AREA_ONSET_TOLERANCE_DEGREES`]: regula falsi ([`Illinois`]) on the smooth share, each try kept a little
/// inside the bracket; the end of the bracket that reaches the share.
fn refine_onset(lo: (Real, Real), hi: (Real, Real), excess: &impl Fn(Real) -> Real) -> Real {
    let mut b = Illinois::new(lo, hi);
    for _ in 0..60 {
        if b.width() <= AREA_ONSET_TOLERANCE_DEGREES {
            break;
        }
        // Keep each try a little inside the bracket, so that one side's end moves every time.
        let margin = 0.25 * AREA_ONSET_TOLERANCE_DEGREES;
        let (l, h) = (b.first.0.min(b.second.0), b.first.0.max(b.second.0));
        let x = b.guess().clamp(l + margin, h - margin);
        b.update(x, excess(x));
    }
    // The end where the excess is not negative (a zero goes to the bracket's second end, `hi`'s side).
    b.second.0
}

/// The share of the object's visible area that the surface hides from an orthographic viewer turned by
/// `angle_degrees` towards `side` (see the module docs): the object's hidden projected area over its
/// projected area that faces the viewer (the object being its masked cells' squares; the background plane
/// counts in neither); 0 when nothing of the object faces the viewer.
pub fn hidden_share(field: &HeightField, side: ViewSide, angle_degrees: Real) -> Real {
    let (hidden, visible) = hidden_and_facing(field, side, angle_degrees);
    if visible > 0.0 { hidden / visible } else { 0.0 }
}

/// Lines of cells walked from the viewer's side at once (adjacent columns for pitch, so that each step
/// reads contiguous memory).
const LANES: usize = 16;

/// The object's hidden and facing projected lengths, summed over the lines (in `f` units; times the cell
/// size they are areas).
fn hidden_and_facing(field: &HeightField, side: ViewSide, angle_degrees: Real) -> (Real, Real) {
    let g = &field.grid;
    let (w, n) = (g.width as isize, g.height as isize);
    if w == 0 || n == 0 {
        return (0.0, 0.0);
    }
    let theta = angle_degrees.to_radians();
    let (sn, c) = (theta.sin(), theta.cos() * g.cell_size);
    // Each block: its first line's start cell, the lanes in it, the step between lanes, along a line and
    // the line's length.
    let blocks: Vec<(isize, usize, isize, isize, isize)> = match side {
        ViewSide::YawPositive => (0..n).map(|i| (i * w + w - 1, 1, 0, -1, w)).collect(),
        ViewSide::YawNegative => (0..n).map(|i| (i * w, 1, 0, 1, w)).collect(),
        ViewSide::PitchPositive => {
            (0..w).step_by(LANES).map(|j| (j, LANES.min((w - j) as usize), 1, w, n)).collect()
        }
        ViewSide::PitchNegative => {
            (0..w).step_by(LANES).map(|j| ((n - 1) * w + j, LANES.min((w - j) as usize), 1, -w, n)).collect()
        }
    };
    let sums: Vec<(Real, Real)> = blocks
        .par_iter()
        .map(|&(start, lanes, lane_step, step, len)| {
            walk_block(field, start, lanes, lane_step, step, len, sn, c)
        })
        .collect();
    // Summed in a fixed order, so the result does not depend on the thread count.
    sums.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y))
}

/// One block of lines walked from the viewer's side: `f = h sin θ + k s cos θ` at the `k`-th cell from the
/// viewer (`t = −k s`), the running maximum `m` of the cells nearer the viewer, and each segment from the
/// nearer cell `b` to the farther `a`: facing the viewer where `f_a > f_b`, hidden below `m`, each counted
/// on the object's part of it ([`object_part`]).
#[allow(clippy::too_many_arguments)]
fn walk_block(
    field: &HeightField,
    start: isize,
    lanes: usize,
    lane_step: isize,
    step: isize,
    len: isize,
    sn: Real,
    c: Real,
) -> (Real, Real) {
    let at = |lane: usize, k: isize| (start + lane as isize * lane_step + k * step) as usize;
    let height = |cell: usize| if field.mask[cell] { field.height[cell] } else { 0.0 };
    if (0..lanes).all(|l| (0..len).all(|k| !field.mask[at(l, k)])) {
        // The plane alone hides nothing and is not the object.
        return (0.0, 0.0);
    }
    let (mut hidden, mut facing) = (0.0, 0.0);
    let mut fb = [0.0 as Real; LANES];
    let mut mb = [0.0 as Real; LANES];
    for (l, (f, m)) in fb.iter_mut().zip(&mut mb).enumerate().take(lanes) {
        *f = height(at(l, 0)) * sn;
        *m = *f;
    }
    for k in 1..len {
        let dk = k as Real * c;
        for l in 0..lanes {
            let (a, b) = (at(l, k), at(l, k - 1));
            let fa = height(a) * sn + dk;
            let fall = fa - fb[l];
            if fall > 0.0 {
                let (hid, face) = object_part(fall, mb[l] - fb[l], field.mask[b], field.mask[a]);
                hidden += hid;
                facing += face;
            }
            fb[l] = fa;
            mb[l] = mb[l].max(fa);
        }
    }
    (hidden, facing)
}

/// The object's part of one facing segment from the nearer cell `b` to the farther `a`, whose projection
/// on the view plane is `fall` long and whose first `depth` (clamped to the segment) lies below the
/// running maximum: (hidden, facing) projected lengths. The segment crosses half of each cell's square, so
/// each half counts where its cell is in the mask; `f` is linear along it, so the hidden part is the one
/// nearer the viewer, on `b`'s half first.
fn object_part(fall: Real, depth: Real, in_b: bool, in_a: bool) -> (Real, Real) {
    let (hidden, half) = (depth.clamp(0.0, fall), 0.5 * fall);
    let near = if in_b { (hidden.min(half), half) } else { (0.0, 0.0) };
    let far = if in_a { ((hidden - half).max(0.0), half) } else { (0.0, 0.0) };
    (near.0 + far.0, near.1 + far.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heightfield::Grid;

    /// A field over a `width × rows` grid with the heights of one row repeated, every cell masked.
    fn rows(profile: &[Real], rows: usize, cell: Real) -> HeightField {
        let width = profile.len();
        let grid = Grid { width, height: rows, cell_size: cell, origin_x: 0.0, origin_y: 0.0 };
        let mut f = HeightField::empty(grid);
        for i in 0..rows {
            for (j, &h) in profile.iter().enumerate() {
                f.mask[i * width + j] = true;
                f.height[i * width + j] = h;
            }
        }
        f
    }

    /// The same figure by screen coverage: on each line every screen position between the smallest and
    /// largest projection is seen exactly once, so the hidden facing length is the facing length less that
    /// range (an identity independent of the running maximum). It holds where the line's two ends are its
    /// extreme projections (no ray passes under an end), as on a long enough plane around the object.
    fn by_coverage(profile: &[Real], cell: Real, angle: Real) -> Real {
        let t = angle.to_radians();
        // Screen coordinate u = x cos θ − h sin θ for a viewer turned towards +x.
        let u: Vec<Real> =
            profile.iter().enumerate().map(|(j, h)| j as Real * cell * t.cos() - h * t.sin()).collect();
        let facing: Real = u.windows(2).map(|p| (p[1] - p[0]).max(0.0)).sum();
        let range = u.iter().cloned().fold(Real::NEG_INFINITY, Real::max)
            - u.iter().cloned().fold(Real::INFINITY, Real::min);
        (facing - range) / facing
    }

    #[test]
    fn the_running_maximum_agrees_with_screen_coverage() {
        // A wavy object of heights up to 2.4 on a plane 10 long on each side (200 cells of 0.05).
        let profile: Vec<Real> = (0..700)
            .map(|j| {
                let k = j as Real - 200.0;
                if (0.0..300.0).contains(&k) { (k * 0.07).sin() * 2.0 + (k * 0.31).cos() * 0.4 } else { 0.0 }
            })
            .collect();
        let f = rows(&profile, 3, 0.05);
        for angle in [12.0, 20.0, 45.0, 70.0] {
            let share = hidden_share(&f, ViewSide::YawPositive, angle);
            let expected = by_coverage(&profile, 0.05, angle);
            assert!((share - expected).abs() < 1e-12, "{angle}°: {share} vs {expected}");
            assert!(share > 0.0, "{angle}°: the test must hide something");
        }
        // Mirrored: the other side sees the reversed profile.
        let reversed: Vec<Real> = profile.iter().rev().copied().collect();
        let share = hidden_share(&f, ViewSide::YawNegative, 30.0);
        assert!((share - by_coverage(&reversed, 0.05, 30.0)).abs() < 1e-12);
    }

    #[test]
    fn a_step_hides_its_shadow_in_closed_form() {
        // A step of height H at the middle of a flat line of n cells of size s, the step itself one segment
        // of slope H / s. A viewer turned by θ towards +x (the step rises towards him) sees the high part
        // whole and loses the low part's last H tan θ − s behind the step's edge, H sin θ − s cos θ on the
        // view plane; the n − 2 flat segments face him with s cos θ each, so the hidden share is
        // (H tan θ − s) / ((n − 2) s).
        let (n, s, height) = (1000, 0.01, 0.5);
        let profile: Vec<Real> = (0..n).map(|j| if j >= n / 2 { height } else { 0.0 }).collect();
        let f = rows(&profile, 4, s);
        let facing = (n - 2) as Real * s;
        for angle in [10.0_f64, 25.0, 40.0] {
            let expected = (height * angle.to_radians().tan() - s) / facing;
            let share = hidden_share(&f, ViewSide::YawPositive, angle);
            assert!((share - expected).abs() < 1e-9, "{angle}°: {share} vs {expected}");
            // Seen from the other side the step falls away: nothing hides.
            assert_eq!(hidden_share(&f, ViewSide::YawNegative, angle), 0.0);
        }
        // The area onset at 0.5 %: tan θ = (0.005 (n − 2) s + s) / H.
        let report = occlusion_onset(&f);
        let expected = ((0.005 * facing + s) / height).atan().to_degrees();
        assert!(
            (report.yaw_positive_area_degrees - expected).abs() <= AREA_ONSET_TOLERANCE_DEGREES,
            "{report:?}"
        );
        // The single-cell onset is the step's edge, far earlier.
        assert!((report.yaw_positive_degrees - (s / height).atan().to_degrees()).abs() < 1e-9);
        assert_eq!(report.yaw_negative_area_degrees, 90.0);
        assert_eq!(report.pitch_area_onset_degrees, 90.0, "nothing rises along y");
    }

    #[test]
    fn the_plane_behind_an_outline_is_not_the_object() {
        // An object of height `z` on one half of a line, the background plane (unmasked) on the other.
        let (n, s, height) = (1000, 0.01, 0.5);
        let line = |z: Real, object_on_right: bool| {
            let on_object = |j: usize| (j >= n / 2) == object_on_right;
            let mut f = rows(&(0..n).map(|j| if on_object(j) { z } else { 0.0 }).collect::<Vec<_>>(), 3, s);
            for (k, m) in f.mask.iter_mut().enumerate() {
                *m = on_object(k % n);
            }
            f
        };
        // Raised nearer a viewer turned towards +x: the plane behind its edge is hidden (the step test's
        // shadow), but it is not the object, which hides nothing of itself.
        let raised = line(height, true);
        assert_eq!(hidden_share(&raised, ViewSide::YawPositive, 30.0), 0.0);
        let report = occlusion_onset(&raised);
        assert!(report.yaw_positive_degrees < 2.0 && report.yaw_positive_area_degrees == 90.0, "{report:?}");
        // Sunk below the plane (a hollow, the plane's edge nearer the viewer): the object's floor behind the
        // edge is hidden, H tan θ − s of it, over the object's n/2 − 1 whole segments (the edge's segment,
        // half on the object, faces away).
        let hollow = line(-height, false);
        for angle in [10.0_f64, 30.0] {
            let expected = (height * angle.to_radians().tan() - s) / ((n / 2 - 1) as Real * s);
            let share = hidden_share(&hollow, ViewSide::YawPositive, angle);
            assert!((share - expected).abs() < 1e-9, "{angle}°: {share} vs {expected}");
        }
    }

    #[test]
    fn a_facing_segment_counts_the_halves_of_its_cells_in_the_object() {
        // Hidden over its first 0.75 of 1: the near half whole and half the far one.
        assert_eq!(object_part(1.0, 0.75, true, true), (0.75, 1.0));
        assert_eq!(object_part(1.0, 0.75, true, false), (0.5, 0.5));
        assert_eq!(object_part(1.0, 0.75, false, true), (0.25, 0.5));
        assert_eq!(object_part(1.0, 0.75, false, false), (0.0, 0.0));
        // The depth is clamped to the segment.
        assert_eq!(object_part(2.0, -1.0, true, true), (0.0, 2.0));
        assert_eq!(object_part(2.0, 5.0, false, true), (1.0, 1.0));
    }

    #[test]
    fn pitch_walks_the_columns_like_yaw_walks_the_rows() {
        // The same field turned by 90°: a column profile seen raised equals the row profile seen turned.
        let profile: Vec<Real> = (0..200).map(|j| ((j as Real) * 0.11).sin().powi(3) * 1.5).collect();
        let row = rows(&profile, 37, 0.02);
        let (n, width) = (profile.len(), 37);
        let grid = Grid { width, height: n, cell_size: 0.02, origin_x: 0.0, origin_y: 0.0 };
        let mut col = HeightField::empty(grid);
        for i in 0..n {
            for j in 0..width {
                col.mask[i * width + j] = true;
                // Row 0 is the top: raised viewers look from row 0, as a +x viewer from the last column.
                col.height[i * width + j] = profile[n - 1 - i];
            }
        }
        for angle in [15.0, 50.0] {
            let a = hidden_share(&row, ViewSide::YawPositive, angle);
            let b = hidden_share(&col, ViewSide::PitchPositive, angle);
            assert!((a - b).abs() < 1e-12 && a > 0.0, "{a} vs {b}");
            let a = hidden_share(&row, ViewSide::YawNegative, angle);
            let b = hidden_share(&col, ViewSide::PitchNegative, angle);
            assert!((a - b).abs() < 1e-12 && a > 0.0, "{a} vs {b}");
        }
    }
}
