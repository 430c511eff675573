//! The arm a robot's joints act as: coaxial groups merged into one joint, a
//! last joint that moves nothing removed (DESIGN.md section 2).
//!
//! # Why the estimator reduces first
//!
//! Row `k` with `sin alpha_k = 0` and `l_k = 0` is `Rz(theta_k) Tz(d_k)
//! Rx(0 or pi)`, so joints `k` and `k + 1` turn about one axis and act through
//! `phi = theta_k + s theta_{k+1}` alone (`s = cos alpha_k = +-1`):
//!
//! `Rz(theta_k) Tz(d_k) Rx(alpha_k) Rz(theta_{k+1}) Tz(d_{k+1}) Tx(l_{k+1}) Rx(alpha_{k+1})
//!  = Rz(phi) Tz(d_k + s d_{k+1}) Tx(l_{k+1}) Rx(alpha_{k+1} + alpha_k)`
//!
//! (`Rx(pi)` reverses `z`: `Rx(pi) Rz(t) = Rz(-t) Rx(pi)`, `Rx(pi) Tz(d) =
//! Tz(-d) Rx(pi)`). Every configuration of the group with the same `phi` has
//! the same forward kinematics, so for the sets of DESIGN.md section 2:
//!
//! - before a failure the group reaches exactly the angles `phi` of the
//!   Minkowski sum `A_k + s A_{k+1}` of its limits (condition C1);
//! - a locked member locks only itself, and the other members, released to
//!   the full circle, still give every `phi`: C2 of a member holds exactly
//!   where the point is reachable at all, so members leave the failure-prone
//!   set;
//! - C2 of any other joint asks the projection of the unrestricted pre-image,
//!   which is the merged arm's (the members split `phi` in every way).
//!
//! For a position task a last row with `l_n = 0` leaves the end effector at
//! `o_{n-1} + d_n z_{n-1}` whatever `theta_n` is: the joint moves nothing, so
//! its limit constrains nothing and its failure costs nothing. It is removed
//! and `d_n` absorbed into row `n - 1`: the vector `(l, -sin(alpha) d_n, d +
//! cos(alpha) d_n)` that row then carries is the row `(alpha, hypot(l, sin
//! alpha d_n), d + cos alpha d_n)` turned by `delta = atan2(-sin alpha d_n,
//! l)` about its axis, a shift of that joint's angle and limit.
//!
//! The reduced arm also has every link length non-negative (a negative `l`
//! is the positive one with the joint turned by `pi`,
//! [`flip_negative_lengths`]), so the two ways published tables write such a
//! row give the estimator the same arm.
//!
//! The merged arm is exact by construction and has fewer degrees of
//! redundancy: what the sampled sweeps of the pre-image solvers would have to
//! find (a joint moving only by its partner, a projection that is the whole
//! circle), the reduction knows. Arms left without redundancy (`DOR = 0`,
//! [`crate::finite`]) have a finite pre-image; arms with fewer joints than the
//! task's dimension reach a set of zero volume. A pair that is only nearly
//! coaxial (more than [`COAXIAL_TOL`] from it) stays as it is, on the solvers'
//! general path, which must be continuous with the reduced one
//! (docs/validation.md section 7).

use crate::arc::Arc;
use crate::robot::Robot;
use ftw_kinematics::{DhJoint, DhRobot};

/// `|sin alpha_k|` and `|l_k| / R` at or below which row `k` makes joints `k`
/// and `k + 1` coaxial, and `|l_n| / R` at or below which the last joint of a
/// position task moves nothing: rounding of a table that means exactly zero
/// (a twist of 180 degrees converted to radians has `sin` of about 1e-16).
pub const COAXIAL_TOL: f64 = 1e-12;

/// Configurations at which [`thin`] measures the rank of the task Jacobian.
const RANK_CONFIGS: usize = 24;
/// Singular value of the task Jacobian (position rows in units of the
/// reach, orientation rows in radians) at or below which it counts as zero.
const RANK_TOL: f64 = 1e-9;

/// Why a robot reaches a set of task points without volume, if it does: the
/// arm its joints act as has fewer joints than the task has dimensions, or
/// its task Jacobian has rank below the task's dimension at every one of
/// [`RANK_CONFIGS`] fixed configurations (its joints span fewer directions
/// everywhere, e.g. a 7-joint 6D arm whose elbow axis is made coaxial with a
/// roll axis through the wrist centre: the shoulder-to-wrist distance is
/// fixed). Such an arm has `S_0max = S_F = 0` exactly, and no grid point is
/// solved.
pub fn thin(robot: &Robot) -> Option<String> {
    let m = robot.task().dimension();
    let acting = Reduction::of(robot).map_or(robot.dof(), |r| r.groups.len());
    if acting < m {
        return Some(format!(
            "the arm acts as {acting} joints, fewer than the {m} dimensions of its task: \
             what it reaches has no volume (S_0max = 0)"
        ));
    }
    (span(robot) <= RANK_TOL).then(|| {
        format!(
            "the joints span fewer than the {m} dimensions of the task anywhere: \
             what the arm reaches has no volume (S_0max = 0)"
        )
    })
}

/// How well the joints span the task: the largest over [`RANK_CONFIGS`]
/// fixed configurations of the `m`-th singular value of the task Jacobian
/// (position rows in units of the reach, orientation rows in radians)
/// over its first. 0 for a [`thin`] arm; small (below [`NEARLY_THIN`]) for
/// an arm within a small tilt of one, whose workspace has almost no volume.
pub fn span(robot: &Robot) -> f64 {
    let m = robot.task().dimension();
    let kin = robot.kinematics();
    let n = robot.dof();
    let scale = 1.0 / robot.reach();
    let position_rows = if robot.task().is_planar() { 2 } else { 3 };
    (0..RANK_CONFIGS)
        .map(|k| {
            let theta = crate::curve::fixed_configuration(k, n);
            let mut jac = kin.task_jacobian(robot.task(), &theta);
            for r in 0..position_rows {
                jac.row_mut(r).scale_mut(scale);
            }
            let mut sv: Vec<f64> = jac.singular_values().iter().copied().collect();
            sv.sort_by(|a, b| b.total_cmp(a));
            match (sv.first(), sv.get(m - 1)) {
                (Some(&first), Some(&mth)) if first > 0.0 => mth / first,
                _ => 0.0,
            }
        })
        .fold(0.0, f64::max)
}

/// [`span`] below which an arm counts as nearly thin (a near-coaxial pair
/// or near-concurrent axes within about 0.05 degree of a [`thin`] arm): the
/// pre-image solvers may find no well-posed sub-problem for it, and say so.
pub const NEARLY_THIN: f64 = 1e-3;

/// A robot's joints as the arm they act as (module notes): which original
/// joints each joint of the reduced arm stands for, and the reduced arm.
#[derive(Debug, Clone, PartialEq)]
pub struct Reduction {
    /// For each joint of the reduced arm, the original joints (0-based) it
    /// stands for, with the sign of each in the merged angle.
    groups: Vec<Vec<(usize, f64)>>,
    /// Original joints that move nothing (removed).
    idle: Vec<usize>,
    /// The reduced arm's rows and limits.
    rows: Vec<DhJoint>,
    limits: Vec<Arc>,
    /// The reduced arm's failure-prone joints: the groups of one failure-prone member.
    failure_prone: Vec<usize>,
}

/// One joint of the reduced arm while it is built.
#[derive(Debug, Clone)]
struct Unit {
    row: DhJoint,
    limit: Arc,
    members: Vec<(usize, f64)>,
}

impl Reduction {
    /// The reduction of `robot`, or `None` when every joint acts on its own
    /// (then the robot is its own reduced arm).
    pub fn of(robot: &Robot) -> Option<Reduction> {
        let reach = robot.reach();
        let tol = COAXIAL_TOL * reach;
        let mut units: Vec<Unit> = robot
            .kinematics()
            .joints()
            .iter()
            .zip(robot.limits())
            .enumerate()
            .map(|(i, (row, &limit))| Unit {
                row: *row,
                limit,
                members: vec![(i, 1.0)],
            })
            .collect();
        let mut idle = Vec::new();
        let position = !robot.task().has_orientation();
        loop {
            if position && units.len() > 1 && units[units.len() - 1].row.l.abs() <= tol {
                let last = units.pop().expect("at least two units");
                idle.extend(last.members.iter().map(|&(j, _)| j));
                absorb_offset(units.last_mut().expect("one left"), last.row.d);
                continue;
            }
            if let Some(k) = (0..units.len().saturating_sub(1)).find(|&k| {
                units[k].row.alpha.sin().abs() <= COAXIAL_TOL && units[k].row.l.abs() <= tol
            }) {
                let next = units.remove(k + 1);
                merge(&mut units[k], next);
                continue;
            }
            break;
        }
        let flipped = flip_negative_lengths(&mut units, position);
        if idle.is_empty() && units.len() == robot.dof() && !flipped {
            return None;
        }
        idle.sort_unstable();
        let mut r = Reduction {
            groups: units.iter().map(|u| u.members.clone()).collect(),
            idle,
            rows: units.iter().map(|u| u.row).collect(),
            limits: units.iter().map(|u| u.limit).collect(),
            failure_prone: Vec::new(),
        };
        r.failure_prone = r.failure_prone_of(robot.failure_prone());
        Some(r)
    }

    /// The reduced arm as an estimator input (its degree of redundancy may
    /// be 0 or negative: the check of [`Robot::new`] is the original's).
    pub fn robot(&self, original: &Robot) -> Robot {
        Robot::reduced(
            DhRobot::new(self.rows.clone()),
            original.task(),
            self.limits.clone(),
            self.failure_prone.clone(),
        )
    }

    /// The reduced arm's failure-prone joints for the original's `set`
    /// (0-based, any subset): the joints that stand for one joint of `set`
    /// alone (a member of a group and an idle joint fail at no cost).
    pub fn failure_prone_of(&self, set: &[usize]) -> Vec<usize> {
        self.groups
            .iter()
            .enumerate()
            .filter(|(_, g)| g.len() == 1 && set.contains(&g[0].0))
            .map(|(k, _)| k)
            .collect()
    }

    /// For each joint of the reduced arm, the original joints (0-based) it
    /// stands for and the sign of each in its angle.
    pub fn groups(&self) -> &[Vec<(usize, f64)>] {
        &self.groups
    }

    /// The original joints (0-based) that move nothing.
    pub fn idle(&self) -> &[usize] {
        &self.idle
    }

    /// One line per merged group and per idle joint, joints 1-based, e.g.
    /// `joints 1-2 are coaxial: they act as one joint (theta_1 + theta_2)`.
    pub fn describe(&self) -> Vec<String> {
        let mut out = Vec::new();
        for g in self.groups.iter().filter(|g| g.len() > 1) {
            let names: Vec<String> = g.iter().map(|(j, _)| (j + 1).to_string()).collect();
            let sum: Vec<String> = g
                .iter()
                .enumerate()
                .map(|(k, &(j, s))| {
                    let sign = match (k, s < 0.0) {
                        (0, _) => "",
                        (_, true) => " - ",
                        (_, false) => " + ",
                    };
                    format!("{sign}theta_{}", j + 1)
                })
                .collect();
            out.push(format!(
                "joints {} are coaxial: they act as one joint ({})",
                names.join("-"),
                sum.concat()
            ));
        }
        for &j in &self.idle {
            out.push(format!(
                "joint {} moves nothing (l = 0 on the last row of a position task): \
                 its limit and its failure change nothing",
                j + 1
            ));
        }
        out
    }
}

/// Merges `next` (the unit after `unit`, which row `unit.row` makes coaxial
/// with it) into `unit` (module notes): the angle `phi + s phi_next`, the
/// limit the Minkowski sum `A + s A_next`, the row `(alpha_next + alpha,
/// l_next, d + s d_next)`.
fn merge(unit: &mut Unit, next: Unit) {
    let s = if unit.row.alpha.cos() >= 0.0 {
        1.0
    } else {
        -1.0
    };
    unit.limit = minkowski_sum(unit.limit, next.limit, s);
    unit.members
        .extend(next.members.iter().map(|&(j, sj)| (j, s * sj)));
    let flip = if s < 0.0 { std::f64::consts::PI } else { 0.0 };
    unit.row = DhJoint {
        alpha: next.row.alpha + flip,
        l: next.row.l,
        d: unit.row.d + s * next.row.d,
    };
}

/// `a + s b` for `s = +-1`: the arc of the angles `x + s y`, `x in a`,
/// `y in b`, of width `|a| + |b|` (the full circle from `2 pi` on).
pub fn minkowski_sum(a: Arc, b: Arc, s: f64) -> Arc {
    if a.is_full() || b.is_full() {
        return Arc::FULL;
    }
    let start = if s > 0.0 {
        a.start() + b.start()
    } else {
        a.start() - b.end()
    };
    Arc::from_start_width(start, a.width() + b.width())
}

/// Makes every link length non-negative, as the same arm: `Rz(theta) Tz(d)
/// Tx(-l) Rx(alpha) = Rz(theta + pi) Tz(d) Tx(l) Rx(-alpha) Rz(-pi)`, so row
/// `k` with `l_k < 0` becomes `(-alpha_k, -l_k, d_k)` with joint `k`'s angle
/// (and limit) turned by `pi` and joint `k + 1`'s by `-pi`. A last row is
/// flipped for a position task only (its `Rz(-pi)` and its twist then move
/// nothing that counts); for a pose task they would turn the end frame. So a
/// table that writes a length negative and one that writes it positive
/// with the angle offset of `pi` are the same estimator input (to the
/// rounding of the limits' shift). Returns whether a row was flipped.
fn flip_negative_lengths(units: &mut [Unit], position: bool) -> bool {
    let n = units.len();
    let mut flipped = false;
    for k in 0..n {
        let last = k + 1 == n;
        if units[k].row.l >= 0.0 || (last && !position) {
            continue;
        }
        flipped = true;
        let u = &mut units[k];
        u.row.l = -u.row.l;
        if !last {
            u.row.alpha = -u.row.alpha;
        }
        u.limit = turned(u.limit, std::f64::consts::PI);
        if !last {
            let next = &mut units[k + 1];
            next.limit = turned(next.limit, -std::f64::consts::PI);
        }
    }
    flipped
}

/// `limit` turned by `delta` (the full circle stays).
fn turned(limit: Arc, delta: f64) -> Arc {
    if limit.is_full() {
        limit
    } else {
        Arc::from_start_width(limit.start() + delta, limit.width())
    }
}

/// Row `unit` followed by an idle last row of offset `d_n` (module notes):
/// `(alpha, hypot(l, sin alpha d_n), d + cos alpha d_n)`, the angle shifted by
/// `delta = atan2(-sin alpha d_n, l)`.
fn absorb_offset(unit: &mut Unit, d_n: f64) {
    let DhJoint { alpha, l, d } = unit.row;
    let (sa, ca) = alpha.sin_cos();
    let delta = (-sa * d_n).atan2(l);
    unit.row = DhJoint {
        alpha,
        l: l.hypot(sa * d_n),
        d: d + ca * d_n,
    };
    unit.limit = turned(unit.limit, delta);
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::TaskKind;
    use nalgebra::Vector3;
    use std::f64::consts::PI;

    fn robot(task: TaskKind, rows: &[(f64, f64, f64)], limits: Vec<Arc>) -> Robot {
        let n = rows.len();
        Robot::new(
            DhRobot::new(
                rows.iter()
                    .map(|&(a, l, d)| DhJoint {
                        alpha: a.to_radians(),
                        l,
                        d,
                    })
                    .collect(),
            ),
            task,
            limits,
            Robot::all_joints(n),
        )
        .expect("valid robot")
    }

    /// The merged angle of each group from a configuration of the original.
    fn merged(r: &Reduction, theta: &[f64], deltas: &[f64]) -> Vec<f64> {
        r.groups()
            .iter()
            .zip(deltas)
            .map(|(g, d)| g.iter().map(|&(j, s)| s * theta[j]).sum::<f64>() + d)
            .collect()
    }

    #[test]
    fn coaxial_rows_merge_and_keep_the_forward_kinematics() {
        // Joints 1-2 coaxial (alpha 0) and 3-4 (alpha 180): a 5R arm that acts as 3R.
        let limits = vec![
            Arc::new(-1.0, 1.0),
            Arc::new(0.0, 0.5),
            Arc::new(-0.2, 0.3),
            Arc::new(1.0, 1.5),
            Arc::FULL,
        ];
        let arm = robot(
            TaskKind::SpatialPosition,
            &[
                (0.0, 0.0, 0.3),
                (45.0, 0.5, 0.8),
                (180.0, 0.0, -0.2),
                (60.0, 0.4, 0.1),
                (-70.0, 0.9, -0.4),
            ],
            limits,
        );
        let r = Reduction::of(&arm).expect("reduces");
        assert_eq!(
            r.groups(),
            &[
                vec![(0, 1.0), (1, 1.0)],
                vec![(2, 1.0), (3, -1.0)],
                vec![(4, 1.0)]
            ]
        );
        let reduced = r.robot(&arm);
        assert_eq!(reduced.dof(), 3);
        assert!(reduced.failure_prone() == [2]);
        // The Minkowski sums: [-1, 1.5] and [-0.2 - 1.5, 0.3 - 1.0].
        assert!((reduced.limits()[0].width() - 2.5).abs() < 1e-12);
        assert!((reduced.limits()[1].width() - 1.0).abs() < 1e-12);
        assert!(reduced.limits()[1].contains(-1.2) && !reduced.limits()[1].contains(-1.8));
        for k in 0..20 {
            let theta: Vec<f64> = (0..5)
                .map(|j| ((k * 7 + j * 3) as f64).sin() * 3.0)
                .collect();
            let p = arm.kinematics().forward(&theta);
            let q = reduced.kinematics().forward(&merged(&r, &theta, &[0.0; 3]));
            assert!((p.translation.vector - q.translation.vector).norm() < 1e-12);
            assert!(p.rotation.angle_to(&q.rotation) < 1e-12);
        }
    }

    #[test]
    fn an_idle_last_joint_is_removed_with_its_offset_absorbed() {
        let arm = robot(
            TaskKind::SpatialPosition,
            &[
                (85.0, 0.5, -0.29),
                (-53.0, 0.48, 0.0),
                (-89.0, 0.76, 0.05),
                (68.0, 0.95, 1.0),
                (30.0, 0.0, 0.35),
            ],
            vec![
                Arc::FULL,
                Arc::new(-1.0, 0.5),
                Arc::FULL,
                Arc::new(0.2, 1.2),
                Arc::new(0.0, 0.1),
            ],
        );
        let r = Reduction::of(&arm).expect("reduces");
        assert_eq!(r.idle(), &[4]);
        let reduced = r.robot(&arm);
        assert_eq!(reduced.dof(), 4);
        assert_eq!(reduced.failure_prone(), &[0, 1, 2, 3]);
        let (sa, _) = 68f64.to_radians().sin_cos();
        let delta = (-sa * 0.35).atan2(0.95);
        for k in 0..20 {
            let theta: Vec<f64> = (0..5)
                .map(|j| ((k * 5 + j * 11) as f64).cos() * 3.0)
                .collect();
            let p = arm.kinematics().forward(&theta).translation.vector;
            let mut t4: Vec<f64> = theta[..4].to_vec();
            t4[3] += delta;
            let q = reduced.kinematics().forward(&t4).translation.vector;
            assert!((p - q).norm() < 1e-12, "{p} vs {q}");
            // The limit moved with the angle.
            assert_eq!(
                arm.limits()[3].contains(theta[3]),
                reduced.limits()[3].contains(t4[3])
            );
        }
        let _ = Vector3::<f64>::zeros();
    }

    #[test]
    fn generic_arms_do_not_reduce_and_pose_tasks_keep_their_last_joint() {
        let t1 = robot(
            TaskKind::SpatialPosition,
            &[
                (85.0, 0.5, -0.29),
                (-53.0, 0.48, 0.0),
                (-89.0, 0.76, 0.05),
                (68.0, 0.95, 1.0),
            ],
            vec![Arc::FULL; 4],
        );
        assert!(Reduction::of(&t1).is_none());
        // A spherical wrist ends in l = 0: for a pose task it moves the orientation.
        let rows = [
            (90.0, 0.0, 0.3),
            (-90.0, 0.5, 0.0),
            (90.0, 0.0, 0.0),
            (-90.0, 0.4, 0.0),
            (90.0, 0.0, 0.0),
            (-90.0, 0.0, 0.0),
            (0.0, 0.0, 0.1),
        ];
        assert!(Reduction::of(&robot(TaskKind::SpatialPose, &rows, vec![Arc::FULL; 7])).is_none());
    }

    #[test]
    fn negative_lengths_are_flipped_as_the_same_arm() {
        let rows = [
            (40.0, -0.3, 0.2),
            (-70.0, 0.5, -0.1),
            (25.0, -0.6, 0.3),
            (60.0, -0.4, 0.2),
        ];
        for task in [TaskKind::SpatialPosition, TaskKind::SpatialPose] {
            let rows: Vec<_> = if task == TaskKind::SpatialPose {
                let mut r = rows.to_vec();
                r.extend([(30.0, 0.2, 0.1), (-80.0, 0.3, 0.0), (50.0, -0.1, 0.1)]);
                r
            } else {
                rows.to_vec()
            };
            let n = rows.len();
            let limits: Vec<Arc> = (0..n)
                .map(|j| Arc::new(-1.0 + 0.1 * j as f64, 1.5))
                .collect();
            let arm = robot(task, &rows, limits.clone());
            let reduced = Reduction::of(&arm).expect("flips").robot(&arm);
            let flip: Vec<bool> = rows
                .iter()
                .enumerate()
                .map(|(k, r)| r.1 < 0.0 && (k + 1 < n || task == TaskKind::SpatialPosition))
                .collect();
            assert!(reduced
                .kinematics()
                .joints()
                .iter()
                .zip(&flip)
                .all(|(j, &f)| !f || j.l > 0.0));
            for k in 0..20 {
                let theta: Vec<f64> = (0..n)
                    .map(|j| ((k * 3 + j * 7) as f64).sin() * 3.0)
                    .collect();
                let mut t: Vec<f64> = theta.clone();
                for j in 0..n {
                    if flip[j] {
                        t[j] += PI;
                        if j + 1 < n {
                            t[j + 1] -= PI;
                        }
                    }
                }
                let p = arm.kinematics().forward(&theta);
                let q = reduced.kinematics().forward(&t);
                assert!((p.translation.vector - q.translation.vector).norm() < 1e-12);
                if task == TaskKind::SpatialPose {
                    assert!(p.rotation.angle_to(&q.rotation) < 1e-12);
                }
                for j in 0..n {
                    assert_eq!(
                        limits[j].contains(theta[j]),
                        reduced.limits()[j].contains(t[j]),
                        "joint {j} at {}",
                        theta[j]
                    );
                }
            }
        }
    }

    #[test]
    fn minkowski_sums_wrap_and_saturate() {
        let a = Arc::new(PI - 0.1, PI + 0.1);
        let b = Arc::new(0.0, 0.2);
        let s = minkowski_sum(a, b, 1.0);
        assert!(s.contains(PI + 0.25) && !s.contains(PI + 0.35) && !s.contains(PI - 0.15));
        let d = minkowski_sum(a, b, -1.0);
        assert!(d.contains(PI - 0.25) && !d.contains(PI + 0.15));
        assert!(minkowski_sum(Arc::new(0.0, 4.0), Arc::new(0.0, 3.0), 1.0).is_full());
        let held = minkowski_sum(Arc::point(1.0), Arc::point(0.5), -1.0);
        assert_eq!(held.width(), 0.0);
        assert!((held.start() - 0.5).abs() < 1e-15);
    }

    #[test]
    fn the_description_names_the_joints_one_based() {
        let arm = robot(
            TaskKind::PlanarPosition,
            &[
                (0.0, 0.5, 0.0),
                (0.0, 0.0, 0.0),
                (0.0, 1.0, 0.0),
                (0.0, 0.0, 0.0),
            ],
            vec![Arc::FULL; 4],
        );
        let r = Reduction::of(&arm).expect("reduces");
        assert_eq!(
            r.describe(),
            vec![
                "joints 2-3 are coaxial: they act as one joint (theta_2 + theta_3)".to_string(),
                "joint 4 moves nothing (l = 0 on the last row of a position task): its limit \
                 and its failure change nothing"
                    .to_string()
            ]
        );
    }
}
