//! Shard files say what they are (every row: its shard K/N, its sweep's
//! flags and seed, its scene's `scene_sha256`), so `basecal merge` refuses a
//! shard run with another flag, a leftover shard of a run with another shard
//! count and a shard of an edited scene of the same name, naming the file
//! and what differs, and names a missing shard as "shard K of N".

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use crate::common::*;

#[test]
fn merge_refuses_mismatched_leftover_and_edited_shards_and_names_missing_ones() {
    let dir = tempfile::tempdir().unwrap();
    // A scene copy beside a link to the robots, so that it can be edited.
    std::os::unix::fs::symlink(repo().join("assets"), dir.path().join("assets")).unwrap();
    std::fs::create_dir(dir.path().join("scenes")).unwrap();
    let scene = dir.path().join("scenes/exp1.toml");
    let original = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).unwrap();
    std::fs::write(&scene, &original).unwrap();
    let shard = |name: &str, k_of_n: &str, extra: &[&str]| -> PathBuf {
        let path = dir.path().join(name);
        let mut args = vec!["sweep", path_str(&scene), "--fast", "--trials", "8", "--shard", k_of_n];
        args.extend_from_slice(extra);
        args.extend(["--out", path_str(&path)]);
        basecal_stdout(&args, &[]);
        path
    };
    let one = shard("shard-1.csv", "1/4", &[]);
    let two = shard("shard-2.csv", "2/4", &[]);
    let three = shard("shard-3.csv", "3/4", &[]);
    let four = shard("shard-4.csv", "4/4", &[]);
    let merged = dir.path().join("merged.csv");
    basecal_stdout(
        &[
            "merge",
            path_str(&four),
            path_str(&two),
            path_str(&one),
            path_str(&three),
            "--out",
            path_str(&merged),
        ],
        &[],
    );

    let missing = refused_one_line(&["merge", path_str(&one), path_str(&three), path_str(&four)]);
    assert!(
        missing.contains(
            "merge: 6 of 8 trials present: shard 2 of 4 missing (no file given holds its trials; its first trial: case 0 trial 1)"
        ),
        "{missing}"
    );

    // Another flag in one shard.
    let flagged = shard("flagged-2.csv", "2/4", &["--set", "design.seating_sigma_m=2e-5"]);
    let flag = refused_one_line(&[
        "merge",
        path_str(&one),
        path_str(&flagged),
        path_str(&three),
        path_str(&four),
    ]);
    assert!(
        flag.contains("flagged-2.csv: case 0 trial 1: --set 'design.seating_sigma_m=2e-5', but ")
            && flag.ends_with("shard-1.csv has --set (none): not shards of one sweep"),
        "{flag}"
    );
    let seeded = shard("seeded-2.csv", "2/4", &["--seed", "7"]);
    let seed = refused_one_line(&[
        "merge",
        path_str(&one),
        path_str(&seeded),
        path_str(&three),
        path_str(&four),
    ]);
    assert!(seed.contains("seeded-2.csv: case 0 trial 1: --set 'seed=7'"), "{seed}");

    // A leftover of an earlier run split in 8, picked up by a glob.
    let leftover = shard("shard-5.csv", "5/8", &[]);
    let stray = refused_one_line(&[
        "merge",
        path_str(&one),
        path_str(&two),
        path_str(&three),
        path_str(&four),
        path_str(&leftover),
    ]);
    assert!(
        stray.contains("shard-5.csv: case 0 trial 4: shard 5 of 8, but ")
            && stray.ends_with(
                "shard-1.csv is a shard of 4: a leftover of a sweep with another --shard count; give merge the 4 shards of one sweep"
            ),
        "{stray}"
    );

    // The same scene name and flags, an edited value: the digest tells them apart.
    std::fs::write(
        &scene,
        original.replace("teaching_error_m = 0.0", "teaching_error_m = 0.001"),
    )
    .unwrap();
    let edited = shard("edited-2.csv", "2/4", &[]);
    let content = refused_one_line(&[
        "merge",
        path_str(&one),
        path_str(&edited),
        path_str(&three),
        path_str(&four),
    ]);
    assert!(
        content.contains(
            "edited-2.csv: case 0: its scene_sha256 (the scene after --set and --vary, and its robot files) "
        ) && content.contains("shard-1.csv's ")
            && content.ends_with(": not shards of one sweep"),
        "{content}"
    );
}
