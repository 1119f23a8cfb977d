//! The viewer layouts of basecal's recordings, written as Rerun blueprint
//! archetypes.
//!
//! The SDK's `re_sdk::blueprint` builder (0.36) lays out containers and
//! views but keeps a view's properties (the 3-D camera `EyeControls3D`, a
//! plot's `ScalarAxis`, `TimeAxis`, `PlotLegend`) to itself, so this module
//! logs the same archetypes the builder does (`container/<id>`,
//! `view/<id>`, `view/<id>/ViewContents`, `view/<id>/<property>`,
//! `viewport`, the panels) into a blueprint stream, with the properties. The
//! ids are numbered, not random, so one scene gives one blueprint.

use re_sdk::external::re_log_types::BlueprintActivationCommand;
use re_sdk::log::LogMsg;
use re_sdk::{AsComponents, RecordingStream, RecordingStreamBuilder, RecordingStreamResult, SerializedComponentBatch};
use re_sdk_types::blueprint::archetypes::{
    ContainerBlueprint, EyeControls3D, PanelBlueprint, PlotLegend, ScalarAxis, TimeAxis, TimePanelBlueprint,
    ViewBlueprint, ViewContents, ViewportBlueprint,
};
pub(crate) use re_sdk_types::blueprint::components::Corner2D;
use re_sdk_types::blueprint::components::{
    ColumnShare, ContainerKind, Eye3DKind, IncludedContent, LinkAxis, LockRangeDuringZoom, PanelState, PlayState,
    QueryExpression, RootContainer, RowShare, TimelineName, ViewClass,
};
use re_sdk_types::components::{Name, Position3D, Range1D, Vector3D, Visible};
use re_sdk_types::datatypes::{self, TimeInt, TimeRange, TimeRangeBoundary};

/// One part of a layout: a container of parts, or a view.
pub(crate) enum Part {
    /// Children side by side (`Horizontal`), stacked (`Vertical`) or in tabs, with their shares.
    Container {
        /// Horizontal, vertical or tabs.
        kind: ContainerKind,
        /// The children, in order.
        children: Vec<Part>,
        /// Each child's share of the width (horizontal) or height (vertical); empty: equal.
        shares: Vec<f32>,
    },
    /// A view.
    View(View),
}

/// A view: its class, title, origin, contents and properties.
pub(crate) struct View {
    class: &'static str,
    name: String,
    origin: String,
    contents: Vec<String>,
    properties: Vec<(&'static str, Vec<SerializedComponentBatch>)>,
}

impl View {
    fn new(class: &'static str, name: impl Into<String>, origin: impl Into<String>) -> View {
        View {
            class,
            name: name.into(),
            origin: origin.into(),
            contents: vec!["$origin/**".to_string()],
            properties: Vec::new(),
        }
    }

    /// A 3-D view of everything under `origin`.
    pub(crate) fn spatial_3d(name: impl Into<String>, origin: impl Into<String>) -> View {
        View::new("3D", name, origin)
    }

    /// A time-series plot of everything under `origin`.
    pub(crate) fn time_series(name: impl Into<String>, origin: impl Into<String>) -> View {
        View::new("TimeSeries", name, origin)
    }

    /// A text log view.
    pub(crate) fn text_log(name: impl Into<String>, origin: impl Into<String>) -> View {
        View::new("TextLog", name, origin)
    }

    /// A text document (Markdown) view.
    pub(crate) fn text_document(name: impl Into<String>, origin: impl Into<String>) -> View {
        View::new("TextDocument", name, origin)
    }

    /// Replaces the contents by these entity paths (each with what is below it).
    pub(crate) fn with_entities(mut self, entities: impl IntoIterator<Item = String>) -> View {
        self.contents = entities.into_iter().map(|e| format!("+ {e}/**")).collect();
        self
    }

    fn with_property(mut self, name: &'static str, archetype: &dyn AsComponents) -> View {
        self.properties.push((name, archetype.as_serialized_batches()));
        self
    }

    /// The 3-D camera: an orbit around `look_target_m` from `eye_m`, z up.
    pub(crate) fn with_eye(self, eye_m: [f32; 3], look_target_m: [f32; 3]) -> View {
        self.with_property("EyeControls3D", &orbit(eye_m, look_target_m))
    }

    /// The 3-D camera following `entity` (it keeps its offset from it), starting at `eye_m`.
    pub(crate) fn with_eye_tracking(self, eye_m: [f32; 3], look_target_m: [f32; 3], entity: &str) -> View {
        self.with_property(
            "EyeControls3D",
            &orbit(eye_m, look_target_m).with_tracking_entity(re_sdk_types::components::EntityPath::from(entity)),
        )
    }

    /// A plot's value axis fixed to `[low, high]` (the user can still zoom).
    pub(crate) fn with_value_range(self, [low, high]: [f64; 2]) -> View {
        self.with_property(
            "ScalarAxis",
            &ScalarAxis::new()
                .with_range(Range1D(datatypes::Range1D([low, high])))
                .with_zoom_lock(LockRangeDuringZoom::from(false)),
        )
    }

    /// A plot's time axis over `[start, end]` of its timeline (ns for a
    /// duration timeline, the sequence number for a sequence), not linked
    /// to the other plots and not following the time cursor.
    pub(crate) fn with_time_range(self, [start, end]: [i64; 2]) -> View {
        self.with_property(
            "TimeAxis",
            &TimeAxis::new().with_link(LinkAxis::Independent).with_view_range(
                re_sdk_types::blueprint::components::TimeRange(TimeRange {
                    start: TimeRangeBoundary::Absolute(TimeInt(start)),
                    end: TimeRangeBoundary::Absolute(TimeInt(end)),
                }),
            ),
        )
    }

    /// A plot's legend in `corner`, or none.
    pub(crate) fn with_legend(self, corner: Option<Corner2D>) -> View {
        let legend = match corner {
            Some(corner) => PlotLegend::new().with_corner(corner).with_visible(Visible::from(true)),
            None => PlotLegend::new().with_visible(Visible::from(false)),
        };
        self.with_property("PlotLegend", &legend)
    }
}

/// An orbit camera around `look_target_m` from `eye_m`, z up.
fn orbit(eye_m: [f32; 3], look_target_m: [f32; 3]) -> EyeControls3D {
    EyeControls3D::new()
        .with_kind(Eye3DKind::Orbital)
        .with_position(Position3D::from(eye_m))
        .with_look_target(Position3D::from(look_target_m))
        .with_eye_up(Vector3D::from([0.0, 0.0, 1.0]))
}

impl From<View> for Part {
    fn from(view: View) -> Part {
        Part::View(view)
    }
}

/// Side by side, with each part's share of the width (empty: equal).
pub(crate) fn horizontal(children: Vec<Part>, shares: Vec<f32>) -> Part {
    Part::Container {
        kind: ContainerKind::Horizontal,
        children,
        shares,
    }
}

/// Stacked, with each part's share of the height (empty: equal).
pub(crate) fn vertical(children: Vec<Part>, shares: Vec<f32>) -> Part {
    Part::Container {
        kind: ContainerKind::Vertical,
        children,
        shares,
    }
}

/// In tabs, the first one open.
pub(crate) fn tabs(children: Vec<Part>) -> Part {
    Part::Container {
        kind: ContainerKind::Tabs,
        children,
        shares: Vec::new(),
    }
}

/// A whole layout: the root part, the timeline the time panel opens on (at
/// the latest data), and the blueprint, selection and time panels collapsed
/// (the views get the width; the time panel keeps its play bar).
pub(crate) struct Layout {
    /// The viewport's root.
    pub(crate) root: Part,
    /// The timeline the time panel shows first.
    pub(crate) timeline: &'static str,
}

/// The `n`-th id of a layout, as the viewer's UUID text (`8-4-4-4-12` hex).
fn id(n: u64) -> (datatypes::Uuid, String) {
    let mut bytes = [0u8; 16];
    // A fixed version-4 style prefix ("basecal0") and the number.
    bytes[..8].copy_from_slice(b"basecal0");
    bytes[8..].copy_from_slice(&n.to_be_bytes());
    bytes[6] = (bytes[6] & 0x0f) | 0x40;
    bytes[8] = (bytes[8] & 0x3f) | 0x80;
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let text = format!(
        "{}-{}-{}-{}-{}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    );
    (datatypes::Uuid { bytes }, text)
}

/// Logs `part` (children first) and returns its blueprint path and id.
fn log_part(rec: &RecordingStream, part: &Part, next_id: &mut u64) -> RecordingStreamResult<(String, datatypes::Uuid)> {
    *next_id += 1;
    let (uuid, text) = id(*next_id);
    match part {
        Part::Container { kind, children, shares } => {
            let mut paths = Vec::new();
            for child in children {
                paths.push(log_part(rec, child, next_id)?.0);
            }
            let mut container =
                ContainerBlueprint::new(*kind).with_contents(paths.iter().map(|p| IncludedContent(p.clone().into())));
            if !shares.is_empty() {
                container = match kind {
                    ContainerKind::Horizontal => {
                        container.with_col_shares(shares.iter().map(|&s| ColumnShare(datatypes::Float32(s))))
                    }
                    _ => container.with_row_shares(shares.iter().map(|&s| RowShare(datatypes::Float32(s)))),
                };
            }
            let path = format!("container/{text}");
            rec.log(path.as_str(), &container)?;
            Ok((path, uuid))
        }
        Part::View(view) => {
            let path = format!("view/{text}");
            rec.log(
                format!("{path}/ViewContents"),
                &ViewContents::new(view.contents.iter().map(|q| QueryExpression(q.clone().into()))),
            )?;
            rec.log(
                path.as_str(),
                &ViewBlueprint::new(ViewClass(view.class.into()))
                    .with_display_name(Name(view.name.clone().into()))
                    .with_space_origin(view.origin.as_str()),
            )?;
            for (name, batches) in &view.properties {
                rec.log_serialized_batches(format!("{path}/{name}"), false, batches.iter().cloned())?;
            }
            Ok((path, uuid))
        }
    }
}

impl Layout {
    /// The layout's blueprint messages (a blueprint store of `application_id`).
    fn messages(&self, application_id: &'static str) -> RecordingStreamResult<Vec<LogMsg>> {
        let (rec, storage) = RecordingStreamBuilder::new(application_id)
            .send_properties(false)
            .blueprint()
            .memory()?;
        rec.set_log_time_enabled(false);
        // The viewer finds blueprint data on this timeline.
        rec.set_time_sequence("blueprint", 0);
        let mut next_id = 0;
        let (_, root) = log_part(&rec, &self.root, &mut next_id)?;
        rec.log(
            "viewport",
            &ViewportBlueprint::new().with_root_container(RootContainer(root)),
        )?;
        rec.log(
            "blueprint_panel",
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
        rec.log(
            "selection_panel",
            &PanelBlueprint::new().with_state(PanelState::Collapsed),
        )?;
        rec.log(
            "time_panel",
            &TimePanelBlueprint::new()
                .with_state(PanelState::Collapsed)
                .with_timeline(TimelineName::from(self.timeline))
                // The time cursor at the end: the results (contacts, frames) on the first screen.
                .with_play_state(PlayState::Following),
        )?;
        Ok(storage.take())
    }

    /// Sends the layout into `rec` and makes it the active and default one.
    pub(crate) fn send(&self, rec: &RecordingStream, application_id: &'static str) -> RecordingStreamResult<()> {
        let messages = self.messages(application_id)?;
        let Some(blueprint_id) = messages.first().map(|m| m.store_id().clone()) else {
            return Ok(());
        };
        rec.send_blueprint(
            messages,
            BlueprintActivationCommand {
                blueprint_id,
                make_active: true,
                make_default: true,
            },
        );
        Ok(())
    }
}
