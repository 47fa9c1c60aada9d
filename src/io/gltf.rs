//! glTF 2.0 input (`.gltf` with its buffers and images, or `.glb`): bytes in, a [`GltfScene`] out.
//!
//! The document is parsed by the `gltf` crate (its accessor readers only: buffers are resolved here,
//! `data:` URIs with base64 or files beside the `.gltf`, and base-colour textures are decoded by
//! [`crate::io::image`]). Before any accessor is read, every buffer, view and accessor is checked against
//! the bytes there are and every attribute's type against what it must be, so a truncated or malformed file
//! is an error that names the file and the part, never a panic.
//!
//! The scene's nodes are walked from its roots depth first (children in order); every mesh node's
//! primitives become [`Part`]s in that order, and vertex `k` of the scene is vertex `k` of the parts laid
//! end to end (each primitive's vertices in accessor order). Triangle strips and fans become triangles
//! (the spec's corner order, triangles with a repeated vertex dropped); points and lines are skipped with a
//! warning. Texture coordinates are turned to hollowface's convention (`v = 0` at the bottom), base-colour
//! factors and vertex colours from linear to sRGB like the textures' pixels; a texture is used without its
//! factor. glTF is Y-up with the model facing +Z, as hollowface is, so no axis changes.

use crate::animation::{Clip, Part, Rig};
use crate::io::obj::ResourceReader;
use crate::math::Vec3;
use crate::mesh::{Mesh, MeshParts};
use crate::{Error, ErrorKind, Result, Warning};
use gltf::accessor::{Accessor, DataType, Dimensions};

/// A glTF scene: its rig (nodes, parts, clips) and the surface of its merged mesh.
#[derive(Clone, Debug)]
pub struct GltfScene {
    /// The nodes, mesh parts and animation clips.
    pub rig: Rig,
    /// Triangles, texture coordinates, colours and materials of the merged mesh (no positions).
    surface: MeshParts,
    /// The file's name, for messages.
    name: String,
}

impl GltfScene {
    /// The merged mesh with the given positions (from [`Rig::evaluate`]).
    pub fn mesh(&self, positions: Vec<Vec3>) -> Result<Mesh> {
        Mesh::new(MeshParts { positions, ..self.surface.clone() })
            .map_err(|e| Error::new(ErrorKind::InvalidMesh, format!("{}: {e}", self.name)))
    }

    /// The clip named `which`, or at index `which` (default: the first), or an error listing the clips.
    pub fn clip(&self, which: Option<&str>) -> Result<&Clip> {
        let clips = &self.rig.clips;
        let found = match which {
            None => clips.first(),
            Some(w) => clips
                .iter()
                .find(|c| c.name == w)
                .or_else(|| w.parse::<usize>().ok().and_then(|i| clips.get(i))),
        };
        found.ok_or_else(|| {
            let names: Vec<String> =
                clips.iter().enumerate().map(|(i, c)| format!("{i}: `{}`", c.name)).collect();
            let what = match which {
                None => "has no animation".to_string(),
                Some(w) => format!("has no animation named or numbered `{w}`"),
            };
            let list = if names.is_empty() {
                "export the clip with the file, or give poses with --pose or --weights".to_string()
            } else {
                format!("its animations are {}", names.join(", "))
            };
            Error::new(ErrorKind::InvalidOptions, format!("{}: the file {what}; {list}", self.name))
        })
    }
}

/// True for a path whose extension is `.gltf` or `.glb` (any case).
pub fn is_gltf_path(path: &std::path::Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// Reads a `.gltf` or `.glb` file and the buffers and textures it names (relative to its folder).
pub fn load_gltf(path: &std::path::Path) -> Result<(GltfScene, Vec<Warning>)> {
    let name = path.display().to_string();
    let bytes = crate::io::fs::read_capped(path, crate::io::fs::MESH_CAP)?;
    let dir = path.parent().map(|p| p.to_path_buf()).unwrap_or_default();
    let reader = move |rel: &str| {
        crate::io::fs::read_capped(&dir.join(rel), crate::io::fs::MESH_CAP)
            .map_err(|e| std::io::Error::other(e.to_string()))
    };
    decode_gltf(&bytes, &name, &reader)
}

/// Decodes a glTF 2.0 file (JSON or binary). `name` names it in messages; `read_resource` reads the files
/// its buffers and images name. A texture that cannot be read is a warning; a buffer is an error.
pub fn decode_gltf(
    bytes: &[u8],
    name: &str,
    read_resource: ResourceReader,
) -> Result<(GltfScene, Vec<Warning>)> {
    let bad = |message: String| Error::new(ErrorKind::Parse, format!("{name}: {message}"));
    check_glb_header(bytes).map_err(bad)?;
    let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| {
        bad(format!("not a readable glTF 2.0 file ({e}); re-export it as glTF 2.0 (.gltf or .glb)"))
    })?;
    let required: Vec<&str> = gltf.extensions_required().collect();
    if !required.is_empty() {
        return Err(bad(format!(
            "the file requires the extension(s) {}, which hollowface does not read; export without them (no mesh compression or quantization)",
            required.join(", ")
        )));
    }
    let gltf::Gltf { document, blob } = gltf;
    let json = document.into_json();
    check_unvalidated(&json).map_err(bad)?;
    let document = match gltf::Document::from_json(json) {
        Ok(d) => d,
        Err(gltf::Error::Validation(errors)) => {
            let list: Vec<String> = errors.iter().take(3).map(|(path, e)| format!("{path}: {e}")).collect();
            return Err(bad(format!("not a valid glTF 2.0 file ({})", list.join("; "))));
        }
        Err(e) => return Err(bad(format!("not a valid glTF 2.0 file ({e})"))),
    };
    let buffers = resolve_buffers(&document, blob, name, read_resource)?;
    check_layout(&document, &buffers).map_err(bad)?;
    let mut warnings = Vec::new();
    let mut reader = SceneReader { doc: &document, buffers: &buffers, name, warnings: &mut warnings };
    let (rig, surface) = reader.read(read_resource)?;
    rig.check().map_err(bad)?;
    Ok((GltfScene { rig, surface, name: name.to_string() }, warnings))
}

/// What the `gltf-json` 1.4.1 validation relies on or leaves out, and `gltf` would panic on: every
/// primitive attribute names an existing accessor (the validation indexes the accessors by POSITION before
/// checking it), and every animation channel targets an existing node with a known path (not validated).
fn check_unvalidated(root: &gltf::json::Root) -> std::result::Result<(), String> {
    for (a, animation) in root.animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let target = &channel.target;
            if target.node.value() >= root.nodes.len() {
                return Err(format!(
                    "animation {a}, channel {c} targets node {}, which does not exist",
                    target.node.value()
                ));
            }
            if !matches!(target.path, gltf::json::validation::Checked::Valid(_)) {
                return Err(format!(
                    "animation {a}, channel {c} has a target path that is not translation, rotation, scale or weights"
                ));
            }
        }
    }
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive.attributes.values().find(|i| i.value() >= root.accessors.len()) {
                return Err(format!(
                    "mesh {m}, primitive {p} names accessor {}, but the file has {} accessors",
                    index.value(),
                    root.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

/// A binary glTF's header: magic, version 2, and a length that the bytes hold.
fn check_glb_header(bytes: &[u8]) -> std::result::Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    let word = |i: usize| bytes.get(i..i + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err("the .glb header is cut short: the file is truncated".into());
    };
    if version != 2 {
        return Err(format!("a binary glTF of version {version}; hollowface reads glTF 2.0"));
    }
    if length < 20 || length > bytes.len() {
        return Err(format!(
            "the .glb header declares {length} bytes but the file has {}: the file is truncated or damaged",
            bytes.len()
        ));
    }
    Ok(())
}

/// Each buffer's bytes: the `.glb`'s binary chunk, a `data:` URI, or a file beside the `.gltf`.
fn resolve_buffers(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    name: &str,
    read: ResourceReader,
) -> Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let (data, source) = match buffer.source() {
            gltf::buffer::Source::Bin => (blob.take(), "the .glb's binary chunk".to_string()),
            gltf::buffer::Source::Uri(uri) => {
                (Some(read_uri(uri, name, &format!("buffer {i}"), read)?), short_uri(uri))
            }
        };
        let Some(data) = data else {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "{name}: buffer {i} refers to the binary chunk, which the file lacks: the file is truncated or damaged"
                ),
            ));
        };
        if data.len() < buffer.length() {
            return Err(Error::new(
                ErrorKind::Parse,
                format!(
                    "{name}: buffer {i} ({source}) has {} bytes where the file declares {}: it is truncated",
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

fn short_uri(uri: &str) -> String {
    if uri.starts_with("data:") { "a data URI".into() } else { format!("`{uri}`") }
}

/// The bytes a URI names: base64 `data:` URIs decoded, others read as a path relative to the file.
fn read_uri(uri: &str, name: &str, what: &str, read: ResourceReader) -> Result<Vec<u8>> {
    use base64::Engine;
    if let Some(rest) = uri.strip_prefix("data:") {
        let payload = rest.split_once(";base64,").map(|(_, p)| p).ok_or_else(|| {
            Error::new(ErrorKind::Parse, format!("{name}: {what} has a data URI that is not base64"))
        })?;
        return base64::engine::general_purpose::STANDARD.decode(payload.trim_end()).map_err(|e| {
            Error::new(
                ErrorKind::Parse,
                format!("{name}: {what} has a data URI whose base64 is invalid ({e})"),
            )
        });
    }
    let path = percent_decode(uri);
    read(&path).map_err(|e| {
        Error::new(
            ErrorKind::Io,
            format!("{name}: {what} is the file `{path}`, which could not be read ({e}); keep it beside the .gltf, or export a .glb"),
        )
    })
}

/// `%20` and the like in a relative URI.
fn percent_decode(uri: &str) -> String {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Every view inside its buffer and every accessor inside its view (with a stride that holds an element),
/// so that no reader of the `gltf` crate can index past its bytes or underflow.
fn check_layout(doc: &gltf::Document, buffers: &[Vec<u8>]) -> std::result::Result<(), String> {
    for view in doc.views() {
        let len = buffers[view.buffer().index()].len();
        if view.offset().checked_add(view.length()).is_none_or(|end| end > len) {
            return Err(format!(
                "buffer view {} runs past the end of its buffer: the file is truncated or damaged",
                view.index()
            ));
        }
    }
    let fits = |view: &gltf::buffer::View, offset: usize, count: usize, size: usize| {
        let stride = view.stride().unwrap_or(size);
        count >= 1
            && stride >= size
            && (count - 1)
                .checked_mul(stride)
                .and_then(|s| s.checked_add(offset + size))
                .is_some_and(|end| end <= view.length())
    };
    for a in doc.accessors() {
        let ok = a.view().is_none_or(|v| fits(&v, a.offset(), a.count(), a.size()))
            && a.sparse().is_none_or(|s| {
                let (i, v) = (s.indices(), s.values());
                fits(&i.view(), i.offset(), s.count(), i.index_type().size())
                    && fits(&v.view(), v.offset(), s.count(), a.size())
            });
        if !ok || a.count() == 0 {
            return Err(format!(
                "accessor {} does not fit in its buffer view: the file is truncated or damaged",
                a.index()
            ));
        }
    }
    Ok(())
}

/// Checks an accessor's component type and dimensions against those allowed for what it holds.
fn check_type(
    a: &Accessor,
    what: &str,
    types: &[DataType],
    dims: Dimensions,
) -> std::result::Result<(), String> {
    if !types.contains(&a.data_type()) || a.dimensions() != dims {
        return Err(format!(
            "{what} (accessor {}) is {:?} {:?}, where {dims:?} of {types:?} is needed (quantized or compressed data is not read; export plain floats)",
            a.index(),
            a.data_type(),
            a.dimensions()
        ));
    }
    if a.view().is_none() && a.sparse().is_none() {
        return Err(format!("{what} (accessor {}) has no data", a.index()));
    }
    Ok(())
}

/// What one primitive brings to the merged mesh.
struct Primitive {
    part: Part,
    triangles: Vec<[u32; 3]>,
    uv: Option<Vec<[f32; 2]>>,
    colors: Option<Vec<[f32; 3]>>,
    material: Option<usize>,
}

/// Reads the scene: its nodes, parts and clips, and the merged mesh's surface.
struct SceneReader<'a> {
    doc: &'a gltf::Document,
    buffers: &'a [Vec<u8>],
    name: &'a str,
    warnings: &'a mut Vec<Warning>,
}

mod scene;
