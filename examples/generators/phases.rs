//! Where the time of `bgl simulate chainN.bgl -o out.csv` goes: the analysis, the
//! compilation, the integration with nothing written, and the CSV of the same rows, each
//! the best of five: `cargo run --release --example phases -- 1000`.

use bgl::pipeline::SimulationOptions;
use bgl::report::CsvWriter;
use bgl::Session;
use std::time::Instant;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn best(mut f: impl FnMut()) -> f64 {
    (0..5)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let text = bgl::generate::chain(n);
    let analyse = best(|| {
        let mut s = Session::new();
        assert!(s.load_text("chain.bgl", &text).is_ok());
    });
    let empty = best(|| {
        let mut s = Session::new();
        assert!(s.load_text("e.bgl", "model E\nend E;").is_ok());
    });
    let mut session = Session::new();
    assert!(session.load_text("chain.bgl", &text).is_ok());
    let compile = best(|| {
        let mut s = Session::new();
        let _ = s.load_text("chain.bgl", &text);
        let s0 = Instant::now();
        assert!(s.compiled().is_ok());
        let _ = s0;
    }) - analyse;
    assert!(session.compiled().is_ok());
    let options = SimulationOptions::default();
    let mut rows = Vec::new();
    let integrate = best(|| {
        rows.clear();
        let r = session.simulate_with(&options, &mut |t, row| {
            rows.push((t, row.to_vec()));
            true
        });
        assert!(r.is_ok());
    });
    let names = session.columns().unwrap_or_default();
    let csv = best(|| {
        let Ok(mut w) = CsvWriter::create(Some(std::path::Path::new("/dev/null")), &names) else {
            return;
        };
        for (t, row) in &rows {
            w.row(*t, row);
        }
        let _ = w.finish();
    });
    println!(
        "N = {n}: analysis {analyse:.1} ms (an empty model {empty:.1}), compilation \
         {compile:.1} ms, integration {integrate:.1} ms, CSV {csv:.1} ms"
    );
}
