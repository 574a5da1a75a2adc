//! The `trainsweep` binary: parse the command line, call the library, report errors.
//!
//! Exit codes (the table is [`trainsweep::error`]'s): 0 success, 1 the job ran but its answer
//! is "no", 2 bad input or an I/O error (the message on stderr says what and how to fix it), 70
//! an internal error (a bug), 128 + N stopped by signal N. A closed stdout ends the program
//! quietly.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = match cli::Cli::try_parse() {
        Ok(args) => args,
        Err(e) if e.use_stderr() => {
            // One `error:` line, as every other bad input: clap's own message, without its
            // closing "For more information, try '--help'." (the message already names the
            // flag and the fix; `--help` lists every flag).
            let text = e.render().to_string();
            let text = text.trim_end();
            let text = text
                .strip_suffix("For more information, try '--help'.")
                .unwrap_or(text)
                .trim_end();
            eprintln!("{text}");
            return ExitCode::from(2);
        }
        Err(e) => e.exit(),
    };
    // A panic is a bug: the default hook prints where it happened; the exit code says so.
    let outcome = std::panic::catch_unwind(|| cli::run(args));
    let Ok(result) = outcome else {
        eprintln!(
            "error: internal error (a bug in trainsweep {}): the program panicked (above); \
             please report it with the command you ran and this message",
            env!("CARGO_PKG_VERSION")
        );
        return ExitCode::from(trainsweep::error::EXIT_INTERNAL);
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            let code = err
                .chain()
                .find_map(|e| e.downcast_ref::<trainsweep::Error>())
                .map_or(2, trainsweep::Error::exit_code);
            eprintln!("error: {err:#}");
            ExitCode::from(code)
        }
    }
}
