use bgl::generate::HandChain;
use bgl::solve::{self, jacobian_pattern, matrix_for, LinearSolver, Method, Settings, Solver};
use std::time::Instant;
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;
fn main() {
    let n = 1000;
    let load = std::env::args().nth(1).is_some();
    let mut keep = None;
    if load {
        let text = bgl::generate::chain(n);
        let mut session = bgl::Session::new();
        assert!(session.load_text("chain.bgl", &text).is_ok());
        assert!(session.compiled().is_ok());
        keep = Some(session);
    }
    let settings = Settings {
        method: Method::Bdf,
        solver: Solver::Cvode,
        linear: LinearSolver::Auto,
        start: 0.0,
        stop: 10.0,
        interval: 0.1,
        rtol: 1e-6,
        atol: 1e-6 * bgl::pipeline::ATOL_FLOOR,
        scaled_atol: true,
        max_steps: 100_000,
        max_step: None,
        stop_on_limit: false,
        times: None,
    };
    let mut times = Vec::new();
    for _ in 0..4 {
        let s = Instant::now();
        let mut chain = HandChain { n };
        let pattern = jacobian_pattern(&mut chain);
        let matrix = matrix_for(2 * n, &pattern, LinearSolver::Auto);
        let r = solve::integrate(&mut chain, &vec![0.0; 2 * n], &settings, &matrix);
        assert!(r.is_ok());
        times.push(format!("{:.1}", s.elapsed().as_secs_f64() * 1e3));
    }
    std::hint::black_box(&keep);
    println!("{}", times.join(" "));
}
