//! A parameter change re-simulated through the session, without compiling again: loads
//! the arresting gear, then runs it at each aircraft speed of the seed's Table 2 and
//! prints how long the analysis, the compilation and each run took:
//! `cargo run --release --example resimulate`.

use bgl::pipeline::SimulationOptions;
use bgl::Session;
use std::time::Instant;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/arresting_gear.bgl");
    let mut session = Session::new();
    let start = Instant::now();
    if session.load_file(&path).is_err() {
        eprintln!("the arresting gear does not analyse");
        std::process::exit(1);
    }
    let analysed = start.elapsed().as_secs_f64();
    let start = Instant::now();
    if session.compiled().is_err() {
        eprintln!("the arresting gear does not compile");
        std::process::exit(1);
    }
    let compiled = start.elapsed().as_secs_f64();
    println!(
        "analysis {:.2} ms, compilation {:.2} ms",
        analysed * 1e3,
        compiled * 1e3
    );
    for v0 in [200.0, 250.0, 300.0] {
        let start = Instant::now();
        let set = session.set("v0", v0);
        let run = set
            .ok()
            .and_then(|()| session.simulate(&SimulationOptions::default()).ok());
        let took = start.elapsed().as_secs_f64();
        match run {
            Some(t) => println!(
                "v0 = {v0}: {} rows in {:.2} ms, no compilation",
                t.times.len(),
                took * 1e3
            ),
            None => println!("v0 = {v0}: the run failed"),
        }
    }
}
