//! Rerun recordings of episodes: the only module that speaks rerun.
//!
//! Entity layout (z-up world, SI units; timelines `sim_time` (s) and `step`):
//!
//! | entity | archetypes | what |
//! |---|---|---|
//! | `world` | ViewCoordinates (static) | right-handed, z up |
//! | `world/<robot>/<link>` | Transform3D | `world_from_link` of each arm body, over time |
//! | `world/<robot>/<link>/shape_<k>` | Transform3D, Boxes3D / Cylinders3D / Capsules3D / Ellipsoids3D (static) | URDF visuals in the link frame |
//! | `world/stand/<part>` | Transform3D | rail, table, pivot, rod |
//! | `world/stand/<part>/shape_<k>` | Transform3D, Boxes3D / Mesh3D (static) | structure and the cone cups |
//! | `world/<robot>/needle_tip` | Points3D | needle tip centre over time |
//! | `world/<robot>/path/contact_<i>` | LineStrips3D | the tip's path from approach to reading |
//! | `world/contacts/contact_<i>` | Points3D | seat point (labelled) and the settled tip |
//! | `world/contacts/contact_<i>/seated` | Points3D | the same two points at 2 µm radius (a 10 µm seating error shows when zoomed) |
//! | `plots/<robot>/seating/seating_error_um` | Scalars, SeriesPoints | seating error of each contact (tip against the cup after the settle), µm |
//! | `world/frames/<robot>/true`, `.../<method>` | Transform3D, TransformAxes3D, Points3D (label) | true and recovered base frames, in the reference robot's frame placed at its true pose |
//! | `plots/<robot>/joints/<joint>` | Scalars | joint coordinates, rad or m |
//! | `plots/<robot>/force/contact_force_n` | Scalars | the wrist force sensor's force (the cups' normal and friction forces on the needle), magnitude per step, N |
//! | `plots/stand/{slide_m,rod_angle_rad,rod_length_m}` | Scalars | stand coordinates |
//! | `plots/<robot>/joints/readings/<joint>`, `plots/stand/readings/<name>` | Scalars, SeriesPoints | what the sensors reported at each contact (sensor models applied) |
//! | `log` | TextLog | controller phases, contacts, results |
//! | `summary` | TextDocument | errors per method (end) |

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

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

use rerun::RecordingStream;
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial3DView, Tabs, TextDocumentView, TextLogView, TimePanel, TimeSeriesView, Vertical,
};

use crate::error::{Error, Result};
use crate::files::AtomicFile;
use crate::pose::Pose;
use crate::robot::urdf::Shape;
use crate::scene::Scene;
use crate::solve::Solution;
use crate::twin::world::{TwinWorld, Visual};
use crate::twin::{ContactOutcome, Observer, Phase};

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

fn rerun_error(path: &Path, error: impl std::fmt::Display) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        field: "recording".to_string(),
        message: error.to_string(),
    }
}

/// A recording's `.rrd` file while it is written: the encoder over the
/// temporary file ([`AtomicFile`]) that the stream's sink writes through,
/// and the first write error.
struct RrdState {
    encoder: Option<re_log_encoding::Encoder<AtomicFile>>,
    error: Option<String>,
}

fn lock(state: &Mutex<RrdState>) -> std::sync::MutexGuard<'_, RrdState> {
    state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The stream's sink: encodes each message into the temporary file and
/// keeps the first error (the system's reason, e.g. a full disk).
struct RrdSink(Arc<Mutex<RrdState>>);

impl rerun::sink::LogSink for RrdSink {
    fn send(&self, msg: rerun::log::LogMsg) {
        let mut state = lock(&self.0);
        if state.error.is_some() {
            return;
        }
        if let Some(encoder) = state.encoder.as_mut()
            && let Err(error) = encoder.append(&msg)
        {
            state.error = Some(error.to_string());
        }
    }

    fn flush_blocking(&self, _timeout: std::time::Duration) -> std::result::Result<(), rerun::sink::SinkFlushError> {
        let mut state = lock(&self.0);
        if state.error.is_none()
            && let Some(encoder) = state.encoder.as_mut()
            && let Err(error) = encoder.flush_blocking()
        {
            state.error = Some(error.to_string());
        }
        match &state.error {
            Some(error) => Err(rerun::sink::SinkFlushError::failed(error.clone())),
            None => Ok(()),
        }
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

/// The `.rrd` file of a recording: written to a temporary file in the same
/// folder and moved into place by [`RrdFile::finish`] once complete, so an
/// interrupted or failed recording leaves no partial file at `path`.
struct RrdFile {
    state: Arc<Mutex<RrdState>>,
    path: PathBuf,
}

impl RrdFile {
    /// A stream from `builder` writing the temporary file of `path` (an
    /// existing file is an error unless `overwrite`).
    fn open(
        builder: rerun::RecordingStreamBuilder,
        path: &Path,
        overwrite: bool,
    ) -> Result<(RecordingStream, RrdFile)> {
        let file = AtomicFile::create(path, overwrite)?;
        let encoder = re_log_encoding::Encoder::new_eager(
            re_log_encoding::CrateVersion::LOCAL,
            re_log_encoding::EncodingOptions::PROTOBUF_COMPRESSED,
            file,
        )
        .map_err(|e| write_failed(path, e))?;
        let state = Arc::new(Mutex::new(RrdState {
            encoder: Some(encoder),
            error: None,
        }));
        let rec = builder.buffered().map_err(|e| rerun_error(path, e))?;
        rec.set_sink(Box::new(RrdSink(Arc::clone(&state))));
        Ok((
            rec,
            RrdFile {
                state,
                path: path.to_path_buf(),
            },
        ))
    }

    /// Flushes `rec`, ends the stream (footer) and moves the file into place;
    /// a write error anywhere is reported here, naming the file.
    fn finish(self, rec: RecordingStream) -> Result<()> {
        let flushed = rec.flush_blocking();
        drop(rec);
        let mut state = lock(&self.state);
        if let Some(error) = state.error.take() {
            return Err(write_failed(&self.path, error));
        }
        flushed.map_err(|e| write_failed(&self.path, e))?;
        let Some(mut encoder) = state.encoder.take() else {
            return Err(write_failed(&self.path, "the recording was already closed"));
        };
        encoder.finish().map_err(|e| write_failed(&self.path, e))?;
        let file = encoder.into_inner().map_err(|e| write_failed(&self.path, e))?;
        file.commit()
    }
}

/// A recording that could not be written: the reason, and that the file was not.
fn write_failed(path: &Path, error: impl std::fmt::Display) -> Error {
    rerun_error(
        path,
        format!(
            "writing the recording failed ({error}); {} was not written (an old file is left as it was)",
            path.display()
        ),
    )
}

/// Logs an episode to a Rerun recording as it runs.
pub struct Recorder {
    rec: RecordingStream,
    /// The file being written (`None` for a recorder into memory).
    file: Option<RrdFile>,
    path: std::path::PathBuf,
    scene_robots: Vec<String>,
    joint_names: Vec<Vec<String>>,
    contact_robots: Vec<usize>,
    /// Simulated time of the next frame, s (the step varies near and away from the cups).
    next_frame_s: f64,
    /// Simulated time of the next point of the working robot's tip path, s.
    next_path_point_s: f64,
    last_phase: Option<(usize, Phase)>,
    paths: Vec<Vec<[f32; 3]>>,
    error: Option<String>,
}

impl Recorder {
    /// A recorder writing the `.rrd` file `path`, named after the scene and
    /// the episode's seed; an existing file is an error unless `overwrite`.
    /// The file appears at `path` only when [`Recorder::finish`] succeeds.
    pub fn to_file(scene: &Scene, seed: u64, path: &Path, overwrite: bool) -> Result<Recorder> {
        let builder = rerun::RecordingStreamBuilder::new("basecal")
            .recording_name(format!("{} seed {seed}", scene.name))
            .send_properties(true)
            .with_blueprint(blueprint(scene));
        let (rec, file) = RrdFile::open(builder, path, overwrite)?;
        Recorder::new(scene, rec, Some(file), path)
    }

    /// A recorder into memory (tests); returns the storage holding the messages.
    pub fn in_memory(scene: &Scene) -> Result<(Recorder, rerun::sink::MemorySinkStorage)> {
        let path = Path::new("<memory>");
        let (rec, storage) = rerun::RecordingStreamBuilder::new("basecal")
            .recording_name(format!("{} seed {}", scene.name, scene.seed))
            .send_properties(true)
            .with_blueprint(blueprint(scene))
            .memory()
            .map_err(|e| rerun_error(path, e))?;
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
            contact_robots: scene.contacts.iter().map(|c| c.robot).collect(),
            next_frame_s: 0.0,
            next_path_point_s: 0.0,
            last_phase: None,
            paths: vec![Vec::new(); scene.robots.len()],
            error: None,
        };
        recorder.log_static(scene).map_err(|e| rerun_error(path, e))?;
        Ok(recorder)
    }

    fn log_static(&self, scene: &Scene) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        for (i, robot) in self.scene_robots.iter().enumerate() {
            for joint in &self.joint_names[i] {
                rec.log_static(
                    format!("plots/{robot}/joints/{joint}"),
                    &rerun::SeriesLines::new().with_names([joint.as_str()]),
                )?;
            }
            rec.log_static(
                format!("plots/{robot}/force/contact_force_n"),
                &rerun::SeriesLines::new().with_names(["contact force N"]),
            )?;
        }
        for name in ["slide_m", "rod_angle_rad", "rod_length_m"] {
            rec.log_static(
                format!("plots/stand/{name}"),
                &rerun::SeriesLines::new().with_names([name]),
            )?;
        }
        rec.log_static(
            "summary",
            &rerun::TextDocument::from_markdown(format!(
                "# {}\n\nEpisode running…",
                crate::names::markdown_escape(&scene.name)
            )),
        )?;
        Ok(())
    }

    /// Logs the shapes of every body (once, static) and their first poses.
    fn log_shapes(&self, world: &TwinWorld) -> rerun::RecordingStreamResult<()> {
        for body in &world.visuals {
            for (k, (body_from_shape, visual, rgba)) in body.shapes.iter().enumerate() {
                let entity = format!("world/{}/shape_{k}", body.label);
                self.rec.log_static(entity.as_str(), &transform(body_from_shape))?;
                let c = color(*rgba);
                match visual {
                    Visual::Primitive(Shape::Box { size_m }) => {
                        let half = [size_m[0] as f32 / 2.0, size_m[1] as f32 / 2.0, size_m[2] as f32 / 2.0];
                        self.rec.log_static(
                            entity.as_str(),
                            &rerun::Boxes3D::from_half_sizes([half]).with_colors([c]),
                        )?
                    }
                    Visual::Primitive(Shape::Cylinder { radius_m, length_m }) => self.rec.log_static(
                        entity.as_str(),
                        &rerun::Cylinders3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                            .with_colors([c]),
                    )?,
                    Visual::Primitive(Shape::Capsule { radius_m, length_m }) => self.rec.log_static(
                        entity.as_str(),
                        &rerun::Capsules3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                            .with_colors([c]),
                    )?,
                    Visual::Primitive(Shape::Sphere { radius_m }) => self.rec.log_static(
                        entity.as_str(),
                        &rerun::Ellipsoids3D::from_centers_and_radii([[0.0f32; 3]], [*radius_m as f32])
                            .with_colors([c]),
                    )?,
                    Visual::Primitive(Shape::Mesh { .. }) => {}
                    Visual::Mesh { vertices, triangles } => {
                        let positions: Vec<[f32; 3]> = vertices
                            .iter()
                            .map(|v| [v[0] as f32, v[1] as f32, v[2] as f32])
                            .collect();
                        self.rec.log_static(
                            entity.as_str(),
                            &rerun::Mesh3D::new(positions)
                                .with_triangle_indices(triangles.clone())
                                .with_albedo_factor(c.0),
                        )?
                    }
                }
            }
        }
        Ok(())
    }

    fn log_frame(&mut self, world: &TwinWorld) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.set_duration_secs("sim_time", world.time_s);
        rec.set_time_sequence("step", world.steps as i64);
        for (label, pose) in world.body_poses() {
            rec.log(format!("world/{label}"), &transform(&pose))?;
        }
        for (i, robot) in self.scene_robots.iter().enumerate() {
            let tip = world.tip_pose(i).translation.vector;
            rec.log(
                format!("world/{robot}/needle_tip"),
                &rerun::Points3D::new([f32x3(&tip)]).with_radii([0.004]),
            )?;
            for (joint, value) in self.joint_names[i].iter().zip(world.arm_joints(i)) {
                rec.log(format!("plots/{robot}/joints/{joint}"), &rerun::Scalars::single(value))?;
            }
            rec.log(
                format!("plots/{robot}/force/contact_force_n"),
                &rerun::Scalars::single(world.needle_contact_force_world_n(i).norm()),
            )?;
        }
        let [slide, angle, length] = world.stand_coordinates();
        rec.log("plots/stand/slide_m", &rerun::Scalars::single(slide))?;
        rec.log("plots/stand/rod_angle_rad", &rerun::Scalars::single(angle))?;
        rec.log("plots/stand/rod_length_m", &rerun::Scalars::single(length))?;
        Ok(())
    }

    fn keep(&mut self, result: rerun::RecordingStreamResult<()>) {
        if let Err(error) = result
            && self.error.is_none()
        {
            self.error = Some(error.to_string());
        }
    }

    /// Logs the true and recovered frames and the error summary, then
    /// flushes and moves the file into place; a write failure (full disk)
    /// is an error here, naming the file.
    pub fn finish(self, scene: &Scene, solutions: &[(String, std::result::Result<Solution, String>)]) -> Result<()> {
        let result = self.log_results(scene, solutions);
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
        solutions: &[(String, std::result::Result<Solution, String>)],
    ) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        let reference = &scene.robots[scene.reference];
        let world_from_reference = reference.world_from_base;
        let mut summary = format!(
            "# {}\n\n| method | robot | DOF | e_tran mm | e_rot rad | geodesic rad |\n|---|---|---|---|---|---|\n",
            crate::names::markdown_escape(&scene.name)
        );
        let frame = |entity: String, pose: &Pose, label: &str| -> rerun::RecordingStreamResult<()> {
            rec.log(entity.as_str(), &transform(pose))?;
            rec.log(entity.as_str(), &rerun::TransformAxes3D::new(0.3))?;
            rec.log(
                entity.as_str(),
                &rerun::Points3D::new([[0.0f32; 3]])
                    .with_labels([label])
                    .with_radii([0.01]),
            )
        };
        for robot in &scene.robots {
            frame(
                format!("world/frames/{}/true", robot.name),
                &robot.world_from_base,
                &format!("{} (true)", robot.name),
            )?;
        }
        for (method, solution) in solutions {
            match solution {
                Ok(solution) => {
                    for t in &solution.transforms {
                        let pose = world_from_reference * t.reference_from_robot;
                        frame(
                            format!("world/frames/{}/{method}", t.robot),
                            &pose,
                            &format!("{} ({method})", t.robot),
                        )?;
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
                        crate::names::markdown_escape(message)
                    ));
                    rec.log(
                        "log",
                        &rerun::TextLog::new(format!("{method}: not solved: {message}"))
                            .with_level(rerun::TextLogLevel::WARN),
                    )?;
                }
            }
        }
        rec.log_static("summary", &rerun::TextDocument::from_markdown(summary))
    }
}

impl Observer for Recorder {
    fn on_step(&mut self, world: &TwinWorld, contact: usize, phase: Phase) {
        if world.steps == 1 {
            let result = self.log_shapes(world);
            self.keep(result);
        }
        if self.last_phase != Some((contact, phase)) {
            self.last_phase = Some((contact, phase));
            self.rec.set_duration_secs("sim_time", world.time_s);
            self.rec.set_time_sequence("step", world.steps as i64);
            let result = self.rec.log(
                "log",
                &rerun::TextLog::new(format!("contact {contact}: {}", phase.name()))
                    .with_level(rerun::TextLogLevel::DEBUG),
            );
            self.keep(result);
        }
        // The path of the robot working on this contact, while it approaches and presses.
        if matches!(phase, Phase::Approach | Phase::Descend | Phase::Settle)
            && world.time_s >= self.next_path_point_s
            && let Some(&robot) = self.contact_robots.get(contact)
        {
            let tip = world.tip_pose(robot).translation.vector;
            self.paths[robot].push(f32x3(&tip));
            self.next_path_point_s = world.time_s + FRAME_INTERVAL_S / 2.0;
        }
        if world.time_s >= self.next_frame_s {
            let result = self.log_frame(world);
            self.keep(result);
            self.next_frame_s = world.time_s + FRAME_INTERVAL_S;
        }
    }

    fn on_contact(&mut self, world: &TwinWorld, outcome: &ContactOutcome) {
        let robot = self.scene_robots[outcome.robot].clone();
        let path = std::mem::take(&mut self.paths[outcome.robot]);
        let rec = &self.rec;
        rec.set_duration_secs("sim_time", world.time_s);
        rec.set_time_sequence("step", world.steps as i64);
        let i = outcome.index;
        // What the sensors reported at this contact (through their models).
        let mut readings: Vec<(String, f64)> = self.joint_names[outcome.robot]
            .iter()
            .zip(&outcome.joints_read)
            .map(|(joint, value)| (format!("plots/{robot}/joints/readings/{joint}"), *value))
            .collect();
        for (name, value) in ["slide_m", "rod_angle_rad", "rod_length_m"]
            .iter()
            .zip(outcome.stand_read)
        {
            readings.push((format!("plots/stand/readings/{name}"), value));
        }
        let mut first_error = None;
        for (entity, value) in &readings {
            let result = rec
                .log(
                    entity.as_str(),
                    &rerun::SeriesPoints::new().with_markers([rerun::components::MarkerShape::Circle]),
                )
                .and_then(|()| rec.log(entity.as_str(), &rerun::Scalars::single(*value)));
            if let Err(error) = result {
                first_error.get_or_insert(error);
            }
        }
        let result = first_error
            .map_or(Ok(()), Err)
            .and_then(|()| {
                rec.log(
                    format!("world/{robot}/path/contact_{i}"),
                    &rerun::LineStrips3D::new([path]).with_radii([0.0015]),
                )
            })
            .and_then(|()| {
                rec.log(
                    format!("world/contacts/contact_{i}"),
                    &rerun::Points3D::new([f32x3(&outcome.seat_world_m), f32x3(&outcome.tip_world_m)])
                        .with_labels([format!("seat {i}"), format!("tip {i}")])
                        .with_colors([rerun::Color::from_rgb(40, 200, 80), rerun::Color::from_rgb(230, 60, 40)])
                        .with_radii([0.003, 0.002]),
                )
            })
            .and_then(|()| {
                // The same two points at 2 µm: a 10 µm seating error shows when zoomed in.
                rec.log(
                    format!("world/contacts/contact_{i}/seated"),
                    &rerun::Points3D::new([f32x3(&outcome.seat_world_m), f32x3(&outcome.tip_world_m)])
                        .with_colors([rerun::Color::from_rgb(40, 200, 80), rerun::Color::from_rgb(230, 60, 40)])
                        .with_radii([2e-6, 2e-6]),
                )
            })
            .and_then(|()| {
                let entity = format!("plots/{robot}/seating/seating_error_um");
                rec.log(
                    entity.as_str(),
                    &rerun::SeriesPoints::new().with_markers([rerun::components::MarkerShape::Circle]),
                )
                .and_then(|()| {
                    rec.log(
                        entity.as_str(),
                        &rerun::Scalars::single(outcome.seating_error_m() * 1e6),
                    )
                })
            })
            .and_then(|()| {
                rec.log(
                    "log",
                    &rerun::TextLog::new(format!(
                        "contact {i} ({robot}): seating error {:.4} µm, wrist force {:.2} N axial, {:.3} N lateral, settled in {:.3} s",
                        outcome.seating_error_m() * 1e6,
                        outcome.contact_force_n,
                        outcome.lateral_force_n,
                        outcome.settle_time_s
                    ))
                    .with_level(rerun::TextLogLevel::INFO),
                )
            });
        self.keep(result);
    }
}

/// The layout a recording opens with: the 3-D view; per robot its joints
/// (rad, m) beside tabs with the contact force (N) and the seating errors
/// (µm), each on its own axis; the stand; the log and the summary.
fn blueprint(scene: &Scene) -> Blueprint {
    let mut plots: Vec<rerun::blueprint::ContainerLike> = scene
        .robots
        .iter()
        .map(|robot| {
            let name = robot.name.as_str();
            Horizontal::new([
                TimeSeriesView::new(format!("{name} joints (rad, m)"))
                    .with_origin(format!("/plots/{name}/joints"))
                    .into(),
                Tabs::new([
                    TimeSeriesView::new(format!("{name} contact force (N)"))
                        .with_origin(format!("/plots/{name}/force"))
                        .into(),
                    TimeSeriesView::new(format!("{name} seating error (µm)"))
                        .with_origin(format!("/plots/{name}/seating"))
                        .into(),
                ])
                .into(),
            ])
            .with_column_shares([2.0, 1.0])
            .into()
        })
        .collect();
    plots.push(TimeSeriesView::new("stand (m, rad)").with_origin("/plots/stand").into());
    Blueprint::new(Horizontal::new([
        Spatial3DView::new("3D").with_origin("/world").into(),
        Vertical::new([
            Vertical::new(plots).into(),
            Tabs::new([
                TextLogView::new("log").with_origin("/log").into(),
                TextDocumentView::new("summary").with_origin("/summary").into(),
            ])
            .into(),
        ])
        .with_row_shares([3.0, 1.0])
        .into(),
    ]))
    // Open on simulated time (a 5 s episode plays for 5 s, not one frame per step).
    .with_time_panel(TimePanel::new().with_timeline("sim_time"))
}

/// The layout a sweep recording opens with: one view per quantity across
/// cases and methods (translation, rotation, ml's prediction, seating), each
/// listing its series (`paths` gives a series' entity path from the case and
/// the path below it), the summary, and the time panel on `trial`; with
/// `model_frames`, the errors between the robots' model bases too.
fn sweep_blueprint(
    cases: &[String],
    methods: &[&str],
    model_frames: bool,
    paths: &dyn Fn(&str, &[&str]) -> String,
) -> Blueprint {
    // `below`: the path parts under each case, one list per series.
    let view = |name: &str, below: &[Vec<&str>]| -> rerun::blueprint::ContainerLike {
        let queries: Vec<String> = cases
            .iter()
            .flat_map(|case| below.iter().map(move |parts| format!("+ {}", paths(case, parts))))
            .collect();
        TimeSeriesView::new(name)
            .with_origin("/sweep")
            .with_contents(queries)
            .into()
    };
    let per_method = |quantity| methods.iter().map(|m| vec![*m, quantity]).collect::<Vec<_>>();
    let mut errors = vec![
        view("e_tran (mm)", &per_method("e_tran_mm")),
        view("e_rot (mrad)", &per_method("e_rot_mrad")),
    ];
    if model_frames {
        errors.push(view("e_tran between the model bases (mm)", &per_method(MODEL_TRAN)));
        errors.push(view("e_rot between the model bases (mrad)", &per_method(MODEL_ROT)));
    }
    Blueprint::new(Horizontal::new([
        Vertical::new(errors).into(),
        Vertical::new([
            Tabs::new([
                view("ml predicted e_tran (mm)", &[vec!["ml_pred_tran_mm"]]),
                view("ml predicted e_rot (mrad)", &[vec!["ml_pred_rot_mrad"]]),
                view("mean seating (mm)", &[vec!["seating_mean_mm"]]),
            ])
            .into(),
            TextDocumentView::new("summary").with_origin("/summary").into(),
        ])
        .into(),
    ]))
    .with_time_panel(TimePanel::new().with_timeline("trial"))
}

/// Entity names of the errors between the robots' model bases in a sweep recording.
const MODEL_TRAN: &str = "e_tran_model_mm";
const MODEL_ROT: &str = "e_rot_model_mrad";

/// Writes a sweep to a Rerun recording: per case and method, `e_tran_mm`,
/// `e_rot_mrad` (with errors between the robots' model bases in the table,
/// also `e_tran_model_mm`, `e_rot_model_mrad`; and `ml`'s predicted RMS
/// errors, the mean seating error)
/// as points on the `trial` timeline, one per trial, under
/// `sweep/<case>/<method>/`, each series named in full; the summary as a
/// text document; a blueprint with one view per quantity. The recording is
/// named `sweep <file stem>`. An existing file is an error unless `overwrite`.
pub fn write_sweep(table: &crate::study::sweep::SweepTable, path: &Path, overwrite: bool) -> Result<()> {
    use rerun::{EntityPath, EntityPathPart};
    let series = |case: &str, parts: &[&str]| {
        let mut all = vec![EntityPathPart::new("sweep"), EntityPathPart::new(case)];
        all.extend(parts.iter().map(|p| EntityPathPart::new(*p)));
        EntityPath::new(all)
    };
    let labels: Vec<String> = (0..=table.case_indices().last().copied().unwrap_or(0))
        .map(|case| table.case_label(case))
        .collect();
    let methods: Vec<&str> = table.methods.iter().map(|m| m.name()).collect();
    let model_frames = table.has_model_frames();
    let mut quantities = vec![("e_tran_mm", "e_tran mm"), ("e_rot_mrad", "e_rot mrad")];
    if model_frames {
        quantities.push((MODEL_TRAN, "e_tran between the model bases mm"));
        quantities.push((MODEL_ROT, "e_rot between the model bases mrad"));
    }
    let name = path
        .file_stem()
        .map_or_else(|| "sweep".to_string(), |s| s.to_string_lossy().into_owned());
    let rec = rerun::RecordingStreamBuilder::new("basecal-sweep")
        .recording_name(format!("sweep {name}"))
        .send_properties(true)
        .with_blueprint(sweep_blueprint(&labels, &methods, model_frames, &|case, parts| {
            series(case, parts).to_string()
        }));
    let (rec, file) = RrdFile::open(rec, path, overwrite)?;
    rec.set_log_time_enabled(false);
    let points = rerun::SeriesPoints::new().with_markers([rerun::components::MarkerShape::Circle]);
    let log = |e: rerun::RecordingStreamError| rerun_error(path, e);
    for (case, label) in labels.iter().enumerate() {
        if table.case_rows(case).next().is_none() {
            continue;
        }
        // Each series named in full ("<case> <method> e_tran mm"): the
        // viewer would otherwise cut the entity path to its last parts.
        for method in &table.methods {
            for &(quantity, shown) in &quantities {
                let named = points
                    .clone()
                    .with_names([format!("{label} {} {shown}", method.name())]);
                rec.log_static(series(label, &[method.name(), quantity]), &named)
                    .map_err(log)?;
            }
        }
        for (quantity, shown) in [
            ("ml_pred_tran_mm", "ml predicted e_tran mm"),
            ("ml_pred_rot_mrad", "ml predicted e_rot mrad"),
            ("seating_mean_mm", "mean seating mm"),
        ] {
            let named = points.clone().with_names([format!("{label} {shown}")]);
            rec.log_static(series(label, &[quantity]), &named).map_err(log)?;
        }
    }
    for row in &table.rows {
        let label = &labels[row.case];
        rec.set_time_sequence("trial", row.trial as i64);
        let kinds = [
            (&row.methods, ["e_tran_mm", "e_rot_mrad"]),
            (&row.model_frames, [MODEL_TRAN, MODEL_ROT]),
        ];
        for (errors_of, [tran, rot]) in kinds {
            for (method, errors) in table.methods.iter().zip(errors_of) {
                if let Some(e) = errors {
                    rec.log(
                        series(label, &[method.name(), tran]),
                        &rerun::Scalars::single(e.e_tran_mm),
                    )
                    .map_err(log)?;
                    rec.log(
                        series(label, &[method.name(), rot]),
                        &rerun::Scalars::single(e.e_rot_mrad),
                    )
                    .map_err(log)?;
                }
            }
        }
        for (quantity, value) in [
            ("ml_pred_tran_mm", row.ml_pred_tran_mm),
            ("ml_pred_rot_mrad", row.ml_pred_rot_mrad),
            ("seating_mean_mm", row.seating_mean_mm),
        ] {
            if let Some(value) = value {
                rec.log(series(label, &[quantity]), &rerun::Scalars::single(value))
                    .map_err(log)?;
            }
        }
    }
    rec.log_static(
        "summary",
        &rerun::TextDocument::from_markdown(format!("```text\n{}\n```", table.summary())),
    )
    .map_err(log)?;
    file.finish(rec)
}
