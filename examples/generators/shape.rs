//! Writes one of the generated models (`bgl::generate`) as model text, for timing the
//! `bgl` command on it: `cargo run --release --example shape -- ladder 64 > ladder.bgl`.
//! Shapes: chain, star, ladder, nested, tree, if, parameters.

fn main() {
    let mut args = std::env::args().skip(1);
    let shape = args.next().unwrap_or_else(|| "chain".to_string());
    let n: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(100);
    let text = match shape.as_str() {
        "star" => bgl::generate::star(n),
        "ladder" => bgl::generate::ladder(n),
        "nested" => bgl::generate::nested(n),
        "tree" => bgl::generate::tree(n),
        "if" => bgl::generate::nested_if(n),
        "parameters" => bgl::generate::parameters(n),
        "chain" => bgl::generate::chain(n),
        other => {
            eprintln!("no shape `{other}`: chain, star, ladder, nested, tree, if, parameters");
            std::process::exit(2);
        }
    };
    print!("{text}");
}
