//! URDF features basecal does not support, and broken URDFs, are errors that
//! name the file and the problem.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use basecal::robot::urdf::load_chain;
use std::path::Path;

fn write(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(
        &path,
        format!("<?xml version=\"1.0\"?>\n<robot name=\"r\">{body}</robot>"),
    )
    .unwrap();
    path
}

const LINKS: &str = r#"<link name="base"/><link name="a"/><link name="tip"/>"#;

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/>
           <limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>"#
    )
}

fn error_of(dir: &Path, name: &str, body: &str, tip: &str) -> String {
    let path = write(dir, name, body);
    let message = load_chain(&path, tip).unwrap_err().to_string();
    assert!(message.contains(name), "message names the file: {message}");
    message
}

#[test]
fn unsupported_and_broken_urdfs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ok = format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "base", "a", ""),
        joint("j2", "prismatic", "a", "tip", "")
    );
    let chain = load_chain(&write(d, "ok.urdf", &ok), "tip").unwrap().chain;
    assert_eq!(chain.dof(), 2);

    let floating = format!(
        "{LINKS}{}{}",
        joint("j1", "floating", "base", "a", ""),
        joint("j2", "revolute", "a", "tip", "")
    );
    let m = error_of(d, "floating.urdf", &floating, "tip");
    assert!(m.contains("joint 'j1' is of type Floating"), "{m}");

    let planar = format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "base", "a", ""),
        joint("j2", "planar", "a", "tip", "")
    );
    assert!(error_of(d, "planar.urdf", &planar, "tip").contains("joint 'j2' is of type Planar"));

    let mimic = format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "base", "a", ""),
        joint("j2", "revolute", "a", "tip", r#"<mimic joint="j1" multiplier="1"/>"#)
    );
    assert!(error_of(d, "mimic.urdf", &mimic, "tip").contains("joint 'j2' is a mimic joint"));

    let m = error_of(d, "missing-tip.urdf", &ok, "needle_tip");
    assert!(m.contains("tip link 'needle_tip' is not a link of robot 'r'"), "{m}");

    let two_roots = format!(
        "{LINKS}<link name=\"other\"/>{}{}",
        joint("j1", "revolute", "base", "a", ""),
        joint("j2", "revolute", "a", "tip", "")
    );
    assert!(error_of(d, "two-roots.urdf", &two_roots, "tip").contains("expected exactly one root link, found 2"));

    let zero_axis = format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "base", "a", ""),
        joint("j2", "revolute", "a", "tip", "").replace("0 0 1", "0 0 0")
    );
    assert!(error_of(d, "zero-axis.urdf", &zero_axis, "tip").contains("joint 'j2' has a zero axis"));

    let m = error_of(d, "garbage.urdf", "<link name=", "tip");
    assert!(m.contains("not a readable URDF"), "{m}");

    let missing = d.join("nowhere.urdf");
    let m = load_chain(&missing, "tip").unwrap_err().to_string();
    assert!(m.contains("nowhere.urdf") && m.contains("No such file"), "{m}");
}

#[test]
fn joints_off_the_chain_are_ignored() {
    let dir = tempfile::tempdir().unwrap();
    // A gripper branch with a floating joint does not matter for the needle chain.
    let body = format!(
        r#"{LINKS}<link name="side"/>{}{}{}"#,
        joint("j1", "revolute", "base", "a", ""),
        joint("j2", "revolute", "a", "tip", ""),
        joint("side_joint", "floating", "a", "side", "")
    );
    let chain = load_chain(&write(dir.path(), "branch.urdf", &body), "tip")
        .unwrap()
        .chain;
    assert_eq!(
        chain.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["j1", "j2"]
    );
}
