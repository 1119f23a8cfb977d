//! ROS 2 bags: `run --bag` then `import` gives the readings `run --readings`
//! writes, to the window's averaging, and the same solution; bad bags get
//! one line naming the file, the topic and the problem.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use basecal::bag::{ImportOptions, WindowCriteria, cdr, import};
use basecal::commands::run::{RunOptions, run_and_report};
use basecal::readings::{Readings, ReadingsFile};
use basecal::solve::{Method, SolveOptions, solve_calibrated};
use basecal::study::overrides::load_scene_with;

use crate::common::repo;

/// The run's readings against the import's: largest joint difference (rad
/// or m), since the run's single reading carries the joint noise (Eq. 12,
/// λ = 0.1: at most 0.05 mrad per rad of reading) the window's mean averages away.
const JOINT_TOLERANCE: f64 = 1.5e-4;
/// The import's joints against the true joints of the run's meta: the
/// window's mean of ~90-225 noisy samples and the settle's tail.
const JOINT_TRUE_TOLERANCE: f64 = 2e-5;
/// The stand (exact sensors in paper-exp1): its coordinates are still in the window.
const STAND_TOLERANCE: f64 = 1e-9;

struct Episode {
    _dir: tempfile::TempDir,
    dir: PathBuf,
    scene: basecal::scene::Scene,
    bag: PathBuf,
    readings: PathBuf,
}

fn episode() -> Episode {
    let scene_path = repo().join("scenes/paper-exp1.toml");
    let scene = load_scene_with(&scene_path, &[], basecal::scene::PlanRanges::Check).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().to_path_buf();
    let bag = dir.join("episode.mcap");
    let readings = dir.join("run.json");
    run_and_report(
        &scene,
        &RunOptions {
            seed: None,
            readings_out: Some(&readings),
            rrd_out: None,
            bag_out: Some(&bag),
            overwrite: false,
            methods: &[Method::Ml],
            calibration: None,
        },
    )
    .unwrap();
    Episode {
        _dir: tmp,
        dir,
        scene,
        bag,
        readings,
    }
}

/// The import of `bag` into `out` with the default criteria and the scene's truth.
pub fn options(bag: &Path, out: &Path) -> ImportOptions {
    ImportOptions {
        bag: bag.to_path_buf(),
        topics: BTreeMap::new(),
        criteria: WindowCriteria::default(),
        out: out.to_path_buf(),
        overwrite: false,
        scene_truth: true,
        sigma_from_data: false,
    }
}

fn read_file(path: &Path) -> ReadingsFile {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn run_bag_then_import_gives_the_runs_readings_and_solution() {
    let e = episode();
    let out = e.dir.join("imported.json");
    let report = import(&e.scene, &options(&e.bag, &out)).unwrap();
    assert_eq!(report.windows.len(), 4);
    let run = read_file(&e.readings);
    let imported = read_file(&out);
    assert_eq!(imported.contacts.len(), run.contacts.len());
    let (mut joint, mut joint_true, mut stand) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (a, b) in run.contacts.iter().zip(&imported.contacts) {
        assert_eq!(a.robot, b.robot);
        assert_eq!(a.cup, b.cup);
        let (qa, qb) = (a.joints.as_ref().unwrap(), b.joints.as_ref().unwrap());
        let truth: Vec<f64> = serde_json::from_value(a.meta.as_ref().unwrap()["true_joints"].clone()).unwrap();
        for ((x, y), t) in qa.iter().zip(qb).zip(&truth) {
            joint = joint.max((x - y).abs());
            joint_true = joint_true.max((y - t).abs());
        }
        stand = stand.max((a.slide_m - b.slide_m).abs());
        for (x, y) in [(a.rod_angle_rad, b.rod_angle_rad), (a.rod_length_m, b.rod_length_m)] {
            assert_eq!(x.is_some(), y.is_some());
            if let (Some(x), Some(y)) = (x, y) {
                stand = stand.max((x - y).abs());
            }
        }
        let meta = b.meta.as_ref().unwrap();
        assert!(meta["samples"].as_u64().unwrap() >= 20, "{meta}");
        assert!(meta["window_end_s"].as_f64().unwrap() > meta["window_start_s"].as_f64().unwrap());
    }
    assert!(joint < JOINT_TOLERANCE, "largest joint difference {joint:e}");
    assert!(
        joint_true < JOINT_TRUE_TOLERANCE,
        "largest joint error of the import {joint_true:e}"
    );
    assert!(stand < STAND_TOLERANCE, "largest stand difference {stand:e}");

    let solve = |path: &Path| {
        let readings = Readings::load(path).unwrap();
        solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), None).unwrap()
    };
    let (a, b) = (solve(&e.readings), solve(&out));
    let (ta, tb) = (&a.transforms[0], &b.transforms[0]);
    let tran_m = (ta.reference_from_robot.translation.vector - tb.reference_from_robot.translation.vector).norm();
    let rot_rad = ta
        .reference_from_robot
        .rotation
        .angle_to(&tb.reference_from_robot.rotation);
    // ml's own 1σ is 45-75 µm per axis here; the two solutions differ by the run's single-reading noise.
    assert!(tran_m < 2e-4, "solutions differ by {tran_m} m");
    assert!(rot_rad < 2e-4, "solutions differ by {rot_rad} rad");
    assert!(tb.error.unwrap().tran_m < 2e-4, "{:?}", tb.error);
}

/// A copy of `bag` with `keep(topic)` messages only and each message passed through `edit`.
pub fn rewrite(bag: &Path, out: &Path, keep: impl Fn(&str) -> bool, edit: impl Fn(&str, usize, Vec<u8>) -> Vec<u8>) {
    let bytes = std::fs::read(bag).unwrap();
    let mut writer = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if !keep(&message.channel.topic) {
            continue;
        }
        let n = counts.entry(message.channel.topic.clone()).or_insert(0);
        let data = edit(&message.channel.topic, *n, message.data.to_vec());
        *n += 1;
        writer
            .write(&mcap::Message {
                data: std::borrow::Cow::Owned(data),
                ..message
            })
            .unwrap();
    }
    writer.finish().unwrap();
    std::fs::write(out, writer.into_inner().into_inner()).unwrap();
}

/// A bag with one channel of `type_name` on `topic` and one message.
fn one_topic_bag(out: &Path, topic: &str, type_name: &str, data: &[u8]) {
    let mut writer = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    let schema = writer.add_schema(type_name, "ros2msg", b"").unwrap();
    let channel = writer.add_channel(schema, topic, "cdr", &BTreeMap::new()).unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    writer.write_to_known_channel(&header, data).unwrap();
    writer.finish().unwrap();
    std::fs::write(out, writer.into_inner().into_inner()).unwrap();
}

/// The import's error, asserted to be one line with no output written.
pub fn import_error(scene: &basecal::scene::Scene, options: &ImportOptions) -> String {
    let error = import(scene, options).unwrap_err().to_string();
    assert!(!error.contains('\n'), "{error}");
    assert!(!options.out.exists(), "an output was written: {error}");
    error
}

#[test]
fn bad_bags_get_one_clear_line() {
    let e = episode();
    let out = e.dir.join("out.json");

    // A truncated recording.
    let bytes = std::fs::read(&e.bag).unwrap();
    let cut = e.dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let error = import_error(&e.scene, &options(&cut, &out));
    assert!(error.contains("cut.mcap") && error.contains("truncated"), "{error}");

    // A missing topic.
    let mut missing = options(&e.bag, &out);
    missing.topics.insert("arm6".into(), "/ur/joint_states".into());
    let error = import_error(&e.scene, &missing);
    assert!(
        error.contains("topic '/ur/joint_states'") && error.contains("has no messages"),
        "{error}"
    );

    // A topic of the wrong type.
    let wrong = e.dir.join("wrong.mcap");
    one_topic_bag(
        &wrong,
        "/arm6/joint_states",
        "std_msgs/msg/String",
        &cdr::encode_uint32(3),
    );
    let error = import_error(&e.scene, &options(&wrong, &out));
    assert!(
        error.contains("topic '/arm6/joint_states'") && error.contains("is of type 'std_msgs/msg/String'"),
        "{error}"
    );

    // A corrupt CDR length: message 7 of the stand's topic claims 2^32-1 names.
    let corrupt = e.dir.join("corrupt.mcap");
    rewrite(
        &e.bag,
        &corrupt,
        |_| true,
        |topic, n, mut data| {
            if topic == "/stand/joint_states" && n == 7 {
                // stamp (8) + frame_id "stand" (4 + 6) → the name count at 20 after padding.
                data[4 + 20..4 + 24].copy_from_slice(&u32::MAX.to_le_bytes());
            }
            data
        },
    );
    let error = import_error(&e.scene, &options(&corrupt, &out));
    assert!(
        error.contains("topic '/stand/joint_states' message 7") && error.contains("does not decode"),
        "{error}"
    );

    // Too few windows (no marker: matched in time order).
    let unmarked = e.dir.join("unmarked.mcap");
    rewrite(
        &e.bag,
        &unmarked,
        |topic| topic != "/calibration/contact",
        |_, _, data| data,
    );
    let mut short = options(&unmarked, &out);
    short.criteria.min_duration_s = 0.2;
    let error = import_error(&e.scene, &short);
    assert!(
        error.contains("topic '/scara/joint_states'")
            && error.contains("0 still windows near a planned cup, the scene plans 2 contacts"),
        "{error}"
    );
    // More windows than planned: the robots parked at home count when any distance does.
    let mut loose = options(&unmarked, &out);
    loose.criteria.max_seat_distance_m = 100.0;
    let error = import_error(&e.scene, &loose);
    assert!(
        error.contains("still windows near a planned cup, the scene plans 2 contacts")
            && error.contains("still windows found: "),
        "{error}"
    );
    // A stand that moves in a window: the rail jitters by 10 mm.
    let shaky = e.dir.join("shaky.mcap");
    rewrite(
        &e.bag,
        &shaky,
        |_| true,
        |topic, n, data| {
            if topic != "/stand/joint_states" {
                return data;
            }
            let state = cdr::decode_joint_state(&data).unwrap();
            let mut position = state.position.clone();
            position[0] += 0.01 * (n % 2) as f64;
            let names: Vec<&str> = state.name.iter().map(String::as_str).collect();
            cdr::encode_joint_state(state.stamp_ns, "stand", &names, &position)
        },
    );
    let error = import_error(&e.scene, &options(&shaky, &out));
    assert!(
        error.contains("topic '/stand/joint_states'") && error.contains("the stand's 'rail' moved by 1.000e-2"),
        "{error}"
    );
    // ... while the same bag with the default criteria imports by time order.
    import(&e.scene, &options(&unmarked, &out)).unwrap();
    assert!(out.exists());

    // A joint the URDF has and the bag does not.
    let renamed = e.dir.join("renamed.mcap");
    rewrite(
        &e.bag,
        &renamed,
        |_| true,
        |topic, _, data| {
            if topic != "/scara/joint_states" {
                return data;
            }
            let state = cdr::decode_joint_state(&data).unwrap();
            let names: Vec<String> = state.name.iter().map(|n| format!("x_{n}")).collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            cdr::encode_joint_state(state.stamp_ns, "", &names, &state.position)
        },
    );
    let out2 = e.dir.join("out2.json");
    let error = import_error(&e.scene, &options(&renamed, &out2));
    assert!(
        error.contains("topic '/scara/joint_states' message 0") && error.contains("has no joint"),
        "{error}"
    );
}

/// The bags `rosbags` wrote (tests/behaviour/fixtures/bags/README.md).
pub fn fixture(name: &str) -> PathBuf {
    repo().join("tests/behaviour/fixtures/bags").join(name)
}

/// paper-exp1's scene (the fixtures' scene).
pub fn paper_exp1() -> basecal::scene::Scene {
    load_scene_with(
        &repo().join("scenes/paper-exp1.toml"),
        &[],
        basecal::scene::PlanRanges::Check,
    )
    .unwrap()
}

#[test]
fn a_bag_written_by_rosbags_imports_and_solves() {
    let scene = paper_exp1();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fixture.json");
    let report = import(&scene, &options(&fixture("paper-exp1-rosbags"), &out)).unwrap();
    // Each robot holds for 0.4 s starting at 2.5 s + 3.4 s per contact (the script's timeline);
    // the parked robot's long still stretches at home are not contacts.
    assert_eq!(report.windows.len(), 4);
    for (k, (_, window)) in report.windows.iter().enumerate() {
        let hold_start_s = 2.5 + 3.4 * k as f64;
        assert!(
            window.start_s >= hold_start_s - 0.02 && window.end_s <= hold_start_s + 0.42,
            "{k}: {window:?}"
        );
        assert!(window.samples >= 25, "{k}: {window:?}");
    }
    let readings = Readings::load(&out).unwrap();
    let solution = solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), None).unwrap();
    let error = solution.transforms[0].error.unwrap();
    // The joints' noise (2e-5 rad over ~33 samples) and the stand's (2e-5 over ~16): tens of µm.
    assert!(error.tran_m < 2e-4 && error.rot_geodesic_rad < 3e-4, "{error:?}");
    // The SQLite copy of the same messages: tests/behaviour/sqlite_bags.rs.
}

/// `bag`'s bytes with every chunk record's compression field set to `name`
/// (the records inside left as they are: the reader refuses before it decompresses).
fn mark_chunks_compressed(bytes: &[u8], name: &str) -> Vec<u8> {
    const CHUNK: u8 = 0x06;
    let mut out = bytes[..8].to_vec();
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let length = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        let body = &bytes[at + 9..(at + 9 + length).min(bytes.len())];
        if opcode == CHUNK {
            // start time, end time, uncompressed size (u64 each), uncompressed crc (u32), compression (string).
            let fixed = &body[..28];
            let old_len = u32::from_le_bytes(body[28..32].try_into().unwrap()) as usize;
            let rest = &body[32 + old_len..];
            let mut new_body = fixed.to_vec();
            new_body.extend_from_slice(&(name.len() as u32).to_le_bytes());
            new_body.extend_from_slice(name.as_bytes());
            new_body.extend_from_slice(rest);
            out.push(opcode);
            out.extend_from_slice(&(new_body.len() as u64).to_le_bytes());
            out.extend_from_slice(&new_body);
        } else {
            out.extend_from_slice(&bytes[at..at + 9 + body.len()]);
        }
        at += 9 + length;
    }
    out
}

#[test]
fn a_compressed_chunk_is_refused_by_name() {
    let e = episode();
    let bytes = std::fs::read(&e.bag).unwrap();
    // No build reads brotli (zstd and lz4 are read when the default features are on).
    let brotli = e.dir.join("brotli.mcap");
    std::fs::write(&brotli, mark_chunks_compressed(&bytes, "brotli")).unwrap();
    let error = import_error(&e.scene, &options(&brotli, &e.dir.join("out.json")));
    assert!(
        error.contains("brotli.mcap") && error.contains("a chunk is compressed with 'brotli'"),
        "{error}"
    );
}
