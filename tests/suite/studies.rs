//! Design studies: limits (`assert`) over a run, checked against closed forms.

use crate::common;
use bgl::pipeline::SimulationOptions;

/// A unit mass on a spring of stiffness k, pushed by a unit force from rest: the stretch
/// is q(t) = (1 - cos ωt)/k with ω = √k, the velocity f(t) = sin(ωt)/ω.
const PUSHED_SPRING: &str = r#"
model Pushed "a unit force on a mass and a spring"
  parameter Real k = 100;
  Se force(e = 1);
  I mass(I = 1);
  C spring(C = 1/k);
  1 j;
  bond force -> j; bond j -> mass; bond j -> spring;
  assert spring.q < 0.015 "stretch limit [m]";
  assert mass.f > -1 and mass.f < 1;
  experiment(stop = 1, interval = 0.001);
end Pushed;
"#;

/// The stretch limit first fails where (1 - cos 10t)/100 = 0.015, t = acos(-1/2)/10,
/// found by root finding to the solver's tolerance (1e-10 relative: 1e-7 in time is
/// loose for it); its worst margin is 0.015 - 2/k at t = π/10, seen at the output times
/// (the nearest, 0.314, is 1.6e-4 from π/10: the margin there is 1.3e-8 off the extreme,
/// (ωδ)²/2k). The speed limit holds,
/// its least margin 1 - 1/ω at ωt = π/2.
#[test]
fn a_limit_fails_where_the_closed_form_says_and_reports_its_worst_margin() {
    let a = common::analyse_text("pushed.bgl", PUSHED_SPRING);
    let run = common::simulate(&a, &common::tight());
    let [stretch, speed] = &run.limits[..] else {
        panic!("two limits: {:?}", run.limits)
    };
    let failed = stretch.failed.expect("the stretch limit fails");
    let exact = (-0.5f64).acos() / 10.0;
    assert!((failed - exact).abs() < 1e-7, "{failed} against {exact}");
    assert!(
        (stretch.worst - (0.015 - 0.02)).abs() < 2e-8,
        "{}",
        stretch.worst
    );
    assert!((stretch.worst_time - std::f64::consts::PI / 10.0).abs() < 1e-3);
    assert_eq!(stretch.condition, "spring.q < 0.015");
    assert_eq!(stretch.message.as_deref(), Some("stretch limit [m]"));
    assert_eq!(speed.failed, None);
    // At t = π/20, 8e-5 from the output 0.157: 3.2e-8 off, (ωδ)²/2ω.
    assert!((speed.worst - 0.9).abs() < 1e-7, "{}", speed.worst);
    // One warning, with the code for a failed limit.
    let codes: Vec<String> = run.warnings.iter().map(|w| w.code.to_string()).collect();
    assert_eq!(codes, ["W0506"], "{codes:?}");
}

/// With `stop_on_limit` the run ends where the limit first fails: its last row is there.
#[test]
fn stop_on_limit_ends_the_run_where_a_limit_fails() {
    let a = common::analyse_text("pushed.bgl", PUSHED_SPRING);
    let options = SimulationOptions {
        stop_on_limit: true,
        ..common::tight()
    };
    let run = common::simulate(&a, &options);
    let last = *run.times.last().expect("rows");
    let exact = (-0.5f64).acos() / 10.0;
    assert!((last - exact).abs() < 1e-7, "{last} against {exact}");
    assert_eq!(run.stopped, Some(last));
    let q = run.column("spring.q").expect("the stretch");
    assert!((q[q.len() - 1] - 0.015).abs() < 1e-9, "{}", q[q.len() - 1]);
}

/// A component's limit is the instance's: its names are prefixed like the rest.
#[test]
fn a_components_limit_holds_for_each_instance() {
    let text = r#"
component Spring "a spring with a working limit"
  parameter Real k = 100;
  parameter Real most = 1;
  port a;
  C c(C = 1/k);
  bond a -> c;
  assert c.e < most "working limit [N]";
end Spring;

model Two
  Se force(e = 1);
  I mass(I = 1);
  Spring soft(k = 100, most = 1.5), hard(k = 400, most = 1.5);
  1 j;
  bond force -> j; bond j -> mass; bond j -> soft.a; bond j -> hard.a;
  experiment(stop = 1);
end Two;
"#;
    // On one 1-junction the springs share the stretch q = (1 - cos ωt)/500, ω = √500:
    // the soft one's force 100q stays under 0.4, the hard one's 400q reaches 1.6 and
    // passes 1.5 where cos ωt = -7/8.
    let a = common::analyse_text("two.bgl", text);
    let run = common::simulate(&a, &common::tight());
    let names: Vec<&str> = run.limits.iter().map(|l| l.condition.as_str()).collect();
    assert_eq!(names, ["soft.c.e < 1.5", "hard.c.e < 1.5"], "{names:?}");
    assert_eq!(run.limits[0].failed, None, "{:?}", run.limits);
    let failed = run.limits[1].failed.expect("the hard spring's limit fails");
    let exact = (-0.875f64).acos() / 500f64.sqrt();
    assert!((failed - exact).abs() < 1e-7, "{failed} against {exact}");
}
