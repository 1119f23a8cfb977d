//! Rerun recordings: an episode logged into memory has the documented
//! entity layout (checked as a sorted summary of entity paths, archetypes
//! and timelines against `tests/behaviour/golden/paper-exp1-recording.txt`, not raw
//! bytes, which change across Rerun versions); an `.rrd` written by `basecal
//! run --rrd` decodes with Rerun's own decoder and holds the robots, the
//! stand, the contacts and the final frames; output files are never
//! overwritten without `--force`, and an unwritable path is a clear error.
//!
//! Re-mint the golden summary after a deliberate layout change with
//! `BASECAL_BLESS=1 cargo test --test behaviour recording`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

use crate::common::*;
use basecal::readings::Readings;
use basecal::record::Recorder;
use basecal::scene::{Scene, load_scene};
use basecal::solve::{Method, SolveOptions, solve};
use basecal::twin::run_episode;
use re_log_encoding::DecoderApp;
use re_sdk::log::{Chunk, LogMsg};

/// Sorted lines `entity  archetype` and `timeline  name` of a recording's data store.
fn summarize(messages: impl IntoIterator<Item = LogMsg>) -> BTreeSet<String> {
    let mut lines = BTreeSet::new();
    for message in messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message else {
            continue;
        };
        if store_id.kind() != re_sdk::StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        // Per-contact and per-shape entities are summarised by their pattern.
        let entity = chunk.entity_path().to_string();
        let entity = entity
            .split('/')
            .map(|part| {
                if let Some(rest) = part.strip_prefix("contact_")
                    && rest.chars().all(|c| c.is_ascii_digit())
                {
                    "contact_N".to_string()
                } else if let Some(rest) = part.strip_prefix("shape_")
                    && rest.chars().all(|c| c.is_ascii_digit())
                {
                    "shape_K".to_string()
                } else {
                    part.to_string()
                }
            })
            .collect::<Vec<_>>()
            .join("/");
        for timeline in chunk.timelines().keys() {
            lines.insert(format!("timeline  {}", timeline.as_str()));
        }
        for descriptor in chunk.component_descriptors() {
            if let Some(archetype) = descriptor.archetype {
                lines.insert(format!("{entity}  {}", archetype.short_name()));
            }
        }
    }
    lines
}

/// The paper-exp1 episode recorded into memory with every method's
/// solution: the scene, the simulated time (s) and the messages.
pub(crate) fn paper_exp1_in_memory() -> (Scene, f64, Vec<LogMsg>) {
    let scene = load_scene(&repo().join("scenes/paper-exp1.toml")).unwrap();
    let (mut recorder, storage) = Recorder::in_memory(&scene).unwrap();
    let episode = run_episode(&scene, scene.seed, &mut recorder).unwrap();
    let readings = Readings::from_file(&episode.readings, &scene.path, Path::new(".")).unwrap();
    let solutions: Vec<_> = Method::ALL
        .iter()
        .map(|m| (m.name().to_string(), solve(&readings, *m, &SolveOptions::default())))
        .collect();
    recorder.finish(&scene, &solutions).unwrap();
    (scene, episode.sim_time_s, storage.take())
}

#[test]
fn in_memory_recording_has_the_documented_layout() {
    let (_, _, messages) = paper_exp1_in_memory();
    let summary: Vec<String> = summarize(messages).into_iter().collect();
    let text = summary.join("\n") + "\n";
    let golden = repo().join("tests/behaviour/golden/paper-exp1-recording.txt");
    if std::env::var_os("BASECAL_BLESS").is_some() {
        std::fs::write(&golden, &text).unwrap();
    }
    let expected = std::fs::read_to_string(&golden).unwrap();
    assert_eq!(
        text, expected,
        "recording layout changed; re-mint with BASECAL_BLESS=1 if deliberate"
    );
    for line in [
        "timeline  sim_time",
        "timeline  step",
        "/world/arm6/link_2  Transform3D",
        "/log  TextLog",
    ] {
        assert!(summary.iter().any(|l| l == line), "{line} missing");
    }
}

#[test]
fn rrd_file_decodes_with_robots_stand_contacts_and_frames() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp1.rrd");
    let output = Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args([
            "run",
            "scenes/paper-exp1.toml",
            "--seed",
            "3",
            "--rrd",
            path.to_str().unwrap(),
        ])
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(String::from_utf8_lossy(&output.stdout).contains("recording written to"));
    let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
    let messages: Vec<LogMsg> = DecoderApp::decode_eager(file)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    // Named after the scene and the seed; the blueprint opens on simulated time.
    let chunks = |kind: re_sdk::StoreKind| {
        messages
            .iter()
            .filter_map(|message| match message {
                LogMsg::ArrowMsg(store_id, arrow) if store_id.kind() == kind => {
                    Some(Chunk::from_arrow_msg(arrow).unwrap().to_string())
                }
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    assert!(
        chunks(re_sdk::StoreKind::Recording)
            .iter()
            .any(|c| c.contains("RecordingInfo") && c.contains("paper-exp1 seed 3")),
        "no recording name"
    );
    assert!(
        chunks(re_sdk::StoreKind::Blueprint)
            .iter()
            .any(|c| c.contains("TimePanel") && c.contains("sim_time")),
        "the blueprint does not open on sim_time"
    );
    // Joints, forces and seating errors each on their own axis: one view per quantity and robot.
    let blueprint = chunks(re_sdk::StoreKind::Blueprint).join("\n");
    for origin in [
        "/plots/arm6/joints",
        "/plots/arm6/force",
        "/plots/scara/seating",
        "/plots/stand",
    ] {
        assert!(blueprint.contains(origin), "no view of {origin}");
    }
    let summary = summarize(messages);
    for line in [
        "/world/arm6/link_2  Transform3D",
        "/world/scara/arm_1  Transform3D",
        "/world/stand/rod  Transform3D",
        "/world/stand/rod/shape_K  Mesh3D",
        "/world/contacts/contact_N  Points3D",
        "/world/frames/scara/true  TransformAxes3D",
        "/world/frames/scara/ml  TransformAxes3D",
        "/plots/stand/rod_angle_rad  Scalars",
        "/plots/arm6/joints/joint_1  Scalars",
        "/plots/arm6/joints/readings/joint_1  SeriesPoints",
        "/plots/arm6/force/contact_force_n  Scalars",
        "/plots/scara/seating/seating_error_um  Scalars",
        "/summary  TextDocument",
    ] {
        assert!(summary.contains(line), "{line} missing from {summary:#?}");
    }
}

#[test]
fn recordings_are_not_overwritten_and_bad_paths_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("kept.rrd");
    std::fs::write(&path, b"user data").unwrap();
    let run = |target: &str, force: bool| {
        let mut args = vec!["run", "scenes/paper-exp1.toml", "--method", "ml", "--rrd", target];
        if force {
            args.push("--force");
        }
        Command::new(env!("CARGO_BIN_EXE_basecal"))
            .args(&args)
            .current_dir(repo())
            .output()
            .unwrap()
    };
    let refused = run(path.to_str().unwrap(), false);
    assert_eq!(refused.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("kept.rrd") && stderr.contains("--force"), "{stderr}");
    assert_eq!(std::fs::read(&path).unwrap(), b"user data");

    let missing_folder = dir.path().join("no/such/folder/out.rrd");
    let failed = run(missing_folder.to_str().unwrap(), false);
    assert_eq!(failed.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&failed.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("out.rrd") && stderr.contains("does not exist"),
        "{stderr}"
    );

    let forced = run(path.to_str().unwrap(), true);
    assert!(forced.status.success(), "{}", String::from_utf8_lossy(&forced.stderr));
    assert_ne!(std::fs::read(&path).unwrap(), b"user data");
}

/// `basecal sweep ARGS --rrd FILE` in the repository, and the recording's messages.
pub(crate) fn sweep_recording(args: &[&str]) -> Vec<LogMsg> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sweep.rrd");
    let output = Command::new(env!("CARGO_BIN_EXE_basecal"))
        .arg("sweep")
        .args(args)
        .arg("--rrd")
        .arg(&path)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let file = std::io::BufReader::new(std::fs::File::open(&path).unwrap());
    DecoderApp::decode_eager(file)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

#[test]
fn sweep_recording_has_one_point_per_trial_on_the_trial_timeline() {
    let messages = sweep_recording(&[
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "30",
        "--vary",
        "sensors.joint.lambda=0.1,0.5",
    ]);
    // Count the e_tran points (`=` in an entity path part is escaped) of one case and method on the trial timeline.
    let mut points = 0;
    for message in &messages {
        let LogMsg::ArrowMsg(_, arrow) = message else { continue };
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        if chunk.entity_path().to_string() == "/sweep/sensors.joint.lambda\\=0.5/ml/e_tran_mm"
            && chunk.timelines().keys().any(|t| t.as_str() == "trial")
        {
            points += chunk.num_rows();
        }
    }
    assert_eq!(points, 30);
    // A blueprint on the trial timeline, one view per quantity across cases,
    // and every series named by its case and method (not cut to `.../ml/e_rot_mrad`).
    let text = |kind: re_sdk::StoreKind| {
        messages
            .iter()
            .filter_map(|message| match message {
                LogMsg::ArrowMsg(store_id, arrow) if store_id.kind() == kind => {
                    Some(Chunk::from_arrow_msg(arrow).unwrap().to_string())
                }
                _ => None,
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let blueprint = text(re_sdk::StoreKind::Blueprint);
    assert!(
        blueprint.contains("TimePanel") && blueprint.contains("trial"),
        "no time panel on trial"
    );
    // Five views that list their contents (e_tran, e_rot, the two predictions, seating).
    let view_contents = messages
        .iter()
        .filter(|message| match message {
            LogMsg::ArrowMsg(store_id, arrow) if store_id.kind() == re_sdk::StoreKind::Blueprint => {
                Chunk::from_arrow_msg(arrow)
                    .unwrap()
                    .entity_path()
                    .to_string()
                    .ends_with("/ViewContents")
            }
            _ => false,
        })
        .count();
    assert!(view_contents >= 5, "{view_contents} views with contents");
    assert!(
        text(re_sdk::StoreKind::Recording).contains("sensors.joint.lambda=0.5 ml"),
        "series not named by case and method"
    );
    let summary = summarize(messages);
    for line in [
        "timeline  trial",
        "/sweep/sensors.joint.lambda\\=0.1/paper/e_rot_mrad  Scalars",
        "/sweep/sensors.joint.lambda\\=0.1/paper/e_rot_mrad  SeriesPoints",
        "/sweep/sensors.joint.lambda\\=0.5/ml_pred_tran_mm  Scalars",
        "/summary  TextDocument",
    ] {
        assert!(summary.contains(line), "{line} missing from {summary:#?}");
    }
}

/// A sweep whose readings carry as-built base moves (`--fast --calibrate` of
/// the kincal scene) also records each method's errors between the robots'
/// model bases, one point per trial, and views them.
#[test]
fn sweep_recording_has_the_errors_between_the_model_bases() {
    let messages = sweep_recording(&[
        "scenes/ur5e-scara-6m-kincal.toml",
        "--fast",
        "--trials",
        "12",
        "--calibrate",
        "offsets,lengths",
    ]);
    let mut points = 0;
    let mut blueprint = String::new();
    for message in &messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        if store_id.kind() == re_sdk::StoreKind::Blueprint {
            blueprint.push_str(&chunk.to_string());
        }
        if chunk.entity_path().to_string().ends_with("/ml/e_tran_model_mm")
            && chunk.timelines().keys().any(|t| t.as_str() == "trial")
        {
            points += chunk.num_rows();
        }
    }
    assert_eq!(points, 12);
    assert!(
        blueprint.contains("e_tran between the model bases mm"),
        "no view of them"
    );
}
