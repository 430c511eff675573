//! The decision variables of DESIGN.md section 4: which numbers a chromosome
//! holds, their ranges, which are fixed, and how a gene vector becomes a
//! [`Robot`].

use crate::chromosome::Chromosome;
use crate::rng::uniform;
use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
use ftw_workspace::{Arc, Robot, RobotError};
use rand_chacha::ChaCha20Rng;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use thiserror::Error;

/// What a gene is; joint indices are 0-based (joint 1 of DESIGN.md is 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GeneRole {
    /// Link twist `alpha_i` (radians).
    Alpha(usize),
    /// Link length `l_i` (metres).
    Length(usize),
    /// Link offset `d_i` (metres).
    Offset(usize),
    /// Lower artificial limit `lo_i` (radians); absent for joint 1, where `lo_1 = -hi_1`.
    Lower(usize),
    /// Upper artificial limit `hi_i` (radians).
    Upper(usize),
}

/// One decision variable: its name (as in error messages and job files), its
/// role, its range `[lo, hi]` and an optional fixed value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gene {
    /// E.g. `joint[2].alpha` (1-based joint number).
    pub name: String,
    /// What the gene sets.
    pub role: GeneRole,
    /// Lower end of the range.
    pub lo: f64,
    /// Upper end of the range.
    pub hi: f64,
    /// A value the designer never changes (the range is then ignored).
    pub fixed: Option<f64>,
}

impl Gene {
    /// True when the designer may change this gene.
    pub fn is_free(&self) -> bool {
        self.fixed.is_none()
    }
}

/// Why a gene space or a gene vector is invalid. Every message names the gene
/// (or field) and the allowed range.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeneError {
    /// No gene of that name.
    #[error("{name}: no such gene (genes are joint[i].alpha, .l, .d, .lo, .hi with i in 1..={joints}; planar arms have only .l, .lo, .hi; joint[1] has no .lo)")]
    UnknownGene {
        /// The name asked for.
        name: String,
        /// Joints of the template.
        joints: usize,
    },
    /// A range outside what the gene allows, or reversed.
    #[error("{gene}: range [{lo}, {hi}] must satisfy {allowed_lo} <= lo <= hi <= {allowed_hi}")]
    Bounds {
        /// Gene name.
        gene: String,
        /// Requested lower end.
        lo: f64,
        /// Requested upper end.
        hi: f64,
        /// Smallest allowed value.
        allowed_lo: f64,
        /// Largest allowed value.
        allowed_hi: f64,
    },
    /// A value that is not a finite number.
    #[error("{gene}: must be a finite number, got {value}")]
    NotFinite {
        /// Gene name.
        gene: String,
        /// The value.
        value: f64,
    },
    /// Fixed limits or limit ranges that admit no `lo <= hi <= lo + 2 pi`.
    #[error("joint[{joint}].lo/.hi: no limits with lo <= hi <= lo + 2 pi fit (lo in [{lo_min}, {lo_max}], hi in [{hi_min}, {hi_max}])")]
    InfeasibleLimits {
        /// 1-based joint number.
        joint: usize,
        /// Smallest possible `lo`.
        lo_min: f64,
        /// Largest possible `lo`.
        lo_max: f64,
        /// Smallest possible `hi`.
        hi_min: f64,
        /// Largest possible `hi`.
        hi_max: f64,
    },
    /// A fixed total length the length ranges cannot meet.
    #[error("total_length: {total} must be positive and in [{min}, {max}] (sum of fixed lengths plus the free lengths' ranges)")]
    TotalLength {
        /// The requested total.
        total: f64,
        /// Smallest total the ranges allow.
        min: f64,
        /// Largest total the ranges allow.
        max: f64,
    },
    /// A fixed total length on a spatial task.
    #[error("total_length: only planar arms can fix the total length (task is {0})")]
    TotalLengthNotPlanar(TaskKind),
    /// Too few joints for the task, a bad failure-prone set, or a decoded robot
    /// the estimator rejects.
    #[error("robot: {0}")]
    Robot(#[from] RobotError),
    /// A gene vector of the wrong length.
    #[error("genes: expected {expected} values, got {got}")]
    Count {
        /// Genes of the space.
        expected: usize,
        /// Values given.
        got: usize,
    },
}

/// The genes of a robot template (`n` joints, a task kind) and how they decode.
///
/// Layout, joint by joint, base first: spatial tasks `alpha_i, l_i, d_i, lo_i,
/// hi_i` except that joint 1 has no `lo_1` (it is `-hi_1`: `S_F` does not
/// depend on a shift of `theta_1`), `5n - 1` genes; planar tasks `l_i, lo_i,
/// hi_i` with `alpha_i = d_i = 0`, `3n - 1` genes.
///
/// Default ranges (DESIGN.md section 1): `alpha in [-pi/2, pi/2]`, `l in [0, 1]`,
/// `d in [-1, 1]`, `lo, hi in [-2 pi, 2 pi]` with `hi - lo in [0, 2 pi]`, and
/// `hi_1 in [0, pi]`. The two limit genes of a joint share one range.
///
/// ```
/// use ftw_designer::GeneSpace;
/// use ftw_kinematics::TaskKind;
/// let s = GeneSpace::new(4, TaskKind::SpatialPosition).unwrap();
/// assert_eq!(s.len(), 19);
/// assert_eq!(s.genes()[3].name, "joint[1].hi");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GeneSpace {
    task: TaskKind,
    joints: usize,
    genes: Vec<Gene>,
    total_length: Option<f64>,
    failure_prone: Vec<usize>,
}

/// Range of every limit gene except `hi_1`.
const LIMIT_RANGE: (f64, f64) = (-TAU, TAU);
/// Range of `hi_1` (`lo_1 = -hi_1`, width `2 hi_1 <= 2 pi`).
const HI1_RANGE: (f64, f64) = (0.0, PI);

impl GeneSpace {
    /// The default space of an `n`-joint template for `task`, every gene free
    /// and every joint failure prone.
    pub fn new(joints: usize, task: TaskKind) -> Result<GeneSpace, GeneError> {
        let m = task.dimension();
        if joints < m + 1 {
            return Err(RobotError::TooFewJoints {
                task,
                m,
                min: m + 1,
                got: joints,
            }
            .into());
        }
        let mut genes = Vec::new();
        let mut push = |role: GeneRole, field: &str, (lo, hi): (f64, f64)| {
            let j = match role {
                GeneRole::Alpha(j)
                | GeneRole::Length(j)
                | GeneRole::Offset(j)
                | GeneRole::Lower(j)
                | GeneRole::Upper(j) => j,
            };
            genes.push(Gene {
                name: format!("joint[{}].{field}", j + 1),
                role,
                lo,
                hi,
                fixed: None,
            });
        };
        for j in 0..joints {
            if !task.is_planar() {
                push(GeneRole::Alpha(j), "alpha", (-FRAC_PI_2, FRAC_PI_2));
            }
            push(GeneRole::Length(j), "l", (0.0, 1.0));
            if !task.is_planar() {
                push(GeneRole::Offset(j), "d", (-1.0, 1.0));
            }
            if j == 0 {
                push(GeneRole::Upper(j), "hi", HI1_RANGE);
            } else {
                push(GeneRole::Lower(j), "lo", LIMIT_RANGE);
                push(GeneRole::Upper(j), "hi", LIMIT_RANGE);
            }
        }
        Ok(GeneSpace {
            task,
            joints,
            genes,
            total_length: None,
            failure_prone: Robot::all_joints(joints),
        })
    }

    /// The space that optimises only the artificial limits of `robot`: every
    /// kinematic gene fixed at the robot's value, the limits free with their
    /// default ranges, the robot's failure-prone set.
    pub fn for_limits_of(robot: &Robot) -> Result<GeneSpace, GeneError> {
        let mut space = GeneSpace::new(robot.dof(), robot.task())?;
        space.failure_prone = robot.failure_prone().to_vec();
        let joints = robot.kinematics().joints();
        for gene in &mut space.genes {
            let v = match gene.role {
                GeneRole::Alpha(j) => joints[j].alpha,
                GeneRole::Length(j) => joints[j].l,
                GeneRole::Offset(j) => joints[j].d,
                GeneRole::Lower(_) | GeneRole::Upper(_) => continue,
            };
            gene.lo = v;
            gene.hi = v;
            gene.fixed = Some(v);
        }
        Ok(space)
    }

    /// Fixes the named gene at `value`. A kinematic gene may be fixed anywhere
    /// (its range becomes `[value, value]`); a limit gene must lie in its range
    /// and leave feasible limits (checked by [`GeneSpace::validate`]).
    pub fn fix(mut self, name: &str, value: f64) -> Result<GeneSpace, GeneError> {
        let i = self.index_or_err(name)?;
        if !value.is_finite() {
            return Err(GeneError::NotFinite {
                gene: name.to_string(),
                value,
            });
        }
        let gene = &mut self.genes[i];
        match gene.role {
            GeneRole::Lower(_) | GeneRole::Upper(_) => {
                if value < gene.lo || value > gene.hi {
                    return Err(GeneError::Bounds {
                        gene: gene.name.clone(),
                        lo: value,
                        hi: value,
                        allowed_lo: gene.lo,
                        allowed_hi: gene.hi,
                    });
                }
            }
            _ => {
                gene.lo = value;
                gene.hi = value;
            }
        }
        gene.fixed = Some(value);
        self.validate()?;
        Ok(self)
    }

    /// Sets the range of the named gene. Setting either limit gene of a joint
    /// sets the shared range of both (`[-2 pi, 2 pi]` at most; `[0, pi]` at most
    /// for `joint[1].hi`); lengths need `lo >= 0`.
    pub fn set_bounds(mut self, name: &str, lo: f64, hi: f64) -> Result<GeneSpace, GeneError> {
        let i = self.index_or_err(name)?;
        let role = self.genes[i].role;
        let (allowed_lo, allowed_hi) = match role {
            GeneRole::Length(_) => (0.0, f64::MAX),
            GeneRole::Upper(0) => HI1_RANGE,
            GeneRole::Lower(_) | GeneRole::Upper(_) => LIMIT_RANGE,
            GeneRole::Alpha(_) | GeneRole::Offset(_) => (f64::MIN, f64::MAX),
        };
        if !(lo.is_finite() && hi.is_finite() && allowed_lo <= lo && lo <= hi && hi <= allowed_hi) {
            return Err(GeneError::Bounds {
                gene: name.to_string(),
                lo,
                hi,
                allowed_lo,
                allowed_hi,
            });
        }
        for gene in &mut self.genes {
            let same = match (gene.role, role) {
                (
                    GeneRole::Lower(a) | GeneRole::Upper(a),
                    GeneRole::Lower(b) | GeneRole::Upper(b),
                ) => a == b,
                (a, b) => a == b,
            };
            if same {
                gene.lo = lo;
                gene.hi = hi;
                if let Some(v) = gene.fixed {
                    if matches!(gene.role, GeneRole::Lower(_) | GeneRole::Upper(_))
                        && (v < lo || v > hi)
                    {
                        return Err(GeneError::Bounds {
                            gene: gene.name.clone(),
                            lo: v,
                            hi: v,
                            allowed_lo: lo,
                            allowed_hi: hi,
                        });
                    }
                }
            }
        }
        self.validate()?;
        Ok(self)
    }

    /// Fixes the total link length of a planar arm (repair rescales the free
    /// lengths); the free lengths' ranges become `[0, total]`.
    pub fn with_total_length(mut self, total: f64) -> Result<GeneSpace, GeneError> {
        if !self.task.is_planar() {
            return Err(GeneError::TotalLengthNotPlanar(self.task));
        }
        for gene in &mut self.genes {
            if matches!(gene.role, GeneRole::Length(_)) && gene.is_free() {
                gene.lo = 0.0;
                gene.hi = total.max(0.0);
            }
        }
        self.total_length = Some(total);
        self.validate()?;
        Ok(self)
    }

    /// The joints that may fail (0-based); default all.
    pub fn with_failure_prone(mut self, failure_prone: Vec<usize>) -> Result<GeneSpace, GeneError> {
        let mut seen = vec![false; self.joints];
        for &i in &failure_prone {
            if i >= self.joints || seen[i] {
                return Err(RobotError::FailureProne {
                    joint: i + 1,
                    joints: self.joints,
                }
                .into());
            }
            seen[i] = true;
        }
        self.failure_prone = failure_prone;
        self.failure_prone.sort_unstable();
        Ok(self)
    }

    /// Checks that some gene vector satisfies every rule: the limits of each
    /// joint and the total length.
    pub fn validate(&self) -> Result<(), GeneError> {
        for j in 1..self.joints {
            let (l, h) = self.limit_pair(j);
            let range = |g: &Gene| g.fixed.map_or((g.lo, g.hi), |v| (v, v));
            let (lo_min, lo_max) = range(&self.genes[l]);
            let (hi_min, hi_max) = range(&self.genes[h]);
            // Some lo <= hi <= lo + 2 pi exists iff lo_min <= hi_max and hi_min - lo_max <= 2 pi.
            if lo_min > hi_max || hi_min - lo_max > TAU {
                return Err(GeneError::InfeasibleLimits {
                    joint: j + 1,
                    lo_min,
                    lo_max,
                    hi_min,
                    hi_max,
                });
            }
        }
        if let Some(total) = self.total_length {
            let (mut min, mut max) = (0.0, 0.0);
            for g in self
                .genes
                .iter()
                .filter(|g| matches!(g.role, GeneRole::Length(_)))
            {
                let (lo, hi) = g.fixed.map_or((g.lo, g.hi), |v| (v, v));
                min += lo;
                max += hi;
            }
            if !(total.is_finite() && total > 0.0 && total >= min && total <= max) {
                return Err(GeneError::TotalLength { total, min, max });
            }
        }
        Ok(())
    }

    /// The task kind.
    pub fn task(&self) -> TaskKind {
        self.task
    }

    /// Joints of the template.
    pub fn joints(&self) -> usize {
        self.joints
    }

    /// The genes, in chromosome order.
    pub fn genes(&self) -> &[Gene] {
        &self.genes
    }

    /// Number of genes (fixed ones included).
    pub fn len(&self) -> usize {
        self.genes.len()
    }

    /// True for a space without genes (never, for a valid template).
    pub fn is_empty(&self) -> bool {
        self.genes.is_empty()
    }

    /// Indices of the genes the designer may change.
    pub fn free_indices(&self) -> Vec<usize> {
        (0..self.genes.len())
            .filter(|&i| self.genes[i].is_free())
            .collect()
    }

    /// Number of free genes.
    pub fn free_count(&self) -> usize {
        self.genes.iter().filter(|g| g.is_free()).count()
    }

    /// The fixed total length of a planar arm, if any.
    pub fn total_length(&self) -> Option<f64> {
        self.total_length
    }

    /// Failure-prone joints (0-based, sorted).
    pub fn failure_prone(&self) -> &[usize] {
        &self.failure_prone
    }

    /// Index of the named gene.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.genes.iter().position(|g| g.name == name)
    }

    fn index_or_err(&self, name: &str) -> Result<usize, GeneError> {
        self.index_of(name).ok_or_else(|| GeneError::UnknownGene {
            name: name.to_string(),
            joints: self.joints,
        })
    }

    /// Indices of `lo_j` and `hi_j` for a joint `j >= 1` (0-based).
    fn limit_pair(&self, j: usize) -> (usize, usize) {
        let lo = self
            .genes
            .iter()
            .position(|g| g.role == GeneRole::Lower(j))
            .expect("every joint but the first has a lower limit gene");
        (lo, lo + 1)
    }

    /// A chromosome drawn uniformly from the gene ranges, then repaired.
    pub fn sample_uniform(&self, rng: &mut ChaCha20Rng) -> Chromosome {
        let mut genes: Vec<f64> = self
            .genes
            .iter()
            .map(|g| match g.fixed {
                Some(v) => v,
                None => uniform(rng, g.lo, g.hi),
            })
            .collect();
        self.repair(&mut genes);
        Chromosome::new(genes)
    }

    /// Makes a gene vector valid, in place:
    ///
    /// 1. every gene is clamped to its range (a non-finite value becomes the
    ///    range's midpoint, `-0.0` becomes `0.0`); fixed genes get their value;
    /// 2. with a fixed total length, the free lengths are scaled to meet it (any
    ///    that leave their range are clamped and the rest rescaled);
    /// 3. per joint, `lo <= hi` (two free limits are swapped; a free limit is
    ///    moved to its fixed partner) and `hi - lo <= 2 pi` (two free limits
    ///    shrink symmetrically about their midpoint; a free limit moves toward
    ///    its fixed partner).
    ///
    /// The result lies in every range and is unchanged by a second repair.
    ///
    /// # Panics
    /// If `genes.len() != self.len()`.
    pub fn repair(&self, genes: &mut [f64]) {
        assert_eq!(genes.len(), self.genes.len(), "gene vector length");
        for (x, g) in genes.iter_mut().zip(&self.genes) {
            *x = match g.fixed {
                Some(v) => v,
                None if x.is_finite() => x.clamp(g.lo, g.hi) + 0.0,
                None => 0.5 * (g.lo + g.hi),
            };
        }
        if let Some(total) = self.total_length {
            self.repair_total_length(genes, total);
        }
        for j in 1..self.joints {
            let (l, h) = self.limit_pair(j);
            let (gl, gh) = (&self.genes[l], &self.genes[h]);
            let (mut x, mut y) = (genes[l], genes[h]);
            match (gl.is_free(), gh.is_free()) {
                (true, true) => {
                    if x > y {
                        std::mem::swap(&mut x, &mut y);
                    }
                    if y - x > TAU {
                        let mid = 0.5 * (x + y);
                        x = mid - PI;
                        y = (mid + PI).min(x + TAU);
                    }
                }
                (false, true) => y = y.clamp(x, (x + TAU).min(gh.hi)),
                (true, false) => x = x.clamp((y - TAU).max(gl.lo), y),
                (false, false) => {}
            }
            genes[l] = x;
            genes[h] = y;
        }
    }

    fn repair_total_length(&self, genes: &mut [f64], total: f64) {
        let lengths: Vec<usize> = (0..self.genes.len())
            .filter(|&i| matches!(self.genes[i].role, GeneRole::Length(_)))
            .collect();
        let fixed: f64 = lengths.iter().filter_map(|&i| self.genes[i].fixed).sum();
        let mut active: Vec<usize> = lengths
            .iter()
            .copied()
            .filter(|&i| self.genes[i].is_free())
            .collect();
        let mut pinned = 0.0;
        for _ in 0..=lengths.len() {
            if active.is_empty() {
                return;
            }
            let rest = total - fixed - pinned;
            let sum: f64 = active.iter().map(|&i| genes[i]).sum();
            if (sum - rest).abs() <= 1e-12 * total.max(1.0) {
                return;
            }
            for &i in &active {
                genes[i] = if sum > 0.0 {
                    genes[i] * (rest / sum)
                } else {
                    rest / active.len() as f64
                };
            }
            let mut clamped = false;
            active.retain(|&i| {
                let g = &self.genes[i];
                if genes[i] < g.lo || genes[i] > g.hi {
                    genes[i] = genes[i].clamp(g.lo, g.hi);
                    pinned += genes[i];
                    clamped = true;
                    false
                } else {
                    true
                }
            });
            if !clamped {
                return;
            }
        }
    }

    /// The robot of a gene vector (repaired first), with this space's
    /// failure-prone set.
    pub fn decode(&self, genes: &[f64]) -> Result<Robot, GeneError> {
        if genes.len() != self.genes.len() {
            return Err(GeneError::Count {
                expected: self.genes.len(),
                got: genes.len(),
            });
        }
        let mut x = genes.to_vec();
        self.repair(&mut x);
        let mut dh = vec![DhJoint::planar(0.0); self.joints];
        let mut lo = vec![0.0; self.joints];
        let mut hi = vec![0.0; self.joints];
        for (g, &v) in self.genes.iter().zip(&x) {
            match g.role {
                GeneRole::Alpha(j) => dh[j].alpha = v,
                GeneRole::Length(j) => dh[j].l = v,
                GeneRole::Offset(j) => dh[j].d = v,
                GeneRole::Lower(j) => lo[j] = v,
                GeneRole::Upper(j) => hi[j] = v,
            }
        }
        lo[0] = -hi[0];
        let limits = lo.iter().zip(&hi).map(|(&a, &b)| Arc::new(a, b)).collect();
        Ok(Robot::new(
            DhRobot::new(dh),
            self.task,
            limits,
            self.failure_prone.clone(),
        )?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{stream, Purpose};
    use proptest::prelude::*;

    fn planar3() -> GeneSpace {
        GeneSpace::new(3, TaskKind::PlanarPosition).unwrap()
    }

    #[test]
    fn gene_counts_are_5n_minus_1_spatial_and_3n_minus_1_planar() {
        assert_eq!(
            GeneSpace::new(4, TaskKind::SpatialPosition).unwrap().len(),
            19
        );
        assert_eq!(GeneSpace::new(7, TaskKind::SpatialPose).unwrap().len(), 34);
        assert_eq!(planar3().len(), 8);
        let names: Vec<_> = planar3().genes().iter().map(|g| g.name.clone()).collect();
        assert_eq!(
            names,
            [
                "joint[1].l",
                "joint[1].hi",
                "joint[2].l",
                "joint[2].lo",
                "joint[2].hi",
                "joint[3].l",
                "joint[3].lo",
                "joint[3].hi"
            ]
        );
    }

    #[test]
    fn decode_sets_lo1_to_minus_hi1() {
        let s = planar3();
        let r = s
            .decode(&[1.0, 0.5, 1.0, -1.0, 2.0, 1.0, 0.0, 0.0])
            .unwrap();
        assert_eq!(r.kinematics().lengths(), vec![1.0, 1.0, 1.0]);
        assert!((r.limits()[0].width() - 1.0).abs() < 1e-15);
        assert!(r.limits()[0].contains(-0.5) && r.limits()[0].contains(0.5));
        assert!((r.limits()[1].width() - 3.0).abs() < 1e-15);
        assert_eq!(r.limits()[2].width(), 0.0);
    }

    #[test]
    fn errors_name_the_gene_and_range() {
        let e = planar3().set_bounds("joint[2].l", -1.0, 1.0).unwrap_err();
        assert!(
            e.to_string().starts_with("joint[2].l: range [-1, 1]"),
            "{e}"
        );
        let e = planar3().fix("joint[2].alpha", 0.1).unwrap_err();
        assert!(
            e.to_string().starts_with("joint[2].alpha: no such gene"),
            "{e}"
        );
        let e = GeneSpace::new(4, TaskKind::SpatialPosition)
            .unwrap()
            .with_total_length(3.0)
            .unwrap_err();
        assert!(e.to_string().starts_with("total_length"), "{e}");
        let e = planar3()
            .fix("joint[2].lo", 1.0)
            .unwrap()
            .fix("joint[2].hi", 0.5)
            .unwrap_err();
        assert!(e.to_string().starts_with("joint[2].lo/.hi"), "{e}");
    }

    #[test]
    fn total_length_is_restored_by_rescaling() {
        let s = planar3().with_total_length(3.0).unwrap();
        let mut x = vec![1.0, 0.5, 2.0, 0.0, 1.0, 3.0, 0.0, 1.0];
        s.repair(&mut x);
        assert!((x[0] + x[2] + x[5] - 3.0).abs() < 1e-12);
        assert!((x[2] / x[0] - 2.0).abs() < 1e-12);
    }

    fn any_genes(n: usize) -> impl Strategy<Value = Vec<f64>> {
        proptest::collection::vec(
            prop_oneof![
                8 => -20.0f64..20.0,
                1 => Just(f64::NAN),
                1 => Just(-0.0),
            ],
            n,
        )
    }

    fn check_invariants(s: &GeneSpace, x: &[f64]) {
        for (g, &v) in s.genes().iter().zip(x) {
            match g.fixed {
                Some(f) => assert_eq!(v.to_bits(), f.to_bits(), "{}", g.name),
                None => assert!(v >= g.lo && v <= g.hi, "{} = {v}", g.name),
            }
        }
        for j in 1..s.joints() {
            let (l, h) = s.limit_pair(j);
            assert!(
                x[l] <= x[h] && x[h] - x[l] <= TAU,
                "joint {j}: {} {}",
                x[l],
                x[h]
            );
        }
        if let Some(t) = s.total_length() {
            let sum: f64 = s
                .genes()
                .iter()
                .zip(x)
                .filter(|(g, _)| matches!(g.role, GeneRole::Length(_)))
                .map(|(_, v)| v)
                .sum();
            assert!((sum - t).abs() < 1e-9, "total {sum}");
        }
        let mut again = x.to_vec();
        s.repair(&mut again);
        assert_eq!(
            again.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            "repair is idempotent"
        );
    }

    proptest! {
        #[test]
        fn repair_gives_valid_spatial_genes(x in any_genes(19)) {
            let s = GeneSpace::new(4, TaskKind::SpatialPosition).unwrap();
            let mut x = x;
            s.repair(&mut x);
            check_invariants(&s, &x);
            if let Err(e) = s.decode(&x) {
                prop_assert!(matches!(e, GeneError::Robot(RobotError::ZeroReach { .. })), "{}", e);
            }
        }

        #[test]
        fn repair_gives_valid_planar_genes_with_fixed_total_and_fixed_genes(
            x in any_genes(8), lo2 in -6.0f64..6.0, w in 0.0f64..TAU,
        ) {
            let s = planar3()
                .with_total_length(3.0).unwrap()
                .fix("joint[3].lo", lo2.min(6.0)).unwrap()
                .set_bounds("joint[2].lo", -3.0, 3.0).unwrap()
                .fix("joint[2].l", 0.5).unwrap();
            let mut x = x;
            s.repair(&mut x);
            check_invariants(&s, &x);
            prop_assert!(s.decode(&x).is_ok());
            let s2 = planar3().fix("joint[2].hi", (lo2 + w).min(TAU)).unwrap();
            let mut y = vec![0.0; 8];
            y.copy_from_slice(&x);
            s2.repair(&mut y);
            check_invariants(&s2, &y);
        }
    }

    #[test]
    fn uniform_samples_are_valid_and_cover_the_ranges() {
        let s = GeneSpace::new(4, TaskKind::SpatialPosition).unwrap();
        let mut rng = stream(3, 0, Purpose::Uniform);
        let (mut min, mut max) = (f64::MAX, f64::MIN);
        for _ in 0..500 {
            let c = s.sample_uniform(&mut rng);
            check_invariants(&s, &c.genes);
            min = min.min(c.genes[0]);
            max = max.max(c.genes[0]);
        }
        assert!(min < -1.5 && max > 1.5, "alpha_1 spans [{min}, {max}]");
    }
}
