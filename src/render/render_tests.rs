//! Renderer correctness on simple scenes.

use super::*;
use crate::mesh::MeshParts;

/// A square of side `2 half` centred at the origin in the plane z = `z`, facing +Z.
fn square(half: f64, z: f64) -> Mesh {
    let positions = vec![
        Vec3::new(-half, -half, z),
        Vec3::new(half, -half, z),
        Vec3::new(half, half, z),
        Vec3::new(-half, half, z),
    ];
    Mesh::new(MeshParts { positions, triangles: vec![[0, 1, 2], [0, 2, 3]], ..Default::default() }).unwrap()
}

/// A UV sphere of radius `r`.
fn sphere(r: f64, segments: usize, rings: usize) -> Mesh {
    let mut positions = vec![Vec3::new(0.0, r, 0.0)];
    for i in 1..rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = 2.0 * std::f64::consts::PI * j as f64 / segments as f64;
            positions.push(Vec3::new(
                r * theta.sin() * phi.cos(),
                r * theta.cos(),
                r * theta.sin() * phi.sin(),
            ));
        }
    }
    positions.push(Vec3::new(0.0, -r, 0.0));
    let last = positions.len() as u32 - 1;
    let ring = |i: usize, j: usize| (1 + (i - 1) * segments + j % segments) as u32;
    let mut triangles = Vec::new();
    for j in 0..segments {
        triangles.push([0, ring(1, j + 1), ring(1, j)]);
        triangles.push([last, ring(rings - 1, j), ring(rings - 1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            triangles.push([ring(i, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            triangles.push([ring(i, j), ring(i + 1, j + 1), ring(i + 1, j)]);
        }
    }
    Mesh::new(MeshParts { positions, triangles, ..Default::default() }).unwrap()
}

fn white(mesh: &Mesh) -> RenderMesh<'_> {
    RenderMesh { albedo: Albedo::Uniform([1.0; 3]), ..RenderMesh::from_mesh(mesh) }
}

#[test]
fn plane_shading_is_lambert() {
    let mesh = square(10.0, 0.0);
    let scene = white(&mesh);
    let camera = Camera::orthographic(Vec3::zeros(), 1.0);
    for (direction, frame) in [
        (Vec3::new(0.0, 0.0, 1.0), LightFrame::World),
        (Vec3::new(1.0, 2.0, 2.0), LightFrame::World),
        (Vec3::new(-0.5, 0.3, 0.8), LightFrame::Camera),
        (Vec3::new(0.0, -1.0, 0.2), LightFrame::World),
        (Vec3::new(1.0, 0.0, -1.0), LightFrame::World),
    ] {
        let light = Light { direction, frame, ambient: 0.0 };
        let image =
            render(&scene, &camera, &RenderOptions::default().with_size(16, 16).with_light(light)).image;
        let expected = (direction.normalize().z.max(0.0) * 255.0).round() as u8;
        for p in &image.pixels {
            assert!(p.iter().all(|&c| c.abs_diff(expected) <= 1), "{p:?} vs {expected} for {direction:?}");
        }
    }
}

#[test]
fn sphere_silhouette_area() {
    // A unit sphere seen orthographically covers π r² whatever the angle; the 128-gon outline is within 0.05 %.
    let mesh = sphere(1.0, 128, 64);
    let scene = white(&mesh);
    for (yaw, pitch) in [(0.0, 0.0), (30.0, 20.0)] {
        let camera = Camera::orthographic(Vec3::zeros(), 1.25).with_angles(yaw, pitch);
        let options = RenderOptions::default().with_size(200, 200).with_supersampling(4);
        let r = render(&scene, &camera, &options);
        let pixel = 2.5 / 200.0;
        let area: f64 = r.coverage.iter().map(|&c| c as f64).sum::<f64>() * pixel * pixel;
        let error = (area - std::f64::consts::PI).abs() / std::f64::consts::PI;
        assert!(error < 0.01, "area {area} ({:.3} % off)", 100.0 * error);
    }
}

#[test]
fn nearer_triangle_hides_the_farther_one() {
    let near = square(1.0, 1.0);
    let far = square(2.0, -1.0);
    let mut positions = near.positions().to_vec();
    positions.extend_from_slice(far.positions());
    let triangles = vec![[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]];
    for order in [triangles.clone(), triangles.iter().rev().copied().collect()] {
        let mesh =
            Mesh::new(MeshParts { positions: positions.clone(), triangles: order, ..Default::default() })
                .unwrap();
        let mut scene = RenderMesh::from_mesh(&mesh);
        scene.albedo = Albedo::PerVertex(
            (0..8).map(|i| if i < 4 { [1.0, 0.0, 0.0] } else { [0.0, 0.0, 1.0] }).collect(),
        );
        let light = Light { direction: Vec3::z(), frame: LightFrame::World, ambient: 1.0 };
        for projection in [Projection::Orthographic, Projection::Perspective { fov_degrees: 40.0 }] {
            let camera = Camera { projection, ..Camera::orthographic(Vec3::zeros(), 3.0) };
            let image =
                render(&scene, &camera, &RenderOptions::default().with_size(30, 30).with_light(light)).image;
            assert_eq!(image.pixels[15 * 30 + 15], [255, 0, 0], "the centre shows the near square");
            assert_eq!(image.pixels[15 * 30 + 7], [0, 0, 255], "outside it the far one");
            assert_eq!(image.pixels[0], [255, 255, 255], "the corner is background");
        }
    }
}

#[test]
fn perspective_makes_nearer_things_larger() {
    let mesh = square(1.0, 0.0);
    let scene = white(&mesh);
    let base = Camera::orthographic(Vec3::zeros(), 2.0);
    let ortho = render(&scene, &base, &RenderOptions::default().with_size(64, 64)).coverage;
    let camera = Camera { projection: Projection::Perspective { fov_degrees: 60.0 }, ..base };
    let persp = render(&scene, &camera, &RenderOptions::default().with_size(64, 64)).coverage;
    // At the target depth both cameras frame the same window, so the square covers the same area.
    let sum = |c: &[f32]| c.iter().sum::<f32>();
    assert!((sum(&ortho) - sum(&persp)).abs() < 0.02 * sum(&ortho));
    let near = square(1.0, 1.0);
    let near_scene = white(&near);
    let closer = render(&near_scene, &camera, &RenderOptions::default().with_size(64, 64)).coverage;
    assert!(sum(&closer) > 1.3 * sum(&persp));
}
