//! The `basecal` command line: parses arguments and calls the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand, ValueEnum};

use basecal::bag::{ImportOptions, WindowCriteria};
use basecal::commands::merge::merge_shards;
use basecal::commands::sweep::Outputs;
use basecal::commands::{self, Format, render};
use basecal::problem::Problem;
use basecal::readings::Readings;
use basecal::report;
use basecal::scene::PlanRanges;
use basecal::solve::kinematics::Calibration;
use basecal::solve::{Method, SolveOptions};
use basecal::study::overrides::{Override, Vary, load_scene_with};
use basecal::study::plan::{ContactCounts, PlanOutputs, PlanSpec};
use basecal::study::sweep::{Mode, Shard, SweepSpec};

/// Locate one robot's base in another's from calibration-stand readings.
#[derive(Debug, Parser)]
#[command(name = "basecal", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve a readings file (basecal/readings@1) for the base transforms.
    #[command(
        after_help = "Examples:\n  basecal solve scenes/readings/paper-exp1-lambda0.1.json\n  basecal solve readings.json --method rigid --format json   # basecal/solution@1 (--json is the same)\n  basecal solve readings.json --format ros2\n  basecal solve cal.json --calibrate offsets,lengths --format ur-calibration"
    )]
    Solve(SolveArgs),
    /// Run a calibration episode of a scene in physics, then solve its readings.
    #[command(
        after_help = "Examples:\n  basecal run scenes/paper-exp1.toml\n  basecal run scenes/ur5e-scara-6m.toml --seed 3 --method ml --out readings.json --rrd episode.rrd\n  basecal run scenes/paper-exp1.toml --set stand.cup.friction=0.3\n  basecal run scenes/ur5e-scara-6m-kincal.toml --calibrate offsets,lengths"
    )]
    Run(RunArgs),
    /// Monte Carlo sweep of a scene: N trials per varied value, one CSV row per trial, a summary per value.
    #[command(
        after_help = "Examples:\n  basecal sweep scenes/ur5e-scara-6m.toml --trials 20 --vary stand.cup.friction=0.05,0.15,0.3 --out friction.csv --plot friction.svg\n  basecal sweep scenes/paper-exp1.toml --fast --trials 1000 --vary sensors.joint.lambda=0.1,0.5\n  basecal sweep scenes/paper-exp1.toml --trials 100 --shard 1/4 --out part1.csv   # then basecal merge part*.csv --out all.csv\n  basecal sweep scenes/paper-exp1.toml --trials 100 --shard 1/4 --out part1.csv --resume   # continue part1.csv.partial after an interruption\n  basecal sweep scenes/paper-exp1.toml --fast --trials 200 --format json   # basecal/sweep@1"
    )]
    Sweep(SweepArgs),
    /// Merge the CSV files of a sharded sweep into one (checks that every trial is there once).
    #[command(
        after_help = "Examples:\n  basecal merge part1.csv part2.csv part3.csv part4.csv --out all.csv --plot all.svg\n  basecal merge part*.csv --format json   # basecal/sweep@1 of the merged trials"
    )]
    Merge(MergeArgs),
    /// The error budget of a scene: each source's contribution to e_tran and e_rot, largest first.
    #[command(
        after_help = "Examples:\n  basecal budget scenes/ur5e-scara-6m.toml\n  basecal budget scenes/ur5e-scara-6m.toml --physics 20\n  basecal budget scenes/ur5e-scara-6m-kincal.toml --calibrate offsets,lengths"
    )]
    Budget(BudgetArgs),
    /// Check a stand design: stand ranges, reach, singularity, collisions, predicted accuracy; exit 3 if one fails.
    #[command(
        after_help = "Examples:\n  basecal design scenes/ur5e-scara-6m.toml\n  basecal design scenes/ur5e-scara-6m.toml --set design.target_e_tran_m=0.002 --set design.target_e_rot_rad=0.0005"
    )]
    Design(DesignArgs),
    /// Plan N contacts per robot: D-optimal over the design-checked stand poses, against random plans.
    #[command(
        after_help = "Examples:\n  basecal plan scenes/ur5e-scara-6m.toml --contacts 3\n  basecal plan scenes/ur5e-scara-6m-kincal.toml --contacts 16,12 --calibrate offsets,lengths --out plan.toml --random-out random.toml\n  basecal plan scenes/ur5e-scara-6m.toml --contacts 3 --format json   # basecal/plan@1"
    )]
    Plan(PlanArgs),
    /// Turn a ROS 2 bag of a calibration (MCAP or SQLite) into a readings file: still windows near the planned cups, averaged.
    #[command(
        after_help = "Examples:\n  basecal import episode.mcap --scene scenes/paper-exp1.toml --out readings.json\n  basecal import rosbag2_2026_01_01/ --scene cell.toml --out readings.json --topic ur5e=/ur/joint_states\n\nTopics (docs/bags.md): /<robot>/joint_states and /stand/joint_states (rail m, pivot rad, rod m),\nsensor_msgs/msg/JointState; optional /calibration/contact, std_msgs/msg/UInt32 (the contact index)."
    )]
    Import(ImportArgs),
    /// Print the tip pose of a URDF chain at the given joint values (rad, m).
    #[command(
        after_help = "Examples:\n  basecal fk assets/robots/ur5e/robot.urdf --tip needle_tip 0 -1.57 1.57 0 1.57 0\n  basecal fk assets/robots/ur5e/robot.urdf --tip needle_tip --format json 0 -1.57 1.57 0 1.57 0   # basecal/fk@1"
    )]
    Fk(FkArgs),
}

// The arguments of `basecal solve`.
#[derive(Debug, clap::Args)]
struct SolveArgs {
    /// The readings file.
    file: PathBuf,
    /// The solver.
    #[arg(long, value_enum, default_value = "ml")]
    method: Method,
    /// Print the basecal/solution@1 JSON instead of a table (`--format json`).
    #[arg(long, conflicts_with = "format")]
    json: bool,
    /// Output format.
    #[arg(long, value_enum, default_value = "text")]
    format: OutputFormat,
    /// Assume a levelled stand (4 DOF) even where the contacts give 6.
    #[arg(long)]
    assume_levelled: bool,
    /// Also fit each robot's kinematics (`ml` only): `offsets` (joint zero
    /// offsets) or `offsets,lengths` (and joint origin translations).
    #[arg(long, value_name = "offsets|offsets,lengths", value_parser = Calibration::parse)]
    calibrate: Option<Calibration>,
}

// The arguments of `basecal run`.
#[derive(Debug, clap::Args)]
struct RunArgs {
    /// The scene file (scenes/*.toml).
    scene: PathBuf,
    /// Seed of the episode's random draws (default: the scene's).
    #[arg(long)]
    seed: Option<u64>,
    /// Change a scene key for this episode, e.g. `stand.cup.friction=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Write the readings file here (`--out` is the same flag, as on `sweep` and `merge`).
    #[arg(long, visible_alias = "out")]
    readings: Option<PathBuf>,
    /// Solve with this method only (default: every method).
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// Write a Rerun recording of the episode here (open with `rerun FILE`).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Write the episode as a ROS 2 MCAP bag here (docs/bags.md; `basecal import` reads it).
    #[arg(long)]
    bag: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
    /// `ml` also fits each robot's kinematics: `offsets` or `offsets,lengths`.
    #[arg(long, value_name = "offsets|offsets,lengths", value_parser = Calibration::parse)]
    calibrate: Option<Calibration>,
    /// `text` (the report) or `json` (basecal/run@1: the episode and every method's basecal/solution@1).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
}

// The arguments of `basecal sweep`.
#[derive(Debug, clap::Args)]
struct SweepArgs {
    /// The scene file.
    scene: PathBuf,
    /// Trials per varied value (1 to 1 000 000).
    #[arg(long, default_value_t = 100, value_parser = count_in(1, basecal::study::sweep::MAX_TRIALS))]
    trials: usize,
    /// Base seed of the random draws, 0 to 2^63−1 (default: the scene's `seed`); trial k's seed derives from it.
    #[arg(long, value_parser = scene_seed)]
    seed: Option<u64>,
    /// Change a scene key for every trial, e.g. `stand.cup.friction=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Step a scene key through values, e.g. `sensors.joint.lambda=0.1,0.5` (repeatable: every combination).
    #[arg(long, value_name = "KEY=V1,V2,...")]
    vary: Vec<String>,
    /// Worker threads, 1 to 256 (default: every core).
    #[arg(long, value_parser = count_in(1, basecal::study::sweep::MAX_JOBS))]
    jobs: Option<usize>,
    /// No physics: readings from the stand model and nominal FK, seating drawn from `design.seating_sigma_m`.
    #[arg(long)]
    fast: bool,
    /// Run only part K of N of the trials (merge the parts with `basecal merge`).
    #[arg(long, value_name = "K/N")]
    shard: Option<Shard>,
    /// Solve with this method only (default: every method).
    #[arg(long, value_enum)]
    method: Option<Method>,
    /// `ml` also fits each robot's kinematics: `offsets` or `offsets,lengths`
    /// (with --fast the readings then come from the as-built robots).
    #[arg(long, value_name = "offsets|offsets,lengths", value_parser = Calibration::parse)]
    calibrate: Option<Calibration>,
    /// Continue an interrupted sweep: the trials in `--out`'s partial file
    /// (`FILE.partial`, same scene, flags and seed) are kept, the others run.
    #[arg(long, requires = "out")]
    resume: bool,
    #[command(flatten)]
    outputs: SweepOutputs,
}

// The arguments of `basecal merge`.
#[derive(Debug, clap::Args)]
struct MergeArgs {
    /// The shards' CSV files.
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    #[command(flatten)]
    outputs: SweepOutputs,
}

// The arguments of `basecal budget`.
#[derive(Debug, clap::Args)]
struct BudgetArgs {
    /// The scene file.
    scene: PathBuf,
    /// Change a scene key, e.g. `sensors.angle.sigma=1e-5` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Also run N physics episodes per source with only that source on (1 to 1 000 000).
    #[arg(long, value_name = "N", value_parser = count_in(1, basecal::study::sweep::MAX_TRIALS))]
    physics: Option<usize>,
    /// Base seed of the random draws, 0 to 2^63−1 (default: the scene's `seed`); trial k's seed derives from it.
    #[arg(long, value_parser = scene_seed)]
    seed: Option<u64>,
    /// Worker threads for the physics episodes, 1 to 256 (default: every core).
    #[arg(long, value_parser = count_in(1, basecal::study::sweep::MAX_JOBS))]
    jobs: Option<usize>,
    /// Budget of `ml` with each robot's kinematics fitted: `offsets` or `offsets,lengths`.
    #[arg(long, value_name = "offsets|offsets,lengths", value_parser = Calibration::parse)]
    calibrate: Option<Calibration>,
    /// `text` (tables) or `json` (basecal/budget@1).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
}

// The arguments of `basecal design`.
#[derive(Debug, clap::Args)]
struct DesignArgs {
    /// The scene file.
    scene: PathBuf,
    /// Change a scene key, e.g. `contacts.*.rod_length_m=0.3` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// `text` (a table) or `json` (basecal/design@1: every check and the stand sensitivities).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
}

// The arguments of `basecal plan`.
#[derive(Debug, clap::Args)]
struct PlanArgs {
    /// The scene file.
    scene: PathBuf,
    /// Contacts per robot (1 to 200): one count, or one per robot in scene order (`16,12`).
    #[arg(long, value_name = "N|N1,N2,...", value_parser = ContactCounts::parse)]
    contacts: ContactCounts,
    /// Plan for `ml` fitting each robot's kinematics too: `offsets` or `offsets,lengths`.
    #[arg(long, value_name = "offsets|offsets,lengths", value_parser = Calibration::parse)]
    calibrate: Option<Calibration>,
    /// Write the plan as scene `[[contacts]]` tables here (default: after the report on stdout).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the first random comparison plan's `[[contacts]]` here.
    #[arg(long)]
    random_out: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
    /// Seed of the random comparison plans (default: the scene's).
    #[arg(long)]
    seed: Option<u64>,
    /// Change a scene key, e.g. `design.min_joint_margin=0.05` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// `text` (the report, then the contacts' TOML without --out) or `json` (basecal/plan@1).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
}

// The arguments of `basecal import`.
#[derive(Debug, clap::Args)]
struct ImportArgs {
    /// The bag: a `.mcap` or `.db3` file, or a rosbag2 folder with its `metadata.yaml`.
    bag: PathBuf,
    /// The scene whose `[[contacts]]` the bag recorded (robots, stand, planned cups).
    #[arg(long)]
    scene: PathBuf,
    /// The readings file to write.
    #[arg(long)]
    out: PathBuf,
    /// A robot's joint-state topic, `ROBOT=/topic` (repeatable; default `/<robot>/joint_states`).
    #[arg(long = "topic", value_name = "ROBOT=/TOPIC", value_parser = robot_topic)]
    topics: Vec<(String, String)>,
    /// Smoothing time of the joint speed, s (the means of the samples this long after and before).
    #[arg(long, default_value_t = 0.05)]
    smoothing_s: f64,
    /// A revolute joint is still below this smoothed speed, rad/s.
    #[arg(long, default_value_t = 2e-3)]
    still_rad_per_s: f64,
    /// A prismatic joint is still below this smoothed speed, m/s.
    #[arg(long, default_value_t = 2e-3)]
    still_m_per_s: f64,
    /// A still window lasts at least this, s.
    #[arg(long, default_value_t = 0.05)]
    min_duration_s: f64,
    /// The nominal FK of a window's mean joints is within this of a planned seat point, m.
    #[arg(long, default_value_t = 5e-3)]
    max_seat_distance_m: f64,
    /// The stand moves less than this (peak to peak, m or rad) in a window.
    #[arg(long, default_value_t = 1e-3)]
    stand_still: f64,
    /// Write the scene's robot placement as the readings' `truth` (for a twin's bag).
    #[arg(long)]
    scene_truth: bool,
    /// Set the joint σ from the windows' scatter (the standard error of a window's mean, pooled per
    /// robot and joint, corrected for lag-1 autocorrelation, floored at the encoder's quantum/√12;
    /// docs/bags.md) instead of the scene's joint sensor model.
    #[arg(long)]
    sigma_from_data: bool,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
    /// `text` (a line per contact's window) or `json` (basecal/import@1: the windows and the messages read).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
}

// The arguments of `basecal fk`.
#[derive(Debug, clap::Args)]
struct FkArgs {
    /// The URDF file.
    urdf: PathBuf,
    /// The tip link.
    #[arg(long)]
    tip: String,
    /// A UR kinematics file (ur_description's default_kinematics.yaml layout, e.g. the
    /// robot's own calibration) whose joint origins replace the URDF's.
    #[arg(long, value_name = "YAML")]
    ur_kinematics: Option<PathBuf>,
    /// `text` (the pose) or `json` (basecal/fk@1: the joints and the pose as xyz, RPY, quaternion, matrix).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
    /// Joint values from base to tip (finite, within the URDF limits); put
    /// options before them, as a value may start with '-' (`-1e-3`, `-.5`).
    #[arg(allow_hyphen_values = true, value_name = "JOINT")]
    joints: Vec<String>,
}

/// The output files of `sweep` and `merge`.
#[derive(Debug, clap::Args)]
struct SweepOutputs {
    /// Write one row per trial to this CSV file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write box plots of the errors per varied value to this SVG file.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write a Rerun recording (one point per trial on a `trial` timeline) here.
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
    /// `text` (the summary) or `json` (basecal/sweep@1: per case and method the statistics, and the files written).
    #[arg(long, value_enum, default_value = "text")]
    format: ReportFormat,
}

impl SweepOutputs {
    fn as_outputs(&self) -> Outputs<'_> {
        Outputs {
            csv: self.out.as_deref(),
            plot: self.plot.as_deref(),
            rrd: self.rrd.as_deref(),
            overwrite: self.force,
            resume: false,
        }
    }
}

/// How a study command prints its result.
#[derive(Debug, Clone, Copy, ValueEnum)]
enum ReportFormat {
    /// Readable tables.
    Text,
    /// JSON, for scripts.
    Json,
}

impl From<ReportFormat> for Format {
    fn from(format: ReportFormat) -> Format {
        match format {
            ReportFormat::Text => Format::Text,
            ReportFormat::Json => Format::Json,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum OutputFormat {
    /// A readable table.
    Text,
    /// The basecal/solution@1 JSON (as `--json`).
    Json,
    /// A URDF fixed `<joint>` per transform.
    Urdf,
    /// ROS 2 static_transform_publisher commands.
    Ros2,
    /// With --calibrate: the UR arm's corrected kinematics in ur_description's default_kinematics.yaml layout.
    UrCalibration,
}

/// Runs the command and prints its report.
fn run(cli: Cli) -> anyhow::Result<()> {
    emit(&match cli.command {
        Command::Solve(args) => args.run()?,
        Command::Run(args) => args.run()?,
        Command::Sweep(args) => args.run()?,
        Command::Merge(args) => args.run()?,
        Command::Budget(args) => args.run()?,
        Command::Design(args) => return args.run(),
        Command::Plan(args) => args.run()?,
        Command::Import(args) => args.run()?,
        Command::Fk(args) => args.run()?,
    })
}

impl SolveArgs {
    fn run(self) -> anyhow::Result<String> {
        calibrate_needs_ml(self.calibrate, Some(self.method));
        let readings = Readings::load(&self.file)?;
        let options = SolveOptions {
            assume_levelled: self.assume_levelled,
        };
        let context = || format!("{}", self.file.display());
        let solved = commands::solve::solve(readings, self.method, &options, self.calibrate).with_context(context)?;
        Ok(match (self.json, self.format) {
            (true, _) | (false, OutputFormat::Json) => render(&solved, Format::Json)?,
            (false, OutputFormat::Text) => render(&solved, Format::Text)?,
            (false, OutputFormat::Urdf) => solved.urdf(),
            (false, OutputFormat::Ros2) => solved.ros2(),
            (false, OutputFormat::UrCalibration) => solved
                .ur_calibration()
                .map_err(anyhow::Error::msg)
                .with_context(context)?,
        })
    }
}

impl RunArgs {
    fn run(self) -> anyhow::Result<String> {
        calibrate_needs_ml(self.calibrate, self.method);
        let set = parsed(&self.set, Override::parse);
        let scene = load_scene_with(&self.scene, &set, PlanRanges::Check)?;
        let options = commands::run::RunOptions {
            seed: self.seed,
            readings_out: self.readings.as_deref(),
            rrd_out: self.rrd.as_deref(),
            bag_out: self.bag.as_deref(),
            overwrite: self.force,
            methods: &methods(self.method),
            calibration: self.calibrate,
        };
        Ok(render(
            &commands::run::run_and_report(&scene, &options)?,
            self.format.into(),
        )?)
    }
}

impl SweepArgs {
    fn run(self) -> anyhow::Result<String> {
        calibrate_needs_ml(self.calibrate, self.method);
        let spec = SweepSpec {
            scene_path: self.scene,
            overrides: with_seed(parsed(&self.set, Override::parse), self.seed)?,
            varies: parsed(&self.vary, Vary::parse),
            trials: self.trials,
            mode: if self.fast { Mode::Fast } else { Mode::Physics },
            methods: methods(self.method),
            calibration: self.calibrate,
            shard: self.shard,
            jobs: self.jobs.unwrap_or_else(default_jobs),
            progress: true,
        };
        let files = Outputs {
            resume: self.resume,
            ..self.outputs.as_outputs()
        };
        Ok(render(
            &commands::sweep::sweep(&spec, &files)?,
            self.outputs.format.into(),
        )?)
    }
}

impl MergeArgs {
    fn run(self) -> anyhow::Result<String> {
        let merged = merge_shards(&self.inputs, &self.outputs.as_outputs())?;
        Ok(render(&merged, self.outputs.format.into())?)
    }
}

impl BudgetArgs {
    fn run(self) -> anyhow::Result<String> {
        let set = with_seed(parsed(&self.set, Override::parse), self.seed)?;
        let jobs = self.jobs.unwrap_or_else(default_jobs);
        let budget = commands::budget::budget(&self.scene, &set, self.physics, jobs, self.calibrate)?;
        Ok(render(&budget, self.format.into())?)
    }
}

impl DesignArgs {
    /// Prints the report; failed checks are the error [`DesignFailed`] (exit 3).
    fn run(self) -> anyhow::Result<()> {
        let design = commands::design::design(&self.scene, &parsed(&self.set, Override::parse))?;
        emit(&render(&design, self.format.into())?)?;
        if design.failed() > 0 {
            let message = format!("{}: {} design checks failed", self.scene.display(), design.failed());
            return Err(anyhow::Error::new(DesignFailed(message)));
        }
        Ok(())
    }
}

impl PlanArgs {
    fn run(self) -> anyhow::Result<String> {
        let spec = PlanSpec {
            scene_path: self.scene,
            overrides: parsed(&self.set, Override::parse),
            contacts: self.contacts.0,
            calibration: self.calibrate,
            seed: self.seed,
        };
        let outputs = PlanOutputs {
            plan: self.out.as_deref(),
            random: self.random_out.as_deref(),
            overwrite: self.force,
        };
        Ok(render(&commands::plan::plan(&spec, &outputs)?, self.format.into())?)
    }
}

impl ImportArgs {
    fn run(self) -> anyhow::Result<String> {
        let scene = basecal::scene::load_scene(&self.scene)?;
        let options = ImportOptions {
            bag: self.bag,
            topics: self.topics.into_iter().collect(),
            criteria: WindowCriteria {
                smoothing_s: self.smoothing_s,
                still_rad_per_s: self.still_rad_per_s,
                still_m_per_s: self.still_m_per_s,
                min_duration_s: self.min_duration_s,
                max_seat_distance_m: self.max_seat_distance_m,
                stand_still_tolerance: self.stand_still,
            },
            out: self.out,
            overwrite: self.force,
            scene_truth: self.scene_truth,
            sigma_from_data: self.sigma_from_data,
        };
        Ok(render(&commands::import::import(&scene, options)?, self.format.into())?)
    }
}

impl FkArgs {
    fn run(self) -> anyhow::Result<String> {
        let joints = report::parse_fk_joints(&self.joints).unwrap_or_else(|problem| {
            clap::Error::raw(clap::error::ErrorKind::InvalidValue, problem.message + "\n").exit()
        });
        let posed = commands::fk::fk(&self.urdf, &self.tip, self.ur_kinematics.as_deref(), joints)?;
        Ok(render(&posed, self.format.into())?)
    }
}

/// The methods of `--method` (default: every method).
fn methods(method: Option<Method>) -> Vec<Method> {
    method.map_or(Method::ALL.to_vec(), |m| vec![m])
}

/// `--calibrate` with a method other than `ml` is a usage error (exit 2).
fn calibrate_needs_ml(calibrate: Option<Calibration>, method: Option<Method>) {
    if let (Some(_), Some(method)) = (calibrate, method)
        && method != Method::Ml
    {
        clap::Error::raw(
            clap::error::ErrorKind::ArgumentConflict,
            format!(
                "--calibrate fits kinematic parameters with --method ml only, not --method {}\n",
                method.name()
            ),
        )
        .exit();
    }
}

/// `--seed S` as the override `seed=S` after the others (so it wins).
fn with_seed(mut set: Vec<Override>, seed: Option<u64>) -> anyhow::Result<Vec<Override>> {
    if let Some(seed) = seed {
        set.push(Override::parse(&format!("seed={seed}"))?);
    }
    Ok(set)
}

/// Parses each `--set`/`--vary` argument (taken as text: clap's own message
/// would repeat a bad value raw, line breaks and all); a bad one is a usage
/// error (exit 2) with the parser's one-line message, the value escaped.
fn parsed<T>(texts: &[String], parse: fn(&str) -> Result<T, Problem>) -> Vec<T> {
    texts
        .iter()
        .map(|text| {
            parse(text).unwrap_or_else(|problem| {
                clap::Error::raw(clap::error::ErrorKind::InvalidValue, problem.message + "\n").exit()
            })
        })
        .collect()
}

/// `ROBOT=/topic` of `import --topic`.
fn robot_topic(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((robot, topic)) if !robot.is_empty() && topic.starts_with('/') => {
            Ok((robot.to_string(), topic.to_string()))
        }
        _ => Err(format!(
            "'{}' is not ROBOT=/topic (e.g. ur5e=/ur/joint_states)",
            basecal::names::text_escape(text)
        )),
    }
}

/// A `--seed` that becomes the scene's `seed` (a TOML integer: at most i64::MAX).
fn scene_seed(text: &str) -> Result<u64, String> {
    let seed: u64 = text.trim().parse().map_err(|_| {
        format!(
            "'{}' is not a whole number from 0 to {}",
            basecal::names::text_escape(text),
            i64::MAX
        )
    })?;
    if seed > i64::MAX as u64 {
        return Err(format!(
            "{seed} is above {}: a sweep's or budget's seed is the scene's `seed`, a TOML integer (at most 2^63−1)",
            i64::MAX
        ));
    }
    Ok(seed)
}

/// Every core this process may use (at most the `--jobs` bound).
fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map_or(1, usize::from)
        .min(basecal::study::sweep::MAX_JOBS)
}

/// A clap parser for a count in `[low, high]` (a usage error otherwise).
fn count_in(low: usize, high: usize) -> clap::builder::RangedU64ValueParser<usize> {
    clap::builder::RangedU64ValueParser::<usize>::new().range(low as u64..=high as u64)
}

/// Writes a result to stdout; a closed pipe or a full disk is an error, not a panic.
fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
        .context("writing to standard output")
}

/// `basecal design` ran and found failing checks (exit 3, not an error of the run).
#[derive(Debug)]
struct DesignFailed(String);

impl std::fmt::Display for DesignFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DesignFailed {}

/// Exit status when `basecal design` finds a failing check.
const EXIT_DESIGN_FAILED: u8 = 3;

/// Exit codes: 0 done, 1 error (bad input, I/O, a failed episode), 2 usage
/// error (clap), 3 a design check failed.
fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(error) => return usage_error(&error),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            use std::io::Write as _;
            // Nothing is left to tell if stderr is closed too.
            let line = basecal::names::text_escape(&format!("{error:#}"));
            let _ = writeln!(std::io::stderr(), "error: {line}");
            if error.is::<DesignFailed>() {
                ExitCode::from(EXIT_DESIGN_FAILED)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// Prints clap's help or version (exit 0), or a usage error as one line
/// (the problem, what it names and the usage, joined) and clap's hint
/// (exit 2).
fn usage_error(error: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    use std::io::Write as _;
    if matches!(error.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        let _ = error.print();
        return ExitCode::SUCCESS;
    }
    let rendered = error.render().to_string();
    let mut problem = Vec::new();
    let mut usage = None;
    let mut hint = None;
    for line in rendered.lines().map(str::trim).filter(|line| !line.is_empty()) {
        if line.starts_with("Usage:") {
            usage = Some(line);
        } else if line.starts_with("For more information") {
            hint = Some(line);
        } else if usage.is_none() {
            problem.push(line);
        }
    }
    let mut line = problem.join(" ");
    if let Some(usage) = usage {
        line.push_str(&format!(" ({usage})"));
    }
    let mut stderr = std::io::stderr();
    let _ = writeln!(stderr, "{line}");
    if let Some(hint) = hint {
        let _ = writeln!(stderr, "{hint}");
    }
    ExitCode::from(2)
}

#[cfg(test)]
mod tests {
    #[test]
    fn cli_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
