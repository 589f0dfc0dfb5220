//! Compiles the N-mass chain from text to its solver program (parse, elaborate,
//! causality, equations, tape) and prints one table row of how long each took:
//! `cargo run --release --example compile -- 10000`. Peak memory is the process's, so
//! `scripts/scaling` runs one process per N under `/usr/bin/time`.

use bgl::pipeline::{self, SimulationOptions};
use bgl::source::Sources;
use std::time::Instant;

// As in `bgl` itself.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    // As `bgl` itself does: deeply nested models recurse deeply.
    let worker = std::thread::Builder::new()
        .stack_size(bgl::cli::STACK_BYTES)
        .spawn(run)
        .expect("a thread");
    let _ = worker.join();
}

fn run() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    // `compile N SHAPE` for the other shapes of `bgl::generate`.
    let text = match std::env::args().nth(2).as_deref() {
        Some("star") => bgl::generate::star(n),
        Some("ladder") => bgl::generate::ladder(n),
        Some("nested") => bgl::generate::nested(n),
        Some("tree") => bgl::generate::tree(n),
        Some("if") => bgl::generate::nested_if(n),
        Some("parameters") => bgl::generate::parameters(n),
        _ => bgl::generate::chain(n),
    };
    let start = Instant::now();
    let mut sources = Sources::new();
    let analysis = match pipeline::analyse(&mut sources, "chain.bgl", &text) {
        Ok(a) => a,
        Err(_) => {
            eprintln!("the chain does not analyse");
            std::process::exit(1);
        }
    };
    let analysed = start.elapsed().as_secs_f64();
    let prepared = match pipeline::prepare(&analysis, &SimulationOptions::default()) {
        Ok(p) => p,
        Err(_) => {
            eprintln!("the chain does not compile");
            std::process::exit(1);
        }
    };
    let compiled = start.elapsed().as_secs_f64();
    let bonds = analysis.model.graph.bond_count();
    // N, bonds, states, parse → equations, equations → tape, total, per bond.
    println!(
        "| {n} | {bonds} | {} | {analysed:.2} s | {:.2} s | {compiled:.2} s | {:.1} µs |",
        prepared.program.n,
        compiled - analysed,
        1e6 * compiled / bonds as f64,
    );
    // Freed by the exit, as `bgl` does.
    std::mem::forget((analysis, prepared));
}
