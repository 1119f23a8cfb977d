//! RPY extraction (`R = Rz(yaw)·Ry(pitch)·Rx(roll)`) round-trips: for
//! uniformly random rotations and for rotations at and near gimbal lock
//! (pitch ±π/2), `R(rpy(R)) = R` to 1e-12, pitch lies in [−π/2, π/2] and the
//! angles are finite. Seeded random draws, no proptest.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use basecal::pose::{matrix_of, rotation_from_rpy, rpy_from_rotation};
use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::common::{rng, uniform};

/// The largest absolute entry of `R(rpy(R)) − R`.
fn round_trip_error(rotation: &UnitQuaternion<f64>) -> f64 {
    let back = rotation_from_rpy(rpy_from_rotation(rotation));
    (matrix_of(&back) - matrix_of(rotation)).amax()
}

/// Asserts the contract of `rpy_from_rotation` on one rotation.
fn check(rotation: &UnitQuaternion<f64>, what: &str) {
    let rpy = rpy_from_rotation(rotation);
    assert!(rpy.iter().all(|a| a.is_finite()), "{what}: {rpy:?} not finite");
    assert!(
        (-FRAC_PI_2..=FRAC_PI_2).contains(&rpy[1]),
        "{what}: pitch {} out of range",
        rpy[1]
    );
    for angle in [rpy[0], rpy[2]] {
        assert!(angle > -PI && angle <= PI, "{what}: {angle} outside (-π, π]");
    }
    let error = round_trip_error(rotation);
    assert!(error <= 1e-12, "{what}: |R(rpy(R)) - R| = {error:e}, rpy {rpy:?}");
}

/// A uniformly random rotation (Shoemake's method).
fn uniform_rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    UnitQuaternion::from_quaternion(Quaternion::new(
        b * (TAU * u3).cos(),
        a * (TAU * u2).sin(),
        a * (TAU * u2).cos(),
        b * (TAU * u3).sin(),
    ))
}

/// `Rz(yaw)·Ry(pitch)·Rx(roll)` as a product of axis rotations (not via the quaternion formula).
fn rotation_by_product(roll: f64, pitch: f64, yaw: f64) -> UnitQuaternion<f64> {
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), pitch)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), roll);
    UnitQuaternion::from_rotation_matrix(&r)
}

#[test]
fn uniform_random_rotations_round_trip() {
    let mut rng = rng(0xE01E);
    for i in 0..50_000 {
        check(&uniform_rotation(&mut rng), &format!("uniform #{i}"));
    }
}

#[test]
fn rotations_at_and_near_gimbal_lock_round_trip() {
    let mut rng = rng(0x6123);
    for offset in [0.0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6] {
        for sign in [1.0, -1.0] {
            let pitch = sign * FRAC_PI_2 + offset;
            for i in 0..2_000 {
                let roll = uniform(&mut rng, -PI, PI);
                let yaw = uniform(&mut rng, -PI, PI);
                let what = format!("pitch {pitch:e} (#{i}), roll {roll}, yaw {yaw}");
                check(&rotation_from_rpy([roll, pitch, yaw]), &what);
                check(&rotation_by_product(roll, pitch, yaw), &format!("{what}, by product"));
            }
        }
    }
}

#[test]
fn gimbal_lock_angles_match_the_rotation() {
    // Near the lock only yaw ∓ roll is defined; the extracted pair must give it.
    let mut rng = rng(0x10C4);
    for sign in [1.0f64, -1.0] {
        for _ in 0..1_000 {
            let (roll, yaw) = (uniform(&mut rng, -1.0, 1.0), uniform(&mut rng, -1.0, 1.0));
            let rpy = rpy_from_rotation(&rotation_from_rpy([roll, sign * FRAC_PI_2, yaw]));
            assert!((rpy[1] - sign * FRAC_PI_2).abs() < 1e-12, "{rpy:?}");
            let combined = |r: f64, y: f64| if sign > 0.0 { y - r } else { y + r };
            let difference = basecal::pose::wrap_angle_rad(combined(rpy[0], rpy[2]) - combined(roll, yaw));
            assert!(difference.abs() < 1e-9, "{rpy:?} vs roll {roll}, yaw {yaw}");
        }
    }
}

#[test]
fn exact_gimbal_lock_puts_the_rotation_in_yaw() {
    // Quaternions with components in {0, ±½, ±1} give matrices with exact
    // zeros; those with r20 = ±1 are exactly at the lock.
    let mut at_lock = 0;
    let halves = [0.5, -0.5];
    let mut quaternions = Vec::new();
    for w in halves {
        for x in halves {
            for y in halves {
                for z in halves {
                    quaternions.push(Quaternion::new(w, x, y, z));
                }
            }
        }
    }
    for axis in 0..4 {
        for value in [1.0, -1.0] {
            let mut c = [0.0; 4];
            c[axis] = value;
            quaternions.push(Quaternion::new(c[0], c[1], c[2], c[3]));
        }
    }
    for q in quaternions {
        let rotation = UnitQuaternion::new_unchecked(q);
        check(&rotation, &format!("{q:?}"));
        let m = matrix_of(&rotation);
        if m[(0, 0)] == 0.0 && m[(1, 0)] == 0.0 {
            at_lock += 1;
            let rpy = rpy_from_rotation(&rotation);
            assert_eq!(rpy[0], 0.0, "{q:?}: roll {rpy:?}");
            assert_eq!(rpy[1].abs(), FRAC_PI_2, "{q:?}: pitch {rpy:?}");
            assert_eq!(rpy, rpy_from_rotation(&UnitQuaternion::new_unchecked(-q)), "{q:?}: -q");
        }
    }
    assert_eq!(at_lock, 8, "the test should reach the exact lock");
}

#[test]
fn nearly_unit_quaternions_give_finite_angles() {
    // Products of many rotations drift off unit norm by a few ulps; a
    // quaternion a little off must still give finite angles in range.
    let mut rng = rng(0xF1A7);
    for i in 0..10_000 {
        let q = uniform_rotation(&mut rng).into_inner() * (1.0 + uniform(&mut rng, -1e-9, 1e-9));
        let rpy = rpy_from_rotation(&UnitQuaternion::new_unchecked(q));
        assert!(rpy.iter().all(|a| a.is_finite()), "#{i}: {rpy:?}");
        assert!((-FRAC_PI_2..=FRAC_PI_2).contains(&rpy[1]), "#{i}: {rpy:?}");
    }
    for q in [
        Quaternion::new(0.5 + 1e-12, 0.5, 0.5, -0.5),
        Quaternion::new(0.5, 0.5 - 1e-12, 0.5, -0.5),
        Quaternion::new(FRAC_PI_2.sin() * 0.5f64.sqrt(), 0.0, 0.5f64.sqrt(), 0.0),
    ] {
        let rpy = rpy_from_rotation(&UnitQuaternion::new_unchecked(q));
        assert!(rpy.iter().all(|a| a.is_finite()), "{q:?}: {rpy:?}");
        assert!((-FRAC_PI_2..=FRAC_PI_2).contains(&rpy[1]), "{q:?}: {rpy:?}");
    }
}
