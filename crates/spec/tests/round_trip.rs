//! Writing a robot back to a file and reading it again gives the same robot;
//! the example files hold the parameters of DESIGN.md section 8.

use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_spec::{load, parse_spec, Format, RobotFile, RobotSpec};
use ftw_workspace::{Arc, Robot};
use proptest::prelude::*;
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

/// Rounding of degrees to radians and back.
const TOL: f64 = 1e-12;

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
}

fn same_angle(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d) < TOL
}

fn assert_same_robot(a: &Robot, b: &Robot) {
    assert_eq!(a.task(), b.task());
    assert_eq!(a.failure_prone(), b.failure_prone());
    assert_eq!(a.dof(), b.dof());
    for (i, (x, y)) in a
        .kinematics()
        .joints()
        .iter()
        .zip(b.kinematics().joints())
        .enumerate()
    {
        assert!(
            (x.alpha - y.alpha).abs() < TOL,
            "joint {i} alpha {} vs {}",
            x.alpha,
            y.alpha
        );
        assert!(
            (x.l - y.l).abs() < TOL && (x.d - y.d).abs() < TOL,
            "joint {i}: {x:?} vs {y:?}"
        );
    }
    for (i, (x, y)) in a.limits().iter().zip(b.limits()).enumerate() {
        assert_eq!(x.is_full(), y.is_full(), "joint {i}");
        assert!(
            x.is_full()
                || (same_angle(x.start(), y.start()) && (x.width() - y.width()).abs() < TOL),
            "joint {i}: {x:?} vs {y:?}"
        );
    }
}

/// File -> spec -> file text -> spec, in both syntaxes.
fn round_trip(spec: &RobotSpec) {
    let file = RobotFile::from_spec(spec);
    for (text, format) in [
        (file.to_toml(), Format::Toml),
        (file.to_json(), Format::Json),
    ] {
        let again = parse_spec(&text, format).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_same_robot(&spec.robot, &again.robot);
        assert_eq!(spec.settings, again.settings);
        assert_eq!(
            (&spec.name, &spec.description),
            (&again.name, &again.description)
        );
    }
}

/// The arc of a limit in degrees.
fn arc(lo: f64, hi: f64) -> Arc {
    Arc::new(lo.to_radians(), hi.to_radians())
}

fn planar_expected(task: TaskKind, lengths: &[f64], limits: &[Option<(f64, f64)>]) -> Robot {
    let limits = limits
        .iter()
        .map(|l| l.map_or(Arc::FULL, |(lo, hi)| arc(lo, hi)))
        .collect();
    Robot::new(
        DhRobot::planar(lengths),
        task,
        limits,
        Robot::all_joints(lengths.len()),
    )
    .unwrap()
}

#[test]
fn examples_hold_the_parameters_of_design_section_8() {
    let third = 1.0 / 3.0;
    let cases = [
        (
            "p3b.toml",
            planar_expected(
                TaskKind::PlanarPosition,
                &[0.5, 1.25, 1.25],
                &[None, Some((-53.1301, 126.8699)), Some((106.2602, 106.2602))],
            ),
        ),
        (
            "p3eq.toml",
            planar_expected(
                TaskKind::PlanarPosition,
                &[third; 3],
                &[None, Some((60.0, 120.0)), Some((60.0, 120.0))],
            ),
        ),
        (
            "p3a.toml",
            planar_expected(
                TaskKind::PlanarPosition,
                &[1.0; 3],
                &[
                    Some((-18.2074, 18.2074)),
                    Some((-111.3415, 111.3415)),
                    Some((-111.3415, 111.3415)),
                ],
            ),
        ),
        (
            "p4.toml",
            planar_expected(
                TaskKind::PlanarPose,
                &[1.14, 1.24, 1.14, 0.48],
                &[None, Some((90.0, 143.0)), Some((90.0, 143.0)), None],
            ),
        ),
    ];
    for (name, expected) in cases {
        let spec = load(&example(name)).unwrap_or_else(|e| panic!("{e}"));
        assert_same_robot(&spec.robot, &expected);
        assert_eq!(spec.settings.grid, 0.04, "{name}");
    }
    let p4 = load(&example("p4.toml")).unwrap();
    assert_eq!(p4.settings.orientations, 25);

    let rows = [
        (85.0, 0.50, -0.29, -146.0, 146.0),
        (-53.0, 0.48, 0.0, -234.0, 10.0),
        (-89.0, 0.76, 0.05, -115.0, 132.0),
        (68.0, 0.95, 1.0, -101.0, 118.0),
    ];
    let t1 = Robot::new(
        DhRobot::new(
            rows.iter()
                .map(|&(a, l, d, _, _)| DhJoint {
                    alpha: f64::to_radians(a),
                    l,
                    d,
                })
                .collect(),
        ),
        TaskKind::SpatialPosition,
        rows.iter().map(|&(_, _, _, lo, hi)| arc(lo, hi)).collect(),
        Robot::all_joints(4),
    )
    .unwrap();
    assert_same_robot(&load(&example("t1.toml")).unwrap().robot, &t1);

    let planar4 = load(&example("planar4.toml")).unwrap();
    assert_eq!(
        (planar4.robot.dof(), planar4.robot.degree_of_redundancy()),
        (4, 2)
    );
}

#[test]
fn examples_round_trip() {
    for name in [
        "p3b.toml",
        "p3eq.toml",
        "p3a.toml",
        "p4.toml",
        "t1.toml",
        "planar4.toml",
    ] {
        round_trip(&load(&example(name)).unwrap());
    }
}

#[test]
fn written_file_omits_defaults() {
    let spec = load(&example("p3b.toml")).unwrap();
    let file = RobotFile::from_robot(&spec.robot);
    assert!(file.failure_prone.is_none() && file.estimator.is_none() && file.name.is_none());
    assert!(file
        .joint
        .iter()
        .all(|j| j.alpha.is_none() && j.d.is_none()));
    assert_eq!(file.joint[0].limits, None);
    let [lo, hi] = file.joint[1].limits.unwrap();
    assert!(
        (lo + 53.1301).abs() < 1e-9 && (hi - 126.8699).abs() < 1e-9,
        "[{lo}, {hi}]"
    );
    let [lo, hi] = file.joint[2].limits.unwrap();
    assert_eq!(lo, hi, "a zero-width limit stays zero width");
    assert_eq!(lo, 106.2602, "degrees are written without conversion noise");
    let text = file.to_toml();
    assert!(text.starts_with("task = \"planar-position\"\n"), "{text}");
    assert_eq!(text.matches("[[joint]]").count(), 3, "{text}");
}

#[test]
fn degrees_are_written_without_conversion_noise() {
    let file = RobotFile::from_robot(&load(&example("t1.toml")).unwrap().robot);
    let joint4 = &file.joint[3];
    assert_eq!(
        (joint4.alpha, joint4.limits),
        (Some(68.0), Some([-101.0, 118.0]))
    );
}

#[test]
fn failure_prone_subset_is_written_one_based() {
    let text = "task = \"planar-pose\"\nfailure_prone = [3, 2]\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";
    let spec = parse_spec(text, Format::Toml).unwrap();
    assert_eq!(
        RobotFile::from_robot(&spec.robot).failure_prone,
        Some(vec![2, 3])
    );
    round_trip(&spec);
}

/// Limits in degrees: none, or `[lo, lo + width]` inside the legal range.
fn limit() -> impl Strategy<Value = Option<[f64; 2]>> {
    prop_oneof![
        Just(None),
        (-360.0..360.0f64, 0.0..360.0f64).prop_map(|(lo, w)| {
            let hi = (lo + w).min(360.0);
            Some([lo, hi])
        }),
        (-180.0..180.0f64).prop_map(|q| Some([q, q])),
    ]
}

fn joint(planar: bool) -> impl Strategy<Value = (f64, f64, f64, Option<[f64; 2]>)> {
    let (alpha, d) = if planar {
        (0.0..=0.0, 0.0..=0.0)
    } else {
        (-180.0..=180.0, -10.0..=10.0)
    };
    (alpha, 0.01..10.0f64, d, limit())
}

fn robot_file() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(TaskKind::PlanarPosition),
        Just(TaskKind::PlanarPose),
        Just(TaskKind::SpatialPosition),
        Just(TaskKind::SpatialPose)
    ]
    .prop_flat_map(|task| {
        let n = task.dimension() + 1..=task.dimension() + 3;
        (
            Just(task),
            prop::collection::vec(joint(task.is_planar()), n),
        )
    })
    .prop_map(|(task, joints)| {
        let mut text = format!("task = \"{task}\"\n");
        for (alpha, l, d, limits) in joints {
            text.push_str(&format!(
                "[[joint]]\nalpha = {alpha:?}\nl = {l:?}\nd = {d:?}\n"
            ));
            if let Some([lo, hi]) = limits {
                text.push_str(&format!("limits = [{lo:?}, {hi:?}]\n"));
            }
        }
        text
    })
}

proptest! {
    #[test]
    fn any_valid_robot_round_trips(text in robot_file()) {
        let spec = parse_spec(&text, Format::Toml).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        round_trip(&spec);
    }
}
