//! Writes the N-mass chain of the benchmarks as a .bgl model:
//! `cargo run --release --example chain -- 1000 > chain1000.bgl`.

fn main() {
    let n = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    print!("{}", bgl::generate::chain(n));
}
