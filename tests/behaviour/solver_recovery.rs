//! `rigid` and `ml` recover random noise-free set-ups exactly (under 1e-9 m
//! and 1e-9 rad): levelled 4-DOF with 2 contacts per robot, and tilted 6-DOF
//! with 3+ contacts per robot, where assuming a levelled stand is wrong.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::pose::PoseError;
use basecal::solve::{Dof, Method, SolveOptions, solve};
use basecal::stand::CupReading;
use std::collections::BTreeMap;

fn rod(slide_m: f64, rod_angle_rad: f64, rod_length_m: f64) -> CupReading {
    CupReading::Rod {
        slide_m,
        rod_angle_rad,
        rod_length_m,
    }
}

fn levelled_setup(seed: u64) -> Setup {
    let mut r = rng(seed);
    let world_from_stand = random_pose(&mut r, 3.0, 0.0);
    let world_from_base = BTreeMap::from([
        ("arm".to_string(), random_pose(&mut r, 3.0, 0.0)),
        ("scara".to_string(), random_pose(&mut r, 3.0, 0.0)),
    ]);
    let table = uniform(&mut r, -4.0, 4.0);
    let contacts = vec![
        ("arm".to_string(), rod(0.0, 0.0, uniform(&mut r, 0.5, 2.0))),
        ("arm".to_string(), CupReading::Slide { slide_m: 0.0 }),
        (
            "scara".to_string(),
            rod(table, uniform(&mut r, -2.0, -0.2), uniform(&mut r, 1.0, 5.0)),
        ),
        (
            "scara".to_string(),
            rod(table, uniform(&mut r, 0.2, 2.0), uniform(&mut r, 1.0, 5.0)),
        ),
    ];
    Setup {
        world_from_stand,
        world_from_base,
        stand: random_stand(&mut r),
        contacts,
    }
}

fn tilted_setup(seed: u64) -> Setup {
    let mut r = rng(seed);
    let tilt = 3f64.to_radians();
    let world_from_stand = random_pose(&mut r, 3.0, tilt);
    let world_from_base = BTreeMap::from([
        ("arm".to_string(), random_pose(&mut r, 3.0, tilt)),
        ("scara".to_string(), random_pose(&mut r, 3.0, tilt)),
        ("third".to_string(), random_pose(&mut r, 3.0, tilt)),
    ]);
    let table = uniform(&mut r, -4.0, 4.0);
    let mut contacts = vec![
        ("arm".to_string(), rod(0.0, 0.0, uniform(&mut r, 0.5, 2.0))),
        ("arm".to_string(), CupReading::Slide { slide_m: 0.0 }),
        (
            "arm".to_string(),
            rod(0.0, uniform(&mut r, 0.3, 1.5), uniform(&mut r, 0.5, 2.0)),
        ),
        (
            "scara".to_string(),
            rod(table, uniform(&mut r, -2.0, -0.2), uniform(&mut r, 1.0, 5.0)),
        ),
        (
            "scara".to_string(),
            rod(table, uniform(&mut r, 0.2, 2.0), uniform(&mut r, 1.0, 5.0)),
        ),
        ("scara".to_string(), CupReading::Slide { slide_m: table }),
    ];
    // A third robot with four contacts at two table positions.
    for k in 0..4 {
        let slide = if k < 2 { -table } else { -table + 0.5 };
        contacts.push((
            "third".to_string(),
            rod(slide, uniform(&mut r, -3.0, 3.0), uniform(&mut r, 0.5, 3.0)),
        ));
    }
    Setup {
        world_from_stand,
        world_from_base,
        stand: random_stand(&mut r),
        contacts,
    }
}

fn max_errors(setup: &Setup, method: Method, options: &SolveOptions) -> (PoseError, Dof) {
    let readings = validate(&setup.readings_file("arm"));
    let solution = solve(&readings, method, options).expect("solves");
    let mut worst = PoseError {
        tran_m: 0.0,
        rot_rad: 0.0,
        rot_geodesic_rad: 0.0,
    };
    let mut dof = Dof::Full6;
    for t in &solution.transforms {
        let e = t.error.expect("truth given");
        worst.tran_m = worst.tran_m.max(e.tran_m);
        worst.rot_rad = worst.rot_rad.max(e.rot_rad);
        worst.rot_geodesic_rad = worst.rot_geodesic_rad.max(e.rot_geodesic_rad);
        if t.dof == Dof::Levelled4 {
            dof = Dof::Levelled4;
        }
    }
    (worst, dof)
}

#[test]
fn levelled_two_contacts_recovered_exactly() {
    for seed in 0..100 {
        let setup = levelled_setup(seed);
        for method in [Method::Rigid, Method::Ml] {
            let (e, dof) = max_errors(&setup, method, &SolveOptions::default());
            assert_eq!(dof, Dof::Levelled4, "seed {seed} {method:?}");
            assert!(
                e.tran_m < 1e-9 && e.rot_geodesic_rad < 1e-9 && e.rot_rad < 1e-9,
                "seed {seed} {method:?}: {e:?}"
            );
        }
    }
}

#[test]
fn tilted_three_plus_contacts_recovered_exactly() {
    for seed in 0..100 {
        let setup = tilted_setup(1000 + seed);
        for method in [Method::Rigid, Method::Ml] {
            let (e, dof) = max_errors(&setup, method, &SolveOptions::default());
            assert_eq!(dof, Dof::Full6, "seed {seed} {method:?}");
            assert!(
                e.tran_m < 1e-9 && e.rot_geodesic_rad < 1e-9 && e.rot_rad < 1e-9,
                "seed {seed} {method:?}: {e:?}"
            );
        }
    }
}

#[test]
fn levelled_assumption_is_wrong_on_tilted_setups() {
    for seed in 0..20 {
        let setup = tilted_setup(1000 + seed);
        let (e, dof) = max_errors(&setup, Method::Rigid, &SolveOptions { assume_levelled: true });
        assert_eq!(dof, Dof::Levelled4);
        // Degrees of tilt over metres: centimetres and milliradians off.
        assert!(e.tran_m > 1e-3 && e.rot_geodesic_rad > 1e-3, "seed {seed}: {e:?}");
    }
}

#[test]
fn ml_reports_consistent_fit_on_exact_data() {
    let setup = tilted_setup(7);
    let readings = validate(&setup.readings_file("arm"));
    let solution = solve(&readings, Method::Ml, &SolveOptions::default()).unwrap();
    assert!(solution.chi2_per_dof.unwrap() < 1e-12);
    assert!(solution.residual_rms_m.unwrap() < 1e-10);
    assert!(solution.suspects.is_empty());
    assert_eq!(solution.transforms.len(), 2);
    for t in &solution.transforms {
        let std = t.std.expect("ml gives σ");
        assert!(
            std.xyz_m.iter().chain(&std.rpy_rad).all(|s| s.is_finite() && *s > 0.0),
            "{std:?}"
        );
    }
}
