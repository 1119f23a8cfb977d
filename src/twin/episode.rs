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

/// [`run_episode`], with where its wall time went, per phase.
pub fn run_episode_profiled(scene: &Scene, seed: u64, observer: &mut dyn Observer) -> Result<(Episode, Profile)> {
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
