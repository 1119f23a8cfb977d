//! The `[[contacts]]` tables: the planned stand poses, cups and needle tilts.

use super::*;

/// `[[contacts]]`: one planned touch.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactFile {
    /// Which robot.
    pub robot: String,
    /// `rod` or `slide`.
    pub cup: crate::stand::CupName,
    /// Table position, m.
    pub slide_m: f64,
    /// Rod angle, rad (rod cup).
    pub rod_angle_rad: Option<f64>,
    /// Rod angle, degrees (rod cup).
    pub rod_angle_deg: Option<f64>,
    /// Rod length, m (rod cup).
    pub rod_length_m: Option<f64>,
    /// The needle tilted from the cup axis, degrees: `[about x, about y]` of
    /// the stand frame, applied as `Ry(y)·Rx(x)` (default `[0, 0]`: along the
    /// axis). The ball seats where it would untilted; tilted contacts pose the
    /// wrist differently, which tells wrist parameters apart (`--calibrate`).
    #[serde(default)]
    pub needle_tilt_deg: [f64; 2],
}

/// A planned contact of a validated scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedContact {
    /// Index into [`Scene::robots`].
    pub robot: usize,
    /// The cup and the stand pose to drive to.
    pub reading: CupReading,
    /// The needle's tilt from the cup axis, rad: `[about x, about y]` of the
    /// stand frame (`Ry(y)·Rx(x)`).
    pub needle_tilt_rad: [f64; 2],
}

/// A tilt `[about x, about y]` (rad) of the stand frame as `Ry(y)·Rx(x)`:
/// the convention of the pivot's and the needle's tilts.
pub fn tilt_rotation([about_x, about_y]: [f64; 2]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(0.0, about_y, 0.0) * UnitQuaternion::from_euler_angles(about_x, 0.0, 0.0)
}

/// The largest needle tilt from the cup axis a contact may plan, degrees.
pub const MAX_NEEDLE_TILT_DEG: f64 = 30.0;

pub(super) fn validate_contact(
    at: &Located,
    i: usize,
    contact: &ContactFile,
    robots: &[SceneRobot],
    stand: &ValidStand,
    ranges: PlanRanges,
) -> Result<PlannedContact> {
    let strict = ranges == PlanRanges::Check;
    let key = |k: &str| format!("contacts[{i}].{k}");
    let name = contact.robot.as_str();
    let robot = robots
        .iter()
        .position(|r| r.name == name)
        .ok_or_else(|| at.err(key("robot"), format!("unknown robot '{name}'")))?;
    let slide_m = contact.slide_m;
    at.within(&key("slide_m"), slide_m, -MAX_DISTANCE_M, MAX_DISTANCE_M, " m")?;
    let in_range = |value: f64, range: [f64; 2]| value >= range[0] && value <= range[1];
    if strict && !in_range(slide_m, stand.rail_travel_m) {
        return Err(at.err(
            key("slide_m"),
            format!(
                "{slide_m} m is outside the rail travel [{}, {}]",
                stand.rail_travel_m[0], stand.rail_travel_m[1]
            ),
        ));
    }
    let reading = match contact.cup {
        crate::stand::CupName::Slide => {
            if contact.rod_angle_rad.is_some() || contact.rod_angle_deg.is_some() || contact.rod_length_m.is_some() {
                return Err(at.err(key("cup"), "the slide cup takes no rod angle or length"));
            }
            CupReading::Slide { slide_m }
        }
        crate::stand::CupName::Rod => rod_reading(at, i, contact, stand, strict)?,
    };
    check_needle_tilt(at, i, contact, robots[robot].nominal.chain.dof())?;
    Ok(PlannedContact {
        robot,
        reading,
        needle_tilt_rad: contact.needle_tilt_deg.map(f64::to_radians),
    })
}

/// A rod-cup contact's reading: exactly one of its rod angles, its rod
/// length, each in its bounds and, `strict`, in the stand's ranges.
fn rod_reading(at: &Located, i: usize, contact: &ContactFile, stand: &ValidStand, strict: bool) -> Result<CupReading> {
    let key = |k: &str| format!("contacts[{i}].{k}");
    let in_range = |value: f64, range: [f64; 2]| value >= range[0] && value <= range[1];
    let slide_m = contact.slide_m;
    let rod_angle_rad = match (contact.rod_angle_rad, contact.rod_angle_deg) {
        (Some(rad), None) => rad,
        (None, Some(deg)) => deg.to_radians(),
        _ => {
            return Err(at.err(
                key("rod_angle_rad"),
                "the rod cup needs exactly one of rod_angle_rad, rod_angle_deg",
            ));
        }
    };
    let rod_length_m = contact
        .rod_length_m
        .ok_or_else(|| at.err(key("rod_length_m"), "required for the rod cup"))?;
    at.within(
        &key("rod_angle_rad"),
        rod_angle_rad,
        -MAX_ROD_ANGLE_RAD,
        MAX_ROD_ANGLE_RAD,
        " rad",
    )?;
    at.within(&key("rod_length_m"), rod_length_m, 0.0, 100.0, " m")?;
    if strict && !in_range(rod_angle_rad, stand.rod_angle_range_rad) {
        return Err(at.err(
            key("rod_angle_rad"),
            format!("{rod_angle_rad} rad is outside the rod angle range"),
        ));
    }
    if strict && !in_range(rod_length_m, stand.rod_length_range_m) {
        return Err(at.err(
            key("rod_length_m"),
            format!(
                "{rod_length_m} m is outside the rod length range [{}, {}]",
                stand.rod_length_range_m[0], stand.rod_length_range_m[1]
            ),
        ));
    }
    Ok(CupReading::Rod {
        slide_m,
        rod_angle_rad,
        rod_length_m,
    })
}

/// `contacts[i].needle_tilt_deg`: each tilt in its bound, and a tilt only
/// for a robot of 6 or more axes (`axes`).
fn check_needle_tilt(at: &Located, i: usize, contact: &ContactFile, axes: usize) -> Result<()> {
    let key = |k: &str| format!("contacts[{i}].{k}");
    for (axis, tilt_deg) in ["x", "y"].iter().zip(contact.needle_tilt_deg) {
        at.within(
            &format!("{} (about {axis})", key("needle_tilt_deg")),
            tilt_deg,
            -MAX_NEEDLE_TILT_DEG,
            MAX_NEEDLE_TILT_DEG,
            "°",
        )?;
    }
    if contact.needle_tilt_deg != [0.0, 0.0] && axes < 6 {
        return Err(at.err(
            key("needle_tilt_deg"),
            format!(
                "robot '{}' has {axes} axes and holds its needle vertical: a needle tilt needs 6 or more",
                crate::names::text_escape(&contact.robot)
            ),
        ));
    }
    Ok(())
}
