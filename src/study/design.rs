//! `basecal design`: checks a stand design before it is built.
//!
//! Per planned contact: the stand pose lies within the rail travel and the
//! rod's angle and length ranges; the robot reaches the seat point and the
//! approach point above it (nominal IK, the controllers' needle
//! orientation, from the previous contact or, where it does not converge
//! from there, from home) with every joint at least `design.min_joint_margin` inside
//! its limits; the tip position Jacobian's smallest singular value is at
//! least `design.min_singular_value_m` (distance from a singularity); no arm
//! link overlaps the stand or a cup at the contact and approach poses (the
//! twin's rapier world, posed without dynamics). Then the predicted accuracy
//! (the budget's root sum of squares, random and systematic) against
//! `design.target_e_tran_m` and `design.target_e_rot_rad`.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Vector3;

use super::budget::{DimensionLaw, linear_budget};
use super::overrides::{Override, load_scene_with};
use crate::error::Result;
use crate::robot::needle_joints;
use crate::scene::{PlanRanges, PlannedContact, Scene};
use crate::stand::CupReading;
use crate::twin::world::TwinWorld;

/// The outcome of one check.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Passed.
    Pass,
    /// Failed: the design needs a change.
    Fail,
    /// Not checked (no target, or an earlier check failed).
    Skip,
}

impl Verdict {
    fn tag(&self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::Skip => "SKIP",
        }
    }
}

/// One check and what it found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Check {
    /// What is checked, e.g. `contacts[2] scara rod: reach`.
    pub subject: String,
    /// Pass, fail or skip.
    pub verdict: Verdict,
    /// The numbers behind it.
    pub detail: String,
}

fn check(subject: &str, pass: bool, detail: String) -> Check {
    Check {
        subject: subject.to_string(),
        verdict: if pass { Verdict::Pass } else { Verdict::Fail },
        detail,
    }
}

/// The joint closest to its limits: (joint index, margin in rad or m).
fn joint_margin(scene: &Scene, robot: usize, q: &[f64]) -> (usize, f64) {
    scene.robots[robot]
        .nominal
        .chain
        .joints
        .iter()
        .zip(q)
        .map(|(joint, value)| (value - joint.lower).min(joint.upper - value))
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |best, (i, m)| if m < best.1 { (i, m) } else { best },
        )
}

/// The checks of one planned contact and the joints they found.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactChecks {
    /// Stand ranges, reach, singularity and (within the ranges) collisions.
    pub checks: Vec<Check>,
    /// The nominal IK's joints with the needle on the seat point (`None`: not reached).
    pub seat_joints: Option<Vec<f64>>,
    /// Whether the robot reaches the seat with every joint margin kept.
    pub reachable: bool,
}

impl ContactChecks {
    /// Whether every check passed.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.verdict != Verdict::Fail)
    }
}

/// Every design check of one planned contact, the nominal IK starting at
/// `start` (joint values of the robot): stand ranges, reach of the seat and
/// approach points with joint margins, distance from singularity, arm–stand
/// overlap at the approach and contact poses. `subject` starts every check's
/// name (e.g. `contacts[2] scara rod cup`).
pub fn check_contact(scene: &Scene, planned: &PlannedContact, subject: &str, start: &[f64]) -> Result<ContactChecks> {
    let ranges = stand_ranges_check(scene, planned, subject);
    let in_range = ranges.verdict == Verdict::Pass;
    let mut checks = vec![ranges];
    // Reach: the seat point and the approach point above it.
    let chain = &scene.robots[planned.robot].nominal.chain;
    let (seat, axis) = scene.seat_in_base(planned.robot, &planned.reading);
    let above = seat + axis * scene.simulation.approach_height_m;
    let needle = scene.needle_axis_base(planned.robot, planned);
    let reach = |target: &Vector3<f64>, start: &[f64]| needle_joints(chain, target, &needle, start);
    let (q_seat, q_above) = match reach(&above, start).and_then(|q_above| Ok((reach(&seat, &q_above)?, q_above))) {
        Ok(pair) => pair,
        Err(error) => {
            checks.push(check(&format!("{subject}: reach"), false, format!("IK: {error}")));
            return Ok(ContactChecks {
                checks,
                seat_joints: None,
                reachable: false,
            });
        }
    };
    let reach = reach_check(scene, planned.robot, subject, &q_seat, &q_above);
    let reachable = reach.verdict == Verdict::Pass;
    checks.push(reach);
    checks.push(singularity_check(scene, planned.robot, subject, &q_seat)?);
    if in_range {
        checks.push(collision_check(scene, planned, subject, &q_above, &q_seat)?);
    }
    Ok(ContactChecks {
        checks,
        seat_joints: Some(q_seat),
        reachable,
    })
}

/// The contact's slide, rod angle and rod length within the stand's ranges.
fn stand_ranges_check(scene: &Scene, planned: &PlannedContact, subject: &str) -> Check {
    let mut problems = Vec::new();
    let within = |v: f64, r: [f64; 2]| v >= r[0] && v <= r[1];
    let slide = planned.reading.slide_m();
    if !within(slide, scene.rail_travel_m) {
        problems.push(format!(
            "slide {slide} m outside the rail travel [{}, {}]",
            scene.rail_travel_m[0], scene.rail_travel_m[1]
        ));
    }
    if let CupReading::Rod {
        rod_angle_rad,
        rod_length_m,
        ..
    } = planned.reading
    {
        if !within(rod_angle_rad, scene.rod_angle_range_rad) {
            problems.push(format!(
                "rod angle {rod_angle_rad} rad outside [{}, {}]",
                scene.rod_angle_range_rad[0], scene.rod_angle_range_rad[1]
            ));
        }
        if !within(rod_length_m, scene.rod_length_range_m) {
            problems.push(format!(
                "rod length {rod_length_m} m outside [{}, {}]",
                scene.rod_length_range_m[0], scene.rod_length_range_m[1]
            ));
        }
    }
    let in_range = problems.is_empty();
    check(
        &format!("{subject}: stand ranges"),
        in_range,
        if in_range {
            "slide, rod angle and rod length within the stand's ranges".to_string()
        } else {
            problems.join("; ")
        },
    )
}

/// The smaller joint margin of the seat and approach configurations against
/// `design.min_joint_margin`.
fn reach_check(scene: &Scene, robot: usize, subject: &str, q_seat: &[f64], q_above: &[f64]) -> Check {
    let design = scene.design;
    let (joint, margin) = joint_margin(scene, robot, q_seat);
    let (joint_above, margin_above) = joint_margin(scene, robot, q_above);
    let (joint, margin) = if margin_above < margin {
        (joint_above, margin_above)
    } else {
        (joint, margin)
    };
    let reach_ok = margin >= design.min_joint_margin;
    check(
        &format!("{subject}: reach"),
        reach_ok,
        format!(
            "IK reaches the seat and the approach point; smallest joint margin {margin:.4} (joint {joint}) \
             {} design.min_joint_margin {}",
            if reach_ok { "≥" } else { "<" },
            design.min_joint_margin
        ),
    )
}

/// The tip position Jacobian's smallest singular value at the seat against
/// `design.min_singular_value_m`.
fn singularity_check(scene: &Scene, robot: usize, subject: &str, q_seat: &[f64]) -> Result<Check> {
    let design = scene.design;
    let chain = &scene.robots[robot].nominal.chain;
    let smallest = |jacobian: nalgebra::DMatrix<f64>| {
        jacobian
            .try_svd(false, false, f64::EPSILON, 1000)
            .map_or(0.0, |svd| svd.singular_values.min())
    };
    let (_, position) = chain.position_jacobian(q_seat)?;
    let sigma_position = smallest(nalgebra::DMatrix::from_iterator(
        3,
        position.ncols(),
        position.iter().copied(),
    ));
    // An arm of 6 or more axes also holds the needle's orientation (the
    // press law is a 6-D impedance): near a wrist or elbow singularity of the
    // full Jacobian it drifts in the nearly free direction and never settles.
    let sigma_full = if chain.dof() >= 6 {
        let (_, full) = chain.forward_with_jacobian(q_seat)?;
        Some(smallest(nalgebra::DMatrix::from_iterator(
            6,
            full.ncols(),
            full.iter().copied(),
        )))
    } else {
        None
    };
    let sigma_min = sigma_full.map_or(sigma_position, |f| f.min(sigma_position));
    let far = sigma_min >= design.min_singular_value_m;
    let full_text = sigma_full.map_or(String::new(), |f| {
        format!(" and of the full Jacobian (orientation rows in rad/rad, a 1 m lever) {f:.4}")
    });
    Ok(check(
        &format!("{subject}: singularity"),
        far,
        format!(
            "smallest singular value of the tip position Jacobian {sigma_position:.4} m/rad{full_text} {} design.min_singular_value_m {}",
            if far { "≥" } else { "<" },
            design.min_singular_value_m
        ),
    ))
}

/// Arm–stand overlaps at the approach and contact poses (rapier's overlap
/// test on the twin's world, posed without dynamics).
fn collision_check(
    scene: &Scene,
    planned: &PlannedContact,
    subject: &str,
    q_above: &[f64],
    q_seat: &[f64],
) -> Result<Check> {
    // Posed, not simulated: the masses do not matter, so inertias the twin
    // would refuse are balanced here (`Scene::with_balanced_inertias`).
    let mut one = if scene.has_unphysical_inertias() {
        scene.with_balanced_inertias()
    } else {
        scene.clone()
    };
    one.contacts = vec![*planned];
    let mut world = TwinWorld::build(&one)?;
    let mut found = None;
    for (pose_name, q) in [("approach", q_above), ("contact", q_seat)] {
        world.teleport_arm(planned.robot, q);
        world.step();
        world.step();
        if let Some((arm, link, part)) = world.arm_stand_overlap() {
            found = Some(format!(
                "at the {pose_name} pose robot '{}' link '{link}' overlaps {part}",
                scene.robots[arm].name
            ));
            break;
        }
    }
    Ok(check(
        &format!("{subject}: collisions"),
        found.is_none(),
        found.unwrap_or_else(|| "no arm link overlaps the stand at the approach and contact poses".to_string()),
    ))
}

/// The stand moves between the contacts, rehearsed in physics with the arms
/// at home as the twin makes them: one failed check per move that makes an
/// arm link overlap the stand, or one passed check.
fn stand_move_checks(scene: &Scene) -> Vec<Check> {
    match crate::twin::rehearse_stand_moves(scene) {
        Ok(overlaps) if overlaps.is_empty() => vec![check(
            "stand moves",
            true,
            "no arm link overlaps the stand while it moves between the contacts (arms at home, rehearsed in physics)"
                .to_string(),
        )],
        Ok(overlaps) => overlaps
            .into_iter()
            .map(|o| {
                check(
                    &format!("contacts[{}] stand move", o.contact),
                    false,
                    format!(
                        "{} (the arms are home while the stand moves: reorder the contacts, as `basecal plan` does, or change this pose)",
                        o.message
                    ),
                )
            })
            .collect(),
        Err(error) => vec![Check {
            subject: "stand moves".to_string(),
            verdict: Verdict::Skip,
            detail: format!("not rehearsed: {error}"),
        }],
    }
}

/// The episode's solver substeps against [`crate::scene::episode_substeps_limit`]
/// (a scene over it does not load, so this passes; it shows the margin).
fn episode_bound_check(scene: &Scene) -> Check {
    let (robots, contacts) = (scene.robots.len(), scene.contacts.len());
    let bound = crate::scene::episode_substeps_bound(&scene.simulation, robots, contacts);
    let limit = crate::scene::episode_substeps_limit(&scene.simulation);
    check(
        "episode length",
        bound <= limit,
        format!(
            "at most {} s of simulated time and {} solver substeps (every phase at its watchdog) {} the limit {}",
            crate::error::show_number(crate::scene::episode_limit_s(&scene.simulation, robots, contacts)),
            crate::error::show_number(bound.round()),
            if bound <= limit { "≤" } else { ">" },
            crate::error::show_number(limit)
        ),
    )
}

/// Per force-mode robot: whether its press lets the cup centre the ball.
/// At the seat point the lateral spring pulls `k_lat · teaching_error_m`
/// across the cup axis (towards the taught point), and friction on the
/// cone's wall holds a ball off the seat once the pull reaches
/// [`Scene::centring_pull_limit_n`] at `simulation.press_force_n`. With
/// `press.read_force_n` the reading procedure moves the spring's reference
/// to the seated tip and relaxes: a ball friction held at the press (at the
/// limit's pull) slides back to its seat if what the spring then pulls,
/// `k_lat · teaching_error_m` minus that limit, is below the limit at the
/// read force. A position-press robot is skipped (its servos' pull is not a
/// spring the scene states).
fn centring_checks(scene: &Scene) -> Vec<Check> {
    let press_force_n = scene.simulation.press_force_n;
    let show = crate::error::show_number;
    scene
        .robots
        .iter()
        .enumerate()
        .map(|(index, robot)| {
            let subject = format!("{} press: the cup centres the ball", robot.name);
            let (holding_friction, holding_key) = scene.holding_friction();
            let Some(pull_n) = scene.seat_pull_n(index) else {
                return Check {
                    subject,
                    verdict: Verdict::Skip,
                    detail: "position press: its servos hold the needle near its taught point, not a stated \
                             lateral spring"
                        .to_string(),
                };
            };
            let (Some(limit_n), Some(read_limit_n)) = (
                scene.centring_pull_limit_n(press_force_n),
                scene.centring_pull_limit_n(robot.press.read_force_n.unwrap_or(press_force_n)),
            ) else {
                return check(
                    &subject,
                    false,
                    format!(
                        "{holding_key} {holding_friction} is at least cot(stand.cup.half_angle_deg {}): friction \
                         holds a ball pressed along the axis wherever it first touches",
                        scene.cup.half_angle_deg
                    ),
                );
            };
            let stiffness = robot.press.lateral_stiffness_n_per_m;
            let teaching_m = scene.teaching_error_m;
            let at_press = format!(
                "the lateral spring pulls {pull_n:.2} N across the cup axis at the seat point \
                 (lateral_stiffness_n_per_m {} × teaching_error_m {}) {} {limit_n:.2} N, where friction holds a \
                 ball on the cone's wall (press {} N, half angle {}°, {} {})",
                show(stiffness),
                show(teaching_m),
                if pull_n < limit_n { "<" } else { "≥" },
                show(press_force_n),
                show(scene.cup.half_angle_deg),
                if holding_key == "stand.cup.static_friction" {
                    "static friction"
                } else {
                    "friction"
                },
                show(holding_friction),
            );
            // The pull the cup can still centre against, and what the
            // detail adds about the reading procedure and the least press.
            let (pass, procedure, centred_pull_n, least_press) = match robot.press.read_force_n {
                None => (
                    pull_n < limit_n,
                    String::new(),
                    limit_n,
                    format!(
                        ", and from a press of {} N",
                        show((pull_n / limit_n * press_force_n * 100.0).ceil() / 100.0)
                    ),
                ),
                Some(read_force_n) => {
                    let left_n = (pull_n - limit_n).max(0.0);
                    (
                        left_n < read_limit_n,
                        format!(
                            "; the reading procedure moves the spring's reference to the seated tip and relaxes to \
                             {} N, where the spring pulls the ball back with {left_n:.2} N {} {read_limit_n:.2} N",
                            show(read_force_n),
                            if left_n < read_limit_n { "<" } else { "≥" },
                        ),
                        limit_n + read_limit_n,
                        String::new(),
                    )
                }
            };
            let largest = if teaching_m > 0.0 {
                format!(
                    "; at this teaching error it centres up to {} N/m of lateral stiffness{least_press}",
                    show((centred_pull_n / teaching_m).round())
                )
            } else {
                String::new()
            };
            check(&subject, pass, format!("{at_press}{procedure}{largest}"))
        })
        .collect()
}

/// Runs every check of a scene's design.
pub fn check_design(scene: &Scene) -> Result<Vec<Check>> {
    let design = scene.design;
    let mut checks = Vec::new();
    let mut last: Vec<Vec<f64>> = scene.robots.iter().map(|r| r.home_joints.clone()).collect();
    let mut all_reachable = true;
    for (index, planned) in scene.contacts.iter().enumerate() {
        let robot = &scene.robots[planned.robot];
        let subject = format!("contacts[{index}] {} {} cup", robot.name, planned.reading.cup_name());
        // From the previous contact; from home (where the twin starts each
        // contact) when the IK does not converge from there.
        let mut found = check_contact(scene, planned, &subject, &last[planned.robot])?;
        if found.seat_joints.is_none() {
            found = check_contact(scene, planned, &subject, &robot.home_joints)?;
        }
        all_reachable &= found.reachable;
        if let Some(q_seat) = found.seat_joints {
            last[planned.robot] = q_seat;
        }
        checks.extend(found.checks);
    }
    checks.extend(stand_move_checks(scene));
    checks.extend(centring_checks(scene));
    checks.push(episode_bound_check(scene));

    // Predicted accuracy.
    let targets = [
        ("e_tran", design.target_e_tran_m, 1e3, "mm"),
        ("e_rot", design.target_e_rot_rad, 1e3, "mrad"),
    ];
    if !all_reachable {
        for (name, _, _, _) in targets {
            checks.push(Check {
                subject: format!("accuracy {name}"),
                verdict: Verdict::Skip,
                detail: "not predicted: a contact is not reachable".to_string(),
            });
        }
        return Ok(checks);
    }
    let budgets = linear_budget(scene)?;
    for budget in &budgets {
        let (tran_mm, rot_mrad) = budget.total();
        for (name, target, scale, unit) in targets {
            let predicted = if name == "e_tran" { tran_mm } else { rot_mrad };
            let subject = format!("accuracy {name} of {} in {}'s frame", budget.robot, budget.reference);
            match target {
                None => checks.push(Check {
                    subject,
                    verdict: Verdict::Skip,
                    detail: format!(
                        "predicted RMS {predicted:.4} {unit}; no target (set design.target_{name}_{})",
                        if name == "e_tran" { "m" } else { "rad" }
                    ),
                }),
                Some(target) => {
                    let target_scaled = target * scale;
                    let pass = predicted <= target_scaled;
                    checks.push(check(
                        &subject,
                        pass,
                        format!(
                            "predicted RMS {predicted:.4} {unit} (random and systematic, see `basecal budget`) {} target {target_scaled:.4} {unit}",
                            if pass { "≤" } else { ">" }
                        ),
                    ));
                }
            }
        }
    }
    Ok(checks)
}

/// The checks as text, one line each, and a final verdict line.
pub fn to_text(scene: &Scene, checks: &[Check]) -> String {
    let mut out = format!(
        "design check of {} ({})\n",
        crate::names::text_escape(&scene.name),
        crate::names::path_text(&scene.path)
    );
    for c in checks {
        let _ = writeln!(
            out,
            "{}  {}: {}",
            c.verdict.tag(),
            crate::names::text_escape(&c.subject),
            crate::names::text_escape(&c.detail)
        );
    }
    let failed = checks.iter().filter(|c| c.verdict == Verdict::Fail).count();
    let _ = writeln!(
        out,
        "\n{}: {} checks, {failed} failed, {} skipped",
        if failed == 0 { "DESIGN OK" } else { "DESIGN FAILS" },
        checks.len(),
        checks.iter().filter(|c| c.verdict == Verdict::Skip).count()
    );
    out
}

/// The stand tolerances as text: per stand dimension and robot, how much a
/// unit of error moves the answer and, where the scene states accuracy
/// targets, the largest error of that dimension alone that keeps them.
pub fn stand_tolerances_text(scene: &Scene, sensitivities: &[super::budget::StandSensitivity]) -> String {
    let mut out = String::from(
        "\nstand tolerances (each dimension alone, from exact readings on a stand built off in it; the \
         laser's cosine error at 1 mrad, quadratic in the angle, the others linear; angles per mrad):\n\
         | dimension (stand.as_built) | robot | e_tran per 10 µm (or mrad) mm | e_rot per 10 µm (or mrad) mrad | tolerance for the targets |\n\
         |---|---|---:|---:|---:|\n",
    );
    for s in sensitivities {
        let quadratic = s.law == DimensionLaw::QuadraticAngle;
        let angular = s.law != DimensionLaw::Length;
        // Figures per 10 µm of a length, per mrad of an angle.
        let unit = if angular { 1e-3 } else { 1e-5 };
        // Linear dimensions: target / slope. The laser's cosine error grows
        // with the angle squared: the angle whose effect reaches the target.
        let limit = |target: f64, per_unit: f64| {
            if quadratic {
                unit * (target / (per_unit * unit)).sqrt()
            } else {
                target / per_unit
            }
        };
        let mut limits = Vec::new();
        if let Some(target) = scene.design.target_e_tran_m
            && s.tran_per_unit > 0.0
        {
            limits.push(limit(target, s.tran_per_unit));
        }
        if let Some(target) = scene.design.target_e_rot_rad
            && s.rot_per_unit > 1e-12
        {
            limits.push(limit(target, s.rot_per_unit));
        }
        let tolerance = limits
            .into_iter()
            .reduce(f64::min)
            .map_or("– (no target)".to_string(), |t| {
                if angular {
                    format!("{:.3} mrad", t * 1e3)
                } else {
                    format!("{:.1} µm", t * 1e6)
                }
            });
        let _ = writeln!(
            out,
            "| {} | {} | {:.4} | {:.5} | {tolerance} |",
            s.dimension,
            s.robot,
            s.tran_per_unit * unit * 1e3,
            s.rot_per_unit * unit * 1e3
        );
    }
    out
}

/// How stiff the stand must be, and how hard the press may push, for the
/// design targets (`basecal design`): each found by bisection on the
/// linear budget's total (random and systematic, every robot pair), which
/// falls as the rod stiffens and rises with the press.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StiffnessLimits {
    /// The press force the limits are for, N.
    pub press_force_n: f64,
    /// The least rod bending stiffness EI that keeps the targets at the
    /// press force, N·m² (the scene's rod mass per length, its pivot and
    /// table as given); `None` when even a rigid rod misses them.
    pub least_rod_bending_n_m2: Option<f64>,
    /// The scene's own rod EI, N·m² (`None`: rigid).
    pub rod_bending_n_m2: Option<f64>,
    /// The largest press force that keeps the targets on the scene's stand
    /// as built, N, up to 1000 N; `None` for a rigid stand (the press does
    /// not bend it) or when even 0.5 N misses them.
    pub largest_press_force_n: Option<f64>,
}

/// Whether the linear budget of `scene` meets its design targets (not
/// when the budget cannot be formed: a rod so soft that the bent seats are
/// out of reach).
fn meets_targets(scene: &Scene) -> Result<bool> {
    let design = scene.design;
    let Ok(budgets) = linear_budget(scene) else {
        return Ok(false);
    };
    Ok(budgets.iter().all(|budget| {
        let (tran_mm, rot_mrad) = budget.total();
        design.target_e_tran_m.is_none_or(|t| tran_mm <= t * 1e3)
            && design.target_e_rot_rad.is_none_or(|t| rot_mrad <= t * 1e3)
    }))
}

/// Bisection steps of [`stiffness_limits`] (on log EI over 7 decades and
/// log force over 3.3: a relative precision better than 1e-5).
const STIFFNESS_BISECTIONS: usize = 40;

/// The smallest `x` in `[low, high]` (log scale) for which `passes` holds,
/// given that it holds above some threshold; `None` if it fails at `high`.
fn least_passing(low: f64, high: f64, passes: &mut dyn FnMut(f64) -> Result<bool>) -> Result<Option<f64>> {
    if !passes(high)? {
        return Ok(None);
    }
    if passes(low)? {
        return Ok(Some(low));
    }
    let (mut fail, mut pass) = (low.ln(), high.ln());
    for _ in 0..STIFFNESS_BISECTIONS {
        let middle = 0.5 * (fail + pass);
        if passes(middle.exp())? {
            pass = middle;
        } else {
            fail = middle;
        }
    }
    Ok(Some(pass.exp()))
}

/// The stand's stiffness limits for the design targets (`None` without a target).
pub fn stiffness_limits(scene: &Scene) -> Result<Option<StiffnessLimits>> {
    let design = scene.design;
    if design.target_e_tran_m.is_none() && design.target_e_rot_rad.is_none() {
        return Ok(None);
    }
    let own_rod = scene.stand_compliance.rod;
    let mut with_rod = |bending_n_m2: f64| -> Result<bool> {
        let mut trial = scene.clone();
        trial.stand_compliance.rod = Some(crate::stand::compliance::RodCompliance {
            bending_n_m2,
            torsion_n_m2: bending_n_m2 / (1.0 + crate::scene::ROD_POISSON_RATIO),
            mass_per_length_kg_per_m: own_rod.map_or(0.0, |rod| rod.mass_per_length_kg_per_m),
        });
        meets_targets(&trial)
    };
    let least_rod_bending_n_m2 = least_passing(1.0, 1e7, &mut with_rod)?;
    let largest_press_force_n = if scene.stand_compliance.is_rigid() {
        None
    } else {
        // The largest passing force: the least passing of its inverse.
        let mut with_force = |inverse_n: f64| -> Result<bool> {
            let mut trial = scene.clone();
            trial.simulation.press_force_n = 1.0 / inverse_n;
            meets_targets(&trial)
        };
        least_passing(1e-3, 2.0, &mut with_force)?.map(|inverse| 1.0 / inverse)
    };
    Ok(Some(StiffnessLimits {
        press_force_n: scene.simulation.press_force_n,
        least_rod_bending_n_m2,
        rod_bending_n_m2: own_rod.map(|rod| rod.bending_n_m2),
        largest_press_force_n,
    }))
}

/// [`StiffnessLimits`] as text lines.
pub fn stiffness_text(limits: &StiffnessLimits) -> String {
    let own = limits
        .rod_bending_n_m2
        .map_or("a rigid rod".to_string(), |ei| format!("EI {ei:.4e} N·m²"));
    let least = match limits.least_rod_bending_n_m2 {
        Some(ei) => format!(
            "least rod EI for the targets at {} N: {ei:.4e} N·m² (the scene has {own})\n",
            limits.press_force_n
        ),
        None => format!(
            "least rod EI for the targets at {} N: none (even a rigid rod misses them)\n",
            limits.press_force_n
        ),
    };
    let force = match (
        limits.rod_bending_n_m2.is_some() || limits.largest_press_force_n.is_some(),
        limits.largest_press_force_n,
    ) {
        (_, Some(force)) => format!("largest press force for the targets on this stand: {force:.3} N\n"),
        (true, None) => {
            "largest press force for the targets on this stand: none (even 0.5 N misses them)\n".to_string()
        }
        (false, None) => String::new(),
    };
    format!("\n{least}{force}")
}

/// The format tag of [`DesignReport`]'s JSON.
pub const DESIGN_FORMAT: &str = "basecal/design@1";

/// What `basecal design` found, as data (`--format json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DesignReport {
    /// [`DESIGN_FORMAT`].
    pub format: &'static str,
    /// The scene's name.
    pub scene: String,
    /// Checks that failed.
    pub failed: usize,
    /// Every check, in the order of the text report.
    pub checks: Vec<Check>,
    /// Each stand dimension's effect per unit of error (empty when the plan
    /// cannot be posed: a failed check says why).
    pub stand_sensitivities: Vec<super::budget::StandSensitivity>,
    /// The least rod stiffness and the largest press force for the targets
    /// (`null` without a target or when the plan cannot be posed).
    pub stand_stiffness: Option<StiffnessLimits>,
}

/// Runs every design check of a scene (with `--set` overrides) and the
/// stand sensitivities.
pub fn design_report(scene_path: &Path, overrides: &[Override]) -> Result<(Scene, DesignReport)> {
    let scene = load_scene_with(scene_path, overrides, PlanRanges::Accept)?;
    let checks = check_design(&scene).map_err(|e| super::budget::located(scene_path, e))?;
    let failed = checks.iter().filter(|c| c.verdict == Verdict::Fail).count();
    // Tolerances need the plan to be reachable; a failed check already says why not.
    let stand_sensitivities = super::budget::stand_sensitivities(&scene).unwrap_or_default();
    let stand_stiffness = stiffness_limits(&scene).unwrap_or_default();
    let report = DesignReport {
        format: DESIGN_FORMAT,
        scene: scene.name.clone(),
        failed,
        checks,
        stand_sensitivities,
        stand_stiffness,
    };
    Ok((scene, report))
}
