//! Diagnostics time series as CSV: a header row of column names, then one row of numbers per
//! [`DiagnosticsCsv::write_row`], flushed at once so the file is complete up to the last row.
//!
//! Values round-trip exactly: columns declared integer print integral values as plain integers
//! (`42`); everything else prints as the shortest `{:e}` form that parses back to the same `f64`
//! (`1.5e-7`, `0e0`, `NaN`, `inf`).

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::{OutputError, OutputResult};

/// Largest magnitude up to which every integer is an exact `f64` (2^53).
const EXACT_INTEGER_LIMIT: f64 = 9_007_199_254_740_992.0;

/// An open diagnostics CSV file that rows are appended to.
pub struct DiagnosticsCsv {
    path: PathBuf,
    writer: BufWriter<File>,
    columns: Vec<String>,
    /// For each column, whether integral values print without an exponent.
    integer: Vec<bool>,
}

impl DiagnosticsCsv {
    /// Creates (or replaces) the file and writes the header. `integer_columns` names the columns
    /// (a subset of `columns`) whose integral values print as plain integers, e.g. step counts.
    pub fn create(path: &Path, columns: &[&str], integer_columns: &[&str]) -> OutputResult<Self> {
        let columns: Vec<String> = columns.iter().map(|c| c.to_string()).collect();
        check_header(path, &columns)?;
        let integer = integer_flags(path, &columns, integer_columns)?;
        let file = File::create(path).map_err(|e| OutputError::io(path, e))?;
        let mut this = Self {
            path: path.to_path_buf(),
            writer: BufWriter::new(file),
            columns,
            integer,
        };
        let header = this.columns.join(",");
        this.write_line(&header)?;
        Ok(this)
    }

    /// Opens an existing file to append rows (for a resumed run), taking the columns from its
    /// header; `integer_columns` is as for [`create`](Self::create). A last row cut short by a
    /// crash (no final newline) is removed.
    pub fn open_append(path: &Path, integer_columns: &[&str]) -> OutputResult<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| OutputError::io(path, e))?;
        let Some(header_end) = text.find('\n') else {
            return Err(OutputError::invalid(path, "no complete header line"));
        };
        let columns: Vec<String> = text[..header_end]
            .trim_end_matches('\r')
            .split(',')
            .map(str::to_string)
            .collect();
        check_header(path, &columns)?;
        let integer = integer_flags(path, &columns, integer_columns)?;
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| OutputError::io(path, e))?;
        if !text.ends_with('\n') {
            let complete = text.rfind('\n').map_or(0, |i| i + 1);
            file.set_len(complete as u64)
                .map_err(|e| OutputError::io(path, e))?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            writer: BufWriter::new(file),
            columns,
            integer,
        })
    }

    /// Removes the rows from the first one whose `column` value is greater than `value` (or NaN,
    /// or unreadable) on, so a run resumed from a checkpoint at time `value` does not repeat rows.
    pub fn truncate_after(&mut self, column: &str, value: f64) -> OutputResult<()> {
        let Some(index) = self.columns.iter().position(|c| c == column) else {
            return Err(OutputError::invalid(
                &self.path,
                format!("no column {column:?}"),
            ));
        };
        self.writer
            .flush()
            .map_err(|e| OutputError::io(&self.path, e))?;
        let text =
            std::fs::read_to_string(&self.path).map_err(|e| OutputError::io(&self.path, e))?;
        let mut offset = text.find('\n').map_or(text.len(), |i| i + 1);
        for line in text[offset..].split_inclusive('\n') {
            let keep = line
                .trim_end()
                .split(',')
                .nth(index)
                .and_then(|field| field.parse::<f64>().ok())
                .is_some_and(|x| x <= value);
            if !keep {
                break;
            }
            offset += line.len();
        }
        self.writer
            .get_ref()
            .set_len(offset as u64)
            .map_err(|e| OutputError::io(&self.path, e))
    }

    /// Appends one row (one value per column, in header order) and flushes it to the file.
    pub fn write_row(&mut self, values: &[f64]) -> OutputResult<()> {
        if values.len() != self.columns.len() {
            return Err(OutputError::invalid(
                &self.path,
                format!(
                    "row of {} values for {} columns",
                    values.len(),
                    self.columns.len()
                ),
            ));
        }
        let fields: Vec<String> = values
            .iter()
            .zip(&self.integer)
            .map(|(&x, &integer)| format_value(x, integer))
            .collect();
        self.write_line(&fields.join(","))
    }

    /// The column names, from the header.
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write_line(&mut self, line: &str) -> OutputResult<()> {
        writeln!(self.writer, "{line}")
            .and_then(|()| self.writer.flush())
            .map_err(|e| OutputError::io(&self.path, e))
    }
}

/// Reads a CSV written by [`DiagnosticsCsv`]: the column names and the rows of values.
pub fn read_csv(path: &Path) -> OutputResult<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path).map_err(|e| OutputError::io(path, e))?;
    let mut lines = text.lines();
    let columns: Vec<String> = match lines.next() {
        Some(header) => header.split(',').map(str::to_string).collect(),
        None => return Err(OutputError::invalid(path, "empty file, no header")),
    };
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let row = line
            .split(',')
            .map(|field| field.trim().parse::<f64>())
            .collect::<Result<Vec<f64>, _>>()
            .map_err(|e| OutputError::invalid(path, format!("line {}: {e}", i + 2)))?;
        if row.len() != columns.len() {
            return Err(OutputError::invalid(
                path,
                format!(
                    "line {}: {} values for {} columns",
                    i + 2,
                    row.len(),
                    columns.len()
                ),
            ));
        }
        rows.push(row);
    }
    Ok((columns, rows))
}

/// One CSV field for `x`.
fn format_value(x: f64, integer: bool) -> String {
    if integer && x.fract() == 0.0 && x.abs() <= EXACT_INTEGER_LIMIT {
        format!("{}", x as i64)
    } else {
        format!("{x:e}")
    }
}

/// Column names must be non-empty, unique and free of characters that would need CSV quoting.
fn check_header(path: &Path, columns: &[String]) -> OutputResult<()> {
    if columns.is_empty() {
        return Err(OutputError::invalid(path, "no columns"));
    }
    for (i, c) in columns.iter().enumerate() {
        if c.is_empty() || c.contains([',', '"', '\n', '\r']) || c.trim() != c {
            return Err(OutputError::invalid(path, format!("bad column name {c:?}")));
        }
        if columns[..i].contains(c) {
            return Err(OutputError::invalid(
                path,
                format!("duplicate column {c:?}"),
            ));
        }
    }
    Ok(())
}

fn integer_flags(
    path: &Path,
    columns: &[String],
    integer_columns: &[&str],
) -> OutputResult<Vec<bool>> {
    if let Some(unknown) = integer_columns
        .iter()
        .find(|name| !columns.iter().any(|c| c == *name))
    {
        return Err(OutputError::invalid(
            path,
            format!("integer column {unknown:?} is not a column"),
        ));
    }
    Ok(columns
        .iter()
        .map(|c| integer_columns.contains(&c.as_str()))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::test_path;

    const COLUMNS: [&str; 4] = ["step", "time", "energy", "fluid_count"];
    const INTEGERS: [&str; 2] = ["step", "fluid_count"];

    fn rows() -> Vec<Vec<f64>> {
        vec![
            vec![0.0, 0.0, 1.0 / 3.0, 1200.0],
            vec![10.0, 1e-3, -2.5e-300, 1199.0],
            vec![20.0, 2e-3, f64::MAX, 1.5],
            vec![30.0, 0.1 + 0.2, f64::INFINITY, 1e300],
        ]
    }

    fn same(a: &[Vec<f64>], b: &[Vec<f64>]) -> bool {
        a.len() == b.len()
            && a.iter().zip(b).all(|(x, y)| {
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
            })
    }

    #[test]
    fn round_trip_exact() -> OutputResult<()> {
        let path = test_path("diag.csv");
        let mut csv = DiagnosticsCsv::create(&path, &COLUMNS, &INTEGERS)?;
        for row in rows() {
            csv.write_row(&row)?;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| OutputError::io(&path, e))?;
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("step,time,energy,fluid_count"));
        assert_eq!(lines.next(), Some("0,0e0,3.333333333333333e-1,1200"));
        assert_eq!(lines.nth(1), Some("20,2e-3,1.7976931348623157e308,1.5e0"));
        let (columns, read) = read_csv(&path)?;
        assert_eq!(columns, COLUMNS);
        assert!(same(&read, &rows()));

        // NaN round-trips as NaN.
        csv.write_row(&[40.0, f64::NAN, 0.0, 0.0])?;
        assert!(read_csv(&path)?.1[4][1].is_nan());
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn resume_appends_and_truncates() -> OutputResult<()> {
        let path = test_path("diag_resume.csv");
        {
            let mut csv = DiagnosticsCsv::create(&path, &COLUMNS, &INTEGERS)?;
            for row in rows() {
                csv.write_row(&row)?;
            }
        }
        // A crash mid-row leaves a partial last line.
        let mut f = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| OutputError::io(&path, e))?;
        f.write_all(b"40,4e-")
            .map_err(|e| OutputError::io(&path, e))?;
        drop(f);

        let mut csv = DiagnosticsCsv::open_append(&path, &INTEGERS)?;
        assert_eq!(csv.columns(), COLUMNS);
        assert!(same(&read_csv(&path)?.1, &rows()));
        csv.truncate_after("time", 1.5e-3)?;
        csv.write_row(&[20.0, 2e-3, 7.0, 3.0])?;
        let mut expect = rows()[..2].to_vec();
        expect.push(vec![20.0, 2e-3, 7.0, 3.0]);
        assert!(same(&read_csv(&path)?.1, &expect));
        csv.truncate_after("time", -1.0)?;
        assert!(read_csv(&path)?.1.is_empty());
        assert!(csv.truncate_after("nope", 0.0).is_err());
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }

    #[test]
    fn rejects_bad_input() -> OutputResult<()> {
        let path = test_path("diag_bad.csv");
        assert!(DiagnosticsCsv::create(&path, &["a", "a"], &[]).is_err());
        assert!(DiagnosticsCsv::create(&path, &["a,b"], &[]).is_err());
        assert!(DiagnosticsCsv::create(&path, &["a"], &["b"]).is_err());
        let mut csv = DiagnosticsCsv::create(&path, &["a", "b"], &[])?;
        assert!(matches!(
            csv.write_row(&[1.0]),
            Err(OutputError::Invalid { .. })
        ));
        assert!(DiagnosticsCsv::open_append(&test_path("missing.csv"), &[]).is_err());
        std::fs::remove_file(&path).map_err(|e| OutputError::io(&path, e))
    }
}
