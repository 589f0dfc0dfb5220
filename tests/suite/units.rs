//! Units (docs/language.md, Units): every example and the standard library agree with
//! their units; deliberate mistakes are found, each with the two units worked out by
//! hand in the comment beside it; models without units say nothing.

use bgl::diagnostics::{code, Diagnostic};
use bgl::pipeline;
use bgl::source::Sources;

fn unit_warnings(text: &str) -> Vec<Diagnostic> {
    let mut sources = Sources::new();
    match pipeline::analyse(&mut sources, "units.bgl", text) {
        Ok(a) => a
            .warnings
            .into_iter()
            .filter(|d| d.code == code::UNITS || d.code == code::BAD_UNIT)
            .collect(),
        Err(d) => panic!("{}", bgl::diagnostics::render(&d, &sources, false)),
    }
}

fn messages(text: &str) -> Vec<String> {
    unit_warnings(text)
        .into_iter()
        .map(|d| {
            let mut m = d.message;
            if let Some(h) = d.help {
                m.push_str(" | ");
                m.push_str(&h);
            }
            m
        })
        .collect()
}

#[test]
fn every_example_agrees_with_its_units() {
    let examples = crate::common::example_files();
    for path in &examples {
        let text = crate::common::read(path);
        assert_eq!(messages(&text), Vec::<String>::new(), "{path}");
    }
    assert!(examples.len() >= 15, "only {} examples", examples.len());
}

/// The arresting gear with the pendant's stiffness in lb/in instead of lb/ft: its law
/// `K1*q` (q in ft, from the output Q4 = pendant.q "[ft]") is in lb/in·ft = 12 lb, and
/// its bond's effort is in lb (E4 = pendant.e "[lb]").
#[test]
fn a_stiffness_in_the_wrong_size_is_twelve_times_too_large() {
    let text = crate::common::read("examples/arresting_gear.bgl");
    let wrong = text.replace(
        "\"deck-pendant stiffness [lb/ft]\"",
        "\"deck-pendant stiffness [lb/in]\"",
    );
    assert_ne!(text, wrong);
    let w = unit_warnings(&wrong);
    assert_eq!(w.len(), 1, "{w:#?}");
    assert_eq!(
        w[0].message,
        "units disagree: the law of `pendant` is in 12 lb, but its bond's effort is in lb"
    );
    // Where the units compared were learnt: K1's declaration, and E4 and Q4.
    let labels: Vec<&str> = w[0].labels.iter().map(|l| l.message.as_str()).collect();
    assert!(
        labels.iter().any(|l| l.contains("parameter `K1`")),
        "{labels:?}"
    );
    assert!(labels.iter().any(|l| l.contains("`E4`")), "{labels:?}");
}

#[test]
fn mistakes_are_found_with_both_units() {
    // (model, the one message expected), each worked out by hand.
    let cases = [
        // A shaft bonded straight to a mass: the inertia's port is rotation (N m), the
        // 1-junction's bonds carry the spring's force (translation, N).
        (
            "model M
               import Mechanical.*;
               Mass cart(m = 1); Rotational.Inertia wheel(J = 0.1); Spring s(k = 100); Fixed wall;
               1 v;
               bond wall.a -> s.a; bond s.b -> v; bond v -> cart.a; bond v -> wheel.a;
             end M;",
            "units disagree: the effort at port `a` of `wheel` is in N m, but the effort of bond 4 is in N",
        ),
        // An inductance given as a resistance: H against Ohm.
        (
            "model M
               import Electrical.*;
               parameter Real L = 1e-3 \"[H]\";
               VoltageSource u(V = 1); Resistor r(R = L); Ground g;
               bond u.a -> r.a; bond r.b -> g.a;
             end M;",
            "units disagree: the argument `R` of `r` is in H, but the component's parameter `R` is in Ohm",
        ),
        // A rack and pinion's radius is a length (N m / N); an area is not.
        (
            "model M
               parameter Real r = 0.05 \"pinion [m2]\";
               Rotational.Torque t(tau = 1); Rotational.RackPinion rp(r = r);
               Mechanical.Mass load(m = 1);
               bond t.a -> rp.a; bond rp.b -> load.a;
             end M;",
            "units disagree: the argument `r` of `rp` is in m2, but the component's parameter `r` is in m",
        ),
        // Plain elements: the force is N and the velocity m/s (an output says so), so a
        // resistance is N s/m; a mass in kg is not one.
        (
            "model M
               parameter Real F = 1 \"[N]\", m = 2 \"[kg]\";
               Se push(e = F); R d(R = m);
               1 v; output Real speed = v.f \"[m/s]\";
               bond push -> v; bond v -> d;
             end M;",
            "units disagree: the resistance of `d` is in kg, but its bond's effort / flow is in N s/m",
        ),
        // A momentum (N s) added to a displacement (m).
        (
            "model M
               parameter Real F = 1 \"[N]\", m = 2 \"[kg]\", k = 10 \"[N/m]\";
               Se push(e = F); I mass(I = m); C spring(C = 1/k);
               1 v; bond push -> v; bond v -> mass; bond v -> spring;
               output Real nonsense = mass.p + spring.q;
             end M;",
            "units disagree: a sum's terms are in N s and in m",
        ),
        // The sine of a length.
        (
            "model M
               parameter Real F = 1 \"[N]\", m = 2 \"[kg]\", k = 10 \"[N/m]\";
               Se push(e = F); I mass(I = m); C spring(C = 1/k);
               1 v; bond push -> v; bond v -> mass; bond v -> spring;
               output Real wave = sin(spring.q);
             end M;",
            "units disagree: a quantity in m is the argument of `sin`",
        ),
        // A table of force against time read with a displacement.
        (
            "model M
               parameter Real F = 1 \"[N]\", m = 2 \"[kg]\", k = 10 \"[N/m]\";
               table push(x = \"s\", y = \"N\") = [0, 0; 1, 1];
               Se force(e = interp(push, spring.q)); I mass(I = m); C spring(C = 1/k);
               1 v; bond force -> v; bond v -> mass; bond v -> spring;
             end M;",
            "units disagree: a table's argument and its first column are in s and in m",
        ),
        // A state declared in seconds whose rate is a velocity.
        (
            "model M
               parameter Real F = 1 \"[N]\", m = 2 \"[kg]\";
               Se push(e = F); I mass(I = m);
               1 v; bond push -> v; bond v -> mass;
               output Real speed = v.f \"[m/s]\";
               state Real x(start = 0) \"travel [s]\"; der(x) = mass.f;
             end M;",
            "units disagree: the rate of `x` is in m/s, but `x` per second is in 1",
        ),
        // Modelica's modifier, a gyrator between electrical and rotation: its modulus is
        // V/(rad/s) = V s; a motor constant in N m is not.
        (
            "model M
               parameter Real K(unit = \"N m\") = 0.1;
               Electrical.VoltageSource u(V = 1);
               GY motor(r = K); Rotational.Inertia shaft(J = 1e-3);
               bond u.a -> motor; bond motor -> shaft.a;
             end M;",
            "units disagree: the modulus of `motor` is in N m, but its bonds' effort in / flow out is in V s",
        ),
        // The same with Modelica's modifier on the state, and a domain named as
        // Modelica names it: a shaft's speed (rad/s) is not a length per second.
        (
            "component Shaft
               port in a: Rotational;
               parameter Real J = 1 \"[kg m2]\";
               I j(I = J); bond a -> j;
             end Shaft;
             model M
               Shaft s; Se t(e = 1); bond t -> s.a;
               state Real angle(start = 0, unit = \"m\"); der(angle) = s.j.f;
             end M;",
            "units disagree: the rate of `angle` is in 1/s, but `angle` per second is in m/s",
        ),
        // A mistaken domain, and an unknown unit.
        (
            "component Shaft
               port in a: rotaton;
               I j(I = 1); bond a -> j;
             end Shaft;
             model M
               Shaft s; Se t(e = 1); bond t -> s.a;
             end M;",
            "`rotaton` is not a domain | did you mean `rotation`?",
        ),
        (
            "model M
               parameter Real m(unit = \"kgs\") = 1;
               Se s(e = 1); I mass(I = m); bond s -> mass;
             end M;",
            "`kgs` is not a unit bgl knows",
        ),
    ];
    for (model, expected) in cases {
        let got = messages(model);
        assert_eq!(got.len(), 1, "{model}\n{got:#?}");
        assert!(got[0].starts_with(expected), "{model}\n{got:#?}");
    }
}

/// A model without units, however odd its values, says nothing about them; one whose
/// units all agree says nothing either.
#[test]
fn models_without_units_or_with_right_ones_are_not_bothered() {
    for model in [
        // The landing gear of the seed paper as its figure writes it, no units at all.
        crate::common::read("examples/landing_gear.bgl"),
        // Right units, several ways of writing them.
        "model M
           parameter Real F(unit = \"N\") = 1, m = 2 \"[kg]\", k = 10 \"[N.m-1]\";
           parameter Real c = 3 \"[kg/s]\";
           table stiffening(x = \"m\", y = \"N\") = [0, 0; 1, 10];
           Se push(e = F); I mass(I = m, p0 = 0); C spring(e = k*q + interp(stiffening, q));
           R d(R = c); TF lever(n = 2); C arm(C = 1/k);
           1 v;
           output Real speed = v.f \"[mm/ms]\";
           output Real power(unit = \"W\") = push.e*v.f;
           bond push -> v; bond v -> mass; bond v -> spring; bond v -> d;
           bond v -> lever; bond lever -> arm;
           state Real x(start = 0, unit = \"m\"); der(x) = mass.f;
         end M;"
            .to_string(),
    ] {
        assert_eq!(messages(&model), Vec::<String>::new(), "{model}");
    }
}

/// The units written as modifiers and domains print back as they were written: the
/// printed model gives the same warnings.
#[test]
fn units_and_domains_print_back() {
    let text = "component Shaft
                  port in a: rotation;
                  parameter Real J(unit = \"kg m2\");
                  I j(I = J); bond a -> j;
                end Shaft;
                model M
                  parameter Real J(unit = \"kg\") = 1;
                  table t(x = \"s\", y = \"N m\") = [0, 0; 1, 1];
                  Shaft s(J = J); Se torque(e = interp(t, time)); bond torque -> s.a;
                  output Real w(unit = \"rad/s\") = torque.f;
                  state Real turns(start = 0, unit = \"rad\"); der(turns) = torque.f;
                end M;";
    let before = messages(text);
    assert_eq!(before.len(), 1, "{before:#?}");
    let mut session = bgl::session::Session::new();
    session.load_text("units.bgl", text).expect("loads");
    let printed = session.model_text().expect("prints");
    for written in [
        "port in a: rotation;",
        "J(unit = \"kg m2\")",
        "table t(x = \"s\", y = \"N m\")",
        "output Real w(unit = \"rad/s\")",
        "state Real turns(start = 0, unit = \"rad\")",
    ] {
        assert!(printed.contains(written), "{written} in\n{printed}");
    }
    assert_eq!(messages(&printed), before, "{printed}");
}

/// `--strict-units` stops the command before it runs (exit 1, no file written); without
/// it the run goes on with the warning.
#[test]
fn strict_units_make_unit_warnings_errors() {
    let dir = std::env::temp_dir().join(format!("bgl-units-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a folder");
    let model = dir.join("mass_in_newtons.bgl");
    std::fs::write(
        &model,
        "model M
           import Mechanical.*;
           parameter Real weight = 20 \"[N]\";
           Mass cart(m = weight); Force push(F = 1);
           bond push.a -> cart.a;
         end M;",
    )
    .expect("writes");
    let (model, csv) = (model.display().to_string(), dir.join("out.csv"));
    let csv = csv.display().to_string();
    let o = crate::common::bgl(&["--strict-units", "simulate", &model, "-o", &csv]);
    assert_eq!(o.status.code(), Some(1), "{}", crate::common::stderr(&o));
    assert!(
        crate::common::stderr(&o).contains("error[W0218]")
            || crate::common::stderr(&o).contains("[W0218] Error"),
        "{}",
        crate::common::stderr(&o)
    );
    assert!(!std::path::Path::new(&csv).exists());
    let o = crate::common::bgl(&["simulate", &model, "-o", &csv]);
    assert_eq!(o.status.code(), Some(0), "{}", crate::common::stderr(&o));
    assert!(crate::common::stderr(&o).contains("[W0218] Warning"));
    assert!(std::path::Path::new(&csv).exists());
    let _ = std::fs::remove_dir_all(&dir);
}
