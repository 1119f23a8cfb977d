//! Fuzzing of every input kind: readings files (`basecal/readings@1` JSON),
//! scene files (TOML), URDF files and the command line's flags.
//!
//! Each kind is a proptest property over a corpus: the shipped inputs
//! (`scenes/readings/*.json`, `scenes/*.toml`, `assets/robots/*/robot.urdf`,
//! read in place), the hand-made tricky seeds of `fuzz_corpus/` and a few
//! generated ones, mutated structurally (a number replaced by an edge value,
//! a key deleted or duplicated, an array element duplicated, a type changed,
//! a robot renamed, a value nested deeply; for URDFs attribute numbers,
//! names, joint types and elements) and textually (bytes flipped, inserted,
//! deleted). Every case asserts the oracles of `docs/fuzzing.md`:
//!
//! - no panic and no hang: the library entry points run on a watched thread
//!   (`catch_unwind`, 30 s), CLI cases are killed after 30 s; exit code 0, 1
//!   or 2, never 101;
//! - errors are one line (no control characters) and name the input file;
//! - a successful solve has only finite numbers: every pose, σ, error and
//!   statistic, and no `NaN`/`inf`/`null` in `to_json`, `to_text`, `to_urdf`
//!   and `to_ros2`; design and budget reports likewise;
//! - outputs are escaped: `to_ros2` parses as POSIX shell words, 20 words per
//!   command, frame ids intact; `to_urdf` is well-formed XML (no `<` or raw
//!   `&` in an attribute value) whose links read back to the frame names; no
//!   text output holds a control character; every robot name a validated
//!   input holds is a frame name (`check_frame_name`).
//!
//! `cargo test` runs 128 cases per in-process kind and 40 CLI cases in
//! seconds (deterministic, seed 0). A longer run (see docs/fuzzing.md):
//! `BASECAL_FUZZ_CASES=20000 cargo test --release --test behaviour fuzz_inputs:: -- --nocapture`
//! (`BASECAL_FUZZ_SEED` picks another stream, `BASECAL_FUZZ_CLI_CASES` the
//! CLI case count, by default `BASECAL_FUZZ_CASES / 20`).
//!
//! This module holds the harness (configuration, the watched thread, the
//! oracles, the seeds, the byte and value mutations) and the corpus property;
//! each input kind has its own module (`readings`, `scenes`, `urdf`, `cli`).
//! Bugs found are kept as minimised reproducers (`bug_*`) in `bugs`:
//! regression tests once fixed, `#[ignore]`d while open. One open class
//! (a library error that copies an input string verbatim, a bidi control or
//! a line break included; the CLI escapes its error line as a whole) is
//! counted as `KNOWN BUG …` in the properties' summaries instead of failing
//! them, and only when every unsafe character of the message lies in such a
//! copy; `BASECAL_FUZZ_STRICT=1` fails on it.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex, OnceLock, mpsc};
use std::time::{Duration, Instant};

use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::{Index, select};
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner};
use serde_json::Value;

use basecal::names::check_frame_name;
use basecal::pose::Pose;
use basecal::readings::{Readings, parse_readings};
use basecal::report;
use basecal::solve::{Method, Solution, SolveOptions, solve};
use basecal::stand::CupReading;

mod bugs;
mod cli;
mod readings;
mod scenes;
mod urdf;

use readings::*;
use scenes::*;
use urdf::*;

use crate::common::{Setup, posix_commands, random_pose, random_stand, repo, rng, uniform};

// ---------------------------------------------------------------------------
// Configuration
// ---------------------------------------------------------------------------

/// In-process cases per input kind in a plain `cargo test`.
const DEFAULT_CASES: u32 = 128;
/// CLI cases in a plain `cargo test` (each spawns a process).
const DEFAULT_CLI_CASES: u32 = 40;
/// How long one case may run before it counts as a hang.
const HANG_LIMIT: Duration = Duration::from_secs(30);

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

/// `BASECAL_FUZZ_CASES`, else the default.
fn cases() -> u32 {
    env_u64("BASECAL_FUZZ_CASES").map_or(DEFAULT_CASES, |n| n.clamp(1, u64::from(u32::MAX)) as u32)
}

/// `BASECAL_FUZZ_CLI_CASES`, else `BASECAL_FUZZ_CASES / 20` (at least the default), else the default.
fn cli_cases() -> u32 {
    if let Some(n) = env_u64("BASECAL_FUZZ_CLI_CASES") {
        return n.clamp(1, u64::from(u32::MAX)) as u32;
    }
    env_u64("BASECAL_FUZZ_CASES").map_or(DEFAULT_CLI_CASES, |n| {
        (n / 20).clamp(u64::from(DEFAULT_CLI_CASES), u64::from(u32::MAX)) as u32
    })
}

/// Whether a case count was asked for (a long run): `budget --physics` runs only then.
fn long_run() -> bool {
    env_u64("BASECAL_FUZZ_CASES").is_some() || env_u64("BASECAL_FUZZ_CLI_CASES").is_some()
}

/// `BASECAL_FUZZ_SEED`, else 0: a plain `cargo test` is deterministic.
fn fuzz_seed() -> u64 {
    env_u64("BASECAL_FUZZ_SEED").unwrap_or(0)
}

/// Counts of what the cases reached, printed at the end of each property.
struct Tally(
    Mutex<BTreeMap<&'static str, usize>>,
    Mutex<BTreeMap<&'static str, String>>,
);

impl Tally {
    const fn new() -> Self {
        Tally(Mutex::new(BTreeMap::new()), Mutex::new(BTreeMap::new()))
    }

    fn add(&self, key: &'static str) {
        if let Ok(mut map) = self.0.lock() {
            *map.entry(key).or_default() += 1;
        }
    }

    /// Counts `key` and keeps its first example.
    fn add_example(&self, key: &'static str, example: &str) {
        self.add(key);
        if let Ok(mut map) = self.1.lock() {
            map.entry(key).or_insert_with(|| example.chars().take(300).collect());
        }
    }

    fn summary(&self) -> String {
        let map = self.0.lock().map(|m| m.clone()).unwrap_or_default();
        let mut out = map
            .iter()
            .map(|(k, v)| format!("{k}: {v}"))
            .collect::<Vec<_>>()
            .join(", ");
        for (k, v) in self.1.lock().map(|m| m.clone()).unwrap_or_default() {
            let _ = write!(out, "\n  first {k}: {v:?}");
        }
        out
    }
}

/// Runs one property: `cases` inputs from `strategy`, each through `test`.
/// A failure is reported with proptest's minimal input and the oracle's message.
fn fuzz<S>(name: &str, cases: u32, strategy: S, tally: &Tally, test: impl Fn(&S::Value) -> Result<(), String>)
where
    S: Strategy,
    S::Value: std::fmt::Debug,
{
    let config = Config {
        cases,
        failure_persistence: None,
        max_shrink_iters: 500,
        max_shrink_time: 120_000,
        ..Config::default()
    };
    let seed = fuzz_seed();
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    bytes[8..16].copy_from_slice(&(name.len() as u64).to_le_bytes());
    for (i, b) in name.bytes().enumerate() {
        bytes[16 + i % 16] ^= b;
    }
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &bytes));
    let started = Instant::now();
    let result = runner.run(&strategy, |value| test(&value).map_err(TestCaseError::fail));
    eprintln!(
        "fuzz_inputs::{name}: {cases} cases (seed {seed}) in {:.1} s; {}",
        started.elapsed().as_secs_f64(),
        tally.summary()
    );
    match result {
        Ok(()) => {}
        Err(TestError::Fail(reason, value)) => panic!("fuzz_inputs::{name} failed: {reason}\nminimal case: {value:#?}"),
        Err(TestError::Abort(reason)) => panic!("fuzz_inputs::{name} aborted: {reason}"),
    }
}

// ---------------------------------------------------------------------------
// The watched thread: panics and hangs of library calls
// ---------------------------------------------------------------------------

thread_local! {
    static STAGE: RefCell<Option<Arc<Mutex<&'static str>>>> = const { RefCell::new(None) };
}

/// Names the library call a case is in, for panic and hang reports.
fn stage(name: &'static str) {
    STAGE.with(|s| {
        if let Some(shared) = s.borrow().as_ref()
            && let Ok(mut current) = shared.lock()
        {
            *current = name;
        }
    });
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "(a non-string panic payload)".to_string()
    }
}

/// Runs `f` on its own thread: a panic becomes an error naming the stage, and
/// so does a run longer than [`HANG_LIMIT`] (the thread is left behind).
fn guarded<F>(f: F) -> Result<(), String>
where
    F: FnOnce() -> Result<(), String> + Send + 'static,
{
    let shared = Arc::new(Mutex::new("start"));
    let inner = Arc::clone(&shared);
    let (tx, rx) = mpsc::channel();
    let spawned = std::thread::Builder::new().name("fuzz-case".into()).spawn(move || {
        STAGE.with(|s| *s.borrow_mut() = Some(inner));
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(result.map_err(|payload| panic_message(payload.as_ref())));
    });
    if let Err(e) = spawned {
        return Err(format!("could not start the case thread: {e}"));
    }
    let at = || shared.lock().map(|s| *s).unwrap_or("?");
    match rx.recv_timeout(HANG_LIMIT) {
        Ok(Ok(result)) => result,
        Ok(Err(message)) => Err(format!("panic in {}: {message}", at())),
        Err(mpsc::RecvTimeoutError::Timeout) => {
            Err(format!("hang: {} still running after {} s", at(), HANG_LIMIT.as_secs()))
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => Err(format!("the case thread died in {}", at())),
    }
}

/// An input for a failure message: control characters escaped, long texts cut.
fn shown(bytes: &[u8]) -> String {
    const MAX: usize = 6000;
    let text = String::from_utf8_lossy(bytes);
    let mut out = String::new();
    for (i, c) in text.chars().enumerate() {
        if i == MAX {
            let _ = write!(out, "… ({} bytes in all)", bytes.len());
            break;
        }
        if c == '\n' || !c.is_control() {
            out.push(c);
        } else {
            out.extend(c.escape_debug());
        }
    }
    out
}

fn with_input(result: Result<(), String>, label: &str, input: &[u8]) -> Result<(), String> {
    result.map_err(|problem| {
        format!(
            "{problem}\n--- input: {label} ---\n{}\n--- end of input ---",
            shown(input)
        )
    })
}

// ---------------------------------------------------------------------------
// Oracles
// ---------------------------------------------------------------------------

/// Characters no one-line message or plain text output may hold: control
/// characters, line and paragraph separators, bidi controls.
fn is_unsafe_char(c: char) -> bool {
    c.is_control() || matches!(c, '\u{2028}' | '\u{2029}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}')
}

thread_local! {
    /// The strings of the current case's inputs (file strings, CLI arguments).
    static INPUT_STRINGS: RefCell<BTreeSet<String>> = const { RefCell::new(BTreeSet::new()) };
    /// The tally of the current case's property.
    static CASE_TALLY: RefCell<Option<&'static Tally>> = const { RefCell::new(None) };
}

/// Records the strings of an input of the current case (and its property's tally).
fn note_inputs(tally: &'static Tally, strings: &BTreeSet<String>) {
    CASE_TALLY.with(|t| *t.borrow_mut() = Some(tally));
    INPUT_STRINGS.with(|s| s.borrow_mut().extend(strings.iter().cloned()));
}

/// Strict by default: the bugs the classifiers below describe are fixed, so
/// their symptoms fail the properties; `BASECAL_FUZZ_STRICT=0` only counts them.
fn strict() -> bool {
    std::env::var("BASECAL_FUZZ_STRICT").map_or(true, |v| v != "0")
}

/// The known bug (`bug_duplicate_key_error_prints_the_field_path_unescaped`,
/// `bug_urdf_errors_keep_bidi_controls_of_link_names`): an error message or
/// report copies a string of the input verbatim, unsafe characters included.
/// True when every unsafe character of `text` lies in such a copy; the case
/// is then counted under `label` instead of failing, unless [`strict`].
fn known_echo(text: &str, label: &'static str, lines: bool) -> bool {
    if strict() {
        return false;
    }
    let mut echoed: Vec<String> = INPUT_STRINGS.with(|s| {
        s.borrow()
            .iter()
            .filter(|s| s.chars().any(is_unsafe_char))
            .cloned()
            .collect()
    });
    echoed.sort_by_key(|s| std::cmp::Reverse(s.len()));
    let mut rest = text.to_string();
    for s in &echoed {
        rest = rest.replace(s.as_str(), "");
    }
    let known = rest.len() < text.len() && !rest.chars().any(|c| is_unsafe_char(c) && !(lines && c == '\n'));
    if known {
        CASE_TALLY.with(|t| {
            if let Some(tally) = *t.borrow() {
                tally.add_example(label, text);
            }
        });
    }
    known
}

const MISSING_FOLDER_BUG: &str = "KNOWN BUG run --readings in a missing folder names the folder";
const ECHO_IN_ERROR: &str = "KNOWN BUG input echoed unescaped in an error";
const ECHO_IN_REPORT: &str = "KNOWN BUG input echoed unescaped in a report";

/// An error message: non-empty, one line, no control characters.
fn one_line(what: &str, message: &str) -> Result<(), String> {
    if message.trim().is_empty() {
        return Err(format!("{what}: empty error message"));
    }
    if let Some(c) = message.chars().find(|c| is_unsafe_char(*c))
        && !known_echo(message, ECHO_IN_ERROR, false)
    {
        return Err(format!(
            "{what}: the error message is not one plain line (it holds {c:?}): {message:?}"
        ));
    }
    Ok(())
}

/// A library error of reading a file: one line that names the file.
fn check_error(what: &str, error: &basecal::Error, file_name: &str) -> Result<(), String> {
    let message = error.to_string();
    one_line(what, &message)?;
    if !message.contains(file_name) {
        return Err(format!(
            "{what}: the error does not name the file {file_name}: {message:?}"
        ));
    }
    Ok(())
}

/// Whether a word of an output is a non-finite number (`NaN`, `inf`, `-inf`, `infinity`).
fn non_finite_word(word: &str) -> bool {
    let bare = word.trim_start_matches(['+', '-']).to_ascii_lowercase();
    matches!(bare.as_str(), "nan" | "inf" | "infinity")
}

/// A text output: no control character but the line break, no non-finite
/// number (a word equal to one of the input's own strings is allowed: a robot may be called `inf`).
fn check_text(what: &str, text: &str, names: &BTreeSet<String>) -> Result<(), String> {
    if let Some((line, c)) = text
        .lines()
        .enumerate()
        .find_map(|(i, l)| l.chars().find(|c| is_unsafe_char(*c)).map(|c| (i + 1, c)))
        && !known_echo(text, ECHO_IN_REPORT, true)
    {
        return Err(format!(
            "{what}: line {line} of the output holds {c:?} (unescaped input?):\n{text}"
        ));
    }
    // The known bug `bug_collinear_contacts_error_says_known_to_inf_rad`.
    let checked = if text.contains(INF_RAD_PHRASE) && !strict() {
        CASE_TALLY.with(|t| {
            if let Some(tally) = *t.borrow() {
                tally.add(INF_RAD_BUG);
            }
        });
        text.replace(INF_RAD_PHRASE, "")
    } else {
        text.to_string()
    };
    for word in checked.split(|c: char| !(c.is_alphanumeric() || "_.+-".contains(c))) {
        if non_finite_word(word) && !names.contains(word) {
            return Err(format!(
                "{what}: the output holds the non-finite number {word:?}:\n{text}"
            ));
        }
    }
    Ok(())
}

const INF_RAD_PHRASE: &str = "would be known to inf rad only";
const INF_RAD_BUG: &str = "KNOWN BUG a refusal says the rotation would be known to inf rad";

fn finite_pose(pose: &Pose) -> bool {
    pose.translation.vector.iter().all(|v| v.is_finite()) && pose.rotation.coords.iter().all(|v| v.is_finite())
}

/// The frame `report` writes for a robot: `<robot>_<base link>`, `<robot>_base` without a model.
fn frame_name(readings: &Readings, robot: &str) -> String {
    match readings.robots.get(robot).and_then(Option::as_ref) {
        Some(model) => format!("{robot}_{}", model.chain.base_link),
        None => format!("{robot}_base"),
    }
}

/// Every check of a successful solve.
fn check_solution(
    what: &str,
    solution: &Solution,
    readings: &Readings,
    names: &BTreeSet<String>,
) -> Result<(), String> {
    let others: Vec<&str> = readings.other_robots().collect();
    if solution.transforms.len() != others.len() {
        return Err(format!(
            "{what}: {} transforms for {} robots besides the reference",
            solution.transforms.len(),
            others.len()
        ));
    }
    for t in &solution.transforms {
        if t.reference != readings.reference || !others.contains(&t.robot.as_str()) {
            return Err(format!(
                "{what}: a transform {}→{} the readings do not ask for",
                t.reference, t.robot
            ));
        }
        if !finite_pose(&t.reference_from_robot) {
            return Err(format!(
                "{what}: non-finite pose for {}: {:?}",
                t.robot, t.reference_from_robot
            ));
        }
        if let Some(std) = &t.std
            && !std.xyz_m.iter().chain(&std.rpy_rad).all(|v| v.is_finite() && *v >= 0.0)
        {
            return Err(format!("{what}: σ of {} not finite and ≥ 0: {std:?}", t.robot));
        }
        if let Some(e) = &t.error
            && !(e.tran_m.is_finite() && e.rot_rad.is_finite() && e.rot_geodesic_rad.is_finite())
        {
            return Err(format!("{what}: non-finite error vs truth of {}: {e:?}", t.robot));
        }
    }
    for (name, value) in [
        ("residual_rms_m", solution.residual_rms_m),
        ("chi2_per_dof", solution.chi2_per_dof),
    ] {
        if let Some(v) = value
            && !v.is_finite()
        {
            return Err(format!("{what}: {name} = {v}"));
        }
    }
    if let Some(s) = solution.suspects.iter().find(|s| !s.residual_sigma.is_finite()) {
        return Err(format!("{what}: suspect contact with residual {}σ", s.residual_sigma));
    }

    let json = report::to_json(solution).expect("the solution as JSON");
    let parsed: Value =
        serde_json::from_str(&json).map_err(|e| format!("{what}: to_json is not JSON ({e}):\n{json}"))?;
    if let Some(path) = find_null(&parsed, "") {
        return Err(format!("{what}: to_json holds null at {path}:\n{json}"));
    }
    if parsed["transforms"].as_array().map(Vec::len) != Some(solution.transforms.len()) {
        return Err(format!("{what}: to_json lost transforms:\n{json}"));
    }
    check_text(&format!("{what} to_json"), &json, names)?;
    check_text(&format!("{what} to_text"), &report::to_text(solution), names)?;
    check_urdf_output(what, &report::to_urdf(solution, readings), solution, readings)?;
    check_ros2_output(what, &report::to_ros2(solution, readings), solution, readings)
}

fn find_null(value: &Value, at: &str) -> Option<String> {
    match value {
        Value::Null => Some(if at.is_empty() { ".".into() } else { at.to_string() }),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, v)| find_null(v, &format!("{at}[{i}]"))),
        Value::Object(map) => map.iter().find_map(|(k, v)| find_null(v, &format!("{at}.{k}"))),
        _ => None,
    }
}

const ROS2_FLAGS: [&str; 8] = [
    "--x",
    "--y",
    "--z",
    "--roll",
    "--pitch",
    "--yaw",
    "--frame-id",
    "--child-frame-id",
];

fn check_ros2_output(what: &str, text: &str, solution: &Solution, readings: &Readings) -> Result<(), String> {
    let commands =
        posix_commands(text).map_err(|e| format!("{what}: to_ros2 is not plain shell words: {e}:\n{text}"))?;
    if commands.len() != solution.transforms.len() {
        return Err(format!(
            "{what}: to_ros2 gives {} commands for {} transforms:\n{text}",
            commands.len(),
            solution.transforms.len()
        ));
    }
    for (words, t) in commands.iter().zip(&solution.transforms) {
        if words.len() != 20 || words[..4] != ["ros2", "run", "tf2_ros", "static_transform_publisher"] {
            return Err(format!(
                "{what}: to_ros2 command of {} words, expected 20: {words:?}",
                words.len()
            ));
        }
        for (i, flag) in ROS2_FLAGS.iter().enumerate() {
            if words[4 + 2 * i] != *flag {
                return Err(format!(
                    "{what}: to_ros2 word {} is {:?}, expected {flag}",
                    4 + 2 * i,
                    words[4 + 2 * i]
                ));
            }
            if i < 6 && !words[5 + 2 * i].parse::<f64>().is_ok_and(f64::is_finite) {
                return Err(format!(
                    "{what}: to_ros2 {flag} {:?} is not a finite number",
                    words[5 + 2 * i]
                ));
            }
        }
        let (parent, child) = (frame_name(readings, &t.reference), frame_name(readings, &t.robot));
        if words[17] != parent || words[19] != child {
            return Err(format!(
                "{what}: to_ros2 frames {:?} / {:?}, expected {parent:?} / {child:?}",
                words[17], words[19]
            ));
        }
    }
    Ok(())
}

/// An element of a small XML document: name, decoded attributes, depth.
#[derive(Debug)]
pub struct XmlElement {
    pub name: String,
    attributes: Vec<(String, String)>,
    depth: usize,
}

fn xml_char_allowed(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

fn xml_name_char(c: char, first: bool) -> bool {
    c.is_alphabetic() || c == '_' || c == ':' || (!first && (c.is_alphanumeric() || c == '-' || c == '.'))
}

/// Parses a sequence of elements and comments as strict XML 1.0 would
/// (balanced tags, quoted attributes without `<`, only the five entities and
/// character references, comments without `--`); text outside tags must be
/// whitespace.
pub fn parse_xml(text: &str) -> Result<Vec<XmlElement>, String> {
    let mut elements = Vec::new();
    let mut open: Vec<String> = Vec::new();
    let chars: Vec<char> = text.chars().collect();
    let mut i = 0;
    let at = |i: usize| chars.get(i).copied();
    let starts = |i: usize, s: &str| s.chars().enumerate().all(|(k, c)| chars.get(i + k) == Some(&c));
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
        } else if starts(i, "<?xml ") {
            // The XML declaration: only first, as XML requires.
            if i != 0 {
                return Err("<?xml declaration not at the start".into());
            }
            let mut j = i;
            while j < chars.len() && !starts(j, "?>") {
                j += 1;
            }
            i = j + 2;
        } else if starts(i, "<!--") {
            let body_start = i + 4;
            let mut j = body_start;
            while j < chars.len() && !starts(j, "-->") {
                j += 1;
            }
            if j >= chars.len() {
                return Err("unterminated comment".into());
            }
            let body: String = chars[body_start..j].iter().collect();
            if body.contains("--") || body.ends_with('-') {
                return Err(format!("comment holds '--' or ends with '-': {body:?}"));
            }
            if let Some(bad) = body.chars().find(|c| !xml_char_allowed(*c)) {
                return Err(format!("comment holds {bad:?}"));
            }
            i = j + 3;
        } else if starts(i, "</") {
            let mut j = i + 2;
            let mut name = String::new();
            while let Some(c) = at(j).filter(|c| *c != '>') {
                name.push(c);
                j += 1;
            }
            if at(j) != Some('>') {
                return Err("unterminated end tag".into());
            }
            match open.pop() {
                Some(expected) if expected == name.trim_end() => {}
                other => return Err(format!("end tag </{name}> closes {other:?}")),
            }
            i = j + 1;
        } else if c == '<' {
            if open.is_empty() && !elements.is_empty() {
                return Err(format!("a second root element at char {i} (one document, one root)"));
            }
            let mut j = i + 1;
            let mut name = String::new();
            while let Some(c) = at(j).filter(|c| xml_name_char(*c, name.is_empty())) {
                name.push(c);
                j += 1;
            }
            if name.is_empty() {
                return Err(format!("'<' not followed by a name at char {i}"));
            }
            let mut attributes: Vec<(String, String)> = Vec::new();
            let self_closing;
            loop {
                while at(j).is_some_and(char::is_whitespace) {
                    j += 1;
                }
                match at(j) {
                    Some('/') if at(j + 1) == Some('>') => {
                        self_closing = true;
                        j += 2;
                        break;
                    }
                    Some('>') => {
                        self_closing = false;
                        j += 1;
                        break;
                    }
                    Some(c) if xml_name_char(c, true) => {
                        let mut attribute = String::new();
                        while let Some(c) = at(j).filter(|c| xml_name_char(*c, attribute.is_empty())) {
                            attribute.push(c);
                            j += 1;
                        }
                        if at(j) != Some('=') {
                            return Err(format!("attribute {attribute} without '='"));
                        }
                        j += 1;
                        let Some(quote) = at(j).filter(|q| *q == '"' || *q == '\'') else {
                            return Err(format!("attribute {attribute} not quoted"));
                        };
                        j += 1;
                        let mut value = String::new();
                        loop {
                            match at(j) {
                                None => return Err(format!("unterminated value of {attribute}")),
                                Some(q) if q == quote => break,
                                Some('<') => return Err(format!("unescaped '<' in the value of {attribute}")),
                                Some('&') => {
                                    let mut entity = String::new();
                                    j += 1;
                                    while let Some(c) = at(j).filter(|c| *c != ';') {
                                        entity.push(c);
                                        j += 1;
                                        if entity.len() > 10 {
                                            break;
                                        }
                                    }
                                    if at(j) != Some(';') {
                                        return Err(format!("unescaped '&' in the value of {attribute}"));
                                    }
                                    let decoded = match entity.as_str() {
                                        "amp" => Some('&'),
                                        "lt" => Some('<'),
                                        "gt" => Some('>'),
                                        "quot" => Some('"'),
                                        "apos" => Some('\''),
                                        e if e.starts_with("#x") => {
                                            u32::from_str_radix(&e[2..], 16).ok().and_then(char::from_u32)
                                        }
                                        e if e.starts_with('#') => e[1..].parse::<u32>().ok().and_then(char::from_u32),
                                        _ => None,
                                    };
                                    match decoded {
                                        Some(c) if xml_char_allowed(c) => value.push(c),
                                        _ => return Err(format!("bad entity &{entity}; in the value of {attribute}")),
                                    }
                                }
                                Some(c) if !xml_char_allowed(c) => {
                                    return Err(format!("{c:?} in the value of {attribute}"));
                                }
                                Some(c) => value.push(c),
                            }
                            j += 1;
                        }
                        j += 1;
                        if attributes.iter().any(|(a, _)| *a == attribute) {
                            return Err(format!("attribute {attribute} given twice"));
                        }
                        attributes.push((attribute, value));
                    }
                    other => return Err(format!("unexpected {other:?} in the tag <{name}>")),
                }
            }
            elements.push(XmlElement {
                name: name.clone(),
                attributes,
                depth: open.len(),
            });
            if !self_closing {
                open.push(name);
            }
            i = j;
        } else {
            return Err(format!("text {c:?} outside any tag"));
        }
    }
    if let Some(name) = open.pop() {
        return Err(format!("<{name}> is not closed"));
    }
    Ok(elements)
}

/// A name as `xml_attr_escape` keeps it: characters XML forbids become U+FFFD.
fn xml_visible(s: &str) -> String {
    s.chars()
        .map(|c| if xml_char_allowed(c) { c } else { '\u{FFFD}' })
        .collect()
}

fn check_urdf_output(what: &str, text: &str, solution: &Solution, readings: &Readings) -> Result<(), String> {
    let elements = parse_xml(text).map_err(|e| format!("{what}: to_urdf is not well-formed XML: {e}:\n{text}"))?;
    let attribute = |e: &XmlElement, name: &str| e.attributes.iter().find(|(a, _)| a == name).map(|(_, v)| v.clone());
    let joints: Vec<usize> = (0..elements.len()).filter(|&i| elements[i].name == "joint").collect();
    if joints.len() != solution.transforms.len() {
        return Err(format!(
            "{what}: to_urdf has {} joints for {} transforms:\n{text}",
            joints.len(),
            solution.transforms.len()
        ));
    }
    for (&j, t) in joints.iter().zip(&solution.transforms) {
        let children: Vec<&XmlElement> = elements[j + 1..]
            .iter()
            .take_while(|e| e.depth > elements[j].depth)
            .collect();
        let link_of = |tag: &str| {
            children
                .iter()
                .find(|e| e.name == tag)
                .and_then(|e| attribute(e, "link"))
        };
        let (parent, child) = (
            xml_visible(&frame_name(readings, &t.reference)),
            xml_visible(&frame_name(readings, &t.robot)),
        );
        if link_of("parent").as_deref() != Some(parent.as_str()) || link_of("child").as_deref() != Some(child.as_str())
        {
            return Err(format!(
                "{what}: to_urdf links {:?} / {:?}, expected {parent:?} / {child:?}:\n{text}",
                link_of("parent"),
                link_of("child")
            ));
        }
        let origin = children.iter().find(|e| e.name == "origin");
        for key in ["xyz", "rpy"] {
            let numbers = origin.and_then(|o| attribute(o, key)).unwrap_or_default();
            let parsed: Vec<f64> = numbers.split_whitespace().filter_map(|n| n.parse().ok()).collect();
            if parsed.len() != 3 || !parsed.iter().all(|v| v.is_finite()) {
                return Err(format!("{what}: to_urdf origin {key}={numbers:?}"));
            }
        }
    }
    Ok(())
}

/// Every double-quoted string literal of a text, decoded by `decode`, as
/// far as the text goes (a document broken elsewhere still gives its strings).
fn quoted_strings(text: &str, quote: char, decode: impl Fn(&str) -> Option<String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut chars = text.char_indices();
    while let Some((start, c)) = chars.next() {
        if c != quote {
            continue;
        }
        let mut escaped = false;
        for (i, c) in chars.by_ref() {
            if c == '\n' {
                break;
            }
            if escaped {
                escaped = false;
            } else if c == '\\' && quote == '"' {
                escaped = true;
            } else if c == quote {
                if let Some(s) = decode(&text[start..=i]) {
                    out.insert(s);
                }
                break;
            }
        }
    }
    out
}

/// Every string (keys and values) of a JSON text, for the non-finite-word check.
fn json_strings(text: &str) -> BTreeSet<String> {
    let mut out = json_strings_parsed(text);
    out.extend(quoted_strings(text, '"', |literal| {
        serde_json::from_str::<String>(literal).ok()
    }));
    out
}

fn json_strings_parsed(text: &str) -> BTreeSet<String> {
    fn walk(value: &Value, out: &mut BTreeSet<String>) {
        match value {
            Value::String(s) => {
                out.insert(s.clone());
            }
            Value::Array(items) => items.iter().for_each(|v| walk(v, out)),
            Value::Object(map) => {
                for (k, v) in map {
                    out.insert(k.clone());
                    walk(v, out);
                }
            }
            _ => {}
        }
    }
    let mut out = BTreeSet::new();
    if let Ok(value) = serde_json::from_str::<Value>(text) {
        walk(&value, &mut out);
    }
    out
}

/// Every string of a TOML text.
fn toml_strings(text: &str) -> BTreeSet<String> {
    let decode = |literal: &str| {
        format!("v = {literal}")
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| t.get("v").and_then(|v| v.as_str()).map(String::from))
    };
    let mut out = toml_strings_parsed(text);
    out.extend(quoted_strings(text, '"', decode));
    out.extend(quoted_strings(text, '\'', decode));
    out
}

fn toml_strings_parsed(text: &str) -> BTreeSet<String> {
    fn walk(value: &toml::Value, out: &mut BTreeSet<String>) {
        match value {
            toml::Value::String(s) => {
                out.insert(s.clone());
            }
            toml::Value::Array(items) => items.iter().for_each(|v| walk(v, out)),
            toml::Value::Table(map) => {
                for (k, v) in map {
                    out.insert(k.clone());
                    walk(v, out);
                }
            }
            _ => {}
        }
    }
    let mut out = BTreeSet::new();
    if let Ok(table) = text.parse::<toml::Table>() {
        walk(&toml::Value::Table(table), &mut out);
    }
    out
}

/// Names a validated readings value holds (robots, links, joints).
fn readings_names(readings: &Readings, out: &mut BTreeSet<String>) {
    for (name, model) in &readings.robots {
        out.insert(name.clone());
        if let Some(model) = model {
            out.insert(model.chain.base_link.clone());
            out.insert(model.chain.tip_link.clone());
            out.insert(model.name.clone());
            out.extend(model.chain.joints.iter().map(|j| j.name.clone()));
        }
    }
}

fn solve_stage(method: Method, levelled: bool) -> &'static str {
    match (method, levelled) {
        (Method::Paper, false) => "solve(paper)",
        (Method::Paper, true) => "solve(paper, assume_levelled)",
        (Method::Rigid, false) => "solve(rigid)",
        (Method::Rigid, true) => "solve(rigid, assume_levelled)",
        (Method::Ml, false) => "solve(ml)",
        (Method::Ml, true) => "solve(ml, assume_levelled)",
    }
}

/// Solves with every method, with and without `assume_levelled`, and checks each answer.
fn solve_all(readings: &Readings, names: &BTreeSet<String>, tally: &Tally) -> Result<(), String> {
    let mut names = names.clone();
    readings_names(readings, &mut names);
    for method in Method::ALL {
        for assume_levelled in [false, true] {
            let what = solve_stage(method, assume_levelled);
            stage(what);
            match solve(readings, method, &SolveOptions { assume_levelled }) {
                Ok(solution) => {
                    tally.add(match method {
                        Method::Paper => "solved paper",
                        Method::Rigid => "solved rigid",
                        Method::Ml => "solved ml",
                    });
                    stage("reports");
                    check_solution(what, &solution, readings, &names)?;
                }
                Err(e) => {
                    tally.add("solve refused");
                    one_line(what, &e.to_string())?;
                }
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Seeds
// ---------------------------------------------------------------------------

/// The hand-made seeds.
fn corpus() -> PathBuf {
    repo().join("tests/behaviour/fuzz_corpus")
}

/// One seed input: where it is (relative paths in it resolve against its folder) and its bytes.
#[derive(Debug)]
struct Seed {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl Seed {
    fn folder(&self) -> PathBuf {
        self.path.parent().map(Path::to_path_buf).unwrap_or_else(repo)
    }

    fn text(&self) -> String {
        String::from_utf8_lossy(&self.bytes).into_owned()
    }

    fn label(&self) -> String {
        self.path
            .strip_prefix(repo())
            .unwrap_or(&self.path)
            .display()
            .to_string()
    }
}

fn files_in(folder: &Path, extension: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(folder)
        .map(|entries| entries.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == extension));
    files.sort();
    files
}

fn load_seeds(paths: Vec<PathBuf>) -> Vec<Seed> {
    paths
        .into_iter()
        .map(|path| Seed {
            bytes: std::fs::read(&path).unwrap_or_else(|e| panic!("seed {}: {e}", path.display())),
            path,
        })
        .collect()
}

/// Shipped and hand-made seeds of one kind.
struct Seeds {
    shipped: Vec<Seed>,
    corpus: Vec<Seed>,
}

impl Seeds {
    fn pick(&self, source: &Source) -> Option<&Seed> {
        match source {
            Source::Shipped(i) => Some(i.get(&self.shipped)),
            Source::Corpus(i) => Some(i.get(&self.corpus)),
            Source::Generated(_) => None,
        }
    }

    fn all(&self) -> impl Iterator<Item = &Seed> {
        self.shipped.iter().chain(&self.corpus)
    }
}

fn readings_seeds() -> &'static Seeds {
    static SEEDS: OnceLock<Seeds> = OnceLock::new();
    SEEDS.get_or_init(|| Seeds {
        shipped: load_seeds(files_in(&repo().join("scenes/readings"), "json")),
        corpus: load_seeds(files_in(&corpus().join("readings"), "json")),
    })
}

fn scene_seeds() -> &'static Seeds {
    static SEEDS: OnceLock<Seeds> = OnceLock::new();
    SEEDS.get_or_init(|| Seeds {
        shipped: load_seeds(files_in(&repo().join("scenes"), "toml")),
        corpus: load_seeds(files_in(&corpus().join("scenes"), "toml")),
    })
}

fn urdf_seeds() -> &'static Seeds {
    static SEEDS: OnceLock<Seeds> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let mut robots: Vec<PathBuf> = std::fs::read_dir(repo().join("assets/robots"))
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok().map(|e| e.path().join("robot.urdf")))
                    .filter(|p| p.is_file())
                    .collect()
            })
            .unwrap_or_default();
        robots.sort();
        Seeds {
            shipped: load_seeds(robots),
            corpus: load_seeds(files_in(&corpus().join("urdf"), "urdf")),
        }
    })
}

/// Which seed a case starts from.
#[derive(Debug, Clone)]
enum Source {
    Shipped(Index),
    Corpus(Index),
    /// A generated seed (readings: synthetic tip readings of this seed).
    Generated(u64),
}

fn source(generated: bool) -> impl Strategy<Value = Source> {
    let g = u32::from(generated);
    prop_oneof![
        3 => any::<Index>().prop_map(Source::Shipped),
        2 => any::<Index>().prop_map(Source::Corpus),
        g => any::<u64>().prop_map(Source::Generated),
    ]
}

/// Synthetic tip readings (no URDF): 2 or 3 robots, 2 to 4 random contacts
/// each (sometimes repeated, so degenerate), exact tips and the truths.
fn synthetic_readings(seed: u64) -> String {
    let mut r = rng(seed);
    let robot_count = if uniform(&mut r, 0.0, 1.0) < 0.7 { 2 } else { 3 };
    let tilt = if uniform(&mut r, 0.0, 1.0) < 0.5 { 0.0 } else { 0.05 };
    let world_from_base: BTreeMap<String, Pose> = ["a", "b", "c"][..robot_count]
        .iter()
        .map(|name| (name.to_string(), random_pose(&mut r, 5.0, tilt)))
        .collect();
    let mut contacts = Vec::new();
    for name in world_from_base.keys() {
        let count = 2 + (uniform(&mut r, 0.0, 3.0) as usize);
        for k in 0..count {
            let reading = if k > 0 && uniform(&mut r, 0.0, 1.0) < 0.15 {
                contacts.last().map(|(_, reading): &(String, CupReading)| *reading)
            } else {
                None
            };
            let reading = reading.unwrap_or_else(|| {
                let slide_m = uniform(&mut r, -2.0, 2.0);
                if uniform(&mut r, 0.0, 1.0) < 0.3 {
                    CupReading::Slide { slide_m }
                } else {
                    CupReading::Rod {
                        slide_m,
                        rod_angle_rad: uniform(&mut r, -3.0, 3.0),
                        rod_length_m: uniform(&mut r, 0.2, 3.0),
                    }
                }
            });
            contacts.push((name.clone(), reading));
        }
    }
    let stand = if uniform(&mut r, 0.0, 1.0) < 0.5 {
        random_stand(&mut r)
    } else {
        Default::default()
    };
    let setup = Setup {
        world_from_stand: random_pose(&mut r, 3.0, tilt),
        world_from_base,
        stand,
        contacts,
    };
    serde_json::to_string_pretty(&setup.readings_file("a")).unwrap_or_default()
}

// ---------------------------------------------------------------------------
// Mutations shared by every kind: bytes
// ---------------------------------------------------------------------------

/// A textual mutation.
#[derive(Debug, Clone)]
enum ByteOp {
    Flip { at: Index, bit: u8 },
    Insert { at: Index, byte: u8 },
    Delete { at: Index, len: usize },
    Token { at: Index, token: Index },
    Truncate { at: Index },
    Repeat { at: Index, len: usize, times: usize },
}

fn byte_op() -> impl Strategy<Value = ByteOp> {
    prop_oneof![
        1 => (any::<Index>(), 0u8..8).prop_map(|(at, bit)| ByteOp::Flip { at, bit }),
        1 => (any::<Index>(), any::<u8>()).prop_map(|(at, byte)| ByteOp::Insert { at, byte }),
        1 => (any::<Index>(), 1usize..16).prop_map(|(at, len)| ByteOp::Delete { at, len }),
        3 => (any::<Index>(), any::<Index>()).prop_map(|(at, token)| ByteOp::Token { at, token }),
        1 => any::<Index>().prop_map(|at| ByteOp::Truncate { at }),
        1 => (any::<Index>(), 1usize..64, 2usize..50).prop_map(|(at, len, times)| ByteOp::Repeat { at, len, times }),
    ]
}

fn byte_ops() -> impl Strategy<Value = Vec<ByteOp>> {
    prop_oneof![3 => Just(Vec::new()), 1 => vec(byte_op(), 1..4)]
}

#[rustfmt::skip]
const JSON_TOKENS: &[&str] = &[
    "{", "}", "[", "]", "\"", ",", ":", "\\", "\\u0000", "\\ud800", "NaN", "-Infinity", "1e999", "-0.0", "1e-320",
    "null", "true", "\u{feff}", "\"\"", "[[[[[[[[[[[[[[[[", "// comment", "/* c */", "\n", "\r", "\u{0}",
    "\u{1b}[31m", "\"robot\": \"arm6\",", "\"meta\": {},", "\"tip_m\": [0, 0, 0],", "\"joints\": [],",
    "9999999999999999999999",
];
#[rustfmt::skip]
const TOML_TOKENS: &[&str] = &[
    "=", "[", "]", "[[", "]]", "\"", "\"\"\"", "'''", "#", "nan", "inf", "-inf", "-0.0", "1e999", "1e-320", "\n",
    "\n[[robots]]\n", "\n[[contacts]]\n", "\nseed = 2\n", "\nname = \"x\"\n", ".", "{", "}", ",", "\u{0}", "\r",
    "\\u0000", "\u{feff}", "1979-05-27T07:32:00Z", "0x10", "1_0", "\n[stand]\n", "a.b.c = 1\n",
];
#[rustfmt::skip]
const URDF_TOKENS: &[&str] = &[
    "<", ">", "&", "\"", "'", "/>", "</link>", "</joint>", "<link name=\"x\"/>", "<!--", "-->", "<![CDATA[", "]]>",
    "&amp;", "&#0;", "&#x110000;", "&bogus;", "\u{0}", "\u{feff}", "<?xml version=\"1.0\"?>", "nan", "1e308", "-",
    "<robot name=\"r\">", "</robot>", "\n", "\r", "=", " x=\"1\"", "<texture/>", "<mimic joint=\"joint_1\"/>",
];

fn apply_bytes(mut bytes: Vec<u8>, ops: &[ByteOp], tokens: &[&str]) -> Vec<u8> {
    for op in ops {
        let len = bytes.len();
        match op {
            ByteOp::Flip { at, bit } => {
                if len > 0 {
                    bytes[at.index(len)] ^= 1 << bit;
                }
            }
            ByteOp::Insert { at, byte } => bytes.insert(at.index(len + 1), *byte),
            ByteOp::Delete { at, len: n } => {
                if len > 0 {
                    let start = at.index(len);
                    bytes.drain(start..(start + n).min(len));
                }
            }
            ByteOp::Token { at, token } => {
                let token = token.get(tokens);
                let start = at.index(len + 1);
                bytes.splice(start..start, token.bytes());
            }
            ByteOp::Truncate { at } => bytes.truncate(at.index(len + 1)),
            ByteOp::Repeat { at, len: n, times } => {
                if len > 0 {
                    let start = at.index(len);
                    let piece: Vec<u8> = bytes[start..(start + n).min(len)].to_vec();
                    let copies: Vec<u8> = piece.iter().copied().cycle().take(piece.len() * times).collect();
                    bytes.splice(start..start, copies);
                }
            }
        }
    }
    bytes
}

// ---------------------------------------------------------------------------
// Values: edge numbers and hostile strings
// ---------------------------------------------------------------------------

#[rustfmt::skip]
const EDGE_F64: &[f64] = &[
    0.0, -0.0, 1.0, -1.0, 0.5, 3.0, 1e308, -1e308, f64::MAX, f64::MIN, f64::MIN_POSITIVE, 1e-320, -1e-320, 5e-324,
    1e-15, 1e-9, 1e-10, 0.1, 0.10000001, 100.0, 100.000001, -100.000001, 1000.0, 1000.0001, std::f64::consts::TAU,
    6.2831854, -6.2831854, 2.0 * std::f64::consts::TAU, 12.6, 1e9, 1e15, 9007199254740993.0, f64::NAN,
    f64::INFINITY, f64::NEG_INFINITY,
];

fn edge_f64() -> impl Strategy<Value = f64> {
    prop_oneof![4 => select(EDGE_F64), 1 => any::<f64>(), 2 => -10.0..10.0f64]
}

fn hostile_strings() -> Vec<String> {
    let mut out: Vec<String> = [
        "",
        " ",
        "arm6",
        "scara",
        "ur5e",
        "needle_tip",
        "base_link",
        "a",
        "_",
        "A1",
        "inf",
        "NaN",
        "nan",
        "null",
        "a b",
        "a\nb",
        "a\r\nb",
        "a\tb",
        "a\u{0}b",
        "\u{1b}[31mred\u{1b}[0m",
        "\u{7}",
        "\u{7f}",
        "\u{85}",
        "ärm",
        "日本",
        "😀",
        "\u{202e}evil",
        "a\u{2028}b",
        "a'b",
        "a\"b",
        "a\\b",
        "$(reboot)",
        "`id`",
        "a;b",
        "a&b",
        "<x>",
        "&amp;",
        "]]>",
        "--",
        "-a",
        "1arm",
        "a.b",
        "a/b",
        "../x",
        "/dev/null",
        ".",
        "..",
        "\u{feff}bom",
        "\u{fffd}",
        "%s%n",
        "{}",
        "rod",
        "slide",
        "ROD",
        "gaussian",
        "eq12",
        "basecal/readings@1",
        "arm6_from_scara",
        "error: forged\nerror: again",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    out.push("x".repeat(64));
    out.push("x".repeat(65));
    out.push("y".repeat(5000));
    out
}

fn hostile_string() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => select(hostile_strings()),
        2 => "[A-Za-z_][A-Za-z0-9_]{0,12}",
        1 => any::<String>(),
    ]
}

/// What a value may be changed into.
#[derive(Debug, Clone, Copy)]
enum Kind {
    Null,
    Bool,
    Zero,
    Text,
    EmptyArray,
    Array3,
    EmptyObject,
}

fn kind() -> impl Strategy<Value = Kind> {
    select(
        &[
            Kind::Null,
            Kind::Bool,
            Kind::Zero,
            Kind::Text,
            Kind::EmptyArray,
            Kind::Array3,
            Kind::EmptyObject,
        ][..],
    )
}

// ---------------------------------------------------------------------------
// The properties
// ---------------------------------------------------------------------------

/// Every seed unmutated, and generated extremes (huge arrays, deep nesting, long chains).
#[test]
fn fuzz_corpus_seeds_pass_every_oracle() {
    static TALLY: Tally = Tally::new();
    let started = Instant::now();
    let mut failures = Vec::new();
    let mut last = Instant::now();
    let mut slow = |label: &str| {
        if last.elapsed() > Duration::from_millis(500) {
            eprintln!(
                "fuzz_inputs::corpus: {label} took {:.1} s",
                last.elapsed().as_secs_f64()
            );
        }
        last = Instant::now();
    };
    for seed in readings_seeds().all() {
        let (bytes, folder) = (seed.bytes.clone(), seed.folder());
        let result = guarded(move || readings_pipeline(&bytes, &folder, &TALLY));
        if let Err(e) = with_input(result, &seed.label(), &seed.bytes) {
            failures.push(e);
        }
        slow(&seed.label());
    }
    for seed in scene_seeds().all() {
        let (bytes, folder) = (seed.bytes.clone(), seed.folder());
        let result = guarded(move || scene_pipeline(&bytes, &folder, 1, &TALLY));
        if let Err(e) = with_input(result, &seed.label(), &seed.bytes) {
            failures.push(e);
        }
        slow(&seed.label());
    }
    let dir = tempfile::tempdir().expect("temp dir");
    for (i, seed) in urdf_seeds().all().enumerate() {
        let path = dir.path().join(format!("seed-{i}.urdf"));
        std::fs::write(&path, &seed.bytes).expect("write");
        let result = guarded(move || urdf_pipeline(&path, "needle_tip", &TALLY));
        if let Err(e) = with_input(result, &seed.label(), &seed.bytes) {
            failures.push(e);
        }
        slow(&seed.label());
    }
    for (label, bytes, folder) in generated_readings() {
        let input = bytes.clone();
        let result = guarded(move || readings_pipeline(&bytes, &folder, &TALLY));
        if let Err(e) = with_input(result, &label, &input) {
            failures.push(e);
        }
        slow(&label);
    }
    for (label, bytes) in generated_scenes() {
        let input = bytes.clone();
        let folder = repo().join("scenes");
        let result = guarded(move || scene_pipeline(&bytes, &folder, 1, &TALLY));
        if let Err(e) = with_input(result, &label, &input) {
            failures.push(e);
        }
        slow(&label);
    }
    for (label, bytes) in generated_urdfs() {
        let path = dir.path().join("generated.urdf");
        std::fs::write(&path, &bytes).expect("write");
        let result = guarded(move || urdf_pipeline(&path, "needle_tip", &TALLY));
        if let Err(e) = with_input(result, &label, &bytes) {
            failures.push(e);
        }
        slow(&label);
    }
    eprintln!(
        "fuzz_inputs::corpus: every seed in {:.1} s; {}",
        started.elapsed().as_secs_f64(),
        TALLY.summary()
    );
    assert!(
        failures.is_empty(),
        "{} seeds fail:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}
