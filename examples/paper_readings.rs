//! Writes the readings files of the paper's experiments to `scenes/readings/`.
//!
//! `cargo run --example paper_readings [-- --force]`; run from the repository
//! root. Existing files are kept unless `--force` is given. The test
//! `tests/paper_readings_files.rs` checks that the shipped files are what
//! this writes.

use std::path::Path;

use basecal::fixtures::paper::{VARIANTS, experiment, file_name, readings_file, stand_placement};
use basecal::readings::write_readings;

fn main() -> anyhow::Result<()> {
    let force = std::env::args().any(|a| a == "--force");
    let assets = Path::new("assets/robots");
    let out = Path::new("scenes/readings");
    std::fs::create_dir_all(out)?;
    for number in [1, 2] {
        let experiment = experiment(number);
        let placement = stand_placement(
            &experiment,
            &assets.join("paper-6r/robot.urdf"),
            &assets.join("paper-scara/robot.urdf"),
        )?;
        for variant in VARIANTS {
            let file = readings_file(
                &experiment,
                variant,
                &placement,
                "../../assets/robots/paper-6r/robot.urdf",
                "../../assets/robots/paper-scara/robot.urdf",
            );
            let path = out.join(file_name(number, variant));
            write_readings(&file, &path, force)?;
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}
