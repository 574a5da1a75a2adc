//! The `trainsweep` binary: parse the command line, call the library, report errors.
//!
//! Exit codes: 0 success (a feasible design), 1 the job ran but its answer is "infeasible",
//! 2 bad input or any other error (the message on stderr says what and how to fix it).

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
    match cli::run(args) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(2)
        }
    }
}
