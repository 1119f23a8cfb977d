//! The shipped readings files of the paper's experiments are exactly what
//! `cargo run --example paper_readings -- --force` writes (re-mint them with
//! that command after changing src/fixtures/paper.rs or the paper robots).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;
use basecal::fixtures::paper::{VARIANTS, experiment, file_name, readings_file, stand_placement};
use basecal::readings::parse_readings;

fn assert_close(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "{at}: {x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                assert_close(x, y, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}");
            for (key, value) in x {
                assert_close(value, &y[key], &format!("{at}.{key}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}

#[test]
fn shipped_files_match_the_generator() {
    for number in [1, 2] {
        let e = experiment(number);
        let placement = stand_placement(&e, &robot_urdf("paper-6r"), &robot_urdf("paper-scara")).unwrap();
        for variant in VARIANTS {
            let expected = readings_file(
                &e,
                variant,
                &placement,
                "../../assets/robots/paper-6r/robot.urdf",
                "../../assets/robots/paper-scara/robot.urdf",
            );
            let path = shipped_readings(&file_name(number, variant));
            let text = std::fs::read_to_string(&path).unwrap();
            let shipped = parse_readings(&text, &path).unwrap();
            // Equal up to the last bits, which differ between build profiles.
            let shipped = serde_json::to_value(&shipped).unwrap();
            let expected = serde_json::to_value(&expected).unwrap();
            assert_close(&shipped, &expected, &format!("{} is stale", path.display()));
        }
    }
}

#[test]
fn experiment_1_stand_readings_match_the_paper() {
    // Our derivation reproduces the paper's θ (sign flipped) and L for
    // experiment 1, with its R1/R2 labels swapped.
    let e = experiment(1);
    let placement = stand_placement(&e, &robot_urdf("paper-6r"), &robot_urdf("paper-scara")).unwrap();
    let [(s1, a1, l1), (s2, a2, l2)] = placement.scara_rod;
    assert_eq!(s1, -3.8822 + 1.2614);
    assert_eq!(s2, s1);
    assert!((a1 + 0.7897).abs() < 1e-4 && (l1 - 4.4084).abs() < 1e-4, "R1 {a1} {l1}");
    assert!((a2 + 0.6826).abs() < 1e-4 && (l2 - 4.0000).abs() < 1e-4, "R2 {a2} {l2}");
    assert!((placement.p1_rod_length_m - 2.0 * 1.45 * 0.6283f64.sin()).abs() < 1e-12);
}
