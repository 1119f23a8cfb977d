//! Sweep throughput report: `cargo bench --bench sweep` (release), or
//! `cargo bench --bench sweep --profile dev` on a warm test build.
//!
//! Fast (not simulated) trials per second with 1 and 2 jobs (target: at
//! least 5000/s on 2 cores), and physics trials per second with 1 and 2
//! jobs and the parallel efficiency `rate(2) / (2·rate(1))` (target: at
//! least 0.8), against issue 12's physics targets with 1 job (paper-exp1
//! 6.8/s, ur5e-scara-6m 1.72/s: twice the rates when it was filed). Each
//! figure is the median of several runs.

#![allow(clippy::expect_used)]

use std::path::Path;

use basecal::solve::Method;
use basecal::study::sweep::{Mode, SweepSpec, run_sweep};

fn rate(scene: &str, mode: Mode, trials: usize, jobs: usize, runs: usize) -> (f64, f64, f64) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let spec = SweepSpec {
        scene_path: root.join("scenes").join(scene),
        overrides: Vec::new(),
        varies: Vec::new(),
        trials,
        mode,
        methods: Method::ALL.to_vec(),
        calibration: None,
        shard: None,
        jobs,
        progress: false,
    };
    let mut rates: Vec<f64> = (0..runs)
        .map(|_| {
            let (table, wall_s) = run_sweep(&spec).expect("sweep");
            assert!(table.rows.iter().all(|r| !r.status.is_failed()), "a trial failed");
            table.rows.len() as f64 / wall_s
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    (rates[0], rates[runs / 2], rates[runs - 1])
}

fn main() {
    for scene in ["paper-exp1.toml", "ur5e-scara-6m.toml"] {
        for jobs in [1, 2] {
            let (lo, median, hi) = rate(scene, Mode::Fast, 20_000, jobs, 5);
            println!("fast {scene}, {jobs} jobs: {median:.0} trials/s (min {lo:.0}, max {hi:.0})");
        }
    }
    // (scene, trials per run, target with 1 job, trials/s)
    for (scene, trials, target) in [("paper-exp1.toml", 8, 6.8), ("ur5e-scara-6m.toml", 4, 1.72)] {
        let (_, one, _) = rate(scene, Mode::Physics, trials, 1, 3);
        let (_, two, _) = rate(scene, Mode::Physics, trials, 2, 3);
        let efficiency = two / (2.0 * one);
        println!(
            "physics {scene}: {one:.2} trials/s with 1 job (target {target}: {}), {two:.2} with 2 jobs; parallel efficiency {efficiency:.2} (target 0.8: {})",
            if one >= target { "met" } else { "NOT MET" },
            if efficiency >= 0.8 { "met" } else { "NOT MET" }
        );
    }
}
