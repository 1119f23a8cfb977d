//! Readings typed off a pendant: a readings file may state `"units":
//! {"angle": "deg", "length": "mm"}` for its contacts' joint, stand and tip
//! values; inside everything is SI, so the same readings in degrees and
//! millimetres solve to the same answer. Bad units are one clear error, and
//! the degree and millimetre hints point to the key.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use basecal::readings::{AngleUnit, LengthUnit, Readings, ReadingsFile, UnitsEntry, parse_readings};
use basecal::robot::JointKind;
use basecal::solve::{Method, SolveOptions, solve};

const FILE: &str = "scenes/readings/paper-exp1.json";

fn si_file() -> ReadingsFile {
    parse_readings(&std::fs::read_to_string(FILE).unwrap(), Path::new(FILE)).unwrap()
}

fn validated(file: &ReadingsFile) -> basecal::Result<Readings> {
    Readings::from_file(file, Path::new(FILE), Path::new("scenes/readings"))
}

/// The file's contacts in degrees and millimetres, `units` stated.
fn in_pendant_units(file: &ReadingsFile) -> ReadingsFile {
    let readings = validated(file).unwrap();
    let mut pendant = file.clone();
    for contact in &mut pendant.contacts {
        contact.slide_m *= 1e3;
        contact.rod_angle_rad = contact.rod_angle_rad.map(f64::to_degrees);
        contact.rod_length_m = contact.rod_length_m.map(|v| v * 1e3);
        contact.tip_m = contact.tip_m.map(|tip| tip.map(|v| v * 1e3));
        let chain = &readings.robots[&contact.robot].as_ref().unwrap().chain;
        if let Some(joints) = contact.joints.as_mut() {
            for (value, joint) in joints.iter_mut().zip(&chain.joints) {
                *value = match joint.kind {
                    JointKind::Revolute => value.to_degrees(),
                    JointKind::Prismatic => *value * 1e3,
                };
            }
        }
    }
    pendant.units = Some(UnitsEntry {
        angle: AngleUnit::Deg,
        length: LengthUnit::Mm,
    });
    pendant
}

#[test]
fn readings_in_degrees_and_millimetres_solve_as_in_si() {
    let si = si_file();
    let pendant = in_pendant_units(&si);
    // The SCARA has a prismatic joint: both units are exercised.
    let text = serde_json::to_string(&pendant).unwrap();
    assert!(text.contains(r#""units":{"angle":"deg","length":"mm"}"#), "{text}");
    for method in [Method::Rigid, Method::Ml, Method::Paper] {
        let a = solve(&validated(&si).unwrap(), method, &SolveOptions::default()).unwrap();
        let b = solve(&validated(&pendant).unwrap(), method, &SolveOptions::default()).unwrap();
        let (pa, pb) = (
            a.transforms[0].reference_from_robot,
            b.transforms[0].reference_from_robot,
        );
        let tran = (pa.translation.vector - pb.translation.vector).norm();
        let rot = pa.rotation.angle_to(&pb.rotation);
        assert!(tran < 1e-9 && rot < 1e-9, "{method:?}: {tran} m, {rot} rad");
    }
}

#[test]
fn bad_units_and_unit_hints_are_clear_errors() {
    let dir = tempfile_dir();
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        path
    };
    let si = std::fs::read_to_string(FILE).unwrap();
    let absolute = si.replace(
        "../../assets",
        &format!("{}/assets", std::env::current_dir().unwrap().display()),
    );
    // An unknown unit names the key and the choices.
    let bad = write(
        "bad.json",
        &absolute.replacen("{", r#"{"units": {"angle": "grad"},"#, 1),
    );
    let error = Readings::load(&bad).unwrap_err().to_string();
    assert!(
        error.contains("units.angle") && error.contains("grad") && error.contains("deg"),
        "{error}"
    );
    // A joint typed in degrees in an SI file: the hint names the key.
    let file = si_file();
    let mut degrees = file.clone();
    if let Some(joints) = degrees.contacts[0].joints.as_mut() {
        joints[1] = joints[1].to_degrees();
    }
    let error = validated(&degrees).unwrap_err().to_string();
    assert!(
        error.contains("contacts[0].joints[1]") && error.contains(r#"or state "units": {"angle": "deg"}"#),
        "{error}"
    );
    // The same value with the units stated as degrees but beyond the limits:
    // the message says it was converted, and gives no hint.
    let mut stated = in_pendant_units(&file);
    if let Some(joints) = stated.contacts[0].joints.as_mut() {
        joints[1] = 400.0;
    }
    let error = validated(&stated).unwrap_err().to_string();
    assert!(
        error.contains("converted from the file's degrees") && !error.contains("is it in degrees"),
        "{error}"
    );
}

fn tempfile_dir() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("basecal-pendant-units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
