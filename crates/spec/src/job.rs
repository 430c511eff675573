//! Job files for the designer (DESIGN.md section 7): a robot file's fields as
//! fixed values or `[lo, hi]` ranges, plus `seed`, `[ga]` and `[estimator]`.
//!
//! ```toml
//! task = "planar-position"
//! seed = 7
//! [[joint]]
//! l = 1.0            # fixed (metres)
//! [[joint]]
//! l = [0.2, 1.0]     # optimised in this range
//! limits = [-90, 90] # fixed (degrees); omitted = optimised
//! [[joint]]
//! l = 1.0
//! [ga]
//! population = 40
//! max_generations = 10
//! [estimator]
//! grid = 0.1
//! ```
//!
//! `joints = N` instead of `[[joint]]` tables optimises every gene of an
//! `N`-joint arm. Every error names the field (`ga.population`,
//! `joint[2].l`, 1-based) and the allowed range, on one line.

use crate::error::{one_line, SpecError};
use crate::file::EstimatorEntry;
use crate::ga_entry::GaEntry;
use crate::shape::{FileShape, Table, ESTIMATOR, JOINTS, TASK_HINT};
use crate::validate::{check_settings, ALPHA_RANGE, D_RANGE, LIMIT_RANGE, LIMIT_WIDTH};

/// Allowed bounds of a designed link length `l_i`, metres: the designer's
/// genes are non-negative lengths (a robot file may hold either sign).
const L_RANGE: (f64, f64) = (0.0, 10.0);
use ftw_designer::{GaSettings, GeneSpace};
use ftw_kinematics::TaskKind;
use ftw_workspace::EstimatorSettings;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A job file, field for field (shape only; [`JobFile::validate`] checks values).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobFile {
    /// A short name, copied to the result.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// `planar-position`, `planar-pose`, `spatial-position` or `spatial-pose`.
    pub task: String,
    /// Number of joints when no `[[joint]]` tables are given (every gene free).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joints: Option<usize>,
    /// Joints that may fail, 1-based; omitted: every joint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure_prone: Option<Vec<usize>>,
    /// Fixed total link length (planar tasks), metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_length: Option<f64>,
    /// The job seed: the whole run is a function of it.
    pub seed: u64,
    /// One table per joint, base first.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint: Vec<JobJoint>,
    /// GA settings; omitted fields take DESIGN.md section 4 defaults.
    #[serde(default)]
    pub ga: GaEntry,
    /// Estimator settings; omitted fields take the task's defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<EstimatorEntry>,
}

/// A number that is either fixed or optimised within `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Param {
    /// A fixed value.
    Fixed(f64),
    /// A range to optimise in.
    Range([f64; 2]),
}

impl<'de> Deserialize<'de> for Param {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Param, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Param;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number (fixed) or a [lo, hi] range (optimised)")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Param, E> {
                Ok(Param::Fixed(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Param, E> {
                Ok(Param::Fixed(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Param, E> {
                Ok(Param::Fixed(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Param, A::Error> {
                let err = || de::Error::custom("a range is [lo, hi]: exactly two numbers");
                let lo: f64 = seq.next_element()?.ok_or_else(err)?;
                let hi: f64 = seq.next_element()?.ok_or_else(err)?;
                if seq.next_element::<f64>()?.is_some() {
                    return Err(err());
                }
                Ok(Param::Range([lo, hi]))
            }
        }
        d.deserialize_any(V)
    }
}

/// One `[[joint]]` table of a job: each field fixed, a range, or omitted
/// (optimised over its default range; planar arms have no alpha and d).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobJoint {
    /// Link twist, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<Param>,
    /// Link length, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub l: Option<Param>,
    /// Link offset, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d: Option<Param>,
    /// Fixed limits `[lo, hi]`, degrees; omitted: optimised.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<[f64; 2]>,
}

/// A validated job: what the designer needs.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignJob {
    /// The job's `name`.
    pub name: Option<String>,
    /// The job's `description`.
    pub description: Option<String>,
    /// The genes: fixed values, ranges, failure-prone set, total length.
    pub space: GeneSpace,
    /// GA settings over the defaults.
    pub ga: GaSettings,
    /// Estimator settings over the task's defaults.
    pub estimator: EstimatorSettings,
    /// The job seed.
    pub seed: u64,
}

impl DesignJob {
    /// The `[ga]` table a result file records for this job: every setting
    /// ([`GaEntry::from`]), with the population as it is (the default
    /// resolved for this job's free genes).
    pub fn ga_entry(&self) -> GaEntry {
        GaEntry {
            population: Some(self.ga.population_size(self.space.free_count())),
            ..GaEntry::from(&self.ga)
        }
    }
}

impl FileShape for JobFile {
    const WHAT: &'static str = "a job file";
    const KIND: crate::kind::Kind = crate::kind::Kind::Job;
    const TABLES: &'static [Table] = &[
        JOINTS,
        Table {
            key: "ga",
            written: "a [ga] table",
            array: false,
        },
        ESTIMATOR,
    ];
    const TYPES: &'static [(&'static str, &'static str)] = &[
        ("struct JobFile", "a table of job-file fields"),
        ("struct JobJoint", "a [[joint]] table"),
        ("struct GaEntry", "a [ga] table"),
        ("struct EstimatorEntry", "an [estimator] table"),
    ];

    fn required_hint(field: &str) -> Option<&'static str> {
        match field {
            "seed" => Some("the job seed, a non-negative integer"),
            "task" => Some(TASK_HINT),
            _ => None,
        }
    }
}

fn err(field: impl Into<String>, reason: impl Into<String>) -> SpecError {
    SpecError::field(field, reason)
}

/// Checks a fixed value or a range against `allowed`; returns the range.
fn check_param(
    field: &str,
    p: Param,
    (min, max): (f64, f64),
    unit: &str,
) -> Result<(f64, f64), SpecError> {
    let ok = |v: f64| v.is_finite() && v >= min && v <= max;
    match p {
        Param::Fixed(v) if ok(v) => Ok((v, v)),
        Param::Fixed(v) => Err(err(
            field,
            format!("must be a finite number in [{min}, {max}] {unit}, got {v}"),
        )),
        Param::Range([lo, hi]) if !(ok(lo) && ok(hi)) => Err(err(
            field,
            format!("range ends must be finite numbers in [{min}, {max}] {unit}, got [{lo}, {hi}]"),
        )),
        Param::Range([lo, hi]) if lo > hi => {
            Err(err(field, format!("range lo {lo} above hi {hi}")))
        }
        Param::Range([lo, hi]) => Ok((lo, hi)),
    }
}

impl JobFile {
    /// Checks every value and builds the gene space, GA and estimator settings.
    pub fn validate(&self) -> Result<DesignJob, SpecError> {
        let task: TaskKind = self.task.parse().map_err(|e| err("task", format!("{e}")))?;
        let n = match (self.joints, self.joint.len()) {
            (None, 0) => {
                return Err(err(
                    "joints",
                    "required: `joints = N` or one [[joint]] table per joint",
                ))
            }
            (Some(n), 0) => n,
            (None, k) => k,
            (Some(n), k) if n == k => n,
            (Some(n), k) => {
                return Err(err(
                    "joints",
                    format!("{n} does not match the {k} [[joint]] tables (give one or the other)"),
                ))
            }
        };
        let min = task.dimension() + 1;
        if n < min || n > crate::MAX_JOINTS {
            return Err(err(
                "joints",
                format!(
                    "a {task} arm needs between {min} and {} joints, got {n}",
                    crate::MAX_JOINTS
                ),
            ));
        }
        let gene = |e: ftw_designer::GeneError| {
            let s = e.to_string();
            match s.split_once(": ") {
                Some((f, r)) => err(f, r),
                None => err("job", s),
            }
        };
        let mut space = GeneSpace::new(n, task).map_err(gene)?;
        if let Some(total) = self.total_length {
            if !task.is_planar() {
                return Err(err(
                    "total_length",
                    format!("only planar arms can fix the total length (task is {task})"),
                ));
            }
            if !(total.is_finite() && total > 0.0 && total <= L_RANGE.1 * n as f64) {
                return Err(err(
                    "total_length",
                    format!(
                        "must be a finite number in (0, {}] m, got {total}",
                        L_RANGE.1 * n as f64
                    ),
                ));
            }
            space = space.with_total_length(total).map_err(gene)?;
        }
        if let Some(list) = &self.failure_prone {
            let mut seen = vec![false; n];
            for (pos, &k) in list.iter().enumerate() {
                let field = format!("failure_prone[{}]", pos + 1);
                if k < 1 || k > n {
                    return Err(err(
                        field,
                        format!("joint numbers are 1-based and must be in [1, {n}], got {k}"),
                    ));
                }
                if std::mem::replace(&mut seen[k - 1], true) {
                    return Err(err(field, format!("joint {k} is listed twice")));
                }
            }
            space = space
                .with_failure_prone(list.iter().map(|k| k - 1).collect())
                .map_err(gene)?;
        }
        for (i, j) in self.joint.iter().enumerate() {
            let k = i + 1;
            let path = |f: &str| format!("joint[{k}].{f}");
            let gname = |f: &str| format!("joint[{k}].{f}");
            for (field, p, allowed, unit, deg) in [
                ("alpha", j.alpha, ALPHA_RANGE, "degrees", true),
                ("l", j.l, L_RANGE, "m", false),
                ("d", j.d, D_RANGE, "m", false),
            ] {
                let Some(p) = p else { continue };
                let (lo, hi) = check_param(&path(field), p, allowed, unit)?;
                if task.is_planar() && field != "l" {
                    if (lo, hi) == (0.0, 0.0) {
                        continue;
                    }
                    return Err(err(
                        path(field),
                        format!("a {task} arm has no {field} (omit alpha and d)"),
                    ));
                }
                let conv = |v: f64| if deg { v.to_radians() } else { v };
                space = if lo == hi {
                    space.fix(&gname(field), conv(lo))
                } else {
                    space.set_bounds(&gname(field), conv(lo), conv(hi))
                }
                .map_err(|e| err(path(field), one_line(&e.to_string())))?;
            }
            if let Some([lo, hi]) = j.limits {
                let field = path("limits");
                let (min, max) = LIMIT_RANGE;
                let ok = |v: f64| v.is_finite() && v >= min && v <= max;
                if !ok(lo) || !ok(hi) {
                    return Err(err(
                        field,
                        format!("lo and hi must be finite numbers in [{min}, {max}] degrees, got [{lo}, {hi}]"),
                    ));
                }
                let (wmin, wmax) = LIMIT_WIDTH;
                if !(wmin..=wmax).contains(&(hi - lo)) {
                    return Err(err(
                        field,
                        format!("hi - lo must be in [{wmin}, {wmax}] degrees, got {} (limits [{lo}, {hi}])", hi - lo),
                    ));
                }
                let tau = std::f64::consts::TAU;
                let rad = |v: f64| v.to_radians().clamp(-tau, tau);
                let res = if k == 1 {
                    // S_F does not depend on a shift of theta_1: keep the width.
                    space.fix(
                        "joint[1].hi",
                        (0.5 * rad(hi - lo)).min(std::f64::consts::PI),
                    )
                } else {
                    space
                        .fix(&gname("lo"), rad(lo))
                        .and_then(|s| s.fix(&gname("hi"), rad(hi)))
                };
                space = res.map_err(|e| err(field, one_line(&e.to_string())))?;
            }
        }
        if space.free_count() == 0 {
            return Err(err(
                "joint",
                "every gene is fixed: nothing to optimise (give a range or omit a field)",
            ));
        }
        let ga = self.ga.settings(space.free_count())?;
        if ga.shift_orientations && !task.has_orientation() {
            // It would change no sample, only the cache's keys.
            return Err(err(
                "ga.shift_orientations",
                format!(
                    "only for a task with orientation (planar-pose, spatial-pose), the task is {}",
                    self.task
                ),
            ));
        }
        let mut estimator = EstimatorSettings::for_task(task);
        if let Some(e) = &self.estimator {
            estimator.grid = e.grid.unwrap_or(estimator.grid);
            estimator.orientations = e.orientations.unwrap_or(estimator.orientations);
            estimator.orientation_seed = e.orientation_seed.unwrap_or(estimator.orientation_seed);
        }
        check_settings(&estimator, "estimator.")?;
        crate::cost::check_evaluation_cost(
            task,
            space.joints(),
            &estimator,
            &crate::cost::CostBound {
                max_points: crate::cost::JOB_TASK_POINTS_MAX,
                prefix: "estimator.",
                raise_with: None,
                threads: None,
            },
        )?;
        Ok(DesignJob {
            name: self.name.clone(),
            description: self.description.clone(),
            space,
            ga,
            estimator,
            seed: self.seed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn job(text: &str) -> Result<DesignJob, SpecError> {
        crate::parse_job(text, crate::Format::Toml)?.validate()
    }

    const P3: &str = "task = \"planar-position\"\nseed = 1\n\
        [[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n";

    #[test]
    fn fixed_lengths_leave_only_limits_free() {
        let j = job(P3).unwrap();
        assert_eq!(j.space.len(), 8);
        assert_eq!(j.space.free_count(), 5);
        assert_eq!(j.ga, GaSettings::default());
        assert_eq!(j.estimator.grid, 0.04);
    }

    #[test]
    fn joints_count_frees_every_gene() {
        let j = job("task = \"spatial-position\"\nseed = 3\njoints = 4\n[ga]\npopulation = 10\n")
            .unwrap();
        assert_eq!(j.space.free_count(), 19);
        assert_eq!(j.ga.population, Some(10));
    }

    #[test]
    fn ranges_and_fixed_limits_map_to_genes() {
        let text = "task = \"planar-position\"\nseed = 1\n\
            [[joint]]\nl = [0.5, 1.5]\nlimits = [-30, 50]\n[[joint]]\nl = 1\nlimits = [10, 20]\n[[joint]]\nl = 1.0\n";
        let j = job(text).unwrap();
        let g = &j.space.genes()[j.space.index_of("joint[1].l").unwrap()];
        assert_eq!((g.lo, g.hi, g.fixed), (0.5, 1.5, None));
        let hi1 = &j.space.genes()[j.space.index_of("joint[1].hi").unwrap()];
        assert!((hi1.fixed.unwrap() - 40f64.to_radians()).abs() < 1e-15);
        let lo2 = &j.space.genes()[j.space.index_of("joint[2].lo").unwrap()];
        assert_eq!(lo2.fixed, Some(10f64.to_radians()));
        assert_eq!(j.space.free_count(), 3);
    }

    #[test]
    fn total_length_is_fixed_for_planar_jobs_and_checked() {
        let e = |t: &str| job(t).unwrap_err().to_string();
        let case1 = "task = \"planar-position\"\nseed = 1\njoints = 3\ntotal_length = 3.0\n";
        let j = job(case1).unwrap();
        assert_eq!(j.space.total_length(), Some(3.0));
        for g in j.space.genes().iter().filter(|g| g.name.ends_with(".l")) {
            assert_eq!((g.lo, g.hi, g.fixed), (0.0, 3.0, None), "{}", g.name);
        }
        // Every decoded design meets the total.
        let genes: Vec<f64> = j
            .space
            .genes()
            .iter()
            .map(|g| 0.5 * (g.lo + g.hi))
            .collect();
        let robot = j.space.decode(&genes).unwrap();
        let total: f64 = robot.kinematics().lengths().iter().sum();
        assert!((total - 3.0).abs() < 1e-12, "{total}");
        assert_eq!(
            e(&case1
                .replace("planar-position", "spatial-position")
                .replace("joints = 3", "joints = 4")),
            "total_length: only planar arms can fix the total length (task is spatial-position)"
        );
        assert!(e(&case1.replace("3.0", "0"))
            .starts_with("total_length: must be a finite number in (0, "));
        assert!(e(&case1.replace("3.0", "1e9")).starts_with("total_length: must be"));
        assert!(e(&case1.replace("3.0", "nan")).starts_with("total_length: must be"));
        // Fixed lengths that already exceed the total: the error names the
        // length that broke it and the total.
        let fixed = "task = \"planar-position\"\nseed = 1\ntotal_length = 1.5\n\
            [[joint]]\nl = 1.0\n[[joint]]\nl = 1.0\n[[joint]]\nl = [0.1, 1.0]\n";
        assert!(
            e(fixed).starts_with("joint[2].l: total_length: 1.5 must be positive and in [2, "),
            "{}",
            e(fixed)
        );
    }

    #[test]
    fn errors_name_the_field() {
        let e = |t: &str| job(t).unwrap_err().to_string();
        assert_eq!(
            e(&format!("{P3}[ga]\npopulation = 0\n")),
            "ga.population: must be >= 2, got 0"
        );
        let t =
            P3.replacen("l = 1.0", "l = [0.9, 0.5]", 2)
                .replacen("l = [0.9, 0.5]", "l = 1.0", 1);
        assert_eq!(e(&t), "joint[2].l: range lo 0.9 above hi 0.5");
        assert!(e(&format!("{P3}[ga]\nfoo = 1\n")).contains("ga.foo: unknown field"));
        // Without its seed P3 reads as a robot file, and is called one.
        assert!(e(&P3.replace("seed = 1\n", "")).starts_with("<input>: this is a robot file"));
        let ranged = P3.replacen("l = 1.0", "l = [0.5, 1.0]", 1);
        assert!(e(&ranged.replace("seed = 1\n", "")).contains("seed: required field is missing"));
        assert!(e(&format!("{P3}[estimator]\ngrid = 0\n")).starts_with("estimator.grid"));
        assert!(
            e(&P3.replace("seed = 1", "seed = 1\ntotal_length = -1")).starts_with("total_length")
        );
        assert_eq!(
            e(&format!("{P3}[ga]\npromoted_fraction = 0\n")),
            "ga.promoted_fraction: must be in (0, 1], got 0"
        );
        assert_eq!(
            e(&format!("{P3}[ga]\nislands = 0\n")),
            "ga.islands: must be at least 1, got 0"
        );
        // P3 has 5 free genes: a population of 100.
        assert_eq!(
            e(&format!("{P3}[ga]\nislands = 51\n")),
            "ga.islands: must be in [1, population / 2] (50), got 51"
        );
        assert!(
            e(&format!("{P3}[ga]\nislands = 2\nmigration_interval = -1\n"))
                .contains("migration_interval")
        );
        assert!(e(&format!("{P3}[ga]\nshift_grid = 1\n")).contains("shift_grid"));
        assert_eq!(
            e(&format!(
                "{P3}[ga]\nshift_grid = true\nshift_interval = 0\n"
            )),
            "ga.shift_interval: must be at least 1, got 0"
        );
        assert!(e(&format!("{P3}[ga]\npromoted_fraction = nan\n"))
            .starts_with("ga.promoted_fraction: must be in (0, 1]"));
        assert!(e(&format!("{P3}[ga]\nmutated_fraction = 2\n"))
            .starts_with("ga.mutated_fraction: must be in [0, 1]"));
    }

    #[test]
    fn the_polish_is_off_or_nelder_mead_and_its_numbers_are_checked() {
        let e = |t: &str| job(t).unwrap_err().to_string();
        assert_eq!(
            e(&format!("{P3}[ga]\npolish = \"cma-es\"\n")),
            "ga.polish: must be \"off\" or \"nelder-mead\", got \"cma-es\""
        );
        assert!(e(&format!("{P3}[ga]\npolish = 1\n")).contains("polish"));
        assert_eq!(
            e(&format!(
                "{P3}[ga]\npolish = \"nelder-mead\"\npolish_starts = 0\n"
            )),
            "ga.polish_starts: must be in [1, 64], got 0"
        );
        assert!(e(&format!("{P3}[ga]\npolish_max_evaluations = 0\n"))
            .starts_with("ga.polish_max_evaluations: must be in [1, "));
        assert!(e(&format!("{P3}[ga]\npolish_min_step = 0\n"))
            .starts_with("ga.polish_min_step: must be in (0, 1]"));
        assert!(e(&format!("{P3}[ga]\npolish_initial_step = 1.5\n"))
            .starts_with("ga.polish_initial_step: must be in (0, 1]"));
        assert_eq!(
            e(&format!("{P3}[ga]\nrestarts = 101\n")),
            "ga.restarts: must be in [0, 100], got 101"
        );
        assert_eq!(
            e(&format!("{P3}[ga]\nrestarts = 2\nshift_grid = true\n")),
            "ga.restarts: must be 0 with ga.shift_grid = true, got 2"
        );
        assert_eq!(
            e(&format!("{P3}[ga]\nisland_restart_interval = 30\n")),
            "ga.island_restart_interval: must be 0 (off) or at least 2, with ga.islands at least 2 (one island of several restarts); got 30 with 1 island(s)"
        );
        assert_eq!(
            e(&format!(
                "{P3}[ga]\nislands = 4\nisland_restart_interval = 1\n"
            )),
            "ga.island_restart_interval: must be 0 (off) or at least 2, with ga.islands at least 2 (one island of several restarts); got 1 with 4 island(s)"
        );
        assert_eq!(
            e(&format!("{P3}[ga]\nshift_orientations = true\n")),
            "ga.shift_orientations: needs ga.shift_grid = true (the orientations move with the lattice)"
        );
        assert_eq!(
            e(&format!(
                "{P3}[ga]\nshift_grid = true\nshift_orientations = true\n"
            )),
            "ga.shift_orientations: only for a task with orientation (planar-pose, spatial-pose), the task is planar-position"
        );
        let ga = |t: &str| job(t).unwrap().ga;
        assert_eq!(ga(P3).polish, ftw_designer::Polish::Off);
        assert_eq!(
            ga(&format!("{P3}[ga]\npolish = \"off\"\n")).polish,
            ftw_designer::Polish::Off
        );
        let on = ga(&format!(
            "{P3}[ga]\npolish = \"nelder-mead\"\npolish_starts = 2\n"
        ));
        assert_eq!(
            (on.polish, on.polish_starts),
            (ftw_designer::Polish::NelderMead, 2)
        );
    }
}
