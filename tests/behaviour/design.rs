//! `basecal design`: the shipped stands pass; each kind of flaw fails its
//! own check with the numbers, and the command exits non-zero.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::*;

fn design(scene: &str, sets: &[&str]) -> (bool, String, String) {
    let mut args = vec!["design", scene];
    for set in sets {
        args.extend(["--set", set]);
    }
    let output = basecal(&args);
    (
        output.status.success(),
        String::from_utf8(output.stdout).unwrap(),
        String::from_utf8(output.stderr).unwrap(),
    )
}

#[test]
fn shipped_scenes_pass() {
    for scene in [
        "scenes/paper-exp1.toml",
        "scenes/paper-exp2.toml",
        "scenes/ur5e-scara-6m.toml",
    ] {
        let (ok, text, stderr) = design(scene, &[]);
        assert!(ok, "{scene}: {text}{stderr}");
        assert!(text.contains("DESIGN OK"), "{text}");
        assert!(!text.contains("FAIL"), "{text}");
    }
}

#[test]
fn each_flaw_fails_its_check() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["contacts[1].rod_length_m=0.9"],
            "FAIL  contacts[1] ur5e rod cup: stand ranges: rod length 0.9 m outside [0.2, 0.8]",
        ),
        (
            &["contacts[3].slide_m=4.2"],
            "FAIL  contacts[3] scara rod cup: reach: IK: inverse kinematics",
        ),
        (
            &["design.min_singular_value_m=0.2"],
            "FAIL  contacts[0] ur5e slide cup: singularity: smallest singular value of the tip position Jacobian 0.1775",
        ),
        (
            &["design.min_joint_margin=0.06"],
            "FAIL  contacts[3] scara rod cup: reach: IK reaches the seat and the approach point; smallest joint margin 0.0562",
        ),
        (
            &["robots.scara.world_from_base.xyz_m=[0.3, -0.1, 0.0]"],
            "FAIL  contacts[0] ur5e slide cup: collisions: at the approach pose robot 'scara' link 'base_link' overlaps",
        ),
        (
            &["design.target_e_tran_m=0.001"],
            "FAIL  accuracy e_tran of scara in ur5e's frame: predicted RMS 2.1578 mm",
        ),
    ];
    for (sets, expected) in cases {
        let (ok, text, stderr) = design("scenes/ur5e-scara-6m.toml", sets);
        assert!(!ok, "{sets:?} should fail: {text}");
        assert!(text.contains(expected), "{sets:?}: {text}");
        assert!(text.contains("DESIGN FAILS"), "{text}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(
            stderr.contains("scenes/ur5e-scara-6m.toml: ") && stderr.contains("design checks failed"),
            "{stderr}"
        );
    }
    let (ok, text, _) = design(
        "scenes/ur5e-scara-6m.toml",
        &["design.target_e_tran_m=0.005", "design.target_e_rot_rad=0.001"],
    );
    assert!(ok, "{text}");
    assert!(
        text.contains("PASS  accuracy e_tran of scara in ur5e's frame: predicted RMS 2.1578 mm"),
        "{text}"
    );
}
