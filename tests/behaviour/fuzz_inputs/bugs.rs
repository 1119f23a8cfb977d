//! Bugs found by the fuzz harness, as minimised reproducers.

use super::*;

// ---------------------------------------------------------------------------
// Bugs found by this harness: minimised reproducers. Those fixed (in
// a8a86e3) stay as regression tests; those still open are `#[ignore]`d.
// ---------------------------------------------------------------------------

/// paper-exp1.json with one change made by `edit`.
fn paper_readings(edit: impl FnOnce(&mut Value)) -> String {
    let text = std::fs::read_to_string(repo().join("scenes/readings/paper-exp1.json")).expect("paper-exp1.json");
    let mut doc: Value = serde_json::from_str(&text).expect("JSON");
    edit(&mut doc);
    doc.to_string()
}

/// Fixed in a8a86e3. Readings errors copied an unknown field, an unknown
/// variant, `format`, `reference` and `truth` keys verbatim: a key or value holding a line break
/// or an escape sequence gave a multi-line error or drove the terminal
/// (`error: …: contacts[1].tips_m\nerror: forged: unknown field …`).
#[test]
fn bug_readings_errors_echo_input_strings_unescaped() {
    let path = repo().join("scenes/readings/case.json");
    let folder = repo().join("scenes/readings");
    let cases = [
        paper_readings(|d| d["contacts"][1]["tips_m\nerror: forged"] = serde_json::json!([0, 0, 0])),
        paper_readings(|d| d["contacts"][1]["cup"] = "slide\nerror: forged".into()),
        paper_readings(|d| d["format"] = "x\u{1b}[2Jy".into()),
        paper_readings(|d| d["reference"] = "arm6\nerror: forged".into()),
        paper_readings(|d| d["truth"]["arm6_from_scara\nerror: forged"] = d["truth"]["arm6_from_scara"].clone()),
        paper_readings(|d| d["contacts"][0]["robot"] = "arm6\u{1b}[31m".into()),
    ];
    for text in cases {
        let error = match parse_readings(&text, &path) {
            Err(e) => e,
            Ok(file) => Readings::from_file(&file, &path, &folder).expect_err("refused"),
        };
        let message = error.to_string();
        assert!(!message.chars().any(is_unsafe_char), "not one plain line: {message:?}");
    }
}

/// Fixed in a8a86e3. Scene errors did the same (unknown key, unknown
/// variant, `reference`, a robot name used twice, a `--set` value).
#[test]
fn bug_scene_errors_echo_input_strings_unescaped() {
    use basecal::study::overrides::{Override, load_scene_with};
    let base = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).expect("paper-exp1.toml");
    let path = repo().join("scenes/case.toml");
    let texts = [
        format!("\"tips\\nerror: forged\" = 1\n{base}"),
        base.replacen("cup = \"slide\"", "cup = \"slide\\nerror: forged\"", 1),
        base.replace("reference = \"arm6\"", "reference = \"arm6\\nerror: forged\""),
        base.replace("model = \"eq12\"", "model = \"eq12\\u001b[31m\""),
    ];
    for text in texts {
        let error = basecal::scene::parse_scene(&text, &path)
            .and_then(|file| basecal::scene::validate(&file, &path))
            .expect_err("refused");
        let message = error.to_string();
        assert!(!message.chars().any(is_unsafe_char), "not one plain line: {message:?}");
    }
    let set = Override::parse("contacts[0].robot=\u{1b}[31m").expect("a --set");
    let error = load_scene_with(
        &repo().join("scenes/paper-exp1.toml"),
        &[set],
        basecal::scene::PlanRanges::Check,
    )
    .expect_err("refused");
    let message = error.to_string();
    assert!(!message.chars().any(is_unsafe_char), "not one plain line: {message:?}");
}

/// Fixed in a8a86e3. The scene `name` is free text, and `basecal design`
/// and `basecal budget` printed it verbatim in their first line:
/// `name = "x\nPASS  forged"` added a forged check line to the design report.
#[test]
fn bug_design_and_budget_reports_print_the_scene_name_unescaped() {
    use basecal::study::{budget, design};
    let base = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).expect("paper-exp1.toml");
    let text = base.replace("name = \"paper-exp1\"", "name = \"x\\nPASS  forged check\\u001b[2J\"");
    let path = repo().join("scenes/case.toml");
    let scene = basecal::scene::validate(&basecal::scene::parse_scene(&text, &path).expect("parses"), &path)
        .expect("a valid scene");
    let report = design::to_text(&scene, &design::check_design(&scene).expect("design checks"));
    assert!(
        !report.lines().any(|l| l.starts_with("PASS  forged")),
        "forged line:\n{report}"
    );
    assert!(!report.contains('\u{1b}'), "terminal escape:\n{report}");
    for b in budget::linear_budget(&scene).expect("budget") {
        let report = budget::to_text(&b);
        assert!(
            !report.lines().any(|l| l.starts_with("PASS  forged")),
            "forged line:\n{report}"
        );
        assert!(!report.contains('\u{1b}'), "terminal escape:\n{report}");
    }
}

/// Fixed in a8a86e3 (such a resolution is refused). A sensor `resolution` of
/// 5e-324 (scenes accepted any value ≥ 0) rounded every reading to inf or
/// NaN: `round(x / resolution) * resolution` overflows. `basecal run` then
/// wrote a readings file holding `null`s and failed; fast sweeps failed every
/// trial with messages about `NaN m` of noise.
#[test]
fn bug_subnormal_sensor_resolution_gives_infinite_readings() {
    use basecal::scene::{SensorFile, SensorKind};
    let model = SensorFile {
        model: SensorKind::None,
        resolution: 5e-324,
        ..SensorFile::default()
    };
    let reading = basecal::sensors::read(&model, 0.6283, &mut rng(1));
    // Either the scene refuses such a resolution, or the reading stays finite.
    let base = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).expect("paper-exp1.toml");
    let text = base.replace(
        "joint = { model = \"eq12\", lambda = 0.1 }",
        "joint = { model = \"none\", resolution = 5e-324 }",
    );
    let path = repo().join("scenes/case.toml");
    let accepted = basecal::scene::parse_scene(&text, &path)
        .and_then(|file| basecal::scene::validate(&file, &path))
        .is_ok();
    assert!(
        !accepted || reading.is_finite(),
        "the scene is accepted and the reading is {reading}"
    );
}

/// Fixed in a8a86e3. Given non-finite joint readings (which a fast sweep's
/// unvalidated readings could hold, see above), `rigid` returned a pose of
/// NaNs as a success instead of an error (found through `assume_levelled` on the fast
/// readings of a scene with `resolution = 5e-324`).
#[test]
fn bug_rigid_levelled_returns_a_nan_pose_for_non_finite_readings() {
    let mut readings = Readings::load(&repo().join("scenes/readings/paper-exp1.json")).expect("readings");
    if let basecal::readings::Measurement::Joints(q) = &mut readings.contacts[2].measurement {
        q[0] = f64::INFINITY;
    }
    for method in Method::ALL {
        for assume_levelled in [false, true] {
            if let Ok(solution) = solve(&readings, method, &SolveOptions { assume_levelled }) {
                for t in &solution.transforms {
                    assert!(
                        finite_pose(&t.reference_from_robot),
                        "{method:?} (assume_levelled {assume_levelled}): {:?}",
                        t.reference_from_robot
                    );
                }
            }
        }
    }
}

/// Fixed in a8a86e3 (at most 64 attributes per element). The URDF reader
/// checked each attribute against the element's earlier ones (a linear
/// search): one element with n attributes cost O(n²). 100 000 attributes
/// (1 MB) took 18 s in the dev profile before the file was refused; a 64 MiB
/// file (the size limit) would have taken hours.
#[test]
fn bug_urdf_attribute_scan_is_quadratic() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("attributes.urdf");
    std::fs::write(&path, many_attributes(100_000)).expect("write");
    let started = Instant::now();
    let _ = basecal::robot::urdf::load_chain(&path, "needle_tip");
    let elapsed = started.elapsed();
    assert!(
        elapsed < Duration::from_secs(5),
        "a 1 MB URDF took {:.1} s",
        elapsed.as_secs_f64()
    );
}

/// Still open: the first, duplicate-key pass of `parse_readings` writes the
/// field path unescaped, so `Error::to_string()` of a readings file whose
/// robot `a\nb` repeats a key holds a line break (the CLI escapes its error
/// line as a whole, so only library callers see it).
#[test]

fn bug_duplicate_key_error_prints_the_field_path_unescaped() {
    let path = repo().join("scenes/readings/case.json");
    for name in ["a\nb", "a\u{1b}[2Jb", "a\u{202e}b"] {
        let mut text = paper_readings(|d| d["robots"][name] = serde_json::json!({"urdf": "x", "tip_link": "y"}));
        let at = text.rfind("\"tip_link\":\"y\"").expect("the entry");
        text.insert_str(at, "\"tip_link\":\"z\",");
        let message = parse_readings(&text, &path).expect_err("a duplicate key").to_string();
        assert!(!message.chars().any(is_unsafe_char), "not one plain line: {message:?}");
    }
}

/// Still open: URDF errors escape control characters of names but keep bidi
/// controls (U+202A–U+202E, U+2066–U+2069) and line separators: of link
/// names in the file, of element and attribute names the XML reader quotes,
/// and of the tip link asked for, so the text shown can be reordered
/// (library callers; the CLI escapes its error line).
#[test]

fn bug_urdf_errors_keep_bidi_controls_of_link_names() {
    let dir = tempfile::tempdir().expect("temp dir");
    let urdf = dir.path().join("robot.urdf");
    let seed = std::fs::read_to_string(repo().join("assets/robots/paper-scara/robot.urdf")).expect("URDF");
    std::fs::write(&urdf, seed.replace("\"arm_1\"", "\"arm\u{202e}1\"")).expect("write");
    let broken = dir.path().join("broken.urdf");
    let text = seed.replacen("<parent link=\"base_link\"/>", "<parent arm\u{202e}1/>", 1);
    std::fs::write(&broken, text).expect("write");
    let message = basecal::robot::urdf::load_chain(&broken, "needle_tip")
        .expect_err("broken XML")
        .to_string();
    assert!(!message.chars().any(is_unsafe_char), "not one plain line: {message:?}");
    for tip in ["nowhere", "\u{202e}evil", "a\u{2028}b"] {
        let message = basecal::robot::urdf::load_chain(&urdf, tip)
            .expect_err("no such tip")
            .to_string();
        assert!(
            !message.chars().any(is_unsafe_char),
            "tip {tip:?}: not one plain line: {message:?}"
        );
    }
}

/// Still open: `basecal run --readings out/x.json` with no folder `out`
/// simulates the whole episode and only then fails, with
/// `error: out: No such file or directory (os error 2)`: the message names
/// neither the file nor the flag. (`--rrd out/x.rrd` and `sweep --out
/// out/x.csv` are refused before any work, naming the file.)
#[test]

fn bug_run_readings_into_a_missing_folder_names_the_folder_late() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_basecal"))
        .arg("run")
        .arg(repo().join("scenes/paper-exp1.toml"))
        .args(["--readings", "out/x.json"])
        .current_dir(dir.path())
        .output()
        .expect("run basecal");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("out/x.json"),
        "the error does not name the file: {stderr}"
    );
}

/// Still open: refusing exactly collinear contacts, `rigid` and `ml` say
/// "the rotation about the line through them would be known to inf rad
/// only": a non-finite number in a message, which `basecal sweep` also
/// prints in its summary (stdout, exit 0).
#[test]
fn bug_collinear_contacts_error_says_known_to_inf_rad() {
    let path = corpus().join("readings/collinear-slide-contacts.json");
    let readings = Readings::load(&path).expect("valid readings");
    for method in [Method::Rigid, Method::Ml] {
        let message = solve(&readings, method, &SolveOptions::default())
            .expect_err("collinear contacts are refused")
            .to_string();
        assert!(
            !message
                .split(|c: char| !(c.is_alphanumeric() || "_.+-".contains(c)))
                .any(non_finite_word),
            "{method:?}: {message}"
        );
    }
}
