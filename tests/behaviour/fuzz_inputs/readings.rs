//! Readings files (`basecal/readings@1` JSON): structural mutations of the
//! JSON tree, the readings pipeline (parse, validate, solve) and its property.

use super::*;

// ---------------------------------------------------------------------------
// JSON (readings) mutations
// ---------------------------------------------------------------------------

/// A number in JSON: a value, or a raw token JSON may or may not accept.
#[derive(Debug, Clone)]
pub(super) enum JsonNumber {
    Value(f64),
    Raw(&'static str),
}

#[rustfmt::skip]
const JSON_RAW_NUMBERS: &[&str] = &[
    "NaN", "Infinity", "-Infinity", "nan", "inf", "1e999", "-1e999", "1e-999", "18446744073709551616",
    "-9223372036854775809", "01", "1.", ".5", "+1", "0x10", "1e", "-", "--1", "1_000", "\"1.0\"", "true", "null",
    "[]", "{}", "1E+2", "-0",
];

fn json_number() -> impl Strategy<Value = JsonNumber> {
    prop_oneof![4 => edge_f64().prop_map(JsonNumber::Value), 1 => select(JSON_RAW_NUMBERS).prop_map(JsonNumber::Raw)]
}

/// A structural mutation of a document (a readings JSON, a scene TOML) whose
/// numbers are `N`; `at` picks the node among those it applies to.
#[derive(Debug, Clone)]
pub(super) enum DocOp<N> {
    Number { at: Index, to: N },
    Scale { at: Index, factor: f64 },
    Text { at: Index, to: String },
    DeleteKey { at: Index },
    AddKey { at: Index, key: String, value: N },
    DuplicateKey { at: Index, key: Index },
    DuplicateElement { at: Index, which: Index, copies: usize },
    RemoveElement { at: Index, which: Index },
    ChangeType { at: Index, to: Kind },
    RenameRobot { at: Index, to: String },
    Nest { at: Index, depth: usize },
}

/// A mutation of a readings JSON document.
pub(super) type JsonOp = DocOp<JsonNumber>;

#[rustfmt::skip]
const FIELD_NAMES: &[&str] = &[
    "format", "reference", "robots", "stand", "sigma", "contacts", "truth", "meta", "urdf", "tip_link", "robot",
    "cup", "slide_m", "rod_angle_rad", "rod_length_m", "joints", "tip_m", "tips_m", "joint_rad", "joint_relative",
    "seat_m", "xyz_m", "rpy_rad", "rpy_deg", "slide_cup_m", "rod_pivot_m", "rod_cup_rise_m",
];

fn field_name() -> impl Strategy<Value = String> {
    prop_oneof![3 => select(FIELD_NAMES).prop_map(String::from), 1 => hostile_string()]
}

pub(super) fn scale_factor() -> impl Strategy<Value = f64> {
    prop_oneof![3 => 0.999..1.001f64, 1 => Just(-1.0), 1 => 0.0..3.0f64, 1 => Just(0.0), 1 => Just(1e6), 1 => Just(1e-6)]
}

pub(super) fn nest_depth() -> impl Strategy<Value = usize> {
    prop_oneof![3 => 1usize..4, 1 => 100usize..140, 1 => 500usize..600]
}

/// A [`DocOp`]: its numbers drawn from `number()`, the keys it adds from `key`.
pub(super) fn doc_op<S>(
    number: fn() -> S,
    key: impl Strategy<Value = String> + 'static,
) -> impl Strategy<Value = DocOp<S::Value>>
where
    S: Strategy + 'static,
    S::Value: Clone + std::fmt::Debug,
{
    prop_oneof![
        5 => (any::<Index>(), number()).prop_map(|(at, to)| DocOp::Number { at, to }),
        4 => (any::<Index>(), scale_factor()).prop_map(|(at, factor)| DocOp::Scale { at, factor }),
        2 => (any::<Index>(), hostile_string()).prop_map(|(at, to)| DocOp::Text { at, to }),
        2 => any::<Index>().prop_map(|at| DocOp::DeleteKey { at }),
        1 => (any::<Index>(), key, number()).prop_map(|(at, key, value)| DocOp::AddKey { at, key, value }),
        1 => (any::<Index>(), any::<Index>()).prop_map(|(at, key)| DocOp::DuplicateKey { at, key }),
        2 => (any::<Index>(), any::<Index>(), 1usize..4).prop_map(|(at, which, copies)| DocOp::DuplicateElement { at, which, copies }),
        2 => (any::<Index>(), any::<Index>()).prop_map(|(at, which)| DocOp::RemoveElement { at, which }),
        2 => (any::<Index>(), kind()).prop_map(|(at, to)| DocOp::ChangeType { at, to }),
        2 => (any::<Index>(), hostile_string()).prop_map(|(at, to)| DocOp::RenameRobot { at, to }),
        1 => (any::<Index>(), nest_depth()).prop_map(|(at, depth)| DocOp::Nest { at, depth }),
    ]
}

pub(super) fn json_op() -> impl Strategy<Value = JsonOp> {
    doc_op(json_number, field_name())
}

#[derive(Debug, Clone)]
pub(super) enum Seg {
    Key(String),
    Item(usize),
}

fn json_paths(value: &Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    out.push(path.clone());
    match value {
        Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                path.push(Seg::Item(i));
                json_paths(v, path, out);
                path.pop();
            }
        }
        Value::Object(map) => {
            for (k, v) in map {
                path.push(Seg::Key(k.clone()));
                json_paths(v, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn json_at<'a>(value: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    path.iter().try_fold(value, |v, seg| match seg {
        Seg::Key(k) => v.get_mut(k.as_str()),
        Seg::Item(i) => v.get_mut(*i),
    })
}

/// The node paths matching `keep`, one picked by `at`.
fn pick_json(value: &Value, at: &Index, keep: impl Fn(&[Seg], &Value) -> bool) -> Option<Vec<Seg>> {
    let mut all = Vec::new();
    json_paths(value, &mut Vec::new(), &mut all);
    let mut root = value.clone();
    let matching: Vec<Vec<Seg>> = all
        .into_iter()
        .filter(|p| json_at(&mut root, p).is_some_and(|v| keep(p, v)))
        .collect();
    (!matching.is_empty()).then(|| at.get(&matching).clone())
}

/// Sentinel strings replaced by raw text after serialisation.
pub(super) struct Raw(Vec<(String, String)>);

impl Raw {
    fn value(&mut self, raw: String) -> Value {
        let key = format!("@@RAW{}@@", self.0.len());
        self.0.push((format!("\"{key}\""), raw));
        Value::String(key)
    }

    fn number(&mut self, number: &JsonNumber) -> Value {
        match number {
            JsonNumber::Value(v) => match serde_json::Number::from_f64(*v) {
                Some(n) => Value::Number(n),
                None => self.value(format!("{v}")),
            },
            JsonNumber::Raw(raw) => self.value(raw.to_string()),
        }
    }
}

fn kind_value(kind: Kind) -> Value {
    match kind {
        Kind::Null => Value::Null,
        Kind::Bool => Value::Bool(true),
        Kind::Zero => Value::from(0),
        Kind::Text => Value::String("1.0".into()),
        Kind::EmptyArray => Value::Array(Vec::new()),
        Kind::Array3 => serde_json::json!([0.0, 0.0, 0.0]),
        Kind::EmptyObject => Value::Object(Default::default()),
    }
}

fn apply_json_op(doc: &mut Value, op: &JsonOp, raw: &mut Raw) {
    let is_number = |_: &[Seg], v: &Value| v.is_number();
    match op {
        JsonOp::Number { at, to } => {
            if let Some(p) = pick_json(doc, at, is_number) {
                let new = raw.number(to);
                if let Some(v) = json_at(doc, &p) {
                    *v = new;
                }
            }
        }
        JsonOp::Scale { at, factor } => {
            if let Some(p) = pick_json(doc, at, is_number)
                && let Some(v) = json_at(doc, &p)
                && let Some(n) = v.as_f64().map(|x| x * factor).and_then(serde_json::Number::from_f64)
            {
                *v = Value::Number(n);
            }
        }
        JsonOp::Text { at, to } => {
            if let Some(p) = pick_json(doc, at, |_, v| v.is_string())
                && let Some(v) = json_at(doc, &p)
            {
                *v = Value::String(to.clone());
            }
        }
        JsonOp::DeleteKey { at } => {
            if let Some(mut p) = pick_json(doc, at, |p, _| matches!(p.last(), Some(Seg::Key(_))))
                && let Some(Seg::Key(key)) = p.pop()
                && let Some(Value::Object(map)) = json_at(doc, &p)
            {
                map.remove(&key);
            }
        }
        JsonOp::AddKey { at, key, value } => {
            let new = raw.number(value);
            if let Some(p) = pick_json(doc, at, |_, v| v.is_object())
                && let Some(Value::Object(map)) = json_at(doc, &p)
            {
                map.insert(key.clone(), new);
            }
        }
        JsonOp::DuplicateKey { at, key } => {
            if let Some(p) = pick_json(doc, at, |_, v| v.as_object().is_some_and(|m| !m.is_empty()))
                && let Some(Value::Object(map)) = json_at(doc, &p)
            {
                let keys: Vec<String> = map.keys().cloned().collect();
                let dup = key.get(&keys).clone();
                let copy = map.get(&dup).cloned().unwrap_or(Value::Null);
                let sentinel = format!("@@DUP{}@@", raw.0.len());
                raw.0.push((format!("\"{sentinel}\""), Value::String(dup).to_string()));
                map.insert(sentinel, copy);
            }
        }
        JsonOp::DuplicateElement { at, which, copies } => {
            if let Some(p) = pick_json(doc, at, |_, v| v.as_array().is_some_and(|a| !a.is_empty()))
                && let Some(Value::Array(items)) = json_at(doc, &p)
            {
                let i = which.index(items.len());
                let item = items[i].clone();
                for _ in 0..*copies {
                    items.insert(i, item.clone());
                }
            }
        }
        JsonOp::RemoveElement { at, which } => {
            if let Some(p) = pick_json(doc, at, |_, v| v.as_array().is_some_and(|a| !a.is_empty()))
                && let Some(Value::Array(items)) = json_at(doc, &p)
            {
                items.remove(which.index(items.len()));
            }
        }
        JsonOp::ChangeType { at, to } => {
            if let Some(p) = pick_json(doc, at, |p, _| !p.is_empty())
                && let Some(v) = json_at(doc, &p)
            {
                *v = kind_value(*to);
            }
        }
        JsonOp::RenameRobot { at, to } => {
            let names: Vec<String> = doc["robots"]
                .as_object()
                .map(|m| m.keys().cloned().collect())
                .unwrap_or_default();
            if names.is_empty() {
                return;
            }
            let old = at.get(&names).clone();
            rename_json(doc, &old, to);
        }
        JsonOp::Nest { at, depth } => {
            if let Some(p) = pick_json(doc, at, |p, _| !p.is_empty())
                && let Some(v) = json_at(doc, &p)
            {
                let mut nested = v.take();
                for _ in 0..*depth {
                    nested = Value::Array(vec![nested]);
                }
                *v = nested;
            }
        }
    }
}

/// Renames a robot everywhere: its `robots` key, `reference`, each contact's `robot`, the truth keys.
fn rename_json(doc: &mut Value, old: &str, new: &str) {
    fn strings(v: &mut Value, old: &str, new: &str) {
        match v {
            Value::String(s) if s == old => *s = new.to_string(),
            Value::Array(items) => items.iter_mut().for_each(|v| strings(v, old, new)),
            Value::Object(map) => map.values_mut().for_each(|v| strings(v, old, new)),
            _ => {}
        }
    }
    if let Some(map) = doc["robots"].as_object_mut()
        && let Some(entry) = map.remove(old)
    {
        map.insert(new.to_string(), entry);
    }
    if doc["reference"] == old {
        doc["reference"] = Value::String(new.to_string());
    }
    if let Some(contacts) = doc["contacts"].as_array_mut() {
        for c in contacts {
            if let Some(robot) = c.get_mut("robot") {
                strings(robot, old, new);
            }
        }
    }
    if let Some(map) = doc["truth"].as_object_mut() {
        let renamed: serde_json::Map<String, Value> = std::mem::take(map)
            .into_iter()
            .map(|(key, v)| {
                let key = match key.split_once("_from_") {
                    Some((a, b)) => format!(
                        "{}_from_{}",
                        if a == old { new } else { a },
                        if b == old { new } else { b }
                    ),
                    None => key,
                };
                (key, v)
            })
            .collect();
        *map = renamed;
    }
}

/// Applies the structural mutations (none: the text as it is) and serialises.
pub(super) fn mutate_json(text: &str, ops: &[JsonOp], pretty: bool) -> String {
    if ops.is_empty() {
        return text.to_string();
    }
    let Ok(mut doc) = serde_json::from_str::<Value>(text.trim_start_matches('\u{feff}')) else {
        return text.to_string();
    };
    let mut raw = Raw(Vec::new());
    for op in ops {
        apply_json_op(&mut doc, op, &mut raw);
    }
    let mut out = if pretty {
        serde_json::to_string_pretty(&doc)
    } else {
        serde_json::to_string(&doc)
    }
    .unwrap_or_default();
    // Deep values are dropped iteratively by serde_json; nothing else to free.
    for (sentinel, replacement) in raw.0 {
        out = out.replace(&sentinel, &replacement);
    }
    out
}

/// A readings case: a seed, structural mutations, textual ones.
#[derive(Debug, Clone)]
struct ReadingsCase {
    source: Source,
    ops: Vec<JsonOp>,
    pretty: bool,
    bytes: Vec<ByteOp>,
}

fn json_ops() -> impl Strategy<Value = Vec<JsonOp>> {
    prop_oneof![1 => Just(Vec::new()), 4 => vec(json_op(), 1..4)]
}

fn readings_case() -> impl Strategy<Value = ReadingsCase> {
    (source(true), json_ops(), any::<bool>(), byte_ops()).prop_map(|(source, ops, pretty, bytes)| ReadingsCase {
        source,
        ops,
        pretty,
        bytes,
    })
}

impl ReadingsCase {
    /// The mutated text, the folder its paths resolve against, and a label.
    fn build(&self) -> (Vec<u8>, PathBuf, String) {
        let seeds = readings_seeds();
        let (text, folder, label) = match (&self.source, seeds.pick(&self.source)) {
            (_, Some(seed)) => (seed.text(), seed.folder(), seed.label()),
            (Source::Generated(s), None) => (
                synthetic_readings(*s),
                repo().join("scenes/readings"),
                format!("synthetic {s}"),
            ),
            _ => unreachable!("a seed or a generated source"),
        };
        let mutated = mutate_json(&text, &self.ops, self.pretty);
        let bytes = apply_bytes(mutated.into_bytes(), &self.bytes, JSON_TOKENS);
        (bytes, folder, label)
    }
}

/// The readings oracle of one input: parse, validate, solve with every method, report.
pub(super) fn readings_pipeline(bytes: &[u8], folder: &Path, tally: &'static Tally) -> Result<(), String> {
    let text = String::from_utf8_lossy(bytes);
    let path = folder.join("fuzz-case.json");
    let strings = json_strings(&text);
    note_inputs(tally, &strings);
    stage("parse_readings");
    let file = match parse_readings(&text, &path) {
        Ok(file) => file,
        Err(e) => {
            tally.add("refused by parse_readings");
            return check_error("parse_readings", &e, "fuzz-case.json");
        }
    };
    stage("Readings::from_file");
    let readings = match Readings::from_file(&file, &path, folder) {
        Ok(readings) => readings,
        Err(e) => {
            tally.add("refused by Readings::from_file");
            return check_error("Readings::from_file", &e, "fuzz-case.json");
        }
    };
    tally.add("valid readings");
    for name in readings.robots.keys() {
        check_frame_name(name).map_err(|e| format!("validated readings hold the robot name {name:?}: {e}"))?;
    }
    solve_all(&readings, &strings, tally)
}

#[test]
fn fuzz_readings_files() {
    static TALLY: Tally = Tally::new();
    fuzz("readings", cases(), readings_case(), &TALLY, |case| {
        let (bytes, folder, label) = case.build();
        let input = bytes.clone();
        TALLY.add("inputs");
        let result = guarded(move || readings_pipeline(&bytes, &folder, &TALLY));
        with_input(result, &label, &input)
    });
}

/// Readings too large to keep as files.
pub(super) fn generated_readings() -> Vec<(String, Vec<u8>, PathBuf)> {
    let folder = repo().join("scenes/readings");
    let base = std::fs::read_to_string(folder.join("paper-exp1.json")).unwrap_or_default();
    let mut out = Vec::new();
    let mut doc: Value = serde_json::from_str(&base).unwrap_or_default();
    doc["contacts"][0]["joints"] = Value::Array(vec![Value::from(0.0); 100_000]);
    out.push((
        "100 000 joint values".to_string(),
        doc.to_string().into_bytes(),
        folder.clone(),
    ));
    let contact = r#"{"robot":"a","cup":"slide","slide_m":0.5,"tip_m":[0.5,0,0]}"#;
    let many = |n: usize| {
        let mut text =
            String::from(r#"{"format":"basecal/readings@1","reference":"a","robots":{"a":{},"b":{}},"contacts":["#);
        text.push_str(&vec![contact; n].join(","));
        text.push_str(r#",{"robot":"b","cup":"slide","slide_m":0,"tip_m":[1,0,0]},{"robot":"b","cup":"slide","slide_m":1,"tip_m":[2,0,0]}]}"#);
        text.into_bytes()
    };
    out.push(("100 001 contacts".to_string(), many(100_001), folder.clone()));
    // A valid 6-DOF file with 5000 contacts per robot.
    let mut r = rng(5);
    let mut contacts = Vec::new();
    for robot in ["a", "b"] {
        for _ in 0..5000 {
            let (s, th, l) = (
                uniform(&mut r, -1.0, 1.0),
                uniform(&mut r, -3.0, 3.0),
                uniform(&mut r, 0.2, 1.0),
            );
            let tip = [
                s + l * th.cos() + 1.0,
                l * th.sin() + if robot == "a" { 0.0 } else { 1.0 },
                0.2,
            ];
            contacts.push(serde_json::json!({"robot": robot, "cup": "rod", "slide_m": s, "rod_angle_rad": th, "rod_length_m": l, "tip_m": tip}));
        }
    }
    let doc = serde_json::json!({"format": "basecal/readings@1", "reference": "a", "robots": {"a": {}, "b": {}}, "contacts": contacts});
    out.push((
        "10 000 tip contacts".to_string(),
        doc.to_string().into_bytes(),
        folder.clone(),
    ));
    out.push((
        "100 000 nested arrays".to_string(),
        format!("{}{}", "[".repeat(100_000), "]".repeat(100_000)).into_bytes(),
        folder.clone(),
    ));
    let mut doc: Value = serde_json::from_str(&base).unwrap_or_default();
    if let Some(map) = doc.as_object_mut() {
        map.remove("meta");
    }
    let text = doc.to_string();
    let deep_meta = format!(
        "{},\"meta\": {}1{}}}",
        text.trim_end_matches('}'),
        "{\"a\":".repeat(100_000),
        "}".repeat(100_000)
    );
    out.push((
        "100 000 nested objects in meta".to_string(),
        deep_meta.into_bytes(),
        folder,
    ));
    out
}
