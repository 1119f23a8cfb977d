//! The error budget: how much each error source contributes to `e_tran`
//! and `e_rot` of the `ml` answer.
//!
//! From the covariance (always): the `ml` estimate is linearised at the
//! noise-free readings of the planned contacts, `∂p/∂u` by central
//! differences of full `ml` solves (`p` = x, y, z, roll, pitch, yaw of
//! `reference_from_robot`, `u` every reading and the seated tip), with the
//! weights the solver uses (the scene's sensor models, `design.seating_sigma_m`).
//! A random source contributes `sqrt(Σᵢ σᵢ²·|∂p_xyz/∂uᵢ|²)` to the RMS
//! `e_tran` (and likewise `e_rot`); the sources' squares add up to `ml`'s own
//! predicted variance. The robot model error (the scene's as-built
//! deviations) is systematic: its row is the error of the answer from the
//! as-built robots' exact readings. With a calibration (`--calibrate`) every
//! solve is the calibrated `ml`: the random rows then carry the cost of
//! fitting the kinematic parameters too, and the robot model row what the
//! calibration leaves of the as-built errors.
//!
//! From physics (`--physics N`): N episodes per source with only that source
//! on (every other sensor exact, no teaching error, robots as nominal),
//! solved with the same weights, next to a floor with every source off.

mod linear;
mod text;

use std::path::Path;

use nalgebra::Vector3;

use self::linear::{difference, estimate, stand_readings};
pub use self::linear::{linear_budget, linear_budget_calibrated};
pub use self::text::to_text;
use super::fast::{FastModel, fast_sigma};
use super::overrides::{Override, load_scene_with};
use super::sweep::{Case, Mode, SweepSpec, run_cases};
use crate::error::{Error, Result};
use crate::scene::{PlanRanges, Scene, SensorFile};
use crate::solve::kinematics::Calibration;
use crate::solve::{Method, TransformEstimate};
use crate::stand::CupReading;

/// An error source of the budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// Every robot's joint encoders (`sensors.joint`).
    Encoders,
    /// The laser range finder on the rail (`sensors.laser`).
    Laser,
    /// The pivot's angle sensor (`sensors.angle`).
    AngleSensor,
    /// The rod's displacement sensor (`sensors.displacement`).
    DisplacementSensor,
    /// Where the needle seats in the cup (fast: `design.seating_sigma_m`; physics: `teaching_error_m` through the cup).
    Seating,
    /// The robots as built against their nominal URDF (`robots.as_built`).
    RobotModel,
    /// The stand as built against its nominal geometry (`stand.as_built`).
    StandGeometry,
    /// The telescopic rod bent by the press and its own weight
    /// (`stand.as_built.rod`, `rod_bending_stiffness_n_m2`).
    StandCompliance,
}

impl Source {
    /// Every source, in the order of the issue that asked for them.
    pub const ALL: [Source; 8] = [
        Source::Encoders,
        Source::Laser,
        Source::AngleSensor,
        Source::DisplacementSensor,
        Source::Seating,
        Source::RobotModel,
        Source::StandGeometry,
        Source::StandCompliance,
    ];

    /// A readable name.
    pub fn name(&self) -> &'static str {
        match self {
            Source::Encoders => "joint encoders",
            Source::Laser => "laser (rail)",
            Source::AngleSensor => "angle sensor",
            Source::DisplacementSensor => "displacement sensor",
            Source::Seating => "teaching/seating",
            Source::RobotModel => "robot model error",
            Source::StandGeometry => "stand geometry error",
            Source::StandCompliance => "stand compliance",
        }
    }
}

/// Physics trials of one source (or of none, or of all).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PhysicsContribution {
    /// RMS `e_tran` over the episodes, mm.
    pub tran_rms_mm: f64,
    /// RMS `e_rot` over the episodes, mrad.
    pub rot_rms_mrad: f64,
    /// Episodes solved.
    pub trials: usize,
    /// Episodes that failed (not in the RMS).
    pub failed: usize,
    /// The first failure's message.
    pub first_failure: Option<String>,
}

/// One source's row.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Contribution {
    /// The source.
    pub source: Source,
    /// Its contribution to the RMS `e_tran` (systematic: the error itself), mm.
    pub tran_mm: f64,
    /// Its contribution to the RMS `e_rot`, mrad.
    pub rot_mrad: f64,
    /// A fixed error rather than a spread.
    pub systematic: bool,
    /// With `--physics`: the episodes with only this source on.
    pub physics: Option<PhysicsContribution>,
}

/// The budget of one located robot.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Budget {
    /// Scene name.
    pub scene: String,
    /// The reference robot.
    pub reference: String,
    /// The located robot.
    pub robot: String,
    /// The seating σ the covariance assumes, m.
    pub seating_sigma_m: f64,
    /// `--calibrate`: the kinematic parameters `ml` fits besides the pose.
    #[serde(serialize_with = "calibration_name")]
    pub calibration: Option<Calibration>,
    /// One row per source, largest first.
    pub rows: Vec<Contribution>,
    /// `ml`'s own predicted RMS `e_tran` at the exact readings, mm (equals the random rows' root sum of squares).
    pub ml_predicted_tran_mm: f64,
    /// `ml`'s own predicted RMS `e_rot`, mrad.
    pub ml_predicted_rot_mrad: f64,
    /// The robot model row against the truth between the robots' model
    /// bases (the as-built errors that are base moves folded in,
    /// `solve::gauge`): `[e_tran mm, e_rot mrad]`; `None` when the as-built
    /// robots have no base move.
    pub robot_model_between_model_bases: Option<[f64; 2]>,
    /// With `--physics`: every source off.
    pub physics_floor: Option<PhysicsContribution>,
    /// With `--physics`: the scene as it is.
    pub physics_all: Option<PhysicsContribution>,
}

impl Budget {
    /// Root sum of squares of every row (random and systematic), mm and mrad.
    pub fn total(&self) -> (f64, f64) {
        let tran = self.rows.iter().map(|r| r.tran_mm.powi(2)).sum::<f64>().sqrt();
        let rot = self.rows.iter().map(|r| r.rot_mrad.powi(2)).sum::<f64>().sqrt();
        (tran, rot)
    }
}

/// `ml`'s own predicted RMS `e_tran` (mm) and `e_rot` (mrad) of a
/// transform ([`crate::solve::PoseStd::predicted_rms`]; 0 for a method without σ).
pub fn predicted_rms(transform: &TransformEstimate) -> (f64, f64) {
    transform.std.map_or((0.0, 0.0), |s| {
        let (tran_m, rot_rad) = s.predicted_rms();
        (tran_m * 1e3, rot_rad * 1e3)
    })
}

pub(super) fn sort_rows(budget: &mut Budget) {
    let key = |c: &Contribution| c.physics.as_ref().map_or(c.tran_mm, |p| p.tran_rms_mm);
    budget.rows.sort_by(|a, b| key(b).total_cmp(&key(a)));
}

/// The scene with every source off (exact sensors, no teaching error, robots as nominal).
pub fn all_sources_off(scene: &Scene) -> Scene {
    let mut quiet = scene.clone();
    quiet.sensors.joint = SensorFile::default();
    quiet.sensors.laser = SensorFile::default();
    quiet.sensors.angle = SensorFile::default();
    quiet.sensors.displacement = SensorFile::default();
    quiet.teaching_error_m = 0.0;
    for robot in &mut quiet.robots {
        robot.as_built = robot.nominal.chain.clone();
    }
    quiet.build_stand_as_drawn();
    quiet
}

/// How a stand dimension's error moves the answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DimensionLaw {
    /// A length, m: the effect is linear in the error.
    Length,
    /// An angle, rad: linear in the error.
    Angle,
    /// An angle whose effect grows with its square (the laser's cosine error).
    QuadraticAngle,
}

/// One stand dimension's effect on the answer.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StandSensitivity {
    /// The scene key of the dimension, under `stand.as_built`.
    pub dimension: &'static str,
    /// Its unit and how its error acts.
    pub law: DimensionLaw,
    /// Robot whose transform is affected.
    pub robot: String,
    /// Largest `e_tran` per unit error of the dimension, m/m or m/rad.
    pub tran_per_unit: f64,
    /// Largest `e_rot` per unit error, rad/m or rad/rad.
    pub rot_per_unit: f64,
}

/// A stand dimension `design` gives a tolerance for: one value under
/// `[stand.as_built]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StandDimension {
    /// `slide_cup_m[axis]`.
    SlideCup(usize),
    /// `rod_pivot_m[axis]`.
    RodPivot(usize),
    /// `rod_cup_rise_m`.
    RodCupRise,
    /// `rod_length_zero_m`.
    RodLengthZero,
    /// `laser_cosine_error_rad`.
    LaserCosineError,
    /// `pivot_tilt_rad[about]` (0: about x, 1: about y).
    PivotTilt(usize),
    /// `rail_bow_m[direction]` (0: lateral, 1: vertical).
    RailBow(usize),
}

impl StandDimension {
    /// Every dimension, in the order `design` prints them.
    const ALL: [StandDimension; 13] = [
        StandDimension::SlideCup(0),
        StandDimension::SlideCup(1),
        StandDimension::SlideCup(2),
        StandDimension::RodPivot(0),
        StandDimension::RodPivot(1),
        StandDimension::RodPivot(2),
        StandDimension::RodCupRise,
        StandDimension::RodLengthZero,
        StandDimension::LaserCosineError,
        StandDimension::PivotTilt(0),
        StandDimension::PivotTilt(1),
        StandDimension::RailBow(0),
        StandDimension::RailBow(1),
    ];

    /// Its key under `stand.as_built`.
    fn key(self) -> &'static str {
        const SLIDE_CUP: [&str; 3] = ["slide_cup_m[0]", "slide_cup_m[1]", "slide_cup_m[2]"];
        const ROD_PIVOT: [&str; 3] = ["rod_pivot_m[0]", "rod_pivot_m[1]", "rod_pivot_m[2]"];
        match self {
            StandDimension::SlideCup(axis) => SLIDE_CUP[axis],
            StandDimension::RodPivot(axis) => ROD_PIVOT[axis],
            StandDimension::RodCupRise => "rod_cup_rise_m",
            StandDimension::RodLengthZero => "rod_length_zero_m",
            StandDimension::LaserCosineError => "laser_cosine_error_rad",
            StandDimension::PivotTilt(about) => ["pivot_tilt_rad[0]", "pivot_tilt_rad[1]"][about],
            StandDimension::RailBow(direction) => ["rail_bow_m[0]", "rail_bow_m[1]"][direction],
        }
    }

    /// How its error acts.
    fn law(self) -> DimensionLaw {
        match self {
            StandDimension::LaserCosineError => DimensionLaw::QuadraticAngle,
            StandDimension::PivotTilt(_) => DimensionLaw::Angle,
            _ => DimensionLaw::Length,
        }
    }

    /// The step its effect is differenced over, m or rad (the laser's
    /// cosine error at 1 mrad: it is quadratic).
    fn step(self) -> f64 {
        match self {
            StandDimension::LaserCosineError => 1e-3,
            _ => 1e-5,
        }
    }

    /// Builds `scene`'s stand off by `step` in this dimension.
    fn add(self, scene: &mut Scene, step: f64) {
        match self {
            StandDimension::SlideCup(axis) => scene.stand_as_built.slide_cup_m[axis] += step,
            StandDimension::RodPivot(axis) => scene.stand_as_built.rod_pivot_m[axis] += step,
            StandDimension::RodCupRise => scene.stand_as_built.rod_cup_rise_m += step,
            StandDimension::RodLengthZero => scene.rod_length_zero_m += step,
            StandDimension::LaserCosineError => scene.laser_cosine_error_rad += step,
            StandDimension::PivotTilt(about) => scene.pivot_tilt_rad[about] += step,
            StandDimension::RailBow(direction) => scene.rail_bow_m[direction] += step,
        }
    }
}

/// How much each stand dimension, built off its nominal value, moves each
/// robot's answer (linear, from exact readings on a stand off in that
/// dimension alone; the laser's cosine error is quadratic in the angle, so
/// its figure is the effect at 1 mrad divided by 1 mrad).
pub fn stand_sensitivities(scene: &Scene) -> Result<Vec<StandSensitivity>> {
    let mut nominal = scene.clone();
    nominal.build_stand_as_drawn();
    let model = FastModel::new(&nominal)?;
    let base = model.exact_readings(&nominal);
    let mut out = Vec::new();
    for (robot_index, robot_scene) in scene.robots.iter().enumerate() {
        if robot_index == scene.reference {
            continue;
        }
        let robot = robot_scene.name.as_str();
        let (truth_p, _, _) = estimate(&base, robot, None)?;
        for dimension in StandDimension::ALL {
            let step = dimension.step();
            let mut off = nominal.clone();
            dimension.add(&mut off, step);
            let readings = stand_readings(&off, &model, &base)?;
            let (p, _, _) = estimate(&readings, robot, None)?;
            let bias = difference(&p, &truth_p);
            out.push(StandSensitivity {
                dimension: dimension.key(),
                law: dimension.law(),
                robot: robot.to_string(),
                tran_per_unit: bias.fixed_rows::<3>(0).norm() / step,
                rot_per_unit: bias.fixed_rows::<3>(3).norm() / step,
            });
        }
    }
    Ok(out)
}

/// The physical stand coordinates at which the as-built stand's sensors read `reading`.
pub fn physical_reading(scene: &Scene, reading: &CupReading) -> CupReading {
    match *reading {
        CupReading::Slide { slide_m } => CupReading::Slide {
            slide_m: scene.physical_stand([slide_m, 0.0, 0.0])[0],
        },
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => reading.at_coordinates(scene.physical_stand([slide_m, rod_angle_rad, rod_length_m])),
    }
}

/// The scene with only `source` on, as in `scene`.
pub fn only_source(scene: &Scene, source: Source) -> Scene {
    let mut only = all_sources_off(scene);
    match source {
        Source::Encoders => only.sensors.joint = scene.sensors.joint,
        Source::Laser => only.sensors.laser = scene.sensors.laser,
        Source::AngleSensor => only.sensors.angle = scene.sensors.angle,
        Source::DisplacementSensor => only.sensors.displacement = scene.sensors.displacement,
        Source::Seating => only.teaching_error_m = scene.teaching_error_m,
        Source::RobotModel => {
            for (robot, original) in only.robots.iter_mut().zip(&scene.robots) {
                robot.as_built = original.as_built.clone();
            }
        }
        Source::StandGeometry => {
            only.build_stand_as(scene);
            only.stand_compliance = Default::default();
        }
        Source::StandCompliance => only.stand_compliance = scene.stand_compliance,
    }
    only
}

/// Where the press (along the cup axis, at the seat) and the rod's own
/// weight move the touched cup of a contact on the locked, compliant stand
/// (`StandCompliance::cup_motions`, the twin's compliance), stand frame, m;
/// zero for a rigid stand. The stand's parts are placed by its nominal
/// geometry.
pub fn stand_deflection_stand(scene: &Scene, reading: &CupReading) -> Vector3<f64> {
    use crate::stand::compliance::CupLoad;
    let compliance = scene.stand_compliance;
    if compliance.is_rigid() {
        return Vector3::zeros();
    }
    // The nominal stand as a chain: no tilt, a straight rail.
    let nominal = crate::stand::StandChain {
        geometry: scene.stand,
        pivot_tilt: nalgebra::UnitQuaternion::identity(),
        rail_bow: Default::default(),
    };
    let (physical, touched) = match *reading {
        CupReading::Slide { slide_m } => ([slide_m, 0.0, scene.rod_length_range_m[0]], 0),
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => ([slide_m, rod_angle_rad, rod_length_m], 1),
    };
    let gravity = scene.world_from_stand.rotation.inverse() * Vector3::new(0.0, 0.0, -crate::scene::GRAVITY_M_PER_S2);
    let points = nominal.points(physical, gravity);
    let mut loads = [CupLoad::NONE; 2];
    loads[touched] = CupLoad {
        force_n: Vector3::new(0.0, 0.0, -scene.simulation.press_force_n),
        at_m: points.seats_m[touched],
    };
    compliance.cup_motions(&points, &loads)[touched].shift_m
}

/// The physics cases of the budget: every source off, the scene as it is, and each source alone.
fn physics_cases(scene: &Scene) -> usize {
    2 + budget_sources(scene).len()
}

/// The sources a scene's budget has: every source, the rod's compliance
/// only when the scene's rod is compliant.
pub(super) fn budget_sources(scene: &Scene) -> Vec<Source> {
    Source::ALL
        .into_iter()
        .filter(|source| *source != Source::StandCompliance || !scene.stand_compliance.is_rigid())
        .collect()
}

/// Adds the physics columns: `trials` episodes per source, with only that
/// source on, plus every source off and the scene as it is (`ml` with the
/// budgets' calibration).
pub fn add_physics(scene: &Scene, budgets: &mut [Budget], trials: usize, jobs: usize, progress: bool) -> Result<()> {
    let calibration = budgets.first().and_then(|b| b.calibration);
    let weights = fast_sigma(scene);
    let mut cases = vec![
        ("none".to_string(), all_sources_off(scene)),
        ("all".to_string(), scene.clone()),
    ];
    let sources = budget_sources(scene);
    cases.extend(
        sources
            .iter()
            .map(|source| (source.name().to_string(), only_source(scene, *source))),
    );
    let cases: Vec<Case> = cases
        .into_iter()
        .enumerate()
        .map(|(index, (label, scene))| Case {
            index,
            values: vec![label],
            scene,
            solver_sigma: Some(weights),
            scene_sha256: String::new(),
        })
        .collect();
    let spec = SweepSpec {
        scene_path: scene.path.clone(),
        overrides: Vec::new(),
        varies: Vec::new(),
        trials,
        mode: Mode::Physics,
        methods: vec![Method::Ml],
        calibration,
        shard: None,
        jobs,
        progress,
    };
    let (table, _) = run_cases(&spec, &cases, vec!["source".to_string()])?;
    let contribution = |case: usize| {
        let rows: Vec<_> = table.case_rows(case).collect();
        let solved: Vec<_> = rows.iter().filter_map(|r| r.methods[0]).collect();
        let rms = |f: &dyn Fn(&super::sweep::MethodErrors) -> f64| {
            (solved.iter().map(|e| f(e).powi(2)).sum::<f64>() / solved.len().max(1) as f64).sqrt()
        };
        PhysicsContribution {
            tran_rms_mm: rms(&|e| e.e_tran_mm),
            rot_rms_mrad: rms(&|e| e.e_rot_mrad),
            trials: solved.len(),
            failed: rows.len() - solved.len(),
            first_failure: rows
                .iter()
                .find(|r| r.methods[0].is_none())
                .map(|r| r.status.to_string()),
        }
    };
    for budget in budgets.iter_mut() {
        budget.physics_floor = Some(contribution(0));
        budget.physics_all = Some(contribution(1));
        for row in &mut budget.rows {
            let case = 2 + sources.iter().position(|s| *s == row.source).unwrap_or(0);
            row.physics = Some(contribution(case));
        }
        sort_rows(budget);
    }
    Ok(())
}

/// An error of the prediction, located in the scene file it came from.
pub fn located(scene_path: &Path, error: Error) -> Error {
    match error {
        Error::Degenerate { .. } | Error::NotApplicable { .. } => Error::invalid(
            scene_path,
            "contacts",
            format!("predicting the accuracy of the planned contacts: {error}"),
        ),
        other => other,
    }
}

/// `--calibrate`'s name in JSON (`null` without it).
fn calibration_name<S: serde::Serializer>(
    calibration: &Option<Calibration>,
    serializer: S,
) -> std::result::Result<S::Ok, S::Error> {
    match calibration {
        Some(c) => serializer.serialize_some(c.name()),
        None => serializer.serialize_none(),
    }
}

/// The format tag of the budget's JSON.
pub const BUDGET_FORMAT: &str = "basecal/budget@1";

/// The budgets of `basecal budget` as data, one per located robot: the
/// budget of a scene (with `--set` changes), optionally with physics.
pub fn budget_tables(
    scene_path: &Path,
    overrides: &[Override],
    physics_trials: Option<usize>,
    jobs: usize,
    calibration: Option<Calibration>,
) -> Result<Vec<Budget>> {
    let scene = load_scene_with(scene_path, overrides, PlanRanges::Check)?;
    if let Some(trials) = physics_trials
        && !(1..=super::sweep::MAX_TRIALS).contains(&trials)
    {
        return Err(Error::invalid(
            scene_path,
            "--physics",
            format!("{trials} is outside [1, {}]", super::sweep::MAX_TRIALS),
        ));
    }
    if let Some(trials) = physics_trials {
        super::sweep::check_total_trials(scene_path, physics_cases(&scene), trials, "--physics")?;
    }
    let mut budgets = linear_budget_calibrated(&scene, calibration).map_err(|e| located(scene_path, e))?;
    if let Some(trials) = physics_trials {
        add_physics(&scene, &mut budgets, trials, jobs, true)?;
    }
    Ok(budgets)
}
