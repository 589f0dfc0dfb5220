fn main() -> std::process::ExitCode {
    bgl::cli::main()
}
