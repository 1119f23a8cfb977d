//! `basecal sweep` and `basecal merge`: identical results for any --jobs and
//! any shard split, fast mode labelled and agreeing with ml's prediction,
//! and one clear error line for bad flags and bad shard sets.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use crate::common::*;
use basecal::solve::Method;
use basecal::study::overrides::{Override, Vary};
use basecal::study::sweep::{Mode, SweepSpec, SweepTable, run_sweep};

fn spec(scene: &str, mode: Mode, trials: usize, varies: &[&str], sets: &[&str]) -> SweepSpec {
    SweepSpec {
        scene_path: repo().join("scenes").join(scene),
        overrides: sets.iter().map(|s| Override::parse(s).unwrap()).collect(),
        varies: varies.iter().map(|v| Vary::parse(v).unwrap()).collect(),
        trials,
        mode,
        methods: Method::ALL.to_vec(),
        calibration: None,
        shard: None,
        jobs: 1,
        progress: false,
    }
}

/// The CSV without its wall-time column (the one column that differs between runs).
fn without_wall_time(csv: &str) -> String {
    csv.lines()
        .map(|line| line.rsplit_once(',').map_or(line, |(rest, _)| rest))
        .collect::<Vec<_>>()
        .join("\n")
}

fn stderr_line(args: &[&str]) -> String {
    let output = basecal(args);
    assert!(!output.status.success(), "{args:?} should fail");
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert!(!stderr.contains("panicked"), "{stderr}");
    // One error line; flags clap rejects also get clap's "try '--help'" hint.
    let first = stderr.lines().next().unwrap_or_default().to_string();
    assert!(first.starts_with("error: "), "{stderr}");
    let rest: Vec<&str> = stderr.lines().skip(1).filter(|l| !l.trim().is_empty()).collect();
    assert!(
        rest.is_empty() || rest == ["For more information, try '--help'."],
        "{stderr}"
    );
    first
}

#[test]
fn physics_results_do_not_depend_on_jobs_or_shards() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).display().to_string();
    let common = [
        "sweep",
        "scenes/paper-exp1.toml",
        "--trials",
        "3",
        "--vary",
        "stand.cup.friction=0.15,0.5",
        "--set",
        "teaching_error_m=0.0005",
    ];
    let run = |extra: &[&str]| basecal_stdout(&common, extra);
    let one = out("jobs1.csv");
    let two = out("jobs2.csv");
    run(&["--jobs", "1", "--out", &one]);
    let text = run(&["--jobs", "2", "--out", &two]);
    assert!(
        text.contains("[physics]: 6 trials") && text.contains("with 2 jobs"),
        "{text}"
    );
    let shards: Vec<String> = (1..=3).map(|k| out(&format!("shard{k}.csv"))).collect();
    for (k, path) in shards.iter().enumerate() {
        let shard = format!("{}/3", k + 1);
        let text = run(&["--jobs", "1", "--shard", &shard, "--out", path]);
        assert!(text.contains(&format!("2 trials, shard {shard}")), "{text}");
    }
    let merged = out("merged.csv");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(String::as_str));
    args.extend(["--out", &merged]);
    let output = basecal(&args);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let read = |p: &str| without_wall_time(&std::fs::read_to_string(p).unwrap());
    assert_eq!(read(&one), read(&two), "--jobs 1 and --jobs 2 differ");
    assert_eq!(
        read(&one),
        read(&merged),
        "the merged shards differ from the single run"
    );
    // The runs are physics, not copies of one trial: seeds and errors differ between trials.
    let table = SweepTable::from_csv(&std::fs::read_to_string(&one).unwrap(), Path::new(&one)).unwrap();
    assert_eq!(table.rows.len(), 6);
    assert!(
        table
            .rows
            .iter()
            .all(|r| r.status == basecal::study::sweep::Status::Ok && r.mode == Mode::Physics),
        "{:?}",
        table.rows
    );
    let ml = |r: &basecal::study::sweep::TrialRow| r.methods[2].unwrap().e_tran_mm;
    assert_ne!(ml(&table.rows[0]), ml(&table.rows[1]));
    assert_ne!(table.rows[0].seed, table.rows[1].seed);
    // Common random numbers: trial k has the same seed in every case.
    assert_eq!(table.rows[0].seed, table.rows[3].seed);
}

#[test]
fn fast_ml_prediction_matches_monte_carlo_within_20_percent() {
    for (scene, varies) in [
        ("paper-exp1.toml", vec!["sensors.joint.lambda=0.1,0.5"]),
        ("paper-exp2.toml", vec!["sensors.joint.lambda=0.1,0.5"]),
        ("ur5e-scara-6m.toml", vec!["design.seating_sigma_m=2e-5,1e-4"]),
    ] {
        let mut s = spec(scene, Mode::Fast, 1000, &varies, &[]);
        s.jobs = 2;
        let (table, _) = run_sweep(&s).unwrap();
        for case in table.case_indices() {
            let check = table.ml_check(case).unwrap();
            assert_eq!(check.trials, 1000, "{scene} case {case}");
            let tran = check.observed_tran_mm / check.predicted_tran_mm;
            let rot = check.observed_rot_mrad / check.predicted_rot_mrad;
            eprintln!(
                "{scene} {}: RMS observed/predicted e_tran {tran:.3}, e_rot {rot:.3}",
                table.case_label(case)
            );
            assert!((tran - 1.0).abs() < 0.2, "{scene} case {case}: e_tran ratio {tran}");
            assert!((rot - 1.0).abs() < 0.2, "{scene} case {case}: e_rot ratio {rot}");
        }
    }
}

#[test]
fn fast_mode_is_labelled_in_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("fast.csv");
    let svg = dir.path().join("fast.svg");
    let output = basecal(&[
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "50",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let text = String::from_utf8(output.stdout).unwrap();
    assert!(text.contains("FAST MODE, NOT SIMULATED"), "{text}");
    assert!(text.contains("[fast (not simulated)]"), "{text}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 51);
    assert!(
        rows.lines()
            .skip(1)
            .all(|l| l.starts_with("fast (not simulated),paper-exp1,"))
    );
    let plot = std::fs::read_to_string(&svg).unwrap();
    assert!(
        plot.contains("FAST MODE, NOT SIMULATED") && plot.contains("<svg"),
        "{plot}"
    );
    // Nothing is overwritten without --force, and the check comes before the work.
    let again = stderr_line(&[
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(again.contains("file exists; not overwriting it"), "{again}");
}

#[test]
fn fast_results_do_not_depend_on_jobs() {
    let mut s = spec(
        "ur5e-scara-6m.toml",
        Mode::Fast,
        300,
        &["sensors.angle.sigma=1e-5,1e-4"],
        &[],
    );
    let (one, _) = run_sweep(&s).unwrap();
    s.jobs = 2;
    let (two, _) = run_sweep(&s).unwrap();
    assert_eq!(without_wall_time(&one.to_csv()), without_wall_time(&two.to_csv()));
    // A better angle sensor gives a smaller error: the varied value reaches the trials.
    let rms = |case: usize| one.ml_check(case).unwrap().observed_tran_mm;
    assert!(rms(0) < rms(1), "{} !< {}", rms(0), rms(1));
}

#[test]
fn merge_refuses_missing_repeated_and_foreign_shards() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, shard: &str, trials: &str, scene: &str| -> PathBuf {
        let path = dir.path().join(name);
        let output = basecal(&[
            "sweep",
            scene,
            "--fast",
            "--trials",
            trials,
            "--shard",
            shard,
            "--out",
            path.to_str().unwrap(),
        ]);
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        path
    };
    let a = write("a.csv", "1/3", "10", "scenes/paper-exp1.toml");
    let b = write("b.csv", "2/3", "10", "scenes/paper-exp1.toml");
    let c = write("c.csv", "3/3", "10", "scenes/paper-exp1.toml");
    let other = write("other.csv", "1/1", "10", "scenes/ur5e-scara-6m.toml");
    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    let missing = stderr_line(&["merge", &s(&a), &s(&b)]);
    assert!(
        missing.contains("7 of 10 trials present: shard 3 of 3 missing (no file given holds its trials; its first trial: case 0 trial 2)"),
        "{missing}"
    );
    let repeated = stderr_line(&["merge", &s(&a), &s(&b), &s(&c), &s(&a)]);
    assert!(
        repeated.contains("case 0 trial 0") && repeated.contains("a shard was given twice"),
        "{repeated}"
    );
    let foreign = stderr_line(&["merge", &s(&a), &s(&b), &s(&c), &s(&other)]);
    assert!(
        foreign.contains("other.csv: case 0 trial 0: scene 'ur5e-scara-6m'"),
        "{foreign}"
    );
    assert!(
        foreign.contains("has scene 'paper-exp1'") && foreign.contains("not shards of one sweep"),
        "{foreign}"
    );
    let not_csv = stderr_line(&["merge", "scenes/paper-exp1.toml"]);
    assert!(
        not_csv.contains("paper-exp1.toml: line 1: the header is not a basecal sweep header"),
        "{not_csv}"
    );
}

#[test]
fn bad_sweep_flags_give_one_error_line() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--set", "stand.cup.fiction=0.3"],
            "--set stand.cup.fiction=0.3: stand.cup.fiction: unknown field `fiction`",
        ),
        (
            &["--set", "stand.cup.friction=-1"],
            "stand.cup.friction: -1 is outside [0, 2] (after --set stand.cup.friction=-1)",
        ),
        (&["--set", "robots.kuka.servo.stiffness=1"], "no element named 'kuka'"),
        (
            &["--set", "teaching_error_m"],
            "--set teaching_error_m: expected KEY=VALUE",
        ),
        (
            &["--vary", "sensors.joint.lambda=0.1,,0.5"],
            "an empty value in the list",
        ),
        (&["--shard", "4/3"], "'4/3' is not K/N with 1 ≤ K ≤ N"),
        (&["--trials", "0"], "invalid value '0' for '--trials <TRIALS>'"),
        (&["--jobs", "0"], "invalid value '0' for '--jobs <JOBS>'"),
        (
            &["--out", "/no/such/folder/x.csv"],
            "the folder /no/such/folder does not exist",
        ),
        (
            &["--set", "contacts[9].slide_m=1"],
            "contacts[9]: the scene has 4 contacts",
        ),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["sweep", "scenes/paper-exp1.toml", "--fast"];
        args.extend_from_slice(extra);
        if !extra.contains(&"--trials") {
            args.extend(["--trials", "5"]);
        }
        let line = stderr_line(&args);
        assert!(line.contains(expected), "{extra:?}: {line}");
    }
}

/// The results file is RFC 4180 (the `csv` crate): a scene name and a
/// varied value holding commas, quotes and a line break survive a write and
/// a read unchanged, and a broken quote is an error naming the line.
#[test]
fn csv_fields_with_commas_quotes_and_newlines_round_trip() {
    let (mut table, _) = run_sweep(&spec(
        "ur5e-scara-6m.toml",
        Mode::Fast,
        2,
        &["sensors.angle.sigma=1e-5,1e-4"],
        &[],
    ))
    .unwrap();
    let odd = "cell \"A\", bay 2\nsecond line";
    for row in &mut table.rows {
        row.scene = odd.to_string();
        row.values[0] = "1e-5,\"x\"".to_string();
    }
    let csv = table.to_csv();
    let back = SweepTable::from_csv(&csv, Path::new("odd.csv")).unwrap();
    assert_eq!(back.rows.len(), table.rows.len());
    assert_eq!(back.rows[1].scene, odd);
    assert_eq!(back.rows[1].values[0], "1e-5,\"x\"");
    assert_eq!(back.to_csv(), csv);
    let broken = csv.replacen("\"cell", "cell\"", 1);
    let error = SweepTable::from_csv(&broken, Path::new("odd.csv"))
        .unwrap_err()
        .to_string();
    assert!(error.starts_with("odd.csv") && error.contains("line"), "{error}");
}

/// `--seed` on `sweep` (and `budget`) is the scene's `seed`: the same rows
/// as `--set seed=S`, other rows than the scene's own seed.
#[test]
fn seed_flag_sets_the_base_seed() {
    let dir = tempfile::tempdir().unwrap();
    let rows = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "sweep",
            "scenes/paper-exp1.toml",
            "--fast",
            "--trials",
            "5",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(extra);
        let output = basecal(&args);
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        without_wall_time(&std::fs::read_to_string(&out).unwrap())
    };
    let flag = rows("flag.csv", &["--seed", "5"]);
    assert_eq!(flag, rows("set.csv", &["--set", "seed=5"]));
    assert_ne!(flag, rows("own.csv", &[]));
    let budget = basecal(&["budget", "scenes/paper-exp1.toml", "--seed", "5"]);
    assert!(budget.status.success(), "{}", String::from_utf8_lossy(&budget.stderr));
}

/// The statistics `basecal/sweep@1` gives for one list of values, computed
/// here from the trials (mean, median, p95 by `percentile`, max).
fn assert_stats(json: &serde_json::Value, values: &[f64], what: &str) {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(json["count"].as_u64(), Some(sorted.len() as u64), "{what}: {json}");
    let close = |key: &str, expected: f64| {
        let got = json[key].as_f64().unwrap();
        assert!(
            (got - expected).abs() <= 1e-12 * expected.abs().max(1e-9),
            "{what}.{key}: {got} against {expected} from the trials"
        );
    };
    close("mean", sorted.iter().sum::<f64>() / sorted.len() as f64);
    close("median", basecal::study::plot::percentile(&sorted, 50.0));
    close("p95", basecal::study::plot::percentile(&sorted, 95.0));
    close("max", *sorted.last().unwrap());
}

/// `sweep --format json` (basecal/sweep@1): per case its varied value and
/// per method the text summary's statistics, computed here from the rows
/// of the CSV the same run wrote; `ml`'s prediction against the Monte
/// Carlo; the seating; where the files went. The text summary prints the
/// same numbers, and `merge --format json` of two shards gives the same cases.
#[test]
fn sweep_json_summarises_the_trials_of_its_csv() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let csv = path("all.csv");
    let common = [
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "40",
        "--vary",
        "sensors.joint.lambda=0.1,0.5",
        "--jobs",
        "1",
    ];
    let run = |extra: &[&str]| basecal_stdout(&common, extra);
    let report: serde_json::Value = serde_json::from_str(&run(&["--format", "json", "--out", &csv])).unwrap();
    assert_eq!(report["format"], "basecal/sweep@1");
    assert_eq!(report["command"], "sweep");
    assert_eq!(report["scene"], "paper-exp1");
    assert_eq!(report["mode"], "fast (not simulated)");
    assert_eq!(report["simulated"], false);
    assert_eq!(report["calibration"], serde_json::Value::Null);
    assert_eq!(report["trials"], 80);
    assert_eq!(report["jobs"], 1);
    assert_eq!(report["methods"], serde_json::json!(["paper", "rigid", "ml"]));
    assert_eq!(report["vary_keys"], serde_json::json!(["sensors.joint.lambda"]));
    assert_eq!(report["written"]["csv"], csv.as_str());
    assert_eq!(report["written"]["plot"], serde_json::Value::Null);

    let table = SweepTable::from_csv(&std::fs::read_to_string(&csv).unwrap(), Path::new(&csv)).unwrap();
    let cases = report["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    let text = run(&[]);
    for (index, (case, value)) in cases.iter().zip(["0.1", "0.5"]).enumerate() {
        let rows: Vec<_> = table.case_rows(index).collect();
        assert_eq!(case["index"], index);
        assert_eq!(case["values"][0]["key"], "sensors.joint.lambda");
        assert_eq!(case["values"][0]["value"], value);
        assert_eq!(case["label"], format!("sensors.joint.lambda={value}"));
        assert_eq!(case["trials"].as_u64(), Some(rows.len() as u64));
        assert_eq!(case["failed"], 0);
        for (m, method) in case["methods"].as_array().unwrap().iter().enumerate() {
            let name = method["method"].as_str().unwrap();
            let tran: Vec<f64> = rows.iter().filter_map(|r| r.methods[m].map(|e| e.e_tran_mm)).collect();
            let rot: Vec<f64> = rows.iter().filter_map(|r| r.methods[m].map(|e| e.e_rot_mrad)).collect();
            assert_eq!(method["solved"].as_u64(), Some(tran.len() as u64));
            assert_stats(&method["e_tran_mm"], &tran, &format!("case {index} {name} e_tran_mm"));
            assert_stats(&method["e_rot_mrad"], &rot, &format!("case {index} {name} e_rot_mrad"));
            // The text summary's row of this method shows the same numbers.
            let number =
                |stat: &str, key: &str, digits: usize| format!("{:.digits$}", method[stat][key].as_f64().unwrap());
            let line = text
                .split("\ncase ")
                .nth(index + 1)
                .and_then(|block| block.lines().find(|l| l.trim_start().starts_with(&format!("{name} "))))
                .unwrap();
            let expected: Vec<String> = vec![
                method["solved"].to_string(),
                number("e_tran_mm", "mean", 4),
                number("e_tran_mm", "median", 4),
                number("e_tran_mm", "p95", 4),
                number("e_tran_mm", "max", 4),
                number("e_rot_mrad", "mean", 5),
                number("e_rot_mrad", "median", 5),
                number("e_rot_mrad", "p95", 5),
                number("e_rot_mrad", "max", 5),
            ];
            assert_eq!(line.split_whitespace().skip(1).collect::<Vec<_>>(), expected, "{text}");
        }
        // ml's prediction: RMS of the predicted against RMS of the observed errors.
        let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
        let observed: Vec<f64> = rows.iter().map(|r| r.methods[2].unwrap().e_tran_mm).collect();
        let predicted: Vec<f64> = rows.iter().map(|r| r.ml_pred_tran_mm.unwrap()).collect();
        let prediction = &case["ml_prediction"];
        assert_eq!(prediction["trials"].as_u64(), Some(rows.len() as u64));
        let close =
            |got: &serde_json::Value, expected: f64| (got.as_f64().unwrap() - expected).abs() <= 1e-12 * expected.abs();
        assert!(close(&prediction["observed_tran_mm"], rms(&observed)), "{prediction}");
        assert!(close(&prediction["predicted_tran_mm"], rms(&predicted)), "{prediction}");
        assert!(
            close(&prediction["ratio_tran"], rms(&observed) / rms(&predicted)),
            "{prediction}"
        );
        let seating: Vec<f64> = rows.iter().map(|r| r.seating_mean_mm.unwrap()).collect();
        assert_stats(&case["seating_mean_mm"], &seating, "seating_mean_mm");
        let worst = rows.iter().map(|r| r.seating_max_mm.unwrap()).fold(0.0, f64::max);
        assert_eq!(case["seating_max_mm"].as_f64(), Some(worst));
        assert_eq!(case["kinematics"], serde_json::Value::Null);
        assert_eq!(case["statuses"], serde_json::json!([]));
    }

    // merge --format json: the shards merged give the single run's cases.
    let shards = [path("s1.csv"), path("s2.csv")];
    run(&["--shard", "1/2", "--out", &shards[0]]);
    let shard_two: serde_json::Value =
        serde_json::from_str(&run(&["--shard", "2/2", "--out", &shards[1], "--format", "json"])).unwrap();
    assert_eq!(shard_two["shard"], serde_json::json!({"index": 2, "count": 2}));
    assert_eq!(shard_two["trials"], 40);
    let merged_csv = path("merged.csv");
    let output = basecal(&[
        "merge",
        &shards[0],
        &shards[1],
        "--out",
        &merged_csv,
        "--format",
        "json",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let merged: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(merged["format"], "basecal/sweep@1");
    assert_eq!(merged["command"], "merge");
    assert_eq!(merged["inputs"], serde_json::json!(shards));
    assert_eq!(merged["written"]["csv"], merged_csv.as_str());
    assert_eq!(merged["wall_s"], serde_json::Value::Null);
    assert_eq!(merged["trials"], 80);
    assert_eq!(merged["cases"], report["cases"]);
    // The text format of merge: the same summary as the sweep's.
    let output = basecal(&["merge", &shards[0], &shards[1]]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let merged_text = String::from_utf8(output.stdout).unwrap();
    assert!(merged_text.starts_with("merged 2 files: 80 trials\n"), "{merged_text}");
    assert_eq!(
        merged_text.split_once("\ncase ").unwrap().1,
        text.split_once("\ncase ").unwrap().1,
        "merge's summary differs from the sweep's"
    );
}

/// `sweep --calibrate --format json`: each case's kinematic summary is the
/// identified parameters' errors of the CSV's rows.
#[test]
fn calibrated_sweep_json_carries_the_kinematic_columns() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cal.csv").display().to_string();
    let output = basecal(&[
        "sweep",
        "scenes/ur5e-scara-6m-kincal.toml",
        "--fast",
        "--trials",
        "6",
        "--method",
        "ml",
        "--calibrate",
        "offsets",
        "--out",
        &csv,
        "--format",
        "json",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let report: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(report["calibration"], "offsets");
    assert_eq!(report["methods"], serde_json::json!(["ml"]));
    let table = SweepTable::from_csv(&std::fs::read_to_string(&csv).unwrap(), Path::new(&csv)).unwrap();
    let kinematics: Vec<_> = table.rows.iter().filter_map(|r| r.kinematics).collect();
    assert_eq!(kinematics.len(), 6);
    let case = &report["cases"][0];
    assert_eq!(case["label"], "(base scene)");
    assert_eq!(case["values"], serde_json::json!([]));
    let k = &case["kinematics"];
    assert_eq!(k["trials"], 6);
    let zeros: Vec<f64> = kinematics.iter().filter_map(|k| k.zero_rad_max).collect();
    assert!(!zeros.is_empty());
    assert_stats(&k["zero_error_rad"], &zeros, "zero_error_rad");
    let origins: Vec<f64> = kinematics.iter().filter_map(|k| k.origin_m_max).collect();
    if origins.is_empty() {
        assert_eq!(k["origin_error_m"], serde_json::Value::Null);
    } else {
        assert_stats(&k["origin_error_m"], &origins, "origin_error_m");
    }
    let estimates: usize = kinematics.iter().map(|k| k.identified).sum();
    assert_eq!(k["estimates"].as_u64(), Some(estimates as u64));
    let z = (kinematics
        .iter()
        .map(|k| k.z_rms.unwrap().powi(2) * k.identified as f64)
        .sum::<f64>()
        / estimates as f64)
        .sqrt();
    assert!((k["z_rms"].as_f64().unwrap() - z).abs() < 1e-9 * z, "{k}");
}

/// A sweep counts the physics trials whose balls friction holds off their
/// seats, and says so: `ur5e-scara-6m` at the shipped 2000 N/m (none) and
/// at 20 000 N/m (every trial: its spring pulls 20 N at the seat point
/// against the 18.1 N friction holds from).
#[test]
fn sweep_counts_the_trials_with_balls_held_off_their_seats() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("held.csv");
    let args = [
        "sweep",
        "scenes/ur5e-scara-6m.toml",
        "--trials",
        "2",
        "--vary",
        "robots.*.press.lateral_stiffness_n_per_m=2000,20000",
        "--out",
        out.to_str().unwrap(),
    ];
    let summary = basecal_json(&[&args[..], &["--format", "json"]].concat());
    let held: Vec<u64> = summary["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|case| case["held_off_seat_trials"].as_u64().unwrap())
        .collect();
    assert_eq!(held, [0, 2], "{summary}");
    let text = basecal(&[&args[..], &["--force"]].concat());
    assert!(text.status.success(), "{}", String::from_utf8_lossy(&text.stderr));
    let text = String::from_utf8(text.stdout).unwrap();
    assert_eq!(
        text.matches("in 2 of 2 trials a ball rests more than 1 µm from its seat point: friction holds it there")
            .count(),
        1,
        "{text}"
    );
}
