//! The energy audit (`--energy`): models that conserve energy keep their balance to the
//! tolerance, whatever their causality; a law that is not conservative, or of the wrong
//! sign, is caught.

use crate::common::{bgl, stderr, stdout};

fn scratch(name: &str, model: &str) -> (std::path::PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("bgl-energy-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a folder");
    let file = dir.join("model.bgl");
    std::fs::write(&file, model).expect("the model");
    let path = file.display().to_string();
    (dir, path)
}

/// The drift the summary reports, and the run's standard error.
fn audit(path: &str, extra: &[&str]) -> (f64, String) {
    let mut args = vec!["simulate", path, "--energy", "--summary"];
    args.extend_from_slice(extra);
    let o = bgl(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let drift = out
        .lines()
        .find_map(|l| l.strip_prefix("energy balance: drifts by "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no drift in {out}"));
    (drift, stderr(&o))
}

const LC: &str = r#"
model LC "a resistor-inductor-capacitor loop driven for a second"
  Se source(e = if time < 1 then 1 else 0);
  I coil(I = 0.5);
  C cap(C = 0.02);
  R wire(R = 0.3);
  1 loop;
  bond source -> loop; bond loop -> coil; bond loop -> cap; bond loop -> wire;
  experiment(stop = 5);
end LC;
"#;

/// A driven RLC loop, the torque-free rigid body (Euler's equations through a gyrator
/// ring) and two capacitors in parallel (one in derivative causality): the stored energy
/// less the net energy put in stays constant to the solver's accuracy, well within the
/// 1000·rtol the audit allows, and shrinks with the tolerance (the drift is the solver's
/// global error, not the model's).
#[test]
fn conservative_models_keep_their_energy_balance() {
    let (dir, path) = scratch("lc", LC);
    let (loose, warnings) = audit(&path, &["--rtol", "1e-6"]);
    let (tight, _) = audit(&path, &["--rtol", "1e-10"]);
    assert!(
        loose < 1e-3 && !warnings.contains("W0507"),
        "{loose}: {warnings}"
    );
    assert!(tight < loose / 100.0, "{tight} against {loose}");
    let (body, warnings) = audit("examples/torque_free_body.bgl", &[]);
    assert!(
        body < 1e-6 && !warnings.contains("W0507"),
        "{body}: {warnings}"
    );
    let parallel = r#"
model Parallel "two capacitors in parallel: the second in derivative causality"
  Sf pump(f = sin(time));
  C c1(C = 1);
  C c2(C = 3);
  R leak(R = 2);
  0 node;
  bond pump -> node; bond node -> c1; bond node -> c2; bond node -> leak;
  experiment(stop = 10);
end Parallel;
"#;
    std::fs::write(&path, parallel).expect("the model");
    let (drift, warnings) = audit(&path, &[]);
    assert!(
        drift < 1e-3 && !warnings.contains("W0507"),
        "{drift}: {warnings}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A capacitor whose stiffness varies in time is pumped (not conservative: the drift is
/// of the order of the energy itself), and a resistor written with the wrong sign gives
/// power: both are warnings naming what to look at.
#[test]
fn non_conservative_and_wrong_sign_laws_are_caught() {
    let pumped = LC.replace(
        "C cap(C = 0.02);",
        "C cap(e = (1 + 0.5*sin(7*time))*q/0.02);",
    );
    let (dir, path) = scratch("pumped", &pumped);
    let (drift, warnings) = audit(&path, &[]);
    assert!(drift > 1e-2, "{drift}");
    assert!(
        warnings.contains("W0507") && warnings.contains("energy balance drifts"),
        "{warnings}"
    );
    let wrong = LC.replace("R wire(R = 0.3);", "R wire(e = -0.3*f);");
    std::fs::write(&path, wrong).expect("the model");
    let (_, warnings) = audit(&path, &[]);
    assert!(warnings.contains("R `wire` gives power"), "{warnings}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The audit's columns: a stored energy for each storage element that matches its closed
/// form (q²/2C for the capacitor, by the law's quadrature when the law is nonlinear).
#[test]
fn stored_energy_is_the_laws_integral() {
    let model = r#"
model Springs "a linear and a cubic spring on one mass"
  I mass(I = 1, p0 = 1);
  C linear(C = 0.5);
  C cubic(e = q^3);
  1 v;
  bond v -> mass; bond v -> linear; bond v -> cubic;
  experiment(stop = 2, interval = 0.5);
end Springs;
"#;
    let (dir, path) = scratch("springs", model);
    let o = bgl(&["simulate", &path, "--energy"]);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let csv = stdout(&o);
    let header: Vec<&str> = csv.lines().next().expect("a header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("{name}: {header:?}"))
    };
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line
            .split(',')
            .map(|c| c.parse().expect("a number"))
            .collect();
        let (ql, qc) = (v[col("linear.q")], v[col("cubic.q")]);
        assert!(
            (v[col("E(linear)")] - ql * ql / (2.0 * 0.5)).abs() < 1e-12,
            "{line}"
        );
        assert!(
            (v[col("E(cubic)")] - qc.powi(4) / 4.0).abs() < 1e-12,
            "{line}"
        );
        assert!(
            (v[col("E(mass)")] - v[col("mass.p")].powi(2) / 2.0).abs() < 1e-12,
            "{line}"
        );
    }
}
