//! `basecal run`: an episode of a scene in physics, its readings written
//! and solved with every method, and a readable report.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use crate::error::Result;
use crate::readings::Readings;
use crate::record::Recorder;
use crate::report;
use crate::scene::Scene;
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, SolveOptions, solve_calibrated};
use crate::twin::world::TwinWorld;
use crate::twin::{ContactOutcome, Episode, Observer, Phase, run_episode, write_episode_readings};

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
    /// Replace existing output files.
    pub overwrite: bool,
    /// The methods to solve with.
    pub methods: &'a [Method],
    /// `--calibrate`: `ml` also fits each robot's kinematic parameters.
    pub calibration: Option<Calibration>,
}

/// Runs an episode, optionally writes its readings and a recording, solves
/// the readings with the chosen methods (`ml` with the calibration, if
/// any), and returns the report.
pub fn run_and_solve(scene: &Scene, options: &RunOptions) -> Result<String> {
    let seed = options.seed.unwrap_or(scene.seed);
    let mut inputs: Vec<&Path> = vec![scene.path.as_path()];
    inputs.extend(scene.robots.iter().map(|r| r.nominal.urdf_path.as_path()));
    let outputs: Vec<&Path> = [options.readings_out, options.rrd_out].into_iter().flatten().collect();
    crate::readings::check_outputs(&inputs, &outputs)?;
    if let Some(path) = options.readings_out
        && path.exists()
        && !options.overwrite
    {
        return Err(crate::error::Error::file_exists(path));
    }
    let mut recorder = match options.rrd_out {
        Some(path) => Some(Recorder::to_file(scene, seed, path, options.overwrite)?),
        None => None,
    };
    let (episode, wall_s) = run_timed(scene, seed, recorder.as_mut().map(|r| r as &mut dyn Observer))?;
    if let Some(path) = options.readings_out {
        write_episode_readings(&episode, path, options.overwrite)?;
    }
    let readings = Readings::from_file(&episode.readings, &scene.path, Path::new("."))?;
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
        "\n{:<8} {:<8} {:<6} {:>12} {:>10} {:>9} {:>12} {:>14}",
        "contact", "robot", "cup", "seating mm", "force N", "settle s", "lift-off N", "stand give µm"
    );
    for outcome in &episode.contacts {
        let _ = writeln!(
            out,
            "{:<8} {:<8} {:<6} {:>12.4} {:>10.2} {:>9.3} {:>12.2} {:>14.3}",
            outcome.index,
            scene.robots[outcome.robot].name,
            scene.contacts[outcome.index].reading.cup_name(),
            outcome.seating_error_m() * 1e3,
            outcome.contact_force_n,
            outcome.settle_time_s,
            outcome.retract_peak_force_n,
            outcome.stand_give * 1e6
        );
    }
    let mut solutions = Vec::with_capacity(options.methods.len());
    for method in options.methods {
        let _ = writeln!(out);
        let calibration = options.calibration.filter(|_| *method == Method::Ml);
        match solve_calibrated(&readings, *method, &SolveOptions::default(), calibration) {
            Ok(solution) => {
                out.push_str(&report::to_text(&solution));
                solutions.push((method.name().to_string(), Ok(solution)));
            }
            Err(error) => {
                let _ = writeln!(out, "method {}: not solved: {error}", method.name());
                solutions.push((method.name().to_string(), Err(error.to_string())));
            }
        }
    }
    if let Some(recorder) = recorder {
        recorder.finish(scene, &solutions)?;
    }
    if let Some(path) = options.readings_out {
        let _ = writeln!(out, "\nreadings written to {}", path.display());
    }
    if let Some(path) = options.rrd_out {
        let size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        let _ = writeln!(
            out,
            "recording written to {} ({:.1} MB); open it with `rerun {}`",
            path.display(),
            size as f64 / 1e6,
            path.display()
        );
    }
    Ok(out)
}
