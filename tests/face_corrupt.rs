//! Truncated and corrupted inputs give errors, never panics or huge allocations.
#[path = "integration/face/common.rs"]
mod common;

use std::sync::atomic::Ordering;

use hollowface::face::FaceSpaceError;
use hollowface::face::eos::*;
use hollowface::face::format::{read_facespace, write_facespace};

#[path = "alloc_counter.rs"]
mod alloc_counter;
use alloc_counter::{Counting, MAX_ALLOC};

#[global_allocator]
static A: Counting = Counting;

/// No allocation of the test may exceed this (the largest real array, the SFM basis as f64 or a
/// copy of a file, is about 5.3 MB).
const LIMIT: usize = 64 << 20;

fn assert_small_allocs() {
    let m = MAX_ALLOC.load(Ordering::Relaxed);
    assert!(m < LIMIT, "an allocation of {m} bytes happened");
}

type Reader = fn(&[u8]) -> Result<(), FaceSpaceError>;
type LayoutFn = fn(&[u8]) -> Result<Vec<FieldSpan>, FaceSpaceError>;
fn model(b: &[u8]) -> Result<(), FaceSpaceError> {
    read_morphable_model(b).map(|_| ())
}
fn blend(b: &[u8]) -> Result<(), FaceSpaceError> {
    read_blendshapes(b).map(|_| ())
}
fn pca(b: &[u8]) -> Result<(), FaceSpaceError> {
    read_pca_model(b).map(|_| ())
}
fn own(b: &[u8]) -> Result<(), FaceSpaceError> {
    read_facespace(b).map(|_| ())
}

/// Cuts at every field boundary (and ±1 around it) plus `extra` pseudo-random offsets.
fn truncations(bytes: &[u8], spans: &[FieldSpan], read: Reader, extra: usize) -> usize {
    let mut cuts: Vec<usize> =
        spans.iter().flat_map(|s| [s.offset, s.offset + 1, s.offset + s.len.saturating_sub(1)]).collect();
    let mut rng = common::Rng(bytes.len() as u64);
    cuts.extend((0..extra).map(|_| (rng.next_u64() % bytes.len() as u64) as usize));
    cuts.retain(|&c| c < bytes.len());
    cuts.sort_unstable();
    cuts.dedup();
    for &c in &cuts {
        match read(&bytes[..c]) {
            Err(FaceSpaceError::Truncated { offset, .. }) => assert!(offset <= c, "cut {c}: offset {offset}"),
            Err(e) => panic!("cut at {c}: expected a truncation error, got {e}"),
            Ok(()) => panic!("cut at {c} parsed"),
        }
    }
    cuts.len()
}

#[test]
fn tiny_files_truncated_at_every_byte() {
    for pca_expr in [false, true] {
        let fs = common::tiny_full_model(pca_expr);
        let b = write_morphable_model(&fs).unwrap();
        for c in 0..b.len() {
            assert!(
                matches!(read_morphable_model(&b[..c]), Err(FaceSpaceError::Truncated { .. })),
                "cut {c}"
            );
        }
        let own_bytes = write_facespace(&fs);
        for c in 0..own_bytes.len() {
            let r = read_facespace(&own_bytes[..c]);
            assert!(
                matches!(r, Err(FaceSpaceError::Truncated { .. } | FaceSpaceError::Header { .. })),
                "cut {c}: {r:?}"
            );
        }
        if let Some(hollowface::face::Expression::Blendshapes(bs)) = &fs.expression {
            let b = write_blendshapes(bs);
            for c in 0..b.len() {
                assert!(
                    matches!(read_blendshapes(&b[..c]), Err(FaceSpaceError::Truncated { .. })),
                    "cut {c}"
                );
            }
        }
        let b = write_pca_model(&fs.shape_model());
        for c in 0..b.len() {
            assert!(matches!(read_pca_model(&b[..c]), Err(FaceSpaceError::Truncated { .. })), "cut {c}");
        }
    }
    assert_small_allocs();
}

#[test]
fn sfm_files_truncated_at_every_field_boundary() {
    let Some(d) = common::sfm_dir() else { return };
    let files: [(&str, Reader, LayoutFn); 6] = [
        ("sfm_shape_3448.bin", model, morphable_model_layout),
        ("expression_blendshapes_3448.bin", blend, blendshapes_layout),
        ("eos-format/pca_shape_only.bin", pca, pca_model_layout),
        ("eos-format/v4_blendshapes_landmarks_tti.bin", model, morphable_model_layout),
        ("eos-format/v4_nullopts_no_uv.bin", model, morphable_model_layout),
        ("eos-format/v4_pcaexpr_color.bin", model, morphable_model_layout),
    ];
    for (f, read, layout) in files {
        let b = std::fs::read(d.join(f)).unwrap();
        let spans = layout(&b).unwrap();
        let n = truncations(&b, &spans, read, 150);
        println!("{f}: {} fields, {n} cuts, all rejected", spans.len());
        // Trailing garbage is rejected too.
        let mut longer = b.clone();
        longer.push(0);
        assert!(matches!(read(&longer), Err(FaceSpaceError::TrailingBytes { .. })), "{f} + 1 byte");
    }
    assert_small_allocs();
}

fn put(b: &mut [u8], at: usize, v: &[u8]) {
    b[at..at + v.len()].copy_from_slice(v);
}

fn expect_err(b: &[u8], read: Reader, what: &str) -> FaceSpaceError {
    match read(b) {
        Err(e) => e,
        Ok(()) => panic!("{what}: corrupted file parsed"),
    }
}

#[test]
fn corrupted_sfm_files_are_errors() {
    let Some(d) = common::sfm_dir() else { return };
    let b = std::fs::read(d.join("sfm_shape_3448.bin")).unwrap();
    let spans = morphable_model_layout(&b).unwrap();
    let off = |name: &str| spans.iter().find(|s| s.field == name).unwrap().offset;
    let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
    for v in [0u32, 5, u32::MAX] {
        let mut c = b.clone();
        put(&mut c, 0, &v.to_le_bytes());
        cases.push((format!("version {v}"), c));
    }
    for tag in [u64::MAX, 1 << 62, 1 << 40, 6737, u64::MAX / 12 + 1] {
        let mut c = b.clone();
        put(&mut c, off("shape.triangle_list size tag"), &tag.to_le_bytes());
        cases.push((format!("triangle size tag {tag}"), c));
        let mut c = b.clone();
        put(&mut c, off("texture_coordinates size tag"), &tag.to_le_bytes());
        cases.push((format!("uv size tag {tag}"), c));
    }
    for (field, v) in [
        ("shape.mean.rows", i32::MAX),
        ("shape.mean.rows", -1),
        ("shape.mean.rows", 10343),
        ("shape.mean.cols", 2),
        ("shape.orthonormal_pca_basis.cols", i32::MAX),
        ("shape.orthonormal_pca_basis.rows", 10345),
        ("shape.eigenvalues.rows", 62),
        ("color.mean.rows", 1 << 30),
    ] {
        let mut c = b.clone();
        put(&mut c, off(field), &v.to_le_bytes());
        cases.push((format!("{field} = {v}"), c));
    }
    let mut c = b.clone();
    put(&mut c, off("shape.triangle_list"), &3448i32.to_le_bytes());
    cases.push(("triangle index 3448".into(), c));
    let mut c = b.clone();
    put(&mut c, off("shape.triangle_list") + 20, &(-1i32).to_le_bytes());
    cases.push(("triangle index -1".into(), c));
    let mut c = b.clone();
    put(&mut c, off("shape.eigenvalues") + 8, &(-1.0f32).to_le_bytes());
    cases.push(("negative eigenvalue".into(), c));
    let mut c = b.clone();
    put(&mut c, off("shape.eigenvalues"), &f32::NAN.to_le_bytes());
    cases.push(("NaN eigenvalue".into(), c));
    let mut c = b.clone();
    put(&mut c, off("texture_coordinates size tag"), &3447u64.to_le_bytes());
    cases.push(("uv count 3447".into(), c));
    for (name, c) in &cases {
        let e = expect_err(c, model, name);
        println!("{name}: {e}");
    }

    // v4 optional/variant fields.
    let b = std::fs::read(d.join("eos-format/v4_blendshapes_landmarks_tti.bin")).unwrap();
    let spans = morphable_model_layout(&b).unwrap();
    let off = |name: &str| spans.iter().find(|s| s.field == name).unwrap().offset;
    let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
    for v in [2i32, -1, i32::MAX] {
        let mut c = b.clone();
        put(&mut c, off("expression_model variant index"), &v.to_le_bytes());
        cases.push((format!("variant index {v}"), c));
    }
    for (field, v) in [("expression_model nullopt flag", 2u8), ("landmark_definitions nullopt flag", 7)] {
        let mut c = b.clone();
        c[off(field)] = v;
        cases.push((format!("{field} = {v}"), c));
    }
    for (field, tag) in [
        ("expression_blendshapes size tag", u64::MAX),
        ("expression_blendshapes size tag", 1 << 33),
        ("expression_blendshapes[0].name length", u64::MAX),
        ("landmark_definitions size tag", u64::MAX),
        ("landmark_definitions[0].key length", 1 << 50),
        ("texture_triangle_indices size tag", u64::MAX),
        ("texture_triangle_indices size tag", 6735),
    ] {
        let mut c = b.clone();
        put(&mut c, off(field), &tag.to_le_bytes());
        cases.push((format!("{field} = {tag}"), c));
    }
    let mut c = b.clone();
    put(&mut c, off("landmark_definitions[0].value"), &(1i32 << 20).to_le_bytes());
    cases.push(("landmark vertex out of range".into(), c));
    let mut c = b.clone();
    put(&mut c, off("texture_triangle_indices"), &3448i32.to_le_bytes());
    cases.push(("uv index out of range".into(), c));
    let mut c = b.clone();
    c[off("expression_blendshapes[0].name")] = 0xff;
    cases.push(("name not UTF-8".into(), c));
    for (name, c) in &cases {
        let e = expect_err(c, model, name);
        println!("{name}: {e}");
    }
    // The variant error names the field and the offset.
    let mut c = b.clone();
    let at = off("expression_model variant index");
    put(&mut c, at, &2i32.to_le_bytes());
    let msg = read_morphable_model(&c).unwrap_err().to_string();
    assert!(msg.contains("variant index") && msg.contains(&format!("byte {at}")), "{msg}");

    // Blendshapes file.
    let b = std::fs::read(d.join("expression_blendshapes_3448.bin")).unwrap();
    for (at, tag) in [(0usize, u64::MAX), (0, 1 << 40), (0, 7), (8, u64::MAX), (8, 1 << 20)] {
        let mut c = b.clone();
        put(&mut c, at, &tag.to_le_bytes());
        let e = expect_err(&c, blend, "blendshapes");
        println!("blendshapes tag {tag} at {at}: {e}");
    }
    let mut c = b.clone();
    put(&mut c, 21, &10343i32.to_le_bytes());
    expect_err(&c, blend, "blendshape rows 10343");
    let mut c = b.clone();
    put(&mut c, 41420, &10341i32.to_le_bytes());
    expect_err(&c, blend, "second blendshape length differs");
    assert_small_allocs();
}

#[test]
fn message_names_field_offset_and_sizes() {
    let fs = common::tiny_full_model(false);
    let b = write_morphable_model(&fs).unwrap();
    let e = read_morphable_model(&b[..100]).unwrap_err();
    assert_eq!(e.to_string(), "truncated at byte 12 while reading shape.mean: need 108 bytes, have 88");
}

#[test]
fn any_reader_picks_the_kind() {
    let fs = common::tiny_full_model(false);
    assert!(matches!(
        read_eos_any(&write_morphable_model(&fs).unwrap()),
        Ok(EosFile::Model { version: 4, .. })
    ));
    assert!(matches!(read_eos_any(&write_pca_model(&fs.shape_model())), Ok(EosFile::Pca(_))));
    let Some(hollowface::face::Expression::Blendshapes(bs)) = &fs.expression else { unreachable!() };
    assert!(matches!(read_eos_any(&write_blendshapes(bs)), Ok(EosFile::Blendshapes(_))));
    assert!(read_eos_any(b"hello world").is_err());
    assert!(read_eos_any(&[]).is_err());
    let _ = own;
}
