//! The paper's two experiments (Zhong et al. 2022, section 4; docs/model.md
//! section 4) as readings files: the joint values of its Table 2, its truths,
//! and stand readings derived from our stand model.
//!
//! Derivation of the stand readings (the paper's printed E, θ, L do not all
//! reconstruct, see docs/model.md section 4.3):
//! 1. P1, P2 = FK of the reference arm at its noise-free joint values.
//! 2. The stand frame in the reference frame: origin P2 (slide cup at
//!    `slide_m = 0`, all offsets 0), x along P2→P1 (P1 is the rod cup at rod
//!    angle 0 and `rod_length_m = |P1P2|`), z the reference z (P1 and P2 lie
//!    at one height: the stand is level), y = z × x.
//! 3. R1, R2 = truth · FK of the SCARA at its noise-free joint values,
//!    expressed in the stand frame (their height there is 0).
//! 4. `slide_m` = the paper's E + 1.2614 m (its unstated zero reference);
//!    each rod contact's `rod_length_m` and `rod_angle_rad` follow from R
//!    and the pivot at `(slide_m, 0, 0)`.
//!
//! For experiment 1 this reproduces the paper's θ and L (4.4084 m at
//! −0.7897 rad for R1, 4.0000 m at −0.6826 rad for R2: the paper's θ sign is
//! opposite, and its R1/R2 labels swap). For experiment 2 the paper's θ and
//! L were computed from experiment 1's joint values, so ours differ.

// The paper's printed, rounded values (1.5708, 1.0472) are data, not π/2, π/3.
#![allow(clippy::approx_constant)]

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::error::Result;
use crate::pose::{PoseRecord, pose_from_xyz_rpy};
use crate::readings::build::ReadingsBuilder;
use crate::readings::{Contact, Measurement, ReadingsFile, RobotEntry, SigmaEntry};
use crate::robot::urdf::load_chain;
use crate::stand::CupReading;

/// The paper's zero reference of E: our `slide_m` = E + this, m.
pub const PAPER_E_OFFSET_M: f64 = 1.2614;

/// Joint values of the four contacts: P1, P2 (reference arm), R1, R2 (SCARA).
#[derive(Debug, Clone, PartialEq)]
pub struct JointSet {
    /// P1: rod cup at rod angle 0.
    pub p1: [f64; 6],
    /// P2: slide cup.
    pub p2: [f64; 6],
    /// R1: rod cup, first angle.
    pub r1: [f64; 4],
    /// R2: rod cup, second angle.
    pub r2: [f64; 4],
}

/// One of the paper's experiments.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// 1 or 2.
    pub number: u8,
    /// The true `arm6_from_scara` translation, m.
    pub truth_xyz_m: [f64; 3],
    /// The true yaw, rad.
    pub truth_yaw_rad: f64,
    /// The paper's E (its table-move reading), m.
    pub paper_e_m: f64,
    /// Noise-free joint values (section 4.2; ±1.5708 taken as ±π/2).
    pub noise_free: JointSet,
}

/// Which joint values a readings file carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Variant {
    /// The noise-free joint values.
    NoiseFree,
    /// Table 2 at amplitude λ, with its typos corrected (see [`table2`]).
    Noisy {
        /// 0.1 or 0.5.
        lambda: f64,
        /// Keep Table 2's misprints as printed.
        literal: bool,
    },
}

/// Experiment 1 or 2.
pub fn experiment(number: u8) -> Experiment {
    // The paper prints ±π/2 as ±1.5708; the noise-free values use ±π/2 itself,
    // so that the noise-free readings agree with the truth exactly.
    let down = |q1: f64| [q1, -FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, 0.0];
    let scara = |q1: f64| [q1, 0.0, 0.0, 0.0];
    if number == 1 {
        Experiment {
            number,
            truth_xyz_m: [4.0, -1.0, 1.0],
            truth_yaw_rad: FRAC_PI_2,
            paper_e_m: -3.8822,
            noise_free: JointSet {
                p1: down(0.6283),
                p2: down(-0.6283),
                r1: scara(-0.4488),
                r2: scara(0.4488),
            },
        }
    } else {
        Experiment {
            number: 2,
            truth_xyz_m: [6.0, -4.0, 1.0],
            truth_yaw_rad: FRAC_PI_2,
            paper_e_m: -5.9093,
            noise_free: JointSet {
                p1: down(1.0472),
                p2: down(-1.0472),
                r1: scara(-0.6283),
                r2: scara(0.6283),
            },
        }
    }
}

/// Table 2: the noisy joint values of experiment `number` at amplitude
/// `lambda` (0.1 or 0.5). With `literal`, the misprints stay: experiment 1
/// λ=0.5 P2 joint 2 printed 1.5710 (for −1.5710), experiment 2 λ=0.5 P2
/// joint 2 −1.7509 (for −1.5709) and R1 joint 1 −0.6183 (for −0.6283); the
/// corrections agree with the positions of Table 3.
pub fn table2(number: u8, lambda: f64, literal: bool) -> JointSet {
    let big = lambda > 0.3;
    let fix = |printed: f64, corrected: f64| if literal { printed } else { corrected };
    match (number, big) {
        (1, false) => JointSet {
            p1: [0.6283, -1.5708, 0.0, 0.0, 1.5709, 0.0],
            p2: [-0.6283, -1.5707, 0.0, 0.0, 1.5708, 0.0],
            r1: [-0.4488, 0.0, 0.0, 0.0],
            r2: [0.4488, 0.0, 0.0, 0.0],
        },
        (1, true) => JointSet {
            p1: [0.6283, -1.5711, 0.0, 0.0, 1.5711, 0.0],
            p2: [-0.6284, fix(1.5710, -1.5710), 0.0, 0.0, 1.5705, 0.0],
            r1: [-0.4488, 0.0, 0.0, 0.0],
            r2: [0.4488, 0.0, 0.0, 0.0],
        },
        (_, false) => JointSet {
            p1: [1.0472, -1.5708, 0.0, 0.0, 1.5707, 0.0],
            p2: [-1.0472, -1.5709, 0.0, 0.0, 1.5708, 0.0],
            r1: [-0.6283, 0.0, 0.0, 0.0],
            r2: [0.6284, 0.0, 0.0, 0.0],
        },
        (_, true) => JointSet {
            p1: [1.0470, -1.5706, 0.0, 0.0, 1.5711, 0.0],
            p2: [-1.0472, fix(-1.7509, -1.5709), 0.0, 0.0, 1.5712, 0.0],
            r1: [fix(-0.6183, -0.6283), 0.0, 0.0, 0.0],
            r2: [0.6284, 0.0, 0.0, 0.0],
        },
    }
}

/// 1σ of a joint value under Eq. 12 at the largest joint value (π/2),
/// combined with the rounding of Table 2 to 1e-4 rad, rad.
pub fn table2_joint_sigma_rad(lambda: f64) -> f64 {
    let noise = lambda * 1e-3 * FRAC_PI_2 / 12f64.sqrt();
    let rounding = 1e-4 / 12f64.sqrt();
    (noise * noise + rounding * rounding).sqrt()
}

/// The stand readings of one rod contact: (slide_m, rod_angle_rad, rod_length_m).
pub type RodReading = (f64, f64, f64);

/// The stand placement of an experiment: `arm6_from_stand`, P1's rod
/// length, and the readings of the SCARA's two rod contacts.
#[derive(Debug, Clone, PartialEq)]
pub struct StandPlacement {
    /// The stand frame in the reference arm's base frame.
    pub arm6_from_stand: Isometry3<f64>,
    /// Rod length at P1 (rod angle 0, `slide_m = 0`), m.
    pub p1_rod_length_m: f64,
    /// R1 and R2.
    pub scara_rod: [RodReading; 2],
}

/// Derives the stand placement from the noise-free joint values (module docs).
pub fn stand_placement(
    experiment: &Experiment,
    arm6_urdf: &std::path::Path,
    scara_urdf: &std::path::Path,
) -> Result<StandPlacement> {
    let arm = load_chain(arm6_urdf, "needle_tip")?.chain;
    let scara = load_chain(scara_urdf, "needle_tip")?.chain;
    let joints = &experiment.noise_free;
    let p1 = arm.forward(&joints.p1)?.translation.vector;
    let p2 = arm.forward(&joints.p2)?.translation.vector;
    let x = (p1 - p2).normalize();
    let z = Vector3::z();
    let y = z.cross(&x);
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]));
    let arm6_from_stand = Isometry3::from_parts(Translation3::from(p2), rotation);
    let truth = pose_from_xyz_rpy(experiment.truth_xyz_m, [0.0, 0.0, experiment.truth_yaw_rad]);
    let slide_m = experiment.paper_e_m + PAPER_E_OFFSET_M;
    let rod = |q: &[f64; 4]| -> Result<RodReading> {
        let tip = scara.forward(q)?.translation.vector;
        let in_stand = arm6_from_stand.inverse_transform_point(&truth.transform_point(&tip.into()));
        let dx = in_stand.x - slide_m;
        Ok((slide_m, in_stand.y.atan2(dx), dx.hypot(in_stand.y)))
    };
    Ok(StandPlacement {
        arm6_from_stand,
        p1_rod_length_m: (p1 - p2).norm(),
        scara_rod: [rod(&joints.r1)?, rod(&joints.r2)?],
    })
}

/// The readings file of an experiment variant. URDF paths are written as
/// given (relative to the folder the file will be written to).
pub fn readings_file(
    experiment: &Experiment,
    variant: Variant,
    placement: &StandPlacement,
    arm6_urdf_in_file: &str,
    scara_urdf_in_file: &str,
) -> ReadingsFile {
    let (joints, sigma, label) = match variant {
        Variant::NoiseFree => (
            experiment.noise_free.clone(),
            SigmaEntry::default(),
            "noise-free joint values".to_string(),
        ),
        Variant::Noisy { lambda, literal } => (
            table2(experiment.number, lambda, literal),
            SigmaEntry {
                joint_rad: Some(table2_joint_sigma_rad(lambda)),
                ..SigmaEntry::default()
            },
            format!(
                "Table 2 joint values at λ = {lambda}{}",
                if literal {
                    ", misprints kept as printed"
                } else {
                    ", misprints corrected"
                }
            ),
        ),
    };
    let rod_contact = |robot: &str, (slide_m, rod_angle_rad, rod_length_m): RodReading, q: Vec<f64>| Contact {
        robot: robot.to_string(),
        reading: CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        },
        measurement: Measurement::Joints(q),
    };
    let contacts = [
        rod_contact("arm6", (0.0, 0.0, placement.p1_rod_length_m), joints.p1.to_vec()),
        Contact {
            robot: "arm6".to_string(),
            reading: CupReading::Slide { slide_m: 0.0 },
            measurement: Measurement::Joints(joints.p2.to_vec()),
        },
        rod_contact("scara", placement.scara_rod[0], joints.r1.to_vec()),
        rod_contact("scara", placement.scara_rod[1], joints.r2.to_vec()),
    ];
    ReadingsBuilder::new("arm6")
        .robot("arm6", RobotEntry::with_urdf(arm6_urdf_in_file, "needle_tip"))
        .robot("scara", RobotEntry::with_urdf(scara_urdf_in_file, "needle_tip"))
        .sigma(sigma)
        .contacts(contacts.map(|contact| (contact, None)))
        .truth(
            "scara",
            PoseRecord {
                xyz_m: experiment.truth_xyz_m,
                rpy_rad: [0.0, 0.0, experiment.truth_yaw_rad],
            },
        )
        .meta(serde_json::json!({
            "scene": format!("paper-exp{}", experiment.number),
            "source": "Zhong et al. 2022, Manufacturing Technology & Machine Tool 2022(12), section 4",
            "joints": label,
            "stand_readings": "derived from the stand model; see src/paper.rs",
        }))
        .build()
}

/// File name of a variant, e.g. `paper-exp1-lambda0.5-literal.json`.
pub fn file_name(number: u8, variant: Variant) -> String {
    match variant {
        Variant::NoiseFree => format!("paper-exp{number}.json"),
        Variant::Noisy { lambda, literal: false } => format!("paper-exp{number}-lambda{lambda}.json"),
        Variant::Noisy { lambda, literal: true } => format!("paper-exp{number}-lambda{lambda}-literal.json"),
    }
}

/// Every shipped variant: noise-free, λ = 0.1 and 0.5, and the literal λ = 0.5 tables.
pub const VARIANTS: [Variant; 4] = [
    Variant::NoiseFree,
    Variant::Noisy {
        lambda: 0.1,
        literal: false,
    },
    Variant::Noisy {
        lambda: 0.5,
        literal: false,
    },
    Variant::Noisy {
        lambda: 0.5,
        literal: true,
    },
];
