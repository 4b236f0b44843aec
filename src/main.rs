fn main() -> std::process::ExitCode {
    // Rust ignores SIGPIPE, so `println!` panics once a reader such as `head` closes the
    // pipe. Restore the default: the program ends quietly, like other command-line tools.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default at start-up, before any thread.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    tactus::cli::main()
}
