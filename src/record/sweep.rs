//! Sweep recordings: per case and method, the trials' errors as points.

use std::path::Path;

use super::sink::RrdFile;
use super::{SWEEP_APPLICATION_ID, batching, blueprint, palette, rerun, rerun_error};
use crate::error::Result;
use crate::study::sweep::Column;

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
    let views = SweepViews::of(table);
    let series = sweep_series(table, &views);
    let layout = sweep_layout(table, &views, &series);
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

/// The views of a sweep recording: the errors per method, side by side
/// (between the model bases too if the table has them), and per case the
/// `ml` predictions and the seating, in tabs.
struct SweepViews {
    errors: Vec<SweepView>,
    tabbed: [SweepView; 3],
}

impl SweepViews {
    /// The views of `table`'s recording.
    fn of(table: &crate::study::sweep::SweepTable) -> SweepViews {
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
        SweepViews { errors: views, tabbed }
    }

    /// Every view, the errors first.
    fn all(&self) -> impl Iterator<Item = &SweepView> {
        self.errors.iter().chain(&self.tabbed)
    }
}

/// Every series of `views` with its points (a series without points left
/// out), in view order, each with its view's quantity.
fn sweep_series(table: &crate::study::sweep::SweepTable, views: &SweepViews) -> Vec<(&'static str, SweepSeries)> {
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
    let mut series: Vec<(&'static str, SweepSeries)> = Vec::new();
    for view in views.all() {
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
    series
}

/// The sweep recording's layout: the error views side by side with the
/// tabbed ones, over the summary; every view over every trial.
fn sweep_layout(
    table: &crate::study::sweep::SweepTable,
    views: &SweepViews,
    series: &[(&'static str, SweepSeries)],
) -> blueprint::Layout {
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
    let mut top: Vec<blueprint::Part> = views.errors.iter().map(|v| layout_view(v).into()).collect();
    top.push(blueprint::tabs(
        views.tabbed.iter().map(|v| layout_view(v).into()).collect(),
    ));
    blueprint::Layout {
        root: blueprint::vertical(
            vec![
                blueprint::horizontal(top, Vec::new()),
                blueprint::View::text_document("summary", "/summary").into(),
            ],
            vec![2.0, 1.0],
        ),
        timeline: "trial",
    }
}
