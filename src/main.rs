fn main() -> std::process::ExitCode {
    tactus::cli::main()
}
