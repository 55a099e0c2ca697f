fn main() -> std::process::ExitCode {
    ridgesim::cli::main()
}
