//! What an episode reports: each contact's outcome, the episode, the
//! stand moves' overlaps, and the readings file made of them.

use nalgebra::Vector3;

use crate::readings::build::scene_document;
use crate::readings::{Contact, Measurement, ReadingsFile};
use crate::scene::Scene;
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
