//! The paper's Table 5 in context: 1000 fast (not simulated) trials of each
//! experiment at λ = 0.1 and 0.5 (Eq. 12 noise on every joint reading, no
//! seating error, as in the paper's simulation), the distribution of e_tran
//! and e_rot per method, and where the paper's single draw falls in the
//! `paper` method's distribution. Prints a Markdown table and writes
//! `docs/table5-sweep.svg` (box plots with the paper's values marked).
//!
//! `cargo run --release --example table5_sweep [-- --force]`, from the repository root.

use std::path::{Path, PathBuf};

use basecal::solve::Method;
use basecal::study::overrides::{Override, Vary};
use basecal::study::plot::{BoxGroup, BoxSeries, Marker, Panel, box_plots_svg, box_stats};
use basecal::study::sweep::{Mode, SweepSpec, run_sweep};

/// The fraction of samples below `value`, in percent.
fn percentile_rank(samples: &[f64], value: f64) -> f64 {
    100.0 * samples.iter().filter(|s| **s < value).count() as f64 / samples.len().max(1) as f64
}

fn main() -> anyhow::Result<()> {
    let force = std::env::args().any(|a| a == "--force");
    let svg_path = Path::new("docs/table5-sweep.svg");
    // (scene, experiment, paper's e_rot rad and e_tran mm at λ = 0.1 and 0.5)
    let experiments = [
        ("paper-exp1.toml", 1, [(0.00010, 0.14), (0.00017, 0.22)]),
        ("paper-exp2.toml", 2, [(0.00014, 0.14), (0.00054, 0.36)]),
    ];
    let trials = 1000;
    let mut tran_groups = Vec::new();
    let mut rot_groups = Vec::new();
    println!(
        "| exp | λ | paper (Table 5) e_tran mm / e_rot mrad | method | e_tran mm mean / median / p95 | e_rot mrad mean / median / p95 | paper's draw at percentile (e_tran / e_rot) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (scene, number, paper) in experiments {
        let spec = SweepSpec {
            scene_path: PathBuf::from("scenes").join(scene),
            overrides: vec![Override::parse("design.seating_sigma_m=0").map_err(anyhow::Error::msg)?],
            varies: vec![Vary::parse("sensors.joint.lambda=0.1,0.5").map_err(anyhow::Error::msg)?],
            trials,
            mode: Mode::Fast,
            methods: Method::ALL.to_vec(),
            calibration: None,
            shard: None,
            jobs: std::thread::available_parallelism().map_or(1, usize::from),
            progress: false,
        };
        let (table, _) = run_sweep(&spec)?;
        for (case, (paper_rot_rad, paper_tran_mm)) in paper.into_iter().enumerate() {
            let lambda = if case == 0 { 0.1 } else { 0.5 };
            let mut tran_series = Vec::new();
            let mut rot_series = Vec::new();
            for (m, method) in table.methods.iter().enumerate() {
                let tran: Vec<f64> = table
                    .case_rows(case)
                    .filter_map(|r| r.methods[m].map(|e| e.e_tran_mm))
                    .collect();
                let rot: Vec<f64> = table
                    .case_rows(case)
                    .filter_map(|r| r.methods[m].map(|e| e.e_rot_mrad))
                    .collect();
                let (Some(t), Some(r)) = (box_stats(&tran), box_stats(&rot)) else {
                    anyhow::bail!("{scene} λ = {lambda}: {} solved no trial", method.name());
                };
                let rank = if *method == Method::Paper {
                    format!(
                        "{:.0} / {:.0}",
                        percentile_rank(&tran, paper_tran_mm),
                        percentile_rank(&rot, paper_rot_rad * 1e3)
                    )
                } else {
                    String::new()
                };
                println!(
                    "| {number} | {lambda} | {paper_tran_mm:.2} / {:.2} | {} | {:.3} / {:.3} / {:.3} | {:.3} / {:.3} / {:.3} | {rank} |",
                    paper_rot_rad * 1e3,
                    method.name(),
                    t.mean,
                    t.median,
                    t.p95,
                    r.mean,
                    r.median,
                    r.p95
                );
                tran_series.push(BoxSeries {
                    label: method.name().to_string(),
                    values: tran,
                });
                rot_series.push(BoxSeries {
                    label: method.name().to_string(),
                    values: rot,
                });
            }
            let label = format!("exp {number}, λ = {lambda}");
            tran_groups.push(BoxGroup {
                label: label.clone(),
                series: tran_series,
                markers: vec![Marker {
                    label: "paper".to_string(),
                    value: paper_tran_mm,
                }],
            });
            rot_groups.push(BoxGroup {
                label,
                series: rot_series,
                markers: vec![Marker {
                    label: "paper".to_string(),
                    value: paper_rot_rad * 1e3,
                }],
            });
        }
    }
    let svg = box_plots_svg(
        &format!("The paper's Table 5 in context: {trials} trials per experiment and λ"),
        "FAST MODE, NOT SIMULATED: Eq. 12 joint noise, nominal FK, no seating error; dashed: the paper's draw",
        &[
            Panel {
                title: "translation error e_tran".to_string(),
                y_label: "e_tran (mm)".to_string(),
                groups: tran_groups,
            },
            Panel {
                title: "rotation error e_rot (the paper's metric)".to_string(),
                y_label: "e_rot (mrad)".to_string(),
                groups: rot_groups,
            },
        ],
    );
    basecal::readings::write_new_file(svg_path, &svg, force)?;
    println!("\nplot written to {}", svg_path.display());
    Ok(())
}
