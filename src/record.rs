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

mod blueprint;

use rerun::RecordingStream;

use crate::error::{Error, Result};
use crate::files::AtomicFile;
use crate::pose::Pose;
use crate::robot::JointKind;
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

/// A sink that holds a stream's recording messages back until its layout
/// (a blueprint and its activation command) arrives, then passes the layout
/// on, the held messages after it, and every later message as it comes. So
/// the layout, sent once at the end with the plots' ranges, is the first
/// thing a viewer reads, and it opens the file on it while the rest loads
/// (the price: the episode's messages are held in memory until its end).
/// A stream that sends no layout passes its messages on when the sink is
/// dropped (not on a flush: swapping the sink in flushes it).
struct LayoutFirst<S: rerun::sink::LogSink> {
    inner: S,
    /// The recording's messages until the layout came (`None` after).
    held: Mutex<Option<Vec<rerun::log::LogMsg>>>,
}

impl<S: rerun::sink::LogSink> LayoutFirst<S> {
    fn new(inner: S) -> LayoutFirst<S> {
        LayoutFirst {
            inner,
            held: Mutex::new(Some(Vec::new())),
        }
    }
}

impl<S: rerun::sink::LogSink> Drop for LayoutFirst<S> {
    fn drop(&mut self) {
        let mut held = self.held.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        self.release(&mut held);
    }
}

impl<S: rerun::sink::LogSink> LayoutFirst<S> {
    /// Passes the held messages on (once).
    fn release(&self, held: &mut Option<Vec<rerun::log::LogMsg>>) {
        if let Some(messages) = held.take() {
            self.inner.send_all(messages);
        }
    }
}

impl<S: rerun::sink::LogSink> rerun::sink::LogSink for LayoutFirst<S> {
    fn send(&self, msg: rerun::log::LogMsg) {
        let mut held = self.held.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        match (&mut *held, &msg) {
            (Some(_), rerun::log::LogMsg::BlueprintActivationCommand(_)) => {
                self.inner.send(msg);
                self.release(&mut held);
            }
            (Some(messages), _) if msg.store_id().kind() == rerun::StoreKind::Recording => messages.push(msg),
            _ => self.inner.send(msg),
        }
    }

    fn flush_blocking(&self, timeout: std::time::Duration) -> std::result::Result<(), rerun::sink::SinkFlushError> {
        self.inner.flush_blocking(timeout)
    }

    fn defers_finalization_to_shutdown(&self) -> bool {
        self.inner.defers_finalization_to_shutdown()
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
        rec.set_sink(Box::new(LayoutFirst::new(RrdSink(Arc::clone(&state)))));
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

/// Colours the recording draws with, by role.
mod palette {
    use super::rerun::Color;

    /// Ten distinct series colours (joints, cases), in order.
    const SERIES: [[u8; 3]; 10] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [127, 127, 127],
        [188, 189, 34],
        [23, 190, 207],
    ];

    /// The `k`-th series colour (repeating after ten).
    pub fn series(k: usize) -> Color {
        let [r, g, b] = SERIES[k % SERIES.len()];
        Color::from_rgb(r, g, b)
    }

    /// A method's colour: its base frame's dot, its sweep series.
    pub fn method(name: &str) -> [u8; 3] {
        match name {
            "paper" => [255, 140, 0],
            "rigid" => [0, 190, 230],
            "ml" => [230, 60, 200],
            _ => [150, 150, 150],
        }
    }

    /// `rgb` made lighter (`shade` > 0) or darker (`shade` < 0), `shade` in [-1, 1].
    pub fn shaded([r, g, b]: [u8; 3], shade: f64) -> Color {
        let mix = |c: u8| {
            let c = f64::from(c);
            let mixed = if shade >= 0.0 {
                c + (255.0 - c) * shade
            } else {
                c * (1.0 + shade)
            };
            mixed.round().clamp(0.0, 255.0) as u8
        };
        Color::from_rgb(mix(r), mix(g), mix(b))
    }

    /// The true base frames' label dots.
    pub const TRUE_FRAME: [u8; 3] = [240, 240, 240];
    /// The seat point of a contact.
    pub const SEAT: [u8; 3] = [40, 200, 80];
    /// The settled needle tip of a contact.
    pub const TIP: [u8; 3] = [230, 60, 40];
    /// The force setpoint line.
    pub const SETPOINT: [u8; 3] = [200, 200, 200];
    /// The wrist force.
    pub const FORCE: [u8; 3] = [230, 80, 60];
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

    /// The series' names and colours (static), and the force setpoints at the start.
    fn log_static(&self, scene: &Scene) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
        let reading_points = |name: &str, color: rerun::Color| {
            rerun::SeriesPoints::new()
                .with_names([name])
                .with_colors([color])
                .with_markers([rerun::components::MarkerShape::Circle])
                .with_marker_sizes([4.0])
        };
        for (i, robot) in self.scene_robots.iter().enumerate() {
            // A reading carries its joint's name and colour: one legend entry per joint.
            for (j, joint) in self.joint_names[i].iter().enumerate() {
                let color = palette::series(j);
                rec.log_static(
                    format!("plots/{robot}/joints/{joint}"),
                    &rerun::SeriesLines::new()
                        .with_names([joint.as_str()])
                        .with_colors([color]),
                )?;
                rec.log_static(
                    format!("plots/{robot}/joints/readings/{joint}"),
                    &reading_points(joint, color),
                )?;
            }
            rec.log_static(
                format!("plots/{robot}/force/contact_force_n"),
                &rerun::SeriesLines::new()
                    .with_names([format!("{robot} wrist force N")])
                    .with_colors([rgb(palette::FORCE)]),
            )?;
            rec.log_static(
                format!("plots/{robot}/force/setpoint_n"),
                &rerun::SeriesLines::new()
                    .with_names(["press setpoint N"])
                    .with_colors([rgb(palette::SETPOINT)])
                    .with_widths([1.0]),
            )?;
            if scene.robots[i].press.read_force_n.is_some() {
                rec.log_static(
                    format!("plots/{robot}/force/read_setpoint_n"),
                    &rerun::SeriesLines::new()
                        .with_names(["read setpoint N"])
                        .with_colors([rgb(palette::SETPOINT)])
                        .with_widths([1.0]),
                )?;
            }
            rec.log_static(
                format!("plots/{robot}/seating/seating_error_um"),
                &reading_points("seating µm", palette::series(2)),
            )?;
        }
        for (k, (name, _)) in STAND_COORDINATES.iter().enumerate() {
            let color = palette::series(k);
            rec.log_static(
                format!("plots/stand/{name}"),
                &rerun::SeriesLines::new().with_names([*name]).with_colors([color]),
            )?;
            rec.log_static(format!("plots/stand/readings/{name}"), &reading_points(name, color))?;
        }
        rec.log_static(
            "summary",
            &rerun::TextDocument::from_markdown(format!(
                "# {}\n\nEpisode running…",
                crate::names::markdown_escape(&scene.name)
            )),
        )?;
        self.log_setpoints(scene, 0.0)
    }

    /// The force setpoints at `time_s` (logged at the start and the end: a line over the episode).
    fn log_setpoints(&self, scene: &Scene, time_s: f64) -> rerun::RecordingStreamResult<()> {
        let rec = &self.rec;
        rec.set_duration_secs("sim_time", time_s);
        for (robot, name) in scene.robots.iter().zip(&self.scene_robots) {
            rec.log(
                format!("plots/{name}/force/setpoint_n"),
                &rerun::Scalars::single(scene.simulation.press_force_n),
            )?;
            if let Some(read_force_n) = robot.press.read_force_n {
                rec.log(
                    format!("plots/{name}/force/read_setpoint_n"),
                    &rerun::Scalars::single(read_force_n),
                )?;
            }
        }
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
        self.last_frame_s = world.time_s;
        for (label, pose) in world.body_poses() {
            rec.log(format!("world/{label}"), &transform(&pose))?;
        }
        for (i, robot) in self.scene_robots.iter().enumerate() {
            let tip = world.tip_pose(i).translation.vector;
            // The needle's tip ball at its true radius.
            rec.log(
                format!("world/{robot}/needle_tip"),
                &rerun::Points3D::new([f32x3(&tip)])
                    .with_radii([self.needle_tip_radius_m as f32])
                    .with_colors([rgb([200, 200, 215])]),
            )?;
            let extents = &mut self.robot_extents[i];
            for ((joint, value), prismatic) in self.joint_names[i]
                .iter()
                .zip(world.arm_joints(i))
                .zip(&self.joint_prismatic[i])
            {
                if *prismatic {
                    extents.joints_m.include(value);
                } else {
                    extents.joints_rad.include(value);
                }
                rec.log(format!("plots/{robot}/joints/{joint}"), &rerun::Scalars::single(value))?;
            }
            rec.log(
                format!("plots/{robot}/force/contact_force_n"),
                &rerun::Scalars::single(world.needle_contact_force_world_n(i).norm()),
            )?;
        }
        let coordinates = world.stand_coordinates();
        for ((name, length), value) in STAND_COORDINATES.iter().zip(coordinates) {
            if *length {
                self.stand_m.include(value);
            } else {
                self.stand_rad.include(value);
            }
            rec.log(format!("plots/stand/{name}"), &rerun::Scalars::single(value))?;
        }
        Ok(())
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
        // Each frame: its axes (shorter for each method) and a dot in the
        // method's colour; only the true frame is labelled.
        let frame = |entity: String, pose: &Pose, method: &str, label: Option<String>| {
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
        };
        for robot in &scene.robots {
            frame(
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
                        frame(format!("world/frames/{}/{method}", t.robot), &pose, method, None)?;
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
        summary.push_str(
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
            // The contact timeline: one point per contact, to step from one to the next.
            self.rec.set_time_sequence("contact", contact as i64);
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
        let seating_um = outcome.seating_error_m() * 1e6;
        self.robot_extents[outcome.robot].seating_um.include(seating_um);
        let cup = self.contact_cups.get(outcome.index).copied().unwrap_or("?");
        self.contacts.push(ContactRow {
            index: outcome.index,
            robot: robot.clone(),
            cup,
            seating_um,
            axial_n: outcome.contact_force_n,
            lateral_n: outcome.lateral_force_n,
        });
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
        for ((name, _), value) in STAND_COORDINATES.iter().zip(outcome.stand_read) {
            readings.push((format!("plots/stand/readings/{name}"), value));
        }
        let mut first_error = None;
        for (entity, value) in &readings {
            if let Err(error) = rec.log(entity.as_str(), &rerun::Scalars::single(*value)) {
                first_error.get_or_insert(error);
            }
        }
        let result = first_error
            .map_or(Ok(()), Err)
            .and_then(|()| {
                // A hairline (one screen point wide at any zoom): the cup and the needle stay visible.
                rec.log(
                    format!("world/{robot}/path/contact_{i}"),
                    &rerun::LineStrips3D::new([path])
                        .with_radii([rerun::components::Radius::new_ui_points(0.75)])
                        .with_colors([palette::series(outcome.robot + 4)]),
                )
            })
            .and_then(|()| {
                // One entity per contact (select it to jump there), labelled with its result;
                // in a scene of many contacts the label shows only on the latest one.
                let label = format!("{i}: {seating_um:.4} µm");
                let seat = rerun::Points3D::new([f32x3(&outcome.seat_world_m)])
                    .with_labels([label])
                    .with_colors([rgb(palette::SEAT)])
                    .with_radii([rerun::components::Radius::new_ui_points(3.0)]);
                if self.contact_robots.len() <= LABELLED_CONTACTS_MAX {
                    return rec.log(format!("world/contacts/contact_{i}"), &seat);
                }
                rec.log(
                    format!("world/contacts/contact_{i}"),
                    &seat.clone().with_show_labels(false),
                )?;
                rec.log(
                    "world/contacts/latest",
                    &seat.with_show_labels(true),
                )
            })
            .and_then(|()| {
                rec.log(
                    format!("world/contacts/contact_{i}/tip"),
                    &rerun::Points3D::new([f32x3(&outcome.tip_world_m)])
                        .with_colors([rgb(palette::TIP)])
                        .with_radii([rerun::components::Radius::new_ui_points(1.5)]),
                )
            })
            .and_then(|()| {
                rec.log(
                    format!("plots/{robot}/seating/seating_error_um"),
                    &rerun::Scalars::single(seating_um),
                )
            })
            .and_then(|()| {
                rec.log(
                    "log",
                    &rerun::TextLog::new(format!(
                        "contact {i} ({robot}, {cup} cup): seating error {seating_um:.4} µm, wrist force {:.1} N axial, {:.3} N lateral, settled in {:.3} s",
                        outcome.contact_force_n, outcome.lateral_force_n, outcome.settle_time_s
                    ))
                    .with_level(rerun::TextLogLevel::INFO),
                )
            });
        self.keep(result);
    }
}

/// A camera that frames `points`: it looks at the middle of their box
/// from the side `side` (horizontal, unit), `elevation_deg` up, far enough
/// back that the box (at least `min_extent_m` across) fills most of the view.
fn eye_framing(
    points: &[nalgebra::Vector3<f64>],
    side: &nalgebra::Vector3<f64>,
    min_extent_m: f64,
    elevation_deg: f64,
) -> ([f32; 3], [f32; 3]) {
    let mut low = nalgebra::Vector3::repeat(f64::INFINITY);
    let mut high = nalgebra::Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        low = low.inf(p);
        high = high.sup(p);
    }
    if points.is_empty() {
        low = nalgebra::Vector3::zeros();
        high = nalgebra::Vector3::zeros();
    }
    let center = (low + high) / 2.0;
    let extent = (high - low).norm().max(min_extent_m);
    let elevation = elevation_deg.to_radians();
    let direction = side * elevation.cos() + nalgebra::Vector3::z() * elevation.sin();
    let eye = center + direction * (1.05 * extent);
    (f32x3(&eye), f32x3(&center))
}

impl Recorder {
    /// The layout the recording opens with (sent once, at the end with the
    /// plots' ranges; [`LayoutFirst`] writes it first): 3-D views in tabs (the whole stand, then
    /// each robot's workspace), per robot its joints (rad; m for a
    /// prismatic joint), the wrist force (clipped at twice the setpoint) and
    /// the seating errors (µm); the stand (m, rad); tabs with the log, the
    /// summary and the forces over their full range. Every plot spans the
    /// whole episode.
    fn layout(&self, scene: &Scene) -> blueprint::Layout {
        use blueprint::Corner2D;
        use blueprint::{View, horizontal, tabs, vertical};
        let end_ns = (self.last_frame_s * 1e9).round() as i64;
        // Before the first frame the episode's end is unknown: the viewer's default range.
        let over_episode = |view: View| {
            if end_ns > 0 {
                view.with_time_range([0, end_ns])
            } else {
                view
            }
        };
        // The legend in the top left, over headroom left above the data.
        let with_range = |view: View, extent: &Extent, headroom: f64| match extent.range(headroom) {
            Some(range) => view.with_value_range(range),
            None => view,
        };
        let rail = scene.world_from_stand.rotation * nalgebra::Vector3::x();
        let side = nalgebra::Vector3::z()
            .cross(&rail)
            .try_normalize(1e-9)
            .unwrap_or_else(nalgebra::Vector3::y);
        let mut all_points = Vec::new();
        for end in scene.rail_travel_m {
            all_points.push(
                scene
                    .world_from_stand
                    .transform_point(&nalgebra::Point3::new(end, 0.0, 0.0))
                    .coords,
            );
        }
        let mut workspaces = Vec::new();
        let mut close_ups = Vec::new();
        for (i, robot) in scene.robots.iter().enumerate() {
            let base = robot.world_from_base.translation.vector;
            let mut points = vec![base, base + nalgebra::Vector3::z() * 0.6];
            for planned in scene.contacts.iter().filter(|c| c.robot == i) {
                let (seat, _) = scene.seat_in_base(i, &planned.reading);
                points.push(
                    robot
                        .world_from_base
                        .transform_point(&nalgebra::Point3::from(seat))
                        .coords,
                );
            }
            all_points.extend(points.iter().copied());
            // From across the rail on the seats' side, so the arm is behind its seats.
            let seats_middle = points[2..].iter().sum::<nalgebra::Vector3<f64>>() / (points.len() - 2).max(1) as f64;
            let robot_side = if (seats_middle - base).dot(&side) >= 0.0 {
                side
            } else {
                -side
            };
            let (eye, target) = eye_framing(&points, &robot_side, 1.4, 45.0);
            workspaces.push(
                View::spatial_3d(format!("{} workspace", robot.name), "/world")
                    .with_eye(eye, target)
                    .into(),
            );
            // 6 cm from the needle's tip, 60° up (into the cup), following it: the cup, the ball and the seat at true size.
            if let Some(&seat) = points.get(2) {
                let (eye, target) = eye_framing(&[seat], &side, 0.06, 60.0);
                close_ups.push(
                    View::spatial_3d(format!("{} needle", robot.name), "/world")
                        .with_eye_tracking(eye, target, &format!("/world/{}/needle_tip", robot.name))
                        .into(),
                );
            }
        }
        let (eye, target) = eye_framing(&all_points, &side, 1.5, 30.0);
        let mut spatial = vec![
            View::spatial_3d("stand and robots", "/world")
                .with_eye(eye, target)
                .into(),
        ];
        spatial.extend(workspaces);
        spatial.extend(close_ups);

        let mut rows = Vec::new();
        for (i, name) in self.scene_robots.iter().enumerate() {
            let extents = &self.robot_extents[i];
            let joints = |prismatic: bool| -> Vec<String> {
                self.joint_names[i]
                    .iter()
                    .zip(&self.joint_prismatic[i])
                    .filter(|(_, p)| **p == prismatic)
                    .flat_map(|(joint, _)| {
                        [
                            format!("/plots/{name}/joints/{joint}"),
                            format!("/plots/{name}/joints/readings/{joint}"),
                        ]
                    })
                    .collect()
            };
            let mut row: Vec<blueprint::Part> = Vec::new();
            let mut shares = Vec::new();
            // Headroom above the data for the legend, by its number of entries.
            let legend_headroom = |entries: usize| 0.1 * entries as f64;
            // Revolute joints (rad), then prismatic ones (m), each on its own axis.
            for (prismatic, unit, extent, share) in [
                (false, "rad", &extents.joints_rad, 2.0),
                (true, "m", &extents.joints_m, 1.2),
            ] {
                let entities = joints(prismatic);
                if entities.is_empty() {
                    continue;
                }
                let headroom = legend_headroom(entities.len() / 2);
                let view = View::time_series(format!("{name} joints {unit}"), format!("/plots/{name}/joints"))
                    .with_entities(entities)
                    .with_legend(Some(Corner2D::LeftTop));
                row.push(over_episode(with_range(view, extent, headroom)).into());
                shares.push(share);
            }
            let setpoint = scene.robots[i]
                .press
                .read_force_n
                .unwrap_or(0.0)
                .max(scene.simulation.press_force_n);
            let force = View::time_series(format!("{name} force N"), format!("/plots/{name}/force"))
                .with_value_range([0.0, 2.0 * setpoint])
                .with_legend(Some(Corner2D::LeftTop));
            let seating =
                View::time_series(format!("{name} seating µm"), format!("/plots/{name}/seating")).with_legend(None);
            let seating = match extents.seating_um.range(0.0) {
                Some([_, high]) => seating.with_value_range([0.0, high.max(1e-6) * 1.25]),
                None => seating,
            };
            row.push(vertical(
                vec![over_episode(force).into(), over_episode(seating).into()],
                Vec::new(),
            ));
            shares.push(1.6);
            rows.push(horizontal(row, shares));
        }
        let stand = |length: bool| -> Vec<String> {
            STAND_COORDINATES
                .iter()
                .filter(|(_, l)| *l == length)
                .flat_map(|(name, _)| [format!("/plots/stand/{name}"), format!("/plots/stand/readings/{name}")])
                .collect()
        };
        rows.push(horizontal(
            vec![
                over_episode(with_range(
                    View::time_series("stand m", "/plots/stand")
                        .with_entities(stand(true))
                        .with_legend(Some(Corner2D::LeftTop)),
                    &self.stand_m,
                    0.6,
                ))
                .into(),
                over_episode(with_range(
                    View::time_series("stand rod_angle rad", "/plots/stand")
                        .with_entities(stand(false))
                        .with_legend(None),
                    &self.stand_rad,
                    0.0,
                ))
                .into(),
            ],
            vec![1.0, 1.0],
        ));
        let forces: Vec<String> = self
            .scene_robots
            .iter()
            .map(|name| format!("/plots/{name}/force/contact_force_n"))
            .collect();
        let texts = tabs(vec![
            View::text_log("log", "/log").into(),
            View::text_document("summary", "/summary").into(),
            over_episode(
                View::time_series("force, full range", "/plots")
                    .with_entities(forces)
                    .with_legend(Some(Corner2D::RightTop)),
            )
            .into(),
        ]);
        let mut row_shares = vec![1.0; self.scene_robots.len()];
        row_shares.push(0.6);
        blueprint::Layout {
            root: horizontal(
                vec![
                    vertical(vec![tabs(spatial), texts], vec![3.0, 1.2]),
                    vertical(rows, row_shares),
                ],
                vec![1.1, 1.0],
            ),
            timeline: "sim_time",
        }
    }
}

/// The marker of a sweep's `case`-th case (its series in every view).
fn case_marker(case: usize) -> rerun::components::MarkerShape {
    use rerun::components::MarkerShape;
    const MARKERS: [MarkerShape; 10] = [
        MarkerShape::Circle,
        MarkerShape::Diamond,
        MarkerShape::Square,
        MarkerShape::Up,
        MarkerShape::Down,
        MarkerShape::Cross,
        MarkerShape::Plus,
        MarkerShape::Left,
        MarkerShape::Right,
        MarkerShape::Asterisk,
    ];
    MARKERS[case % MARKERS.len()]
}

/// One plotted series of a sweep: where it lives, how it is named and
/// drawn, and its points `(trial, value)`.
struct SweepSeries {
    entity: rerun::EntityPath,
    name: String,
    color: rerun::Color,
    marker: rerun::components::MarkerShape,
    points: Vec<(i64, f64)>,
}

use crate::study::sweep::Column;

/// A view of a sweep recording: its title, the quantity (entity name) it
/// shows, and the results file's column its points come from.
struct SweepView {
    title: &'static str,
    quantity: &'static str,
    /// The column; per method, its method slot is each series' own.
    column: Column,
    /// From the column's unit to the view's.
    scale: f64,
    /// Per method (`true`) or per case.
    per_method: bool,
}

impl SweepView {
    /// A view per method of a method column (`ETran`, `ERot`), named by its quantity.
    fn per_method(title: &'static str, column: Column) -> SweepView {
        SweepView {
            title,
            quantity: column.quantity().unwrap_or_default(),
            column,
            scale: 1.0,
            per_method: true,
        }
    }

    /// A view per case of a column, named by it.
    fn per_case(title: &'static str, column: Column) -> SweepView {
        SweepView {
            title,
            quantity: column.fixed_name().unwrap_or_default(),
            column,
            scale: 1.0,
            per_method: false,
        }
    }

    /// The column of the method in `slot` (per method), or the view's column.
    fn column_of(&self, slot: Option<usize>) -> Column {
        match (self.column, slot) {
            (Column::ETran { model_frames, .. }, Some(method)) => Column::ETran { method, model_frames },
            (Column::ERot { model_frames, .. }, Some(method)) => Column::ERot { method, model_frames },
            (column, _) => column,
        }
    }
}

/// Writes a sweep to a Rerun recording: per case and method, `e_tran_mm`,
/// `e_rot_mrad` (with errors between the robots' model bases in the table,
/// also `e_tran_model_mm`, `e_rot_model_mrad`), and per case `ml`'s
/// predicted RMS errors and the mean seating error (µm), as points on the
/// `trial` timeline, one per trial, under `sweep/<case>/[<method>/]`, each
/// series named `<case> <method>` in its method's colour (lighter or darker
/// by case) with its case's marker; a series without points (a method that
/// never solved) is not logged. The summary as a text document; a layout
/// with one view per quantity, each ranging from 0 over its points and over
/// every trial. The recording is named `sweep <file stem>`. An existing file
/// is an error unless `overwrite`.
pub fn write_sweep(table: &crate::study::sweep::SweepTable, path: &Path, overwrite: bool) -> Result<()> {
    use rerun::{EntityPath, EntityPathPart};
    let entity = |case: &str, parts: &[&str]| {
        let mut all = vec![EntityPathPart::new("sweep"), EntityPathPart::new(case)];
        all.extend(parts.iter().map(|p| EntityPathPart::new(*p)));
        EntityPath::new(all)
    };
    let cases = table.case_indices();
    let labels: Vec<String> = (0..=cases.last().copied().unwrap_or(0))
        .map(|case| table.case_label(case))
        .collect();
    let case_count = cases.len().max(1);
    // The case's shade of its method's colour, from darker to lighter.
    let shade = |case: usize| {
        let rank = cases.iter().position(|c| *c == case).unwrap_or(0);
        if case_count == 1 {
            0.0
        } else {
            -0.4 + 0.8 * rank as f64 / (case_count - 1) as f64
        }
    };
    let errors = |model_frames: bool| {
        (
            Column::ETran {
                method: 0,
                model_frames,
            },
            Column::ERot {
                method: 0,
                model_frames,
            },
        )
    };
    let mut views = vec![
        SweepView::per_method("e_tran mm", errors(false).0),
        SweepView::per_method("e_rot mrad", errors(false).1),
    ];
    if table.has_model_frames() {
        views.push(SweepView::per_method(
            "e_tran between the model bases mm",
            errors(true).0,
        ));
        views.push(SweepView::per_method(
            "e_rot between the model bases mrad",
            errors(true).1,
        ));
    }
    let tabbed = [
        SweepView::per_case("ml pred e_tran mm", Column::MlPredTranMm),
        SweepView::per_case("ml pred e_rot mrad", Column::MlPredRotMrad),
        SweepView {
            quantity: "seating_mean_um",
            scale: 1e3,
            ..SweepView::per_case("seating µm", Column::SeatingMeanMm)
        },
    ];
    // Every series, with its points, in view order.
    let mut series: Vec<(&'static str, SweepSeries)> = Vec::new();
    for view in views.iter().chain(&tabbed) {
        for &case in &cases {
            let label = &labels[case];
            let points_of = |method: Option<usize>| -> Vec<(i64, f64)> {
                let column = view.column_of(method);
                table
                    .case_rows(case)
                    .filter_map(|row| column.value(row).map(|v| (row.trial as i64, v * view.scale)))
                    .filter(|(_, v)| v.is_finite())
                    .collect()
            };
            if view.per_method {
                for (m, method) in table.methods.iter().enumerate() {
                    series.push((
                        view.quantity,
                        SweepSeries {
                            entity: entity(label, &[method.name(), view.quantity]),
                            name: format!("{label} {}", method.name()),
                            color: palette::shaded(palette::method(method.name()), shade(case)),
                            marker: case_marker(case),
                            points: points_of(Some(m)),
                        },
                    ));
                }
            } else {
                series.push((
                    view.quantity,
                    SweepSeries {
                        entity: entity(label, &[view.quantity]),
                        name: label.clone(),
                        color: palette::series(case),
                        marker: case_marker(case),
                        points: points_of(None),
                    },
                ));
            }
        }
    }
    series.retain(|(_, s)| !s.points.is_empty());
    let trials: Vec<i64> = table.rows.iter().map(|r| r.trial as i64).collect();
    let trial_range = [
        trials.iter().copied().min().unwrap_or(0) - 1,
        trials.iter().copied().max().unwrap_or(0) + 1,
    ];
    let layout_view = |view: &SweepView| -> blueprint::View {
        let shown: Vec<&SweepSeries> = series
            .iter()
            .filter(|(q, _)| *q == view.quantity)
            .map(|(_, s)| s)
            .collect();
        let high = shown
            .iter()
            .flat_map(|s| s.points.iter().map(|(_, v)| *v))
            .fold(0.0f64, f64::max);
        // From zero, with headroom above the points for the legend.
        let high = if high > 0.0 { high * 1.6 } else { 1.0 };
        blueprint::View::time_series(view.title, "/sweep")
            .with_entities(shown.iter().map(|s| s.entity.to_string()))
            .with_value_range([0.0, high])
            .with_time_range(trial_range)
            .with_legend(Some(blueprint::Corner2D::RightTop))
    };
    let errors: Vec<blueprint::Part> = views.iter().map(|v| layout_view(v).into()).collect();
    let mut top = errors;
    top.push(blueprint::tabs(tabbed.iter().map(|v| layout_view(v).into()).collect()));
    let layout = blueprint::Layout {
        root: blueprint::vertical(
            vec![
                blueprint::horizontal(top, Vec::new()),
                blueprint::View::text_document("summary", "/summary").into(),
            ],
            vec![2.0, 1.0],
        ),
        timeline: "trial",
    };
    let name = path
        .file_stem()
        .map_or_else(|| "sweep".to_string(), |s| s.to_string_lossy().into_owned());
    let builder = rerun::RecordingStreamBuilder::new(SWEEP_APPLICATION_ID)
        .recording_name(format!("sweep {name}"))
        .send_properties(true)
        .batcher_config(batching());
    let (rec, file) = RrdFile::open(builder, path, overwrite)?;
    rec.set_log_time_enabled(false);
    let log = |e: rerun::RecordingStreamError| rerun_error(path, e);
    layout.send(&rec, SWEEP_APPLICATION_ID).map_err(log)?;
    for (_, s) in &series {
        rec.log_static(
            s.entity.clone(),
            &rerun::SeriesPoints::new()
                .with_names([s.name.as_str()])
                .with_colors([s.color])
                .with_markers([s.marker])
                .with_marker_sizes([3.0]),
        )
        .map_err(log)?;
    }
    for (_, s) in &series {
        for &(trial, value) in &s.points {
            rec.set_time_sequence("trial", trial);
            rec.log(s.entity.clone(), &rerun::Scalars::single(value)).map_err(log)?;
        }
    }
    rec.log_static(
        "summary",
        &rerun::TextDocument::from_markdown(format!("```text\n{}\n```", table.summary())),
    )
    .map_err(log)?;
    file.finish(rec)
}
