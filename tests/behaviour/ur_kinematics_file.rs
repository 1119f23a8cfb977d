//! The UR kinematics file (ur_description's `default_kinematics.yaml`
//! layout) in and out. Invariants: ur_description's stock UR5e file, built
//! as ur_macro.xacro builds it, is basecal's nominal UR5e URDF to 1e-9; a
//! file read onto the URDF (`fk --ur-kinematics`) gives what ur_macro.xacro
//! builds from it; a robot whose nominal model is such a file, calibrated
//! and written back out, gives the same file; bad files and robots that are
//! not UR arms are refused with one line naming the file and the key.

use std::path::Path;

use basecal::fixtures::synthetic::{SCARA_CALIBRATION_ARM, UR5E_CALIBRATION_ARM, calibration_readings};
use basecal::readings::ReadingsFile;
use basecal::robot::KinematicCorrection;
use basecal::robot::urdf::load_chain;

use crate::common::{basecal, parse_ur_yaml, repo, rng, robot_urdf, uniform, ur_macro_tool0};

fn stock_file() -> std::path::PathBuf {
    repo().join("assets/robots/ur5e/ur_description_default_kinematics.yaml")
}

fn random_q(draw: &mut rand_chacha::ChaCha8Rng) -> Vec<f64> {
    (0..6).map(|_| uniform(draw, -3.1, 3.1)).collect()
}

/// `basecal fk … --format json`'s pose matrix.
fn fk_matrix(args: &[&str]) -> [[f64; 4]; 4] {
    let output = basecal(args);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let value: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    serde_json::from_value(value["pose"]["matrix"].clone()).unwrap()
}

fn matrix_of(pose: &basecal::pose::Pose) -> [[f64; 4]; 4] {
    let m = pose.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

fn largest_difference(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> f64 {
    (0..3)
        .flat_map(|r| (0..4).map(move |c| (r, c)))
        .map(|(r, c)| (a[r][c] - b[r][c]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_stock_ur5e_file_built_as_ur_macro_builds_it_is_the_nominal_urdf() {
    let (entries, hash) = parse_ur_yaml(&std::fs::read_to_string(stock_file()).unwrap());
    assert_eq!(hash, "calib_12788084448423163542");
    let urdf = load_chain(&robot_urdf("ur5e"), "tool0").unwrap().chain;
    let mut draw = rng(20);
    for _ in 0..50 {
        let q = random_q(&mut draw);
        let a = ur_macro_tool0(&entries, &q);
        let b = urdf.forward(&q).unwrap();
        let distance = (a.translation.vector - b.translation.vector).norm();
        assert!(distance < 1e-9, "{distance:e} m at {q:?}");
        assert!(a.rotation.angle_to(&b.rotation) < 1e-9, "{q:?}");
    }
}

/// A stock file with every entry moved: what `fk --ur-kinematics` reads is
/// what ur_macro.xacro builds, not the stock arm.
#[test]
fn fk_with_a_kinematics_file_is_what_ur_macro_builds_from_it() {
    let text = std::fs::read_to_string(stock_file()).unwrap();
    let mut draw = rng(21);
    let mut moved = String::new();
    for line in text.lines() {
        match line.trim().split_once(':') {
            Some((key, value)) if line.starts_with("    ") => {
                let value: f64 = value.trim().parse().unwrap();
                let step = if ["x", "y", "z"].contains(&key) { 2e-3 } else { 4e-3 };
                moved.push_str(&format!("    {key}: {}\n", value + uniform(&mut draw, -step, step)));
            }
            _ => moved.push_str(&format!("{line}\n")),
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("robot_calibration.yaml");
    std::fs::write(&file, &moved).unwrap();
    let (entries, _) = parse_ur_yaml(&moved);
    let urdf = robot_urdf("ur5e").display().to_string();
    let file = file.display().to_string();
    for _ in 0..5 {
        let q: Vec<String> = random_q(&mut draw).iter().map(|v| format!("{v}")).collect();
        let mut args = vec![
            "fk",
            &urdf,
            "--tip",
            "tool0",
            "--ur-kinematics",
            &file,
            "--format",
            "json",
        ];
        args.extend(q.iter().map(String::as_str));
        let basecal_tool0 = fk_matrix(&args);
        let values: Vec<f64> = q.iter().map(|v| v.parse().unwrap()).collect();
        let ur_macro = matrix_of(&ur_macro_tool0(&entries, &values));
        let difference = largest_difference(&basecal_tool0, &ur_macro);
        assert!(difference < 1e-9, "{difference:e}");
        // And the stock arm is more than 1 mm away: the file is read.
        let stock = matrix_of(&ur_macro_tool0(&parse_ur_yaml(&text).0, &values));
        assert!(largest_difference(&basecal_tool0, &stock) > 1e-3);
    }
}

/// Noise-free readings of the UR5e and the SCARA as built with `errors`
/// (24 contacts each, seed 23).
fn noise_free_readings(errors: &[KinematicCorrection; 2]) -> ReadingsFile {
    let arms = [&UR5E_CALIBRATION_ARM, &SCARA_CALIBRATION_ARM];
    let no_noise = None::<(&basecal::readings::Sigma, &mut rand_chacha::ChaCha8Rng)>;
    calibration_readings(&repo().join("assets/robots"), arms, errors, 24, 23, no_noise).unwrap()
}

fn calibrated_yaml(readings: &Path) -> String {
    let path = readings.display().to_string();
    let output = basecal(&[
        "solve",
        &path,
        "--calibrate",
        "offsets,lengths",
        "--format",
        "ur-calibration",
    ]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8(output.stdout).unwrap()
}

fn write_readings(path: &Path, file: &ReadingsFile) {
    std::fs::write(path, serde_json::to_string_pretty(file).unwrap()).unwrap();
}

/// A UR5e calibrated into a kinematics file, then solved again with that
/// file as its nominal model, writes the same file back (every entry within
/// 1e-9), and its identified corrections are 0.
#[test]
fn a_robot_calibrated_from_its_kinematics_file_writes_the_same_file_back() {
    let mut errors = [KinematicCorrection::zeros(6), KinematicCorrection::zeros(4)];
    let mut draw = rng(22);
    for joint in 0..6 {
        errors[0].zero[joint] = uniform(&mut draw, -5e-4, 5e-4);
        for axis in 0..3 {
            errors[0].origin_m[joint][axis] = uniform(&mut draw, -5e-4, 5e-4);
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let mut file = noise_free_readings(&errors);
    let first = dir.path().join("first.json");
    write_readings(&first, &file);
    let yaml = calibrated_yaml(&first);
    let calibration = dir.path().join("ur5e_calibration.yaml");
    std::fs::write(&calibration, &yaml).unwrap();

    let name = UR5E_CALIBRATION_ARM.name;
    file.robots.get_mut(name).unwrap().ur_kinematics = Some(calibration.display().to_string());
    let second = dir.path().join("second.json");
    write_readings(&second, &file);
    let again = calibrated_yaml(&second);
    let (a, _) = parse_ur_yaml(&yaml);
    let (b, _) = parse_ur_yaml(&again);
    for (entry, keys) in &a {
        for (key, value) in keys {
            let other = b[entry][key];
            assert!((value - other).abs() < 1e-9, "{entry}.{key}: {value} then {other}");
        }
    }
    assert!(
        again.contains(&format!("from its kinematics file {}", calibration.display())),
        "{again}"
    );
    let json = basecal(&[
        "solve",
        &second.display().to_string(),
        "--calibrate",
        "offsets,lengths",
        "--json",
    ]);
    let value: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let ur = value["kinematics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|k| k["robot"] == name)
        .unwrap();
    for parameter in ur["parameters"].as_array().unwrap() {
        let correction = parameter["value"].as_f64().unwrap();
        assert!(correction.abs() < 1e-9, "{parameter}");
    }
}

/// The one stderr line of a refused command.
fn refusal(args: &[&str]) -> String {
    let output = basecal(args);
    assert!(!output.status.success(), "{}", String::from_utf8_lossy(&output.stdout));
    let stderr = String::from_utf8_lossy(&output.stderr).to_string();
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    stderr
}

#[test]
fn bad_kinematics_files_and_non_ur_robots_are_refused_naming_the_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let stock = std::fs::read_to_string(stock_file()).unwrap();
    let ur5e = robot_urdf("ur5e").display().to_string();
    let cases = [
        (
            stock.replace("x: -0.425", "x: -0.425m"),
            "kinematics.forearm.x: '-0.425m' is not a number",
        ),
        (
            stock.replace("    roll: 1.570796327\n", "    roll: .inf\n"),
            "kinematics.upper_arm.roll: inf is outside",
        ),
        (
            stock.replace("  wrist_2:", "  wrist_two:"),
            "kinematics.wrist_two: unknown entry",
        ),
        (
            stock.replace("    pitch: 0\n", ""),
            "kinematics.shoulder.pitch: missing",
        ),
        ("kinematics:\n  shoulder: [1, 2\n".to_string(), "not readable YAML"),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{i}.yaml"));
        std::fs::write(&path, text).unwrap();
        let file = path.display().to_string();
        let line = refusal(&[
            "fk",
            &ur5e,
            "--tip",
            "tool0",
            "--ur-kinematics",
            &file,
            "0",
            "0",
            "0",
            "0",
            "0",
            "0",
        ]);
        assert!(line.contains(&format!("bad{i}.yaml")) && line.contains(want), "{line}");
    }
    let scara = robot_urdf("paper-scara").display().to_string();
    let file = stock_file().display().to_string();
    let line = refusal(&[
        "fk",
        &scara,
        "--tip",
        "needle_tip",
        "--ur-kinematics",
        &file,
        "0",
        "0",
        "0",
        "0",
    ]);
    assert!(
        line.contains("ur_description_default_kinematics.yaml") && line.contains("is not a Universal Robots arm"),
        "{line}"
    );
    let folder = dir.path().display().to_string();
    let line = refusal(&[
        "fk",
        &ur5e,
        "--tip",
        "tool0",
        "--ur-kinematics",
        &folder,
        "0",
        "0",
        "0",
        "0",
        "0",
        "0",
    ]);
    assert!(line.contains("not a regular file"), "{line}");
}

#[test]
fn a_readings_file_naming_a_kinematics_file_for_a_non_ur_robot_is_refused() {
    let errors = [KinematicCorrection::zeros(6), KinematicCorrection::zeros(4)];
    let mut file = noise_free_readings(&errors);
    let dir = tempfile::tempdir().unwrap();
    let scara = file.robots.get_mut(SCARA_CALIBRATION_ARM.name).unwrap();
    scara.ur_kinematics = Some(stock_file().display().to_string());
    let path = dir.path().join("r.json");
    write_readings(&path, &file);
    let line = refusal(&["solve", &path.display().to_string()]);
    assert!(
        line.contains(&format!("robots.{}.ur_kinematics", SCARA_CALIBRATION_ARM.name))
            && line.contains("is not a Universal Robots arm"),
        "{line}"
    );
}
