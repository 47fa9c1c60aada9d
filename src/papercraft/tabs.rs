//! Glue tabs: trapezoids on cut edges, as tall as the free angle at both ends and the piece's other faces
//! and tabs allow.

use crate::papercraft::geom::*;

/// Free angle at `a`, measured from the direction `a -> b` towards the tab
/// side (`sign` = +1 at the start vertex, -1 at the end vertex), before the
/// first face or tab of the piece that has a corner at `a`.
#[allow(clippy::too_many_arguments)]
pub(super) fn free_angle(
    a: P2,
    b: P2,
    sign: f64,
    own: usize,
    faces: &[[P2; 3]],
    grid: &Grid,
    tabs: &[Vec<P2>],
    tab_grid: &Grid,
) -> f64 {
    let u = sub(b, a);
    let tol = 1e-7 * (1.0 + norm(u));
    let bb = [a[0] - tol, a[1] - tol, a[0] + tol, a[1] + tol];
    let mut best = std::f64::consts::PI;
    let mut consider = |d: P2| {
        let r = (sign * cross(u, d)).atan2(dot(u, d));
        let r = if r < -1e-12 { r + 2.0 * std::f64::consts::PI } else { r.max(0.0) };
        if r < best {
            best = r;
        }
    };
    let mut visit = |poly: &[P2]| {
        let n = poly.len();
        for c in 0..n {
            if dist(poly[c], a) <= tol {
                consider(sub(poly[(c + 1) % n], a));
                consider(sub(poly[(c + n - 1) % n], a));
            }
        }
    };
    grid.any(&bb, |id| {
        if id as usize != own {
            visit(&faces[id as usize]);
        }
        false
    });
    tab_grid.any(&bb, |id| {
        visit(&tabs[id as usize]);
        false
    });
    best
}

/// A trapezoid on the base `a`, `b` (outward on the right of `a → b` in y-down page space), with base angles
/// `ta`, `tb` and height `h`.
pub(super) fn tab_polygon(a: P2, b: P2, ta: f64, tb: f64, h: f64) -> Vec<P2> {
    let l = dist(a, b);
    let e = mul(sub(b, a), 1.0 / l);
    let out = [-e[1], e[0]];
    let (ca, cb) = (1.0 / ta.tan(), 1.0 / tb.tan());
    vec![a, b, add(b, add(mul(out, h), mul(e, -h * cb))), add(a, add(mul(out, h), mul(e, h * ca)))]
}

/// How the tabs went.
pub(super) struct TabStats {
    pub tabs: usize,
    pub shrunk: usize,
    pub moved: usize,
    pub marks: usize,
}
