//! Solve time of `rigid` and `ml` on a 3+3 contact case (UR5e and SCARA,
//! joint readings, tilted stand): `cargo bench --bench solvers`.
//! Targets on a 2-core machine: rigid ≤ 20 µs, ml ≤ 500 µs per solve,
//! including forward kinematics and Jacobians of the six contacts.

#![allow(clippy::expect_used)]
// `criterion_group!` defines a public function that cannot carry a doc comment.
#![allow(missing_docs)]

use std::hint::black_box;
use std::path::Path;

use basecal::fixtures::synthetic::ur5e_scara_setup;
use basecal::readings::{Readings, Sigma};
use basecal::solve::{Method, SolveOptions, solve};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;

fn readings() -> Readings {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let setup = ur5e_scara_setup(&root.join("assets/robots")).expect("setup");
    let nominal = setup.nominal_joints().expect("reachable");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let file = setup
        .readings(&nominal, Some((&Sigma::default(), &mut rng)))
        .expect("readings");
    Readings::from_file(&file, Path::new("<bench>"), root).expect("valid")
}

fn solvers(c: &mut Criterion) {
    let readings = readings();
    let options = SolveOptions::default();
    for method in [Method::Rigid, Method::Ml] {
        c.bench_function(&format!("solve_{}_3+3", method.name()), |b| {
            b.iter(|| solve(black_box(&readings), method, &options).expect("solves"))
        });
    }
}

criterion_group!(benches, solvers);
criterion_main!(benches);
