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
//! least 80 % of the friction's effect (measured: rapier lets it creep 3
//! and 71 µm of the way to the frictionless point).
//!
//! `cargo test --test behaviour ball_in_cone -- --nocapture` prints the table.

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
