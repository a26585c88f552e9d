//! The `cmps` command: run, check and render MPS/CMPS case files, and re-measure finished runs.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Parser, Subcommand};
use cmps_core::setup::case::Case;
use cmps_core::analysis::diagnostics::Diagnostics;
use cmps_core::io::run::Run;
use cmps_core::scheme::any::AnySimulation;
use cmps_core::Error;
use indicatif::{ProgressBar, ProgressStyle};

/// Prints a line to standard output. If the reader has gone (`cmps render … | head -1`), the
/// program ends quietly with success, as other command-line tools do, instead of panicking; any
/// other failure to write (a full disk) is an error, exit 1. Every line printed comes after the
/// command's files are written and closed.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write;
        if let Err(e) = writeln!(std::io::stdout().lock(), $($arg)*) {
            if e.kind() == std::io::ErrorKind::BrokenPipe {
                std::process::exit(0);
            }
            eprintln!("error: writing to standard output: {e}");
            std::process::exit(i32::from(crate::RUN_FAILED));
        }
    }};
}

mod interrupt;
#[cfg(feature = "mpi")]
mod ranks;
mod render;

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
        /// Continue the run in the output directory from its checkpoint (DIR/checkpoint.bin,
        /// written every output.checkpoint_interval and on SIGINT/SIGTERM), appending to its files.
        #[arg(long)]
        resume: bool,
    },
    /// Validate a case without running it; lists every problem found.
    Check {
        case: PathBuf,
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
    },
    /// Draw one frame of a run (or a montage of several runs and times) as a PNG.
    Render(render::RenderArgs),
    /// Measure DIR/breaking.csv again from the run's frames, with this build's definitions.
    Breaking {
        /// Output directory of `cmps run` (DIR/particles.vtkhdf, DIR/case.toml).
        dir: PathBuf,
    },
    /// Measure the runup on the beach again from the run's frames (DIR/runup.csv, with this
    /// build's shoreline) and print its maximum R, and R/d for a solitary-wave case.
    Runup {
        /// Output directory of `cmps run` (DIR/particles.vtkhdf, DIR/case.toml).
        dir: PathBuf,
    },
    /// Measure the free surface at new gauge positions on every frame of a 2D run (for gauges
    /// chosen after the run, e.g. along a beach): writes DIR/gauges_frames.csv, in the columns of
    /// DIR/gauges.csv.
    Gauges {
        /// Output directory of `cmps run` (DIR/particles.vtkhdf, DIR/case.toml).
        dir: PathBuf,
        /// Gauge positions x [m], comma-separated: --at 4.0,5.0,6.0.
        #[arg(long, value_delimiter = ',', required = true, num_args = 1..)]
        at: Vec<f64>,
        /// The file to write [default: DIR/gauges_frames.csv].
        #[arg(long, short)]
        output: Option<PathBuf>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run { case, out, end, overrides, quiet, resume } => run(&case, out, end, &overrides, quiet, resume),
        Command::Check { case, overrides } => check(&case, &overrides),
        Command::Render(args) => render::render(&args).map_err(Failure::from),
        Command::Breaking { dir } => breaking(&dir),
        Command::Runup { dir } => runup(&dir),
        Command::Gauges { dir, at, output } => gauges(&dir, &at, output),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Error(e)) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_input_error() { INPUT_ERROR } else { RUN_FAILED })
        }
        Err(Failure::Exit { code, message }) => {
            // Empty on the ranks of a job whose rank 0 reports the failure.
            if !message.is_empty() {
                eprintln!("{message}");
            }
            ExitCode::from(code)
        }
    }
}

/// Exit code of a run that failed (no convergence, non-finite values, time step too small).
const RUN_FAILED: u8 = 1;
/// Exit code of bad input: the case, the command line, a checkpoint that cannot be resumed.
const INPUT_ERROR: u8 = 2;

/// How a command failed: an error of the core (printed as `error: …`, exit 1 or 2), or a
/// message already worded (with file and line) and its exit code.
enum Failure {
    Error(Error),
    Exit { code: u8, message: String },
}

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure::Error(e)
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

/// The case file's text. A file that cannot be read (missing, not UTF-8) is bad input.
fn read(path: &Path) -> Result<String, Error> {
    std::fs::read_to_string(path).map_err(|e| Error::Parse { message: format!("{}: cannot read the case file: {e}", path.display()) })
}

/// Names the file in parse errors.
fn in_file(path: &Path) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::Parse { message } => Error::Parse { message: format!("{}: {message}", path.display()) },
        other => other,
    }
}

/// The case file and the overrides a case came from, to say where a key is written.
struct Source<'a> {
    path: &'a Path,
    text: &'a str,
    overrides: &'a [(String, String)],
}

impl Source<'_> {
    /// `FILE:LINE: `key`: message`, with the line from the TOML parser's spans
    /// ([`cmps_core::setup::case::key_line`]), or `FILE (--set KEY)` for a key given on the command line.
    fn locate(&self, key: &str, message: &str) -> String {
        let dotted = key.replace('[', ".").replace(']', "");
        let set = self.overrides.iter().find(|(k, _)| {
            dotted == *k || dotted.starts_with(&format!("{k}.")) || k.starts_with(&format!("{dotted}."))
        });
        let place = match (set, cmps_core::setup::case::key_line(self.text, key)) {
            (Some((k, _)), _) => format!("{} (--set {k})", self.path.display()),
            (None, Some(line)) => format!("{}:{line}", self.path.display()),
            (None, None) => self.path.display().to_string(),
        };
        format!("{place}: `{key}`: {message}")
    }

    /// A case error with its place in the file; other errors as they are.
    fn error(&self, e: Error) -> Failure {
        match e {
            Error::Case { key, message } => Failure::Exit { code: INPUT_ERROR, message: format!("error: {}", self.locate(&key, &message)) },
            other => Failure::Error(other),
        }
    }

    /// Parses and validates the case; every problem is printed with its file line.
    fn case(&self) -> Result<Case, Failure> {
        let mut case = Case::parse_unchecked(self.text, self.overrides).map_err(in_file(self.path))?;
        case.locate_files(self.path);
        let problems = case.problems();
        match problems.as_slice() {
            [] => Ok(case),
            [one] => Err(self.error(Error::Case { key: one.key.clone(), message: one.message.clone() })),
            many => {
                for p in many {
                    eprintln!("{}", self.locate(&p.key, &p.message));
                }
                Err(Failure::Exit { code: INPUT_ERROR, message: format!("error: {} problems in {}", many.len(), self.path.display()) })
            }
        }
    }
}

fn breaking(dir: &Path) -> Result<(), Failure> {
    let rows = cmps_core::analysis::remeasure::breaking(dir)?;
    say!("{}: {rows} frames measured", dir.join("breaking.csv").display());
    Ok(())
}

fn runup(dir: &Path) -> Result<(), Failure> {
    let (rows, max) = cmps_core::analysis::remeasure::runup(dir)?;
    let file = dir.join("runup.csv");
    match max {
        Some((r, t)) => {
            let case = Case::from_path(&dir.join("case.toml"))?;
            let depth = case.fluid.region.iter().find_map(|region| match region {
                cmps_core::setup::case::Region::Box { solitary_wave: Some(w), .. } => Some(w.still_water_depth),
                _ => None,
            });
            let relative = depth.map(|d| format!(", R/d = {:.4}", r / d)).unwrap_or_default();
            say!("{}: {rows} frames measured; max runup R = {r:.5} m at t = {t:.3} s{relative}", file.display());
        }
        None => say!("{}: {rows} frames measured; no water touched the bed", file.display()),
    }
    Ok(())
}

fn gauges(dir: &Path, at: &[f64], output: Option<PathBuf>) -> Result<(), Failure> {
    let path = output.unwrap_or_else(|| dir.join("gauges_frames.csv"));
    let rows = cmps_core::analysis::remeasure::gauges(dir, at, &path)?;
    say!("{}: {} gauges on {rows} frames", path.display(), at.len());
    Ok(())
}

fn check(path: &Path, overrides: &[String]) -> Result<(), Failure> {
    let overrides = parse_overrides(overrides)?;
    let text = read(path)?;
    let source = Source { path, text: &text, overrides: &overrides };
    let case = source.case()?;
    let particles = AnySimulation::new(&case).map_err(|e| source.error(e))?.particle_count();
    say!(
        "{}: ok ({}D, {particles} particles, l0 = {} m, end = {} s)",
        path.display(),
        case.domain.dimension,
        case.particles.spacing,
        case.time.end
    );
    Ok(())
}

/// Test hook (see README, "Checkpoints and interrupts"): `CMPS_TEST_INJECT_NAN=STEP:PARTICLE`
/// sets the velocity of that particle to NaN just before step STEP, to exercise the detection
/// of non-finite values end to end. Read by the CLI only.
const INJECT_NAN: &str = "CMPS_TEST_INJECT_NAN";

fn nan_injection() -> Result<Option<(u64, usize)>, Failure> {
    let Ok(value) = std::env::var(INJECT_NAN) else { return Ok(None) };
    let parsed = value.split_once(':').and_then(|(s, p)| Some((s.trim().parse().ok()?, p.trim().parse().ok()?)));
    parsed
        .map(Some)
        .ok_or_else(|| Failure::Exit { code: INPUT_ERROR, message: format!("error: {INJECT_NAN}={value}: expected STEP:PARTICLE") })
}

fn inject_nan(simulation: &mut AnySimulation, particle: usize) -> Result<(), Failure> {
    let count = simulation.particle_count();
    let velocity = match simulation {
        AnySimulation::D2(s) => s.particles.velocity.get_mut(particle).map(|u| &mut u[0]),
        AnySimulation::D3(s) => s.particles.velocity.get_mut(particle).map(|u| &mut u[0]),
    };
    match velocity {
        Some(u) => {
            *u = f64::NAN;
            Ok(())
        }
        None => Err(Failure::Exit { code: INPUT_ERROR, message: format!("error: {INJECT_NAN}: there is no particle {particle} ({count} particles)") }),
    }
}

/// The job sizes launchers give each process: Open MPI's `mpirun`, the PMI of MPICH's and Intel
/// MPI's, and Slurm's `srun` (its step's task count).
const MPI_SIZE_VARIABLES: [&str; 3] = ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "SLURM_STEP_NUM_TASKS"];

/// The job size a launcher gave this process, with the variable that says it, when it is more
/// than one rank.
fn launched_ranks() -> Option<(&'static str, u64)> {
    MPI_SIZE_VARIABLES.into_iter().find_map(|variable| {
        let size = std::env::var(variable).ok()?.trim().parse::<u64>().ok()?;
        (size > 1).then_some((variable, size))
    })
}

/// `mpirun -np N cmps run` with N > 1: the run across the ranks ([`ranks`]).
#[cfg(feature = "mpi")]
fn on_ranks(case: &Case, dir: &Path, resume: bool, quiet: bool, _launched: (&str, u64)) -> Result<(), Failure> {
    ranks::run(case, dir, resume, quiet)
}

/// … refused by a build without the `mpi` feature, which would run the whole case N times into
/// one directory.
#[cfg(not(feature = "mpi"))]
fn on_ranks(_: &Case, _: &Path, _: bool, _: bool, (variable, size): (&str, u64)) -> Result<(), Failure> {
    Err(Failure::Exit {
        code: INPUT_ERROR,
        message: format!(
            "error: started as one of {size} MPI ranks ({variable}={size}), but this cmps was built without MPI, and {size} copies \
             would each write the whole run into the same directory. Start it without mpirun, or build it with \
             `cargo build --release -p cmps-cli --features mpi` (Open MPI and hypre, docs/scaling.md)"
        ),
    })
}

fn run(path: &Path, out: Option<PathBuf>, end: Option<f64>, overrides: &[String], quiet: bool, resume: bool) -> Result<(), Failure> {
    let mut overrides = parse_overrides(overrides)?;
    if let Some(end) = end {
        overrides.push(("time.end".into(), format!("{end:e}")));
    }
    let text = read(path)?;
    let source = Source { path, text: &text, overrides: &overrides };
    let case = source.case()?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&case.meta.name));
    if let Some(launched) = launched_ranks() {
        return on_ranks(&case, &dir, resume, quiet, launched).map_err(|f| match f {
            Failure::Error(e) => source.error(e),
            exit => exit,
        });
    }
    let inject = nan_injection()?;
    let stop = interrupt::Stop::install().map_err(|source| Error::Io { path: "signal handlers".into(), source })?;
    let mut run = if resume { Run::resume(&case, &dir) } else { Run::create(&case, &dir) }.map_err(|e| source.error(e))?;
    let end = case.time.end;
    let started = Instant::now();
    let first_step = run.simulation.step_count();
    let progress = Progress::new(quiet, end);
    progress.log(&format!(
        "{}: {} particles ({} fluid), l0 = {} m, {} t = {end} s, output in {}",
        case.meta.name,
        run.simulation.particle_count(),
        run.simulation.diagnostics().fluid_particles,
        case.particles.spacing,
        if resume { format!("resumed at step {first_step} (t = {:.6e} s) to", run.simulation.time()) } else { "to".into() },
        dir.display()
    ));
    let mut unconverged = Unconverged::default();
    while !run.finished() {
        if let Some((name, code)) = stop.received() {
            progress.finish();
            let checkpoint = run.write_checkpoint()?;
            let d = run.simulation.diagnostics();
            return Err(Failure::Exit {
                code,
                message: format!(
                    "interrupted by {name} after step {} (t = {:.6e} s): the state is saved in {}; continue with: {}",
                    d.step,
                    d.time,
                    checkpoint.display(),
                    resume_command(&dir)
                ),
            });
        }
        if let Some((step, particle)) = inject
            && run.simulation.step_count() + 1 == step
        {
            inject_nan(&mut run.simulation, particle)?;
        }
        let row = match run.step() {
            Ok(row) => row,
            Err(e) => {
                progress.finish();
                return Err(e.into());
            }
        };
        unconverged.observe(&row, &case, &progress);
        progress.update(&row, first_step, started.elapsed());
    }
    finish_run(&run, &progress, &unconverged, started, "");
    Ok(())
}

/// The end of a run's log: the unconverged solves, and the line that says what was done
/// (`on` says where, " on 3 ranks", or nothing).
fn finish_run(run: &Run, progress: &Progress, unconverged: &Unconverged, started: Instant, on: &str) {
    progress.finish();
    unconverged.summary(progress);
    let d = run.simulation.diagnostics();
    progress.log(&format!(
        "done: t = {:.4} s in {} steps{on}, {:.1} s wall, {} frames, {} particles removed",
        d.time,
        d.step,
        started.elapsed().as_secs_f64(),
        run.frame_count(),
        d.removed_particles
    ));
}

/// This command line with `--resume` (and the output directory made explicit).
fn resume_command(dir: &Path) -> String {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if !args.iter().any(|a| a == "--out" || a.starts_with("--out=")) {
        args.extend(["--out".into(), dir.display().to_string()]);
    }
    if !args.iter().any(|a| a == "--resume") {
        args.push("--resume".into());
    }
    let quoted: Vec<String> = args.iter().map(|a| if a.contains(' ') { format!("'{a}'") } else { a.clone() }).collect();
    format!("cmps {}", quoted.join(" "))
}

/// Steps whose pressure solve stopped at `solver.max_iterations` above its tolerance, which
/// `solver.on_failure = "warn"` lets through: the first is reported at once, the count at the end.
#[derive(Default)]
struct Unconverged {
    steps: u64,
    worst: f64,
}

impl Unconverged {
    fn observe(&mut self, row: &Diagnostics, case: &Case, progress: &Progress) {
        let solver = &case.solver;
        if row.cg_iterations < solver.max_iterations || row.cg_residual <= solver.tolerance {
            return;
        }
        if self.steps == 0 {
            progress.warn(&format!(
                "warning: step {} (t = {:.6e} s): pressure solve did not converge in {} iterations (relative residual {:.3e}); \
                 continuing with the best iterate (solver.on_failure = \"warn\")",
                row.step, row.time, row.cg_iterations, row.cg_residual
            ));
        }
        self.steps += 1;
        self.worst = self.worst.max(row.cg_residual);
    }

    fn summary(&self, progress: &Progress) {
        if self.steps > 0 {
            progress.warn(&format!(
                "warning: the pressure solve did not converge in {} steps (largest relative residual {:.3e}); see cg_residual in diagnostics.csv",
                self.steps, self.worst
            ));
        }
    }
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

    /// A warning: shown even with --quiet.
    fn warn(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    /// `first_step` is the step the run started (or resumed) from, for the rate.
    fn update(&self, row: &Diagnostics, first_step: u64, elapsed: Duration) {
        let rate = row.step.saturating_sub(first_step) as f64 / elapsed.as_secs_f64().max(1e-9);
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
