//! OBJ input on small real files: attributes, merging, and the canonical mesh.

use hollowface::heightfield::{RasterOptions, rasterize};
use hollowface::io::obj::load_obj;
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests").join("data").join(name)
}

#[test]
fn tetrahedron_loads() {
    let (mesh, warnings) = load_obj(&data("tetra.obj")).unwrap();
    assert!(warnings.is_empty());
    assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (4, 4));
    assert!(!mesh.has_albedo());
}

#[test]
fn texture_is_read_and_rasterized() {
    let (mesh, warnings) = load_obj(&data("quad_textured.obj")).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert!(mesh.has_texture());
    let (field, _, _) = rasterize(&mesh, &[0.0; 4], &RasterOptions::default().with_resolution(24)).unwrap();
    let albedo = field.albedo.unwrap();
    let g = field.grid;
    // The centre of the bottom-left quarter of the quad shows the texture's bottom-left texel (blue), the
    // centre of the top-right quarter the top-right texel (green). The quad spans cells 2 to 21.
    let bottom_left = albedo[g.index(17, 6)];
    let top_right = albedo[g.index(6, 17)];
    assert!(bottom_left[2] > 0.9 && bottom_left[0] < 0.1, "{bottom_left:?}");
    assert!(top_right[1] > 0.9 && top_right[0] < 0.1, "{top_right:?}");
}

#[test]
fn objects_are_merged_with_vertex_colours() {
    let (mesh, _) = load_obj(&data("two_objects_coloured.obj")).unwrap();
    assert_eq!((mesh.vertex_count(), mesh.triangle_count()), (6, 2));
    assert_eq!(mesh.vertex_colors().unwrap()[4], [0.0, 0.0, 1.0]);
    assert_eq!(mesh.albedo_at(0, [1.0, 0.0, 0.0]), Some([1.0, 0.0, 0.0]));
}
