//! The shipped readings files of the paper's experiments are exactly what
//! `cargo run --example paper_readings -- --force` writes (re-mint them with
//! that command after changing src/paper.rs or the paper robots).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use basecal::paper::{VARIANTS, experiment, file_name, readings_file, stand_placement};
use basecal::readings::parse_readings;
use common::*;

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
            assert_eq!(shipped, expected, "{} is stale", path.display());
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
