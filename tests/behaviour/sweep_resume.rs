//! `basecal sweep --out FILE` keeps each row in `FILE.partial` as its trial
//! finishes, and `--resume` continues it: a shard killed halfway, resumed
//! and merged equals the single run (wall_s aside); a partial file cut off
//! mid-line, its rows out of order, resumes into the uninterrupted file; a
//! partial file of another sweep (another flag, another scene content) is
//! refused with one line naming the row and what differs.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::*;
use basecal::study::sweep::SweepTable;

/// The CSV without its wall-time column (the one column that differs between runs).
fn without_wall_time(csv: &str) -> Vec<String> {
    csv.lines()
        .map(|line| line.rsplit_once(',').map_or(line, |(rest, _)| rest).to_string())
        .collect()
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

fn as_str(words: &[String]) -> Vec<&str> {
    words.iter().map(String::as_str).collect()
}

fn partial_of(path: &Path) -> PathBuf {
    PathBuf::from(format!("{}.partial", path.display()))
}

/// A physics shard killed (SIGKILL, as Slurm's time limit ends with) after
/// its first row is in the partial file keeps that row; `--resume` runs the
/// rest, and the merged shards equal the single run but for `wall_s`.
#[test]
fn a_killed_shard_resumes_and_merges_into_the_single_run() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = ["sweep", "scenes/paper-exp1.toml", "--trials", "4"];
    let shard1 = dir.path().join("shard-1.csv");
    let partial = partial_of(&shard1);
    let mut args: Vec<&str> = sweep.to_vec();
    args.extend(["--jobs", "1", "--shard", "1/2", "--out", path_str(&shard1)]);
    let mut child = Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args(&args)
        .current_dir(repo())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while read_or_empty(&partial).lines().count() < 2 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it was killed"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no row after 120 s");
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(!shard1.exists(), "a killed shard leaves no results file");
    let kept = read(&partial);
    assert_eq!(kept.lines().count(), 2, "{kept}");
    let table = SweepTable::from_csv(&kept, &partial).unwrap();
    assert_eq!((table.rows[0].case, table.rows[0].trial), (0, 0));

    // The partial file is refused without --resume, and by merge.
    let again = refused_one_line(&args);
    assert!(
        again.ends_with(
            "shard-1.csv.partial: the rows of an interrupted sweep: continue it with --resume (and the same flags), or start again with --force"
        ),
        "{again}"
    );
    let merge_partial = refused_one_line(&["merge", path_str(&partial)]);
    assert!(
        merge_partial.contains("shard-1.csv.partial: an unfinished shard"),
        "{merge_partial}"
    );

    let mut resume = args.clone();
    resume.push("--resume");
    let text = basecal_stdout(&resume, &[]);
    assert!(
        text.contains("2 trials (1 done before, resumed; 1 run now), shard 1/2"),
        "{text}"
    );
    assert!(!partial.exists() && shard1.exists());
    // The kept row is the killed run's (its wall time too), not run again.
    let resumed = SweepTable::from_csv(&read(&shard1), &shard1).unwrap();
    assert_eq!(resumed.rows[0].wall_s, table.rows[0].wall_s);

    let shard2 = dir.path().join("shard-2.csv");
    let mut args2: Vec<&str> = sweep.to_vec();
    args2.extend(["--shard", "2/2", "--out", path_str(&shard2)]);
    basecal_stdout(&args2, &[]);
    let merged = dir.path().join("merged.csv");
    basecal_stdout(
        &[
            "merge",
            path_str(&shard2),
            path_str(&shard1),
            "--out",
            path_str(&merged),
        ],
        &[],
    );
    let single = dir.path().join("single.csv");
    let mut args1: Vec<&str> = sweep.to_vec();
    args1.extend(["--jobs", "2", "--out", path_str(&single)]);
    basecal_stdout(&args1, &[]);
    assert_eq!(without_wall_time(&read(&merged)), without_wall_time(&read(&single)));
    assert_eq!(read(&single).lines().count(), 5);

    // Resuming a finished shard runs nothing and leaves it as it is.
    let before = read(&shard1);
    let text = basecal_stdout(&resume, &[]);
    assert!(
        text.contains("results already complete in") && text.contains("nothing to resume"),
        "{text}"
    );
    assert_eq!(read(&shard1), before);
}

fn read_or_empty(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// A partial file as a stopped run leaves it: rows in the order they
/// finished (not sorted) and a last line cut off. `--resume` keeps the
/// whole rows, runs the others, and the file equals the uninterrupted run's.
#[test]
fn a_cut_off_partial_file_resumes_into_the_uninterrupted_file() {
    let dir = tempfile::tempdir().unwrap();
    let sweep = [
        "sweep",
        "scenes/paper-exp2.toml",
        "--fast",
        "--trials",
        "10",
        "--vary",
        "sensors.joint.lambda=0.1,0.5",
        "--shard",
        "2/3",
    ];
    let full = dir.path().join("full.csv");
    basecal_stdout(&sweep, &["--out", path_str(&full)]);
    let table = SweepTable::from_csv(&read(&full), &full).unwrap();
    assert_eq!(table.rows.len(), 7);

    let cut = dir.path().join("cut.csv");
    let mut partial = table.partial_header();
    // Rows 5, 1 and 3 finished; row 0 was being written when the process stopped.
    for i in [5, 1, 3] {
        partial.push_str(&table.partial_line(&table.rows[i]));
    }
    let line = table.partial_line(&table.rows[0]);
    partial.push_str(&line[..line.len() / 2]);
    std::fs::write(partial_of(&cut), &partial).unwrap();

    let text = basecal_stdout(&sweep, &["--out", path_str(&cut), "--resume"]);
    assert!(text.contains("7 trials (3 done before, resumed; 4 run now)"), "{text}");
    assert!(
        text.contains("(7 rows, 3 of them from") && text.contains("cut.csv.partial"),
        "{text}"
    );
    assert!(!partial_of(&cut).exists());
    assert_eq!(without_wall_time(&read(&cut)), without_wall_time(&read(&full)));
    // The three kept rows are the file's, wall time and all.
    let resumed = SweepTable::from_csv(&read(&cut), &cut).unwrap();
    for i in [5, 1, 3] {
        assert_eq!(resumed.rows[i], table.rows[i]);
    }
    // The first lines of a finished file (its layout, without the partial
    // file's model-frame columns) resume too.
    let head = dir.path().join("head.csv");
    let finished = read(&full);
    let lines: Vec<&str> = finished.lines().take(3).collect();
    std::fs::write(partial_of(&head), format!("{}\n", lines.join("\n"))).unwrap();
    let text = basecal_stdout(&sweep, &["--out", path_str(&head), "--resume"]);
    assert!(text.contains("7 trials (2 done before, resumed; 5 run now)"), "{text}");
    assert_eq!(without_wall_time(&read(&head)), without_wall_time(&read(&full)));
}

/// `--resume` refuses a partial file of another sweep, naming the file, the
/// row and what differs: another `--set`, another `--method` (the header),
/// another content of the scene file under the same name.
#[test]
fn resume_refuses_a_partial_file_of_another_sweep() {
    let dir = tempfile::tempdir().unwrap();
    // A scene copy beside a link to the robots, so that it can be edited.
    std::os::unix::fs::symlink(repo().join("assets"), dir.path().join("assets")).unwrap();
    std::fs::create_dir(dir.path().join("scenes")).unwrap();
    let scene = dir.path().join("scenes/exp1.toml");
    let original = read(&repo().join("scenes/paper-exp1.toml"));
    std::fs::write(&scene, &original).unwrap();
    let out = dir.path().join("shard-2.csv");
    let sweep = |extra: &[&str]| {
        let mut args = vec!["sweep", path_str(&scene), "--fast", "--shard", "2/2"];
        if !extra.contains(&"--trials") {
            args.extend(["--trials", "6"]);
        }
        args.extend_from_slice(extra);
        args.extend(["--out", path_str(&out)]);
        args.into_iter().map(str::to_string).collect::<Vec<_>>()
    };
    basecal_stdout(&as_str(&sweep(&[])), &[]);
    let table = SweepTable::from_csv(&read(&out), &out).unwrap();
    std::fs::remove_file(&out).unwrap();
    let mut partial = table.partial_header();
    partial.push_str(&table.partial_line(&table.rows[0]));
    std::fs::write(partial_of(&out), &partial).unwrap();

    let flag = refused_one_line(&as_str(&sweep(&["--set", "sensors.joint.lambda=0.3", "--resume"])));
    assert!(
        flag.ends_with(
            "shard-2.csv.partial: case 0 trial 1: --set (none) in the file, 'sensors.joint.lambda=0.3' in this sweep: \
             not this sweep's rows: resume with the flags it was written with, or start again with --force instead of --resume"
        ),
        "{flag}"
    );
    let method = refused_one_line(&as_str(&sweep(&["--method", "ml", "--resume"])));
    assert!(
        method.contains(
            "shard-2.csv.partial: header: column 13 is 'paper_e_tran_mm' in the file, 'ml_e_tran_mm' in this sweep \
             (another --method, --calibrate or --vary)"
        ),
        "{method}"
    );
    let shard = refused_one_line(&as_str(&sweep(&["--resume", "--trials", "8"])));
    assert!(
        shard.contains("case 0 trial 1: trials_per_case 6 in the file, 8 in this sweep"),
        "{shard}"
    );
    // The same scene name, another value in the file: its digest differs.
    std::fs::write(
        &scene,
        original.replace("teaching_error_m = 0.0", "teaching_error_m = 0.001"),
    )
    .unwrap();
    let content = refused_one_line(&as_str(&sweep(&["--resume"])));
    assert!(
        content.contains(&format!(
            "case 0 trial 1: scene_sha256 {} in the file, ",
            table.rows[0].scene_sha256
        )) && content
            .contains("(the scene, after --set and --vary, or a robot file it names has changed) in this sweep"),
        "{content}"
    );
    // Comments and layout are not content: the same values resume.
    std::fs::write(&scene, format!("# a comment\n{original}")).unwrap();
    let text = basecal_stdout(&as_str(&sweep(&["--resume"])), &[]);
    assert!(text.contains("3 trials (1 done before, resumed; 2 run now)"), "{text}");
    // Nothing was appended to the partial file by the refused runs.
    assert_eq!(without_wall_time(&read(&out)), without_wall_time(&table.to_csv()));
}
