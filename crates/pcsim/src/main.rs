fn main() {
    // A reader that closes the pipe early (`pcsim run | head -1`) ends the program quietly, as
    // it does any command-line tool, instead of a panic in the next print. Output files are
    // written under a temporary name and renamed when complete, so none is left half-written.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up, before any thread runs.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    std::process::exit(pcsim::cli::main());
}
