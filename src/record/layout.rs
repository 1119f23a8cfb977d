//! The layout an episode's recording opens with (its blueprint).

use super::blueprint;
use super::blueprint::{Corner2D, Part, View, horizontal, tabs, vertical};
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

/// Every plot's time axis: the whole episode, from 0 to the last frame.
#[derive(Debug, Clone, Copy)]
struct EpisodeSpan {
    /// The last frame's time, ns (0 before the first frame).
    end_ns: i64,
}

impl EpisodeSpan {
    /// `view` over the episode; before the first frame the episode's end is
    /// unknown: the viewer's default range.
    fn over(self, view: View) -> View {
        if self.end_ns > 0 {
            view.with_time_range([0, self.end_ns])
        } else {
            view
        }
    }
}

/// `view` ranging over `extent`, with `headroom` above the data for the
/// legend in the top left (the viewer's range if nothing was seen).
fn with_range(view: View, extent: &Extent, headroom: f64) -> View {
    match extent.range(headroom) {
        Some(range) => view.with_value_range(range),
        None => view,
    }
}

/// The 3-D views in their tabs' order: the whole stand, each robot's
/// workspace, then each robot's needle close-up.
fn spatial_views(scene: &Scene) -> Vec<Part> {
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
        let points = robot_points(scene, i);
        all_points.extend(points.iter().copied());
        let (workspace, close_up) = robot_views(&robot.name, &points, &side);
        workspaces.push(workspace);
        close_ups.extend(close_up);
    }
    let (eye, target) = eye_framing(&all_points, &side, 1.5, 30.0);
    let mut spatial = vec![
        View::spatial_3d("stand and robots", "/world")
            .with_eye(eye, target)
            .into(),
    ];
    spatial.extend(workspaces);
    spatial.extend(close_ups);
    spatial
}

/// The points a robot's workspace view frames, in the world: its base, 0.6 m
/// above it, then its planned seats.
fn robot_points(scene: &Scene, i: usize) -> Vec<nalgebra::Vector3<f64>> {
    let robot = &scene.robots[i];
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
    points
}

/// A robot's workspace view of its `points` ([`robot_points`]), and its
/// needle close-up if it has a seat.
fn robot_views(name: &str, points: &[nalgebra::Vector3<f64>], side: &nalgebra::Vector3<f64>) -> (Part, Option<Part>) {
    let base = points[0];
    // From across the rail on the seats' side, so the arm is behind its seats.
    let seats_middle = points[2..].iter().sum::<nalgebra::Vector3<f64>>() / (points.len() - 2).max(1) as f64;
    let robot_side = if (seats_middle - base).dot(side) >= 0.0 {
        *side
    } else {
        -side
    };
    let (eye, target) = eye_framing(points, &robot_side, 1.4, 45.0);
    let workspace = View::spatial_3d(format!("{name} workspace"), "/world")
        .with_eye(eye, target)
        .into();
    // 6 cm from the needle's tip, 60° up (into the cup), following it: the cup, the ball and the seat at true size.
    let close_up = points.get(2).map(|&seat| {
        let (eye, target) = eye_framing(&[seat], side, 0.06, 60.0);
        View::spatial_3d(format!("{name} needle"), "/world")
            .with_eye_tracking(eye, target, &format!("/world/{name}/needle_tip"))
            .into()
    });
    (workspace, close_up)
}

impl Recorder {
    /// The layout the recording opens with (sent once, at the end with the
    /// plots' ranges; [`LayoutFirst`](super::sink::LayoutFirst) writes it
    /// first): 3-D views in tabs (the whole stand, then each robot's
    /// workspace), per robot its joints (rad; m for a prismatic joint), the
    /// wrist force (clipped at twice the setpoint) and the seating errors
    /// (µm); the stand (m, rad); tabs with the log, the summary and the
    /// forces over their full range. Every plot spans the whole episode.
    pub(super) fn layout(&self, scene: &Scene) -> blueprint::Layout {
        let span = EpisodeSpan {
            end_ns: (self.last_frame_s * 1e9).round() as i64,
        };
        let spatial = spatial_views(scene);
        let mut rows: Vec<Part> = (0..self.scene_robots.len())
            .map(|i| self.robot_plots(scene, i, span))
            .collect();
        rows.push(self.stand_plots(span));
        let texts = self.text_tabs(span);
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

    /// The entities of robot `i`'s revolute (or `prismatic`) joints: each
    /// joint's coordinate and its readings.
    fn joint_entities(&self, i: usize, prismatic: bool) -> Vec<String> {
        let name = &self.scene_robots[i];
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
    }

    /// Robot `i`'s row of plots: its revolute joints (rad), then its
    /// prismatic ones (m), each on its own axis; its force over its seating.
    fn robot_plots(&self, scene: &Scene, i: usize, span: EpisodeSpan) -> Part {
        let name = &self.scene_robots[i];
        let extents = &self.robot_extents[i];
        let mut row: Vec<Part> = Vec::new();
        let mut shares = Vec::new();
        // Headroom above the data for the legend, by its number of entries.
        let legend_headroom = |entries: usize| 0.1 * entries as f64;
        for (prismatic, unit, extent, share) in [
            (false, "rad", &extents.joints_rad, 2.0),
            (true, "m", &extents.joints_m, 1.2),
        ] {
            let entities = self.joint_entities(i, prismatic);
            if entities.is_empty() {
                continue;
            }
            let headroom = legend_headroom(entities.len() / 2);
            let view = View::time_series(format!("{name} joints {unit}"), format!("/plots/{name}/joints"))
                .with_entities(entities)
                .with_legend(Some(Corner2D::LeftTop));
            row.push(span.over(with_range(view, extent, headroom)).into());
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
            vec![span.over(force).into(), span.over(seating).into()],
            Vec::new(),
        ));
        shares.push(1.6);
        horizontal(row, shares)
    }

    /// The stand's row of plots: its lengths (m) and its rod angle (rad).
    fn stand_plots(&self, span: EpisodeSpan) -> Part {
        let stand = |length: bool| -> Vec<String> {
            STAND_COORDINATES
                .iter()
                .filter(|(_, l)| *l == length)
                .flat_map(|(name, _)| [format!("/plots/stand/{name}"), format!("/plots/stand/readings/{name}")])
                .collect()
        };
        horizontal(
            vec![
                span.over(with_range(
                    View::time_series("stand m", "/plots/stand")
                        .with_entities(stand(true))
                        .with_legend(Some(Corner2D::LeftTop)),
                    &self.stand_m,
                    0.6,
                ))
                .into(),
                span.over(with_range(
                    View::time_series("stand rod_angle rad", "/plots/stand")
                        .with_entities(stand(false))
                        .with_legend(None),
                    &self.stand_rad,
                    0.0,
                ))
                .into(),
            ],
            vec![1.0, 1.0],
        )
    }

    /// The tabs under the 3-D views: the log, the summary and every
    /// robot's force over its full range.
    fn text_tabs(&self, span: EpisodeSpan) -> Part {
        let forces: Vec<String> = self
            .scene_robots
            .iter()
            .map(|name| format!("/plots/{name}/force/contact_force_n"))
            .collect();
        tabs(vec![
            View::text_log("log", "/log").into(),
            View::text_document("summary", "/summary").into(),
            span.over(
                View::time_series("force, full range", "/plots")
                    .with_entities(forces)
                    .with_legend(Some(Corner2D::RightTop)),
            )
            .into(),
        ])
    }
}
