//! The product form `T(theta) = L_0 Rz(theta_1) L_1 ... Rz(theta_6) L_6` that every
//! step works on: the joint rotation `Rz`, forward kinematics, the geometric Jacobian
//! and the division of lengths by the chain's scale.
//!
//! The solver never converts a chain to DH parameters (module documentation of
//! `ik6r`): these few functions of the links are all it needs of the geometry.

use nalgebra::{Isometry3, Matrix6, Translation3, Vector3};

/// `Rz(theta)`, the rotation of a joint about its `z` axis.
pub(super) fn rz(theta: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * theta)
}

/// `iso` with its translation divided by `scale`.
pub(super) fn scaled_iso(iso: &Isometry3<f64>, scale: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(iso.translation.vector / scale),
        iso.rotation,
    )
}

/// Forward kinematics of a product-form chain and its geometric Jacobian `[v; omega]`.
pub(super) fn fk_jacobian(
    links: &[Isometry3<f64>; 7],
    theta: &[f64; 6],
) -> (Isometry3<f64>, Matrix6<f64>) {
    let mut frame = links[0];
    let mut axes = [(Vector3::zeros(), Vector3::zeros()); 6];
    for i in 0..6 {
        axes[i] = (frame.translation.vector, frame.rotation * Vector3::z());
        frame = frame * rz(theta[i]) * links[i + 1];
    }
    let p = frame.translation.vector;
    let mut jac = Matrix6::zeros();
    for (i, (o, z)) in axes.iter().enumerate() {
        let v = z.cross(&(p - o));
        jac.fixed_view_mut::<3, 1>(0, i).copy_from(&v);
        jac.fixed_view_mut::<3, 1>(3, i).copy_from(z);
    }
    (frame, jac)
}

/// `T(theta) = L_0 Rz(theta_1) L_1 ... Rz(theta_6) L_6`.
pub(super) fn forward_links(links: &[Isometry3<f64>; 7], theta: &[f64; 6]) -> Isometry3<f64> {
    let mut frame = links[0];
    for i in 0..6 {
        frame = frame * rz(theta[i]) * links[i + 1];
    }
    frame
}
