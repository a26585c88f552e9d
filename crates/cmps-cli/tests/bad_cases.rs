//! The corpus of bad case files in `tests/bad_cases/`: each names on its first line, as
//! `# expect: <fragment>`, a fragment of the message it must produce. `cmps check` and
//! `cmps run` must both exit 2 with that fragment on stderr, and never panic.

use std::path::{Path, PathBuf};

use cmps_test_support::cli::{temp_dir, workspace};
use cmps_test_support::cmps;

/// The corpus must cover at least this many mistakes, so that losing case files does not go unnoticed.
const MIN_CASES: usize = 30;
const EXPECT: &str = "# expect: ";
/// Exit code of bad input.
const INPUT_ERROR: i32 = 2;

fn corpus() -> Vec<PathBuf> {
    let dir = workspace().join("tests/bad_cases");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

fn expected_fragment(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let first = text.lines().next().unwrap_or_default();
    first
        .strip_prefix(EXPECT)
        .unwrap_or_else(|| panic!("{}: the first line must be `{EXPECT}<fragment>`", path.display()))
        .to_string()
}

#[test]
fn every_bad_case_is_refused_with_its_message_by_check_and_run() {
    let files = corpus();
    assert!(files.len() >= MIN_CASES, "only {} bad cases", files.len());
    let out = temp_dir("out");
    let mut failures = Vec::new();
    for path in &files {
        let fragment = expected_fragment(path);
        for command in ["check", "run"] {
            let mut cmd = cmps!();
            cmd.arg(command).arg(path);
            if command == "run" {
                cmd.arg("--out").arg(&out).arg("--quiet");
            }
            let output = cmd.output().unwrap();
            let stderr = String::from_utf8_lossy(&output.stderr);
            let name = path.file_name().unwrap().to_string_lossy();
            if output.status.code() != Some(INPUT_ERROR) || !stderr.contains(&fragment) || stderr.contains("panicked") {
                failures.push(format!(
                    "{name} ({command}): exit {:?}, expected {INPUT_ERROR} and `{fragment}` in:\n{stderr}",
                    output.status.code()
                ));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    assert!(failures.is_empty(), "{} of {} bad cases failed:\n{}", failures.len(), files.len(), failures.join("\n"));
}

#[test]
fn a_case_file_that_cannot_be_read_is_bad_input() {
    let dir = temp_dir("unreadable");
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, [0xff, 0xfe, 0x00, 0x80, 0x0a]).unwrap();
    for path in [binary, dir.join("missing.toml")] {
        let output = cmps!().arg("check").arg(&path).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(INPUT_ERROR), "{}: {stderr}", path.display());
        assert!(stderr.contains("cannot read the case file") && !stderr.contains("panicked"), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
