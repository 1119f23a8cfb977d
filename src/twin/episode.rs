//! The episode: the runner set up on a world built from the scene, the
//! contacts touched in plan order, and the readings; and the rehearsal of
//! the stand moves alone.

use crate::error::Result;
use crate::scene::Scene;

use super::{
    Episode, NoObserver, Observer, Phase, Profile, Runner, StandGoal, StandMoveOverlap, Streams, TwinWorld,
    readings_file, stand_goal,
};

impl<'a> Runner<'a> {
    /// A runner at the episode's start: the servos on the home joints, the
    /// scene's substeps, unrefined, observed; `overlaps` `Some` for a
    /// rehearsal ([`rehearse_stand_moves`]).
    fn new(
        scene: &'a Scene,
        world: &'a mut TwinWorld,
        observer: &'a mut dyn Observer,
        overlaps: Option<Vec<StandMoveOverlap>>,
    ) -> Runner<'a> {
        Runner {
            scene,
            world,
            observer,
            targets: scene.robots.iter().map(|r| r.home_joints.clone()).collect(),
            episode_limit_s: episode_limit_s(scene),
            profile: Profile::default(),
            step_planned: false,
            contact_substeps: vec![scene.simulation.solver_iterations; scene.robots.len()],
            substeps_now: scene.simulation.solver_iterations,
            contact_pgs_iterations: vec![1; scene.robots.len()],
            pgs_iterations_now: 1,
            refinement: 0,
            observing: true,
            press_deadline_s: None,
            overlaps,
        }
    }
}

/// Rehearses a scene's stand moves in physics as an episode makes them
/// (every arm sent home first, then the stand driven to the contact's pose
/// and locked), without touching: every contact whose stand move makes an arm
/// link overlap the stand, the first overlap of each. Errors are those of the
/// moves themselves (a pose outside the stand's ranges, the watchdog).
///
/// The arms only hold their home poses, so inertias the twin would refuse
/// are balanced for the rehearsal ([`Scene::with_balanced_inertias`]).
pub fn rehearse_stand_moves(scene: &Scene) -> Result<Vec<StandMoveOverlap>> {
    let balanced;
    let scene = if scene.has_unphysical_inertias() {
        balanced = scene.with_balanced_inertias();
        &balanced
    } else {
        scene
    };
    let mut world = TwinWorld::build(scene)?;
    let mut observer = NoObserver;
    let mut runner = Runner::new(scene, &mut world, &mut observer, Some(Vec::new()));
    let mut stand_pose: Option<StandGoal> = None;
    for index in 0..scene.contacts.len() {
        stand_pose = Some(runner.stand_for(index, stand_pose)?);
    }
    Ok(runner.overlaps.unwrap_or_default())
}

/// Runs the episode of `scene` with random draws seeded by `seed`.
pub fn run_episode(scene: &Scene, seed: u64, observer: &mut dyn Observer) -> Result<Episode> {
    run_episode_profiled(scene, seed, observer).map(|(episode, _)| episode)
}

/// [`run_episode`], with where its wall time went, per phase. A watchdog's
/// error where friction holds the ball off its seat says so (a cup whose
/// friction is at least cot(half angle), or a force-mode press whose
/// lateral spring pulls at the seat point at least
/// [`Scene::centring_pull_limit_n`]).
pub fn run_episode_profiled(scene: &Scene, seed: u64, observer: &mut dyn Observer) -> Result<(Episode, Profile)> {
    run_contacts(scene, seed, observer).map_err(|error| with_friction_hint(scene, error))
}

/// The episode's contacts in plan order, then the readings.
fn run_contacts(scene: &Scene, seed: u64, observer: &mut dyn Observer) -> Result<(Episode, Profile)> {
    let mut world = TwinWorld::build(scene)?;
    let mut streams = Streams::new(seed, scene.robots.len());
    let mut runner = Runner::new(scene, &mut world, observer, None);
    runner.profile.start();
    let mut outcomes = Vec::with_capacity(scene.contacts.len());
    let mut stand_pose: Option<StandGoal> = None;
    for (index, planned) in scene.contacts.iter().enumerate() {
        let goal = runner.stand_for(index, stand_pose)?;
        stand_pose = Some(goal);
        let outcome = runner.touch(index, &mut streams)?;
        runner.observer.on_contact(runner.world, &outcome);
        outcomes.push(outcome);
        let next_same = scene
            .contacts
            .get(index + 1)
            .is_some_and(|next| next.robot == planned.robot && stand_goal(&next.reading, stand_pose) == goal);
        if !next_same {
            let home = scene.robots[planned.robot].home_joints.clone();
            runner.move_joints(index, planned.robot, &home, Phase::Retract)?;
        }
    }
    let profile = runner.profile;
    let readings = readings_file(scene, &outcomes, seed);
    let episode = Episode {
        readings,
        contacts: outcomes,
        sim_time_s: world.time_s,
        steps: world.steps,
    };
    Ok((episode, profile))
}

/// The longest an episode may simulate: `watchdog_s` for every phase it can
/// run (per contact: the arms home, the stand move, approach, descent,
/// settle, retract), s ([`crate::scene::episode_limit_s`]; the scene keeps
/// its solver substeps within [`crate::scene::MAX_EPISODE_SUBSTEPS`]).
pub fn episode_limit_s(scene: &Scene) -> f64 {
    crate::scene::episode_limit_s(&scene.simulation, scene.robots.len(), scene.contacts.len())
}

/// A watchdog's error where friction holds the ball off its seat says so:
/// in a cup whose friction holds a ball without any pull
/// ([`Scene::friction_holds_without_pull`]), or where the force-mode press's
/// lateral spring pulls at the seat point at least the
/// [`Scene::centring_pull_limit_n`] of its press. Such a ball may creep
/// along the edge of its friction band for a while before it rests.
fn with_friction_hint(scene: &Scene, error: crate::Error) -> crate::Error {
    let crate::Error::Episode {
        path,
        contact,
        failure: crate::error::EpisodeFailure::Watchdog,
        message,
    } = error
    else {
        return error;
    };
    let hint = if scene.friction_holds_without_pull() {
        let (friction, key) = scene.holding_friction();
        Some(format!(
            "{key} {friction} is at least cot(stand.cup.half_angle_deg {}), so the cup cannot centre the ball \
             and it may creep at the friction cone's edge for a while before it rests: raise simulation.watchdog_s \
             (basecal design checks it)",
            scene.cup.half_angle_deg
        ))
    } else {
        scene.contacts.get(contact).and_then(|planned| {
            let pull_n = scene.seat_pull_n(planned.robot)?;
            let limit_n = scene.centring_pull_limit_n(scene.simulation.press_force_n)?;
            (pull_n >= limit_n).then(|| {
                format!(
                    "the lateral spring of '{}' pulls {pull_n:.2} N at the seat point against the {limit_n:.2} N \
                     from which friction holds a ball, so the ball rests off its seat and may creep along the edge \
                     of its friction band for a while before it rests: raise simulation.watchdog_s (basecal \
                     design: \"the cup centres the ball\")",
                    scene.robots[planned.robot].name
                )
            })
        })
    };
    // Coulomb's law with one coefficient lets such a ball creep for long;
    // a cup's static friction above its kinetic one stops it.
    let stick = if scene.cup.static_friction.is_none() {
        ", or state the cup's static friction (stand.cup.static_friction above stand.cup.friction stops the creep)"
    } else {
        ""
    };
    crate::Error::Episode {
        path,
        contact,
        failure: crate::error::EpisodeFailure::Watchdog,
        message: match hint {
            Some(hint) => format!("{message}; {hint}{stick}"),
            None => message,
        },
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::with_friction_hint;
    use crate::error::{EpisodeFailure, Error};

    fn watchdog(failure: EpisodeFailure) -> Error {
        Error::episode("s.toml", 3, failure, "the needle did not settle")
    }

    /// A watchdog in a 45° cup at friction 1 names the cup's friction; any
    /// other failure, or a cup that can centre the ball, is left as it is.
    #[test]
    fn a_watchdog_in_a_cup_that_cannot_centre_the_ball_says_so() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-exp1.toml");
        let mut scene = crate::scene::load_scene(&path).unwrap();
        let plain = watchdog(EpisodeFailure::Watchdog).to_string();
        assert_eq!(
            with_friction_hint(&scene, watchdog(EpisodeFailure::Watchdog)).to_string(),
            plain
        );
        scene.cup.friction = 1.0;
        let hinted = with_friction_hint(&scene, watchdog(EpisodeFailure::Watchdog)).to_string();
        assert!(
            hinted.starts_with(&plain)
                && hinted.ends_with(
                    "; stand.cup.friction 1 is at least cot(stand.cup.half_angle_deg 45), so the cup cannot centre \
                     the ball and it may creep at the friction cone's edge for a while before it rests: raise \
                     simulation.watchdog_s (basecal design checks it), or state the cup's static friction \
                     (stand.cup.static_friction above stand.cup.friction stops the creep)"
                ),
            "{hinted}"
        );
        // A stated static friction is the one that holds, and the hint no
        // longer asks for it.
        scene.cup.friction = 0.9;
        scene.cup.static_friction = Some(1.2);
        let hinted = with_friction_hint(&scene, watchdog(EpisodeFailure::Watchdog)).to_string();
        assert!(
            hinted.ends_with(
                "; stand.cup.static_friction 1.2 is at least cot(stand.cup.half_angle_deg 45), so the cup cannot \
                 centre the ball and it may creep at the friction cone's edge for a while before it rests: raise \
                 simulation.watchdog_s (basecal design checks it)"
            ),
            "{hinted}"
        );
        scene.cup.static_friction = None;
        let collision = watchdog(EpisodeFailure::Collision).to_string();
        assert_eq!(
            with_friction_hint(&scene, watchdog(EpisodeFailure::Collision)).to_string(),
            collision
        );

        // A press whose spring friction can hold against: 20 000 N/m × 1 mm
        // = 20 N at the seat against the 14.78 N friction 0.15 holds from at
        // 20 N in a 45° cup (contacts[3] is the SCARA's).
        scene.cup.friction = 0.15;
        scene.teaching_error_m = 1e-3;
        for robot in &mut scene.robots {
            robot.press.lateral_stiffness_n_per_m = 20_000.0;
        }
        let hinted = with_friction_hint(&scene, watchdog(EpisodeFailure::Watchdog)).to_string();
        assert!(
            hinted.starts_with(&plain)
                && hinted.contains(
                    "; the lateral spring of 'scara' pulls 20.00 N at the seat point against the 14.78 N from which \
                     friction holds a ball"
                ),
            "{hinted}"
        );
    }
}
