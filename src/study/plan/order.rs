//! The plan in file order: sorted, ordered for the stand moves, checked as
//! `design` poses it, and its failing contacts replaced.

use indicatif::ProgressBar;

use super::select::select;
use super::{MAX_ORDER_REHEARSALS, MAX_REPAIRS, Pool, RobotSelection};
use crate::error::{Error, Result};
use crate::scene::{PlannedContact, Scene};
use crate::stand::CupReading;
use crate::study::design::check_contact;

/// The plan's file order: robot by robot, the slide cup first, then by
/// slide, rod angle and rod length.
pub(super) fn file_order(a: &PlannedContact, b: &PlannedContact) -> std::cmp::Ordering {
    let cup = |c: &PlannedContact| match c.reading {
        CupReading::Slide { .. } => 0,
        CupReading::Rod { .. } => 1,
    };
    // The sort key: the slide cup has no rod coordinates (0 sorts them equal).
    let key = |c: &PlannedContact| match c.reading {
        CupReading::Slide { slide_m } => [slide_m, 0.0, 0.0],
        CupReading::Rod {
            slide_m,
            rod_angle_rad,
            rod_length_m,
        } => [slide_m, rod_angle_rad, rod_length_m],
    };
    let (ca, cb) = (key(a), key(b));
    (a.robot, cup(a))
        .cmp(&(b.robot, cup(b)))
        .then(ca[0].total_cmp(&cb[0]))
        .then(ca[1].total_cmp(&cb[1]))
        .then(ca[2].total_cmp(&cb[2]))
}

/// Reorders `contacts` (each with its pool joints) so that no stand move
/// between them makes an arm overlap the stand: the first contact whose move
/// does is swapped with a later contact of the same robot, the first swap
/// that moves the first overlap later is kept, and so on, within
/// [`MAX_ORDER_REHEARSALS`] rehearsals. Where no swap helps the order stays,
/// and the repair rounds replace the contact.
fn order_for_stand_moves(
    scene: &Scene,
    contacts: &mut [(PlannedContact, &[f64])],
    progress: &ProgressBar,
    round: usize,
) -> Result<()> {
    let mut trial = scene.clone();
    let mut first_overlap = |contacts: &[(PlannedContact, &[f64])]| -> Result<Option<usize>> {
        trial.contacts = contacts.iter().map(|(c, _)| *c).collect();
        Ok(crate::twin::rehearse_stand_moves(&trial)?.first().map(|o| o.contact))
    };
    let mut rehearsals = 1;
    let Some(mut first) = first_overlap(contacts)? else {
        return Ok(());
    };
    'search: loop {
        for later in first + 1..contacts.len() {
            if contacts[later].0.robot != contacts[first].0.robot {
                continue;
            }
            if rehearsals >= MAX_ORDER_REHEARSALS {
                return Ok(());
            }
            contacts.swap(first, later);
            rehearsals += 1;
            progress.set_message(format!(
                "ordering the stand moves of {} contacts: rehearsal {rehearsals} of at most {MAX_ORDER_REHEARSALS} \
                 (pass {} of at most {})",
                contacts.len(),
                round + 1,
                MAX_REPAIRS + 1
            ));
            match first_overlap(contacts)? {
                None => return Ok(()),
                Some(next) if next > first => {
                    first = next;
                    continue 'search;
                }
                Some(_) => contacts.swap(first, later),
            }
        }
        return Ok(());
    }
}

/// Indices of the contacts that fail a design check when posed in plan
/// order (each robot's IK from its previous contact, as `design` does) or
/// whose stand move makes an arm overlap the stand (rehearsed), and
/// how many land on other joints than `expected` (the pool's IK from home).
fn failures_in_order(scene: &Scene, expected: &[&[f64]]) -> Result<(Vec<(usize, String)>, usize)> {
    let mut last: Vec<Vec<f64>> = scene.robots.iter().map(|r| r.home_joints.clone()).collect();
    let mut failed = Vec::new();
    let mut other_branch = 0;
    for (index, planned) in scene.contacts.iter().enumerate() {
        let mut found = check_contact(scene, planned, "plan", &last[planned.robot])?;
        if found.seat_joints.is_none() {
            found = check_contact(scene, planned, "plan", &scene.robots[planned.robot].home_joints)?;
        }
        if !found.passed() || !found.reachable {
            let reason = found
                .checks
                .iter()
                .find(|c| c.verdict == crate::study::design::Verdict::Fail)
                .map_or_else(|| "not reachable".to_string(), |c| c.detail.clone());
            failed.push((index, reason));
        }
        if let Some(q) = found.seat_joints {
            let apart = q
                .iter()
                .zip(expected[index])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if apart > 1e-3 {
                other_branch += 1;
            }
            last[planned.robot] = q;
        }
    }
    // The stand moves between the contacts, as the twin makes them.
    for overlap in crate::twin::rehearse_stand_moves(scene)? {
        if !failed.iter().any(|(index, _)| *index == overlap.contact) {
            failed.push((overlap.contact, format!("its stand move: {}", overlap.message)));
        }
    }
    failed.sort_by_key(|(index, _)| *index);
    Ok((failed, other_branch))
}

/// The plan in file order must pass `design` as `design` poses it: orders
/// the chosen contacts for the stand moves, checks them in plan order, and
/// replaces the failing ones (excluded, selected again), at most
/// [`MAX_REPAIRS`] times. Returns the scene with the plan as its contacts
/// and how many land on another IK branch than the pool's.
pub(super) fn repair_in_order(
    scene: &Scene,
    counts: &[usize],
    selections: &mut [RobotSelection],
    all_rows: &mut [Pool],
    progress: &ProgressBar,
) -> Result<(Scene, usize)> {
    let path = &scene.path;
    let mut planned_scene = scene.clone();
    let mut other_branch = 0;
    for round in 0..=MAX_REPAIRS {
        let mut contacts: Vec<(PlannedContact, &[f64])> = selections
            .iter()
            .flat_map(|s| {
                s.chosen
                    .iter()
                    .map(|&i| (s.candidates[i].planned, &s.candidates[i].seat_joints[..]))
            })
            .collect();
        contacts.sort_by(|a, b| file_order(&a.0, &b.0));
        progress.set_message(format!(
            "rehearsing the stand moves of {} contacts (pass {} of at most {})",
            contacts.len(),
            round + 1,
            MAX_REPAIRS + 1
        ));
        order_for_stand_moves(scene, &mut contacts, progress, round)?;
        progress.set_message(format!(
            "checking {} contacts in plan order (pass {} of at most {})",
            contacts.len(),
            round + 1,
            MAX_REPAIRS + 1
        ));
        planned_scene.contacts = contacts.iter().map(|(c, _)| *c).collect();
        let expected: Vec<&[f64]> = contacts.iter().map(|(_, q)| *q).collect();
        let (failed, branch) = failures_in_order(&planned_scene, &expected)?;
        other_branch = branch;
        if failed.is_empty() {
            break;
        }
        if round == MAX_REPAIRS {
            return Err(Error::invalid(
                path,
                "contacts",
                format!(
                    "{} planned contacts still fail a design check when posed one after another \
                     (after {MAX_REPAIRS} rounds of replacing them); the first: contact {} ({}), {}",
                    failed.len(),
                    failed[0].0,
                    scene.robots[planned_scene.contacts[failed[0].0].robot].name,
                    failed[0].1
                ),
            ));
        }
        for (index, _) in failed {
            let contact = planned_scene.contacts[index];
            let selection = &mut selections[contact.robot];
            if let Some(i) = selection.candidates.iter().position(|c| c.planned == contact) {
                all_rows[contact.robot].1[i] = true;
            }
        }
        for (robot, selection) in selections.iter_mut().enumerate() {
            let (rows, excluded) = &all_rows[robot];
            let (chosen, log_det, exchanges, passes) = select(rows, counts[robot], excluded);
            if chosen.len() < counts[robot] {
                return Err(Error::invalid(
                    path,
                    "--contacts",
                    format!(
                        "robot '{}' has too few candidates left that pass the design checks in plan order",
                        selection.robot
                    ),
                ));
            }
            selection.chosen = chosen;
            selection.log_det = log_det;
            selection.exchanges += exchanges;
            selection.passes += passes;
        }
    }
    Ok((planned_scene, other_branch))
}
