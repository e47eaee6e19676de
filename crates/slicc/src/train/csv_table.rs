//! The one reader of the CSV files slicc writes (metrics.csv, eval.csv, timing.csv, the
//! trajectory CSV): a header line, then rows of comma-separated fields, no quoting, an empty
//! field for "does not apply" (docs/outputs.md). Every reader of a run's files goes through
//! it, so each file is judged by the same rules, and a bad value is named by file, line and
//! column.
//!
//! Reading is lenient and the checks are the caller's choice: a run killed mid-write leaves a
//! torn last row, which a resume drops (it keeps only the rows its checkpoint counts) while a
//! report must refuse it.

use std::path::Path;

/// A CSV file that cannot be read, or holds a value it should not: the file and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct CsvError {
    /// The file.
    pub path: String,
    /// What is wrong (with the line and column of a bad value).
    pub message: String,
}

/// One data row: its fields and its line in the file (1 is the header).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRow {
    /// The line number, for messages.
    pub line: usize,
    /// The comma-separated fields.
    pub fields: Vec<String>,
}

impl CsvRow {
    /// The field at `column`, `""` past the row's end.
    pub fn get(&self, column: usize) -> &str {
        self.fields.get(column).map_or("", String::as_str)
    }
}

/// What [`CsvTable::read_tail`] reads: the header, how many rows follow, the last of them.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTail {
    /// The column names.
    pub header: Vec<String>,
    /// The number of non-empty rows.
    pub rows: usize,
    /// The last non-empty row.
    pub last: Option<CsvRow>,
}

/// A CSV file read whole: its header and its non-empty rows.
#[derive(Debug, Clone, PartialEq)]
pub struct CsvTable {
    path: String,
    /// The column names.
    pub header: Vec<String>,
    /// The data rows, in order (blank lines skipped).
    pub rows: Vec<CsvRow>,
}

impl CsvTable {
    /// Reads `path`. A missing or unreadable file, and an empty one, are errors.
    pub fn read(path: &Path) -> Result<Self, CsvError> {
        let text = std::fs::read_to_string(path).map_err(|e| CsvError {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(path, &text)
    }

    /// Reads `path` when it exists: `Ok(None)` for a missing file.
    pub fn read_if_present(path: &Path) -> Result<Option<Self>, CsvError> {
        if path.exists() {
            Self::read(path).map(Some)
        } else {
            Ok(None)
        }
    }

    /// The header, the number of rows and the last row of `path`, without splitting the rows
    /// before it (a run's progress from its metrics.csv, for every run of a sweep).
    pub fn read_tail(path: &Path) -> Result<CsvTail, CsvError> {
        let text = std::fs::read_to_string(path).map_err(|e| CsvError {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let mut lines = text.lines().enumerate().filter(|(_, l)| !l.is_empty());
        let Some((0, header)) = lines.next() else {
            return Err(CsvError {
                path: path.display().to_string(),
                message: "empty file: it has no header line".into(),
            });
        };
        let (mut rows, mut last) = (0, None);
        for (k, line) in lines {
            rows += 1;
            last = Some((k, line));
        }
        Ok(CsvTail {
            header: header.split(',').map(str::to_owned).collect(),
            rows,
            last: last.map(|(k, l)| CsvRow {
                line: k + 1,
                fields: l.split(',').map(str::to_owned).collect(),
            }),
        })
    }

    /// Parses `text`, the contents of `path` (named in messages).
    pub fn parse(path: &Path, text: &str) -> Result<Self, CsvError> {
        let mut lines = text.lines().enumerate();
        let header = match lines.next() {
            Some((_, h)) if !h.is_empty() => h.split(',').map(str::to_owned).collect(),
            _ => {
                return Err(CsvError {
                    path: path.display().to_string(),
                    message: "empty file: it has no header line".into(),
                });
            }
        };
        let rows = lines
            .filter(|(_, l)| !l.is_empty())
            .map(|(k, l)| CsvRow {
                line: k + 1,
                fields: l.split(',').map(str::to_owned).collect(),
            })
            .collect();
        Ok(Self {
            path: path.display().to_string(),
            header,
            rows,
        })
    }

    /// An error about this file.
    pub fn error(&self, message: impl Into<String>) -> CsvError {
        CsvError {
            path: self.path.clone(),
            message: message.into(),
        }
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The index of column `name`, or an error saying the file lacks it.
    pub fn require(&self, name: &str) -> Result<usize, CsvError> {
        self.column(name)
            .ok_or_else(|| self.error(format!("no column `{name}`")))
    }

    /// Column `name` of every row as finite numbers; a missing, non-numeric or non-finite
    /// value (`NaN`, `inf`, `1e400`) is an error naming its line.
    pub fn numbers(&self, name: &str) -> Result<Vec<f64>, CsvError> {
        let c = self.require(name)?;
        self.rows.iter().map(|row| self.finite(row, c)).collect()
    }

    /// Column `name` where the task may report nothing: every row `NaN` when the column is
    /// empty (or `NaN`) in every row, else [`CsvTable::numbers`] (a file mixing the two is
    /// damaged).
    pub fn numbers_or_empty(&self, name: &str) -> Result<Vec<f64>, CsvError> {
        let c = self.column(name);
        let empty = |row: &CsvRow| c.is_none_or(|c| matches!(row.get(c), "" | "NaN"));
        if c.is_some() && !self.rows.is_empty() && self.rows.iter().all(empty) {
            return Ok(vec![f64::NAN; self.rows.len()]);
        }
        self.numbers(name)
    }

    /// The value at `column` of `row` as a finite number, or an error naming line and column.
    pub fn finite(&self, row: &CsvRow, column: usize) -> Result<f64, CsvError> {
        let v = row.get(column);
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                self.error(format!(
                    "line {}, column {} (`{}`): `{v}` is not a finite number",
                    row.line,
                    column + 1,
                    self.header.get(column).map_or("", String::as_str)
                ))
            })
    }

    /// Checks that the first `n` rows are whole: as many fields as the header, each a finite
    /// number or empty (what every writer of slicc writes), or in `timing.csv`'s `kernels`
    /// column a kernel path's name. The rows a checkpoint counts must be; a torn row after
    /// them is a killed process's, and is not looked at.
    pub fn check_whole(&self, n: usize) -> Result<(), CsvError> {
        let fields = self.header.len();
        let is_word = |c: usize| self.header.get(c).is_some_and(|h| h == "kernels");
        let good = |c: usize, v: &str| {
            v.is_empty()
                || v.parse::<f64>().is_ok_and(|x| x.is_finite())
                || (is_word(c) && crate::nn::kernel_path::KernelPath::from_name(v).is_some())
        };
        for row in self.rows.iter().take(n) {
            let bad = row.fields.len() != fields
                || row.fields.iter().enumerate().any(|(c, v)| !good(c, v));
            if bad {
                return Err(self.error(format!(
                    "line {} is damaged (`{}`: {} fields, the header has {fields}, each a finite number or empty)",
                    row.line,
                    row.fields.join(","),
                    row.fields.len()
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> CsvTable {
        CsvTable::parse(Path::new("m.csv"), text).unwrap()
    }

    #[test]
    fn values_are_read_by_column_and_bad_ones_named_by_line_and_column() {
        let t = table("episode,success,reward\n1,,-3.5\n\n2,,4\n");
        assert_eq!(t.numbers("reward").unwrap(), [-3.5, 4.0]);
        assert_eq!(t.rows[1].line, 4); // the blank line 3 is skipped, not renumbered
        assert!(
            t.numbers_or_empty("success")
                .unwrap()
                .iter()
                .all(|v| v.is_nan())
        );
        assert_eq!(
            t.numbers("nope").unwrap_err().to_string(),
            "m.csv: no column `nope`"
        );
        let bad = table("episode,reward\n1,2\n2,NaN\n");
        assert_eq!(
            bad.numbers("reward").unwrap_err().message,
            "line 3, column 2 (`reward`): `NaN` is not a finite number"
        );
        assert!(bad.numbers("episode").is_ok());
        let mixed = table("success\n1\n\n");
        assert_eq!(mixed.numbers_or_empty("success").unwrap(), [1.0]);
        let e = CsvTable::parse(Path::new("e.csv"), "").unwrap_err();
        assert!(e.message.contains("empty file"), "{e}");
    }

    #[test]
    fn the_tail_is_the_header_the_row_count_and_the_last_row() {
        let dir = std::env::temp_dir().join(format!("slicc-csv-tail-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("m.csv");
        std::fs::write(&p, "a,b\n1,2\n\n3,4\n").unwrap();
        let t = CsvTable::read_tail(&p).unwrap();
        assert_eq!((t.header.len(), t.rows), (2, 2));
        assert_eq!(
            t.last.unwrap(),
            CsvRow {
                line: 4,
                fields: vec!["3".into(), "4".into()]
            }
        );
        std::fs::write(&p, "").unwrap();
        assert!(CsvTable::read_tail(&p).is_err());
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn whole_rows_are_checked_up_to_the_count_a_checkpoint_needs() {
        let t = table("a,b\n1,2\n3,\n5,1e400\n6");
        t.check_whole(2).unwrap();
        let e = t.check_whole(3).unwrap_err().message;
        assert!(e.starts_with("line 4 is damaged (`5,1e400`"), "{e}");
        let torn = table("a,b\n1,2\n6");
        assert!(
            torn.check_whole(2)
                .unwrap_err()
                .message
                .contains("1 fields")
        );
        // timing.csv's `kernels` column holds a path's name, and only there.
        let timing = table("episode,kernels\n1,avx2\n2,\n3,portable\n4,sse");
        timing.check_whole(3).unwrap();
        assert!(timing.check_whole(4).is_err());
        assert!(table("a,b\n1,avx2").check_whole(1).is_err());
    }
}
