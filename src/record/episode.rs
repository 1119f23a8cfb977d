//! What an episode's recording logs as it runs: the series' names and
//! colours (static), the bodies' shapes, a frame every
//! [`FRAME_INTERVAL_S`](super::FRAME_INTERVAL_S), and each contact's
//! readings, path, seat and result ([`Observer`]).

use super::palette;
use super::rerun;
use super::{
    ContactRow, FRAME_INTERVAL_S, LABELLED_CONTACTS_MAX, Recorder, STAND_COORDINATES, color, f32x3, rgb, transform,
};
use crate::robot::urdf::Shape;
use crate::scene::Scene;
use crate::twin::world::{TwinWorld, Visual};
use crate::twin::{ContactOutcome, Observer, Phase};

impl Recorder {
    /// The series' names and colours (static), and the force setpoints at the start.
    pub(super) fn log_static(&self, scene: &Scene) -> rerun::RecordingStreamResult<()> {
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
    pub(super) fn log_setpoints(&self, scene: &Scene, time_s: f64) -> rerun::RecordingStreamResult<()> {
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
