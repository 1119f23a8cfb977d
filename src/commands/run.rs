//! `basecal run`: an episode of a scene in physics, its readings written
//! and solved with every method, and a readable report.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use crate::commands::Report as _;
use crate::error::Result;
use crate::readings::{Readings, write_readings_relative};
use crate::record::Recorder;
use crate::report;
use crate::scene::Scene;
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, SolveOptions, solve_calibrated};
use crate::twin::world::TwinWorld;
use crate::twin::{ContactOutcome, Episode, Observer, Phase, run_episode};

/// Shows the episode's progress (contacts done, current phase) on a terminal.
struct Progress {
    bar: ProgressBar,
    last: Option<(usize, Phase)>,
}

impl Observer for Progress {
    fn on_step(&mut self, world: &TwinWorld, contact: usize, phase: Phase) {
        if self.last != Some((contact, phase)) {
            self.last = Some((contact, phase));
            self.bar.set_message(format!(
                "contact {contact}: {} (t = {:.2} s)",
                phase.name(),
                world.time_s
            ));
        }
    }

    fn on_contact(&mut self, _world: &TwinWorld, _outcome: &ContactOutcome) {
        self.bar.inc(1);
    }
}

/// Two observers in one.
struct Both<'a>(&'a mut dyn Observer, &'a mut dyn Observer);

impl Observer for Both<'_> {
    fn on_step(&mut self, world: &TwinWorld, contact: usize, phase: Phase) {
        self.0.on_step(world, contact, phase);
        self.1.on_step(world, contact, phase);
    }

    fn on_contact(&mut self, world: &TwinWorld, outcome: &ContactOutcome) {
        self.0.on_contact(world, outcome);
        self.1.on_contact(world, outcome);
    }
}

/// Runs the episode and times it; the progress bar shows only on a terminal;
/// `also` observes every step too (a recorder).
pub fn run_timed(scene: &Scene, seed: u64, also: Option<&mut dyn Observer>) -> Result<(Episode, f64)> {
    let bar = ProgressBar::new(scene.contacts.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} contacts  {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut progress = Progress { bar, last: None };
    let started = Instant::now();
    let episode = match also {
        Some(other) => run_episode(scene, seed, &mut Both(&mut progress, other)),
        None => run_episode(scene, seed, &mut progress),
    };
    progress.bar.finish_and_clear();
    Ok((episode?, started.elapsed().as_secs_f64()))
}

/// What `basecal run` writes and solves.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions<'a> {
    /// Seed (default: the scene's).
    pub seed: Option<u64>,
    /// Write the readings file here.
    pub readings_out: Option<&'a Path>,
    /// Write a Rerun recording here.
    pub rrd_out: Option<&'a Path>,
    /// Write the episode as a ROS 2 MCAP bag here.
    pub bag_out: Option<&'a Path>,
    /// Replace existing output files.
    pub overwrite: bool,
    /// The methods to solve with.
    pub methods: &'a [Method],
    /// `--calibrate`: `ml` also fits each robot's kinematic parameters.
    pub calibration: Option<Calibration>,
}

/// What `basecal run` did: the episode, its wall time, every method's
/// solution (or why it did not solve) and where it wrote; its JSON is
/// `basecal/run@1`.
#[derive(Debug)]
pub struct RunReport<'a> {
    /// The scene run.
    pub scene: &'a Scene,
    /// The episode's seed.
    pub seed: u64,
    /// The episode.
    pub episode: Episode,
    /// Its wall time, s.
    pub wall_s: f64,
    /// Per method: its name and the solution or the error.
    pub solutions: Vec<(String, std::result::Result<crate::solve::Solution, crate::Error>)>,
    /// The readings file written, if any.
    pub readings_out: Option<&'a Path>,
    /// The recording written, if any, with its size in bytes.
    pub rrd_out: Option<(&'a Path, u64)>,
}

/// Runs an episode, optionally writes its readings and a recording, and
/// solves the readings with the chosen methods (`ml` with the calibration,
/// if any).
pub fn run_and_report<'a>(scene: &'a Scene, options: &RunOptions<'a>) -> Result<RunReport<'a>> {
    let seed = options.seed.unwrap_or(scene.seed);
    let outputs: Vec<&Path> = [options.readings_out, options.rrd_out, options.bag_out]
        .into_iter()
        .flatten()
        .collect();
    crate::output::check_paths(&scene.input_files(), &outputs)?;
    // The recording's and the bag's writers refuse an existing file themselves.
    crate::output::refuse_existing(options.readings_out.as_slice(), options.overwrite)?;
    let mut recorder = match options.rrd_out {
        Some(path) => Some(Recorder::to_file(scene, seed, path, options.overwrite)?),
        None => None,
    };
    let mut bag = match options.bag_out {
        Some(path) => Some(crate::bag::write::BagWriter::create(
            scene,
            seed,
            path,
            options.overwrite,
        )?),
        None => None,
    };
    let (episode, wall_s) = match (recorder.as_mut(), bag.as_mut()) {
        (Some(recorder), Some(bag)) => run_timed(scene, seed, Some(&mut Both(recorder, bag)))?,
        (Some(recorder), None) => run_timed(scene, seed, Some(recorder))?,
        (None, Some(bag)) => run_timed(scene, seed, Some(bag))?,
        (None, None) => run_timed(scene, seed, None)?,
    };
    if let Some(bag) = bag {
        bag.finish()?;
    }
    if let Some(path) = options.readings_out {
        write_readings_relative(&episode.readings, path, options.overwrite)?;
    }
    let readings = Readings::from_file(&episode.readings, &scene.path, Path::new("."))?;
    let mut solutions = Vec::with_capacity(options.methods.len());
    for method in options.methods {
        let calibration = options.calibration.filter(|_| *method == Method::Ml);
        let solved = solve_calibrated(&readings, *method, &SolveOptions::default(), calibration);
        solutions.push((method.name().to_string(), solved));
    }
    if let Some(recorder) = recorder {
        recorder.finish(scene, &solutions)?;
    }
    let rrd_out = options
        .rrd_out
        .map(|path| (path, std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)));
    Ok(RunReport {
        scene,
        seed,
        episode,
        wall_s,
        solutions,
        readings_out: options.readings_out,
        rrd_out,
    })
}

/// [`run_and_report`], as the readable report.
pub fn run_and_solve(scene: &Scene, options: &RunOptions) -> Result<String> {
    Ok(run_and_report(scene, options)?.text())
}

/// The format tag of [`RunReport`]'s JSON.
pub const RUN_FORMAT: &str = "basecal/run@1";

/// `basecal/run@1`: the episode (simulated and wall time, steps, per
/// contact: robot, cup, seating error, contact force, settle time, lift-off
/// force) and per method the `basecal/solution@1` or the error.
fn run_value(run: &RunReport) -> serde_json::Result<serde_json::Value> {
    let scene = run.scene;
    let episode = &run.episode;
    let contacts: Vec<serde_json::Value> = episode
        .contacts
        .iter()
        .map(|c| {
            serde_json::json!({
                "index": c.index,
                "robot": scene.robots[c.robot].name,
                "cup": scene.contacts[c.index].reading.cup_name(),
                "seating_m": c.seating_error_m(),
                "contact_force_n": c.contact_force_n,
                "lateral_force_n": c.lateral_force_n,
                "settle_time_s": c.settle_time_s,
                "retract_peak_force_n": c.retract_peak_force_n,
            })
        })
        .collect();
    let solutions = run
        .solutions
        .iter()
        .map(|(method, solved)| {
            Ok(match solved {
                Ok(solution) => serde_json::json!({
                    "method": method,
                    "solution": serde_json::to_value(report::solution_file(solution))?,
                }),
                Err(error) => serde_json::json!({ "method": method, "error": error.to_string() }),
            })
        })
        .collect::<serde_json::Result<Vec<serde_json::Value>>>()?;
    Ok(serde_json::json!({
        "format": RUN_FORMAT,
        "scene": scene.name,
        "seed": run.seed,
        "sim_time_s": episode.sim_time_s,
        "wall_s": run.wall_s,
        "steps": episode.steps,
        "contacts": contacts,
        "notes": run_notes(run),
        "solutions": solutions,
        "readings": run.readings_out.map(|p| p.display().to_string()),
        "recording": run.rrd_out.map(|(p, _)| p.display().to_string()),
    }))
}

impl serde::Serialize for RunReport<'_> {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        run_value(self)
            .map_err(serde::ser::Error::custom)?
            .serialize(serializer)
    }
}

impl crate::commands::Report for RunReport<'_> {
    const COMMAND: &'static str = "run";

    fn text(&self) -> String {
        run_text(self)
    }
}

/// The run's notes: the scene's cup's ([`Scene::cup_notes`]), then the
/// episode's seating ([`crate::twin::Episode::seating_notes`]).
fn run_notes(run: &RunReport) -> Vec<String> {
    let mut notes = run.scene.cup_notes();
    notes.extend(run.episode.seating_notes(run.scene));
    notes
}

/// The readable report of a run.
fn run_text(run: &RunReport) -> String {
    let scene = run.scene;
    let episode = &run.episode;
    let seed = run.seed;
    let wall_s = run.wall_s;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "episode {} (seed {seed}): {} contacts, {:.2} s simulated in {:.2} s wall ({:.1}× real time), {} steps",
        crate::names::text_escape(&scene.name),
        episode.contacts.len(),
        episode.sim_time_s,
        wall_s,
        episode.sim_time_s / wall_s.max(1e-9),
        episode.steps
    );
    let _ = writeln!(
        out,
        "\n{:<8} {:<8} {:<6} {:>12} {:>10} {:>10} {:>9} {:>12}",
        "contact", "robot", "cup", "seating µm", "axial N", "lateral N", "settle s", "lift-off N"
    );
    for outcome in &episode.contacts {
        let _ = writeln!(
            out,
            "{:<8} {:<8} {:<6} {:>12.4} {:>10.1} {:>10.3} {:>9.3} {:>12.1}",
            outcome.index,
            scene.robots[outcome.robot].name,
            scene.contacts[outcome.index].reading.cup_name(),
            outcome.seating_error_m() * 1e6,
            outcome.contact_force_n,
            outcome.lateral_force_n,
            outcome.settle_time_s,
            outcome.retract_peak_force_n
        );
    }
    for note in run_notes(run) {
        let _ = writeln!(out, "\nnote: {note}");
    }
    for (method, solved) in &run.solutions {
        let _ = writeln!(out);
        match solved {
            Ok(solution) => out.push_str(&report::to_text(solution)),
            Err(error) => {
                let _ = writeln!(out, "method {method}: not solved: {error}");
            }
        }
    }
    if let Some(path) = run.readings_out {
        let _ = writeln!(out, "\nreadings written to {}", crate::names::path_text(path));
    }
    if let Some((path, size)) = run.rrd_out {
        let _ = writeln!(
            out,
            "recording written to {} ({:.1} MB); open it with `rerun {}`",
            crate::names::path_text(path),
            size as f64 / 1e6,
            crate::names::path_command_word(path)
        );
    }
    out
}
