//! The N-mass chain on CVODE: bgl's compiled equations against the same equations written
//! by hand in Rust, on the same solver path, settings and linear solver.
//!
//! `cargo bench --bench chain` prints both times per N; their ratio is bgl's overhead.

use bgl::generate::HandChain as Chain;
use bgl::pipeline::{self, SimulationOptions};
use bgl::solve::{self, jacobian_pattern, matrix_for, LinearSolver, Matrix, OdeSystem};
use bgl::source::Sources;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("chain");
    group.sample_size(10);
    // The linear solver auto chooses (dense at 10, band above), and sparse at 1000.
    let cases = [
        (10, LinearSolver::Auto),
        (100, LinearSolver::Auto),
        (1000, LinearSolver::Auto),
        (1000, LinearSolver::Sparse),
        (10000, LinearSolver::Auto),
    ];
    // `cargo test --all-targets` runs this once per case, unoptimised, as a check that
    // it works: there the small cases are enough.
    let timing = std::env::args().any(|a| a == "--bench");
    for (n, choice) in cases.into_iter().filter(|&(n, _)| timing || n <= 100) {
        let mut sources = Sources::new();
        let analysis = pipeline::analyse(&mut sources, "chain.bgl", &bgl::generate::chain(n))
            .expect("the chain analyses");
        let options = SimulationOptions {
            rtol: Some(1e-6),
            atol: Some(1e-8),
            ..SimulationOptions::default()
        };
        let mut prepared = pipeline::prepare(&analysis, &options).expect("prepares");
        let settings = prepared.settings.clone();
        let matrix = matrix_for(
            prepared.program.n,
            prepared.program.jacobian_pattern(),
            choice,
        );
        let mut chain = Chain { n };
        // The same kind of matrix for the hand-written equations, on their own pattern.
        let hand_choice = match matrix {
            Matrix::Dense => LinearSolver::Dense,
            Matrix::Band(..) => LinearSolver::Band,
            Matrix::Sparse(_) => LinearSolver::Sparse,
        };
        let hand_matrix = matrix_for(2 * n, &jacobian_pattern(&mut chain), hand_choice);
        // Both must give the same answer, or the comparison means nothing.
        let (ours, our_stats) =
            solve::integrate(&mut prepared.program, &prepared.y0, &settings, &matrix)
                .expect("bgl integrates");
        let (theirs, their_stats) =
            solve::integrate(&mut chain, &vec![0.0; 2 * n], &settings, &hand_matrix)
                .expect("hand-written integrates");
        let p1 = prepared
            .order
            .iter()
            .position(|&k| prepared.state_names[k] == "m1.p")
            .expect("m1.p");
        assert!(
            (ours[p1] - theirs[0]).abs() <= 1e-4 * theirs[0].abs().max(1e-3),
            "m1.p: bgl {} vs hand {}",
            ours[p1],
            theirs[0]
        );
        eprintln!(
            "N = {n}: bgl {} steps, {} Jacobians; hand-written {} steps, {} Jacobians; {}",
            our_stats.steps,
            our_stats.jacobian_evals,
            their_stats.steps,
            their_stats.jacobian_evals,
            matrix
        );
        let case = format!("{n} {}", matrix.to_string().split(' ').next().unwrap_or(""));
        group.bench_with_input(BenchmarkId::new("bgl", &case), &n, |b, _| {
            b.iter(|| {
                solve::integrate(&mut prepared.program, &prepared.y0, &settings, &matrix)
                    .expect("integrates")
            })
        });
        group.bench_with_input(BenchmarkId::new("hand-written", &case), &n, |b, _| {
            b.iter(|| {
                solve::integrate(&mut chain, &vec![0.0; 2 * n], &settings, &hand_matrix)
                    .expect("integrates")
            })
        });
    }
    group.finish();
}

/// One evaluation of the right-hand side at N = 1000, on a state that is not at rest:
/// bgl's compiled tape against the hand-written loop.
fn rhs(c: &mut Criterion) {
    let n = if std::env::args().any(|a| a == "--bench") {
        1000
    } else {
        10
    };
    let mut sources = Sources::new();
    let analysis = pipeline::analyse(&mut sources, "chain.bgl", &bgl::generate::chain(n))
        .expect("the chain analyses");
    let mut prepared =
        pipeline::prepare(&analysis, &SimulationOptions::default()).expect("prepares");
    let mut chain = Chain { n };
    let y: Vec<f64> = (0..2 * n)
        .map(|i| ((i * 37 % 101) as f64 - 50.0) * 1e-3)
        .collect();
    let mut out = vec![0.0; 2 * n];
    let mut group = c.benchmark_group("rhs");
    group.bench_function(BenchmarkId::new("bgl", n), |b| {
        b.iter(|| prepared.program.rhs(0.3, &y, &mut out))
    });
    group.bench_function(BenchmarkId::new("hand-written", n), |b| {
        b.iter(|| chain.rhs(0.3, &y, &mut out))
    });
    group.finish();
}

criterion_group!(benches, bench, rhs);
criterion_main!(benches);
