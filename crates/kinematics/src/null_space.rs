//! Null spaces of task Jacobians: the directions of self-motion, `J(theta) theta_dot = 0`.
//!
//! For one degree of redundancy (`J` is `m x (m+1)`) the null space is spanned by the
//! generalized cross product of the rows of `J`, [`null_vector`]. It is left
//! unnormalized on purpose: its components are polynomials in the entries of `J`, so
//! they are smooth along a self-motion manifold, keep one orientation (no sign flips
//! from normalization or SVD), and their zeros are the critical points of `theta_i` in
//! the boundary condition "`n_i = 0` with `theta_i` at a limit" (DESIGN.md section 2).
//! For any degree of redundancy [`null_space_basis`] gives an orthonormal basis by SVD.

use nalgebra::{DMatrix, DVector};

/// The null vector of an `m x (m+1)` matrix `J`: the generalized cross product of its
/// rows, by cofactor expansion,
///
/// `n_i = (-1)^i det(J with column i removed)`, `i = 0..=m` (0-based).
///
/// Not normalized: `|n| = sqrt(det(J J^T))` (Cauchy-Binet), the [`manipulability`], so
/// `n = 0` exactly when `J` is rank deficient. Properties: `J n = 0`, and
/// `det([n^T; J]) = |n|^2 >= 0`, i.e. `n` completes the rows of `J` to a positively
/// oriented basis. For `m = 2` it is the cross product of the two rows.
///
/// Returns `None` if `J` is not `m x (m+1)`.
pub fn null_vector(j: &DMatrix<f64>) -> Option<DVector<f64>> {
    let m = j.nrows();
    if j.ncols() != m + 1 {
        return None;
    }
    Some(DVector::from_fn(m + 1, |i, _| {
        let minor = j.clone().remove_column(i).determinant();
        if i % 2 == 0 {
            minor
        } else {
            -minor
        }
    }))
}

/// The [`null_vector`] scaled to unit length, `n / |n|`.
///
/// Returns `None` if `J` is not `m x (m+1)` or if `n = 0` (`J` rank deficient). Near a
/// singularity the direction is ill-conditioned; test [`is_singular`] first.
pub fn unit_null_vector(j: &DMatrix<f64>) -> Option<DVector<f64>> {
    null_vector(j)?.try_normalize(0.0)
}

/// An orthonormal basis of the null space of an `m x n` matrix `J`, as the columns of
/// an `n x k` matrix `N` with `J N = 0` and `N^T N = I`.
///
/// From the SVD `J = U S V^T`: the columns of `V` whose singular value is `<= tol`
/// (an absolute tolerance), together with those beyond `min(m, n)`. So
/// `k = n - rank(J)`, which is `n - m` away from singularities when `m <= n`.
pub fn null_space_basis(j: &DMatrix<f64>, tol: f64) -> DMatrix<f64> {
    let (m, n) = j.shape();
    if n == 0 {
        return DMatrix::zeros(0, 0);
    }
    // nalgebra computes the thin SVD (min(m, n) right singular vectors). Zero rows
    // change neither the null space nor the non-zero singular values, so padding `J`
    // to `n x n` yields all `n` right singular vectors, the missing ones with value 0.
    let square = if m < n {
        j.clone().resize_vertically(n, 0.0)
    } else {
        j.clone()
    };
    let svd = square.svd(false, true);
    let v_t = svd.v_t.expect("the SVD was asked for V");
    let null: Vec<usize> = (0..n).filter(|&k| svd.singular_values[k] <= tol).collect();
    DMatrix::from_fn(n, null.len(), |row, col| v_t[(null[col], row)])
}

/// True when `J` (`m x n`) is rank deficient within `tol`: its smallest singular value
/// `sigma_min(m, n)` is `<= tol` (an absolute tolerance). An empty matrix is not singular.
pub fn is_singular(j: &DMatrix<f64>, tol: f64) -> bool {
    if j.is_empty() {
        return false;
    }
    j.singular_values().iter().any(|&s| s <= tol)
}

/// Yoshikawa's manipulability `w = sqrt(det(J J^T))` of an `m x n` matrix `J`.
///
/// Computed as the product of the singular values, `w = prod_i sigma_i`, which equals
/// `sqrt(det(J J^T))` for `m <= n` without squaring the condition number. For `m > n`,
/// `J J^T` is singular and `w = 0`. For `m x (m+1)`, `w = |n|` of [`null_vector`].
pub fn manipulability(j: &DMatrix<f64>) -> f64 {
    let (m, n) = j.shape();
    if m > n {
        return 0.0;
    }
    if m == 0 {
        return 1.0; // det of the empty 0 x 0 matrix
    }
    j.singular_values().product()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{
        close, matrix, max_abs_diff, planar_robot_with_angles, task_robot_with_angles,
    };
    use crate::{DhRobot, TaskKind};
    use nalgebra::Vector3;
    use proptest::prelude::*;

    /// Away from singularities: the smallest singular value of the task Jacobian.
    const REGULAR: f64 = 1e-3;

    /// `m x (m+1)` matrices for `m in 1..=6`.
    fn wide_matrix() -> impl Strategy<Value = DMatrix<f64>> {
        (1usize..=6).prop_flat_map(|m| matrix(m, m + 1))
    }

    /// Rounding tolerance for a quantity of degree `degree` in the entries of `J`
    /// (`n` has degree `m`, `J n` degree `m + 1`, `det([n^T; J])` degree `2 m`).
    fn tolerance(j: &DMatrix<f64>, degree: usize) -> f64 {
        1e-12 * j.norm().max(1.0).powi(degree as i32)
    }

    #[test]
    fn null_vector_rejects_shapes_other_than_m_by_m_plus_1() {
        for (m, n) in [(2, 2), (2, 4), (3, 2), (0, 0), (6, 6)] {
            assert_eq!(null_vector(&DMatrix::zeros(m, n)), None, "{m} x {n}");
            assert_eq!(unit_null_vector(&DMatrix::zeros(m, n)), None, "{m} x {n}");
        }
        assert!(null_vector(&DMatrix::zeros(0, 1)).is_some());
    }

    #[test]
    fn null_vector_of_two_rows_is_their_cross_product() {
        let (a, b) = (Vector3::new(0.3, -1.2, 0.5), Vector3::new(2.0, 0.1, -0.7));
        let j = DMatrix::from_row_slice(2, 3, &[a.x, a.y, a.z, b.x, b.y, b.z]);
        let n = null_vector(&j).unwrap();
        let cross = a.cross(&b);
        assert!(max_abs_diff(&n, &DVector::from_column_slice(cross.as_slice())) < 1e-14);
    }

    #[test]
    fn null_vector_vanishes_for_rank_deficient_matrix() {
        let j = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0]);
        assert!(null_vector(&j).unwrap().iter().all(|&x| x == 0.0));
        assert_eq!(unit_null_vector(&j), None);
        assert!(is_singular(&j, 1e-12));
        assert!(manipulability(&j) < 1e-12);
        assert_eq!(null_space_basis(&j, 1e-12).ncols(), 2);
    }

    #[test]
    fn stretched_planar_arm_is_singular_with_larger_null_space() {
        // theta = 0: every link along x_0, J = [[0, 0, 0], [3, 2, 1]], rank 1.
        let robot = DhRobot::planar(&[1.0, 1.0, 1.0]);
        let j = robot.task_jacobian(TaskKind::PlanarPosition, &[0.0; 3]);
        assert!(is_singular(&j, 1e-12));
        assert!(manipulability(&j) < 1e-12);
        let basis = null_space_basis(&j, 1e-9);
        assert_eq!(basis.ncols(), 2);
        assert!((&j * &basis).amax() < 1e-12);
    }

    proptest! {
        #[test]
        fn null_vector_is_annihilated_by_matrix(j in wide_matrix()) {
            let n = null_vector(&j).unwrap();
            prop_assert!((&j * &n).amax() <= tolerance(&j, j.nrows() + 1), "J n = {}", &j * &n);
        }

        #[test]
        fn null_vector_completes_rows_to_positive_determinant(j in wide_matrix()) {
            let n = null_vector(&j).unwrap();
            let mut augmented = j.clone().insert_row(0, 0.0);
            augmented.row_mut(0).copy_from(&n.transpose());
            let det = augmented.determinant();
            prop_assert!(close(det, n.norm_squared(), tolerance(&j, 2 * j.nrows())));
        }

        #[test]
        fn null_vector_norm_is_manipulability(j in wide_matrix()) {
            let n = null_vector(&j).unwrap();
            let w = manipulability(&j);
            prop_assert!(close(n.norm(), w, tolerance(&j, j.nrows())), "|n| = {}, w = {w}", n.norm());
            let det = (&j * j.transpose()).determinant();
            prop_assert!(close(w * w, det, tolerance(&j, 2 * j.nrows())));
        }

        #[test]
        fn task_jacobian_annihilates_null_vector_and_it_is_nonzero_away_from_singularities(
            (task, robot, theta) in task_robot_with_angles(|m| m + 1..=m + 1),
        ) {
            let j = robot.task_jacobian(task, &theta);
            prop_assume!(!is_singular(&j, REGULAR));
            let n = null_vector(&j).unwrap();
            prop_assert!((&j * &n).amax() <= tolerance(&j, j.nrows() + 1), "{task}: J n = {}", &j * &n);
            prop_assert!(n.norm() > 0.0);
            // sigma_min > REGULAR and every sigma <= |J|, so |n| = prod sigma >= REGULAR^m.
            prop_assert!(n.norm() >= REGULAR.powi(task.dimension() as i32));
            let u = unit_null_vector(&j).unwrap();
            prop_assert!(close(u.norm(), 1.0, 1e-12));
            prop_assert!(max_abs_diff(&(u * n.norm()), &n) <= 1e-12 * n.norm().max(1.0));
        }

        #[test]
        fn null_space_basis_is_orthonormal_and_annihilated(
            (task, robot, theta) in task_robot_with_angles(|m| m + 1..=8),
        ) {
            let j = robot.task_jacobian(task, &theta);
            prop_assume!(!is_singular(&j, REGULAR));
            let basis = null_space_basis(&j, 1e-9);
            let (m, n) = j.shape();
            prop_assert_eq!(basis.shape(), (n, n - m));
            let gram = basis.transpose() * &basis;
            prop_assert!(max_abs_diff(&gram, &DMatrix::identity(n - m, n - m)) < 1e-12);
            prop_assert!((&j * &basis).amax() < 1e-12 * (1.0 + robot.reach()));
        }

        #[test]
        fn null_space_basis_spans_null_vector(
            (task, robot, theta) in task_robot_with_angles(|m| m + 1..=m + 1),
        ) {
            let j = robot.task_jacobian(task, &theta);
            prop_assume!(!is_singular(&j, REGULAR));
            let basis = null_space_basis(&j, 1e-9);
            let u = unit_null_vector(&j).unwrap();
            prop_assert_eq!(basis.ncols(), 1);
            prop_assert!(close(basis.column(0).dot(&u).abs(), 1.0, 1e-9));
        }

        #[test]
        fn two_link_manipulability_is_l1_l2_abs_sin_theta2(
            (robot, theta) in planar_robot_with_angles(2..=2),
        ) {
            let j = robot.task_jacobian(TaskKind::PlanarPosition, &theta);
            let (l1, l2) = (robot.joints()[0].l, robot.joints()[1].l);
            let expected = l1 * l2 * theta[1].sin().abs();
            prop_assert!(close(manipulability(&j), expected, 1e-12));
        }
    }
}
