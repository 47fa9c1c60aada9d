//! 3MF output: a solid (and its colour) in, the bytes of a 3MF package out.
//!
//! A 3MF is an OPC package, a zip of XML parts (3MF Core Specification 1.4, Materials and Properties
//! Extension 1.2.1): `[Content_Types].xml`, `_rels/.rels` and the model `3D/3dmodel.model`, in
//! millimetres, one object of type `model` and one build item, placed as the solid is (the solid already
//! stands on the bed, so the item has no transform).
//!
//! Colour comes in one of two forms:
//! - a texture: the PNG as `/3D/Textures/albedo.png` (a relationship from the model part), an
//!   `m:texture2d`, an `m:texture2dgroup` with one coordinate per vertex, and each triangle's corners
//!   pointing at its vertices' coordinates;
//! - a palette of filament colours: core `basematerials` with `displaycolor`, each triangle's `p1`, and
//!   the painted colour of the slicers that ignore 3MF materials: PrusaSlicer's
//!   `slic3rpe:mmu_segmentation` and Bambu Studio's (and OrcaSlicer's) `paint_color`, see [`paint_code`].
//!
//! The bytes are deterministic: fixed entry order, fixed timestamps (1980-01-01), fixed compression.

use crate::error::{Error, ErrorKind, Result};
use crate::solid::Solid;
use std::fmt::Write as _;
use std::io::Write as _;

/// The colour of a 3MF's triangles.
#[derive(Clone, Copy, Debug)]
pub enum ThreeMfColour<'a> {
    /// Geometry only.
    None,
    /// A PNG texture and one texture coordinate per vertex of the solid (v = 0 at the bottom of the image,
    /// as in OBJ and 3MF).
    Texture {
        /// The PNG file's bytes.
        png: &'a [u8],
        /// `(u, v)` for each vertex, in the solid's vertex order.
        vertex_uv: &'a [[f32; 2]],
    },
    /// Filament colours (1 to 16) and each triangle's colour as an index into them.
    Palette {
        /// The colours, sRGB; colour `k` is extruder (filament) `k + 1`.
        colours: &'a [[u8; 3]],
        /// One index into `colours` per triangle of the solid.
        triangle_colour: &'a [u8],
    },
}

/// Most colours of a palette: PrusaSlicer's painted colour takes at most 16 extruders in its short code.
pub const MAX_PALETTE_COLOURS: usize = 16;

const CORE_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const MATERIAL_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02";
const SLIC3RPE_NS: &str = "http://schemas.slic3r.org/3mf/2017/06";
const MODEL_REL: &str = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel";
const TEXTURE_REL: &str = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dtexture";
/// The texture's part name (absolute, as the relationships and the model name it).
pub const TEXTURE_PART: &str = "/3D/Textures/albedo.png";

/// Encodes a solid (millimetres, on the bed, triangles counter-clockwise from outside) as a 3MF package;
/// `title` goes into the model's `Title` metadata (escaped).
///
/// Fails on colour data whose sizes do not match the solid, a palette of more than
/// [`MAX_PALETTE_COLOURS`] colours or an index outside it.
pub fn encode_3mf(solid: &Solid, colour: &ThreeMfColour, title: &str) -> Result<Vec<u8>> {
    check_colour(solid, colour)?;
    let texture = matches!(colour, ThreeMfColour::Texture { .. });
    let (types, rels, model) = (content_types(texture), package_rels(), model_xml(solid, colour, title));
    let model_rels = model_rels();
    let deflated = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .compression_level(Some(6))
        .last_modified_time(zip::DateTime::default());
    let mut parts: Vec<(&str, &[u8], zip::write::SimpleFileOptions)> = vec![
        ("[Content_Types].xml", types.as_bytes(), deflated),
        ("_rels/.rels", rels.as_bytes(), deflated),
        ("3D/3dmodel.model", model.as_bytes(), deflated),
    ];
    if let ThreeMfColour::Texture { png, .. } = colour {
        parts.push(("3D/_rels/3dmodel.model.rels", model_rels.as_bytes(), deflated));
        // A PNG is compressed already.
        let stored = deflated.compression_method(zip::CompressionMethod::Stored).compression_level(None);
        parts.push((&TEXTURE_PART[1..], png, stored));
    }
    let failed =
        |e: &dyn std::fmt::Display| Error::new(ErrorKind::Internal, format!("3mf packaging failed: {e}"));
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, bytes, options) in parts {
        zip.start_file(name, options).map_err(|e| failed(&e))?;
        zip.write_all(bytes).map_err(|e| failed(&e))?;
    }
    Ok(zip.finish().map_err(|e| failed(&e))?.into_inner())
}

/// Checks the colour data against the solid.
fn check_colour(solid: &Solid, colour: &ThreeMfColour) -> Result<()> {
    let bad = |what: String| Err(Error::new(ErrorKind::Internal, what));
    match colour {
        ThreeMfColour::None => Ok(()),
        ThreeMfColour::Texture { vertex_uv, .. } if vertex_uv.len() != solid.positions.len() => bad(format!(
            "3mf texture: {} texture coordinates for {} vertices",
            vertex_uv.len(),
            solid.positions.len()
        )),
        ThreeMfColour::Texture { .. } => Ok(()),
        ThreeMfColour::Palette { colours, .. }
            if colours.is_empty() || colours.len() > MAX_PALETTE_COLOURS =>
        {
            bad(format!("3mf palette: {} colours, 1 to {MAX_PALETTE_COLOURS} allowed", colours.len()))
        }
        ThreeMfColour::Palette { colours, triangle_colour } => {
            if triangle_colour.len() != solid.triangles.len() {
                return bad(format!(
                    "3mf palette: {} triangle colours for {} triangles",
                    triangle_colour.len(),
                    solid.triangles.len()
                ));
            }
            match triangle_colour.iter().position(|&k| k as usize >= colours.len()) {
                Some(t) => bad(format!(
                    "3mf palette: triangle {t} has colour {} of {}",
                    triangle_colour[t],
                    colours.len()
                )),
                None => Ok(()),
            }
        }
    }
}

/// PrusaSlicer's (`slic3rpe:mmu_segmentation`) and Bambu Studio's (`paint_color`) code for a whole,
/// unsplit triangle painted with `extruder` (1 to 16).
///
/// The value is PrusaSlicer's `TriangleSelector` bit stream of the triangle, in 4-bit groups written as
/// hexadecimal digits, the last group first. A leaf is `xxyy` with `yy` = 0 split sides and `xx` the state
/// for states 0 to 2 (`4` for extruder 1, `8` for extruder 2); from state 3 on, `xx` = 3 and a second group
/// holds the state less 3 (extruder 3 is `0C`, extruder 16 `DC`).
pub fn paint_code(extruder: usize) -> String {
    match extruder {
        1 => "4".into(),
        2 => "8".into(),
        n => format!("{:X}C", n - 3),
    }
}

fn content_types(texture: bool) -> String {
    let mut s = String::from(concat!(
        r#"<?xml version="1.0" encoding="UTF-8"?>"#,
        "\n",
        r#"<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">"#,
        "\n",
        r#" <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>"#,
        "\n",
        r#" <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>"#,
        "\n",
    ));
    if texture {
        s.push_str(
            r#" <Default Extension="png" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodeltexture"/>"#,
        );
        s.push('\n');
    }
    s.push_str("</Types>\n");
    s
}

fn relationships(target: &str, kind: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<Relationships xmlns=\"http://schemas.openxmlformats.org/package/2006/relationships\">\n <Relationship Target=\"{target}\" Id=\"rel0\" Type=\"{kind}\"/>\n</Relationships>\n"
    )
}

fn package_rels() -> String {
    relationships("/3D/3dmodel.model", MODEL_REL)
}

fn model_rels() -> String {
    relationships(TEXTURE_PART, TEXTURE_REL)
}

/// Text with `&`, `<`, `>`, `"` and `'` escaped, and the characters XML 1.0 forbids dropped.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => out.push(c),
        }
    }
    out
}

/// A coordinate as the shortest decimal of its `f32` (the precision of the STL), `-0` as `0`.
fn number(v: f64) -> impl std::fmt::Display {
    (v as f32) + 0.0
}

/// The model part.
fn model_xml(solid: &Solid, colour: &ThreeMfColour, title: &str) -> String {
    let mut s = String::with_capacity(64 * solid.positions.len() + 64 * solid.triangles.len());
    let palette = matches!(colour, ThreeMfColour::Palette { .. });
    let texture = matches!(colour, ThreeMfColour::Texture { .. });
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = write!(s, "<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"{CORE_NS}\"");
    if texture {
        let _ = write!(s, " xmlns:m=\"{MATERIAL_NS}\"");
    }
    if palette {
        let _ = write!(s, " xmlns:slic3rpe=\"{SLIC3RPE_NS}\"");
    }
    s.push_str(">\n");
    let _ = writeln!(s, " <metadata name=\"Title\">{}</metadata>", escape(title));
    let _ =
        writeln!(s, " <metadata name=\"Application\">hollowface {}</metadata>", env!("CARGO_PKG_VERSION"));
    if palette {
        s.push_str(" <metadata name=\"slic3rpe:MmPaintingVersion\">1</metadata>\n");
    }
    s.push_str(" <resources>\n");
    let object_id = resources(&mut s, colour);
    match object_id {
        1 => s.push_str("  <object id=\"1\" type=\"model\">\n"),
        id => {
            let _ = writeln!(s, "  <object id=\"{id}\" type=\"model\" pid=\"{}\" pindex=\"0\">", id - 1);
        }
    }
    mesh_xml(&mut s, solid, colour);
    s.push_str("  </object>\n </resources>\n");
    let _ = writeln!(s, " <build>\n  <item objectid=\"{object_id}\"/>\n </build>");
    s.push_str("</model>\n");
    s
}

/// The property resources before the object; returns the object's id (the last property group's id + 1).
fn resources(s: &mut String, colour: &ThreeMfColour) -> u32 {
    match colour {
        ThreeMfColour::None => 1,
        ThreeMfColour::Palette { colours, .. } => {
            s.push_str("  <basematerials id=\"1\">\n");
            for (k, c) in colours.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "   <base name=\"filament {}\" displaycolor=\"#{:02X}{:02X}{:02X}\"/>",
                    k + 1,
                    c[0],
                    c[1],
                    c[2]
                );
            }
            s.push_str("  </basematerials>\n");
            2
        }
        ThreeMfColour::Texture { vertex_uv, .. } => {
            let _ =
                writeln!(s, "  <m:texture2d id=\"1\" path=\"{TEXTURE_PART}\" contenttype=\"image/png\"/>");
            s.push_str("  <m:texture2dgroup id=\"2\" texid=\"1\">\n");
            for [u, v] in vertex_uv.iter() {
                let _ = writeln!(s, "   <m:tex2coord u=\"{}\" v=\"{}\"/>", u + 0.0, v + 0.0);
            }
            s.push_str("  </m:texture2dgroup>\n");
            3
        }
    }
}

/// The object's mesh: vertices, then triangles with their properties.
fn mesh_xml(s: &mut String, solid: &Solid, colour: &ThreeMfColour) {
    s.push_str("   <mesh>\n    <vertices>\n");
    for p in &solid.positions {
        let _ =
            writeln!(s, "     <vertex x=\"{}\" y=\"{}\" z=\"{}\"/>", number(p.x), number(p.y), number(p.z));
    }
    s.push_str("    </vertices>\n    <triangles>\n");
    let codes: Vec<String> = match colour {
        ThreeMfColour::Palette { colours, .. } => (1..=colours.len()).map(paint_code).collect(),
        _ => Vec::new(),
    };
    for (t, [a, b, c]) in solid.triangles.iter().enumerate() {
        let _ = write!(s, "     <triangle v1=\"{a}\" v2=\"{b}\" v3=\"{c}\"");
        match colour {
            ThreeMfColour::None => {}
            ThreeMfColour::Texture { .. } => {
                let _ = write!(s, " p1=\"{a}\" p2=\"{b}\" p3=\"{c}\"");
            }
            ThreeMfColour::Palette { triangle_colour, .. } => {
                let k = triangle_colour[t] as usize;
                let code = &codes[k];
                let _ = write!(s, " p1=\"{k}\" slic3rpe:mmu_segmentation=\"{code}\" paint_color=\"{code}\"");
            }
        }
        s.push_str("/>\n");
    }
    s.push_str("    </triangles>\n   </mesh>\n");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use std::io::Read;

    /// A tetrahedron, counter-clockwise from outside: the smallest closed "model" mesh (4 triangles).
    fn tetra() -> Solid {
        Solid {
            positions: vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(10.0, 0.0, 0.0),
                Vec3::new(0.0, 10.0, 0.0),
                Vec3::new(0.0, 0.0, 10.0),
            ],
            triangles: vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]],
            origin: Vec3::zeros(),
        }
    }

    /// The package's entries by name.
    fn unzip(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
        let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        (0..archive.len())
            .map(|i| {
                let mut f = archive.by_index(i).unwrap();
                let mut out = Vec::new();
                f.read_to_end(&mut out).unwrap();
                (f.name().unwrap().to_string(), out)
            })
            .collect()
    }

    fn part<'a>(entries: &'a [(String, Vec<u8>)], name: &str) -> &'a str {
        let bytes = &entries.iter().find(|(n, _)| n == name).unwrap_or_else(|| panic!("no {name}")).1;
        std::str::from_utf8(bytes).unwrap()
    }

    #[test]
    fn paint_codes_match_prusaslicer() {
        let codes: Vec<String> = [1, 2, 3, 4, 15, 16].into_iter().map(paint_code).collect();
        assert_eq!(codes, ["4", "8", "0C", "1C", "CC", "DC"]);
    }

    #[test]
    fn a_plain_package_has_the_core_parts_and_nothing_else() {
        let bytes = encode_3mf(&tetra(), &ThreeMfColour::None, "a <tetra> & \"more\"").unwrap();
        assert_eq!(bytes, encode_3mf(&tetra(), &ThreeMfColour::None, "a <tetra> & \"more\"").unwrap());
        let entries = unzip(&bytes);
        let names: Vec<&str> = entries.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"]);
        let model = part(&entries, "3D/3dmodel.model");
        let doc = roxmltree::Document::parse(model).unwrap();
        let root = doc.root_element();
        assert_eq!(root.attribute("unit"), Some("millimeter"));
        assert_eq!(root.tag_name().namespace(), Some(CORE_NS));
        let title = root.children().find(|n| n.attribute("name") == Some("Title")).unwrap();
        assert_eq!(title.text(), Some("a <tetra> & \"more\""));
        assert_eq!(doc.descendants().filter(|n| n.has_tag_name("vertex")).count(), 4);
        assert_eq!(doc.descendants().filter(|n| n.has_tag_name("triangle")).count(), 4);
        let item = doc.descendants().find(|n| n.has_tag_name("item")).unwrap();
        assert_eq!(item.attribute("objectid"), Some("1"));
        roxmltree::Document::parse(part(&entries, "[Content_Types].xml")).unwrap();
        assert!(part(&entries, "_rels/.rels").contains("Target=\"/3D/3dmodel.model\""));
    }

    #[test]
    fn a_palette_paints_every_triangle_and_a_texture_is_referenced() {
        let colours = [[255, 0, 0], [0, 255, 0], [0, 0, 255]];
        let palette = ThreeMfColour::Palette { colours: &colours, triangle_colour: &[0, 1, 2, 2] };
        let entries = unzip(&encode_3mf(&tetra(), &palette, "t").unwrap());
        let model = part(&entries, "3D/3dmodel.model");
        let doc = roxmltree::Document::parse(model).unwrap();
        let bases: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("base")).collect();
        assert_eq!(bases[2].attribute("displaycolor"), Some("#0000FF"));
        let paint: Vec<_> = doc
            .descendants()
            .filter(|n| n.has_tag_name("triangle"))
            .map(|t| (t.attribute("p1").unwrap(), t.attribute((SLIC3RPE_NS, "mmu_segmentation")).unwrap()))
            .collect();
        assert_eq!(paint, [("0", "4"), ("1", "8"), ("2", "0C"), ("2", "0C")]);
        let uv = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.5]];
        let texture = ThreeMfColour::Texture { png: b"not really a png", vertex_uv: &uv };
        let entries = unzip(&encode_3mf(&tetra(), &texture, "t").unwrap());
        assert_eq!(
            entries.iter().find(|(n, _)| n == "3D/Textures/albedo.png").unwrap().1,
            b"not really a png"
        );
        assert!(part(&entries, "3D/_rels/3dmodel.model.rels").contains(TEXTURE_PART));
        assert!(part(&entries, "[Content_Types].xml").contains("Extension=\"png\""));
        let doc = roxmltree::Document::parse(part(&entries, "3D/3dmodel.model")).unwrap();
        let group = doc.descendants().find(|n| n.has_tag_name((MATERIAL_NS, "texture2dgroup"))).unwrap();
        assert_eq!(group.children().filter(|n| n.is_element()).count(), 4);
        let object = doc.descendants().find(|n| n.has_tag_name("object")).unwrap();
        assert_eq!((object.attribute("pid"), object.attribute("pindex")), (Some("2"), Some("0")));
    }

    #[test]
    fn colour_data_that_does_not_fit_the_solid_is_refused() {
        let colours = [[0, 0, 0]; 2];
        for (colour, needle) in [
            (
                ThreeMfColour::Palette { colours: &colours, triangle_colour: &[0, 1] },
                "2 triangle colours for 4",
            ),
            (ThreeMfColour::Palette { colours: &colours, triangle_colour: &[0, 1, 2, 0] }, "colour 2 of 2"),
            (ThreeMfColour::Palette { colours: &[[0, 0, 0]; 17], triangle_colour: &[0; 4] }, "17 colours"),
            (ThreeMfColour::Texture { png: b"", vertex_uv: &[[0.0, 0.0]] }, "1 texture coordinates for 4"),
        ] {
            let e = encode_3mf(&tetra(), &colour, "t").unwrap_err();
            assert!(e.to_string().contains(needle), "{e}");
        }
    }
}
