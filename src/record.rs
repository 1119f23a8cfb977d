//! Rerun recordings of episodes and sweeps: the only module that speaks
//! rerun (its layouts in `blueprint`). docs/recording.md describes the
//! layout; the entity layout (z-up world, SI units; timelines `sim_time`
//! (s), `step` and `contact`):
//!
//! | entity | archetypes | what |
//! |---|---|---|
//! | `world` | ViewCoordinates (static) | right-handed, z up |
//! | `world/<robot>/<link>` | Transform3D | `world_from_link` of each arm body, over time |
//! | `world/<robot>/<link>/shape_<k>` | Transform3D, Boxes3D / Cylinders3D / Capsules3D / Ellipsoids3D (static) | URDF visuals in the link frame |
//! | `world/stand/<part>` | Transform3D | rail, table, pivot, rod |
//! | `world/stand/<part>/shape_<k>` | Transform3D, Boxes3D / Mesh3D (static) | structure boxes, the cone cups and their holder blocks |
//! | `world/<robot>/needle_tip` | Points3D | the needle's tip ball over time, at its radius |
//! | `world/<robot>/path/contact_<i>` | LineStrips3D | the tip's path from approach to reading (hairline) |
//! | `world/contacts/contact_<i>` | Points3D | the seat point, labelled `<i>: <seating error> µm` (the label hidden in a scene of more than 8 contacts) |
//! | `world/contacts/latest` | Points3D | in a scene of more than 8 contacts: the latest contact's seat point and label, from its reading on |
//! | `world/contacts/contact_<i>/tip` | Points3D | the settled tip centre |
//! | `world/frames/<robot>/true`, `.../<method>` | Transform3D, TransformAxes3D, Points3D | true (labelled) and recovered base frames, in the reference robot's frame placed at its true pose |
//! | `plots/<robot>/joints/<joint>` | Scalars, SeriesLines (static) | joint coordinates, rad or m |
//! | `plots/<robot>/joints/readings/<joint>` | Scalars, SeriesPoints (static) | what the joint sensor reported at each contact (sensor model applied) |
//! | `plots/<robot>/force/contact_force_n` | Scalars, SeriesLines (static) | the wrist force sensor's force (the cups' normal and friction forces on the needle, summed as vectors), magnitude per frame, N |
//! | `plots/<robot>/force/setpoint_n` | Scalars, SeriesLines (static) | `simulation.press_force_n` at the start and the end (a line over the episode), N |
//! | `plots/<robot>/force/read_setpoint_n` | Scalars, SeriesLines (static) | with `press.read_force_n`: that force, as the setpoint, N |
//! | `plots/<robot>/seating/seating_error_um` | Scalars, SeriesPoints (static) | each contact's seating error (tip against the cup after the settle), µm |
//! | `plots/stand/{slide_m,rod_angle_rad,rod_length_m}` | Scalars, SeriesLines (static) | stand coordinates |
//! | `plots/stand/readings/{slide_m,rod_angle_rad,rod_length_m}` | Scalars, SeriesPoints (static) | what the stand sensors reported at each contact |
//! | `log` | TextLog | controller phases; per contact its seating error (µm) and wrist force (N, one decimal axial); per method its errors |
//! | `summary` | TextDocument | errors per method, the frames' legend, per contact seating (µm) and forces (N) (end) |

use std::path::Path;

/// The names this module uses from the Rerun SDK crates, under the paths of
/// the `rerun` facade crate (which basecal does not depend on: see Cargo.toml).
mod rerun {
    pub use re_sdk::*;
    pub use re_sdk_types::archetypes::*;
    pub use re_sdk_types::components;
    pub use re_sdk_types::components::{Color, TextLogLevel};
    pub use re_sdk_types::datatypes::Quaternion;
}

/// Whether this build can write Rerun recordings (it can: the `rerun` feature is on).
pub fn check_available(_path: &Path) -> Result<()> {
    Ok(())
}

mod blueprint;
mod episode;
mod layout;
mod palette;
mod sink;
mod sweep;

pub use sweep::write_sweep;

use rerun::RecordingStream;
use sink::{LayoutFirst, RrdFile};

use crate::error::{Error, Result};
use crate::pose::Pose;
use crate::robot::JointKind;
use crate::scene::Scene;
use crate::solve::Solution;
use crate::twin::Phase;

/// Simulated time between logged frames, s (smooth motion, small files).
pub const FRAME_INTERVAL_S: f64 = 0.02;

fn f32x3(v: &nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

fn transform(pose: &Pose) -> rerun::Transform3D {
    let q = pose.rotation.into_inner();
    rerun::Transform3D::from_translation_rotation(
        f32x3(&pose.translation.vector),
        rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32]),
    )
}

fn color(rgba: Option<[f64; 4]>) -> rerun::Color {
    let c = rgba.unwrap_or([0.7, 0.7, 0.72, 1.0]);
    rerun::Color::from_unmultiplied_rgba(
        (c[0] * 255.0) as u8,
        (c[1] * 255.0) as u8,
        (c[2] * 255.0) as u8,
        (c[3] * 255.0) as u8,
    )
}

fn rgb([r, g, b]: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(r, g, b)
}

fn rerun_error(path: &Path, error: impl std::fmt::Display) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        field: "recording".to_string(),
        message: error.to_string(),
    }
}

/// A method's base frame drawn at the end: its axes' length, m (the true
/// frame's longest, each method's shorter, so nested axes stay apart).
fn frame_axis_length_m(method: &str) -> f32 {
    match method {
        "true" => 0.3,
        "paper" => 0.25,
        "rigid" => 0.2,
        _ => 0.15,
    }
}

/// The smallest and largest value seen of one plot.
#[derive(Debug, Clone, Copy)]
struct Extent {
    low: f64,
    high: f64,
}

impl Extent {
    const EMPTY: Extent = Extent {
        low: f64::INFINITY,
        high: f64::NEG_INFINITY,
    };

    fn include(&mut self, value: f64) {
        if value.is_finite() {
            self.low = self.low.min(value);
            self.high = self.high.max(value);
        }
    }

    /// The plot range: the values with 5 % margins and `headroom` (a
    /// fraction of the span) above them for the legend; `None` if empty.
    fn range(&self, headroom: f64) -> Option<[f64; 2]> {
        if self.low > self.high {
            return None;
        }
        let span = (self.high - self.low).max(1e-3 * self.high.abs().max(1e-6));
        Some([self.low - 0.05 * span, self.high + (0.05 + headroom) * span])
    }
}

/// What the recorder saw of one robot, for its plots' ranges.
struct RobotExtents {
    joints_rad: Extent,
    joints_m: Extent,
    seating_um: Extent,
}

/// One contact's result, for the summary.
struct ContactRow {
    index: usize,
    robot: String,
    cup: &'static str,
    seating_um: f64,
    axial_n: f64,
    lateral_n: f64,
}

/// Logs an episode to a Rerun recording as it runs.
pub struct Recorder {
    rec: RecordingStream,
    /// The file being written (`None` for a recorder into memory).
    file: Option<RrdFile>,
    path: std::path::PathBuf,
    scene_robots: Vec<String>,
    joint_names: Vec<Vec<String>>,
    /// Per robot and joint, whether it is prismatic (m; else rad).
    joint_prismatic: Vec<Vec<bool>>,
    contact_robots: Vec<usize>,
    /// Per contact, its cup's name.
    contact_cups: Vec<&'static str>,
    /// The needle's tip ball radius, m (drawn at its true size).
    needle_tip_radius_m: f64,
    /// Simulated time of the next frame, s (the step varies near and away from the cups).
    next_frame_s: f64,
    /// Simulated time of the next point of the working robot's tip path, s.
    next_path_point_s: f64,
    /// Simulated time of the last logged frame, s (the plots' time axis ends there).
    last_frame_s: f64,
    last_phase: Option<(usize, Phase)>,
    paths: Vec<Vec<[f32; 3]>>,
    robot_extents: Vec<RobotExtents>,
    stand_m: Extent,
    stand_rad: Extent,
    contacts: Vec<ContactRow>,
    error: Option<String>,
}

/// How the stream gathers rows into chunks: by size only (2 MiB per
/// entity), not every 200 ms of wall time as by default, so a recording's
/// chunks do not depend on how fast the machine ran the episode, and a
/// recording has few chunks (each carries its schema).
fn batching() -> re_sdk::log::ChunkBatcherConfig {
    re_sdk::log::ChunkBatcherConfig {
        flush_tick: std::time::Duration::MAX,
        ..re_sdk::log::ChunkBatcherConfig::DEFAULT
    }
}

/// The most contacts whose labels all show in the 3-D views; a scene with
/// more labels only its latest contact (`world/contacts/latest`), so the
/// labels do not pile up at the robots.
const LABELLED_CONTACTS_MAX: usize = 8;

/// The application id of episode recordings.
const APPLICATION_ID: &str = "basecal";
/// The application id of sweep recordings.
const SWEEP_APPLICATION_ID: &str = "basecal-sweep";

/// The stand's coordinates as plotted: entity name and whether it is a length.
const STAND_COORDINATES: [(&str, bool); 3] = [("slide_m", true), ("rod_angle_rad", false), ("rod_length_m", true)];

impl Recorder {
    /// A recorder writing the `.rrd` file `path`, named after the scene and
    /// the episode's seed; an existing file is an error unless `overwrite`.
    /// The file appears at `path` only when [`Recorder::finish`] succeeds.
    pub fn to_file(scene: &Scene, seed: u64, path: &Path, overwrite: bool) -> Result<Recorder> {
        let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(format!("{} seed {seed}", scene.name))
            .send_properties(true)
            .batcher_config(batching());
        let (rec, file) = RrdFile::open(builder, path, overwrite)?;
        Recorder::new(scene, rec, Some(file), path)
    }

    /// A recorder into memory (tests); returns the storage holding the messages.
    pub fn in_memory(scene: &Scene) -> Result<(Recorder, rerun::sink::MemorySinkStorage)> {
        let path = Path::new("<memory>");
        let rec = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(format!("{} seed {}", scene.name, scene.seed))
            .send_properties(true)
            .batcher_config(batching())
            .buffered()
            .map_err(|e| rerun_error(path, e))?;
        let sink = rerun::sink::MemorySink::new(rec.clone());
        let storage = sink.buffer();
        rec.set_sink(Box::new(LayoutFirst::new(sink)));
        Ok((Recorder::new(scene, rec, None, path)?, storage))
    }

    fn new(scene: &Scene, rec: RecordingStream, file: Option<RrdFile>, path: &Path) -> Result<Recorder> {
        rec.set_log_time_enabled(false);
        let recorder = Recorder {
            rec,
            file,
            path: path.to_path_buf(),
            scene_robots: scene.robots.iter().map(|r| r.name.clone()).collect(),
            joint_names: scene
                .robots
                .iter()
                .map(|r| r.nominal.chain.joints.iter().map(|j| j.name.clone()).collect())
                .collect(),
            joint_prismatic: scene
                .robots
                .iter()
                .map(|r| {
                    r.nominal
                        .chain
                        .joints
                        .iter()
                        .map(|j| j.kind == JointKind::Prismatic)
                        .collect()
                })
                .collect(),
            contact_robots: scene.contacts.iter().map(|c| c.robot).collect(),
            contact_cups: scene.contacts.iter().map(|c| c.reading.cup_name()).collect(),
            needle_tip_radius_m: scene.needle.tip_radius_m,
            next_frame_s: 0.0,
            next_path_point_s: 0.0,
            last_frame_s: 0.0,
            last_phase: None,
            paths: vec![Vec::new(); scene.robots.len()],
            robot_extents: scene
                .robots
                .iter()
                .map(|_| RobotExtents {
                    joints_rad: Extent::EMPTY,
                    joints_m: Extent::EMPTY,
                    seating_um: Extent::EMPTY,
                })
                .collect(),
            stand_m: Extent::EMPTY,
            stand_rad: Extent::EMPTY,
            contacts: Vec::new(),
            error: None,
        };
        // The layout is sent by `finish`, with the plots' ranges; the sink puts it first.
        recorder.log_static(scene).map_err(|e| rerun_error(path, e))?;
        Ok(recorder)
    }

    fn keep(&mut self, result: rerun::RecordingStreamResult<()>) {
        if let Err(error) = result
            && self.error.is_none()
        {
            self.error = Some(error.to_string());
        }
    }

    /// Logs the true and recovered frames, the summary and the layout,
    /// then flushes and moves the file into place; a write failure (full
    /// disk) is an error here, naming the file.
    pub fn finish(self, scene: &Scene, solutions: &[(String, std::result::Result<Solution, Error>)]) -> Result<()> {
        let result = self
            .log_results(scene, solutions)
            .and_then(|()| self.log_setpoints(scene, self.last_frame_s))
            .and_then(|()| self.layout(scene).send(&self.rec, APPLICATION_ID));
        if let Some(error) = &self.error {
            return Err(rerun_error(&self.path, error));
        }
        result.map_err(|e| rerun_error(&self.path, e))?;
        match self.file {
            // Flushed, footer written, moved into place.
            Some(file) => file.finish(self.rec),
            None => self.rec.flush_blocking().map_err(|e| rerun_error(&self.path, e)),
        }
    }

    fn log_results(
        &self,
        scene: &Scene,
        solutions: &[(String, std::result::Result<Solution, Error>)],
    ) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        let reference = &scene.robots[scene.reference];
        let world_from_reference = reference.world_from_base;
        let mut summary = format!(
            "# {}\n\n| method | robot | DOF | e_tran mm | e_rot rad | geodesic rad |\n|---|---|---|---|---|---|\n",
            crate::names::markdown_escape(&scene.name)
        );
        for robot in &scene.robots {
            self.log_base_frame(
                format!("world/frames/{}/true", robot.name),
                &robot.world_from_base,
                "true",
                Some(format!("{} base", robot.name)),
            )?;
        }
        for (method, solution) in solutions {
            match solution {
                Ok(solution) => {
                    for t in &solution.transforms {
                        let pose = world_from_reference * t.reference_from_robot;
                        self.log_base_frame(format!("world/frames/{}/{method}", t.robot), &pose, method, None)?;
                        if let Some(e) = &t.error {
                            summary.push_str(&format!(
                                "| {method} | {} | {} | {:.4} | {:.3e} | {:.3e} |\n",
                                t.robot,
                                t.dof.count(),
                                e.tran_m * 1e3,
                                e.rot_rad,
                                e.rot_geodesic_rad
                            ));
                            rec.log(
                                "log",
                                &rerun::TextLog::new(format!(
                                    "{method}: {}_from_{} e_tran {:.4} mm, e_rot {:.3e} rad",
                                    t.reference,
                                    t.robot,
                                    e.tran_m * 1e3,
                                    e.rot_rad
                                ))
                                .with_level(rerun::TextLogLevel::INFO),
                            )?;
                        }
                    }
                }
                Err(message) => {
                    summary.push_str(&format!(
                        "| {method} | not solved: {} | | | | |\n",
                        crate::names::markdown_escape(&message.to_string())
                    ));
                    rec.log(
                        "log",
                        &rerun::TextLog::new(format!("{method}: not solved: {message}"))
                            .with_level(rerun::TextLogLevel::WARN),
                    )?;
                }
            }
        }
        summary.push_str(&self.summary_legend_and_contacts());
        rec.log_static("summary", &rerun::TextDocument::from_markdown(summary))
    }

    /// A base frame at `pose`: its axes (shorter for each method) and a dot
    /// in the method's colour; only the true frame is labelled.
    fn log_base_frame(
        &self,
        entity: String,
        pose: &Pose,
        method: &str,
        label: Option<String>,
    ) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.log(entity.as_str(), &transform(pose))?;
        rec.log(
            entity.as_str(),
            &rerun::TransformAxes3D::new(frame_axis_length_m(method)),
        )?;
        let color = if method == "true" {
            palette::TRUE_FRAME
        } else {
            palette::method(method)
        };
        let dot = rerun::Points3D::new([[0.0f32; 3]])
            .with_radii([rerun::components::Radius::new_ui_points(5.0)])
            .with_colors([rgb(color)]);
        match label {
            Some(label) => rec.log(entity.as_str(), &dot.with_labels([label])),
            None => rec.log(entity.as_str(), &dot),
        }
    }

    /// The summary's end: the frames' legend and the contacts' table.
    fn summary_legend_and_contacts(&self) -> String {
        let mut summary = String::from(
            "\nBase frames in the 3-D view (`world/frames/<robot>/<method>`): the true frame has the \
             longest axes (0.3 m) and a white dot labelled `<robot> base`; paper 0.25 m, orange dot; \
             rigid 0.2 m, cyan dot; ml 0.15 m, magenta dot. A method that did not solve has no frame.\n",
        );
        summary.push_str("\n| contact | robot | cup | seating µm | axial N | lateral N |\n|---|---|---|---|---|---|\n");
        for c in &self.contacts {
            summary.push_str(&format!(
                "| {} | {} | {} | {:.4} | {:.1} | {:.3} |\n",
                c.index,
                crate::names::markdown_escape(&c.robot),
                c.cup,
                c.seating_um,
                c.axial_n,
                c.lateral_n
            ));
        }
        summary
    }
}
