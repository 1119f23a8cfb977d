//! The Slurm job-array script in examples/slurm: run as its array tasks
//! would be (SLURM_ARRAY_TASK_ID set, no Slurm needed), its shards merge
//! into exactly the single run's results.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;

#[test]
fn array_tasks_merge_into_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("results");
    for task in 1..=3 {
        let status = std::process::Command::new("bash")
            .arg("examples/slurm/sweep.sbatch")
            .current_dir(repo())
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_CPUS_PER_TASK", "1")
            .env("SHARDS", "3")
            .env("TRIALS", "20")
            .env("SCENE", "scenes/paper-exp2.toml")
            .env("VARY", "sensors.joint.lambda=0.1,0.5")
            .env("EXTRA", "--fast")
            .env("OUT_DIR", &out_dir)
            .env("BASECAL", env!("CARGO_BIN_EXE_basecal"))
            .status()
            .unwrap();
        assert!(status.success(), "array task {task}");
    }
    let merged = dir.path().join("merged.csv");
    let single = dir.path().join("single.csv");
    let shards: Vec<String> = (1..=3)
        .map(|k| out_dir.join(format!("shard-{k}.csv")).display().to_string())
        .collect();
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    assert!(basecal(&args).status.success());
    let output = basecal(&[
        "sweep",
        "scenes/paper-exp2.toml",
        "--trials",
        "20",
        "--vary",
        "sensors.joint.lambda=0.1,0.5",
        "--fast",
        "--out",
        single.to_str().unwrap(),
    ]);
    assert!(output.status.success());
    let strip = |p: &std::path::Path| {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect::<Vec<_>>()
    };
    let (a, b) = (strip(&merged), strip(&single));
    assert_eq!(a.len(), 41);
    assert_eq!(a, b);
}
