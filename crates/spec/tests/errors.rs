//! Every class of bad robot file gives one line that names the field and what
//! is allowed.

use ftw_spec::{load, parse_spec, Format, SpecError};
use std::path::Path;

/// A valid planar-position robot with three joints; `extra` lines are appended
/// to the third joint's table, `top` lines go before the first.
fn planar(top: &str, extra: &str) -> String {
    format!("task = \"planar-position\"\n{top}\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n{extra}\n")
}

fn error(text: &str) -> SpecError {
    parse_spec(text, Format::Toml).expect_err("the file is invalid")
}

/// The message, checked to be one line.
fn message(text: &str) -> String {
    let m = error(text).to_string();
    assert!(!m.contains('\n'), "multi-line message: {m:?}");
    m
}

#[test]
fn valid_file_parses() {
    let spec = parse_spec(&planar("", ""), Format::Toml).unwrap();
    assert_eq!(spec.robot.dof(), 3);
    assert_eq!(spec.robot.failure_prone(), &[0, 1, 2]);
    assert_eq!(spec.settings.grid, 0.04);
}

#[test]
fn missing_required_field_names_it() {
    let text = "task = \"planar-position\"\n[[joint]]\nl = 1.0\n[[joint]]\nalpha = 0.0\n[[joint]]\nl = 1.0\n";
    let e = error(text);
    assert_eq!(e.field_path(), Some("joint[2].l"));
    assert_eq!(
        e.to_string(),
        "line 4: joint[2].l: required field is missing (the link length in metres)"
    );
    assert!(message("[[joint]]\nl = 1.0\n")
        .starts_with("line 1: task: required field is missing (one of planar-position"));
    assert!(message("task = \"planar-position\"\n").contains("joint: required field is missing"));
}

#[test]
fn unknown_field_is_rejected_with_the_allowed_names() {
    assert_eq!(
        message(&planar("", "lenght = 2.0")),
        "line 9: joint[3].lenght: unknown field; allowed: alpha, l, d, offset, limits"
    );
    assert!(message(&planar("colour = \"red\"", "")).contains(
        "colour: unknown field; allowed: name, description, task, convention, failure_prone, joint, estimator"
    ));
    assert!(message(&planar("", "[estimator]\ngird = 0.1"))
        .contains("estimator.gird: unknown field; allowed: grid, orientations, orientation_seed"));
}

#[test]
fn wrong_type_names_the_field() {
    assert!(message(&planar("", "limits = [0.0, \"x\"]"))
        .ends_with("joint[3].limits[2]: invalid type: string \"x\", expected a number"));
    assert!(message(&planar("", "limits = [0.0]"))
        .ends_with("joint[3].limits: invalid length 1, expected an array of length 2"));
    assert_eq!(
        message("task = \"planar-position\"\njoint = [{ l = 1.0 }, [0.0, 1.0]]\n"),
        "joint[2]: must be a table of named fields (a [[joint]] table), got array"
    );
    assert_eq!(
        message(&planar("estimator = [0.04]", "")),
        "estimator: must be a table of named fields (an [estimator] table), got array"
    );
    let json = |text: &str| parse_spec(text, Format::Json).unwrap_err().to_string();
    assert_eq!(
        json("[1, 2]"),
        "(top level): a robot file is a JSON object, got an array"
    );
    assert_eq!(
        json(r#"{"task": "planar-position", "joint": [[0, 1]]}"#),
        "joint[1]: must be a table of named fields (a [[joint]] table), got an array"
    );
    assert_eq!(
        json(r#"{"task": 5, "joint": []}"#),
        "line 1: task: invalid type: integer `5`, expected a string"
    );
    assert!(message(&planar("failure_prone = [1, -2]", "")).ends_with(
        "failure_prone[2]: invalid value: integer `-2`, expected a non-negative integer"
    ));
}

#[test]
fn not_finite_numbers_are_rejected() {
    let text =
        "task = \"planar-position\"\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = nan\n";
    assert_eq!(
        message(text),
        "joint[3].l: must be a finite number in [-10, 10] m, got NaN"
    );
    let text = "task = \"spatial-position\"\n[[joint]]\nl = 1.0\nd = inf\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";
    assert_eq!(
        message(text),
        "joint[1].d: must be a finite number in [-10, 10] m, got inf"
    );
    assert!(message(&planar("", "limits = [-inf, 0.0]"))
        .starts_with("joint[3].limits: lo and hi must be finite numbers in [-360, 360] degrees"));
}

#[test]
fn out_of_range_numbers_are_rejected() {
    let text =
        "task = \"planar-position\"\n[[joint]]\nl = -11.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";
    assert_eq!(
        message(text),
        "joint[1].l: must be a finite number in [-10, 10] m, got -11"
    );
    let text = "task = \"spatial-position\"\n[[joint]]\nl = 1.0\nalpha = 200.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";
    assert_eq!(
        message(text),
        "joint[1].alpha: must be a finite number in [-180, 180] degrees, got 200"
    );
}

#[test]
fn limit_wider_than_the_circle_is_rejected() {
    assert_eq!(
        message(&planar("", "limits = [-200.0, 200.0]")),
        "joint[3].limits: hi - lo must be in [0, 360] degrees, got 400 (limits [-200, 200]; the arc runs counter-clockwise from lo to hi)"
    );
}

#[test]
fn reversed_limit_is_rejected() {
    assert!(message(&planar("", "limits = [10.0, -10.0]"))
        .starts_with("joint[3].limits: hi - lo must be in [0, 360] degrees, got -20"));
}

#[test]
fn limit_end_outside_the_physical_range_is_rejected() {
    assert_eq!(
        message(&planar("", "limits = [-400.0, -300.0]")),
        "joint[3].limits: lo and hi must be finite numbers in [-360, 360] degrees, got [-400, -300]"
    );
}

#[test]
fn zero_width_and_full_width_limits_are_legal() {
    let spec = parse_spec(&planar("", "limits = [106.2602, 106.2602]"), Format::Toml).unwrap();
    assert_eq!(spec.robot.limits()[2].width(), 0.0);
    let spec = parse_spec(&planar("", "limits = [-180.0, 180.0]"), Format::Toml).unwrap();
    assert!(spec.robot.limits()[2].is_full());
}

#[test]
fn too_few_joints_for_the_task_is_rejected() {
    let text =
        "task = \"planar-pose\"\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";
    assert_eq!(
        message(text),
        "joint: a planar-pose robot needs at least 4 joints (task dimension 3 plus at least one degree of redundancy), got 3"
    );
}

#[test]
fn unknown_task_kind_lists_the_allowed_ones() {
    let text = planar("", "").replace("planar-position", "foo");
    assert_eq!(
        message(&text),
        "task: unknown task kind \"foo\"; allowed: planar-position, planar-pose, spatial-position, spatial-pose"
    );
}

#[test]
fn planar_task_with_twist_or_offset_is_rejected() {
    assert_eq!(
        message(&planar("", "alpha = 5.0")),
        "joint[3].alpha: a planar-position robot must have alpha = 0 (omit alpha and d), got 5"
    );
    assert_eq!(
        message(&planar("", "d = 0.1")),
        "joint[3].d: a planar-position robot must have d = 0 (omit alpha and d), got 0.1"
    );
}

#[test]
fn failure_prone_must_name_distinct_joints() {
    assert_eq!(
        message(&planar("failure_prone = [1, 4]", "")),
        "failure_prone[2]: joint numbers are 1-based and must be in [1, 3], got 4"
    );
    assert_eq!(
        message(&planar("failure_prone = [0]", "")),
        "failure_prone[1]: joint numbers are 1-based and must be in [1, 3], got 0"
    );
    assert_eq!(
        message(&planar("failure_prone = [2, 2]", "")),
        "failure_prone[2]: joint 2 is listed twice"
    );
    let spec = parse_spec(&planar("failure_prone = [3, 2]", ""), Format::Toml).unwrap();
    assert_eq!(spec.robot.failure_prone(), &[1, 2]);
}

#[test]
fn zero_reach_is_rejected() {
    let text =
        "task = \"planar-position\"\n[[joint]]\nl = 0.0\n[[joint]]\nl = 0.0\n[[joint]]\nl = 0.0\n";
    assert!(
        message(text).starts_with("joint: the reach sum_i sqrt(l_i^2 + d_i^2) must be positive")
    );
}

#[test]
fn estimator_settings_are_range_checked() {
    assert!(message(&planar("", "[estimator]\ngrid = 0.7"))
        .starts_with("estimator.grid: must be a finite number in [0.0001, 0.5]"));
    assert!(message(&planar("", "[estimator]\norientations = 0"))
        .starts_with("estimator.orientations: must be an integer in [1, 100000]"));
    let spec = parse_spec(
        &planar("", "[estimator]\ngrid = 0.01\norientation_seed = 7"),
        Format::Toml,
    )
    .unwrap();
    assert_eq!(
        (spec.settings.grid, spec.settings.orientation_seed),
        (0.01, 7)
    );
}

#[test]
fn malformed_toml_gives_file_line_and_reason() {
    let e = error("task = \"planar-position\"\n[[joint]\nl = 1.0\n");
    assert!(matches!(e, SpecError::Syntax { line: 2, .. }), "{e:?}");
    assert_eq!(
        e.to_string(),
        "<input>:2:8: malformed TOML: invalid table header; expected `.`, `]]`"
    );
    assert!(message("task = \"a\"\ntask = \"b\"\n").contains("duplicate key `task`"));
}

#[test]
fn json_gives_the_same_fields_and_errors() {
    let ok = r#"{"task": "planar-position", "joint": [{"l": 1}, {"l": 1, "limits": [-90, 90]}, {"l": 1}]}"#;
    let spec = parse_spec(ok, Format::Json).unwrap();
    assert!((spec.robot.limits()[1].width() - std::f64::consts::PI).abs() < 1e-15);
    let e = parse_spec(
        "{\"task\": \"planar-position\",\n \"joint\": [}",
        Format::Json,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "<input>:2:12: malformed JSON: expected value"
    );
    let e = parse_spec(
        r#"{"task": "planar-position", "joint": [{"l": 1}, {"l": 1, "x": 2}]}"#,
        Format::Json,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "line 1: joint[2].x: unknown field; allowed: alpha, l, d, offset, limits"
    );
}

#[test]
fn load_prefixes_the_file_and_reports_unreadable_files() {
    let dir = std::env::temp_dir().join(format!("ftw-spec-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, planar("", "limits = [-200.0, 200.0]")).unwrap();
    let m = load(&bad).unwrap_err().to_string();
    assert!(
        m.starts_with(&format!("{}: joint[3].limits: hi - lo", bad.display())),
        "{m}"
    );

    let json = dir.join("robot"); // no extension: JSON by content
    std::fs::write(
        &json,
        r#"{"task": "planar-position", "joint": [{"l": 1}, {"l": 1}, {"l": 1}]}"#,
    )
    .unwrap();
    assert_eq!(load(&json).unwrap().robot.dof(), 3);

    let missing = dir.join("missing.toml");
    let e = load(&missing).unwrap_err();
    assert!(matches!(e, SpecError::Read { .. }));
    assert!(e.to_string().starts_with(&format!(
        "{}: cannot read the robot file: ",
        missing.display()
    )));
    assert!(matches!(load(&dir).unwrap_err(), SpecError::Read { .. }));
    assert!(matches!(
        load(Path::new("")).unwrap_err(),
        SpecError::Read { .. }
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A job file is read by the robot file's reader (issue 36): its syntax
/// errors carry the column (they always said column 1), and a JSON job's
/// tables are checked as a TOML job's are (JSON skipped the check).
#[test]
fn a_job_file_is_read_and_reported_as_a_robot_file_is() {
    let job = |text: &str, format| ftw_spec::parse_job(text, format).unwrap_err().to_string();
    assert_eq!(
        job(
            "task = \"planar-position\"\nseed = 1\n[[joint]\nl = 1.0\n",
            Format::Toml
        ),
        "<input>:3:8: malformed TOML: invalid table header; expected `.`, `]]`"
    );
    assert_eq!(
        job(
            r#"{"task": "planar-position", "seed": 1, "joint": [[1, 2]]}"#,
            Format::Json
        ),
        "joint[1]: must be a table of named fields (a [[joint]] table), got an array"
    );
    assert_eq!(
        job(
            r#"{"task": "planar-position", "seed": 1, "joints": 3, "ga": [40]}"#,
            Format::Json
        ),
        "ga: must be a table of named fields (a [ga] table), got an array"
    );
    assert_eq!(
        job(
            "task = \"planar-position\"\nseed = 1\njoints = 3\nga = [40]\n",
            Format::Toml
        ),
        "ga: must be a table of named fields (a [ga] table), got array"
    );
    assert_eq!(
        job("[1, 2]", Format::Json),
        "(top level): a job file is a JSON object, got an array"
    );
    assert!(job("joints = 3\nseed = 1\n", Format::Toml).contains(
        "task: required field is missing (one of planar-position, planar-pose, spatial-position, spatial-pose)"
    ));
}

/// Issue 38: a file of the wrong kind got an error about a field of the
/// right kind (`seed: unknown field` for a job file given to `ftw evaluate`,
/// `seed: required field is missing` for a robot file given to `ftw design`,
/// `malformed TOML` for a URDF). Each now says what it is and which commands
/// take it, on one line naming the file.
#[test]
fn a_file_of_the_wrong_kind_says_what_it_is_and_which_command_takes_it() {
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let job = examples.join("jobs/case1-planar3.toml");
    let e = load(&job).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: this is a job file (it has a `seed`), not a robot file: `ftw design`, \
             `ftw submit` and `ftw seed-study` take a job file, `ftw evaluate` and \
             `ftw convergence` take a robot file",
            job.display()
        )
    );
    let robot = examples.join("t1.toml");
    let e = ftw_spec::load_job(&robot).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}: this is a robot file (fixed values and no `seed`), not a job file: \
             `ftw evaluate` and `ftw convergence` take a robot file, `ftw design`, \
             `ftw submit` and `ftw seed-study` take a job file",
            robot.display()
        )
    );
    // JSON alike.
    let json = r#"{"task": "planar-position", "joint": [{"l": 1}, {"l": 1}, {"l": 1}]}"#;
    let e = ftw_spec::parse_job(json, Format::Json)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("<input>: this is a robot file"), "{e}");

    let dir = std::env::temp_dir().join(format!("ftw-spec-kind-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("arm.urdf");
    let spec = ftw_spec::load(&robot).unwrap();
    std::fs::write(&urdf, ftw_spec::to_urdf(&spec.robot, "t1")).unwrap();
    let xml = dir.join("page.xml");
    std::fs::write(&xml, "<?xml version=\"1.0\"?>\n<page/>\n").unwrap();
    for (path, what) in [
        (
            &urdf,
            "a URDF robot description (XML), not {wanted}: `ftw evaluate ARM.urdf --task KIND` \
             reads a URDF serial chain, `ftw urdf ROBOT.toml` writes one; \
             `ftw evaluate` and `ftw convergence` take a robot file",
        ),
        (
            &xml,
            "an XML document, not {wanted}: FTW reads robot and job files in TOML or JSON \
             (and URDF with `ftw evaluate ARM.urdf --task KIND`); \
             `ftw evaluate` and `ftw convergence` take a robot file",
        ),
    ] {
        for (e, wanted) in [
            (load(path).unwrap_err(), "a robot file"),
            (ftw_spec::load_job(path).unwrap_err(), "a job file"),
        ] {
            let e = e.to_string();
            let what = what.replace("{wanted}", wanted);
            assert!(
                e.starts_with(&format!("{}: this is {what}", path.display())),
                "{e}"
            );
            assert!(!e.contains('\n'), "{e}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The kind is told only from a file that reads as the other kind: a job
/// file without its `seed` but with ranges is not a robot file, and keeps
/// its own error; a robot file with a typo keeps its own error too.
#[test]
fn a_file_with_an_error_of_its_own_keeps_that_error() {
    let job = "task = \"planar-position\"\n[[joint]]\nl = [0.2, 1.0]\n[[joint]]\nl = 1.0\n";
    let e = ftw_spec::parse_job(job, Format::Toml)
        .unwrap_err()
        .to_string();
    assert!(e.contains("seed: required field is missing"), "{e}");
    assert!(message(&planar("", "lenght = 2.0")).contains("joint[3].lenght: unknown field"));
}
