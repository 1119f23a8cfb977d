//! The settle's own convergence: settled means at rest (the drift limits
//! shrink with the press's time constant, so a 3× or 5× longer settle
//! reads the same within 1 µrad and 1 µm on a soft, overdamped press); a
//! settle extrapolates the distance still to travel from its drift's decay
//! (a ball creeping along the edge of its friction band); a settle whose
//! drift still falls keeps its substeps (the kincal scene's SCARA near its
//! straight elbow in a 55° cup), one whose needle chatters doubles its
//! Gauss-Seidel iterations (the same SCARA, and at friction 0); `simulation.convergence_check` presses each
//! reading again at half the time steps until it stays, and then reads
//! what a converged reference reads.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{Episode, NoObserver, run_episode};

use crate::common::{kincal_contact, largest_difference};

fn episode_of(scene: &str, texts: &[&str]) -> Episode {
    let overrides: Vec<Override> = texts.iter().map(|t| Override::parse(t).unwrap()).collect();
    let scene = load_scene_with(Path::new(scene), &overrides, PlanRanges::Check).unwrap();
    run_episode(&scene, scene.seed, &mut NoObserver).unwrap()
}

#[test]
fn a_soft_overdamped_press_reads_the_same_after_a_longer_settle() {
    let soft = [
        "robots.*.press.lateral_stiffness_n_per_m=1000",
        "robots.*.press.lateral_damping_n_s_per_m=3000",
        "simulation.watchdog_s=60",
    ];
    let with_settle = |seconds: f64| {
        let settle = format!("simulation.settle_time_s={seconds}");
        let mut texts = soft.to_vec();
        texts.push(&settle);
        episode_of("scenes/ur5e-scara-6m.toml", &texts)
    };
    let once = with_settle(0.05);
    for factor in [3.0, 5.0] {
        let longer = with_settle(0.05 * factor);
        let (joint, tip) = largest_difference(&once, &longer);
        println!(
            "{factor}x settle: joints {:.4} µrad, tip {:.4} µm",
            joint * 1e6,
            tip * 1e6
        );
        assert!(joint < 1e-6 && tip < 1e-6, "{factor}x: {joint} rad, {tip} m");
    }
}

/// A ball at the edge of its friction band creeps along it, slowing with a
/// time constant of seconds, not the press's: the kincal scene's UR5e at
/// `contacts[1]` at friction 0.9 (its spring pulls 2.0 N at the seat
/// point, friction holds a ball from 1.05 N). The settle extrapolates the
/// distance still to travel from the drift's decay, counts a falling drift
/// as progress, and reads where the ball rests: still 3 s longer, it reads
/// within 1 µrad (at a drift limit alone it read 20-30 µrad short of rest,
/// or ended in the watchdog). It takes about 45 s: a one-contact episode
/// has 40 s at the shipped `watchdog_s`, so it gets 10.
#[test]
fn a_ball_creeping_along_its_friction_bands_edge_settles_at_rest() {
    let with_settle = |seconds: f64| {
        let settle = format!("simulation.settle_time_s={seconds}");
        kincal_contact(1, &["stand.cup.friction=0.9", "simulation.watchdog_s=10", &settle]).unwrap()
    };
    let (once, longer) = (with_settle(0.05), with_settle(3.0));
    let (joint, tip) = largest_difference(&once, &longer);
    let contact = &once.contacts[0];
    println!(
        "settled in {:.2} s, {:.1} µm off its seat; 3 s still: joints {:.3} µrad, tip {:.3} µm",
        contact.settle_time_s,
        contact.seating_error_m() * 1e6,
        joint * 1e6,
        tip * 1e6
    );
    assert!(
        contact.seating_error_m() > 100e-6,
        "friction holds the ball off its seat"
    );
    assert!(joint < 1e-6 && tip < 1e-6, "{joint} rad, {tip} m");
}

/// A settle that makes progress keeps its substeps: the kincal scene's
/// SCARA at `contacts[18]` (its elbow nearly straight) in a 55° cup, with a
/// 2 s watchdog, has not come to rest after 60 % of it, where a settle
/// without progress doubles its substeps; its joints' drift still falls,
/// so it settles on at one substep, past the watchdog, and seats (until
/// the drift's fall counted as progress it doubled to 2 substeps and
/// settled in 2.65 s).
#[test]
fn a_settle_that_makes_progress_keeps_its_substeps() {
    let watchdog_s = 2.0;
    let watchdog = format!("simulation.watchdog_s={watchdog_s}");
    let episode_55 = kincal_contact(18, &["stand.cup.half_angle_deg=55", &watchdog]).unwrap();
    let contact = &episode_55.contacts[0];
    println!(
        "55° cup, kincal contacts[18] alone: {} substeps, settled in {:.2} s, seating error {:.3} µm",
        contact.solver_substeps,
        contact.settle_time_s,
        contact.seating_error_m() * 1e6
    );
    assert_eq!(contact.solver_substeps, 1);
    assert!(contact.settle_time_s > 0.6 * watchdog_s, "{}", contact.settle_time_s);
    assert!(contact.seating_error_m() < 1e-5, "{}", contact.seating_error_m());
    // At `ur5e-scara-6m`'s shipped settings nothing doubles.
    let shipped = episode_of("scenes/ur5e-scara-6m.toml", &[]);
    assert!(shipped.contacts.iter().all(|c| c.solver_substeps == 1));
}

/// A settle that does not come to rest raises its solver: the kincal
/// scene's SCARA at `contacts[17]` (its elbow nearly straight) at friction
/// 0 chatters at one substep and one Gauss-Seidel iteration without coming
/// to rest (until the chatter check it doubled its substeps after 60 % of
/// the watchdog; now its Gauss-Seidel iterations double first), and seats.
#[test]
fn a_settle_without_rest_raises_its_solver() {
    let episode = kincal_contact(17, &["stand.cup.friction=0"]).unwrap();
    let contact = &episode.contacts[0];
    println!(
        "friction 0, kincal contacts[17] alone: {} substeps, {} Gauss-Seidel iterations, settled in {:.2} s, seating error {:.3} µm",
        contact.solver_substeps,
        contact.solver_pgs_iterations,
        contact.settle_time_s,
        contact.seating_error_m() * 1e6
    );
    assert!(
        contact.solver_substeps >= 2 || contact.solver_pgs_iterations >= 2,
        "{} substeps, {} iterations",
        contact.solver_substeps,
        contact.solver_pgs_iterations
    );
    assert!(contact.seating_error_m() < 1e-6, "{}", contact.seating_error_m());
}

#[test]
fn the_convergence_check_presses_each_reading_again_until_it_stays() {
    let checked = episode_of("scenes/paper-exp1.toml", &["simulation.convergence_check=true"]);
    for contact in &checked.contacts {
        let (joint, tip) = contact.convergence_change.expect("checked");
        // At least one halving of the scene's 1 ms step, at most three.
        assert!(
            contact.contact_dt_s <= 0.0005 + 1e-15 && contact.contact_dt_s >= 0.000125 - 1e-15,
            "{}",
            contact.contact_dt_s
        );
        let stayed = joint <= 5e-7 && tip <= 5e-7;
        assert!(
            stayed || contact.contact_dt_s < 0.00013,
            "{joint} {tip} at {}",
            contact.contact_dt_s
        );
    }
    let unchecked = episode_of("scenes/paper-exp1.toml", &[]);
    assert!(unchecked.contacts.iter().all(|c| c.convergence_change.is_none()));
    let (joint, tip) = largest_difference(&checked, &unchecked);
    println!(
        "checked against the scene's 1 ms step: joints {:.4} µrad, tip {:.4} µm",
        joint * 1e6,
        tip * 1e6
    );
    assert!(joint < 1e-6 && tip < 1e-6, "{joint} {tip}");
}

/// A drift that decays over many progress checks is progress: on
/// `ur5e-scara-6m` at 1000 N/m the convergence check's press at half the
/// step leaves the UR5e's wrist joints drifting 2-4e-6 rad/s for seconds,
/// falling less than 10 % per check (at 7216b4b, whose drift mark moved
/// every check, that press ran out of the check's time at `contacts[0]`);
/// with the mark kept from the last progress every reading settles and
/// stays within the check's tolerance or at its finest step.
#[test]
fn a_slowly_decaying_drift_is_progress_in_the_convergence_check() {
    let checked = episode_of(
        "scenes/ur5e-scara-6m.toml",
        &[
            "robots.*.press.lateral_stiffness_n_per_m=1000",
            "simulation.convergence_check=true",
        ],
    );
    for contact in &checked.contacts {
        let (joint, tip) = contact.convergence_change.expect("checked");
        let stayed = joint <= 5e-7 && tip <= 5e-7;
        assert!(
            stayed || contact.contact_dt_s < 0.00013,
            "{joint} {tip} at {}",
            contact.contact_dt_s
        );
    }
}

/// Where the scene's steps are not enough, the check finds the reading a
/// converged reference has: the kincal scene's SCARA at `contacts[19]`
/// (its elbow nearly straight, so a tip moved 0.2 µm turns its first two
/// joints by µrad) reads within 1 µrad and 1 µm of the same contact at 8
/// substeps of 0.25 ms with a 1 ms free-motion step and the stand locked
/// within 1e-7 of its goal, as the check locks it.
#[test]
fn the_convergence_check_reads_what_a_converged_reference_reads() {
    let single = |texts: &[&str]| kincal_contact(19, texts).unwrap();
    let reference = single(&[
        "simulation.solver_iterations=8",
        "simulation.max_solver_iterations=8",
        "simulation.dt_s=0.00025",
        "simulation.free_motion_dt_s=0.001",
        "simulation.stand_lock_tolerance=1e-7",
    ]);
    let checked = single(&["simulation.convergence_check=true"]);
    let unchecked = single(&[]);
    let (joint, tip) = largest_difference(&checked, &reference);
    let (joint_unchecked, tip_unchecked) = largest_difference(&unchecked, &reference);
    println!(
        "against the reference: checked (at {} ms) {:.3} µrad, {:.3} µm; unchecked {:.3} µrad, {:.3} µm",
        checked.contacts[0].contact_dt_s * 1e3,
        joint * 1e6,
        tip * 1e6,
        joint_unchecked * 1e6,
        tip_unchecked * 1e6
    );
    assert!(joint < 1e-6 && tip < 1e-6, "{joint} rad, {tip} m");
}

#[test]
fn a_substep_cap_below_the_start_is_refused() {
    let overrides = [Override::parse("simulation.max_solver_iterations=0").unwrap()];
    let error = load_scene_with(
        Path::new("scenes/ur5e-scara-6m-kincal.toml"),
        &overrides,
        PlanRanges::Check,
    )
    .unwrap_err()
    .to_string();
    assert!(
        error.contains("simulation.max_solver_iterations") && error.contains("below simulation.solver_iterations 1"),
        "{error}"
    );
}

/// The convergence check presses again from a copy of the world: a copy
/// taken mid-move steps exactly as the original does (bodies, joints,
/// contacts and islands copied; a new pipeline holds no state).
#[test]
fn a_copied_world_steps_as_the_original() {
    let scene = load_scene_with(Path::new("scenes/paper-exp1.toml"), &[], PlanRanges::Check).unwrap();
    let mut world = basecal::twin::world::TwinWorld::build(&scene).unwrap();
    world.set_step(0.001, 1);
    let mut goal = scene.robots[0].home_joints.clone();
    goal[0] += 0.2;
    world.set_arm_targets(0, &goal);
    for _ in 0..150 {
        world.step();
    }
    let mut copy = world.clone();
    for _ in 0..300 {
        world.step();
        copy.step();
    }
    assert!(
        world.arm_joints(0)[0] - scene.robots[0].home_joints[0] > 0.01,
        "the arm moved"
    );
    assert_eq!(world.arm_joints(0), copy.arm_joints(0));
    assert_eq!(world.tip_pose(1), copy.tip_pose(1));
    assert_eq!(world.time_s, copy.time_s);
}

/// `simulation.stand_lock_tolerance` (default 1e-7) is where a stand move
/// locks; out of its range it is refused by name.
#[test]
fn the_stand_lock_tolerance_has_a_default_and_is_bounded() {
    let scene = |texts: &[&str]| {
        let overrides: Vec<Override> = texts.iter().map(|t| Override::parse(t).unwrap()).collect();
        load_scene_with(Path::new("scenes/paper-exp1.toml"), &overrides, PlanRanges::Check)
    };
    assert_eq!(scene(&[]).unwrap().simulation.stand_lock_tolerance(), 1e-7);
    let checked = scene(&["simulation.convergence_check=true"]).unwrap();
    assert_eq!(checked.simulation.stand_lock_tolerance(), 1e-7);
    let set = scene(&[
        "simulation.convergence_check=true",
        "simulation.stand_lock_tolerance=2e-6",
    ])
    .unwrap();
    assert_eq!(set.simulation.stand_lock_tolerance(), 2e-6);
    let error = scene(&["simulation.stand_lock_tolerance=0.01"])
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("simulation.stand_lock_tolerance") && error.contains("0.01"),
        "{error}"
    );
}

/// A needle whose solve leaves its tip moving while it goes nowhere (the
/// velocity the solver ends a step with is not the one that moved the
/// tip) chatters; the settle doubles its Gauss-Seidel iterations. The
/// kincal scene's SCARA at `contacts[17]` (its elbow nearly straight)
/// chatters at one; raised, it seats and reads the press's force.
#[test]
fn a_chattering_settle_doubles_its_gauss_seidel_iterations() {
    let episode = kincal_contact(17, &[]).unwrap();
    let contact = &episode.contacts[0];
    println!(
        "kincal contacts[17] alone: {} Gauss-Seidel iterations, {} substeps, settled in {:.2} s, seating error {:.3} µm, axial force {:.3} N",
        contact.solver_pgs_iterations,
        contact.solver_substeps,
        contact.settle_time_s,
        contact.seating_error_m() * 1e6,
        contact.contact_force_n
    );
    assert!(contact.solver_pgs_iterations >= 2, "{}", contact.solver_pgs_iterations);
    assert!(contact.seating_error_m() < 1e-6, "{}", contact.seating_error_m());
    assert!(
        (contact.contact_force_n - 20.0).abs() < 0.4,
        "{}",
        contact.contact_force_n
    );
    // At `ur5e-scara-6m`'s shipped settings nothing chatters.
    let shipped = episode_of("scenes/ur5e-scara-6m.toml", &[]);
    assert!(shipped.contacts.iter().all(|c| c.solver_pgs_iterations == 1));
}

/// The kincal scene at friction 1 in a 45° cup with a 5 N press and a
/// 10 000 N/m lateral spring (2 mm of teaching error): at one Gauss-Seidel
/// iteration the UR5e's needle at `contacts[9]` hovered a few µm off the
/// wall with the solver's tip speed at 45 mm/s for the settle's whole 60 s
/// (a watchdog); the chattering settle raises the iterations and every
/// contact settles.
#[test]
fn a_chattering_needle_at_the_friction_limit_settles() {
    let episode = episode_of(
        "scenes/ur5e-scara-6m-kincal.toml",
        &[
            "simulation.press_force_n=5",
            "stand.cup.friction=1",
            "robots.*.press.lateral_stiffness_n_per_m=10000",
            "stand.cup.half_angle_deg=45",
            "teaching_error_m=0.002",
        ],
    );
    let raised: Vec<usize> = episode
        .contacts
        .iter()
        .filter(|c| c.solver_pgs_iterations > 1)
        .map(|c| c.index)
        .collect();
    println!("settled every contact; Gauss-Seidel iterations raised at {raised:?}");
    assert_eq!(episode.contacts.len(), 28);
    assert!(raised.contains(&9), "{raised:?}");
}
