//! Nonlinear laws, tables and events: the seed's arresting gear against the independent
//! reconstruction, a slack rope against its analytic event times, `stop when`.

use crate::common;

use bgl::pipeline::SimulationOptions;
use bgl::report::summarise;
use common::{analyse, analyse_text};
use std::time::Duration;

/// The reconstruction's table in tests/data/reference/arresting_gear.md: name → values at
/// v0 = 200, 250, 300.
fn reference() -> Vec<(String, [f64; 3])> {
    common::read("tests/data/reference/arresting_gear.md")
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| quantity"))
        .filter_map(|l| {
            let cells: Vec<&str> = l
                .split('|')
                .map(str::trim)
                .filter(|c| !c.is_empty())
                .collect();
            let name = cells.first()?.split_whitespace().next()?.to_string();
            let values: Vec<f64> = cells
                .get(1..4)?
                .iter()
                .filter_map(|c| c.parse().ok())
                .collect();
            Some((name, values.try_into().ok()?))
        })
        .collect()
}

#[test]
fn arresting_gear_matches_the_reconstruction_at_three_speeds() {
    let a = analyse("examples/arresting_gear.bgl");
    let v0 = a.model.parameter("v0").expect("v0");
    let reference = reference();
    assert_eq!(reference.len(), 9, "{reference:?}");
    for (run, speed) in [200.0, 250.0, 300.0].into_iter().enumerate() {
        let t = common::simulate(
            &a,
            &SimulationOptions {
                overrides: vec![(v0, speed)],
                ..SimulationOptions::default()
            },
        );
        let summary = summarise(&t);
        for (name, values) in &reference {
            let s = summary
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("no column {name}"))
                .1;
            // Q1, THETA, Q11 and F1 are end values, the rest maxima (the reference's rule).
            let got = if ["Q1", "THETA", "Q11", "F1"].contains(&name.as_str()) {
                s.last
            } else {
                s.max
            };
            let want = values[run];
            // The reference agrees with itself to 1e-3 and prints two decimals.
            let bound = (1e-3 * want.abs()).max(0.005);
            assert!(
                (got - want).abs() <= bound,
                "v0 = {speed}: {name} = {got}, reference {want}"
            );
        }
    }
}

#[test]
fn slack_rope_events_come_at_the_analytic_times() {
    let a = analyse("examples/bouncing_rope.bgl");
    let t = common::simulate(&a, &SimulationOptions::default());
    let (m, k, g, v0) = (2.0_f64, 800.0_f64, 9.81_f64, 3.0_f64);
    let w = (k / m).sqrt();
    // Free flight up and back: 2 v0/g. On the rope the stretch x(τ) = g/w²(1 - cos wτ) +
    // v0/w sin wτ returns to zero when tan(wτ/2) = -v0 w/g, with the speed v0 again.
    let flight = 2.0 * v0 / g;
    let taut = (2.0 * std::f64::consts::PI - 2.0 * (v0 * w / g).atan()) / w;
    let mut expected = Vec::new();
    let mut at = 0.0;
    while at + flight < 3.0 {
        at += flight;
        expected.push((at, true));
        if at + taut >= 3.0 {
            break;
        }
        at += taut;
        expected.push((at, false));
    }
    let got: Vec<(f64, bool)> = t.events.iter().map(|e| (e.time, e.value)).collect();
    assert_eq!(got.len(), expected.len(), "{got:?} vs {expected:?}");
    for ((tg, vg), (te, ve)) in got.iter().zip(&expected) {
        assert_eq!(vg, ve);
        // Root finding at rtol 1e-10 places events far closer than this.
        assert!((tg - te).abs() < 1e-7, "event at {tg}, analytic {te}");
    }
    // The tension never pulls the wrong way.
    let tension = t.column("tension").expect("tension");
    assert!(tension.iter().all(|&v| v >= 0.0));
}

#[test]
fn stop_when_ends_the_run_at_the_condition() {
    // A mass falling from rest: x = g t²/2 passes 10 m at t = sqrt(20/g).
    let a = analyse_text(
        "fall.bgl",
        "model Fall parameter Real g = 9.81; Se w(e = 2*g); I m(I = 2); 1 v; bond w -> v; bond v -> m;
         state Real x(start = 0); der(x) = m.f; stop when x > 10; experiment(stop = 5, interval = 0.1); end Fall;",
    );
    let t = common::simulate(&a, &SimulationOptions::default());
    let expected = (20.0_f64 / 9.81).sqrt();
    let stopped = t.stopped.expect("the condition is met");
    assert!(
        (stopped - expected).abs() < 1e-6,
        "stopped at {stopped}, expected {expected}"
    );
    assert_eq!(
        t.times.last().copied(),
        Some(stopped),
        "the last row is the stop"
    );
    assert!(t.warnings.is_empty());
}

#[test]
fn a_stop_condition_never_met_is_a_warning() {
    let a = analyse_text(
        "never.bgl",
        "model Never Se w(e = 1); I m(I = 1); 1 v; bond w -> v; bond v -> m; stop when m.f < -1; end Never;",
    );
    let t = common::simulate(&a, &SimulationOptions::default());
    assert_eq!(t.stopped, None);
    assert_eq!(t.warnings.len(), 1);
    assert_eq!(t.warnings[0].code, "W0503");
    assert!(!t.warnings[0].is_error());
}

/// A resistance that falls to zero with the charge: der(q) = (1 − q)/(0.5 − q), whose
/// solution from q = 0 reaches q = 0.5 with an infinite rate at t* = 0.5 + 0.5 ln 0.5
/// (from ∫ (0.5 − q)/(1 − q) dq = t). CVODE stepped across and went on to q = 3.4e6 by
/// t = 5 without a word; now the divisor's change of sign is a warning, at t* to 1e-4
/// (the rate's singularity is where the step size collapses, so it is found less
/// tightly than a smooth crossing). A divisor inside a branch of `if` is not watched.
#[test]
fn a_divisor_that_changes_sign_is_a_warning_at_the_singularity() {
    let a = analyse_text(
        "pinch.bgl",
        "model Pinch Se s(e = 1); C c(C = 1); R r(R = 0.5 - c.q); 1 n;
         bond s -> n; bond n -> c; bond n -> r; experiment(stop = 1); end Pinch;",
    );
    let t = common::simulate(&a, &SimulationOptions::default());
    let w: Vec<_> = t.warnings.iter().filter(|w| w.code == "W0510").collect();
    assert_eq!(w.len(), 1, "{:?}", t.warnings);
    let at: f64 = w[0]
        .message
        .split("by t = ")
        .nth(1)
        .and_then(|r| r.split(':').next())
        .and_then(|n| n.parse().ok())
        .expect("a time");
    let exact = 0.5 + 0.5 * 0.5f64.ln();
    assert!((at - exact).abs() < 1e-4, "{at} against {exact}");
    assert!(w[0].message.contains("`0.5 - c.q`"), "{}", w[0].message);
    // The same division under a branch that avoids it, and one that never nears zero.
    let a = analyse_text(
        "guarded.bgl",
        "model Guarded Se s(e = 1); C c(C = 1); R r(R = if c.q < 0.4 then 0.5 - c.q else 0.1);
         R leak(R = 2 + c.q); 1 n; bond s -> n; bond n -> c; bond n -> r; bond n -> leak;
         experiment(stop = 1); end Guarded;",
    );
    let t = common::simulate(&a, &SimulationOptions::default());
    assert!(
        t.warnings.iter().all(|w| w.code != "W0510"),
        "{:?}",
        t.warnings
    );
}

#[test]
fn a_charged_capacitor_discharges_from_its_start_value() {
    // der(q) = -(q/C)/R with q(0) = q0, so q = q0 exp(-t/(R C)).
    let a = analyse_text(
        "rc.bgl",
        "model RC parameter Real R = 2, Cap = 0.5; C c(C = Cap, q0 = 3); R r(R = R); 0 n; bond n -> c; bond n -> r;
         output Real voltage = c.e; experiment(stop = 2, interval = 0.01); end RC;",
    );
    let t = common::simulate(&a, &common::tight());
    let q = t.column("c.q").expect("c.q");
    let v = t.column("voltage").expect("voltage");
    for ((time, q), v) in t.times.iter().zip(&q).zip(&v) {
        let exact = 3.0 * (-time / 1.0).exp();
        assert!((q - exact).abs() < 1e-8, "q({time}) = {q}, exact {exact}");
        assert!((v - q / 0.5).abs() < 1e-12);
    }
}

#[test]
fn adams_and_bdf_agree_on_a_smooth_model() {
    let a = analyse("examples/mass_spring_damper.bgl");
    let options = |method| SimulationOptions {
        rtol: Some(1e-10),
        atol: Some(1e-12),
        method,
        ..SimulationOptions::default()
    };
    let bdf = common::simulate(&a, &options(bgl::solve::Method::Bdf));
    let adams = common::simulate(&a, &options(bgl::solve::Method::Adams));
    let (x, y) = (
        bdf.column("spring.q").expect("q"),
        adams.column("spring.q").expect("q"),
    );
    assert!(common::relative_to_range(&y, &x) < 1e-7);
}

#[test]
fn modulated_source_and_gyrator_and_bond_variables() {
    // A velocity feedback through a modulated source: der(p) = -Kp*p/m, so p decays as
    // p0*exp(-Kp*t/m). The same mass drives an MGY whose modulus is a constant written as
    // an expression of time, into a resistor: it must act as the plain GY it equals.
    let text = "model Feedback
        parameter Real m = 2, Kp = 3, r = 0.5, R = 4;
        I mass(I = m, p0 = 1);
        Se control(e = -Kp*mass.f);
        MGY g(r = r + 0*time);
        R load(R = R);
        1 v, w;
        bond control -> v; bond v -> mass; bond v -> g; bond g -> w; bond w -> load;
        output Real drive = bond[1].e;
        experiment(stop = 2, interval = 0.01);
      end Feedback;";
    let a = analyse_text("feedback.bgl", text);
    let t = common::simulate(&a, &common::tight());
    // The gyrator loads the mass like a damper r²/R: der(p) = -(Kp + r²/R) p/m.
    let rate = (3.0 + 0.25 / 4.0) / 2.0;
    let p = t.column("mass.p").expect("p");
    let drive = t.column("drive").expect("drive");
    for ((time, p), d) in t.times.iter().zip(&p).zip(&drive) {
        let exact = (-rate * time).exp();
        assert!((p - exact).abs() < 1e-8, "p({time}) = {p}, exact {exact}");
        assert!(
            (d + 3.0 * p / 2.0).abs() < 1e-12,
            "bond[1].e is the control effort"
        );
    }
}

#[test]
fn logic_in_conditions_gives_events_at_each_edge() {
    // A unit force on between t = 1 and t = 2 (and never before 0.5): the momentum ends
    // at exactly 1, and each edge is an event.
    let a = analyse_text(
        "pulse.bgl",
        "model Pulse Se push(e = if (time > 1 and time < 2) or not time > -1 then 1 else 0);
         I m(I = 1); bond push -> m; experiment(stop = 3, interval = 0.5); end Pulse;",
    );
    let t = common::simulate(&a, &common::tight());
    let p = t.column("m.p").expect("p");
    assert!(
        (p.last().copied().unwrap_or(0.0) - 1.0).abs() < 1e-9,
        "{p:?}"
    );
    let times: Vec<f64> = t.events.iter().map(|e| e.time).collect();
    assert!(
        times.iter().any(|x| (x - 1.0).abs() < 1e-9)
            && times.iter().any(|x| (x - 2.0).abs() < 1e-9),
        "{times:?}"
    );
}

/// A model with nothing to integrate still switches, stops and fails its limits in time
/// (it once held every relation at its start: `i` stayed 0 and the run never stopped).
/// A source stepping from 0 to 2 V at t = 0.35 on 4 Ω gives i = 0.5 A after it; the
/// square wave `sin(6t) > 0` falls at π/6 and rises at π/3; `stop when i*time > 0.43`
/// holds from t = 0.86, and `i < 0.4` fails at 0.35. Times to 1e-9 (the root finder's
/// rounding), values exact: each is a closed form of time alone.
#[test]
fn a_model_without_states_switches_stops_and_fails_limits_in_time() {
    let a = analyse_text(
        "switches.bgl",
        "model Switches Se s(e = if time > 0.35 then 2 else 0); R r(R = 4); bond s -> r;
         output Real i = r.f; output Real square = if sin(6*time) > 0 then 1 else -1;
         assert i < 0.4 \"current limit\"; stop when i*time > 0.43;
         experiment(stop = 2, interval = 0.1); end Switches;",
    );
    let t = common::simulate(&a, &SimulationOptions::default());
    let stopped = t.stopped.expect("the stop condition holds from 0.86");
    assert!((stopped - 0.86).abs() < 1e-9, "stopped at {stopped}");
    let (i, square) = (t.column("i").expect("i"), t.column("square").expect("sq"));
    for ((time, i), square) in t.times.iter().zip(i).zip(square) {
        let want = if *time > 0.35 { 0.5 } else { 0.0 };
        assert_eq!(i, want, "i at t = {time}");
        let phase = 6.0 * time;
        let want = if phase.sin() > 0.0 || *time == 0.0 {
            1.0
        } else {
            -1.0
        };
        assert_eq!(square, want, "square at t = {time}");
    }
    let times: Vec<f64> = t.events.iter().map(|e| e.time).collect();
    let pi = std::f64::consts::PI;
    for at in [0.35, pi / 6.0] {
        assert!(
            times.iter().any(|x| (x - at).abs() < 1e-9),
            "{at} in {times:?}"
        );
    }
    let limit = t.limits.first().expect("the limit");
    let failed = limit.failed.expect("it fails");
    assert!((failed - 0.35).abs() < 1e-9, "failed at {failed}");
}

/// A diode in series with a resistor charges a capacitor from a 50 Hz sine: the diode
/// conducts only near the crests, so between them every variable is at rest and a long
/// step would carry the solver over the next crest unseen (IDA did, at rtol 1e-12 and
/// this capacitance: the charge stayed at its first crest's 1.78e-4). The reference is
/// an independent integration: RK4 with 20,000 steps on q' = f(t, q), the diode's
/// current found by bisection at each evaluation. Bound: 1e-6 of the charge (RK4's
/// error at that step is far below; the solver's is about its tolerance).
#[test]
fn a_diode_conducting_only_on_the_crests_is_not_stepped_over() {
    let (u, r, c, is, vt) = (5.0, 100.0, 9.9999999e-5, 1e-12, 0.025);
    let omega = 2.0 * std::f64::consts::PI * 50.0;
    let current = |t: f64, q: f64| {
        // Is·(exp((v − R·f)/Vt) − 1) − f falls as f grows.
        let v = u * (omega * t).sin() - q / c;
        let g = |f: f64| is * (((v - r * f) / vt).exp() - 1.0) - f;
        let (mut lo, mut hi) = (-is, v.abs() / r + 1e-9);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let steps = 20_000;
    let q = common::rk4_in_time(current, 0.0, 0.04 / steps as f64, steps);
    let a = analyse_text(
        "rectifier.bgl",
        r#"
model Rectifier
  parameter Real U = 5;
  parameter Real R = 100;
  parameter Real Cap = 9.9999999e-5;
  parameter Real Is = 1e-12;
  parameter Real Vt = 0.025;
  Se s(e = U*sin(2*3.141592653589793*50*time));
  R r(R = R);
  R d(f = Is*(exp(e/Vt) - 1));
  C c(C = Cap);
  1 j;
  bond s -> j; bond j -> r; bond j -> d; bond j -> c;
  experiment(stop = 0.04, interval = 1e-4);
end Rectifier;
"#,
    );
    for rtol in [1e-8, 1e-10, 1e-12] {
        let options = SimulationOptions {
            rtol: Some(rtol),
            ..SimulationOptions::default()
        };
        let run = common::simulate(&a, &options);
        let last = run.rows.last().expect("rows")[0];
        assert!(
            (last - q).abs() < 1e-6 * q,
            "rtol {rtol}: final charge {last} against {q}"
        );
    }
}

/// A capacitor charged through a sharp diode from a 50 Hz sine: the diode conducts only
/// while the supply is within 2 % of its crest (about 1.3 ms of each 20 ms period), so
/// a solver whose steps are longer sees the diode off at both ends of every step. The
/// run must still find each window (one rising and one falling crossing in each of the
/// 50 periods, as `v` stays below U - 4.9 = 0.1 V) and charge as a fixed-step RK4 of
/// the same equation does. Tolerance: 1e-3 relative at the default rtol 1e-6 (the global
/// error of 100 switchings; measured 5e-4), 2e-5 at rtol 1e-8 (measured 3e-6). Missing
/// the crests gave 0.008 instead of 0.0897.
#[test]
fn a_relation_true_only_between_steps_is_not_stepped_over() {
    let reference = common::crest_voltage(4.9, 0.0, 1.0);
    charges_on_every_crest(&common::crest_model(4.9, None), reference, 1e-8);
}

/// Simulates a crest model at the default rtol, at `fine`, and with steps of at most
/// 10 µs, and checks its charge and its 100 crossings against `reference` (1e-3 relative
/// at the default rtol, 2e-5 at `fine`, as the tests that use it explain). The short steps
/// put many evaluations right at each trough, where a slope computed as a difference is
/// exactly zero or a few rounding errors either side: the solver's root search once lost
/// its bracket there and never returned (a `RESTING_SLOPE` of `f64::MIN_POSITIVE`
/// vanished in its quotients); measured 1.5e-4 with them.
fn charges_on_every_crest(text: &str, reference: f64, fine: f64) {
    let short = Some(1e-5);
    for (rtol, max_step, tolerance) in [
        (None, None, 1e-3),
        (Some(fine), None, 2e-5),
        (None, short, 1e-3),
    ] {
        let options = SimulationOptions {
            rtol,
            max_step,
            ..SimulationOptions::default()
        };
        let text = text.to_string();
        // Each takes well under a second (measured 0.3 s with the short steps).
        let (got, events) = common::within(Duration::from_secs(60), move || {
            let t = common::simulate(&analyse_text("crest.bgl", &text), &options);
            (
                *t.column("v").expect("v").last().expect("rows"),
                t.events.len(),
            )
        });
        assert!(
            (got - reference).abs() <= tolerance * reference,
            "rtol {rtol:?}, max step {max_step:?}: v(1) = {got}, RK4 {reference}"
        );
        assert_eq!(events, 100, "rtol {rtol:?}, max step {max_step:?}");
    }
}

/// The same crest diode with a wire's resistance in series: the two resistors form an
/// algebraic loop, so the diode's effort is an algebraic variable of a DAE (IDA). Its
/// condition reads that variable, whose rate only the solver has: its peaks must be
/// watched all the same, and the crossings placed on the algebraic variable settled at the
/// states (IDA's interpolant held it 0.25 V off between steps, which put each rising
/// crossing 0.4 ms late). Before, the run charged nothing (0 events, v = 3e-16); placing
/// crossings on the unsettled variable gave 0.160 and three events at each falling edge.
/// Tolerances as in the test above (measured 1.2e-5 and 7e-7).
#[test]
fn a_relation_on_an_algebraic_variable_true_only_between_steps_is_not_stepped_over() {
    let reference = common::crest_voltage(4.8, 5.0, 1.0);
    charges_on_every_crest(&common::crest_model(4.8, Some(5.0)), reference, 1e-9);
}
