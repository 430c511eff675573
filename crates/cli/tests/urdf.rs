//! `ftw urdf` and `ftw evaluate ARM.urdf --task KIND` (issue 38): an
//! example exported and evaluated gives the robot file's numbers to the bit;
//! a URDF without --task, --task for a robot file and a joint FTW cannot
//! model each give one line that says what to do.

mod common;

use common::{ftw, scratch_dir};
use std::path::Path;
use std::process::Output;

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
        .display()
        .to_string()
}

fn stdout(o: &Output) -> String {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// Exit status 2 and one stderr line `error: ...` containing `needle`.
fn one_line_error(o: &Output, needle: &str) {
    let err = String::from_utf8(o.stderr.clone()).unwrap();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: ") && err.contains(needle), "{err}");
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_str(&stdout(o)).unwrap()
}

#[test]
fn an_exported_example_evaluates_to_the_same_bits() {
    let dir = scratch_dir("ftw-urdf", "same-bits");
    for (name, task, flags) in [
        ("p3b.toml", "planar-position", &["--grid", "0.05"][..]),
        ("t1.toml", "spatial-position", &["--grid", "0.1"][..]),
        (
            "arms/kuka-iiwa7-r800.toml",
            "spatial-pose",
            &["--grid", "0.2", "--orientations", "8"][..],
        ),
        // Angle offsets: the URDF keeps the file's joint angles.
        (
            "arms/kinova-gen3-7dof.toml",
            "spatial-pose",
            &["--grid", "0.2", "--orientations", "8"][..],
        ),
    ] {
        let out = dir.join(name.replace('/', "-").replace(".toml", ".urdf"));
        let o = ftw(&["urdf", &example(name), "-o", out.to_str().unwrap()]);
        assert!(stdout(&o).is_empty());
        let mut args = vec!["evaluate", out.to_str().unwrap(), "--task", task, "--json"];
        args.extend_from_slice(flags);
        let got = json(&ftw(&args));
        let file = example(name);
        let mut args = vec!["evaluate", &file, "--json"];
        args.extend_from_slice(flags);
        let want = json(&ftw(&args));
        for key in ["s_f", "s_0max", "ratio", "cells"] {
            assert_eq!(got[key], want[key], "{name}: {key}");
        }
        assert!(want["s_0max"].as_f64().unwrap() > 0.0);
    }
    // Standard output without -o.
    let text = stdout(&ftw(&["urdf", &example("t1.toml")]));
    assert!(
        text.starts_with("<?xml") && text.contains("<robot name=\"T1\""),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_urdf_needs_a_task_and_a_robot_file_takes_none() {
    let dir = scratch_dir("ftw-urdf", "task");
    let out = dir.join("t1.urdf");
    stdout(&ftw(&[
        "urdf",
        &example("t1.toml"),
        "-o",
        out.to_str().unwrap(),
    ]));
    let urdf = out.to_str().unwrap();
    one_line_error(
        &ftw(&["evaluate", urdf]),
        "a URDF names no task: add --task KIND, KIND one of planar-position, planar-pose, spatial-position or spatial-pose",
    );
    one_line_error(
        &ftw(&["evaluate", urdf, "--task", "spatial"]),
        "--task: must be planar-position",
    );
    one_line_error(
        &ftw(&["evaluate", &example("t1.toml"), "--task", "spatial-pose"]),
        "--task: only for a URDF",
    );
    // Sniffed without the extension.
    let xml = dir.join("arm.xml");
    std::fs::copy(&out, &xml).unwrap();
    one_line_error(
        &ftw(&["evaluate", xml.to_str().unwrap()]),
        "a URDF names no task",
    );
    // A URDF where a job file is wanted points to the URDF commands.
    one_line_error(
        &ftw(&["design", urdf, "--out", dir.join("run").to_str().unwrap()]),
        "`ftw evaluate ARM.urdf --task KIND` reads a URDF serial chain, `ftw urdf ROBOT.toml` writes one",
    );
    // A joint FTW cannot model is named.
    let slider = std::fs::read_to_string(&out).unwrap().replacen(
        "type=\"revolute\"",
        "type=\"prismatic\"",
        1,
    );
    std::fs::write(&out, slider).unwrap();
    one_line_error(
        &ftw(&["evaluate", urdf, "--task", "spatial-position"]),
        "t1.urdf: joint \"joint1\": is a \"prismatic\" joint",
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
