//! Files in and out (issue 20): every input a regular file within its size
//! cap (FIFOs and devices refused before they are opened), outputs checked
//! before the work (never an input, by path or by inode; never a folder; in
//! a folder a file can be created in) and written atomically (a failed write
//! keeps the old file, no temporary file is left behind).

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use super::common::repo;

/// How long a refusal may take: it comes before any work (an episode takes 1-3 s,
/// the sweeps below minutes).
const REFUSAL_DEADLINE: Duration = Duration::from_secs(20);

struct Ran {
    code: Option<i32>,
    stderr: String,
    #[cfg_attr(not(feature = "rerun"), allow(dead_code))]
    elapsed: Duration,
}

/// Runs basecal in `dir` (the repository when `None`), killed after `deadline`
/// so that a regression that blocks fails instead of hanging the suite.
fn run_in(dir: Option<&Path>, args: &[&str], deadline: Duration) -> Ran {
    run_command(Command::new(env!("CARGO_BIN_EXE_basecal")).args(args), dir, deadline)
}

fn run_command(command: &mut Command, dir: Option<&Path>, deadline: Duration) -> Ran {
    let start = Instant::now();
    let mut child = command
        .current_dir(dir.map_or_else(repo, Path::to_path_buf))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start basecal");
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            let mut stderr = String::new();
            std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut stderr).unwrap();
            return Ran {
                code: status.code(),
                stderr,
                elapsed: start.elapsed(),
            };
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("basecal {command:?} still running after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn run(args: &[&str]) -> Ran {
    run_in(None, args, REFUSAL_DEADLINE)
}

/// Asserts exit 1 with one `error:` line holding every part.
fn refused(ran: &Ran, parts: &[&str]) -> String {
    assert_eq!(ran.code, Some(1), "expected a refusal: {}", ran.stderr);
    let line = ran.stderr.trim_end();
    assert_eq!(line.lines().count(), 1, "one line: {line}");
    assert!(line.starts_with("error: "), "{line}");
    for part in parts {
        assert!(line.contains(part), "missing {part:?} in: {line}");
    }
    line.to_string()
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The names in a folder, sorted (hidden temporary files included).
fn names_in(folder: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(status.success());
}

/// A copy of paper-exp1 in `dir` whose robots' URDFs are copies in `dir`
/// too: (scene, the first robot's URDF).
fn scene_with_own_urdfs(dir: &Path) -> (PathBuf, PathBuf) {
    let mut text = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).unwrap();
    for robot in ["paper-6r", "paper-scara"] {
        let urdf = dir.join(format!("{robot}.urdf"));
        std::fs::copy(repo().join(format!("assets/robots/{robot}/robot.urdf")), &urdf).unwrap();
        text = text.replace(&format!("../assets/robots/{robot}/robot.urdf"), s(&urdf));
    }
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    (scene, dir.join("paper-6r.urdf"))
}

/// A physics sweep long enough (minutes) that a refusal inside the deadline
/// can only have come before the work.
fn long_sweep(scene: &str) -> Vec<&str> {
    vec!["sweep", scene, "--trials", "1000"]
}

#[test]
fn a_fifo_input_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe");
    mkfifo(&fifo);
    let f = s(&fifo);
    for args in [
        vec!["solve", f],
        vec!["run", f],
        vec!["design", f],
        vec!["sweep", f, "--fast", "--trials", "2"],
        vec!["merge", f],
        vec!["fk", f, "--tip", "needle_tip", "0"],
    ] {
        let ran = run_in(None, &args, Duration::from_secs(10));
        refused(&ran, &[f, "is a named pipe (FIFO), not a regular file"]);
    }
    // A scene naming a FIFO as its URDF.
    let scene = dir.path().join("scene.toml");
    let text = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).unwrap();
    std::fs::write(&scene, text.replace("../assets/robots/paper-6r/robot.urdf", f)).unwrap();
    let ran = run_in(None, &["run", s(&scene)], Duration::from_secs(10));
    refused(&ran, &["robots[0].urdf", "is a named pipe (FIFO), not a regular file"]);
}

#[test]
fn dev_zero_is_refused_not_read() {
    for args in [
        vec!["solve", "/dev/zero"],
        vec!["run", "/dev/zero"],
        vec!["merge", "/dev/zero"],
        vec!["fk", "/dev/zero", "--tip", "needle_tip", "0"],
    ] {
        let ran = run_in(None, &args, Duration::from_secs(10));
        refused(&ran, &["/dev/zero: is a character device, not a regular file"]);
    }
    let ran = run(&["solve", "/tmp"]);
    refused(&ran, &["/tmp: is a folder, not a regular file"]);
}

#[test]
fn oversized_inputs_are_refused_naming_the_cap() {
    let dir = tempfile::tempdir().unwrap();
    // Sparse files: refused from their length, before a byte is read.
    let sparse = |name: &str, bytes: u64| {
        let path = dir.path().join(name);
        std::fs::File::create(&path).unwrap().set_len(bytes).unwrap();
        path
    };
    let mib = 1u64 << 20;
    let scene = sparse("big.toml", 4 * mib + 1);
    refused(
        &run(&["run", s(&scene)]),
        &["big.toml: larger than 4 MiB: not a scene basecal reads"],
    );
    refused(
        &run(&["design", s(&scene)]),
        &["big.toml: larger than 4 MiB: not a scene basecal reads"],
    );
    let readings = sparse("big.json", 256 * mib + 1);
    refused(
        &run(&["solve", s(&readings)]),
        &["big.json: larger than 256 MiB: not a readings file basecal reads"],
    );
    let csv = sparse("big.csv", 1024 * mib + 1);
    refused(
        &run(&["merge", s(&csv)]),
        &["big.csv: larger than 1024 MiB: not a results CSV basecal reads"],
    );
    let urdf = sparse("big.urdf", 64 * mib + 1);
    refused(
        &run(&["fk", s(&urdf), "--tip", "needle_tip", "0"]),
        &["big.urdf: larger than 64 MiB: not a URDF basecal reads"],
    );
    // At the cap is read (and refused for what it holds, not its size).
    let at_cap = sparse("at-cap.toml", 4 * mib);
    let line = refused(&run(&["run", s(&at_cap)]), &["at-cap.toml"]);
    assert!(!line.contains("larger than"), "{line}");
}

#[test]
fn a_hard_link_to_the_scene_is_not_an_output_even_with_force() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, _) = scene_with_own_urdfs(dir.path());
    let before = std::fs::read(&scene).unwrap();
    let link = dir.path().join("link.out");
    std::fs::hard_link(&scene, &link).unwrap();
    let (sc, l) = (s(&scene), s(&link));
    for args in [
        vec!["run", sc, "--out", l, "--force"],
        vec!["run", sc, "--rrd", l, "--force"],
        vec!["sweep", sc, "--fast", "--trials", "2", "--plot", l, "--force"],
        vec!["sweep", sc, "--fast", "--trials", "2", "--out", l, "--force"],
        vec!["plan", sc, "--contacts", "3", "--out", l, "--force"],
    ] {
        refused(
            &run(&args),
            &["link.out: this output is also an input of the command (the same file, by path or by hard link)"],
        );
        assert_eq!(
            std::fs::read(&scene).unwrap(),
            before,
            "{args:?}: the scene is unchanged"
        );
    }
    // Two outputs that are one file (a hard link between them).
    let a = dir.path().join("a.csv");
    std::fs::write(&a, "old").unwrap();
    let b = dir.path().join("b.svg");
    std::fs::hard_link(&a, &b).unwrap();
    let ran = run(&[
        "sweep",
        sc,
        "--fast",
        "--trials",
        "2",
        "--out",
        s(&a),
        "--plot",
        s(&b),
        "--force",
    ]);
    refused(&ran, &["b.svg: given for two outputs (also as"]);
    assert_eq!(std::fs::read_to_string(&a).unwrap(), "old");
}

#[test]
fn no_output_may_be_one_of_the_scenes_urdfs() {
    let dir = tempfile::tempdir().unwrap();
    let (scene, urdf) = scene_with_own_urdfs(dir.path());
    let before = std::fs::read(&urdf).unwrap();
    let link = dir.path().join("urdf-link.csv");
    std::fs::hard_link(&urdf, &link).unwrap();
    for out in [&urdf, &link] {
        for args in [
            vec![
                "sweep",
                s(&scene),
                "--fast",
                "--trials",
                "2",
                "--out",
                s(out),
                "--force",
            ],
            vec!["run", s(&scene), "--out", s(out), "--force"],
            vec!["plan", s(&scene), "--contacts", "3", "--out", s(out), "--force"],
        ] {
            refused(&run(&args), &[s(out), "this output is also an input of the command"]);
            assert_eq!(std::fs::read(&urdf).unwrap(), before, "{args:?}: the URDF is unchanged");
        }
    }
    // `merge` reads its shards: none of them is an output.
    let shard = dir.path().join("shard.csv");
    let ran = run(&["sweep", s(&scene), "--fast", "--trials", "2", "--out", s(&shard)]);
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    let ran = run(&["merge", s(&shard), "--plot", s(&shard), "--force"]);
    refused(&ran, &["shard.csv: this output is also an input of the command"]);
}

#[test]
fn a_failed_write_keeps_the_old_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("results.csv");
    std::fs::write(&path, "old results\n").unwrap();
    let error = basecal::files::write_atomic_with(&path, true, |file| {
        file.write_all(b"the first half of the new")?;
        Err(std::io::Error::new(
            std::io::ErrorKind::StorageFull,
            "No space left on device",
        ))
    })
    .unwrap_err()
    .to_string();
    assert!(error.contains("results.csv: No space left on device"), "{error}");
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old results\n");
    assert_eq!(names_in(dir.path()), ["results.csv"], "no temporary file left");
}

/// The same through the binary: a file-size limit (`ulimit -f`, SIGXFSZ
/// ignored) makes the writes fail part-way, as a full disk would.
#[test]
fn a_write_that_fails_part_way_keeps_the_old_file_and_says_why() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("results.csv");
    let rrd = dir.path().join("episode.rrd");
    std::fs::write(&csv, "old results\n").unwrap();
    std::fs::write(&rrd, "old recording\n").unwrap();
    let limited = |args: &str| {
        let script = format!("ulimit -f 64; trap '' XFSZ; exec \"$0\" {args}");
        let mut command = Command::new("sh");
        command.args(["-c", &script, env!("CARGO_BIN_EXE_basecal")]);
        run_command(&mut command, None, Duration::from_secs(60))
    };
    // 64 blocks of 512 bytes: the CSV of 2000 trials (~400 kB) does not fit.
    let ran = limited(&format!(
        "sweep scenes/paper-exp1.toml --fast --trials 2000 --out {} --force",
        s(&csv)
    ));
    refused(&ran, &["results.csv.partial", "File too large"]);
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "old results\n");
    // The rows written before the failure stay in the partial file (for
    // `--resume` once there is room), never in results.csv.
    let partial = dir.path().join("results.csv.partial");
    let rows = std::fs::read_to_string(&partial).unwrap();
    assert!(rows.starts_with("mode,scene,") && rows.lines().count() > 10, "{rows}");
    std::fs::remove_file(&partial).unwrap();
    // A recording (~0.8 MB) that fails mid-write names the file, not the writer thread.
    let ran = limited(&format!("run scenes/paper-exp1.toml --rrd {} --force", s(&rrd)));
    let line = refused(
        &ran,
        &[
            "episode.rrd: recording: writing the recording failed (",
            "was not written",
        ],
    );
    assert!(!line.contains("shut down prematurely"), "{line}");
    assert_eq!(std::fs::read_to_string(&rrd).unwrap(), "old recording\n");
    assert_eq!(
        names_in(dir.path()),
        ["episode.rrd", "results.csv"],
        "no temporary file left"
    );
}

#[test]
fn a_folder_as_output_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let folder = dir.path().join("existing");
    std::fs::create_dir(&folder).unwrap();
    let mut sweep = long_sweep("scenes/ur5e-scara-6m.toml");
    sweep.extend(["--out", s(&folder)]);
    for force in [false, true] {
        let mut args = sweep.clone();
        if force {
            args.push("--force");
        }
        let ran = run(&args);
        refused(
            &ran,
            &["existing: is a folder: give a file name for this output (--force does not replace a folder)"],
        );
        let ran = run(&["run", "scenes/paper-exp1.toml", "--rrd", s(&folder), "--force"]);
        refused(&ran, &["existing: is a folder"]);
    }
    assert!(folder.is_dir());
}

#[test]
fn a_new_path_ending_in_a_slash_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = format!("{}/new/", s(dir.path()));
    let mut args = long_sweep("scenes/ur5e-scara-6m.toml");
    args.extend(["--out", &out]);
    refused(&run(&args), &["new/: names a folder (it ends in '/' or '..')"]);
    let ran = run(&["plan", "scenes/paper-exp1.toml", "--contacts", "3", "--out", &out]);
    refused(&ran, &["new/: names a folder"]);
    assert_eq!(names_in(dir.path()), Vec::<String>::new());
}

#[test]
fn an_unwritable_folder_is_refused_before_the_work() {
    // /proc and /sys take no new files, for root too (root ignores permission bits).
    for out in ["/proc/basecal-results.csv", "/sys/basecal-results.csv"] {
        let mut args = long_sweep("scenes/ur5e-scara-6m.toml");
        args.extend(["--out", out]);
        let ran = run(&args);
        refused(&ran, &[out, "cannot create a file in the folder"]);
        let ran = run(&["run", "scenes/paper-exp1.toml", "--rrd", out]);
        refused(&ran, &[out, "cannot create a file in the folder"]);
    }
    // An existing file in such a folder, with --force.
    let ran = run(&["run", "scenes/paper-exp1.toml", "--out", "/proc/self/status", "--force"]);
    refused(&ran, &["/proc/self/status: cannot create a file in the folder"]);
    // A folder without write permission (meaningful only for a user that is not root).
    let dir = tempfile::tempdir().unwrap();
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o500)).unwrap();
    let probe_is_refused = std::fs::File::create(locked.join("probe")).is_err();
    if probe_is_refused {
        let out = locked.join("results.csv");
        let mut args = long_sweep("scenes/ur5e-scara-6m.toml");
        args.extend(["--out", s(&out)]);
        refused(
            &run(&args),
            &["results.csv: cannot create a file in the folder", "Permission denied"],
        );
    }
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o700)).unwrap();
    // A folder that does not exist.
    let out = dir.path().join("missing/readings.json");
    let ran = run(&["run", "scenes/paper-exp1.toml", "--out", s(&out)]);
    refused(&ran, &["readings.json: the folder", "missing does not exist"]);
}

#[test]
fn no_temporary_file_is_left_behind() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (csv, svg, rrd) = (d.join("r.csv"), d.join("r.svg"), d.join("r.rrd"));
    let sweep = |force: bool| {
        let mut args = vec![
            "sweep",
            "scenes/paper-exp1.toml",
            "--fast",
            "--trials",
            "4",
            "--out",
            s(&csv),
            "--plot",
            s(&svg),
        ];
        if cfg!(feature = "rerun") {
            args.extend(["--rrd", s(&rrd)]);
        }
        if force {
            args.push("--force");
        }
        run(&args)
    };
    let ran = sweep(false);
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    let written = names_in(d);
    assert!(written.iter().all(|n| !n.starts_with('.')), "{written:?}");
    // Refused (the files exist), then replaced (--force): the same names, no more.
    refused(
        &sweep(false),
        &["file exists; not overwriting it (pass --force to replace it)"],
    );
    let ran = sweep(true);
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    assert_eq!(names_in(d), written);
    let plan = d.join("plan.toml");
    let ran = run(&["plan", "scenes/paper-exp1.toml", "--contacts", "3", "--out", s(&plan)]);
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    assert!(std::fs::read_to_string(&plan).unwrap().contains("[[contacts]]"));
    let readings = d.join("readings.json");
    let ran = run(&["run", "scenes/paper-exp1.toml", "--out", s(&readings)]);
    assert_eq!(ran.code, Some(0), "{}", ran.stderr);
    let mut expected = written.clone();
    expected.extend(["plan.toml".to_string(), "readings.json".to_string()]);
    expected.sort();
    assert_eq!(names_in(d), expected);
}

/// An interrupted `run --rrd` leaves nothing at the recording's path: the
/// rerun is not blocked by a partial file.
#[cfg(feature = "rerun")]
#[test]
fn an_interrupted_recording_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("episode.rrd");
    let mut child = Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args(["run", "scenes/ur5e-scara-6m.toml", "--rrd", s(&rrd)])
        .current_dir(repo())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait for the temporary recording to be written to, then interrupt.
    let start = Instant::now();
    let writing = loop {
        let temp = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .starts_with(".episode.rrd.tmp-")
            });
        if let Some(temp) = temp
            && std::fs::metadata(&temp).is_ok_and(|m| m.len() > 0)
        {
            break true;
        }
        if start.elapsed() > Duration::from_secs(30) || child.try_wait().unwrap().is_some() {
            break false;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let _ = child.kill();
    let _ = child.wait();
    assert!(writing, "the recording was never written to a temporary file");
    assert!(!rrd.exists(), "a partial recording was left at its path");
    let ran = run_in(
        None,
        &["run", "scenes/paper-exp1.toml", "--rrd", s(&rrd)],
        Duration::from_secs(60),
    );
    assert_eq!(ran.code, Some(0), "the rerun is not blocked: {}", ran.stderr);
    assert!(ran.elapsed < Duration::from_secs(60));
    assert!(std::fs::metadata(&rrd).unwrap().len() > 0);
}
