//! Any text, with the standard library: elaboration, causality and the state equations
//! answer with an analysis or diagnostics, and the diagnostics render; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut session = bgl::Session::new();
    match session.load_text("fuzz.bgl", text) {
        Ok(_) => {
            let _ = session.equations_text(bgl::equations::Style::Element);
            let _ = session.equations_text(bgl::equations::Style::Campg);
        }
        Err(d) => {
            let _ = bgl::diagnostics::render(&d, session.sources(), false);
        }
    }
});
