//! The layout an episode's recording opens with (its blueprint).

use super::blueprint;
use super::{Extent, Recorder, STAND_COORDINATES, f32x3};
use crate::scene::Scene;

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
    pub(super) fn layout(&self, scene: &Scene) -> blueprint::Layout {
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
