//! URDF export of a designed arm: the DH chain as revolute joints with its
//! artificial limits.
//!
//! Standard DH, `T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(l_i) Rx(alpha_i)`, maps onto
//! URDF as: joint `i` rotates about its own `z` axis, and the constant part
//! `Tz(d_i) Tx(l_i) Rx(alpha_i)` of row `i` is the `origin` of the next joint
//! (`xyz = (l_i, 0, d_i)`, `rpy = (alpha_i, 0, 0)`), the last one leading to a
//! fixed `tool` frame: frame `n` of DESIGN.md section 1. A joint with
//! unrestricted limits is `continuous`; the others are `revolute` with
//! `lower`/`upper` in radians. Links carry no geometry or inertia (FTW designs
//! kinematics only).

use ftw_workspace::Robot;
use std::fmt::Write;

/// The URDF document of `robot`, named `name`.
pub fn to_urdf(robot: &Robot, name: &str) -> String {
    let mut s = String::new();
    let esc = |t: &str| {
        t.replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace('"', "&quot;")
    };
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(s, "<robot name=\"{}\">", esc(name));
    let _ = writeln!(s, "  <link name=\"base_link\"/>");
    let joints = robot.kinematics().joints();
    for (i, a) in robot.limits().iter().enumerate() {
        let parent = if i == 0 {
            "base_link".to_string()
        } else {
            format!("link{i}")
        };
        // The constant part of the previous DH row, as this joint's origin.
        let (xyz, rpy) = if i == 0 {
            ((0.0, 0.0, 0.0), 0.0)
        } else {
            let p = &joints[i - 1];
            ((p.l, 0.0, p.d), p.alpha)
        };
        let kind = if a.is_full() {
            "continuous"
        } else {
            "revolute"
        };
        let _ = writeln!(s, "  <link name=\"link{}\"/>", i + 1);
        let _ = writeln!(s, "  <joint name=\"joint{}\" type=\"{kind}\">", i + 1);
        let _ = writeln!(s, "    <parent link=\"{parent}\"/>");
        let _ = writeln!(s, "    <child link=\"link{}\"/>", i + 1);
        let _ = writeln!(
            s,
            "    <origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} 0.0 0.0\"/>",
            xyz.0, xyz.1, xyz.2, rpy
        );
        let _ = writeln!(s, "    <axis xyz=\"0 0 1\"/>");
        if !a.is_full() {
            // The arc [start, start + width] as lower <= upper within [-2 pi, 2 pi].
            let mut lo = ftw_workspace::arc::wrap_signed(a.start());
            let mut hi = lo + a.width();
            if hi > std::f64::consts::TAU {
                lo -= std::f64::consts::TAU;
                hi -= std::f64::consts::TAU;
            }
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
        let _ = writeln!(
            s,
            "    <origin xyz=\"{:?} 0.0 {:?}\" rpy=\"{:?} 0.0 0.0\"/>",
            last.l, last.d, last.alpha
        );
        let _ = writeln!(s, "  </joint>");
    }
    let _ = writeln!(s, "</robot>");
    s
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
}
