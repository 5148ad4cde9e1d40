use clap::Parser;

fn main() {
    let cli = gearopt::cli::Cli::parse();
    match gearopt::cli::run(cli) {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}
