//! # The results directory: rows appended as runs finish, resumed, finished, merged
//!
//! Input: a [`Campaign`], its [`Schema`], an output directory and a [`Shard`]. Output, in
//! that directory:
//! - `results.csv`: the header, then one row per finished run, appended and flushed to the
//!   operating system as each run finishes (a killed sweep loses no row it wrote); at the
//!   end rewritten in run-number order (to a temporary file, then renamed), so the same
//!   campaign gives the same file whatever the job count, shard or cluster;
//! - `results.parquet`: the same rows, written from the CSV rows at the end (also of a
//!   resumed or merged sweep);
//! - `summary.html`: see `summary`;
//! - `sweep.json`: what the directory holds (campaign name, files, hash, shard, run count,
//!   columns); `campaign.toml` and `scenario.toml`: copies of the campaign and its base
//!   scenario, so the directory says how to reproduce it.
//!
//! Resume ([`ResultsDir::open`] with `resume`): the directory must hold the same campaign
//! (hash of the campaign and scenario texts) and shard, and the header must match; a last
//! line cut short by a kill is dropped (truncated away), every complete row is kept, and
//! only the runs not in the file are run. Without `resume`, a directory that already holds
//! results is refused (nothing is overwritten).

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use super::campaign::Campaign;
use super::row::{Row, Schema};
use super::SweepError;

/// `i/n`: the runs whose number is ≡ i (mod n).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// i, 0-based.
    pub index: u64,
    /// n ≥ 1.
    pub count: u64,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("--shard wants i/n with 0 <= i < n (e.g. 0/4), got {s:?}");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// The run numbers of this shard among `total`, ascending.
    pub fn runs(&self, total: u64) -> impl Iterator<Item = u64> {
        (self.index..total).step_by(self.count as usize)
    }

    /// Number of runs of this shard among `total`.
    pub fn len(&self, total: u64) -> u64 {
        if self.index >= total {
            0
        } else {
            (total - self.index).div_ceil(self.count)
        }
    }

    /// True if the shard has no runs among `total`.
    pub fn is_empty(&self, total: u64) -> bool {
        self.len(total) == 0
    }
}

/// File names in a results directory.
pub const RESULTS_CSV: &str = "results.csv";
/// Parquet copy of the rows.
pub const RESULTS_PARQUET: &str = "results.parquet";
/// The summary report.
pub const SUMMARY_HTML: &str = "summary.html";
/// What the directory holds.
pub const MANIFEST: &str = "sweep.json";

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The manifest `sweep.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Format version (1).
    pub format: u32,
    /// `[campaign] name`.
    pub campaign: String,
    /// The campaign file as given.
    pub campaign_file: String,
    /// The base scenario file.
    pub scenario_file: String,
    /// Hash of the campaign and scenario texts (hex).
    pub hash: String,
    /// Runs in the whole campaign.
    pub total_runs: u64,
    /// The shard `[i, n]` this directory holds (`[0, 1]`: all).
    pub shard: [u64; 2],
    /// Runs of the shard.
    pub shard_runs: u64,
    /// The columns of `results.csv`.
    pub columns: Vec<String>,
}

impl Manifest {
    fn of(c: &Campaign, schema: &Schema, shard: Shard) -> Manifest {
        Manifest {
            format: 1,
            campaign: c.name.clone(),
            campaign_file: c.sources.campaign_origin.clone(),
            scenario_file: c.sources.scenario_origin.clone(),
            hash: format!("{:016x}", c.sources.hash()),
            total_runs: c.total(),
            shard: [shard.index, shard.count],
            shard_runs: shard.len(c.total()),
            columns: schema.columns.iter().map(|c| c.name.clone()).collect(),
        }
    }

    /// Reads `dir/sweep.json`.
    pub fn read(dir: &Path) -> Result<Manifest, SweepError> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => SweepError::Mismatch {
                dir: dir.display().to_string(),
                reason: format!("no {MANIFEST}: not the results directory of a sweep"),
            },
            _ => io_err(&path)(e),
        })?;
        serde_json::from_str(&text).map_err(|e| SweepError::Mismatch {
            dir: dir.display().to_string(),
            reason: format!("{MANIFEST} is not a sweep manifest: {e}"),
        })
    }

    fn check(&self, expected: &Manifest, dir: &Path) -> Result<(), SweepError> {
        let mismatch = |reason: String| SweepError::Mismatch {
            dir: dir.display().to_string(),
            reason,
        };
        if self.hash != expected.hash {
            return Err(mismatch(format!(
                "it holds results of another campaign or scenario text ({} from {}, hash {}; \
                 this is {} from {}, hash {}): choose another --out",
                self.campaign,
                self.campaign_file,
                self.hash,
                expected.campaign,
                expected.campaign_file,
                expected.hash
            )));
        }
        if self.columns != expected.columns {
            return Err(mismatch(
                "its columns differ from this build's (a different mission version): choose another --out".into(),
            ));
        }
        Ok(())
    }
}

/// Reads the rows of a results CSV file. `Ok((rows, complete_bytes))`: every complete
/// line's row and the length of the file up to the last complete line.
pub fn read_rows(path: &Path, schema: &Schema) -> Result<(Vec<Row>, u64), SweepError> {
    let mut text = String::new();
    File::open(path)
        .and_then(|mut f| f.read_to_string(&mut text))
        .map_err(io_err(path))?;
    let complete = text.rfind('\n').map_or(0, |i| i + 1);
    let bad = |line: usize, reason: String| SweepError::Results {
        file: path.display().to_string(),
        line,
        reason,
    };
    let mut lines = text[..complete].lines();
    match lines.next() {
        None => return Ok((Vec::new(), 0)),
        Some(h) if h == schema.header() => {}
        Some(_) => {
            return Err(bad(
                1,
                "the header differs from this campaign's columns".into(),
            ))
        }
    }
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.is_empty() {
            continue;
        }
        rows.push(
            schema
                .parse_line(l, i + 2)
                .map_err(|e| bad(e.line, e.reason))?,
        );
    }
    Ok((rows, complete as u64))
}

/// Rows by run number (the first of duplicates kept); `Err(index)` if two rows for the
/// same run differ.
pub fn unique_rows(rows: Vec<Row>) -> Result<BTreeMap<u64, Row>, u64> {
    let mut by_index = BTreeMap::new();
    for r in rows {
        match by_index.get(&r.index()) {
            Some(old) if old != &r => return Err(r.index()),
            Some(_) => {}
            None => {
                by_index.insert(r.index(), r);
            }
        }
    }
    Ok(by_index)
}

/// True if `csv` exists with at least one line after its header (a header alone, left by
/// a sweep stopped before its first row, holds nothing to keep).
fn holds_rows(csv: &Path) -> bool {
    use std::io::BufRead;
    let Ok(f) = File::open(csv) else {
        return false;
    };
    let mut lines = std::io::BufReader::new(f).split(b'\n');
    let _header = lines.next();
    lines.any(|l| l.map_or(true, |l| !l.is_empty()))
}

/// An open results directory.
#[derive(Debug)]
pub struct ResultsDir {
    dir: PathBuf,
    schema: Schema,
    manifest: Manifest,
    shard: Shard,
    total: u64,
    file: File,
    done: std::collections::BTreeSet<u64>,
    resumed_rows: u64,
    dropped_partial: bool,
}

impl ResultsDir {
    /// Opens `dir` for `c`'s shard `shard`: new (refused if it already holds results), or
    /// resumed (see the module header).
    pub fn open(
        dir: &Path,
        c: &Campaign,
        schema: &Schema,
        shard: Shard,
        resume: bool,
    ) -> Result<Self, SweepError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let csv = dir.join(RESULTS_CSV);
        let expected = Manifest::of(c, schema, shard);
        let has_rows = holds_rows(&csv);
        let mut done = std::collections::BTreeSet::new();
        let mut resumed_rows = 0;
        let mut dropped_partial = false;
        let file = if has_rows {
            if !resume {
                return Err(SweepError::Exists {
                    dir: dir.display().to_string(),
                });
            }
            let old = Manifest::read(dir)?;
            old.check(&expected, dir)?;
            if old.shard != expected.shard {
                return Err(SweepError::Mismatch {
                    dir: dir.display().to_string(),
                    reason: format!(
                        "it holds shard {}/{}, not {shard}: resume with the same --shard",
                        old.shard[0], old.shard[1]
                    ),
                });
            }
            let (rows, complete) = read_rows(&csv, schema)?;
            let len = std::fs::metadata(&csv).map_err(io_err(&csv))?.len();
            let mut f = OpenOptions::new()
                .read(true)
                .write(true)
                .open(&csv)
                .map_err(io_err(&csv))?;
            if complete < len {
                // The last line was cut short by a kill: drop it, its run runs again.
                f.set_len(complete).map_err(io_err(&csv))?;
                dropped_partial = true;
            }
            if complete == 0 {
                f.write_all(format!("{}\n", schema.header()).as_bytes())
                    .map_err(io_err(&csv))?;
            }
            f.seek(SeekFrom::End(0)).map_err(io_err(&csv))?;
            for r in &rows {
                let i = r.index();
                if i >= c.total() || i % shard.count != shard.index {
                    return Err(SweepError::Results {
                        file: csv.display().to_string(),
                        line: 0,
                        reason: format!("run {i} is not a run of shard {shard}"),
                    });
                }
                done.insert(i);
            }
            resumed_rows = rows.len() as u64;
            f
        } else {
            let json = serde_json::to_string_pretty(&expected).map_err(|e| SweepError::Io {
                path: dir.join(MANIFEST).display().to_string(),
                source: std::io::Error::other(e),
            })?;
            let path = dir.join(MANIFEST);
            std::fs::write(&path, json + "\n").map_err(io_err(&path))?;
            for (name, text) in [
                ("campaign.toml", &c.sources.campaign_text),
                ("scenario.toml", &c.sources.scenario_text),
            ] {
                let p = dir.join(name);
                std::fs::write(&p, text).map_err(io_err(&p))?;
            }
            let mut f = File::create(&csv).map_err(io_err(&csv))?;
            f.write_all(format!("{}\n", schema.header()).as_bytes())
                .map_err(io_err(&csv))?;
            f
        };
        Ok(ResultsDir {
            dir: dir.to_path_buf(),
            schema: schema.clone(),
            manifest: expected,
            shard,
            total: c.total(),
            file,
            done,
            resumed_rows,
            dropped_partial,
        })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Rows found in the file when resuming.
    pub fn resumed_rows(&self) -> u64 {
        self.resumed_rows
    }

    /// True if resuming dropped a last line cut short.
    pub fn dropped_partial(&self) -> bool {
        self.dropped_partial
    }

    /// Runs of the shard.
    pub fn shard_runs(&self) -> u64 {
        self.shard.len(self.total)
    }

    /// Rows written so far.
    pub fn done(&self) -> u64 {
        self.done.len() as u64
    }

    /// The shard's runs not yet in the file, ascending.
    pub fn pending(&self) -> Vec<u64> {
        self.shard
            .runs(self.total)
            .filter(|i| !self.done.contains(i))
            .collect()
    }

    /// Appends one row (a CSV record without line end, as `Row::to_csv` writes it) and
    /// hands it to the operating system at once. A second row for a run already written is
    /// dropped.
    pub fn append_line(&mut self, line: &str) -> Result<(), SweepError> {
        let csv = self.dir.join(RESULTS_CSV);
        let row = self
            .schema
            .parse_line(line, 0)
            .map_err(|e| SweepError::Results {
                file: "(a run's row)".into(),
                line: 0,
                reason: e.reason,
            })?;
        let i = row.index();
        if i >= self.total || i % self.shard.count != self.shard.index {
            return Err(SweepError::Results {
                file: "(a run's row)".into(),
                line: 0,
                reason: format!("run {i} is not a run of shard {}", self.shard),
            });
        }
        if !self.done.insert(i) {
            return Ok(());
        }
        let mut buf = String::with_capacity(line.len() + 1);
        buf.push_str(line);
        buf.push('\n');
        // One write per row: a kill leaves at most this line cut short.
        self.file.write_all(buf.as_bytes()).map_err(io_err(&csv))
    }

    /// Appends a row.
    pub fn append(&mut self, row: &Row) -> Result<(), SweepError> {
        self.append_line(&row.to_csv())
    }

    /// Rewrites `results.csv` in run order, writes `results.parquet` and `summary.html`.
    pub fn finish(self, c: &Campaign) -> Result<Finished, SweepError> {
        drop(self.file);
        write_outputs(&self.dir, c, &self.schema, &self.manifest)
    }
}

/// What a finished directory holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Finished {
    /// Rows written.
    pub rows: u64,
    /// Runs expected (the shard's, or the whole campaign's for a merge).
    pub expected: u64,
    /// Rows per status, in order of first appearance.
    pub statuses: Vec<(String, u64)>,
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(io_err(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io_err(path))
}

/// Sorted CSV, parquet and summary from the rows in `dir/results.csv`.
fn write_outputs(
    dir: &Path,
    c: &Campaign,
    schema: &Schema,
    manifest: &Manifest,
) -> Result<Finished, SweepError> {
    let csv = dir.join(RESULTS_CSV);
    let (rows, _) = read_rows(&csv, schema)?;
    let rows = unique_rows(rows).map_err(|i| SweepError::Results {
        file: csv.display().to_string(),
        line: 0,
        reason: format!("two different rows for run {i}"),
    })?;
    write_sorted(dir, c, schema, manifest, rows.into_values().collect())
}

fn write_sorted(
    dir: &Path,
    c: &Campaign,
    schema: &Schema,
    manifest: &Manifest,
    rows: Vec<Row>,
) -> Result<Finished, SweepError> {
    let mut text = String::with_capacity(rows.len() * 512 + 1024);
    text.push_str(&schema.header());
    text.push('\n');
    for r in &rows {
        text.push_str(&r.to_csv());
        text.push('\n');
    }
    write_atomic(&dir.join(RESULTS_CSV), text.as_bytes())?;
    let pq = dir.join(RESULTS_PARQUET);
    let bytes = super::parquet_file::to_bytes(schema, &rows).map_err(|e| SweepError::Io {
        path: pq.display().to_string(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&pq, &bytes)?;
    let html = super::summary::render(c, schema, &rows, manifest);
    write_atomic(&dir.join(SUMMARY_HTML), html.as_bytes())?;
    let mut statuses: Vec<(String, u64)> = Vec::new();
    let st = schema.position("status").expect("status column");
    for r in &rows {
        let s = r.0[st].as_text();
        match statuses.iter_mut().find(|(k, _)| *k == s) {
            Some(e) => e.1 += 1,
            None => statuses.push((s, 1)),
        }
    }
    Ok(Finished {
        rows: rows.len() as u64,
        expected: manifest.shard_runs,
        statuses,
    })
}

/// Merges the results directories `dirs` (shards of `c`, or partial runs of it) into
/// `out`: their rows, each run once, in run order, with parquet and summary. Refuses
/// directories of another campaign and two different rows for one run.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    c: &Campaign,
    schema: &Schema,
) -> Result<Finished, SweepError> {
    let expected = Manifest::of(c, schema, Shard::default());
    let mut all = Vec::new();
    for d in dirs {
        Manifest::read(d)?.check(&expected, d)?;
        let (rows, _) = read_rows(&d.join(RESULTS_CSV), schema)?;
        all.extend(rows);
    }
    let rows = unique_rows(all).map_err(|i| SweepError::Mismatch {
        dir: out.display().to_string(),
        reason: format!("the directories hold two different rows for run {i}"),
    })?;
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let csv = out.join(RESULTS_CSV);
    if holds_rows(&csv) && !dirs.iter().any(|d| same_dir(d, out)) {
        return Err(SweepError::Exists {
            dir: out.display().to_string(),
        });
    }
    let json = serde_json::to_string_pretty(&expected).map_err(|e| SweepError::Io {
        path: out.join(MANIFEST).display().to_string(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&out.join(MANIFEST), (json + "\n").as_bytes())?;
    for (name, text) in [
        ("campaign.toml", &c.sources.campaign_text),
        ("scenario.toml", &c.sources.scenario_text),
    ] {
        write_atomic(&out.join(name), text.as_bytes())?;
    }
    write_sorted(out, c, schema, &expected, rows.into_values().collect())
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_runs() {
        let total = 10;
        let mut seen = Vec::new();
        for i in 0..3 {
            let s = Shard { index: i, count: 3 };
            let runs: Vec<u64> = s.runs(total).collect();
            assert_eq!(runs.len() as u64, s.len(total));
            seen.extend(runs);
        }
        seen.sort();
        assert_eq!(seen, (0..total).collect::<Vec<_>>());
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1", "a/b", "0/0"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
