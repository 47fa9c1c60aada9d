use super::*;

fn node(name: &str, parent: Option<usize>, translation: Vec3) -> Node {
    let (r, s) = (UnitQuaternion::identity(), Vec3::repeat(1.0));
    Node {
        name: name.into(),
        parent,
        transform: Transform::Trs { translation, rotation: r, scale: s },
        trs: (translation, r, s),
    }
}

fn linear(times: Vec<Real>, values: Vec<Real>, width: usize) -> Sampler {
    Sampler::new(times, values, width, Interpolation::Linear).unwrap()
}

fn close(a: Vec3, b: Vec3) {
    assert!((a - b).norm() < 1e-12, "{a:?} != {b:?}");
}

/// A root with a child that holds a mesh: the child's translation adds to the root's.
#[test]
fn node_transforms_compose() {
    let mut rig = Rig::default();
    rig.nodes.push(node("root", None, Vec3::new(1.0, 0.0, 0.0)));
    rig.nodes.push(node("child", Some(0), Vec3::new(0.0, 2.0, 0.0)));
    rig.parts.push(Part {
        node: 1,
        positions: vec![Vec3::zeros()],
        targets: vec![],
        default_weights: vec![],
        skin: None,
    });
    rig.check().unwrap();
    close(rig.evaluate(None, 0.0)[0], Vec3::new(1.0, 2.0, 0.0));
}

/// One vertex, one morph target moving it by x; the clip's weight goes 0 → 1 over one second.
#[test]
fn morph_weights_follow_the_clip() {
    let mut rig = Rig::default();
    rig.nodes.push(node("m", None, Vec3::zeros()));
    rig.parts.push(Part {
        node: 0,
        positions: vec![Vec3::new(0.0, 1.0, 0.0)],
        targets: vec![vec![Vec3::x()]],
        default_weights: vec![0.25],
        skin: None,
    });
    let sampler = linear(vec![0.0, 1.0], vec![0.0, 1.0], 1);
    rig.clips.push(Clip {
        name: "w".into(),
        channels: vec![Channel { node: 0, property: Property::Weights, sampler }],
    });
    rig.check().unwrap();
    close(rig.evaluate(None, 0.0)[0], Vec3::new(0.25, 1.0, 0.0));
    close(rig.evaluate(Some(&rig.clips[0]), 0.5)[0], Vec3::new(0.5, 1.0, 0.0));
}

/// Two joints, the head one unit above the root, turning 90° about Z over one second: a vertex on the head
/// swings about the head joint, a vertex half on each moves by half, one on the root stays.
#[test]
fn two_joint_skin() {
    let mut rig = Rig::default();
    rig.nodes.push(node("root", None, Vec3::zeros()));
    rig.nodes.push(node("head", Some(0), Vec3::new(0.0, 1.0, 0.0)));
    rig.nodes.push(node("mesh", None, Vec3::new(5.0, 5.0, 5.0)));
    let ibm = |y: Real| Mat4::new_translation(&Vec3::new(0.0, -y, 0.0));
    rig.parts.push(Part {
        node: 2,
        positions: vec![Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 2.0, 0.0), Vec3::new(1.0, 0.0, 0.0)],
        targets: vec![],
        default_weights: vec![],
        skin: Some(Skin {
            joints: vec![0, 1],
            inverse_bind: vec![ibm(0.0), ibm(1.0)],
            stride: 4,
            vertex_joints: vec![1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0],
            vertex_weights: vec![1.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        }),
    });
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let sampler = linear(vec![0.0, 1.0], vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, h, h], 4);
    rig.clips.push(Clip {
        name: "turn".into(),
        channels: vec![Channel { node: 1, property: Property::Rotation, sampler }],
    });
    rig.check().unwrap();
    // The mesh node's own translation is ignored for a skinned mesh: the bind pose is the stored positions.
    let rest = rig.evaluate(None, 0.0);
    close(rest[0], Vec3::new(0.0, 2.0, 0.0));
    let posed = rig.evaluate(Some(&rig.clips[0]), 1.0);
    close(posed[0], Vec3::new(-1.0, 1.0, 0.0));
    close(posed[1], Vec3::new(-0.5, 1.5, 0.0));
    close(posed[2], Vec3::new(1.0, 0.0, 0.0));
    // Halfway: 45°.
    let half = rig.evaluate(Some(&rig.clips[0]), 0.5);
    close(half[0], Vec3::new(-h, 1.0 + h, 0.0));
}

#[test]
fn bad_rigs_are_refused() {
    let mut rig = Rig::default();
    rig.nodes.push(node("a", Some(0), Vec3::zeros()));
    assert!(rig.check().is_err());
    rig.nodes[0].parent = None;
    rig.parts.push(Part {
        node: 0,
        positions: vec![Vec3::zeros()],
        targets: vec![vec![]],
        default_weights: vec![],
        skin: None,
    });
    assert!(rig.check().unwrap_err().contains("default weights"));
}
