//! The `probecut` binary: argument parsing and reporting only; the work is in the library.

#[cfg(feature = "mimalloc")]
mod allocator;
mod cli;

use std::process::ExitCode;

fn main() -> ExitCode {
    probecut::output::note_stdout_state();
    cli::install_panic_hook();
    cli::interrupts::install();
    match cli::run() {
        Ok(()) => ExitCode::SUCCESS,
        // A closed pipe (`probecut ... --json - | head`) ends the command quietly, as
        // it ends other Unix tools: with the status of a process killed by SIGPIPE.
        Err(e) if e.chain().any(is_broken_pipe) => ExitCode::from(141),
        Err(e) if e.is::<cli::interrupts::Stopped>() => {
            eprintln!("probecut: {e}");
            ExitCode::from(e.downcast_ref::<cli::interrupts::Stopped>().map_or(1, |s| s.status()))
        }
        Err(e) => {
            eprintln!("{}", cli::one_line(&e));
            ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(e: &(dyn std::error::Error + 'static)) -> bool {
    e.downcast_ref::<std::io::Error>().is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
}
