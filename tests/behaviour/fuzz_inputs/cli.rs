//! The command line: every subcommand with mutated input files, bad flag
//! values and junk arguments, run as a process in a sandbox.

use super::*;

// ---------------------------------------------------------------------------
// The command line
// ---------------------------------------------------------------------------

/// An input file argument: a seed as it is, a mutated seed, or a special path.
#[derive(Debug, Clone)]
enum FileArg<M> {
    Seed(Source),
    Mutated(Source, M),
    Special(&'static str),
}

fn file_arg<M: std::fmt::Debug + Clone>(
    mutation: impl Strategy<Value = M>,
    specials: &'static [&'static str],
) -> impl Strategy<Value = FileArg<M>> {
    prop_oneof![
        4 => source(false).prop_map(FileArg::Seed),
        4 => (source(false), mutation).prop_map(|(s, m)| FileArg::Mutated(s, m)),
        1 => select(specials).prop_map(FileArg::Special),
    ]
}

#[rustfmt::skip]
const SOLVE_SPECIALS: &[&str] = &[
    "missing.json", "scenes", "", "scenes/paper-exp1.toml", "assets/robots/ur5e/robot.urdf",
];
#[rustfmt::skip]
const SCENE_SPECIALS: &[&str] = &[
    "missing.toml", "scenes", "", "scenes/readings/paper-exp1.json", "assets/robots/ur5e/robot.urdf",
];
const URDF_SPECIALS: &[&str] = &["missing.urdf", "assets/robots", "", "scenes/paper-exp1.toml"];

type ReadingsMut = (Vec<JsonOp>, bool, Vec<ByteOp>);
type SceneMut = (Vec<TomlOp>, Vec<ByteOp>);
type UrdfMut = (Vec<UrdfOp>, Vec<ByteOp>);

fn readings_mut() -> impl Strategy<Value = ReadingsMut> {
    (vec(json_op(), 1..4), any::<bool>(), byte_ops())
}

fn scene_mut() -> impl Strategy<Value = SceneMut> {
    (vec(toml_op(), 1..4), byte_ops())
}

fn urdf_mut() -> impl Strategy<Value = UrdfMut> {
    (vec(urdf_op(), 1..4), byte_ops())
}

/// `--physics` of `budget`.
#[derive(Debug, Clone)]
enum Physics {
    Off,
    /// One episode per source (on a seed scene without `simulation.*` overrides).
    One,
    Value(&'static str),
}

/// An input of `merge`.
#[derive(Debug, Clone)]
enum MergeInput {
    Shard(Index),
    Mutated(Index, Vec<CsvOp>, Vec<ByteOp>),
    Special(&'static str),
}

#[derive(Debug, Clone)]
enum CsvOp {
    DeleteLine(Index),
    DuplicateLine(Index),
    Cell { line: Index, cell: Index, to: &'static str },
}

#[rustfmt::skip]
const CSV_CELLS: &[&str] = &[
    "", "nan", "NaN", "inf", "-inf", "1e308", "-0", "x", "\"", "\"a,b\"", "999999999999", "-1", "1000000", "0",
    "ml",
];

#[derive(Debug, Clone)]
enum CliCommand {
    Solve(FileArg<ReadingsMut>),
    Fk {
        urdf: FileArg<UrdfMut>,
        tip: Option<String>,
        joints: Vec<String>,
    },
    Run(FileArg<SceneMut>),
    Sweep(FileArg<SceneMut>),
    Budget(FileArg<SceneMut>, Physics),
    Design(FileArg<SceneMut>),
    Merge(Vec<MergeInput>),
}

/// An argument that belongs to no flag set.
#[derive(Debug, Clone)]
enum Junk {
    Text(&'static str),
    NotUtf8,
}

#[derive(Debug, Clone)]
struct CliCase {
    command: CliCommand,
    /// Flags (each with its value), in order.
    flags: Vec<Vec<String>>,
    /// Where among the flags the positional argument goes.
    position: Index,
    junk: Vec<(Index, Junk)>,
}

#[rustfmt::skip]
const BAD_NUMBERS: &[&str] = &[
    "0", "-1", "-0", "nan", "inf", "", "1e3", "1.5", "99999999999999999999999", "18446744073709551616", " 1", "+1",
    "0x10",
];
const METHODS: &[&str] = &["paper", "rigid", "ml", "ML", "", "bogus", "ml,rigid", "-1"];
const FORMATS: &[&str] = &["text", "urdf", "ros2", "json", "", "x"];
#[rustfmt::skip]
const SHARDS: &[&str] = &[
    "1/2", "2/2", "0/2", "3/2", "1/0", "0/0", "1/1", "a/b", "-1/2", "1/-2", "1/99999999999999999999", "1/2/3", "/",
    "1/", "2/1000000", "",
];
#[rustfmt::skip]
const OUTPUTS: &[&str] = &[
    "out.csv", "out.svg", "out.rrd", "readings.json", "out/x.csv", "", ".", "scenes", "scenes/paper-exp1.toml",
    "scenes/readings/paper-exp1.json", "x\ny.csv", "-", "assets",
];
#[rustfmt::skip]
const SET_KEYS: &[&str] = &[
    "seed", "teaching_error_m", "name", "reference", "simulation.dt_s", "simulation.solver_iterations",
    "simulation.watchdog_s", "stand.cup.friction", "stand.cup.static_friction", "stand.cup.stick_speed_m_per_s",
    "stand.cup.half_angle_deg", "stand.cup.rim_radius_m",
    "stand.cup.segments", "stand.rail_travel_m", "stand.rod_length_range_m", "stand.rod_angle_range_deg",
    "stand.slide_cup_m", "stand.rod_cup_rise_m", "stand.world_from_stand.xyz_m", "needle.tip_radius_m",
    "sensors.joint.lambda", "sensors.joint.model", "sensors.joint.sigma", "sensors.angle.sigma",
    "sensors.laser.sigma", "sensors.displacement.resolution", "sensors.laser.bias", "robots.arm6.servo.stiffness",
    "robots.ur5e.servo.stiffness", "robots.scara.home_joints", "robots.*.name", "robots.*.urdf",
    "robots.*.tip_link", "robots[0].as_built.joint_zero_error", "contacts.*.rod_length_m", "contacts.*.slide_m",
    "contacts.*.rod_angle_rad", "contacts[0].robot", "contacts[2].cup", "contacts[99].slide_m",
    "contacts[-1].slide_m", "design.seating_sigma_m", "design.target_e_tran_m", "design.target_e_rot_rad",
    "design.min_singular_value_m", "design.min_joint_margin", "", ".", "a..b", "unknown.key", "robots.nope.x",
    "stand", "contacts", "robots.*", "=", "contacts.*",
];
#[rustfmt::skip]
const SET_VALUES: &[&str] = &[
    "0", "1", "-1", "0.5", "1e-5", "1e308", "-0.0", "1e-320", "nan", "inf", "-inf", "true", "\"gaussian\"",
    "gaussian", "eq12", "[1, 2]", "[]", "{}", "\"\"", "'x'", "1979-05-27", "\"a\\nb\"", "a\nb", "[0.0, 0.0, 0.0]",
    "1000", "0.01", "\u{1b}[31m", "2", "0.3", "=", ",", "1,2",
];
#[rustfmt::skip]
const JUNK: &[&str] = &[
    "--bogus", "-x", "--", "-", "---", "--method=", "--=x", "--json=1", "-h", "--help", "--version", "", " ",
    "\u{202e}", "--format", "--trials", "--set", "=", "a=b", "--seed=-1", "--jobs=0", "--fast", "--force", "-1",
    "nan",
];
#[rustfmt::skip]
const FK_TIPS: &[&str] = &[
    "needle_tip", "base_link", "tool0", "flange", "", "nope", "needle_tip\n", "-1",
];
const FK_JOINTS: &[&str] = &[
    "0", "0.1", "-1.57", "1.57", "-1e-3", "-.5", "nan", "inf", "1e308", "", "--", "x", "-x", "--tip", "3.2", "100",
    "-0", "1e-320", "0.05", "-0.05",
];

fn flag(name: &'static str, values: impl Strategy<Value = String>) -> impl Strategy<Value = Vec<String>> {
    values.prop_map(move |v| vec![name.to_string(), v])
}

fn pool(values: &'static [&'static str]) -> impl Strategy<Value = String> {
    select(values).prop_map(String::from)
}

fn count_value(valid: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop_oneof![4 => pool(valid), 1 => pool(BAD_NUMBERS)]
}

/// A method, mostly a valid one.
fn method() -> impl Strategy<Value = String> {
    prop_oneof![4 => pool(&["paper", "rigid", "ml"]), 1 => pool(METHODS)]
}

/// An output format, mostly a valid one.
fn format() -> impl Strategy<Value = String> {
    prop_oneof![4 => pool(&["text", "urdf", "ros2"]), 1 => pool(FORMATS)]
}

/// `--set` values that apply to the shipped scenes.
#[rustfmt::skip]
const GOOD_SETS: &[&str] = &[
    "sensors.joint.lambda=0.3", "stand.cup.friction=0.3", "seed=3", "teaching_error_m=0.001",
    "design.seating_sigma_m=1e-5", "contacts.*.rod_length_m=0.6", "sensors.angle.sigma=1e-5",
    "design.target_e_tran_m=0.003", "sensors.joint.model=gaussian", "sensors.joint.sigma=1e-5",
    "needle.tip_radius_m=0.001", "design.min_joint_margin=0", "sensors.laser.resolution=1e-4",
];

fn set_value() -> impl Strategy<Value = String> {
    prop_oneof![
        2 => pool(GOOD_SETS),
        3 => (pool(SET_KEYS), pool(SET_VALUES)).prop_map(|(k, v)| format!("{k}={v}")),
    ]
}

fn vary_value() -> impl Strategy<Value = String> {
    (pool(SET_KEYS), vec(pool(SET_VALUES), 1..5)).prop_map(|(k, v)| format!("{k}={}", v.join(",")))
}

fn output_flag(name: &'static str) -> impl Strategy<Value = Vec<String>> {
    flag(name, pool(OUTPUTS))
}

fn switch(name: &'static str) -> impl Strategy<Value = Vec<String>> {
    Just(vec![name.to_string()])
}

fn cli_case() -> impl Strategy<Value = CliCase> {
    let solve = (
        file_arg(readings_mut(), SOLVE_SPECIALS).prop_map(CliCommand::Solve),
        vec(
            prop_oneof![
                flag("--method", method()),
                switch("--json"),
                flag("--format", format()),
                switch("--assume-levelled"),
            ],
            0..4,
        ),
    );
    let fk = (
        (
            file_arg(urdf_mut(), URDF_SPECIALS),
            prop::option::weighted(0.9, pool(FK_TIPS)),
            prop_oneof![
                3 => vec((-0.05..0.05f64).prop_map(|v| format!("{v:.4}")), 4..7),
                1 => vec(pool(FK_JOINTS), 0..9),
            ],
        )
            .prop_map(|(urdf, tip, joints)| CliCommand::Fk { urdf, tip, joints }),
        Just(Vec::new()),
    );
    let seed = prop_oneof![
        pool(&["0", "1", "7", "18446744073709551615"]),
        pool(BAD_NUMBERS),
        any::<u64>().prop_map(|s| s.to_string())
    ];
    let run = (
        file_arg(scene_mut(), SCENE_SPECIALS).prop_map(CliCommand::Run),
        vec(
            prop_oneof![
                flag("--seed", seed),
                output_flag("--readings"),
                flag("--method", method()),
                output_flag("--rrd"),
                switch("--force"),
            ],
            0..4,
        ),
    );
    let sweep = (
        file_arg(scene_mut(), SCENE_SPECIALS).prop_map(CliCommand::Sweep),
        vec(
            prop_oneof![
                flag("--trials", count_value(&["1", "2", "3", "10"])),
                flag("--set", set_value()),
                flag("--vary", vary_value()),
                flag("--jobs", count_value(&["1", "2", "256"])),
                flag("--shard", pool(SHARDS)),
                flag("--method", method()),
                output_flag("--out"),
                output_flag("--plot"),
                output_flag("--rrd"),
                switch("--force"),
            ],
            0..6,
        ),
    );
    let physics = prop_oneof![4 => Just(Physics::Off), 1 => Just(Physics::One), 2 => select(BAD_NUMBERS).prop_map(Physics::Value)];
    let budget = (
        (file_arg(scene_mut(), SCENE_SPECIALS), physics).prop_map(|(s, p)| CliCommand::Budget(s, p)),
        vec(
            prop_oneof![flag("--set", set_value()), flag("--jobs", count_value(&["1", "2"]))],
            0..4,
        ),
    );
    let design = (
        file_arg(scene_mut(), SCENE_SPECIALS).prop_map(CliCommand::Design),
        vec(flag("--set", set_value()), 0..4),
    );
    let merge_input = prop_oneof![
        3 => any::<Index>().prop_map(MergeInput::Shard),
        3 => (
            any::<Index>(),
            vec(
                prop_oneof![
                    any::<Index>().prop_map(CsvOp::DeleteLine),
                    any::<Index>().prop_map(CsvOp::DuplicateLine),
                    (any::<Index>(), any::<Index>(), select(CSV_CELLS)).prop_map(|(line, cell, to)| CsvOp::Cell { line, cell, to }),
                ],
                1..4,
            ),
            byte_ops(),
        )
            .prop_map(|(i, ops, bytes)| MergeInput::Mutated(i, ops, bytes)),
        1 => select(&["missing.csv", "scenes/paper-exp1.toml", "", "out.csv", "scenes"][..]).prop_map(MergeInput::Special),
    ];
    let merge = (
        prop_oneof![6 => vec(merge_input, 1..4), 1 => Just(Vec::new())].prop_map(CliCommand::Merge),
        vec(
            prop_oneof![
                output_flag("--out"),
                output_flag("--plot"),
                output_flag("--rrd"),
                switch("--force")
            ],
            0..4,
        ),
    );
    let command = prop_oneof![
        3 => solve,
        2 => fk,
        1 => run,
        2 => sweep,
        2 => budget,
        2 => design,
        2 => merge,
    ];
    let junk = prop_oneof![
        8 => Just(Vec::new()),
        1 => vec((any::<Index>(), prop_oneof![8 => select(JUNK).prop_map(Junk::Text), 1 => Just(Junk::NotUtf8)]), 1..3),
    ];
    (command, any::<Index>(), junk).prop_map(|((command, flags), position, junk)| CliCase {
        command,
        flags,
        position,
        junk,
    })
}

/// The sweep CSV files `merge` cases start from: made once by the binary itself.
fn merge_seeds() -> &'static Vec<(String, Vec<u8>)> {
    static SEEDS: OnceLock<Vec<(String, Vec<u8>)>> = OnceLock::new();
    SEEDS.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let scene = repo().join("scenes/paper-exp1.toml");
        let runs: [(&str, &[&str]); 4] = [
            ("shard-1-of-2.csv", &["--trials", "4", "--shard", "1/2"]),
            ("shard-2-of-2.csv", &["--trials", "4", "--shard", "2/2"]),
            ("all.csv", &["--trials", "4"]),
            (
                "varied.csv",
                &["--trials", "2", "--vary", "sensors.joint.lambda=0.1,0.5"],
            ),
        ];
        runs.iter()
            .map(|(name, flags)| {
                let out = dir.path().join(name);
                let status = Command::new(env!("CARGO_BIN_EXE_basecal"))
                    .arg("sweep")
                    .arg(&scene)
                    .arg("--fast")
                    .args(*flags)
                    .arg("--out")
                    .arg(&out)
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .status()
                    .expect("run basecal sweep");
                assert!(status.success(), "basecal sweep for the merge seeds failed");
                (name.to_string(), std::fs::read(&out).expect("the sweep CSV"))
            })
            .collect()
    })
}

fn apply_csv(bytes: &[u8], ops: &[CsvOp]) -> Vec<u8> {
    let text = String::from_utf8_lossy(bytes);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for op in ops {
        if lines.is_empty() {
            break;
        }
        match op {
            CsvOp::DeleteLine(i) => {
                lines.remove(i.index(lines.len()));
            }
            CsvOp::DuplicateLine(i) => {
                let k = i.index(lines.len());
                lines.insert(k, lines[k].clone());
            }
            CsvOp::Cell { line, cell, to } => {
                let k = line.index(lines.len());
                let mut cells: Vec<String> = lines[k].split(',').map(String::from).collect();
                let c = cell.index(cells.len());
                cells[c] = to.to_string();
                lines[k] = cells.join(",");
            }
        }
    }
    let mut out = lines.join("\n");
    out.push('\n');
    out.into_bytes()
}

/// A sandbox: every seed copied at its path relative to the repository, so
/// relative URDF paths resolve as in the repository; CLI cases run in it.
fn sandbox() -> Result<tempfile::TempDir, String> {
    let dir = tempfile::Builder::new()
        .prefix("basecal-fuzz-cli")
        .tempdir()
        .map_err(|e| format!("temp dir: {e}"))?;
    for seed in readings_seeds()
        .all()
        .chain(scene_seeds().all())
        .chain(urdf_seeds().all())
    {
        let relative = seed
            .path
            .strip_prefix(repo())
            .map_err(|e| format!("{}: {e}", seed.path.display()))?;
        let target = dir.path().join(relative);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| format!("{}: {e}", parent.display()))?;
        }
        std::fs::write(&target, &seed.bytes).map_err(|e| format!("{}: {e}", target.display()))?;
    }
    Ok(dir)
}

/// A seed's path in the sandbox, relative to it.
fn relative(seed: &Seed) -> PathBuf {
    seed.path
        .strip_prefix(repo())
        .map(Path::to_path_buf)
        .unwrap_or_else(|_| seed.path.clone())
}

/// What a CLI case needs to know about the input file it wrote.
struct Written {
    path: String,
    strings: BTreeSet<String>,
    /// A seed, or a mutated scene that does not validate: safe to run in physics.
    physics_safe: bool,
}

fn write_input(dir: &Path, seed: &Seed, bytes: &[u8], extension: &str) -> Result<String, String> {
    let path = relative(seed).with_file_name(format!("fuzz-case.{extension}"));
    std::fs::write(dir.join(&path), bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path.display().to_string())
}

fn readings_arg(dir: &Path, arg: &FileArg<ReadingsMut>) -> Result<Written, String> {
    let seeds = readings_seeds();
    let (path, bytes) = match arg {
        FileArg::Special(p) => (p.to_string(), std::fs::read(dir.join(p)).unwrap_or_default()),
        FileArg::Seed(s) => {
            let seed = seeds.pick(s).unwrap_or(&seeds.shipped[0]);
            (relative(seed).display().to_string(), seed.bytes.clone())
        }
        FileArg::Mutated(s, (ops, pretty, byte_ops)) => {
            let seed = seeds.pick(s).unwrap_or(&seeds.shipped[0]);
            let bytes = apply_bytes(
                mutate_json(&seed.text(), ops, *pretty).into_bytes(),
                byte_ops,
                JSON_TOKENS,
            );
            (write_input(dir, seed, &bytes, "json")?, bytes)
        }
    };
    Ok(Written {
        path,
        strings: json_strings(&String::from_utf8_lossy(&bytes)),
        physics_safe: true,
    })
}

fn scene_arg(dir: &Path, arg: &FileArg<SceneMut>) -> Result<Written, String> {
    let seeds = scene_seeds();
    let (path, bytes, physics_safe) = match arg {
        FileArg::Special(p) => (p.to_string(), std::fs::read(dir.join(p)).unwrap_or_default(), true),
        FileArg::Seed(s) => {
            let seed = seeds.pick(s).unwrap_or(&seeds.shipped[0]);
            (relative(seed).display().to_string(), seed.bytes.clone(), true)
        }
        FileArg::Mutated(s, (ops, byte_ops)) => {
            let seed = seeds.pick(s).unwrap_or(&seeds.shipped[0]);
            let bytes = apply_bytes(mutate_toml(&seed.text(), ops).into_bytes(), byte_ops, TOML_TOKENS);
            let text = String::from_utf8_lossy(&bytes);
            let in_place = seed.folder().join("fuzz-case.toml");
            let valid = basecal::scene::parse_scene(&text, &in_place)
                .and_then(|file| basecal::scene::validate(&file, &in_place))
                .is_ok();
            (write_input(dir, seed, &bytes, "toml")?, bytes, !valid)
        }
    };
    let text = String::from_utf8_lossy(&bytes);
    Ok(Written {
        path,
        strings: toml_strings(&text),
        physics_safe,
    })
}

fn urdf_arg(dir: &Path, arg: &FileArg<UrdfMut>) -> Result<Written, String> {
    let seeds = urdf_seeds();
    let (path, bytes) = match arg {
        FileArg::Special(p) => (p.to_string(), std::fs::read(dir.join(p)).unwrap_or_default()),
        FileArg::Seed(s) => {
            let seed = seeds.pick(s).unwrap_or(&seeds.shipped[0]);
            (relative(seed).display().to_string(), seed.bytes.clone())
        }
        FileArg::Mutated(s, (ops, byte_ops)) => {
            let seed = seeds.pick(s).unwrap_or(&seeds.shipped[0]);
            let mut bytes = seed.bytes.clone();
            if let Ok(mut text) = String::from_utf8(bytes.clone()) {
                for op in ops {
                    apply_urdf_op(&mut text, op);
                }
                bytes = text.into_bytes();
            }
            let bytes = apply_bytes(bytes, byte_ops, URDF_TOKENS);
            (write_input(dir, seed, &bytes, "urdf")?, bytes)
        }
    };
    Ok(Written {
        path,
        strings: urdf_strings(&String::from_utf8_lossy(&bytes)),
        physics_safe: true,
    })
}

/// The words of a case, the strings of its inputs and the files it names.
type Args = (Vec<OsString>, BTreeSet<String>, Vec<String>);

/// The arguments of a case, its inputs written into the sandbox `dir`.
fn cli_args(dir: &Path, case: &CliCase) -> Result<Args, String> {
    // A flag given twice is a usage error clap reports well; keep the first
    // of each but the repeatable `--set` and `--vary`, so cases get further.
    let mut seen = BTreeSet::new();
    let mut flags: Vec<Vec<String>> = case
        .flags
        .iter()
        .filter(|f| matches!(f[0].as_str(), "--set" | "--vary") || seen.insert(f[0].clone()))
        .cloned()
        .collect();
    let mut strings = BTreeSet::new();
    let mut files = Vec::new();
    let (name, positional): (&str, Vec<String>) = match &case.command {
        CliCommand::Solve(arg) => {
            let w = readings_arg(dir, arg)?;
            strings.extend(w.strings);
            files.push(w.path.clone());
            ("solve", vec![w.path])
        }
        CliCommand::Fk { urdf, tip, joints } => {
            let w = urdf_arg(dir, urdf)?;
            strings.extend(w.strings);
            files.push(w.path.clone());
            let mut words = vec![w.path];
            if let Some(tip) = tip {
                words.push("--tip".into());
                words.push(tip.clone());
            }
            words.extend(joints.iter().cloned());
            ("fk", words)
        }
        CliCommand::Run(arg) => {
            let mut w = scene_arg(dir, arg)?;
            if !w.physics_safe {
                // A mutated scene that validates could legitimately run for long
                // (dt_s = 1e-5): run its seed instead.
                let FileArg::Mutated(s, _) = arg else {
                    unreachable!("only mutations are unsafe")
                };
                w = scene_arg(dir, &FileArg::Seed(s.clone()))?;
            }
            strings.extend(w.strings);
            files.push(w.path.clone());
            ("run", vec![w.path])
        }
        CliCommand::Sweep(arg) => {
            let w = scene_arg(dir, arg)?;
            strings.extend(w.strings);
            files.push(w.path.clone());
            flags.insert(0, vec!["--fast".into()]);
            ("sweep", vec![w.path])
        }
        CliCommand::Budget(arg, physics) => {
            let w = scene_arg(dir, arg)?;
            strings.extend(w.strings);
            files.push(w.path.clone());
            match physics {
                Physics::Off => {}
                Physics::Value(v) => flags.push(vec!["--physics".into(), v.to_string()]),
                Physics::One => {
                    // Physics only in a long run (8 episodes: seconds), on a seed or a
                    // scene that does not validate, never with simulation.* changed.
                    if w.physics_safe && long_run() {
                        flags.retain(|f| !f.iter().any(|a| a.starts_with("simulation.")));
                        flags.push(vec!["--physics".into(), "1".into()]);
                    }
                }
            }
            ("budget", vec![w.path])
        }
        CliCommand::Design(arg) => {
            let w = scene_arg(dir, arg)?;
            strings.extend(w.strings);
            files.push(w.path.clone());
            ("design", vec![w.path])
        }
        CliCommand::Merge(inputs) => {
            let seeds = merge_seeds();
            let mut paths = Vec::new();
            for (k, input) in inputs.iter().enumerate() {
                let path = match input {
                    MergeInput::Shard(i) => {
                        let (name, bytes) = i.get(seeds);
                        std::fs::write(dir.join(name), bytes).map_err(|e| format!("{name}: {e}"))?;
                        name.clone()
                    }
                    MergeInput::Mutated(i, ops, byte_ops) => {
                        let (_, bytes) = i.get(seeds);
                        let name = format!("mutated-{k}.csv");
                        let bytes = apply_bytes(
                            apply_csv(bytes, ops),
                            byte_ops,
                            &[",", "\"", "\n", "nan", "-", "\r\n", "\u{0}"],
                        );
                        strings.extend(String::from_utf8_lossy(&bytes).split([',', '\n']).map(String::from));
                        std::fs::write(dir.join(&name), bytes).map_err(|e| format!("{name}: {e}"))?;
                        name
                    }
                    MergeInput::Special(p) => p.to_string(),
                };
                files.push(path.clone());
                paths.push(path);
            }
            ("merge", paths)
        }
    };
    for f in &flags {
        strings.extend(f.iter().cloned());
        for a in f {
            strings.extend(a.split(['=', ',']).map(String::from));
            if matches!(f[0].as_str(), "--out" | "--plot" | "--rrd" | "--readings") {
                files.push(a.clone());
            }
        }
    }
    // The command, then the flags with the positional words at `position`.
    let mut words: Vec<OsString> = vec![name.into()];
    let at = case.position.index(flags.len() + 1);
    for (i, f) in flags.iter().enumerate() {
        if i == at {
            words.extend(positional.iter().map(OsString::from));
        }
        words.extend(f.iter().map(OsString::from));
    }
    if at == flags.len() {
        words.extend(positional.iter().map(OsString::from));
    }
    for (at, junk) in &case.junk {
        let word = match junk {
            Junk::Text(t) => {
                strings.insert(t.to_string());
                files.push(t.to_string());
                OsString::from(t)
            }
            Junk::NotUtf8 => not_utf8(),
        };
        let i = 1 + at.index(words.len());
        words.insert(i.min(words.len()), word);
    }
    Ok((words, strings, files))
}

#[cfg(unix)]
fn not_utf8() -> OsString {
    use std::os::unix::ffi::OsStringExt;
    OsString::from_vec(vec![b'-', b'-', 0xff, b'x'])
}

#[cfg(not(unix))]
fn not_utf8() -> OsString {
    OsString::from("--\u{fffd}x")
}

/// The exit status and outputs of one CLI run.
struct Ran {
    code: Option<i32>,
    signal: Option<i32>,
    stdout: String,
    stderr: String,
    wall: Duration,
}

/// Runs the binary in `dir` with `args`, killing it after [`HANG_LIMIT`].
fn run_binary(dir: &Path, io: &Path, args: &[OsString]) -> Result<Ran, String> {
    let out_path = io.join("stdout");
    let err_path = io.join("stderr");
    let stdout = std::fs::File::create(&out_path).map_err(|e| format!("stdout file: {e}"))?;
    let stderr = std::fs::File::create(&err_path).map_err(|e| format!("stderr file: {e}"))?;
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_basecal"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .env("RUST_BACKTRACE", "0")
        .env("NO_COLOR", "1")
        .spawn()
        .map_err(|e| format!("spawning basecal: {e}"))?;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if started.elapsed() > HANG_LIMIT => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "hang: basecal still running after {} s: killed",
                    HANG_LIMIT.as_secs()
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(5)),
            Err(e) => return Err(format!("waiting for basecal: {e}")),
        }
    };
    let read = |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
    Ok(Ran {
        code: status.code(),
        signal: signal_of(&status),
        stdout: read(&out_path),
        stderr: read(&err_path),
        wall: started.elapsed(),
    })
}

/// The signal that ended a process, where the platform says.
#[cfg(unix)]
fn signal_of(status: &std::process::ExitStatus) -> Option<i32> {
    use std::os::unix::process::ExitStatusExt;
    status.signal()
}

#[cfg(not(unix))]
fn signal_of(_status: &std::process::ExitStatus) -> Option<i32> {
    None
}

/// The CLI oracle: exit code, one error line naming a file, outputs clean.
fn check_cli(
    case: &CliCase,
    dir: &Path,
    args: &[OsString],
    files: &[String],
    before: &BTreeMap<String, Option<Vec<u8>>>,
    ran: &Ran,
) -> Result<(), String> {
    let code = match ran.code {
        Some(code) => code,
        None => {
            return Err(format!(
                "basecal was killed by signal {:?} (a crash: stack overflow, abort?):\n{}",
                ran.signal, ran.stderr
            ));
        }
    };
    if code == 101 || ran.stderr.contains("panicked at") {
        return Err(format!("basecal panicked (exit {code}):\n{}", ran.stderr));
    }
    if !(0..=2).contains(&code) {
        return Err(format!("exit code {code}, expected 0, 1 or 2:\n{}", ran.stderr));
    }
    let error_lines = ran.stderr.lines().filter(|l| l.starts_with("error:")).count();
    if error_lines > 1 && !known_echo(ran.stderr.trim_end(), ECHO_IN_ERROR, false) {
        return Err(format!("{error_lines} `error:` lines on stderr:\n{}", ran.stderr));
    }
    let names = INPUT_STRINGS.with(|s| s.borrow().clone());
    match code {
        1 => {
            let message = ran.stderr.strip_suffix('\n').unwrap_or(&ran.stderr);
            let Some(body) = message.strip_prefix("error: ") else {
                return Err(format!("exit 1 without an `error: ` line:\n{}", ran.stderr));
            };
            one_line("stderr", message)?;
            let named = files.iter().filter(|f| !f.is_empty()).any(|f| {
                body.contains(f.as_str())
                    || Path::new(f)
                        .file_name()
                        .is_some_and(|n| body.contains(&*n.to_string_lossy()))
            });
            // The known bug `bug_run_readings_into_a_missing_folder_names_the_folder_late`.
            let missing_readings_folder = args.windows(2).any(|w| {
                w[0] == "--readings"
                    && Path::new(&w[1])
                        .parent()
                        .is_some_and(|d| body == format!("{}: No such file or directory (os error 2)", d.display()))
            });
            if !named && missing_readings_folder && !strict() {
                CASE_TALLY.with(|t| {
                    if let Some(tally) = *t.borrow() {
                        tally.add_example(MISSING_FOLDER_BUG, message);
                    }
                });
            } else if !named {
                return Err(format!("the error names none of the files {files:?}: {message:?}"));
            }
            check_text("stdout (exit 1)", &ran.stdout, &names)?;
        }
        2 => {
            if !ran.stderr.starts_with("error:") {
                return Err(format!("exit 2 without a leading `error:` line:\n{}", ran.stderr));
            }
        }
        _ => {
            if error_lines > 0 {
                return Err(format!("exit 0 with an error on stderr:\n{}", ran.stderr));
            }
            let help = args
                .iter()
                .any(|a| matches!(a.to_str(), Some("-h" | "--help" | "-V" | "--version")));
            let as_text = |f: &str| !help && args.windows(2).any(|w| w[0] == "--format" && w[1] == f);
            if matches!(case.command, CliCommand::Solve(_)) && as_text("ros2") && !args.iter().any(|a| a == "--json") {
                posix_commands(&ran.stdout).map_err(|e| format!("solve --format ros2: {e}:\n{}", ran.stdout))?;
            } else if matches!(case.command, CliCommand::Solve(_))
                && as_text("urdf")
                && !args.iter().any(|a| a == "--json")
            {
                parse_xml(&ran.stdout).map_err(|e| format!("solve --format urdf: {e}:\n{}", ran.stdout))?;
            } else {
                check_text("stdout", &ran.stdout, &names)?;
            }
            if matches!(case.command, CliCommand::Solve(_)) && !help && args.iter().any(|a| a == "--json") {
                let value: Value = serde_json::from_str(&ran.stdout).map_err(|e| format!("solve --json: {e}"))?;
                if let Some(at) = find_null(&value, "") {
                    return Err(format!("solve --json: null at {at}"));
                }
            }
            // Written outputs read back.
            for pair in args.windows(2).filter(|p| p[0] != "--readings") {
                let (flag, value) = (pair[0].to_string_lossy(), pair[1].to_string_lossy());
                let path = dir.join(&*value);
                if !path.is_file() {
                    continue;
                }
                match &*flag {
                    "--readings" => {
                        stage("Readings::load of run --readings");
                        Readings::load(&path).map_err(|e| format!("run wrote readings it cannot read back: {e}"))?;
                    }
                    "--out" | "--plot" => {
                        let text = String::from_utf8_lossy(&std::fs::read(&path).unwrap_or_default()).into_owned();
                        for word in text.split(|c: char| !(c.is_alphanumeric() || "_.+-".contains(c))) {
                            if non_finite_word(word) && !names.contains(word) {
                                return Err(format!("{flag} {value} holds the non-finite number {word:?}"));
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
    }
    // Whatever `run` wrote as readings must read back, even when it then failed.
    if code != 2 {
        for pair in args.windows(2).filter(|p| p[0] == "--readings") {
            let value = pair[1].to_string_lossy();
            let path = dir.join(&*value);
            let written = std::fs::read(&path).ok();
            if written.is_some() && written != before.get(&*value).cloned().flatten() && path.is_file() {
                stage("Readings::load of run --readings");
                Readings::load(&path).map_err(|e| format!("run wrote readings that do not read back: {e}"))?;
            }
        }
    }
    Ok(())
}

/// Every output path's content before the run (`None`: absent), to tell what a run wrote.
fn outputs_before(dir: &Path, args: &[OsString]) -> BTreeMap<String, Option<Vec<u8>>> {
    args.windows(2)
        .filter(|p| matches!(p[0].to_str(), Some("--readings" | "--out" | "--plot" | "--rrd")))
        .map(|p| {
            let value = p[1].to_string_lossy().into_owned();
            let content = std::fs::read(dir.join(&value)).ok();
            (value, content)
        })
        .collect()
}

#[test]
fn fuzz_command_line() {
    static TALLY: Tally = Tally::new();
    let slowest = Mutex::new((Duration::ZERO, String::new()));
    fuzz("cli", cli_cases(), cli_case(), &TALLY, |case| {
        let dir = sandbox()?;
        let io = tempfile::tempdir().map_err(|e| format!("temp dir: {e}"))?;
        INPUT_STRINGS.with(|s| s.borrow_mut().clear());
        CASE_TALLY.with(|t| *t.borrow_mut() = Some(&TALLY));
        let (args, strings, files) = cli_args(dir.path(), case)?;
        let before = outputs_before(dir.path(), &args);
        INPUT_STRINGS.with(|s| s.borrow_mut().extend(strings));
        TALLY.add("runs");
        let shown_args = args
            .iter()
            .map(|a| format!("{:?}", a.to_string_lossy()))
            .collect::<Vec<_>>()
            .join(" ");
        let ran = run_binary(dir.path(), io.path(), &args).map_err(|e| format!("{e}\nbasecal {shown_args}"))?;
        TALLY.add(match ran.code {
            Some(0) => "exit 0",
            Some(1) => "exit 1",
            Some(2) => "exit 2",
            _ => "exit other",
        });
        if std::env::var("BASECAL_FUZZ_VERBOSE").is_ok_and(|v| v == "1") {
            eprintln!(
                "[{:?} {:.2} s] basecal {shown_args}\n    {}",
                ran.code,
                ran.wall.as_secs_f64(),
                ran.stderr.lines().next().unwrap_or("")
            );
        }
        if let Ok(mut s) = slowest.lock()
            && ran.wall > s.0
        {
            *s = (ran.wall, shown_args.clone());
        }
        let result = check_cli(case, dir.path(), &args, &files, &before, &ran);
        result.map_err(|e| {
            format!(
                "{e}\n--- basecal {shown_args} (in a sandbox copy of the repository's inputs) ---\nexit {:?}\nstdout:\n{}\nstderr:\n{}",
                ran.code,
                shown(ran.stdout.as_bytes()),
                shown(ran.stderr.as_bytes())
            )
        })
    });
    if let Ok(s) = slowest.lock() {
        eprintln!(
            "fuzz_inputs::cli: slowest run {:.2} s: basecal {}",
            s.0.as_secs_f64(),
            s.1
        );
    }
}
