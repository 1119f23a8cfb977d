//! URDF features basecal does not support, and broken or hostile URDFs, are
//! errors that name the file, the line, the link or joint, the element and
//! the problem; where urdfdom (the ROS parser) is lenient for good reason,
//! basecal is too.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use basecal::robot::urdf::{chain_from_urdf, load_chain};
use std::path::{Path, PathBuf};

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    write_raw(
        dir,
        name,
        &format!("<?xml version=\"1.0\"?>\n<robot name=\"r\">{body}</robot>"),
    )
}

fn write_raw(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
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
    message_of(&path, name, tip)
}

fn message_of(path: &Path, name: &str, tip: &str) -> String {
    let message = load_chain(path, tip).unwrap_err().to_string();
    assert!(message.contains(name), "message names the file: {message}");
    assert!(!message.contains('\n'), "message is one line: {message}");
    message
}

fn assert_contains(message: &str, parts: &[&str]) {
    for part in parts {
        assert!(message.contains(part), "expected {part:?} in: {message}");
    }
}

/// A robot with every kind of number basecal reads, one element per line
/// (line 1 is the XML declaration).
const FULL: &str = r#"<?xml version="1.0"?>
<robot name="r">
<material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
<link name="base"/>
<link name="a">
<inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
<visual><origin xyz="0 0 0.1"/><geometry><box size="0.1 0.1 0.2"/></geometry><material name="blue"><color rgba="0 0 1 1"/></material></visual>
<visual><geometry><sphere radius="0.05"/></geometry><material name="grey"/></visual>
<collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.2"/></geometry></collision>
<collision><geometry><capsule radius="0.05" length="0.1"/></geometry></collision>
</link>
<link name="tip"/>
<joint name="j1" type="revolute"><origin xyz="0 0 0.1" rpy="0 0 0"/><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
<joint name="j2" type="prismatic"><origin xyz="0 0 0.2"/><parent link="a"/><child link="tip"/><axis xyz="0 0 1"/>
<limit lower="0" upper="0.5" effort="10" velocity="1"/></joint>
</robot>
"#;

/// `FULL` with `from` (which must occur exactly once) replaced by `to`.
fn full_with(from: &str, to: &str) -> String {
    assert_eq!(FULL.matches(from).count(), 1, "{from:?} occurs once in FULL");
    FULL.replacen(from, to, 1)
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

/// Case 1: every number basecal uses is finite and in its range; the
/// message names the line, the link or joint, the field and the range.
#[test]
fn numbers_out_of_range_name_the_link_or_joint_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let model = load_chain(&write_raw(dir.path(), "full.urdf", FULL), "tip").unwrap();
    assert_eq!(model.chain.dof(), 2);
    assert_eq!(model.links["a"].visuals[1].rgba, Some([0.5, 0.5, 0.5, 1.0]));

    let j1_origin = r#"<origin xyz="0 0 0.1" rpy="0 0 0"/><parent link="base"/>"#;
    let j1_limit = r#"<limit lower="-1" upper="1" effort="10" velocity="1"/>"#;
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (
            j1_origin,
            r#"<origin xyz="1e308 0 0.1" rpy="0 0 0"/><parent link="base"/>"#,
            "origin-xyz",
            &["line 13: joint 'j1': origin xyz: 1e308 is outside [-100, 100] m"],
        ),
        (
            j1_origin,
            r#"<origin xyz="0 0 0.1" rpy="0 1000 0"/><parent link="base"/>"#,
            "origin-rpy",
            &["line 13: joint 'j1': origin rpy: 1000 is outside [-100, 100] rad"],
        ),
        (
            r#"<child link="a"/><axis xyz="0 0 1"/>"#,
            r#"<child link="a"/><axis xyz="0 nan 1"/>"#,
            "axis-nan",
            &["line 13: joint 'j1': axis xyz: NaN is not a finite number"],
        ),
        (
            j1_limit,
            r#"<limit lower="1" upper="-1" effort="10" velocity="1"/>"#,
            "limits-order",
            &["line 14: joint 'j1': limit: lower 1 > upper -1"],
        ),
        (
            j1_limit,
            r#"<limit lower="-1" upper="1" effort="10" velocity="-1"/>"#,
            "velocity",
            &["line 14: joint 'j1': limit velocity: -1 is outside [0, 1e9]"],
        ),
        (
            j1_limit,
            r#"<limit lower="-1" upper="1" effort="inf" velocity="1"/>"#,
            "effort",
            &["line 14: joint 'j1': limit effort: inf is not a finite number"],
        ),
        (
            j1_limit,
            r#"<limit lower="-1" upper="1e400" effort="10" velocity="1"/>"#,
            "limit-overflow",
            &["line 14: joint 'j1': limit upper: inf is not a finite number"],
        ),
        (
            r#"upper="0.5""#,
            r#"upper="500""#,
            "prismatic-limit",
            &["line 16: joint 'j2': limit upper: 500 is outside [-100, 100] m"],
        ),
        (
            r#"<inertial><origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
            r#"<inertial><origin xyz="0 0 -200" rpy="0 0 0"/>"#,
            "inertial-origin",
            &["line 6: link 'a': inertial origin xyz: -200 is outside [-100, 100] m"],
        ),
        (
            r#"<mass value="2"/>"#,
            r#"<mass value="-1"/>"#,
            "mass-negative",
            &["line 6: link 'a': inertial mass value: -1 is outside [0, 1e6] kg"],
        ),
        (
            r#"<mass value="2"/>"#,
            r#"<mass value="1e7"/>"#,
            "mass-huge",
            &["link 'a': inertial mass value: 1e7 is outside [0, 1e6] kg"],
        ),
        (
            r#"ixx="0.02""#,
            r#"ixx="-0.02""#,
            "inertia-negative",
            &["line 6: link 'a': inertial inertia ixx: -0.02 is outside [0, 1e10] kg·m²"],
        ),
        (
            r#"izz="0.01""#,
            r#"izz="NaN""#,
            "inertia-nan",
            &["link 'a': inertial inertia izz: NaN is not a finite number"],
        ),
        (
            r#"<box size="0.1 0.1 0.2"/>"#,
            r#"<box size="0.1 0 0.2"/>"#,
            "box",
            &["line 7: link 'a': visual 1 geometry box size: 0 is outside (0, 100] m"],
        ),
        (
            r#"<sphere radius="0.05"/>"#,
            r#"<sphere radius="1000"/>"#,
            "sphere",
            &["line 8: link 'a': visual 2 geometry sphere radius: 1000 is outside (0, 100] m"],
        ),
        (
            r#"length="0.2""#,
            r#"length="-0.2""#,
            "cylinder",
            &["line 9: link 'a': collision 1 geometry cylinder length: -0.2 is outside (0, 100] m"],
        ),
        (
            r#"<capsule radius="0.05""#,
            r#"<capsule radius="-inf""#,
            "capsule",
            &["line 10: link 'a': collision 2 geometry capsule radius: -inf is not a finite number"],
        ),
        (
            r#"<collision><origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
            r#"<collision><origin xyz="0 0 0.1" rpy="0 0 -nan"/>"#,
            "collision-origin",
            &["line 9: link 'a': collision 1 origin rpy: NaN is not a finite number"],
        ),
        (
            r#"<visual><origin xyz="0 0 0.1"/>"#,
            r#"<visual><origin xyz="0 0 1e100"/>"#,
            "visual-origin",
            &["line 7: link 'a': visual 1 origin xyz: 1e100 is outside [-100, 100] m"],
        ),
        (
            r#"rgba="0 0 1 1""#,
            r#"rgba="0 0 1.5 1""#,
            "rgba-visual",
            &["line 7: link 'a': visual 1 material color rgba: 1.5 is outside [0, 1]"],
        ),
        (
            r#"rgba="0.5 0.5 0.5 1""#,
            r#"rgba="0.5 0.5 -0.5 1""#,
            "rgba-material",
            &["line 3: material 'grey': color rgba: -0.5 is outside [0, 1]"],
        ),
    ];
    for (from, to, name, expected) in cases {
        let file = format!("{name}.urdf");
        let path = write_raw(dir.path(), &file, &full_with(from, to));
        assert_contains(&message_of(&path, &file, "tip"), expected);
    }
}

/// Case 2: a NaN or 1e308 joint origin made later code hang (nalgebra's
/// iterative routines never converge); it is refused when the URDF is read.
#[test]
fn nan_and_huge_joint_origins_are_refused_at_load() {
    let dir = tempfile::tempdir().unwrap();
    for (name, xyz, expected) in [
        ("nan-origin.urdf", "0 NaN 0.2", "NaN is not a finite number"),
        ("huge-origin.urdf", "0 0 1e308", "1e308 is outside [-100, 100] m"),
    ] {
        let path = write_raw(
            dir.path(),
            name,
            &full_with(r#"<origin xyz="0 0 0.2"/>"#, &format!(r#"<origin xyz="{xyz}"/>"#)),
        );
        // Refused at once, in a thread so that a hang fails the test instead of stalling it.
        let (send, receive) = std::sync::mpsc::channel();
        std::thread::spawn(move || send.send(load_chain(&path, "tip").map(|_| ()).map_err(|e| e.to_string())));
        let message = receive
            .recv_timeout(std::time::Duration::from_secs(30))
            .expect("load_chain returns")
            .unwrap_err();
        assert_contains(&message, &[name, "line 15: joint 'j2': origin xyz: ", expected]);
    }

    // The same for a robot parsed elsewhere and handed to `chain_from_urdf`.
    let robot =
        urdf_rs::read_from_string(&full_with(r#"<origin xyz="0 0 0.2"/>"#, r#"<origin xyz="0 nan 0"/>"#)).unwrap();
    let message = chain_from_urdf(&robot, "tip").unwrap_err();
    assert_contains(
        &message.message,
        &["joint 'j2': origin xyz: NaN is not a finite number"],
    );
}

/// Case 3: a `<texture/>` without `filename` (urdfdom and pinocchio accept
/// it, urdf-rs refuses the whole file) is dropped; lines in later messages
/// from urdf-rs still point into the file as written.
#[test]
fn texture_without_filename_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let text = full_with(
        r#"<material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>"#,
        "<material name=\"grey\">\n  <color rgba=\"0.5 0.5 0.5 1\"/>\n  <texture/>\n</material>",
    )
    .replace(
        r#"<color rgba="0 0 1 1"/></material>"#,
        r#"<color rgba="0 0 1 1"/><texture></texture></material>"#,
    );
    let model = load_chain(&write_raw(dir.path(), "texture.urdf", &text), "tip").unwrap();
    assert_eq!(model.chain.dof(), 2);
    assert_eq!(model.links["a"].visuals[0].rgba, Some([0.0, 0.0, 1.0, 1.0]));
    assert_eq!(model.links["a"].visuals[1].rgba, Some([0.5, 0.5, 0.5, 1.0]));

    // An entity urdf-rs's XML parser refuses, on line 7 of the file (after the
    // texture on line 5 was blanked out): its message still says line 7.
    let broken = text.replace(r#"<link name="base"/>"#, r#"<link name="base&nonsense;"/>"#);
    assert_eq!(broken.lines().position(|l| l.contains("&nonsense;")), Some(6));
    let m = message_of(&write_raw(dir.path(), "entity.urdf", &broken), "entity.urdf", "tip");
    assert_contains(&m, &["not a readable URDF", "Line: 7"]);
    // And basecal's own messages count lines in the file as written.
    let m = message_of(
        &write_raw(
            dir.path(),
            "late.urdf",
            &text.replace("velocity=\"1\"/></joint>\n<joint", "velocity=\"-1\"/></joint>\n<joint"),
        ),
        "late.urdf",
        "tip",
    );
    assert_contains(&m, &["line 17: joint 'j1': limit velocity: -1 is outside [0, 1e9]"]);
}

/// Case 4: urdfdom ignores `<mimic>` on a fixed joint, and so does basecal;
/// a mimic on a moving joint of the chain stays an error.
#[test]
fn mimic_on_a_fixed_joint_is_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let fixed = format!(
        "{LINKS}{}{}",
        joint("j1", "revolute", "base", "a", ""),
        joint(
            "j2",
            "fixed",
            "a",
            "tip",
            r#"<mimic joint="j1" multiplier="2" offset="0.1"/>"#
        )
    );
    let chain = load_chain(&write(dir.path(), "fixed-mimic.urdf", &fixed), "tip")
        .unwrap()
        .chain;
    assert_eq!(chain.dof(), 1);
    assert_eq!(chain.segments.len(), 2);

    let moving = fixed.replace(r#"name="j2" type="fixed""#, r#"name="j2" type="prismatic""#);
    let m = error_of(dir.path(), "moving-mimic.urdf", &moving, "tip");
    assert_contains(
        &m,
        &["line 4: joint 'j2' is a mimic joint, which basecal does not support"],
    );
}

/// Case 5: duplicate link or joint names are refused (urdfdom refuses them).
#[test]
fn duplicate_names_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let links = full_with(r#"<link name="tip"/>"#, "<link name=\"tip\"/>\n<link name=\"a\"/>");
    let m = message_of(&write_raw(dir.path(), "dup-link.urdf", &links), "dup-link.urdf", "tip");
    assert_contains(&m, &["line 13: link 'a' is defined twice (first at line 5)"]);

    let joints = FULL.replace(r#"<joint name="j2""#, r#"<joint name="j1""#);
    let m = message_of(
        &write_raw(dir.path(), "dup-joint.urdf", &joints),
        "dup-joint.urdf",
        "tip",
    );
    assert_contains(&m, &["line 15: joint 'j1' is defined twice (first at line 13)"]);
}

/// Case 6: urdfdom requires `<limit>` on revolute and prismatic joints
/// (urdf-rs would read limits 0, 0); continuous joints need none.
#[test]
fn revolute_and_prismatic_joints_need_a_limit() {
    let dir = tempfile::tempdir().unwrap();
    let j1_limit = r#"<limit lower="-1" upper="1" effort="10" velocity="1"/>"#;
    let revolute = full_with(j1_limit, "");
    let m = message_of(
        &write_raw(dir.path(), "revolute.urdf", &revolute),
        "revolute.urdf",
        "tip",
    );
    assert_contains(&m, &["line 13: joint 'j1' is revolute but has no <limit>"]);

    let prismatic = full_with(r#"<limit lower="0" upper="0.5" effort="10" velocity="1"/>"#, "");
    let m = message_of(
        &write_raw(dir.path(), "prismatic.urdf", &prismatic),
        "prismatic.urdf",
        "tip",
    );
    assert_contains(&m, &["line 15: joint 'j2' is prismatic but has no <limit>"]);

    let continuous = revolute.replace(r#"type="revolute""#, r#"type="continuous""#);
    let chain = load_chain(&write_raw(dir.path(), "continuous.urdf", &continuous), "tip")
        .unwrap()
        .chain;
    assert_eq!(
        (chain.joints[0].lower, chain.joints[0].upper),
        (f64::NEG_INFINITY, f64::INFINITY)
    );

    // URDF 1.2: omitted limits are no limits; the element is still required.
    let v12 = full_with(r#"<robot name="r">"#, r#"<robot name="r" version="1.2">"#)
        .replace(j1_limit, r#"<limit effort="10"/>"#);
    let chain = load_chain(&write_raw(dir.path(), "v12.urdf", &v12), "tip")
        .unwrap()
        .chain;
    assert_eq!(
        (chain.joints[0].lower, chain.joints[0].upper),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
}

/// Case 7: a root element other than `<robot>` is not a URDF.
#[test]
fn the_root_element_must_be_robot() {
    let dir = tempfile::tempdir().unwrap();
    let sdf = FULL
        .replace("<robot name=\"r\">", "<sdf name=\"r\">")
        .replace("</robot>", "</sdf>");
    let m = message_of(&write_raw(dir.path(), "model.sdf", &sdf), "model.sdf", "tip");
    assert_contains(&m, &["line 2: the root element is <sdf>, not <robot>: not a URDF"]);

    let two = format!("{FULL}<robot name=\"again\"/>\n");
    let m = message_of(&write_raw(dir.path(), "two.urdf", &two), "two.urdf", "tip");
    assert_contains(&m, &["line 18: a second root element after <robot> (line 2)"]);
}

/// Case 8: every message names the file, the line and the element, also for
/// broken XML, missing or malformed attributes and references.
#[test]
fn messages_name_the_file_line_and_element() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (
            r#"<mass value="2"/>"#,
            r#"<mass value="two"/>"#,
            "mass-word",
            &["line 6: link 'a': inertial mass value: 'two' is not a number"],
        ),
        (
            r#"<mass value="2"/>"#,
            r#"<mass/>"#,
            "mass-missing",
            &["line 6: link 'a': inertial mass value: missing (expected a number)"],
        ),
        (
            r#"<mass value="2"/>"#,
            "",
            "no-mass",
            &["line 6: link 'a': inertial has no <mass>"],
        ),
        (
            r#"<origin xyz="0 0 0.2"/>"#,
            r#"<origin xyz="0 0"/>"#,
            "two-numbers",
            &["line 15: joint 'j2': origin xyz: expected 3 numbers, found 2 in '0 0'"],
        ),
        (
            r#"<origin xyz="0 0 0.2"/>"#,
            r#"<origin xyz="0 0 x 0.2"/>"#,
            "junk-number",
            &["line 15: joint 'j2': origin xyz: 'x' is not a number"],
        ),
        (
            r#"<origin xyz="0 0 0.2"/>"#,
            r#"<origin xyz="0 0 0.2"/><origin/>"#,
            "two-origins",
            &["line 15: joint 'j2': origin appears twice (first at line 15)"],
        ),
        (
            r#"type="prismatic""#,
            r#"type="telescopic""#,
            "type",
            &["line 15: joint 'j2': type: 'telescopic' is not a URDF joint type"],
        ),
        (
            r#"<parent link="a"/>"#,
            r#"<parent link="ghost"/>"#,
            "ghost",
            &["line 15: joint 'j2': parent link 'ghost' is not a link of robot 'r'"],
        ),
        (
            r#"<parent link="a"/>"#,
            "",
            "no-parent",
            &["line 15: joint 'j2' has no <parent>"],
        ),
        (
            r#"<cylinder radius="0.05" length="0.2"/>"#,
            r#"<cylinder radius="0.05"/>"#,
            "cylinder-length",
            &["line 9: link 'a': collision 1 geometry cylinder length: missing (expected a number)"],
        ),
        (
            r#"<sphere radius="0.05"/>"#,
            r#"<cone radius="0.05"/>"#,
            "cone",
            &["line 8: link 'a': visual 2 geometry has a <cone>, which is not a URDF shape"],
        ),
        (
            r#"<sphere radius="0.05"/>"#,
            r#"<sphere radius="0.05"/><box size="1 1 1"/>"#,
            "two-shapes",
            &["line 8: link 'a': visual 2 geometry has more than one shape (<sphere> and <box>)"],
        ),
        (
            r#"<geometry><sphere radius="0.05"/>"#,
            "<geometry>\nsphere<sphere radius=\"0.05\"/>",
            "geometry-text",
            &["line 9: link 'a': visual 2 geometry holds text; it holds one shape"],
        ),
        (
            r#"<link name="tip"/>"#,
            r#"<link/>"#,
            "no-name",
            &["line 12: <link> has no name attribute"],
        ),
        (
            r#"<link name="tip"/>"#,
            r#"<link name=tip/>"#,
            "unquoted",
            &["not a readable URDF: line 12: <link>: the value of attribute name is not in quotes"],
        ),
        (
            r#"<link name="tip"/>"#,
            r#"<link name="tip">"#,
            "unclosed",
            &["not a readable URDF: line 17: end tag </robot> does not close <link> (opened at line 12)"],
        ),
        (
            r#"<link name="tip"/>"#,
            r#"<link name="tip"/><!-- a comment"#,
            "comment",
            &["not a readable URDF: line 12: comment is not closed"],
        ),
    ];
    for (from, to, name, expected) in cases {
        let file = format!("{name}.urdf");
        let path = write_raw(dir.path(), &file, &full_with(from, to));
        assert_contains(&message_of(&path, &file, "tip"), expected);
    }

    // Nesting deep enough to overflow urdf-rs's recursion is refused first.
    let deep = full_with(
        r#"<link name="tip"/>"#,
        &format!(
            "<link name=\"tip\">{}{}</link>",
            "<x>".repeat(100_000),
            "</x>".repeat(100_000)
        ),
    );
    let m = message_of(&write_raw(dir.path(), "deep.urdf", &deep), "deep.urdf", "tip");
    assert_contains(
        &m,
        &["not a readable URDF: line 12: elements are nested more than 64 deep"],
    );

    // Control characters in names are escaped: still one line.
    let newline = full_with(r#"<link name="tip"/>"#, "<link name=\"tip\"/><link name=\"a\n\"/>");
    let m = message_of(&write_raw(dir.path(), "newline.urdf", &newline), "newline.urdf", "tip");
    assert_contains(&m, &["expected exactly one root link, found 2 (base, a\\n)"]);

    let m = message_of(&write_raw(dir.path(), "empty.urdf", ""), "empty.urdf", "tip");
    assert_contains(&m, &["not a readable URDF: no XML element in the file"]);
}

/// A file that never ends is refused before it is opened (a device is not a
/// regular file), not read forever; a huge file past 64 MiB (tests/behaviour/file_safety.rs).
#[cfg(unix)]
#[test]
fn endless_files_are_refused() {
    let m = load_chain(Path::new("/dev/zero"), "tip").unwrap_err().to_string();
    assert_contains(&m, &["/dev/zero: is a character device, not a regular file"]);
}

/// The four shipped robots still load, unchanged: the chain's origins and
/// limits are urdf-rs's own numbers.
#[test]
fn shipped_urdfs_still_load() {
    let robots = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/robots");
    let mut names: Vec<String> = std::fs::read_dir(&robots)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.join("robot.urdf").is_file())
        .map(|path| path.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["paper-6r", "paper-scara", "scara-650", "ur5e"]);
    for (name, dof) in names.iter().zip([6, 4, 4, 6]) {
        let path = robots.join(name).join("robot.urdf");
        let model = load_chain(&path, "needle_tip").unwrap();
        let robot = urdf_rs::read_file(&path).unwrap();
        assert_eq!(model.chain.dof(), dof, "{name}");
        assert_eq!(model.links.len(), robot.links.len(), "{name}");
        for segment in &model.chain.segments {
            let joint = robot.joints.iter().find(|j| j.name == segment.joint_name).unwrap();
            let origin = basecal::pose::pose_from_xyz_rpy(joint.origin.xyz.0, joint.origin.rpy.0);
            assert_eq!(segment.parent_from_joint, origin, "{name} {}", joint.name);
        }
        for chain_joint in &model.chain.joints {
            let joint = robot.joints.iter().find(|j| j.name == chain_joint.name).unwrap();
            assert_eq!(
                (chain_joint.lower, chain_joint.upper),
                (joint.limit.lower, joint.limit.upper)
            );
        }
    }
}
