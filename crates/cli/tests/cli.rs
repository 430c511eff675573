//! The `ftw` binary against the command-line contract of DESIGN.md section 7.

mod common;

use common::{ftw, scratch_dir};
use std::path::{Path, PathBuf};
use std::process::Output;

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name)
        .display()
        .to_string()
}

/// A fresh scratch directory for one test.
fn scratch(test: &str) -> PathBuf {
    scratch_dir("ftw-cli", test)
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

/// Exit status 2 and exactly one stderr line `error: ...` that contains `needle`.
fn assert_one_line_error(o: &Output, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line, got {err:?}");
    assert!(lines[0].starts_with("error: "), "{err}");
    assert!(
        lines[0].contains(needle),
        "{:?} does not name {needle:?}",
        lines[0]
    );
    assert!(o.stdout.is_empty(), "nothing on stdout on error");
}

/// A planar-position 3R robot file with `joint3` appended to the third joint.
fn planar3(top: &str, joint3: &str) -> String {
    format!("task = \"planar-position\"\n{top}\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n{joint3}\n")
}

#[test]
fn evaluate_p3b_json_gives_the_midpoint_value() {
    let o = ftw(&["evaluate", &example("p3b.toml"), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for key in [
        "s_f",
        "s_0max",
        "ratio",
        "units",
        "grid",
        "orientations",
        "cells",
        "seconds",
        "cell_side",
        "task",
        "task_points",
        "ftw_version",
        "estimator",
    ] {
        assert!(v.get(key).is_some(), "missing key {key}");
    }
    // DESIGN.md section 8: the midpoint sum over the exact W_F at grid 0.04.
    let s_f = v["s_f"].as_f64().unwrap();
    assert!((s_f - 10.1788).abs() <= 1e-3 * 10.1788, "s_f = {s_f}");
    let s_0max = v["s_0max"].as_f64().unwrap();
    assert!((v["ratio"].as_f64().unwrap() - s_f / s_0max).abs() < 1e-12);
    assert_eq!(v["units"], "m^2");
    assert_eq!(v["grid"], 0.04);
    assert_eq!(v["cells"], 25);
    assert_eq!(v["task"], "planar-position");
    assert_eq!(v["ftw_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["estimator"]["grid"], 0.04);
}

#[test]
fn evaluate_prints_sizes_units_and_settings() {
    let o = ftw(&[
        "evaluate",
        &example("p4.toml"),
        "--grid",
        "0.05",
        "--orientations",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    for needle in [
        "S_F ",
        "S_0max ",
        "m^2 rad",
        "ratio ",
        "%",
        "grid ",
        "0.05",
        "cell side 0.2 m",
        "20 cells",
        "10 per cell",
        " s on ",
    ] {
        assert!(out.contains(needle), "{needle:?} missing in\n{out}");
    }
}

#[test]
fn threads_flag_gives_the_same_result() {
    let one = ftw(&[
        "evaluate",
        &example("p3eq.toml"),
        "--json",
        "--threads",
        "1",
    ]);
    let two = ftw(&[
        "evaluate",
        &example("p3eq.toml"),
        "--json",
        "--threads",
        "2",
    ]);
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_slice(&one.stdout).unwrap(),
        serde_json::from_slice(&two.stdout).unwrap(),
    );
    assert_eq!(a["threads"], 1);
    assert_eq!(a["s_f"], b["s_f"]);
    assert_one_line_error(
        &ftw(&["evaluate", &example("p3eq.toml"), "--threads", "0"]),
        "--threads",
    );
}

#[test]
fn every_example_loads() {
    for name in [
        "p3b.toml",
        "p3eq.toml",
        "p3a.toml",
        "p4.toml",
        "planar4.toml",
    ] {
        let o = ftw(&["evaluate", &example(name), "--json", "--grid", "0.1"]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
    }
}

#[test]
fn every_real_arm_evaluates_end_to_end() {
    // examples/arms/: published tables as written (standard and modified DH,
    // offsets, a negative length), S-R-S arms among them.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/arms");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 5, "{names:?}");
    for name in names {
        let path = dir.join(&name);
        let o = ftw(&[
            "evaluate",
            path.to_str().unwrap(),
            "--json",
            "--grid",
            "0.25",
            "--orientations",
            "4",
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["task"], "spatial-pose", "{name}");
        let (s_f, s_0max) = (v["s_f"].as_f64().unwrap(), v["s_0max"].as_f64().unwrap());
        assert!(
            s_0max > 0.0 && s_f >= 0.0 && s_f <= s_0max,
            "{name}: {s_f} {s_0max}"
        );
    }
}

#[test]
fn eight_joint_spatial_pose_without_a_spherical_wrist_evaluates() {
    // An 8R spatial-pose arm (DOR 2) whose last three axes do not meet: the
    // general route under an outer sampled joint.
    let o = ftw(&[
        "evaluate",
        &example("arm8-general.toml"),
        "--json",
        "--grid",
        "0.5",
        "--orientations",
        "2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["task"], "spatial-pose");
    assert_eq!(v["joints"], 8);
    let (s_f, s_0max) = (v["s_f"].as_f64().unwrap(), v["s_0max"].as_f64().unwrap());
    assert!(
        s_0max > 0.0 && s_f >= 0.0 && s_f <= s_0max,
        "{s_f} {s_0max}"
    );
}

#[test]
fn spatial_pose_with_nine_joints_is_reported() {
    // A 9R spatial-pose arm (DOR 3): valid input, outside the joint counts the
    // spatial-pose estimator handles (7 and 8).
    let dir = scratch("unsupported");
    let path = dir.join("spatial-pose.toml");
    let joint = "[[joint]]\nalpha = 90.0\nl = 0.3\nd = 0.1\n";
    std::fs::write(
        &path,
        format!("task = \"spatial-pose\"\n{}", joint.repeat(9)),
    )
    .unwrap();
    let o = ftw(&["evaluate", path.to_str().unwrap(), "--orientations", "2"]);
    assert_one_line_error(
        &o,
        "joint: the spatial-pose estimator handles 7 to 8 joints, got 9",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn general_spatial_pose_example_evaluates_end_to_end() {
    // No spherical wrist: the general route (a swept joint, 6R rows).
    let dir = scratch("arm7-general");
    let plot = dir.join("arm7-general.svg");
    let o = ftw(&[
        "evaluate",
        &example("arm7-general.toml"),
        "--json",
        "--grid",
        "0.25",
        "--orientations",
        "4",
        "--cost",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["task"], "spatial-pose");
    let (s_f, s_0max) = (v["s_f"].as_f64().unwrap(), v["s_0max"].as_f64().unwrap());
    assert!(
        s_0max > 0.0 && s_f >= 0.0 && s_f <= s_0max,
        "{s_f} {s_0max}"
    );
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn spatial_pose_example_evaluates_end_to_end() {
    let dir = scratch("arm7");
    let plot = dir.join("arm7.svg");
    let o = ftw(&[
        "evaluate",
        &example("arm7.toml"),
        "--json",
        "--grid",
        "0.2",
        "--orientations",
        "20",
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["task"], "spatial-pose");
    assert_eq!(v["units"], "m^3 rad^3");
    assert_eq!(v["orientations"], 20);
    assert!(v["s_0max"].as_f64().unwrap() > 0.0);
    assert!(v["s_f"].as_f64().unwrap() > 0.0);
    assert!(std::fs::read_to_string(&plot).unwrap().contains("<svg"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_robot_files_give_one_line_naming_the_field() {
    let dir = scratch("bad");
    let cases: [(&str, String, &str); 9] = [
        ("missing-field", "task = \"planar-position\"\n[[joint]]\nl = 1.0\n[[joint]]\nd = 0.0\n[[joint]]\nl = 1.0\n".into(), "joint[2].l"),
        ("missing-task", "[[joint]]\nl = 1.0\n".into(), "task"),
        ("nan", planar3("", "").replacen("l = 1.0", "l = nan", 1), "joint[1].l: must be a finite number in [-10, 10] m, got NaN"),
        ("wide-limit", planar3("", "limits = [-200.0, 200.0]"), "joint[3].limits: hi - lo must be in [0, 360] degrees, got 400"),
        ("few-joints", "task = \"planar-pose\"\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n".into(), "joint: a planar-pose robot needs at least 4 joints"),
        ("unknown-task", planar3("", "").replace("planar-position", "foo"), "task: unknown task kind \"foo\"; allowed: planar-position"),
        ("malformed", "task = \"planar-position\"\n[[joint]\nl = 1.0\n".into(), "malformed.toml:2:"),
        ("unknown-field", planar3("", "lenght = 2.0"), "joint[3].lenght: unknown field; allowed: alpha, l, d, offset, limits"),
        ("failure-prone", planar3("failure_prone = [4]", ""), "failure_prone[1]: joint numbers are 1-based and must be in [1, 3], got 4"),
    ];
    for (name, text, needle) in cases {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        assert_one_line_error(&ftw(&["evaluate", path.to_str().unwrap()]), needle);
        assert_one_line_error(
            &ftw(&["convergence", path.to_str().unwrap(), "--grids", "0.1"]),
            needle,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unreadable_inputs_give_one_line() {
    let dir = scratch("unreadable");
    let missing = dir.join("missing.toml");
    assert_one_line_error(
        &ftw(&["evaluate", missing.to_str().unwrap()]),
        "missing.toml: cannot read the robot file",
    );
    assert_one_line_error(
        &ftw(&["evaluate", dir.to_str().unwrap()]),
        "cannot read the robot file",
    );
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x01]).unwrap();
    assert_one_line_error(&ftw(&["evaluate", binary.to_str().unwrap()]), "binary.toml");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_flags_give_one_line() {
    let p3b = example("p3b.toml");
    assert_one_line_error(
        &ftw(&["evaluate", &p3b, "--grid", "0.9"]),
        "--grid: must be a finite number in [0.0001, 0.5]",
    );
    assert_one_line_error(&ftw(&["evaluate", &p3b, "--grid", "abc"]), "--grid");
    assert_one_line_error(
        &ftw(&["evaluate", &p3b, "--orientations", "0"]),
        "--orientations",
    );
    assert_one_line_error(&ftw(&["evaluate"]), "ROBOT");
    assert_one_line_error(&ftw(&["evaluate", &p3b, "--bogus"]), "--bogus");
    assert_one_line_error(
        &ftw(&["convergence", &p3b, "--grids", "0.04,0"]),
        "--grids: must be a finite number in [0.0001, 0.5] (cell side as a fraction of the reach), got 0",
    );
    assert_one_line_error(
        &ftw(&["convergence", &p3b, "--reference", "nan"]),
        "--reference",
    );
}

/// Issue 38: `ftw evaluate examples/t1.toml --grid 0.0001` (2 x 10^8 task
/// points, about 32 GB) was accepted, printed nothing and grew past 4 GB in
/// 6 s. It is refused before anything is allocated, within a second, with
/// the estimated points, memory and time and the flag that raises the bound.
#[test]
fn a_grid_too_fine_for_memory_is_refused_at_once_with_its_cost_and_the_flag() {
    let t1 = example("t1.toml");
    let start = std::time::Instant::now();
    let o = ftw(&["evaluate", &t1, "--grid", "0.0001", "--threads", "2"]);
    let elapsed = start.elapsed();
    assert_one_line_error(
        &o,
        "t1.toml: --grid: grid 0.0001 gives a spatial-position arm 200000000 task points, \
         about 32 GB of memory and 2.2 h of CPU (67 min on 2 threads); at most 4000000 task \
         points are allowed (a coarser grid, or --max-points N to allow more)",
    );
    assert!(elapsed < std::time::Duration::from_secs(1), "{elapsed:?}");
    // `ftw convergence` checks every grid before it runs the first.
    let start = std::time::Instant::now();
    assert_one_line_error(
        &ftw(&["convergence", &t1, "--grids", "0.04,0.0001"]),
        "--grids: grid 0.0001 gives a spatial-position arm 200000000 task points",
    );
    assert!(start.elapsed() < std::time::Duration::from_secs(1));
}

/// `--max-points` is the bound, either way: below a job's task points it
/// refuses it, at them the job runs (T1 at grid 0.08: 13 x 26 = 338 cells).
#[test]
fn max_points_bounds_an_evaluation_and_an_allowed_one_runs() {
    let t1 = example("t1.toml");
    assert_one_line_error(
        &ftw(&["evaluate", &t1, "--grid", "0.08", "--max-points", "337"]),
        "at most 337 task points are allowed",
    );
    let o = ftw(&[
        "evaluate",
        &t1,
        "--grid",
        "0.08",
        "--max-points",
        "338",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["task_points"], 338);
    assert_one_line_error(
        &ftw(&["evaluate", &t1, "--max-points", "0"]),
        "--max-points",
    );
}

/// Issue 38: a job file given to `evaluate` said `seed: unknown field`, a
/// robot file given to `design` `seed: required field is missing`, a URDF
/// `malformed TOML`. Each says what it is and which command takes it.
#[test]
fn a_file_of_the_wrong_kind_names_its_kind_and_the_command_that_takes_it() {
    let job = example("jobs/case1-planar3.toml");
    assert_one_line_error(
        &ftw(&["evaluate", &job]),
        &format!("{job}: this is a job file (it has a `seed`), not a robot file: `ftw design`"),
    );
    let dir = scratch("wrong-kind");
    let out = dir.join("out").display().to_string();
    let t1 = example("t1.toml");
    assert_one_line_error(
        &ftw(&["design", &t1, "--out", &out]),
        &format!("{t1}: this is a robot file (fixed values and no `seed`), not a job file: `ftw evaluate`"),
    );
    let urdf = dir.join("arm.urdf");
    std::fs::write(
        &urdf,
        "<?xml version=\"1.0\"?>\n<robot name=\"arm\">\n  <link name=\"base_link\"/>\n</robot>\n",
    )
    .unwrap();
    let urdf = urdf.display().to_string();
    // `evaluate` reads a URDF and asks for its task; `design` and
    // `convergence` point to the commands that take one.
    assert_one_line_error(
        &ftw(&["evaluate", &urdf]),
        &format!("{urdf}: a URDF names no task: add --task KIND"),
    );
    for args in [
        &["design", &urdf, "--out", &out][..],
        &["convergence", &urdf][..],
    ] {
        assert_one_line_error(
            &ftw(args),
            &format!(
                "{urdf}: this is a URDF robot description (XML), not a{}: `ftw evaluate ARM.urdf --task KIND`",
                if args[0] == "design" { " job file" } else { " robot file" }
            ),
        );
    }
    assert!(!dir.join("out").exists(), "nothing written");
}

#[test]
fn json_robot_files_are_accepted() {
    let dir = scratch("json");
    let path = dir.join("robot.json");
    std::fs::write(
        &path,
        r#"{"task": "planar-position", "joint": [{"l": 0.5}, {"l": 1.25, "limits": [-53.1301, 126.8699]}, {"l": 1.25, "limits": [106.2602, 106.2602]}]}"#,
    )
    .unwrap();
    let o = ftw(&["evaluate", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["s_f"].as_f64().unwrap() - 10.1788).abs() < 1e-2);
    std::fs::write(&path, "{\"task\": }").unwrap();
    assert_one_line_error(
        &ftw(&["evaluate", path.to_str().unwrap()]),
        "robot.json:1:10: malformed JSON",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plot_writes_an_svg() {
    let dir = scratch("plot");
    for (robot, file) in [("p3b.toml", "p3b.svg"), ("p4.toml", "p4.svg")] {
        let svg = dir.join(file);
        let o = ftw(&["evaluate", &example(robot), "--plot", svg.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.len() > 1000 && text.contains("<svg"), "{robot}");
        assert!(
            text.contains("Failure-tolerant workspace") && text.contains("<polygon"),
            "{robot}"
        );
    }
    let o = ftw(&[
        "evaluate",
        &example("p3b.toml"),
        "--plot",
        dir.join("no/such/dir.svg").to_str().unwrap(),
    ]);
    assert_one_line_error(&o, "--plot:");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Checks that `text` is well-formed XML (every element closed in order,
/// attribute values quoted, no stray `<` or `&` in text) and returns the
/// names of its elements in document order.
fn xml_elements(text: &str) -> Vec<String> {
    let mut open: Vec<String> = Vec::new();
    let mut names = Vec::new();
    let mut rest = text.trim_start();
    if let Some(after) = rest.strip_prefix("<?xml") {
        rest = &after[after.find("?>").expect("unterminated XML declaration") + 2..];
    }
    let check_text = |t: &str| {
        for (k, _) in t.match_indices('&') {
            let entity = &t[k..t[k..].find(';').map_or(t.len(), |e| k + e + 1)];
            assert!(
                ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"].contains(&entity)
                    || entity.starts_with("&#"),
                "stray & in {t:?}"
            );
        }
    };
    while let Some(start) = rest.find('<') {
        let outside = &rest[..start];
        if open.is_empty() {
            assert!(
                outside.trim().is_empty(),
                "text outside the root: {outside:?}"
            );
        }
        check_text(outside);
        rest = &rest[start..];
        if let Some(after) = rest.strip_prefix("<!--") {
            rest = &after[after.find("-->").expect("unterminated comment") + 3..];
            continue;
        }
        // The tag ends at the first '>' outside quotes.
        let mut quote = None;
        let end = rest
            .char_indices()
            .find(|&(_, c)| match quote {
                Some(q) if c == q => {
                    quote = None;
                    false
                }
                Some(_) => false,
                None if c == '"' || c == '\'' => {
                    quote = Some(c);
                    false
                }
                None => c == '>',
            })
            .map(|(k, _)| k)
            .expect("unterminated tag");
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        assert!(!tag.contains('<'), "'<' inside a tag: {tag:?}");
        if let Some(name) = tag.strip_prefix('/') {
            let name = name.trim();
            assert_eq!(open.pop().as_deref(), Some(name), "mismatched </{name}>");
            if open.is_empty() {
                break;
            }
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '/')
            .collect();
        assert!(!name.is_empty(), "tag without a name: {tag:?}");
        names.push(name.clone());
        if !tag.ends_with('/') {
            open.push(name);
        }
    }
    assert!(open.is_empty(), "unclosed elements: {open:?}");
    assert!(rest.trim().is_empty(), "content after the root: {rest:?}");
    names
}

#[test]
fn xml_check_accepts_good_and_rejects_broken_documents() {
    let good =
        "<?xml version=\"1.0\"?>\n<svg a=\"x>y\"><g><rect/><text>a &amp; b</text></g></svg>\n";
    assert_eq!(xml_elements(good), ["svg", "g", "rect", "text"]);
    for bad in [
        "<svg><g></svg>",
        "<svg><rect></svg>",
        "<svg></svg><svg></svg>",
        "<svg><text>a & b</text></svg>",
        "<svg a=\"1></svg>",
    ] {
        let caught = std::panic::catch_unwind(|| xml_elements(bad));
        assert!(caught.is_err(), "{bad:?} accepted");
    }
}

#[test]
fn plot_of_a_spatial_robot_shows_both_half_plane_panels() {
    let dir = scratch("plot-spatial");
    let svg = dir.join("t1.svg");
    let o = ftw(&[
        "evaluate",
        &example("t1.toml"),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stderr.is_empty(), "{}", stderr(&o));
    assert!(stdout(&o).contains("plot "), "{}", stdout(&o));
    let text = std::fs::read_to_string(&svg).expect("the plot is written");
    let elements = xml_elements(&text);
    assert_eq!(elements.first().map(String::as_str), Some("svg"));
    assert!(elements.iter().any(|e| e == "rect"), "no cells drawn");
    assert!(elements.iter().any(|e| e == "text"), "no text");
    let root = &text[text.find("<svg").unwrap()..];
    let root = &root[..root.find('>').unwrap()];
    for attribute in [
        "xmlns=\"http://www.w3.org/2000/svg\"",
        "viewBox=",
        "width=",
        "height=",
    ] {
        assert!(root.contains(attribute), "{attribute} missing in {root}");
    }
    for needle in [
        "Failure-tolerant workspace W_F",
        "Unrestricted workspace W_0",
        "T1: S_F = ",
        "S_0max = ",
        "ratio ",
        "r (m)",
        "z (m)",
        "joint-1 axis",
        "reach R = ",
        "share of the full turn",
        "cells: 25 in r x 50 in z",
    ] {
        assert!(text.contains(needle), "{needle:?} missing in the SVG");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn convergence_prints_a_markdown_table() {
    let o = ftw(&[
        "convergence",
        &example("p3b.toml"),
        "--grids",
        "0.04,0.01",
        "--reference",
        "9.42478",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let table: Vec<&str> = out.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(table.len(), 4, "{out}");
    for column in [
        "grid",
        "cell side (m)",
        "cells",
        "S_F (m^2)",
        "S_0max (m^2)",
        "ratio",
        "error vs 9.42478",
        "seconds",
    ] {
        assert!(
            table[0].contains(column),
            "{column} missing in {}",
            table[0]
        );
    }
    assert!(table[1].chars().all(|c| "|-: ".contains(c)));
    // Midpoint sums 10.1788 at 0.04 and 9.6133 at 0.01 (DESIGN.md section 8):
    // +8% and +2% off the exact 3 pi.
    let cells = |row: &str| {
        row.split('|')
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .map(String::from)
            .collect::<Vec<_>>()
    };
    for (row, expected, error) in [(table[2], 10.1788, "+8.00%"), (table[3], 9.6133, "+2.00%")] {
        let c = cells(row);
        let s_f: f64 = c[3].parse().unwrap();
        assert!((s_f - expected).abs() <= 1e-3 * expected, "{row}");
        assert_eq!(c[6], error, "{row}");
    }
    let widths: Vec<usize> = table.iter().map(|l| l.len()).collect();
    assert!(
        widths.windows(2).all(|w| w[0] == w[1]),
        "columns are padded: {out}"
    );
}

#[test]
fn an_orientation_seed_on_the_command_line_is_the_one_used_and_shown() {
    // A design is checked on orientations its search never saw
    // (docs/designer.md) without editing its best.toml.
    let args = ["--grid", "0.25", "--orientations", "4"];
    let json = |seed: &str| {
        let o = ftw(&[
            &["evaluate", &example("arm7.toml"), "--json"][..],
            &args,
            &["--orientation-seed", seed],
        ]
        .concat());
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (a, b) = (json("0"), json("5"));
    assert_eq!(a["estimator"]["orientation_seed"], 0);
    assert_eq!(b["estimator"]["orientation_seed"], 5);
    // Spatial pose samples are drawn anew for each seed.
    assert_ne!(a["s_f"], b["s_f"], "the seed moves the samples");
    let o = ftw(&[
        &["evaluate", &example("arm7.toml")][..],
        &args,
        &["--orientation-seed", "5"],
    ]
    .concat());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("4 per cell (seed 5, "), "{text}");
    let o = ftw(&["evaluate", &example("arm7.toml"), "--orientation-seed", "x"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--orientation-seed"), "{}", stderr(&o));
}

/// Issue 38: `ftw worker --help` named FTW_TOKEN where the worker reads
/// FTW_WORKER_TOKEN, and `ftw coordinator --help` named none of its token
/// and TLS variables.
#[test]
fn farm_help_names_the_environment_each_command_reads() {
    let help = |command: &str| {
        let o = ftw(&[command, "--help"]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let worker = help("worker");
    assert!(
        worker.contains("FTW_WORKER_TOKEN  the worker token"),
        "{worker}"
    );
    assert!(worker.contains("FTW_TLS_CA") && worker.contains("FTW_COORDINATOR"));
    // FTW_TOKEN appears only to say that it is not the worker's.
    assert_eq!(worker.matches("FTW_TOKEN").count(), 1, "{worker}");
    assert!(worker.contains("(not FTW_TOKEN, which"), "{worker}");
    let coordinator = help("coordinator");
    for var in [
        "FTW_TOKEN",
        "FTW_WORKER_TOKEN",
        "FTW_TLS_CERT",
        "FTW_TLS_KEY",
    ] {
        assert!(coordinator.contains(var), "{var}: {coordinator}");
    }
    for client in ["submit", "watch", "result", "cancel", "jobs", "health"] {
        let text = help(client);
        assert!(
            text.contains("FTW_TOKEN ") && text.contains("FTW_TLS_CA"),
            "{client}: {text}"
        );
        assert!(!text.contains("FTW_WORKER_TOKEN"), "{client}: {text}");
    }
}

/// Issue 38: the help of `evaluate` defines what it prints (W_F, S_F,
/// S_0max, DOR, the units, the grid) and says what it costs and writes.
#[test]
fn evaluate_help_defines_the_numbers_it_prints() {
    let o = ftw(&["evaluate", "--help"]);
    assert!(o.status.success());
    let help = stdout(&o);
    for term in [
        "W_F     the failure-tolerant workspace",
        "S_F     the size of W_F",
        "S_0max: the size of all the arm reaches",
        "ratio = S_F / S_0max",
        "DOR     degree of redundancy",
        "m^2 (planar-position), m^2 rad (planar-pose), m^3 (spatial-position),",
        "m^3 rad^3 (spatial-pose)",
        "--max-points N",
        "Files: writes none, except the SVG of --plot FILE.svg",
    ] {
        assert!(help.contains(term), "{term:?} not in\n{help}");
    }
    // `-h` shows it too.
    assert!(stdout(&ftw(&["evaluate", "-h"])).contains("S_F     the size of W_F"));
}

/// Issue 38: an evaluation printed nothing until it ended. One that runs
/// over two seconds shows its progress on stderr (plain lines off a
/// terminal: `task points N/M: P% | S s, ETA E s (about)`); a short one
/// prints only its result.
#[test]
fn a_long_evaluation_shows_its_progress_and_a_short_one_does_not() {
    let o = ftw(&["evaluate", &example("p3b.toml"), "--json"]);
    assert!(o.status.success());
    assert_eq!(stderr(&o), "", "a short evaluation is quiet");
    // T1 at grid 0.004: 125,000 task points, about 5 s on two threads of
    // the debug build on the 2-core CI machine.
    let o = ftw(&[
        "evaluate",
        &example("t1.toml"),
        "--grid",
        "0.004",
        "--threads",
        "1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let seconds = v["seconds"].as_f64().unwrap();
    let err = stderr(&o);
    let lines: Vec<&str> = err.lines().collect();
    if seconds > 2.5 {
        assert!(!lines.is_empty(), "{seconds} s without a progress line");
        for line in &lines {
            let rest = line
                .strip_prefix("task points ")
                .and_then(|l| l.split_once("/125000: "))
                .unwrap_or_else(|| panic!("{line:?}"));
            let done: u64 = rest.0.parse().unwrap();
            assert!(done <= 125_000, "{line}");
            assert!(
                rest.1.contains("% | ") && rest.1.ends_with(" s (about)"),
                "{line}"
            );
        }
    } else if seconds < 1.9 {
        // Only a machine far faster than CI's gets here.
        assert!(lines.is_empty(), "{seconds} s: {err}");
    }
}
