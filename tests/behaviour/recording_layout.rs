//! A recording opens on a layout that frames the work (issue 25), read back
//! from the blueprint it carries: the layout is sent once, and it comes
//! before the first frame (a viewer shows it while the file loads), with
//! its activation, in the episode's and the sweep's files alike; it sets a camera on every 3-D view (the whole stand, each
//! robot's workspace near its base, each needle followed), a legend and a
//! time axis over the whole episode on every plot, the force axis at twice
//! the press setpoint, and keeps the SCARA's prismatic joint (m) off the
//! plot of its revolute joints (rad). A sweep's plots range from 0 above
//! their highest point over every trial, each series in its own colour, and
//! a method that never solved has no entities.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;

use crate::recording::{paper_exp1_in_memory, sweep_recording};
use re_sdk::log::{Chunk, LogMsg};
use re_sdk::{ComponentDescriptor, StoreKind};
use re_sdk_types::blueprint::archetypes::{
    EyeControls3D, PlotLegend, ScalarAxis, TimeAxis, ViewBlueprint, ViewContents,
};
use re_sdk_types::blueprint::components::{QueryExpression, TimeRange, ViewClass};
use re_sdk_types::components::{EntityPath, Name, Position3D, Range1D, Visible};
use re_sdk_types::datatypes::TimeRangeBoundary;

/// One view of a blueprint: class, title, contents and its properties' chunks by name.
#[derive(Default)]
struct ViewSeen {
    class: String,
    name: String,
    contents: Vec<String>,
    properties: BTreeMap<String, Chunk>,
}

/// The first value of `descriptor`'s component in `chunk`.
fn value<C: re_sdk::Component + Clone>(chunk: &Chunk, descriptor: ComponentDescriptor) -> Option<C> {
    chunk
        .iter_component::<C>(descriptor.component)
        .next()
        .and_then(|values| values.first().cloned())
}

/// The views of each blueprint in `messages`, in the order the blueprints were sent.
fn blueprints(messages: &[LogMsg]) -> Vec<Vec<ViewSeen>> {
    let mut order = Vec::new();
    let mut views: BTreeMap<String, BTreeMap<String, ViewSeen>> = BTreeMap::new();
    for message in messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message else {
            continue;
        };
        if store_id.kind() != StoreKind::Blueprint {
            continue;
        }
        let store = format!("{store_id:?}");
        if !order.contains(&store) {
            order.push(store.clone());
        }
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        let path = chunk.entity_path().to_string();
        let parts: Vec<&str> = path.trim_start_matches('/').split('/').collect();
        let ["view", id, rest @ ..] = parts.as_slice() else {
            continue;
        };
        let view = views.entry(store).or_default().entry(id.to_string()).or_default();
        match rest {
            [] => {
                view.class = value::<ViewClass>(&chunk, ViewBlueprint::descriptor_class_identifier())
                    .unwrap()
                    .0
                    .to_string();
                view.name = value::<Name>(&chunk, ViewBlueprint::descriptor_display_name())
                    .unwrap()
                    .0
                    .to_string();
            }
            ["ViewContents"] => {
                view.contents = chunk
                    .iter_component::<QueryExpression>(ViewContents::descriptor_query().component)
                    .flat_map(|queries| queries.iter().map(|q| q.0.to_string()).collect::<Vec<_>>())
                    .collect();
            }
            [property] => {
                view.properties.insert(property.to_string(), chunk);
            }
            _ => {}
        }
    }
    order
        .iter()
        .map(|store| views.remove(store).unwrap_or_default().into_values().collect())
        .collect()
}

/// The layout comes first, once: every blueprint chunk, then its one
/// activation, then every chunk of the recording.
fn assert_layout_first(messages: &[LogMsg]) {
    let activations: Vec<usize> = messages
        .iter()
        .enumerate()
        .filter(|(_, m)| matches!(m, LogMsg::BlueprintActivationCommand(_)))
        .map(|(k, _)| k)
        .collect();
    assert_eq!(activations.len(), 1, "activations at {activations:?}");
    for (k, message) in messages.iter().enumerate() {
        if let LogMsg::ArrowMsg(id, _) = message {
            let blueprint = id.kind() == StoreKind::Blueprint;
            assert_eq!(
                k < activations[0],
                blueprint,
                "message {k} ({:?}) on the wrong side of the activation at {}",
                id.kind(),
                activations[0]
            );
        }
    }
}

fn view<'a>(views: &'a [ViewSeen], name: &str) -> &'a ViewSeen {
    views.iter().find(|v| v.name == name).unwrap_or_else(|| {
        panic!(
            "no view {name:?} in {:?}",
            views.iter().map(|v| &v.name).collect::<Vec<_>>()
        )
    })
}

fn point(p: Position3D) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(f64::from(p.x()), f64::from(p.y()), f64::from(p.z()))
}

/// The time axis of a plot, `[start, end]` (absolute), if set.
fn time_range(view: &ViewSeen) -> Option<[i64; 2]> {
    let chunk = view.properties.get("TimeAxis")?;
    let range = value::<TimeRange>(chunk, TimeAxis::descriptor_view_range())?;
    match (range.0.start, range.0.end) {
        (TimeRangeBoundary::Absolute(start), TimeRangeBoundary::Absolute(end)) => Some([start.0, end.0]),
        _ => None,
    }
}

/// The value axis of a plot, `[low, high]`, if set.
fn value_range(view: &ViewSeen) -> Option<[f64; 2]> {
    let chunk = view.properties.get("ScalarAxis")?;
    value::<Range1D>(chunk, ScalarAxis::descriptor_range()).map(|r| r.0.0)
}

#[test]
fn an_episode_recording_frames_the_stand_the_robots_and_the_plots() {
    let (scene, sim_time_s, messages) = paper_exp1_in_memory();

    assert_layout_first(&messages);
    let all = blueprints(&messages);
    assert_eq!(all.len(), 1, "one layout");
    let views = &all[0];

    // A camera on every 3-D view; the overview looks at the middle of the
    // stand and robots from metres away, each workspace view at its robot.
    let eye = |name: &str| {
        let chunk = &view(views, name).properties["EyeControls3D"];
        (
            point(value(chunk, EyeControls3D::descriptor_position()).unwrap()),
            point(value(chunk, EyeControls3D::descriptor_look_target()).unwrap()),
        )
    };
    let (position, target) = eye("stand and robots");
    let bases: Vec<_> = scene
        .robots
        .iter()
        .map(|r| r.world_from_base.translation.vector)
        .collect();
    let middle = (bases[0] + bases[1]) / 2.0;
    assert!(
        (target - middle).norm() < 0.5 * (bases[0] - bases[1]).norm(),
        "overview looks at {target:?}"
    );
    assert!((position - target).norm() > 2.0, "overview camera at {position:?}");
    for (robot, base) in scene.robots.iter().zip(&bases) {
        let (position, target) = eye(&format!("{} workspace", robot.name));
        assert!(
            (target - base).norm() < 1.5,
            "{} workspace looks at {target:?}",
            robot.name
        );
        assert!((position - target).norm() > 1.0);
        let needle = &view(views, &format!("{} needle", robot.name)).properties["EyeControls3D"];
        let tracked: EntityPath = value(needle, EyeControls3D::descriptor_tracking_entity()).unwrap();
        assert_eq!(tracked.0.to_string(), format!("/world/{}/needle_tip", robot.name));
    }
    assert!(
        views
            .iter()
            .filter(|v| v.class == "3D")
            .all(|v| v.properties.contains_key("EyeControls3D"))
    );

    // Every plot: a legend setting and the time axis over the whole episode.
    let end_ns = (sim_time_s * 1e9).round() as i64;
    let plots: Vec<&ViewSeen> = views.iter().filter(|v| v.class == "TimeSeries").collect();
    assert!(plots.len() >= 9, "{} plots", plots.len());
    for plot in &plots {
        assert!(
            plot.properties.contains_key("PlotLegend"),
            "{} has no legend setting",
            plot.name
        );
        let [start, end] = time_range(plot).unwrap_or_else(|| panic!("{} has no time axis", plot.name));
        assert_eq!(start, 0, "{}", plot.name);
        assert!(
            end <= end_ns && end >= end_ns - 30_000_000,
            "{}: time axis ends at {end} ns, episode at {end_ns} ns",
            plot.name
        );
    }
    let legend_visible = |name: &str| {
        value::<Visible>(
            &view(views, name).properties["PlotLegend"],
            PlotLegend::descriptor_visible(),
        )
        .unwrap()
        .0
        .0
    };
    assert!(legend_visible("arm6 joints rad"));
    assert!(!legend_visible("arm6 seating µm"));
    // The force axis shows the plateau: twice the setpoint, the landing spikes clipped.
    let press = scene.simulation.press_force_n;
    assert_eq!(value_range(view(views, "scara force N")), Some([0.0, 2.0 * press]));
    // The SCARA's prismatic joint (m) and its revolute joints (rad) on separate axes.
    let contents = |name: &str| view(views, name).contents.join(" ");
    assert!(contents("scara joints m").contains("/joint_3") && !contents("scara joints m").contains("/joint_1"));
    assert!(!contents("scara joints rad").contains("/joint_3") && contents("scara joints rad").contains("/joint_4"));
    assert!(contents("stand m").contains("slide_m") && !contents("stand m").contains("rod_angle_rad"));
    // Joint ranges enclose the joints with room for the legend above them.
    let [low, high] = value_range(view(views, "arm6 joints rad")).unwrap();
    assert!(low < high);
}

#[test]
fn sweep_plots_range_over_every_point_and_trial_in_distinct_colours() {
    let messages = sweep_recording(&[
        "scenes/ur5e-scara-6m.toml",
        "--fast",
        "--trials",
        "8",
        "--vary",
        "sensors.joint.lambda=0.1,0.5",
    ]);
    // Per entity: its points and its colour.
    let mut points: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut colors: BTreeMap<String, u32> = BTreeMap::new();
    for message in &messages {
        let LogMsg::ArrowMsg(store_id, arrow) = message else {
            continue;
        };
        if store_id.kind() != StoreKind::Recording {
            continue;
        }
        let chunk = Chunk::from_arrow_msg(arrow).unwrap();
        let entity = chunk.entity_path().to_string();
        for values in chunk.iter_component::<re_sdk_types::components::Scalar>(
            re_sdk_types::archetypes::Scalars::descriptor_scalars().component,
        ) {
            points
                .entry(entity.clone())
                .or_default()
                .extend(values.iter().map(|s| s.0.0));
        }
        if let Some(color) = value::<re_sdk_types::components::Color>(
            &chunk,
            re_sdk_types::archetypes::SeriesPoints::descriptor_colors(),
        ) {
            colors.insert(entity.clone(), color.0.0);
        }
    }
    // `paper` never solves this scene (its stand offsets are not zero): no entities.
    assert!(points.keys().all(|e| !e.contains("/paper/")), "{:?}", points.keys());
    assert!(colors.keys().all(|e| !e.contains("/paper/")));
    // Each e_tran series (case × method) in its own colour.
    let e_tran: Vec<u32> = colors
        .iter()
        .filter(|(e, _)| e.ends_with("/e_tran_mm"))
        .map(|(_, c)| *c)
        .collect();
    assert_eq!(e_tran.len(), 4, "{colors:?}");
    let mut distinct = e_tran.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(distinct.len(), e_tran.len(), "colours repeat: {e_tran:?}");

    assert_layout_first(&messages);
    let all = blueprints(&messages);
    assert_eq!(all.len(), 1, "one layout");
    let views = &all[0];
    let plots: Vec<&ViewSeen> = views.iter().filter(|v| v.class == "TimeSeries").collect();
    assert!(plots.len() >= 5);
    for plot in plots {
        // Trials 0..=7, with a trial of margin on each side.
        assert_eq!(time_range(plot), Some([-1, 8]), "{}", plot.name);
        let [low, high] = value_range(plot).unwrap_or_else(|| panic!("{} has no value axis", plot.name));
        assert_eq!(low, 0.0, "{}", plot.name);
        let shown: Vec<f64> = points
            .iter()
            .filter(|(entity, _)| plot.contents.iter().any(|q| q.contains(entity.as_str())))
            .flat_map(|(_, values)| values.iter().copied())
            .collect();
        assert!(!shown.is_empty(), "{} shows nothing: {:?}", plot.name, plot.contents);
        let highest = shown.iter().copied().fold(0.0, f64::max);
        assert!(high > highest, "{}: axis to {high}, a point at {highest}", plot.name);
        // The constant `ml` prediction is not zoomed to its digits.
        assert!(
            high < 2.0 * highest.max(1e-9),
            "{}: axis to {high} for {highest}",
            plot.name
        );
    }
}
