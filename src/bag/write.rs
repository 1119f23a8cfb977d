//! The twin's episode as a ROS 2 MCAP bag (`basecal run --bag`): an
//! [`Observer`] that writes every robot's joints and the stand's coordinates
//! as `sensor_msgs/msg/JointState` every [`BagWriter::period_s`] of simulated
//! time (at most once per physics step), each value through the scene's
//! sensor model (the joints' and the stand sensors', each from its own seeded
//! stream, so a window's mean averages the noise a single reading has), and
//! the contact marker (`std_msgs/msg/UInt32`) when a descent begins. Message
//! times are simulated time since the episode's start.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{MARKER_TOPIC, STAND_JOINTS, STAND_TOPIC, cdr, robot_topic};
use crate::error::{Error, Result};
use crate::files::AtomicFile;
use crate::scene::Scene;
use crate::twin::world::TwinWorld;
use crate::twin::{ContactOutcome, Observer, Phase};

/// The joint-state period the twin writes, s (500 Hz, a UR controller's rate).
pub const DEFAULT_PERIOD_S: f64 = 0.002;

type McapOut = mcap::Writer<BufWriter<AtomicFile>>;

/// Writes an episode as an MCAP bag; [`BagWriter::finish`] commits it.
pub struct BagWriter<'a> {
    scene: &'a Scene,
    /// The joint-state period, s.
    pub period_s: f64,
    next_sample_s: f64,
    writer: Option<McapOut>,
    robot_channels: Vec<u16>,
    stand_channel: u16,
    marker_channel: u16,
    sequence: u32,
    joint_rngs: Vec<ChaCha8Rng>,
    stand_rng: ChaCha8Rng,
    last: Option<(usize, Phase)>,
    error: Option<String>,
    path: std::path::PathBuf,
}

fn mcap_error(path: &Path, error: impl std::fmt::Display) -> Error {
    Error::invalid(path, "", format!("writing the bag: {error}"))
}

impl<'a> BagWriter<'a> {
    /// A bag at `path` (refused if it exists, unless `overwrite`), its noise seeded by `seed`.
    pub fn create(scene: &'a Scene, seed: u64, path: &Path, overwrite: bool) -> Result<BagWriter<'a>> {
        let file = AtomicFile::create(path, overwrite)?;
        let options = mcap::WriteOptions::new()
            .compression(None)
            .profile("ros2")
            .library("basecal");
        let mut writer = options.create(BufWriter::new(file)).map_err(|e| mcap_error(path, e))?;
        let qos = BTreeMap::from([("offered_qos_profiles".to_string(), String::new())]);
        let joint_schema = writer
            .add_schema(cdr::JOINT_STATE_TYPE, "ros2msg", cdr::JOINT_STATE_DEFINITION.as_bytes())
            .map_err(|e| mcap_error(path, e))?;
        let marker_schema = writer
            .add_schema(cdr::UINT32_TYPE, "ros2msg", cdr::UINT32_DEFINITION.as_bytes())
            .map_err(|e| mcap_error(path, e))?;
        let mut robot_channels = Vec::new();
        for robot in &scene.robots {
            robot_channels.push(
                writer
                    .add_channel(joint_schema, &robot_topic(&robot.name), "cdr", &qos)
                    .map_err(|e| mcap_error(path, e))?,
            );
        }
        let stand_channel = writer
            .add_channel(joint_schema, STAND_TOPIC, "cdr", &qos)
            .map_err(|e| mcap_error(path, e))?;
        let marker_channel = writer
            .add_channel(marker_schema, MARKER_TOPIC, "cdr", &qos)
            .map_err(|e| mcap_error(path, e))?;
        let joint_rngs = (0..scene.robots.len())
            .map(|r| ChaCha8Rng::seed_from_u64(seed ^ (0xBA6_0000 + r as u64)))
            .collect();
        Ok(BagWriter {
            scene,
            period_s: DEFAULT_PERIOD_S,
            next_sample_s: 0.0,
            writer: Some(writer),
            robot_channels,
            stand_channel,
            marker_channel,
            sequence: 0,
            joint_rngs,
            stand_rng: ChaCha8Rng::seed_from_u64(seed ^ 0xBA6_57A4D),
            last: None,
            error: None,
            path: path.to_path_buf(),
        })
    }

    fn write(&mut self, channel: u16, time_s: f64, data: &[u8]) {
        if self.error.is_some() {
            return;
        }
        let Some(writer) = self.writer.as_mut() else {
            return;
        };
        let time_ns = (time_s.max(0.0) * 1e9).round() as u64;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        if let Err(error) = writer.write_to_known_channel(&header, data) {
            self.error = Some(error.to_string());
        }
    }

    fn sample(&mut self, world: &TwinWorld) {
        let scene = self.scene;
        let time_s = world.time_s;
        let stamp_ns = (time_s * 1e9).round() as i64;
        for (r, robot) in scene.robots.iter().enumerate() {
            let joints = &robot.nominal.chain.joints;
            let read: Vec<f64> = world
                .arm_joints(r)
                .iter()
                .zip(joints)
                .map(|(q, joint)| crate::sensors::read_joint(&scene.sensors.joint, joint, *q, &mut self.joint_rngs[r]))
                .collect();
            let names: Vec<&str> = joints.iter().map(|j| j.name.as_str()).collect();
            let data = cdr::encode_joint_state(stamp_ns, "", &names, &read);
            self.write(self.robot_channels[r], time_s, &data);
        }
        let sensed = scene.sensed_stand(world.stand_coordinates());
        let rng = &mut self.stand_rng;
        let read = [
            crate::sensors::read(&scene.sensors.laser, sensed[0], rng),
            crate::sensors::read(&scene.sensors.angle, sensed[1], rng),
            crate::sensors::read(&scene.sensors.displacement, sensed[2], rng),
        ];
        let data = cdr::encode_joint_state(stamp_ns, "stand", &STAND_JOINTS, &read);
        self.write(self.stand_channel, time_s, &data);
    }

    /// Finishes the bag and moves it into place.
    pub fn finish(mut self) -> Result<()> {
        if let Some(error) = self.error.take() {
            return Err(mcap_error(&self.path, error));
        }
        let Some(mut writer) = self.writer.take() else {
            return Ok(());
        };
        writer.finish().map_err(|e| mcap_error(&self.path, e))?;
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| mcap_error(&self.path, e.error()))?;
        file.commit()
    }
}

impl Observer for BagWriter<'_> {
    fn on_step(&mut self, world: &TwinWorld, contact: usize, phase: Phase) {
        if phase == Phase::Descend && self.last != Some((contact, phase)) {
            let data = cdr::encode_uint32(contact as u32);
            self.write(self.marker_channel, world.time_s, &data);
        }
        self.last = Some((contact, phase));
        if world.time_s + 1e-9 >= self.next_sample_s {
            self.sample(world);
            self.next_sample_s = ((world.time_s / self.period_s).floor() + 1.0) * self.period_s;
        }
    }

    fn on_contact(&mut self, _world: &TwinWorld, _outcome: &ContactOutcome) {}
}
