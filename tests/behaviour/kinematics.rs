//! Kinematics from the shipped URDFs: the paper robots reproduce the paper's
//! Table 3, UR5e matches its published zero pose, the geometric Jacobian
//! matches finite differences, and IK reaches targets within joint limits.

// Table 3 prints q1 = 1.0472 (π/3 rounded): data, not a constant.
#![allow(clippy::approx_constant, clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::pose::rpy_from_rotation;
use basecal::robot::IkOptions;
use basecal::robot::urdf::load_chain;
use nalgebra::Vector3;
use std::f64::consts::FRAC_PI_2;

#[test]
fn paper_6r_reproduces_table_3() {
    let chain = load_chain(&robot_urdf("paper-6r"), "needle_tip").unwrap().chain;
    // Table 3 rows (experiment, q1) → (Px, Py, Pz); γ = q1 and α = ±π, β = 0.
    for (q1, expected) in [
        (0.6283, [1.1731, 0.8523, 1.3000]),
        (-0.6283, [1.1731, -0.8523, 1.3000]),
        (1.0472, [0.7250, 1.2558, 1.3000]),
        (-1.0472, [0.7250, -1.2558, 1.3000]),
    ] {
        let pose = chain.forward(&[q1, -FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, 0.0]).unwrap();
        let p = pose.translation.vector;
        assert!((p - Vector3::from(expected)).amax() < 1e-4, "q1 {q1}: {p:?}");
        // The needle points straight down.
        assert!((pose.rotation * Vector3::z() + Vector3::z()).norm() < 1e-12);
        let rpy = rpy_from_rotation(&pose.rotation);
        assert!((rpy[0].abs() - std::f64::consts::PI).abs() < 1e-9 && rpy[1].abs() < 1e-9);
        assert!((rpy[2] - q1).abs() < 1e-12);
    }
}

#[test]
fn paper_scara_reproduces_table_3() {
    let chain = load_chain(&robot_urdf("paper-scara"), "needle_tip").unwrap().chain;
    for (q1, expected) in [
        (0.4488, [0.6307, 0.3037, 0.3]),
        (-0.4488, [0.6307, -0.3037, 0.3]),
        (0.6283, [0.5663, 0.4115, 0.3]),
        (-0.6283, [0.5663, -0.4115, 0.3]),
    ] {
        let pose = chain.forward(&[q1, 0.0, 0.0, 0.0]).unwrap();
        assert!(
            (pose.translation.vector - Vector3::from(expected)).amax() < 1e-4,
            "q1 {q1}"
        );
        let rpy = rpy_from_rotation(&pose.rotation);
        assert!(rpy[0].abs() < 1e-12 && rpy[1].abs() < 1e-12 && (rpy[2] - q1).abs() < 1e-12);
    }
}

#[test]
fn ur5e_zero_pose_matches_dh() {
    let chain = load_chain(&robot_urdf("ur5e"), "tool0").unwrap().chain;
    let p = chain.forward(&[0.0; 6]).unwrap().translation.vector;
    // From the DH table: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
    let expected = Vector3::new(-0.425 - 0.3922, -(0.1333 + 0.0996), 0.1625 - 0.0997);
    assert!((p - expected).norm() < 1e-12, "{p:?}");
    let needle = load_chain(&robot_urdf("ur5e"), "needle_tip").unwrap().chain;
    let tip = needle.forward(&[0.0; 6]).unwrap().translation.vector;
    assert!((tip - expected - Vector3::new(0.0, -0.12, 0.0)).norm() < 1e-12);
}

#[test]
fn scara_650_reach_is_0_65_m() {
    let chain = load_chain(&robot_urdf("scara-650"), "needle_tip").unwrap().chain;
    let p = chain.forward(&[0.0, 0.0, 0.0, 0.0]).unwrap().translation.vector;
    assert!((p.xy().norm() - 0.65).abs() < 1e-12);
    let lowered = chain.forward(&[0.0, 0.0, 0.18, 0.0]).unwrap().translation.vector;
    assert!((p.z - lowered.z - 0.18).abs() < 1e-12);
}

#[test]
fn jacobian_matches_finite_differences() {
    let mut r = rng(11);
    for robot in ["paper-6r", "paper-scara", "ur5e", "scara-650"] {
        let chain = load_chain(&robot_urdf(robot), "needle_tip").unwrap().chain;
        for _ in 0..20 {
            let q: Vec<f64> = chain
                .joints
                .iter()
                .map(|j| uniform(&mut r, j.lower.max(-3.0), j.upper.min(3.0)))
                .collect();
            let (pose, jacobian) = chain.forward_with_jacobian(&q).unwrap();
            let h = 1e-6;
            for column in 0..chain.dof() {
                let mut plus = q.clone();
                let mut minus = q.clone();
                plus[column] += h;
                minus[column] -= h;
                let fp = chain.forward(&plus).unwrap();
                let fm = chain.forward(&minus).unwrap();
                let linear = (fp.translation.vector - fm.translation.vector) / (2.0 * h);
                let angular = (fp.rotation * fm.rotation.inverse()).scaled_axis() / (2.0 * h);
                let analytic = jacobian.column(column);
                assert!(
                    (analytic.fixed_rows::<3>(0) - linear).norm() < 1e-7,
                    "{robot} column {column} linear"
                );
                assert!(
                    (analytic.fixed_rows::<3>(3) - angular).norm() < 1e-7,
                    "{robot} column {column} angular"
                );
            }
            assert!(pose.translation.vector.iter().all(|v| v.is_finite()));
        }
    }
}

#[test]
fn ik_reaches_random_reachable_poses_within_limits() {
    let mut r = rng(12);
    let chain = load_chain(&robot_urdf("ur5e"), "needle_tip").unwrap().chain;
    let options = IkOptions::default();
    for _ in 0..30 {
        let q_true: Vec<f64> = (0..6).map(|_| uniform(&mut r, -2.5, 2.5)).collect();
        let target = chain.forward(&q_true).unwrap();
        let start: Vec<f64> = q_true.iter().map(|q| q + uniform(&mut r, -0.2, 0.2)).collect();
        let q = chain.inverse_kinematics(&target, &start, &options).unwrap();
        assert!(chain.first_out_of_limits(&q).is_none());
        let reached = chain.forward(&q).unwrap();
        assert!((reached.translation.vector - target.translation.vector).norm() < 1e-10);
        assert!(reached.rotation.angle_to(&target.rotation) < 1e-10);
    }
    // Position-only IK on the SCARA, whose joint 3 is prismatic with limits [0, 0.18].
    let scara = load_chain(&robot_urdf("scara-650"), "needle_tip").unwrap().chain;
    let options = IkOptions {
        position_only: true,
        ..IkOptions::default()
    };
    let target = basecal::pose::Pose::translation(0.45, -0.2, 0.15);
    let q = scara
        .inverse_kinematics(&target, &[0.0, 0.5, 0.05, 0.0], &options)
        .unwrap();
    assert!(scara.first_out_of_limits(&q).is_none());
    assert!((scara.forward(&q).unwrap().translation.vector - target.translation.vector).norm() < 1e-10);
    // Below the quill's stroke: the limit holds and IK reports failure.
    let too_low = basecal::pose::Pose::translation(0.45, -0.2, 0.0);
    let err = scara
        .inverse_kinematics(&too_low, &[0.0, 0.5, 0.05, 0.0], &options)
        .unwrap_err();
    assert!(err.to_string().contains("did not converge"), "{err}");
}
