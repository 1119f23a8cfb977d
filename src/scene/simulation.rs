//! The `[simulation]` table: time steps, substeps, settle and watchdog
//! times, and the bound of an episode's solver substeps.

use super::*;

/// `[simulation]`: integration and controller timing.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationFile {
    /// Physics time step, s (default 0.001).
    pub dt_s: f64,
    /// Solver substeps per contact step to start from (default 1): the
    /// settle doubles them, for the rest of that robot's contacts, while
    /// the wrist sensor's axial force at rest is off the press setpoint or
    /// when the needle has made no progress in most of the watchdog (the
    /// twin's convergence check), up to `max_solver_iterations`.
    pub solver_iterations: usize,
    /// The most solver substeps per contact step the convergence check may
    /// raise `solver_iterations` to (default 16, or `solver_iterations` if
    /// more); equal to `solver_iterations`, it forces them.
    pub max_solver_iterations: Option<usize>,
    /// Press every reading again from the same state (the arm at rest above
    /// its cup) at half the time steps (`dt_s` and the free-motion step)
    /// and keep halving until it moves less than 0.5 µrad and 0.5 µm, at
    /// most [`MAX_REFINEMENTS`] times; the finest reading stands (default
    /// false: each halving costs about twice the press before it).
    pub convergence_check: bool,
    /// Contact stiffness as a natural frequency, Hz (default 2000).
    pub contact_frequency_hz: f64,
    /// Contact damping ratio (default 5).
    pub contact_damping_ratio: f64,
    /// The needle counts as still below this tip speed, m/s (default 1e-3).
    pub settle_speed_m_per_s: f64,
    /// ... for this long, s (default 0.05).
    pub settle_time_s: f64,
    /// Longest time any controller phase may take, s (default 5).
    pub watchdog_s: f64,
    /// Height above the taught point where the descent starts, m (default 0.015).
    pub approach_height_m: f64,
    /// Descent speed along the cup axis, m/s (default 0.05).
    pub descent_speed_m_per_s: f64,
    /// Force the controller presses the needle into the cup with, N (default
    /// 20): the servo target goes `press_force_n / k_axis` past the taught
    /// point, `k_axis` being the nominal tip stiffness along the cup axis.
    pub press_force_n: f64,
    /// Duration of a joint-space move between poses, s (default 0.4).
    pub move_time_s: f64,
    /// Time step while every needle is clear of every cup, s (default
    /// `4 · dt_s`, at most 0.01). See [`SimulationFile::free_motion_dt_s`].
    pub free_motion_dt_s: Option<f64>,
    /// Solver substeps of an arm's free-motion step (default 1). Stand moves
    /// take substeps no longer than `dt_s` ([`SimulationFile::stand_move_substeps`]).
    pub free_motion_substeps: usize,
    /// A stand move locks once every joint is within this of its goal, m or
    /// rad, and moved slower than ten times it per second (at most 1e-5) over
    /// its last step (default [`DEFAULT_STAND_LOCK_TOLERANCE`], so that where
    /// the stand locks does not depend on the step it moved at).
    pub stand_lock_tolerance: Option<f64>,
}

/// The twin steps at `dt_s` when a needle is closer to a cup than this plus
/// twice the distance the fastest needle covers in a free-motion step, m.
pub const FINE_STEP_CLEARANCE_M: f64 = 0.001;

impl SimulationFile {
    /// The time step while every needle is clear of the cups, s.
    pub fn free_motion_dt_s(&self) -> f64 {
        self.free_motion_dt_s
            .unwrap_or((FREE_MOTION_STEPS_PER_STEP * self.dt_s).min(MAX_FREE_MOTION_DT_S))
            .max(self.dt_s)
    }

    /// The most solver substeps of a contact step (`max_solver_iterations`,
    /// or its default).
    pub fn max_substeps(&self) -> usize {
        self.max_solver_iterations
            .unwrap_or(DEFAULT_MAX_SOLVER_ITERATIONS.max(self.solver_iterations))
    }

    /// How close to its goal a stand move locks, m or rad
    /// (`stand_lock_tolerance`, or its default).
    pub fn stand_lock_tolerance(&self) -> f64 {
        self.stand_lock_tolerance.unwrap_or(DEFAULT_STAND_LOCK_TOLERANCE)
    }

    /// Solver substeps of a free-motion step while the stand moves: each no
    /// longer than `dt_s` (the stand's stiff motors converge to their
    /// targets as they would at `dt_s`).
    pub fn stand_move_substeps(&self) -> usize {
        (self.free_motion_dt_s() / self.dt_s - 1e-9).ceil().max(1.0) as usize
    }
}

/// The most solver substeps an episode may take ([`episode_substeps_bound`]).
pub const MAX_EPISODE_SUBSTEPS: f64 = 1e8;

/// A settle that makes progress ends in the watchdog after this many
/// `watchdog_s` in all (the episode's own bound, `watchdog_s` per phase,
/// holds too); a convergence check's press again may simulate its first
/// press's time plus as many `watchdog_s` (its settle may take as long).
pub const SETTLE_MAX_WATCHDOGS: usize = 12;

/// The most times `simulation.convergence_check` halves the time steps of
/// a press (down to an eighth of `dt_s`).
pub const MAX_REFINEMENTS: u32 = 3;

/// An episode with `simulation.convergence_check` may take this many times
/// [`MAX_EPISODE_SUBSTEPS`] ([`episode_substeps_limit`]): it presses again
/// at up to 8 times the step density.
pub const CHECKED_EPISODE_SUBSTEPS_FACTOR: f64 = 10.0;

/// The most solver substeps a scene's episode may take: [`MAX_EPISODE_SUBSTEPS`],
/// times [`CHECKED_EPISODE_SUBSTEPS_FACTOR`] with `convergence_check`.
pub fn episode_substeps_limit(simulation: &SimulationFile) -> f64 {
    if simulation.convergence_check {
        MAX_EPISODE_SUBSTEPS * CHECKED_EPISODE_SUBSTEPS_FACTOR
    } else {
        MAX_EPISODE_SUBSTEPS
    }
}

/// The longest an episode may simulate, s: `watchdog_s` for every phase it
/// can run (per contact: the arms home (one per robot), the stand move,
/// approach, descent, settle, retract; and one more).
pub fn episode_limit_s(simulation: &SimulationFile, robots: usize, contacts: usize) -> f64 {
    let phases_per_contact = robots as f64 + 5.0;
    simulation.watchdog_s * (phases_per_contact * contacts as f64 + 1.0)
}

/// The most solver substeps an episode can take: [`episode_limit_s`] at the
/// densest stepping, `max(max_solver_iterations / dt_s, free_motion_substeps /
/// free_motion_dt_s, stand_move_substeps / free_motion_dt_s)` substeps per
/// simulated second; with `convergence_check`, plus the presses again at
/// 2, 4 and 8 times that density, each simulating at most its first press's
/// time plus [`SETTLE_MAX_WATCHDOGS`] × `watchdog_s` (the first presses
/// take at most the episode).
pub fn episode_substeps_bound(simulation: &SimulationFile, robots: usize, contacts: usize) -> f64 {
    let free_dt_s = simulation.free_motion_dt_s();
    let per_s = (simulation.max_substeps() as f64 / simulation.dt_s)
        .max(simulation.free_motion_substeps as f64 / free_dt_s)
        .max(simulation.stand_move_substeps() as f64 / free_dt_s);
    let presses_again = if simulation.convergence_check {
        let density: f64 = (1..=MAX_REFINEMENTS).map(|k| 2.0_f64.powi(k as i32)).sum();
        let slack_s = contacts as f64 * SETTLE_MAX_WATCHDOGS as f64 * simulation.watchdog_s;
        (episode_limit_s(simulation, robots, contacts) + slack_s) * per_s * density
    } else {
        0.0
    };
    episode_limit_s(simulation, robots, contacts) * per_s + presses_again
}

/// The default `simulation.stand_lock_tolerance`, m or rad: with 1e-5 the
/// stand locked up to 2.8 µm and µrad from where a converged reference locks
/// it (its readings record where), and near the kincal scene's straight
/// SCARA elbow a cup moved that much turns the first two joints by up to
/// 31 µrad; with 1e-7, 1.3 µrad.
pub const DEFAULT_STAND_LOCK_TOLERANCE: f64 = 1e-7;

/// The default `simulation.max_solver_iterations`.
pub const DEFAULT_MAX_SOLVER_ITERATIONS: usize = 16;

/// The default free-motion time step in contact steps `dt_s`.
pub const FREE_MOTION_STEPS_PER_STEP: f64 = 4.0;

/// The longest free-motion time step, s.
pub const MAX_FREE_MOTION_DT_S: f64 = 0.01;

impl Default for SimulationFile {
    fn default() -> Self {
        SimulationFile {
            dt_s: 1e-3,
            solver_iterations: 1,
            max_solver_iterations: None,
            convergence_check: false,
            contact_frequency_hz: 2000.0,
            contact_damping_ratio: 5.0,
            settle_speed_m_per_s: 1e-3,
            settle_time_s: 0.05,
            watchdog_s: 5.0,
            approach_height_m: 0.015,
            descent_speed_m_per_s: 0.05,
            press_force_n: 20.0,
            move_time_s: 0.4,
            free_motion_dt_s: None,
            free_motion_substeps: 1,
            stand_lock_tolerance: None,
        }
    }
}

/// Most solver iterations per step.
pub const MAX_SOLVER_ITERATIONS: usize = 64;

/// An episode's solver substeps within [`episode_substeps_limit`], or an error naming the keys.
pub(super) fn check_episode_bound(at: &Located, sim: &SimulationFile, robots: usize, contacts: usize) -> Result<()> {
    let bound = episode_substeps_bound(sim, robots, contacts);
    let limit = episode_substeps_limit(sim);
    if bound <= limit {
        return Ok(());
    }
    Err(at.err(
        "simulation",
        format!(
            "an episode may take {} solver substeps, more than the limit {}: {} s of simulated time \
             (simulation.watchdog_s {} · ((robots {robots} + 5) · contacts {contacts} + 1)) at up to {} substeps \
             per simulated second (simulation.max_solver_iterations {} / simulation.dt_s {}, or \
             simulation.free_motion_substeps {} / simulation.free_motion_dt_s {}){}; lower watchdog_s or \
             max_solver_iterations, raise dt_s, or plan fewer contacts",
            show_number(bound.round()),
            show_number(limit),
            show_number(episode_limit_s(sim, robots, contacts)),
            show_number(sim.watchdog_s),
            show_number((bound / episode_limit_s(sim, robots, contacts)).round()),
            sim.max_substeps(),
            show_number(sim.dt_s),
            sim.free_motion_substeps,
            show_number(sim.free_motion_dt_s()),
            if sim.convergence_check {
                ", and the convergence check's presses again at 2, 4 and 8 times that"
            } else {
                ""
            },
        ),
    ))
}

pub(super) fn validate_simulation(at: &Located, sim: &SimulationFile) -> Result<()> {
    at.within("simulation.dt_s", sim.dt_s, 1e-5, 0.01, " s")?;
    if let Some(free) = sim.free_motion_dt_s {
        at.within(
            "simulation.free_motion_dt_s",
            free,
            sim.dt_s,
            MAX_FREE_MOTION_DT_S,
            " s (at least dt_s)",
        )?;
    }
    at.count(
        "simulation.free_motion_substeps",
        sim.free_motion_substeps,
        1,
        MAX_SOLVER_ITERATIONS,
    )?;
    at.count(
        "simulation.solver_iterations",
        sim.solver_iterations,
        1,
        MAX_SOLVER_ITERATIONS,
    )?;
    if let Some(tolerance) = sim.stand_lock_tolerance {
        at.within("simulation.stand_lock_tolerance", tolerance, 1e-9, 1e-3, " (m or rad)")?;
    }
    if let Some(most) = sim.max_solver_iterations {
        if most < sim.solver_iterations {
            return Err(at.err(
                "simulation.max_solver_iterations",
                format!("{most} is below simulation.solver_iterations {}", sim.solver_iterations),
            ));
        }
        at.count("simulation.max_solver_iterations", most, 1, MAX_SOLVER_ITERATIONS)?;
    }
    at.within(
        "simulation.contact_frequency_hz",
        sim.contact_frequency_hz,
        1.0,
        1e5,
        " Hz",
    )?;
    at.positive_up_to("simulation.contact_damping_ratio", sim.contact_damping_ratio, 100.0, "")?;
    at.positive_up_to("simulation.settle_speed_m_per_s", sim.settle_speed_m_per_s, 1.0, " m/s")?;
    at.positive_up_to("simulation.watchdog_s", sim.watchdog_s, 60.0, " s")?;
    at.positive_up_to(
        "simulation.settle_time_s",
        sim.settle_time_s,
        sim.watchdog_s,
        " s (watchdog_s)",
    )?;
    at.positive_up_to(
        "simulation.move_time_s",
        sim.move_time_s,
        sim.watchdog_s,
        " s (watchdog_s)",
    )?;
    at.positive_up_to("simulation.approach_height_m", sim.approach_height_m, 1.0, " m")?;
    at.within(
        "simulation.descent_speed_m_per_s",
        sim.descent_speed_m_per_s,
        1e-4,
        1.0,
        " m/s",
    )?;
    at.within("simulation.press_force_n", sim.press_force_n, 0.0, 1e4, " N")
}
