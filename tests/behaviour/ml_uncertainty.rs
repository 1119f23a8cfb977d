//! `ml`'s 1σ matches Monte Carlo scatter: over 200 seeded noisy trials of a
//! UR5e and a SCARA on a tilted stand (joint, stand-sensor and seating noise;
//! tips through IK, readings through FK), the RMS of (error / σ) per axis of
//! `ur5e_from_scara` lies in [0.8, 1.25].

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::fixtures::synthetic::ur5e_scara_setup;
use basecal::pose::wrap_angle_rad;
use basecal::readings::Sigma;
use basecal::solve::{Dof, Method, SolveOptions, pose_parameters, solve};
use basecal::stand::StandSigma;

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

/// One random tilted set-up of two robots with three contacts each: the
/// slide cup, the rod cup along the rail (angle 0) and the rod cup at a
/// small angle `spread_rad`, so that small angles put the three seat points
/// nearly on one line. Readings carry Gaussian noise of the stated σ.
fn near_collinear_readings(r: &mut rand_chacha::ChaCha8Rng, spread_rad: f64) -> (basecal::readings::ReadingsFile, f64) {
    use basecal::readings::SigmaEntry;
    use basecal::stand::CupReading;
    use rand_distr::{Distribution, Normal};
    let tilt = 3f64.to_radians();
    let world_from_stand = random_pose(r, 3.0, tilt);
    let world_from_base = std::collections::BTreeMap::from([
        ("arm".to_string(), random_pose(r, 3.0, tilt)),
        ("scara".to_string(), random_pose(r, 3.0, tilt)),
    ]);
    let mut contacts = Vec::new();
    for (robot, slide) in [("arm", 0.0), ("scara", uniform(r, 1.0, 4.0))] {
        let sign = if uniform(r, 0.0, 1.0) < 0.5 { 1.0 } else { -1.0 };
        contacts.push((robot.to_string(), CupReading::Slide { slide_m: slide }));
        contacts.push((
            robot.to_string(),
            CupReading::Rod {
                slide_m: slide,
                rod_angle_rad: 0.0,
                rod_length_m: uniform(r, 0.5, 1.5),
            },
        ));
        contacts.push((
            robot.to_string(),
            CupReading::Rod {
                slide_m: slide,
                rod_angle_rad: sign * spread_rad,
                rod_length_m: uniform(r, 0.5, 1.5),
            },
        ));
    }
    let setup = Setup {
        world_from_stand,
        world_from_base,
        stand: random_stand(r),
        contacts,
    };
    let mut file = setup.readings_file("arm");
    let (tip_m, slide_m, rod_angle_rad, rod_length_m, seat_m) = (5e-5, 2e-5, 2e-5, 2e-5, 2e-5);
    file.sigma = SigmaEntry {
        tip_m: Some(tip_m),
        slide_m: Some(slide_m),
        rod_angle_rad: Some(rod_angle_rad),
        rod_length_m: Some(rod_length_m),
        seat_m: Some(seat_m),
        ..SigmaEntry::default()
    };
    let gauss = |r: &mut rand_chacha::ChaCha8Rng, sigma: f64| Normal::new(0.0, sigma).unwrap().sample(r);
    for contact in &mut file.contacts {
        if let Some(tip) = contact.tip_m.as_mut() {
            let seat_sigma = (tip_m * tip_m + seat_m * seat_m).sqrt();
            for value in tip.iter_mut() {
                *value += gauss(r, seat_sigma);
            }
        }
        contact.slide_m += gauss(r, slide_m);
        if let Some(angle) = contact.rod_angle_rad.as_mut() {
            *angle += gauss(r, rod_angle_rad);
        }
        if let Some(length) = contact.rod_length_m.as_mut() {
            *length += gauss(r, rod_length_m);
        }
    }
    (file, spread_rad)
}

/// The whole set, near-collinear contacts included: set-ups the contacts
/// cannot fix in 6 DOF are refused (never fitted levelled behind the user's
/// back), and over every accepted one the RMS of (error / σ) per axis lies
/// in [0.8, 1.25], also over the worse-conditioned half alone.
#[test]
fn ml_sigma_holds_on_near_collinear_setups() {
    let mut r = rng(77);
    let trials = 400;
    let (mut all, mut poor) = ([0.0; 6], [0.0; 6]);
    let (mut accepted, mut poor_count, mut refused) = (0usize, 0usize, 0usize);
    for _ in 0..trials {
        // Spread angles log-uniform over 1e-5 .. 1 rad.
        let spread_rad = 10f64.powf(uniform(&mut r, -5.0, 0.0));
        let (file, spread) = near_collinear_readings(&mut r, spread_rad);
        let truth = pose_parameters(&basecal::pose::PoseRecord::to_pose(&file.truth["arm_from_scara"]));
        match solve(&validate(&file), Method::Ml, &SolveOptions::default()) {
            Err(error) => {
                let message = error.to_string();
                assert!(
                    message.contains("lie (nearly) on one line") && message.contains("add a contact off that line"),
                    "spread {spread:.1e} rad: {message}"
                );
                refused += 1;
            }
            Ok(solution) => {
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
                let is_poor = spread < 1e-2;
                for axis in 0..6 {
                    let error = parameters[axis] - truth[axis];
                    let error = if axis >= 3 { wrap_angle_rad(error) } else { error };
                    let z2 = (error / sigmas[axis]).powi(2);
                    all[axis] += z2;
                    if is_poor {
                        poor[axis] += z2;
                    }
                }
                accepted += 1;
                poor_count += usize::from(is_poor);
            }
        }
    }
    let rms = |sums: &[f64; 6], n: usize| sums.map(|s| (s / n.max(1) as f64).sqrt());
    let (rms_all, rms_poor) = (rms(&all, accepted), rms(&poor, poor_count));
    eprintln!(
        "{trials} set-ups: {accepted} solved ({poor_count} with spread < 1e-2 rad), {refused} refused; \
         RMS(error/σ) x y z roll pitch yaw: all {rms_all:.3?}, spread < 1e-2 rad {rms_poor:.3?}"
    );
    assert!(
        refused > 0 && poor_count > 30,
        "the set must hold refused and poorly conditioned set-ups"
    );
    for (axis, (a, p)) in ["x", "y", "z", "roll", "pitch", "yaw"]
        .iter()
        .zip(rms_all.iter().zip(&rms_poor))
    {
        assert!((0.8..=1.25).contains(a), "{axis}: RMS(error/σ) = {a:.3} over all");
        assert!(
            (0.8..=1.25).contains(p),
            "{axis}: RMS(error/σ) = {p:.3} over the poorly conditioned"
        );
    }
}
