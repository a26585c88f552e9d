//! Spawning the `cmps` binary from its integration tests (crates/cmps-cli/tests/): [`cmps!`](crate::cmps)
//! gives the command, [`workspace`] the repository's files, [`temp_dir`] a scratch directory.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The `cmps` binary of the calling test's package (cmps-cli) as a [`Command`], with
/// [`command`]'s environment. A macro, since only the integration tests of cmps-cli are compiled
/// with the binary's path (`CARGO_BIN_EXE_cmps`).
#[macro_export]
macro_rules! cmps {
    () => {
        $crate::cli::command(env!("CARGO_BIN_EXE_cmps"))
    };
}

/// `binary` as a [`Command`] that skips HDF5's advisory file locking.
///
/// HDF5 opens files without close-on-exec, so a `cmps` child spawned by a parallel test while
/// the test process reads a file inherits that file's lock and keeps it for its whole run;
/// another child appending to the file would then fail to lock it. The children therefore skip
/// HDF5's advisory locking (each test writes only into its own directory).
pub fn command(binary: impl AsRef<OsStr>) -> Command {
    let mut command = Command::new(binary);
    command.env("HDF5_USE_FILE_LOCKING", "FALSE");
    command
}

/// The repository's root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// An empty directory `cmps-<test>-<name>-<pid>` in the system's temporary directory, where
/// `<test>` is the running test executable's name (`render` for tests/render.rs): a directory
/// left by an earlier run of the same process id is emptied.
pub fn temp_dir(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("the test executable's path");
    let stem = exe.file_stem().and_then(OsStr::to_str).unwrap_or("test");
    // Cargo names a test executable `<target>-<hash>`.
    let test = stem.rsplit_once('-').map_or(stem, |(target, _)| target);
    let dir = std::env::temp_dir().join(format!("cmps-{test}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    dir
}

/// `cmps run cases/<case> --out <out>`, with `cmps` the command of [`cmps!`](crate::cmps).
pub fn run_case(mut cmps: Command, case: &str, out: &Path) -> Command {
    cmps.arg("run").arg(workspace().join("cases").join(case)).arg("--out").arg(out);
    cmps
}

/// [`run_case`] of the dam break (cases/dam_break_2d.toml) at the coarse spacing 0.01 m
/// (≈ 1 000 particles).
pub fn coarse_dam_break(cmps: Command, out: &Path) -> Command {
    let mut command = run_case(cmps, "dam_break_2d.toml", out);
    command.args(["--set", "particles.spacing=0.01"]);
    command
}
