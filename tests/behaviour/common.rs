//! Helpers shared by the integration tests: paths, seeded random numbers,
//! and synthetic readings built from known poses.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use basecal::pose::{Pose, pose_from_xyz_rpy};
use basecal::readings::build::{ReadingsBuilder, reference_from_robot};
use basecal::readings::{Contact, Measurement, Readings, ReadingsFile, RobotEntry};
use basecal::stand::{CupReading, StandGeometry};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A shipped robot's URDF.
pub fn robot_urdf(name: &str) -> PathBuf {
    repo().join("assets/robots").join(name).join("robot.urdf")
}

/// A shipped readings file.
pub fn shipped_readings(name: &str) -> PathBuf {
    repo().join("scenes/readings").join(name)
}

/// The seeded generator every test uses.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A uniform value in [lo, hi).
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// A synthetic set-up: true poses of the stand and of each robot base in a world frame.
pub struct Setup {
    pub world_from_stand: Pose,
    pub world_from_base: BTreeMap<String, Pose>,
    pub stand: StandGeometry,
    pub contacts: Vec<(String, CupReading)>,
}

impl Setup {
    /// The true `reference_from_robot`.
    pub fn truth(&self, reference: &str, robot: &str) -> Pose {
        reference_from_robot(&self.world_from_base[reference], &self.world_from_base[robot])
    }

    /// The exact tip of a contact in its robot's base frame.
    pub fn tip(&self, robot: &str, reading: &CupReading) -> nalgebra::Vector3<f64> {
        let base_from_stand = self.world_from_base[robot].inverse() * self.world_from_stand;
        self.stand.seat_point_in(&base_from_stand, reading, None)
    }

    /// A readings file with exact `tip_m` measurements and the truths.
    pub fn readings_file(&self, reference: &str) -> ReadingsFile {
        let contacts = self
            .contacts
            .iter()
            .map(|(robot, reading)| (tip_contact(robot, reading, self.tip(robot, reading).into()), None));
        let mut builder = ReadingsBuilder::new(reference).stand(self.stand).contacts(contacts);
        for name in self.world_from_base.keys() {
            builder = builder.robot(name, RobotEntry::default());
            if name != reference {
                builder = builder.truth_pose(name, &self.truth(reference, name));
            }
        }
        builder.build()
    }
}

/// A contact that measured the tip (base frame, m).
pub fn tip_contact(robot: &str, reading: &CupReading, tip_m: [f64; 3]) -> Contact {
    Contact {
        robot: robot.to_string(),
        reading: *reading,
        measurement: Measurement::Tip(tip_m),
    }
}

/// Validates an in-memory readings file (URDF paths resolve against the repository root).
pub fn validate(file: &ReadingsFile) -> Readings {
    Readings::from_file(file, Path::new("<test>"), &repo()).expect("valid readings")
}

/// A random pose: translation within ±`reach_m`, yaw anywhere, roll and pitch within ±`tilt_rad`.
pub fn random_pose(rng: &mut ChaCha8Rng, reach_m: f64, tilt_rad: f64) -> Pose {
    let t = [
        uniform(rng, -reach_m, reach_m),
        uniform(rng, -reach_m, reach_m),
        uniform(rng, -0.5, 0.5),
    ];
    let rpy = if tilt_rad > 0.0 {
        [
            uniform(rng, -tilt_rad, tilt_rad),
            uniform(rng, -tilt_rad, tilt_rad),
            uniform(rng, -3.1, 3.1),
        ]
    } else {
        [0.0, 0.0, uniform(rng, -3.1, 3.1)]
    };
    pose_from_xyz_rpy(t, rpy)
}

/// A random built stand (offsets of a few centimetres).
pub fn random_stand(rng: &mut ChaCha8Rng) -> StandGeometry {
    let mut v = || uniform(rng, -0.05, 0.05);
    StandGeometry {
        slide_cup_m: [v(), v(), v()],
        rod_pivot_m: [v(), v(), v()],
        rod_cup_rise_m: v(),
    }
}

/// Runs the `basecal` binary from the repository root.
pub fn basecal(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap()
}

/// Runs `basecal` with `args`, asserts that it succeeded, and returns its
/// stdout as JSON (for `--format json`).
pub fn basecal_json(args: &[&str]) -> serde_json::Value {
    let output = basecal(args);
    assert!(
        output.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_slice(&output.stdout).unwrap()
}

/// Runs `basecal` with `args` then `extra`, asserts that it succeeded, and returns its stdout.
pub fn basecal_stdout(args: &[&str], extra: &[&str]) -> String {
    let all: Vec<&str> = args.iter().chain(extra).copied().collect();
    let output = basecal(&all);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout).unwrap()
}

/// Splits shell text into commands of words as a POSIX shell would, for text
/// made of plain words, single-quoted strings and backslash escapes; anything
/// else unquoted that a shell interprets is an error (an injection).
pub fn posix_commands(text: &str) -> Result<Vec<Vec<String>>, String> {
    let mut commands = Vec::new();
    let mut words: Vec<String> = Vec::new();
    let mut word: Option<String> = None;
    let mut chars = text.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                let w = word.get_or_insert_with(String::new);
                loop {
                    match chars.next() {
                        Some('\'') => break,
                        Some(inner) => w.push(inner),
                        None => return Err("unterminated single quote".into()),
                    }
                }
            }
            '\\' => match chars.next() {
                Some('\n') => {}
                Some(escaped) => word.get_or_insert_with(String::new).push(escaped),
                None => return Err("trailing backslash".into()),
            },
            ' ' | '\t' | '\n' => {
                words.extend(word.take());
                if c == '\n' && !words.is_empty() {
                    commands.push(std::mem::take(&mut words));
                }
            }
            c if c.is_ascii_alphanumeric() || "_-./:,+=@%".contains(c) => {
                word.get_or_insert_with(String::new).push(c);
            }
            c => return Err(format!("unquoted {c:?}, which a shell would interpret")),
        }
    }
    words.extend(word.take());
    if !words.is_empty() {
        commands.push(words);
    }
    Ok(commands)
}

/// A `default_kinematics.yaml` as a test reads it: entry → key → value, and the hash.
pub fn parse_ur_yaml(text: &str) -> (BTreeMap<String, BTreeMap<String, f64>>, String) {
    let mut entries: BTreeMap<String, BTreeMap<String, f64>> = BTreeMap::new();
    let mut hash = String::new();
    let mut current = None;
    for line in text
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
    {
        let indent = line.len() - line.trim_start().len();
        let (key, value) = line.trim().split_once(':').unwrap();
        let value = value.trim();
        match indent {
            0 => assert_eq!(key, "kinematics"),
            2 if key == "hash" => hash = value.to_string(),
            2 => {
                assert!(value.is_empty(), "{line}");
                current = Some(key.to_string());
                entries.insert(key.to_string(), Default::default());
            }
            4 => {
                let entry = entries.get_mut(current.as_ref().unwrap()).unwrap();
                entry.insert(key.to_string(), value.parse().unwrap());
            }
            _ => panic!("unexpected indent: {line}"),
        }
    }
    (entries, hash)
}

/// `base_link_inertia_from_tool0` of the arm ur_description's ur_macro.xacro
/// builds from a kinematics file's entries at joints `q`: each entry the
/// `<origin>` of its joint (about +z), then `wrist_3_link` → `flange` (rpy
/// 0 −π/2 −π/2) → `tool0` (rpy π/2 0 π/2), as in ur_macro.xacro 2.4.5.
pub fn ur_macro_tool0(entries: &BTreeMap<String, BTreeMap<String, f64>>, q: &[f64]) -> Pose {
    use std::f64::consts::FRAC_PI_2;
    let names = ["shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3"];
    let mut pose = Pose::identity();
    for (name, angle) in names.iter().zip(q) {
        let e = &entries[*name];
        pose *= pose_from_xyz_rpy([e["x"], e["y"], e["z"]], [e["roll"], e["pitch"], e["yaw"]]);
        pose *= pose_from_xyz_rpy([0.0; 3], [0.0, 0.0, *angle]);
    }
    pose * pose_from_xyz_rpy([0.0; 3], [0.0, -FRAC_PI_2, -FRAC_PI_2])
        * pose_from_xyz_rpy([0.0; 3], [FRAC_PI_2, 0.0, FRAC_PI_2])
}

/// A path as `&str` for a command line (the tests' paths are UTF-8).
pub fn path_str(path: &std::path::Path) -> &str {
    path.to_str().unwrap()
}

/// Runs basecal, asserts it is refused (exit 1) with one `error: ` line,
/// and returns that line.
pub fn refused_one_line(args: &[&str]) -> String {
    let output = basecal(args);
    assert_eq!(output.status.code(), Some(1), "{args:?} should be refused");
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("error: "), "{stderr}");
    stderr.trim_end().to_string()
}

/// The largest joint (rad or m) and tip (m) difference between two episodes' readings.
pub fn largest_difference(a: &basecal::twin::Episode, b: &basecal::twin::Episode) -> (f64, f64) {
    a.contacts
        .iter()
        .zip(&b.contacts)
        .fold((0.0, 0.0), |(joint, tip), (x, y)| {
            let dq = basecal::twin::largest_joint_difference(&x.joints_true, &y.joints_true);
            (joint.max(dq), tip.max((x.tip_world_m - y.tip_world_m).norm()))
        })
}

/// One contact of the kincal scene alone, with `texts` set (`--set` keys).
pub fn kincal_contact(contact: usize, texts: &[&str]) -> basecal::Result<basecal::twin::Episode> {
    use basecal::study::overrides::{Override, load_scene_with};
    let overrides: Vec<Override> = texts.iter().map(|t| Override::parse(t).unwrap()).collect();
    let mut scene = load_scene_with(
        Path::new("scenes/ur5e-scara-6m-kincal.toml"),
        &overrides,
        basecal::scene::PlanRanges::Check,
    )
    .unwrap();
    scene.contacts = vec![scene.contacts[contact]];
    basecal::twin::run_episode(&scene, scene.seed, &mut basecal::twin::NoObserver)
}
