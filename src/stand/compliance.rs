//! The locked stand's compliance as built: where the press moves the cups.
//!
//! Three parts bend or tilt under the loads on the cups, each linear and
//! small (superposed to first order):
//! - the telescopic rod, a cantilever from the pivot point to the rod
//!   cup's seat (length `L`), bending in both planes (`EI`) and twisting
//!   (`GJ`) under the rod cup's load and its own weight;
//! - the pivot bearing, tilting the rod about the axes across the pivot
//!   axis under the moment of the rod's loads about the pivot point;
//! - the table on its carriage, tilting both cups about the axes across the
//!   stand's vertical under the moment of every load about the carriage.
//!
//! The twin moves the cups by [`StandCompliance::cup_motions`] under the
//! contact forces its physics produces; the budget under the press force
//! along the cup axis. The sensors read the locked coordinates: they never
//! see the bending.

use nalgebra::{Unit, Vector3};

/// The telescopic rod's section stiffness and mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodCompliance {
    /// Bending stiffness EI, both planes, N·m².
    pub bending_n_m2: f64,
    /// Torsional stiffness GJ, N·m² (EI/(1 + ν), ν = 0.33, for a round section).
    pub torsion_n_m2: f64,
    /// Mass per length, kg/m (0: weightless).
    pub mass_per_length_kg_per_m: f64,
}

/// The stand's compliant parts; `None` is rigid.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StandCompliance {
    /// The telescopic rod.
    pub rod: Option<RodCompliance>,
    /// The pivot bearing's tilt stiffness about each axis across the pivot axis, N·m/rad.
    pub pivot_tilt_n_m_per_rad: Option<f64>,
    /// The table's tilt stiffness on its carriage about each axis across the stand's z, N·m/rad.
    pub table_tilt_n_m_per_rad: Option<f64>,
}

/// Where the locked stand's parts are, in one frame (the world for the
/// twin, the stand frame for the budget), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandPoints {
    /// The table's tilt centre on its carriage (on the rail at the slide).
    pub carriage_m: Vector3<f64>,
    /// The rod's root: the pivot axis at the rod's height.
    pub pivot_m: Vector3<f64>,
    /// The pivot axis.
    pub pivot_axis: Unit<Vector3<f64>>,
    /// The stand's z (the table tilts about the axes across it).
    pub stand_z: Unit<Vector3<f64>>,
    /// The seat points of the slide cup and the rod cup.
    pub seats_m: [Vector3<f64>; 2],
    /// Gravity, m/s² (the rod's own weight).
    pub gravity_m_per_s2: Vector3<f64>,
}

impl StandPoints {
    /// The same points in another frame: `frame_from_this` applied.
    pub fn transformed(&self, frame_from_this: &crate::pose::Pose) -> StandPoints {
        let point = |p: &Vector3<f64>| frame_from_this.transform_point(&(*p).into()).coords;
        let axis = |a: &Unit<Vector3<f64>>| Unit::new_normalize(frame_from_this.rotation * a.into_inner());
        StandPoints {
            carriage_m: point(&self.carriage_m),
            pivot_m: point(&self.pivot_m),
            pivot_axis: axis(&self.pivot_axis),
            stand_z: axis(&self.stand_z),
            seats_m: self.seats_m.map(|seat| point(&seat)),
            gravity_m_per_s2: frame_from_this.rotation * self.gravity_m_per_s2,
        }
    }
}

/// A force on a cup, N, acting at a point, m (the needle ball's centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CupLoad {
    /// The force on the cup.
    pub force_n: Vector3<f64>,
    /// Where it acts.
    pub at_m: Vector3<f64>,
}

impl CupLoad {
    /// No load.
    pub const NONE: CupLoad = CupLoad {
        force_n: Vector3::new(0.0, 0.0, 0.0),
        at_m: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// A small rigid motion of a cup: it turns by `turn_rad` (axis × angle)
/// about its seat point, which moves by `shift_m`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CupMotion {
    /// The seat point's displacement, m.
    pub shift_m: Vector3<f64>,
    /// The cup's rotation, rad (axis × angle, small).
    pub turn_rad: Vector3<f64>,
}

impl CupMotion {
    fn add(self, other: CupMotion) -> CupMotion {
        CupMotion {
            shift_m: self.shift_m + other.shift_m,
            turn_rad: self.turn_rad + other.turn_rad,
        }
    }

    /// The motion of a rigid body turning by `turn_rad` about `centre_m`, at `point_m`.
    fn of_tilt(turn_rad: Vector3<f64>, centre_m: &Vector3<f64>, point_m: &Vector3<f64>) -> CupMotion {
        CupMotion {
            shift_m: turn_rad.cross(&(point_m - centre_m)),
            turn_rad,
        }
    }
}

/// The part of `v` across `axis`.
fn across(v: Vector3<f64>, axis: &Unit<Vector3<f64>>) -> Vector3<f64> {
    v - axis.into_inner() * axis.dot(&v)
}

impl StandCompliance {
    /// Whether every part is rigid (the twin then holds the cups on fixed bodies).
    pub fn is_rigid(&self) -> bool {
        self.rod.is_none() && self.pivot_tilt_n_m_per_rad.is_none() && self.table_tilt_n_m_per_rad.is_none()
    }

    /// The rod's own weight per length, N/m, in the frame of `points`.
    fn rod_weight_n_per_m(&self, points: &StandPoints) -> Vector3<f64> {
        self.rod.map_or(Vector3::zeros(), |rod| {
            points.gravity_m_per_s2 * rod.mass_per_length_kg_per_m
        })
    }

    /// How far the loads on the slide cup and the rod cup (`loads`, in
    /// that order) and the rod's own weight move each cup: the rod's
    /// bending and torsion (rod cup), the pivot bearing's tilt (rod cup)
    /// and the table's tilt (both).
    pub fn cup_motions(&self, points: &StandPoints, loads: &[CupLoad; 2]) -> [CupMotion; 2] {
        let [slide_seat, rod_seat] = points.seats_m;
        let [slide_load, rod_load] = loads;
        let span = rod_seat - points.pivot_m;
        let length_m = span.norm();
        let weight_n_per_m = self.rod_weight_n_per_m(points);
        let mut motions = [CupMotion::default(); 2];
        if let (Some(rod), Some(along)) = (self.rod, Unit::try_new(span, 1e-9)) {
            motions[1] = motions[1].add(rod_tip_motion(
                &rod,
                length_m,
                &along,
                rod_load,
                &rod_seat,
                weight_n_per_m,
            ));
        }
        // The rod's loads about the pivot point, and every load about the carriage.
        let weight_at_middle = CupLoad {
            force_n: weight_n_per_m * length_m,
            at_m: points.pivot_m + span / 2.0,
        };
        let moment_about = |centre: &Vector3<f64>, loads: &[&CupLoad]| -> Vector3<f64> {
            loads.iter().map(|l| (l.at_m - centre).cross(&l.force_n)).sum()
        };
        if let Some(stiffness) = self.pivot_tilt_n_m_per_rad {
            let moment = moment_about(&points.pivot_m, &[rod_load, &weight_at_middle]);
            let tilt = across(moment, &points.pivot_axis) / stiffness;
            motions[1] = motions[1].add(CupMotion::of_tilt(tilt, &points.pivot_m, &rod_seat));
        }
        if let Some(stiffness) = self.table_tilt_n_m_per_rad {
            let moment = moment_about(&points.carriage_m, &[slide_load, rod_load, &weight_at_middle]);
            let tilt = across(moment, &points.stand_z) / stiffness;
            for (motion, seat) in motions.iter_mut().zip([slide_seat, rod_seat]) {
                *motion = motion.add(CupMotion::of_tilt(tilt, &points.carriage_m, &seat));
            }
        }
        motions
    }
}

/// A cantilever's tip motion (Euler-Bernoulli, small deflections) under a
/// load at its tip and its own weight: a tip force `F⊥` bends it by
/// `F⊥·L³/(3EI)` and turns the tip by `L²/(2EI)·(x × F⊥)`; a tip moment `M⊥`
/// by `L²/(2EI)·(M⊥ × x)` and `M⊥·L/EI`; a twist `Mx` by `Mx·L/GJ`; a
/// distributed weight `w⊥` by `w⊥·L⁴/(8EI)` and `L³/(6EI)·(x × w⊥)`.
fn rod_tip_motion(
    rod: &RodCompliance,
    length_m: f64,
    along: &Unit<Vector3<f64>>,
    load: &CupLoad,
    tip_m: &Vector3<f64>,
    weight_n_per_m: Vector3<f64>,
) -> CupMotion {
    let (l, ei) = (length_m, rod.bending_n_m2);
    let x = along.into_inner();
    let force = across(load.force_n, along);
    let moment_at_tip = (load.at_m - tip_m).cross(&load.force_n);
    let bending_moment = across(moment_at_tip, along);
    let twist = x * x.dot(&moment_at_tip);
    let weight = across(weight_n_per_m, along);
    CupMotion {
        shift_m: force * l.powi(3) / (3.0 * ei)
            + bending_moment.cross(&x) * l * l / (2.0 * ei)
            + weight * l.powi(4) / (8.0 * ei),
        turn_rad: x.cross(&force) * l * l / (2.0 * ei)
            + bending_moment * l / ei
            + twist * l / rod.torsion_n_m2
            + x.cross(&weight) * l.powi(3) / (6.0 * ei),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points() -> StandPoints {
        StandPoints {
            carriage_m: Vector3::new(0.0, 0.0, -0.1),
            pivot_m: Vector3::zeros(),
            pivot_axis: Vector3::z_axis(),
            stand_z: Vector3::z_axis(),
            seats_m: [Vector3::new(0.1, 0.05, 0.0), Vector3::new(0.8, 0.0, 0.0)],
            gravity_m_per_s2: Vector3::new(0.0, 0.0, -9.81),
        }
    }

    fn rod_only(bending_n_m2: f64, mass_per_length_kg_per_m: f64) -> StandCompliance {
        StandCompliance {
            rod: Some(RodCompliance {
                bending_n_m2,
                torsion_n_m2: bending_n_m2 / 1.33,
                mass_per_length_kg_per_m,
            }),
            ..StandCompliance::default()
        }
    }

    fn rod_load(force_n: Vector3<f64>) -> [CupLoad; 2] {
        [
            CupLoad::NONE,
            CupLoad {
                force_n,
                at_m: Vector3::new(0.8, 0.0, 0.0),
            },
        ]
    }

    #[test]
    fn a_tip_force_bends_the_rod_as_a_cantilever() {
        let (ei, p, l): (f64, f64, f64) = (664.0, 20.0, 0.8);
        let [slide, rod] = rod_only(ei, 0.0).cup_motions(&points(), &rod_load(Vector3::new(0.0, 0.0, -p)));
        assert_eq!(slide, CupMotion::default());
        assert!((rod.shift_m - Vector3::new(0.0, 0.0, -p * l.powi(3) / (3.0 * ei))).norm() < 1e-15);
        // Down at the tip: the tip turns about +y.
        assert!((rod.turn_rad - Vector3::new(0.0, p * l * l / (2.0 * ei), 0.0)).norm() < 1e-15);
        // An axial force does not bend it.
        let [_, axial] = rod_only(ei, 0.0).cup_motions(&points(), &rod_load(Vector3::new(50.0, 0.0, 0.0)));
        assert!(axial.shift_m.norm() < 1e-18 && axial.turn_rad.norm() < 1e-18);
    }

    #[test]
    fn a_force_above_the_rod_twists_it() {
        let (ei, l): (f64, f64) = (664.0, 0.8);
        let compliance = rod_only(ei, 0.0);
        let load = [
            CupLoad::NONE,
            CupLoad {
                force_n: Vector3::new(0.0, 10.0, 0.0),
                at_m: Vector3::new(0.8, 0.0, 0.01),
            },
        ];
        let [_, rod] = compliance.cup_motions(&points(), &load);
        // Torque about x: (0, 0, 0.01) × (0, 10, 0) = (−0.1, 0, 0).
        let twist = -0.1 * l / (ei / 1.33);
        assert!((rod.turn_rad.x - twist).abs() < 1e-15, "{}", rod.turn_rad);
    }

    #[test]
    fn its_own_weight_sags_the_rod_by_w_l4_over_8_ei() {
        let (ei, m, l): (f64, f64, f64) = (664.0, 0.39, 0.8);
        let [_, rod] = rod_only(ei, m).cup_motions(&points(), &[CupLoad::NONE; 2]);
        let w = m * 9.81;
        assert!((rod.shift_m.z + w * l.powi(4) / (8.0 * ei)).abs() < 1e-15);
        assert!((rod.turn_rad.y - w * l.powi(3) / (6.0 * ei)).abs() < 1e-15);
    }

    #[test]
    fn the_bearings_tilt_under_the_moment_of_the_loads() {
        let compliance = StandCompliance {
            pivot_tilt_n_m_per_rad: Some(1e4),
            table_tilt_n_m_per_rad: Some(2e4),
            ..StandCompliance::default()
        };
        let load = rod_load(Vector3::new(0.0, 0.0, -20.0));
        let [slide, rod] = compliance.cup_motions(&points(), &load);
        // Pivot: 20 N · 0.8 m about −(−y)… the moment (0.8, 0, 0) × (0, 0, −20) = (0, 16, 0).
        let pivot_tilt = 16.0 / 1e4;
        // Table: about the carriage (0, 0, −0.1) the same force gives (0, 16, 0) too.
        let table_tilt = 16.0 / 2e4;
        assert!((rod.turn_rad - Vector3::new(0.0, pivot_tilt + table_tilt, 0.0)).norm() < 1e-15);
        let expected = Vector3::new(0.0, table_tilt, 0.0).cross(&Vector3::new(0.8, 0.0, 0.1))
            + Vector3::new(0.0, pivot_tilt, 0.0).cross(&Vector3::new(0.8, 0.0, 0.0));
        assert!((rod.shift_m - expected).norm() < 1e-15);
        let slide_expected = Vector3::new(0.0, table_tilt, 0.0).cross(&Vector3::new(0.1, 0.05, 0.1));
        assert!((slide.shift_m - slide_expected).norm() < 1e-15);
        // A moment about the pivot axis is the pivot's brake's (the angle sensor reads it), not a tilt.
        let sideways = rod_load(Vector3::new(0.0, 20.0, 0.0));
        let only_pivot = StandCompliance {
            pivot_tilt_n_m_per_rad: Some(1e4),
            ..StandCompliance::default()
        };
        let [_, turned] = only_pivot.cup_motions(&points(), &sideways);
        assert!(turned.turn_rad.norm() < 1e-18);
    }
}
