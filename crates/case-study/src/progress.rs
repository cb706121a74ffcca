//! Progress of the long runs (the benchmark, the case study's studies) on stderr: a bar on a
//! terminal, one line per stage otherwise, nothing with `--quiet`. What the runs write (stdout,
//! the files) is the same either way.

use std::io::IsTerminal as _;
use std::time::Instant;

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// A bar per stage (stderr is a terminal).
    Bar,
    /// A line when a stage starts and one when it ends (stderr is a file or a pipe).
    Lines,
    /// Nothing.
    Quiet,
}

/// Where a run reports its stages.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    mode: Mode,
    program: &'static str,
}

impl Progress {
    /// For `program`: a bar on a terminal, lines otherwise, nothing if `quiet`.
    pub fn new(program: &'static str, quiet: bool) -> Self {
        let mode = if quiet {
            Mode::Quiet
        } else if std::io::stderr().is_terminal() {
            Mode::Bar
        } else {
            Mode::Lines
        };
        Self { mode, program }
    }

    /// Shows nothing (the library's default).
    pub fn quiet() -> Self {
        Self {
            mode: Mode::Quiet,
            program: "",
        }
    }

    /// How it shows progress.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// A stage of `len` steps (0: unknown) counted in `unit` (`runs`, `searches`), named `name`.
    pub fn stage(&self, name: &str, len: usize, unit: &str) -> Stage {
        let bar = match self.mode {
            Mode::Bar => {
                let b = indicatif::ProgressBar::new(len as u64);
                let template = if len > 0 {
                    "{prefix} {bar:30} {pos}/{len} {msg}  {elapsed} (ETA {eta})"
                } else {
                    "{prefix} {spinner} {elapsed}"
                };
                if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
                    b.set_style(style);
                }
                b.set_prefix(format!("{}: {name}", self.program));
                b.set_message(unit.to_owned());
                if len == 0 {
                    b.enable_steady_tick(std::time::Duration::from_millis(200));
                }
                Some(b)
            }
            Mode::Lines => {
                eprintln!(
                    "{}: {name}{} …",
                    self.program,
                    if len > 0 {
                        format!(" ({len} {unit})")
                    } else {
                        String::new()
                    }
                );
                None
            }
            Mode::Quiet => None,
        };
        Stage {
            bar,
            lines: self.mode == Mode::Lines,
            program: self.program,
            name: name.to_owned(),
            start: Instant::now(),
        }
    }
}

/// One stage under way (dropping it ends it).
#[derive(Debug)]
pub struct Stage {
    bar: Option<indicatif::ProgressBar>,
    lines: bool,
    program: &'static str,
    name: String,
    start: Instant,
}

impl Stage {
    /// One step done (any thread).
    pub fn inc(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }
}

impl Drop for Stage {
    fn drop(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.lines {
            eprintln!(
                "{}: {} done in {:.1} s",
                self.program,
                self.name,
                self.start.elapsed().as_secs_f64()
            );
        }
    }
}
