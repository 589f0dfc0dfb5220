//! Generated models for benchmarks and scaling tests.
//!
//! The N-mass chain: N masses (m = 1) in a row, neighbours joined by a spring (k = 1e4) in
//! parallel with a damper (b = 1); the first mass driven by a force sin(t), the last tied
//! to the ground by a spring. States: N momenta and N spring displacements.

use std::fmt::Write;

/// The chain as model text.
pub fn chain(n: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model Chain{n} \"{n} masses, springs and dampers in a row\""
    );
    let _ = writeln!(s, "  parameter Real m = 1, k = 1e4, b = 1;");
    let _ = writeln!(s, "  Se drive(e = sin(time));");
    for i in 1..=n {
        let _ = writeln!(s, "  1 v{i}; I m{i}(I = m);");
        let _ = writeln!(s, "  bond v{i} -> m{i};");
    }
    let _ = writeln!(s, "  bond drive -> v1;");
    for i in 1..n {
        // Between masses i and i+1: a 0-junction of the coupling force, whose third bond
        // is the relative velocity v_i - v_(i+1), shared by the spring and the damper.
        let _ = writeln!(s, "  0 f{i}; 1 r{i}; C s{i}(C = 1/k); R d{i}(R = b);");
        let _ = writeln!(s, "  bond v{i} -> f{i}; bond f{i} -> v{}; bond f{i} -> r{i}; bond r{i} -> s{i}; bond r{i} -> d{i};", i + 1);
    }
    let _ = writeln!(s, "  C ground(C = 1/k);");
    let _ = writeln!(s, "  bond v{n} -> ground;");
    let _ = writeln!(
        s,
        "  experiment(stop = 10, interval = 0.1, tolerance = 1e-6);"
    );
    let _ = writeln!(s, "end Chain{n};");
    s
}
