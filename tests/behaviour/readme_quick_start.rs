//! The README's quick start is what a newcomer pastes: its block holds an
//! episode on a shipped scene and the test command `.ci/run` ends with, and
//! the episode prints what the README's output block shows (numbers masked,
//! `…` any text, a `...` line any lines), run here through the built binary.

use crate::common::{basecal_stdout, repo};

/// The README's "Quick start" section, and the line it starts on.
fn quick_start() -> (String, usize) {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let start = readme
        .find("\n## Quick start\n")
        .expect("README.md has a '## Quick start' section")
        + 1;
    let end = readme[start + 1..]
        .find("\n## ")
        .map_or(readme.len(), |i| start + 1 + i);
    (readme[start..end].to_string(), readme[..start].lines().count() + 1)
}

/// The fenced blocks of `text` with their info strings, in order.
fn fenced_blocks(text: &str) -> Vec<(String, Vec<String>)> {
    let mut blocks = Vec::new();
    let mut current: Option<(String, Vec<String>)> = None;
    for line in text.lines() {
        match (line.strip_prefix("```"), current.take()) {
            (Some(_), Some(block)) => blocks.push(block),
            (Some(info), None) => current = Some((info.trim().to_string(), Vec::new())),
            (None, Some((info, mut lines))) => {
                lines.push(line.to_string());
                current = Some((info, lines));
            }
            (None, None) => {}
        }
    }
    assert!(current.is_none(), "an unclosed code block in the quick start");
    blocks
}

/// The block with this info string (the first one).
fn block<'a>(blocks: &'a [(String, Vec<String>)], info: &str) -> &'a [String] {
    &blocks
        .iter()
        .find(|(i, _)| i == info)
        .unwrap_or_else(|| panic!("the quick start has no ```{info} block"))
        .1
}

/// A shell block's commands as words, comments (` # ...`) left out.
fn commands(lines: &[String]) -> Vec<Vec<String>> {
    lines
        .iter()
        .map(|line| line.split(" #").next().unwrap_or_default())
        .filter(|line| !line.trim().is_empty() && !line.trim_start().starts_with('#'))
        .map(|line| line.split_whitespace().map(String::from).collect())
        .collect()
}

/// The test command `.ci/run` runs: its last command line.
fn ci_test_command() -> Vec<String> {
    let script = std::fs::read_to_string(repo().join(".ci/run")).unwrap();
    let last = script
        .lines()
        .map(str::trim)
        .rfind(|l| !l.is_empty() && !l.starts_with('#'))
        .expect(".ci/run has commands");
    last.split_whitespace().map(String::from).collect()
}

/// The quick start's episode scene, from its `cargo run --release -- run SCENE` line.
fn episode_scene(commands: &[Vec<String>]) -> String {
    let first = commands.first().expect("the quick start block has commands");
    let words: Vec<&str> = first.iter().map(String::as_str).collect();
    match words.as_slice() {
        ["cargo", "run", "--release", "--", "run", scene] => scene.to_string(),
        _ => panic!("the quick start's first command is not `cargo run --release -- run SCENE`: {first:?}"),
    }
}

/// A line with every number replaced by `#` (digits that end an identifier,
/// as in `arm6` or `paper-exp1`, stay) and runs of spaces made one.
fn masked(line: &str) -> String {
    let chars: Vec<char> = line.chars().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let after_word = i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_');
        let starts_number =
            !after_word && (c.is_ascii_digit() || (c == '-' && chars.get(i + 1).is_some_and(char::is_ascii_digit)));
        if starts_number {
            i += 1;
            while i < chars.len() {
                let d = chars[i];
                let exponent = (d == 'e' || d == 'E')
                    && (chars.get(i + 1).is_some_and(char::is_ascii_digit)
                        || (matches!(chars.get(i + 1), Some('-' | '+'))
                            && chars.get(i + 2).is_some_and(char::is_ascii_digit)));
                if d.is_ascii_digit() || (d == '.' && chars.get(i + 1).is_some_and(char::is_ascii_digit)) {
                    i += 1;
                } else if exponent {
                    i += 2;
                } else {
                    break;
                }
            }
            out.push('#');
        } else {
            out.push(c);
            i += 1;
        }
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Whether an output line has the form of a README line (`…` matches any text).
fn same_form(readme_line: &str, output_line: &str) -> bool {
    let pattern = masked(readme_line);
    let line = masked(output_line);
    let pieces: Vec<&str> = pattern.split('…').map(str::trim).collect();
    if pieces.len() == 1 {
        return pattern == line;
    }
    let mut rest = line.as_str();
    for (k, piece) in pieces.iter().enumerate() {
        let found = if k == 0 {
            rest.starts_with(piece).then_some(0)
        } else {
            rest.find(piece)
        };
        let Some(at) = found else { return false };
        rest = &rest[at + piece.len()..];
    }
    pieces.last().is_some_and(|p| p.is_empty()) || rest.is_empty()
}

/// Checks that `output` shows the README block's lines in order: consecutive
/// where the block's are, any lines where it has a `...` line.
fn check_form(readme_block: &[String], output: &str) -> Result<(), String> {
    let output: Vec<&str> = output.lines().collect();
    let mut at = 0;
    let mut skipping = false;
    for expected in readme_block {
        if expected.trim() == "..." {
            skipping = true;
            continue;
        }
        let found = if skipping {
            (at..output.len()).find(|&k| same_form(expected, output[k]))
        } else {
            (at < output.len() && same_form(expected, output[at])).then_some(at)
        };
        match found {
            Some(k) => at = k + 1,
            None => {
                return Err(format!(
                    "the README shows {expected:?}; the episode printed {:?} there",
                    output.get(at).copied().unwrap_or("(nothing more)")
                ));
            }
        }
        skipping = false;
    }
    Ok(())
}

#[test]
fn the_quick_start_block_is_the_episode_and_the_ci_test_command() {
    let (section, first_line) = quick_start();
    assert!(
        first_line <= 20,
        "the quick start starts on line {first_line} of README.md, not near its top"
    );
    let blocks = fenced_blocks(&section);
    let commands = commands(block(&blocks, "sh"));
    assert_eq!(commands.len(), 2, "the quick start block is two commands: {commands:?}");
    let scene = episode_scene(&commands);
    assert!(
        scene.starts_with("scenes/") && scene.ends_with(".toml") && repo().join(&scene).is_file(),
        "the quick start's episode runs {scene}, which is not a shipped scene"
    );
    assert_eq!(
        commands[1],
        ci_test_command(),
        "the quick start's test command is not the one .ci/run runs"
    );
}

#[test]
fn the_quick_start_episode_prints_what_the_readme_shows() {
    let (section, _) = quick_start();
    let blocks = fenced_blocks(&section);
    let scene = episode_scene(&commands(block(&blocks, "sh")));
    let output = basecal_stdout(&["run", &scene], &[]);
    if let Err(problem) = check_form(block(&blocks, "text"), &output) {
        panic!("{problem}\nthe episode printed:\n{output}");
    }
}

#[test]
fn the_form_check_masks_numbers_and_fails_on_other_text() {
    let readme = [
        "episode x (seed 1): 4 contacts, … s wall (…× real time)",
        "...",
        "method ml",
        "arm6_from_scara  (4 DOF)",
    ]
    .map(String::from);
    let good = "episode x (seed 2): 12 contacts, 0.5 s wall (13.1× real time)\nrow\nrow\nmethod ml\narm6_from_scara    (6 DOF)\n";
    assert_eq!(check_form(&readme, good), Ok(()));
    let renamed = good.replace("arm6_from_scara", "arm7_from_scara");
    assert!(check_form(&readme, &renamed).is_err());
    let not_consecutive = good.replace("method ml\n", "method ml\nextra\n");
    assert!(check_form(&readme, &not_consecutive).is_err());
    assert_eq!(
        masked("e_tran 0.0546 mm, e_rot 4.045e-6 rad, -3 at paper-exp1"),
        "e_tran # mm, e_rot # rad, # at paper-exp1"
    );
}
