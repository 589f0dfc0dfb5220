//! Any text that analyses is compiled, run for a short while (100 rows) and linearised at
//! its start: a run or a diagnostic, never a panic, abort or hang.
#![no_main]

use bgl::pipeline::SimulationOptions;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut session = bgl::Session::new();
    if session.load_text("fuzz.bgl", text).is_err() {
        return;
    }
    let options = SimulationOptions {
        stop: Some(0.1),
        interval: Some(0.001),
        ..SimulationOptions::default()
    };
    match session.simulate(&options) {
        Ok(_) => {}
        Err(d) => {
            let _ = bgl::diagnostics::render(&d, session.sources(), false);
        }
    }
    let _ = session.linearise(
        &bgl::analysis::OperatingPoint::Start,
        bgl::equations::Style::Element,
    );
});
