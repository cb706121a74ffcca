//! `cargo run --release -p case-study`: not implemented yet.
use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!(
        "case-study: the paper's section-7 run is not implemented yet (it depends on the sg-adaptive \
         controller). Meanwhile try: cargo run --release -p vehicle-dynamics --example free_motion"
    );
    ExitCode::from(2)
}
