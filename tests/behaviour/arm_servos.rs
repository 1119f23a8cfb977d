//! The arms' servos: rapier's implicit joint spring and damping while a
//! servo's force is well within its `max_force`, rapier's clamped motor
//! beyond, so a servo never pushes harder than its limit.

#![allow(clippy::unwrap_used)]

use crate::common::*;
use basecal::scene::load_scene;
use basecal::twin::world::TwinWorld;

/// paper-exp1's arm6 held at its home pose by servos limited to
/// `max_force` (N·m) for 0.3 s of 1 ms steps: the largest joint excursion
/// from home (rad), and whether any servo drove through the clamped motor.
fn hold_home(max_force: f64) -> (f64, bool) {
    let mut scene = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    scene.robots[0].servo.max_force = max_force;
    let home = scene.robots[0].home_joints.clone();
    let mut world = TwinWorld::build(&scene).unwrap();
    world.set_step(1e-3, 1);
    world.set_arm_targets(0, &home);
    let mut saturated = false;
    for _ in 0..300 {
        world.wake_arm(0);
        world.step();
        saturated |= world.arms[0].servos.iter().any(|servo| servo.saturated);
    }
    let excursion = world
        .arm_joints(0)
        .iter()
        .zip(&home)
        .map(|(q, h)| (q - h).abs())
        .fold(0.0, f64::max);
    (excursion, saturated)
}

#[test]
fn a_servo_weaker_than_gravity_lets_the_arm_sag_and_a_strong_one_holds_it() {
    // The scene's servos (1e5 N·m) hold home against gravity within their
    // spring's give (the shoulder's weight over 2e5 N·m/rad: 1.2 mrad), on
    // the implicit spring throughout.
    let (held, saturated) = hold_home(1e5);
    assert!(held < 5e-3, "held within {held} rad");
    assert!(!saturated);
    // At 1 N·m the loaded joints' servos clamp, and the arm falls.
    let (sagged, saturated) = hold_home(1.0);
    eprintln!("held within {held:.2e} rad; at 1 N·m sagged {sagged:.3} rad");
    assert!(saturated);
    assert!(sagged > 0.05, "sagged only {sagged} rad");
}
