//! Rigid/similarity alignment: weighted Umeyama from correspondences, ICP from a bounding-box
//! start (point-to-point, nearest neighbours by a uniform grid), and the iBUG-68 → model vertex
//! landmark map.

use nalgebra::{Matrix3, Vector3};

use crate::face::error::{FaceSpaceError, arg_err};

/// `p ↦ scale · rotation · p + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// Uniform scale.
    pub scale: f64,
    /// Rotation (orthonormal, determinant 1).
    pub rotation: Matrix3<f64>,
    /// Translation, applied last.
    pub translation: Vector3<f64>,
}

impl Default for Similarity {
    fn default() -> Self {
        Self::identity()
    }
}

impl Similarity {
    /// The identity.
    pub fn identity() -> Self {
        Similarity { scale: 1.0, rotation: Matrix3::identity(), translation: Vector3::zeros() }
    }
    /// Applies the transform to one point.
    pub fn apply(&self, p: [f64; 3]) -> [f64; 3] {
        let q = self.rotation * Vector3::from(p) * self.scale + self.translation;
        [q.x, q.y, q.z]
    }
    /// Applies the transform to every point.
    pub fn apply_all(&self, ps: &[[f64; 3]]) -> Vec<[f64; 3]> {
        ps.iter().map(|&p| self.apply(p)).collect()
    }
    /// The inverse transform (`scale` must be nonzero).
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        let s = 1.0 / self.scale;
        Similarity { scale: s, rotation: rt, translation: -(rt * self.translation) * s }
    }
    /// `self ∘ other` (apply `other` first).
    pub fn compose(&self, other: &Similarity) -> Self {
        Similarity {
            scale: self.scale * other.scale,
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation * self.scale + self.translation,
        }
    }
}

/// Weighted Umeyama (1991): the similarity `T` minimising `Σ wᵢ |T(srcᵢ) − dstᵢ|²`
/// (`with_scale = false`: rigid, scale 1). Needs at least 3 non-collinear weighted points.
pub fn umeyama(
    src: &[[f64; 3]],
    dst: &[[f64; 3]],
    weights: Option<&[f64]>,
    with_scale: bool,
) -> Result<Similarity, FaceSpaceError> {
    if src.len() != dst.len() {
        return Err(arg_err(format!("{} source points, {} target points", src.len(), dst.len())));
    }
    if let Some(w) = weights {
        if w.len() != src.len() {
            return Err(arg_err(format!("{} weights for {} points", w.len(), src.len())));
        }
        if w.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(arg_err("weights must be finite and ≥ 0"));
        }
    }
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    let wsum: f64 = (0..src.len()).map(w).sum();
    if src.len() < 3 || wsum <= 0.0 {
        return Err(arg_err("alignment needs at least 3 points with positive weight"));
    }
    let (mut ms, mut md) = (Vector3::zeros(), Vector3::zeros());
    for i in 0..src.len() {
        ms += Vector3::from(src[i]) * w(i);
        md += Vector3::from(dst[i]) * w(i);
    }
    ms /= wsum;
    md /= wsum;
    let mut cov = Matrix3::zeros();
    let mut var_s = 0.0;
    for i in 0..src.len() {
        let s = Vector3::from(src[i]) - ms;
        let d = Vector3::from(dst[i]) - md;
        cov += d * s.transpose() * w(i);
        var_s += s.norm_squared() * w(i);
    }
    cov /= wsum;
    var_s /= wsum;
    if var_s.is_nan() || var_s <= 0.0 || !cov.iter().all(|x| x.is_finite()) {
        return Err(arg_err("degenerate source points (all equal or not finite)"));
    }
    let svd = cov.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let sv = svd.singular_values;
    let mut sign = Vector3::new(1.0, 1.0, 1.0);
    if (u.determinant() * vt.determinant()) < 0.0 {
        let kmin = (0..3).min_by(|&a, &b| sv[a].total_cmp(&sv[b])).expect("3");
        sign[kmin] = -1.0;
    }
    let mut sorted = [sv[0], sv[1], sv[2]];
    sorted.sort_by(f64::total_cmp);
    if sorted[1] <= 1e-12 * sorted[2].max(f64::MIN_POSITIVE) {
        return Err(arg_err("degenerate correspondences (collinear points)"));
    }
    let rotation = u * Matrix3::from_diagonal(&sign) * vt;
    let scale = if with_scale { sv.component_mul(&sign).sum() / var_s } else { 1.0 };
    let translation = md - rotation * ms * scale;
    Ok(Similarity { scale, rotation, translation })
}

/// Axis-aligned bounding box `(min, max)`; `None` for no points.
pub fn bounding_box(ps: &[[f64; 3]]) -> Option<([f64; 3], [f64; 3])> {
    let first = *ps.first()?;
    Some(ps.iter().fold((first, first), |(mut lo, mut hi), p| {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
        (lo, hi)
    }))
}

/// Start for ICP: no rotation, bounding-box centres matched, scale = ratio of box diagonals.
pub fn bounding_box_start(source: &[[f64; 3]], target: &[[f64; 3]]) -> Result<Similarity, FaceSpaceError> {
    let (Some((sl, sh)), Some((tl, th))) = (bounding_box(source), bounding_box(target)) else {
        return Err(arg_err("empty point set"));
    };
    let diag = |l: [f64; 3], h: [f64; 3]| (0..3).map(|k| (h[k] - l[k]).powi(2)).sum::<f64>().sqrt();
    let (ds, dt) = (diag(sl, sh), diag(tl, th));
    if !(ds > 0.0 && dt.is_finite()) {
        return Err(arg_err("degenerate bounding box"));
    }
    let scale = dt / ds;
    let cs = Vector3::new(sl[0] + sh[0], sl[1] + sh[1], sl[2] + sh[2]) * 0.5;
    let ct = Vector3::new(tl[0] + th[0], tl[1] + th[1], tl[2] + th[2]) * 0.5;
    Ok(Similarity { scale, rotation: Matrix3::identity(), translation: ct - cs * scale })
}

/// Uniform grid over a point set for exact nearest-neighbour queries.
#[derive(Debug, Clone)]
pub struct PointGrid {
    points: Vec<[f64; 3]>,
    lo: [f64; 3],
    h: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
}

impl PointGrid {
    /// Builds the grid (about one point per occupied cell for surface-like sets).
    pub fn new(points: &[[f64; 3]]) -> Result<PointGrid, FaceSpaceError> {
        let (lo, hi) = bounding_box(points).ok_or_else(|| arg_err("empty point set"))?;
        if points.len() >= u32::MAX as usize || points.iter().flatten().any(|x| !x.is_finite()) {
            return Err(arg_err("point set too large or not finite"));
        }
        let n = points.len() as f64;
        let mut ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
        ext.sort_by(f64::total_cmp);
        let mut h = (ext[2] * ext[1].max(ext[2] * 1e-3) / n).sqrt().max(ext[2] * 1e-6).max(1e-300);
        let dims = loop {
            let d = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / h).floor() as usize + 1).max(1));
            if (d[0] as f64) * (d[1] as f64) * (d[2] as f64) <= 16.0 * n + 64.0 {
                break d;
            }
            h *= 1.25;
        };
        let cells = dims[0] * dims[1] * dims[2];
        let mut g =
            PointGrid { points: points.to_vec(), lo, h, dims, start: vec![0; cells + 1], items: Vec::new() };
        let ids: Vec<usize> = points.iter().map(|&p| g.cell_id(g.cell_of(p))).collect();
        for &c in &ids {
            g.start[c + 1] += 1;
        }
        for c in 0..cells {
            g.start[c + 1] += g.start[c];
        }
        let mut fill = g.start.clone();
        g.items = vec![0; points.len()];
        for (i, &c) in ids.iter().enumerate() {
            g.items[fill[c] as usize] = i as u32;
            fill[c] += 1;
        }
        Ok(g)
    }
    fn cell_of(&self, p: [f64; 3]) -> [usize; 3] {
        [0, 1, 2].map(|k| (((p[k] - self.lo[k]) / self.h).floor().max(0.0) as usize).min(self.dims[k] - 1))
    }
    fn cell_id(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }
    /// The points the grid was built on.
    pub fn points(&self) -> &[[f64; 3]] {
        &self.points
    }
    /// Index and squared distance of the nearest point (exact).
    pub fn nearest(&self, p: [f64; 3]) -> (usize, f64) {
        let c = self.cell_of(p);
        let (mut best, mut bd) = (0usize, f64::INFINITY);
        let maxr = self.dims.iter().max().copied().unwrap_or(1);
        for r in 0..=maxr {
            let rr = r as isize;
            let range = |k: usize| {
                let lo = (c[k] as isize - rr).max(0) as usize;
                let hi = ((c[k] as isize + rr) as usize).min(self.dims[k] - 1);
                lo..=hi
            };
            for z in range(2) {
                for y in range(1) {
                    for x in range(0) {
                        let on_shell = (x as isize - c[0] as isize).abs() == rr
                            || (y as isize - c[1] as isize).abs() == rr
                            || (z as isize - c[2] as isize).abs() == rr;
                        if !on_shell {
                            continue;
                        }
                        let id = self.cell_id([x, y, z]);
                        for &i in &self.items[self.start[id] as usize..self.start[id + 1] as usize] {
                            let q = self.points[i as usize];
                            let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2);
                            if d < bd {
                                bd = d;
                                best = i as usize;
                            }
                        }
                    }
                }
            }
            // Every point outside the shells searched so far is at least r·h away.
            let bound = r as f64 * self.h;
            if bd <= bound * bound {
                break;
            }
        }
        (best, bd)
    }
}

/// ICP settings.
#[derive(Debug, Clone)]
pub struct IcpOptions {
    /// Iteration limit (default 200).
    pub max_iterations: usize,
    /// Stop when the RMS changes by less than `tolerance · RMS` (default 1e-12) or the RMS is 0.
    pub tolerance: f64,
    /// Estimate the scale too (default true).
    pub with_scale: bool,
    /// Drop pairs farther than `trim ·` median pair distance (0 = keep all; default 0).
    pub trim: f64,
    /// Starting transform; `None`: [`bounding_box_start`].
    pub initial: Option<Similarity>,
}

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions { max_iterations: 200, tolerance: 1e-12, with_scale: true, trim: 0.0, initial: None }
    }
}

/// Result of [`icp`].
#[derive(Debug, Clone)]
pub struct IcpResult {
    /// Maps source onto target.
    pub transform: Similarity,
    /// RMS nearest-neighbour distance (over the pairs kept) at the start and at the end.
    pub initial_rms: f64,
    /// RMS distance at the end.
    pub rms: f64,
    /// Iterations done.
    pub iterations: usize,
    /// Whether the RMS change fell below the tolerance.
    pub converged: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    let m = v.len() / 2;
    v.select_nth_unstable_by(m, f64::total_cmp);
    v[m]
}

/// Point-to-point ICP: aligns `source` onto `target` by a similarity (or rigid) transform.
/// Each iteration pairs every transformed source point with its nearest target point and solves
/// [`umeyama`] on the pairs from the original source coordinates.
pub fn icp(source: &[[f64; 3]], target: &[[f64; 3]], opts: &IcpOptions) -> Result<IcpResult, FaceSpaceError> {
    let grid = PointGrid::new(target)?;
    let mut t = match opts.initial {
        Some(t) => t,
        None => bounding_box_start(source, target)?,
    };
    let pair = |t: &Similarity| {
        let mut d2 = Vec::with_capacity(source.len());
        let mut dst = Vec::with_capacity(source.len());
        for &p in source {
            let (i, d) = grid.nearest(t.apply(p));
            d2.push(d);
            dst.push(target[i]);
        }
        let keep: Vec<bool> = if opts.trim > 0.0 {
            let lim = (opts.trim * median(d2.iter().map(|d| d.sqrt()).collect())).powi(2);
            d2.iter().map(|&d| d <= lim).collect()
        } else {
            vec![true; d2.len()]
        };
        let k = keep.iter().filter(|&&k| k).count().max(1);
        let rms = (d2.iter().zip(&keep).filter(|(_, k)| **k).map(|(d, _)| d).sum::<f64>() / k as f64).sqrt();
        (dst, keep, rms)
    };
    let (mut dst, mut keep, mut rms) = pair(&t);
    let initial_rms = rms;
    let mut iterations = 0;
    let mut converged = rms == 0.0;
    while !converged && iterations < opts.max_iterations {
        iterations += 1;
        let w: Vec<f64> = keep.iter().map(|&k| if k { 1.0 } else { 0.0 }).collect();
        t = umeyama(source, &dst, Some(&w), opts.with_scale)?;
        let (d2, k2, r2) = pair(&t);
        converged = r2 == 0.0 || (rms - r2).abs() <= opts.tolerance * r2.max(f64::MIN_POSITIVE);
        (dst, keep, rms) = (d2, k2, r2);
    }
    Ok(IcpResult { transform: t, initial_rms, rms, iterations, converged })
}

/// The iBUG-68 → model-vertex landmark map of eos' `ibug_to_sfm.txt`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LandmarkMap {
    /// `(iBUG number 1..=68, 0-based vertex)`, sorted by iBUG number.
    pub mappings: Vec<(u32, u32)>,
    /// iBUG numbers of the right / left face contour (`[contour_landmarks]`), if given.
    pub right_contour: Vec<u32>,
    /// iBUG numbers of the left face contour.
    pub left_contour: Vec<u32>,
}

impl LandmarkMap {
    /// Vertex of an iBUG landmark number.
    pub fn vertex(&self, ibug: u32) -> Option<u32> {
        self.mappings.binary_search_by_key(&ibug, |m| m.0).ok().map(|i| self.mappings[i].1)
    }
}

fn terr(what: &str, line: usize, reason: impl Into<String>) -> FaceSpaceError {
    FaceSpaceError::Text { what: what.to_string(), line, reason: reason.into() }
}

/// Parses the TOML subset of `ibug_to_sfm.txt`: `[landmark_mappings]` with `N = V` lines and
/// optional `[contour_landmarks]` with `right = [...]`, `left = [...]` (arrays may span lines).
/// `#` starts a comment. Other sections, and lines before the first section, are ignored.
pub fn parse_landmark_map(text: &str) -> Result<LandmarkMap, FaceSpaceError> {
    const W: &str = "landmark map";
    let mut map = LandmarkMap::default();
    let mut section = String::new();
    let mut pending: Option<(String, String, usize)> = None; // key, accumulated value, line
    for (i, raw) in text.lines().enumerate() {
        let ln = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if let Some((key, mut acc, at)) = pending.take() {
            acc.push(' ');
            acc.push_str(line);
            pending = close_array(&mut map, key, acc, at)?;
            continue;
        }
        if line.is_empty() {
            continue;
        }
        if line.starts_with('[') {
            section = line.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            continue;
        }
        if section != "landmark_mappings" && section != "contour_landmarks" {
            continue; // other sections (and anything before the first) are not ours
        }
        let (k, v) =
            line.split_once('=').ok_or_else(|| terr(W, ln, format!("expected KEY = VALUE, got {line:?}")))?;
        let k = k.trim().trim_matches('"');
        let v = v.trim();
        match section.as_str() {
            "landmark_mappings" => {
                let ib: u32 = k.parse().map_err(|_| terr(W, ln, format!("bad landmark number {k:?}")))?;
                let vx: u32 =
                    v.trim_matches('"').parse().map_err(|_| terr(W, ln, format!("bad vertex {v:?}")))?;
                if map.mappings.iter().any(|m| m.0 == ib) {
                    return Err(terr(W, ln, format!("landmark {ib} mapped twice")));
                }
                map.mappings.push((ib, vx));
            }
            "contour_landmarks" => {
                if !v.starts_with('[') {
                    return Err(terr(W, ln, format!("{k} must be an array")));
                }
                pending = close_array(&mut map, k.to_string(), v.to_string(), ln)?;
            }
            _ => {}
        }
    }
    if let Some((key, _, at)) = pending {
        return Err(terr(W, at, format!("array {key} is not closed")));
    }
    if map.mappings.is_empty() {
        return Err(terr(
            W,
            0,
            "no [landmark_mappings] entries (is it a landmark map such as eos' ibug_to_sfm.txt?)",
        ));
    }
    map.mappings.sort_unstable();
    Ok(map)
}

/// Stores a finished `right`/`left` array, or hands the unfinished one back.
fn close_array(
    map: &mut LandmarkMap,
    key: String,
    acc: String,
    at: usize,
) -> Result<Option<(String, String, usize)>, FaceSpaceError> {
    if !acc.contains(']') {
        return Ok(Some((key, acc, at)));
    }
    let list =
        parse_int_list(&acc).ok_or_else(|| terr("landmark map", at, format!("bad array for {key}")))?;
    match key.as_str() {
        "right" => map.right_contour = list,
        "left" => map.left_contour = list,
        _ => {}
    }
    Ok(None)
}

fn parse_int_list(s: &str) -> Option<Vec<u32>> {
    let a = s.find('[')?;
    let b = s.find(']')?;
    s.get(a + 1..b)?.split(',').map(str::trim).filter(|x| !x.is_empty()).map(|x| x.parse().ok()).collect()
}

/// Parses eos' `sfm_model_contours.json`: the `right_contour` and `left_contour` vertex lists.
pub fn parse_model_contours(json: &str) -> Result<(Vec<u32>, Vec<u32>), FaceSpaceError> {
    let get = |key: &str| {
        let q = format!("\"{key}\"");
        let at = json.find(&q).ok_or_else(|| terr("model contours", 0, format!("no {q}")))?;
        let rest = &json[at + q.len()..];
        parse_int_list(rest).ok_or_else(|| terr("model contours", 0, format!("bad array for {q}")))
    };
    Ok((get("right_contour")?, get("left_contour")?))
}

/// Similarity mapping model vertices onto measured landmarks: pairs each `(iBUG number, point)`
/// with its mapped vertex of `vertices` (unmapped numbers are skipped) and solves [`umeyama`].
pub fn align_landmarks(
    vertices: &[[f64; 3]],
    map: &LandmarkMap,
    landmarks: &[(u32, [f64; 3])],
    with_scale: bool,
) -> Result<Similarity, FaceSpaceError> {
    let mut src = Vec::new();
    let mut dst = Vec::new();
    for &(ib, p) in landmarks {
        if let Some(v) = map.vertex(ib) {
            let q = *vertices.get(v as usize).ok_or_else(|| {
                arg_err(format!("landmark {ib} maps to vertex {v}, model has {}", vertices.len()))
            })?;
            src.push(q);
            dst.push(p);
        }
    }
    umeyama(&src, &dst, None, with_scale)
}
