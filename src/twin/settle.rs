//! The settle: a needle pressed into its cup, stepped until the means of its
//! tip, joints and contact force over two windows agree (see
//! [`Runner::settle`]), with the substep escalation, the compliant stand's
//! cup moves and the watchdog's message.

use std::collections::VecDeque;

use nalgebra::Vector3;

use super::{
    CUP_REST_FRACTION, CUP_REST_SHIFT_M, CUP_REST_TURN_RAD, FORCE_BALANCE_TOLERANCE, MAX_CUP_MOVES, Phase, Runner,
    SETTLE_CHATTER_RATIO, SETTLE_CHATTER_SPEED, SETTLE_ESCALATE_AFTER, SETTLE_FORCE_TOLERANCE, SETTLE_JOINT_SPEED,
    SETTLE_MAX_PGS_ITERATIONS, SETTLE_MAX_WATCHDOGS, SETTLE_PROGRESS_CHECKS, SETTLE_PROGRESS_DECAY, SETTLE_PROGRESS_M,
    SETTLE_REST_FLOOR, SETTLE_REST_JOINT, SETTLE_REST_LOOKBACK_S, SETTLE_REST_NOISE_SIGMAS,
    SETTLE_TIME_CONSTANT_FLOOR_S, SETTLE_WINDOW_STEPS, Settled, contact_error, press_time_constant_s,
};
use crate::error::{EpisodeFailure, Error, Result};
use crate::scene::{PressMode, SimulationFile};

/// One step's sample: the tip (world, m), the joints (rad, m) and the wrist
/// sensor's force (world, N).
type Sample = (Vector3<f64>, Vec<f64>, Vector3<f64>);

/// The means of a run of samples: tip, joints, force.
fn mean_of(samples: &[Sample]) -> Sample {
    let n = samples.len() as f64;
    let tip = samples.iter().map(|s| s.0).sum::<Vector3<f64>>() / n;
    let dof = samples.first().map_or(0, |s| s.1.len());
    let joints: Vec<f64> = (0..dof)
        .map(|j| samples.iter().map(|s| s.1[j]).sum::<f64>() / n)
        .collect();
    let force = samples.iter().map(|s| s.2).sum::<Vector3<f64>>() / n;
    (tip, joints, force)
}

/// A settle's step counts and limits, fixed for the whole settle.
struct Limits {
    /// Still windows in a row that end the settle.
    needed: usize,
    /// The watchdog, steps without progress.
    limit: usize,
    /// The press's time constant, s.
    time_constant_s: f64,
    /// How much slower than the floor the press is (at least 1).
    slowness: f64,
    /// The tip's drift limit, m/s.
    tip_speed_limit: f64,
    /// The joints' drift limit, rad/s or m/s.
    joint_speed_limit: f64,
    /// Whether the press holds a force (else a position).
    force_mode: bool,
    /// The window's duration, s.
    window_s: f64,
    /// Steps without rest after which the substeps double.
    escalate_after: usize,
    /// Steps between progress checks.
    progress_check: usize,
    /// The most steps a settle runs, all watchdogs included.
    most_steps: usize,
    /// Steps over which the joints' drift's decay is measured.
    lookback: usize,
}

/// What the last comparison of two windows found (for the watchdog's message).
struct LastWindow {
    /// The tip's drift, m/s.
    drift: f64,
    /// The joint that drifted most and its drift (rad/s or m/s).
    joint_drift_at: (usize, f64),
    /// The change of the force along the cup axis, N.
    force_change_n: f64,
    /// The limit of that change, N.
    force_limit_n: f64,
    /// The joints' distance still to travel, extrapolated (rad or m).
    to_travel: f64,
    /// The mean of the tip's speed as the solver left it each step, m/s
    /// (well above the drift where the needle chatters).
    solver_speed: f64,
}

/// Two consecutive windows compared.
struct Comparison {
    /// The later window's means.
    now: Sample,
    /// The later window's force along the cup axis, N.
    force_now: f64,
    /// The later window's force across the cup axis, N.
    lateral_now: f64,
    /// The drifts and the force change.
    last: LastWindow,
}

impl Limits {
    fn new(runner: &Runner, sim: &SimulationFile, robot: usize) -> Limits {
        let limit = runner.steps_for(sim.watchdog_s);
        // At rest, not only slow: the drift limits shrink with a slow press.
        let time_constant_s = press_time_constant_s(runner.scene, robot);
        let slowness = (time_constant_s / SETTLE_TIME_CONSTANT_FLOOR_S).max(1.0);
        Limits {
            needed: runner.steps_for(sim.settle_time_s),
            limit,
            time_constant_s,
            slowness,
            tip_speed_limit: sim.settle_speed_m_per_s / slowness,
            joint_speed_limit: SETTLE_JOINT_SPEED / slowness,
            force_mode: runner.scene.robots[robot].press.mode == PressMode::Force,
            window_s: sim.dt_s * SETTLE_WINDOW_STEPS as f64,
            // A settle that has not come to rest, nor made progress, within
            // most of the watchdog doubles the contact substeps (as an
            // unbalanced force does).
            escalate_after: ((limit as f64 * SETTLE_ESCALATE_AFTER) as usize).max(1),
            // The watchdog counts the time without progress: a needle that
            // still slides into its cup (the tip's window mean moving more than
            // SETTLE_PROGRESS_M per progress check, or its joints' drift
            // falling below SETTLE_PROGRESS_DECAY of the last check's) keeps
            // settling, up to SETTLE_MAX_WATCHDOGS watchdogs in all.
            progress_check: (limit / SETTLE_PROGRESS_CHECKS).max(1),
            most_steps: limit.saturating_mul(SETTLE_MAX_WATCHDOGS),
            lookback: runner
                .steps_for(SETTLE_REST_LOOKBACK_S.max(time_constant_s))
                .max(2 * SETTLE_WINDOW_STEPS),
        }
    }
}

/// The joints' largest drift after each compared step, over a lookback,
/// and the least span its decay is measured over.
struct DriftHistory {
    /// The drifts, oldest first (at most `lookback + 1`).
    drifts: VecDeque<f64>,
    /// The longest span, steps.
    lookback: usize,
    /// The least span, steps: two windows, and after a new start (twice
    /// the substeps, a cup move) the whole lookback, as the step change
    /// leaves a transient.
    least: usize,
}

impl DriftHistory {
    fn new(lookback: usize) -> DriftHistory {
        DriftHistory {
            drifts: VecDeque::with_capacity(lookback + 2),
            lookback,
            least: 2 * SETTLE_WINDOW_STEPS,
        }
    }

    /// A new start: the drifts so far are forgotten.
    fn restart(&mut self) {
        self.drifts.clear();
        self.least = self.lookback;
    }

    /// Keeps `drift` and returns the joints' distance still to travel
    /// ([`still_to_travel`]) with `noise`, at steps of `dt_s`.
    fn push(&mut self, drift: f64, noise: f64, dt_s: f64) -> f64 {
        self.drifts.push_back(drift);
        if self.drifts.len() > self.lookback + 1 {
            self.drifts.pop_front();
        }
        let measured = self.drifts.len() - 1;
        let drift_then = match self.drifts.front() {
            Some(&then) if measured >= self.least => then,
            _ => 0.0,
        };
        still_to_travel(drift, drift_then, measured as f64 * dt_s, noise)
    }
}

/// The joints' distance still to travel, extrapolated from their drift now
/// and `lookback_s` earlier as an exponential approach would go on
/// ([`SETTLE_REST_JOINT`]): zero under `noise` (the drift the window means'
/// own scatter gives) or [`SETTLE_REST_FLOOR`], infinite where the drift
/// has not decayed.
fn still_to_travel(drift_now: f64, drift_then: f64, lookback_s: f64, noise: f64) -> f64 {
    if drift_now <= SETTLE_REST_FLOOR.max(noise) {
        return 0.0;
    }
    // `!(a > b)` and not `a <= b`: a NaN drift is no decay either.
    if !(drift_then > drift_now && lookback_s > 0.0) {
        return f64::INFINITY;
    }
    drift_now * lookback_s / (drift_then / drift_now).ln()
}

/// The drift of joint `joint` that the scatter of its samples in the last
/// window of `samples` about their straight line (the chatter, not the
/// drift) gives two window means, rad/s or m/s: [`SETTLE_REST_NOISE_SIGMAS`]
/// standard errors of their difference over a window (a pressed ball
/// chatters, and more so at finer steps).
fn drift_noise(samples: &[Sample], joint: usize, window_s: f64) -> f64 {
    let window = &samples[samples.len().saturating_sub(SETTLE_WINDOW_STEPS)..];
    let n = window.len() as f64;
    if n < 3.0 {
        return 0.0;
    }
    // The least-squares line through (k, x_k), k centred.
    let centre = (n - 1.0) / 2.0;
    let mean = window.iter().map(|s| s.1[joint]).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (k, sample) in window.iter().enumerate() {
        let dk = k as f64 - centre;
        sxy += dk * (sample.1[joint] - mean);
        sxx += dk * dk;
    }
    let slope = sxy / sxx;
    let residuals = window
        .iter()
        .enumerate()
        .map(|(k, sample)| (sample.1[joint] - mean - slope * (k as f64 - centre)).powi(2))
        .sum::<f64>();
    let variance = residuals / (n - 2.0);
    SETTLE_REST_NOISE_SIGMAS * (2.0 * variance / n).sqrt() / window_s
}

/// Compares the two windows of `samples` (exactly two windows long).
fn compare(samples: &[Sample], axis_world: &Vector3<f64>, setpoint_n: f64, window_s: f64) -> Comparison {
    let window = SETTLE_WINDOW_STEPS;
    let (tip_before, joints_before, force_vector_before) = mean_of(&samples[..window]);
    let (tip_now, joints_now, force_vector_now) = mean_of(&samples[window..]);
    // The sensor's force in the cup frame: along the cup axis (the
    // press), and across it.
    let force_before = force_vector_before.dot(axis_world);
    let force_now = force_vector_now.dot(axis_world);
    let lateral_now = (force_vector_now - axis_world * force_now).norm();
    let drift = (tip_now - tip_before).norm() / window_s;
    let joint_drift_at = joints_now
        .iter()
        .zip(&joints_before)
        .map(|(a, b)| (a - b).abs() / window_s)
        .enumerate()
        .fold((0, 0.0), |best, (j, v)| if v > best.1 { (j, v) } else { best });
    let force_scale_n = force_now.abs().max(setpoint_n);
    Comparison {
        now: (tip_now, joints_now, force_vector_now),
        force_now,
        lateral_now,
        last: LastWindow {
            drift,
            joint_drift_at,
            force_change_n: (force_now - force_before).abs(),
            force_limit_n: SETTLE_FORCE_TOLERANCE * force_scale_n,
            to_travel: f64::INFINITY,
            solver_speed: 0.0,
        },
    }
}

impl Runner<'_> {
    /// Runs `control` every step until the needle has settled: the means of
    /// the tip position, the joints and the contact force over a window of
    /// [`SETTLE_WINDOW_STEPS`] differ from the previous window's by less
    /// than `settle_speed_m_per_s`, [`SETTLE_JOINT_SPEED`] (both per unit
    /// time) and [`SETTLE_FORCE_TOLERANCE`] of `setpoint_n` (the force the press holds),
    /// and the joints' drift extrapolated over its decay leaves less than
    /// [`SETTLE_REST_JOINT`] to travel, for `settle_time_s`. Means, not single steps: a ball in a faceted cone
    /// chatters from step to step. The arm is kept awake (commands wake it),
    /// so its contacts are solved to the end. Returns the last window's
    /// means: what the controller reads (a cell averages its encoders over
    /// the still window; a single sample carries the contact's chatter).
    pub(super) fn settle(
        &mut self,
        index: usize,
        robot: usize,
        axis_world: &Vector3<f64>,
        setpoint_n: f64,
        control: &mut dyn FnMut(&mut Runner) -> Result<()>,
    ) -> Result<Settled> {
        let sim = self.sim();
        let limits = Limits::new(self, &sim, robot);
        let window = SETTLE_WINDOW_STEPS;
        // (tip, joints, the wrist sensor's force) of the last two windows.
        let mut history: VecDeque<Sample> = VecDeque::with_capacity(2 * window + 1);
        // The solver's tip speed of the last window's steps, m/s.
        let mut speeds: VecDeque<f64> = VecDeque::with_capacity(window + 1);
        // Compared steps in a row whose window chattered.
        let mut chattering = 0;
        let mut still = 0;
        let mut moves = 0;
        let mut last = LastWindow {
            drift: f64::INFINITY,
            joint_drift_at: (0, f64::INFINITY),
            force_change_n: f64::INFINITY,
            force_limit_n: SETTLE_FORCE_TOLERANCE * setpoint_n,
            to_travel: f64::INFINITY,
            solver_speed: 0.0,
        };
        let mut drifts = DriftHistory::new(limits.lookback);
        let mut drift_mark: Option<f64> = None;
        let mut since_escalation = 0;
        let mut last_progress = 0;
        // The watchdog counts from the last progress or substep doubling.
        let mut watch_from = 0;
        let mut progress_mark: Option<Vector3<f64>> = None;
        for step in 0..limits.most_steps {
            if step - watch_from >= limits.limit {
                break;
            }
            if step % limits.progress_check == 0 && history.len() >= window {
                let samples = history.make_contiguous();
                let tip_now = mean_of(&samples[samples.len() - window..]).0;
                let drift_now = last.joint_drift_at.1;
                let slid = progress_mark.is_some_and(|mark| (tip_now - mark).norm() > SETTLE_PROGRESS_M);
                // A falling drift is progress only while the needle is not
                // still (a still needle's drift falls into the noise), and
                // only by more than the drift's noise (a chattering contact).
                let noise = drift_noise(samples, last.joint_drift_at.0, limits.window_s);
                let slowed = still == 0
                    && drift_mark
                        .is_some_and(|mark| drift_now < SETTLE_PROGRESS_DECAY * mark && mark - drift_now > noise);
                if slid || slowed {
                    last_progress = step;
                    watch_from = step;
                    // Substeps help a contact that does not converge, not a
                    // ball that still slides or creeps.
                    since_escalation = 0;
                }
                progress_mark = Some(tip_now);
                // The drift's mark stays at the last progress: a slow decay
                // (a creep whose time constant is many progress checks)
                // makes progress once it has fallen far enough since.
                if slid || slowed || drift_mark.is_none() {
                    drift_mark = drift_now.is_finite().then_some(drift_now);
                }
            }
            since_escalation += 1;
            if since_escalation > limits.escalate_after
                && (self.double_substeps(&sim, robot) || self.double_pgs_iterations(robot))
            {
                // Twice the substeps (at their most, twice the Gauss-Seidel
                // iterations) is a new start: the watchdog counts from here
                // (the settle still ends within `most_steps`).
                since_escalation = 0;
                still = 0;
                watch_from = step;
                history.clear();
                chattering = 0;
                drifts.restart();
            }
            self.settle_step(index, robot, control, &mut history)?;
            speeds.push_back(self.world.tip_speed(robot));
            if speeds.len() > window {
                speeds.pop_front();
            }
            if history.len() < 2 * window {
                continue;
            }
            let compared = compare(history.make_contiguous(), axis_world, setpoint_n, limits.window_s);
            last = compared.last;
            // The velocity the solve ends with does not move the tip: more
            // Gauss-Seidel iterations, and a new start.
            let speed = speeds.iter().sum::<f64>() / speeds.len() as f64;
            last.solver_speed = speed;
            if speed > SETTLE_CHATTER_SPEED * limits.tip_speed_limit && speed > SETTLE_CHATTER_RATIO * last.drift {
                chattering += 1;
            } else {
                chattering = 0;
            }
            if chattering >= window && self.double_pgs_iterations(robot) {
                chattering = 0;
                since_escalation = 0;
                still = 0;
                watch_from = step;
                history.clear();
                speeds.clear();
                drifts.restart();
                continue;
            }
            last.to_travel = drifts.push(
                last.joint_drift_at.1,
                drift_noise(history.make_contiguous(), last.joint_drift_at.0, limits.window_s),
                sim.dt_s,
            );
            let force_steady = last.force_change_n <= last.force_limit_n;
            if !(last.drift < limits.tip_speed_limit
                && last.joint_drift_at.1 < limits.joint_speed_limit
                && last.to_travel < SETTLE_REST_JOINT
                && force_steady)
            {
                still = 0;
                continue;
            }
            still += 1;
            if still < limits.needed {
                continue;
            }
            let (tip_now, joints_now, force_vector_now) = compared.now;
            let force_now = compared.force_now;
            let unbalanced = limits.force_mode && (force_now - setpoint_n).abs() > FORCE_BALANCE_TOLERANCE * setpoint_n;
            if unbalanced && self.double_substeps(&sim, robot) {
                // Not converged: twice the substeps, settle again.
                since_escalation = 0;
                still = 0;
                history.clear();
                chattering = 0;
                drifts.restart();
            } else if self.stand_follows(index, &tip_now, &force_vector_now) {
                // The compliant stand's cup moves to this load: settle anew.
                still = 0;
                history.clear();
                chattering = 0;
                drifts.restart();
                moves += 1;
                if moves > MAX_CUP_MOVES {
                    return Err(self.cup_moves_error(index, robot));
                }
            } else {
                return Ok(Settled {
                    force_n: force_now,
                    lateral_force_n: compared.lateral_now,
                    tip_world_m: tip_now,
                    joints: joints_now,
                    landing_world_m: None,
                    substeps: self.substeps_now,
                    pgs_iterations: self.pgs_iterations_now,
                    dt_s: sim.dt_s,
                    convergence_change: None,
                });
            }
        }
        Err(self.settle_watchdog_error(index, robot, &sim, &limits, &last, (last_progress, watch_from)))
    }

    /// Doubles the contact Gauss-Seidel iterations of `robot` (up to
    /// [`SETTLE_MAX_PGS_ITERATIONS`]); false when they are at the most already.
    fn double_pgs_iterations(&mut self, robot: usize) -> bool {
        if self.pgs_iterations_now >= SETTLE_MAX_PGS_ITERATIONS {
            return false;
        }
        self.pgs_iterations_now = (2 * self.pgs_iterations_now).min(SETTLE_MAX_PGS_ITERATIONS);
        self.contact_pgs_iterations[robot] = self.pgs_iterations_now;
        true
    }

    /// Doubles the contact substeps of `robot` (up to the scene's most);
    /// false when they are at the most already.
    fn double_substeps(&mut self, sim: &SimulationFile, robot: usize) -> bool {
        if self.substeps_now >= sim.max_substeps() {
            return false;
        }
        self.substeps_now = (2 * self.substeps_now).min(sim.max_substeps());
        self.contact_substeps[robot] = self.substeps_now;
        true
    }

    /// One settle step: the controller, the arm kept awake, the physics, and
    /// the step's sample kept in `history` (the last two windows).
    fn settle_step(
        &mut self,
        index: usize,
        robot: usize,
        control: &mut dyn FnMut(&mut Runner) -> Result<()>,
        history: &mut VecDeque<Sample>,
    ) -> Result<()> {
        self.plan_step(Phase::Settle);
        control(self)?;
        self.world.wake_arm(robot);
        self.step(index, Phase::Settle)?;
        history.push_back((
            self.world.tip_pose(robot).translation.vector,
            self.world.arm_joints(robot),
            self.world.needle_contact_force_world_n(robot),
        ));
        if history.len() > 2 * SETTLE_WINDOW_STEPS {
            history.pop_front();
        }
        Ok(())
    }

    /// The compliant stand's cup kept moving under the needle.
    fn cup_moves_error(&self, index: usize, robot: usize) -> Error {
        contact_error(
            index,
            self.scene,
            EpisodeFailure::Watchdog,
            format!(
                "the compliant stand did not come to rest under the needle of '{}' within {MAX_CUP_MOVES} \
                 moves of its cup (each more than {CUP_REST_SHIFT_M:.0e} m or {CUP_REST_TURN_RAD:.0e} rad \
                 and {CUP_REST_FRACTION} of its deflection)",
                self.scene.robots[robot].name
            ),
        )
    }

    /// The watchdog's error: how long the needle had, what the last window
    /// found against the limits, and whether the tip was still sliding.
    fn settle_watchdog_error(
        &self,
        index: usize,
        robot: usize,
        sim: &SimulationFile,
        limits: &Limits,
        last: &LastWindow,
        (last_progress, watch_from): (usize, usize),
    ) -> Error {
        let Limits {
            limit,
            time_constant_s,
            slowness,
            tip_speed_limit,
            joint_speed_limit,
            progress_check,
            most_steps,
            ..
        } = *limits;
        let LastWindow {
            drift,
            joint_drift_at,
            force_change_n,
            force_limit_n,
            to_travel,
            solver_speed,
        } = *last;
        contact_error(
            index,
            self.scene,
            EpisodeFailure::Watchdog,
            format!(
                "watchdog: the needle of '{}' did not settle within {}{} (last window: tip drift {drift:.2e} m/s, \
                 limit {tip_speed_limit:.0e}, the solver's tip speed {solver_speed:.2e} m/s at {} substeps and {} \
                 Gauss-Seidel iterations; joint {} drift {:.2e} per s, limit {joint_speed_limit:.0e}; joints still to \
                 travel {to_travel:.1e} by their drift's decay, limit {SETTLE_REST_JOINT:.0e}; force change \
                 {force_change_n:.3} N, limit {force_limit_n:.3}){}",
                self.scene.robots[robot].name,
                if watch_from + limit >= most_steps {
                    format!(
                        "{} s ({SETTLE_MAX_WATCHDOGS} × watchdog_s)",
                        sim.watchdog_s * SETTLE_MAX_WATCHDOGS as f64
                    )
                } else {
                    format!("{} s", sim.watchdog_s)
                },
                if watch_from + limit >= most_steps {
                    format!(
                        ", still making progress (its tip moving more than {SETTLE_PROGRESS_M:.0e} m per {:.2} s or \
                         its joints' drift falling by more than {:.0} % since its last progress)",
                        progress_check as f64 * sim.dt_s,
                        (1.0 - SETTLE_PROGRESS_DECAY) * 100.0
                    )
                } else if last_progress > 0 {
                    format!(
                        " without progress (it made progress for its first {:.2} s)",
                        last_progress as f64 * sim.dt_s
                    )
                } else {
                    String::new()
                },
                self.substeps_now,
                self.pgs_iterations_now,
                joint_drift_at.0 + 1,
                joint_drift_at.1,
                if slowness > 1.0 {
                    format!(
                        "; the press's time constant {time_constant_s:.3} s needs about {:.1} s to come within the limits: \
                         raise simulation.watchdog_s",
                        time_constant_s * 12.0
                    )
                } else {
                    String::new()
                }
            ),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An exponential approach `v(t) = v0·e^(−t/τ)` has `v·τ` still to go,
    /// whatever the lookback; a drift that has not decayed has no bound; a
    /// drift under the floor or within the noise is rest.
    #[test]
    fn the_distance_still_to_travel_of_an_exponential_approach() {
        let tau_s = 6.5;
        let drift = |t: f64| 4e-5 * (-t / tau_s).exp();
        for lookback_s in [0.25, 1.0, 5.0] {
            let to_travel = still_to_travel(drift(20.0), drift(20.0 - lookback_s), lookback_s, 0.0);
            assert!(
                (to_travel - drift(20.0) * tau_s).abs() < 1e-12,
                "{lookback_s} s: {to_travel}"
            );
        }
        assert_eq!(still_to_travel(2e-6, 2e-6, 0.25, 0.0), f64::INFINITY);
        assert_eq!(still_to_travel(2e-6, 1e-6, 0.25, 0.0), f64::INFINITY);
        assert_eq!(still_to_travel(2e-6, 4e-6, 0.0, 0.0), f64::INFINITY);
        assert_eq!(still_to_travel(f64::NAN, 4e-6, 0.25, 0.0), f64::INFINITY);
        // A drift's own line is not noise; a chatter of ±1e-7 rad about it is.
        let line: Vec<Sample> = (0..50)
            .map(|k| (Vector3::zeros(), vec![1e-3 + 5e-9 * k as f64], Vector3::zeros()))
            .collect();
        assert!(drift_noise(&line, 0, 0.05) < 1e-12, "{}", drift_noise(&line, 0, 0.05));
        let chatter: Vec<Sample> = (0..50)
            .map(|k| {
                let x = 5e-9 * k as f64 + if k % 2 == 0 { 1e-7 } else { -1e-7 };
                (Vector3::zeros(), vec![x], Vector3::zeros())
            })
            .collect();
        let noise = drift_noise(&chatter, 0, 0.05);
        // The residuals about the line are ±1e-7 (less the alternation's own slope).
        assert!(
            noise > 0.9 * SETTLE_REST_NOISE_SIGMAS * (2.0 * 1e-14 / 50.0_f64).sqrt() / 0.05,
            "{noise}"
        );
        assert!(
            noise < 1.1 * SETTLE_REST_NOISE_SIGMAS * (2.0 * 1e-14 / 50.0_f64).sqrt() / 0.05,
            "{noise}"
        );
        assert_eq!(
            still_to_travel(SETTLE_REST_FLOOR / 2.0, SETTLE_REST_FLOOR, 0.25, 0.0),
            0.0
        );
        assert_eq!(still_to_travel(2e-6, 2e-6, 0.25, 3e-6), 0.0);
    }
}
