//! Colours the recording draws with, by role.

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
