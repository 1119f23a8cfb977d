//! Scene files (TOML): structural mutations of the TOML tree, the scene
//! pipeline (validate, design, budget, fast readings, solve) and its property.

use super::*;

// ---------------------------------------------------------------------------
// TOML (scene) mutations
// ---------------------------------------------------------------------------

#[derive(Debug, Clone)]
pub(super) enum TomlNumber {
    Float(f64),
    Integer(i64),
    Raw(&'static str),
}

#[rustfmt::skip]
const TOML_RAW_VALUES: &[&str] = &[
    "1e999", "+nan", "-nan", "0x10", "0o7", "0b1", "1_000", "1e", ".5", "1.", "01", "1979-05-27T07:32:00Z",
    "07:32:00", "'''a\nb'''", "\"\"\"x\"\"\"", "[1, \"a\"]", "{}", "[[]]", "true", "\"\"", "9223372036854775808",
    "-9223372036854775809",
];

fn toml_number() -> impl Strategy<Value = TomlNumber> {
    prop_oneof![
        4 => edge_f64().prop_map(TomlNumber::Float),
        2 => prop_oneof![select(&[i64::MIN, i64::MAX, -1, 0, 1, 2, 7, 8, 64, 65, 512, 513, 1000, 1001, 1_000_000][..]), any::<i64>()]
            .prop_map(TomlNumber::Integer),
        1 => select(TOML_RAW_VALUES).prop_map(TomlNumber::Raw),
    ]
}

/// A mutation of a scene TOML document.
pub(super) type TomlOp = DocOp<TomlNumber>;

#[rustfmt::skip]
const SCENE_KEYS: &[&str] = &[
    "name", "seed", "reference", "teaching_error_m", "simulation", "robots", "stand", "needle", "sensors",
    "contacts", "design", "urdf", "tip_link", "world_from_base", "home_joints", "servo", "as_built", "xyz_m",
    "rpy_rad", "rpy_deg", "rail_travel_m", "rod_length_range_m", "rod_angle_range_rad", "rod_angle_range_deg",
    "cup", "friction", "rod_angle_deg", "sigma", "bias", "resolution", "seating_sigma_m", "target_e_tran_m", "dt_s",
    "press", "static_friction", "stick_speed_m_per_s",
];

pub(super) fn toml_op() -> impl Strategy<Value = TomlOp> {
    let key = prop_oneof![3 => select(SCENE_KEYS).prop_map(String::from), 1 => hostile_string()];
    doc_op(toml_number, key)
}

fn toml_paths(value: &toml::Value, path: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    out.push(path.clone());
    match value {
        toml::Value::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                path.push(Seg::Item(i));
                toml_paths(v, path, out);
                path.pop();
            }
        }
        toml::Value::Table(map) => {
            for (k, v) in map {
                path.push(Seg::Key(k.clone()));
                toml_paths(v, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn toml_at<'a>(value: &'a mut toml::Value, path: &[Seg]) -> Option<&'a mut toml::Value> {
    path.iter().try_fold(value, |v, seg| match (seg, v) {
        (Seg::Key(k), toml::Value::Table(map)) => map.get_mut(k.as_str()),
        (Seg::Item(i), toml::Value::Array(items)) => items.get_mut(*i),
        _ => None,
    })
}

fn pick_toml(value: &toml::Value, at: &Index, keep: impl Fn(&[Seg], &toml::Value) -> bool) -> Option<Vec<Seg>> {
    let mut all = Vec::new();
    toml_paths(value, &mut Vec::new(), &mut all);
    let mut root = value.clone();
    let matching: Vec<Vec<Seg>> = all
        .into_iter()
        .filter(|p| toml_at(&mut root, p).is_some_and(|v| keep(p, v)))
        .collect();
    (!matching.is_empty()).then(|| at.get(&matching).clone())
}

struct TomlRaw(Vec<(String, String)>);

impl TomlRaw {
    fn value(&mut self, raw: String) -> toml::Value {
        let key = format!("@@RAW{}@@", self.0.len());
        self.0.push((format!("\"{key}\""), raw));
        toml::Value::String(key)
    }

    fn number(&mut self, number: &TomlNumber) -> toml::Value {
        match number {
            TomlNumber::Float(v) => toml::Value::Float(*v),
            TomlNumber::Integer(v) => toml::Value::Integer(*v),
            TomlNumber::Raw(raw) => self.value(raw.to_string()),
        }
    }
}

fn toml_kind_value(kind: Kind, raw: &mut TomlRaw) -> toml::Value {
    match kind {
        Kind::Null => raw.value("1979-05-27T07:32:00Z".into()),
        Kind::Bool => toml::Value::Boolean(true),
        Kind::Zero => toml::Value::Integer(0),
        Kind::Text => toml::Value::String("1.0".into()),
        Kind::EmptyArray => toml::Value::Array(Vec::new()),
        Kind::Array3 => toml::Value::Array(vec![toml::Value::Float(0.0); 3]),
        Kind::EmptyObject => toml::Value::Table(Default::default()),
    }
}

fn is_toml_number(v: &toml::Value) -> bool {
    matches!(v, toml::Value::Float(_) | toml::Value::Integer(_))
}

fn apply_toml_op(doc: &mut toml::Value, op: &TomlOp, raw: &mut TomlRaw) {
    match op {
        TomlOp::Number { at, to } => {
            if let Some(p) = pick_toml(doc, at, |_, v| is_toml_number(v)) {
                let new = raw.number(to);
                if let Some(v) = toml_at(doc, &p) {
                    *v = new;
                }
            }
        }
        TomlOp::Scale { at, factor } => {
            if let Some(p) = pick_toml(doc, at, |_, v| is_toml_number(v))
                && let Some(v) = toml_at(doc, &p)
            {
                match v {
                    toml::Value::Float(x) => *x *= factor,
                    toml::Value::Integer(i) => *i = (*i as f64 * factor).round() as i64,
                    _ => {}
                }
            }
        }
        TomlOp::Text { at, to } => {
            if let Some(p) = pick_toml(doc, at, |_, v| v.is_str())
                && let Some(v) = toml_at(doc, &p)
            {
                *v = toml::Value::String(to.clone());
            }
        }
        TomlOp::DeleteKey { at } => {
            if let Some(mut p) = pick_toml(doc, at, |p, _| matches!(p.last(), Some(Seg::Key(_))))
                && let Some(Seg::Key(key)) = p.pop()
                && let Some(toml::Value::Table(map)) = toml_at(doc, &p)
            {
                map.remove(&key);
            }
        }
        TomlOp::AddKey { at, key, value } => {
            let new = raw.number(value);
            if let Some(p) = pick_toml(doc, at, |_, v| v.is_table())
                && let Some(toml::Value::Table(map)) = toml_at(doc, &p)
            {
                map.insert(key.clone(), new);
            }
        }
        TomlOp::DuplicateKey { at, key } => {
            if let Some(p) = pick_toml(doc, at, |_, v| v.as_table().is_some_and(|m| !m.is_empty()))
                && let Some(toml::Value::Table(map)) = toml_at(doc, &p)
            {
                let keys: Vec<String> = map.keys().cloned().collect();
                let dup = key.get(&keys).clone();
                let copy = map.get(&dup).cloned().unwrap_or(toml::Value::Boolean(false));
                let sentinel = format!("@@DUP{}@@", raw.0.len());
                let bare = !dup.is_empty() && dup.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                let written = if bare {
                    dup.clone()
                } else {
                    toml::Value::String(dup).to_string()
                };
                raw.0.push((format!("\"{sentinel}\""), written));
                map.insert(sentinel, copy);
            }
        }
        TomlOp::DuplicateElement { at, which, copies } => {
            if let Some(p) = pick_toml(doc, at, |_, v| v.as_array().is_some_and(|a| !a.is_empty()))
                && let Some(toml::Value::Array(items)) = toml_at(doc, &p)
            {
                let i = which.index(items.len());
                let item = items[i].clone();
                for _ in 0..*copies {
                    items.insert(i, item.clone());
                }
            }
        }
        TomlOp::RemoveElement { at, which } => {
            if let Some(p) = pick_toml(doc, at, |_, v| v.as_array().is_some_and(|a| !a.is_empty()))
                && let Some(toml::Value::Array(items)) = toml_at(doc, &p)
            {
                items.remove(which.index(items.len()));
            }
        }
        TomlOp::ChangeType { at, to } => {
            let new = toml_kind_value(*to, raw);
            if let Some(p) = pick_toml(doc, at, |p, _| !p.is_empty())
                && let Some(v) = toml_at(doc, &p)
            {
                *v = new;
            }
        }
        TomlOp::RenameRobot { at, to } => {
            let names: Vec<String> = doc
                .get("robots")
                .and_then(|r| r.as_array())
                .map(|robots| {
                    robots
                        .iter()
                        .filter_map(|r| r.get("name").and_then(|n| n.as_str()).map(String::from))
                        .collect()
                })
                .unwrap_or_default();
            if names.is_empty() {
                return;
            }
            let old = at.get(&names).clone();
            rename_toml(doc, &old, to);
        }
        TomlOp::Nest { at, depth } => {
            if let Some(p) = pick_toml(doc, at, |p, _| !p.is_empty())
                && let Some(v) = toml_at(doc, &p)
            {
                let mut nested = std::mem::replace(v, toml::Value::Boolean(false));
                for _ in 0..*depth {
                    nested = toml::Value::Array(vec![nested]);
                }
                *v = nested;
            }
        }
    }
}

/// Renames a robot: its `name`, `reference`, each contact's `robot`.
fn rename_toml(doc: &mut toml::Value, old: &str, new: &str) {
    let set = |v: Option<&mut toml::Value>| {
        if let Some(v) = v
            && v.as_str() == Some(old)
        {
            *v = toml::Value::String(new.to_string());
        }
    };
    if let Some(toml::Value::Table(map)) = Some(&mut *doc) {
        set(map.get_mut("reference"));
    }
    for list in ["robots", "contacts"] {
        let field = if list == "robots" { "name" } else { "robot" };
        if let Some(toml::Value::Array(items)) = doc.get_mut(list) {
            for item in items {
                set(item.get_mut(field));
            }
        }
    }
}

pub(super) fn mutate_toml(text: &str, ops: &[TomlOp]) -> String {
    if ops.is_empty() {
        return text.to_string();
    }
    let Ok(table) = text.trim_start_matches('\u{feff}').parse::<toml::Table>() else {
        return text.to_string();
    };
    let mut doc = toml::Value::Table(table);
    let mut raw = TomlRaw(Vec::new());
    for op in ops {
        apply_toml_op(&mut doc, op, &mut raw);
    }
    let Some(table) = doc.as_table() else {
        return text.to_string();
    };
    let Ok(mut out) = toml::to_string(table) else {
        return text.to_string();
    };
    for (sentinel, replacement) in raw.0 {
        out = out.replace(&sentinel, &replacement);
    }
    out
}

#[derive(Debug, Clone)]
struct SceneCase {
    source: Source,
    ops: Vec<TomlOp>,
    bytes: Vec<ByteOp>,
    seed: u64,
}

fn toml_ops() -> impl Strategy<Value = Vec<TomlOp>> {
    prop_oneof![1 => Just(Vec::new()), 4 => vec(toml_op(), 1..4)]
}

fn scene_case() -> impl Strategy<Value = SceneCase> {
    (source(false), toml_ops(), byte_ops(), any::<u64>()).prop_map(|(source, ops, bytes, seed)| SceneCase {
        source,
        ops,
        bytes,
        seed,
    })
}

impl SceneCase {
    fn build(&self) -> (Vec<u8>, PathBuf, String) {
        let seed = scene_seeds()
            .pick(&self.source)
            .unwrap_or_else(|| &scene_seeds().shipped[0]);
        let mutated = mutate_toml(&seed.text(), &self.ops);
        (
            apply_bytes(mutated.into_bytes(), &self.bytes, TOML_TOKENS),
            seed.folder(),
            seed.label(),
        )
    }
}

/// The scene oracle of one input: parse, validate, then the no-physics
/// studies (design checks, linear budget, fast readings solved by every method).
pub(super) fn scene_pipeline(bytes: &[u8], folder: &Path, seed: u64, tally: &'static Tally) -> Result<(), String> {
    use basecal::study::{budget, design, fast};
    let text = String::from_utf8_lossy(bytes);
    let path = folder.join("fuzz-case.toml");
    let mut names = toml_strings(&text);
    note_inputs(tally, &names);
    stage("parse_scene");
    let file = match basecal::scene::parse_scene(&text, &path) {
        Ok(file) => file,
        Err(e) => {
            tally.add("refused by parse_scene");
            return check_error("parse_scene", &e, "fuzz-case.toml");
        }
    };
    stage("scene::validate");
    let scene = match basecal::scene::validate(&file, &path) {
        Ok(scene) => scene,
        Err(e) => {
            tally.add("refused by scene::validate");
            return check_error("scene::validate", &e, "fuzz-case.toml");
        }
    };
    tally.add("valid scenes");
    for robot in &scene.robots {
        check_frame_name(&robot.name)
            .map_err(|e| format!("a validated scene holds the robot name {:?}: {e}", robot.name))?;
    }
    names.insert(scene.name.clone());

    stage("design::check_design");
    match design::check_design(&scene) {
        Ok(checks) => {
            tally.add("design checked");
            stage("design::to_text");
            check_text("design report", &design::to_text(&scene, &checks), &names)?;
        }
        Err(e) => one_line("design::check_design", &e.to_string())?,
    }
    stage("budget::linear_budget");
    match budget::linear_budget(&scene) {
        Ok(budgets) => {
            tally.add("budget computed");
            for b in &budgets {
                stage("budget::to_text");
                check_text("budget report", &budget::to_text(b), &names)?;
            }
        }
        Err(e) => one_line("budget::linear_budget", &e.to_string())?,
    }
    stage("fast::FastModel::new");
    let model = match fast::FastModel::new(&scene) {
        Ok(model) => model,
        Err(e) => return one_line("fast::FastModel::new", &e.to_string()),
    };
    let mut readings = model.template();
    stage("fast::FastModel::fill");
    if let Err(e) = model.fill(&scene, &mut rng(seed), &mut readings) {
        return one_line("fast::FastModel::fill", &e.to_string());
    }
    let finite = readings.contacts.iter().all(|c| {
        let stand = match c.reading {
            CupReading::Slide { slide_m } => vec![slide_m],
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => vec![slide_m, rod_angle_rad, rod_length_m],
        };
        let measured = match &c.measurement {
            basecal::readings::Measurement::Joints(q) => q.clone(),
            basecal::readings::Measurement::Tip(t) => t.to_vec(),
        };
        stand.iter().chain(&measured).all(|v| v.is_finite())
    });
    if !finite {
        return Err(format!(
            "fast readings of a valid scene hold non-finite values: {:?}",
            readings.contacts
        ));
    }
    tally.add("fast readings");
    solve_all(&readings, &names, tally)
}

#[test]
fn fuzz_scene_files() {
    static TALLY: Tally = Tally::new();
    fuzz("scenes", cases(), scene_case(), &TALLY, |case| {
        let (bytes, folder, label) = case.build();
        let input = bytes.clone();
        let seed = case.seed;
        TALLY.add("inputs");
        let result = guarded(move || scene_pipeline(&bytes, &folder, seed, &TALLY));
        with_input(result, &label, &input)
    });
}

/// Scenes too large to keep as files.
pub(super) fn generated_scenes() -> Vec<(String, Vec<u8>)> {
    let base = std::fs::read_to_string(repo().join("scenes/paper-exp1.toml")).unwrap_or_default();
    let mut out = vec![
        (
            "100 000 nested arrays".to_string(),
            format!("a = {}{}\n", "[".repeat(100_000), "]".repeat(100_000)).into_bytes(),
        ),
        (
            "100 000 nested inline tables".to_string(),
            format!("a = {}1{}\n", "{b=".repeat(100_000), "}".repeat(100_000)).into_bytes(),
        ),
        (
            "100 000 dotted keys".to_string(),
            format!("{} = 1\n", vec!["a"; 100_000].join(".")).into_bytes(),
        ),
    ];
    let contact = "\n[[contacts]]\nrobot = \"scara\"\ncup = \"rod\"\nslide_m = -2.6208\nrod_angle_rad = -0.682587743651032\nrod_length_m = 3.9999650989770936\n";
    out.push((
        "1001 contacts".to_string(),
        format!("{base}{}", contact.repeat(997)).into_bytes(),
    ));
    let slide = "\n[[contacts]]\nrobot = \"arm6\"\ncup = \"slide\"\nslide_m = 0.0\n";
    out.push((
        "200 contacts".to_string(),
        format!("{base}{}", slide.repeat(196)).into_bytes(),
    ));
    out.push((
        "a 1 MB string".to_string(),
        base.replace("name = \"paper-exp1\"", &format!("name = \"{}\"", "x".repeat(1 << 20)))
            .into_bytes(),
    ));
    out
}
