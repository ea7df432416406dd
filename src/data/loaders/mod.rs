//! Readers of the pedestrian-data formats, one file per format, each returning `Vec<Track>`.
//!
//! | format | file | columns | units |
//! |---|---|---|---|
//! | [`Format::AtcRaw`] | ATC day CSV, no header | time, id, x, y, z, v, motion angle, facing | s (unix), mm, mm/s, rad |
//! | [`Format::Atc1Hz`] | ATC 1 Hz hour CSV | time, id, x, y, v, angle | s (unix), m, m/s, rad |
//! | [`Format::Thor`] | THÖR CSV | time, id, x, y, v, angle | s from run start, m |
//! | [`Format::EthUcy`] | ETH/UCY text, tab separated | frame, ped, x, y | frame (25 fps), m |
//! | [`Format::ImplicitOutput`] | Implicit-Crowds output | x0, y0, x1, y1, ... per agent | m, dt = 0.2 s |
//! | [`Format::ImplicitScenario`] | Implicit-Crowds scenario | bounds, agents, boxes | m |
//!
//! Every reader reports the file and the 1-based line of the first problem: an empty file, a
//! cut-off last line, a wrong column count, text in a number field, or a file of another
//! known format (recognised from its first data line, see [`sniff_line`]).

pub mod atc;
pub mod eth_ucy;
pub mod implicit_crowds;
pub mod thor;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{DataError, ReadNotes, Track};

/// The file formats the loaders read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Format {
    /// ATC raw day CSV (8 columns, millimetres).
    AtcRaw,
    /// ATC 1 Hz processed CSV (6 columns, metres, unix time).
    Atc1Hz,
    /// THÖR CSV (6 columns, metres, time from the start of the run).
    Thor,
    /// ETH/UCY 4-column text.
    EthUcy,
    /// Implicit-Crowds output (one line per agent).
    ImplicitOutput,
    /// Implicit-Crowds scenario (bounds, agents, boxes).
    ImplicitScenario,
}

impl Format {
    /// Human-readable name, used in error messages.
    pub fn name(self) -> &'static str {
        match self {
            Format::AtcRaw => "an ATC raw day CSV (8 columns, mm)",
            Format::Atc1Hz => "an ATC 1 Hz CSV (6 columns, m, unix time)",
            Format::Thor => "a THÖR CSV (6 columns, m, time from run start)",
            Format::EthUcy => "an ETH/UCY text file (frame, ped, x, y)",
            Format::ImplicitOutput => "an Implicit-Crowds output file (x0,y0,x1,y1,...)",
            Format::ImplicitScenario => "an Implicit-Crowds scenario file (bounds, agents, boxes)",
        }
    }
}

/// Time stamps above this are unix epochs (ATC); below, seconds from a run start (THÖR).
const UNIX_TIME_MIN: f64 = 1.0e8;

fn all_numbers(fields: &[&str]) -> bool {
    !fields.is_empty() && fields.iter().all(|f| f.trim().parse::<f64>().is_ok())
}

/// The fields of a delimited row: split at commas, or at tabs in a line without a comma.
pub(crate) fn split_fields(line: &str) -> Vec<&str> {
    if line.contains(',') {
        line.split(',').collect()
    } else {
        line.split('\t').collect()
    }
}

/// Recognise the format of a file from one data line, or `None` when it fits none.
///
/// Commas (or, in a line without commas, tabs) with 8 numbers: ATC raw; 6 numbers: ATC 1 Hz
/// when the time is a unix epoch (> 1e8 s), THÖR otherwise; an even number of numbers with a trailing comma (or any other even count):
/// Implicit-Crowds output. Tabs or spaces with 4 numbers: ETH/UCY; spaces with 2 numbers: an
/// Implicit-Crowds scenario's bounds line.
pub fn sniff_line(line: &str) -> Option<Format> {
    let line = line.trim();
    let tabbed = !line.contains(',') && matches!(line.split('\t').count(), 6 | 8);
    if line.contains(',') || tabbed {
        let mut fields: Vec<&str> = split_fields(line);
        let trailing = fields.last().is_some_and(|f| f.trim().is_empty());
        if trailing {
            fields.pop();
        }
        if !all_numbers(&fields) {
            return None;
        }
        return match (fields.len(), trailing) {
            (8, false) => Some(Format::AtcRaw),
            (6, false) => {
                let t: f64 = fields[0].trim().parse().ok()?;
                Some(if t > UNIX_TIME_MIN {
                    Format::Atc1Hz
                } else {
                    Format::Thor
                })
            }
            (n, _) if n >= 2 && n % 2 == 0 => Some(Format::ImplicitOutput),
            _ => None,
        };
    }
    let fields: Vec<&str> = line.split_whitespace().collect();
    if !all_numbers(&fields) {
        return None;
    }
    match fields.len() {
        4 => Some(Format::EthUcy),
        2 => Some(Format::ImplicitScenario),
        _ => None,
    }
}

/// Read a whole text file: a missing file is [`DataError::NotFound`], a FIFO, folder or device
/// is refused before it is opened ([`crate::cache::read_regular`]: a FIFO would block the
/// reader), bytes that are not UTF-8 are [`DataError::OtherFormat`] at the line they are on.
/// A leading byte-order mark (`EF BB BF`, as spreadsheet programs write) is dropped.
pub fn read_text(path: &Path) -> Result<String, DataError> {
    let mut text = read_text_with_bom(path)?;
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

fn read_text_with_bom(path: &Path) -> Result<String, DataError> {
    let bytes = crate::cache::read_regular(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => DataError::NotFound {
            path: path.display().to_string(),
        },
        _ => DataError::Io {
            file: path.display().to_string(),
            message: e.to_string(),
        },
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let line = 1 + bytes[..good].iter().filter(|&&b| b == b'\n').count();
        DataError::OtherFormat {
            file: path.display().to_string(),
            line,
            expected: "a text file",
            found: format!(
                "binary data (not UTF-8 text: byte 0x{:02x} at offset {good})",
                bytes.get(good).copied().unwrap_or(0)
            ),
        }
    })
}

/// The format of a file from its first non-blank line (`None` when unknown or empty).
pub fn sniff(path: &Path) -> Result<Option<Format>, DataError> {
    let text = read_text(path)?;
    Ok(text.lines().find(|l| !l.trim().is_empty()).and_then(sniff_line))
}

/// One non-blank line of a text file.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line<'a> {
    /// 1-based line number.
    pub no: usize,
    /// The text, without the line break (and without a trailing `\r`).
    pub text: &'a str,
    /// True for the last line of a file that ends without a line break.
    pub unterminated: bool,
}

/// The non-blank lines of `text` with their numbers.
pub(crate) fn data_lines(text: &str) -> Vec<Line<'_>> {
    let ends_open = !text.is_empty() && !text.ends_with('\n');
    let all: Vec<&str> = text.lines().collect();
    let n = all.len();
    all.into_iter()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| Line {
            no: i + 1,
            text: l.trim_end_matches('\r'),
            unterminated: ends_open && i + 1 == n,
        })
        .collect()
}

/// Parse one field as a finite number.
pub(crate) fn number(file: &str, line: usize, column: usize, field: &'static str, s: &str) -> Result<f64, DataError> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(DataError::BadNumber {
            file: file.to_string(),
            line,
            column,
            field,
            value: s.trim().to_string(),
        }),
    }
}

/// Fail with [`DataError::OtherFormat`] when `line` is recognisably another format than `want`.
pub(crate) fn check_format(file: &str, line: &Line<'_>, want: Format) -> Result<(), DataError> {
    match sniff_line(line.text) {
        Some(f) if f != want => Err(DataError::OtherFormat {
            file: file.to_string(),
            line: line.no,
            expected: want.name(),
            found: f.name().to_string(),
        }),
        _ => Ok(()),
    }
}

/// Split a delimited row and check its column count.
pub(crate) fn split_row<'a>(
    file: &str,
    line: &Line<'a>,
    fields: Vec<&'a str>,
    expected: usize,
    format: Format,
) -> Result<Vec<&'a str>, DataError> {
    if fields.len() == expected {
        return Ok(fields);
    }
    if fields.len() < expected && line.unterminated {
        return Err(DataError::TruncatedLine {
            file: file.to_string(),
            line: line.no,
            detail: format!("{} of {} fields", fields.len(), expected),
        });
    }
    Err(DataError::WrongColumnCount {
        file: file.to_string(),
        line: line.no,
        expected,
        found: fields.len(),
        format: format.name(),
    })
}

/// One parsed row of a (time, id, x, y) table.
pub(crate) struct Row<'a> {
    pub time: f64,
    pub id: &'a str,
    pub point: crate::Point,
}

/// Group rows into tracks by id (in order of first appearance), each sorted by time (stable),
/// with every row that repeats the one before it exactly (same time and position) dropped;
/// [`Track::read`] counts both.
pub(crate) fn group_tracks(rows: Vec<Row<'_>>) -> Vec<Track> {
    let mut index: HashMap<&str, usize> = HashMap::new();
    let mut tracks: Vec<Track> = Vec::new();
    for r in rows {
        let k = *index.entry(r.id).or_insert_with(|| {
            tracks.push(Track {
                id: r.id.to_string(),
                times: vec![],
                points: vec![],
                read: ReadNotes::default(),
            });
            tracks.len() - 1
        });
        tracks[k].times.push(r.time);
        tracks[k].points.push(r.point);
    }
    for t in &mut tracks {
        if t.times.windows(2).any(|w| w[1] < w[0]) {
            let mut order: Vec<usize> = (0..t.times.len()).collect();
            order.sort_by(|&a, &b| t.times[a].total_cmp(&t.times[b]));
            t.times = order.iter().map(|&i| t.times[i]).collect();
            t.points = order.iter().map(|&i| t.points[i]).collect();
            t.read.resorted = true;
        }
        let n = t.times.len();
        let keep: Vec<bool> = (0..n)
            .map(|i| i == 0 || t.times[i] != t.times[i - 1] || t.points[i] != t.points[i - 1])
            .collect();
        if keep.contains(&false) {
            let mut k = keep.iter();
            t.times.retain(|_| *k.next().unwrap_or(&true));
            let mut k = keep.iter();
            t.points.retain(|_| *k.next().unwrap_or(&true));
            t.read.duplicate_rows = n - t.times.len();
        }
    }
    tracks
}

/// Read the tracks of a delimited `(time, id, x, y, ...)` table: checks the format on the first
/// data line, the column count and every number of every row, then groups the rows by id
/// ([`group_tracks`]).
pub(crate) fn read_tracks<'a>(
    file: &str,
    text: &'a str,
    format: Format,
    columns: &[&'static str],
    split: impl Fn(&'a str) -> Vec<&'a str>,
    // (time, x, y) from the parsed numbers of a row
    pick: impl Fn(&[f64]) -> (f64, f64, f64),
) -> Result<Vec<Track>, DataError> {
    let lines = data_lines(text);
    let Some(first) = lines.first() else {
        return Err(DataError::EmptyFile { file: file.to_string() });
    };
    check_format(file, first, format)?;
    let mut rows = Vec::with_capacity(lines.len());
    let mut vals = vec![0.0; columns.len()];
    for line in &lines {
        let fields = split_row(file, line, split(line.text), columns.len(), format)?;
        for (c, (f, name)) in fields.iter().zip(columns).enumerate() {
            vals[c] = number(file, line.no, c + 1, name, f)?;
        }
        let (time, x, y) = pick(&vals);
        rows.push(Row {
            time,
            id: fields[1].trim(),
            point: [x, y],
        });
    }
    Ok(group_tracks(rows))
}

/// Load one file of a track format (every format but the scenario, which holds no tracks).
pub fn load_file(path: &Path, format: Format) -> Result<Vec<Track>, DataError> {
    match format {
        Format::AtcRaw => atc::load_raw(path),
        Format::Atc1Hz => atc::load_1hz(path),
        Format::Thor => thor::load(path),
        Format::EthUcy => eth_ucy::load(path),
        Format::ImplicitOutput => implicit_crowds::load_output(path, implicit_crowds::DT),
        Format::ImplicitScenario => Err(DataError::OtherFormat {
            file: path.display().to_string(),
            line: 1,
            expected: "a track file",
            found: Format::ImplicitScenario.name().to_string(),
        }),
    }
}

/// The files under `dir`, recursively, following symbolic links (to files and to folders) but
/// never entering a folder twice (loop detection by canonical path) nor listing one file twice
/// (by device and inode, or canonical path off Unix): a link loop `atc/self -> atc` and a
/// folder of links to the same files give each file once, at its first path in sorted order.
pub fn walk_files(dir: &Path) -> Result<Vec<PathBuf>, DataError> {
    use std::collections::HashSet;
    fn io(p: &Path, e: std::io::Error) -> DataError {
        match e.kind() {
            std::io::ErrorKind::NotFound => DataError::NotFound {
                path: p.display().to_string(),
            },
            _ => DataError::Io {
                file: p.display().to_string(),
                message: e.to_string(),
            },
        }
    }
    fn walk(dir: &Path, seen_dirs: &mut HashSet<PathBuf>, out: &mut Vec<PathBuf>) -> Result<(), DataError> {
        let canon = std::fs::canonicalize(dir).map_err(|e| io(dir, e))?;
        if !seen_dirs.insert(canon) {
            return Ok(()); // a link back to a folder already walked
        }
        let rd = std::fs::read_dir(dir).map_err(|e| io(dir, e))?;
        let mut entries: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            match std::fs::metadata(&p) {
                Ok(m) if m.is_dir() => walk(&p, seen_dirs, out)?,
                Ok(_) => out.push(p),
                Err(_) => {} // a dangling link
            }
        }
        Ok(())
    }
    let mut files = Vec::new();
    walk(dir, &mut HashSet::new(), &mut files)?;
    files.sort();
    let mut seen_files = HashSet::new();
    files.retain(|p| seen_files.insert(file_identity(p)));
    Ok(files)
}

#[cfg(unix)]
fn file_identity(p: &Path) -> (u64, u64, PathBuf) {
    use std::os::unix::fs::MetadataExt;
    match std::fs::metadata(p) {
        Ok(m) => (m.dev(), m.ino(), PathBuf::new()),
        Err(_) => (0, 0, p.to_path_buf()),
    }
}

#[cfg(not(unix))]
fn file_identity(p: &Path) -> (u64, u64, PathBuf) {
    (0, 0, std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf()))
}

/// The data files under `dir` (see [`walk_files`]; sorted by path, `.csv`, `.txt` and `.tsv`
/// only) whose first line is one of `accept`. Files of other known formats and files with no
/// number at all (notes) are skipped; a file whose first line has numbers but fits no format
/// is kept (with `accept[0]`) so that loading it reports what is wrong. Loud, never skipped:
/// an empty data file ([`DataError::EmptyFile`]), a header line followed by data of an
/// accepted format ([`DataError::HeaderLine`]), and a data file that is not a regular file (a
/// FIFO: [`DataError::Io`], refused before it is opened).
pub fn find_files(dir: &Path, accept: &[Format]) -> Result<Vec<(PathBuf, Format)>, DataError> {
    Ok(find_files_reporting(dir, accept)?.0)
}

/// A file of a data folder that is not read, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unread {
    /// The file.
    pub path: PathBuf,
    /// Why it is not read.
    pub reason: String,
    /// True for a text file that fits no format at all (a header only, `;` separators, words):
    /// likely data meant to be read, a warning (an error under `strict`). False for what is
    /// plainly something else: notes, images, data of another format or scene.
    pub suspicious: bool,
}

fn format_names(accept: &[Format]) -> String {
    accept.iter().map(|f| f.name()).collect::<Vec<_>>().join(" or ")
}

/// Why a text file whose first data line fits no format is not read (`None`: it is a header
/// line before accepted data, an error).
fn unread_reason(lines: &[Line<'_>], accept: &[Format]) -> (String, bool) {
    let first = lines[0].text;
    let shown: String = first.chars().take(60).collect();
    if let Some(f) = lines.get(1).and_then(|l| sniff_line(l.text)) {
        return (
            format!("a header line, then {} data, not {}", f.name(), format_names(accept)),
            false,
        );
    }
    if lines.len() == 1 {
        return (format!("a single line and no number on it ({shown:?}): no data"), true);
    }
    let by_semicolon: Vec<&str> = first.split(';').collect();
    if by_semicolon.len() > 1 && by_semicolon.iter().all(|f| f.trim().parse::<f64>().is_ok()) {
        return (
            format!(
                "fields separated by ';' on line {} (the formats use ',', tabs or spaces)",
                lines[0].no
            ),
            true,
        );
    }
    (
        format!(
            "no number on its first line ({shown:?}): not {} data",
            format_names(accept)
        ),
        true,
    )
}

/// `files` without the copies: a file with the same bytes as one before it (an exact copy of
/// an hour file beside the original) is left out and listed in `unread` (suspicious, so it is
/// warned about), naming the file it copies; its tracks are read once. Only files whose size
/// another file shares are read to compare.
pub fn drop_copies<T>(files: Vec<(PathBuf, T)>, unread: &mut Vec<Unread>) -> Result<Vec<(PathBuf, T)>, DataError> {
    use std::hash::{Hash, Hasher};
    let size = |p: &Path| std::fs::metadata(p).map(|m| m.len()).ok();
    let mut by_size: HashMap<u64, usize> = HashMap::new();
    for (p, _) in &files {
        if let Some(n) = size(p) {
            *by_size.entry(n).or_default() += 1;
        }
    }
    let mut seen: HashMap<(u64, u64), Vec<PathBuf>> = HashMap::new();
    let mut out = Vec::with_capacity(files.len());
    for (p, f) in files {
        let Some(n) = size(&p).filter(|n| by_size.get(n).is_some_and(|&c| c > 1)) else {
            out.push((p, f));
            continue;
        };
        let text = read_text(&p)?;
        let mut h = std::collections::hash_map::DefaultHasher::new();
        text.hash(&mut h);
        let same = seen.entry((n, h.finish())).or_default();
        match same.iter().find(|o| read_text(o).is_ok_and(|t| t == text)) {
            Some(original) => unread.push(Unread {
                reason: format!(
                    "the same content as {} (a copy): its tracks are read once",
                    original.display()
                ),
                path: p,
                suspicious: true,
            }),
            None => {
                same.push(p.clone());
                out.push((p, f));
            }
        }
    }
    Ok(out)
}

/// The data files of a folder with their formats, and the files not read.
pub type FoundFiles = (Vec<(PathBuf, Format)>, Vec<Unread>);

/// [`find_files`] with every other file under `dir` and why it is not read ([`Unread`]).
pub fn find_files_reporting(dir: &Path, accept: &[Format]) -> Result<FoundFiles, DataError> {
    let (out, mut unread) = scan_files_reporting(dir, accept)?;
    let out = drop_copies(out, &mut unread)?;
    Ok((out, unread))
}

/// [`find_files_reporting`] with the copies still in: for a caller that picks some of the
/// files first and leaves out the copies among those ([`drop_copies`]), so that a copy of a
/// file it does not read never displaces one it does.
pub fn scan_files_reporting(dir: &Path, accept: &[Format]) -> Result<FoundFiles, DataError> {
    if accept.is_empty() {
        return Err(DataError::config("accept", "[]", "need at least one format"));
    }
    let mut out = Vec::new();
    let mut unread = Vec::new();
    for p in walk_files(dir)? {
        let is_text = p
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "csv" | "txt" | "tsv"));
        if !is_text {
            unread.push(Unread {
                path: p,
                reason: "not a .csv, .txt or .tsv file".into(),
                suspicious: false,
            });
            continue;
        }
        let text = read_text(&p)?;
        let lines = data_lines(&text);
        let Some(first) = lines.first() else {
            return Err(DataError::EmptyFile {
                file: p.display().to_string(),
            });
        };
        match sniff_line(first.text) {
            Some(f) if accept.contains(&f) => out.push((p, f)),
            Some(f) => unread.push(Unread {
                path: p,
                reason: format!("{} data, not {}", f.name(), format_names(accept)),
                suspicious: false,
            }),
            None => {
                let fields: Vec<&str> = first.text.split([',', '\t', ' ']).filter(|f| !f.is_empty()).collect();
                if fields.iter().any(|f| f.trim().parse::<f64>().is_ok()) {
                    // Unrecognised but partly numeric: a damaged data file, read so that its
                    // error is reported.
                    let f = if fields.len() == 8 && accept.contains(&Format::AtcRaw) {
                        Format::AtcRaw
                    } else {
                        accept[0]
                    };
                    out.push((p, f));
                } else if let Some(f) = lines
                    .get(1)
                    .and_then(|l| sniff_line(l.text))
                    .filter(|f| accept.contains(f))
                {
                    return Err(DataError::HeaderLine {
                        file: p.display().to_string(),
                        line: first.no,
                        text: first.text.chars().take(80).collect(),
                        format: f.name(),
                    });
                } else {
                    let (reason, suspicious) = unread_reason(&lines, accept);
                    unread.push(Unread {
                        path: p,
                        reason,
                        suspicious,
                    });
                }
            }
        }
    }
    Ok((out, unread))
}

/// Load a file, or every file of an accepted format under a folder.
///
/// A file is read with the format its first line shows if that is accepted, else with
/// `accept[0]` (so that a file of another format gets [`DataError::OtherFormat`]). Tracks of
/// different files stay separate, in file order.
pub fn load_path(path: &Path, accept: &[Format]) -> Result<Vec<Track>, DataError> {
    if !path.exists() {
        return Err(DataError::NotFound {
            path: path.display().to_string(),
        });
    }
    if path.is_dir() {
        let mut out = Vec::new();
        for (p, f) in find_files(path, accept)? {
            out.extend(load_file(&p, f)?);
        }
        return Ok(out);
    }
    let want = accept
        .first()
        .copied()
        .ok_or_else(|| DataError::config("accept", "[]", "need at least one format"))?;
    let f = match sniff(path)? {
        Some(f) if accept.contains(&f) => f,
        _ => want,
    };
    load_file(path, f)
}

#[cfg(test)]
pub(crate) mod test_util {
    use std::path::PathBuf;

    /// A temp folder holding files written by the test.
    pub struct Fixture {
        pub dir: tempfile::TempDir,
    }

    impl Fixture {
        pub fn new() -> Fixture {
            Fixture {
                dir: tempfile::tempdir().expect("temp dir"),
            }
        }

        pub fn file(&self, name: &str, content: &str) -> PathBuf {
            let p = self.dir.path().join(name);
            std::fs::write(&p, content).expect("write fixture");
            p
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::Fixture;
    use super::*;

    #[test]
    fn sniffing() {
        assert_eq!(
            sniff_line("1351040400.9,9551000,-22174,2548,1700,781,1.9,2.0"),
            Some(Format::AtcRaw)
        );
        assert_eq!(
            sniff_line("1351040400.991,9551000,-22.174,2.548,0.781,1.971"),
            Some(Format::Atc1Hz)
        );
        assert_eq!(sniff_line("0.02,32001,3.638,5.071,0.0,0.0"), Some(Format::Thor));
        assert_eq!(sniff_line("780\t1.0\t8.46\t3.59"), Some(Format::EthUcy));
        assert_eq!(sniff_line("-10,3,-9.9,2.98,"), Some(Format::ImplicitOutput));
        assert_eq!(sniff_line("-10,3,-9.9,2.98,-9.8,2.9,"), Some(Format::ImplicitOutput));
        assert_eq!(sniff_line("-10 10"), Some(Format::ImplicitScenario));
        assert_eq!(sniff_line("x_m,y_m"), None);
        assert_eq!(sniff_line("a,b,c"), None);
    }

    #[test]
    fn lines_and_truncation_flag() {
        let l = data_lines("a\n\nb\r\nc");
        assert_eq!(l.iter().map(|l| l.no).collect::<Vec<_>>(), vec![1, 3, 4]);
        assert_eq!(l[1].text, "b");
        assert!(l[2].unterminated && !l[1].unterminated);
        assert!(!data_lines("a\n").last().unwrap().unterminated);
    }

    #[test]
    fn folder_loading_skips_other_files() {
        let fx = Fixture::new();
        fx.file("a.csv", "0.0,1,0.0,0.0,0,0\n0.4,1,1.0,0.0,0,0\n");
        fx.file("b.csv", "0.0,2,5.0,0.0,0,0\n");
        fx.file("header.csv", "x_m,y_m\n1,2\n");
        fx.file("notes.md", "0.0,3,5.0,0.0,0,0\n");
        fx.file("other.csv", "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n");
        let t = load_path(fx.dir.path(), &[Format::Thor]).unwrap();
        assert_eq!(t.iter().map(|t| t.id.as_str()).collect::<Vec<_>>(), vec!["1", "2"]);
        // A damaged data file in a folder is reported, not skipped.
        fx.file("c.csv", "0.0,4,oops,0.0,0,0\n");
        let e = load_path(fx.dir.path(), &[Format::Thor]).unwrap_err();
        assert!(matches!(e, DataError::BadNumber { line: 1, column: 3, .. }), "{e}");
        assert!(matches!(
            load_path(&fx.dir.path().join("nope"), &[Format::Thor]),
            Err(DataError::NotFound { .. })
        ));
    }

    #[test]
    fn every_file_not_read_is_named_with_its_reason() {
        let fx = Fixture::new();
        let good = "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n\
                    1351040401.991,9551000,-22.074,2.548,0.781,1.971\n";
        fx.file("good.csv", good);
        fx.file("semicolon.csv", &good.replace(',', ";"));
        fx.file("header.csv", "time,id,x,y,v,angle\n");
        fx.file("foo.csv", "foo\n");
        fx.file("notes.md", "about the data\n");
        fx.file("eth.txt", "1 2 3.0 4.0\n");
        fx.file("boundary.csv", "x_m,y_m\n1,2\n");
        let accept = [Format::AtcRaw, Format::Atc1Hz];
        let (found, unread) = find_files_reporting(fx.dir.path(), &accept).unwrap();
        assert_eq!(found.len(), 1);
        assert!(found[0].0.ends_with("good.csv"));
        let by_name = |n: &str| {
            unread
                .iter()
                .find(|u| u.path.ends_with(n))
                .unwrap_or_else(|| panic!("{n} not named: {unread:?}"))
        };
        assert_eq!(unread.len(), 6, "{unread:?}");
        for (name, needle, suspicious) in [
            ("semicolon.csv", "separated by ';'", true),
            ("header.csv", "a single line and no number", true),
            ("foo.csv", "a single line and no number on it (\"foo\")", true),
            ("notes.md", "not a .csv, .txt or .tsv file", false),
            ("eth.txt", "an ETH/UCY text file", false),
            (
                "boundary.csv",
                "a header line, then an Implicit-Crowds output file",
                false,
            ),
        ] {
            let u = by_name(name);
            assert!(u.reason.contains(needle), "{name}: {}", u.reason);
            assert_eq!(u.suspicious, suspicious, "{name}");
        }
    }

    #[test]
    fn a_repeated_row_is_dropped_not_its_track_and_resorting_is_noted() {
        let text = "2.0,7,1.0,0.0,0,0\n0.0,7,0.0,0.0,0,0\n0.0,7,0.0,0.0,0,0\n1.0,7,0.5,0.0,0,0\n\
                    0.0,8,3.0,0.0,0,0\n0.5,8,3.5,0.0,0,0\n";
        let t = super::thor::parse("t.csv", text).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[0].times, vec![0.0, 1.0, 2.0]);
        assert_eq!(
            t[0].read,
            ReadNotes {
                duplicate_rows: 1,
                resorted: true
            }
        );
        assert_eq!(t[1].read, ReadNotes::default());
    }

    const THOR_A: &str = "0.0,1,0.0,0.0,0,0\n0.4,1,1.0,0.0,0,0\n";
    const THOR_B: &str = "0.0,2,5.0,0.0,0,0\n";

    #[test]
    fn a_header_line_before_data_is_an_error_naming_the_file() {
        let fx = Fixture::new();
        fx.file("a.csv", THOR_A);
        let h = fx.file("b.csv", &format!("time,id,x,y,v,angle\n{THOR_B}"));
        let e = load_path(fx.dir.path(), &[Format::Thor]).unwrap_err();
        assert!(matches!(&e, DataError::HeaderLine { line: 1, .. }), "{e}");
        assert_eq!(e.file(), Some(h.display().to_string().as_str()));
        assert!(e.to_string().contains("time,id,x,y,v,angle"), "{e}");
    }

    #[test]
    fn an_empty_data_file_in_a_folder_is_an_error_naming_it() {
        let fx = Fixture::new();
        fx.file("a.csv", THOR_A);
        let empty = fx.file("b.csv", "\n  \n");
        let e = load_path(fx.dir.path(), &[Format::Thor]).unwrap_err();
        assert_eq!(
            e,
            DataError::EmptyFile {
                file: empty.display().to_string()
            }
        );
    }

    #[cfg(unix)]
    #[test]
    fn symlink_loops_and_duplicate_links_read_each_file_once() {
        let fx = Fixture::new();
        let sub = fx.dir.path().join("atc");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("a.csv"), THOR_A).unwrap();
        std::fs::write(sub.join("b.csv"), THOR_B).unwrap();
        let plain = load_path(&sub, &[Format::Thor]).unwrap();
        assert_eq!(plain.len(), 2);
        std::os::unix::fs::symlink(&sub, sub.join("self")).unwrap();
        std::os::unix::fs::symlink(sub.join("a.csv"), sub.join("c.csv")).unwrap();
        assert_eq!(load_path(&sub, &[Format::Thor]).unwrap(), plain);
        // A folder of links to files elsewhere (a validation split) is read through them.
        let links = fx.dir.path().join("links");
        std::fs::create_dir(&links).unwrap();
        std::os::unix::fs::symlink(sub.join("b.csv"), links.join("only-b.csv")).unwrap();
        let t = load_path(&links, &[Format::Thor]).unwrap();
        assert_eq!(t.iter().map(|t| t.id.as_str()).collect::<Vec<_>>(), vec!["2"]);
        // And a link to the folder itself from outside.
        std::os::unix::fs::symlink(&sub, fx.dir.path().join("atc-link")).unwrap();
        assert_eq!(
            load_path(&fx.dir.path().join("atc-link"), &[Format::Thor]).unwrap(),
            plain
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_before_it_is_opened() {
        let fx = Fixture::new();
        fx.file("a.csv", THOR_A);
        let fifo = fx.dir.path().join("b.csv");
        let c = std::ffi::CString::new(fifo.display().to_string()).unwrap();
        // SAFETY: mkfifo on a NUL-terminated path; no writer ever opens it, so a reader that
        // opened it would block and hang this test.
        assert_eq!(unsafe { libc_mkfifo(c.as_ptr(), 0o644) }, 0);
        let e = load_path(fx.dir.path(), &[Format::Thor]).unwrap_err();
        assert!(
            matches!(&e, DataError::Io { .. }) && e.to_string().contains("FIFO"),
            "{e}"
        );
        let e = load_path(&fifo, &[Format::Thor]).unwrap_err();
        assert!(e.to_string().contains("FIFO"), "{e}");
    }

    #[cfg(unix)]
    extern "C" {
        #[link_name = "mkfifo"]
        fn libc_mkfifo(path: *const std::ffi::c_char, mode: u32) -> i32;
    }

    #[test]
    fn non_utf8_bytes_are_reported_at_their_line() {
        let fx = Fixture::new();
        let mut bytes = THOR_A.as_bytes().to_vec();
        bytes.extend_from_slice(b"0.8,1,\xff\xfe,0.0,0,0\n");
        let p = fx.dir.path().join("a.csv");
        std::fs::write(&p, &bytes).unwrap();
        let e = read_text(&p).unwrap_err();
        assert_eq!(e.line(), Some(3), "{e}");
        assert!(e.to_string().contains("not UTF-8"), "{e}");
    }

    const HOUR: &str = "1351040400.991,9551000,-22.174,2.548,0.781,1.971\n\
                        1351040401.991,9551000,-22.074,2.548,0.781,1.971\n\
                        1351040401.500,9551001,1.0,2.0,0.5,0.1\n";

    #[test]
    fn tab_separated_and_bom_prefixed_atc_files_are_read_as_the_comma_ones() {
        let fx = Fixture::new();
        let accept = [Format::Atc1Hz, Format::AtcRaw];
        let commas = load_path(&fx.file("commas.csv", HOUR), &accept).unwrap();
        let tabs = load_path(&fx.file("tabs.tsv", &HOUR.replace(',', "\t")), &accept).unwrap();
        let bom = load_path(&fx.file("bom.csv", &format!("\u{feff}{HOUR}")), &accept).unwrap();
        let both = load_path(
            &fx.file("both.csv", &format!("\u{feff}{}", HOUR.replace(',', "\t"))),
            &accept,
        )
        .unwrap();
        assert_eq!(commas.len(), 2);
        for t in [&tabs, &bom, &both] {
            assert_eq!(t, &commas);
        }
        assert_eq!(
            sniff_line(&HOUR.lines().next().unwrap().replace(',', "\t")),
            Some(Format::Atc1Hz)
        );
        assert_eq!(sniff_line("0.02\t32001\t3.6\t5.0\t0.0\t0.0"), Some(Format::Thor));
        // A raw day file with tabs too; the 4-column ETH/UCY lines stay ETH/UCY.
        assert_eq!(
            sniff_line("1351040400.9\t9551000\t-22174\t2548\t1700\t781\t1.9\t2.0"),
            Some(Format::AtcRaw)
        );
        assert_eq!(sniff_line("780\t1.0\t8.46\t3.59"), Some(Format::EthUcy));
        let (found, _) = find_files_reporting(fx.dir.path(), &accept).unwrap();
        assert_eq!(found.len(), 4);
    }

    #[test]
    fn an_exact_copy_of_a_data_file_is_read_once_and_named() {
        let fx = Fixture::new();
        let accept = [Format::Atc1Hz, Format::AtcRaw];
        fx.file("atc-1024-10.csv", HOUR);
        fx.file("zz-copy.csv", HOUR);
        fx.file("atc-1024-11.csv", &HOUR.replace("9551001", "9551002"));
        let (found, unread) = find_files_reporting(fx.dir.path(), &accept).unwrap();
        let names: Vec<_> = found.iter().map(|(p, _)| file_name_of(p)).collect();
        assert_eq!(names, ["atc-1024-10.csv", "atc-1024-11.csv"]);
        assert_eq!(unread.len(), 1, "{unread:?}");
        assert!(unread[0].path.ends_with("zz-copy.csv") && unread[0].suspicious);
        assert!(
            unread[0].reason.contains("the same content as") && unread[0].reason.contains("atc-1024-10.csv"),
            "{}",
            unread[0].reason
        );
        assert_eq!(load_path(fx.dir.path(), &accept).unwrap().len(), 4);
    }

    fn file_name_of(p: &Path) -> String {
        p.file_name().unwrap().to_string_lossy().into_owned()
    }
}
