//! `cargo xtask <command>`: project automation in plain Rust (see `cargo xtask --help`).
use std::process::ExitCode;

const HELP: &str = "\
cargo xtask <command>

Commands:
  help             this text

Planned (not implemented yet; each has an open issue):
  montecarlo       parallel Monte Carlo parameter-uncertainty sweeps
  regen-snapshots  regenerate the snapshot-tested trajectories
  bench            run the benchmarks and print a table
";

fn main() -> ExitCode {
    match std::env::args().nth(1).as_deref() {
        None | Some("help" | "--help" | "-h") => {
            print!("{HELP}");
            ExitCode::SUCCESS
        }
        Some(cmd @ ("montecarlo" | "regen-snapshots" | "bench")) => {
            eprintln!("xtask: `{cmd}` is not implemented yet");
            ExitCode::from(2)
        }
        Some(other) => {
            eprintln!("xtask: unknown command `{other}`\n\n{HELP}");
            ExitCode::from(2)
        }
    }
}
