//! The paper's numbers: on the noise-free experiments the projection method
//! reproduces Table 4's γz, Px, Py, Pz (1.5708; 4, -1, 1 and 6, -4, 1) to
//! 1e-4, and every method recovers the truth; on Table 2's noisy joint values
//! the errors are of the size of Table 5.

// Table 4 prints γz = 1.5708 (π/2 rounded): data, not a constant.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::approx_constant)]

use crate::common::*;
use basecal::readings::Readings;
use basecal::solve::{Method, SolveOptions, paper, solve};

fn load(name: &str) -> Readings {
    Readings::load(&shipped_readings(name)).unwrap()
}

#[test]
fn projection_parameters_reproduce_table_4() {
    for (file, px, py, pz) in [("paper-exp1.json", 4.0, -1.0, 1.0), ("paper-exp2.json", 6.0, -4.0, 1.0)] {
        let readings = load(file);
        let p = paper::project(&readings, "scara").unwrap();
        assert!((p.gamma_z_rad - 1.5708).abs() < 1e-4, "{file}: γz {}", p.gamma_z_rad);
        for (name, got, want) in [
            ("Px1", p.px1_m, px),
            ("Py1", p.py1_m, py),
            ("Px2", p.px2_m, px),
            ("Pz1", p.pz1_m, pz),
            ("Py2", p.py2_m, py),
            ("Pz2", p.pz2_m, pz),
        ] {
            assert!((got - want).abs() < 1e-4, "{file}: {name} {got} vs {want}");
        }
        // R1R2 runs along the reference y axis after de-rotation by γz: the
        // X-Z projection is a point, so βy is not observable; αx is 0.
        assert_eq!(p.beta_y_rad, None, "{file}");
        assert!(p.alpha_x_rad.unwrap().abs() < 1e-4, "{file}");
        assert!(p.rail_tilt_psi_rad.abs() < 1e-12);
        let pose = p.pose();
        let t = pose.translation.vector;
        assert!((t.x - px).abs() < 1e-4 && (t.y - py).abs() < 1e-4 && (t.z - pz).abs() < 1e-4);
    }
}

#[test]
fn every_method_recovers_the_noise_free_experiments() {
    for file in ["paper-exp1.json", "paper-exp2.json"] {
        let readings = load(file);
        for method in Method::ALL {
            let solution = solve(&readings, method, &SolveOptions::default()).unwrap();
            let e = solution.transforms[0].error.unwrap();
            assert!(
                e.tran_m < 1e-9 && e.rot_rad < 1e-9 && e.rot_geodesic_rad < 1e-9,
                "{file} {method:?}: {e:?}"
            );
            assert_eq!(solution.transforms[0].dof.count(), 4, "2 contacts per robot: levelled");
        }
    }
}

#[test]
fn noisy_tables_give_errors_of_table_5_size() {
    // Table 5: e_rot 1e-4..5.4e-4 rad, e_tran 0.14..0.36 mm from one noise draw each.
    // The same draws (Table 2, rounded to 1e-4 rad) must give errors of that order
    // for every method: under 1 mm and 1e-3 rad, and not exact.
    for file in [
        "paper-exp1-lambda0.1.json",
        "paper-exp1-lambda0.5.json",
        "paper-exp2-lambda0.1.json",
        "paper-exp2-lambda0.5.json",
    ] {
        let readings = load(file);
        for method in Method::ALL {
            let solution = solve(&readings, method, &SolveOptions::default()).unwrap();
            let e = solution.transforms[0].error.unwrap();
            assert!(e.tran_m < 1e-3 && e.rot_rad < 1e-3, "{file} {method:?}: {e:?}");
            assert!(e.tran_m > 1e-6, "{file} {method:?}: noise must show: {e:?}");
            assert!(
                solution.suspects.is_empty(),
                "{file} {method:?}: corrected tables are plausible"
            );
        }
    }
}

#[test]
fn ml_flags_the_misprints_of_table_2() {
    // Experiment 1, λ = 0.5: P2 joint 2 printed +1.5710. P1 and P2 are the
    // reference arm's only contacts, so ml names one of them.
    let solution = solve(
        &load("paper-exp1-lambda0.5-literal.json"),
        Method::Ml,
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(solution.chi2_per_dof.unwrap() > 1e3);
    assert_eq!(solution.suspects.len(), 1, "{:?}", solution.suspects);
    assert_eq!(solution.suspects[0].robot, "arm6");
    assert!([0, 1].contains(&solution.suspects[0].contact_index));
    assert!(
        solution
            .notes
            .iter()
            .any(|n| n.contains("implausible residuals for arm6") && n.contains("check contacts[0] and contacts[1]"))
    );

    // Experiment 2, λ = 0.5: P2 joint 2 printed -1.7509 and R1 joint 1 -0.6183:
    // both robots are flagged.
    let solution = solve(
        &load("paper-exp2-lambda0.5-literal.json"),
        Method::Ml,
        &SolveOptions::default(),
    )
    .unwrap();
    let robots: Vec<&str> = solution.suspects.iter().map(|s| s.robot.as_str()).collect();
    assert!(robots.contains(&"arm6") && robots.contains(&"scara"), "{robots:?}");
    let scara = solution.suspects.iter().find(|s| s.robot == "scara").unwrap();
    assert!([2, 3].contains(&scara.contact_index));
    assert!(scara.residual_sigma > 5.0);
}
