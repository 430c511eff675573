//! URDF in and out (issue 38): every example arm exported and read back is
//! the same robot (same forward kinematics, same `S_F` and `S_0max` to the
//! bit), and a URDF that is not in DH form is read with the forward
//! kinematics of the URDF itself, composed here from its origins and axes
//! with nalgebra (no code shared with the converter).

use ftw_kinematics::TaskKind;
use ftw_spec::{from_urdf, load, to_urdf_spec, to_urdf_with_base, RobotSpec};
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// Every robot file under examples/ (the arms, the special geometries).
fn example_robots() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut files = Vec::new();
    for dir in [root.clone(), root.join("arms"), root.join("special")] {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                files.push(p);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 19, "{files:?}");
    files
}

fn numbers(text: Option<&str>, default: [f64; 3]) -> [f64; 3] {
    match text {
        None => default,
        Some(t) => {
            let v: Vec<f64> = t.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        }
    }
}

/// The URDF's own forward kinematics: from the root link, each joint's
/// `Trans(xyz) Rz(y) Ry(p) Rx(r)` then, for a moving joint, a rotation by
/// its angle about its axis; `q` in chain order.
fn urdf_forward(doc: &str, q: &[f64]) -> Isometry3<f64> {
    let doc = roxmltree::Document::parse(doc).unwrap();
    let joints: Vec<_> = doc
        .root_element()
        .children()
        .filter(|c| c.has_tag_name("joint"))
        .collect();
    let link_of = |j: &roxmltree::Node<'_, '_>, tag: &str| {
        j.children()
            .find(|c| c.has_tag_name(tag))
            .unwrap()
            .attribute("link")
            .unwrap()
            .to_string()
    };
    let children: Vec<String> = joints.iter().map(|j| link_of(j, "child")).collect();
    let mut at = joints
        .iter()
        .map(|j| link_of(j, "parent"))
        .find(|p| !children.contains(p))
        .unwrap();
    let mut t = Isometry3::identity();
    let mut k = 0;
    while let Some(j) = joints.iter().find(|j| link_of(j, "parent") == at) {
        let origin = j.children().find(|c| c.has_tag_name("origin"));
        let xyz = numbers(origin.and_then(|o| o.attribute("xyz")), [0.0; 3]);
        let rpy = numbers(origin.and_then(|o| o.attribute("rpy")), [0.0; 3]);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rpy[2])
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rpy[1])
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rpy[0]);
        t *= Isometry3::from_parts(Translation3::new(xyz[0], xyz[1], xyz[2]), rot);
        if j.attribute("type") != Some("fixed") {
            let axis = j.children().find(|c| c.has_tag_name("axis"));
            let a = numbers(axis.and_then(|a| a.attribute("xyz")), [1.0, 0.0, 0.0]);
            let u = Unit::new_normalize(Vector3::new(a[0], a[1], a[2]));
            t *= UnitQuaternion::from_axis_angle(&u, q[k]);
            k += 1;
        }
        at = link_of(j, "child");
    }
    assert_eq!(k, q.len());
    t
}

/// Position (m) and orientation (rad) differences of two frames.
fn gap(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

/// A spec's forward kinematics in the base frame, model angles.
fn spec_forward(spec: &RobotSpec, theta: &[f64]) -> Isometry3<f64> {
    spec.base * spec.robot.kinematics().forward(theta)
}

fn random_q(rng: &mut ChaCha8Rng, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI))
        .collect()
}

/// A robot file as `ftw urdf` writes it, the file's joint angles kept.
fn exported(path: &Path) -> (RobotSpec, Vec<f64>, String) {
    let file = ftw_spec::load_file(path).unwrap();
    let spec = file.validate().unwrap();
    let offsets = file
        .joint
        .iter()
        .map(|j| j.offset.unwrap_or(0.0).to_radians())
        .collect();
    let doc = to_urdf_spec(&spec, &file, spec.name_or("arm"));
    (spec, offsets, doc)
}

#[test]
fn every_example_arm_exported_and_read_back_is_the_same_robot() {
    let mut rng = ChaCha8Rng::seed_from_u64(38);
    let mut with_offsets = 0;
    for path in example_robots() {
        let (spec, offsets, doc) = exported(&path);
        let back = from_urdf(&doc, spec.robot.task()).unwrap();
        // Structurally the same: rows, limit arcs, task; URDF has no
        // failure-prone joints, so every joint may fail.
        assert_eq!(
            back.spec.robot.kinematics(),
            spec.robot.kinematics(),
            "{}",
            path.display()
        );
        assert_eq!(
            back.spec.robot.limits(),
            spec.robot.limits(),
            "{}",
            path.display()
        );
        assert_eq!(back.spec.robot.task(), spec.robot.task());
        assert_eq!(back.offsets, offsets, "{}", path.display());
        with_offsets += usize::from(offsets.iter().any(|&o| o != 0.0));
        // The model-angle export (`to_urdf`, the designer's best.urdf) too.
        let model = to_urdf_with_base(&spec.robot, &spec.base, "arm");
        let again = from_urdf(&model, spec.robot.task()).unwrap();
        assert_eq!(again.spec.robot.kinematics(), spec.robot.kinematics());
        assert!(again.offsets.iter().all(|&o| o == 0.0));
        let n = spec.robot.dof();
        for _ in 0..1000 {
            let q = random_q(&mut rng, n);
            // The URDF's angles are the file's; the model adds the offsets.
            let theta: Vec<f64> = q.iter().zip(&offsets).map(|(a, b)| a + b).collect();
            let want = spec_forward(&spec, &theta);
            for got in [
                urdf_forward(&doc, &q),
                spec_forward(&back.spec, &theta),
                urdf_forward(&model, &theta),
            ] {
                let (dp, dr) = gap(&got, &want);
                assert!(
                    dp < 1e-9 && dr < 1e-9,
                    "{}: {dp} m, {dr} rad",
                    path.display()
                );
            }
        }
    }
    assert!(with_offsets >= 1, "the Kinova Gen3 file has offsets");
}

/// A fixed joint in the middle takes the export off the exact path: the
/// common-normal construction then gives an equivalent table (its own frame
/// 0 and offsets), with the same forward kinematics.
#[test]
fn every_example_arm_read_by_the_common_normal_construction_has_its_kinematics() {
    let mut rng = ChaCha8Rng::seed_from_u64(381);
    for path in example_robots() {
        let spec = load(&path).unwrap();
        let doc = to_urdf_with_base(&spec.robot, &spec.base, "arm");
        let doc = doc.replacen(
            "<joint name=\"joint2\" type=\"",
            "<joint name=\"mount\" type=\"fixed\"><parent link=\"link1\"/><child link=\"link1b\"/>\
             <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/></joint>\n  <link name=\"link1b\"/>\n  \
             <joint name=\"joint2\" type=\"",
            1,
        );
        let doc = doc.replacen(
            "<parent link=\"link1\"/>\n",
            "<parent link=\"link1b\"/>\n",
            1,
        );
        let back = from_urdf(&doc, spec.robot.task())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let n = spec.robot.dof();
        let planar = spec.robot.task().is_planar();
        for _ in 0..1000 {
            let q = random_q(&mut rng, n);
            let theta: Vec<f64> = q.iter().zip(&back.offsets).map(|(a, b)| a + b).collect();
            let (dp, dr) = gap(&spec_forward(&back.spec, &theta), &spec_forward(&spec, &q));
            assert!(dp < 1e-9, "{}: {dp} m", path.display());
            if spec.robot.task().has_orientation() && !planar {
                assert!(dr < 1e-9, "{}: {dr} rad", path.display());
            }
        }
    }
}

/// A coarse fidelity that every example evaluates in seconds.
fn coarse(spec: &RobotSpec) -> ftw_workspace::EstimatorSettings {
    let mut s = spec.settings;
    s.grid = 0.25;
    s.orientations = s.orientations.min(4);
    s
}

#[test]
fn every_example_arm_exported_and_read_back_has_the_same_sizes_to_the_bit() {
    for path in example_robots() {
        let (spec, _, doc) = exported(&path);
        let back = from_urdf(&doc, spec.robot.task()).unwrap();
        // URDF has no failure-prone joints: the file's are put back.
        let robot = ftw_workspace::Robot::new(
            back.spec.robot.kinematics().clone(),
            back.spec.robot.task(),
            back.spec.robot.limits().to_vec(),
            spec.robot.failure_prone().to_vec(),
        )
        .unwrap();
        let settings = coarse(&spec);
        let got = ftw_workspace::estimate(&robot, &settings).unwrap();
        let want = ftw_workspace::estimate(&spec.robot, &settings).unwrap();
        assert_eq!(got.s_f.to_bits(), want.s_f.to_bits(), "{}", path.display());
        assert_eq!(
            got.s_0max.to_bits(),
            want.s_0max.to_bits(),
            "{}",
            path.display()
        );
        assert!(want.s_0max > 0.0, "{}", path.display());
    }
}

/// Not DH form: rotated origins, axes along x, y, -z and a slant, a fixed
/// joint at the base and one in the middle, a tool frame off the last axis.
const NOT_DH: &str = r#"<?xml version="1.0"?>
<robot name="bent">
  <link name="world"/><link name="base"/><link name="a"/><link name="b"/>
  <link name="b2"/><link name="c"/><link name="d"/><link name="e"/><link name="f"/>
  <link name="g"/><link name="tip"/>
  <joint name="mount" type="fixed"><parent link="world"/><child link="base"/>
    <origin xyz="0.1 -0.2 0.05" rpy="0.3 -0.2 0.4"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="2.0" effort="1" velocity="1"/></joint>
  <joint name="j2" type="continuous"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0.1 0.0" rpy="0.5 0 0.2"/><axis xyz="1 0 0"/></joint>
  <joint name="bracket" type="fixed"><parent link="b"/><child link="b2"/>
    <origin xyz="0 0.25 0.1" rpy="0 0.7 0"/></joint>
  <joint name="j3" type="revolute"><parent link="b2"/><child link="c"/>
    <origin xyz="0.05 0 0.2" rpy="0 0 1.1"/><axis xyz="0 0 -1"/>
    <limit lower="-2.5" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="j4" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j5" type="continuous"><parent link="d"/><child link="e"/>
    <origin xyz="0 0 0.3" rpy="1.5707963267948966 0 0"/><axis xyz="0 1 0"/></joint>
  <joint name="j6" type="revolute"><parent link="e"/><child link="f"/>
    <origin xyz="0.1 0.05 -0.1" rpy="0 -0.9 0.3"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j7" type="continuous"><parent link="f"/><child link="g"/>
    <origin xyz="0 0.2 0" rpy="0.6 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="tool" type="fixed"><parent link="g"/><child link="tip"/>
    <origin xyz="0.05 0.12 0.03" rpy="0.2 0.1 0.3"/></joint>
</robot>
"#;

#[test]
fn a_urdf_not_in_dh_form_is_read_with_its_own_forward_kinematics() {
    let back = from_urdf(NOT_DH, TaskKind::SpatialPosition).unwrap();
    assert_eq!(back.joints, ["j1", "j2", "j3", "j4", "j5", "j6", "j7"]);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..1000 {
        let q = random_q(&mut rng, 7);
        let theta: Vec<f64> = q.iter().zip(&back.offsets).map(|(a, b)| a + b).collect();
        let (dp, _) = gap(&spec_forward(&back.spec, &theta), &urdf_forward(NOT_DH, &q));
        assert!(dp < 1e-9, "{dp} m");
    }
    // Limits: j1's [-1.5, 2.0] rad in its own angle, j2 unrestricted, as the
    // file writes them in degrees.
    let j = &back.file.joint;
    let lim = j[0].limits.unwrap();
    assert!(
        (lim[1] - lim[0] - 3.5_f64.to_degrees()).abs() < 1e-9,
        "{lim:?}"
    );
    assert_eq!(j[1].limits, None);
    assert!(back.spec.robot.limits()[1].is_full());
    // The file is the same robot.
    let again = back.file.validate().unwrap();
    for (a, b) in again.robot.limits().iter().zip(back.spec.robot.limits()) {
        assert!((a.width() - b.width()).abs() < 1e-9);
    }
}

#[test]
fn a_pose_task_takes_a_tool_frame_only_when_it_is_a_dh_frame() {
    let e = from_urdf(NOT_DH, TaskKind::SpatialPose)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("link \"tip\": the tool frame after joint \"j7\" is not a DH frame n"),
        "{e}"
    );
    // The same chain with its tool frame turned into a DH frame n: x along
    // the normal from the last axis (local z) to the tool point, yaw
    // atan2(0.12, 0.05).
    let dh_tool = NOT_DH.replace(
        r#"<origin xyz="0.05 0.12 0.03" rpy="0.2 0.1 0.3"/>"#,
        r#"<origin xyz="0.05 0.12 0.07" rpy="0.4 0 1.176005207095135"/>"#,
    );
    let back = from_urdf(&dh_tool, TaskKind::SpatialPose).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..1000 {
        let q = random_q(&mut rng, 7);
        let theta: Vec<f64> = q.iter().zip(&back.offsets).map(|(a, b)| a + b).collect();
        let (dp, dr) = gap(
            &spec_forward(&back.spec, &theta),
            &urdf_forward(&dh_tool, &q),
        );
        assert!(dp < 1e-9 && dr < 1e-9, "{dp} m, {dr} rad");
    }
}

/// A two-joint chain's text with `joint2` replaced by `second`.
fn chain_with(second: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <joint name="j1" type="continuous"><parent link="l0"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  {second}
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="j4" type="continuous"><parent link="l3"/><child link="l4"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/></joint>
</robot>"#
    )
}

#[test]
fn what_is_not_a_serial_revolute_chain_is_refused_naming_the_joint() {
    let planar = TaskKind::PlanarPosition;
    let ok = chain_with(
        r#"<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>"#,
    );
    let robot = from_urdf(&ok, planar).unwrap();
    assert_eq!(
        robot.spec.robot.kinematics().lengths(),
        [1.0, 1.0, 1.0, 0.0]
    );
    assert_eq!(robot.spec.name.as_deref(), Some("r"));
    // A negative planar length in DH form is turned around (l >= 0, the
    // angles offset by pi), with the same forward kinematics.
    let back = ok.replacen(r#"<origin xyz="1 0 0"/>"#, r#"<origin xyz="-1 0 0"/>"#, 1);
    let flipped = from_urdf(&back, planar).unwrap();
    assert!(flipped
        .spec
        .robot
        .kinematics()
        .lengths()
        .iter()
        .all(|&l| l >= 0.0));
    assert!(flipped.offsets.iter().any(|&o| o != 0.0));
    let q = [0.3, -0.4, 1.1, 0.2];
    let theta: Vec<f64> = q.iter().zip(&flipped.offsets).map(|(a, b)| a + b).collect();
    let (dp, _) = gap(
        &spec_forward(&flipped.spec, &theta),
        &urdf_forward(&back, &q),
    );
    assert!(dp < 1e-12, "{dp}");
    let cases = [
        (
            ok.replace(r#"type="revolute""#, r#"type="prismatic""#),
            "joint \"j2\": is a \"prismatic\" joint",
        ),
        (
            ok.replace(r#"<limit lower="-1" upper="1" velocity="1"/>"#, ""),
            "joint \"j2\": a revolute joint needs <limit",
        ),
        (
            ok.replace(r#"upper="1""#, r#"upper="-2""#),
            "joint \"j2\": limit lower must be <= upper",
        ),
        (
            ok.replace("</joint>\n  <joint name=\"j3\"", "<mimic joint=\"j1\"/></joint>\n  <joint name=\"j3\""),
            "joint \"j2\": has a <mimic>",
        ),
        (
            ok.replace(
                "</robot>",
                r#"<link name="cam"/><joint name="camera" type="fixed"><parent link="l2"/><child link="cam"/></joint></robot>"#,
            ),
            "joint \"camera\": link \"l2\" branches: joints \"j3\" and \"camera\"",
        ),
        (
            ok.replace(r#"<origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit"#, r#"<origin xyz="1 0 0"/><axis xyz="0 1 0"/><limit"#),
            "joint \"j2\": a planar-position robot's axes are all parallel",
        ),
        (
            ok.replace(r#"<origin xyz="1 0 0"/><axis xyz="0 0 1"/><limit"#, r#"<origin xyz="1 0 0"/><axis xyz="0 0 -1"/><limit"#),
            "joint \"j2\": a planar-position robot's axes are all parallel",
        ),
        (
            ok.replace(r#"<origin xyz="1 0 0"/>"#, r#"<origin xyz="1 0 zero"/>"#),
            "joint \"j2\": origin xyz must be three finite numbers",
        ),
        (ok.replace("</robot>", ""), "line 1: urdf: malformed XML"),
        ("<page/>".to_string(), "urdf: the document's root element is <page>"),
        (
            ok.replace(
                "<robot name=\"r\">",
                "<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\"><xacro:property name=\"l\" value=\"1\"/>",
            ),
            "urdf: this is a xacro file",
        ),
    ];
    for (text, want) in cases {
        let e = from_urdf(&text, planar).unwrap_err().to_string();
        assert!(e.starts_with(want), "{e}\nwanted: {want}");
    }
    // Too few joints for the task.
    let e = from_urdf(&ok, TaskKind::SpatialPose)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("urdf: a spatial-pose robot needs 7 to 32 revolute"),
        "{e}"
    );
}

/// An S-R-S arm written the way ROS descriptions usually are: each joint's
/// frame turned by `rpy = (±pi/2, 0, pi)` or `(±pi/2, pi, 0)`, offsets along
/// the local `z` or `y`, a fixed flange. The dimensions are the KUKA LBR iiwa
/// 7 R800's (examples/arms/kuka-iiwa7-r800.toml: 0.34, 0.4, 0.4, 0.126 m), the
/// shoulder and elbow heights split between two origins as such files do.
const ROS_STYLE: &str = r#"<robot name="srs">
  <link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="l5"/><link name="l6"/><link name="l7"/><link name="flange"/>
  <joint name="a1" type="revolute"><parent link="l0"/><child link="l1"/>
    <origin rpy="0 0 0" xyz="0 0 0.15"/><axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="1" velocity="1"/></joint>
  <joint name="a2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin rpy="1.5707963267948966 0 3.141592653589793" xyz="0 0 0.19"/><axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="1" velocity="1"/></joint>
  <joint name="a3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin rpy="1.5707963267948966 0 3.141592653589793" xyz="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="1" velocity="1"/></joint>
  <joint name="a4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin rpy="1.5707963267948966 0 0" xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="1" velocity="1"/></joint>
  <joint name="a5" type="revolute"><parent link="l4"/><child link="l5"/>
    <origin rpy="-1.5707963267948966 3.141592653589793 0" xyz="0 0.19 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.96" upper="2.96" effort="1" velocity="1"/></joint>
  <joint name="a6" type="revolute"><parent link="l5"/><child link="l6"/>
    <origin rpy="1.5707963267948966 0 0" xyz="0 0 0.21"/><axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="1" velocity="1"/></joint>
  <joint name="a7" type="revolute"><parent link="l6"/><child link="l7"/>
    <origin rpy="-1.5707963267948966 3.141592653589793 0" xyz="0 0.08 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.05" upper="3.05" effort="1" velocity="1"/></joint>
  <joint name="flange_joint" type="fixed"><parent link="l7"/><child link="flange"/>
    <origin rpy="0 0 0" xyz="0 0 0.046"/></joint>
</robot>"#;

#[test]
fn a_ros_style_urdf_gives_the_data_sheet_dh_table() {
    let back = from_urdf(ROS_STYLE, TaskKind::SpatialPose).unwrap();
    let rows = back.spec.robot.kinematics().joints();
    let d: Vec<f64> = rows.iter().map(|r| r.d.abs()).collect();
    let want = [0.34, 0.0, 0.4, 0.0, 0.4, 0.0, 0.126];
    for (k, (got, want)) in d.iter().zip(want).enumerate() {
        assert!((got - want).abs() < 1e-12, "d_{}: {got} != {want}", k + 1);
        assert!(rows[k].l.abs() < 1e-12, "l_{}: {}", k + 1, rows[k].l);
    }
    for r in &rows[..6] {
        assert!(
            (r.alpha.abs() - std::f64::consts::FRAC_PI_2).abs() < 1e-12,
            "{r:?}"
        );
    }
    // The URDF's joint 1 turns about the base z through the origin: the
    // base is frame 0 up to a turn about z.
    assert!(back.spec.base.translation.vector.norm() < 1e-12);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..1000 {
        let q = random_q(&mut rng, 7);
        let theta: Vec<f64> = q.iter().zip(&back.offsets).map(|(a, b)| a + b).collect();
        let (dp, dr) = gap(
            &spec_forward(&back.spec, &theta),
            &urdf_forward(ROS_STYLE, &q),
        );
        assert!(dp < 1e-9 && dr < 1e-9, "{dp} m, {dr} rad");
    }
    // The limits are the URDF's, in its own joint angles.
    let lim = back.file.joint[0].limits.unwrap();
    assert!((lim[1] - 2.96_f64.to_degrees()).abs() < 1e-9, "{lim:?}");
}

/// Offsets and limits of many random robot files read back to the bit (the
/// model-angle export alone misses some of them: an arc turned by an offset
/// need not be any `[lower, upper]` pair of floats).
#[test]
fn random_robot_files_with_offsets_read_back_to_the_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(380);
    let mut model_misses = 0;
    for _ in 0..500 {
        let mut text = String::from("task = \"spatial-position\"\n");
        for _ in 0..4 {
            let lo: f64 = (rng.gen_range(-360.0..300.0_f64) * 100.0).round() / 100.0;
            let hi = (lo + rng.gen_range(0.0..359.0_f64)).min(360.0);
            let offset = (rng.gen_range(-180.0..180.0_f64) * 10.0).round() / 10.0;
            text += &format!(
                "[[joint]]\nalpha = {}\nl = {}\nd = {}\noffset = {offset}\nlimits = [{lo}, {hi}]\n",
                rng.gen_range(-90..=90),
                rng.gen_range(0.0..1.0_f64),
                rng.gen_range(-0.5..0.5_f64)
            );
        }
        let file = ftw_spec::parse_str(&text, ftw_spec::Format::Toml).unwrap();
        let spec = file.validate().unwrap();
        let back = from_urdf(&to_urdf_spec(&spec, &file, "r"), TaskKind::SpatialPosition).unwrap();
        assert_eq!(back.spec.robot.limits(), spec.robot.limits(), "{text}");
        assert_eq!(
            back.spec.robot.kinematics(),
            spec.robot.kinematics(),
            "{text}"
        );
        let model = from_urdf(
            &to_urdf_with_base(&spec.robot, &spec.base, "r"),
            TaskKind::SpatialPosition,
        )
        .unwrap();
        model_misses += usize::from(model.spec.robot.limits() != spec.robot.limits());
    }
    assert!(
        model_misses > 0,
        "the test would not tell the two exports apart"
    );
}
