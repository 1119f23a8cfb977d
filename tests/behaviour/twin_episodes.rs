//! Physics episodes: every shipped scene loads and runs; an episode is
//! deterministic for a seed; in `paper-exp1` without noise the arm's joint
//! readings match the paper's and the transform is recovered within 0.05 mm
//! and 5e-5 rad; seating error comes from the physics (non-zero, smaller
//! than the teaching error, larger with friction and servo stiffness); bad
//! plans are clear errors naming the contact.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::readings::Readings;
use basecal::scene::{Scene, SensorFile, load_scene};
use basecal::solve::{Method, SolveOptions, solve};
use basecal::twin::{Episode, NoObserver, run_episode};
use std::path::Path;

fn scene(name: &str) -> Scene {
    load_scene(&repo().join("scenes").join(name)).unwrap()
}

fn noise_free(mut scene: Scene) -> Scene {
    let exact = SensorFile::default();
    scene.sensors.joint = exact;
    scene.sensors.laser = exact;
    scene.sensors.angle = exact;
    scene.sensors.displacement = exact;
    scene.teaching_error_m = 0.0;
    scene
}

fn run(scene: &Scene) -> Episode {
    run_episode(scene, scene.seed, &mut NoObserver).unwrap()
}

fn solve_episode(scene: &Scene, episode: &Episode, method: Method) -> basecal::solve::Solution {
    let readings = Readings::from_file(&episode.readings, &scene.path, Path::new(".")).unwrap();
    solve(&readings, method, &SolveOptions::default()).unwrap()
}

fn mean_seating_m(episode: &Episode) -> f64 {
    episode.contacts.iter().map(|c| c.seating_error_m()).sum::<f64>() / episode.contacts.len() as f64
}

#[test]
fn every_shipped_scene_runs_and_solves() {
    let mut names: Vec<String> = std::fs::read_dir(repo().join("scenes"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 3, "{names:?}");
    for name in names {
        let scene = scene(&name);
        let episode = run(&scene);
        assert_eq!(episode.contacts.len(), scene.contacts.len(), "{name}");
        // A `-kincal` scene has uncalibrated robots (mm off uncalibrated):
        // it is meant to be solved with the calibration.
        let solution = if name.ends_with("-kincal.toml") {
            let readings = Readings::from_file(&episode.readings, &scene.path, Path::new(".")).unwrap();
            let calibration = Some(basecal::solve::kinematics::Calibration::OffsetsAndLengths);
            basecal::solve::solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), calibration).unwrap()
        } else {
            solve_episode(&scene, &episode, Method::Ml)
        };
        for t in &solution.transforms {
            let e = t.error.unwrap();
            eprintln!(
                "{name}: {} e_tran {:.4} mm e_rot {:.2e} rad",
                t.robot,
                e.tran_m * 1e3,
                e.rot_geodesic_rad
            );
            assert!(e.tran_m < 5e-3, "{name}: {e:?}");
        }
    }
}

#[test]
fn episodes_are_deterministic_for_a_seed() {
    let scene = scene("paper-exp1.toml");
    let first = serde_json::to_string(&run(&scene).readings).unwrap();
    let second = serde_json::to_string(&run(&scene).readings).unwrap();
    assert_eq!(first, second);
    let other = serde_json::to_string(&run_episode(&scene, scene.seed + 1, &mut NoObserver).unwrap().readings).unwrap();
    assert_ne!(first, other, "the seed changes the sensor draws");
}

#[test]
fn paper_exp1_without_noise_reproduces_the_paper() {
    let scene = noise_free(scene("paper-exp1.toml"));
    let episode = run(&scene);
    // The paper's noise-free joint values (section 4.2), ±1.5708 as ±π/2.
    let half_pi = std::f64::consts::FRAC_PI_2;
    let expected: [&[f64]; 4] = [
        &[0.6283, -half_pi, 0.0, 0.0, half_pi, 0.0],
        &[-0.6283, -half_pi, 0.0, 0.0, half_pi, 0.0],
        &[-0.4488, 0.0, 0.0, 0.0],
        &[0.4488, 0.0, 0.0, 0.0],
    ];
    for (contact, want) in episode.contacts.iter().zip(expected) {
        for (j, (got, want)) in contact.joints_read.iter().zip(want).enumerate() {
            assert!(
                (got - want).abs() < 2e-3,
                "contact {} joint {j}: {got} vs {want}",
                contact.index
            );
        }
    }
    for method in [Method::Rigid, Method::Ml, Method::Paper] {
        let solution = solve_episode(&scene, &episode, method);
        let e = solution.transforms[0].error.unwrap();
        eprintln!(
            "noise-free paper-exp1 {method:?}: e_tran {:.2e} m, e_rot {:.2e} rad",
            e.tran_m, e.rot_geodesic_rad
        );
        assert!(
            e.tran_m < 5e-5 && e.rot_geodesic_rad < 5e-5 && e.rot_rad < 5e-5,
            "{method:?}: {e:?}"
        );
    }
}

#[test]
fn seating_error_comes_from_the_physics() {
    use basecal::scene::PressMode;
    let mut base = noise_free(scene("paper-exp1.toml"));
    base.teaching_error_m = 1e-3;
    let episode = run(&base);
    for c in &episode.contacts {
        let taught = (c.taught_world_m - c.seat_world_m).norm();
        assert!((taught - 1e-3).abs() < 1e-5, "the taught point is 1 mm off: {taught}");
        let e = c.seating_error_m();
        assert!(
            e > 0.0 && e < 1e-5,
            "contact {}: force mode centres the needle (law: 20 N · tan(45° − φ) / 2000 N/m > 1 mm): seating error {e}",
            c.index
        );
    }
    let force_mode = mean_seating_m(&episode);

    // Friction 0.5 still lets the force mode centre a 1 mm offset (law: 3.3 mm).
    let mut sticky = base.clone();
    sticky.cup.friction = 0.5;
    let with_friction = mean_seating_m(&run(&sticky));

    // The stiff joint position press cannot: the cone would have to bend the arm.
    let mut position = base.clone();
    for robot in &mut position.robots {
        robot.press.mode = PressMode::Position;
    }
    let position_press = mean_seating_m(&run(&position));
    eprintln!(
        "mean seating error with 1 mm teaching error: force mode {:.4} µm; friction 0.5: {:.4} µm; position press {:.4} mm",
        force_mode * 1e6,
        with_friction * 1e6,
        position_press * 1e3
    );
    assert!(
        with_friction < 1e-5,
        "force mode centres at friction 0.5 too: {with_friction}"
    );
    assert!(
        position_press > 10.0 * force_mode.max(1e-6),
        "the position press leaves the needle off centre: {position_press}"
    );
}

/// Every ball of an episode seated: within `HELD_OFF_SEAT_M` of its seat.
fn assert_all_seated(episode: &Episode, case: &str) {
    for c in &episode.contacts {
        assert!(
            c.seating_error_m() < basecal::twin::HELD_OFF_SEAT_M,
            "{case}: contact {} rests {:.3} µm off its seat",
            c.index,
            c.seating_error_m() * 1e6
        );
    }
}

/// The contacts of an episode whose ball friction holds off its seat, at
/// least four of them.
fn held_off_seat<'a>(episode: &'a Episode, case: &str) -> Vec<&'a basecal::twin::ContactOutcome> {
    let held: Vec<_> = episode
        .contacts
        .iter()
        .filter(|c| c.seating_error_m() > basecal::twin::HELD_OFF_SEAT_M)
        .collect();
    assert!(
        held.len() >= 4,
        "{case}: only {} balls held off their seats",
        held.len()
    );
    held
}

/// The cup stops centring the ball where the statics of the cone's wall
/// says: `ur5e-scara-6m` (45°, μ 0.05, 20 N, 1 mm of teaching error) with
/// its lateral spring at 0.95 of the largest stiffness that centres a ball
/// (`Scene::centring_pull_limit_n` over the teaching error, 18 095 N/m)
/// seats every ball, and at 1.05 friction holds most of them off their
/// seats, the wrist sensor reading the limit's pull across the axis.
#[test]
fn the_cup_stops_centring_where_the_cones_statics_says() {
    let shipped = scene("ur5e-scara-6m.toml");
    let limit_n = shipped.centring_pull_limit_n(shipped.simulation.press_force_n).unwrap();
    assert!((limit_n - 18.0951).abs() < 1e-3, "{limit_n}");
    let largest = limit_n / shipped.teaching_error_m;
    let at = |fraction: f64| {
        let mut trial = shipped.clone();
        for robot in &mut trial.robots {
            robot.press.lateral_stiffness_n_per_m = fraction * largest;
        }
        run(&trial)
    };
    assert_all_seated(&at(0.95), "0.95 of the limit");
    let above = at(1.05);
    let held = held_off_seat(&above, "1.05 of the limit");
    let mut lateral: Vec<f64> = held.iter().map(|c| c.lateral_force_n).collect();
    lateral.sort_by(f64::total_cmp);
    let median = lateral[lateral.len() / 2];
    assert!(
        (median / limit_n - 1.0).abs() < 0.02,
        "the held balls' lateral force {lateral:?} N against the limit {limit_n} N"
    );
}

/// The reading procedure lets the cup centre a ball the press's stiff
/// lateral spring held off its seat: `ur5e-scara-6m` at 20 000 N/m (a 20 N
/// pull at the seat, against the 18.10 N from which friction holds a ball
/// at 20 N) with `read_force_n`. The spring, let go at the held tip, pulls
/// the ball back with 20 − 18.10 = 1.90 N as it slides to its seat: below
/// the 2.26 N limit at 2.5 N every ball seats; above the 1.36 N at 1.5 N
/// friction holds them, at that limit's pull across the axis.
#[test]
fn the_reading_procedure_lets_the_cup_centre_a_held_ball() {
    let shipped = scene("ur5e-scara-6m.toml");
    let at = |read_force_n: f64| {
        let mut trial = shipped.clone();
        for robot in &mut trial.robots {
            robot.press.lateral_stiffness_n_per_m = 20_000.0;
            robot.press.read_force_n = Some(read_force_n);
        }
        run(&trial)
    };
    assert_all_seated(&at(2.5), "read at 2.5 N");
    let limit_n = shipped.centring_pull_limit_n(1.5).unwrap();
    let read_low = at(1.5);
    for c in held_off_seat(&read_low, "read at 1.5 N") {
        assert!(
            (c.lateral_force_n / limit_n - 1.0).abs() < 0.03,
            "read at 1.5 N: contact {} reads {} N across the axis against the limit {limit_n} N",
            c.index,
            c.lateral_force_n
        );
    }
}

/// An episode's failure: its kind (a caller matches on it) and its message.
fn episode_failure(scene: &Scene) -> (basecal::error::EpisodeFailure, String) {
    match run_episode(scene, scene.seed, &mut NoObserver) {
        Ok(_) => panic!("the episode should fail"),
        Err(e @ basecal::error::Error::Episode { failure, .. }) => (failure, e.to_string()),
        Err(e) => panic!("not an episode's failure: {e:?}"),
    }
}

#[test]
fn unreachable_plans_are_errors_naming_the_contact() {
    let extend = |by: f64| {
        let mut far = scene("paper-exp1.toml");
        if let basecal::stand::CupReading::Rod { rod_length_m, .. } = &mut far.contacts[2].reading {
            *rod_length_m += by;
        }
        let (failure, message) = episode_failure(&far);
        assert_eq!(failure, basecal::error::EpisodeFailure::Unreachable, "{message}");
        message
    };
    use basecal::error::EpisodeFailure;
    // The third contact's cup 0.3 m further out: beyond the SCARA's reach.
    let message = extend(0.3);
    assert!(
        message.contains("contacts[2]") && message.contains("robot 'scara' cannot reach"),
        "{message}"
    );
    // 1 m further: beyond the rod's travel.
    let message = extend(1.0);
    assert!(
        message.contains("contacts[2]") && message.contains("outside the rod length range [0.5, 5]"),
        "{message}"
    );

    let mut hurried = scene("paper-exp1.toml");
    hurried.simulation.watchdog_s = 0.02;
    let (failure, message) = episode_failure(&hurried);
    assert_eq!(failure, EpisodeFailure::Watchdog, "{message}");
    assert!(
        message.contains("contacts[0]") && message.contains("watchdog"),
        "{message}"
    );

    let mut missed = noise_free(scene("paper-exp1.toml"));
    missed.teaching_error_m = 3.0 * missed.cup.rim_radius_m;
    let (failure, message) = episode_failure(&missed);
    assert_eq!(failure, EpisodeFailure::MissedCup, "{message}");
    assert!(
        message.contains("contacts[0]")
            && message.contains("past its taught point in force mode without touching the cup"),
        "{message}"
    );
}

#[test]
fn an_arm_hitting_the_stand_is_an_error() {
    let mut high = scene("paper-exp1.toml");
    // Lift the stand 0.25 m: the rod swings into the SCARA's outer arm.
    high.world_from_stand.translation.vector.z += 0.25;
    let (failure, message) = episode_failure(&high);
    assert_eq!(failure, basecal::error::EpisodeFailure::Collision, "{message}");
    assert!(
        message.contains("contacts[2]") && message.contains("robot 'scara' link 'arm_2' collides with the stand"),
        "{message}"
    );
}

/// Settled means settled: three times the settle time moves no seated tip
/// (the mean over the last settle window) by 1 µm and no joint reading by
/// 1 µrad (or 1 µm), in every shipped physics scene.
#[test]
fn a_three_times_longer_settle_changes_no_reading() {
    for name in ["paper-exp1.toml", "paper-exp2.toml", "ur5e-scara-6m.toml"] {
        let short = scene(name);
        let mut long = short.clone();
        long.simulation.settle_time_s *= 3.0;
        let (a, b) = (run(&short), run(&long));
        let mut worst_tip: f64 = 0.0;
        let mut worst_joint: f64 = 0.0;
        for (x, y) in a.contacts.iter().zip(&b.contacts) {
            worst_tip = worst_tip.max((x.tip_world_m - y.tip_world_m).norm());
            for (p, q) in x.joints_true.iter().zip(&y.joints_true) {
                worst_joint = worst_joint.max((p - q).abs());
            }
        }
        eprintln!(
            "{name}: settle {} s → {} s: largest tip change {:.3} µm, largest joint change {:.3} µrad",
            short.simulation.settle_time_s,
            long.simulation.settle_time_s,
            worst_tip * 1e6,
            worst_joint * 1e6
        );
        assert!(worst_tip < 1e-6, "{name}: a seated tip moved {worst_tip} m");
        assert!(worst_joint < 1e-6, "{name}: a joint moved {worst_joint} rad");
    }
}

/// The coarse free-motion step changes no reading: the same episodes
/// stepped at `dt_s` throughout seat every needle within 1 µm of the
/// default (4 ms away from the cups), in far fewer steps.
#[test]
fn the_free_motion_step_changes_no_seated_tip() {
    for name in ["paper-exp1.toml", "ur5e-scara-6m.toml"] {
        let coarse = scene(name);
        let mut fine = coarse.clone();
        fine.simulation.free_motion_dt_s = Some(fine.simulation.dt_s);
        assert!(coarse.simulation.free_motion_dt_s() > 2.0 * coarse.simulation.dt_s);
        let (a, b) = (run(&coarse), run(&fine));
        let worst_tip = a
            .contacts
            .iter()
            .zip(&b.contacts)
            .map(|(x, y)| (x.tip_world_m - y.tip_world_m).norm())
            .fold(0.0, f64::max);
        eprintln!(
            "{name}: free-motion step {} s against {} s: largest tip change {:.3} µm, steps {} against {}",
            coarse.simulation.free_motion_dt_s(),
            fine.simulation.dt_s,
            worst_tip * 1e6,
            a.steps,
            b.steps
        );
        assert!(worst_tip < 1e-6, "{name}: a seated tip moved {worst_tip} m");
        assert!(
            a.steps < b.steps * 3 / 4,
            "{name}: {} steps against {}",
            a.steps,
            b.steps
        );
    }
}

/// Common random numbers: each source draws from its own stream, so giving
/// the laser a noise model leaves every encoder reading and every other
/// stand reading of the episode exactly as it was.
#[test]
fn changing_one_sensor_keeps_every_other_draw() {
    use basecal::scene::SensorKind;
    let base = scene("paper-exp1.toml");
    let mut noisy_laser = base.clone();
    noisy_laser.sensors.laser = SensorFile {
        model: SensorKind::Gaussian,
        sigma: 1e-4,
        ..SensorFile::default()
    };
    let (a, b) = (run(&base), run(&noisy_laser));
    let mut laser_changed = false;
    for (x, y) in a.contacts.iter().zip(&b.contacts) {
        assert_eq!(x.joints_true, y.joints_true, "the physics is the same");
        assert_eq!(
            x.joints_read, y.joints_read,
            "contact {}: encoder draws changed",
            x.index
        );
        assert_eq!(
            x.stand_read[1..],
            y.stand_read[1..],
            "contact {}: angle or length draws changed",
            x.index
        );
        laser_changed |= x.stand_read[0] != y.stand_read[0];
    }
    assert!(laser_changed, "the laser's own readings change");
}

/// A needle tilted 15° from the cup axis seats its ball where the untilted
/// one does (to the physics floor) with the UR5e's wrist posed differently.
#[test]
fn a_tilted_needle_seats_like_an_untilted_one() {
    let base = scene("ur5e-scara-6m.toml");
    let mut tilted = base.clone();
    for contact in &mut tilted.contacts {
        if tilted.robots[contact.robot].name == "ur5e" {
            contact.needle_tilt_rad = [15f64.to_radians(), 0.0];
        }
    }
    let (a, b) = (run(&base), run(&tilted));
    let worst =
        |episode: &basecal::twin::Episode| episode.contacts.iter().map(|c| c.seating_error_m()).fold(0.0, f64::max);
    eprintln!(
        "needle tilted 15° (ur5e): largest seating error {:.2} µm, untilted {:.2} µm",
        worst(&b) * 1e6,
        worst(&a) * 1e6
    );
    for (x, y) in a.contacts.iter().zip(&b.contacts) {
        assert!(
            y.seating_error_m() < 5e-6,
            "contact {}: seating {} m",
            y.index,
            y.seating_error_m()
        );
        let moved = basecal::twin::largest_joint_difference(&x.joints_true, &y.joints_true);
        if base.robots[x.robot].name == "ur5e" {
            assert!(moved > 0.05, "contact {}: the wrist moved only {moved} rad", x.index);
        } else {
            assert!(moved < 1e-6, "contact {}: an untilted robot moved {moved}", x.index);
        }
    }
}

/// `press.rotational_damping_nm_s_per_rad` damps the needle's orientation in
/// the force law: the UR5e's wrist settles sooner (at 200 N·m·s/rad,
/// measured 0.89–1.19 s from the start of the descent instead of
/// 1.05–1.30 s), and the needle seats as well (0.01–0.22 µm).
#[test]
fn rotational_damping_settles_the_ur5e_sooner_and_seats_as_well() {
    let base = scene("ur5e-scara-6m.toml");
    let mut damped = base.clone();
    let ur5e = damped.robots.iter().position(|r| r.name == "ur5e").unwrap();
    damped.robots[ur5e].press.rotational_damping_nm_s_per_rad = 200.0;
    let (a, b) = (run(&base), run(&damped));
    for (x, y) in a.contacts.iter().zip(&b.contacts).filter(|(x, _)| x.robot == ur5e) {
        eprintln!(
            "contact {}: settle {:.3} s → {:.3} s, seating {:.2} µm → {:.2} µm",
            x.index,
            x.settle_time_s,
            y.settle_time_s,
            x.seating_error_m() * 1e6,
            y.seating_error_m() * 1e6
        );
        assert!(y.settle_time_s < x.settle_time_s - 0.05, "contact {}", x.index);
        assert!(
            y.seating_error_m() < 1e-6,
            "contact {}: {} m",
            x.index,
            y.seating_error_m()
        );
    }
}

/// The settle's watchdog counts the time in which the needle makes no
/// progress. The kincal scene's ur5e at contacts[11] (elbow 2.78 rad: its
/// drives' damping drags the tip) with a 5 N press slides its ball into the
/// cup for about 3 s; with a 1.5 s watchdog it still settles, where it
/// settles with the shipped 5 s. A needle that stops short of the
/// criterion still ends in the watchdog (the test below).
#[test]
fn a_needle_still_sliding_into_its_cup_outlives_the_watchdog() {
    let episode = |watchdog_s: f64| {
        let overrides = [
            "simulation.press_force_n=5".to_string(),
            format!("simulation.watchdog_s={watchdog_s}"),
        ]
        .map(|text| basecal::study::overrides::Override::parse(&text).unwrap());
        let mut scene = basecal::study::overrides::load_scene_with(
            &repo().join("scenes/ur5e-scara-6m-kincal.toml"),
            &overrides,
            basecal::scene::PlanRanges::Check,
        )
        .unwrap();
        scene.contacts = vec![scene.contacts[11]];
        run(&scene)
    };
    let (short, shipped) = (episode(1.5), episode(5.0));
    let (a, b) = (&short.contacts[0], &shipped.contacts[0]);
    assert!(a.settle_time_s > 3.0, "settled in {} s", a.settle_time_s);
    let joint_difference = a
        .joints_true
        .iter()
        .zip(&b.joints_true)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    println!(
        "settle {} s and {} s; joints {joint_difference:e} rad apart",
        a.settle_time_s, b.settle_time_s
    );
    assert!(joint_difference < 1e-6, "{joint_difference} rad");
}

/// A needle that never meets the settle criterion ends in one error line that
/// names the contact and every criterion's last value against its limit,
/// and the substeps and Gauss-Seidel iterations it ended at.
/// (A seated needle comes to rest exactly, at any speed limit: here the
/// still time left after the settle's two windows is shorter than asked.)
#[test]
fn a_settle_that_never_ends_names_each_criterion() {
    let output = basecal(&[
        "run",
        "scenes/paper-exp1.toml",
        "--set",
        "simulation.settle_time_s=4.95",
    ]);
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    for part in [
        "contacts[0]: watchdog: the needle of 'arm6' did not settle within 5 s",
        "limit 1e-3, the solver's tip speed",
        // Without progress the settle doubled its substeps to their most
        // (16), then its Gauss-Seidel iterations to theirs (8).
        "m/s at 16 substeps and 8 Gauss-Seidel iterations; joint",
        "per s, limit 5e-6; joints still to travel",
        "by their drift's decay, limit 1e-6; force change",
    ] {
        assert!(stderr.contains(part), "{part} in {stderr}");
    }
}

/// A locked stand's cups hang on fixed bodies, and an arm link reaching
/// through one is still an overlap with "a cup", as it is while the stand
/// carries them.
#[test]
fn an_arm_link_through_a_locked_cup_is_an_overlap() {
    use basecal::twin::world::TwinWorld;
    let mut scene = noise_free(scene("paper-exp1.toml"));
    scene.contacts.truncate(1);
    let planned = scene.contacts[0];
    let robot = planned.robot;
    let (seat, axis) = scene.seat_in_base(robot, &planned.reading);
    let needle = scene.needle_axis_base(robot, &planned);
    let chain = &scene.robots[robot].nominal.chain;
    let home = scene.robots[robot].home_joints.clone();
    let q_above = basecal::robot::needle_joints(chain, &(seat + axis * 0.015), &needle, &home).unwrap();
    // The tip 0.18 m below the seat: the flange (0.18 m up the needle) sits in the cone.
    let q_through = basecal::robot::needle_joints(chain, &(seat - axis * 0.18), &needle, &q_above).unwrap();
    for lock in [false, true] {
        let mut world = TwinWorld::build(&scene).unwrap();
        let at = world.stand_coordinates();
        world.command_stand(at, lock);
        for (q, overlaps) in [(&q_above, false), (&q_through, true)] {
            world.teleport_arm(robot, q);
            world.step();
            world.step();
            let found = world.arm_stand_overlap();
            assert_eq!(found.is_some(), overlaps, "lock {lock}: {found:?}");
            if let Some((arm, _, part)) = found {
                assert_eq!((arm, part.as_str()), (robot, "a cup"), "lock {lock}");
            }
        }
    }
}

/// A pivot tilted 0.02 rad (within the stated ±0.1 rad) loads the rod's
/// angle drive with the rod's weight, and its motor's spring alone holds it
/// 1.8e-5 rad short of its goal, outside the stand move's 1e-5 tolerance;
/// the stand's integral action takes it up, so the episode runs and every
/// contact seats (it ended in the stand-move watchdog at `contacts[2]`).
#[test]
fn a_tilted_pivot_still_reaches_its_stand_poses() {
    let overrides = [basecal::study::overrides::Override::parse("stand.as_built.pivot_tilt_rad=[0.01,-0.02]").unwrap()];
    let scene = basecal::study::overrides::load_scene_with(
        &repo().join("scenes/ur5e-scara-6m.toml"),
        &overrides,
        basecal::scene::PlanRanges::Check,
    )
    .unwrap();
    let episode = run_episode(&scene, scene.seed, &mut NoObserver).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(episode.contacts.len(), scene.contacts.len());
    for contact in &episode.contacts {
        assert!(contact.seating_error_m() < 1e-5, "{}", contact.seating_error_m());
    }
}
