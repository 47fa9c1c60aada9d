//! Profile files: TOML in, a validated [`Profile`] out; and the profiles shipped with hollowface.
//!
//! A profile has a `[profile]` table (`kind`, `id`, `name`, `maker`, `source`) and one table for its kind:
//! `[printer]` (`technology`, `build_volume_mm`, `nozzle_mm` or `xy_resolution_mm`, `layer_height_mm`,
//! `min_wall_mm`, `plate_thickness_mm`, `colour`) or `[surface]` (`material`, `size_mm`, `depth_ratio`,
//! `max_depth_mm`, `min_feature_mm`) or `[paper]` (`size_mm` as width and height in portrait, `margins_mm` as
//! one number or `[top, right, bottom, left]`, `grammage_gsm`, `dpi`). Every key is required unless noted; unknown keys and impossible values
//! are errors that name the file and the key.

use crate::error::{Error, ErrorKind, Result};
use crate::profile::{LayerRange, PaperProfile, PrinterProfile, Profile, SurfaceProfile, Technology};
use serde::Deserialize;

/// The profiles shipped with hollowface: `(file name, TOML text)`, embedded in the binary.
pub const BUILTIN: &[(&str, &str)] = &[
    ("prusa-mk4.toml", include_str!("../../profiles/prusa-mk4.toml")),
    ("prusa-mini.toml", include_str!("../../profiles/prusa-mini.toml")),
    ("bambu-a1.toml", include_str!("../../profiles/bambu-a1.toml")),
    ("bambu-x1c.toml", include_str!("../../profiles/bambu-x1c.toml")),
    ("creality-ender3.toml", include_str!("../../profiles/creality-ender3.toml")),
    ("elegoo-mars4-ultra.toml", include_str!("../../profiles/elegoo-mars4-ultra.toml")),
    ("prusa-sl1s.toml", include_str!("../../profiles/prusa-sl1s.toml")),
    ("hp-jet-fusion-580.toml", include_str!("../../profiles/hp-jet-fusion-580.toml")),
    ("canvas-oil.toml", include_str!("../../profiles/canvas-oil.toml")),
    ("a4.toml", include_str!("../../profiles/a4.toml")),
    ("letter.toml", include_str!("../../profiles/letter.toml")),
    ("a3.toml", include_str!("../../profiles/a3.toml")),
];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    profile: RawHeader,
    printer: Option<RawPrinter>,
    surface: Option<RawSurface>,
    paper: Option<RawPaper>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHeader {
    kind: String,
    id: String,
    name: String,
    maker: String,
    source: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLayers {
    min: f64,
    default: f64,
    max: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPrinter {
    technology: String,
    build_volume_mm: [f64; 3],
    nozzle_mm: Option<f64>,
    xy_resolution_mm: Option<f64>,
    layer_height_mm: RawLayers,
    min_wall_mm: f64,
    plate_thickness_mm: f64,
    colour: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSurface {
    material: String,
    size_mm: [f64; 2],
    depth_ratio: f64,
    max_depth_mm: f64,
    min_feature_mm: f64,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawMargins {
    All(f64),
    Sides([f64; 4]),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPaper {
    size_mm: [f64; 2],
    margins_mm: RawMargins,
    grammage_gsm: f64,
    dpi: f64,
}

/// Parses and validates a profile; `name` names the file in messages.
pub fn decode_profile(text: &str, name: &str) -> Result<Profile> {
    let raw: RawFile = toml::from_str(text).map_err(|e| {
        let message = e.message().to_string();
        let place = e
            .span()
            .map(|s| {
                let line = text[..s.start.min(text.len())].lines().count().max(1);
                format!("line {line}: ")
            })
            .unwrap_or_default();
        Error::new(ErrorKind::Parse, format!("{name}: {place}{message}"))
    })?;
    let bad =
        |key: &str, why: String| Error::new(ErrorKind::InvalidOptions, format!("{name}: `{key}` {why}"));
    let positive = |key: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(bad(key, format!("must be a positive length in mm, not {v}")))
        }
    };
    let h = raw.profile;
    if h.id.is_empty() || !h.id.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
        return Err(bad("profile.id", format!("`{}` must be letters, digits, `-` or `_`", h.id)));
    }
    let only = |kind: &str| {
        let tables = [
            ("printer", raw.printer.is_some()),
            ("surface", raw.surface.is_some()),
            ("paper", raw.paper.is_some()),
        ];
        match tables.iter().find(|(t, present)| (*t == kind) != *present) {
            Some((t, _)) if *t == kind => Err(bad(kind, format!("table is required for kind = \"{kind}\""))),
            Some((t, _)) => Err(bad(t, format!("table is not allowed for kind = \"{kind}\""))),
            None => Ok(()),
        }
    };
    if matches!(h.kind.as_str(), "printer" | "surface" | "paper") {
        only(&h.kind)?;
    }
    match (h.kind.as_str(), raw.printer, raw.surface, raw.paper) {
        ("paper", None, None, Some(p)) => {
            positive("paper.size_mm (width)", p.size_mm[0])?;
            positive("paper.size_mm (height)", p.size_mm[1])?;
            let margins = match p.margins_mm {
                RawMargins::All(m) => [m; 4],
                RawMargins::Sides(m) => m,
            };
            for (side, m) in ["top", "right", "bottom", "left"].iter().zip(margins) {
                if !(m.is_finite() && m >= 0.0) {
                    return Err(bad(
                        &format!("paper.margins_mm ({side})"),
                        format!("must be ≥ 0 mm, not {m}"),
                    ));
                }
            }
            if margins[1] + margins[3] >= p.size_mm[0] || margins[0] + margins[2] >= p.size_mm[1] {
                return Err(bad("paper.margins_mm", "leave no printable area on the sheet".into()));
            }
            positive("paper.grammage_gsm", p.grammage_gsm)?;
            if !(p.dpi.is_finite() && (50.0..=4800.0).contains(&p.dpi)) {
                return Err(bad("paper.dpi", format!("must be between 50 and 4800, not {}", p.dpi)));
            }
            Ok(Profile::Paper(PaperProfile {
                id: h.id,
                name: h.name,
                maker: h.maker,
                source: h.source,
                size_mm: p.size_mm,
                margins_mm: margins,
                grammage_gsm: p.grammage_gsm,
                dpi: p.dpi,
            }))
        }
        ("printer", Some(p), None, None) => {
            let technology = match p.technology.as_str() {
                "fdm" => Technology::Fdm,
                "resin" => Technology::Resin,
                "colour" | "color" => Technology::Colour,
                other => {
                    return Err(bad(
                        "printer.technology",
                        format!("`{other}` is not one of fdm, resin, colour"),
                    ));
                }
            };
            for (axis, v) in ["x", "y", "z"].iter().zip(p.build_volume_mm) {
                positive(&format!("printer.build_volume_mm ({axis})"), v)?;
            }
            let xy = match (technology, p.nozzle_mm, p.xy_resolution_mm) {
                (Technology::Fdm, Some(n), None) => positive("printer.nozzle_mm", n)?,
                (Technology::Fdm, _, _) => {
                    return Err(bad(
                        "printer.nozzle_mm",
                        "is required for fdm printers (and xy_resolution_mm is not used)".into(),
                    ));
                }
                (_, None, Some(r)) => positive("printer.xy_resolution_mm", r)?,
                (_, _, _) => {
                    return Err(bad(
                        "printer.xy_resolution_mm",
                        "is required for resin and colour printers (and nozzle_mm is not used)".into(),
                    ));
                }
            };
            let l = &p.layer_height_mm;
            positive("printer.layer_height_mm.min", l.min)?;
            if !(l.min <= l.default && l.default <= l.max) {
                return Err(bad(
                    "printer.layer_height_mm",
                    format!("needs min ≤ default ≤ max, not {} ≤ {} ≤ {}", l.min, l.default, l.max),
                ));
            }
            if l.max > p.build_volume_mm[2] {
                return Err(bad("printer.layer_height_mm.max", "is taller than the build volume".into()));
            }
            positive("printer.min_wall_mm", p.min_wall_mm)?;
            positive("printer.plate_thickness_mm", p.plate_thickness_mm)?;
            if p.plate_thickness_mm < l.min {
                return Err(bad("printer.plate_thickness_mm", "is thinner than one layer".into()));
            }
            if p.colour != (technology == Technology::Colour) {
                return Err(bad("printer.colour", "must be true exactly for colour printers".into()));
            }
            Ok(Profile::Printer(PrinterProfile {
                id: h.id,
                name: h.name,
                maker: h.maker,
                source: h.source,
                technology,
                build_volume_mm: p.build_volume_mm,
                nozzle_mm: p.nozzle_mm,
                xy_resolution_mm: xy,
                layer_height_mm: LayerRange { min: l.min, default: l.default, max: l.max },
                min_wall_mm: p.min_wall_mm,
                plate_thickness_mm: p.plate_thickness_mm,
                colour: p.colour,
                max_depth_mm: None,
            }))
        }
        ("surface", None, Some(s), None) => {
            positive("surface.size_mm (width)", s.size_mm[0])?;
            positive("surface.size_mm (height)", s.size_mm[1])?;
            if !(s.depth_ratio > 0.0 && s.depth_ratio < 1.0) {
                return Err(bad("surface.depth_ratio", format!("must be in (0, 1), not {}", s.depth_ratio)));
            }
            positive("surface.max_depth_mm", s.max_depth_mm)?;
            positive("surface.min_feature_mm", s.min_feature_mm)?;
            Ok(Profile::Surface(SurfaceProfile {
                id: h.id,
                name: h.name,
                maker: h.maker,
                source: h.source,
                material: s.material,
                size_mm: s.size_mm,
                depth_ratio: s.depth_ratio,
                max_depth_mm: s.max_depth_mm,
                min_feature_mm: s.min_feature_mm,
            }))
        }
        (kind @ ("printer" | "surface" | "paper"), ..) => {
            Err(bad(kind, format!("table is required (and only it) for kind = \"{kind}\"")))
        }
        (other, ..) => Err(bad("profile.kind", format!("`{other}` is not one of printer, surface, paper"))),
    }
}

/// Every shipped profile, parsed.
pub fn builtin_profiles() -> Result<Vec<Profile>> {
    BUILTIN.iter().map(|(file, text)| decode_profile(text, file)).collect()
}

/// A profile by shipped id (`prusa-mk4`) or by the path of a TOML file.
pub fn find_profile(name_or_path: &str) -> Result<Profile> {
    let path = std::path::Path::new(name_or_path);
    if name_or_path.ends_with(".toml") || path.is_file() {
        let text = crate::io::fs::read_text(path)?;
        return decode_profile(&text, &path.display().to_string());
    }
    for profile in builtin_profiles()? {
        if profile.id() == name_or_path {
            return Ok(profile);
        }
    }
    let known: Vec<String> = builtin_profiles()?.iter().map(|p| p.id().to_string()).collect();
    Err(Error::new(
        ErrorKind::InvalidOptions,
        format!(
            "unknown profile `{name_or_path}`: use one of {} (see `hollowface profiles`) or the path of a .toml file",
            known.join(", ")
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_profile_parses_and_validates() {
        let profiles = builtin_profiles().unwrap();
        assert_eq!(profiles.len(), BUILTIN.len());
        for (p, (file, _)) in profiles.iter().zip(BUILTIN) {
            assert_eq!(format!("{}.toml", p.id()), *file, "the file is named after the id");
        }
        // The files in profiles/ are exactly the shipped ones.
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
        let mut on_disk: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        on_disk.sort();
        let mut shipped: Vec<String> = BUILTIN.iter().map(|(f, _)| f.to_string()).collect();
        shipped.sort();
        assert_eq!(on_disk, shipped);
        let Profile::Printer(mk4) = find_profile("prusa-mk4").unwrap() else { panic!() };
        assert_eq!(mk4.build_volume_mm, [250.0, 210.0, 220.0]);
        assert_eq!((mk4.layer_height_mm.min, mk4.layer_height_mm.max), (0.07, 0.30));
    }

    fn check(text: &str, needle: &str) {
        let err = decode_profile(text, "my.toml").unwrap_err().to_string();
        assert!(err.contains("my.toml") && err.contains(needle), "`{err}` lacks `{needle}`");
    }

    #[test]
    fn bad_profiles_name_the_file_and_key() {
        let good = BUILTIN[0].1;
        check(&good.replace("nozzle_mm = 0.4", "nozzle_mm = 0.4\nspeed = 3"), "unknown field `speed`");
        check(&good.replace("[250.0, 210.0, 220.0]", "[-250.0, 210.0, 220.0]"), "build_volume_mm (x)");
        check(&good.replace("min_wall_mm = 0.9\n", ""), "min_wall_mm");
        check(&good.replace("min = 0.07", "min = 0.5"), "layer_height_mm");
        check(&good.replace("kind = \"printer\"", "kind = \"toaster\""), "profile.kind");
        check(&good.replace("technology = \"fdm\"", "technology = \"laser\""), "printer.technology");
        check("not toml at all = = =", "line 1");
        assert!(find_profile("no-such-printer").unwrap_err().to_string().contains("prusa-mk4"));
    }

    #[test]
    fn paper_profiles_give_their_printable_area() {
        let Profile::Paper(a4) = find_profile("a4").unwrap() else { panic!("a4 is a paper") };
        assert_eq!(a4.size_mm, [210.0, 297.0]);
        assert_eq!(a4.printable_mm(), [5.0, 5.0, 205.0, 292.0]);
        let Profile::Paper(letter) = find_profile("letter").unwrap() else { panic!() };
        assert!(
            (letter.size_mm[0] - 8.5 * 25.4).abs() < 1e-9 && (letter.size_mm[1] - 11.0 * 25.4).abs() < 1e-9
        );
        assert!(matches!(find_profile("a3").unwrap(), Profile::Paper(p) if p.size_mm == [297.0, 420.0]));
        let a4_text = BUILTIN.iter().find(|(f, _)| *f == "a4.toml").unwrap().1;
        let sides =
            decode_profile(&a4_text.replace("margins_mm = 5.0", "margins_mm = [3.0, 4.0, 12.0, 6.0]"), "x");
        let Profile::Paper(p) = sides.unwrap() else { panic!() };
        assert_eq!(p.printable_mm(), [6.0, 3.0, 206.0, 285.0]);
        check(&a4_text.replace("margins_mm = 5.0", "margins_mm = 120.0"), "no printable area");
        check(&a4_text.replace("dpi = 300.0", "dpi = 0.0"), "paper.dpi");
        check(&a4_text.replace("grammage_gsm = 160.0", "grammage_gsm = -1.0"), "grammage_gsm");
        check(&a4_text.replace("[paper]", "[printer]"), "unknown field `dpi`");
        check(&format!("{a4_text}\n[surface]\nmaterial = \"x\""), "");
    }
}
