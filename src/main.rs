// A model is millions of small expression nodes; mimalloc allocates and frees them about
// a third faster than the system allocator (`bgl equations` on a 100,000-bond chain).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    bgl::cli::main()
}
