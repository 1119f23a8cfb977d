//! Prints, for the paper's noisy readings (Table 2), each method's e_rot and
//! e_tran next to the paper's Table 5, as a Markdown table.
//!
//! `cargo run --release --example table5`, from the repository root.

use std::path::Path;

use basecal::readings::Readings;
use basecal::solve::{Method, SolveOptions, solve};

fn main() -> anyhow::Result<()> {
    // (file, experiment, λ, paper's e_rot rad, paper's e_tran mm)
    let rows = [
        ("paper-exp1-lambda0.1.json", 1, 0.1, 0.00010, 0.14),
        ("paper-exp1-lambda0.5.json", 1, 0.5, 0.00017, 0.22),
        ("paper-exp2-lambda0.1.json", 2, 0.1, 0.00014, 0.14),
        ("paper-exp2-lambda0.5.json", 2, 0.5, 0.00054, 0.36),
    ];
    println!(
        "| exp | λ | paper (Table 5) e_rot / e_tran | method | e_rot rad | geodesic rad | e_tran mm | ml 1σ yaw rad | ml 1σ xyz mm |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (file, number, lambda, paper_rot, paper_tran) in rows {
        let readings = Readings::load(&Path::new("scenes/readings").join(file))?;
        for method in Method::ALL {
            let solution = solve(&readings, method, &SolveOptions::default())?;
            let t = &solution.transforms[0];
            let Some(e) = t.error else {
                anyhow::bail!("{file} has no truth")
            };
            let (yaw, xyz) = match t.std {
                Some(s) => (
                    format!("{:.1e}", s.rpy_rad[2]),
                    format!(
                        "{:.2} {:.2} {:.2}",
                        s.xyz_m[0] * 1e3,
                        s.xyz_m[1] * 1e3,
                        s.xyz_m[2] * 1e3
                    ),
                ),
                None => ("-".into(), "-".into()),
            };
            println!(
                "| {number} | {lambda} | {paper_rot:.5} / {paper_tran:.2} | {} | {:.5} | {:.5} | {:.3} | {yaw} | {xyz} |",
                method.name(),
                e.rot_rad,
                e.rot_geodesic_rad,
                e.tran_m * 1e3
            );
        }
    }
    Ok(())
}
