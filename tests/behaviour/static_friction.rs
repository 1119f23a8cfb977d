//! The cup's static friction (`stand.cup.static_friction`): a ball whose
//! surface slips over the cup slower than the stick speed is held by it.
//! Under Coulomb's law with one coefficient, a ball pulled just past the
//! edge of its friction band creeps along it for minutes; a static
//! friction above the kinetic one, which a real cup has, stops it.

use basecal::twin::Episode;

use crate::common::{kincal_contact, largest_difference};

/// The kincal scene's `contacts[11]` (the UR5e) alone, at friction 0.9, with `texts` set.
fn creeping_contact(texts: &[&str]) -> basecal::Result<Episode> {
    let mut all = vec!["stand.cup.friction=0.9"];
    all.extend_from_slice(texts);
    kincal_contact(11, &all)
}

/// At friction 0.9 the UR5e's ball at `contacts[11]` (its spring pulls
/// 2.0 N at the seat point, kinetic friction holds a ball from 1.05 N)
/// creeps along the edge of its friction band for more than 20 s before it
/// rests; with static friction 0.95 (still below cot 45° = 1, so the cup
/// can slide a ball down its wall) it sticks, settles within the 5 s
/// watchdog, and reads the same when held 3 s longer (within 1 µrad, 1 µm).
#[test]
fn a_cup_whose_static_friction_exceeds_its_kinetic_stops_a_creep() {
    let with_settle = |texts: &[&str], seconds: f64| {
        let settle = format!("simulation.settle_time_s={seconds}");
        let mut all = texts.to_vec();
        all.push(&settle);
        creeping_contact(&all).unwrap()
    };
    let kinetic = with_settle(&[], 0.05);
    let sticking = ["stand.cup.static_friction=0.95"];
    let (once, longer) = (with_settle(&sticking, 0.05), with_settle(&sticking, 3.0));
    let a = &once.contacts[0];
    let (joint, tip) = largest_difference(&once, &longer);
    println!(
        "kinetic friction only: settled in {:.2} s, {:.1} µm off its seat; static friction 0.95: settled in {:.2} s, \
         {:.1} µm off; 3 s still: joints {:.3} µrad, tip {:.3} µm",
        kinetic.contacts[0].settle_time_s,
        kinetic.contacts[0].seating_error_m() * 1e6,
        a.settle_time_s,
        a.seating_error_m() * 1e6,
        joint * 1e6,
        tip * 1e6
    );
    assert!(
        kinetic.contacts[0].settle_time_s > 20.0,
        "{}",
        kinetic.contacts[0].settle_time_s
    );
    assert!(a.settle_time_s < 5.0, "{}", a.settle_time_s);
    assert!(joint < 1e-6 && tip < 1e-6, "{joint} rad, {tip} m");
}
