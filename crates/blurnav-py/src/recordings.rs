//! Recordings: `read`, the streaming `Reader`, `write`, the streaming
//! `Writer`, `info` and the format table, over blurnav-io.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use std::collections::VecDeque;

use blurnav_core::{EventBuffer, EventSlice};
use blurnav_focus::{SlicerConfig, Window, WindowHandler, WindowOrigin, WindowSlicer};
use blurnav_io::{
    Aedat4Compression, DEFAULT_BATCH_EVENTS, EventReader, EventWriter, FORMATS, Format, Metadata,
    OpenOptions, PackedEvent, RecordingStats, StatsAccumulator, WriteOptions,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::OrRaise;
use crate::events::{self, NegativeTime};
use crate::runtime::Interrupts;

fn parse_format(format: Option<&str>) -> PyResult<Option<Format>> {
    format.map(str::parse::<Format>).transpose().or_raise()
}

/// The open options of the Python keywords.
fn open_options(
    format: Option<&str>,
    resolution: Option<(u32, u32)>,
    t_start_us: Option<i64>,
    t_end_us: Option<i64>,
    batch_events: Option<usize>,
) -> PyResult<OpenOptions> {
    let mut o = OpenOptions::new();
    if let Some(f) = parse_format(format)? {
        o.format(f);
    }
    if let Some((w, h)) = resolution {
        o.resolution(w, h);
    }
    if t_start_us.is_some() || t_end_us.is_some() {
        let (t0, t1) = (t_start_us.unwrap_or(i64::MIN), t_end_us.unwrap_or(i64::MAX));
        if t1 < t0 {
            return Err(PyValueError::new_err(format!(
                "t_end_us ({t1}) is before t_start_us ({t0})"
            )));
        }
        o.time_window_us(t0, t1);
    }
    if let Some(n) = batch_events {
        if n == 0 {
            return Err(PyValueError::new_err(
                "batch_events must be at least 1, got 0",
            ));
        }
        o.batch_events(n);
    }
    Ok(o)
}

/// The header's facts as a dict (the Python layer makes a `Metadata`).
fn metadata_dict<'py>(py: Python<'py>, m: &Metadata) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("format", m.format.name())?;
    d.set_item("width", m.width)?;
    d.set_item("height", m.height)?;
    d.set_item("camera", &m.camera)?;
    d.set_item("camera_model", &m.camera_model)?;
    d.set_item("camera_serial", &m.camera_serial)?;
    d.set_item("start_time_us", m.start_time_us)?;
    d.set_item("event_count", m.event_count)?;
    d.set_item("header", m.header.clone())?;
    Ok(d)
}

/// How many events to make room for at first when reading `reader`
/// whole: the header's count where it states one, else a guess from the
/// file's size. A guess too high costs address space only (the spare room
/// is given back untouched); one too low, a few remaps as the array grows.
fn capacity_guess(reader: &EventReader, file_bytes: u64, windowed: bool) -> usize {
    // Largest first allocation, events (1.7 GB): beyond it the array grows
    // as it fills, so a huge file never asks for more than exists.
    const MAX_FIRST: u64 = 1 << 27;
    let meta = reader.metadata();
    if let (Some(n), false) = (meta.event_count, windowed) {
        // One more than the count: an array filled exactly would be grown
        // (a remap that costs the huge pages) just to find the end.
        return (n + 1).min(MAX_FIRST) as usize;
    }
    // Typical bytes per event of each format's files.
    let bytes_per_event = match meta.format {
        Format::Evt21 => 1,
        Format::Evt3 | Format::Aedat4 => 2,
        Format::Evt2 | Format::Hdf5 => 4,
        Format::Dat | Format::Aedat2 | Format::Aedat3 | Format::Npy => 8,
        Format::Text | Format::Csv => 16,
    };
    (file_bytes / bytes_per_event).clamp(reader.batch_events() as u64, MAX_FIRST) as usize
}

/// Decode the rest of `reader` into an event array Rust fills in place,
/// the GIL released while decoding, Ctrl-C checked between batches.
fn read_array<'py>(
    py: Python<'py>,
    reader: &mut EventReader,
    capacity: usize,
    first_index: u64,
) -> PyResult<Bound<'py, PyAny>> {
    let mut out = events::ArrayBuilder::with_capacity(py, capacity)?;
    loop {
        let mut at_end = false;
        out.fill(|records, len| {
            py.detach(|| {
                let (n, end) = fill_fresh(reader, &mut records[len..], first_index + len as u64)?;
                at_end = end;
                Ok(len + n)
            })
        })?;
        if at_end {
            return out.finish();
        }
        out.grow()?;
    }
}

/// Bytes the populating thread asks the kernel for at a time: many pages
/// per call, yet few enough that it stops soon after the decoder is done.
#[cfg(target_os = "linux")]
const POPULATE_CHUNK_BYTES: usize = 8 << 20;

/// [`fill_records`] into memory never written before (a new whole-file
/// array). The first write to each page costs a fault in which the kernel
/// zeroes it, work the decoder would otherwise do between its batches; so
/// while the decoder fills the array from the front, a scoped thread has
/// the kernel fault in the pages ahead, and the zeroing runs on another
/// core. Where that
/// cannot be done (not Linux, no second thread) the decoder takes the
/// faults itself.
fn fill_fresh(
    reader: &mut EventReader,
    records: &mut [PackedEvent],
    first_index: u64,
) -> PyResult<(usize, bool)> {
    #[cfg(target_os = "linux")]
    {
        use std::sync::atomic::{AtomicBool, Ordering};
        let done = AtomicBool::new(false);
        let region = (
            records.as_mut_ptr() as usize,
            std::mem::size_of_val(records),
        );
        std::thread::scope(|s| {
            // A thread that cannot start only loses the head start.
            let _ = std::thread::Builder::new().spawn_scoped(s, || populate(region, &done));
            let filled = fill_records(reader, records, first_index);
            done.store(true, Ordering::Relaxed);
            filled
        })
    }
    #[cfg(not(target_os = "linux"))]
    fill_records(reader, records, first_index)
}

/// Fault in the whole pages of `(address, bytes)` as writable, a chunk
/// at a time, until `done`; stops at the first refusal (a kernel before
/// 5.14 has no `MADV_POPULATE_WRITE`). The crate's one `unsafe`: two libc
/// calls that no maintained crate wraps safely (rustix's `madvise` is
/// `unsafe` too).
#[cfg(target_os = "linux")]
#[allow(unsafe_code)]
fn populate((address, bytes): (usize, usize), done: &std::sync::atomic::AtomicBool) {
    // SAFETY: sysconf has no preconditions.
    let page = match usize::try_from(unsafe { libc::sysconf(libc::_SC_PAGESIZE) }) {
        Ok(p) if p.is_power_of_two() => p,
        _ => return,
    };
    let mut at = address.next_multiple_of(page);
    let end = (address + bytes) & !(page - 1);
    while at < end && !done.load(std::sync::atomic::Ordering::Relaxed) {
        let n = (end - at).min(POPULATE_CHUNK_BYTES);
        // SAFETY: `at..at + n` is whole pages inside the array being
        // filled. MADV_POPULATE_WRITE only faults pages in (a page already
        // present is left as it is, a fresh one is zero either way): it
        // neither reads nor changes a byte the decoder writes.
        if unsafe { libc::madvise(at as *mut libc::c_void, n, libc::MADV_POPULATE_WRITE) } != 0 {
            return;
        }
        at += n;
    }
}

/// Fill `records` from the front with the reader's next events, a batch
/// at a time (Ctrl-C checked between batches), each batch checked for
/// negative times; `first_index` is the event index of `records[0]`.
/// Returns how many were written and whether the recording ended first.
fn fill_records(
    reader: &mut EventReader,
    records: &mut [PackedEvent],
    first_index: u64,
) -> PyResult<(usize, bool)> {
    let batch = reader.batch_events();
    let mut irq = Interrupts::new();
    let mut len = 0;
    while len < records.len() {
        let end = records.len().min(len + batch);
        let n = reader.next_packed(&mut records[len..end]).or_raise()?;
        // The check reads every record just written a second time: skipped
        // where the reader knows there is no negative time.
        if !reader.times_known_nonnegative() {
            events::check_packed_times(&records[len..len + n], first_index + len as u64)
                .map_err(NegativeTime::into_err)?;
        }
        len += n;
        if n == 0 {
            return Ok((len, true));
        }
        irq.check()?;
    }
    Ok((len, false))
}

/// Read a whole recording into one event array; returns `(events,
/// metadata)` with the metadata as a dict.
#[pyfunction]
#[pyo3(signature = (path, format=None, *, resolution=None, t_start_us=None, t_end_us=None))]
pub(crate) fn read<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: Option<&str>,
    resolution: Option<(u32, u32)>,
    t_start_us: Option<i64>,
    t_end_us: Option<i64>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let options = open_options(format, resolution, t_start_us, t_end_us, None)?;
    let windowed = t_start_us.is_some() || t_end_us.is_some();
    let (mut reader, file_bytes) = py
        .detach(|| -> Result<_, blurnav_io::IoError> {
            let reader = options.open(&path)?;
            let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
            Ok((reader, bytes))
        })
        .or_raise()?;
    let capacity = capacity_guess(&reader, file_bytes, windowed);
    let events = read_array(py, &mut reader, capacity, 0)?;
    Ok((events, metadata_dict(py, reader.metadata())?))
}

/// A recording opened for streaming: iterate to get its events batch by
/// batch, each batch a new event array, or window by window.
#[pyclass(module = "blurnav._blurnav")]
pub(crate) struct Reader {
    /// `None` once closed. (A `Mutex` only because Python classes must be
    /// `Sync` and decoders are merely `Send`; every method has `&mut self`,
    /// so it is never contended: `get_mut` needs no lock.)
    reader: Mutex<Option<EventReader>>,
    path: PathBuf,
    meta: Metadata,
    batch: EventBuffer,
    /// Events handed out so far (indices in error messages).
    delivered: u64,
    /// Window mode: the slicer and the windows it closed.
    windows: Option<Windows>,
}

/// Fixed time windows over the stream: perception's slicer, with a
/// handler that keeps each window's events.
struct Windows {
    slicer: WindowSlicer,
    collector: WindowCollector,
    at_end: bool,
}

/// Collects the events of each window the slicer closes.
#[derive(Default)]
struct WindowCollector {
    filling: EventBuffer,
    closed: VecDeque<(Window, EventBuffer)>,
}

impl WindowHandler for WindowCollector {
    fn window_events(&mut self, events: EventSlice<'_>) {
        let f = &mut self.filling;
        f.t_us.extend_from_slice(events.t_us);
        f.x.extend_from_slice(events.x);
        f.y.extend_from_slice(events.y);
        f.on.extend_from_slice(events.on);
    }

    fn window_closed(&mut self, window: &Window) {
        let events = std::mem::take(&mut self.filling);
        self.closed.push_back((*window, events));
    }
}

impl Windows {
    /// Windows of `window_us` on the recording's sensor (any u16
    /// coordinate when the header gives no size), from the clock's
    /// multiples or from the first event.
    fn new(window_us: i64, origin: &str, meta: &Metadata) -> PyResult<Self> {
        let config = SlicerConfig {
            window_us,
            ..SlicerConfig::default()
        };
        let (w, h) = meta.resolution().unwrap_or((1 << 16, 1 << 16));
        let slicer = WindowSlicer::new(&config, w, h).or_raise()?;
        let slicer = match origin {
            "clock" => slicer.with_origin(WindowOrigin::Clock),
            "first-event" => slicer.with_origin(WindowOrigin::FirstEvent),
            other => {
                return Err(PyValueError::new_err(format!(
                    "window_origin: expected \"clock\" or \"first-event\", got {other:?}"
                )));
            }
        };
        Ok(Self {
            slicer,
            collector: WindowCollector::default(),
            at_end: false,
        })
    }

    /// The next closed window, reading batches until one closes.
    fn next(
        &mut self,
        reader: &mut EventReader,
        batch: &mut EventBuffer,
    ) -> PyResult<Option<(Window, EventBuffer)>> {
        loop {
            if let Some(w) = self.collector.closed.pop_front() {
                return Ok(Some(w));
            }
            if self.at_end {
                return Ok(None);
            }
            if reader.next_batch(batch).or_raise()? {
                self.slicer
                    .push(batch.as_slice(), &mut self.collector)
                    .map_err(|e| {
                        PyValueError::new_err(format!("{}: {e}", reader.path().display()))
                    })?;
            } else {
                self.slicer.flush(&mut self.collector);
                self.at_end = true;
            }
        }
    }
}

/// The value behind a `Mutex` held only for `Sync` (see [`Reader`]).
fn exclusive<T>(m: &mut Mutex<T>) -> &mut T {
    m.get_mut().unwrap_or_else(|p| p.into_inner())
}

impl Reader {
    fn not_windowed(&self, what: &str) -> PyResult<()> {
        match self.windows {
            Some(_) => Err(PyValueError::new_err(format!(
                "{what}: this reader yields windows (opened with window_us); use next_window"
            ))),
            None => Ok(()),
        }
    }

    fn reader(&mut self) -> PyResult<&mut EventReader> {
        let path = &self.path;
        exclusive(&mut self.reader).as_mut().ok_or_else(|| {
            PyValueError::new_err(format!("{}: the reader is closed", path.display()))
        })
    }
}

#[pymethods]
impl Reader {
    /// Open `path` (the Python `blurnav.open` documents the keywords).
    #[new]
    #[pyo3(signature = (path, format=None, *, resolution=None, t_start_us=None, t_end_us=None, batch_events=None, window_us=None, window_origin="clock"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        path: PathBuf,
        format: Option<&str>,
        resolution: Option<(u32, u32)>,
        t_start_us: Option<i64>,
        t_end_us: Option<i64>,
        batch_events: Option<usize>,
        window_us: Option<i64>,
        window_origin: &str,
    ) -> PyResult<Self> {
        let options = open_options(format, resolution, t_start_us, t_end_us, batch_events)?;
        let reader = py.detach(|| options.open(&path)).or_raise()?;
        let meta = reader.metadata().clone();
        let windows = window_us
            .map(|w| Windows::new(w, window_origin, &meta))
            .transpose()?;
        Ok(Self {
            meta,
            batch: EventBuffer::with_capacity(reader.batch_events()),
            reader: Mutex::new(Some(reader)),
            path,
            delivered: 0,
            windows,
        })
    }

    /// Window mode (`window_us` given): the next window as `(t_start_us,
    /// t_end_us, events)`, or `None` at the end. Every window is closed in
    /// turn, empty ones too (up to the slicer's quiet limit; longer quiet
    /// gaps are skipped).
    fn next_window<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<Option<(i64, i64, Bound<'py, PyAny>)>> {
        let first = self.delivered;
        let Some(windows) = self.windows.as_mut() else {
            return Err(PyValueError::new_err(
                "next_window needs a reader opened with window_us",
            ));
        };
        let Some(reader) = exclusive(&mut self.reader).as_mut() else {
            return Ok(None);
        };
        let batch = &mut self.batch;
        let window = py.detach(|| -> PyResult<_> {
            let Some((w, events)) = windows.next(reader, batch)? else {
                return Ok(None);
            };
            let mut records = Vec::with_capacity(events.len());
            events::append_records(&events, &mut records, first).map_err(NegativeTime::into_err)?;
            Ok(Some((w, records)))
        })?;
        let Some((w, records)) = window else {
            return Ok(None);
        };
        self.delivered += records.len() as u64;
        Ok(Some((
            w.t_start_us,
            w.t_end_us,
            events::records_to_array(py, records)?,
        )))
    }

    /// The window length in window mode, µs (`None` in batch mode).
    #[getter]
    fn window_us(&self) -> Option<i64> {
        self.windows.as_ref().map(|w| w.slicer.window_us())
    }

    /// The header's facts, as a dict.
    #[getter]
    fn metadata<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        metadata_dict(py, &self.meta)
    }

    /// The file being read.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Events per batch.
    #[getter]
    fn batch_events(&mut self) -> PyResult<usize> {
        Ok(self.reader()?.batch_events())
    }

    /// Whether the file indexes time, so that `seek` works (AEDAT4 with a
    /// data table).
    #[getter]
    fn has_time_index(&mut self) -> PyResult<bool> {
        Ok(self.reader()?.has_time_index())
    }

    /// Continue at the first event with `t >= t_us`, through the file's
    /// time index. Raises `io.UnsupportedOperation` for files without one
    /// (open with `t_start_us` instead, which scans).
    fn seek(&mut self, py: Python<'_>, t_us: i64) -> PyResult<()> {
        let reader = self.reader()?;
        py.detach(|| reader.seek_to_time_us(t_us)).or_raise()?;
        if let Some(w) = self.windows.as_mut() {
            // The stream starts again at the seek target.
            w.slicer.reset();
            w.collector = WindowCollector::default();
            w.at_end = false;
        }
        Ok(())
    }

    /// The next batch, or `None` at the end: a new array of up to
    /// `batch_events` events, which Rust's decoder writes straight into.
    fn next_batch<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.not_windowed("next_batch")?;
        let first = self.delivered;
        let Some(reader) = exclusive(&mut self.reader).as_mut() else {
            return Ok(None);
        };
        let mut out = events::ArrayBuilder::with_capacity(py, reader.batch_events())?;
        let mut n = 0;
        out.fill(|records, _| {
            py.detach(|| {
                n = reader.next_packed(records).or_raise()?;
                if !reader.times_known_nonnegative() {
                    events::check_packed_times(&records[..n], first)
                        .map_err(NegativeTime::into_err)?;
                }
                Ok(n)
            })
        })?;
        if n == 0 {
            return Ok(None);
        }
        self.delivered += n as u64;
        out.finish().map(Some)
    }

    /// Fill the caller's event array `out` from the front with the next
    /// events, written by Rust straight into its memory; returns how many
    /// (fewer than `len(out)` only at the end of the recording: 0 from
    /// then on).
    fn read_into(&mut self, py: Python<'_>, out: &Bound<'_, PyAny>) -> PyResult<usize> {
        self.not_windowed("read_into")?;
        let bytes = events::caller_buffer(out)?;
        let first = self.delivered;
        let reader = self.reader()?;
        let n = events::fill_caller_buffer(&bytes, |records| {
            py.detach(|| fill_records(reader, records, first).map(|(n, _)| n))
        })?;
        self.delivered += n as u64;
        Ok(n)
    }

    /// Everything not read yet, as one event array.
    fn read_all<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.not_windowed("read_all")?;
        let first = self.delivered;
        let capacity = self.reader()?.batch_events();
        let reader = self.reader()?;
        let events = read_array(py, reader, capacity, first)?;
        self.delivered += events.len()? as u64;
        Ok(events)
    }

    /// Close the file; later reads raise `ValueError`, iteration ends.
    fn close(&mut self) {
        *exclusive(&mut self.reader) = None;
    }

    /// True once closed.
    #[getter]
    fn closed(&mut self) -> bool {
        exclusive(&mut self.reader).is_none()
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.next_batch(py)
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&mut self, _args: &Bound<'_, pyo3::types::PyTuple>) -> bool {
        self.close();
        false
    }

    fn __repr__(&mut self) -> String {
        let state = if self.closed() { "closed" } else { "open" };
        format!(
            "Reader({:?}, format={:?}, {state})",
            self.path.display().to_string(),
            self.meta.format.name(),
        )
    }
}

/// The write options of the Python keywords.
fn write_options(
    format: Option<&str>,
    resolution: Option<(u32, u32)>,
    compression: Option<&str>,
    camera: Option<String>,
) -> PyResult<WriteOptions> {
    let meta = Metadata {
        camera,
        ..Metadata::default()
    };
    let mut o = WriteOptions::new();
    o.metadata(&meta);
    if let Some(f) = parse_format(format)? {
        o.format(f);
    }
    if let Some((w, h)) = resolution {
        o.resolution(w, h);
    }
    if let Some(c) = compression {
        o.compression(c.parse::<Aedat4Compression>().or_raise()?);
    }
    Ok(o)
}

/// Write an event array to `path`, in the format its extension names
/// unless `format` is given.
#[pyfunction]
#[pyo3(signature = (path, events, *, resolution=None, format=None, compression=None, camera=None))]
pub(crate) fn write(
    py: Python<'_>,
    path: PathBuf,
    events: &Bound<'_, PyAny>,
    resolution: Option<(u32, u32)>,
    format: Option<&str>,
    compression: Option<&str>,
    camera: Option<String>,
) -> PyResult<()> {
    let options = write_options(format, resolution, compression, camera)?;
    let events = events::from_array(events)?;
    py.detach(|| options.write_all(&path, &events)).or_raise()
}

/// A recording being written batch by batch.
#[pyclass(module = "blurnav._blurnav")]
pub(crate) struct Writer {
    /// `None` once closed (a `Mutex` for the reason [`Reader`] gives).
    writer: Mutex<Option<EventWriter>>,
    path: PathBuf,
    format: Format,
    written: u64,
}

#[pymethods]
impl Writer {
    /// Create `path` (the Python `blurnav.create` documents the keywords).
    #[new]
    #[pyo3(signature = (path, *, resolution=None, format=None, compression=None, camera=None))]
    fn new(
        py: Python<'_>,
        path: PathBuf,
        resolution: Option<(u32, u32)>,
        format: Option<&str>,
        compression: Option<&str>,
        camera: Option<String>,
    ) -> PyResult<Self> {
        let options = write_options(format, resolution, compression, camera)?;
        let writer = py.detach(|| options.create(&path)).or_raise()?;
        Ok(Self {
            format: writer.format(),
            writer: Mutex::new(Some(writer)),
            path,
            written: 0,
        })
    }

    /// Append an event array.
    fn write(&mut self, py: Python<'_>, events: &Bound<'_, PyAny>) -> PyResult<()> {
        let batch = events::from_array(events)?;
        let path = &self.path;
        let writer = exclusive(&mut self.writer)
            .as_mut()
            .ok_or_else(|| closed(path))?;
        py.detach(|| writer.write_batch(&batch)).or_raise()?;
        self.written += batch.len() as u64;
        Ok(())
    }

    /// Finish the file (trailer, index) and close it. Idempotent.
    fn close(&mut self, py: Python<'_>) -> PyResult<()> {
        match exclusive(&mut self.writer).take() {
            Some(w) => py.detach(|| w.finish()).or_raise(),
            None => Ok(()),
        }
    }

    /// The format being written.
    #[getter]
    fn format(&self) -> &'static str {
        self.format.name()
    }

    /// The file being written.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// Events written so far.
    #[getter]
    fn events_written(&self) -> u64 {
        self.written
    }

    /// True once closed.
    #[getter]
    fn closed(&mut self) -> bool {
        exclusive(&mut self.writer).is_none()
    }

    fn __enter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(
        &mut self,
        py: Python<'_>,
        _args: &Bound<'_, pyo3::types::PyTuple>,
    ) -> PyResult<bool> {
        self.close(py)?;
        Ok(false)
    }

    fn __repr__(&mut self) -> String {
        let state = if self.closed() { "closed" } else { "open" };
        format!(
            "Writer({:?}, format={:?}, {} events, {state})",
            self.path.display().to_string(),
            self.format.name(),
            self.written,
        )
    }
}

fn closed(path: &Path) -> PyErr {
    PyValueError::new_err(format!("{}: the writer is closed", path.display()))
}

/// Stream the recording through the statistics: what `blurnav info
/// --json` prints, as a dict.
#[pyfunction]
#[pyo3(signature = (path, format=None, *, resolution=None, peak_bin_us=1000))]
pub(crate) fn info<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: Option<&str>,
    resolution: Option<(u32, u32)>,
    peak_bin_us: i64,
) -> PyResult<Bound<'py, PyDict>> {
    if peak_bin_us < 1 {
        return Err(PyValueError::new_err(format!(
            "peak_bin_us must be at least 1, got {peak_bin_us}"
        )));
    }
    let options = open_options(format, resolution, None, None, None)?;
    let (meta, s) = py.detach(|| -> PyResult<(Metadata, RecordingStats)> {
        let mut reader = options.open(&path).or_raise()?;
        let mut acc = StatsAccumulator::new(peak_bin_us);
        let mut batch = EventBuffer::with_capacity(DEFAULT_BATCH_EVENTS);
        let mut irq = Interrupts::new();
        while reader.next_batch(&mut batch).or_raise()? {
            acc.add(&batch);
            irq.check()?;
        }
        Ok((reader.metadata().clone(), acc.finish()))
    })?;
    let d = PyDict::new(py);
    d.set_item("file", path)?;
    d.set_item("format", meta.format.name())?;
    d.set_item("camera", &meta.camera)?;
    d.set_item("camera_model", &meta.camera_model)?;
    d.set_item("camera_serial", &meta.camera_serial)?;
    d.set_item("resolution", meta.resolution())?;
    d.set_item("start_time_us", meta.start_time_us)?;
    d.set_item("count", s.count)?;
    d.set_item("on_count", s.on_count)?;
    d.set_item("on_share", s.on_share())?;
    d.set_item("t_first_us", s.t_first_us)?;
    d.set_item("t_last_us", s.t_last_us)?;
    d.set_item("t_min_us", s.t_min_us)?;
    d.set_item("t_max_us", s.t_max_us)?;
    d.set_item("x_max", s.x_max)?;
    d.set_item("y_max", s.y_max)?;
    d.set_item("time_sorted", s.time_sorted)?;
    d.set_item("duration_us", s.duration_us())?;
    d.set_item("mean_rate_hz", s.mean_rate_hz())?;
    d.set_item("peak_rate_hz", s.peak_rate_hz)?;
    d.set_item("peak_bin_us", s.peak_bin_us)?;
    Ok(d)
}

/// The format table: one dict per format (name, aliases, extensions,
/// summary, whether this build reads and writes it, the feature it needs).
#[pyfunction]
pub(crate) fn formats(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    FORMATS
        .iter()
        .map(|r| {
            let d = PyDict::new(py);
            d.set_item("name", r.name)?;
            d.set_item("aliases", r.aliases.to_vec())?;
            d.set_item("extensions", r.extensions.to_vec())?;
            d.set_item("summary", r.summary)?;
            d.set_item("read", r.format.is_readable())?;
            d.set_item("write", r.format.is_writable())?;
            d.set_item("feature", r.feature)?;
            Ok(d)
        })
        .collect()
}

/// The AEDAT4 compression names `write(compression=…)` takes.
#[pyfunction]
pub(crate) fn aedat4_compressions() -> Vec<&'static str> {
    Aedat4Compression::ALL
        .map(Aedat4Compression::cli_name)
        .to_vec()
}
