//! `--set KEY=VALUE` and `--vary KEY=V1,V2,...`: changes to a scene file's
//! keys made on the command line, applied to the parsed TOML before
//! validation, so every changed value is checked like one in the file.
//!
//! A key is a dotted path into the scene file: `sensors.joint.lambda`,
//! `stand.cup.friction`, `teaching_error_m`. An array of tables
//! (`robots`, `contacts`) is indexed by position (`contacts[2]`), by a
//! robot's name (`robots.ur5e`), or by `*`: every element that already has
//! the key (`contacts.*.rod_length_m` changes the rod-cup contacts only).
//! A value is read as TOML (`0.5`, `1e-5`, `true`, `"gaussian"`, `[1, 2]`);
//! anything that is not TOML is taken as a string (`model=gaussian`).

use crate::problem::{Problem, problem};
use std::fmt;
use std::path::Path;

use crate::error::{Error, Result};
use crate::scene::{PlanRanges, Scene, SceneFile, parse_scene, validate_with};

/// One `KEY=VALUE`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted key.
    pub key: String,
    /// The value as typed.
    pub raw: String,
    /// The value as TOML.
    pub value: toml::Value,
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.raw)
    }
}

/// One `KEY=V1,V2,...`: the values a sweep steps through.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The dotted key.
    pub key: String,
    /// The values, in order.
    pub values: Vec<Override>,
}

fn parse_value(raw: &str) -> toml::Value {
    match format!("v = {raw}").parse::<toml::Table>() {
        // One key only: a value cannot add keys of its own (its line breaks are refused).
        Ok(mut table) if table.len() == 1 => table
            .remove("v")
            .unwrap_or_else(|| toml::Value::String(raw.to_string())),
        _ => toml::Value::String(raw.to_string()),
    }
}

fn split_key_value<'a>(flag: &str, text: &'a str) -> std::result::Result<(&'a str, &'a str), String> {
    let shown = crate::names::text_escape(text);
    if text.contains(['\n', '\r', '\u{2028}', '\u{2029}']) {
        return Err(format!(
            "{flag} {shown}: the value has a line break; give KEY=VALUE on one line (a TOML value, or a string without line breaks)"
        ));
    }
    let Some((key, value)) = text.split_once('=') else {
        return Err(format!("{flag} {shown}: expected KEY=VALUE"));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        return Err(format!(
            "{flag} {shown}: the key '{}' is not a dotted path such as stand.cup.friction",
            crate::names::text_escape(key)
        ));
    }
    if value.trim().is_empty() {
        return Err(format!("{flag} {shown}: no value after '='"));
    }
    Ok((key, value.trim()))
}

impl Override {
    /// Parses `KEY=VALUE`; the error says what is wrong with the flag.
    pub fn parse(text: &str) -> std::result::Result<Override, Problem> {
        let (key, raw) = split_key_value("--set", text)?;
        Ok(Override {
            key: key.to_string(),
            raw: raw.to_string(),
            value: parse_value(raw),
        })
    }
}

impl Vary {
    /// Parses `KEY=V1,V2,...` (commas inside `[...]` do not split).
    pub fn parse(text: &str) -> std::result::Result<Vary, Problem> {
        let (key, list) = split_key_value("--vary", text)?;
        let mut values = Vec::new();
        let mut depth = 0i32;
        let mut start = 0;
        let bytes: Vec<char> = list.chars().collect();
        let mut push = |piece: &str| -> std::result::Result<(), Problem> {
            let piece = piece.trim();
            if piece.is_empty() {
                return Err(problem!(
                    "--vary {}: an empty value in the list",
                    crate::names::text_escape(text)
                ));
            }
            values.push(Override {
                key: key.to_string(),
                raw: piece.to_string(),
                value: parse_value(piece),
            });
            Ok(())
        };
        for (i, c) in bytes.iter().enumerate() {
            match c {
                '[' => depth += 1,
                ']' => depth -= 1,
                ',' if depth == 0 => {
                    push(&bytes[start..i].iter().collect::<String>())?;
                    start = i + 1;
                }
                _ => {}
            }
        }
        push(&bytes[start..].iter().collect::<String>())?;
        Ok(Vary {
            key: key.to_string(),
            values,
        })
    }
}

/// A path segment: a key, optionally followed by an index or `*`.
enum Selector<'a> {
    Key(&'a str),
    Index(&'a str, usize),
}

fn segments(key: &str) -> std::result::Result<Vec<Selector<'_>>, String> {
    key.split('.')
        .map(|segment| match segment.split_once('[') {
            Some((name, rest)) => {
                let index = rest
                    .strip_suffix(']')
                    .and_then(|i| i.parse::<usize>().ok())
                    .ok_or_else(|| format!("'{segment}' is not NAME[INDEX]"))?;
                Ok(Selector::Index(name, index))
            }
            None => Ok(Selector::Key(segment)),
        })
        .collect()
}

/// Sets `path` (the rest of a key) in `value`; returns how many places were set.
fn set_in(value: &mut toml::Value, path: &[Selector], new: &toml::Value) -> std::result::Result<usize, String> {
    let Some((first, rest)) = path.split_first() else {
        *value = new.clone();
        return Ok(1);
    };
    match first {
        Selector::Index(name, index) => {
            let table = value.as_table_mut().ok_or("not a table")?;
            let array = table
                .get_mut(*name)
                .and_then(toml::Value::as_array_mut)
                .ok_or_else(|| format!("'{name}' is not an array in the scene"))?;
            let length = array.len();
            let element = array
                .get_mut(*index)
                .ok_or_else(|| format!("{name}[{index}]: the scene has {length} {name}"))?;
            set_in(element, rest, new)
        }
        Selector::Key(name) => {
            if let toml::Value::Array(array) = value {
                // Select elements of an array of tables: `*` or a robot's name.
                let mut count = 0;
                let mut matched = false;
                for element in array.iter_mut() {
                    let selected = *name == "*" || element.get("name").and_then(toml::Value::as_str) == Some(*name);
                    if !selected {
                        continue;
                    }
                    matched = true;
                    // `*` sets a key of the elements in every element that
                    // has it (a slide contact gains no rod angle), and a key
                    // of a table inside them (`press`, `servo`) in every
                    // element that has the table: an inline table without
                    // the key gains it.
                    let required = if rest.len() > 1 { &rest[..rest.len() - 1] } else { rest };
                    if *name == "*" && !has_path(element, required) {
                        continue;
                    }
                    count += set_in(element, rest, new)?;
                }
                if !matched {
                    return Err(format!("no element named '{name}' (use an index [i], a name, or *)"));
                }
                return Ok(count);
            }
            let table = value
                .as_table_mut()
                .ok_or_else(|| format!("cannot set '{name}' inside a value"))?;
            if rest.is_empty() {
                table.insert((*name).to_string(), new.clone());
                return Ok(1);
            }
            let child = table
                .entry((*name).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set_in(child, rest, new)
        }
    }
}

fn has_path(value: &toml::Value, path: &[Selector]) -> bool {
    let mut current = value;
    for selector in path {
        let next = match selector {
            Selector::Key(name) => current.get(*name),
            Selector::Index(name, index) => current.get(*name).and_then(|a| a.get(*index)),
        };
        match next {
            Some(next) => current = next,
            None => return false,
        }
    }
    true
}

/// Applies the overrides, in order, to a parsed scene file's TOML.
pub fn apply(table: &mut toml::Table, overrides: &[Override], path: &Path) -> Result<()> {
    // Work on a copy: a failed override leaves the table as it was.
    let mut root = toml::Value::Table(table.clone());
    for item in overrides {
        let at = |message: String| Error::invalid(path, format!("--set {item}"), message);
        let selectors = segments(&item.key).map_err(at)?;
        let count = set_in(&mut root, &selectors, &item.value).map_err(at)?;
        if count == 0 {
            let last = item.key.rsplit('.').next().unwrap_or_default();
            return Err(at(format!("no element has the key '{last}'")));
        }
    }
    if let toml::Value::Table(done) = root {
        *table = done;
    }
    Ok(())
}

/// Loads a scene with overrides: the file is parsed and checked as written
/// first (errors name its lines), then changed and validated again (errors
/// name the `--set` that made the value).
pub fn load_scene_with(path: &Path, overrides: &[Override], ranges: PlanRanges) -> Result<Scene> {
    let text = crate::files::read_text(path, crate::files::Input::Scene)?;
    let file = parse_scene(&text, path)?;
    if overrides.is_empty() {
        return validate_with(&file, path, ranges);
    }
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| Error::invalid(path, "", e.message().to_string()))?;
    apply(&mut table, overrides, path)?;
    let listed = overrides.iter().map(ToString::to_string).collect::<Vec<_>>().join(" ");
    let changed: SceneFile = serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        Error::invalid(
            path,
            format!("--set {listed}"),
            format!("{key}: {}", e.inner().message().trim()),
        )
    })?;
    validate_with(&changed, path, ranges).map_err(|error| match error {
        Error::Invalid { path, field, message } => Error::Invalid {
            path,
            field,
            message: crate::names::text_escape(&format!("{message} (after --set {listed})")),
        },
        other => other,
    })
}

/// The SHA-256 (64 lowercase hex digits) of a scene's effective content:
/// the scene file's TOML with `overrides` applied, written back as TOML (so
/// comments and layout do not count, every value does), then the bytes of
/// each robot file the scene names (`scene`, loaded from the same file and
/// overrides). A sweep's rows carry it per case (`scene_sha256`): `merge` and
/// `sweep --resume` refuse rows of another scene with the same name.
pub fn scene_sha256(path: &Path, overrides: &[Override], scene: &Scene) -> Result<String> {
    use sha2::{Digest, Sha256};
    let text = crate::files::read_text(path, crate::files::Input::Scene)?;
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| Error::invalid(path, "", e.message().to_string()))?;
    apply(&mut table, overrides, path)?;
    let effective = toml::to_string(&table).map_err(|e| Error::invalid(path, "", e.to_string()))?;
    let mut hasher = Sha256::new();
    hasher.update((effective.len() as u64).to_le_bytes());
    hasher.update(effective.as_bytes());
    for file in scene.input_files().into_iter().skip(1) {
        let robot = crate::files::read_text(file, crate::files::Input::Urdf)?;
        hasher.update((robot.len() as u64).to_le_bytes());
        hasher.update(robot.as_bytes());
    }
    Ok(hasher
        .finalize()
        .iter()
        .fold(String::with_capacity(64), |mut hex, byte| {
            hex.push_str(&format!("{byte:02x}"));
            hex
        }))
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    #[test]
    fn values_parse_as_toml_or_string() {
        assert_eq!(Override::parse("a.b=0.5").unwrap().value, toml::Value::Float(0.5));
        assert_eq!(Override::parse("a=1e-5").unwrap().value, toml::Value::Float(1e-5));
        assert_eq!(Override::parse("a=3").unwrap().value, toml::Value::Integer(3));
        assert_eq!(
            Override::parse("a=gaussian").unwrap().value,
            toml::Value::String("gaussian".into())
        );
        assert!(Override::parse("a").unwrap_err().message.contains("expected KEY=VALUE"));
        assert!(Override::parse("a..b=1").unwrap_err().message.contains("dotted path"));
        assert!(Override::parse("a=").unwrap_err().message.contains("no value"));
    }

    #[test]
    fn vary_splits_outside_brackets() {
        let vary = Vary::parse("stand.x=[1, 2],[3, 4]").unwrap();
        assert_eq!(vary.values.len(), 2);
        assert_eq!(vary.values[1].raw, "[3, 4]");
        let vary = Vary::parse("k=0.1,0.5").unwrap();
        assert_eq!(vary.values[0].value, toml::Value::Float(0.1));
        assert!(Vary::parse("k=0.1,,0.5").unwrap_err().message.contains("empty value"));
    }

    #[test]
    fn keys_select_tables_arrays_names_and_wildcards() {
        let mut t = table(
            "[[robots]]\nname = \"a\"\nservo = { stiffness = 1.0 }\n[[robots]]\nname = \"b\"\nservo = { stiffness = 2.0 }\n\
             [[contacts]]\ncup = \"slide\"\n[[contacts]]\ncup = \"rod\"\nrod_length_m = 0.3\n",
        );
        let set = |t: &mut toml::Table, text: &str| apply(t, &[Override::parse(text).unwrap()], Path::new("s.toml"));
        set(&mut t, "robots.b.servo.stiffness=5").unwrap();
        set(&mut t, "robots[0].servo.damping=7").unwrap();
        set(&mut t, "contacts.*.rod_length_m=0.5").unwrap();
        set(&mut t, "sensors.joint.lambda=0.5").unwrap();
        let v = toml::Value::Table(t.clone());
        assert_eq!(v["robots"][1]["servo"]["stiffness"].as_integer(), Some(5));
        assert_eq!(v["robots"][0]["servo"]["damping"].as_integer(), Some(7));
        assert!(v["contacts"][0].get("rod_length_m").is_none());
        assert_eq!(v["contacts"][1]["rod_length_m"].as_float(), Some(0.5));
        assert_eq!(v["sensors"]["joint"]["lambda"].as_float(), Some(0.5));
        let error = set(&mut t, "robots.c.servo.stiffness=1").unwrap_err().to_string();
        assert!(
            error.contains("s.toml: --set robots.c.servo.stiffness=1: no element named 'c'"),
            "{error}"
        );
        let error = set(&mut t, "contacts[5].slide_m=1").unwrap_err().to_string();
        assert!(error.contains("contacts[5]: the scene has 2 contacts"), "{error}");
        let error = set(&mut t, "contacts.*.rod_angle_rad=1").unwrap_err().to_string();
        assert!(error.contains("no element has the key 'rod_angle_rad'"), "{error}");
        // A key inside an element's table is added where the table is.
        set(&mut t, "robots.*.servo.armature=2").unwrap();
        let v = toml::Value::Table(t.clone());
        assert_eq!(v["robots"][0]["servo"]["armature"].as_integer(), Some(2));
        assert_eq!(v["robots"][1]["servo"]["armature"].as_integer(), Some(2));
    }
}
