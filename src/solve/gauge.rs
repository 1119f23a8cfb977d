//! The part of a robot's as-built kinematic errors that is a move of its base.
//!
//! Some errors move the needle tip exactly as a rigid move of the robot's
//! base would, at every configuration: the first joint's zero offset (a turn
//! about its axis), the first joint's origin, and, for a SCARA, the heights of
//! the joints whose axes stay vertical and the prismatic joint's zero. No
//! contact can tell them from the base pose, so every calibration puts them
//! into the located transform. The transform a robot's controller needs is
//! then the one between the bases its model implies, not between the as-built
//! bases: [`model_frames_truth`] folds those errors into the truth
//! (the "base parameters" of kinematic identification).
//!
//! Which parameters are base moves is a property of the chain: a parameter is
//! one when its tip derivative over seeded random configurations is the velocity
//! field of one rigid motion, `∂tip/∂p = ω × tip + v`, to [`RIGID_TOLERANCE`].

use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::kinematics::{Calibration, Parameter, parameters};
use crate::pose::Pose;
use crate::robot::{Chain, JointKind, KinematicCorrection, TipParameterJacobian};

/// Seeded configurations the base-move test and the fold run over.
const CONFIGURATIONS: usize = 24;
/// Seed of those configurations (a property of the chain, not of a run).
const CONFIGURATION_SEED: u64 = 0x6261_7365_6d6f_7665;
/// A tip derivative field within this fraction (RMS) of a rigid motion's is a base move.
pub const RIGID_TOLERANCE: f64 = 1e-9;
/// A parameter whose tip derivative stays below this (m per rad or per m) does not move the tip.
const NO_EFFECT: f64 = 1e-12;
/// Largest tip misfit of a folded transform before it is refused, m.
pub const FOLD_TOLERANCE_M: f64 = 1e-9;

/// The base move equivalent to a robot's as-built errors of the base-move kind.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseMove {
    /// `as_built_base_from_model_base`: the as-built tip is this pose times the
    /// tip of the model with those errors left out, at every configuration.
    pub as_built_from_model: Pose,
    /// The folded parameters ([`Parameter::name`]), in chain order.
    pub parameters: Vec<String>,
}

/// Seeded configurations within the joint limits (revolute joints within ±π).
fn configurations(chain: &Chain) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(CONFIGURATION_SEED);
    (0..CONFIGURATIONS)
        .map(|_| {
            chain
                .joints
                .iter()
                .map(|joint| {
                    let (lower, upper) = match joint.kind {
                        JointKind::Revolute => (
                            joint.lower.max(-std::f64::consts::PI),
                            joint.upper.min(std::f64::consts::PI),
                        ),
                        JointKind::Prismatic => (joint.lower, joint.upper),
                    };
                    if upper > lower {
                        rng.random_range(lower..=upper)
                    } else {
                        lower
                    }
                })
                .collect()
        })
        .collect()
}

/// The configurations and the nominal tip derivatives at each.
fn samples(chain: &Chain) -> Option<(Vec<Vec<f64>>, Vec<TipParameterJacobian>)> {
    let nominal = KinematicCorrection::zeros(chain.dof());
    let configurations = configurations(chain);
    let derivatives = configurations
        .iter()
        .map(|q| chain.tip_parameter_jacobian(q, &nominal).ok())
        .collect::<Option<Vec<_>>>()?;
    Some((configurations, derivatives))
}

/// The parameters of `offsets,lengths` that move the tip as a rigid move of
/// the base does, at the nominal model; parameters that do not move the tip
/// at all are left out (they are nothing to fold).
pub fn base_move_parameters(chain: &Chain) -> Vec<Parameter> {
    samples(chain).map_or_else(Vec::new, |(_, derivatives)| rigid_parameters(chain, &derivatives))
}

/// [`base_move_parameters`] from the tip derivatives at the configurations.
fn rigid_parameters(chain: &Chain, samples: &[TipParameterJacobian]) -> Vec<Parameter> {
    // Rows of the rigid field: ∂tip = ω × tip + v = [−[tip]×  I]·(ω, v),
    // fitted by least squares through its 6×6 normal matrix.
    let mut field = DMatrix::zeros(3 * samples.len(), 6);
    for (k, sample) in samples.iter().enumerate() {
        let t = sample.tip_m;
        let minus_skew = [[0.0, t.z, -t.y], [-t.z, 0.0, t.x], [t.y, -t.x, 0.0]];
        for row in 0..3 {
            for col in 0..3 {
                field[(3 * k + row, col)] = minus_skew[row][col];
            }
            field[(3 * k + row, 3 + row)] = 1.0;
        }
    }
    let field_t = field.transpose();
    let Some(normal) = (&field_t * &field).cholesky() else {
        return Vec::new();
    };
    let rms = |v: &DVector<f64>| v.norm() / (samples.len() as f64).sqrt();
    parameters(chain, Calibration::OffsetsAndLengths)
        .into_iter()
        .filter(|parameter| {
            let mut derivative = DVector::zeros(3 * samples.len());
            for (k, sample) in samples.iter().enumerate() {
                let d: Vector3<f64> = parameter.tip_derivative(sample);
                derivative.fixed_rows_mut::<3>(3 * k).copy_from(&d);
            }
            let size = rms(&derivative);
            if size < NO_EFFECT {
                return false;
            }
            let motion = normal.solve(&(&field_t * &derivative));
            rms(&(&field * motion - &derivative)) <= RIGID_TOLERANCE * size
        })
        .collect()
}

/// The base move of the base-move part of `as_built` (the as-built errors of
/// a chain), or `None` when that part is zero or is not rigid to
/// [`FOLD_TOLERANCE_M`] at finite size.
pub fn base_move(chain: &Chain, as_built: &KinematicCorrection) -> Option<BaseMove> {
    let (configurations, derivatives) = samples(chain)?;
    let mut part = KinematicCorrection::zeros(chain.dof());
    let mut names = Vec::new();
    for parameter in rigid_parameters(chain, &derivatives) {
        let value = parameter.value_in(as_built);
        if value != 0.0 {
            parameter.add_to(&mut part, value);
            names.push(parameter.name(chain));
        }
    }
    if names.is_empty() {
        return None;
    }
    let moved = chain.corrected(&part);
    let model_tips: Vec<Vector3<f64>> = derivatives.iter().map(|d| d.tip_m).collect();
    let as_built_tips = configurations
        .iter()
        .map(|q| moved.forward(q).ok().map(|pose| pose.translation.vector))
        .collect::<Option<Vec<_>>>()?;
    let as_built_from_model = super::rigid::fit_points(&model_tips, &as_built_tips)?;
    let misfit = model_tips
        .iter()
        .zip(&as_built_tips)
        .map(|(m, a)| (as_built_from_model * nalgebra::Point3::from(*m) - nalgebra::Point3::from(*a)).norm())
        .fold(0.0, f64::max);
    (misfit <= FOLD_TOLERANCE_M).then_some(BaseMove {
        as_built_from_model,
        parameters: names,
    })
}

/// The true `reference_from_robot` between the bases the robots' models
/// imply: `as_built_from_model(reference)⁻¹ · truth · as_built_from_model(robot)`
/// (either move the identity when `None`).
pub fn model_frames_truth(truth: &Pose, reference: Option<&BaseMove>, robot: Option<&BaseMove>) -> Pose {
    let reference = reference.map_or_else(Pose::identity, |m| m.as_built_from_model);
    let robot = robot.map_or_else(Pose::identity, |m| m.as_built_from_model);
    reference.inverse() * truth * robot
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::ChainJoint;
    use crate::robot::Segment;
    use nalgebra::{Translation3, Unit, UnitQuaternion};

    fn joint(name: &str, kind: JointKind, axis: Vector3<f64>) -> ChainJoint {
        ChainJoint {
            name: name.to_string(),
            kind,
            axis: Unit::new_normalize(axis),
            lower: -2.5,
            upper: 2.5,
        }
    }

    fn segment(name: &str, xyz: [f64; 3], moving: Option<usize>) -> Segment {
        Segment {
            joint_name: name.to_string(),
            parent_from_joint: Pose::from_parts(Translation3::new(xyz[0], xyz[1], xyz[2]), UnitQuaternion::identity()),
            moving,
            child_link: format!("{name}_link"),
        }
    }

    /// A SCARA: two vertical revolutes, a vertical prismatic, a vertical roll,
    /// the tip off the roll axis.
    fn scara() -> Chain {
        let z = Vector3::z();
        let mut chain = Chain {
            base_link: "base".into(),
            tip_link: "tip".into(),
            segments: vec![
                segment("j1", [0.0, 0.0, 0.4], Some(0)),
                segment("j2", [0.35, 0.0, 0.05], Some(1)),
                segment("j3", [0.3, 0.0, 0.0], Some(2)),
                segment("j4", [0.0, 0.0, -0.1], Some(3)),
                segment("tip", [0.02, 0.0, -0.05], None),
            ],
            joints: vec![
                joint("j1", JointKind::Revolute, z),
                joint("j2", JointKind::Revolute, z),
                joint("j3", JointKind::Prismatic, z),
                joint("j4", JointKind::Revolute, z),
            ],
        };
        chain.joints[2].lower = -0.2;
        chain.joints[2].upper = 0.0;
        chain
    }

    #[test]
    fn a_scaras_base_moves_are_the_first_joint_and_the_vertical_offsets() {
        let chain = scara();
        let names: Vec<String> = base_move_parameters(&chain).iter().map(|p| p.name(&chain)).collect();
        assert_eq!(
            names,
            [
                "j1.zero_rad",
                "j1.origin_x_m",
                "j1.origin_y_m",
                "j1.origin_z_m",
                "j2.origin_z_m",
                "j3.zero_m",
                "j3.origin_z_m",
                "j4.origin_z_m"
            ]
        );
    }

    #[test]
    fn folding_the_base_moves_leaves_only_the_other_errors() {
        let chain = scara();
        let mut as_built = KinematicCorrection::zeros(4);
        as_built.zero[0] = 8e-4;
        as_built.origin_m[0] = Vector3::new(3e-4, -2e-4, 9e-4);
        as_built.zero[2] = -5e-4;
        as_built.zero[1] = 3e-4; // not a base move
        let fold = base_move(&chain, &as_built).expect("a base move");
        assert_eq!(
            fold.parameters,
            [
                "j1.zero_rad",
                "j1.origin_x_m",
                "j1.origin_y_m",
                "j1.origin_z_m",
                "j3.zero_m"
            ]
        );
        let mut rest = KinematicCorrection::zeros(4);
        rest.zero[1] = 3e-4;
        let (as_built_chain, rest_chain) = (chain.corrected(&as_built), chain.corrected(&rest));
        for q in configurations(&chain) {
            let truth = as_built_chain.forward(&q).expect("fk").translation.vector;
            let folded = (fold.as_built_from_model * rest_chain.forward(&q).expect("fk"))
                .translation
                .vector;
            assert!((truth - folded).norm() < 1e-12, "{}", (truth - folded).norm());
        }
        // The first joint's zero is a turn about its axis: 0.8 mrad of yaw.
        let (_, _, yaw) = fold.as_built_from_model.rotation.euler_angles();
        assert!((yaw - 8e-4).abs() < 1e-12, "{yaw}");
    }

    #[test]
    fn errors_that_are_not_base_moves_fold_nothing() {
        let chain = scara();
        let mut as_built = KinematicCorrection::zeros(4);
        as_built.zero[1] = 3e-4;
        as_built.origin_m[2] = Vector3::new(1e-4, 0.0, 0.0);
        assert!(base_move(&chain, &as_built).is_none());
    }

    #[test]
    fn the_model_frames_truth_composes_both_moves() {
        let truth = Pose::from_parts(
            Translation3::new(6.0, -0.1, 0.2),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 3.1),
        );
        let a = BaseMove {
            as_built_from_model: Pose::from_parts(
                Translation3::new(0.0, 0.0, 1e-3),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 1e-3),
            ),
            parameters: vec![],
        };
        let point = nalgebra::Point3::new(0.3, 0.2, 0.1);
        // A point in the robot's model frame → the reference's model frame.
        let expected = a.as_built_from_model.inverse() * (truth * (a.as_built_from_model * point));
        let got = model_frames_truth(&truth, Some(&a), Some(&a)) * point;
        assert!((expected - got).norm() < 1e-15);
        assert_eq!(model_frames_truth(&truth, None, None), truth);
    }
}
