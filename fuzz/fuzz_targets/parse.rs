//! Any text: the parser answers with a tree or diagnostics, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut sources = bgl::source::Sources::new();
    let file = sources.add("fuzz.bgl", text);
    let _ = bgl::syntax::parse_file(&sources, file);
    let _ = bgl::syntax::parse_expr(&sources, file);
});
