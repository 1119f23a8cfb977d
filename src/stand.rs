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
    /// Every seat point in a world or base frame is computed here.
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
}
