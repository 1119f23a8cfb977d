//! SQLite bags (rosbag2 `.db3`): the `rosbags` fixture's SQLite copy, as a
//! bag folder, a bare `.db3` file and split into two files, imports to the
//! readings its MCAP copy gives and the same solution, without writing
//! anything beside the bag; bad SQLite bags get one line naming the file
//! and the problem.

use std::path::{Path, PathBuf};

use basecal::bag::import;
use basecal::readings::{Readings, ReadingsFile};
use basecal::solve::{Method, SolveOptions, solve_calibrated};

use crate::ros_bags::{fixture, import_error, options, paper_exp1};

/// The MCAP and SQLite copies carry the same messages: the readings agree
/// to rounding (the same sums in the same order give identical values).
const SAME_READINGS: f64 = 1e-12;
/// ... and so do the solutions, m and rad.
const SAME_SOLUTION: f64 = 1e-9;

fn readings_file(path: &Path) -> ReadingsFile {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Largest difference between two files' contacts' joints and stand values.
fn largest_difference(a: &Path, b: &Path) -> f64 {
    let (a, b) = (readings_file(a), readings_file(b));
    assert_eq!(a.contacts.len(), b.contacts.len());
    let mut largest = 0.0_f64;
    for (x, y) in a.contacts.iter().zip(&b.contacts) {
        assert_eq!((&x.robot, x.cup), (&y.robot, y.cup));
        for (p, q) in x.joints.as_ref().unwrap().iter().zip(y.joints.as_ref().unwrap()) {
            largest = largest.max((p - q).abs());
        }
        largest = largest.max((x.slide_m - y.slide_m).abs());
        for (p, q) in [(x.rod_angle_rad, y.rod_angle_rad), (x.rod_length_m, y.rod_length_m)] {
            assert_eq!(p.is_some(), q.is_some());
            largest = largest.max((p.unwrap_or(0.0) - q.unwrap_or(0.0)).abs());
        }
    }
    largest
}

fn solve(path: &Path) -> basecal::solve::Solution {
    let readings = Readings::load(path).unwrap();
    solve_calibrated(&readings, Method::Ml, &SolveOptions::default(), None).unwrap()
}

/// A copy of the fixture's SQLite bag (the `.db3` only) at `dir/name.db3`.
fn db3_copy(dir: &Path, name: &str) -> PathBuf {
    let source = fixture("paper-exp1-rosbags-sqlite/paper-exp1-rosbags-sqlite.db3");
    let copy = dir.join(format!("{name}.db3"));
    std::fs::copy(source, &copy).unwrap();
    copy
}

/// `db3_copy` with `sql` run on it.
fn edited(dir: &Path, name: &str, sql: &str) -> PathBuf {
    let copy = db3_copy(dir, name);
    let connection = rusqlite::Connection::open(&copy).unwrap();
    connection.execute_batch(sql).unwrap();
    drop(connection);
    copy
}

/// Files in `dir` whose names start with `stem` (the bag and anything SQLite made beside it).
fn files_beside(dir: &Path, stem: &str) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(stem))
        .collect();
    names.sort();
    names
}

#[test]
fn an_sqlite_bag_imports_like_its_mcap_copy() {
    let scene = paper_exp1();
    let dir = tempfile::tempdir().unwrap();
    let out_mcap = dir.path().join("mcap.json");
    import(&scene, &options(&fixture("paper-exp1-rosbags"), &out_mcap)).unwrap();

    // The folder (metadata.yaml, storage_identifier sqlite3).
    let out_folder = dir.path().join("folder.json");
    let report = import(&scene, &options(&fixture("paper-exp1-rosbags-sqlite"), &out_folder)).unwrap();
    assert_eq!(report.windows.len(), 4);
    assert_eq!(report.messages["/arm6/joint_states"], 1461);
    assert_eq!(report.messages["/stand/joint_states"], 731);
    let difference = largest_difference(&out_mcap, &out_folder);
    assert!(difference <= SAME_READINGS, "{difference:e}");

    // A bare .db3 file, in a folder of its own: nothing is written beside it
    // (immutable open: no journal, -wal or -shm).
    let bare_dir = dir.path().join("bare");
    std::fs::create_dir(&bare_dir).unwrap();
    let bare = db3_copy(&bare_dir, "bare");
    let out_bare = dir.path().join("bare.json");
    import(&scene, &options(&bare, &out_bare)).unwrap();
    assert_eq!(files_beside(&bare_dir, "bare"), ["bare.db3"]);
    assert!(largest_difference(&out_mcap, &out_bare) <= SAME_READINGS);

    // Split in two files at 7 s (rosbag2's --max-bag-duration): the files in
    // metadata.yaml's order, the message counts carried on.
    let split = dir.path().join("split");
    std::fs::create_dir(&split).unwrap();
    let cut_ns = 1_767_225_600_000_000_000_i64 + 7_000_000_000;
    edited(
        &split,
        "split_0",
        &format!("DELETE FROM messages WHERE timestamp >= {cut_ns}"),
    );
    edited(
        &split,
        "split_1",
        &format!("DELETE FROM messages WHERE timestamp < {cut_ns}"),
    );
    std::fs::write(
        split.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: sqlite3\n  compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n  - split_0.db3\n  - split_1.db3\n",
    )
    .unwrap();
    let out_split = dir.path().join("split.json");
    let report = import(&scene, &options(&split, &out_split)).unwrap();
    assert_eq!(report.messages["/arm6/joint_states"], 1461);
    assert!(largest_difference(&out_mcap, &out_split) <= SAME_READINGS);

    let (a, b) = (solve(&out_mcap), solve(&out_folder));
    let (ta, tb) = (
        &a.transforms[0].reference_from_robot,
        &b.transforms[0].reference_from_robot,
    );
    assert!((ta.translation.vector - tb.translation.vector).norm() <= SAME_SOLUTION);
    assert!(ta.rotation.angle_to(&tb.rotation) <= SAME_SOLUTION);
    assert!(
        b.transforms[0].error.unwrap().tran_m < 2e-4,
        "{:?}",
        b.transforms[0].error
    );
}

#[test]
fn bad_sqlite_bags_get_one_clear_line() {
    let scene = paper_exp1();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out.json");
    let error_of = |bag: &Path| import_error(&scene, &options(bag, &out));

    // Not an SQLite database.
    let text = d.join("text.db3");
    std::fs::write(&text, "rosbag2 was here\n".repeat(400)).unwrap();
    let error = error_of(&text);
    assert!(
        error.contains("text.db3") && error.contains("not an SQLite database"),
        "{error}"
    );

    // Truncated: the first 64 KiB of the bag.
    let whole = std::fs::read(db3_copy(d, "whole")).unwrap();
    let cut = d.join("cut.db3");
    std::fs::write(&cut, &whole[..64 << 10]).unwrap();
    let error = error_of(&cut);
    assert!(
        error.contains("cut.db3") && error.contains("a damaged or truncated SQLite file"),
        "{error}"
    );

    // An SQLite database that is not a bag.
    let no_messages = edited(d, "no_messages", "DROP TABLE messages");
    let error = error_of(&no_messages);
    assert!(
        error.contains("no_messages.db3") && error.contains("has no 'messages' table: not a rosbag2 SQLite bag"),
        "{error}"
    );

    // A wanted topic of another type.
    let wrong = edited(
        d,
        "wrong",
        "UPDATE topics SET type = 'std_msgs/msg/String' WHERE name = '/arm6/joint_states'",
    );
    let error = error_of(&wrong);
    assert!(
        error.contains("wrong.db3: topic '/arm6/joint_states': is of type 'std_msgs/msg/String'"),
        "{error}"
    );

    // Message 7 of the stand's topic claims 2^32-1 names (after the 4-byte
    // header, the stamp and the empty frame_id, the name count at byte 20).
    let corrupt = edited(
        d,
        "corrupt",
        "UPDATE messages SET data = CAST(substr(data, 1, 20) || X'FFFFFFFF' || substr(data, 25) AS BLOB) \
         WHERE id = (SELECT id FROM messages WHERE topic_id = 3 ORDER BY timestamp, id LIMIT 1 OFFSET 7)",
    );
    let error = error_of(&corrupt);
    assert!(
        error.contains("corrupt.db3: topic '/stand/joint_states' message 7: does not decode as sensor_msgs/msg/JointState: name: 4294967295 elements"),
        "{error}"
    );

    // A message whose data is text, not a blob.
    let text_data = edited(
        d,
        "text_data",
        "UPDATE messages SET data = 'hello' WHERE id = (SELECT min(id) FROM messages WHERE topic_id = 1)",
    );
    let error = error_of(&text_data);
    assert!(
        error.contains("topic '/arm6/joint_states' message 0: data is Text, not a blob"),
        "{error}"
    );

    // An empty recording.
    let empty = edited(d, "empty", "DELETE FROM messages");
    let error = error_of(&empty);
    assert!(
        error.contains("empty.db3: messages: has no message: an empty recording"),
        "{error}"
    );

    // A recording left open: its write-ahead log holds messages an immutable read would miss.
    let open = db3_copy(d, "open");
    std::fs::write(d.join("open.db3-wal"), [1_u8; 32]).unwrap();
    let error = error_of(&open);
    assert!(
        error.contains("open.db3") && error.contains("has a write-ahead log beside it"),
        "{error}"
    );

    // A compressed bag (rosbag2's --compression-format zstd).
    let compressed = d.join("compressed");
    std::fs::create_dir(&compressed).unwrap();
    std::fs::write(
        compressed.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  compression_format: zstd\n  compression_mode: FILE\n  relative_file_paths:\n  - compressed_0.db3.zstd\n",
    )
    .unwrap();
    let error = error_of(&compressed);
    assert!(
        error.contains(
            "metadata.yaml: rosbag2_bagfile_information.compression_format: the bag is compressed ('zstd', mode 'FILE')"
        ),
        "{error}"
    );

    // A file name that leaves the bag folder.
    let escape = d.join("escape");
    std::fs::create_dir(&escape).unwrap();
    std::fs::write(
        escape.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n  relative_file_paths:\n  - ../whole.db3\n",
    )
    .unwrap();
    let error = error_of(&escape);
    assert!(
        error.contains("relative_file_paths[0]: not a file name inside the bag folder"),
        "{error}"
    );
}
