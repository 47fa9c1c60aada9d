//! Matching numbers of the cut edges: size and position beside each side of a cut edge.

use crate::papercraft::geom::*;
use crate::papercraft::net::Label;

/// The label of one side `a → b` of a cut edge on face `tri`: inside the face by its incircle, shrunk to fit.
pub(super) fn make_label(number: usize, a: P2, b: P2, tri: &[P2; 3], label_mm: f64) -> Label {
    let l = dist(a, b);
    // incircle: its centre is inside the face and projects inside every edge
    let (la, lb, lc) = (dist(tri[1], tri[2]), dist(tri[2], tri[0]), dist(tri[0], tri[1]));
    let per = la + lb + lc;
    let inc = mul(add(add(mul(tri[0], la), mul(tri[1], lb)), mul(tri[2], lc)), 1.0 / per);
    let r = area2(tri[0], tri[1], tri[2]).abs() / per;
    let digits = number.to_string().len() as f64;
    let size = label_mm.min(1.2 * r).min(1.4 * l / (0.6 * digits + 0.6));
    let mid = mul(add(a, b), 0.5);
    let d = (0.75 * size).min(r);
    let pos = add(mid, mul(sub(inc, mid), d / r));
    let e = sub(b, a);
    Label { number, pos, rotation_deg: e[1].atan2(e[0]).to_degrees(), size }
}
