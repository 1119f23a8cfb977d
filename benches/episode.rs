//! Episode speed report: `cargo bench --bench episode` (add
//! `--features profile` for rapier's own stages).
//!
//! Runs each shipped physics scene (headless, release) several times and
//! prints simulated seconds, wall seconds (min / median / max), their ratio,
//! the per-phase profile of the median run (µs per step: physics, rapier's
//! stages, controllers, overlap check, observer) and the process's peak
//! resident memory, and whether each scene meets its real-time target
//! (issue 12: paper-exp1 80x, ur5e-scara-6m 40x, medians).

#![allow(clippy::expect_used)]

use std::path::Path;
use std::time::Instant;

use basecal::scene::load_scene;
use basecal::twin::{NoObserver, Profile, run_episode_profiled};

fn peak_resident_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let runs = 7;
    // (scene, real-time target of the median run)
    for (name, target) in [("paper-exp1", 80.0), ("ur5e-scara-6m", 40.0)] {
        let scene = load_scene(&root.join("scenes").join(format!("{name}.toml"))).expect("scene");
        let mut walls = Vec::with_capacity(runs);
        let mut profiles: Vec<(f64, Profile)> = Vec::with_capacity(runs);
        let mut sim_s = 0.0;
        for _ in 0..runs {
            let started = Instant::now();
            let (episode, profile) = run_episode_profiled(&scene, scene.seed, &mut NoObserver).expect("episode");
            let wall = started.elapsed().as_secs_f64();
            walls.push(wall);
            profiles.push((wall, profile));
            sim_s = episode.sim_time_s;
        }
        walls.sort_by(f64::total_cmp);
        profiles.sort_by(|a, b| a.0.total_cmp(&b.0));
        let median = walls[runs / 2];
        let factor = sim_s / median;
        println!(
            "{name}: {sim_s:.2} s simulated; wall min {:.3} s, median {median:.3} s, max {:.3} s; {factor:.1}x real time (median); target {target}x: {}",
            walls[0],
            walls[runs - 1],
            if factor >= target { "met" } else { "NOT MET" }
        );
        println!("{}", profiles[runs / 2].1.table());
    }
    if let Some(mb) = peak_resident_mb() {
        println!("peak resident memory of this process: {mb:.1} MB");
    }
}
