//! Writes readings for `basecal solve --calibrate`: the UR5e and SCARA of
//! scenes/ur5e-scara-6m.toml with that scene's as-built joint-zero and
//! link-length errors, 24 stand contacts each (no physics: position-only IK
//! of the as-built chains), every sensor and the seating with the default σ.
//!
//! `cargo run --release --no-default-features --example calibration_readings -- OUT.json [SEED]`

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use rand::SeedableRng as _;

use basecal::fixtures::synthetic::{SCARA_CALIBRATION_ARM, UR5E_CALIBRATION_ARM, calibration_readings};
use basecal::readings::{Sigma, write_readings};
use basecal::scene::PlanRanges;
use basecal::study::overrides::load_scene_with;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().context("usage: calibration_readings OUT.json [SEED]")?);
    let seed: u64 = match args.next() {
        Some(text) => text
            .parse()
            .with_context(|| format!("seed '{text}' is not a whole number"))?,
        None => 1,
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scene = load_scene_with(&root.join("scenes/ur5e-scara-6m.toml"), &[], PlanRanges::Check)?;
    let error_of = |name: &str| {
        scene
            .robots
            .iter()
            .find(|r| r.name == name)
            .map(|r| r.as_built_correction.clone())
            .with_context(|| format!("the scene has no robot '{name}'"))
    };
    let errors = [error_of("ur5e")?, error_of("scara")?];
    let sigma = Sigma::default();
    let mut noise = rand_chacha::ChaCha8Rng::seed_from_u64(seed.wrapping_add(1000));
    let file = calibration_readings(
        &root.join("assets/robots"),
        [&UR5E_CALIBRATION_ARM, &SCARA_CALIBRATION_ARM],
        &errors,
        24,
        seed,
        Some((&sigma, &mut noise)),
    )?;
    write_readings(&file, &out, false)?;
    println!("wrote {}", out.display());
    Ok(())
}
