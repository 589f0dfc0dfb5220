//! Components, packages and the standard library: flattening keeps the bond graph's
//! equations, parameters reach the parts, libraries load from folders.

use crate::common;

use bgl::equations::Style;
use bgl::pipeline::{self, SimulationOptions};
use bgl::source::Sources;
use common::{analyse, analyse_text, assert_identical};

#[test]
fn landing_gear_from_components_has_the_plain_models_equations() {
    let plain = analyse("examples/landing_gear.bgl");
    let parts = analyse("examples/landing_gear_components.bgl");
    let rename = [
        ("C2.q", "tyre.spring.q"),
        ("I5.p", "wheel.mass.p"),
        ("C9.q", "suspension.spring.q"),
        ("I12.p", "body.mass.p"),
    ];
    let text = |a: &bgl::pipeline::Analysis| bgl::report::equations_text(a, Style::Element);
    let lines = |t: String| -> Vec<(String, String)> {
        t.lines()
            .filter(|l| l.starts_with("der("))
            .map(|l| {
                let (a, b) = l.split_once(" = ").expect("lhs = rhs");
                (a.to_string(), b.to_string())
            })
            .collect()
    };
    let (plain_eqs, part_eqs) = (lines(text(&plain)), lines(text(&parts)));
    assert_eq!(plain_eqs.len(), part_eqs.len());
    for ((lhs, rhs), (plhs, prhs)) in plain_eqs.iter().zip(&part_eqs) {
        let mut lhs = lhs.clone();
        let mut rhs = rhs.clone();
        for (from, to) in rename {
            lhs = lhs.replace(from, to);
            rhs = rhs.replace(from, to);
        }
        assert_eq!(&lhs, plhs);
        assert_identical(prhs, &rhs);
    }
    // And the same trajectory.
    let (tp, tc) = (
        common::simulate(&plain, &SimulationOptions::default()),
        common::simulate(&parts, &SimulationOptions::default()),
    );
    for (from, to) in rename {
        let (x, y) = (
            tp.column(from).expect("plain"),
            tc.column(to).expect("parts"),
        );
        assert!(common::relative_to_range(&y, &x) < 1e-12, "{from} vs {to}");
    }
}

/// A series RC from 5 V (R = 1 kΩ, C = 1 µF) from the standard library, with the
/// declarations `more` (outputs, the experiment).
fn rc(more: &str) -> bgl::pipeline::Analysis {
    let text = format!(
        "model RC import Electrical.*; parameter Real R0 = 1e3, C0 = 1e-6;
         VoltageSource supply(V = 5); Resistor r(R = R0); Capacitor c(C = C0); Ground gnd;
         bond supply.a -> r.a; bond r.b -> c.a; bond c.b -> gnd.a; {more} end RC;"
    );
    analyse_text("rc.bgl", &text)
}

/// The tolerances the RC's closed-form tests run at (an absolute one below its charges).
fn rc_tight() -> SimulationOptions {
    SimulationOptions {
        rtol: Some(1e-10),
        atol: Some(1e-14),
        ..SimulationOptions::default()
    }
}

#[test]
fn electrical_rc_from_components_charges_exponentially() {
    // v_C = 5 (1 - exp(-t/(R C))).
    let a = rc("output Real v = c.capacitor.e; experiment(stop = 5e-3, interval = 1e-4);");
    let t = common::simulate(&a, &rc_tight());
    let v = t.column("v").expect("v");
    for (time, v) in t.times.iter().zip(&v) {
        let exact = 5.0 * (1.0 - (-time / 1e-3).exp());
        assert!(
            (v - exact).abs() < 1e-7 * 5.0,
            "v({time}) = {v}, exact {exact}"
        );
    }
}

/// The tolerance's absolute floor, as docs/language.md states it: the RC's charge stays
/// near 3 µC, below the default floor of 1e-9, so the default run holds it only to about
/// 1e-9 absolute (3e-4 of itself: here off its closed form by 2.4e-4, more than a
/// hundred times the 1e-6 asked for), and `--atol 1e-15` to its own size (1e-5 is loose
/// for that run's 3e-6).
#[test]
fn a_charge_below_the_tolerances_floor_needs_an_absolute_tolerance_of_its_size() {
    let a = rc("experiment(stop = 1e-3);");
    let exact = 5e-6 * (1.0 - (-1f64).exp());
    let error = |atol: Option<f64>| {
        let options = SimulationOptions {
            atol,
            ..SimulationOptions::default()
        };
        let t = common::simulate(&a, &options);
        let q = t.column("c.capacitor.q").expect("the charge");
        (q[q.len() - 1] - exact).abs() / exact
    };
    let (floored, own) = (error(None), error(Some(1e-15)));
    assert!(
        floored < 1e-9 / exact && floored > 1e-5,
        "default: {floored}"
    );
    assert!(own < 1e-5, "--atol 1e-15: {own}");
}

/// An instance's port reads as a connector does in Modelica: `r.b.e` its effort, `r.a.f`
/// the flow into the instance there. On the series RC from 5 V the current into the
/// resistor at a is i = (5/R) exp(-t/RC), the flow into it at b is -i, and into the
/// source at its pin -i; the voltage at the capacitor's pin is 5 (1 - exp(-t/RC)). To
/// the tight tolerances' 1e-7 of each signal's size.
#[test]
fn a_ports_effort_and_its_flow_into_the_instance_are_read() {
    let a = rc("output Real into_a = r.a.f; output Real into_b = r.b.f;
         output Real source = supply.a.f; output Real v = c.a.e;
         experiment(stop = 5e-3, interval = 1e-4);");
    let t = common::simulate(&a, &rc_tight());
    let column = |name: &str| t.column(name).expect(name);
    let (into_a, into_b, source, v) = (
        column("into_a"),
        column("into_b"),
        column("source"),
        column("v"),
    );
    for (k, time) in t.times.iter().enumerate() {
        let i = 5e-3 * (-time / 1e-3).exp();
        let close = |x: f64, exact: f64, size: f64| (x - exact).abs() < 1e-7 * size;
        assert!(
            close(into_a[k], i, 5e-3),
            "r.a.f({time}) = {}, exact {i}",
            into_a[k]
        );
        assert!(close(into_b[k], -i, 5e-3), "r.b.f({time}) = {}", into_b[k]);
        assert!(
            close(source[k], -i, 5e-3),
            "supply.a.f({time}) = {}",
            source[k]
        );
        assert!(close(v[k], 5.0 - 1e3 * i, 5.0), "c.a.e({time}) = {}", v[k]);
    }
}

/// A two-port inside an instance has no bond numbers of the model's: the message points
/// at the port it is bonded to.
#[test]
fn a_two_ports_variable_inside_an_instance_points_at_its_port() {
    let mut sources = Sources::new();
    let text = "model M import Hydraulic.*; import Mechanical.*;
         PressureSource s(P = 1); Cylinder ram(A = 0.5); Mass body(m = 1);
         bond s.a -> ram.a; bond ram.b -> body.a;
         output Real y = ram.piston.e; end M;";
    let Err(errors) = pipeline::analyse(&mut sources, "ram.bgl", text) else {
        panic!("an error");
    };
    let help = errors
        .iter()
        .find_map(|d| d.help.clone())
        .unwrap_or_default();
    assert!(help.contains("`ram.a.e` or `ram.a.f`"), "{errors:?}");
}

#[test]
fn a_library_folder_adds_components() {
    let dir = std::env::temp_dir().join(format!("bgl-lib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("folder");
    std::fs::write(
        dir.join("mine.bgl"),
        "package Mine component Weight \"a constant force\" parameter Real F; port a; Se f(e = F); bond f -> a; end Weight; end Mine;",
    )
    .expect("write");
    let text = "model UsesLib Mine.Weight w(F = 2); I m(I = 1); bond w.a -> m; end UsesLib;";
    let mut sources = Sources::new();
    let a = pipeline::analyse_with(&mut sources, "uses.bgl", text, std::slice::from_ref(&dir))
        .expect("analyses with the folder");
    let t = common::simulate(
        &a,
        &SimulationOptions {
            stop: Some(1.0),
            ..SimulationOptions::default()
        },
    );
    let p = t.column("m.p").expect("p");
    assert!(
        (p.last().copied().unwrap_or(0.0) - 2.0).abs() < 1e-9,
        "p(1) = F t = 2"
    );
    let mut sources = Sources::new();
    assert!(
        pipeline::analyse(&mut sources, "uses.bgl", text).is_err(),
        "without the folder the component is unknown"
    );
}

#[test]
fn motor_and_gear_reach_the_back_emf_speed() {
    // Without friction the motor stops accelerating when K*w_motor = V; the gear halves it.
    let a = analyse("examples/motor_gear.bgl");
    let t = common::simulate(&a, &common::tight());
    let speed = t.column("load.speed").expect("speed");
    let (v, k, n) = (12.0, 0.1, 0.5);
    let last = speed.last().copied().unwrap_or(0.0);
    assert!(
        (last - n * v / k).abs() < 1e-6 * n * v / k,
        "load speed {last}"
    );
}

#[test]
fn hydraulic_cylinder_is_a_first_order_lag() {
    // m v' = P A - (R A² + c) v  =>  v = v_inf (1 - exp(-t/tau))
    let a = analyse("examples/hydraulic_cylinder.bgl");
    let t = common::simulate(&a, &common::tight());
    let (p, r, area, m, c) = (1e6_f64, 1e9_f64, 1e-3_f64, 10.0_f64, 500.0_f64);
    let drag = r * area * area + c;
    let (v_inf, tau) = (p * area / drag, m / drag);
    let v = t.column("cart.velocity").expect("velocity");
    for (time, v) in t.times.iter().zip(&v) {
        let exact = v_inf * (1.0 - (-time / tau).exp());
        assert!(
            (v - exact).abs() < 1e-7 * v_inf,
            "v({time}) = {v}, exact {exact}"
        );
    }
}

#[test]
fn thermal_rc_warms_towards_ambient_plus_q_r() {
    let a = analyse("examples/thermal_rc.bgl");
    let t = common::simulate(&a, &common::tight());
    let (q, cth, rth, tamb) = (100.0_f64, 5e3_f64, 0.2_f64, 293.15_f64);
    let temperature = t.column("body.T").expect("T");
    for (time, temp) in t.times.iter().zip(&temperature) {
        let exact = tamb + q * rth * (1.0 - (-time / (rth * cth)).exp());
        assert!(
            (temp - exact).abs() < 1e-7 * q * rth,
            "T({time}) = {temp}, exact {exact}"
        );
    }
}

#[test]
fn sma_actuator_heats_contracts_and_pumps_as_the_analytic_balances_say() {
    let a = analyse("examples/sma_actuator.bgl");
    let t = common::simulate(&a, &SimulationOptions::default());
    let at = |name: &str, time: f64| {
        let i = t
            .times
            .iter()
            .position(|s| (s - time).abs() < 1e-9)
            .expect("output time");
        t.column(name).expect(name)[i]
    };
    // Thermal: the mechanics do not feed back into the wire's heat, so with the supply on
    // its temperature is the first-order rise Tamb + P*Rth*(1 - exp(-t/(Rth*Cth))),
    // P = V^2/R = 2 W, Rth*Cth = 6 s. The run's rtol is 1e-8.
    for time in [2.0, 5.0, 8.0] {
        let analytic = 293.15 + 2.0 * 60.0 * (1.0 - f64::exp(-time / 6.0));
        let got = at("T", time);
        assert!(
            (got - analytic).abs() < 1e-5,
            "T({time}) = {got}, analytic {analytic}"
        );
    }
    // Mechanical-hydraulic: at 8 s the piston has settled, so the wire's tension
    // k*(x + strain*f) balances the accumulator's pressure on the piston, -A^2*x/Ch:
    // x = -k*strain*f / (k + A^2/Ch), f the austenite fraction there.
    let f = at("wire.austenite", 8.0);
    let (k, strain, area, ch) = (2e4, 4e-3, 1e-4, 5e-13);
    let x = -k * strain * f / (k + area * area / ch);
    let got = at("x", 8.0);
    assert!(
        (got - x).abs() < 1e-3 * x.abs(),
        "x(8) = {got}, balance {x}"
    );
    assert!((at("p", 8.0) - (-area * x / ch)).abs() < 1e-3 * (-area * x / ch));
    // Cooled again, the alloy is martensite and the accumulator has pushed the rod back.
    assert!(at("wire.austenite", 20.0) < 0.01);
    assert!(at("x", 20.0).abs() < 0.01 * x.abs());
}

#[test]
fn idle_junctions_are_simplified_away_without_changing_the_equations() {
    // The mass-spring-damper of examples/, with junctions that do nothing: a chain of
    // three 1-junctions for the one velocity, a pass-through 0-junction before the force.
    let padded = analyse_text(
        "padded.bgl",
        "model Padded
           parameter Real m = 2, k = 200, b = 4;
           Se force(e = sin(time)); I mass(I = m); C spring(C = 1/k); R damper(R = b);
           1 v1, v2, v3;  0 relay;
           bond force -> relay;  bond relay -> v1;  bond v1 -> v2;  bond v2 -> v3;
           bond v1 -> mass;  bond v2 -> spring;  bond v3 -> damper;
           output Real through = bond[3].f;
         end Padded;",
    );
    let plain = analyse_text(
        "plain.bgl",
        "model Plain
           parameter Real m = 2, k = 200, b = 4;
           Se force(e = sin(time)); I mass(I = m); C spring(C = 1/k); R damper(R = b);
           1 v;
           bond force -> v;  bond v -> mass;  bond v -> spring;  bond v -> damper;
           output Real through = v.f;
         end Plain;",
    );
    // v2 and v3 merge into v1 except that bond 3 (v1 -> v2) is read by an output and
    // stays; relay passes power through and goes.
    assert_eq!(padded.model.simplified, 2);
    let text = |a: &bgl::pipeline::Analysis| bgl::report::equations_text(a, Style::Element);
    let (padded, plain) = (text(&padded), text(&plain));
    assert_eq!(padded.lines().count(), plain.lines().count());
    for (got, expected) in padded.lines().zip(plain.lines()) {
        let (lhs, rhs) = got.split_once(" = ").expect("lhs = rhs");
        let (plhs, prhs) = expected.split_once(" = ").expect("lhs = rhs");
        assert_eq!(lhs, plhs);
        assert_identical(rhs, prhs);
    }
    // A junction of two bonds that both point in turns a sign and stays.
    let inverter = analyse_text(
        "inverter.bgl",
        "model Inverter
           Sf push(f = 1); C spring(C = 1);
           0 node;
           bond push -> node;  bond spring -> node;
         end Inverter;",
    );
    assert_eq!(inverter.model.simplified, 0);
}

#[test]
fn a_pump_driven_at_constant_speed_builds_the_pipes_pressure() {
    // A shaft held at w drives a displacement pump into a pipe of resistance R open to
    // zero pressure, past an accumulator: the pressure rises as a first-order lag to
    // R*D*w with time constant R*C, and the shaft then carries the torque D*p.
    let a = analyse_text(
        "pump.bgl",
        "model PumpLine
           parameter Real w = 100, D = 1e-6, R = 1e9, C = 1e-10;
           Rotational.SpeedSource motor(w = w);
           Hydraulic.Pump pump(D = D);
           Hydraulic.Accumulator tank(C = C);
           Hydraulic.Pipe pipe(R = R);
           Hydraulic.PressureSource drain(P = 0);
           0 line;
           bond motor.a -> pump.a;  bond pump.b -> line;
           bond line -> tank.a;  bond line -> pipe.a;  bond pipe.b -> drain.a;
           output Real p = tank.volume.e;
           output Real torque = motor.source.e;
           experiment(stop = 0.5, interval = 0.01);
         end PumpLine;",
    );
    let t = common::simulate(&a, &common::tight());
    let (p, torque) = (
        t.column("p").expect("p"),
        t.column("torque").expect("torque"),
    );
    for (i, time) in t.times.iter().enumerate() {
        let analytic = 1e9 * 1e-6 * 100.0 * (1.0 - f64::exp(-time / 0.1));
        assert!((p[i] - analytic).abs() < 1e-6 * 1e5, "p({time}) = {}", p[i]);
        assert!((torque[i] - 1e-6 * p[i]).abs() < 1e-9, "torque at {time}");
    }
}

#[test]
fn instances_declared_in_a_list_are_the_same_as_one_by_one() {
    let listed = analyse_text(
        "listed.bgl",
        "model Two
           Se drive(e = sin(time)); I m1(I = 1), m2(I = 2) \"the heavier\";
           C s(C = 0.01); 1 v1, v2; 0 f;
           bond drive -> v1; bond v1 -> m1; bond v1 -> f; bond f -> v2; bond f -> s; bond v2 -> m2;
           state Real x(start = 1), y;
           der(x) = -x; der(y) = x;
         end Two;",
    );
    let single = analyse_text(
        "single.bgl",
        "model Two
           Se drive(e = sin(time)); I m1(I = 1); I m2(I = 2) \"the heavier\";
           C s(C = 0.01); 1 v1, v2; 0 f;
           bond drive -> v1; bond v1 -> m1; bond v1 -> f; bond f -> v2; bond f -> s; bond v2 -> m2;
           state Real x(start = 1); state Real y;
           der(x) = -x; der(y) = x;
         end Two;",
    );
    let text = |a: &bgl::pipeline::Analysis| bgl::report::equations_text(a, Style::Element);
    assert_eq!(text(&listed), text(&single));
    assert_eq!(listed.equations.states.len(), 5);
}

/// A cart on a spring, started at 1 m/s: its velocity is cos(√(k/m)·t).
const CART: &str = "component Spring \"a linear spring between a and b\"
  parameter Real k \"stiffness [N/m]\";
  port a, b;
  0 force;
  C spring(C = 1/k);
  bond a -> force;  bond force -> b;  bond force -> spring;
end Spring;

model Cart
  parameter Real F = 0;
  import Mechanical.*;
  Mass cart(m = 2, v0 = 1);  Spring link(k = 100);  Fixed wall;
  Se push(e = F*sin(time));  1 v;
  bond wall.a -> link.a;  bond link.b -> v;  bond push -> v;  bond v -> cart.a;
  experiment(stop = 1, interval = 0.5);
end Cart;
";

fn final_velocity(session: &bgl::Session) -> f64 {
    let run = session.simulate(&common::tight()).expect("a run");
    *run.column("cart.velocity")
        .expect("the output")
        .last()
        .expect("rows")
}

/// `cart.m` and `link.k`, the arguments of the model's own instances, are set like its
/// parameters: the velocity follows the closed form for each value, and once they are
/// parameters a new value runs the same compiled program. Tolerance: rtol 1e-10 on a
/// unit amplitude over one second; 1e-6 leaves a hundredfold margin.
#[test]
fn instance_arguments_are_set_like_parameters() {
    let mut session = bgl::Session::new();
    session.load_text("cart.bgl", CART).expect("the model");
    assert!((final_velocity(&session) - 50f64.sqrt().cos()).abs() < 1e-6);
    session.set("cart.m", 4.0).expect("an instance's argument");
    session
        .set("link.k", 100.0)
        .expect("a component's required parameter");
    let compiled: *const _ = session.compiled().expect("compiled");
    assert!((final_velocity(&session) - 5f64.cos()).abs() < 1e-6);
    session.set("link.k", 25.0).expect("set again");
    assert!((final_velocity(&session) - 2.5f64.cos()).abs() < 1e-6);
    assert!(std::ptr::eq(
        compiled,
        session.compiled().expect("compiled")
    ));
    let names: Vec<String> = session
        .parameters()
        .expect("parameters")
        .into_iter()
        .map(|(n, _)| n)
        .collect();
    assert!(names.contains(&"cart.m".to_string()), "{names:?}");
    // The model's text writes the values as the instances' arguments, and loads again
    // to the same run.
    let text = session.model_text().expect("the text");
    assert!(text.contains("cart(m = 4, v0 = 1)"), "{text}");
    assert!(text.contains("link(k = 25)"), "{text}");
    let mut again = bgl::Session::new();
    again.load_text("again.bgl", &text).expect("the text loads");
    assert_eq!(final_velocity(&again), final_velocity(&session));
}

/// An element's law and start values (given or not) are arguments too (`--set
/// spring.C=…` as in 20-sim), and a sweep over them compiles once: each run's final
/// displacement is the closed form. At rtol 1e-10 and atol 1e-12 on an amplitude of 1e-3
/// the error is 2.7e-8 of q0 after 1.6 periods; 1e-6 leaves a margin, and a wrong period
/// would be off by a large part of the amplitude.
#[test]
fn element_arguments_are_swept_like_parameters() {
    let model = "model Oscillator
  parameter Real k = 100;
  I mass(I = 2);  C spring(C = 1/k, q0 = 1e-3);  1 v;
  bond v -> mass;  bond v -> spring;
  experiment(stop = 1, interval = 0.5);
end Oscillator;
";
    let mut session = bgl::Session::new();
    session.load_text("osc.bgl", model).expect("the model");
    let sets = [
        "mass.I=1,4".to_string(),
        "spring.C=0.01".to_string(),
        "spring.q0=1e-3,2e-3".to_string(),
        // Not given: the mass starts at rest unless set.
        "mass.p0=0,1e-3".to_string(),
    ];
    let summaries = ["final:spring.q".to_string()];
    let spec = bgl::study::Spec {
        sets: &sets,
        summaries: &summaries,
        ..bgl::study::Spec::default()
    };
    // The mass's start momentum, not given, is set from zero: 2 gives the spring's
    // q = p0·√(C/I)·sin(t/√(IC)) on top.
    session
        .set("mass.p0", 0.0)
        .expect("a start value not given");
    let plan = session.sweep_plan(&spec).expect("a plan");
    let mut got = Vec::new();
    session
        .sweep(&plan, &common::tight(), 2, &mut |row| {
            got.push((row.point.clone(), row.outcome.expect("a run").values[0]));
            true
        })
        .expect("the sweep");
    assert_eq!(got.len(), 8);
    for (point, q) in got {
        let [i, c, q0, p0] = point[..] else {
            panic!("four axes: {point:?}")
        };
        // q' = p/I, p' = -q/C: q = q0·cos(ωt) + p0/(Iω)·sin(ωt), ω = 1/√(IC), t = 1.
        let omega = 1.0 / (i * c).sqrt();
        let expected = q0 * omega.cos() + p0 / (i * omega) * omega.sin();
        assert!(
            (q - expected).abs() < 1e-6 * q0,
            "{point:?}: {q} against {expected}"
        );
    }
}

/// What cannot be a parameter says why: an argument that varies in time, a name inside
/// an instance, an argument the instance does not take.
#[test]
fn arguments_that_cannot_be_parameters_say_why() {
    let mut session = bgl::Session::new();
    session.load_text("cart.bgl", CART).expect("the model");
    let said = |session: &mut bgl::Session, name: &str| {
        let d = session.set(name, 1.0).expect_err(name);
        format!("{} | {}", d.message, d.help.unwrap_or_default())
    };
    let varying = said(&mut session, "push.e");
    assert!(
        varying.contains("it is given `e = F*sin(time)`, which reads `time`"),
        "{varying}"
    );
    let inside = said(&mut session, "cart.mass.I");
    assert!(inside.contains("is inside the instance `cart`"), "{inside}");
    assert!(inside.contains("cart.m"), "{inside}");
    let unknown = said(&mut session, "cart.mm");
    assert!(unknown.contains("has no `mm`"), "{unknown}");
    assert!(unknown.contains("did you mean `cart.m`?"), "{unknown}");
    // Nothing was changed by the refusals.
    assert_eq!(
        session.parameters().expect("parameters"),
        vec![("F".to_string(), 0.0)]
    );
}
