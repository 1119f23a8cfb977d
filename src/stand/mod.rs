//! The stand model (docs/model.md section 3): the seat points of the two cups in
//! the stand frame S as functions of the stand's sensor readings, and their
//! derivatives for uncertainty propagation.
//!
//! Frame S: origin on the pivot axis at `slide_m = 0`, at the height of the
//! seat points; x along the rail towards increasing `slide_m`; z along the
//! pivot axis; `rod_angle_rad` about +z, 0 along +x.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::pose::Pose;

pub mod compliance;

/// The as-built offsets of a stand; all zero is the paper's idealisation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StandGeometry {
    /// Slide cup seat point relative to the pivot axis point at the table, m (default 0).
    #[serde(default)]
    pub slide_cup_m: [f64; 3],
    /// Rod pivot relative to the pivot axis point at the table, m (default 0).
    #[serde(default)]
    pub rod_pivot_m: [f64; 3],
    /// Height of the rod cup seat point above the rod axis, m (default 0).
    #[serde(default)]
    pub rod_cup_rise_m: f64,
}

/// The cup a contact touched, by name (a readings file's and a scene's `cup`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CupName {
    /// The cup at the rod tip.
    Rod,
    /// The cup on the sliding table.
    Slide,
}

/// Which cup a needle touched, with the stand readings that locate it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CupReading {
    /// The cup on the sliding table.
    Slide {
        /// Laser reading of the table position along the rail, m.
        slide_m: f64,
    },
    /// The cup at the tip of the telescopic rod.
    Rod {
        /// Laser reading of the table position along the rail, m.
        slide_m: f64,
        /// Pivot angle about +z, rad, 0 along the rail.
        rod_angle_rad: f64,
        /// Rod length from the pivot to the cup axis, m.
        rod_length_m: f64,
    },
}

impl CupReading {
    /// The table position, m.
    pub fn slide_m(&self) -> f64 {
        match *self {
            CupReading::Slide { slide_m } | CupReading::Rod { slide_m, .. } => slide_m,
        }
    }

    /// The same cup at stand coordinates `[slide_m, rod_angle_rad, rod_length_m]`
    /// (the slide cup takes only the slide).
    pub fn at_coordinates(&self, coordinates: [f64; 3]) -> CupReading {
        match self {
            CupReading::Slide { .. } => CupReading::Slide {
                slide_m: coordinates[0],
            },
            CupReading::Rod { .. } => CupReading::Rod {
                slide_m: coordinates[0],
                rod_angle_rad: coordinates[1],
                rod_length_m: coordinates[2],
            },
        }
    }

    /// The cup's name as in the readings file.
    pub fn cup_name(&self) -> &'static str {
        match self {
            CupReading::Slide { .. } => "slide",
            CupReading::Rod { .. } => "rod",
        }
    }
}

/// 1σ of the stand's sensors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandSigma {
    /// Laser range finder, m.
    pub slide_m: f64,
    /// Angle sensor, rad.
    pub rod_angle_rad: f64,
    /// Displacement sensor, m.
    pub rod_length_m: f64,
}

impl StandGeometry {
    /// The seat point of the touched cup in the stand frame, m.
    pub fn seat_point(&self, reading: &CupReading) -> Vector3<f64> {
        self.seat_point_with_pivot(reading, None)
    }

    /// The seat point in another frame, m: `frame_from_stand` applied to
    /// [`Self::seat_point_with_pivot`] (`pivot_tilt` `None`: the pivot vertical).
    /// Every nominal seat point in a world or base frame is computed here
    /// (the as-built one: `Scene::physical_seat_point_in`).
    pub fn seat_point_in(
        &self,
        frame_from_stand: &Pose,
        reading: &CupReading,
        pivot_tilt: Option<&UnitQuaternion<f64>>,
    ) -> Vector3<f64> {
        frame_from_stand
            .transform_point(&self.seat_point_with_pivot(reading, pivot_tilt).into())
            .coords
    }

    /// [`Self::seat_point`] with the pivot axis turned by `pivot_tilt` from
    /// the stand's z (`None`: vertical): the rod and its cup turn in the
    /// tilted plane.
    pub fn seat_point_with_pivot(
        &self,
        reading: &CupReading,
        pivot_tilt: Option<&UnitQuaternion<f64>>,
    ) -> Vector3<f64> {
        match *reading {
            CupReading::Slide { slide_m } => Vector3::new(slide_m, 0.0, 0.0) + Vector3::from(self.slide_cup_m),
            CupReading::Rod {
                slide_m,
                rod_angle_rad,
                rod_length_m,
            } => {
                let (sin, cos) = rod_angle_rad.sin_cos();
                let arm = Vector3::new(rod_length_m * cos, rod_length_m * sin, self.rod_cup_rise_m);
                Vector3::new(slide_m, 0.0, 0.0)
                    + Vector3::from(self.rod_pivot_m)
                    + pivot_tilt.map_or(arm, |tilt| tilt * arm)
            }
        }
    }

    /// `∂seat_point/∂(slide_m, rod_angle_rad, rod_length_m)`, columns in that
    /// order; the last two columns are zero for the slide cup.
    pub fn seat_point_jacobian(&self, reading: &CupReading) -> Matrix3<f64> {
        match *reading {
            CupReading::Slide { .. } => Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
            CupReading::Rod {
                rod_angle_rad,
                rod_length_m,
                ..
            } => {
                let (sin, cos) = rod_angle_rad.sin_cos();
                Matrix3::new(
                    1.0,
                    -rod_length_m * sin,
                    cos,
                    0.0,
                    rod_length_m * cos,
                    sin,
                    0.0,
                    0.0,
                    0.0,
                )
            }
        }
    }

    /// Covariance of the seat point in the stand frame from the sensor noise, m².
    pub fn seat_point_covariance(&self, reading: &CupReading, sigma: &StandSigma) -> Matrix3<f64> {
        let jacobian = self.seat_point_jacobian(reading);
        let variances = Matrix3::from_diagonal(&Vector3::new(
            sigma.slide_m.powi(2),
            sigma.rod_angle_rad.powi(2),
            sigma.rod_length_m.powi(2),
        ));
        jacobian * variances * jacobian.transpose()
    }

    /// True when all offsets are zero (the paper's idealised stand).
    pub fn is_idealised(&self) -> bool {
        self.slide_cup_m == [0.0; 3] && self.rod_pivot_m == [0.0; 3] && self.rod_cup_rise_m == 0.0
    }
}

/// A rail bent in a shallow parabolic bow, its straightness error: the
/// table's deviation from the straight line between the travel ends is
/// `bow · 4u(1 − u)` (`u` the fraction of the travel), zero at both ends and
/// `bow` at mid-travel, and the table turns with the rail's slope (yaw for
/// the lateral bow, pitch for the vertical one).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RailBow {
    /// Deviation at mid-travel, m: `[lateral (+y), vertical (+z)]` of the stand frame.
    pub bow_m: [f64; 2],
    /// Rail travel `[min, max]` of the slide, m (min < max).
    pub travel_m: [f64; 2],
}

impl RailBow {
    /// A straight rail: no deviation anywhere.
    pub fn is_straight(&self) -> bool {
        self.bow_m == [0.0; 2]
    }

    /// The table's deviation from the straight rail at slide `slide_m`:
    /// its offset `[0, lateral, vertical]` (m) and its rotation
    /// `Rz(yaw)·Ry(pitch)` (the rail's tangent), both in the stand frame.
    pub fn table_deviation(&self, slide_m: f64) -> (Vector3<f64>, UnitQuaternion<f64>) {
        let [start_m, end_m] = self.travel_m;
        let span_m = end_m - start_m;
        let fraction = (slide_m - start_m) / span_m;
        let shape = 4.0 * fraction * (1.0 - fraction);
        // d(shape)/d(slide), 1/m.
        let slope_per_m = 4.0 * (1.0 - 2.0 * fraction) / span_m;
        let [lateral_m, vertical_m] = self.bow_m;
        let yaw_rad = (lateral_m * slope_per_m).atan();
        // A rail rising along +x turns the table's x towards +z: a negative turn about y.
        let pitch_rad = -(vertical_m * slope_per_m).atan();
        (
            Vector3::new(0.0, lateral_m * shape, vertical_m * shape),
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rad)
                * UnitQuaternion::from_euler_angles(0.0, pitch_rad, 0.0),
        )
    }

    /// A point fixed to the table, given where it would be on a straight
    /// rail at slide `slide_m` (stand frame, m), moved to where the bowed
    /// rail carries it.
    pub fn carry(&self, slide_m: f64, on_straight_rail: Vector3<f64>) -> Vector3<f64> {
        if self.is_straight() {
            return on_straight_rail;
        }
        let (offset, rotation) = self.table_deviation(slide_m);
        let table_origin = Vector3::new(slide_m, 0.0, 0.0);
        table_origin + offset + rotation * (on_straight_rail - table_origin)
    }
}

/// The stand as built as a chain of bodies, each pose in the stand frame
/// at physical coordinates: the table on the (bowed) rail, the pivot arm
/// on the table (tilted as built), the rod on the pivot arm, and each cup's
/// seat in its body. The one stand chain: the as-built seat point
/// (`Scene::physical_seat_point_in`) and the physics' stand bodies and
/// joints (`twin::world`) both take their poses from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandChain {
    /// The as-built offsets.
    pub geometry: StandGeometry,
    /// The pivot axis's tilt from the stand's z.
    pub pivot_tilt: UnitQuaternion<f64>,
    /// The rail's bow.
    pub rail_bow: RailBow,
}

impl StandChain {
    /// Where the rail guides the table at slide `slide_m`: `(offset, turn)`
    /// with `stand_from_table = offset · T(slide, 0, 0) · turn` (both
    /// identity on a straight rail).
    pub fn rail_guide(&self, slide_m: f64) -> (Pose, Pose) {
        if self.rail_bow.is_straight() {
            return (Pose::identity(), Pose::identity());
        }
        let (offset, turn) = self.rail_bow.table_deviation(slide_m);
        (
            Pose::from_parts(offset.into(), UnitQuaternion::identity()),
            Pose::from_parts(nalgebra::Translation3::identity(), turn),
        )
    }

    /// The table's pose at slide `slide_m`.
    pub fn stand_from_table(&self, slide_m: f64) -> Pose {
        let (offset, turn) = self.rail_guide(slide_m);
        offset * nalgebra::Translation3::new(slide_m, 0.0, 0.0) * turn
    }

    /// The pivot joint's frame on the table: at the rod pivot, z along the
    /// (tilted) pivot axis; the pivot arm turns about its z.
    pub fn table_from_pivot_axis(&self) -> Pose {
        nalgebra::Translation3::from(Vector3::from(self.geometry.rod_pivot_m)) * self.pivot_tilt
    }

    /// The pivot arm's pose on the table at rod angle `rod_angle_rad`.
    pub fn table_from_pivot(&self, rod_angle_rad: f64) -> Pose {
        self.table_from_pivot_axis() * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rod_angle_rad)
    }

    /// The rod's pose on the pivot arm at rod length `rod_length_m` (out along the arm's x).
    pub fn pivot_from_rod(rod_length_m: f64) -> Pose {
        Pose::translation(rod_length_m, 0.0, 0.0)
    }

    /// The slide cup's seat point in the table's frame, m.
    pub fn slide_seat_in_table(&self) -> Vector3<f64> {
        Vector3::from(self.geometry.slide_cup_m)
    }

    /// The rod cup's seat point in the rod's frame, m.
    pub fn rod_seat_in_rod(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.geometry.rod_cup_rise_m)
    }

    /// Where the locked stand's compliant parts are at physical coordinates
    /// `[slide, angle, length]`, stand frame (see
    /// [`compliance::StandCompliance::cup_motions`]), with gravity
    /// `gravity_m_per_s2` in that frame.
    pub fn points(&self, physical: [f64; 3], gravity_m_per_s2: Vector3<f64>) -> compliance::StandPoints {
        let [slide_m, rod_angle_rad, rod_length_m] = physical;
        let stand_from_table = self.stand_from_table(slide_m);
        let stand_from_pivot = stand_from_table * self.table_from_pivot(rod_angle_rad);
        compliance::StandPoints {
            carriage_m: stand_from_table.translation.vector,
            pivot_m: stand_from_pivot.translation.vector,
            pivot_axis: nalgebra::Unit::new_normalize(stand_from_pivot.rotation * Vector3::z()),
            stand_z: nalgebra::Unit::new_normalize(stand_from_table.rotation * Vector3::z()),
            seats_m: [
                self.seat_point(&CupReading::Slide { slide_m }),
                self.seat_point(&CupReading::Rod {
                    slide_m,
                    rod_angle_rad,
                    rod_length_m,
                }),
            ],
            gravity_m_per_s2,
        }
    }

    /// The seat point of the touched cup at physical coordinates, stand frame, m.
    pub fn seat_point(&self, physical: &CupReading) -> Vector3<f64> {
        let stand_from_table = self.stand_from_table(physical.slide_m());
        let seat = match *physical {
            CupReading::Slide { .. } => stand_from_table.transform_point(&self.slide_seat_in_table().into()),
            CupReading::Rod {
                rod_angle_rad,
                rod_length_m,
                ..
            } => (stand_from_table * self.table_from_pivot(rod_angle_rad) * Self::pivot_from_rod(rod_length_m))
                .transform_point(&self.rod_seat_in_rod().into()),
        };
        seat.coords
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn built_stand() -> StandGeometry {
        StandGeometry {
            slide_cup_m: [0.05, -0.02, 0.01],
            rod_pivot_m: [0.0, 0.03, -0.04],
            rod_cup_rise_m: 0.015,
        }
    }

    #[test]
    fn seat_points_follow_the_model() {
        let stand = built_stand();
        let rod = CupReading::Rod {
            slide_m: 1.0,
            rod_angle_rad: std::f64::consts::FRAC_PI_2,
            rod_length_m: 2.0,
        };
        let p = stand.seat_point(&rod);
        assert!((p - Vector3::new(1.0, 2.03, -0.025)).norm() < 1e-12);
        let slide = CupReading::Slide { slide_m: -0.5 };
        assert!((stand.seat_point(&slide) - Vector3::new(-0.45, -0.02, 0.01)).norm() < 1e-15);
    }

    #[test]
    fn seat_point_jacobian_matches_finite_differences() {
        let stand = built_stand();
        let (s, a, l) = (0.7, -0.9, 3.2);
        let at = |s: f64, a: f64, l: f64| {
            stand.seat_point(&CupReading::Rod {
                slide_m: s,
                rod_angle_rad: a,
                rod_length_m: l,
            })
        };
        let jacobian = stand.seat_point_jacobian(&CupReading::Rod {
            slide_m: s,
            rod_angle_rad: a,
            rod_length_m: l,
        });
        let h = 1e-6;
        let columns = [
            (at(s + h, a, l) - at(s - h, a, l)) / (2.0 * h),
            (at(s, a + h, l) - at(s, a - h, l)) / (2.0 * h),
            (at(s, a, l + h) - at(s, a, l - h)) / (2.0 * h),
        ];
        for (c, numeric) in columns.iter().enumerate() {
            assert!((jacobian.column(c) - numeric).norm() < 1e-8, "column {c}");
        }
    }

    #[test]
    fn a_bowed_rail_deviates_by_its_bow_at_mid_travel_and_not_at_the_ends() {
        let bow = RailBow {
            bow_m: [2e-4, -1e-4],
            travel_m: [-0.5, 1.5],
        };
        for end in [-0.5, 1.5] {
            let (offset, rotation) = bow.table_deviation(end);
            assert!(offset.norm() < 1e-18, "{offset}");
            // At the ends the table is turned by the slope 4·bow/span.
            assert!((rotation.angle() - (2e-4f64.hypot(1e-4) * 4.0 / 2.0)).abs() < 1e-9);
        }
        let (offset, rotation) = bow.table_deviation(0.5);
        assert!((offset - Vector3::new(0.0, 2e-4, -1e-4)).norm() < 1e-15);
        assert!(rotation.angle() < 1e-15);
    }

    #[test]
    fn a_bowed_rail_turns_the_table_along_its_tangent() {
        let bow = RailBow {
            bow_m: [3e-4, 5e-4],
            travel_m: [0.0, 2.0],
        };
        for slide in [0.1, 0.7, 1.3, 1.9] {
            let h = 1e-6;
            let tangent = (bow.table_deviation(slide + h).0 - bow.table_deviation(slide - h).0) / (2.0 * h);
            let along = Vector3::new(1.0, tangent.y, tangent.z).normalize();
            let table_x = bow.table_deviation(slide).1 * Vector3::x();
            assert!((table_x - along).norm() < 1e-9, "{slide}: {table_x} against {along}");
        }
        // A point on the table's axis at the origin follows the table's origin.
        let carried = bow.carry(0.5, Vector3::new(0.5, 0.0, 0.0));
        assert!((carried - Vector3::new(0.5, 3e-4 * 0.75, 5e-4 * 0.75)).norm() < 1e-15);
        let straight = RailBow {
            bow_m: [0.0; 2],
            travel_m: [0.0, 2.0],
        };
        assert_eq!(
            straight.carry(0.5, Vector3::new(0.6, 0.1, 0.2)),
            Vector3::new(0.6, 0.1, 0.2)
        );
    }

    #[test]
    fn the_stand_chain_puts_the_seats_where_the_offsets_say() {
        // The chain of body poses against the seat point composed from the
        // offsets (the straight-rail formula, then carried by the bow).
        let chain = StandChain {
            geometry: built_stand(),
            pivot_tilt: UnitQuaternion::from_euler_angles(0.004, -0.003, 0.0),
            rail_bow: RailBow {
                bow_m: [0.002, -0.001],
                travel_m: [-1.0, 2.0],
            },
        };
        for (slide_m, rod_angle_rad, rod_length_m) in [(-0.7, 0.3, 0.4), (0.2, -2.5, 1.7), (1.9, 3.0, 0.25)] {
            for reading in [
                CupReading::Slide { slide_m },
                CupReading::Rod {
                    slide_m,
                    rod_angle_rad,
                    rod_length_m,
                },
            ] {
                let straight = chain.geometry.seat_point_with_pivot(&reading, Some(&chain.pivot_tilt));
                let expected = chain.rail_bow.carry(slide_m, straight);
                let seat = chain.seat_point(&reading);
                assert!((seat - expected).norm() < 1e-14, "{reading:?}: {seat} {expected}");
            }
        }
    }
}
