//! Sampled Hausdorff distance between two triangle meshes.
//!
//! Sample points (every referenced vertex plus `samples_per_mesh` deterministic area-uniform
//! points) on one mesh are projected onto the other surface with a BVH closest-point query.
//! Queries are warm-started with the previous sample's closest triangle and stop as soon as the
//! sample provably cannot raise the running maximum, so the result is the exact maximum over the
//! sample set (independent of thread scheduling).

#![allow(clippy::needless_range_loop)] // coordinate loops index several arrays

use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};

/// Result of [`hausdorff`]; distances are in mesh units.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct HausdorffReport {
    /// max over samples of A of the distance to surface B
    pub a_to_b: f64,
    /// max over samples of B of the distance to surface A
    pub b_to_a: f64,
    /// max(a_to_b, b_to_a)
    pub symmetric: f64,
    /// total number of sample points used (both directions)
    pub samples: usize,
}

type Mesh<'a> = (&'a [[f64; 3]], &'a [[u32; 3]]);

/// Symmetric sampled Hausdorff distance. Triangles with out-of-range indices are ignored.
pub fn hausdorff(a: Mesh<'_>, b: Mesh<'_>, samples_per_mesh: usize) -> HausdorffReport {
    let sa = sample_points(a, samples_per_mesh);
    let sb = sample_points(b, samples_per_mesh);
    let bvh_b = Bvh::build(b);
    let a_to_b = bvh_b.max_distance(&sa);
    drop(bvh_b);
    let bvh_a = Bvh::build(a);
    let b_to_a = bvh_a.max_distance(&sb);
    HausdorffReport { a_to_b, b_to_a, symmetric: a_to_b.max(b_to_a), samples: sa.len() + sb.len() }
}

fn valid_tris<'a>(m: Mesh<'a>) -> impl Iterator<Item = [[f64; 3]; 3]> + 'a {
    let (p, t) = m;
    t.iter()
        .filter(move |t| t.iter().all(|&i| (i as usize) < p.len()))
        .map(move |t| [p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]])
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Referenced vertices (in index order) plus `n` area-uniform samples (stratified over the
/// cumulative area, R2 low-discrepancy barycentrics inside each triangle).
fn sample_points(m: Mesh<'_>, n: usize) -> Vec<[f64; 3]> {
    let (p, t) = m;
    let mut used = vec![false; p.len()];
    for t in t {
        for &i in t {
            if (i as usize) < p.len() {
                used[i as usize] = true;
            }
        }
    }
    let mut out: Vec<[f64; 3]> = p.iter().zip(&used).filter(|(_, u)| **u).map(|(q, _)| *q).collect();
    let tris: Vec<[[f64; 3]; 3]> = valid_tris(m).collect();
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| {
            let c = cross(sub(t[1], t[0]), sub(t[2], t[0]));
            0.5 * dot(c, c).sqrt()
        })
        .collect();
    let total: f64 = areas.iter().sum();
    if n == 0 || total <= 0.0 || !total.is_finite() {
        return out;
    }
    out.reserve(n);
    let mut ti = 0usize;
    let mut acc = areas[0];
    for k in 0..n {
        let target = (k as f64 + 0.5) / n as f64 * total;
        while acc < target && ti + 1 < tris.len() {
            ti += 1;
            acc += areas[ti];
        }
        let mut r1 = (0.5 + k as f64 * 0.754_877_666_246_692_7).fract();
        let mut r2 = (0.5 + k as f64 * 0.569_840_290_998_053_2).fract();
        if r1 + r2 > 1.0 {
            r1 = 1.0 - r1;
            r2 = 1.0 - r2;
        }
        let t = &tris[ti];
        let e1 = sub(t[1], t[0]);
        let e2 = sub(t[2], t[0]);
        out.push([
            t[0][0] + r1 * e1[0] + r2 * e2[0],
            t[0][1] + r1 * e1[1] + r2 * e2[1],
            t[0][2] + r1 * e1[2] + r2 * e2[2],
        ]);
    }
    out
}

/// Squared distance from `p` to triangle `t` (Ericson, Real-Time Collision Detection 5.1.5).
fn point_tri_dist2(p: [f64; 3], t: &[[f64; 3]; 3]) -> f64 {
    let (a, b, c) = (t[0], t[1], t[2]);
    let ab = sub(b, a);
    let ac = sub(c, a);
    let ap = sub(p, a);
    let d1 = dot(ab, ap);
    let d2 = dot(ac, ap);
    let closest = if d1 <= 0.0 && d2 <= 0.0 {
        a
    } else {
        let bp = sub(p, b);
        let d3 = dot(ab, bp);
        let d4 = dot(ac, bp);
        if d3 >= 0.0 && d4 <= d3 {
            b
        } else {
            let vc = d1 * d4 - d3 * d2;
            if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
                let v = d1 / (d1 - d3);
                [a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]]
            } else {
                let cp = sub(p, c);
                let d5 = dot(ab, cp);
                let d6 = dot(ac, cp);
                if d6 >= 0.0 && d5 <= d6 {
                    c
                } else {
                    let vb = d5 * d2 - d1 * d6;
                    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
                        let w = d2 / (d2 - d6);
                        [a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]]
                    } else {
                        let va = d3 * d6 - d5 * d4;
                        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
                            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
                            let bc = sub(c, b);
                            [b[0] + w * bc[0], b[1] + w * bc[1], b[2] + w * bc[2]]
                        } else {
                            let denom = va + vb + vc;
                            if denom == 0.0 || !denom.is_finite() {
                                // degenerate triangle: nearest of its three edges
                                return seg_dist2(p, a, b).min(seg_dist2(p, b, c)).min(seg_dist2(p, a, c));
                            }
                            let v = vb / denom;
                            let w = vc / denom;
                            [
                                a[0] + ab[0] * v + ac[0] * w,
                                a[1] + ab[1] * v + ac[1] * w,
                                a[2] + ab[2] * v + ac[2] * w,
                            ]
                        }
                    }
                }
            }
        }
    };
    let d = sub(p, closest);
    dot(d, d)
}

fn seg_dist2(p: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab = sub(b, a);
    let l = dot(ab, ab);
    let t = if l > 0.0 { (dot(sub(p, a), ab) / l).clamp(0.0, 1.0) } else { 0.0 };
    let q = [a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]];
    let d = sub(p, q);
    dot(d, d)
}

#[derive(Clone, Copy)]
struct Node {
    min: [f64; 3],
    max: [f64; 3],
    /// leaf: first triangle; inner: index of the second child (first child is `self + 1`)
    index: u32,
    /// leaf: triangle count (> 0); inner: 0
    count: u32,
}

struct Bvh {
    nodes: Vec<Node>,
    tris: Vec<[[f64; 3]; 3]>,
}

const LEAF: usize = 4;

impl Bvh {
    fn build(m: Mesh<'_>) -> Bvh {
        let src: Vec<[[f64; 3]; 3]> = valid_tris(m).collect();
        let cent: Vec<[f64; 3]> = src
            .iter()
            .map(|t| {
                [
                    (t[0][0] + t[1][0] + t[2][0]) / 3.0,
                    (t[0][1] + t[1][1] + t[2][1]) / 3.0,
                    (t[0][2] + t[1][2] + t[2][2]) / 3.0,
                ]
            })
            .collect();
        let mut idx: Vec<u32> = (0..src.len() as u32).collect();
        let mut nodes: Vec<Node> = Vec::with_capacity(2 * src.len() / LEAF + 1);
        if src.is_empty() {
            return Bvh { nodes, tris: src };
        }
        // (start, end, parent node to patch with the right-child index or u32::MAX)
        let mut stack: Vec<(usize, usize, u32)> = vec![(0, src.len(), u32::MAX)];
        while let Some((s, e, parent)) = stack.pop() {
            let me = nodes.len() as u32;
            if parent != u32::MAX {
                nodes[parent as usize].index = me;
            }
            let mut mn = [f64::INFINITY; 3];
            let mut mx = [f64::NEG_INFINITY; 3];
            let mut cmn = [f64::INFINITY; 3];
            let mut cmx = [f64::NEG_INFINITY; 3];
            for &i in &idx[s..e] {
                for v in &src[i as usize] {
                    for k in 0..3 {
                        mn[k] = mn[k].min(v[k]);
                        mx[k] = mx[k].max(v[k]);
                    }
                }
                let c = cent[i as usize];
                for k in 0..3 {
                    cmn[k] = cmn[k].min(c[k]);
                    cmx[k] = cmx[k].max(c[k]);
                }
            }
            if e - s <= LEAF {
                nodes.push(Node { min: mn, max: mx, index: s as u32, count: (e - s) as u32 });
                continue;
            }
            let ext = [cmx[0] - cmn[0], cmx[1] - cmn[1], cmx[2] - cmn[2]];
            let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
                0
            } else if ext[1] >= ext[2] {
                1
            } else {
                2
            };
            let mid = (s + e) / 2;
            idx[s..e].select_nth_unstable_by(mid - s, |&x, &y| {
                cent[x as usize][axis].total_cmp(&cent[y as usize][axis]).then(x.cmp(&y))
            });
            nodes.push(Node { min: mn, max: mx, index: 0, count: 0 });
            // left child is built next (me + 1): push right first
            stack.push((mid, e, me));
            stack.push((s, mid, u32::MAX));
        }
        let tris = idx.iter().map(|&i| src[i as usize]).collect();
        Bvh { nodes, tris }
    }

    #[inline]
    fn box_dist2(n: &Node, p: [f64; 3]) -> f64 {
        let mut d = 0.0;
        for k in 0..3 {
            let v = (n.min[k] - p[k]).max(p[k] - n.max[k]).max(0.0);
            d += v * v;
        }
        d
    }

    /// Squared distance from `p` to the surface, or any value `<= stop2` once it is known that
    /// the true distance is at most `stop2`. `hint` is a triangle to start the bound with.
    fn query(&self, p: [f64; 3], stop2: f64, hint: &mut usize, stack: &mut Vec<u32>) -> f64 {
        let mut best = point_tri_dist2(p, &self.tris[*hint]);
        if best <= stop2 {
            return best;
        }
        stack.clear();
        stack.push(0);
        while let Some(ni) = stack.pop() {
            let n = &self.nodes[ni as usize];
            if Self::box_dist2(n, p) >= best {
                continue;
            }
            if n.count > 0 {
                let s = n.index as usize;
                for i in s..s + n.count as usize {
                    let d = point_tri_dist2(p, &self.tris[i]);
                    if d < best {
                        best = d;
                        *hint = i;
                        if best <= stop2 {
                            return best;
                        }
                    }
                }
            } else {
                let l = ni + 1;
                let r = n.index;
                let dl = Self::box_dist2(&self.nodes[l as usize], p);
                let dr = Self::box_dist2(&self.nodes[r as usize], p);
                if dl <= dr {
                    stack.push(r);
                    stack.push(l);
                } else {
                    stack.push(l);
                    stack.push(r);
                }
            }
        }
        best
    }

    /// Max over `pts` of the distance to this surface (infinite if the surface is empty).
    fn max_distance(&self, pts: &[[f64; 3]]) -> f64 {
        if pts.is_empty() {
            return 0.0;
        }
        if self.tris.is_empty() {
            return f64::INFINITY;
        }
        let global = AtomicU64::new(0f64.to_bits());
        let next = AtomicUsize::new(0);
        const CHUNK: usize = 4096;
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(16);
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    let mut stack = Vec::with_capacity(64);
                    let mut hint = 0usize;
                    loop {
                        let c = next.fetch_add(1, Ordering::Relaxed);
                        let start = c * CHUNK;
                        if start >= pts.len() {
                            break;
                        }
                        let mut local = f64::from_bits(global.load(Ordering::Relaxed));
                        for &p in &pts[start..(start + CHUNK).min(pts.len())] {
                            let d2 = self.query(p, local * local, &mut hint, &mut stack);
                            let d = d2.sqrt();
                            if d > local {
                                local = d;
                            }
                        }
                        global.fetch_max(local.to_bits(), Ordering::Relaxed);
                    }
                });
            }
        });
        f64::from_bits(global.load(Ordering::Relaxed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simplify::tests::{grid, icosphere};

    #[test]
    fn self_distance_is_zero() {
        let (p, t) = icosphere(3);
        let h = hausdorff((&p, &t), (&p, &t), 5000);
        assert!(h.symmetric < 1e-12, "{h:?}");
        assert!(h.samples >= 2 * (p.len() + 5000));
    }

    #[test]
    fn translated_copy_distance_equals_translation() {
        let (p, t) = grid(30, |_, _| 0.0);
        let q: Vec<[f64; 3]> = p.iter().map(|v| [v[0], v[1], v[2] + 0.125]).collect();
        let h = hausdorff((&p, &t), (&q, &t), 5000);
        assert!((h.a_to_b - 0.125).abs() < 1e-12 && (h.b_to_a - 0.125).abs() < 1e-12, "{h:?}");
        let (p, t) = icosphere(4);
        let q: Vec<[f64; 3]> = p.iter().map(|v| [v[0] + 0.05, v[1], v[2]]).collect();
        let h = hausdorff((&p, &t), (&q, &t), 20_000);
        assert!((h.symmetric - 0.05).abs() < 0.0025, "{h:?}");
    }

    #[test]
    fn point_triangle_distance() {
        let tri = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(point_tri_dist2([0.25, 0.25, 2.0], &tri), 4.0);
        assert_eq!(point_tri_dist2([-1.0, 0.0, 0.0], &tri), 1.0);
        assert!((point_tri_dist2([1.0, 1.0, 0.0], &tri) - 0.5).abs() < 1e-15);
        assert_eq!(point_tri_dist2([2.0, -1.0, 0.0], &tri), 2.0);
        let degenerate = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        assert_eq!(point_tri_dist2([1.0, 1.0, 0.0], &degenerate), 1.0);
    }

    #[test]
    fn empty_meshes() {
        let (p, t) = grid(3, |_, _| 0.0);
        let h = hausdorff((&p, &t), (&[], &[]), 10);
        assert!(h.a_to_b.is_infinite());
        assert_eq!(h.b_to_a, 0.0);
    }
}
