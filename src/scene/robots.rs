//! The `[[robots]]` tables: the URDF, placement, servo, press and as-built
//! errors of each robot, validated into [`SceneRobot`]s.

use super::*;

/// `[robots.servo]`: the joint position servos (rapier force-based motors).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoFile {
    /// Stiffness, N·m/rad (revolute) or N/m (prismatic).
    pub stiffness: f64,
    /// Damping, N·m·s/rad or N·s/m.
    pub damping: f64,
    /// Largest torque or force, N·m or N.
    pub max_force: f64,
    /// Reflected motor inertia added to every joint, kg·m² or kg (default 0).
    #[serde(default)]
    pub armature: f64,
    /// Soft-servo stiffness used from the start of the descent until the
    /// reading (like a controller's soft-float mode), N·m/rad or N/m; damping
    /// scales with its square root (default: `stiffness`, no soft mode).
    pub soft_stiffness: Option<f64>,
}

impl ServoFile {
    /// Stiffness and damping in normal (`soft = false`) or soft mode.
    pub fn gains(&self, soft: bool) -> (f64, f64) {
        match (soft, self.soft_stiffness) {
            (true, Some(soft)) => (soft, self.damping * (soft / self.stiffness).sqrt()),
            _ => (self.stiffness, self.damping),
        }
    }
}

/// How a robot's controller seats the needle in a cup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressMode {
    /// Cartesian force mode (like a UR's `force_mode`): in the cup's frame,
    /// compliant across the axis with `lateral_stiffness_n_per_m`, pressing
    /// along it with `simulation.press_force_n`; an impedance law on top of
    /// the joint servos, from the nominal model and the joint readings.
    #[default]
    Force,
    /// Joint position servo driven `press_force_n / k_axis` past the taught
    /// point (for robots without force control).
    Position,
}

/// `[robots.press]`: how the controller presses the needle into a cup.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PressFile {
    /// `force` (default) or `position`.
    pub mode: PressMode,
    /// Force mode: tip stiffness across the cup axis, N/m (default 2000).
    pub lateral_stiffness_n_per_m: f64,
    /// Force mode: damping across the cup axis, N·s/m (default 100).
    pub lateral_damping_n_s_per_m: f64,
    /// Force mode: stiffness holding the needle's orientation, N·m/rad (default 20 000).
    pub rotational_stiffness_nm_per_rad: f64,
    /// Force mode: damping of the needle's angular velocity, N·m·s/rad (default 0).
    pub rotational_damping_nm_s_per_rad: f64,
    /// Force mode: damping along the cup axis, N·s/m (default
    /// `press_force_n / descent_speed_m_per_s`: the free descent runs at
    /// `descent_speed_m_per_s`).
    pub axial_damping_n_s_per_m: Option<f64>,
    /// Force mode: once seated at `simulation.press_force_n`, the press
    /// relaxes to this force and settles again before the reading, N
    /// (default: read at the press force). A compliant stand bends less.
    pub read_force_n: Option<f64>,
}

impl Default for PressFile {
    fn default() -> Self {
        PressFile {
            mode: PressMode::Force,
            lateral_stiffness_n_per_m: 2000.0,
            lateral_damping_n_s_per_m: 100.0,
            rotational_stiffness_nm_per_rad: 20000.0,
            rotational_damping_nm_s_per_rad: 0.0,
            axial_damping_n_s_per_m: None,
            read_force_n: None,
        }
    }
}

/// `[robots.as_built]`: how the physical robot differs from its nominal URDF.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsBuiltFile {
    /// Per moving joint: the physical joint sits this far from where its encoder reads zero, rad or m (default 0).
    #[serde(default)]
    pub joint_zero_error: Vec<f64>,
    /// Per moving joint: its origin offset from the previous joint is longer by this much, m (default 0).
    #[serde(default)]
    pub link_length_error_m: Vec<f64>,
}

/// `[[robots]]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// Name used in the readings file.
    pub name: String,
    /// Nominal URDF, relative to the scene file.
    pub urdf: String,
    /// Link whose origin is the needle tip centre (default `needle_tip`).
    #[serde(default = "default_tip_link")]
    pub tip_link: String,
    /// A UR kinematics file (ur_description's `default_kinematics.yaml`
    /// layout: the robot's own calibration) whose joint origins replace the
    /// URDF's in the nominal model, relative to the scene file (default none).
    #[serde(default)]
    pub ur_kinematics: Option<String>,
    /// True pose of the base in the world.
    pub world_from_base: ScenePose,
    /// Joint values at the start and between contacts (default all 0).
    #[serde(default)]
    pub home_joints: Vec<f64>,
    /// The servos.
    pub servo: ServoFile,
    /// How the controller presses (default: force mode).
    #[serde(default)]
    pub press: PressFile,
    /// As-built deviations (default none).
    #[serde(default)]
    pub as_built: AsBuiltFile,
    /// Repair the URDF's inertias that no rigid body has, as MuJoCo's
    /// `balanceinertia` does ([`crate::robot::urdf::balance_inertia`]);
    /// default false: the twin refuses them.
    #[serde(default)]
    pub balance_inertia: bool,
}

pub(super) fn default_tip_link() -> String {
    "needle_tip".to_string()
}

/// A robot of a validated scene.
#[derive(Debug, Clone)]
pub struct SceneRobot {
    /// Name.
    pub name: String,
    /// The nominal model (what the controller and solver use).
    pub nominal: RobotModel,
    /// The as-built chain (what the physics builds).
    pub as_built: Chain,
    /// How the as-built chain differs from the nominal one (`as_built = nominal.corrected(..)`).
    pub as_built_correction: KinematicCorrection,
    /// True pose of the base.
    pub world_from_base: Pose,
    /// Home joint values.
    pub home_joints: Vec<f64>,
    /// Servo gains.
    pub servo: ServoFile,
    /// How the controller presses.
    pub press: PressFile,
    /// The URDF path as written in the scene (for readings files).
    pub urdf_in_scene: String,
}

/// The as-built errors of a robot as a correction of its nominal chain:
/// `link_length_error_m[j]` moves joint `j`'s origin along its offset from
/// the parent joint (parent link frame), `joint_zero_error[j]` adds to its reading.
pub(super) fn as_built_correction(chain: &Chain, as_built: &AsBuiltFile) -> KinematicCorrection {
    let mut correction = KinematicCorrection::zeros(chain.dof());
    for segment in &chain.segments {
        let Some(index) = segment.moving else { continue };
        if let Some(error) = as_built.link_length_error_m.get(index) {
            let offset = segment.parent_from_joint.translation.vector;
            if let Some(direction) = offset.try_normalize(1e-12) {
                correction.origin_m[index] = direction * *error;
            }
        }
        if let Some(zero) = as_built.joint_zero_error.get(index) {
            correction.zero[index] = *zero;
        }
    }
    correction
}

pub(super) fn validate_robot(at: &Located, i: usize, robot: &RobotFile, folder: &Path) -> Result<SceneRobot> {
    let key = |k: &str| format!("robots[{i}].{k}");
    crate::names::check_frame_name(&robot.name).map_err(|e| at.err(key("name"), e))?;
    let nominal = load_nominal(at, i, robot, folder)?;
    let home_joints = if robot.home_joints.is_empty() {
        vec![0.0; nominal.chain.dof()]
    } else {
        robot.home_joints.clone()
    };
    check_joint_values(at, i, robot, &nominal.chain, &home_joints)?;
    check_servo(at, i, &robot.servo)?;
    check_press(at, i, &robot.press)?;
    let as_built_correction = as_built_correction(&nominal.chain, &robot.as_built);
    let as_built = nominal.chain.corrected(&as_built_correction);
    Ok(SceneRobot {
        name: robot.name.clone(),
        world_from_base: at.pose(&key("world_from_base"), &robot.world_from_base)?,
        nominal,
        as_built,
        as_built_correction,
        home_joints,
        servo: robot.servo,
        press: robot.press,
        urdf_in_scene: robot.urdf.clone(),
    })
}

/// `robots[i]`'s nominal model: its URDF chain, with the UR calibration
/// file's kinematics when it names one, and its inertias balanced
/// (`balance_inertia`) or their problems noted.
fn load_nominal(at: &Located, i: usize, robot: &RobotFile, folder: &Path) -> Result<RobotModel> {
    let key = |k: &str| format!("robots[{i}].{k}");
    let nominal =
        load_chain(&folder.join(&robot.urdf), &robot.tip_link).map_err(|e| at.err(key("urdf"), e.to_string()))?;
    let mut nominal = match &robot.ur_kinematics {
        Some(file) => crate::robot::ur::with_kinematics_file(nominal, &folder.join(file))
            .map_err(|e| at.err(key("ur_kinematics"), e.to_string()))?,
        None => nominal,
    };
    if robot.balance_inertia {
        nominal.balance_inertias();
    } else {
        note_inertia_problems(&nominal);
    }
    Ok(nominal)
}

/// `robots[i]`'s per-joint values: one per joint of `chain` (or none), the
/// home joints within the chain's limits, the as-built errors in bounds.
fn check_joint_values(at: &Located, i: usize, robot: &RobotFile, chain: &Chain, home_joints: &[f64]) -> Result<()> {
    let key = |k: &str| format!("robots[{i}].{k}");
    let dof = chain.dof();
    for (name, values) in [
        ("home_joints", home_joints),
        ("as_built.joint_zero_error", robot.as_built.joint_zero_error.as_slice()),
        (
            "as_built.link_length_error_m",
            robot.as_built.link_length_error_m.as_slice(),
        ),
    ] {
        if !(values.is_empty() || values.len() == dof) {
            return Err(at.err(
                key(name),
                format!("{} values, but the chain has {dof} joints", values.len()),
            ));
        }
    }
    at.all_within(&key("home_joints"), home_joints, MAX_DISTANCE_M, "")?;
    at.all_within(
        &key("as_built.joint_zero_error"),
        &robot.as_built.joint_zero_error,
        MAX_AS_BUILT_ERROR,
        " rad or m",
    )?;
    at.all_within(
        &key("as_built.link_length_error_m"),
        &robot.as_built.link_length_error_m,
        MAX_AS_BUILT_ERROR,
        " m",
    )?;
    if let Some((j, value)) = chain.first_out_of_limits(home_joints) {
        let joint = &chain.joints[j];
        return Err(at.err(
            format!("robots[{i}].home_joints[{j}]"),
            format!(
                "{value} is outside the limits [{}, {}] of joint '{}'",
                joint.lower, joint.upper, joint.name
            ),
        ));
    }
    Ok(())
}

/// `robots[i].servo`: gains, force and armature in their ranges.
fn check_servo(at: &Located, i: usize, servo: &ServoFile) -> Result<()> {
    let key = |k: &str| format!("robots[{i}].{k}");
    at.positive_up_to(&key("servo.stiffness"), servo.stiffness, 1e9, " N·m/rad or N/m")?;
    at.within(&key("servo.damping"), servo.damping, 0.0, 1e9, " N·m·s/rad or N·s/m")?;
    at.positive_up_to(&key("servo.max_force"), servo.max_force, 1e7, " N·m or N")?;
    at.within(&key("servo.armature"), servo.armature, 0.0, 1e4, " kg·m² or kg")?;
    if let Some(soft) = servo.soft_stiffness {
        at.positive_up_to(&key("servo.soft_stiffness"), soft, 1e9, " N·m/rad or N/m")?;
    }
    Ok(())
}

/// `robots[i].press`: the impedance's gains in their ranges, and a reading
/// force only for the force-mode press.
fn check_press(at: &Located, i: usize, press: &PressFile) -> Result<()> {
    let key = |k: &str| format!("robots[{i}].{k}");
    at.positive_up_to(
        &key("press.lateral_stiffness_n_per_m"),
        press.lateral_stiffness_n_per_m,
        1e6,
        " N/m",
    )?;
    at.within(
        &key("press.lateral_damping_n_s_per_m"),
        press.lateral_damping_n_s_per_m,
        0.0,
        1e5,
        " N·s/m",
    )?;
    at.positive_up_to(
        &key("press.rotational_stiffness_nm_per_rad"),
        press.rotational_stiffness_nm_per_rad,
        1e5,
        " N·m/rad",
    )?;
    at.within(
        &key("press.rotational_damping_nm_s_per_rad"),
        press.rotational_damping_nm_s_per_rad,
        0.0,
        1e4,
        " N·m·s/rad",
    )?;
    if let Some(damping) = press.axial_damping_n_s_per_m {
        at.positive_up_to(&key("press.axial_damping_n_s_per_m"), damping, 1e6, " N·s/m")?;
    }
    if let Some(force) = press.read_force_n {
        if press.mode != PressMode::Force {
            return Err(at.err(
                key("press.read_force_n"),
                "a reading force needs the force-mode press (press.mode = \"force\")",
            ));
        }
        at.within(&key("press.read_force_n"), force, 0.5, 1e3, " N")?;
    }
    Ok(())
}
