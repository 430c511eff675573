//! Joint axes to a standard DH table by the common-normal construction.
//!
//! Input: each joint's axis as a line in the base frame at the zero
//! configuration (a point and a unit direction, the URDF's positive sense),
//! and the tool frame there. Frame `i - 1` has `z` along joint `i`'s axis;
//! frame `i`'s origin is where the common normal of axes `i` and `i + 1`
//! meets axis `i + 1`, and its `x` points along that normal, away from axis
//! `i`. The cases where the normal is not unique:
//!
//! - intersecting axes: the origin is the intersection, `x = z_{i-1} x z_i`;
//! - parallel axes: the normal through frame `i - 1`'s origin (so `d_i = 0`);
//! - coincident axes: frame `i` is frame `i - 1` turned by `alpha_i` (0 or pi).
//!
//! Frame 0 has its origin at the foot of the base origin on axis 1 and `x`
//! along the base `x` projected off axis 1 (base `y` when that vanishes), so a
//! URDF whose first axis is the base `z` through the origin has the base as
//! frame 0. Each row's `theta` offset is the angle from `x_{i-1}` to `x_i` at
//! the zero configuration: the model's angle is the URDF's plus it.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Below this a cross product's norm (sine of the angle between two axes)
/// means parallel, and a distance (metres) means zero. URDF numbers carry a
/// few digits; the rounding of composing their origins is near `1e-15`.
pub(crate) const EPS: f64 = 1e-9;

/// A joint axis: a point on it and its unit direction, in the base frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    pub p: Vector3<f64>,
    pub u: Vector3<f64>,
}

/// A DH frame in the base frame: origin and unit `x`, `z` (`y = z x x`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    pub o: Vector3<f64>,
    pub x: Vector3<f64>,
    pub z: Vector3<f64>,
}

impl Frame {
    /// The frame as a rigid motion (base from frame).
    pub fn isometry(&self) -> Isometry3<f64> {
        let y = self.z.cross(&self.x);
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[self.x, y, self.z]));
        Isometry3::from_parts(
            Translation3::from(self.o),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    /// `v` (a base-frame direction) in this frame's coordinates.
    fn local(&self, v: &Vector3<f64>) -> Vector3<f64> {
        let y = self.z.cross(&self.x);
        Vector3::new(v.dot(&self.x), v.dot(&y), v.dot(&self.z))
    }
}

/// One DH row relating two frames: `(theta offset, d, l, alpha)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Row {
    pub offset: f64,
    pub d: f64,
    pub l: f64,
    pub alpha: f64,
}

/// Frame 0 on `axis1` (see the module docs).
pub(crate) fn base_frame(axis1: &Line) -> Frame {
    let z = axis1.u;
    let o = axis1.p - axis1.p.dot(&z) * z;
    let mut x = Vector3::x() - z.x * z;
    if x.norm() < 1e-6 {
        x = Vector3::y() - z.y * z;
    }
    Frame {
        o,
        x: x.normalize(),
        z,
    }
}

/// Frame `i` from frame `i - 1` (on axis `a`) and axis `b` (joint `i + 1`).
pub(crate) fn next_frame(prev: &Frame, a: &Line, b: &Line) -> Frame {
    let c = a.u.cross(&b.u);
    let s = c.norm();
    let (o, x) = if s < EPS {
        // Parallel or coincident: the normal through the previous origin.
        let foot = b.p + (prev.o - b.p).dot(&b.u) * b.u;
        let v = foot - prev.o;
        let dist = v.norm();
        if dist < EPS {
            (prev.o, prev.x)
        } else {
            (foot, v / dist)
        }
    } else {
        // The closest points of the two lines.
        let r = a.p - b.p;
        let k = a.u.dot(&b.u);
        let (dd, e) = (a.u.dot(&r), b.u.dot(&r));
        let denom = 1.0 - k * k;
        let ta = (k * e - dd) / denom;
        let tb = (e - k * dd) / denom;
        let foot_a = a.p + ta * a.u;
        let foot_b = b.p + tb * b.u;
        let v = foot_b - foot_a;
        let dist = v.norm();
        if dist < EPS {
            (foot_b, c / s)
        } else {
            (foot_b, v / dist)
        }
    };
    Frame { o, x, z: b.u }
}

/// The row with `next = prev * Rz(offset) Tz(d) Tx(l) Rx(alpha)`, for a
/// `next` whose `x` is perpendicular to `prev`'s `z` and whose origin lies on
/// `prev`'s `z` line plus a multiple of that `x` (what [`next_frame`] builds).
pub(crate) fn row_between(prev: &Frame, next: &Frame) -> Row {
    let x = prev.local(&next.x);
    let offset = x.y.atan2(x.x);
    let delta = next.o - prev.o;
    let alpha = next
        .x
        .dot(&prev.z.cross(&next.z))
        .atan2(prev.z.dot(&next.z));
    Row {
        offset,
        d: delta.dot(&prev.z),
        l: delta.dot(&next.x),
        alpha,
    }
}

/// How far `next` is from being `prev * row` (metres plus radians): zero up
/// to rounding when the pair is a DH pair.
pub(crate) fn residual(prev: &Frame, next: &Frame, row: &Row) -> f64 {
    let built = prev.isometry()
        * Isometry3::rotation(Vector3::z() * row.offset)
        * Isometry3::translation(row.l, 0.0, row.d)
        * Isometry3::rotation(Vector3::x() * row.alpha);
    let want = next.isometry();
    (built.translation.vector - want.translation.vector).norm()
        + built.rotation.angle_to(&want.rotation)
}

/// The last row for a tool frame `tool` after frame `prev` (on the last
/// axis): the row that places only the tool point (`x` radial, `l >= 0`,
/// `alpha = 0`), and the row of the whole frame when the tool frame is a DH
/// frame `n` (its `x` perpendicular to the last axis, and along the normal
/// from it when the tool point is off the axis).
pub(crate) fn tool_row(prev: &Frame, tool: &Isometry3<f64>) -> (Row, Option<Row>) {
    let p = prev.local(&(tool.translation.vector - prev.o));
    let radial = p.x.hypot(p.y);
    let point_only = Row {
        offset: if radial < EPS { 0.0 } else { p.y.atan2(p.x) },
        d: p.z,
        l: if radial < EPS { 0.0 } else { radial },
        alpha: 0.0,
    };
    let x = prev.local(&(tool.rotation * Vector3::x()));
    let z = prev.local(&(tool.rotation * Vector3::z()));
    if x.z.abs() > EPS {
        return (point_only, None);
    }
    let l = p.x * x.x + p.y * x.y;
    if (p.x - l * x.x).hypot(p.y - l * x.y) > EPS {
        return (point_only, None);
    }
    let xn = Vector3::new(x.x, x.y, 0.0).normalize();
    let row = Row {
        offset: xn.y.atan2(xn.x),
        d: p.z,
        l,
        alpha: xn.dot(&Vector3::z().cross(&z)).atan2(z.z),
    };
    (point_only, Some(row))
}
