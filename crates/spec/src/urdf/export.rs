//! Export: the DH chain as revolute joints with its artificial limits.
//!
//! Standard DH, `T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(l_i) Rx(alpha_i)`, maps onto
//! URDF as: joint `i` rotates about its own `z` axis, and the constant part
//! `Tz(d_i) Tx(l_i) Rx(alpha_i)` of row `i` is the `origin` of the next joint
//! (`xyz = (l_i, 0, d_i)`, `rpy = (alpha_i, 0, 0)`), the last one leading to a
//! fixed `tool` frame: frame `n` of DESIGN.md section 1. The first joint's
//! origin is the base transform (identity, or a modified table's first row).
//! A joint with unrestricted limits is `continuous`; the others are
//! `revolute` with `lower`/`upper` in radians, chosen so that reading them
//! back (`Arc::new(lower, upper)`) gives the same arc to the bit where some
//! pair of floats does: always for an arc made from `[lo, hi]`.
//!
//! [`to_urdf`] writes a [`Robot`] (the designer's `best.urdf`): joint angles
//! are the model's, a robot file's `offset` folded into the limits, whose
//! turned arcs may have no such pair (then they come back a rounding error,
//! below `1e-14` rad, wider or narrower). [`to_urdf_spec`] writes a robot
//! file with its own joint angles and `[lo, hi]`, each offset the yaw of its
//! joint's origin, so that every robot file reads back to the bit. Links
//! carry no geometry or inertia (FTW designs kinematics only).

use crate::file::RobotFile;
use crate::validate::RobotSpec;
use ftw_workspace::{Arc, Robot};
use nalgebra::Isometry3;
use std::f64::consts::{PI, TAU};
use std::fmt::Write;

/// The URDF document of `robot`, named `name`.
pub fn to_urdf(robot: &Robot, name: &str) -> String {
    to_urdf_with_base(robot, &Isometry3::identity(), name)
}

/// The URDF document of `robot` behind the rigid motion `base` (the
/// [`RobotSpec::base`](crate::RobotSpec) of a modified table).
pub fn to_urdf_with_base(robot: &Robot, base: &Isometry3<f64>, name: &str) -> String {
    let zeros = vec![0.0; robot.dof()];
    write_chain(robot, robot.limits(), &zeros, base, name)
}

/// The URDF document of a robot file: joint angles as the file's (each
/// `offset` is a turn of the joint's frame, written as the `rpy` yaw of its
/// origin after a fixed `jointK_mount` joint that holds the previous row),
/// limits as the file's `[lo, hi]`. So reading it back gives the same limit
/// arcs to the bit as the file (`file` validated as `spec`), offsets
/// included. A planar row whose negative length validation turned around
/// (its joint angles moved by pi) is written as [`to_urdf_with_base`] does.
pub fn to_urdf_spec(spec: &RobotSpec, file: &RobotFile, name: &str) -> String {
    let robot = &spec.robot;
    let own: Vec<Arc> = file
        .joint
        .iter()
        .map(|j| match j.limits {
            Some([lo, hi]) => Arc::new(lo.to_radians(), hi.to_radians()),
            None => Arc::FULL,
        })
        .collect();
    let offsets: Vec<f64> = file
        .joint
        .iter()
        .map(|j| j.offset.unwrap_or(0.0).to_radians())
        .collect();
    // The file's arcs turned by the offsets must be the spec's, as
    // validation made them; else the rows were changed (a planar flip).
    let same = own.len() == robot.dof()
        && own
            .iter()
            .zip(&offsets)
            .zip(robot.limits())
            .all(|((a, &shift), want)| {
                let turned = if shift != 0.0 && !a.is_full() {
                    Arc::from_start_width(a.start() + shift, a.width())
                } else {
                    *a
                };
                turned == *want
            });
    if same {
        write_chain(robot, &own, &offsets, &spec.base, name)
    } else {
        to_urdf_with_base(robot, &spec.base, name)
    }
}

/// `(xyz, rpy)` of a rigid motion, negative zeros written as 0.0.
fn xyz_rpy(t: &Isometry3<f64>) -> ((f64, f64, f64), (f64, f64, f64)) {
    let v = t.translation.vector;
    let (r, p, y) = t.rotation.euler_angles();
    // `+ 0.0` turns a negative zero into 0.0.
    (
        (v.x + 0.0, v.y + 0.0, v.z + 0.0),
        (r + 0.0, p + 0.0, y + 0.0),
    )
}

/// The chain: joint `i` with limits `arcs[i]` in its own angle, turned by
/// `offsets[i]` (radians) before the model's row.
fn write_chain(
    robot: &Robot,
    arcs: &[Arc],
    offsets: &[f64],
    base: &Isometry3<f64>,
    name: &str,
) -> String {
    let mut s = String::new();
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;")
    };
    let origin = |s: &mut String, (x, y, z): (f64, f64, f64), (r, p, w): (f64, f64, f64)| {
        let _ = writeln!(
            s,
            "    <origin xyz=\"{x:?} {y:?} {z:?}\" rpy=\"{r:?} {p:?} {w:?}\"/>"
        );
    };
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<robot name=\"{}\">", esc(name));
    let _ = writeln!(s, "  <link name=\"base_link\"/>");
    let joints = robot.kinematics().joints();
    for (i, (a, &offset)) in arcs.iter().zip(offsets).enumerate() {
        let k = i + 1;
        let mut parent = if i == 0 {
            "base_link".to_string()
        } else {
            format!("link{i}")
        };
        // The constant part of the previous DH row (the base for joint 1),
        // as this joint's origin.
        let (xyz, rpy) = if i == 0 {
            xyz_rpy(base)
        } else {
            let p = &joints[i - 1];
            ((p.l, 0.0, p.d), (p.alpha, 0.0, 0.0))
        };
        let (xyz, rpy) = if offset == 0.0 {
            (xyz, rpy)
        } else {
            // The constant part in a fixed joint, the offset as the yaw of
            // this joint's origin: Rz(offset) Rz(q) = Rz(q + offset).
            let _ = writeln!(s, "  <link name=\"link{k}_mount\"/>");
            let _ = writeln!(s, "  <joint name=\"joint{k}_mount\" type=\"fixed\">");
            let _ = writeln!(s, "    <parent link=\"{parent}\"/>");
            let _ = writeln!(s, "    <child link=\"link{k}_mount\"/>");
            origin(&mut s, xyz, rpy);
            let _ = writeln!(s, "  </joint>");
            parent = format!("link{k}_mount");
            ((0.0, 0.0, 0.0), (0.0, 0.0, offset))
        };
        let kind = if a.is_full() {
            "continuous"
        } else {
            "revolute"
        };
        let _ = writeln!(s, "  <link name=\"link{k}\"/>");
        let _ = writeln!(s, "  <joint name=\"joint{k}\" type=\"{kind}\">");
        let _ = writeln!(s, "    <parent link=\"{parent}\"/>");
        let _ = writeln!(s, "    <child link=\"link{k}\"/>");
        origin(&mut s, xyz, rpy);
        let _ = writeln!(s, "    <axis xyz=\"0 0 1\"/>");
        if !a.is_full() {
            let (lo, hi) = limit_ends(*a);
            let _ = writeln!(
                s,
                "    <limit lower=\"{lo:?}\" upper=\"{hi:?}\" effort=\"0\" velocity=\"0\"/>"
            );
        }
        let _ = writeln!(s, "  </joint>");
    }
    if let Some(last) = joints.last() {
        let n = joints.len();
        let _ = writeln!(s, "  <link name=\"tool\"/>");
        let _ = writeln!(s, "  <joint name=\"tool_joint\" type=\"fixed\">");
        let _ = writeln!(s, "    <parent link=\"link{n}\"/>");
        let _ = writeln!(s, "    <child link=\"tool\"/>");
        origin(&mut s, (last.l, 0.0, last.d), (last.alpha, 0.0, 0.0));
        let _ = writeln!(s, "  </joint>");
    }
    let _ = writeln!(s, "</robot>");
    s
}

/// `(lower, upper)` with `Arc::new(lower, upper) == arc` bit for bit,
/// `lower` in `[-pi, pi)` where that allows: the arc as written, the upper
/// end moved by a few units in the last place, or the lower end (many arcs
/// come from `[lo, hi]` in degrees, whose `lo` is among those floats). None
/// found (an arc shifted by an offset can have no such pair): the nearest
/// ends, a width at most a rounding error off.
fn limit_ends(arc: Arc) -> (f64, f64) {
    let s = arc.start();
    let lower = if s >= PI { s - TAU } else { s };
    let step = |v: f64, k: i64| -> f64 {
        let bits = v.to_bits() as i64;
        // Floats of one sign are ordered as their bits; the sign flips the step.
        let k = if v < 0.0 { -k } else { k };
        f64::from_bits((bits + k) as u64)
    };
    let other = if s >= PI { s } else { s - TAU };
    for base in [lower, other] {
        for dl in (0..=64_i64).flat_map(|k| [k, -k]) {
            let lo = if dl == 0 { base } else { step(base, dl) };
            if lo == 0.0 && dl != 0 {
                continue;
            }
            let hi0 = lo + arc.width();
            for du in (0..=4_i64).flat_map(|k| [k, -k]) {
                let hi = if du == 0 { hi0 } else { step(hi0, du) };
                if hi >= lo && Arc::new(lo, hi) == arc {
                    return (lo, hi);
                }
            }
        }
    }
    (lower, lower + arc.width())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ftw_kinematics::{DhJoint, DhRobot, TaskKind};
    use ftw_workspace::Arc;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

    /// The numbers of attribute `key` on every line containing `tag`.
    fn attrs(doc: &str, tag: &str, key: &str) -> Vec<Vec<f64>> {
        doc.lines()
            .filter(|l| l.contains(tag))
            .filter_map(|l| {
                let start = l.find(&format!("{key}=\""))? + key.len() + 2;
                let end = start + l[start..].find('"')?;
                Some(
                    l[start..end]
                        .split_whitespace()
                        .map(|x| x.parse().unwrap())
                        .collect(),
                )
            })
            .collect()
    }

    #[test]
    fn urdf_chain_reproduces_the_dh_forward_kinematics() {
        let dh = DhRobot::new(vec![
            DhJoint {
                alpha: 1.4835,
                l: 0.5,
                d: -0.29,
            },
            DhJoint {
                alpha: -0.925,
                l: 0.48,
                d: 0.0,
            },
            DhJoint {
                alpha: -1.553,
                l: 0.76,
                d: 0.05,
            },
            DhJoint {
                alpha: 1.187,
                l: 0.95,
                d: 1.0,
            },
        ]);
        let limits = vec![
            Arc::new(-2.5, 2.5),
            Arc::FULL,
            Arc::new(-2.0, 2.3),
            Arc::new(3.0, 5.0),
        ];
        let robot = Robot::new(
            dh.clone(),
            TaskKind::SpatialPosition,
            limits,
            vec![0, 1, 2, 3],
        )
        .unwrap();
        let doc = to_urdf(&robot, "t1 <designed>");
        assert!(doc.contains("name=\"t1 &lt;designed&gt;\""));
        assert_eq!(doc.matches("type=\"continuous\"").count(), 1);
        let xyz = attrs(&doc, "<origin", "xyz");
        let rpy = attrs(&doc, "<origin", "rpy");
        assert_eq!(xyz.len(), 5);
        let theta = [0.3, -1.2, 2.0, 0.7];
        // URDF: T = prod_i origin_i * Rz(theta_i), then the tool origin.
        let origin = |k: usize| {
            Isometry3::from_parts(
                Translation3::new(xyz[k][0], xyz[k][1], xyz[k][2]),
                UnitQuaternion::from_euler_angles(rpy[k][0], rpy[k][1], rpy[k][2]),
            )
        };
        let mut t = Isometry3::identity();
        for (k, &q) in theta.iter().enumerate() {
            t = t * origin(k) * Isometry3::rotation(Vector3::z() * q);
        }
        t *= origin(4);
        let want = dh.forward(&theta);
        assert!((t.translation.vector - want.translation.vector).norm() < 1e-12);
        assert!(t.rotation.angle_to(&want.rotation) < 1e-12);
        // Limits: lower <= upper, within [-2 pi, 2 pi], the arc's width.
        let lim = attrs(&doc, "<limit", "lower");
        let up = attrs(&doc, "<limit", "upper");
        assert_eq!(lim.len(), 3);
        assert!((up[2][0] - lim[2][0] - 2.0).abs() < 1e-12);
    }

    /// Arcs as robot files without an offset make them (`[lo, hi]` in
    /// degrees) are written so that `Arc::new(lower, upper)` reads them back
    /// to the bit, where `lower + width` alone would not; arcs shifted by an
    /// offset come back within a rounding error of their width.
    #[test]
    fn limits_read_back_to_the_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(38);
        let (mut naive_misses, mut misses, mut shifted_misses) = (0, 0, 0);
        for _ in 0..10_000 {
            let lo: f64 = (rng.gen_range(-360.0..360.0_f64) * 100.0).round() / 100.0;
            let hi = (lo + rng.gen_range(0.0..359.0_f64)).min(360.0);
            let arc = Arc::new(lo.to_radians(), hi.to_radians());
            let (l, h) = limit_ends(arc);
            misses += usize::from(Arc::new(l, h) != arc);
            let s = arc.start();
            let naive = if s >= PI { s - TAU } else { s };
            naive_misses += usize::from(Arc::new(naive, naive + arc.width()) != arc);
            let shift = (rng.gen_range(-180.0..180.0_f64)).round().to_radians();
            let shifted = Arc::from_start_width(arc.start() + shift, arc.width());
            let (l, h) = limit_ends(shifted);
            let back = Arc::new(l, h);
            assert_eq!(back.start(), shifted.start());
            assert!((back.width() - shifted.width()).abs() < 4.0 * f64::EPSILON * TAU);
            shifted_misses += usize::from(back != shifted);
        }
        assert_eq!(misses, 0, "naive misses: {naive_misses}");
        assert!(naive_misses > 0);
        assert!(shifted_misses < 10_000);
    }
}
