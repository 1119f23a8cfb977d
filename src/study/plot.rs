//! Box plots of Monte Carlo calibration error distributions as a standalone SVG document.
//!
//! A [`Panel`] shows one quantity on its own linear y axis starting at 0. Along x it has one
//! [`BoxGroup`] per varied parameter value; inside a group, one box per [`BoxSeries`] (a solver
//! method), coloured by series label consistently across panels, plus dashed [`Marker`] lines for
//! reference values. [`box_plots_svg`] renders the panels with std only; the output is
//! deterministic and never contains non-finite numbers.

use std::fmt::{self, Write as _};

/// Width of the document, px.
const WIDTH: f64 = 900.0;
/// Left edge of every plot area (room for tick labels and the rotated y label), px.
const PLOT_LEFT: f64 = 80.0;
/// Right edge of every plot area, px.
const PLOT_RIGHT: f64 = WIDTH - 30.0;
/// Vertical space one panel takes, px.
const PANEL_HEIGHT: f64 = 290.0;
/// Baseline of a panel title below the panel top, px.
const PANEL_TITLE_OFFSET: f64 = 22.0;
/// Top of a plot area below the panel top, px.
const PLOT_TOP_OFFSET: f64 = 40.0;
/// Height of a plot area, px.
const PLOT_HEIGHT: f64 = 200.0;
/// Baselines of the document title, subtitle, key line and first legend row, px.
const TITLE_Y: f64 = 30.0;
const SUBTITLE_Y: f64 = 52.0;
const KEY_Y: f64 = 70.0;
const LEGEND_FIRST_Y: f64 = 90.0;
/// Distance between legend rows, px.
const LEGEND_ROW_HEIGHT: f64 = 18.0;
/// Widest box, px.
const MAX_BOX_WIDTH: f64 = 60.0;
/// Series colours, assigned by first appearance of a label and cycled.
const PALETTE: [&str; 6] = ["#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#b07aa1"];
/// Colour of axes, medians, means and markers.
const INK: &str = "#222";

/// One box: a series label (a solver method, e.g. "ml") and its samples.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSeries {
    /// Series name, shown in the legend; equal labels share a colour.
    pub label: String,
    /// Samples; non-finite ones are ignored.
    pub values: Vec<f64>,
}

/// A reference value drawn across a group (e.g. the paper's single draw), with its label.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Text shown at the right end of the line.
    pub label: String,
    /// Height of the line; a non-finite value draws nothing.
    pub value: f64,
}

/// A group of boxes side by side: one varied value (e.g. "lambda=0.1").
#[derive(Debug, Clone, PartialEq)]
pub struct BoxGroup {
    /// Text under the x axis.
    pub label: String,
    /// One box each, left to right; empty or all-non-finite series are skipped.
    pub series: Vec<BoxSeries>,
    /// Dashed reference lines across the group.
    pub markers: Vec<Marker>,
}

/// One panel (one quantity): title, y-axis label with unit, groups along x.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Text above the plot.
    pub title: String,
    /// Rotated text left of the y axis, with the unit.
    pub y_label: String,
    /// Groups left to right.
    pub groups: Vec<BoxGroup>,
}

/// The five numbers a box shows and the mean, of finite samples (None when there are none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxStats {
    /// 5th percentile (lower whisker).
    pub p5: f64,
    /// 25th percentile (box bottom).
    pub q1: f64,
    /// 50th percentile (line in the box).
    pub median: f64,
    /// 75th percentile (box top).
    pub q3: f64,
    /// 95th percentile (upper whisker).
    pub p95: f64,
    /// Largest sample (hollow circle).
    pub max: f64,
    /// Arithmetic mean (diamond).
    pub mean: f64,
    /// Number of finite samples.
    pub count: usize,
}

/// Box statistics of the finite samples in `values`, percentiles by [`percentile`]; None when there are none.
pub fn box_stats(values: &[f64]) -> Option<BoxStats> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let max = *sorted.last()?;
    Some(BoxStats {
        p5: percentile(&sorted, 5.0),
        q1: percentile(&sorted, 25.0),
        median: percentile(&sorted, 50.0),
        q3: percentile(&sorted, 75.0),
        p95: percentile(&sorted, 95.0),
        max,
        mean: mean_of(&sorted),
        count: sorted.len(),
    })
}

/// Percentile p in `[0, 100]` of sorted samples, linear interpolation between closest ranks
/// (the "type 7" definition used by numpy's default).
///
/// `sorted` must be ascending and finite. `p` outside `[0, 100]` is clamped; an empty slice or a NaN `p` gives NaN.
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() || p.is_nan() {
        return f64::NAN;
    }
    let last = sorted.len() - 1;
    let rank = p.clamp(0.0, 100.0) / 100.0 * last as f64;
    let lower = (rank.floor() as usize).min(last);
    let upper = (lower + 1).min(last);
    let fraction = rank - lower as f64;
    let (low, high) = (sorted[lower], sorted[upper]);
    if fraction <= 0.0 || low == high {
        return low;
    }
    let span = high - low;
    if span.is_finite() {
        low + fraction * span
    } else {
        low * (1.0 - fraction) + high * fraction
    }
}

/// The SVG document: `title` on top, `subtitle` under it (e.g. "FAST MODE: not simulated ..."),
/// the panels stacked vertically.
pub fn box_plots_svg(title: &str, subtitle: &str, panels: &[Panel]) -> String {
    let prepared: Vec<Vec<PreparedGroup<'_>>> = panels.iter().map(|panel| prepare_groups(&panel.groups)).collect();
    let series_labels = series_labels(&prepared);
    let (legend_positions, legend_rows) = legend_layout(&series_labels);
    let header_height = if legend_rows == 0 {
        KEY_Y + 14.0
    } else {
        LEGEND_FIRST_Y + (legend_rows - 1) as f64 * LEGEND_ROW_HEIGHT + 14.0
    };
    let height = header_height + panels.len() as f64 * PANEL_HEIGHT + 10.0;

    let mut svg = Svg::default();
    svg.push(format_args!(r#"<?xml version="1.0" encoding="UTF-8"?>"#));
    svg.push(format_args!(
        concat!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}""#,
            r#" font-family="sans-serif">"#
        ),
        w = num(WIDTH),
        h = num(height),
    ));
    svg.push(format_args!(
        r##"<rect x="0" y="0" width="{}" height="{}" fill="#fff"/>"##,
        num(WIDTH),
        num(height)
    ));
    svg.text(PLOT_LEFT, TITLE_Y, 20.0, "start", r#" font-weight="bold""#, title);
    if !subtitle.is_empty() {
        svg.text(PLOT_LEFT, SUBTITLE_Y, 13.0, "start", r##" fill="#444""##, subtitle);
    }
    svg.text(
        PLOT_LEFT,
        KEY_Y,
        11.0,
        "start",
        r##" fill="#666""##,
        "box: q1 to q3 with median line; whiskers: p5 to p95; diamond: mean; circle: largest sample; \
         dashed line: reference value",
    );
    for ((x, row), label) in legend_positions.iter().zip(&series_labels) {
        let y = LEGEND_FIRST_Y + *row as f64 * LEGEND_ROW_HEIGHT;
        let colour = series_colour(&series_labels, label);
        svg.push(format_args!(
            r#"<rect x="{}" y="{}" width="12" height="12" fill="{colour}" fill-opacity="0.5" stroke="{colour}"/>"#,
            num(*x),
            num(y - 10.0),
        ));
        svg.text(x + 18.0, y, 12.0, "start", "", label);
    }
    for (index, (panel, groups)) in panels.iter().zip(&prepared).enumerate() {
        let top = header_height + index as f64 * PANEL_HEIGHT;
        draw_panel(&mut svg, panel, groups, &series_labels, top);
    }
    svg.push(format_args!("</svg>"));
    svg.out
}

/// A group with the statistics of its drawable series.
struct PreparedGroup<'a> {
    group: &'a BoxGroup,
    boxes: Vec<(&'a str, BoxStats)>,
}

fn prepare_groups(groups: &[BoxGroup]) -> Vec<PreparedGroup<'_>> {
    groups
        .iter()
        .map(|group| PreparedGroup {
            group,
            boxes: group
                .series
                .iter()
                .filter_map(|series| box_stats(&series.values).map(|stats| (series.label.as_str(), stats)))
                .collect(),
        })
        .collect()
}

/// Labels of drawn series in order of first appearance over all panels.
fn series_labels<'a>(prepared: &[Vec<PreparedGroup<'a>>]) -> Vec<&'a str> {
    let mut labels: Vec<&str> = Vec::new();
    for group in prepared.iter().flatten() {
        for (label, _) in &group.boxes {
            if !labels.contains(label) {
                labels.push(label);
            }
        }
    }
    labels
}

fn series_colour(labels: &[&str], label: &str) -> &'static str {
    let index = labels.iter().position(|known| *known == label).unwrap_or(0);
    PALETTE[index % PALETTE.len()]
}

/// Left x and row of each legend entry, and the number of rows, wrapping at the plot's right edge.
fn legend_layout(labels: &[&str]) -> (Vec<(f64, usize)>, usize) {
    let mut positions = Vec::with_capacity(labels.len());
    let mut x = PLOT_LEFT;
    let mut row = 0;
    for label in labels {
        let entry_width = 18.0 + estimated_text_width(label, 12.0) + 20.0;
        if x > PLOT_LEFT && x + entry_width > PLOT_RIGHT {
            x = PLOT_LEFT;
            row += 1;
        }
        positions.push((x, row));
        x += entry_width;
    }
    let rows = if labels.is_empty() { 0 } else { row + 1 };
    (positions, rows)
}

fn estimated_text_width(text: &str, font_size: f64) -> f64 {
    text.chars().count() as f64 * font_size * 0.6
}

/// The y axis of a panel: 0 to `max` in steps of `step`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    max: f64,
    step: f64,
}

/// The smallest 1, 2, 2.5 or 5 × 10^k at or above `largest` (1 when `largest` is not positive), with a tick step
/// giving 5 or 6 ticks.
fn nice_axis(largest: f64) -> Axis {
    if !(largest.is_finite() && largest > 0.0) {
        return Axis { max: 1.0, step: 0.2 };
    }
    let base = 10f64.powi(largest.log10().floor() as i32);
    for (mantissa, step_mantissa) in [(1.0, 0.2), (2.0, 0.5), (2.5, 0.5), (5.0, 1.0), (10.0, 2.0)] {
        let max = mantissa * base;
        if max.is_finite() && max >= largest * (1.0 - 1e-12) {
            return Axis {
                max,
                step: step_mantissa * base,
            };
        }
    }
    // Only near the ends of the f64 range.
    Axis {
        max: largest,
        step: largest / 5.0,
    }
}

fn tick_values(axis: Axis) -> Vec<f64> {
    let intervals = (axis.max / axis.step).round();
    let intervals = if intervals.is_finite() && (1.0..=10.0).contains(&intervals) {
        intervals as usize
    } else {
        1
    };
    (0..=intervals)
        .map(|i| axis.max * (i as f64 / intervals as f64))
        .collect()
}

/// A tick value with as many decimals as the step needs, trailing zeros removed.
fn tick_label(value: f64, step: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return String::from("0");
    }
    if !(1e-4..1e5).contains(&step) {
        return trim_exponent(&format!("{value:.1e}"));
    }
    let decimals = (-(step.log10() + 1e-9).floor()).max(0.0) as usize;
    trim_zeros(&format!("{value:.decimals$}"))
}

/// A value with about four significant digits, for tooltips.
fn compact(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return String::from("0");
    }
    let magnitude = value.abs().log10().floor();
    if !(-4.0..6.0).contains(&magnitude) {
        return trim_exponent(&format!("{value:.3e}"));
    }
    let decimals = (3.0 - magnitude).max(0.0) as usize;
    trim_zeros(&format!("{value:.decimals$}"))
}

/// A coordinate with at most 2 decimals.
fn num(value: f64) -> String {
    if !value.is_finite() {
        return String::from("0");
    }
    let text = trim_zeros(&format!("{value:.2}"));
    if text == "-0" { String::from("0") } else { text }
}

fn trim_zeros(text: &str) -> String {
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text.to_string()
    }
}

fn trim_exponent(text: &str) -> String {
    match text.split_once('e') {
        Some((mantissa, exponent)) => format!("{}e{exponent}", trim_zeros(mantissa)),
        None => text.to_string(),
    }
}

/// `text` with `& < > "` escaped and characters XML does not allow dropped.
fn escape(text: &str) -> String {
    let mut escaped = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => escaped.push_str("&amp;"),
            '<' => escaped.push_str("&lt;"),
            '>' => escaped.push_str("&gt;"),
            '"' => escaped.push_str("&quot;"),
            '\t' | '\n' | '\r' => escaped.push(' '),
            c if c.is_control() || c == '\u{fffe}' || c == '\u{ffff}' => {}
            c => escaped.push(c),
        }
    }
    escaped
}

/// The document being written, one element a line.
#[derive(Default)]
struct Svg {
    out: String,
}

impl Svg {
    fn push(&mut self, element: fmt::Arguments<'_>) {
        // Writing to a String cannot fail.
        let _ = self.out.write_fmt(element);
        self.out.push('\n');
    }

    fn line(&mut self, (x1, y1): (f64, f64), (x2, y2): (f64, f64), style: &str) {
        self.push(format_args!(
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {style}/>"#,
            num(x1),
            num(y1),
            num(x2),
            num(y2),
        ));
    }

    fn text(&mut self, x: f64, y: f64, font_size: f64, anchor: &str, extra: &str, content: &str) {
        self.push(format_args!(
            r#"<text x="{}" y="{}" font-size="{}" text-anchor="{anchor}"{extra}>{}</text>"#,
            num(x),
            num(y),
            num(font_size),
            escape(content),
        ));
    }
}

fn draw_panel(svg: &mut Svg, panel: &Panel, groups: &[PreparedGroup<'_>], series_labels: &[&str], top: f64) {
    let plot_top = top + PLOT_TOP_OFFSET;
    let plot_bottom = plot_top + PLOT_HEIGHT;
    let axis = nice_axis(panel_largest(groups));
    let y_of = |value: f64| plot_bottom - value.clamp(0.0, axis.max) / axis.max * PLOT_HEIGHT;

    svg.text(
        PLOT_LEFT,
        top + PANEL_TITLE_OFFSET,
        14.0,
        "start",
        r#" font-weight="bold""#,
        &panel.title,
    );
    for tick in tick_values(axis) {
        let y = y_of(tick);
        svg.line((PLOT_LEFT, y), (PLOT_RIGHT, y), r##"stroke="#e6e6e6""##);
        svg.text(PLOT_LEFT - 6.0, y + 4.0, 11.0, "end", "", &tick_label(tick, axis.step));
    }
    let axis_style = format!(r#"stroke="{INK}""#);
    svg.line((PLOT_LEFT, plot_top), (PLOT_LEFT, plot_bottom), &axis_style);
    svg.line((PLOT_LEFT, plot_bottom), (PLOT_RIGHT, plot_bottom), &axis_style);
    let label_x = 22.0;
    let label_y = (plot_top + plot_bottom) / 2.0;
    let rotate = format!(r#" transform="rotate(-90 {} {})""#, num(label_x), num(label_y));
    svg.text(label_x, label_y, 12.0, "middle", &rotate, &panel.y_label);

    if groups.is_empty() {
        svg.text(
            (PLOT_LEFT + PLOT_RIGHT) / 2.0,
            label_y,
            12.0,
            "middle",
            r##" fill="#888""##,
            "no data",
        );
        return;
    }
    let slot_width = (PLOT_RIGHT - PLOT_LEFT) / groups.len() as f64;
    for (index, prepared) in groups.iter().enumerate() {
        let slot_left = PLOT_LEFT + index as f64 * slot_width;
        let centre = slot_left + slot_width / 2.0;
        let inner_left = slot_left + 0.1 * slot_width;
        let inner_width = 0.8 * slot_width;
        svg.text(centre, plot_bottom + 18.0, 12.0, "middle", "", &prepared.group.label);
        let smallest_count = prepared.boxes.iter().map(|(_, stats)| stats.count).min().unwrap_or(0);
        svg.text(
            centre,
            plot_bottom + 33.0,
            11.0,
            "middle",
            r##" fill="#555""##,
            &format!("n={smallest_count}"),
        );

        if !prepared.boxes.is_empty() {
            let sub_width = inner_width / prepared.boxes.len() as f64;
            let box_width = (sub_width * 0.7).min(MAX_BOX_WIDTH);
            for (position, (label, stats)) in prepared.boxes.iter().enumerate() {
                let box_centre = inner_left + sub_width * (position as f64 + 0.5);
                let colour = series_colour(series_labels, label);
                let tooltip = format!("{label} @ {}", prepared.group.label);
                draw_box(svg, stats, &tooltip, colour, box_centre, box_width, &y_of);
            }
        }
        for marker in prepared.group.markers.iter().filter(|marker| marker.value.is_finite()) {
            let y = y_of(marker.value);
            let right = inner_left + inner_width;
            svg.push(format_args!(
                "<g class=\"marker\">\n<title>{}: {}</title>",
                escape(&marker.label),
                compact(marker.value)
            ));
            svg.line(
                (inner_left, y),
                (right, y),
                &format!(r#"stroke="{INK}" stroke-width="1.2" stroke-dasharray="6 4""#),
            );
            svg.text(
                right,
                y - 3.0,
                10.0,
                "end",
                r##" fill="#222" stroke="#fff" stroke-width="3" stroke-linejoin="round" paint-order="stroke""##,
                &marker.label,
            );
            svg.push(format_args!("</g>"));
        }
    }
}

/// Largest plotted value of a panel: p95, maximum samples and marker values.
fn panel_largest(groups: &[PreparedGroup<'_>]) -> f64 {
    let mut largest = 0.0_f64;
    for prepared in groups {
        for (_, stats) in &prepared.boxes {
            largest = largest.max(stats.p95).max(stats.max);
        }
        for marker in prepared.group.markers.iter().filter(|marker| marker.value.is_finite()) {
            largest = largest.max(marker.value);
        }
    }
    largest
}

fn draw_box(
    svg: &mut Svg,
    stats: &BoxStats,
    name: &str,
    colour: &str,
    centre: f64,
    width: f64,
    y_of: &dyn Fn(f64) -> f64,
) {
    let half = width / 2.0;
    let cap = width / 4.0;
    let whisker_style = format!(r#"stroke="{colour}" stroke-width="1.5""#);
    svg.push(format_args!(
        "<g class=\"series\">\n<title>{}: n={}, p5={}, q1={}, median={}, q3={}, p95={}, max={}, mean={}</title>",
        escape(name),
        stats.count,
        compact(stats.p5),
        compact(stats.q1),
        compact(stats.median),
        compact(stats.q3),
        compact(stats.p95),
        compact(stats.max),
        compact(stats.mean),
    ));
    let (y_p5, y_q1, y_q3, y_p95) = (y_of(stats.p5), y_of(stats.q1), y_of(stats.q3), y_of(stats.p95));
    svg.line((centre, y_p5), (centre, y_q1), &whisker_style);
    svg.line((centre, y_q3), (centre, y_p95), &whisker_style);
    svg.line((centre - cap, y_p5), (centre + cap, y_p5), &whisker_style);
    svg.line((centre - cap, y_p95), (centre + cap, y_p95), &whisker_style);
    svg.push(format_args!(
        concat!(
            r#"<rect class="box" x="{}" y="{}" width="{}" height="{}""#,
            r#" fill="{colour}" fill-opacity="0.35" stroke="{colour}" stroke-width="1.5"/>"#
        ),
        num(centre - half),
        num(y_q3),
        num(width),
        num((y_q1 - y_q3).max(0.0)),
        colour = colour,
    ));
    let y_median = y_of(stats.median);
    svg.line(
        (centre - half, y_median),
        (centre + half, y_median),
        &format!(r#"stroke="{INK}" stroke-width="2""#),
    );
    let y_mean = y_of(stats.mean);
    svg.push(format_args!(
        concat!(
            r#"<path d="M{x} {top} L{right} {y} L{x} {bottom} L{left} {y} Z""#,
            r##" fill="#fff" stroke="{ink}" stroke-width="1.2"/>"##
        ),
        x = num(centre),
        y = num(y_mean),
        top = num(y_mean - 4.0),
        bottom = num(y_mean + 4.0),
        left = num(centre - 4.0),
        right = num(centre + 4.0),
        ink = INK,
    ));
    svg.push(format_args!(
        r#"<circle cx="{}" cy="{}" r="3" fill="none" stroke="{colour}" stroke-width="1.5"/>"#,
        num(centre),
        num(y_of(stats.max)),
    ));
    svg.push(format_args!("</g>"));
}

fn mean_of(sorted: &[f64]) -> f64 {
    let count = sorted.len() as f64;
    let sum: f64 = sorted.iter().sum();
    if sum.is_finite() {
        sum / count
    } else {
        // The sum overflowed: average in parts instead.
        sorted.iter().map(|value| value / count).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))
    }

    fn series(label: &str, values: &[f64]) -> BoxSeries {
        BoxSeries {
            label: label.to_string(),
            values: values.to_vec(),
        }
    }

    fn sample_panels() -> Vec<Panel> {
        vec![
            Panel {
                title: "Position error".to_string(),
                y_label: "error (mm)".to_string(),
                groups: vec![
                    BoxGroup {
                        label: "lambda=0.1".to_string(),
                        series: vec![
                            series("ml", &[0.01, 0.02, 0.03, f64::NAN]),
                            series("paper", &[]),
                            series("rigid", &[f64::NAN, f64::INFINITY]),
                        ],
                        markers: vec![Marker {
                            label: "paper draw".to_string(),
                            value: 0.025,
                        }],
                    },
                    BoxGroup {
                        label: "lambda=1".to_string(),
                        series: vec![series("ml", &[0.04, 0.05, 0.06]), series("rigid", &[0.07, 0.08])],
                        markers: vec![Marker {
                            label: "nan".to_string(),
                            value: f64::NAN,
                        }],
                    },
                ],
            },
            Panel {
                title: "Angle error".to_string(),
                y_label: "error (deg)".to_string(),
                groups: vec![BoxGroup {
                    label: "lambda=0.1".to_string(),
                    series: vec![series("rigid", &[1e308, 1.7e308, -1e308])],
                    markers: vec![],
                }],
            },
        ]
    }

    /// Checks that every opened tag is closed in order.
    fn tags_balanced(svg: &str) -> bool {
        let mut open: Vec<String> = Vec::new();
        for chunk in svg.split('<').skip(1) {
            let Some((tag, _)) = chunk.split_once('>') else {
                return false;
            };
            if tag.starts_with('?') || tag.ends_with('/') {
                continue;
            }
            if let Some(name) = tag.strip_prefix('/') {
                if open.pop().as_deref() != Some(name) {
                    return false;
                }
            } else {
                open.push(tag.split_whitespace().next().unwrap_or("").to_string());
            }
        }
        open.is_empty()
    }

    #[test]
    fn percentile_is_type_7() {
        let sorted = [1.0, 2.0, 3.0, 4.0];
        assert!(close(percentile(&sorted, 25.0), 1.75));
        assert!(close(percentile(&sorted, 50.0), 2.5));
        assert!(close(percentile(&sorted, 75.0), 3.25));
        assert!(close(percentile(&sorted, 0.0), 1.0));
        assert!(close(percentile(&sorted, 100.0), 4.0));
        assert!(close(percentile(&sorted, 5.0), 1.15));
        assert!(close(percentile(&sorted, 150.0), 4.0));
        assert!(close(percentile(&sorted, -10.0), 1.0));
    }

    #[test]
    fn percentile_of_one_sample_and_of_none() {
        for p in [0.0, 5.0, 50.0, 95.0, 100.0] {
            assert!(close(percentile(&[7.0], p), 7.0));
        }
        assert!(percentile(&[], 50.0).is_nan());
        assert!(percentile(&[1.0, 2.0], f64::NAN).is_nan());
    }

    #[test]
    fn percentile_does_not_overflow() {
        let value = percentile(&[-f64::MAX, f64::MAX], 50.0);
        assert!(value.is_finite());
        assert!(value.abs() < 1e300);
    }

    #[test]
    fn box_stats_ignores_non_finite() {
        let values = [f64::NAN, 4.0, 1.0, f64::INFINITY, 3.0, f64::NEG_INFINITY, 2.0];
        let Some(stats) = box_stats(&values) else {
            panic!("finite samples present")
        };
        assert_eq!(stats.count, 4);
        assert!(close(stats.p5, 1.15));
        assert!(close(stats.q1, 1.75));
        assert!(close(stats.median, 2.5));
        assert!(close(stats.q3, 3.25));
        assert!(close(stats.p95, 3.85));
        assert!(close(stats.max, 4.0));
        assert!(close(stats.mean, 2.5));
    }

    #[test]
    fn box_stats_none_without_finite_samples() {
        assert_eq!(box_stats(&[]), None);
        assert_eq!(box_stats(&[f64::NAN, f64::INFINITY]), None);
    }

    #[test]
    fn box_stats_mean_survives_overflow() {
        let Some(stats) = box_stats(&[f64::MAX, f64::MAX]) else {
            panic!("finite samples present")
        };
        assert!(stats.mean.is_finite());
        assert!(close(stats.mean, f64::MAX));
    }

    #[test]
    fn nice_axis_rounds_up_to_1_2_2_5_5() {
        let cases = [
            (0.0, 1.0),
            (-3.0, 1.0),
            (f64::NAN, 1.0),
            (0.1, 0.1),
            (0.3, 0.5),
            (0.043, 0.05),
            (1.0, 1.0),
            (1.7, 2.0),
            (2.2, 2.5),
            (2.5, 2.5),
            (4.0, 5.0),
            (6.0, 10.0),
            (123.0, 200.0),
            (7e-6, 1e-5),
        ];
        for (largest, expected) in cases {
            let axis = nice_axis(largest);
            assert!(close(axis.max, expected), "{largest} -> {axis:?}, want {expected}");
            let ticks = tick_values(axis).len();
            assert!((4..=6).contains(&ticks), "{largest}: {ticks} ticks");
        }
        assert!(nice_axis(f64::MAX).max.is_finite());
        assert!(nice_axis(f64::MIN_POSITIVE / 1e10).max > 0.0);
    }

    #[test]
    fn tick_labels_are_compact() {
        let axis = nice_axis(0.2);
        let labels: Vec<String> = tick_values(axis)
            .iter()
            .map(|tick| tick_label(*tick, axis.step))
            .collect();
        assert_eq!(labels, ["0", "0.05", "0.1", "0.15", "0.2"]);
        let axis = nice_axis(2.5);
        let labels: Vec<String> = tick_values(axis)
            .iter()
            .map(|tick| tick_label(*tick, axis.step))
            .collect();
        assert_eq!(labels, ["0", "0.5", "1", "1.5", "2", "2.5"]);
        let axis = nice_axis(7e-6);
        let labels: Vec<String> = tick_values(axis)
            .iter()
            .map(|tick| tick_label(*tick, axis.step))
            .collect();
        assert_eq!(labels, ["0", "2e-6", "4e-6", "6e-6", "8e-6", "1e-5"]);
    }

    #[test]
    fn coordinates_have_at_most_two_decimals() {
        assert_eq!(num(1.23456), "1.23");
        assert_eq!(num(2.0), "2");
        assert_eq!(num(-0.001), "0");
        assert_eq!(num(f64::NAN), "0");
    }

    #[test]
    fn svg_contains_title_and_escapes_text() {
        let svg = box_plots_svg("Errors <a> & \"b\"", "FAST MODE: not simulated", &sample_panels());
        assert!(svg.contains("Errors &lt;a&gt; &amp; &quot;b&quot;"));
        assert!(!svg.contains("<a>"));
        assert!(svg.contains("FAST MODE: not simulated"));
        assert!(svg.contains(r#"<svg xmlns="http://www.w3.org/2000/svg""#));
        assert!(svg.contains("Position error") && svg.contains("error (deg)") && svg.contains("lambda=1"));
        assert!(tags_balanced(&svg));
    }

    #[test]
    fn svg_has_one_box_per_drawable_series() {
        let svg = box_plots_svg("t", "", &sample_panels());
        assert_eq!(svg.matches(r#"class="box""#).count(), 4);
        assert_eq!(svg.matches(r#"class="marker""#).count(), 1);
        assert!(svg.contains("n=2"), "smallest count of the second group");
        assert!(svg.contains("n=3"), "only ml is drawn in the first group");
    }

    #[test]
    fn svg_colours_series_consistently() {
        let svg = box_plots_svg("t", "", &sample_panels());
        // ml first, rigid second in order of appearance; "paper" has no samples and no legend entry.
        assert_eq!(
            svg.matches(&format!(r#"fill="{}" fill-opacity="0.35""#, PALETTE[0]))
                .count(),
            2
        );
        assert_eq!(
            svg.matches(&format!(r#"fill="{}" fill-opacity="0.35""#, PALETTE[1]))
                .count(),
            2
        );
        assert!(!svg.contains(">paper<"));
    }

    #[test]
    fn svg_has_no_non_finite_numbers() {
        let svg = box_plots_svg("t", "", &sample_panels());
        assert!(!svg.contains("NaN"));
        assert!(!svg.to_lowercase().contains("inf"));
    }

    #[test]
    fn svg_is_deterministic() {
        let panels = sample_panels();
        assert_eq!(box_plots_svg("t", "s", &panels), box_plots_svg("t", "s", &panels));
    }

    #[test]
    fn svg_handles_empty_input() {
        let empty = box_plots_svg("", "", &[]);
        assert!(tags_balanced(&empty));
        let panels = vec![
            Panel {
                title: "no groups".to_string(),
                y_label: String::new(),
                groups: vec![],
            },
            Panel {
                title: "zeros".to_string(),
                y_label: "m".to_string(),
                groups: vec![
                    BoxGroup {
                        label: "empty".to_string(),
                        series: vec![],
                        markers: vec![],
                    },
                    BoxGroup {
                        label: "zero".to_string(),
                        series: vec![series("ml", &[0.0, 0.0])],
                        markers: vec![],
                    },
                ],
            },
        ];
        let svg = box_plots_svg("t", "", &panels);
        assert!(tags_balanced(&svg));
        assert!(svg.contains(">1</text>"), "all-zero panel gets axis max 1");
        assert!(svg.contains("n=0"));
        assert!(!svg.contains("NaN"));
    }

    #[test]
    fn escape_drops_invalid_xml_characters() {
        assert_eq!(escape("a\u{0}b\u{1b}c\nd"), "abc d");
    }
}
