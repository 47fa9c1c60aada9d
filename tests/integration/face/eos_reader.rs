//! The eos reader against eos-py's own exports, bit for bit.

use std::path::Path;

use super::common::{load_npy, sfm_dir};
use hollowface::face::eos::*;
use hollowface::face::{Expression, FaceSpace};

fn read(d: &Path, f: &str) -> Vec<u8> {
    std::fs::read(d.join(f)).unwrap()
}

/// Compares a column-major f64 matrix with a row-major f32 npy to the last bit.
fn same_matrix_bits(m: &nalgebra::DMatrix<f64>, npy: &super::common::Npy, what: &str) {
    assert_eq!(npy.shape, vec![m.nrows(), m.ncols()], "{what} shape");
    let v = npy.f32();
    let mut bad = 0;
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            if (m[(r, c)] as f32).to_bits() != v[r * m.ncols() + c].to_bits()
                || m[(r, c)] != v[r * m.ncols() + c] as f64
            {
                bad += 1;
            }
        }
    }
    assert_eq!(bad, 0, "{what}: {bad} elements differ");
}

fn same_bits(a: &[f64], b: &[f32], what: &str) {
    assert_eq!(a.len(), b.len(), "{what} length");
    let bad =
        a.iter().zip(b).filter(|(x, y)| (**x as f32).to_bits() != y.to_bits() || **x != **y as f64).count();
    assert_eq!(bad, 0, "{what}: {bad} elements differ");
}

fn check_shape_against_export(fs: &FaceSpace, d: &Path) {
    let e = d.join("export");
    same_bits(&fs.mean, load_npy(&e.join("mean.npy")).f32(), "mean");
    same_matrix_bits(
        &fs.orthonormal_basis,
        &load_npy(&e.join("orthonormal_pca_basis.npy")),
        "orthonormal basis",
    );
    same_bits(&fs.eigenvalues, load_npy(&e.join("eigenvalues.npy")).f32(), "eigenvalues");
    let t = load_npy(&e.join("triangles.npy"));
    assert_eq!(t.shape, vec![fs.triangles.len(), 3]);
    let tri: Vec<i32> = fs.triangles.iter().flatten().map(|&i| i as i32).collect();
    assert_eq!(tri, t.i32(), "triangles");
}

#[test]
fn sfm_model_matches_export_bit_exact() {
    let Some(d) = sfm_dir() else { return };
    let b = read(&d, "sfm_shape_3448.bin");
    let t0 = std::time::Instant::now();
    let (version, fs) = read_morphable_model_versioned(&b).unwrap();
    println!("parse sfm_shape_3448.bin ({} bytes): {:?}", b.len(), t0.elapsed());
    assert_eq!(version, 1);
    assert_eq!((fs.vertex_count(), fs.num_components(), fs.triangles.len()), (3448, 63, 6736));
    check_shape_against_export(&fs, &d);
    let ortho = fs.orthonormality_error();
    println!("max |UᵀU − I| = {ortho:e}");
    assert!(ortho < 1e-6 && ortho > 0.0);
    let e = d.join("export");
    let uv = load_npy(&e.join("texcoords.npy"));
    assert_eq!(uv.shape, vec![3448, 2]);
    let mine: Vec<f64> = fs.texcoords.as_ref().unwrap().iter().flatten().copied().collect();
    assert!(mine.iter().zip(uv.f64()).all(|(a, b)| a.to_bits() == b.to_bits()), "texcoords");
    assert!(
        fs.colour.is_none()
            && fs.expression.is_none()
            && fs.landmarks.is_none()
            && fs.texture_triangles.is_none()
    );
    // Rescaled basis: eos computes it in f32; ours is f64 (SPEC §6: max diff 9.9e-7).
    let r = fs.rescaled_basis();
    let rn = load_npy(&e.join("rescaled_pca_basis.npy"));
    let rv = rn.f32();
    let mut max = 0.0f64;
    for row in 0..r.nrows() {
        for c in 0..r.ncols() {
            max = max.max((r[(row, c)] - rv[row * 63 + c] as f64).abs());
        }
    }
    println!("rescaled basis max |f64 − eos f32| = {max:e}");
    assert!(max < 2e-6, "rescaled basis differs by {max}");
    let same_f32 = (0..r.nrows() * 63).filter(|&i| (r[(i / 63, i % 63)] as f32) == rv[i]).count();
    println!("rescaled basis: {same_f32} of {} equal after rounding to f32", r.nrows() * 63);
}

#[test]
fn sfm_blendshapes_match_export_bit_exact() {
    let Some(d) = sfm_dir() else { return };
    let b = read(&d, "expression_blendshapes_3448.bin");
    let t0 = std::time::Instant::now();
    let bs = read_blendshapes(&b).unwrap();
    println!("parse expression_blendshapes_3448.bin: {:?}", t0.elapsed());
    let names: Vec<&str> = bs.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["anger", "disgust", "fear", "happiness", "sadness", "surprise"]);
    let npy = load_npy(&d.join("export/blendshapes.npy"));
    assert_eq!(npy.shape, vec![6, 10344]);
    for (j, b) in bs.iter().enumerate() {
        same_bits(&b.deformation, &npy.f32()[j * 10344..(j + 1) * 10344], &b.name);
    }
}

fn parse_obj(s: &str) -> (Vec<[f64; 3]>, Vec<[f64; 2]>, Vec<String>) {
    let (mut v, mut vt, mut f) = (vec![], vec![], vec![]);
    for l in s.lines() {
        let mut it = l.split_whitespace();
        match it.next() {
            Some("v") => {
                let x: Vec<f64> = it.map(|x| x.parse().unwrap()).collect();
                v.push([x[0], x[1], x[2]]);
            }
            Some("vt") => {
                let x: Vec<f64> = it.map(|x| x.parse().unwrap()).collect();
                vt.push([x[0], x[1]]);
            }
            Some("f") => f.push(l.to_string()),
            _ => {}
        }
    }
    (v, vt, f)
}

#[test]
fn mean_obj_matches_export() {
    let Some(d) = sfm_dir() else { return };
    let fs = read_morphable_model(&read(&d, "sfm_shape_3448.bin")).unwrap();
    let mine =
        hollowface::face::space::write_obj(&fs.mean_vertices(), fs.texcoords.as_deref(), &fs.triangles);
    let theirs = std::fs::read_to_string(d.join("export/mean.obj")).unwrap();
    let (v1, t1, f1) = parse_obj(&mine);
    let (v2, t2, f2) = parse_obj(&theirs);
    assert_eq!(v1.len(), 3448);
    // %.9g round-trips f32: the vertices agree exactly as f32.
    assert!(v1.iter().flatten().zip(v2.iter().flatten()).all(|(a, b)| *a as f32 == *b as f32), "v");
    assert_eq!(v1.len(), v2.len());
    assert_eq!(t1.len(), t2.len());
    let max_vt = t1.iter().flatten().zip(t2.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(max_vt < 1e-8, "vt differs by {max_vt}");
    assert_eq!(f1, f2, "faces");
    // Expression OBJs: mean + blendshape.
    let bs = read_blendshapes(&read(&d, "expression_blendshapes_3448.bin")).unwrap();
    let fs2 = FaceSpace { expression: Some(Expression::Blendshapes(bs)), ..fs };
    let happy = fs2.instance(&[], &[0.0, 0.0, 0.0, 1.0]).unwrap();
    let (vh, _, _) = parse_obj(&std::fs::read_to_string(d.join("export/happiness.obj")).unwrap());
    let max = happy.iter().flatten().zip(vh.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(max < 1e-5, "happiness.obj differs by {max}");
}

#[test]
fn eos_format_files_parse_as_spec_says() {
    let Some(d) = sfm_dir() else { return };
    let base = read_morphable_model(&read(&d, "sfm_shape_3448.bin")).unwrap();
    let bs = read_blendshapes(&read(&d, "expression_blendshapes_3448.bin")).unwrap();

    // pca_shape_only.bin: a bare PcaModel, the SFM shape model.
    let b = read(&d, "eos-format/pca_shape_only.bin");
    let t0 = std::time::Instant::now();
    let p = read_pca_model(&b).unwrap();
    println!("parse pca_shape_only.bin: {:?}", t0.elapsed());
    assert_eq!(p, base.shape_model());
    assert!(matches!(read_eos_any(&b), Ok(EosFile::Pca(_))));

    // v4_blendshapes_landmarks_tti.bin: variant 1, landmark map, texture triangle indices.
    let b = read(&d, "eos-format/v4_blendshapes_landmarks_tti.bin");
    let (v, m) = read_morphable_model_versioned(&b).unwrap();
    assert_eq!(v, 4);
    assert_eq!(m.shape_model(), base.shape_model());
    assert_eq!(m.texcoords, base.texcoords);
    assert_eq!(m.expression, Some(Expression::Blendshapes(bs.clone())));
    let lm = m.landmarks.as_ref().unwrap();
    assert_eq!(lm.len(), 4);
    assert_eq!(lm["chin"], 33);
    assert_eq!(lm["nose_tip"], 114);
    assert_eq!(lm["left.mouth_corner"], 812);
    assert_eq!(lm["right.eye.corner_outer"], 177);
    assert_eq!(m.texture_triangles.as_ref().unwrap(), &m.triangles);
    assert!(m.colour.is_none());
    check_shape_against_export(&m, &d);

    // v4_pcaexpr_color.bin: variant 0 (PCA expression model) and a 3-component colour model.
    let b = read(&d, "eos-format/v4_pcaexpr_color.bin");
    let (v, m) = read_morphable_model_versioned(&b).unwrap();
    assert_eq!(v, 4);
    check_shape_against_export(&m, &d);
    let c = m.colour.as_ref().unwrap();
    assert_eq!((c.dim(), c.num_components()), (10344, 3));
    assert_eq!(c.eigenvalues, vec![0.3f32 as f64, 0.2f32 as f64, 0.1f32 as f64]);
    let Some(Expression::Pca(e)) = &m.expression else { panic!("expected a PCA expression model") };
    assert_eq!((e.dim(), e.num_components()), (10344, 6));
    assert!(m.landmarks.is_none() && m.texture_triangles.is_none());
    assert_eq!(m.texcoords, base.texcoords);
    // The expression instance works: mean + first expression component at +1σ.
    assert_eq!(m.instance(&[], &[1.0]).unwrap().len(), 3448);

    // v4_nullopts_no_uv.bin: both optionals empty, no texture coordinates.
    let b = read(&d, "eos-format/v4_nullopts_no_uv.bin");
    let (v, m) = read_morphable_model_versioned(&b).unwrap();
    assert_eq!(v, 4);
    check_shape_against_export(&m, &d);
    assert!(m.expression.is_none() && m.landmarks.is_none() && m.texcoords.is_none() && m.colour.is_none());
    assert!(m.texture_triangles.is_none());
}

#[test]
fn eos_layout_matches_spec_offsets() {
    let Some(d) = sfm_dir() else { return };
    let l = morphable_model_layout(&read(&d, "sfm_shape_3448.bin")).unwrap();
    let at = |name: &str| l.iter().find(|s| s.field == name).map(|s| (s.offset, s.len)).unwrap();
    assert_eq!(at("shape.mean"), (12, 41376));
    assert_eq!(at("shape.orthonormal_pca_basis"), (41396, 2606688));
    assert_eq!(at("shape.eigenvalues"), (2648092, 252));
    assert_eq!(at("shape.triangle_list"), (2648352, 80832));
    assert_eq!(at("texture_coordinates"), (2729224, 55168));
    let l = blendshapes_layout(&read(&d, "expression_blendshapes_3448.bin")).unwrap();
    let at = |name: &str| l.iter().find(|s| s.field == name).map(|s| s.offset).unwrap();
    assert_eq!(at("blendshapes[0].deformation"), 29);
    assert_eq!(at("blendshapes[3].deformation"), 124225);
    assert_eq!(at("blendshapes[5].deformation"), 207024);
}

#[test]
fn writer_round_trips_every_version_and_real_file() {
    for pca_expr in [false, true] {
        let fs = super::common::tiny_full_model(pca_expr);
        let b = write_morphable_model(&fs).unwrap();
        assert_eq!(read_morphable_model_versioned(&b).unwrap(), (4, fs.clone()));
        // Lower versions: strip what they cannot hold.
        let mut f3 = fs.clone();
        f3.texture_triangles = None;
        f3.texcoords = Some(f3.texcoords.unwrap()[..f3.mean.len() / 3].to_vec());
        assert!(write_morphable_model_version(&fs, 3).is_err());
        assert_eq!(
            read_morphable_model_versioned(&write_morphable_model_version(&f3, 3).unwrap()).unwrap(),
            (3, f3.clone())
        );
        let mut f2 = f3.clone();
        f2.landmarks = None;
        assert_eq!(
            read_morphable_model_versioned(&write_morphable_model_version(&f2, 2).unwrap()).unwrap(),
            (2, f2.clone())
        );
        let mut f1 = f2.clone();
        f1.expression = None;
        assert_eq!(
            read_morphable_model_versioned(&write_morphable_model_version(&f1, 1).unwrap()).unwrap(),
            (1, f1.clone())
        );
    }
    let Some(d) = sfm_dir() else { return };
    // Writing the v4 file we read gives back the same bytes except for the landmark order.
    let b = read(&d, "eos-format/v4_nullopts_no_uv.bin");
    assert_eq!(write_morphable_model(&read_morphable_model(&b).unwrap()).unwrap(), b);
    let b = read(&d, "expression_blendshapes_3448.bin");
    assert_eq!(write_blendshapes(&read_blendshapes(&b).unwrap()), b);
    let b = read(&d, "eos-format/pca_shape_only.bin");
    assert_eq!(write_pca_model(&read_pca_model(&b).unwrap()), b);
}
