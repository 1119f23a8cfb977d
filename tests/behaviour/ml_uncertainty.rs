//! `ml`'s 1σ matches Monte Carlo scatter: over 200 seeded noisy trials of a
//! UR5e and a SCARA on a tilted stand (joint, stand-sensor and seating noise;
//! tips through IK, readings through FK), the RMS of (error / σ) per axis of
//! `ur5e_from_scara` lies in [0.8, 1.25].

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::pose::wrap_angle_rad;
use basecal::readings::Sigma;
use basecal::solve::{Dof, Method, SolveOptions, pose_parameters, solve};
use basecal::stand::StandSigma;
use basecal::synthetic::ur5e_scara_setup;

#[test]
fn ml_sigma_matches_monte_carlo_scatter() {
    let setup = ur5e_scara_setup(&repo().join("assets/robots")).unwrap();
    let nominal = setup.nominal_joints().unwrap();
    let truth = pose_parameters(&setup.truth(1));
    // Noise large enough that every source shows, small enough to stay linear.
    let sigma = Sigma {
        joint_rad: 1e-4,
        joint_m: 2e-5,
        tip_m: 5e-5,
        stand: StandSigma {
            slide_m: 1e-4,
            rod_angle_rad: 1e-4,
            rod_length_m: 5e-5,
        },
        seat_m: 3e-5,
        joint_relative: 0.0,
    };
    let mut r = rng(2024);
    let trials = 200;
    let mut sum_squares = [0.0; 6];
    for _ in 0..trials {
        let file = setup.readings(&nominal, Some((&sigma, &mut r))).unwrap();
        let solution = solve(&validate(&file), Method::Ml, &SolveOptions::default()).unwrap();
        let estimate = &solution.transforms[0];
        assert_eq!(estimate.dof, Dof::Full6);
        let std = estimate.std.unwrap();
        let sigmas = [
            std.xyz_m[0],
            std.xyz_m[1],
            std.xyz_m[2],
            std.rpy_rad[0],
            std.rpy_rad[1],
            std.rpy_rad[2],
        ];
        let parameters = pose_parameters(&estimate.reference_from_robot);
        for axis in 0..6 {
            let error = parameters[axis] - truth[axis];
            let error = if axis >= 3 { wrap_angle_rad(error) } else { error };
            sum_squares[axis] += (error / sigmas[axis]).powi(2);
        }
    }
    let rms: Vec<f64> = sum_squares.iter().map(|s| (s / trials as f64).sqrt()).collect();
    eprintln!("RMS(error/σ) per axis x y z roll pitch yaw: {rms:.3?}");
    for (axis, value) in ["x", "y", "z", "roll", "pitch", "yaw"].iter().zip(&rms) {
        assert!((0.8..=1.25).contains(value), "{axis}: RMS(error/σ) = {value:.3}");
    }
}

#[test]
fn noise_free_synthetic_readings_are_exact() {
    let setup = ur5e_scara_setup(&repo().join("assets/robots")).unwrap();
    let nominal = setup.nominal_joints().unwrap();
    let file = setup.readings::<rand_chacha::ChaCha8Rng>(&nominal, None).unwrap();
    for method in [Method::Rigid, Method::Ml] {
        let solution = solve(&validate(&file), method, &SolveOptions::default()).unwrap();
        let e = solution.transforms[0].error.unwrap();
        assert!(e.tran_m < 1e-9 && e.rot_geodesic_rad < 1e-9, "{method:?}: {e:?}");
    }
}
