//! Algebraic loops and derivative causality, solved symbolically: each model against an
//! independent solution.

use crate::common;

use bgl::equations::Style;
use bgl::pipeline::SimulationOptions;
use bgl::solve::{LinearSolver, Solver};
use common::{analyse, assert_same_function};

#[test]
fn geared_inertias_behave_as_the_single_equivalent_inertia() {
    let a = analyse("examples/geared_inertias.bgl");
    assert_eq!(
        a.equations.states.len(),
        1,
        "the load's momentum is eliminated"
    );
    assert_eq!(a.equations.dependent.len(), 1);
    let t = common::simulate(&a, &common::tight());
    let (tau, j1, j2, b1, b2, n) = (2.0_f64, 0.01_f64, 0.5_f64, 1e-3_f64, 0.05_f64, 0.2_f64);
    // Referred to the motor shaft: J = J1 + n² J2, b = b1 + n² b2.
    let (j, b) = (j1 + n * n * j2, b1 + n * n * b2);
    let speed = t.column("speed").expect("speed");
    let load = t.column("load_speed").expect("load_speed");
    for ((time, w), wl) in t.times.iter().zip(&speed).zip(&load) {
        let exact = tau / b * (1.0 - (-b * time / j).exp());
        assert!(
            (w - exact).abs() < 1e-7 * (tau / b),
            "w({time}) = {w}, exact {exact}"
        );
        assert!((wl - n * w).abs() < 1e-9 * (tau / b));
    }
}

#[test]
fn resistive_bridge_is_its_hand_solved_ode() {
    let a = analyse("examples/resistive_bridge.bgl");
    assert_eq!(a.equations.loops.len(), 1, "one algebraic loop, solved");
    // Node voltage v = (U/R1 + vc/R3)/G with G = 1/R1 + 1/R2 + 1/R3; dq/dt = (v - q/C)/R3.
    let text = bgl::report::equations_text(&a, Style::Element);
    let rhs = text
        .lines()
        .next()
        .and_then(|l| l.split_once(" = "))
        .map(|(_, r)| r.to_string())
        .expect("an equation");
    let g = "(1/R1 + 1/R2 + 1/R3)";
    assert_same_function(&rhs, &format!("((U/R1 + c.q/Cap/R3)/{g} - c.q/Cap)/R3"));
    let t = common::simulate(&a, &common::tight());
    let (u, r1, r2, r3, cap) = (10.0_f64, 100.0_f64, 200.0_f64, 300.0_f64, 1e-4_f64);
    let gsum = 1.0 / r1 + 1.0 / r2 + 1.0 / r3;
    // dq/dt = k0 - k1 q: q = k0/k1 (1 - exp(-k1 t)).
    let k0 = u / r1 / gsum / r3;
    let k1 = (1.0 - 1.0 / (r3 * gsum)) / (cap * r3);
    let q = t.column("c.q").expect("c.q");
    for (time, q) in t.times.iter().zip(&q) {
        let exact = k0 / k1 * (1.0 - (-k1 * time).exp());
        assert!(
            (q - exact).abs() < 1e-8 * k0 / k1,
            "q({time}) = {q}, exact {exact}"
        );
    }
}

/// θ'' = −(g/L) sin θ by classical Runge–Kutta with a small fixed step: a second method,
/// independent of bgl's bond graph and of CVODE.
fn pendulum_reference(theta0: f64, g_over_l: f64, times: &[f64]) -> Vec<f64> {
    let f = |(th, w): (f64, f64)| (w, -g_over_l * th.sin());
    let h: f64 = 1e-4;
    let mut state = (theta0, 0.0);
    let mut t = 0.0;
    let mut out = Vec::new();
    for &target in times {
        while t < target - 1e-12 {
            let step = h.min(target - t);
            let k1 = f(state);
            let k2 = f((state.0 + step / 2.0 * k1.0, state.1 + step / 2.0 * k1.1));
            let k3 = f((state.0 + step / 2.0 * k2.0, state.1 + step / 2.0 * k2.1));
            let k4 = f((state.0 + step * k3.0, state.1 + step * k3.1));
            state.0 += step / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            state.1 += step / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
            t += step;
        }
        out.push(state.0);
    }
    out
}

#[test]
fn cartesian_pendulum_follows_the_angle_equation() {
    let a = analyse("examples/pendulum.bgl");
    assert_eq!(
        a.equations.dependent.len(),
        1,
        "one mass in derivative causality"
    );
    let t = common::simulate(&a, &common::tight());
    let theta = t.column("theta").expect("theta");
    let reference = pendulum_reference(0.5, 9.81, &t.times);
    // RK4 at h = 1e-4 is accurate to ~1e-12 over 5 s; CVODE at rtol 1e-10 to ~1e-8.
    let err = common::relative_to_range(&theta, &reference);
    assert!(err < 1e-6, "theta differs by {err:e} of its range");
}

/// The current of a diode behind a resistor, f = Is(exp((u − R f)/Vt) − 1), by bisection:
/// the residual falls monotonically in f, so the root is bracketed by 0 and u/R.
fn diode_current(u: f64, r: f64, is: f64, vt: f64) -> f64 {
    let residual = |f: f64| is * (((u - r * f) / vt).exp() - 1.0) - f;
    let (mut lo, mut hi) = if u >= 0.0 { (0.0, u / r) } else { (-is, 0.0) };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if residual(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn diode_loop_is_solved_by_ida_at_every_instant() {
    let a = analyse("examples/diode.bgl");
    // Four unknowns on the loop; torn, one stays (the rest follow linearly from it).
    assert_eq!(
        a.equations.algebraic.len(),
        1,
        "a nonlinear loop keeps one algebraic equation"
    );
    let t = common::simulate(&a, &common::tight());
    let current = t.column("current").expect("current");
    let (amplitude, fr, r, is, vt) = (5.0_f64, 50.0_f64, 1e3_f64, 1e-12_f64, 0.025_f64);
    let peak = diode_current(amplitude, r, is, vt);
    for (time, i) in t.times.iter().zip(&current) {
        let u = amplitude * (2.0 * std::f64::consts::PI * fr * time).sin();
        let exact = diode_current(u, r, is, vt);
        // IDA's Newton iteration meets the algebraic equations to about rtol.
        assert!(
            (i - exact).abs() <= 1e-7 * peak,
            "i({time}) = {i}, bisection {exact}"
        );
    }
}

#[test]
fn cvode_refuses_a_dae_and_ida_integrates_an_ode() {
    let dae = analyse("examples/diode.bgl");
    let options = SimulationOptions {
        solver: bgl::solve::Solver::Cvode,
        ..SimulationOptions::default()
    };
    let err = bgl::pipeline::simulate(&dae, &options).expect_err("CVODE cannot take a DAE");
    assert_eq!(err[0].code, "E0601");
    // IDA on a plain ODE gives CVODE's answer.
    let ode = analyse("examples/mass_spring_damper.bgl");
    let by = |solver| {
        common::simulate(
            &ode,
            &SimulationOptions {
                solver,
                ..common::tight()
            },
        )
    };
    let (c, i) = (by(bgl::solve::Solver::Cvode), by(bgl::solve::Solver::Ida));
    let (x, y) = (
        c.column("spring.q").expect("q"),
        i.column("spring.q").expect("q"),
    );
    assert!(common::relative_to_range(&y, &x) < 1e-6);
}

#[test]
fn a_quadratic_orifice_in_conductance_causality_is_solved_for_its_flow() {
    // 2e3 f|f| = 1e5 inverts to f = sign(e/2e3)·√|e/2e3|: no algebraic equation is left.
    let a = common::analyse_text(
        "valve.bgl",
        "model Valve Se supply(e = 1e5); R valve(e = 2e3*f*abs(f)); bond supply -> valve;
         output Real flow = valve.f; experiment(stop = 1, interval = 0.5); end Valve;",
    );
    assert!(a.equations.algebraic.is_empty());
    let t = common::simulate(&a, &SimulationOptions::default());
    let exact = (1e5_f64 / 2e3).sqrt();
    for f in t.column("flow").expect("flow") {
        assert!((f - exact).abs() < 1e-12 * exact, "flow {f}, exact {exact}");
    }
}

#[test]
fn an_implicit_law_is_kept_for_ida() {
    // The supply fixes the valve's pressure drop: its flow solves 2e3 f + 10 f³ = 1e5,
    // which bgl does not invert (a sum of two nonlinear terms).
    let a = common::analyse_text(
        "valve.bgl",
        "model Valve Se supply(e = 1e5); R valve(e = 2e3*f + 10*f^3); bond supply -> valve;
         output Real flow = valve.f; experiment(stop = 1, interval = 0.5); end Valve;",
    );
    assert_eq!(a.equations.algebraic.len(), 1);
    let t = common::simulate(&a, &SimulationOptions::default());
    // The real root of 10 f³ + 2e3 f − 1e5 = 0, by Cardano: f³ + p f + q = 0.
    let (p, q) = (200.0_f64, -1e4_f64);
    let r = ((q / 2.0).powi(2) + (p / 3.0).powi(3)).sqrt();
    let exact = (-q / 2.0 + r).cbrt() + (-q / 2.0 - r).cbrt();
    for f in t.column("flow").expect("flow") {
        assert!((f - exact).abs() < 1e-10 * exact, "flow {f}, exact {exact}");
    }
}

/// The same trajectory from each linear solver over `names`, and the same steps.
fn linear_solvers_agree(a: &bgl::pipeline::Analysis, names: &[&str], solvers: &[LinearSolver]) {
    solvers_agree_with(a, names, solvers, Solver::Auto);
}

/// The same, on the integrator given.
fn solvers_agree_with(
    a: &bgl::pipeline::Analysis,
    names: &[&str],
    solvers: &[LinearSolver],
    solver: Solver,
) {
    let by = |linear| {
        common::simulate(
            a,
            &SimulationOptions {
                stop: Some(2.0),
                linear,
                solver,
                ..SimulationOptions::default()
            },
        )
    };
    let dense = by(LinearSolver::Dense);
    for &other in solvers {
        let t = by(other);
        for name in names {
            let (x, y) = (
                dense.column(name).expect("dense"),
                t.column(name).expect("other"),
            );
            // The same Newton iterations on another factorisation: rounding apart.
            assert!(
                common::relative_to_range(&y, &x) < 1e-9,
                "{name} differs, {other:?}"
            );
        }
        assert_eq!(
            dense.stats.steps, t.stats.steps,
            "{other:?} takes other steps"
        );
    }
}

#[test]
fn band_sparse_and_dense_linear_solvers_agree_on_a_long_chain() {
    // 60 masses: 120 states, above the size where the band solver takes over.
    let a = common::analyse_text("chain.bgl", &bgl::generate::chain(60));
    linear_solvers_agree(
        &a,
        &["m1.p", "m30.p", "s59.q", "ground.q"],
        &[LinearSolver::Band, LinearSolver::Sparse],
    );
}

#[test]
fn a_hub_and_spokes_model_is_not_banded_and_goes_sparse() {
    // 40 masses each tied to one hub mass: the hub's row and column are full, so no
    // order makes the Jacobian banded; auto takes the sparse solver.
    let n = 40;
    let mut text = String::from("model Hub\n  Se drive(e = sin(time)); 1 hub; I h(I = 5);\n  bond drive -> hub; bond hub -> h;\n");
    for i in 1..=n {
        text += &format!(
            "  0 f{i}; 1 r{i}; 1 v{i}; C s{i}(C = 1e-3); R d{i}(R = 0.5); I m{i}(I = 1);\n  bond hub -> f{i}; bond f{i} -> v{i}; bond v{i} -> m{i}; bond f{i} -> r{i}; bond r{i} -> s{i}; bond r{i} -> d{i};\n"
        );
    }
    text += "end Hub;\n";
    let a = common::analyse_text("hub.bgl", &text);
    let prepared = bgl::pipeline::prepare(&a, &SimulationOptions::default()).expect("prepares");
    let matrix = bgl::solve::matrix_for(
        prepared.program.n,
        prepared.program.jacobian_pattern(),
        LinearSolver::Auto,
    );
    assert!(
        matches!(matrix, bgl::solve::Matrix::Sparse(_)),
        "{matrix:?}"
    );
    let names = ["h.p", "m1.p", "m40.p", "s17.q"];
    let others = [LinearSolver::Auto, LinearSolver::Band, LinearSolver::Sparse];
    linear_solvers_agree(&a, &names, &others);
    // IDA on the same ODE: its linear solver is chosen the same way.
    solvers_agree_with(&a, &names, &others, Solver::Ida);
}

#[test]
fn a_dae_gets_the_same_answer_from_every_linear_solver() {
    let a = analyse("examples/diode.bgl");
    solvers_agree_with(
        &a,
        &["current", "v_diode"],
        &[LinearSolver::Band, LinearSolver::Sparse],
        Solver::Auto,
    );
}

/// A ladder: source, R1, a node with a nonlinear shunt `f = e + e³`, R2 and a capacitor.
/// Torn, the loop keeps one unknown; the capacitor's charge against RK4 on the
/// hand-derived ODE, with the node's effort found by bisection at every stage.
#[test]
fn a_ladder_with_a_nonlinear_shunt_keeps_one_unknown() {
    let a = common::analyse_text(
        "ladder.bgl",
        "model Ladder
           Se source(e = 2);  R r1(R = 1);  R shunt(f = e + e^3);  R r2(R = 2);  C c(C = 0.5);
           1 s1;  0 a;  1 s2;  0 b;
           bond source -> s1;  bond s1 -> r1;  bond s1 -> a;  bond a -> shunt;  bond a -> s2;
           bond s2 -> r2;  bond s2 -> b;  bond b -> c;
           experiment(stop = 3, interval = 0.01);
         end Ladder;",
    );
    assert_eq!(
        a.equations.algebraic.len(),
        1,
        "{:?}",
        a.equations.algebraic
    );
    // Named after its element, as the language writes it, not after a bond number.
    let text = bgl::report::equations_text(&a, bgl::equations::Style::Element);
    assert!(text.contains("(algebraic, solves shunt.f)"), "{text}");
    let t = common::simulate(&a, &common::tight());
    let q = t.column("c.q").expect("c.q");
    // (2 − ea)/1 = ea + ea³ + (ea − eb)/2, decreasing in ea: bisection.
    let node = |eb: f64| {
        let h = |ea: f64| (2.0 - ea) - ea - ea.powi(3) - (ea - eb) / 2.0;
        let (mut lo, mut hi) = (-10.0, 10.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if h(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let rate = |q: f64| {
        let eb = q / 0.5;
        (node(eb) - eb) / 2.0
    };
    let reference = common::rk4(rate, 0.0, 1e-4, 100, t.times.len());
    // RK4 at 1e-4 is good to ~1e-14 here; IDA at rtol 1e-10 to ~1e-8 of the range.
    let error = common::relative_to_range(&q, &reference);
    assert!(error < 1e-6, "{error:e} of range");
}

/// The Thevenin source the capacitor of `bgl::generate::ladder(n)` sees: 1 V behind the
/// ladder of series and shunt resistors, reduced section by section (the first shunt
/// sits on the source and does nothing).
fn ladder_thevenin(n: usize, series: f64, shunt: f64) -> (f64, f64) {
    let (mut v, mut r) = (1.0, series);
    for _ in 1..n {
        (v, r) = (v * shunt / (r + shunt), r * shunt / (r + shunt));
        r += series;
    }
    (v, r)
}

/// A resistor ladder is one linear algebraic loop of 2N resistors. Solved by dense
/// elimination on expressions, six sections took 3 GB and were killed; eliminated
/// sparsely, 300 sections (1,201 bonds) solve at once, and the capacitor (C = 1, from
/// empty) charges as the Thevenin reduction says: q = V (1 − exp(−t/R)). Series 0.01 Ω
/// and shunt 1 kΩ, so that the source is not attenuated to nothing.
#[test]
fn a_long_resistor_ladder_is_solved_as_the_thevenin_reduction_says() {
    let n = 300;
    let text = bgl::generate::ladder(n)
        .replace("R = 1)", "R = 0.01)")
        .replace("R = 2)", "R = 1000)");
    let a = common::analyse_text("ladder.bgl", &text);
    assert!(a.equations.algebraic.is_empty(), "solved symbolically");
    // rtol 1e-10 on a single exponential: 1e-8 of the range is ample.
    assert_charges_as_thevenin(&a, n, 1e-8);
}

/// The ladder's capacitor (C = 1, from empty) against q = V (1 − exp(−t/R)) of the
/// Thevenin reduction of 0.01 Ω series and 1 kΩ shunt sections, to `tolerance` of range.
fn assert_charges_as_thevenin(a: &bgl::pipeline::Analysis, n: usize, tolerance: f64) {
    let (v, r) = ladder_thevenin(n, 0.01, 1000.0);
    let options = SimulationOptions {
        stop: Some(5.0),
        interval: Some(0.05),
        ..common::tight()
    };
    let t = common::simulate(a, &options);
    let q = t.column("c.q").expect("c.q");
    let exact: Vec<f64> = t.times.iter().map(|t| v * (1.0 - (-t / r).exp())).collect();
    assert!(common::relative_to_range(&q, &exact) < tolerance);
}

/// With its resistances as parameters the ladder's coefficients multiply out (a sum of
/// products of Ra and Rb that grows with every section): past a size the loop is left to
/// IDA instead, and the answer is the same.
#[test]
fn a_ladder_of_symbolic_resistances_too_large_to_expand_is_solved_numerically() {
    let n = 50;
    let text = bgl::generate::ladder(n)
        .replace("R = 1)", "R = Ra)")
        .replace("R = 2)", "R = Rb)")
        .replace("  Se s(", "  parameter Real Ra = 0.01, Rb = 1000;\n  Se s(");
    let a = common::analyse_text("ladder.bgl", &text);
    assert!(!a.equations.algebraic.is_empty(), "left to IDA");
    assert_charges_as_thevenin(&a, n, 1e-7);
}

/// n equal resistors in parallel behind an inertia (unit source, I = 1): R = 1/n, so
/// p = n·(1 − exp(−t/n)). As one 0-junction of 2,000 resistors, and as components nested
/// 300 deep, each adding a resistor in parallel. Before, the loop's solution was
/// simplified again for each resistor (4,000 took 21 s and gigabytes) and each level of
/// nesting renamed everything below it again (1,000 levels took 6 s).
#[test]
fn resistors_in_parallel_flat_or_nested_deep_reduce_to_one() {
    let mut flat = String::from(
        "model Parallel\n  Se s(e = 1);  I m(I = 1);  1 j;  0 p;\n  bond s -> j;  bond j -> m;  bond j -> p;\n",
    );
    for i in 0..2000 {
        flat.push_str(&format!("  R r{i}(R = 1);  bond p -> r{i};\n"));
    }
    flat.push_str("  experiment(stop = 2, interval = 0.1);\nend Parallel;\n");
    for (n, text) in [(2000.0, flat), (300.0, bgl::generate::nested(300))] {
        let a = common::analyse_text("parallel.bgl", &text);
        let options = SimulationOptions {
            stop: Some(2.0),
            interval: Some(0.1),
            ..common::tight()
        };
        let t = common::simulate(&a, &options);
        let p = t.column("m.p").expect("m.p");
        let exact: Vec<f64> = t.times.iter().map(|t| n * (1.0 - (-t / n).exp())).collect();
        assert!(common::relative_to_range(&p, &exact) < 1e-8, "n = {n}");
    }
}
