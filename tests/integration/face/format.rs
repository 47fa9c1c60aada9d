//! Our own format: exact round trip, clear errors.

use hollowface::face::FaceSpaceError;
use hollowface::face::format::{MAGIC, read_facespace, write_facespace};

#[test]
fn round_trip_is_exact_with_every_optional_field() {
    for pca_expr in [false, true] {
        let fs = super::common::tiny_full_model(pca_expr);
        let b = write_facespace(&fs);
        assert_eq!(read_facespace(&b).unwrap(), fs);
        assert!(b.starts_with(MAGIC.as_bytes()));
    }
}

#[test]
fn round_trip_keeps_f64_bits() {
    // Values that are not f32-exact are stored as f8, bit for bit (incl. -0.0 and subnormals).
    let mut fs = super::common::synthetic_model(5, 4, 3, 11);
    fs.mean[0] = -0.0;
    fs.mean[1] = 1e-310;
    fs.mean[2] = 0.1;
    let b = write_facespace(&fs);
    assert!(String::from_utf8_lossy(&b[..200]).contains("array mean f8 60"));
    let back = read_facespace(&b).unwrap();
    assert_eq!(back, fs);
    assert!(back.mean.iter().zip(&fs.mean).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert!(
        back.orthonormal_basis
            .iter()
            .zip(fs.orthonormal_basis.iter())
            .all(|(a, b)| a.to_bits() == b.to_bits())
    );
}

#[test]
fn sfm_round_trip_is_exact() {
    let Some(d) = super::common::sfm_dir() else { return };
    for f in [
        "sfm_shape_3448.bin",
        "eos-format/v4_blendshapes_landmarks_tti.bin",
        "eos-format/v4_pcaexpr_color.bin",
    ] {
        let fs = hollowface::face::eos::read_morphable_model(&std::fs::read(d.join(f)).unwrap()).unwrap();
        let b = write_facespace(&fs);
        let t0 = std::time::Instant::now();
        let back = read_facespace(&b).unwrap();
        println!("{f}: own format {} bytes, read in {:?}", b.len(), t0.elapsed());
        assert_eq!(back, fs, "{f}");
        // f32 data stays f32 on disk.
        assert!(String::from_utf8_lossy(&b[..100]).contains("array basis f4 10344 63"));
    }
}

/// A file as the Python snippet of the docs writes it (i4 triangles, 2-D mean, a comment).
#[test]
fn python_style_file_reads() {
    let mut head = String::from("hollowface-facespace 1\n# written by hand\n");
    head += "array mean f8 3 3\narray basis f4 9 1\narray eigenvalues f4 1\narray triangles i4 1 3\nend\n";
    let mut b = head.into_bytes();
    for v in [0.0f64, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    let u = 1.0f32 / 3.0f32.sqrt();
    for v in [0.0f32, 0.0, u, 0.0, 0.0, u, 0.0, 0.0, u] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&4.0f32.to_le_bytes());
    for i in [0i32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    let fs = read_facespace(&b).unwrap();
    assert_eq!(fs.vertex_count(), 3);
    assert_eq!(fs.triangles, vec![[0, 1, 2]]);
    let v = fs.instance(&[1.0], &[]).unwrap();
    assert!((v[1][2] - 2.0 * u as f64).abs() < 1e-12);
}

fn replace(hay: &[u8], from: &str, to: &str) -> Vec<u8> {
    let f = from.as_bytes();
    let i = hay.windows(f.len()).position(|w| w == f).unwrap_or_else(|| panic!("{from:?} not found"));
    [&hay[..i], to.as_bytes(), &hay[i + f.len()..]].concat()
}

fn header_err(b: &[u8]) -> (usize, String) {
    match read_facespace(b) {
        Err(FaceSpaceError::Header { line, reason }) => (line, reason),
        other => panic!("expected a header error, got {other:?}"),
    }
}

#[test]
fn bad_headers_are_clear_errors() {
    let good = write_facespace(&super::common::tiny_full_model(false));
    let (line, reason) = header_err(b"\x93NUMPY\x01\x00 not ours\n");
    assert_eq!(line, 1);
    assert!(reason.contains("not a facespace file"), "{reason}");
    assert!(header_err(b"hollowface-facespace 2\nend\n").1.contains("expected"));
    assert!(header_err(b"hollowface-facespace 1\narray mean f4 3\n").1.contains("without an `end`"));
    let cases = [
        ("array mean f4", "array mean f2", "unknown dtype"),
        ("array triangles u4", "array triangles f4", "not allowed"),
        ("array basis f4", "array bassis f4", "unknown array"),
        ("array mean f4 27", "array mean f4 x27", "bad dimension"),
        ("blendshape smile", "blendshape sm\\ile", "bad escape"),
        ("landmark 1 chin", "landmark one chin", "bad landmark vertex"),
        ("landmark 1 chin", "flavour 1 chin", "unknown header keyword"),
    ];
    for (from, to, want) in cases {
        let bad = replace(&good, from, to);
        let (line, reason) = header_err(&bad);
        assert!(reason.contains(want), "{to}: line {line}: {reason}");
        assert!(line > 1);
    }
    // Missing required array, wrong shape, count mismatches.
    let bad = replace(&good, "array eigenvalues f4 2\n", "");
    assert!(header_err(&bad).1.contains("array eigenvalues missing"));
    let bad = replace(&good, "blendshape smile\n", "");
    assert!(header_err(&bad).1.contains("blendshape names"));
    let bad = replace(&good, "array basis f4 27 2", "array basis f4 27 1");
    assert!(read_facespace(&bad).is_err());
    // Huge dimensions: an error, no allocation.
    let bad = replace(&good, "array mean f4 27", "array mean f4 18446744073709551615");
    assert!(header_err(&bad).1.contains("impossibly large"));
    let bad = replace(&good, "array mean f4 27", "array mean f4 4000000000");
    assert!(matches!(read_facespace(&bad), Err(FaceSpaceError::Truncated { .. })));
    // Trailing bytes and model-level inconsistencies.
    let mut b = good.clone();
    b.push(0);
    assert!(matches!(read_facespace(&b), Err(FaceSpaceError::TrailingBytes { .. })));
    let msg = read_facespace(&[]).unwrap_err().to_string();
    assert!(msg.contains("line 1"), "{msg}");
}

#[test]
fn invalid_model_contents_are_errors() {
    let mut fs = super::common::tiny_full_model(false);
    fs.triangles[0][1] = 99;
    let b = write_facespace(&fs);
    let e = read_facespace(&b).unwrap_err().to_string();
    assert!(e.contains("triangles[0] index 99"), "{e}");
    let mut fs = super::common::tiny_full_model(false);
    fs.eigenvalues[1] = 0.0;
    assert!(read_facespace(&write_facespace(&fs)).unwrap_err().to_string().contains("eigenvalues[1]"));
}
