//! The twin's seating against the ball-in-cone law. A ball pressed with an
//! axial force F into a cone whose wall rises at θ from the cup plane, with
//! friction μ (φ = atan μ), held across the axis by a spring k anchored a
//! teaching offset e0 from the axis, and sliding in slowly from where it
//! landed, comes to rest off the axis by `max(0, e0 − F·tan(θ − φ)/k)`
//! (the outer edge of the band where friction can hold it), and stays where
//! it lands when θ ≤ φ. The twin knows nothing of this law: the offset comes
//! from the contacts rapier solves, the force-mode press of arm6 providing k
//! and F (paper-exp1, first contact, exact robots).
//!
//! The law is quasi-static, so the press's lateral damping is raised to
//! 3000 N·s/m (overdamped at k = 20 000 N/m): with the default 100 N·s/m the
//! ball slides past the law's point and sticks further in (measured: near
//! the band's inner edge, e0 − F·tan(θ + φ)/k, for μ = 0.05 and 5 N), which
//! statics allows. Where the law says the ball slides, the twin must rest
//! within 15 µm of it; where it says the ball sticks, the twin must keep at
//! least 80 % of the friction's effect (measured: rapier lets it creep 4
//! and 72 µm of the way to the frictionless point).
//!
//! The cup itself: the ball meets the true cone (`stand.cup.contact =
//! "cone"`, 24 facets finding its contacts) and rests within 10 µm of where
//! it rests in a cup of 192 facets, at corners of issue 21's range (half
//! angle 45-65°, e0 up to 2.5 mm, μ up to 0.5, k 1000-5000 N/m, F 10-30 N;
//! the whole grid: `cargo run --release --example cone_facets`), where 24
//! facets rest 44 µm off.
//!
//! `cargo test --test behaviour ball_in_cone -- --nocapture` prints the tables.

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{NoObserver, run_episode};

/// (half angle °, μ, k N/m, F N, e0 mm)
const CASES: [(f64, f64, f64, f64, f64); 10] = [
    (45.0, 0.05, 2000.0, 20.0, 2.0),
    (45.0, 0.3, 2000.0, 20.0, 2.0),
    (45.0, 0.05, 20000.0, 5.0, 2.0),
    (45.0, 0.3, 20000.0, 5.0, 2.0),
    (45.0, 0.05, 20000.0, 20.0, 2.0),
    (45.0, 0.3, 20000.0, 20.0, 2.0),
    (45.0, 0.05, 20000.0, 5.0, 0.5),
    (45.0, 0.3, 20000.0, 5.0, 0.5),
    (70.0, 0.5, 2000.0, 20.0, 1.0),
    (70.0, 1.0, 20000.0, 5.0, 2.0),
];

fn law_offset_m(half_angle_deg: f64, friction: f64, stiffness: f64, force: f64, e0_m: f64) -> f64 {
    let wall = (90.0 - half_angle_deg).to_radians();
    let friction_angle = friction.atan();
    if wall <= friction_angle {
        return e0_m;
    }
    (e0_m - force * (wall - friction_angle).tan() / stiffness).max(0.0)
}

#[test]
fn seating_follows_the_ball_in_cone_law() {
    println!(
        "| half angle ° | θ ° | μ | k N/m | F N | e0 mm | law mm | law at μ = 0 mm | landed mm | twin mm | twin − law µm | friction kept |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for (half_angle, friction, stiffness, force, e0_mm) in CASES {
        let overrides: Vec<Override> = [
            format!("stand.cup.half_angle_deg={half_angle}"),
            format!("stand.cup.friction={friction}"),
            format!("robots.*.press.lateral_stiffness_n_per_m={stiffness}"),
            format!("simulation.press_force_n={force}"),
            format!("teaching_error_m={}", e0_mm * 1e-3),
            // A stiff spring against friction creeps for seconds before it settles.
            "simulation.watchdog_s=30".to_string(),
            // Overdamped across the axis: the ball slides in without overshoot.
            "robots.arm6.press.lateral_damping_n_s_per_m=3000".to_string(),
        ]
        .iter()
        .map(|text| Override::parse(text).unwrap())
        .collect();
        let mut scene = load_scene_with(Path::new("scenes/paper-exp1.toml"), &overrides, PlanRanges::Check).unwrap();
        // Only the first contact is looked at.
        scene.contacts.truncate(1);
        let episode = run_episode(&scene, scene.seed, &mut NoObserver).unwrap();
        let contact = &episode.contacts[0];
        assert_eq!(scene.robots[contact.robot].name, "arm6");
        let axis = scene.world_from_stand.rotation * nalgebra::Vector3::z();
        let across = |point: nalgebra::Vector3<f64>| {
            let offset = point - contact.seat_world_m;
            (offset - axis * axis.dot(&offset)).norm()
        };
        let lateral_m = across(contact.tip_world_m);
        let landed_m = across(contact.landing_world_m.expect("a force-mode press lands"));
        let sticks = (90.0 - half_angle).to_radians() <= friction.atan();
        // Where the ball sticks, the law says it stays where it landed.
        let law_m = if sticks {
            landed_m
        } else {
            law_offset_m(half_angle, friction, stiffness, force, e0_mm * 1e-3)
        };
        let frictionless_m = law_offset_m(half_angle, 0.0, stiffness, force, e0_mm * 1e-3);
        let difference_m = lateral_m - law_m;
        let kept = if law_m - frictionless_m > 1e-6 {
            format!("{:.2}", (lateral_m - frictionless_m) / (law_m - frictionless_m))
        } else {
            "–".to_string()
        };
        println!(
            "| {half_angle} | {} | {friction} | {stiffness} | {force} | {e0_mm} | {:.4} | {:.4} | {:.4} | {:.4} | {:.1} | {kept} |",
            90.0 - half_angle,
            law_m * 1e3,
            frictionless_m * 1e3,
            landed_m * 1e3,
            lateral_m * 1e3,
            difference_m * 1e6
        );
        let outside = if sticks {
            // At least 80 % of the friction's effect kept, 10 µm either side.
            let kept_at_least_m = frictionless_m + 0.8 * (law_m - frictionless_m);
            lateral_m > law_m + 10e-6 || lateral_m < kept_at_least_m - 10e-6
        } else {
            difference_m.abs() > 15e-6
        };
        if outside {
            failures.push(format!(
                "half angle {half_angle}°, μ {friction}, k {stiffness}, F {force}, e0 {e0_mm} mm: law {:.4} mm, landed {:.4} mm, twin {:.4} mm",
                law_m * 1e3,
                landed_m * 1e3,
                lateral_m * 1e3
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "off the law (sliding: 15 µm; sticking: 80 % of the friction kept):\n{}",
        failures.join("\n")
    );
}

/// The ball's rest across the cup axis, m (paper-exp1's arm6, first
/// contact, overdamped across the axis and settled to 2 µm/s), in a cup
/// whose ball meets `contact` ("cone" or "facets") with `segments` facets.
fn rest_across_m(case: (f64, f64, f64, f64, f64), contact: &str, segments: usize) -> nalgebra::Vector3<f64> {
    let (half_angle, friction, stiffness, force, e0_mm) = case;
    let overrides: Vec<Override> = [
        format!("stand.cup.half_angle_deg={half_angle}"),
        format!("stand.cup.friction={friction}"),
        format!("robots.*.press.lateral_stiffness_n_per_m={stiffness}"),
        format!("simulation.press_force_n={force}"),
        format!("teaching_error_m={}", e0_mm * 1e-3),
        format!("stand.cup.contact={contact}"),
        format!("stand.cup.segments={segments}"),
        "simulation.settle_speed_m_per_s=2e-6".to_string(),
        "simulation.settle_time_s=0.3".to_string(),
        "simulation.watchdog_s=60".to_string(),
        "robots.arm6.press.lateral_damping_n_s_per_m=3000".to_string(),
    ]
    .iter()
    .map(|text| Override::parse(text).unwrap())
    .collect();
    let mut scene = load_scene_with(Path::new("scenes/paper-exp1.toml"), &overrides, PlanRanges::Check).unwrap();
    scene.contacts.truncate(1);
    let episode = run_episode(&scene, scene.seed, &mut NoObserver).unwrap();
    let contact = &episode.contacts[0];
    let axis = scene.world_from_stand.rotation * nalgebra::Vector3::z();
    let offset = contact.tip_world_m - contact.seat_world_m;
    offset - axis * axis.dot(&offset)
}

/// Issue 21's bad case (45°, μ 0.5, 5000 N/m, 30 N, e0 2.5 mm): the ball
/// slides in to the friction band's edge and stops there, 0.48 mm off the
/// axis, where friction holds it against the spring. Until friction was
/// solved in rapier's biased pass too, the cone ball crept on from there
/// to 4.9 µm from the axis, settled at rest (the settle's drift limits
/// following the press's 0.6 s time constant), while 192 facets held it.
const CREEPING_CASE: (f64, f64, f64, f64, f64) = (45.0, 0.5, 5000.0, 30.0, 2.5);

#[test]
fn the_cone_cup_rests_where_a_fine_faceted_cup_does_at_the_friction_bands_edge() {
    let cone = rest_across_m(CREEPING_CASE, "cone", 24).norm();
    let reference = rest_across_m(CREEPING_CASE, "facets", 192).norm();
    println!("cone {cone} m, 192 facets {reference} m");
    // Off the axis, at the band's edge: not met by centring.
    assert!(reference > 0.4e-3, "192 facets rest {reference} m off the axis");
    assert!(
        (cone - reference).abs() < 10e-6,
        "cone {cone} m, 192 facets {reference} m"
    );
}

#[test]
fn the_cone_cup_rests_within_10_um_of_a_fine_faceted_cup() {
    // (half angle °, μ, k N/m, F N, e0 mm): frictionless sliding at 45°,
    // sticking where it landed at 65° (the band's edge is the test above).
    let cases = [(45.0, 0.0, 5000.0, 10.0, 2.5), (65.0, 0.5, 1000.0, 10.0, 2.5)];
    println!("| half angle ° | μ | k N/m | F N | e0 mm | cone, 24 facets mm | 192 facets mm | Δ offset µm |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut failures = Vec::new();
    for case in cases {
        let cone = rest_across_m(case, "cone", 24).norm();
        let reference = rest_across_m(case, "facets", 192).norm();
        let (half_angle, friction, stiffness, force, e0_mm) = case;
        println!(
            "| {half_angle} | {friction} | {stiffness} | {force} | {e0_mm} | {:.4} | {:.4} | {:.1} |",
            cone * 1e3,
            reference * 1e3,
            (cone - reference) * 1e6
        );
        // Every case rests off the axis: the bound is not met by centring.
        assert!(
            reference > 0.4e-3,
            "{case:?}: the reference rests {reference} m off the axis"
        );
        if (cone - reference).abs() > 10e-6 {
            failures.push(format!("{case:?}: cone {cone} m, 192 facets {reference} m"));
        }
    }
    // The bound is one 24 facets miss at the band's edge.
    let facets = rest_across_m(CREEPING_CASE, "facets", 24).norm();
    let reference = rest_across_m(CREEPING_CASE, "facets", 192).norm();
    println!("24 facets at the band's edge: {:.4} mm", facets * 1e3);
    assert!(
        (facets - reference).abs() > 20e-6,
        "24 facets rest {facets} m, 192 {reference} m"
    );
    assert!(
        failures.is_empty(),
        "more than 10 µm from 192 facets:\n{}",
        failures.join("\n")
    );
}
