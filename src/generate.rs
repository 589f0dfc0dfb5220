//! Generated models for benchmarks and scaling tests.
//!
//! The N-mass chain: N masses (m = 1) in a row, neighbours joined by a spring (k = 1e4) in
//! parallel with a damper (b = 1); the first mass driven by a force sin(t), the last tied
//! to the ground by a spring. States: N momenta and N spring displacements.

use crate::solve::OdeSystem;
use std::fmt::Write;

/// A star: an effort source, an inertia and `n` resistors on one 1-junction, the shape
/// that once made causality quadratic in the junction's size.
pub fn star(n: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model Star{n} \"{n} resistors and an inertia on one junction\""
    );
    let _ = writeln!(s, "  Se s(e = 1);  I m(I = 1);  1 j;");
    let _ = writeln!(s, "  bond s -> j;  bond j -> m;");
    for i in 1..=n {
        let _ = writeln!(s, "  R r{i}(R = 1);  bond j -> r{i};");
    }
    let _ = writeln!(s, "end Star{n};");
    s
}

/// A resistor ladder between an effort source and a capacitor: `n` series resistors on
/// 1-junctions and `n` shunt resistors on 0-junctions, all of free causality, so that
/// the whole ladder is one linear algebraic loop.
pub fn ladder(n: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model Ladder{n} \"a linear loop of {} resistors\"",
        2 * n
    );
    let _ = writeln!(s, "  Se s(e = 1);  C c(C = 1);  1 s0;  bond s -> s0;");
    for i in 1..=n {
        let prev = if i == 1 {
            "s0".to_string()
        } else {
            format!("s{}", i - 1)
        };
        let _ = writeln!(
            s,
            "  0 p{i};  1 s{i};  R a{i}(R = 1);  R b{i}(R = 2);  bond {prev} -> p{i};  bond p{i} -> b{i};  bond p{i} -> s{i};  bond s{i} -> a{i};"
        );
    }
    let _ = writeln!(s, "  bond s{n} -> c;");
    let _ = writeln!(s, "end Ladder{n};");
    s
}

/// Components nested `depth` deep: each level wraps the one below around a resistor.
pub fn nested(depth: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "component Level0\n  port a;  R r(R = 1);  bond a -> r;\nend Level0;"
    );
    for k in 1..depth {
        let _ = writeln!(
            s,
            "component Level{k}\n  port a;  0 j;  Level{} inner;  R r(R = 1);  bond a -> j;  bond j -> inner.a;  bond j -> r;\nend Level{k};",
            k - 1
        );
    }
    let _ = writeln!(
        s,
        "model Nested{depth}\n  Se s(e = 1);  I m(I = 1);  1 j;  Level{} top;\n  bond s -> j;  bond j -> m;  bond j -> top.a;\nend Nested{depth};",
        depth - 1
    );
    s
}

/// A binary tree of components, `depth` levels: 2^depth resistors in parallel.
pub fn tree(depth: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "component Tree0\n  port a;  R r(R = 1);  bond a -> r;\nend Tree0;"
    );
    for k in 1..=depth {
        let _ = writeln!(
            s,
            "component Tree{k}\n  port a;  0 j;  Tree{0} left;  Tree{0} right;  bond a -> j;  bond j -> left.a;  bond j -> right.a;\nend Tree{k};",
            k - 1
        );
    }
    let _ = writeln!(
        s,
        "model Tree\n  Sf s(f = 1);  C c(C = 1);  0 j;  Tree{depth} top;\n  bond s -> j;  bond j -> c;  bond j -> top.a;\nend Tree;"
    );
    s
}

/// A source whose law is `n` nested `if … then … else`.
pub fn nested_if(n: usize) -> String {
    let mut law = String::new();
    for k in 1..=n {
        let _ = write!(law, "if time < {k} then {k} else ");
    }
    law.push('0');
    format!(
        "model NestedIf{n}\n  Se s(e = {law});  I m(I = 1);  R r(R = 1);  1 j;\n  bond s -> j;  bond j -> m;  bond j -> r;\nend NestedIf{n};\n"
    )
}

/// A model with `n` parameters, the last one used.
pub fn parameters(n: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model Parameters{n}");
    for k in 1..=n {
        let _ = writeln!(s, "  parameter Real p{k} = {k};");
    }
    let _ = writeln!(
        s,
        "  Se s(e = p{n});  I m(I = 1);  R r(R = 1);  1 j;\n  bond s -> j;  bond j -> m;  bond j -> r;\nend Parameters{n};"
    );
    s
}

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

/// The chain's equations written by hand, for benchmarks against bgl's compiled ones:
/// states interleaved [p1, q1, p2, q2, …] (m = 1, k = 1e4,
/// b = 1): q_i is the spring after mass i, q_N ties the last mass to the ground.
pub struct HandChain {
    pub n: usize,
}

const K: f64 = 1e4;
const B: f64 = 1.0;

impl OdeSystem for HandChain {
    fn n(&self) -> usize {
        2 * self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        let n = self.n;
        let v = |i: usize| y[2 * i];
        let q = |i: usize| y[2 * i + 1];
        for i in 0..n {
            let mut force = if i == 0 {
                t.sin()
            } else {
                K * q(i - 1) + B * (v(i - 1) - v(i))
            };
            force -= K * q(i);
            if i + 1 < n {
                force -= B * (v(i) - v(i + 1));
                out[2 * i + 1] = v(i) - v(i + 1);
            } else {
                out[2 * i + 1] = v(i);
            }
            out[2 * i] = force;
        }
        None
    }

    fn jacobian(&mut self, _t: f64, _y: &[f64], set: &mut dyn FnMut(usize, usize, f64)) {
        let n = self.n;
        for i in 0..n {
            let (p, q) = (2 * i, 2 * i + 1);
            let mut diagonal = 0.0;
            if i > 0 {
                set(p, 2 * (i - 1) + 1, K);
                set(p, 2 * (i - 1), B);
                diagonal -= B;
            }
            set(p, q, -K);
            if i + 1 < n {
                set(p, 2 * (i + 1), B);
                diagonal -= B;
                set(q, p, 1.0);
                set(q, 2 * (i + 1), -1.0);
            } else {
                set(q, p, 1.0);
            }
            if diagonal != 0.0 {
                set(p, p, diagonal);
            }
        }
    }
}
