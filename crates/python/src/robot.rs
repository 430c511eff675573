//! `ftw.Robot`: a robot file (or a dict of its fields, or a DH table) loaded
//! and validated by `ftw-spec`, exactly as `ftw evaluate` loads it.

use crate::errors::{from_dict_spec, from_spec, spec_error};
use ftw_kinematics::TaskKind;
use ftw_spec::{table_forward, Convention, Format, RobotFile, RobotSpec, TableRow};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyMapping, PyString};
use std::path::PathBuf;

/// A serial robot: a DH table (standard or modified), artificial joint
/// limits, a task kind and the failure-prone joints.
#[pyclass(module = "ftw", frozen, from_py_object)]
#[derive(Clone)]
pub struct Robot {
    /// The fields as written (degrees, 1-based joints).
    pub file: RobotFile,
    /// The validated estimator input.
    pub spec: RobotSpec,
    /// The file path as given, for robots loaded from a file.
    pub path: Option<String>,
}

impl Robot {
    /// Parses and validates robot-file text; errors attributed to `name`.
    pub fn parse(
        py: Python<'_>,
        text: &str,
        format: Format,
        name: Option<&str>,
    ) -> PyResult<Robot> {
        let attribute = |e: ftw_spec::SpecError| match name {
            Some(n) => e.in_file(n),
            None => e,
        };
        let file = ftw_spec::parse_str(text, format).map_err(|e| from_spec(py, &attribute(e)))?;
        let spec = file.validate().map_err(|e| from_spec(py, &attribute(e)))?;
        Ok(Robot {
            file,
            spec,
            path: None,
        })
    }

    /// Loads a robot file as `ftw evaluate` does (errors start with the path).
    pub fn load(py: Python<'_>, path: PathBuf) -> PyResult<Robot> {
        let shown = path.display().to_string();
        let file = ftw_spec::load_file(&path).map_err(|e| from_spec(py, &e))?;
        let spec = ftw_spec::load(&path).map_err(|e| from_spec(py, &e))?;
        Ok(Robot {
            file,
            spec,
            path: Some(shown),
        })
    }

    /// A robot from a Python dict of the robot file's fields.
    pub fn from_mapping(py: Python<'_>, fields: &Bound<'_, PyAny>) -> PyResult<Robot> {
        let text = to_json(py, fields)?;
        let file = ftw_spec::parse_str(&text, Format::Json).map_err(|e| from_dict_spec(py, e))?;
        let spec = file.validate().map_err(|e| from_dict_spec(py, e))?;
        Ok(Robot {
            file,
            spec,
            path: None,
        })
    }

    /// A `Robot`, a path or a dict, as the package's functions accept them.
    pub fn coerce(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Robot> {
        if let Ok(r) = source.cast::<Robot>() {
            return Ok(r.get().clone());
        }
        if source.cast::<PyMapping>().is_ok() || source.cast::<PyDict>().is_ok() {
            return Robot::from_mapping(py, source);
        }
        match path_of(source) {
            Some(path) => Robot::load(py, path),
            None => Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "robot: expected an ftw.Robot, a robot file path or a dict of its fields, got {}",
                source.get_type().name()?
            ))),
        }
    }

    /// The table's rows in radians (what `fk` evaluates).
    fn table_rows(&self) -> Vec<TableRow> {
        self.file
            .joint
            .iter()
            .map(|j| TableRow {
                alpha: j.alpha.unwrap_or(0.0).to_radians(),
                a: j.l,
                d: j.d.unwrap_or(0.0),
                offset: j.offset.unwrap_or(0.0).to_radians(),
            })
            .collect()
    }
}

/// `json.dumps(value)`: a dict as JSON text for the spec parser (so a dict
/// gets exactly the robot file's checks and field paths).
pub fn to_json(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<String> {
    let json = py.import("json")?;
    let text = json.call_method1("dumps", (value,)).map_err(|e| {
        spec_error(
            py,
            None,
            format!(
                "the dict cannot be written as JSON (numbers, strings, lists and dicts only): {e}"
            ),
        )
    })?;
    text.extract()
}

/// `json.loads(text)`.
pub fn from_json<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A path from a `str` or an `os.PathLike`.
pub fn path_of(value: &Bound<'_, PyAny>) -> Option<PathBuf> {
    if value.cast::<PyString>().is_ok() || value.hasattr("__fspath__").unwrap_or(false) {
        value.extract::<PathBuf>().ok()
    } else {
        None
    }
}

#[pymethods]
impl Robot {
    /// `Robot(source)`: a robot file path (TOML or JSON) or a dict of its fields.
    #[new]
    fn new(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Robot> {
        Robot::coerce(py, source)
    }

    /// A robot from a robot file (TOML, or JSON by extension or content).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Robot> {
        Robot::load(py, path)
    }

    /// A robot from a dict with the robot file's fields.
    #[staticmethod]
    fn from_dict(py: Python<'_>, fields: &Bound<'_, PyAny>) -> PyResult<Robot> {
        Robot::from_mapping(py, fields)
    }

    /// A robot from robot-file text, `format` "toml" or "json".
    #[staticmethod]
    #[pyo3(signature = (text, format = "toml"))]
    fn from_text(py: Python<'_>, text: &str, format: &str) -> PyResult<Robot> {
        let format = match format {
            "toml" => Format::Toml,
            "json" => Format::Json,
            other => {
                return Err(spec_error(
                    py,
                    Some("format"),
                    format!("format: must be \"toml\" or \"json\", got {other:?}"),
                ))
            }
        };
        Robot::parse(py, text, format, None)
    }

    /// A robot from a URDF serial chain of revolute joints: `source` is a
    /// path or the URDF text (a `str` that starts with `<`), `task` the task
    /// kind (URDF names none). Joint axes become a standard DH table, limits
    /// come from `<limit lower upper>`, every joint may fail; a joint FTW
    /// cannot model (prismatic, mimic, a branch) is a `SpecError` naming it.
    #[staticmethod]
    #[pyo3(signature = (source, *, task))]
    fn from_urdf(py: Python<'_>, source: &Bound<'_, PyAny>, task: &str) -> PyResult<Robot> {
        let kind: TaskKind = task
            .parse()
            .map_err(|e| spec_error(py, Some("task"), format!("task: {e}")))?;
        let text = source.extract::<String>().ok().filter(|t| {
            t.trim_start_matches('\u{feff}')
                .trim_start()
                .starts_with('<')
        });
        let (read, path) = match text {
            Some(t) => (ftw_spec::from_urdf(&t, kind), None),
            None => {
                let Some(path) = path_of(source) else {
                    return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                        "source: expected a URDF path or URDF text, got {}",
                        source.get_type().name()?
                    )));
                };
                let shown = path.display().to_string();
                (ftw_spec::load_urdf(&path, kind), Some(shown))
            }
        };
        let urdf = read.map_err(|e| from_spec(py, &e))?;
        Ok(Robot {
            file: urdf.file,
            spec: urdf.spec,
            path,
        })
    }

    /// A robot from a DH table: rows `(alpha_deg, a, d)` (modified:
    /// `(alpha_{i-1}, a_{i-1}, d_i)`) or dicts of the robot file's joint keys.
    #[staticmethod]
    #[pyo3(signature = (table, *, task, convention = "standard", limits = None, offsets = None,
                        failure_prone = None, name = None, grid = None, orientations = None))]
    #[allow(clippy::too_many_arguments)]
    fn from_dh(
        py: Python<'_>,
        table: &Bound<'_, PyAny>,
        task: &str,
        convention: &str,
        limits: Option<&Bound<'_, PyAny>>,
        offsets: Option<Vec<f64>>,
        failure_prone: Option<Vec<usize>>,
        name: Option<String>,
        grid: Option<f64>,
        orientations: Option<usize>,
    ) -> PyResult<Robot> {
        let rows: Vec<Bound<'_, PyAny>> = table.try_iter()?.collect::<PyResult<_>>()?;
        let limits: Option<Vec<Bound<'_, PyAny>>> = match limits {
            Some(l) => Some(l.try_iter()?.collect::<PyResult<_>>()?),
            None => None,
        };
        let count_error = |what: &str, got: usize| {
            spec_error(
                py,
                Some(what),
                format!(
                    "{what}: one entry per joint ({} rows), got {got}",
                    rows.len()
                ),
            )
        };
        if let Some(l) = &limits {
            if l.len() != rows.len() {
                return Err(count_error("limits", l.len()));
            }
        }
        if let Some(o) = &offsets {
            if o.len() != rows.len() {
                return Err(count_error("offsets", o.len()));
            }
        }
        let joints = PyList::empty(py);
        for (i, row) in rows.iter().enumerate() {
            let joint = PyDict::new(py);
            if let Ok(map) = row.cast::<PyDict>() {
                for (k, v) in map.iter() {
                    joint.set_item(k, v)?;
                }
            } else {
                let values: Vec<f64> = row.extract().map_err(|_| {
                    spec_error(
                        py,
                        Some(&format!("table[{}]", i + 1)),
                        format!(
                            "table[{}]: a row is (alpha_deg, a, d) or a dict of joint fields",
                            i + 1
                        ),
                    )
                })?;
                let [alpha, a, d] = values[..] else {
                    return Err(spec_error(
                        py,
                        Some(&format!("table[{}]", i + 1)),
                        format!(
                            "table[{}]: a row is (alpha_deg, a, d), got {} numbers",
                            i + 1,
                            values.len()
                        ),
                    ));
                };
                if task.starts_with("planar") {
                    joint.set_item("l", a)?;
                    if alpha != 0.0 {
                        joint.set_item("alpha", alpha)?;
                    }
                    if d != 0.0 {
                        joint.set_item("d", d)?;
                    }
                } else {
                    joint.set_item("alpha", alpha)?;
                    joint.set_item("l", a)?;
                    joint.set_item("d", d)?;
                }
            }
            if let Some(l) = &limits {
                if !l[i].is_none() {
                    joint.set_item("limits", &l[i])?;
                }
            }
            if let Some(o) = &offsets {
                joint.set_item("offset", o[i])?;
            }
            joints.append(joint)?;
        }
        let fields = PyDict::new(py);
        if let Some(n) = name {
            fields.set_item("name", n)?;
        }
        fields.set_item("task", task)?;
        if convention != "standard" {
            fields.set_item("convention", convention)?;
        }
        if let Some(f) = failure_prone {
            fields.set_item("failure_prone", f)?;
        }
        fields.set_item("joint", joints)?;
        if grid.is_some() || orientations.is_some() {
            let est = PyDict::new(py);
            if let Some(g) = grid {
                est.set_item("grid", g)?;
            }
            if let Some(o) = orientations {
                est.set_item("orientations", o)?;
            }
            fields.set_item("estimator", est)?;
        }
        Robot::from_mapping(py, fields.as_any())
    }

    /// The file's `name`.
    #[getter]
    fn name(&self) -> Option<String> {
        self.spec.name.clone()
    }

    /// The task kind.
    #[getter]
    fn task(&self) -> &'static str {
        self.spec.robot.task().name()
    }

    /// `standard` or `modified`, as the table is written.
    #[getter]
    fn convention(&self) -> &'static str {
        self.spec.convention.name()
    }

    /// Number of joints.
    #[getter]
    fn joints(&self) -> usize {
        self.spec.robot.dof()
    }

    /// Joints minus the task dimension.
    #[getter]
    fn degree_of_redundancy(&self) -> usize {
        self.spec.robot.degree_of_redundancy()
    }

    /// The reach bound `R` (metres) the grid is scaled by.
    #[getter]
    fn reach(&self) -> f64 {
        self.spec.robot.reach()
    }

    /// The failure-prone joints, 1-based.
    #[getter]
    fn failure_prone(&self) -> Vec<usize> {
        self.spec
            .robot
            .failure_prone()
            .iter()
            .map(|j| j + 1)
            .collect()
    }

    /// Per joint `(lo, hi)` in degrees as written, `None` when unrestricted.
    #[getter]
    fn limits(&self) -> Vec<Option<(f64, f64)>> {
        self.file
            .joint
            .iter()
            .map(|j| j.limits.map(|[lo, hi]| (lo, hi)))
            .collect()
    }

    /// The default estimator grid of this robot.
    #[getter]
    fn grid(&self) -> f64 {
        self.spec.settings.grid
    }

    /// The default orientation samples per cell of this robot.
    #[getter]
    fn orientations(&self) -> usize {
        self.spec.settings.orientations
    }

    /// The table's own forward kinematics (offsets and convention as
    /// written): the 4x4 end-effector frame for joint angles `q` (radians).
    fn fk<'py>(&self, py: Python<'py>, q: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.file.joint.len();
        if q.len() != n {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "q: one angle per joint ({n}), got {}",
                q.len()
            )));
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "q[{}]: must be a finite angle in radians, got {}",
                i + 1,
                q[i]
            )));
        }
        // A modified table's own product holds its base; a URDF's standard
        // table sits in the URDF's base frame at `spec.base` (identity for
        // robot files).
        let base = match self.spec.convention {
            Convention::Standard => self.spec.base,
            Convention::Modified => nalgebra::Isometry3::identity(),
        };
        let t =
            (base * table_forward(&self.table_rows(), self.spec.convention, &q)).to_homogeneous();
        let m = Array2::from_shape_fn((4, 4), |(i, j)| t[(i, j)]);
        Ok(m.into_pyarray(py))
    }

    /// The robot file's fields (degrees), as `Robot.from_dict` takes them.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.file.to_json())
    }

    /// The robot file as TOML.
    fn to_toml(&self) -> String {
        self.file.to_toml()
    }

    /// The robot as a URDF serial chain (what `ftw urdf` writes): the
    /// file's joint angles and limits, read back to the bit by `from_urdf`.
    fn to_urdf(&self) -> String {
        ftw_spec::to_urdf_spec(&self.spec, &self.file, self.spec.name_or("robot"))
    }

    fn __repr__(&self) -> String {
        describe(&self.file, &self.spec)
    }

    fn __str__(&self) -> String {
        describe(&self.file, &self.spec)
    }
}

/// The robot as Robotics Toolbox prints a `DHRobot`: a header line and the
/// table with one row per joint.
pub fn describe(file: &RobotFile, spec: &RobotSpec) -> String {
    let modified = spec.convention == Convention::Modified;
    let n = file.joint.len();
    let mut out = format!(
        "Robot: {} ({}, {} joints, {} DH, DOR {}, reach {:.4} m, failure prone {:?})\n",
        spec.name.as_deref().unwrap_or("unnamed"),
        spec.robot.task().name(),
        n,
        spec.convention.name(),
        spec.robot.degree_of_redundancy(),
        spec.robot.reach(),
        spec.robot
            .failure_prone()
            .iter()
            .map(|j| j + 1)
            .collect::<Vec<_>>()
    );
    let (a, alpha) = if modified {
        ("a_j-1 (m)", "alpha_j-1")
    } else {
        ("a_j (m)", "alpha_j")
    };
    let header = [
        "j".to_string(),
        "theta_j".to_string(),
        "d_j (m)".to_string(),
        a.to_string(),
        alpha.to_string(),
        "q- (deg)".to_string(),
        "q+ (deg)".to_string(),
    ];
    let rows: Vec<[String; 7]> = file
        .joint
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let theta = match j.offset.unwrap_or(0.0) {
                0.0 => format!("q{}", i + 1),
                o if o > 0.0 => format!("q{} + {}°", i + 1, trim(o)),
                o => format!("q{} - {}°", i + 1, trim(-o)),
            };
            let (lo, hi) = match j.limits {
                Some([lo, hi]) => (trim(lo), trim(hi)),
                None => ("-".to_string(), "-".to_string()),
            };
            [
                (i + 1).to_string(),
                theta,
                trim(j.d.unwrap_or(0.0)),
                trim(j.l),
                format!("{}°", trim(j.alpha.unwrap_or(0.0))),
                lo,
                hi,
            ]
        })
        .collect();
    let widths: Vec<usize> = (0..7)
        .map(|c| {
            rows.iter()
                .map(|r| r[c].chars().count())
                .chain([header[c].chars().count()])
                .max()
                .unwrap_or(1)
        })
        .collect();
    let rule = |l: &str, m: &str, r: &str| {
        let parts: Vec<String> = widths.iter().map(|w| "─".repeat(w + 2)).collect();
        format!("{l}{}{r}\n", parts.join(m))
    };
    let line = |cells: &[String]| {
        let parts: Vec<String> = cells
            .iter()
            .zip(&widths)
            .map(|(c, w)| format!(" {c:>w$} ", w = *w))
            .collect();
        format!("│{}│\n", parts.join("│"))
    };
    out.push_str(&rule("┌", "┬", "┐"));
    out.push_str(&line(&header));
    out.push_str(&rule("├", "┼", "┤"));
    for r in &rows {
        out.push_str(&line(r));
    }
    out.push_str(&rule("└", "┴", "┘"));
    out.pop();
    out
}

/// A number without trailing zeros (up to 6 decimals).
fn trim(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}
