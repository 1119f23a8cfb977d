//! Where an episode's wall time goes: per phase, the physics step (and,
//! with the cargo feature `profile`, rapier's own stages), the controllers
//! (IK, gravity feedforward, force law, settle bookkeeping), the overlap
//! check and the observer.
//!
//! Timing never changes what is simulated: the same seed gives the same
//! readings with or without a profile.

use std::time::{Duration, Instant};

use super::Phase;

/// Every phase, in the order the profile prints them.
pub const PHASES: [Phase; 6] = [
    Phase::StandMove,
    Phase::Approach,
    Phase::Descend,
    Phase::Settle,
    Phase::Record,
    Phase::Retract,
];

/// Rapier's own stage times of one or more steps (zero unless the cargo
/// feature `profile` turns rapier's profiler on).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Broad phase (AABB pairs).
    pub broad_phase: Duration,
    /// Narrow phase (contact manifolds: the cup trimeshes and needle balls).
    pub narrow_phase: Duration,
    /// Island construction.
    pub islands: Duration,
    /// Constraint solver (multibodies, joints, contacts).
    pub solver: Duration,
    /// Body and multibody position updates.
    pub update: Duration,
}

impl StageTimes {
    fn add(&mut self, other: &StageTimes) {
        self.broad_phase += other.broad_phase;
        self.narrow_phase += other.narrow_phase;
        self.islands += other.islands;
        self.solver += other.solver;
        self.update += other.update;
    }
}

/// The wall time of one phase, summed over an episode.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PhaseTimes {
    /// Physics steps taken in this phase.
    pub steps: u64,
    /// Simulated time of those steps, s.
    pub sim_s: f64,
    /// Inside rapier's `step`.
    pub physics: Duration,
    /// Rapier's stages (inside `physics`; zero without the feature `profile`).
    pub stages: StageTimes,
    /// The arm–stand overlap check after each step.
    pub overlap: Duration,
    /// The observer (recording, progress).
    pub observer: Duration,
    /// Everything else between steps: controllers, IK, gravity feedforward,
    /// force law, settle windows, world queries.
    pub control: Duration,
    /// Awake (simulated) bodies summed over the steps: the solver skips sleeping ones.
    pub awake_body_steps: u64,
}

impl PhaseTimes {
    /// Adds another phase's times to these.
    fn add(&mut self, other: &PhaseTimes) {
        self.steps += other.steps;
        self.sim_s += other.sim_s;
        self.physics += other.physics;
        self.stages.add(&other.stages);
        self.overlap += other.overlap;
        self.observer += other.observer;
        self.control += other.control;
        self.awake_body_steps += other.awake_body_steps;
    }

    /// Total wall time of the phase.
    pub fn total(&self) -> Duration {
        self.physics + self.overlap + self.observer + self.control
    }
}

/// What one step took.
pub(super) struct StepTimes {
    /// The phase it belongs to.
    pub phase: Phase,
    /// Its length, s.
    pub dt_s: f64,
    /// When the physics step started.
    pub started: Instant,
    /// Inside rapier's `step`.
    pub physics: Duration,
    /// Rapier's stages.
    pub stages: StageTimes,
    /// The overlap check.
    pub overlap: Duration,
    /// The observer.
    pub observer: Duration,
    /// Bodies awake.
    pub awake_bodies: usize,
}

/// Per-phase wall times of an episode.
#[derive(Debug, Clone)]
pub struct Profile {
    /// Indexed like [`PHASES`].
    pub phases: [PhaseTimes; 6],
    /// When the last step (or the episode) ended: time since then is control.
    mark: Instant,
}

impl Default for Profile {
    fn default() -> Self {
        Profile {
            phases: [PhaseTimes::default(); 6],
            mark: Instant::now(),
        }
    }
}

fn slot(phase: Phase) -> usize {
    PHASES.iter().position(|p| *p == phase).unwrap_or(0)
}

impl Profile {
    /// The times of one phase.
    pub fn phase(&self, phase: Phase) -> &PhaseTimes {
        &self.phases[slot(phase)]
    }

    /// Every phase added up.
    pub fn total(&self) -> PhaseTimes {
        let mut sum = PhaseTimes::default();
        for p in &self.phases {
            sum.add(p);
        }
        sum
    }

    /// Adds another episode's profile to this one.
    pub fn add(&mut self, other: &Profile) {
        for (a, b) in self.phases.iter_mut().zip(&other.phases) {
            a.add(b);
        }
    }

    /// Starts the clock of the control time before the first step.
    pub(super) fn start(&mut self) {
        self.mark = Instant::now();
    }

    /// Books one step: the control time since the last mark, then the
    /// step's measured times.
    pub(super) fn book_step(&mut self, step: &StepTimes) {
        let times = &mut self.phases[slot(step.phase)];
        times.steps += 1;
        times.sim_s += step.dt_s;
        times.control += step.started.saturating_duration_since(self.mark);
        times.physics += step.physics;
        times.stages.add(&step.stages);
        times.overlap += step.overlap;
        times.observer += step.observer;
        times.awake_body_steps += step.awake_bodies as u64;
        self.mark = Instant::now();
    }

    /// A table by phase: simulated time, steps, µs of wall time per
    /// simulated ms and per step (split into physics, rapier's stages,
    /// control, overlap check, observer), the share of the episode's wall
    /// time, the awake bodies; then the real-time factor.
    pub fn table(&self) -> String {
        let us = |d: Duration, steps: u64| {
            if steps == 0 {
                0.0
            } else {
                d.as_secs_f64() * 1e6 / steps as f64
            }
        };
        let all = self.total();
        let wall = all.total().as_secs_f64().max(1e-12);
        let mut out = String::from(
            "phase        sim s  steps  µs/sim-ms  µs/step  physics  (broad narrow island solver update)  control  overlap  observer  share  awake\n",
        );
        let mut row = |name: &str, p: &PhaseTimes| {
            out.push_str(&format!(
                "{name:<11} {:>6.2} {:>6} {:>10.1} {:>8.1} {:>8.1}  ({:>5.1} {:>6.1} {:>6.1} {:>6.1} {:>6.1})  {:>7.1} {:>8.1} {:>9.1} {:>5.1}% {:>6.1}\n",
                p.sim_s,
                p.steps,
                p.total().as_secs_f64() * 1e3 / p.sim_s.max(1e-12),
                us(p.total(), p.steps),
                us(p.physics, p.steps),
                us(p.stages.broad_phase, p.steps),
                us(p.stages.narrow_phase, p.steps),
                us(p.stages.islands, p.steps),
                us(p.stages.solver, p.steps),
                us(p.stages.update, p.steps),
                us(p.control, p.steps),
                us(p.overlap, p.steps),
                us(p.observer, p.steps),
                100.0 * p.total().as_secs_f64() / wall,
                p.awake_body_steps as f64 / p.steps.max(1) as f64,
            ));
        };
        for (phase, times) in PHASES.iter().zip(&self.phases) {
            if times.steps > 0 {
                row(phase.name(), times);
            }
        }
        row("all", &all);
        let sim_s = all.sim_s;
        out.push_str(&format!(
            "{:.2} s simulated in {:.3} s: {:.1}x real time\n",
            sim_s,
            wall,
            sim_s / wall
        ));
        out
    }
}
