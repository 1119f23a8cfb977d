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
    single_sweep(&single);
    let (a, b) = (without_wall_s(&merged), without_wall_s(&single));
    assert_eq!(a.len(), 41);
    assert_eq!(a, b);
}

/// Runs `sweep.sbatch` as array task `task` of `shards` would run (fast
/// paper-exp2 sweep, 20 trials, two cases) into `out_dir`.
fn array_task(task: &str, shards: &str, out_dir: &std::path::Path) -> std::process::Output {
    std::process::Command::new("bash")
        .arg("examples/slurm/sweep.sbatch")
        .current_dir(repo())
        .env("SLURM_ARRAY_TASK_ID", task)
        .env("SLURM_CPUS_PER_TASK", "1")
        .env("SHARDS", shards)
        .env("TRIALS", "20")
        .env("SCENE", "scenes/paper-exp2.toml")
        .env("VARY", "sensors.joint.lambda=0.1,0.5")
        .env("EXTRA", "--fast")
        .env("OUT_DIR", out_dir)
        .env("BASECAL", env!("CARGO_BIN_EXE_basecal"))
        .output()
        .unwrap()
}

fn merge_script(shards: &str, out_dir: &std::path::Path) -> std::process::Output {
    std::process::Command::new("bash")
        .arg("examples/slurm/merge.sh")
        .current_dir(repo())
        .env("SHARDS", shards)
        .env("OUT_DIR", out_dir)
        .env("BASECAL", env!("CARGO_BIN_EXE_basecal"))
        .output()
        .unwrap()
}

/// A 0-based array (`--array=0-2`) or an index past SHARDS stops the task
/// at once with one line saying how to submit, before any trial.
#[test]
fn an_array_index_outside_the_shards_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for task in ["0", "4", "", "2x"] {
        let output = array_task(task, "3", dir.path());
        assert_eq!(output.status.code(), Some(2), "task {task:?}");
        let stderr = String::from_utf8(output.stderr).unwrap();
        let shown = if task.is_empty() { "(unset)" } else { task };
        assert_eq!(
            stderr.trim_end(),
            format!(
                "error: SLURM_ARRAY_TASK_ID={shown} is not a shard from 1 to SHARDS=3: the array index is the \
                 1-based shard; submit with --array=1-3 (or a list of those, e.g. --array=2,5)"
            )
        );
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing written");
}

/// A task stopped halfway (its partial file, as a time limit or a
/// preemption leaves it): the merge step does not wait or merge, it names
/// the shard ("shard 2 of 3") and the resubmission; the task run again
/// continues its shard, a finished task run again does nothing, and the
/// merge then equals the single run but for wall_s.
#[test]
fn a_stopped_task_run_again_continues_and_the_merge_names_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("results");
    for task in ["1", "2", "3"] {
        assert!(array_task(task, "3", &out_dir).status.success(), "task {task}");
    }
    // Shard 2 as a stopped task leaves it: two rows kept, out of order.
    let shard2 = out_dir.join("shard-2.csv");
    let table =
        basecal::study::sweep::SweepTable::from_csv(&std::fs::read_to_string(&shard2).unwrap(), &shard2).unwrap();
    let mut partial = table.partial_header();
    partial.push_str(&table.partial_line(&table.rows[4]));
    partial.push_str(&table.partial_line(&table.rows[0]));
    std::fs::remove_file(&shard2).unwrap();
    std::fs::write(out_dir.join("shard-2.csv.partial"), partial).unwrap();

    let output = merge_script("3", &out_dir);
    assert_eq!(output.status.code(), Some(1));
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert!(
        stderr.contains(&format!(
            "shard 2 of 3: unfinished, 2 rows in {}/shard-2.csv.partial",
            out_dir.display()
        )),
        "{stderr}"
    );
    assert!(
        stderr.contains("error: 1 of 3 shards missing or unfinished (2): resubmit them with the same settings, ARRAY=2 examples/slurm/submit.sh"),
        "{stderr}"
    );
    assert!(!out_dir.join("merged.csv").exists());
    std::fs::remove_file(out_dir.join("shard-3.csv")).unwrap();
    let stderr = String::from_utf8(merge_script("3", &out_dir).stderr).unwrap();
    assert!(
        stderr.contains("shard 3 of 3: no results file") && stderr.contains("shards missing or unfinished (2,3)"),
        "{stderr}"
    );

    // The resubmitted tasks: 2 continues, 3 runs, 1 (finished) does nothing.
    let rerun = |task: &str| {
        let output = array_task(task, "3", &out_dir);
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        String::from_utf8(output.stdout).unwrap()
    };
    let text = rerun("2");
    assert!(
        text.contains("(2 done before, resumed; 11 run now), shard 2/3"),
        "{text}"
    );
    rerun("3");
    let text = rerun("1");
    assert!(text.contains("nothing to resume"), "{text}");
    let output = merge_script("3", &out_dir);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));

    let single = dir.path().join("single.csv");
    single_sweep(&single);
    assert_eq!(without_wall_s(&out_dir.join("merged.csv")), without_wall_s(&single));
}

/// `submit.sh` run from another folder, with a stand-in `sbatch` that logs
/// its arguments: the array is 1-based, time and memory are the documented
/// defaults (or the knobs), every log goes to OUT_DIR, SBATCH_ARGS and the
/// script's own arguments reach both jobs, paths are absolute, and the merge
/// job runs after every task whatever its end (afterany).
#[test]
fn submit_passes_options_through_and_merges_after_any_end() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = dir.path().join("sbatch.log");
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        format!(
            "#!/usr/bin/env bash\nn=$(($(wc -l < {log:?} 2>/dev/null || echo 0) + 1))\n\
             printf '%s\\n' \"$*\" >> {log:?}\necho \"$((1000 + n));cluster\"\n"
        ),
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let elsewhere = dir.path().join("work");
    std::fs::create_dir(&elsewhere).unwrap();
    let submit = |envs: &[(&str, &str)]| {
        let _ = std::fs::remove_file(&log);
        let mut command = std::process::Command::new(repo().join("examples/slurm/submit.sh"));
        command
            .arg("--qos=low")
            .current_dir(&elsewhere)
            .env("PATH", format!("{}:{}", bin.display(), std::env::var("PATH").unwrap()))
            .env("BASECAL", env!("CARGO_BIN_EXE_basecal"))
            .env("SHARDS", "4")
            .env("SBATCH_ARGS", "--partition=short --account=lab");
        for (key, value) in envs {
            command.env(key, value);
        }
        let output = command.output().unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        let calls: Vec<String> = std::fs::read_to_string(&log)
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect();
        assert_eq!(calls.len(), 2, "{calls:?}");
        (calls, String::from_utf8(output.stdout).unwrap())
    };
    let (calls, stdout) = submit(&[]);
    let out_dir = elsewhere.join("sweep-results");
    let script = |name: &str| repo().join("examples/slurm").join(name).canonicalize().unwrap();
    assert_eq!(
        calls[0],
        format!(
            "--parsable --export=ALL --array=1-4 --time=02:00:00 --mem=256M --output={}/shard-%a.job-%A.log \
             --partition=short --account=lab --qos=low {}",
            out_dir.display(),
            script("sweep.sbatch").display()
        )
    );
    assert_eq!(
        calls[1],
        format!(
            "--parsable --export=ALL --dependency=afterany:1001 --job-name=basecal-merge --time=00:30:00 --mem=1G \
             --output={}/merge.job-%j.log --partition=short --account=lab --qos=low {}",
            out_dir.display(),
            script("merge.sh").display()
        )
    );
    assert!(out_dir.is_dir());
    assert!(stdout.contains("submitted shards 1-4 of 4: job array 1001"), "{stdout}");
    assert!(stdout.contains("submitted merge: job 1002"), "{stdout}");
    // The knobs: another time, memory, output folder, and only the failed shards.
    let (calls, _) = submit(&[
        ("TIME", "04:00:00"),
        ("MEM", "1G"),
        ("ARRAY", "2,4"),
        ("OUT_DIR", "again"),
    ]);
    assert!(
        calls[0].starts_with(&format!(
            "--parsable --export=ALL --array=2,4 --time=04:00:00 --mem=1G --output={}/again/shard-%a.job-%A.log ",
            elsewhere.display()
        )),
        "{}",
        calls[0]
    );
}

/// The unsharded sweep the array tasks' merge must equal, written to `single`.
fn single_sweep(single: &std::path::Path) {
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
}

/// A results CSV's lines without their last column (`wall_s`).
fn without_wall_s(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.rsplit_once(',').unwrap().0.to_string())
        .collect()
}
