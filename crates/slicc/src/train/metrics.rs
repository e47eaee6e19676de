//! `metrics.csv`: one row per training episode, deterministic (a pure function of config and
//! seed, so two runs can be compared byte for byte). Wall-clock figures go to `timing.csv`.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// One training episode's record.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EpisodeRecord {
    /// 1-based episode number.
    pub episode: usize,
    /// Environment steps in this episode.
    pub length: usize,
    /// Environment steps since the start of the run.
    pub total_steps: u64,
    /// Gradient steps taken during the episode.
    pub updates: usize,
    /// Summed `r^P`.
    pub reward_p: f64,
    /// Summed `r^I`.
    pub reward_i: f64,
    /// The paper's reported episode reward: `Σ (r^P + r^I)`, or `Σ r^g` for centralized.
    pub reward: f64,
    /// Whether the task reports success (a task of the user's own may not): without, the
    /// success column is written empty.
    pub has_success: bool,
    /// All three success conditions held (the task's own success, for a user's task).
    pub success: bool,
    /// Whether the task reports the transport task's three conditions: without, their
    /// columns are written empty.
    pub has_conditions: bool,
    /// Success condition (1).
    pub kept_formation: bool,
    /// Success condition (2).
    pub reached_target: bool,
    /// Success condition (3).
    pub long_enough: bool,
    /// The object was dropped.
    pub terminated: bool,
    /// Exploration rate used.
    pub epsilon: f64,
    /// Mean TD loss of P's network (SLiCC, independent).
    pub td_loss_p: f64,
    /// Mean TD loss of I's network (SLiCC, independent).
    pub td_loss_i: f64,
    /// Mean TD loss of the centralized network.
    pub td_loss_c: f64,
}

/// The header of `metrics.csv`.
pub const HEADER: &str = "episode,length,total_steps,updates,reward_p,reward_i,reward,success,\
kept_formation,reached_target,long_enough,terminated,epsilon,td_loss_p,td_loss_i,td_loss_c";

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

impl EpisodeRecord {
    /// The CSV line (no newline). Floats print in Rust's shortest round-trip form.
    pub fn csv(&self) -> String {
        let b = |x: bool| if x { "1" } else { "0" };
        let or_empty = |has: bool, x: bool| if has { b(x) } else { "" };
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.episode,
            self.length,
            self.total_steps,
            self.updates,
            num(self.reward_p),
            num(self.reward_i),
            num(self.reward),
            or_empty(self.has_success, self.success),
            or_empty(self.has_conditions, self.kept_formation),
            or_empty(self.has_conditions, self.reached_target),
            or_empty(self.has_conditions, self.long_enough),
            b(self.terminated),
            num(self.epsilon),
            num(self.td_loss_p),
            num(self.td_loss_i),
            num(self.td_loss_c),
        )
    }
}

/// Appends rows to a CSV file with a fixed header.
pub struct CsvAppender {
    out: BufWriter<File>,
    /// The file's place in the run folder, to notice it deleted or replaced.
    path: PathBuf,
}

impl CsvAppender {
    /// Creates `path` with `header`, or, when `keep_rows` is given, keeps the header and the
    /// first `keep_rows` data rows of an existing file (rewritten atomically) and appends after
    /// them: rows past a checkpoint belong to episodes that will be run again.
    pub fn open(path: &Path, header: &str, keep_rows: Option<usize>) -> io::Result<Self> {
        match keep_rows {
            None => crate::fsio::write_atomic(path, format!("{header}\n").as_bytes())?,
            Some(n) => {
                let text = std::fs::read_to_string(path).unwrap_or_default();
                let invalid = |message: String| io::Error::new(io::ErrorKind::InvalidData, message);
                let table = if text.is_empty() && n == 0 {
                    // Missing or empty, and no row is needed: the header alone.
                    super::csv_table::CsvTable::parse(path, header)
                } else {
                    super::csv_table::CsvTable::parse(path, &text)
                }
                .map_err(|_| {
                    invalid(format!(
                        "{}: missing, but the checkpoint has {n} rows",
                        path.display()
                    ))
                })?;
                if table.header.join(",") != header {
                    return Err(invalid(format!(
                        "{}: header `{}` is not `{header}`",
                        path.display(),
                        table.header.join(",")
                    )));
                }
                // Every kept row must be whole: as many fields as the header, each a finite
                // number (NaN, inf and 1e400 are damage) or empty. A damaged row would
                // otherwise survive the resume into the run.
                table.check_whole(n).map_err(|e| {
                    invalid(format!(
                        "{e}; the checkpoint needs its first {n} rows intact"
                    ))
                })?;
                if table.rows.len() < n {
                    return Err(invalid(format!(
                        "{}: has {} rows, the checkpoint needs {n}",
                        path.display(),
                        table.rows.len()
                    )));
                }
                let mut kept = format!("{header}\n");
                for row in table.rows.iter().take(n) {
                    kept.push_str(&row.fields.join(","));
                    kept.push('\n');
                }
                crate::fsio::write_atomic(path, kept.as_bytes())?;
            }
        }
        Ok(Self {
            out: BufWriter::new(Self::open_append(path)?),
            path: path.to_owned(),
        })
    }

    /// Opened to append, and to read back (see [`Self::restore_if_gone`]).
    fn open_append(path: &Path) -> io::Result<File> {
        OpenOptions::new().read(true).append(true).open(path)
    }

    /// Whether the folder's path still names the file this appender writes.
    fn in_place(&self) -> io::Result<bool> {
        let now = match std::fs::metadata(&self.path) {
            Ok(m) => m,
            Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(false),
            Err(e) => return Err(e),
        };
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let ours = self.out.get_ref().metadata()?;
            Ok(now.dev() == ours.dev() && now.ino() == ours.ino())
        }
        #[cfg(not(unix))]
        {
            // Without inode numbers a replaced file is not told apart (a deleted one is).
            let _ = now;
            Ok(true)
        }
    }

    /// Puts the file back when it was deleted or replaced while the run wrote it: every row
    /// this appender wrote is still in its open file, which is read back and written at the
    /// path again (atomically). Returns what happened, for the user; `None` when the file is
    /// in place.
    pub fn restore_if_gone(&mut self) -> io::Result<Option<String>> {
        self.out.flush()?;
        if self.in_place()? {
            return Ok(None);
        }
        let replaced = self.path.exists();
        let mut bytes = Vec::new();
        let mut ours = self.out.get_ref().try_clone()?;
        ours.seek(SeekFrom::Start(0))?;
        ours.read_to_end(&mut bytes)?;
        crate::fsio::write_atomic(&self.path, &bytes)?;
        self.out = BufWriter::new(Self::open_append(&self.path)?);
        let rows = bytes
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            .saturating_sub(1);
        Ok(Some(format!(
            "{} was {} while the run wrote it: written again with its {rows} rows",
            self.path.display(),
            if replaced {
                "replaced by another file"
            } else {
                "deleted"
            }
        )))
    }

    /// Appends one line.
    pub fn row(&mut self, line: &str) -> io::Result<()> {
        self.out.write_all(line.as_bytes())?;
        self.out.write_all(b"\n")
    }

    /// Hands the buffered rows to the OS, so a reader (`tail -f`, a dashboard) sees them.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flushes and syncs to disk (before a checkpoint refers to these rows).
    pub fn sync(&mut self) -> io::Result<()> {
        self.out.flush()?;
        self.out.get_ref().sync_data()
    }
}
