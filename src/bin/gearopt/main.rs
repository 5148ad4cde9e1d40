//! The `gearopt` command line: argument parsing, calls into the library, report writing.

/// `print!`/`println!` that do not panic when stdout is closed (`gearopt sweep … | head -1`):
/// the printed summary is a convenience, the written files are the result.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}
macro_rules! sayln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

mod cli;
mod map;
mod optimise;
mod simulate;
mod study;

use clap::Parser;

fn main() {
    let cli = crate::cli::Cli::parse();
    match crate::cli::run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            // The error and its causes, each once (many messages already quote their cause).
            let mut text = e.to_string();
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !text.contains(&c) {
                    text.push_str(": ");
                    text.push_str(&c);
                }
            }
            eprintln!("error: {text}");
            std::process::exit(1);
        }
    }
}
