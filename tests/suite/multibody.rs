//! Rigid bodies in three dimensions (Multibody): Euler's equations from the Euler
//! junction structure against an independent integration, conservation laws, the
//! intermediate-axis theorem, and the two-body space station.

use crate::common;

use bgl::pipeline::{SimulationOptions, Trajectory};
use common::{analyse, simulate};

fn column(t: &Trajectory, name: &str) -> Vec<f64> {
    t.column(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// The largest departure from the first value, relative to `scale`.
fn drift(values: &[f64], scale: f64) -> f64 {
    values
        .iter()
        .map(|v| (v - values[0]).abs() / scale)
        .fold(0.0, f64::max)
}

/// Euler's equations for a free body, hand-written, by classical Runge–Kutta.
fn euler_rk4(j: [f64; 3], w0: [f64; 3], times: &[f64]) -> Vec<[f64; 3]> {
    let f = |w: [f64; 3]| {
        [
            (j[1] - j[2]) / j[0] * w[1] * w[2],
            (j[2] - j[0]) / j[1] * w[2] * w[0],
            (j[0] - j[1]) / j[2] * w[0] * w[1],
        ]
    };
    let add =
        |a: [f64; 3], b: [f64; 3], h: f64| [a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2]];
    let h: f64 = 1e-4;
    let (mut t, mut w) = (0.0, w0);
    let mut out = Vec::new();
    for &target in times {
        while t < target - 1e-12 {
            let dt = h.min(target - t);
            let k1 = f(w);
            let k2 = f(add(w, k1, dt / 2.0));
            let k3 = f(add(w, k2, dt / 2.0));
            let k4 = f(add(w, k3, dt));
            for i in 0..3 {
                w[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            t += dt;
        }
        out.push(w);
    }
    out
}

fn free_body(axis: f64) -> Trajectory {
    let a = analyse("examples/torque_free_body.bgl");
    let index = a.model.parameter("axis").expect("axis");
    simulate(
        &a,
        &SimulationOptions {
            overrides: vec![(index, axis)],
            ..SimulationOptions::default()
        },
    )
}

#[test]
fn torque_free_body_follows_eulers_equations_and_conserves_energy_and_momentum() {
    // The example: J = (1, 2, 3), spin 2 rad/s about the chosen axis, 0.01 about the others,
    // rtol = atol = 1e-10.
    let j = [1.0, 2.0, 3.0];
    for axis in [1, 2, 3] {
        let t = free_body(axis as f64);
        let w0: [f64; 3] = std::array::from_fn(|i| if i + 1 == axis { 2.0 } else { 0.01 });
        let reference = euler_rk4(j, w0, &t.times);
        let names = ["body.Jp.p", "body.Jq.p", "body.Jr.p"];
        // RK4 at h = 1e-4 errs by ~1e-13 per unit time; CVODE's global error at rtol
        // 1e-10 grows through the unstable flips of axis 2 to ~1e-7 of the spin.
        for (i, name) in names.iter().enumerate() {
            let got = column(&t, name);
            let worst = got
                .iter()
                .zip(&reference)
                .map(|(g, r)| (g / j[i] - r[i]).abs() / 2.0)
                .fold(0.0, f64::max);
            assert!(worst < 1e-6, "axis {axis}, {name}: {worst:e}");
        }
        // Energy and each inertial component of the angular momentum stay constant; the
        // quaternion keeps its unit norm: it is integrated, not renormalised, so its norm
        // drifts like any neutral quantity (3e-7 over the run; the rotation matrix divides
        // by it and stays orthogonal).
        let energy = column(&t, "body.energy");
        assert!(drift(&energy, energy[0]) < 1e-7, "axis {axis} energy");
        let h = column(&t, "H");
        for c in ["body.Hx", "body.Hy", "body.Hz"] {
            assert!(drift(&column(&t, c), h[0]) < 1e-7, "axis {axis} {c}");
        }
        let q: Vec<f64> = ["body.qw", "body.qx", "body.qy", "body.qz"]
            .iter()
            .map(|n| column(&t, n))
            .fold(vec![0.0; t.times.len()], |acc, c| {
                acc.iter().zip(&c).map(|(a, c)| a + c * c).collect()
            });
        assert!(q.iter().all(|n| (n - 1.0).abs() < 1e-6), "axis {axis} |q|");
    }
}

#[test]
fn spin_about_the_intermediate_axis_is_unstable_about_the_others_stable() {
    let largest_other = |t: &Trajectory, axis: usize| {
        ["body.Jp.p", "body.Jq.p", "body.Jr.p"]
            .iter()
            .enumerate()
            .filter(|(i, _)| i + 1 != axis)
            .map(|(_, n)| column(t, n).iter().fold(0.0f64, |m, v| m.max(v.abs())))
            .fold(0.0, f64::max)
    };
    // The perturbation starts at 0.01 rad/s: at most 0.03 N m s of momentum about another
    // axis. Stable spins keep it within a small multiple; the intermediate one tumbles,
    // and its own spin reverses.
    assert!(largest_other(&free_body(1.0), 1) < 0.1);
    assert!(largest_other(&free_body(3.0), 3) < 0.1);
    let tumbling = free_body(2.0);
    assert!(largest_other(&tumbling, 2) > 1.0);
    let spin = column(&tumbling, "body.Jq.p");
    assert!(spin.iter().cloned().fold(f64::INFINITY, f64::min) < -3.9);
}

#[test]
fn space_station_conserves_angular_momentum_while_the_motor_turns_the_array() {
    let a = analyse("examples/space_station.bgl");
    let t = simulate(&a, &SimulationOptions::default());
    // The motor torque is internal: the total angular momentum about the origin (and so
    // about the centre of mass, which moves uniformly) stays what it was. The example runs
    // at rtol 1e-8; the bearing dampers' forces act at points a gap apart, a torque of
    // order c * gap * d(gap)/dt, some 1e-13 N m here.
    let h: Vec<Vec<f64>> = ["Hx", "Hy", "Hz"].iter().map(|n| column(&t, n)).collect();
    let norm = h.iter().map(|c| c[0] * c[0]).sum::<f64>().sqrt();
    for (c, name) in h.iter().zip(["Hx", "Hy", "Hz"]) {
        let d = drift(c, norm);
        assert!(d < 1e-6, "{name} drifts by {d:e} of |H|");
    }
    // The bearings hold: the points stay within a micrometre or so (force / stiffness).
    let gap = column(&t, "gap");
    assert!(
        gap.iter().all(|g| *g < 1e-5),
        "gap {:e}",
        gap.iter().cloned().fold(0.0, f64::max)
    );
    // The array turns relative to the core, with the motor: rate amplitude about
    // torque / (0.3 rad/s * J) for J between the array's own Jz and the pair's.
    let rate = column(&t, "joint.angle_rate");
    let peak = rate.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        peak > 1e-3 && peak < 50.0 / (0.3 * 1e4) * 1.5,
        "peak rate {peak}"
    );
    // It is stiff: Adams (non-stiff) needs far more steps than BDF for the same run.
    let adams = simulate(
        &a,
        &SimulationOptions {
            method: bgl::solve::Method::Adams,
            ..SimulationOptions::default()
        },
    );
    assert!(
        adams.stats.steps > 5 * t.stats.steps,
        "BDF {} steps, Adams {}",
        t.stats.steps,
        adams.stats.steps
    );
}
