//! An idle arm rapier puts to sleep, and the locked stand, leave the
//! multibody set (parked) and come back on their next command as they were
//! (`twin::world`'s `parking`).

#![allow(clippy::unwrap_used)]

use crate::common::*;
use basecal::scene::load_scene;
use basecal::twin::world::TwinWorld;

/// paper-exp1's world, arm6 commanded home and the SCARA left alone, 1 ms steps.
fn world_at_home() -> (TwinWorld, Vec<f64>) {
    let scene = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    let home = scene.robots[0].home_joints.clone();
    let mut world = TwinWorld::build(&scene).unwrap();
    world.set_step(1e-3, 1);
    world.set_arm_targets(0, &home);
    (world, home)
}

/// Steps until arm 0 parks (at most `limit` steps); the step count.
fn step_until_parked(world: &mut TwinWorld, limit: usize) -> Option<usize> {
    (1..=limit).find(|_| {
        world.step();
        world.arm_is_parked(0)
    })
}

#[test]
fn an_idle_arm_parks_holds_still_and_unparks_on_a_command() {
    let (mut world, home) = world_at_home();
    let first_joint = world.arms[0].joints[0];
    assert!(world.multibody_joints.get(first_joint).is_some());
    let steps = step_until_parked(&mut world, 2000).expect("arm6 parks within 2 s at home");
    // Out of the set: rapier no longer steps its multibody.
    assert!(world.multibody_joints.get(first_joint).is_none());
    assert!(world.arm_is_sleeping(0));
    let parked_joints = world.arm_joints(0);
    let parked_tip = world.tip_pose(0);
    assert!(
        parked_joints.iter().zip(&home).all(|(q, h)| (q - h).abs() < 5e-3),
        "{parked_joints:?}"
    );
    // Held where it parked, to the bit, however long it waits.
    for _ in 0..500 {
        world.step();
    }
    assert!(world.arm_is_parked(0));
    assert_eq!(world.arm_joints(0), parked_joints);
    assert_eq!(world.tip_pose(0), parked_tip);
    // A command puts it back, at the same joints, and it moves.
    let mut target = home.clone();
    target[0] += 0.05;
    world.set_arm_targets(0, &target);
    assert!(!world.arm_is_parked(0));
    assert!(world.multibody_joints.get(first_joint).is_some());
    assert_eq!(world.arm_joints(0), parked_joints);
    for _ in 0..1500 {
        world.wake_arm(0);
        world.step();
    }
    let reached = (world.arm_joints(0)[0] - target[0]).abs();
    eprintln!("parked after {steps} steps; joint 0 within {reached:.2e} rad of its new target");
    assert!(reached < 1e-3, "joint 0 is {reached} rad from its target");
}

/// The same move from the same pose, the arm once parked and once kept
/// awake every step: the parked arm moves as the awake one does (they
/// differ by what the awake one drifted while it waited, well under a µrad).
#[test]
fn a_parked_arm_moves_as_an_awake_one() {
    let (mut parked, home) = world_at_home();
    step_until_parked(&mut parked, 2000).unwrap();
    let (mut awake, _) = world_at_home();
    for _ in 0..parked.steps {
        awake.wake_arm(0);
        awake.step();
    }
    assert!(!awake.arm_is_parked(0));
    let mut target = home.clone();
    target[1] -= 0.1;
    let mut largest = 0.0_f64;
    for world in [&mut parked, &mut awake] {
        world.set_arm_targets(0, &target);
    }
    for _ in 0..800 {
        for world in [&mut parked, &mut awake] {
            world.wake_arm(0);
            world.step();
        }
        let gap = parked
            .arm_joints(0)
            .iter()
            .zip(awake.arm_joints(0))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        largest = largest.max(gap);
    }
    // The move (0.1 rad) is made, within the servo's give under gravity.
    let reached = (parked.arm_joints(0)[1] - target[1]).abs();
    eprintln!(
        "largest joint difference over the move {largest:.2e} rad; joint 1 within {reached:.2e} rad of its target"
    );
    assert!(largest < 1e-6, "the parked arm's move differs by {largest} rad");
    assert!(reached < 5e-3, "joint 1 is {reached} rad from its target");
}

#[test]
fn the_locked_stand_is_parked_and_moves_again_when_unlocked() {
    let scene = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    let mut world = TwinWorld::build(&scene).unwrap();
    world.set_step(1e-3, 1);
    world.step();
    let start = world.stand_coordinates();
    world.command_stand(start, true);
    assert!(world.stand_is_parked());
    assert!(
        world
            .stand
            .joints
            .iter()
            .all(|j| world.multibody_joints.get(*j).is_none())
    );
    let rod = world.stand.bodies[3];
    let rod_pose = *world.bodies[rod].position();
    for _ in 0..300 {
        world.step();
    }
    // Still parked, where it locked, to the bit.
    assert!(world.stand_is_parked());
    assert_eq!(world.stand_coordinates(), start);
    assert_eq!(*world.bodies[rod].position(), rod_pose);
    // Unlocked, it is back in the set at the same coordinates and drives to a new goal.
    let mut goal = start;
    goal[0] += 0.01;
    goal[1] += 0.02;
    world.command_stand(goal, false);
    assert!(!world.stand_is_parked());
    assert!(
        world
            .stand
            .joints
            .iter()
            .all(|j| world.multibody_joints.get(*j).is_some())
    );
    assert_eq!(world.stand_coordinates(), start);
    for _ in 0..1000 {
        world.step();
    }
    let now = world.stand_coordinates();
    let off = (0..3).map(|i| (now[i] - goal[i]).abs()).fold(0.0, f64::max);
    eprintln!("the unlocked stand is {off:.2e} from its goal after 1 s");
    assert!(off < 1e-4, "the stand is {off} from its goal: {now:?} against {goal:?}");
}
