//! URDF files: mutations of attributes, names, joint types and elements, the
//! URDF pipeline (load, chain, FK, readings made for it) and its property.

use super::*;

// ---------------------------------------------------------------------------
// URDF mutations
// ---------------------------------------------------------------------------

/// An element located in a URDF text (byte offsets).
#[derive(Debug, Clone)]
struct Located {
    name: String,
    start: usize,
    head_end: usize,
    end: usize,
    self_closing: bool,
    attributes: Vec<(String, std::ops::Range<usize>)>,
}

/// Locates the elements of an XML text, as far as it is well formed (a
/// malformed rest is ignored); the ranges are of attribute values.
fn locate_elements(text: &str) -> Vec<Located> {
    let b = text.as_bytes();
    let find = |from: usize, pat: &str| text.get(from..).and_then(|rest| rest.find(pat)).map(|i| from + i);
    let mut out: Vec<Located> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    let mut i = 0;
    while let Some(lt) = find(i, "<") {
        let rest = &text[lt..];
        if rest.starts_with("<!--") {
            match find(lt + 4, "-->") {
                Some(e) => i = e + 3,
                None => break,
            }
        } else if rest.starts_with("<![CDATA[") {
            match find(lt, "]]>") {
                Some(e) => i = e + 3,
                None => break,
            }
        } else if rest.starts_with("<?") || rest.starts_with("<!") {
            match find(lt, ">") {
                Some(e) => i = e + 1,
                None => break,
            }
        } else if rest.starts_with("</") {
            let Some(e) = find(lt, ">") else { break };
            if let Some(index) = open.pop() {
                out[index].end = e + 1;
            }
            i = e + 1;
        } else {
            let mut j = lt + 1;
            while j < b.len() && !b[j].is_ascii_whitespace() && b[j] != b'/' && b[j] != b'>' {
                j += 1;
            }
            let name = text[lt + 1..j].to_string();
            let mut attributes = Vec::new();
            let mut closed = None;
            while j < b.len() {
                match b[j] {
                    c if c.is_ascii_whitespace() => j += 1,
                    b'/' if b.get(j + 1) == Some(&b'>') => {
                        closed = Some((true, j + 2));
                        break;
                    }
                    b'>' => {
                        closed = Some((false, j + 1));
                        break;
                    }
                    _ => {
                        let name_start = j;
                        while j < b.len() && b[j] != b'=' && !b[j].is_ascii_whitespace() && b[j] != b'>' {
                            j += 1;
                        }
                        let attribute = text[name_start..j].to_string();
                        while j < b.len() && b[j].is_ascii_whitespace() {
                            j += 1;
                        }
                        if b.get(j) != Some(&b'=') {
                            break;
                        }
                        j += 1;
                        while j < b.len() && b[j].is_ascii_whitespace() {
                            j += 1;
                        }
                        let Some(&quote) = b.get(j).filter(|q| **q == b'"' || **q == b'\'') else {
                            break;
                        };
                        let value_start = j + 1;
                        let Some(value_end) = text[value_start..].find(quote as char).map(|k| value_start + k) else {
                            break;
                        };
                        attributes.push((attribute, value_start..value_end));
                        j = value_end + 1;
                    }
                }
            }
            let Some((self_closing, head_end)) = closed else { break };
            out.push(Located {
                name,
                start: lt,
                head_end,
                end: if self_closing { head_end } else { text.len() },
                self_closing,
                attributes,
            });
            if !self_closing {
                open.push(out.len() - 1);
            }
            i = head_end;
        }
    }
    out
}

#[rustfmt::skip]
const URDF_NUMBERS: &[&str] = &[
    "0", "-0", "-0.0", "1e-320", "5e-324", "1e308", "-1e308", "1.7976931348623157e308", "nan", "NaN", "-nan", "inf",
    "-inf", "Infinity", "1e999", "", " ", "1 2", "1 2 3 4", "0x1", "1e", "--1", "+1", ".5", "5.", "1,5", "100",
    "100.0001", "-100.0001", "1e10", "1e6", "1e9", "1e-9", "3.14159265", "6.3", "-6.3", "0.0000001", "-1",
];

#[rustfmt::skip]
const JOINT_TYPES: &[&str] = &[
    "revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", "", "Revolute", "ball",
];

#[rustfmt::skip]
const URDF_SNIPPETS: &[&str] = &[
    "<mimic joint=\"joint_1\" multiplier=\"-1\" offset=\"0\"/>", "<texture/>",
    "<material name=\"tex\"><texture/></material>", "<material name=\"grey\"/>",
    "<material name=\"undefined_colour\"/>", "<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/>",
    "<limit lower=\"1\" upper=\"-1\"/>", "<origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>", "<origin xyz=\"nan 0 0\"/>",
    "<axis xyz=\"0 0 0\"/>", "<calibration rising=\"0.0\"/>", "<dynamics damping=\"nan\" friction=\"-1\"/>",
    "<safety_controller k_velocity=\"1\"/>", "<!-- a comment -->", "<![CDATA[ <x> & ]]>", "<?pi data?>",
    "<link name=\"extra\"/>", "<link name=\"base_link\"/>",
    "<joint name=\"j_extra\" type=\"fixed\"><parent link=\"base_link\"/><child link=\"extra\"/></joint>",
    "<joint name=\"j_loop\" type=\"fixed\"><parent link=\"needle_tip\"/><child link=\"base_link\"/></joint>",
    "<visual><geometry><mesh filename=\"package://x/y.stl\" scale=\"1 1 1\"/></geometry></visual>",
    "<collision><geometry><box size=\"nan 1 1\"/></geometry></collision>",
    "<collision><geometry><capsule radius=\"0.1\" length=\"0.2\"/></geometry></collision>",
    "<inertial><mass value=\"1\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"3\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>",
    "<gazebo reference=\"base_link\"><plugin name=\"p\" filename=\"x.so\"/></gazebo>",
    "<transmission name=\"t\"><type>transmission_interface/SimpleTransmission</type></transmission>",
    "<a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a><a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a></a>",
];

#[derive(Debug, Clone)]
pub(super) enum UrdfOp {
    Number { at: Index, which: Index, to: String },
    Scale { at: Index, which: Index, factor: f64 },
    SetAttribute { at: Index, to: String, escape: bool },
    DeleteAttribute { at: Index },
    RenameLink { at: Index, to: String, escape: bool },
    JointType { at: Index, to: &'static str },
    DeleteElement { at: Index },
    DuplicateElement { at: Index },
    Insert { at: Index, snippet: &'static str },
}

fn urdf_number() -> impl Strategy<Value = String> {
    prop_oneof![3 => select(URDF_NUMBERS).prop_map(String::from), 1 => edge_f64().prop_map(|v| format!("{v}"))]
}

pub(super) fn urdf_op() -> impl Strategy<Value = UrdfOp> {
    prop_oneof![
        6 => (any::<Index>(), any::<Index>(), urdf_number()).prop_map(|(at, which, to)| UrdfOp::Number { at, which, to }),
        4 => (any::<Index>(), any::<Index>(), scale_factor()).prop_map(|(at, which, factor)| UrdfOp::Scale { at, which, factor }),
        2 => (any::<Index>(), hostile_string(), prop_oneof![3 => Just(true), 1 => Just(false)])
            .prop_map(|(at, to, escape)| UrdfOp::SetAttribute { at, to, escape }),
        2 => any::<Index>().prop_map(|at| UrdfOp::DeleteAttribute { at }),
        2 => (any::<Index>(), hostile_string(), prop_oneof![4 => Just(true), 1 => Just(false)])
            .prop_map(|(at, to, escape)| UrdfOp::RenameLink { at, to, escape }),
        2 => (any::<Index>(), select(JOINT_TYPES)).prop_map(|(at, to)| UrdfOp::JointType { at, to }),
        2 => any::<Index>().prop_map(|at| UrdfOp::DeleteElement { at }),
        1 => any::<Index>().prop_map(|at| UrdfOp::DuplicateElement { at }),
        2 => (any::<Index>(), select(URDF_SNIPPETS)).prop_map(|(at, snippet)| UrdfOp::Insert { at, snippet }),
    ]
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

fn numeric_value(text: &str) -> bool {
    let mut words = text.split_whitespace().peekable();
    words.peek().is_some() && words.all(|w| w.parse::<f64>().is_ok())
}

pub(super) fn apply_urdf_op(text: &mut String, op: &UrdfOp) {
    let elements = locate_elements(text);
    let attributes: Vec<(usize, usize)> = elements
        .iter()
        .enumerate()
        .flat_map(|(e, el)| (0..el.attributes.len()).map(move |a| (e, a)))
        .collect();
    let range_of = |(e, a): (usize, usize)| elements[e].attributes[a].1.clone();
    // Elements other than the root.
    let inner: Vec<&Located> = elements.iter().skip(1).collect();
    match op {
        UrdfOp::Number { at, which, to } => {
            let numeric: Vec<std::ops::Range<usize>> = attributes
                .iter()
                .map(|&ea| range_of(ea))
                .filter(|r| numeric_value(&text[r.clone()]))
                .collect();
            if numeric.is_empty() {
                return;
            }
            let range = at.get(&numeric).clone();
            let mut words: Vec<String> = text[range.clone()].split_whitespace().map(String::from).collect();
            let k = which.index(words.len());
            words[k] = to.clone();
            text.replace_range(range, &words.join(" "));
        }
        UrdfOp::Scale { at, which, factor } => {
            let numeric: Vec<std::ops::Range<usize>> = attributes
                .iter()
                .map(|&ea| range_of(ea))
                .filter(|r| numeric_value(&text[r.clone()]))
                .collect();
            if numeric.is_empty() {
                return;
            }
            let range = at.get(&numeric).clone();
            let mut words: Vec<String> = text[range.clone()].split_whitespace().map(String::from).collect();
            let k = which.index(words.len());
            if let Ok(v) = words[k].parse::<f64>() {
                words[k] = format!("{}", v * factor);
            }
            text.replace_range(range, &words.join(" "));
        }
        UrdfOp::SetAttribute { at, to, escape } => {
            if attributes.is_empty() {
                return;
            }
            let range = range_of(*at.get(&attributes));
            text.replace_range(range, &if *escape { xml_escape(to) } else { to.clone() });
        }
        UrdfOp::DeleteAttribute { at } => {
            if attributes.is_empty() {
                return;
            }
            let (e, a) = *at.get(&attributes);
            let value = range_of((e, a));
            // From the space before the name to the closing quote.
            let name_len = elements[e].attributes[a].0.len();
            let start = text[..value.start]
                .rfind(&elements[e].attributes[a].0)
                .unwrap_or(value.start);
            let start = start.min(value.start.saturating_sub(name_len + 2));
            text.replace_range(start..(value.end + 1).min(text.len()), "");
        }
        UrdfOp::RenameLink { at, to, escape } => {
            let links: Vec<String> = elements
                .iter()
                .filter(|e| e.name == "link")
                .filter_map(|e| {
                    e.attributes
                        .iter()
                        .find(|(a, _)| a == "name")
                        .map(|(_, r)| text[r.clone()].to_string())
                })
                .collect();
            if links.is_empty() {
                return;
            }
            let old = at.get(&links).clone();
            let new = if *escape { xml_escape(to) } else { to.clone() };
            let mut ranges: Vec<std::ops::Range<usize>> = attributes
                .iter()
                .map(|&ea| range_of(ea))
                .filter(|r| text[r.clone()] == old)
                .collect();
            ranges.sort_by_key(|r| std::cmp::Reverse(r.start));
            for r in ranges {
                text.replace_range(r, &new);
            }
        }
        UrdfOp::JointType { at, to } => {
            let types: Vec<std::ops::Range<usize>> = elements
                .iter()
                .filter(|e| e.name == "joint")
                .filter_map(|e| e.attributes.iter().find(|(a, _)| a == "type").map(|(_, r)| r.clone()))
                .collect();
            if !types.is_empty() {
                text.replace_range(at.get(&types).clone(), to);
            }
        }
        UrdfOp::DeleteElement { at } => {
            if !inner.is_empty() {
                let e = at.get(&inner);
                text.replace_range(e.start..e.end, "");
            }
        }
        UrdfOp::DuplicateElement { at } => {
            if !inner.is_empty() {
                let e = at.get(&inner);
                let copy = text[e.start..e.end].to_string();
                text.insert_str(e.end, &copy);
            }
        }
        UrdfOp::Insert { at, snippet } => {
            if elements.is_empty() {
                text.push_str(snippet);
                return;
            }
            let e = at.get(&elements);
            let position = if e.self_closing { e.end } else { e.head_end };
            text.insert_str(position, snippet);
        }
    }
}

/// The tip link a URDF case asks for.
#[derive(Debug, Clone)]
pub(super) enum Tip {
    Needle,
    LinkOfFile(Index),
    Other(String),
}

#[derive(Debug, Clone)]
struct UrdfCase {
    source: Source,
    ops: Vec<UrdfOp>,
    bytes: Vec<ByteOp>,
    tip: Tip,
}

fn urdf_case() -> impl Strategy<Value = UrdfCase> {
    let tip = prop_oneof![
        8 => Just(Tip::Needle),
        2 => any::<Index>().prop_map(Tip::LinkOfFile),
        1 => hostile_string().prop_map(Tip::Other),
    ];
    (
        source(false),
        prop_oneof![1 => Just(Vec::new()), 4 => vec(urdf_op(), 1..4)],
        byte_ops(),
        tip,
    )
        .prop_map(|(source, ops, bytes, tip)| UrdfCase {
            source,
            ops,
            bytes,
            tip,
        })
}

impl UrdfCase {
    fn build(&self) -> (Vec<u8>, String, String) {
        let seeds = urdf_seeds();
        let seed = seeds.pick(&self.source).unwrap_or_else(|| &seeds.shipped[0]);
        let bytes = match (self.ops.is_empty(), String::from_utf8(seed.bytes.clone())) {
            (false, Ok(mut text)) => {
                for op in &self.ops {
                    apply_urdf_op(&mut text, op);
                }
                text.into_bytes()
            }
            _ => seed.bytes.clone(),
        };
        let bytes = apply_bytes(bytes, &self.bytes, URDF_TOKENS);
        let tip = match &self.tip {
            Tip::Needle => "needle_tip".to_string(),
            Tip::Other(s) => s.clone(),
            Tip::LinkOfFile(i) => {
                let text = String::from_utf8_lossy(&bytes);
                let links: Vec<String> = locate_elements(&text)
                    .iter()
                    .filter(|e| e.name == "link")
                    .filter_map(|e| {
                        e.attributes
                            .iter()
                            .find(|(a, _)| a == "name")
                            .map(|(_, r)| text[r.clone()].to_string())
                    })
                    .collect();
                if links.is_empty() {
                    "needle_tip".to_string()
                } else {
                    i.get(&links).clone()
                }
            }
        };
        (bytes, tip, seed.label())
    }
}

/// Every attribute value of a URDF text (and its words), and every word of
/// the text (element and attribute names), for the non-finite-word check.
pub(super) fn urdf_strings(text: &str) -> BTreeSet<String> {
    let mut out: BTreeSet<String> = text
        .split(|c: char| c.is_whitespace() || "<>=\"'/".contains(c))
        .filter(|w| !w.is_empty())
        .map(String::from)
        .collect();
    for e in locate_elements(text) {
        for (_, r) in &e.attributes {
            let value = &text[r.clone()];
            out.insert(value.to_string());
            out.extend(
                value
                    .split(|c: char| !(c.is_alphanumeric() || "_.+-".contains(c)))
                    .map(String::from),
            );
        }
    }
    out
}

/// Joint values inside the limits: at `fraction` of each range (infinite ranges as [-1, 1]).
fn joints_within(model: &basecal::robot::urdf::RobotModel, fraction: f64) -> Vec<f64> {
    model
        .chain
        .joints
        .iter()
        .map(|j| {
            let (lo, hi) = (
                if j.lower.is_finite() { j.lower } else { -1.0 },
                if j.upper.is_finite() { j.upper } else { 1.0 },
            );
            let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
            (lo + fraction * (hi - lo)).clamp(j.lower.min(j.upper), j.upper.max(j.lower))
        })
        .collect()
}

/// The URDF oracle of one file: load, FK and Jacobian at joints within the
/// limits, finite link data, and a readings file whose reference robot is
/// this URDF (its base link name reaches every report) solved by every method.
pub(super) fn urdf_pipeline(path: &Path, tip: &str, tally: &'static Tally) -> Result<(), String> {
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = String::from_utf8_lossy(&std::fs::read(path).unwrap_or_default()).into_owned();
    let mut names = urdf_strings(&text);
    names.insert(tip.to_string());
    note_inputs(tally, &names);
    stage("load_chain");
    let model = match basecal::robot::urdf::load_chain(path, tip) {
        Ok(model) => model,
        Err(e) => {
            tally.add("refused by load_chain");
            return check_error("load_chain", &e, &file_name);
        }
    };
    tally.add("loaded URDFs");
    names.insert(model.name.clone());
    stage("model numbers");
    // Every number finite, but joint limits: URDF 1.2 gives an omitted one
    // (and a continuous joint) an infinite limit.
    check_text(
        "the loaded model (Debug)",
        &format!("{:?}\n{:?}", model.chain.segments, model.links).replace('\n', " "),
        &names,
    )?;
    for joint in &model.chain.joints {
        let axis_ok = joint.axis.iter().all(|v| v.is_finite());
        if !axis_ok || joint.lower.is_nan() || joint.upper.is_nan() || joint.lower > joint.upper {
            return Err(format!("a loaded joint with a bad axis or limits: {joint:?}"));
        }
    }
    for fraction in [0.0, 0.5, 1.0, 0.3] {
        let q = joints_within(&model, fraction);
        stage("Chain::forward");
        match model.chain.forward(&q) {
            Ok(pose) if finite_pose(&pose) => {}
            Ok(pose) => return Err(format!("Chain::forward at {q:?} gives a non-finite pose {pose:?}")),
            Err(e) => one_line("Chain::forward", &e.to_string())?,
        }
        stage("Chain::position_jacobian");
        match model.chain.position_jacobian(&q) {
            Ok((tip, jacobian)) if tip.iter().chain(jacobian.iter()).all(|v| v.is_finite()) => {}
            Ok((tip, jacobian)) => return Err(format!("position_jacobian at {q:?}: {tip:?} {jacobian:?}")),
            Err(e) => one_line("Chain::position_jacobian", &e.to_string())?,
        }
    }

    // A readings file with this URDF as the reference robot's model.
    let seats = [
        serde_json::json!({"cup": "slide", "slide_m": 0.3}),
        serde_json::json!({"cup": "rod", "slide_m": 0.0, "rod_angle_rad": 0.4, "rod_length_m": 0.6}),
        serde_json::json!({"cup": "rod", "slide_m": 1.0, "rod_angle_rad": -0.7, "rod_length_m": 0.5}),
    ];
    let tips = [
        [1.3, 2.0, 0.5],
        [1.0 + 0.6 * 0.4f64.cos(), 2.0 + 0.6 * 0.4f64.sin(), 0.5],
        [2.0 + 0.5 * 0.7f64.cos(), 2.0 - 0.5 * 0.7f64.sin(), 0.5],
    ];
    let mut contacts = Vec::new();
    for (k, (seat, fraction)) in seats.iter().zip([0.25, 0.5, 0.75]).enumerate() {
        let mut c = seat.clone();
        c["robot"] = "ref".into();
        c["joints"] = serde_json::json!(joints_within(&model, fraction));
        contacts.push(c);
        let mut c = seat.clone();
        c["robot"] = "other".into();
        c["tip_m"] = serde_json::json!(tips[k]);
        contacts.push(c);
    }
    let doc = serde_json::json!({
        "format": "basecal/readings@1",
        "reference": "ref",
        "robots": { "ref": { "urdf": path.display().to_string(), "tip_link": tip }, "other": {} },
        "contacts": contacts,
    });
    let json = doc.to_string();
    let folder = path.parent().unwrap_or(Path::new("."));
    readings_pipeline(json.as_bytes(), folder, tally).map_err(|e| format!("{e}\n(readings made for this URDF: {json})"))
}

#[test]
fn fuzz_urdf_files() {
    static TALLY: Tally = Tally::new();
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("fuzz-case.urdf");
    fuzz("urdf", cases(), urdf_case(), &TALLY, |case| {
        let (bytes, tip, label) = case.build();
        std::fs::write(&path, &bytes).map_err(|e| format!("writing {}: {e}", path.display()))?;
        TALLY.add("inputs");
        let (p, t) = (path.clone(), tip.clone());
        let result = guarded(move || urdf_pipeline(&p, &t, &TALLY));
        with_input(result, &format!("{label}, tip {tip:?}"), &bytes)
    });
}

/// URDFs too large to keep as files.
pub(super) fn generated_urdfs() -> Vec<(String, Vec<u8>)> {
    let mut chain = String::from("<robot name=\"long\">\n<link name=\"base_link\"/>\n");
    for i in 0..2000 {
        let parent = if i == 0 {
            "base_link".to_string()
        } else {
            format!("l{i}")
        };
        let child = if i == 1999 {
            "needle_tip".to_string()
        } else {
            format!("l{}", i + 1)
        };
        let _ = writeln!(
            chain,
            "<joint name=\"j{i}\" type=\"revolute\"><origin xyz=\"0 0 0.01\" rpy=\"0 0.001 0\"/><parent link=\"{parent}\"/><child link=\"{child}\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n<link name=\"{child}\"/>"
        );
    }
    chain.push_str("</robot>\n");
    vec![
        ("a 2000-joint chain".to_string(), chain.into_bytes()),
        (
            "100 000 nested elements".to_string(),
            format!(
                "<robot name=\"r\">{}{}</robot>",
                "<a>".repeat(100_000),
                "</a>".repeat(100_000)
            )
            .into_bytes(),
        ),
        // Refused (at most 64 attributes); 5000 kept the old quadratic scan under a second.
        ("5000 attributes".to_string(), many_attributes(5000)),
    ]
}

/// A URDF whose root element has `n` attributes.
pub(super) fn many_attributes(n: usize) -> Vec<u8> {
    let attributes: Vec<String> = (0..n).map(|i| format!("a{i}=\"1\"")).collect();
    format!(
        "<robot name=\"r\" {}><link name=\"needle_tip\"/></robot>",
        attributes.join(" ")
    )
    .into_bytes()
}
