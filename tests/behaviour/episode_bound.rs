//! An episode's solver substeps are bounded by a stated limit
//! (`MAX_EPISODE_SUBSTEPS`, 1e8): a scene over it does not load, with one
//! error naming the keys, and `design` reports the bound, so it never passes
//! a scene `run` would refuse or take hours on.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::scene::{MAX_EPISODE_SUBSTEPS, episode_substeps_bound, load_scene};

#[test]
fn a_scene_over_the_episode_bound_is_refused_naming_the_keys() {
    let scene = repo().join("scenes/paper-exp1.toml");
    let scene = scene.to_str().unwrap();
    // dt 1e-5 with 60 s watchdogs (and moves and settles as long), the
    // substeps forced to one: 1.74e8 substeps.
    let long = [
        "--set",
        "simulation.max_solver_iterations=1",
        "--set",
        "simulation.dt_s=1e-5",
        "--set",
        "simulation.watchdog_s=60",
        "--set",
        "simulation.move_time_s=60",
        "--set",
        "simulation.settle_time_s=60",
    ];
    for command in ["run", "design"] {
        let mut args = vec![command, scene];
        args.extend(long);
        let out = basecal(&args);
        assert!(!out.status.success(), "{command}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        for part in [
            "paper-exp1.toml: simulation: an episode may take 1.74e8 solver substeps, more than the limit 1e8",
            "simulation.watchdog_s 60 · ((robots 2 + 5) · contacts 4 + 1)",
            "simulation.max_solver_iterations 1 / simulation.dt_s 1e-5",
            "simulation.free_motion_dt_s",
        ] {
            assert!(stderr.contains(part), "expected {part:?} in: {stderr}");
        }
    }
    // Just under: 30 s watchdogs give 8.7e7, and the scene loads.
    let mut args = vec!["design", scene];
    args.extend(&long[..6]);
    args.extend([
        "--set",
        "simulation.watchdog_s=30",
        "--set",
        "simulation.move_time_s=0.4",
    ]);
    let out = basecal(&args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("PASS  episode length: at most 870 s of simulated time and 8.7e7 solver substeps"),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn shipped_scenes_are_far_inside_the_bound() {
    for name in [
        "paper-exp1.toml",
        "paper-exp2.toml",
        "ur5e-scara-6m.toml",
        "ur5e-scara-6m-kincal.toml",
    ] {
        let scene = load_scene(&repo().join("scenes").join(name)).unwrap();
        let bound = episode_substeps_bound(&scene.simulation, scene.robots.len(), scene.contacts.len());
        // At the most substeps the settle may raise them to (16).
        assert!(bound < MAX_EPISODE_SUBSTEPS / 5.0, "{name}: {bound}");
    }
    let paper = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    assert_eq!(
        episode_substeps_bound(&paper.simulation, 2, 4).round(),
        2_320_000.0,
        "145 s at 1 ms, up to 16 substeps"
    );
}

/// `simulation.convergence_check` presses again at 2, 4 and 8 times the
/// step density, each press again at most its first press's time plus 12
/// `watchdog_s` (a settle's own bound): the bound grows by `(episode time +
/// contacts · 12 · watchdog_s) · density · 14`, and the limit is ten times the unchecked one, so every
/// shipped scene still loads with the check.
#[test]
fn the_convergence_check_widens_the_bound_and_its_limit() {
    use basecal::scene::{CHECKED_EPISODE_SUBSTEPS_FACTOR, episode_substeps_limit};
    let paper = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    let mut checked = paper.simulation;
    checked.convergence_check = true;
    // 145 s and 4 presses of 60 s more at 16 substeps per 1 ms, at 2 + 4 + 8 times.
    assert_eq!(
        episode_substeps_bound(&checked, 2, 4).round(),
        2_320_000.0 + (145.0 + 240.0) * 16_000.0 * 14.0
    );
    assert_eq!(episode_substeps_limit(&paper.simulation), MAX_EPISODE_SUBSTEPS);
    assert_eq!(
        episode_substeps_limit(&checked),
        MAX_EPISODE_SUBSTEPS * CHECKED_EPISODE_SUBSTEPS_FACTOR
    );
    for name in ["paper-exp1.toml", "ur5e-scara-6m-kincal.toml"] {
        let path = repo().join("scenes").join(name);
        let out = basecal(&[
            "design",
            path.to_str().unwrap(),
            "--set",
            "simulation.convergence_check=true",
        ]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(stdout.contains("PASS  episode length"), "{name}: {stdout}");
    }
}
