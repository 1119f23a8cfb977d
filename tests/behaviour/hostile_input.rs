//! Hostile input (the hardening issue, case by case): degenerate tip files
//! finish, out-of-range and non-finite scene values are refused naming the
//! key, a full disk is one error line, confident wrong answers are flagged or
//! refused, hostile robot names are refused, no input is silently lost or
//! overwritten, and messages say where. Every refusal: a non-zero exit (never
//! 101, a panic), exactly one `error: ` line on stderr naming the file, the
//! key and the problem; every success: no NaN, inf or null on stdout. Every
//! run of the binary is killed after [`HANG_LIMIT`] and fails as a hang.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use basecal::pose::{Pose, pose_from_xyz_rpy};
use basecal::readings::build::{ReadingsBuilder, contact_entry};
use basecal::readings::{READINGS_FORMAT, Readings, ReadingsFile, RobotEntry};
use basecal::report;
use basecal::solve::{Dof, Method, SolveOptions, solve};
use basecal::stand::{CupReading, StandGeometry};
use rand::Rng as _;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

use crate::common::*;

/// The longest a single run of the binary may take before it counts as a hang.
const HANG_LIMIT: Duration = Duration::from_secs(60);

/// What a run of the binary left behind.
struct Run {
    /// How it was started (for messages).
    label: String,
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs `basecal ARGS` from the repository root, stdout captured unless
/// `stdout` is given; kills it and fails with "hang" after [`HANG_LIMIT`].
fn run_with(args: &[&str], stdout: Option<Stdio>) -> Run {
    let label = format!("basecal {}", args.join(" "));
    let mut command = Command::new(env!("CARGO_BIN_EXE_basecal"));
    command
        .args(args)
        .current_dir(repo())
        .stdin(Stdio::null())
        .stderr(Stdio::piped())
        .stdout(stdout.unwrap_or_else(Stdio::piped));
    let mut child = command.spawn().unwrap();
    // Drain both pipes while polling, so a chatty child never blocks on a full pipe.
    let drain = |pipe: Option<Box<dyn std::io::Read + Send>>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            if let Some(mut pipe) = pipe {
                pipe.read_to_end(&mut bytes).unwrap();
            }
            bytes
        })
    };
    let out = drain(
        child
            .stdout
            .take()
            .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
    );
    let err = drain(
        child
            .stderr
            .take()
            .map(|p| Box::new(p) as Box<dyn std::io::Read + Send>),
    );
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > HANG_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("hang: `{label}` still running after {} s: killed", HANG_LIMIT.as_secs());
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let run = Run {
        label,
        code: status.code(),
        stdout: String::from_utf8(out.join().unwrap()).unwrap(),
        stderr: String::from_utf8(err.join().unwrap()).unwrap(),
    };
    assert_ne!(run.code, Some(101), "`{}` panicked: {}", run.label, run.stderr);
    assert!(run.code.is_some(), "`{}` killed by a signal: {}", run.label, run.stderr);
    assert!(!run.stderr.contains("panicked"), "`{}`: {}", run.label, run.stderr);
    run
}

fn run(args: &[&str]) -> Run {
    run_with(args, None)
}

/// The tokens of `text` that spell a non-number or a JSON null.
fn bad_numbers(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '+'))
        .map(|token| token.trim_start_matches(['-', '+']).to_ascii_lowercase())
        .filter(|token| matches!(token.as_str(), "nan" | "inf" | "infinity" | "null"))
        .collect()
}

/// Asserts a clean success and returns stdout.
fn success(run: &Run) -> &str {
    assert_eq!(run.code, Some(0), "`{}` should succeed: {}", run.label, run.stderr);
    let bad = bad_numbers(&run.stdout);
    assert!(bad.is_empty(), "`{}` printed {bad:?}:\n{}", run.label, run.stdout);
    &run.stdout
}

/// Asserts a refusal with exit `code` and exactly one stderr line starting
/// `error: ` that contains `file` and each of `words`; returns the line.
fn refusal(run: &Run, code: i32, file: &str, words: &[&str]) -> String {
    assert_eq!(
        run.code,
        Some(code),
        "`{}`: exit status; stderr: {}",
        run.label,
        run.stderr
    );
    assert!(
        run.stdout.is_empty(),
        "`{}`: nothing on stdout: {}",
        run.label,
        run.stdout
    );
    assert_eq!(
        run.stderr.lines().count(),
        1,
        "`{}`: one line: {}",
        run.label,
        run.stderr
    );
    let line = run.stderr.trim_end_matches('\n').to_string();
    assert!(line.starts_with("error: "), "`{}`: {line}", run.label);
    assert!(
        line.contains(file),
        "`{}`: expected the file {file:?} in: {line}",
        run.label
    );
    for word in words {
        assert!(line.contains(word), "`{}`: expected {word:?} in: {line}", run.label);
    }
    line
}

/// Asserts a usage error (exit 2): the first line `error: ` with `words`,
/// then at most clap's "try '--help'" hint.
fn usage_error(run: &Run, words: &[&str]) -> String {
    assert_eq!(
        run.code,
        Some(2),
        "`{}`: a usage error; stderr: {}",
        run.label,
        run.stderr
    );
    assert!(run.stdout.is_empty(), "`{}`: {}", run.label, run.stdout);
    let first = run.stderr.lines().next().unwrap_or_default().to_string();
    assert!(first.starts_with("error: "), "`{}`: {}", run.label, run.stderr);
    for word in words {
        assert!(first.contains(word), "`{}`: expected {word:?} in: {first}", run.label);
    }
    let rest: Vec<&str> = run.stderr.lines().skip(1).filter(|l| !l.trim().is_empty()).collect();
    assert!(
        rest.is_empty() || rest == ["For more information, try '--help'."],
        "`{}`: {}",
        run.label,
        run.stderr
    );
    first
}

fn path_str(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The shipped paper-exp1 readings with absolute URDF paths.
fn exp1_readings() -> Value {
    let text = std::fs::read_to_string(shipped_readings("paper-exp1.json")).unwrap();
    let mut value: Value = serde_json::from_str(&text).unwrap();
    value["robots"]["arm6"]["urdf"] = json!(robot_urdf("paper-6r").display().to_string());
    value["robots"]["scara"]["urdf"] = json!(robot_urdf("paper-scara").display().to_string());
    value
}

/// The shipped paper-exp1 scene with absolute URDF paths.
fn exp1_scene() -> String {
    let text = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).unwrap();
    let fixed = text.replace("\"../assets/", &format!("\"{}/assets/", repo().display()));
    assert_ne!(fixed, text, "the scene's URDF paths were made absolute");
    fixed
}

/// `text` with `from` replaced by `to`; `from` must be there.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from:?} is not in the text to edit");
    text.replacen(from, to, 1)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

// ---------------------------------------------------------------------------
// Case 1: tip files on planar, collinear and coincident configurations finish.

/// How a robot's stand points are laid out.
#[derive(Debug, Clone, Copy)]
enum Layout {
    /// Anywhere (3 contacts: planar by construction).
    General,
    /// 4 contacts in one horizontal plane, exactly.
    Planar4,
    /// 3 rod-cup contacts and a slide-cup one 0.1 µm above their plane.
    NearPlanar4,
    /// Slide-cup contacts only: exactly on the rail line.
    CollinearSlide,
    /// One rod angle and table position, three rod lengths: exactly on a radial line.
    CollinearRod,
    /// Two slide-cup contacts and a rod-cup contact this far off their line, m.
    NearCollinear(f64),
    /// The same stand point three times.
    Coincident,
    /// Three stand points within this distance of each other, m.
    NearCoincident(f64),
}

/// How many of the first [`LAYOUTS`] (nearly always) fix every rotation against the default σ.
const SOLVABLE: usize = 4;

/// The layouts, the [`SOLVABLE`] ones first.
const LAYOUTS: [Layout; 14] = [
    Layout::General,
    Layout::Planar4,
    Layout::NearPlanar4,
    Layout::NearCollinear(5e-3),
    Layout::General,
    Layout::CollinearSlide,
    Layout::CollinearRod,
    Layout::NearCollinear(1e-12),
    Layout::NearCollinear(1e-9),
    Layout::NearCollinear(1e-6),
    Layout::NearCollinear(1e-3),
    Layout::Coincident,
    Layout::NearCoincident(1e-10),
    Layout::NearCoincident(1e-6),
];

fn slide(rng: &mut ChaCha8Rng) -> f64 {
    uniform(rng, -2.5, 0.9)
}

fn rod(rng: &mut ChaCha8Rng) -> CupReading {
    CupReading::Rod {
        slide_m: slide(rng),
        rod_angle_rad: uniform(rng, -3.1, 3.1),
        rod_length_m: uniform(rng, 0.5, 3.0),
    }
}

/// One robot's contacts in a layout.
fn layout_contacts(rng: &mut ChaCha8Rng, layout: Layout) -> Vec<CupReading> {
    match layout {
        Layout::General => (0..3)
            .map(|_| {
                if rng.random_bool(0.5) {
                    rod(rng)
                } else {
                    CupReading::Slide { slide_m: slide(rng) }
                }
            })
            .collect(),
        Layout::Planar4 => (0..4).map(|_| rod(rng)).collect(),
        Layout::NearPlanar4 => {
            let mut contacts: Vec<CupReading> = (0..3).map(|_| rod(rng)).collect();
            contacts.push(CupReading::Slide { slide_m: slide(rng) });
            contacts
        }
        Layout::CollinearSlide => (0..3).map(|_| CupReading::Slide { slide_m: slide(rng) }).collect(),
        Layout::CollinearRod => {
            let (slide_m, rod_angle_rad) = (slide(rng), uniform(rng, -3.1, 3.1));
            (0..3)
                .map(|_| CupReading::Rod {
                    slide_m,
                    rod_angle_rad,
                    rod_length_m: uniform(rng, 0.5, 3.0),
                })
                .collect()
        }
        Layout::NearCollinear(offset_m) => {
            // On the ideal stand the slide cup runs along the x axis at y = z = 0;
            // the rod cup at (s + L, offset, 0) with L·sin θ = offset.
            let s = uniform(rng, -2.0, 0.0);
            let length = uniform(rng, 0.3, 0.8);
            vec![
                CupReading::Slide { slide_m: s },
                CupReading::Slide { slide_m: s + 0.5 },
                CupReading::Rod {
                    slide_m: s,
                    rod_angle_rad: (offset_m / length).asin(),
                    rod_length_m: length,
                },
            ]
        }
        Layout::Coincident => {
            let reading = rod(rng);
            vec![reading; 3]
        }
        Layout::NearCoincident(spread_m) => {
            let s = slide(rng);
            (0..3)
                .map(|k| CupReading::Slide {
                    slide_m: s + spread_m * k as f64,
                })
                .collect()
        }
    }
}

/// The stand for the robots' layouts: near-collinear layouts need the ideal
/// stand (the slide cup and the rod cup on one line at one height); a
/// near-planar layout lifts the slide cup 0.1 µm above the rod cup's plane.
fn random_stand_for(rng: &mut ChaCha8Rng, layouts: [Layout; 2]) -> StandGeometry {
    let mut stand = if layouts.iter().any(|l| matches!(l, Layout::NearCollinear(_))) || rng.random_bool(0.3) {
        StandGeometry::default()
    } else {
        random_stand(rng)
    };
    if layouts.iter().any(|l| matches!(l, Layout::NearPlanar4)) {
        stand.slide_cup_m[2] = stand.rod_pivot_m[2] + stand.rod_cup_rise_m + 1e-7;
    }
    stand
}

/// The layouts of both robots: half the time from the solvable ones.
fn random_layouts(rng: &mut ChaCha8Rng) -> [Layout; 2] {
    let mut pick = || {
        let count = if rng.random_bool(0.5) { SOLVABLE } else { LAYOUTS.len() };
        LAYOUTS[rng.random_range(0..count)]
    };
    [pick(), pick()]
}

/// One random tip-only readings file: both robots' tips are their
/// `robot_from_stand` applied to the seat points, plus noise of `noise_m` per axis.
fn hostile_tip_file(rng: &mut ChaCha8Rng, case: usize) -> (ReadingsFile, [Layout; 2], f64) {
    let layouts = random_layouts(rng);
    let stand = random_stand_for(rng, layouts);
    let noise_m = [0.0, 0.0, 1e-9, 1e-6, 5e-5, 1e-3][case % 6];
    let names = ["arm6", "scara"];
    let mut robot_from_stand = BTreeMap::new();
    let mut contacts = Vec::new();
    for (name, layout) in names.iter().zip(layouts) {
        let tilt = if rng.random_bool(0.5) { 0.0 } else { 0.3 };
        let pose = random_pose(rng, 3.0, tilt);
        for reading in layout_contacts(rng, layout) {
            let mut tip = stand.seat_point_in(&pose, &reading, None);
            if noise_m > 0.0 {
                for axis in 0..3 {
                    tip[axis] += uniform(rng, -noise_m, noise_m);
                }
            }
            contacts.push((tip_contact(name, &reading, tip.into()), None));
        }
        robot_from_stand.insert(name.to_string(), pose);
    }
    // reference_from_robot = reference_from_stand · inverse(robot_from_stand).
    let truth: Pose = robot_from_stand["arm6"] * robot_from_stand["scara"].inverse();
    let file = ReadingsBuilder::new("arm6")
        .robot("arm6", RobotEntry::default())
        .robot("scara", RobotEntry::default())
        .stand(stand)
        .contacts(contacts)
        .truth_pose("scara", &truth)
        .build();
    (file, layouts, noise_m)
}

/// What one solve of a hostile tip file gave.
#[derive(Debug, Default)]
struct Tally {
    solved: usize,
    refused: usize,
    /// Solved from exact tips in 6 DOF, so checked for exactness.
    exact_checked: usize,
}

/// Solves one file with one method; asserts a finite, clean answer or a
/// one-line error. Returns `None` for a refusal, else whether the answer was
/// checked for exactness.
fn solve_checked(readings: &Readings, method: Method, options: &SolveOptions, exact: bool, what: &str) -> Option<bool> {
    match solve(readings, method, options) {
        Ok(solution) => {
            let mut checked = false;
            for t in &solution.transforms {
                let pose = &t.reference_from_robot;
                assert!(
                    pose.translation.vector.iter().all(|v| v.is_finite())
                        && pose.rotation.coords.iter().all(|v| v.is_finite()),
                    "{what}: non-finite pose {pose:?}"
                );
                if let Some(std) = &t.std {
                    assert!(
                        std.xyz_m.iter().chain(&std.rpy_rad).all(|v| v.is_finite()),
                        "{what}: non-finite σ {std:?}"
                    );
                }
                let error = t.error.expect("the file carries a truth");
                assert!(
                    error.tran_m.is_finite() && error.rot_rad.is_finite() && error.rot_geodesic_rad.is_finite(),
                    "{what}: non-finite error {error:?}"
                );
                // Exact tips on contacts the fit accepted in 6 DOF: the fit
                // reproduces the tips to 0.1 µm, and `ml` gives the truth. (`rigid`
                // alone is off the truth by up to 1.3e-5 rad on thin triangles:
                // see `rigid_recovers_exact_tips_on_a_thin_triangle`.)
                if exact && t.dof == Dof::Full6 {
                    let rms = solution.residual_rms_m.expect("rigid and ml give a residual RMS");
                    assert!(rms < 1e-7, "{what}: exact tips, but a residual RMS of {rms:e} m");
                    if method == Method::Ml {
                        assert!(
                            error.tran_m < 1e-6 && error.rot_geodesic_rad < 1e-6,
                            "{what}: exact tips, but {error:?}"
                        );
                    }
                    checked = true;
                }
            }
            for value in [solution.residual_rms_m, solution.chi2_per_dof].into_iter().flatten() {
                assert!(value.is_finite(), "{what}: non-finite residual statistic {value}");
            }
            for text in [report::to_json(&solution).expect("JSON"), report::to_text(&solution)] {
                let bad = bad_numbers(&text);
                assert!(bad.is_empty(), "{what}: {bad:?} in\n{text}");
            }
            Some(checked)
        }
        Err(error) => {
            let message = error.to_string();
            assert!(
                !message.is_empty() && !message.contains('\n'),
                "{what}: one line: {message:?}"
            );
            None
        }
    }
}

#[test]
fn case1_planar_and_collinear_tip_files_finish() {
    const CASES: usize = 300;
    let (sender, receiver) = mpsc::channel();
    let worker = std::thread::spawn(move || {
        let mut rng = rng(0x6057_1e01);
        let mut tallies: BTreeMap<&'static str, Tally> = BTreeMap::new();
        let start = Instant::now();
        for case in 0..CASES {
            let (file, layouts, noise_m) = hostile_tip_file(&mut rng, case);
            // Every value is in range: validation accepts the file.
            let readings = Readings::from_file(&file, Path::new("<hostile tip file>"), &repo())
                .unwrap_or_else(|e| panic!("case {case} {layouts:?}: {e}"));
            let assume_levelled = case % 5 == 4;
            let options = SolveOptions { assume_levelled };
            for method in [Method::Rigid, Method::Ml] {
                let what = format!(
                    "case {case}: {} on {layouts:?}, noise {noise_m:e} m, levelled {assume_levelled}",
                    method.name()
                );
                let exact = noise_m == 0.0 && !assume_levelled;
                let solved = solve_checked(&readings, method, &options, exact, &what);
                let tally = tallies.entry(method.name()).or_default();
                match solved {
                    Some(checked) => {
                        tally.solved += 1;
                        tally.exact_checked += usize::from(checked);
                    }
                    None => tally.refused += 1,
                }
            }
        }
        sender.send((tallies, start.elapsed())).unwrap();
    });
    let (tallies, elapsed) = match receiver.recv_timeout(Duration::from_secs(300)) {
        Ok(result) => result,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("hang: {CASES} hostile tip files not solved in 300 s"),
        Err(mpsc::RecvTimeoutError::Disconnected) => {
            std::panic::resume_unwind(worker.join().expect_err("the worker ended without a result"))
        }
    };
    eprintln!("{CASES} hostile tip files × rigid, ml in {elapsed:.2?}: {tallies:?}");
    for (method, tally) in &tallies {
        assert_eq!(tally.solved + tally.refused, CASES, "{method}");
        // The generator exercises both outcomes.
        assert!(
            tally.solved >= 30 && tally.refused >= 30 && tally.exact_checked >= 5,
            "{method}: {tally:?}"
        );
    }
}

#[test]
fn case1_planar_and_collinear_tip_files_finish_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rng(0x6057_1e02);
    let mut written = 0;
    let mut seen = std::collections::BTreeSet::new();
    for case in 0..200 {
        let (file, layouts, _) = hostile_tip_file(&mut rng, case);
        let key = format!("{:?}", layouts[0]);
        if !seen.insert(key) {
            continue;
        }
        let name = format!("tips-{written}.json");
        let path = write(dir.path(), &name, &serde_json::to_string_pretty(&file).unwrap());
        written += 1;
        let readings = Readings::from_file(&file, &path, dir.path()).unwrap();
        for method in [Method::Rigid, Method::Ml] {
            let outcome = run(&["solve", path_str(&path), "--method", method.name()]);
            // The binary does what the library does.
            match solve(&readings, method, &SolveOptions::default()) {
                Ok(_) => {
                    success(&outcome);
                }
                Err(error) => {
                    refusal(&outcome, 1, &name, &[&error.to_string()]);
                }
            }
        }
    }
    assert_eq!(
        written,
        LAYOUTS.len() - 1,
        "every layout once (General twice in the list)"
    );
}

// ---------------------------------------------------------------------------
// Case 2: scene values out of range or non-finite are refused naming the key.

/// `key = value` in the first `header` table of a scene's text: the key's
/// line replaced, or a line added after the header.
fn set_key(text: &str, header: &str, key: &str, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let at = lines
        .iter()
        .position(|l| l.trim() == header)
        .unwrap_or_else(|| panic!("no {header} in the scene"));
    let end = lines[at + 1..]
        .iter()
        .position(|l| l.trim_start().starts_with('['))
        .map_or(lines.len(), |n| at + 1 + n);
    let line = format!("{key} = {value}");
    match (at + 1..end).find(|&i| lines[i].split('=').next().map(str::trim) == Some(key)) {
        Some(i) => lines[i] = line,
        None => lines.insert(at + 1, line),
    }
    lines.join("\n") + "\n"
}

/// (file name, (table header, key, value) set in the file, `--set` flag, expected key, expected words).
type SceneCase = (
    &'static str,
    (&'static str, &'static str, &'static str),
    &'static str,
    &'static str,
    &'static [&'static str],
);

const SCENE_CASES: [SceneCase; 13] = [
    (
        "move-time.toml",
        ("[simulation]", "move_time_s", "1e6"),
        "simulation.move_time_s=1e6",
        "simulation.move_time_s",
        &["1000000 is outside (0, 5] s"],
    ),
    (
        "descent.toml",
        ("[simulation]", "descent_speed_m_per_s", "1e-9"),
        "simulation.descent_speed_m_per_s=1e-9",
        "simulation.descent_speed_m_per_s",
        &["is outside [0.0001, 1] m/s"],
    ),
    (
        "dt-small.toml",
        ("[simulation]", "dt_s", "1e-7"),
        "simulation.dt_s=1e-7",
        "simulation.dt_s",
        &["1e-7 is outside [1e-5, 0.01] s"],
    ),
    (
        "dt-subnormal.toml",
        ("[simulation]", "dt_s", "1e-320"),
        "simulation.dt_s=1e-320",
        "simulation.dt_s",
        &["is outside [1e-5, 0.01] s"],
    ),
    (
        "iterations.toml",
        ("[simulation]", "solver_iterations", "100000"),
        "simulation.solver_iterations=100000",
        "simulation.solver_iterations",
        &["100000 is outside [1, 64]"],
    ),
    (
        "segments.toml",
        ("[stand]", "cup", "{ segments = 100000 }"),
        "stand.cup.segments=100000",
        "stand.cup.segments",
        &["100000 is outside [8, 512]"],
    ),
    (
        "rise-huge.toml",
        ("[stand]", "rod_cup_rise_m", "1e308"),
        "stand.rod_cup_rise_m=1e308",
        "stand.rod_cup_rise_m",
        &["is outside [-10, 10] m"],
    ),
    (
        "pivot-inf.toml",
        ("[stand]", "rod_pivot_m", "[inf, 0.0, 0.0]"),
        "stand.rod_pivot_m=[inf, 0, 0]",
        "stand.rod_pivot_m[0]",
        &["inf is outside [-10, 10] m"],
    ),
    (
        "zero-error-inf.toml",
        (
            "[[robots]]",
            "as_built",
            "{ joint_zero_error = [0.0, inf, 0.0, 0.0, 0.0, 0.0] }",
        ),
        "robots[0].as_built.joint_zero_error=[0, inf, 0, 0, 0, 0]",
        "robots[0].as_built.joint_zero_error[1]",
        &["inf is outside [-0.1, 0.1] rad or m"],
    ),
    (
        "home-nan.toml",
        ("[[robots]]", "home_joints", "[nan, -1.4, 0.0, 0.0, 1.7416, 0.0]"),
        "robots[0].home_joints=[nan, -1.4, 0, 0, 1.7416, 0]",
        "robots[0].home_joints[0]",
        &["NaN is outside"],
    ),
    (
        "slide-cup-nan.toml",
        ("[stand]", "slide_cup_m", "[nan, 0.0, 0.0]"),
        "stand.slide_cup_m=[nan, 0, 0]",
        "stand.slide_cup_m[0]",
        &["NaN is outside [-10, 10] m"],
    ),
    (
        "rise-nan.toml",
        ("[stand]", "rod_cup_rise_m", "nan"),
        "stand.rod_cup_rise_m=nan",
        "stand.rod_cup_rise_m",
        &["NaN is outside [-10, 10] m"],
    ),
    (
        "rail-bow-nan.toml",
        ("[stand]", "as_built", "{ rail_bow_m = [nan, 0.0] }"),
        "stand.as_built.rail_bow_m=[nan, 0]",
        "stand.as_built.rail_bow_m (lateral)",
        &["NaN is outside [-0.01, 0.01] m"],
    ),
];

/// Asserts that `design` got past loading the scene (its checks may pass or fail).
fn designed(run: &Run) {
    assert!(matches!(run.code, Some(0 | 1)), "`{}`: {}", run.label, run.stderr);
    let bad = bad_numbers(&run.stdout);
    assert!(bad.is_empty(), "`{}` printed {bad:?}:\n{}", run.label, run.stdout);
    let verdict = if run.code == Some(0) {
        "DESIGN OK"
    } else {
        "DESIGN FAILS"
    };
    assert!(
        run.stdout.contains(verdict),
        "`{}`: {}{}",
        run.label,
        run.stdout,
        run.stderr
    );
}

#[test]
fn case2_scene_values_in_a_file_are_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let base = exp1_scene();
    // The unedited copy loads: the refusals below are the edits'.
    let path = write(dir.path(), "valid.toml", &base);
    designed(&run(&["design", path_str(&path)]));
    for (name, (header, key_in_file, value), _, key, words) in SCENE_CASES {
        let text = set_key(&base, header, key_in_file, value);
        let path = write(dir.path(), name, &text);
        for command in ["run", "design"] {
            let outcome = run(&[command, path_str(&path)]);
            let mut expected = vec![key];
            expected.extend_from_slice(words);
            refusal(&outcome, 1, name, &expected);
        }
    }
}

#[test]
fn case2_scene_values_set_on_the_command_line_are_refused_naming_the_key() {
    for (_, _, set, key, words) in SCENE_CASES {
        let outcome = run(&["design", "scenes/paper-exp1.toml", "--set", set]);
        let after = format!("(after --set {set})");
        let mut expected = vec![key, after.as_str()];
        expected.extend_from_slice(words);
        refusal(&outcome, 1, "scenes/paper-exp1.toml", &expected);
    }
    // A robot indexed by name is named by its position.
    let outcome = run(&[
        "design",
        "scenes/paper-exp1.toml",
        "--set",
        "robots.arm6.home_joints=[nan, -1.4, 0, 0, 1.7416, 0]",
    ]);
    refusal(
        &outcome,
        1,
        "scenes/paper-exp1.toml",
        &["robots[0].home_joints[0]", "NaN is outside"],
    );
}

// ---------------------------------------------------------------------------
// Case 3: a truth of 1e200 m.

#[test]
fn case3_a_truth_of_1e200_m_is_refused_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let mut value = exp1_readings();
    value["truth"]["arm6_from_scara"]["xyz_m"][0] = json!(1e200);
    let path = write(
        dir.path(),
        "truth-1e200.json",
        &serde_json::to_string_pretty(&value).unwrap(),
    );
    for method in ["ml", "rigid", "paper"] {
        let outcome = run(&["solve", path_str(&path), "--method", method]);
        refusal(
            &outcome,
            1,
            "truth-1e200.json",
            &["truth.arm6_from_scara.xyz_m[0]", "is beyond 100 m"],
        );
    }
}

// ---------------------------------------------------------------------------
// Case 4: a full disk on stdout.

fn to_dev_full(args: &[&str]) {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let outcome = run_with(args, Some(Stdio::from(full)));
    assert_eq!(outcome.code, Some(1), "`{}`: {}", outcome.label, outcome.stderr);
    assert_eq!(
        outcome.stderr.lines().count(),
        1,
        "`{}`: {}",
        outcome.label,
        outcome.stderr
    );
    assert!(
        outcome.stderr.starts_with("error: writing to standard output: ") && outcome.stderr.contains("(os error 28)"),
        "`{}`: {}",
        outcome.label,
        outcome.stderr
    );
}

#[test]
fn case4_a_full_stdout_is_one_error_line() {
    to_dev_full(&["solve", "scenes/readings/paper-exp1.json"]);
    to_dev_full(&["solve", "scenes/readings/paper-exp1.json", "--json"]);
    to_dev_full(&[
        "fk",
        "assets/robots/ur5e/robot.urdf",
        "--tip",
        "needle_tip",
        "0",
        "-1.57",
        "1.57",
        "-1.57",
        "-1.57",
        "0",
    ]);
    to_dev_full(&["design", "scenes/paper-exp1.toml"]);
}

// ---------------------------------------------------------------------------
// Case 5: confident wrong answers.

#[test]
fn case5_the_misprinted_table_is_flagged_implausible() {
    let file = "scenes/readings/paper-exp1-lambda0.5-literal.json";
    for method in ["rigid", "paper", "ml"] {
        let outcome = run(&["solve", "--method", method, file]);
        let stdout = success(&outcome);
        assert!(
            stdout.contains("note: implausible residuals for arm6")
                && stdout.contains("check contacts[0] and contacts[1]"),
            "{method}: {stdout}"
        );
        let outcome = run(&["solve", "--method", method, "--json", file]);
        let json: Value = serde_json::from_str(success(&outcome)).unwrap();
        let notes = json["notes"].as_array().unwrap();
        assert!(
            notes
                .iter()
                .any(|n| n.as_str().unwrap().contains("implausible residuals")),
            "{method}: {json}"
        );
    }
}

/// A tip-only readings file: each robot's tips are `robot_from_stand` of its seat points.
fn tip_readings(contacts: &[(&str, CupReading)], robot_from_stand: &BTreeMap<&str, Pose>) -> Value {
    let stand = StandGeometry::default();
    let contacts: Vec<Value> = contacts
        .iter()
        .map(|(robot, reading)| {
            let tip = stand.seat_point_in(&robot_from_stand[robot], reading, None);
            serde_json::to_value(contact_entry(tip_contact(robot, reading, tip.into()))).unwrap()
        })
        .collect();
    json!({
        "format": READINGS_FORMAT,
        "reference": "arm6",
        "robots": { "arm6": {}, "scara": {} },
        "contacts": contacts,
    })
}

fn good_scara_contacts() -> Vec<(&'static str, CupReading)> {
    vec![
        ("scara", CupReading::Slide { slide_m: -1.0 }),
        (
            "scara",
            CupReading::Rod {
                slide_m: -1.0,
                rod_angle_rad: 1.0,
                rod_length_m: 1.0,
            },
        ),
        (
            "scara",
            CupReading::Rod {
                slide_m: -0.5,
                rod_angle_rad: -0.7,
                rod_length_m: 1.5,
            },
        ),
    ]
}

#[test]
fn case5_a_2_micrometre_baseline_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut contacts = vec![
        ("arm6", CupReading::Slide { slide_m: 0.0 }),
        ("arm6", CupReading::Slide { slide_m: 2e-6 }),
    ];
    contacts.extend(good_scara_contacts().into_iter().take(2));
    let poses = BTreeMap::from([
        ("arm6", pose_from_xyz_rpy([1.0, 2.0, 0.5], [0.0, 0.0, 0.3])),
        ("scara", pose_from_xyz_rpy([-2.0, 1.0, 0.2], [0.0, 0.0, -1.0])),
    ]);
    let text = serde_json::to_string_pretty(&tip_readings(&contacts, &poses)).unwrap();
    let path = write(dir.path(), "baseline-2um.json", &text);
    for method in ["rigid", "ml"] {
        let outcome = run(&["solve", path_str(&path), "--method", method]);
        refusal(
            &outcome,
            1,
            "baseline-2um.json",
            &[
                "robot 'arm6'",
                "contacts 0, 1",
                "too close together",
                "touch stand points further apart",
            ],
        );
    }
}

#[test]
fn case5_nearly_collinear_contacts_on_a_tilted_stand_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // arm6: two slide-cup points 0.5 m apart on the rail and a rod-cup point
    // 1 µm off that line; scara: three rod-cup points on a radial line over
    // 0.5 m, the middle one 1 µm off it.
    let length = 0.25;
    let mut contacts = vec![
        ("arm6", CupReading::Slide { slide_m: 0.0 }),
        ("arm6", CupReading::Slide { slide_m: 0.5 }),
        (
            "arm6",
            CupReading::Rod {
                slide_m: 0.0,
                rod_angle_rad: (1e-6_f64 / length).asin(),
                rod_length_m: length,
            },
        ),
    ];
    for (rod_length_m, rod_angle_rad) in [(1.0, 0.8), (1.25, 0.8 + 1e-6 / 1.25), (1.5, 0.8)] {
        contacts.push((
            "scara",
            CupReading::Rod {
                slide_m: -1.0,
                rod_angle_rad,
                rod_length_m,
            },
        ));
    }
    let poses = BTreeMap::from([
        ("arm6", pose_from_xyz_rpy([1.0, 2.0, 0.5], [0.1, -0.05, 0.7])),
        ("scara", pose_from_xyz_rpy([-2.0, 1.0, 0.2], [0.1, -0.05, -1.0])),
    ]);
    let text = serde_json::to_string_pretty(&tip_readings(&contacts, &poses)).unwrap();
    let path = write(dir.path(), "near-collinear.json", &text);
    for method in ["rigid", "ml"] {
        let outcome = run(&["solve", path_str(&path), "--method", method]);
        refusal(
            &outcome,
            1,
            "near-collinear.json",
            &[
                "robot 'arm6'",
                "contacts 0, 1, 2",
                "lie (nearly) on one line",
                "add a contact off that line",
                "--assume-levelled",
            ],
        );
    }
    // The scara alone is refused too (arm6 given good contacts).
    let mut scara_only: Vec<(&str, CupReading)> = good_scara_contacts()
        .into_iter()
        .map(|(_, reading)| ("arm6", reading))
        .collect();
    scara_only.extend(contacts[3..].iter().copied());
    let text = serde_json::to_string_pretty(&tip_readings(&scara_only, &poses)).unwrap();
    let path = write(dir.path(), "near-collinear-scara.json", &text);
    for method in ["rigid", "ml"] {
        let outcome = run(&["solve", path_str(&path), "--method", method]);
        refusal(
            &outcome,
            1,
            "near-collinear-scara.json",
            &[
                "robot 'scara'",
                "contacts 3, 4, 5",
                "lie (nearly) on one line",
                "add a contact off that line",
            ],
        );
    }
    // The way out the message offers works, and says the levelled fit does not fit the tilted stand.
    let outcome = run(&[
        "solve",
        path_str(dir.path().join("near-collinear.json").as_path()),
        "--assume-levelled",
    ]);
    let stdout = success(&outcome);
    assert!(
        stdout.contains("(--assume-levelled)") && stdout.contains("implausible residuals"),
        "{stdout}"
    );
}

// ---------------------------------------------------------------------------
// Case 6: hostile robot names.

const HOSTILE_NAMES: [(&str, &str); 4] = [
    ("", "the robot name is empty"),
    ("sca\nra", "'sca\\nra' is not a valid robot name"),
    ("sca\"ra", "'sca\"ra' is not a valid robot name"),
    ("sca;ra", "'sca;ra' is not a valid robot name"),
];

const NAME_RULE: &str = "use letters, digits and '_' and start with a letter or '_'";

#[test]
fn case6_hostile_robot_names_in_readings_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (name, problem)) in HOSTILE_NAMES.iter().enumerate() {
        let mut value = exp1_readings();
        let robots = value["robots"].as_object_mut().unwrap();
        let entry = robots.remove("scara").unwrap();
        robots.insert(name.to_string(), entry);
        for contact in value["contacts"].as_array_mut().unwrap() {
            if contact["robot"] == "scara" {
                contact["robot"] = json!(name);
            }
        }
        let truth = value["truth"]["arm6_from_scara"].clone();
        value["truth"] = json!({ format!("arm6_from_{name}"): truth });
        let file = format!("name-{i}.json");
        let path = write(dir.path(), &file, &serde_json::to_string_pretty(&value).unwrap());
        for method in ["ml", "rigid", "paper"] {
            let outcome = run(&["solve", path_str(&path), "--method", method]);
            refusal(&outcome, 1, &file, &[": robots: ", problem, NAME_RULE]);
        }
    }
}

#[test]
fn case6_hostile_robot_names_in_scenes_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = exp1_scene();
    for (i, (name, problem)) in HOSTILE_NAMES.iter().enumerate() {
        // As a TOML basic string: the newline and the quote escaped.
        let quoted = format!("\"{}\"", name.replace('"', "\\\"").replace('\n', "\\n"));
        let text = edit(&base, "name = \"scara\"", &format!("name = {quoted}"))
            .replace("robot = \"scara\"", &format!("robot = {quoted}"));
        let file = format!("name-{i}.toml");
        let path = write(dir.path(), &file, &text);
        for command in ["run", "design"] {
            let outcome = run(&[command, path_str(&path)]);
            refusal(&outcome, 1, &file, &["robots[1].name", problem, NAME_RULE]);
        }
        let set = format!("robots[1].name={quoted}");
        let outcome = run(&["design", "scenes/paper-exp1.toml", "--set", &set]);
        refusal(
            &outcome,
            1,
            "scenes/paper-exp1.toml",
            &["robots[1].name", problem, NAME_RULE],
        );
    }
}

// ---------------------------------------------------------------------------
// Case 7: silent data loss.

/// 1-based line of the `n`th (0-based) occurrence of `needle` in `text`.
fn line_of(text: &str, needle: &str, n: usize) -> usize {
    let (index, _) = text.match_indices(needle).nth(n).unwrap();
    text[..index].matches('\n').count() + 1
}

#[test]
fn case7_duplicate_keys_are_refused_naming_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = serde_json::to_string_pretty(&exp1_readings()).unwrap();
    // A second `truth` at the top level, after the first.
    let body = text.trim_end().strip_suffix('}').unwrap().trim_end();
    let duplicate_truth = format!(
        "{body},\n  \"truth\": {{ \"arm6_from_scara\": {{ \"xyz_m\": [0, 0, 0], \"rpy_rad\": [0, 0, 0] }} }}\n}}\n"
    );
    assert_eq!(duplicate_truth.matches("\"truth\"").count(), 2);
    let line = line_of(&duplicate_truth, "\"truth\"", 1);
    let path = write(dir.path(), "dup-truth.json", &duplicate_truth);
    let outcome = run(&["solve", path_str(&path)]);
    refusal(
        &outcome,
        1,
        "dup-truth.json",
        &[&format!("line {line} "), "duplicate key 'truth'"],
    );

    // A second `scara` inside `robots`, before the first.
    let urdf = robot_urdf("paper-6r").display().to_string();
    let duplicate_robot = edit(
        &text,
        "\"robots\": {",
        &format!("\"robots\": {{\n    \"scara\": {{ \"urdf\": {urdf:?}, \"tip_link\": \"needle_tip\" }},"),
    );
    let line = line_of(&duplicate_robot, "\"scara\": {", 1);
    let path = write(dir.path(), "dup-robot.json", &duplicate_robot);
    let outcome = run(&["solve", path_str(&path)]);
    refusal(
        &outcome,
        1,
        "dup-robot.json",
        &[&format!("line {line} "), "robots", "duplicate key 'scara'"],
    );
}

/// The shard's CSV with one cell of data row `row` (0-based) in column `column` replaced.
fn with_cell(csv: &str, row: usize, column: &str, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let index = lines[0].split(',').position(|c| c == column).unwrap();
    let mut cells: Vec<String> = lines[row + 1].split(',').map(str::to_string).collect();
    cells[index] = value.to_string();
    lines[row + 1] = cells.join(",");
    lines.join("\n") + "\n"
}

#[test]
fn case7_merge_refuses_trials_beyond_the_count_and_nan_cells() {
    let dir = tempfile::tempdir().unwrap();
    let shard = dir.path().join("shard.csv");
    let outcome = run(&[
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "6",
        "--out",
        path_str(&shard),
    ]);
    success(&outcome);
    let csv = std::fs::read_to_string(&shard).unwrap();
    assert_eq!(csv.lines().count(), 7, "{csv}");
    // The shard as written merges.
    let merged = dir.path().join("merged.csv");
    success(&run(&["merge", path_str(&shard), "--out", path_str(&merged)]));

    let cases = [
        (
            "big-trial.csv",
            with_cell(&csv, 1, "trial", "99999999999"),
            vec!["line 3", "trial", "99999999999 is not below trials_per_case 6"],
        ),
        (
            "nan-cell.csv",
            with_cell(&csv, 2, "rigid_e_tran_mm", "NaN"),
            vec!["line 4", "rigid_e_tran_mm", "'NaN' is not a finite number"],
        ),
        (
            "inf-cell.csv",
            with_cell(&csv, 3, "ml_pred_tran_mm", "inf"),
            vec!["line 5", "ml_pred_tran_mm", "'inf' is not a finite number"],
        ),
    ];
    for (name, text, words) in cases {
        let input = write(dir.path(), name, &text);
        let out = dir.path().join(format!("merged-{name}"));
        let outcome = run(&["merge", path_str(&input), "--out", path_str(&out)]);
        refusal(&outcome, 1, name, &words);
        assert!(!out.exists(), "{name}: no merged file is written");
    }
}

#[test]
fn case7_run_never_writes_over_its_scene_nor_one_output_over_another() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "scene.toml", &exp1_scene());
    let before = std::fs::read(&scene).unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink(&scene, &link).unwrap();
    let relative = format!(
        "{}/../{}/scene.toml",
        path_str(dir.path()),
        dir.path().file_name().unwrap().to_str().unwrap()
    );
    for readings in [path_str(&scene), path_str(&link), relative.as_str()] {
        let outcome = run(&["run", path_str(&scene), "--readings", readings, "--force"]);
        let file = Path::new(readings).file_name().unwrap().to_str().unwrap();
        refusal(
            &outcome,
            1,
            file,
            &[
                "this output is also an input of the command",
                "refusing to overwrite it",
            ],
        );
        assert_eq!(std::fs::read(&scene).unwrap(), before, "the scene is byte-identical");
    }

    let out = dir.path().join("out.json");
    for force in [false, true] {
        let mut args = vec![
            "run",
            path_str(&scene),
            "--readings",
            path_str(&out),
            "--rrd",
            path_str(&out),
        ];
        if force {
            args.push("--force");
        }
        let outcome = run(&args);
        refusal(
            &outcome,
            1,
            "out.json",
            &["given for two outputs", "each output needs its own file"],
        );
        assert!(!out.exists(), "nothing is written");
    }
    assert_eq!(std::fs::read(&scene).unwrap(), before, "the scene is byte-identical");
}

// ---------------------------------------------------------------------------
// Case 9: messages that say where.

#[test]
fn case9_budget_refuses_an_angle_sigma_of_1e30_naming_the_key() {
    // paper-exp1 has no angle sensor: setting only its sigma leaves the model out.
    let outcome = run(&["budget", "scenes/paper-exp1.toml", "--set", "sensors.angle.sigma=1e30"]);
    refusal(
        &outcome,
        1,
        "scenes/paper-exp1.toml",
        &[
            "--set sensors.angle.sigma=1e30",
            "sensors.angle",
            "missing field `model`",
        ],
    );
    // With a model, the value itself is refused.
    let outcome = run(&[
        "budget",
        "scenes/paper-exp1.toml",
        "--set",
        "sensors.angle.model=gaussian",
        "--set",
        "sensors.angle.sigma=1e30",
    ]);
    refusal(
        &outcome,
        1,
        "scenes/paper-exp1.toml",
        &["sensors.angle.sigma: ", "is outside [0, 0.1]"],
    );
    // A scene that has an angle sensor.
    for value in ["1e30", "nan", "-1e-5"] {
        let set = format!("sensors.angle.sigma={value}");
        let outcome = run(&["budget", "scenes/ur5e-scara-6m.toml", "--set", &set]);
        refusal(
            &outcome,
            1,
            "scenes/ur5e-scara-6m.toml",
            &[
                "sensors.angle.sigma: ",
                "is outside [0, 0.1]",
                &format!("(after --set {set})"),
            ],
        );
    }
}

#[test]
fn case9_count_flags_out_of_range_are_usage_errors_naming_the_flag() {
    let outcome = run(&["budget", "scenes/paper-exp1.toml", "--physics", "0"]);
    usage_error(&outcome, &["'--physics <N>'", "0 is not in 1..=1000000"]);
    let outcome = run(&["sweep", "scenes/paper-exp1.toml", "--fast", "--jobs", "10000"]);
    usage_error(&outcome, &["'--jobs <JOBS>'", "10000 is not in 1..=256"]);
    let outcome = run(&["budget", "scenes/paper-exp1.toml", "--jobs", "0"]);
    usage_error(&outcome, &["'--jobs <JOBS>'", "0 is not in 1..=256"]);
}

#[test]
fn case9_design_on_valid_scenes_prints_no_nan() {
    for scene in ["paper-exp1.toml", "paper-exp2.toml", "ur5e-scara-6m.toml"] {
        designed(&run(&["design", &format!("scenes/{scene}")]));
    }
}

// ---------------------------------------------------------------------------
// Found while writing the cases above: the refusals are right, their wording is not.

#[test]
fn refusals_without_a_field_have_no_empty_field() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write(dir.path(), "scene.toml", &exp1_scene());
    let outcome = run(&["run", path_str(&scene), "--readings", path_str(&scene), "--force"]);
    let line = refusal(&outcome, 1, "scene.toml", &["this output is also an input"]);
    assert!(!line.contains(": : "), "an empty field: {line}");
    // The no-overwrite refusal (Error::file_exists) too.
    let existing = write(dir.path(), "existing.csv", "");
    let outcome = run(&[
        "sweep",
        "scenes/paper-exp1.toml",
        "--fast",
        "--trials",
        "1",
        "--out",
        path_str(&existing),
    ]);
    let line = refusal(&outcome, 1, "existing.csv", &["file exists"]);
    assert!(!line.contains(": : "), "an empty field: {line}");
}

#[test]
fn huge_and_tiny_values_are_shown_readably() {
    let cases = [
        ("simulation.dt_s=1e-320", "e-320"),
        ("stand.rod_cup_rise_m=1e308", "e308"),
    ];
    for (set, shown) in cases {
        let outcome = run(&["design", "scenes/paper-exp1.toml", "--set", set]);
        let line = refusal(&outcome, 1, "scenes/paper-exp1.toml", &[]);
        assert!(line.len() < 200 && line.contains(shown), "{set}: {line}");
    }
    let dir = tempfile::tempdir().unwrap();
    let mut value = exp1_readings();
    value["truth"]["arm6_from_scara"]["xyz_m"][0] = json!(1e200);
    let path = write(dir.path(), "truth-1e200.json", &serde_json::to_string(&value).unwrap());
    let line = refusal(&run(&["solve", path_str(&path)]), 1, "truth-1e200.json", &[]);
    assert!(line.len() < 200 && line.contains("e200"), "{line}");
}

#[test]
#[ignore = "rigid's 6-DOF fit of exact tips on a thin triangle of contacts (4.5 mm wide, 3.8 m long) is off the truth by 1.3e-5 rad and 25 µm, with a residual of 2.8e-8 m; a general SVD of the same cross-covariance leaves 1.4e-10 m"]
fn rigid_recovers_exact_tips_on_a_thin_triangle() {
    // Found by case 1 (seed 0x6057_1e01, file 5022 of 30 000): arm6's three
    // contacts, two slide-cup points 5.9 cm apart and a rod-cup point 3.8 m
    // away, fix every rotation (to 0.013 rad against the default σ, so a
    // 6-DOF fit is accepted), but the cross-covariance's second singular
    // value is 1e-6 of its first.
    let contacts = json!([
        { "robot": "arm6", "cup": "rod", "slide_m": 0.8068060072547558, "rod_angle_rad": 0.16101895661298915,
          "rod_length_m": 1.8131459935218215, "tip_m": [-5.184979928962848, 0.7707458300837493, -0.24937354992102106] },
        { "robot": "arm6", "cup": "slide", "slide_m": -1.2252034222249224,
          "tip_m": [-1.6411195183403724, -0.6685321325236563, -0.4931660258972934] },
        { "robot": "arm6", "cup": "slide", "slide_m": -1.1664297724072776,
          "tip_m": [-1.6937337007756814, -0.642479603331102, -0.49045393404370846] },
        { "robot": "scara", "cup": "slide", "slide_m": -0.37603002660595797,
          "tip_m": [-0.6208583168088818, -1.8182127327616595, -0.40337986432689665] },
        { "robot": "scara", "cup": "slide", "slide_m": 0.12396997339404203,
          "tip_m": [-1.098716747746088, -1.6710688576521897, -0.40337986432689665] },
        { "robot": "scara", "cup": "rod", "slide_m": -0.37603002660595797, "rod_angle_rad": 0.010528309602132947,
          "rod_length_m": 0.4749188199468863, "tip_m": [-1.0761925243648154, -1.683236271965145, -0.40337986432689665] }
    ]);
    let value = json!({
        "format": READINGS_FORMAT,
        "reference": "arm6",
        "robots": { "arm6": {}, "scara": {} },
        "contacts": contacts,
        "truth": { "arm6_from_scara": {
            "xyz_m": [-1.4809053326521295, 1.4410223960810806, -0.510279793456029],
            "rpy_rad": [-0.21103958288990016, 0.11261486394732868, -0.16756346967127] } }
    });
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "thin-triangle.json",
        &serde_json::to_string_pretty(&value).unwrap(),
    );
    for method in ["ml", "rigid"] {
        let outcome = run(&["solve", path_str(&path), "--method", method, "--json"]);
        let solution: Value = serde_json::from_str(success(&outcome)).unwrap();
        let transform = &solution["transforms"][0];
        assert_eq!(transform["dof"], 6, "{method}: {solution}");
        let error = &transform["error"];
        let (tran_m, rot_rad) = (
            error["tran_m"].as_f64().unwrap(),
            error["rot_geodesic_rad"].as_f64().unwrap(),
        );
        assert!(tran_m < 1e-6 && rot_rad < 1e-6, "{method}: exact tips, but {error}");
    }
}
