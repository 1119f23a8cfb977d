//! The arms' servos: rapier's force-based motors, clamped to the scene's
//! `max_force`, with each joint's limit constraint in the solver only near
//! the limit.

#![allow(clippy::unwrap_used)]

use crate::common::*;
use basecal::scene::load_scene;
use basecal::twin::world::TwinWorld;

/// paper-exp1's arm6 held at its home pose by servos limited to
/// `max_force` (N·m) for 0.3 s of 1 ms steps: the largest joint excursion
/// from home (rad).
fn hold_home(max_force: f64) -> f64 {
    let mut scene = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    scene.robots[0].servo.max_force = max_force;
    let home = scene.robots[0].home_joints.clone();
    let mut world = TwinWorld::build(&scene).unwrap();
    world.set_step(1e-3, 1);
    world.set_arm_targets(0, &home);
    for _ in 0..300 {
        world.wake_arm(0);
        world.step();
    }
    world
        .arm_joints(0)
        .iter()
        .zip(&home)
        .map(|(q, h)| (q - h).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_servo_weaker_than_gravity_lets_the_arm_sag_and_a_strong_one_holds_it() {
    // The scene's servos (1e5 N·m) hold home against gravity within their
    // spring's give (the shoulder's weight over 2e5 N·m/rad: 1.2 mrad).
    let held = hold_home(1e5);
    // At 1 N·m the loaded joints' servos clamp, and the arm falls.
    let sagged = hold_home(1.0);
    eprintln!("held within {held:.2e} rad; at 1 N·m sagged {sagged:.3} rad");
    assert!(held < 5e-3, "held within {held} rad");
    assert!(sagged > 0.05, "sagged only {sagged} rad");
}

/// A joint's limit holds when the joint is driven into it, though the
/// limit is out of the solver while the joint is far from it.
#[test]
fn a_joint_driven_past_its_limit_stops_at_it() {
    let scene = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    let joint = 1;
    let upper = scene.robots[0].as_built.joints[joint].upper;
    assert!(upper.is_finite());
    let mut target = scene.robots[0].home_joints.clone();
    target[joint] = upper + 0.3;
    let mut world = TwinWorld::build(&scene).unwrap();
    world.set_step(1e-3, 1);
    world.set_arm_targets(0, &target);
    let mut highest = f64::NEG_INFINITY;
    for _ in 0..2000 {
        world.wake_arm(0);
        world.step();
        highest = highest.max(world.arm_joints(0)[joint]);
    }
    let last = world.arm_joints(0)[joint];
    eprintln!("limit {upper}: highest {highest}, last {last}");
    // Rapier's limit is soft: the joint, driven 0.3 rad past it, overshoots
    // 12.6 mrad and rests 1.9 mrad past it, as with the limit always in
    // the solver.
    assert!(highest < upper + 0.05, "went to {highest} past the limit {upper}");
    assert!(
        (last - upper).abs() < 0.005,
        "rests at {last}, not at the limit {upper}"
    );
}
