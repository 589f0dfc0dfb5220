//! Models with closed-form solutions or hand-derived equations.

use crate::common;

use bgl::equations::Style;
use bgl::pipeline::SimulationOptions;
use common::{analyse, analyse_text, assert_identical};

fn equations(relative: &str) -> Vec<(String, String)> {
    let a = analyse(relative);
    bgl::report::equations_text(&a, Style::Element)
        .lines()
        .map(|l| {
            let (lhs, rhs) = l.split_once(" = ").expect("`lhs = rhs`");
            (lhs.to_string(), rhs.to_string())
        })
        .collect()
}

fn assert_equations(relative: &str, expected: &[(&str, &str)]) {
    let got = equations(relative);
    assert_eq!(got.len(), expected.len(), "{got:?}");
    for ((lhs, rhs), (elhs, erhs)) in got.iter().zip(expected) {
        assert_eq!(lhs, elhs);
        assert_identical(rhs, erhs);
    }
}

fn tight() -> SimulationOptions {
    SimulationOptions {
        rtol: Some(1e-10),
        atol: Some(1e-14),
        ..SimulationOptions::default()
    }
}

/// Worst error of `got` against `exact(t)`, relative to the exact solution's largest size.
fn worst(t: &[f64], got: &[f64], exact: impl Fn(f64) -> f64) -> f64 {
    let scale = t.iter().map(|&t| exact(t).abs()).fold(0.0, f64::max);
    t.iter()
        .zip(got)
        .map(|(&t, g)| (g - exact(t)).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn mass_spring_damper_step_response_is_analytic() {
    let a = analyse("examples/mass_spring_damper.bgl");
    let t = common::simulate(&a, &tight());
    let (m, k, b, f) = (2.0_f64, 200.0_f64, 4.0_f64, 10.0_f64);
    let w0 = (k / m).sqrt();
    let zeta = b / (2.0 * (k * m).sqrt());
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let x = |t: f64| {
        f / k
            * (1.0
                - (-zeta * w0 * t).exp()
                    * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
    };
    let p = |t: f64| {
        m * f / k * w0 / (1.0 - zeta * zeta).sqrt() * (-zeta * w0 * t).exp() * (wd * t).sin()
    };
    // rtol 1e-10 over ~8 periods: 1e-7 of the amplitude leaves room for global error growth.
    let ex = worst(&t.times, &t.column("spring.q").expect("spring.q"), x);
    let ep = worst(&t.times, &t.column("mass.p").expect("mass.p"), p);
    assert!(ex < 1e-7 && ep < 1e-7, "spring.q {ex:e}, mass.p {ep:e}");
}

/// The tolerance bounds each step's error, not the run's, as docs/language.md says with
/// these numbers: over 16 periods of a lightly damped series RLC the default 1e-6 ends
/// about 4e-5 of the range off the closed form, and 1e-8 about 7e-7. The bounds below are
/// those within a factor of about three either way, so that a run that became much more
/// (or suspiciously less) accurate than documented fails.
#[test]
fn the_tolerance_bounds_each_step_not_the_run() {
    let a = analyse_text(
        "rlc.bgl",
        "model SeriesRLC
  import Electrical.*;
  parameter Real R = 1, L = 0.1, C = 1e-3, V = 1;
  VoltageSource src(V = V);  Resistor r(R = R);  Inductor l(L = L);  Capacitor c(C = C);
  Ground gnd;
  bond src.a -> r.a;  bond r.b -> l.a;  bond l.b -> c.a;  bond c.b -> gnd.a;
  experiment(stop = 1, interval = 0.001);
end SeriesRLC;",
    );
    let (r, l, c, v) = (1.0_f64, 0.1_f64, 1e-3_f64, 1.0_f64);
    let alpha = r / (2.0 * l);
    let wd = (1.0 / (l * c) - alpha * alpha).sqrt();
    let vc =
        |t: f64| v * (1.0 - (-alpha * t).exp() * ((wd * t).cos() + alpha / wd * (wd * t).sin()));
    let off = |rtol: Option<f64>| {
        let run = common::simulate(
            &a,
            &SimulationOptions {
                rtol,
                ..SimulationOptions::default()
            },
        );
        let q = run.column("c.capacitor.q").expect("the charge");
        let range = 2.0 * v;
        run.times
            .iter()
            .zip(&q)
            .map(|(&t, q)| (q / c - vc(t)).abs())
            .fold(0.0, f64::max)
            / range
    };
    let default = off(None);
    assert!((1e-5..1.2e-4).contains(&default), "rtol 1e-6: {default:e}");
    let tight = off(Some(1e-8));
    assert!((2e-7..2.5e-6).contains(&tight), "rtol 1e-8: {tight:e}");
}

#[test]
fn parallel_rlc_current_step_is_analytic() {
    let a = analyse("examples/parallel_rlc.bgl");
    let t = common::simulate(&a, &tight());
    let (is, r, l, c) = (1e-3_f64, 500.0_f64, 0.1_f64, 1e-6_f64);
    let alpha = 1.0 / (2.0 * r * c);
    let w0 = 1.0 / (l * c).sqrt();
    let wd = (w0 * w0 - alpha * alpha).sqrt();
    let il =
        |t: f64| is * (1.0 - (-alpha * t).exp() * ((wd * t).cos() + alpha / wd * (wd * t).sin()));
    let v = |t: f64| l * is * w0 * w0 / wd * (-alpha * t).exp() * (wd * t).sin();
    let ei = worst(
        &t.times,
        &t.column("inductor.p").expect("inductor.p"),
        |t| l * il(t),
    );
    let ev = worst(
        &t.times,
        &t.column("capacitor.q").expect("capacitor.q"),
        |t| c * v(t),
    );
    assert!(
        ei < 1e-7 && ev < 1e-7,
        "inductor.p {ei:e}, capacitor.q {ev:e}"
    );
}

#[test]
fn lever_equations_are_the_hand_derived_ones() {
    // Force balance on the mass, with the spring and damper force scaled by n on the way back.
    assert_equations(
        "examples/lever.bgl",
        &[
            ("der(mass.p)", "F - n*(k*spring.q + b*n*mass.p/m)"),
            ("der(spring.q)", "n*mass.p/m"),
        ],
    );
}

#[test]
fn dc_motor_equations_are_the_hand_derived_ones() {
    // La di/dt = V - Ra i - K w;  J dw/dt = K i - bf w, with i = winding.p/La, w = rotor.p/J.
    assert_equations(
        "examples/dc_motor.bgl",
        &[
            ("der(winding.p)", "V - Ra*winding.p/La - K*rotor.p/J"),
            ("der(rotor.p)", "K*winding.p/La - bf*rotor.p/J"),
        ],
    );
}

#[test]
fn dc_motor_reaches_its_hand_computed_steady_state() {
    let a = analyse("examples/dc_motor.bgl");
    let t = common::simulate(
        &a,
        &SimulationOptions {
            stop: Some(5.0),
            ..tight()
        },
    );
    let (v, ra, k, j, bf) = (12.0, 1.2, 0.05, 1e-4, 1e-5);
    // At rest: V = Ra i + K w and K i = bf w.
    let w = v * k / (ra * bf + k * k);
    let last = t.rows.last().expect("rows");
    let speed = last[1] / j;
    assert!((speed - w).abs() < 1e-6 * w, "speed {speed} vs {w}");
}

/// Turning a passive element's bond around turns its own flow around (its power stays
/// "into the element"): on a 1-junction every state changes sign, and the stored energy
/// p²/2m + q²/2C is the same.
#[test]
fn bond_direction_of_passive_elements_flips_their_flow() {
    let text = common::read("examples/mass_spring_damper.bgl");
    let flipped = text
        .replace("bond v -> mass;", "bond mass -> v;")
        .replace("bond v -> spring;", "bond spring -> v;")
        .replace("bond v -> damper;", "bond damper -> v;");
    assert_ne!(text, flipped);
    let a = analyse_text("msd.bgl", &text);
    let b = analyse_text("flipped.bgl", &flipped);
    let ta = common::simulate(&a, &SimulationOptions::default());
    let tb = common::simulate(&b, &SimulationOptions::default());
    for name in ["mass.p", "spring.q"] {
        let x = ta.column(name).expect("column");
        let y: Vec<f64> = tb
            .column(name)
            .expect("column")
            .iter()
            .map(|v| -v)
            .collect();
        assert!(
            common::relative_to_range(&y, &x) < 1e-12,
            "{name} is not negated"
        );
    }
}

/// A source's value is its bond's variable, whichever way the bond points: turning the
/// source's bond around reverses the force.
#[test]
fn reversing_a_source_bond_reverses_its_effect() {
    let text = common::read("examples/mass_spring_damper.bgl");
    let reversed = text.replace("bond force -> v;", "bond v -> force;");
    let a = analyse_text("msd.bgl", &text);
    let b = analyse_text("reversed.bgl", &reversed);
    let (ta, tb) = (
        common::simulate(&a, &SimulationOptions::default()),
        common::simulate(&b, &SimulationOptions::default()),
    );
    let (x, y) = (
        ta.column("spring.q").expect("q"),
        tb.column("spring.q").expect("q"),
    );
    let negated: Vec<f64> = y.iter().map(|v| -v).collect();
    assert!(common::relative_to_range(&negated, &x) < 1e-12);
}

/// Adams on a stiff model is warned of (W0509) with the modes' time constants. Two
/// capacitors, C1 = 1e-4 and C2 = 1, joined by R = 1, C2 drained by Rd = 1: the
/// Jacobian [[-1/(R C1), 1/(R C2)], [1/(R C1), -1/(R C2) - 1/(Rd C2)]] = [[-1e4, 1],
/// [1e4, -2]] has trace -10002 and determinant 1e4, so eigenvalues -10001.0 and -0.99990:
/// time constants 1.00e-4 s and 1.00 s, a ratio of 1.00e4 (three digits). With BDF, or on
/// the mass-spring-damper (not stiff: its modes decay alike), no warning.
#[test]
fn adams_on_a_stiff_model_is_warned_of_with_its_modes() {
    let text = r#"
model TwoRates
  Sf s(f = 1);
  C fast(C = 1e-4);
  R leak(R = 1);
  C slow(C = 1);
  R drain(R = 1);
  0 a;
  0 b;
  1 j;
  bond s -> a; bond a -> fast; bond a -> j; bond j -> leak; bond j -> b;
  bond b -> slow; bond b -> drain;
  experiment(stop = 2);
end TwoRates;
"#;
    let a = common::analyse_text("two.bgl", text);
    let adams = SimulationOptions {
        method: bgl::solve::Method::Adams,
        ..SimulationOptions::default()
    };
    let run = common::simulate(&a, &adams);
    let messages: Vec<String> = run
        .warnings
        .iter()
        .filter(|w| w.code.id() == "W0509")
        .map(|w| w.message.clone())
        .collect();
    assert_eq!(messages.len(), 1, "{:?}", run.warnings);
    assert!(
        messages[0].contains("decays in 0.0001 s, its slowest in 1 s (a ratio of 10000)"),
        "{}",
        messages[0]
    );
    let bdf = common::simulate(&a, &SimulationOptions::default());
    assert!(bdf.warnings.iter().all(|w| w.code.id() != "W0509"));
    let msd = common::analyse("examples/mass_spring_damper.bgl");
    let run = common::simulate(&msd, &adams);
    assert!(
        run.warnings.iter().all(|w| w.code.id() != "W0509"),
        "{:?}",
        run.warnings
    );
}
