//! The `cmps` command: run, check (and, with its issue, render) MPS/CMPS case files.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use cmps_core::case::Case;
use cmps_core::run::Run;
use cmps_core::Error;
use indicatif::{ProgressBar, ProgressStyle};

/// Incompressible free-surface flow by MPS and CMPS (Khayyer & Gotoh 2008).
#[derive(Parser)]
#[command(name = "cmps", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case: writes DIR/particles.vtkhdf, DIR/diagnostics.csv and DIR/case.toml.
    Run {
        /// The case file (TOML).
        case: PathBuf,
        /// Output directory [default: out/<meta.name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override time.end [s].
        #[arg(long)]
        end: Option<f64>,
        /// Override any key: --set particles.spacing=0.002 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// No progress bar or log lines.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Validate a case without running it; lists every problem found.
    Check {
        case: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run { case, out, end, overrides, quiet } => run(&case, out, end, &overrides, quiet),
        Command::Check { case, overrides } => check(&case, &overrides),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_input_error() { 2 } else { 1 })
        }
    }
}

fn parse_overrides(overrides: &[String]) -> Result<Vec<(String, String)>, Error> {
    overrides
        .iter()
        .map(|o| {
            o.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| Error::Parse { message: format!("--set {o}: expected KEY=VALUE") })
        })
        .collect()
}

fn read(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.display().to_string(), source })
}

/// Names the file in parse errors.
fn in_file(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Parse { message } => Error::Parse { message: format!("{}: {message}", path.display()) },
        other => other,
    }
}

fn load(path: &Path, overrides: &[(String, String)]) -> Result<Case, Error> {
    Case::from_toml_str_with_overrides(&read(path)?, overrides).map_err(in_file(path))
}

fn check(path: &Path, overrides: &[String]) -> Result<(), Error> {
    let overrides = parse_overrides(overrides)?;
    let case = Case::parse_unchecked(&read(path)?, &overrides).map_err(in_file(path))?;
    let problems = case.problems();
    for p in &problems {
        eprintln!("{}: {p}", path.display());
    }
    if let Some(p) = problems.into_iter().next() {
        return Err(Error::Case { key: p.key, message: p.message });
    }
    let particles = cmps_core::run::AnySimulation::new(&case)?.particle_count();
    println!(
        "{}: ok ({}D, {particles} particles, l0 = {} m, end = {} s)",
        path.display(),
        case.domain.dimension,
        case.particles.spacing,
        case.time.end
    );
    Ok(())
}

fn run(path: &Path, out: Option<PathBuf>, end: Option<f64>, overrides: &[String], quiet: bool) -> Result<(), Error> {
    let mut overrides = parse_overrides(overrides)?;
    if let Some(end) = end {
        overrides.push(("time.end".into(), format!("{end:e}")));
    }
    let case = load(path, &overrides)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&case.meta.name));
    let mut run = Run::create(&case, &dir)?;
    let end = case.time.end;
    let started = Instant::now();
    let progress = Progress::new(quiet, end);
    progress.log(&format!(
        "{}: {} particles ({} fluid), l0 = {} m, to t = {end} s, output in {}",
        case.meta.name,
        run.simulation.particle_count(),
        run.simulation.diagnostics().fluid_particles,
        case.particles.spacing,
        dir.display()
    ));
    while !run.finished() {
        let row = match run.step() {
            Ok(row) => row,
            Err(e) => {
                progress.finish();
                return Err(e);
            }
        };
        progress.update(&row, started.elapsed());
    }
    progress.finish();
    let d = run.simulation.diagnostics();
    progress.log(&format!(
        "done: t = {:.4} s in {} steps, {:.1} s wall, {} frames, {} particles removed",
        d.time,
        d.step,
        started.elapsed().as_secs_f64(),
        run.frame_count(),
        d.removed_particles
    ));
    Ok(())
}

/// A progress bar on a terminal; plain log lines (every few seconds) otherwise.
struct Progress {
    bar: Option<ProgressBar>,
    quiet: bool,
    end: f64,
    last_log: std::cell::Cell<Instant>,
}

const PROGRESS_TICKS: u64 = 1000;
const LOG_EVERY: Duration = Duration::from_secs(10);

impl Progress {
    fn new(quiet: bool, end: f64) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let bar = ProgressBar::new(PROGRESS_TICKS);
            bar.set_style(
                ProgressStyle::with_template("{bar:40.cyan/blue} {percent:>3}% {msg} [{elapsed_precise} < {eta_precise}]")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        });
        Self { bar, quiet, end, last_log: std::cell::Cell::new(Instant::now()) }
    }

    fn log(&self, line: &str) {
        if self.quiet {
            return;
        }
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    fn update(&self, row: &cmps_core::diagnostics::Diagnostics, elapsed: Duration) {
        let rate = row.step as f64 / elapsed.as_secs_f64().max(1e-9);
        let message = format!("t = {:.4} s, step {}, {:.1} steps/s, CG {}", row.time, row.step, rate, row.cg_iterations);
        if let Some(bar) = &self.bar {
            bar.set_position(((row.time / self.end).min(1.0) * PROGRESS_TICKS as f64) as u64);
            bar.set_message(message);
        } else if !self.quiet && self.last_log.get().elapsed() >= LOG_EVERY {
            self.last_log.set(Instant::now());
            eprintln!("{:5.1}% {message}", 100.0 * row.time / self.end);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
