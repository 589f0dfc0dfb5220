//! Linear analysis: the seed's matrix (17), transfer functions against hand-derived ones,
//! poles against eigenvalues, Bode data against the analytic response, linearised
//! pendulums.

use crate::common;

use bgl::analysis::{bode, linearize, modes, operating_point, transfer_function, OperatingPoint};
use bgl::equations::Style;
use bgl::symbolic::{Printer, Sym};
use common::{analyse, assert_identical, assert_same_function};
use nalgebra::Complex;

/// The seed's matrix (17), rows and columns q2, q9, p12, p5.
const SEED_17: [[&str; 4]; 4] = [
    ["0", "0", "0", "-1/I5"],
    ["0", "0", "-1/I12", "1/I5"],
    ["0", "1/C9", "-R8/I12", "R8/I5"],
    ["1/C2", "-1/C9", "R8/I12", "-R8/I5"],
];
const SEED_ORDER: [&str; 4] = ["Q2", "Q9", "P12", "P5"];

#[test]
fn landing_gear_a_is_the_seeds_matrix_17() {
    let a = analyse("examples/landing_gear.bgl");
    let lin = linearize(&a, Style::Campg).expect("linear");
    let name = |s: Sym| bgl::equations::naming_of(&a.model, &a.equations.symbols, Style::Campg, s);
    let printer = Printer::new(&name);
    for (i, row) in SEED_ORDER.iter().enumerate() {
        for (j, col) in SEED_ORDER.iter().enumerate() {
            let r = lin.states.iter().position(|s| s == row).expect("row");
            let c = lin.states.iter().position(|s| s == col).expect("column");
            assert_identical(&printer.print(&lin.a[r][c]), SEED_17[i][j]);
        }
    }
    assert!(!lin.nonlinear);
}

#[test]
fn mass_spring_damper_transfer_function_is_hand_derived() {
    // m x'' + b x' + k x = F  =>  X/F = 1/(m s² + b s + k) = (1/m)/(s² + (b/m) s + k/m)
    let a = analyse("examples/mass_spring_damper.bgl");
    let lin = linearize(&a, Style::Element).expect("linear");
    let values = operating_point(&a, &[], &OperatingPoint::Start).expect("point");
    let num = lin.numeric(&values);
    let (u, y) = (
        lin.input("force.e").expect("input"),
        lin.output("spring.q").expect("output"),
    );
    let tf = transfer_function(&lin, &num, u, y, true).expect("converges");
    let (m, b, k) = (2.0, 4.0, 200.0);
    let close = |x: &[f64], e: &[f64]| {
        x.len() >= e.len()
            && x.iter()
                .zip(e)
                .all(|(a, b)| (a - b).abs() < 1e-12 * b.abs().max(1.0))
    };
    assert!(
        close(&tf.denominator, &[k / m, b / m, 1.0]),
        "{:?}",
        tf.denominator
    );
    assert!(
        close(&tf.numerator, &[1.0 / m, 0.0, 0.0]),
        "{:?}",
        tf.numerator
    );
    assert!((tf.gain - 1.0 / k).abs() < 1e-15);
    let name =
        |s: Sym| bgl::equations::naming_of(&a.model, &a.equations.symbols, Style::Element, s);
    let printer = Printer::new(&name);
    let (sn, sd) = tf.symbolic.expect("symbolic");
    assert_same_function(&printer.print(&sd[0]), "k/m");
    assert_same_function(&printer.print(&sd[1]), "b/m");
    assert_same_function(&printer.print(&sn[0]), "1/m");
}

#[test]
fn parallel_rlc_transfer_function_is_hand_derived() {
    // q/I = C v/I = s / (s² + s/(R C) + 1/(L C))
    let a = analyse("examples/parallel_rlc.bgl");
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let tf = transfer_function(
        &lin,
        &num,
        lin.input("source.f").expect("u"),
        lin.output("capacitor.q").expect("y"),
        true,
    )
    .expect("converges");
    let name =
        |s: Sym| bgl::equations::naming_of(&a.model, &a.equations.symbols, Style::Element, s);
    let printer = Printer::new(&name);
    let (sn, sd) = tf.symbolic.clone().expect("symbolic");
    assert_same_function(&printer.print(&sd[0]), "1/(L*C)");
    assert_same_function(&printer.print(&sd[1]), "1/(R*C)");
    assert_same_function(&printer.print(&sn[1]), "1");
    let (r, l, c) = (500.0, 0.1, 1e-6);
    let expected_den = [1.0 / (l * c), 1.0 / (r * c), 1.0];
    for (got, want) in tf.denominator.iter().zip(expected_den) {
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
    }
    assert!(
        tf.numerator[0].abs() < 1e-12 && (tf.numerator[1] - 1.0).abs() < 1e-12,
        "{:?}",
        tf.numerator
    );
}

#[test]
fn landing_gear_transfer_function_has_the_poles_of_a() {
    let a = analyse("examples/landing_gear.bgl");
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let tf = transfer_function(
        &lin,
        &num,
        lin.input("SF1.f").expect("road velocity"),
        lin.output("I12.p").expect("body"),
        false,
    )
    .expect("converges");
    let mut eig: Vec<Complex<f64>> = num.a.complex_eigenvalues().iter().copied().collect();
    let mut poles = tf.poles.clone();
    let key = |z: &Complex<f64>| (z.re, z.im);
    eig.sort_by(|x, y| key(x).partial_cmp(&key(y)).expect("finite"));
    poles.sort_by(|x, y| key(x).partial_cmp(&key(y)).expect("finite"));
    assert_eq!(eig.len(), poles.len());
    for (p, e) in poles.iter().zip(&eig) {
        assert!(
            (p - e).norm() < 1e-8 * e.norm().max(1.0),
            "pole {p} vs eigenvalue {e}"
        );
    }
}

#[test]
fn bode_of_a_second_order_system_is_analytic() {
    let a = analyse("examples/mass_spring_damper.bgl");
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let points =
        bode(&num, 0, lin.output("spring.q").expect("y"), 0.1, 1000.0, 81).expect("bounded");
    let (m, b, k) = (2.0_f64, 4.0_f64, 200.0_f64);
    for p in points {
        // H(jω) = 1/(k − m ω² + j b ω)
        let h = Complex::new(1.0, 0.0) / Complex::new(k - m * p.omega * p.omega, b * p.omega);
        assert!(
            (p.magnitude_db - 20.0 * h.norm().log10()).abs() < 1e-9,
            "{p:?}"
        );
        // Unwrapped: the phase falls from 0 towards −180°.
        let phase = h.arg().to_degrees();
        let phase = if phase > 0.0 { phase - 360.0 } else { phase };
        assert!((p.phase_deg - phase).abs() < 1e-9, "{p:?} vs {phase}");
    }
}

#[test]
fn pendulum_linearises_to_g_over_l_at_the_bottom_and_is_unstable_at_the_top() {
    let a = analyse("examples/pendulum.bgl");
    let theta0 = a.model.parameter("theta0").expect("theta0");
    let lin = linearize(&a, Style::Element).expect("linear");
    assert!(lin.nonlinear, "the Jacobian depends on the angle");
    let at = |angle: f64| {
        lin.numeric(
            &operating_point(&a, &[(theta0, angle)], &OperatingPoint::Start).expect("point"),
        )
    };
    let bottom = modes(&at(0.0).a).expect("converges");
    let g_over_l = 9.81;
    for m in &bottom {
        assert!(
            m.eigenvalue.re.abs() < 1e-9 && (m.eigenvalue.im.powi(2) - g_over_l).abs() < 1e-9,
            "{:?}",
            m.eigenvalue
        );
    }
    let top = modes(&at(std::f64::consts::PI).a).expect("converges");
    let unstable: Vec<_> = top.iter().filter(|m| m.eigenvalue.re > 1e-6).collect();
    assert_eq!(
        unstable.len(),
        1,
        "{:?}",
        top.iter().map(|m| m.eigenvalue).collect::<Vec<_>>()
    );
    assert!((unstable[0].eigenvalue.re.powi(2) - g_over_l).abs() < 1e-9);
}

#[test]
fn steady_state_and_its_absence() {
    // The mass-spring-damper settles where the spring carries the force: q = F/k.
    let a = analyse("examples/mass_spring_damper.bgl");
    let values = operating_point(&a, &[], &OperatingPoint::Steady).expect("a steady state");
    let q = a
        .equations
        .states
        .iter()
        .find(|s| a.equations.symbols.name(s.sym) == "spring.q")
        .expect("q")
        .sym;
    assert!((values[q.0 as usize] - 10.0 / 200.0).abs() < 1e-12);
    // A constant force on a free mass has no equilibrium.
    let free = common::analyse_text(
        "free.bgl",
        "model Free Se f(e = 1); I m(I = 1); bond f -> m; end Free;",
    );
    let err = operating_point(&free, &[], &OperatingPoint::Steady).expect_err("no steady state");
    assert_eq!(err[0].code, "E0701");
}

/// `common::DRAIN` fed at 0.01 m³/s: its orifice and pipe in series make a nonlinear
/// loop, so the model is a DAE, whose unknown (the orifice's pressure drop) is eliminated
/// at the point. With Q the flow out, K·Q² + R·Q = ρ·g·q/A, so dQ/dq = (ρg/A)/(2K·Q + R)
/// and A = −dQ/dq; the pipe's far end (the reference pressure, an input) enters as
/// +1/(2K·Q + R). At the steady state Q = 0.01, and q follows from K·Q² + R·Q. The
/// derivatives are exact at the point; Newton's method leaves the unknowns to 1e-12, so
/// 1e-9 relative is rounding.
#[test]
fn a_dae_is_linearised_with_its_loop_eliminated_at_the_point() {
    let a = common::analyse_text("drain.bgl", common::DRAIN);
    assert!(!a.equations.algebraic.is_empty(), "a DAE");
    let lin = linearize(&a, Style::Element).expect("linear");
    assert!(lin.nonlinear && lin.algebraic.is_some());
    let (k, r, gain) = (common::DRAIN_K, common::DRAIN_R, common::DRAIN_STIFFNESS);
    let close = |got: f64, expected: f64, what: &str| {
        assert!(
            (got - expected).abs() <= 1e-9 * expected.abs(),
            "{what}: {got} against {expected}"
        )
    };
    let (feed, reference) = (
        lin.input("feed.f").expect("feed"),
        lin.input("out.ambient.e").expect("the reference pressure"),
    );
    let out = lin.output("Q").expect("Q");
    // The feed, parameter 0, at 0.01.
    let fed = [(0, 0.01)];
    // At the start, q = A·level0 = 1.
    let q_flow = common::drain_outflow(1.0);
    let values = operating_point(&a, &fed, &OperatingPoint::Start).expect("start");
    let num = lin.numeric(&values);
    close(
        num.a[(0, 0)],
        -gain / (2.0 * k * q_flow + r),
        "A at the start",
    );
    close(
        num.b[(0, reference)],
        1.0 / (2.0 * k * q_flow + r),
        "B of the reference",
    );
    assert_eq!(num.b[(0, feed)], 1.0);
    close(
        num.c[(out, 0)],
        gain / (2.0 * k * q_flow + r),
        "C of the flow out",
    );
    // At the steady state the outflow is the feed.
    let values = operating_point(&a, &fed, &OperatingPoint::Steady).expect("steady");
    let q = (k * 0.01 * 0.01 + r * 0.01) / gain;
    close(
        values[a.equations.states[0].sym.0 as usize],
        q,
        "the steady volume",
    );
    let num = lin.numeric(&values);
    let pole = -gain / (2.0 * k * 0.01 + r);
    close(num.a[(0, 0)], pole, "A at the steady state");
    // The flow out follows the feed at steady state: a gain of 1.
    let tf = transfer_function(&lin, &num, feed, out, false).expect("converges");
    close(tf.gain, 1.0, "the static gain from feed to flow out");
    close(
        modes(&num.a).expect("converges")[0].eigenvalue.re,
        pole,
        "the mode",
    );
}

/// A declared input read by a source (`input Real F = 0; Se push(e = 3*F);`) is the
/// input of the linear model, not the source it drives: the source's value is a function
/// of it. F's value (0) was folded into the source, so B had a column of zeros for F and
/// H(s) was 0 without a word. Now F is the only input, B is 3 for the momentum and
/// X/F = 3/(m s² + b s + k), by hand. Exact to round-off (1e-12).
#[test]
fn an_input_read_by_a_source_drives_the_model_through_it() {
    let a = common::analyse_text(
        "pushed.bgl",
        "model Pushed
  parameter Real m = 2, k = 300, b = 4;
  input Real F = 0 \"the force [N]\";
  input Real G = 5 \"another signal, of F\";
  Se push(e = 3*F);  I mass(I = m);  C spring(C = 1/k);  R damper(R = b);  1 v;
  bond push -> v;  bond v -> mass;  bond v -> spring;  bond v -> damper;
  Se probe(e = G*F);  R leak(R = 1);  bond probe -> leak;
  output Real x = spring.q;
end Pushed;",
    );
    let lin = linearize(&a, Style::Element).expect("linear");
    // G has a value of its own; probe's effort is a function of both, so neither it nor
    // push is an input.
    assert_eq!(lin.inputs, ["F", "G"]);
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let (u, y) = (lin.input("F").expect("F"), lin.output("x").expect("x"));
    let p = lin
        .states
        .iter()
        .position(|s| s == "mass.p")
        .expect("mass.p");
    assert_eq!(num.b[(p, u)], 3.0);
    let tf = transfer_function(&lin, &num, u, y, true).expect("converges");
    let (m, b, k) = (2.0, 4.0, 300.0);
    for (got, want) in tf.denominator.iter().zip([k / m, b / m, 1.0]) {
        assert!((got - want).abs() < 1e-12 * want, "{:?}", tf.denominator);
    }
    assert!(
        (tf.numerator[0] - 3.0 / m).abs() < 1e-12,
        "{:?}",
        tf.numerator
    );
    assert!((tf.gain - 3.0 / k).abs() < 1e-15, "{}", tf.gain);
}

/// An output that no input reaches has the transfer function 0: Bode says so (its
/// magnitude would be −∞ dB at every frequency) rather than that the response is not
/// finite. `responds` finds it from the Markov parameters C Aᵏ B: zero for a second
/// mass that the first one's force never reaches, not for a position that a force
/// reaches only through its integral (C B = 0, C A B ≠ 0).
#[test]
fn an_output_no_input_reaches_is_said_to_have_no_response() {
    let text = "model Apart
  Se a(e = 1); I m1(I = 1); C s1(C = 1); 1 j1;
  bond a -> j1; bond j1 -> m1; bond j1 -> s1;
  Se b(e = 1); I m2(I = 1); R r2(R = 1); 1 j2;
  bond b -> j2; bond j2 -> m2; bond j2 -> r2;
end Apart;";
    let a = common::analyse_text("apart.bgl", text);
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let u = lin.input("a.e").expect("a.e");
    let out = |name: &str| lin.output(name).expect(name);
    assert!(!bgl::analysis::responds(&num, u, out("m2.p")));
    assert!(bgl::analysis::responds(&num, u, out("m1.p")));
    assert!(bgl::analysis::responds(&num, u, out("s1.q")));
    let dir = std::env::temp_dir().join(format!("bgl-apart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("apart.bgl");
    std::fs::write(&file, text).expect("model");
    let path = file.to_str().expect("path");
    let o = common::bgl(&["bode", path, "--input", "a.e", "--output", "m2.p"]);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("`m2.p` does not respond to `a.e`"),
        "{}",
        common::stderr(&o)
    );
    let o = common::bgl(&["bode", path, "--input", "a.e", "--output", "s1.q"]);
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
}

/// A chain of 20 masses driven at its first (order 40): the polynomials of Faddeev–
/// LeVerrier lose digits there (their ratio is far more than a millionth off the
/// response, and W0705 says so), but the poles are A's eigenvalues and the zeros those of
/// the zero dynamics, computed apart. A driving point of springs, dampers and masses is
/// passive, so no zero lies right of the imaginary axis (they were at +15 ± 27i from the
/// polynomial's roots); the zeros are those of H itself: |H| at each is far below its
/// size elsewhere. The mass-spring-damper's polynomials are exact to the check.
#[test]
fn a_high_order_transfer_function_keeps_its_poles_and_zeros_and_says_its_polynomials_are_off() {
    let a = common::analyse_text("chain20.bgl", &bgl::generate::chain(20));
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let (u, y) = (
        lin.input("drive.e").expect("u"),
        lin.output("m1.p").expect("y"),
    );
    let tf = transfer_function(&lin, &num, u, y, false).expect("converges");
    assert!(tf.coefficient_error > 1e-6, "{}", tf.coefficient_error);
    assert!(bgl::analysis::inaccurate(&tf).is_some());
    let mut poles = tf.poles.clone();
    let mut eigen = bgl::analysis::eigenvalues(&num.a).expect("converges");
    for v in [&mut poles, &mut eigen] {
        v.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
    }
    assert_eq!(poles, eigen);
    // One zero fewer than poles (relative degree 1), none in the right half-plane.
    assert_eq!(tf.zeros.len(), 39);
    assert!(tf.zeros.iter().all(|z| z.re < 1e-6), "{:?}", tf.zeros);
    let response = |s: Complex<f64>| {
        let n = num.a.nrows();
        let a: nalgebra::DMatrix<Complex<f64>> = num.a.map(|v| Complex::new(v, 0.0));
        let b = num.b.column(u).map(|v| Complex::new(v, 0.0));
        let c = num.c.row(y).map(|v| Complex::new(v, 0.0));
        let m = nalgebra::DMatrix::<Complex<f64>>::identity(n, n) * s - a;
        (c * m.lu().solve(&b).expect("not a pole"))[(0, 0)]
    };
    let size = response(Complex::new(0.0, 1.0)).norm();
    for z in tf.zeros.iter().filter(|z| z.norm() > 1e-3) {
        assert!(
            response(*z).norm() < 1e-6 * size,
            "{z}: {}",
            response(*z).norm()
        );
    }
    let msd = analyse("examples/mass_spring_damper.bgl");
    let lin = linearize(&msd, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&msd, &[], &OperatingPoint::Start).expect("point"));
    let tf = transfer_function(&lin, &num, 0, 0, false).expect("converges");
    assert!(tf.coefficient_error < 1e-12, "{}", tf.coefficient_error);
}

/// Linear analysis refuses models it cannot hold: above 2000 states (A alone is n²
/// numbers: the 10,000-mass chain took all 24 GB and was killed), and above 400 for the
/// modes and transfer functions (n⁴: `bgl tf` on 100 masses ran for minutes).
#[test]
fn linear_analysis_refuses_what_it_cannot_hold() {
    let a = common::analyse_text("chain1001.bgl", &bgl::generate::chain(1001));
    let d = linearize(&a, Style::Element).expect_err("too large");
    assert!(
        d[0].message.contains("2002 states, more than the 2000"),
        "{}",
        d[0].message
    );
    let d = bgl::analysis::modal_limit(401, "modes").expect_err("too many");
    assert!(
        d.message.contains("401 states, more than the 400"),
        "{}",
        d.message
    );
    assert!(bgl::analysis::modal_limit(400, "modes").is_ok());
    // The symbolic recursion's expressions grow with each of its n⁴ steps.
    let d = bgl::analysis::symbolic_limit(25).expect_err("too many");
    assert!(
        d.message.contains("25 states, more than the 24"),
        "{}",
        d.message
    );
    assert!(bgl::analysis::symbolic_limit(24).is_ok());
    // Bode's default range needs the modes; a range given needs none, and the points
    // are bounded by their work: n·kl·(kl + ku) each, 402 · 3 · 5 here.
    let dir = std::env::temp_dir().join(format!("bgl-bode-bound-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let file = dir.join("chain201.bgl");
    std::fs::write(&file, bgl::generate::chain(201)).expect("model");
    let path = file.to_str().expect("path");
    let channel = ["bode", path, "--input", "drive.e", "--output", "m201.p"];
    let o = common::bgl(&channel);
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("--from and --to"),
        "{}",
        common::stderr(&o)
    );
    let ranged = [&channel[..], &["--from", "1", "--to", "10", "--points"]].concat();
    let o = common::bgl(&[&ranged[..], &["1000000"]].concat());
    assert_eq!(o.status.code(), Some(2), "{}", common::stderr(&o));
    let most: f64 = 1e9 / (402.0 * 3.0 * 5.0);
    assert!(
        common::stderr(&o).contains(&format!("at most {} frequencies", most.floor())),
        "{}",
        common::stderr(&o)
    );
    let o = common::bgl(&[&ranged[..], &["5"]].concat());
    assert_eq!(o.status.code(), Some(0), "{}", common::stderr(&o));
    assert_eq!(common::stdout(&o).lines().count(), 6);
}

/// The far end of a chain of 300 masses (600 states: more than the modes are worked out
/// for, so whether it responds is read off A's pattern), against the chain's tridiagonal
/// equations in the velocities solved by hand (Thomas's algorithm):
/// (m s + c₍ᵢ₋₁₎ + cᵢ) Vᵢ − c₍ᵢ₋₁₎ V₍ᵢ₋₁₎ − cᵢ V₍ᵢ₊₁₎ = F δᵢ₁, with cᵢ = k/s + b between
/// masses, k/s for the last spring to ground, and p₃₀₀ = m V₃₀₀. From the pass band to
/// 170 dB below it: agreement to 1e-6 dB and 1e-6° is round-off over 600 eliminations.
#[test]
fn bode_of_a_long_chains_far_end_is_its_hand_solved_response() {
    let n = 300;
    let a = common::analyse_text("chain300.bgl", &bgl::generate::chain(n));
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let input = lin.inputs.iter().position(|i| i == "drive.e").expect("u");
    let output = lin.output("m300.p").expect("y");
    assert!(bgl::analysis::responds(&num, input, output));
    let points = bode(&num, input, output, 1.0, 260.0, 40).expect("bounded");
    let (m, k, b) = (1.0, 1e4, 1.0);
    let mut lowest = f64::INFINITY;
    for p in &points {
        let s = Complex::new(0.0, p.omega);
        let c = |i: usize| {
            if i == 0 {
                Complex::new(0.0, 0.0)
            } else if i < n {
                k / s + b
            } else {
                k / s
            }
        };
        // Forward elimination of the tridiagonal system, then back substitution.
        let (mut upper, mut rhs) = (
            vec![Complex::new(0.0, 0.0); n],
            vec![Complex::new(0.0, 0.0); n],
        );
        for i in 0..n {
            let diagonal = m * s + c(i) + c(i + 1);
            let below = -c(i);
            let (u_prev, r_prev) = if i == 0 {
                (Complex::new(0.0, 0.0), Complex::new(0.0, 0.0))
            } else {
                (upper[i - 1], rhs[i - 1])
            };
            let pivot = diagonal - below * u_prev;
            upper[i] = -c(i + 1) / pivot;
            let f = if i == 0 { 1.0 } else { 0.0 };
            rhs[i] = (f - below * r_prev) / pivot;
        }
        // The last velocity is the last unknown: forward elimination alone gives it.
        let h = m * rhs[n - 1];
        let db = 20.0 * h.norm().log10();
        lowest = lowest.min(db);
        assert!((p.magnitude_db - db).abs() < 1e-6, "{p:?} against {db} dB");
        // The phase is unwrapped along the grid: compare modulo a turn.
        let turn = (p.phase_deg - h.arg().to_degrees()).rem_euclid(360.0);
        assert!(
            turn.min(360.0 - turn) < 1e-6,
            "{p:?} against {}°",
            h.arg().to_degrees()
        );
    }
    assert!(lowest < -170.0, "down to {lowest} dB");
}

/// A chain of five masses whose last spring is grounded: the far end's momentum is
/// p₅/F = m s (b s + k)⁴ / det, from the tridiagonal equations in the velocities (each
/// coupling (b s + k)/s, the grounded end's static momentum zero), so its zeros are the
/// origin and −k/b four times. The origin was lost among the r eigenvalues the zero
/// dynamics' feedback puts there (it came out at −0.506); a fourfold zero is spread by
/// round-off as ε^¼ of its size, 1e-4 · 1e4 here, so within 20 of −1e4.
#[test]
fn a_zero_at_the_origin_is_kept_apart_from_the_zero_dynamics_own() {
    let a = common::analyse_text("chain5.bgl", &bgl::generate::chain(5));
    let lin = linearize(&a, Style::Element).expect("linear");
    let num = lin.numeric(&operating_point(&a, &[], &OperatingPoint::Start).expect("point"));
    let u = lin.input("drive.e").expect("u");
    let tf =
        transfer_function(&lin, &num, u, lin.output("m5.p").expect("y"), false).expect("converges");
    assert_eq!(tf.zeros.len(), 5, "{:?}", tf.zeros);
    let at_origin = tf.zeros.iter().filter(|z| z.norm() == 0.0).count();
    assert_eq!(at_origin, 1, "{:?}", tf.zeros);
    let near = tf.zeros.iter().filter(|z| (*z + 1e4).norm() < 20.0).count();
    assert_eq!(near, 4, "{:?}", tf.zeros);
    // The driving point: its momentum is zero at rest too, and its other zeros are the
    // modes of the chain with its first mass held, none near the origin.
    let tf =
        transfer_function(&lin, &num, u, lin.output("m1.p").expect("y"), false).expect("converges");
    assert_eq!(
        tf.zeros.iter().filter(|z| z.norm() == 0.0).count(),
        1,
        "{:?}",
        tf.zeros
    );
    assert!(
        tf.zeros
            .iter()
            .filter(|z| z.norm() > 0.0)
            .all(|z| z.norm() > 50.0),
        "{:?}",
        tf.zeros
    );
}
