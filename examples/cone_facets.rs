//! Where the needle ball rests in a cup against how the cup is built: the
//! ball-in-cone cases of issue 21's item 6 (every corner of half angle 45
//! and 65°, teaching error e0 0 and 2.5 mm, friction μ 0 and 0.5, lateral
//! stiffness k 1000 and 5000 N/m, press force F 10 and 30 N, and the centre
//! of that box) and the cases of `tests/behaviour/ball_in_cone.rs` that
//! rest off the axis, for each cup given as `cone:N` (the ball meets the
//! true cone, N facets find its contacts) or `facets:N` (the ball meets N
//! facets); each case's rest against the last cup given (the reference).
//! paper-exp1's arm6, first contact, the press overdamped across the axis
//! (3000 N·s/m, as in the ball-in-cone test) and settled to 2 µm/s, so
//! the cups compare geometry, not dynamics.
//!
//! `cargo run --release --example cone_facets -- cone:24 facets:24 facets:96 facets:192`
//! (the default cups); `--case 45,0.5,5000,30,2.5` runs one case (half
//! angle °, μ, k N/m, F N, e0 mm), `--set KEY=VALUE` changes a scene key in
//! every episode (after the example's own).

use std::path::Path;

use basecal::scene::PlanRanges;
use basecal::study::overrides::{Override, load_scene_with};
use basecal::twin::{NoObserver, run_episode};
use nalgebra::Vector3;

/// (half angle °, μ, k N/m, F N, e0 mm).
type Case = (f64, f64, f64, f64, f64);

/// The cases: item 6's corners and centre, then the ball-in-cone test's
/// off-axis cases.
fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for half_angle in [45.0, 65.0] {
        for e0_mm in [0.0, 2.5] {
            for friction in [0.0, 0.5] {
                for stiffness in [1000.0, 5000.0] {
                    for force in [10.0, 30.0] {
                        cases.push((half_angle, friction, stiffness, force, e0_mm));
                    }
                }
            }
        }
    }
    cases.push((55.0, 0.25, 2500.0, 20.0, 1.25));
    cases.extend([
        (45.0, 0.05, 20000.0, 5.0, 2.0),
        (45.0, 0.3, 20000.0, 5.0, 2.0),
        (45.0, 0.05, 20000.0, 20.0, 2.0),
        (45.0, 0.3, 20000.0, 20.0, 2.0),
        (70.0, 0.5, 2000.0, 20.0, 1.0),
        (70.0, 1.0, 20000.0, 5.0, 2.0),
    ]);
    cases
}

/// A cup: whether the ball meets the true cone, and the facet count.
#[derive(Clone, Copy)]
struct Cup {
    cone: bool,
    segments: usize,
}

impl Cup {
    fn parse(text: &str) -> Result<Cup, String> {
        let (kind, count) = text
            .split_once(':')
            .ok_or_else(|| format!("{text}: expected cone:N or facets:N"))?;
        let segments = count.parse::<usize>().map_err(|e| format!("{text}: {e}"))?;
        match kind {
            "cone" => Ok(Cup { cone: true, segments }),
            "facets" => Ok(Cup { cone: false, segments }),
            _ => Err(format!("{text}: expected cone:N or facets:N")),
        }
    }

    fn label(&self) -> String {
        format!("{}:{}", if self.cone { "cone" } else { "facets" }, self.segments)
    }
}

/// The ball's rest across the cup axis (tip minus seat point, the axial
/// part removed), world frame, m.
fn rest_across_m(case: Case, cup: Cup, extra: &[String]) -> Result<Vector3<f64>, String> {
    let (half_angle, friction, stiffness, force, e0_mm) = case;
    let overrides = vec![
        format!("stand.cup.half_angle_deg={half_angle}"),
        format!("stand.cup.friction={friction}"),
        format!("robots.*.press.lateral_stiffness_n_per_m={stiffness}"),
        format!("simulation.press_force_n={force}"),
        format!("teaching_error_m={}", e0_mm * 1e-3),
        format!("stand.cup.segments={}", cup.segments),
        format!("stand.cup.contact={}", if cup.cone { "cone" } else { "facets" }),
        // At rest, not merely slow: the ball creeps along the edge of the
        // friction band for seconds, at up to tens of µm/s.
        "simulation.settle_speed_m_per_s=2e-6".to_string(),
        "simulation.settle_time_s=0.3".to_string(),
        "simulation.watchdog_s=60".to_string(),
        // Overdamped across the axis, as in the ball-in-cone test: the ball
        // slides in without overshoot. (With less damping it slides past
        // the law's point, and where in the friction band it stops depends
        // on how fast it came, not on the cup.)
        "robots.arm6.press.lateral_damping_n_s_per_m=3000".to_string(),
    ]
    .into_iter()
    .chain(extra.iter().cloned())
    .collect::<Vec<_>>();
    let overrides = overrides
        .iter()
        .map(|text| Override::parse(text))
        .collect::<Result<Vec<_>, _>>()?;
    let mut scene = load_scene_with(Path::new("scenes/paper-exp1.toml"), &overrides, PlanRanges::Check)
        .map_err(|e| e.to_string())?;
    // Only the first contact is looked at.
    scene.contacts.truncate(1);
    let episode = run_episode(&scene, scene.seed, &mut NoObserver).map_err(|e| e.to_string())?;
    let contact = episode.contacts.first().ok_or("no contact")?;
    let axis = scene.world_from_stand.rotation * Vector3::z();
    let offset = contact.tip_world_m - contact.seat_world_m;
    Ok(offset - axis * axis.dot(&offset))
}

fn main() -> Result<(), String> {
    let mut cups = Vec::new();
    let mut extra = Vec::new();
    let mut only: Option<Case> = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            // Another scene key for every episode, as `basecal run --set`.
            "--set" => extra.push(args.next().ok_or("--set needs KEY=VALUE")?),
            // One case: half angle °, μ, k N/m, F N, e0 mm.
            "--case" => {
                let text = args.next().ok_or("--case needs h,mu,k,F,e0")?;
                let v = text
                    .split(',')
                    .map(|x| x.parse::<f64>().map_err(|e| format!("{text}: {e}")))
                    .collect::<Result<Vec<_>, _>>()?;
                let [h, mu, k, f, e0] = v[..] else {
                    return Err(format!("{text}: expected five numbers"));
                };
                only = Some((h, mu, k, f, e0));
            }
            _ => cups.push(Cup::parse(&arg)?),
        }
    }
    if cups.is_empty() {
        cups = ["cone:24", "facets:24", "facets:96", "facets:192"]
            .iter()
            .map(|text| Cup::parse(text))
            .collect::<Result<_, _>>()?;
    }
    let reference = *cups.last().ok_or("no cup")?;
    let others = &cups[..cups.len() - 1];
    println!(
        "Rest offset from the axis, mm, per cup; |Δ offset| and |Δ rest| (the rest point across the axis) against {}, µm.",
        reference.label()
    );
    println!(
        "| half angle ° | μ | k N/m | F N | e0 mm | {} | {} |",
        cups.iter()
            .map(|c| format!("{} mm", c.label()))
            .collect::<Vec<_>>()
            .join(" | "),
        others
            .iter()
            .map(|c| format!("{0} Δ offset µm | {0} Δ rest µm", c.label()))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!(
        "|---|---|---|---|---|{}{}",
        "---|".repeat(cups.len()),
        "---|---|".repeat(others.len())
    );
    let mut worst = vec![(0.0_f64, 0.0_f64); others.len()];
    let cases = only.map_or_else(cases, |case| vec![case]);
    for case in cases {
        let rests = cups
            .iter()
            .map(|&cup| rest_across_m(case, cup, &extra).map_err(|e| format!("{}: {e}", cup.label())))
            .collect::<Result<Vec<_>, _>>();
        let rests = match rests {
            Ok(rests) => rests,
            Err(e) => {
                println!("| {case:?}: {e} |");
                continue;
            }
        };
        let reference_rest = rests[rests.len() - 1];
        let differences: Vec<(f64, f64)> = rests[..others.len()]
            .iter()
            .map(|rest| {
                (
                    (rest.norm() - reference_rest.norm()).abs(),
                    (rest - reference_rest).norm(),
                )
            })
            .collect();
        for (w, d) in worst.iter_mut().zip(&differences) {
            *w = (w.0.max(d.0), w.1.max(d.1));
        }
        let (half_angle, friction, stiffness, force, e0_mm) = case;
        println!(
            "| {half_angle} | {friction} | {stiffness} | {force} | {e0_mm} | {} | {} |",
            rests
                .iter()
                .map(|r| format!("{:.4}", r.norm() * 1e3))
                .collect::<Vec<_>>()
                .join(" | "),
            differences
                .iter()
                .map(|(offset, rest)| format!("{:.1} | {:.1}", offset * 1e6, rest * 1e6))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
    for (cup, (offset, rest)) in others.iter().zip(worst) {
        println!(
            "{} against {}: largest |Δ offset| {:.1} µm, largest |Δ rest| {:.1} µm",
            cup.label(),
            reference.label(),
            offset * 1e6,
            rest * 1e6
        );
    }
    Ok(())
}
