//! `scalars`: a run's scalars (losses, rates, episode returns, validation metrics), each
//! written twice, in lockstep: as a record of a TensorBoard event file
//! (`tb/events.out.tfevents.*`) and as a row of `scalars.csv` (`wall_time,step,tag,value`).
//!
//! TensorBoard's format is a sequence of records — a little-endian u64 length, its masked
//! CRC-32C, the bytes, their masked CRC-32C — each holding an `Event` protocol buffer.
//! The three messages a scalar needs are declared here with `prost`'s derive, so no
//! `protoc` is needed (TensorBoard's `event.proto` and `summary.proto` give the field
//! numbers). [`read_events`] decodes such a file and checks every checksum; a resumed run
//! keeps exactly the records its checkpoint counted ([`ScalarLog::reopen`]).

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, bail};
use prost::Message;

/// `tensorboard/compat/proto/event.proto`'s `Event`, with the two payloads used here.
#[derive(Clone, PartialEq, Message)]
struct Event {
    #[prost(double, tag = "1")]
    wall_time: f64,
    #[prost(int64, tag = "2")]
    step: i64,
    #[prost(string, optional, tag = "3")]
    file_version: Option<String>,
    #[prost(message, optional, tag = "5")]
    summary: Option<Summary>,
}

/// `summary.proto`'s `Summary`.
#[derive(Clone, PartialEq, Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<SummaryValue>,
}

/// `summary.proto`'s `Summary.Value`, a scalar (`simple_value`).
#[derive(Clone, PartialEq, Message)]
struct SummaryValue {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, optional, tag = "2")]
    simple_value: Option<f32>,
}

/// The version TensorBoard expects in a file's first event.
const FILE_VERSION: &str = "brain.Event:2";
/// The directory of the event files inside a run directory.
pub const EVENTS_DIR: &str = "tb";
/// The CSV inside a run directory.
pub const CSV: &str = "scalars.csv";

/// One scalar as written.
#[derive(Clone, Debug, PartialEq)]
pub struct Scalar {
    /// Seconds since the Unix epoch when it was written.
    pub wall_time: f64,
    /// Its step (the run's env steps).
    pub step: i64,
    /// Its name, such as `losses/td_loss`.
    pub tag: String,
    /// Its value (TensorBoard keeps 32 bits).
    pub value: f32,
}

/// TensorBoard's masked CRC-32C (so a CRC stored in data it covers stays unlikely).
fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn write_record(out: &mut impl Write, event: &Event) -> std::io::Result<()> {
    let data = event.encode_to_vec();
    let length = (data.len() as u64).to_le_bytes();
    out.write_all(&length)?;
    out.write_all(&masked_crc(&length).to_le_bytes())?;
    out.write_all(&data)?;
    out.write_all(&masked_crc(&data).to_le_bytes())
}

/// The scalars of the event file at `path`, in the order written.
///
/// # Errors
/// If it cannot be read, a record is truncated, a checksum fails or an event does not
/// decode; each names the file and the record.
pub fn read_events(path: &Path) -> anyhow::Result<Vec<Scalar>> {
    let (scalars, damage) = read_events_to_damage(path)?;
    match damage {
        Some(damage) => Err(damage),
        None => Ok(scalars),
    }
}

/// The scalars of the event file at `path` up to its first damaged record, and that
/// damage if there is one (the tail a full disk or a kill cut short).
///
/// # Errors
/// If the file cannot be read.
fn read_events_to_damage(path: &Path) -> anyhow::Result<(Vec<Scalar>, Option<anyhow::Error>)> {
    let bytes = fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let mut scalars = Vec::new();
    let (mut at, mut record) = (0, 0);
    while at < bytes.len() {
        match read_record(&bytes, at) {
            Ok((event, next)) => {
                for value in event.summary.iter().flat_map(|s| &s.value) {
                    if let Some(simple) = value.simple_value {
                        scalars.push(Scalar {
                            wall_time: event.wall_time,
                            step: event.step,
                            tag: value.tag.clone(),
                            value: simple,
                        });
                    }
                }
                (at, record) = (next, record + 1);
            }
            Err(what) => {
                return Ok((scalars, Some(anyhow::anyhow!("{}: record {record} {what}", path.display()))));
            }
        }
    }
    Ok((scalars, None))
}

/// The event of the record at `at` in `bytes` and where the next record starts, or what
/// is wrong with it.
fn read_record(bytes: &[u8], at: usize) -> Result<(Event, usize), String> {
    let truncated = || "is truncated".to_owned();
    let header = bytes.get(at..at + 12).ok_or_else(truncated)?;
    let (length, length_crc) = header.split_at(8);
    if masked_crc(length) != u32::from_le_bytes(length_crc.try_into().expect("4 bytes")) {
        return Err("has a damaged length".to_owned());
    }
    let length = usize::try_from(u64::from_le_bytes(length.try_into().expect("8 bytes")))
        .map_err(|_| "is too long".to_owned())?;
    let end = (at + 12).checked_add(length).ok_or_else(|| "is too long".to_owned())?;
    let data = bytes.get(at + 12..end).ok_or_else(truncated)?;
    let crc = bytes.get(end..end + 4).ok_or_else(truncated)?;
    if masked_crc(data) != u32::from_le_bytes(crc.try_into().expect("4 bytes")) {
        return Err("fails its checksum".to_owned());
    }
    let event = Event::decode(data).map_err(|e| format!("does not decode: {e}"))?;
    Ok((event, end + 4))
}

/// The event file of the run in `run` (the newest, by name), if it has one.
pub fn event_file(run: &Path) -> Option<PathBuf> {
    let entries = fs::read_dir(run.join(EVENTS_DIR)).ok()?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|entry| entry.path())
        .filter(|path| {
            path.file_name().is_some_and(|n| n.to_string_lossy().starts_with("events.out.tfevents."))
        })
        .collect();
    files.sort();
    files.pop()
}

fn now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

fn private(options: &mut OpenOptions) -> &mut OpenOptions {
    use std::os::unix::fs::OpenOptionsExt;
    options.mode(0o600)
}

/// A run's scalar log, appending to both files.
pub struct ScalarLog {
    events: BufWriter<File>,
    csv: csv::Writer<BufWriter<File>>,
    records: u64,
}

impl ScalarLog {
    /// A new log in the run directory `run`: `tb/` (`rwx------`) with a new event file
    /// named as TensorBoard's writers name theirs, and `scalars.csv`.
    ///
    /// # Errors
    /// If a file cannot be created.
    pub fn create(run: &Path) -> anyhow::Result<Self> {
        Self::open(run, &[])
    }

    /// The log of a resumed run: both files keep exactly their first `keep` scalars (those
    /// written before the checkpoint the run resumes from; later ones come again, so a
    /// damaged record after them is dropped with them).
    ///
    /// # Errors
    /// If the files cannot be read or written, or hold fewer than `keep` whole scalars.
    pub fn reopen(run: &Path, keep: u64) -> anyhow::Result<Self> {
        // Damage after the kept scalars (a record cut short when the disk filled or the
        // process was killed) is in what the resumed run writes again.
        let (mut kept, damage) = match event_file(run) {
            Some(path) => read_events_to_damage(&path)?,
            None => (Vec::new(), None),
        };
        if (kept.len() as u64) < keep {
            if let Some(damage) = damage {
                return Err(damage.context(format!("the checkpoint counted {keep} scalars")));
            }
            bail!("the scalar log has {} scalars, the checkpoint counted {keep}", kept.len());
        }
        kept.truncate(usize::try_from(keep)?);
        Self::open(run, &kept)
    }

    fn open(run: &Path, earlier: &[Scalar]) -> anyhow::Result<Self> {
        let dir = run.join(EVENTS_DIR);
        {
            use std::os::unix::fs::DirBuilderExt;
            fs::DirBuilder::new().recursive(true).mode(0o700).create(&dir)
        }
        .with_context(|| format!("creating {}", dir.display()))?;
        let host = fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
        let host: String = host.trim().chars().filter(|c| c.is_ascii_alphanumeric() || *c == '-').collect();
        let path = event_file(run).unwrap_or_else(|| {
            dir.join(format!(
                "events.out.tfevents.{}.{}",
                now() as u64,
                if host.is_empty() { "host" } else { &host }
            ))
        });
        let file = private(OpenOptions::new().write(true).create(true).truncate(true))
            .open(&path)
            .with_context(|| format!("creating {}", path.display()))?;
        let mut events = BufWriter::new(file);
        write_record(
            &mut events,
            &Event { wall_time: now(), file_version: Some(FILE_VERSION.to_owned()), ..Event::default() },
        )?;
        let csv_path = run.join(CSV);
        let file = private(OpenOptions::new().write(true).create(true).truncate(true))
            .open(&csv_path)
            .with_context(|| format!("creating {}", csv_path.display()))?;
        let mut csv = csv::Writer::from_writer(BufWriter::new(file));
        csv.write_record(["wall_time", "step", "tag", "value"])?;
        let mut log = Self { events, csv, records: 0 };
        for scalar in earlier {
            log.write(scalar)?;
        }
        log.flush()?;
        Ok(log)
    }

    /// Adds `value` as `tag` at `step`.
    ///
    /// # Errors
    /// If a file cannot be written.
    pub fn add(&mut self, tag: &str, step: u64, value: f64) -> anyhow::Result<()> {
        let step = i64::try_from(step).unwrap_or(i64::MAX);
        // TensorBoard keeps scalars as 32-bit floats; the CSV says what the event file does.
        self.write(&Scalar { wall_time: now(), step, tag: tag.to_owned(), value: value as f32 })
    }

    fn write(&mut self, scalar: &Scalar) -> anyhow::Result<()> {
        let value = SummaryValue { tag: scalar.tag.clone(), simple_value: Some(scalar.value) };
        let event = Event {
            wall_time: scalar.wall_time,
            step: scalar.step,
            summary: Some(Summary { value: vec![value] }),
            ..Event::default()
        };
        write_record(&mut self.events, &event)?;
        self.csv.write_record([
            format!("{:.3}", scalar.wall_time),
            scalar.step.to_string(),
            scalar.tag.clone(),
            scalar.value.to_string(),
        ])?;
        self.records += 1;
        Ok(())
    }

    /// Scalars written so far (those kept from before a resume included).
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Writes out what is buffered, so every scalar added so far is on disk.
    ///
    /// # Errors
    /// If a file cannot be written.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.events.flush()?;
        self.csv.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv_rows(run: &Path) -> Vec<(i64, String, f32)> {
        let mut reader = csv::Reader::from_path(run.join(CSV)).unwrap();
        reader
            .records()
            .map(|r| {
                let r = r.unwrap();
                (r[1].parse().unwrap(), r[2].to_owned(), r[3].parse().unwrap())
            })
            .collect()
    }

    #[test]
    fn scalars_round_trip_and_the_csv_says_the_same() {
        let dir = tempfile::tempdir().unwrap();
        let mut log = ScalarLog::create(dir.path()).unwrap();
        log.add("losses/td_loss", 10, 0.25).unwrap();
        log.add("charts/episodic_return", 12, -200.0).unwrap();
        log.add("charts/epsilon", u64::MAX, 1e-3).unwrap();
        log.flush().unwrap();
        let scalars = read_events(&event_file(dir.path()).unwrap()).unwrap();
        let read: Vec<(i64, String, f32)> =
            scalars.iter().map(|s| (s.step, s.tag.clone(), s.value)).collect();
        let expected = vec![
            (10, "losses/td_loss".to_owned(), 0.25),
            (12, "charts/episodic_return".to_owned(), -200.0),
            (i64::MAX, "charts/epsilon".to_owned(), 1e-3),
        ];
        assert_eq!(read, expected);
        assert_eq!(csv_rows(dir.path()), expected);
    }

    #[test]
    fn a_resumed_log_keeps_what_its_checkpoint_counted_and_damage_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let mut log = ScalarLog::create(dir.path()).unwrap();
        for step in 0..5 {
            log.add("charts/SPS", step, step as f64).unwrap();
        }
        drop(log);
        let mut log = ScalarLog::reopen(dir.path(), 3).unwrap();
        log.add("charts/SPS", 30, 30.0).unwrap();
        log.flush().unwrap();
        assert_eq!(log.records(), 4);
        let path = event_file(dir.path()).unwrap();
        let steps: Vec<i64> = read_events(&path).unwrap().iter().map(|s| s.step).collect();
        assert_eq!(steps, [0, 1, 2, 30]);
        assert_eq!(csv_rows(dir.path()).iter().map(|r| r.0).collect::<Vec<_>>(), [0, 1, 2, 30]);
        assert!(ScalarLog::reopen(dir.path(), 9).err().unwrap().to_string().contains("has 4 scalars"));
        let mut bytes = fs::read(&path).unwrap();
        let last = bytes.len() - 6;
        bytes[last] ^= 1;
        fs::write(&path, &bytes).unwrap();
        let err = read_events(&path).unwrap_err().to_string();
        assert!(err.contains("record 4 fails its checksum"), "{err}");
        fs::write(&path, &bytes[..bytes.len() - 2]).unwrap();
        assert!(read_events(&path).unwrap_err().to_string().contains("record 4 is truncated"));
        // A run resumed from a checkpoint before the cut record drops it and goes on; one
        // that needs the cut record is refused, naming it.
        let err = ScalarLog::reopen(dir.path(), 4).err().unwrap();
        assert!(format!("{err:#}").contains("record 4 is truncated"), "{err:#}");
        let mut log = ScalarLog::reopen(dir.path(), 3).unwrap();
        log.add("charts/SPS", 40, 40.0).unwrap();
        log.flush().unwrap();
        let steps: Vec<i64> = read_events(&path).unwrap().iter().map(|s| s.step).collect();
        assert_eq!(steps, [0, 1, 2, 40]);
    }
}
