//! Hostile names are escaped by every writer: a solution whose robot and link
//! names hold shell, XML and line-break characters still gives one safe shell
//! command per transform (`--format ros2`), well-formed URDF XML with the
//! names intact (`--format urdf`), one line per name in the text table, and
//! JSON that reads back to the same names. Names are checked at load too.

use std::collections::BTreeMap;
use std::path::PathBuf;

use basecal::names::check_frame_name;
use basecal::pose::pose_from_xyz_rpy;
use basecal::readings::{Readings, Sigma};
use basecal::report;
use basecal::robot::urdf::load_chain;
use basecal::solve::{Dof, Method, Solution, TransformEstimate};
use basecal::stand::StandGeometry;

use crate::common::robot_urdf;

const REFERENCE: &str = "ref'; rm -rf / #";
const HOSTILE: [&str; 4] = ["a\"b", "c<d>&e", "f\ng", "h'$(reboot)`id`\\ *"];
/// The base link given to the reference robot's model.
const REFERENCE_LINK: &str = "base\"<link>&'--\n";

fn solution() -> Solution {
    Solution {
        method: Method::Rigid,
        transforms: HOSTILE
            .iter()
            .enumerate()
            .map(|(i, robot)| TransformEstimate {
                reference: REFERENCE.to_string(),
                robot: robot.to_string(),
                dof: Dof::Full6,
                reference_from_robot: pose_from_xyz_rpy([i as f64, -1.0, 0.5], [0.1, -0.2, 0.3]),
                std: None,
                error: None,
                // A folded parameter carries the robot's name into the text report.
                error_model_frames: Some(basecal::solve::ModelFramesError {
                    error: basecal::pose::PoseError {
                        tran_m: 1e-4,
                        rot_rad: 1e-5,
                        rot_geodesic_rad: 1e-5,
                    },
                    folded: vec![format!("{robot}.joint_1.zero_rad")],
                }),
            })
            .collect(),
        residual_rms_m: Some(1e-4),
        chi2_per_dof: None,
        suspects: Vec::new(),
        notes: vec![format!("robot '{}' levelled\nnote: forged", HOSTILE[2])],
        kinematics: Vec::new(),
    }
}

fn readings() -> Readings {
    let mut model = load_chain(&robot_urdf("paper-6r"), "needle_tip").unwrap();
    model.chain.base_link = REFERENCE_LINK.to_string();
    let mut robots = BTreeMap::new();
    robots.insert(REFERENCE.to_string(), Some(model));
    for robot in HOSTILE {
        robots.insert(robot.to_string(), None);
    }
    Readings {
        path: PathBuf::from("<test>"),
        reference: REFERENCE.to_string(),
        robots,
        stand: StandGeometry::default(),
        sigma: Sigma::default(),
        contacts: Vec::new(),
        truth: BTreeMap::new(),
        kinematics_truth: BTreeMap::new(),
    }
}

/// The frame name `report` gives each robot: `<robot>_<base link>`, `<robot>_base` without a model.
fn frame(robot: &str) -> String {
    if robot == REFERENCE {
        format!("{REFERENCE}_{REFERENCE_LINK}")
    } else {
        format!("{robot}_base")
    }
}

/// [`posix_commands`] of the common helpers, panicking on text a shell
/// would interpret beyond plain words and quoting (an injection).
fn shell_words(text: &str) -> Vec<Vec<String>> {
    crate::common::posix_commands(text).unwrap_or_else(|e| panic!("{e} in {text:?}"))
}

#[test]
fn ros2_output_is_one_safe_command_per_transform() {
    let text = report::to_ros2(&solution(), &readings());
    let commands = shell_words(&text);
    assert_eq!(commands.len(), HOSTILE.len(), "{text}");
    for (command, robot) in commands.iter().zip(HOSTILE) {
        assert_eq!(
            &command[..4],
            ["ros2", "run", "tf2_ros", "static_transform_publisher"],
            "{text}"
        );
        assert_eq!(command.len(), 4 + 2 * 8, "{command:?}");
        let frame_id = command.iter().position(|w| w == "--frame-id").unwrap();
        assert_eq!(command[frame_id + 1], frame(REFERENCE), "{text}");
        let child = command.iter().position(|w| w == "--child-frame-id").unwrap();
        assert_eq!(command[child + 1], frame(robot), "{text}");
    }
    assert!(
        text.contains("--frame-id 'ref'\\''; rm -rf / #_base\"<link>&'\\''--\n'"),
        "{text}"
    );
}

#[test]
fn ros2_output_keeps_plain_names_unquoted() {
    let mut solution = solution();
    solution.transforms.truncate(1);
    solution.transforms[0].reference = "arm6".into();
    solution.transforms[0].robot = "scara".into();
    let text = report::to_ros2(&solution, &readings());
    assert!(
        text.ends_with("--frame-id arm6_base --child-frame-id scara_base\n"),
        "{text}"
    );
}

#[test]
fn urdf_output_is_well_formed_xml_with_the_names_intact() {
    let text = report::to_urdf(&solution(), &readings());
    // Markup only where the writer puts it: every `<` opens one of its tags.
    for (i, _) in text.match_indices('<') {
        let rest = &text[i..];
        assert!(
            [
                "<?xml ",
                "<robot name=\"basecal_solution\">",
                "</robot>",
                "<!-- ",
                "<joint ",
                "</joint>",
                "<parent ",
                "<child ",
                "<origin "
            ]
            .iter()
            .any(|tag| rest.starts_with(tag)),
            "stray '<' at {i}: {text}"
        );
    }
    for (i, _) in text.match_indices('&') {
        let rest = &text[i..];
        assert!(
            ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;", "&#10;", "&#9;", "&#13;"]
                .iter()
                .any(|entity| rest.starts_with(entity)),
            "bare '&' at {i}: {text}"
        );
    }
    for comment in text.split("<!--").skip(1) {
        let body = comment.split("-->").next().unwrap();
        assert!(!body.contains("--") && !body.ends_with('-'), "bad comment {body:?}");
        assert_eq!(comment.matches("-->").count(), 1, "{comment}");
    }
    assert!(
        text.contains("<parent link=\"ref&apos;; rm -rf / #_base&quot;&lt;link&gt;&amp;&apos;--&#10;\"/>"),
        "{text}"
    );
    assert!(text.contains("<child link=\"f&#10;g_base\"/>"), "{text}");

    // An XML parser reads the document, and the names in it, back exactly.
    let robot = urdf_rs::read_from_string(&text).unwrap_or_else(|e| panic!("not well-formed: {e}\n{text}"));
    assert_eq!(robot.joints.len(), HOSTILE.len());
    for robot_name in HOSTILE {
        let joint = robot
            .joints
            .iter()
            .find(|j| j.name == format!("{REFERENCE}_to_{robot_name}"))
            .unwrap_or_else(|| panic!("no joint for {robot_name:?}: {:?}", robot.joints));
        assert_eq!(joint.parent.link, frame(REFERENCE));
        assert_eq!(joint.child.link, frame(robot_name));
    }
}

#[test]
fn text_and_json_keep_names_on_one_line() {
    let solution = solution();
    let text = report::to_text(&solution);
    assert!(text.contains("ref'; rm -rf / #_from_f\\ng  (6 DOF)"), "{text}");
    assert!(!text.lines().any(|line| line.starts_with("note: forged")), "{text}");
    assert!(text.contains("note: robot 'f\\ng' levelled\\nnote: forged"), "{text}");
    let json: serde_json::Value = serde_json::from_str(&report::to_json(&solution).unwrap()).unwrap();
    let robots: Vec<&str> = json["transforms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["robot"].as_str().unwrap())
        .collect();
    assert_eq!(robots, HOSTILE);
    assert_eq!(json["transforms"][0]["reference"], REFERENCE);
}

#[test]
fn hostile_names_are_refused_by_the_name_rule() {
    for name in HOSTILE.iter().chain([&REFERENCE, &"", &"9lives", &"arm-6"]) {
        let error = check_frame_name(name).unwrap_err();
        assert!(!error.message.contains('\n'), "{error}");
    }
    assert!(check_frame_name("arm6").is_ok() && check_frame_name("_scara_650").is_ok());
}
