//! What an episode reports: each contact's outcome, the episode, the
//! stand moves' overlaps, and the readings file made of them.

use nalgebra::Vector3;

use crate::readings::build::scene_document;
use crate::readings::{Contact, Measurement, ReadingsFile};
use crate::scene::{PressMode, Scene};
use crate::sensors::solver_sigma;

/// What happened at one contact.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactOutcome {
    /// Index in the plan.
    pub index: usize,
    /// Robot index in the scene.
    pub robot: usize,
    /// The needle tip centre after settling (world, m): its mean over the
    /// settle's last window.
    pub tip_world_m: Vector3<f64>,
    /// Force mode: the needle tip centre when the cup first pushed back
    /// (world, m); `None` for the position press.
    pub landing_world_m: Option<Vector3<f64>>,
    /// The cup's seat point (world, m), from the stand's physical state.
    pub seat_world_m: Vector3<f64>,
    /// The point the robot was taught (world, m).
    pub taught_world_m: Vector3<f64>,
    /// The wrist force sensor's reading along the cup axis: the cup's push
    /// on the needle (normal and friction forces, as vectors), N, mean over
    /// the last settle window (the contact chatters from step to step).
    pub contact_force_n: f64,
    /// The same sensor's force across the cup axis, N.
    pub lateral_force_n: f64,
    /// Time from the start of the descent to the reading, s.
    pub settle_time_s: f64,
    /// True joint coordinates at the reading.
    pub joints_true: Vec<f64>,
    /// Joint readings (through the sensor model).
    pub joints_read: Vec<f64>,
    /// True stand coordinates (slide, angle, length) at the reading.
    pub stand_true: [f64; 3],
    /// Largest contact force on the needle while it lifts off, N.
    pub retract_peak_force_n: f64,
    /// Stand readings (through the sensor models).
    pub stand_read: [f64; 3],
    /// Solver substeps of the contact steps at the reading (the settle's
    /// force-balance check may raise `simulation.solver_iterations`).
    pub solver_substeps: usize,
    /// The solver's Gauss-Seidel iterations per substep at the reading (1,
    /// or more where the settle found the needle chattering).
    pub solver_pgs_iterations: usize,
    /// The contact time step the reading was settled at, s (`dt_s`, or
    /// finer where the convergence check halved it).
    pub contact_dt_s: f64,
    /// The convergence check's change of the reading from the same press
    /// at twice the time steps: the largest joint (rad or m) and the tip
    /// (m); `None` when not checked.
    pub convergence_change: Option<(f64, f64)>,
}

impl ContactOutcome {
    /// Seating error: tip centre minus seat point, m.
    pub fn seating_error_m(&self) -> f64 {
        (self.tip_world_m - self.seat_world_m).norm()
    }
}

/// The largest difference between two readings' joints, element by
/// element (rad or m; 0 for no joints).
pub fn largest_joint_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// The result of an episode.
#[derive(Debug, Clone)]
pub struct Episode {
    /// The readings, as a readings file (URDF paths absolute).
    pub readings: ReadingsFile,
    /// Per contact.
    pub contacts: Vec<ContactOutcome>,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Physics steps.
    pub steps: u64,
}

/// A settled ball further than this from its seat point is held off it,
/// m: a ball the cup is free to centre rests within the contact's
/// compliance of it (within 0.025 µm in the four shipped scenes at
/// 03f844d; at 49ca97a within 0.12 µm, and 0.05 µm in `ur5e-scara-6m` at
/// press 50 N, friction 0 or 0.6, a 45° cone, 2.5 mm of teaching error or
/// a 25 × 2 mm aluminium rod), while a 20 000 N/m lateral spring holds its
/// balls 15-135 µm off.
pub const HELD_OFF_SEAT_M: f64 = 1e-6;

impl Episode {
    /// What the episode's readings cannot say by themselves, in words, one
    /// note per robot: the contacts whose ball rests more than
    /// [`HELD_OFF_SEAT_M`] from its seat point. Friction in the cup holds
    /// such a ball against what pulls it sideways (the force-mode press's
    /// lateral spring, or the position press's servos) where its sliding
    /// stopped, so its rest depends on its path in: at a 20 000 N/m lateral
    /// spring a ball that landed inside its friction band rested 6 µm
    /// elsewhere at other time steps (7d5345a, docs/validation.md). Empty if every
    /// ball is seated.
    pub fn seating_notes(&self, scene: &Scene) -> Vec<String> {
        let span = |values: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            let (lo, hi) = (format!("{lo:.1}"), format!("{hi:.1}"));
            if lo == hi { lo } else { format!("{lo}-{hi}") }
        };
        let mut notes = Vec::new();
        for (robot, robot_scene) in scene.robots.iter().enumerate() {
            let held: Vec<&ContactOutcome> = self
                .contacts
                .iter()
                .filter(|c| c.robot == robot && c.seating_error_m() > HELD_OFF_SEAT_M)
                .collect();
            if held.is_empty() {
                continue;
            }
            let indices: Vec<usize> = held.iter().map(|c| c.index).collect();
            let (subject, whose, seats) = if held.len() == 1 {
                ("contact", "its ball rests", "its seat point")
            } else {
                ("contacts", "their balls rest", "their seat points")
            };
            let name = &robot_scene.name;
            let remedy = match (robot_scene.press.mode, robot_scene.press.read_force_n) {
                (PressMode::Force, None) => format!(
                    "a softer lateral spring (robots.{name}.press.lateral_stiffness_n_per_m), the reading \
                     procedure (robots.{name}.press.read_force_n: the spring let go at the seated tip) or less \
                     stand.cup.friction lets the cup centre it"
                ),
                (PressMode::Force, Some(_)) => format!(
                    "a softer lateral spring (robots.{name}.press.lateral_stiffness_n_per_m), a higher \
                     robots.{name}.press.read_force_n or less stand.cup.friction lets the cup centre it"
                ),
                (PressMode::Position, _) => format!(
                    "the position press holds the needle near its taught point; robots.{name}.press.mode = \
                     \"force\" lets the cup centre it"
                ),
            };
            let read_force_n = robot_scene.press.read_force_n.unwrap_or(scene.simulation.press_force_n);
            let limit = scene
                .centring_pull_limit_n(read_force_n)
                .map_or(String::new(), |limit_n| {
                    format!(" (at {read_force_n:.1} N along the axis, from a pull of {limit_n:.1} N)")
                });
            notes.push(format!(
                "{name}, {subject} {}: {whose} {} µm from {seats}, the wrist sensor reading {} N across the cup \
                 axis against {} N along it: friction in the cup holds each ball against that pull where its \
                 sliding stopped{limit}, so the rest depends on the path in (another approach or time step can \
                 rest it µm elsewhere); {remedy}",
                index_runs(&indices),
                span(&mut held.iter().map(|c| c.seating_error_m() * 1e6)),
                span(&mut held.iter().map(|c| c.lateral_force_n)),
                span(&mut held.iter().map(|c| c.contact_force_n)),
            ));
        }
        notes
    }
}

/// Ascending indices as runs: `[0, 1, 2, 5, 7, 8]` is "0-2, 5, 7-8".
fn index_runs(indices: &[usize]) -> String {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &index in indices {
        match runs.last_mut() {
            Some((_, last)) if *last + 1 == index => *last = index,
            _ => runs.push((index, index)),
        }
    }
    let text: Vec<String> = runs
        .iter()
        .map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") })
        .collect();
    text.join(", ")
}

/// An arm link overlapping the stand while the stand moved for a contact.
#[derive(Debug, Clone, PartialEq)]
pub struct StandMoveOverlap {
    /// The contact whose stand move it was.
    pub contact: usize,
    /// What overlapped, where and when.
    pub message: String,
}

impl ContactOutcome {
    /// The contact as its readings record it: the planned cup at the stand's
    /// read values, and the joint readings.
    pub fn contact(&self, scene: &Scene) -> Contact {
        Contact {
            robot: scene.robots[self.robot].name.clone(),
            reading: scene.contacts[self.index].reading.at_coordinates(self.stand_read),
            measurement: Measurement::Joints(self.joints_read.clone()),
        }
    }

    /// What the twin knows of the contact beyond its readings (a contact's
    /// `meta`): true tip, seat and taught points (world, m), seating error,
    /// forces, settle time, true joints and stand coordinates.
    pub fn meta(&self) -> serde_json::Value {
        let v = |x: &Vector3<f64>| [x.x, x.y, x.z];
        let mut meta = serde_json::json!({
            "true_tip_world_m": v(&self.tip_world_m),
            "seat_point_world_m": v(&self.seat_world_m),
            "taught_point_world_m": v(&self.taught_world_m),
            "seating_error_m": self.seating_error_m(),
            "contact_force_n": self.contact_force_n,
            "lateral_force_n": self.lateral_force_n,
            "settle_time_s": self.settle_time_s,
            "retract_peak_force_n": self.retract_peak_force_n,
            "solver_substeps": self.solver_substeps,
            "convergence_change_joint": self.convergence_change.map(|c| c.0),
            "convergence_change_tip_m": self.convergence_change.map(|c| c.1),
            "true_joints": self.joints_true,
            "true_stand": self.stand_true,
        });
        if self.convergence_change.is_some() {
            meta["contact_dt_s"] = serde_json::json!(self.contact_dt_s);
        }
        if self.solver_pgs_iterations > 1 {
            meta["solver_pgs_iterations"] = serde_json::json!(self.solver_pgs_iterations);
        }
        meta
    }
}

/// An episode's readings file: the scene's document ([`scene_document`],
/// weighted by the scene's sensor models) with one entry per contact.
pub(super) fn readings_file(scene: &Scene, outcomes: &[ContactOutcome], seed: u64) -> ReadingsFile {
    scene_document(scene, &solver_sigma(scene))
        .contacts(outcomes.iter().map(|o| (o.contact(scene), Some(o.meta()))))
        .meta(serde_json::json!({ "scene": scene.name, "seed": seed, "source": "basecal twin (rapier physics)" }))
        .build()
}

#[cfg(test)]
mod tests {
    use super::index_runs;

    #[test]
    fn indices_are_written_as_runs() {
        assert_eq!(index_runs(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
        assert_eq!(index_runs(&[3]), "3");
        assert_eq!(index_runs(&[]), "");
    }
}
