//! Wavefront OBJ input: bytes in, a validated [`Mesh`] out.
//!
//! Positions, faces and vertex colours (`v x y z r g b`) are read in the file's own vertex order, so that
//! vertex `k` of the mesh is the `k`-th `v` line of the file: poses, weight files and other tools agree on
//! the numbering. `tobj` reads the texture coordinates and the materials (`mtllib`, `usemtl`, `Kd`,
//! `map_Kd`); its triangles are matched corner by corner with ours. Polygons are split into fans (balanced
//! triangles above 16 corners) from a corner chosen so that no diagonal is an edge of the mesh or another
//! polygon's diagonal (a manifold quad mesh stays manifold); points and lines are ignored. Several objects and groups are merged.

use crate::error::{Error, ErrorKind, Result, Warning};
use crate::io::image::decode_texture;
use crate::math::Vec3;
use crate::mesh::{MAX_COORDINATE, Material, Mesh, MeshParts};
use std::borrow::Cow;

/// Reads an auxiliary file (MTL, texture) named by an OBJ, relative to the OBJ's folder.
pub type ResourceReader<'a> = &'a dyn Fn(&str) -> std::io::Result<Vec<u8>>;

/// What the scan of the `v` and `f` lines found.
struct Scan {
    positions: Vec<Vec3>,
    colors: Vec<[f32; 3]>,
    colors_complete: bool,
    triangles: Vec<[u32; 3]>,
    /// Where each polygon's split starts (see [`fan_starts`]), in file order.
    fan_starts: Vec<u32>,
    /// The first large face that visits a vertex more than once (its line, corners and triangles dropped).
    repeating_face: Option<(usize, usize, usize)>,
}

fn parse_error(name: &str, line: usize, message: impl std::fmt::Display) -> Error {
    Error::new(ErrorKind::Parse, format!("{name}: line {line}: {message}"))
}

/// Polygons of up to this many corners are split into a fan.
const FAN_MAX: usize = 16;

/// Fan starts tried for a larger polygon (each try is linear in its corners).
const LARGE_STARTS: usize = 3;

/// Splits a polygon's corners (vertex indices, in order) into triangles of corner positions, starting at
/// corner `first` (see [`fan_starts`]).
///
/// Small polygons become a fan from corner `first`. Larger ones are split in linear time into balanced
/// triangles: `(0, n/3, 2n/3)`, then each arc between two corners of a triangle at its middle corner (corner
/// positions counted from `first`), so a large convex polygon gives no fan of slivers (each as long as the
/// polygon), whose bounding boxes would make every later rasterisation quadratic. A large polygon that visits
/// a vertex more than once (not a simple polygon) keeps only the first of equal triangles, and none with a
/// repeated vertex; the result is a function of the indices' equality pattern and `first` only, so both
/// readings of a face (ours and `tobj`'s) agree. Returns how many triangles were dropped.
fn triangulate(corners: &[u32], first: u32, out: &mut Vec<[u32; 3]>) -> usize {
    let n = corners.len();
    let start = out.len();
    // Corner positions fit in u32: a face's line is shorter than the 2 GiB a mesh file may have.
    let turn = |t: [u32; 3]| t.map(|c| (c + first) % n as u32);
    if n <= FAN_MAX {
        out.extend((1..n.saturating_sub(1) as u32).map(|k| turn([0, k, k + 1])));
        return 0;
    }
    let n = n as u32;
    let (a, b) = (n / 3, 2 * n / 3);
    out.push(turn([0, a, b]));
    let mut arcs = vec![(0, a), (a, b), (b, n)];
    while let Some((i, j)) = arcs.pop() {
        if j - i >= 2 {
            let m = (i + j) / 2;
            out.push(turn([i, m, j % n]));
            arcs.push((m, j));
            arcs.push((i, m));
        }
    }
    let mut sorted = corners.to_vec();
    sorted.sort_unstable();
    if sorted.windows(2).all(|w| w[0] != w[1]) {
        return 0;
    }
    drop(sorted);
    let before = out.len();
    let key = |t: &[u32; 3]| {
        let mut k = t.map(|c| corners[c as usize]);
        k.sort_unstable();
        k
    };
    // Keep the first of equal triangles, in their order.
    let mut order: Vec<([u32; 3], u32)> =
        out[start..].iter().enumerate().map(|(p, t)| (key(t), p as u32)).collect();
    order.sort_unstable();
    order.dedup_by_key(|e| e.0);
    order.retain(|(k, _)| k[0] != k[1] && k[1] != k[2]);
    order.sort_unstable_by_key(|e| e.1);
    let kept: Vec<[u32; 3]> = order.iter().map(|&(_, p)| out[start + p as usize]).collect();
    out.truncate(start);
    out.extend(kept);
    before - out.len()
}

/// The diagonals (vertex pairs) of a polygon split from corner `first`, into `diagonals`.
fn diagonals_of(c: &[u32], first: u32, tris: &mut Vec<[u32; 3]>, diagonals: &mut Vec<(u32, u32)>) {
    tris.clear();
    triangulate(c, first, tris);
    diagonals.clear();
    let n = c.len() as u32;
    for t in tris.iter() {
        for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            let gap = (j + n - i) % n;
            if gap != 1 && gap != n - 1 {
                diagonals.push((c[i as usize], c[j as usize]));
            }
        }
    }
}

/// An undirected edge between two vertices, as one key.
fn edge_key(a: u32, b: u32) -> u64 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    (lo as u64) << 32 | hi as u64
}

/// The corner ranges of the polygons, from their end offsets.
fn polygon_ranges(ends: &[usize]) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
    ends.iter().scan(0, |from, &end| {
        let r = *from..end;
        *from = end;
        Some(r)
    })
}

/// The corner each polygon's split starts at (0 for triangles): the first whose diagonals are neither a
/// side of any polygon of the file nor a diagonal already chosen for an earlier one, nor join a vertex to
/// itself. A quad's fan diagonal may be an existing edge of the mesh (Blender's Suzanne has such quads);
/// splitting along it would make an edge of four faces out of a manifold polygon mesh. Where no start
/// avoids them, the first corner is kept.
fn fan_starts(corners: &[u32], ends: &[usize]) -> Vec<u32> {
    let mut starts = vec![0u32; ends.len()];
    if polygon_ranges(ends).all(|r| r.len() <= 3) {
        return starts;
    }
    let mut edges = std::collections::HashSet::new();
    for r in polygon_ranges(ends) {
        let c = &corners[r];
        edges.extend((0..c.len()).map(|k| edge_key(c[k], c[(k + 1) % c.len()])));
    }
    let mut tris = Vec::new();
    let mut diagonals = Vec::new();
    for (face, r) in polygon_ranges(ends).enumerate() {
        let c = &corners[r];
        if c.len() <= 3 {
            continue;
        }
        let tries = if c.len() <= FAN_MAX { c.len() } else { LARGE_STARTS } as u32;
        let free = (0..tries).find(|&first| {
            diagonals_of(c, first, &mut tris, &mut diagonals);
            diagonals.iter().all(|&(a, b)| a != b && !edges.contains(&edge_key(a, b)))
        });
        starts[face] = free.unwrap_or(0);
        diagonals_of(c, starts[face], &mut tris, &mut diagonals);
        edges.extend(diagonals.iter().map(|&(a, b)| edge_key(a, b)));
    }
    starts
}

/// Parses the numbers of a `v` line into the scan.
fn scan_vertex<'a>(
    tokens: impl Iterator<Item = &'a str>,
    s: &mut Scan,
    name: &str,
    number: usize,
) -> Result<()> {
    let mut values = [0.0f64; 6];
    let mut count = 0;
    for token in tokens.take(6) {
        values[count] = token
            .parse::<f64>()
            .map_err(|_| parse_error(name, number, format!("`{token}` is not a number in a vertex")))?;
        count += 1;
    }
    if count < 3 {
        return Err(parse_error(name, number, "a vertex needs three coordinates"));
    }
    if !values[..3].iter().all(|v| v.is_finite()) {
        return Err(parse_error(
            name,
            number,
            format!(
                "vertex {} has a non-finite coordinate (NaN or infinity); repair or re-export the mesh",
                s.positions.len() + 1
            ),
        ));
    }
    if let Some(v) = values[..3].iter().find(|v| v.abs() > MAX_COORDINATE) {
        return Err(parse_error(
            name,
            number,
            format!(
                "vertex {} has a coordinate of {v:e}, beyond the {MAX_COORDINATE:e} that hollowface computes with; scale the mesh down (e.g. to millimetres)",
                s.positions.len() + 1
            ),
        ));
    }
    s.positions.push(Vec3::new(values[0], values[1], values[2]));
    if count == 6 && values[3..].iter().all(|v| v.is_finite()) {
        s.colors.push([values[3] as f32, values[4] as f32, values[5] as f32]);
    } else {
        s.colors_complete = false;
    }
    Ok(())
}

/// Parses the vertex references of an `f` line into `corners` (0-based; they may refer to vertices of
/// later lines, checked at the end).
fn scan_corners<'a>(
    tokens: impl Iterator<Item = &'a str>,
    vertex_count: usize,
    corners: &mut Vec<u32>,
    name: &str,
    number: usize,
) -> Result<()> {
    corners.clear();
    for token in tokens {
        let first = token.split('/').next().unwrap_or("");
        let index: i64 = first.parse().map_err(|_| {
            parse_error(name, number, format!("`{token}` is not a vertex reference in a face"))
        })?;
        let resolved = match index {
            0 => return Err(parse_error(name, number, "a face refers to vertex 0 (OBJ counts from 1)")),
            i if i > 0 => i - 1,
            i => vertex_count as i64 + i,
        };
        if resolved < 0 || resolved > u32::MAX as i64 {
            return Err(parse_error(
                name,
                number,
                format!("a face refers to vertex {index}, which does not exist"),
            ));
        }
        corners.push(resolved as u32);
    }
    if corners.len() < 3 {
        return Err(parse_error(name, number, "a face needs at least three vertices"));
    }
    Ok(())
}

fn scan(text: &str, name: &str) -> Result<Scan> {
    let mut s = Scan {
        positions: Vec::new(),
        colors: Vec::new(),
        colors_complete: true,
        triangles: Vec::new(),
        fan_starts: Vec::new(),
        repeating_face: None,
    };
    let mut corners: Vec<u32> = Vec::new();
    // Every face's corners, one after another, with each face's end and line.
    let (mut all, mut ends, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    // The largest vertex reference of each face, with its line, to check once all vertices are known.
    let mut pending: Vec<(usize, u32)> = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let number = number + 1;
        let mut tokens = line.split_whitespace();
        match tokens.next() {
            Some("v") => scan_vertex(tokens, &mut s, name, number)?,
            Some("f") => {
                scan_corners(tokens, s.positions.len(), &mut corners, name, number)?;
                pending.push((number, corners.iter().copied().max().unwrap_or(0)));
                all.extend_from_slice(&corners);
                ends.push(all.len());
                lines.push(number);
            }
            _ => {}
        }
    }
    let count = s.positions.len();
    if let Some(&(line, index)) = pending.iter().find(|(_, i)| *i as usize >= count) {
        return Err(parse_error(
            name,
            line,
            format!("a face refers to vertex {} but the file has only {count} vertices", index as u64 + 1),
        ));
    }
    s.fan_starts = fan_starts(&all, &ends);
    let mut local: Vec<[u32; 3]> = Vec::new();
    for ((r, &first), &number) in polygon_ranges(&ends).zip(&s.fan_starts).zip(&lines) {
        let corners = &all[r];
        local.clear();
        let dropped = triangulate(corners, first, &mut local);
        if dropped > 0 && s.repeating_face.is_none() {
            s.repeating_face = Some((number, corners.len(), dropped));
        }
        s.triangles.extend(local.iter().map(|t| t.map(|c| corners[c as usize])));
    }
    Ok(s)
}

/// The file as text. Bytes that are not UTF-8 (a Latin-1 comment or object name) are accepted in comments
/// and names only, where they are decoded lossily; anywhere else, or a NUL byte near the start, means the
/// file is not an OBJ.
fn as_text<'a>(bytes: &'a [u8], name: &str) -> Result<Cow<'a, str>> {
    let head = &bytes[..bytes.len().min(4096)];
    if head.contains(&0) {
        return Err(Error::new(
            ErrorKind::Parse,
            format!("{name}: not a Wavefront OBJ file (it holds binary data)"),
        ));
    }
    if let Ok(text) = std::str::from_utf8(bytes) {
        return Ok(Cow::Borrowed(text));
    }
    for (k, line) in bytes.split(|&b| b == b'\n').enumerate() {
        if std::str::from_utf8(line).is_err() && !is_free_text(line) {
            return Err(parse_error(
                name,
                k + 1,
                "bytes that are not UTF-8 text outside a comment or a name (is it a Wavefront OBJ file? re-export it as UTF-8)",
            ));
        }
    }
    Ok(String::from_utf8_lossy(bytes))
}

/// True for a line whose words are free text: a comment, or an object, group or material name.
fn is_free_text(line: &[u8]) -> bool {
    let start = line.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(line.len());
    let line = &line[start..];
    let word_end = line.iter().position(|b| b.is_ascii_whitespace()).unwrap_or(line.len());
    line.starts_with(b"#") || matches!(&line[..word_end], b"o" | b"g" | b"usemtl" | b"mtllib" | b"s")
}

/// Reads only the vertex positions of an OBJ (for poses), in file order.
pub fn decode_obj_positions(bytes: &[u8], name: &str) -> Result<Vec<Vec3>> {
    let s = scan(&as_text(bytes, name)?, name)?;
    if s.positions.is_empty() {
        return Err(Error::new(ErrorKind::Parse, format!("{name}: not a Wavefront OBJ file (no `v` lines)")));
    }
    Ok(s.positions)
}

/// Decodes an OBJ file into a validated mesh.
///
/// `name` names the file in messages. `read_resource` loads the MTL files and textures it refers to; a
/// resource that cannot be read gives a [`Warning`], not an error (the mesh is then uncoloured).
pub fn decode_obj(bytes: &[u8], name: &str, read_resource: ResourceReader) -> Result<(Mesh, Vec<Warning>)> {
    let text = as_text(bytes, name)?;
    let s = scan(&text, name)?;
    if s.positions.is_empty() && s.triangles.is_empty() {
        return Err(Error::new(
            ErrorKind::InvalidMesh,
            format!("{name}: the file has no vertices and no faces (is it a Wavefront OBJ mesh?)"),
        ));
    }
    let mut warnings = Vec::new();
    if let Some((line, corners, dropped)) = s.repeating_face {
        warnings.push(Warning::new(
            "obj",
            format!(
                "{name}: line {line}: the face of {corners} corners visits a vertex more than once (it is not a simple polygon); {dropped} of its triangles repeat another or a vertex and were dropped"
            ),
        ));
    }
    let mut parts = MeshParts {
        vertex_colors: if s.colors_complete { s.colors } else { Vec::new() },
        positions: s.positions,
        triangles: s.triangles,
        ..Default::default()
    };
    if !parts.triangles.is_empty() && has_attributes(&text) {
        attributes_from_tobj(&text, name, read_resource, &s.fan_starts, &mut parts, &mut warnings);
    }
    let mesh =
        Mesh::new(parts).map_err(|e| Error::with_source(ErrorKind::InvalidMesh, name.to_string(), e))?;
    if mesh.degenerate_count() > 0 {
        warnings.push(Warning::new(
            "obj",
            format!(
                "{name}: {} of {} triangles have zero area",
                mesh.degenerate_count(),
                mesh.triangle_count()
            ),
        ));
    }
    Ok((mesh, warnings))
}

/// True when the file has texture coordinates or materials, the attributes read through `tobj` (a second
/// reading, spared to plain meshes).
fn has_attributes(text: &str) -> bool {
    text.lines().any(|l| {
        let word = l.split_whitespace().next();
        matches!(word, Some("vt" | "mtllib" | "usemtl"))
    })
}

/// Checks what `tobj` 4 would panic on in a material library: a colour (`Ka`, `Kd`, `Ks`, `Ke`) with
/// fewer than three numbers.
fn check_mtl(text: &str) -> std::result::Result<(), String> {
    for (k, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        if let Some(key @ ("Ka" | "Kd" | "Ks" | "Ke")) = words.next()
            && words.take(3).count() < 3
        {
            return Err(format!("line {}: `{key}` needs three numbers (r g b)", k + 1));
        }
    }
    Ok(())
}

/// Fills texture coordinates and materials from `tobj`, matched with the scanned triangles.
fn attributes_from_tobj(
    text: &str,
    name: &str,
    read_resource: ResourceReader,
    fan_starts: &[u32],
    parts: &mut MeshParts,
    warnings: &mut Vec<Warning>,
) {
    // Polygons are kept whole and split by [`triangulate`], as in the scan.
    // `..Default::default()` keeps this compiling when a tobj feature adds fields (see CRATES.md).
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut reader = std::io::BufReader::new(text.as_bytes());
    let mtl_failure = std::cell::RefCell::new(None);
    let loaded = tobj::load_obj_buf(&mut reader, &options, |path| {
        let bytes = read_resource(&path.to_string_lossy()).map_err(|e| {
            *mtl_failure.borrow_mut() = Some(e.to_string());
            tobj::LoadError::OpenFileFailed
        })?;
        // Like the OBJ, a Latin-1 comment or name does not make the library unreadable.
        let text = String::from_utf8_lossy(&bytes);
        if let Err(why) = check_mtl(&text) {
            *mtl_failure.borrow_mut() = Some(format!("{}: {why}", path.display()));
            return Err(tobj::LoadError::MaterialParseError);
        }
        tobj::load_mtl_buf(&mut std::io::BufReader::new(text.as_bytes()))
    });
    let (models, materials) = match loaded {
        Ok(x) => x,
        Err(e) => {
            warnings.push(Warning::new(
                "obj",
                format!("{name}: texture coordinates and materials ignored ({e})"),
            ));
            return;
        }
    };
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            let e = mtl_failure.into_inner().unwrap_or_else(|| e.to_string());
            if text.lines().any(|l| l.trim_start().starts_with("mtllib")) {
                warnings.push(Warning::new(
                    "obj",
                    format!("{name}: material library not read ({e}); no colours"),
                ));
            }
            Vec::new()
        }
    };
    let faces = tobj_triangles(&models, fan_starts);
    let total: usize = faces.iter().map(Vec::len).sum();
    if total != parts.triangles.len() {
        warnings.push(Warning::new(
            "obj",
            format!(
                "{name}: texture coordinates and materials ignored (tobj found {total} triangles, hollowface {})",
                parts.triangles.len()
            ),
        ));
        return;
    }
    let any_uv = models.iter().any(|m| !m.mesh.texcoord_indices.is_empty());
    let any_material = models.iter().any(|m| m.mesh.material_id.is_some_and(|id| id < materials.len()));
    let mut corner_uv = Vec::with_capacity(if any_uv { 3 * total } else { 0 });
    let mut triangle_materials = Vec::with_capacity(if any_material { total } else { 0 });
    let mut triangle = 0usize;
    for (model, corners) in models.iter().zip(&faces) {
        let mesh = &model.mesh;
        let material = mesh.material_id.filter(|&id| id < materials.len());
        for (k, &corner) in corners.iter().flatten().enumerate() {
            // The corner must be the same vertex position in both readings.
            let ours = parts.positions[parts.triangles[triangle + k / 3][k % 3] as usize];
            let local = mesh.indices[corner] as usize;
            let p = &mesh.positions[3 * local..3 * local + 3];
            let same = (0..3).all(|c| (p[c] as f64 - ours[c]).abs() <= 1e-5 * (1.0 + ours[c].abs()));
            if !same {
                warnings.push(Warning::new(
                    "obj",
                    format!("{name}: texture coordinates and materials ignored (face order not understood)"),
                ));
                return;
            }
            if any_uv {
                let uv = mesh
                    .texcoord_indices
                    .get(corner)
                    .and_then(|&t| mesh.texcoords.get(2 * t as usize..2 * t as usize + 2))
                    .map_or([0.0, 0.0], |t| [t[0], t[1]]);
                corner_uv.push(uv);
            }
        }
        let count = corners.len();
        if any_material {
            // Triangles without a material get the last, default one.
            triangle_materials.extend(std::iter::repeat_n(material.unwrap_or(materials.len()) as u32, count));
        }
        triangle += count;
    }
    parts.corner_uv = corner_uv;
    if any_material {
        parts.triangle_materials = triangle_materials;
        parts.materials = materials
            .iter()
            .map(|m| Material {
                name: m.name.clone(),
                diffuse: m.diffuse.unwrap_or([0.8, 0.8, 0.8]),
                texture: m
                    .diffuse_texture
                    .as_ref()
                    .and_then(|t| load_texture(t, name, read_resource, warnings)),
            })
            .collect();
        parts.materials.push(Material { name: "default".into(), diffuse: [0.8, 0.8, 0.8], texture: None });
    }
}

/// The triangles of each `tobj` model, as positions into its corner arrays, split like the scan's (the
/// models' faces, one model after another, are the file's faces in order, each split from its fan start).
fn tobj_triangles(models: &[tobj::Model], fan_starts: &[u32]) -> Vec<Vec<[usize; 3]>> {
    let mut local = Vec::new();
    let mut starts = fan_starts.iter().copied();
    models
        .iter()
        .map(|model| {
            let mesh = &model.mesh;
            let mut triangles = Vec::new();
            let mut start = 0usize;
            let arities = mesh.face_arities.iter().map(|&a| a as usize);
            // No arities: every face is a triangle.
            let arities: Box<dyn Iterator<Item = usize>> = if mesh.face_arities.is_empty() {
                Box::new(std::iter::repeat_n(3, mesh.indices.len() / 3))
            } else {
                Box::new(arities)
            };
            for arity in arities {
                let Some(corners) = mesh.indices.get(start..start + arity) else { break };
                local.clear();
                triangulate(corners, starts.next().unwrap_or(0), &mut local);
                triangles.extend(local.iter().map(|t| t.map(|c| start + c as usize)));
                start += arity;
            }
            triangles
        })
        .collect()
}

fn load_texture(
    reference: &str,
    obj: &str,
    read_resource: ResourceReader,
    warnings: &mut Vec<Warning>,
) -> Option<crate::mesh::Texture> {
    // `map_Kd` may carry options before the file name (`-bm 1 skin.png`): try the whole text, then its last word.
    let mut candidates = vec![reference.trim().to_string()];
    if let Some(last) = reference.split_whitespace().last() {
        candidates.push(last.to_string());
    }
    let mut reason = String::from("not found");
    for candidate in candidates {
        match read_resource(&candidate) {
            Ok(bytes) => match decode_texture(&bytes) {
                Ok(t) => return Some(t),
                Err(e) => reason = e.to_string(),
            },
            Err(e) => reason = e.to_string(),
        }
    }
    warnings.push(Warning::new("obj", format!("{obj}: texture `{reference}` not used ({reason})")));
    None
}

/// Reads an OBJ file and the MTL files and textures it names (relative to its folder).
pub fn load_obj(path: &std::path::Path) -> Result<(Mesh, Vec<Warning>)> {
    let name = path.display().to_string();
    let bytes = crate::io::fs::read_capped(path, crate::io::fs::MESH_CAP)?;
    let dir = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    // Material libraries and textures: regular files only, at most an image's cap.
    let reader = move |rel: &str| {
        crate::io::fs::read_capped(&dir.join(rel.replace('\\', "/")), crate::io::fs::IMAGE_CAP)
            .map_err(|e| std::io::Error::other(e.to_string()))
    };
    decode_obj(&bytes, &name, &reader)
}

/// Reads the vertex positions of an OBJ file (a pose).
pub fn load_obj_positions(path: &std::path::Path) -> Result<Vec<Vec3>> {
    let bytes = crate::io::fs::read_capped(path, crate::io::fs::MESH_CAP)?;
    decode_obj_positions(&bytes, &path.display().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn no_resources(_: &str) -> std::io::Result<Vec<u8>> {
        Err(std::io::Error::from(std::io::ErrorKind::NotFound))
    }

    fn check(text: &str, expected: std::result::Result<(usize, usize), &str>) {
        match (decode_obj(text.as_bytes(), "t.obj", &no_resources), expected) {
            (Ok((mesh, _)), Ok(counts)) => assert_eq!((mesh.vertex_count(), mesh.triangle_count()), counts),
            (Err(e), Err(needle)) => assert!(e.to_string().contains(needle), "{e} lacks {needle}"),
            (got, want) => panic!("got {:?}, want {want:?}", got.map(|(m, _)| m.triangle_count())),
        }
    }

    #[test]
    fn decodes_and_rejects() {
        // A quad split into two triangles, with an unused vertex kept in file order.
        check("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 9 9 9\nf 1 2 3 4\n", Ok((5, 2)));
        // Negative (relative) indices and slashes.
        check("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf -3/1 -2/1 -1/1\n", Ok((3, 1)));
        check("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", Err("line 2: vertex 2 has a non-finite"));
        check(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n",
            Err("line 4: a face refers to vertex 7 but the file has only 3"),
        );
        check("v 0 0 0\nv 1 0 0\nf 1 2\n", Err("at least three"));
        check("", Err("no vertices and no faces"));
        check("v 0 0 0\nv 1 0 0\nv 0 1 0\n", Err("no triangles"));
        check("v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", Err("zero area"));
        check("v 0 0 x\n", Err("`x` is not a number"));
    }

    #[test]
    fn binary_is_not_obj() {
        let err = decode_obj(b"\x89PNG\r\n\x1a\n\0\0\0", "x.png", &no_resources).unwrap_err();
        assert!(err.to_string().contains("x.png: not a Wavefront OBJ"), "{err}");
    }

    #[test]
    fn vertex_colours_and_textures() {
        let obj = "mtllib m.mtl\nv 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl skin\nf 1/1 2/2 3/3\n";
        let mtl = b"newmtl skin\nKd 0.5 0.5 0.5\nmap_Kd skin.png\n".to_vec();
        let png = crate::io::image::encode_rgb8(&crate::io::image::RgbImage {
            width: 1,
            height: 1,
            pixels: vec![[10, 20, 30]],
        })
        .unwrap();
        let reader = move |p: &str| match p {
            "m.mtl" => Ok(mtl.clone()),
            "skin.png" => Ok(png.clone()),
            _ => Err(std::io::Error::from(std::io::ErrorKind::NotFound)),
        };
        let (mesh, warnings) = decode_obj(obj.as_bytes(), "t.obj", &reader).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert!(mesh.vertex_colors().is_some() && mesh.has_texture());
        assert_eq!(mesh.corner_uv().unwrap()[1], [1.0, 0.0]);
        let c = mesh.albedo_at(0, [1.0, 0.0, 0.0]).unwrap();
        assert!((c[2] - 30.0 / 255.0).abs() < 1e-6);
    }

    /// How many triangles share each undirected edge.
    fn edge_faces(triangles: &[[u32; 3]]) -> std::collections::HashMap<u64, usize> {
        let mut counts = std::collections::HashMap::new();
        for t in triangles {
            for k in 0..3 {
                *counts.entry(edge_key(t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        counts
    }

    /// A unit cube of quads whose top face is split into two quads by a vertex raised above its middle
    /// (valence 2): a fan from each quad's first corner gives both the same diagonal, an edge of 4 faces.
    /// Every vertex has a texture coordinate, its x and y.
    fn split_cube() -> String {
        let v = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.], [0., 0., 1.], [1., 0., 1.]];
        let v = [&v[..], &[[1., 1., 1.], [0., 1., 1.], [0.5, 0.5, 1.1]]].concat();
        let faces: [&[u32]; 7] = [
            &[1, 4, 3, 2],
            &[1, 2, 6, 5],
            &[2, 3, 7, 6],
            &[3, 4, 8, 7],
            &[4, 1, 5, 8],
            &[5, 6, 7, 9],
            &[5, 9, 7, 8],
        ];
        let mut obj: String =
            v.iter().map(|p| format!("v {} {} {}\nvt {} {}\n", p[0], p[1], p[2], p[0], p[1])).collect();
        for f in faces {
            obj += &format!("f {}\n", f.iter().map(|i| format!("{i}/{i}")).collect::<Vec<_>>().join(" "));
        }
        obj
    }

    #[test]
    fn quad_meshes_split_without_non_manifold_edges() {
        let (mesh, warnings) = decode_obj(split_cube().as_bytes(), "t.obj", &no_resources).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let counts = edge_faces(mesh.triangles());
        assert_eq!(mesh.triangle_count(), 14);
        assert!(counts.values().all(|&c| c == 2), "{counts:?}");
        // Each corner keeps its own texture coordinate: its vertex's x and y.
        let uv = mesh.corner_uv().unwrap();
        for (t, tri) in mesh.triangles().iter().enumerate() {
            for k in 0..3 {
                let p = mesh.positions()[tri[k] as usize];
                assert_eq!(uv[3 * t + k], [p[0] as f32, p[1] as f32], "triangle {t} corner {k}");
            }
        }
        // A quad whose fan diagonal is an edge of two triangles: a tetrahedron.
        let tetra = "v 0 0 0\nv 1 0 1\nv 1 1 0\nv 0 1 1\nf 1 2 3 4\nf 1 3 2\nf 1 4 3\n";
        let (mesh, _) = decode_obj(tetra.as_bytes(), "t.obj", &no_resources).unwrap();
        let counts = edge_faces(mesh.triangles());
        assert_eq!((counts.len(), mesh.triangle_count()), (6, 4));
        assert!(counts.values().all(|&c| c == 2), "{counts:?}");
    }

    #[test]
    fn fan_starts_avoid_existing_edges_and_chosen_diagonals() {
        // A quad and a pentagon: the quad's diagonal 0-2 is a side of the pentagon, so it starts at 1.
        let corners = [0, 1, 2, 3, 0, 2, 4, 5, 6];
        assert_eq!(fan_starts(&corners, &[4, 9]), vec![1, 0]);
        // Triangles only: no choice to make.
        assert_eq!(fan_starts(&[0, 1, 2, 2, 1, 3], &[3, 6]), vec![0, 0]);
    }

    #[test]
    fn missing_texture_is_a_warning() {
        let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
        let (mesh, warnings) = decode_obj(obj.as_bytes(), "t.obj", &no_resources).unwrap();
        assert_eq!(mesh.triangle_count(), 1);
        assert!(warnings.iter().any(|w| w.message.contains("material library")), "{warnings:?}");
    }
}

/// Encodes a mesh as OBJ text.
///
/// With `material = Some((mtl_file, material_name))` the file refers to that MTL library and material and
/// writes the mesh's texture coordinates (one `vt` per vertex when every corner of a vertex agrees, else one
/// per corner). Coordinates are written with 6 decimals.
pub fn encode_obj(mesh: &Mesh, header: &str, material: Option<(&str, &str)>) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.vertex_count() * 40 + mesh.triangle_count() * 30);
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let uv = material.and(mesh.corner_uv());
    if let Some((mtl, name)) = material {
        let _ = writeln!(s, "mtllib {mtl}");
        let _ = writeln!(s, "usemtl {name}");
    }
    for p in mesh.positions() {
        let _ = writeln!(s, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z);
    }
    // One texture coordinate per vertex when the corners agree.
    let per_vertex = uv.and_then(|uv| {
        let mut per: Vec<Option<[f32; 2]>> = vec![None; mesh.vertex_count()];
        for (t, tri) in mesh.triangles().iter().enumerate() {
            for c in 0..3 {
                let slot = &mut per[tri[c] as usize];
                match slot {
                    Some(existing) if *existing != uv[3 * t + c] => return None,
                    _ => *slot = Some(uv[3 * t + c]),
                }
            }
        }
        Some(per)
    });
    match (uv, per_vertex) {
        (Some(_), Some(per)) => {
            for t in &per {
                let t = t.unwrap_or([0.0, 0.0]);
                let _ = writeln!(s, "vt {:.6} {:.6}", t[0], t[1]);
            }
            for tri in mesh.triangles() {
                let [a, b, c] = tri.map(|i| i + 1);
                let _ = writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}");
            }
        }
        (Some(uv), None) => {
            for t in uv {
                let _ = writeln!(s, "vt {:.6} {:.6}", t[0], t[1]);
            }
            for (k, tri) in mesh.triangles().iter().enumerate() {
                let [a, b, c] = tri.map(|i| i + 1);
                let _ = writeln!(s, "f {a}/{} {b}/{} {c}/{}", 3 * k + 1, 3 * k + 2, 3 * k + 3);
            }
        }
        _ => {
            for tri in mesh.triangles() {
                let [a, b, c] = tri.map(|i| i + 1);
                let _ = writeln!(s, "f {a} {b} {c}");
            }
        }
    }
    s
}

/// An MTL library with one material whose diffuse texture is `texture`.
pub fn encode_mtl(material_name: &str, texture: &str) -> String {
    format!("newmtl {material_name}\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\nillum 1\nmap_Kd {texture}\n")
}

#[cfg(test)]
mod encode_tests {
    use super::*;

    #[test]
    fn encode_then_decode() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
        let (mesh, _) =
            decode_obj(text.as_bytes(), "t.obj", &|_| Err(std::io::ErrorKind::NotFound.into())).unwrap();
        let again = encode_obj(&mesh, "test", None);
        let (back, _) =
            decode_obj(again.as_bytes(), "u.obj", &|_| Err(std::io::ErrorKind::NotFound.into())).unwrap();
        assert_eq!(back.triangles(), mesh.triangles());
        assert_eq!(back.positions(), mesh.positions());
    }
}

#[cfg(test)]
mod fuzz_tests {
    use super::*;

    /// Mutations of a valid textured OBJ (bytes flipped, lines cut, tokens repeated) never panic: each gives
    /// a mesh or an error.
    #[test]
    fn mutated_files_never_panic() {
        let base: &[u8] = b"mtllib m.mtl\no a\nv 0 0 0 1 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0.5\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\nusemtl x\nf 1/1/1 2/2/1 3/3/1 4/1/1\ng b\nf -1 -2 -3\nl 1 2\np 3\n";
        let alphabet = b" \n/-0123456789.evftn#";
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let reader =
            |_: &str| -> std::io::Result<Vec<u8>> { Ok(b"newmtl x\nKd 1 0 0\nmap_Kd t.png\n".to_vec()) };
        for _ in 0..3000 {
            let mut bytes = base.to_vec();
            for _ in 0..(next() % 6 + 1) {
                let at = (next() as usize) % bytes.len();
                match next() % 4 {
                    0 => bytes[at] = alphabet[(next() as usize) % alphabet.len()],
                    1 => bytes.truncate(at.max(1)),
                    2 => {
                        let piece = bytes[at..(at + 8).min(bytes.len())].to_vec();
                        bytes.splice(at..at, piece);
                    }
                    _ => bytes[at] = (next() % 256) as u8,
                }
            }
            let _ = decode_obj(&bytes, "fuzz.obj", &reader);
            let _ = decode_obj_positions(&bytes, "fuzz.obj");
        }
    }
}
