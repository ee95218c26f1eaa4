//! Events as numpy structured arrays, in faery's layout: packed records of
//! 13 bytes, `t` <u8 (µs) at 0, `x` <u2 at 8, `y` <u2 at 10, `on` bool
//! (title `p`) at 12.
//!
//! Out: Rust writes the records into a byte buffer that becomes the numpy
//! array's memory (no copy, no Python object per event). Timestamps are
//! `i64` in Rust and `u64` here, as faery stores them: a negative one is
//! an error naming the event (shift the times first).
//!
//! In: any 1-D structured array with fields `t`, `x`, `y` and `on` or `p`,
//! in any order, with padding, any integer type (and bool for the
//! polarity), either byte order; a missing or mistyped field is a
//! `ValueError` naming it.

use blurnav_core::EventBuffer;
use blurnav_io::PackedEvent;
use numpy::{
    PyArray1, PyArrayDescr, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList};

/// Bytes per event record.
pub(crate) const RECORD_BYTES: usize = PackedEvent::BYTES;

/// The field offsets of the record.
const T_AT: usize = 0;
const X_AT: usize = 8;
const Y_AT: usize = 10;
const ON_AT: usize = 12;

static EVENT_DTYPE: PyOnceLock<Py<PyArrayDescr>> = PyOnceLock::new();

/// `numpy.empty`, looked up once.
static NUMPY_EMPTY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// faery's event dtype, `[('t','<u8'), ('x','<u2'), ('y','<u2'), (('p','on'),'?')]`.
///
/// # Errors
///
/// When numpy cannot build it (not expected).
pub(crate) fn event_dtype(py: Python<'_>) -> PyResult<Bound<'_, PyArrayDescr>> {
    EVENT_DTYPE
        .get_or_try_init(py, || {
            let spec = PyList::new(
                py,
                [
                    ("t", "<u8").into_pyobject(py)?.into_any(),
                    ("x", "<u2").into_pyobject(py)?.into_any(),
                    ("y", "<u2").into_pyobject(py)?.into_any(),
                    (("p", "on"), "?").into_pyobject(py)?.into_any(),
                ],
            )?;
            PyArrayDescr::new(py, spec).map(Bound::unbind)
        })
        .map(|d| d.bind(py).clone())
}

/// A timestamp the numpy layout cannot hold.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NegativeTime {
    /// Index of the event in the array being built.
    pub index: u64,
    /// Its timestamp, µs.
    pub t_us: i64,
}

impl NegativeTime {
    pub(crate) fn into_err(self) -> PyErr {
        PyValueError::new_err(format!(
            "event {}: t = {} µs is negative; the numpy event layout (faery's) stores t as \
             uint64 µs: shift the times (subtract the first timestamp) first",
            self.index, self.t_us
        ))
    }
}

/// One event record, as numpy stores it.
pub(crate) type Record = [u8; RECORD_BYTES];

/// The first negative timestamp of `t_us` as an error; `first_index` is
/// the array index of `t_us[0]`.
fn check_times(t_us: &[i64], first_index: u64) -> Result<(), NegativeTime> {
    // One OR over the batch finds a negative time; the index is looked up
    // only then, so the record loops stay branch-free.
    if t_us.iter().fold(0i64, |acc, &t| acc | t) >= 0 {
        return Ok(());
    }
    let i = t_us.iter().position(|&t| t < 0).unwrap_or(0);
    Err(NegativeTime {
        index: first_index + i as u64,
        t_us: t_us[i],
    })
}

/// Append `events` as records to `out`; `first_index` is the index the
/// first of them gets in the array (for the error).
///
/// # Errors
///
/// The first event with a negative timestamp.
pub(crate) fn append_records(
    events: &EventBuffer,
    out: &mut Vec<Record>,
    first_index: u64,
) -> Result<(), NegativeTime> {
    check_times(&events.t_us, first_index)?;
    // `extend` from a zip of slices writes each record once, straight into
    // the spare capacity (no zero fill first).
    let fields = events
        .t_us
        .iter()
        .zip(&events.x)
        .zip(&events.y)
        .zip(&events.on);
    out.extend(fields.map(|(((&t, &x), &y), &on)| record(t as u64, x, y, on)));
    Ok(())
}

/// The first record of `records` with a negative timestamp (which the
/// `u64` field cannot hold) as an error; `first_index` is the array index
/// of `records[0]`.
///
/// # Errors
///
/// That record's index and time.
pub(crate) fn check_packed_times(
    records: &[PackedEvent],
    first_index: u64,
) -> Result<(), NegativeTime> {
    // One OR over the timestamps finds a negative one; the index is looked
    // up only then.
    if records.iter().fold(0i64, |acc, r| acc | r.t_us()) >= 0 {
        return Ok(());
    }
    let i = records.iter().position(|r| r.t_us() < 0).unwrap_or(0);
    Err(NegativeTime {
        index: first_index + i as u64,
        t_us: records.get(i).map_or(0, PackedEvent::t_us),
    })
}

/// An event array that Rust fills in memory numpy allocated, growing it
/// as needed. numpy advises the kernel to back large arrays with huge
/// pages, which makes the first write to a fresh whole-recording array far
/// cheaper than into 4 KiB pages; growing goes through `realloc`, which
/// moves large blocks by remapping them, not copying. The memory comes
/// from `numpy.empty`: every byte handed out is written first.
pub(crate) struct ArrayBuilder<'py> {
    raw: Bound<'py, PyArray1<u8>>,
    len: usize,
}

impl<'py> ArrayBuilder<'py> {
    /// An empty array with room for `capacity` events.
    ///
    /// # Errors
    ///
    /// `MemoryError` when numpy cannot allocate it.
    pub(crate) fn with_capacity(py: Python<'py>, capacity: usize) -> PyResult<Self> {
        let empty = NUMPY_EMPTY.get_or_try_init(py, || {
            py.import("numpy")?.getattr("empty").map(Bound::unbind)
        })?;
        let raw = empty
            .bind(py)
            .call1((capacity.max(1) * RECORD_BYTES, "u1"))?
            .cast_into::<PyArray1<u8>>()?;
        Ok(Self { raw, len: 0 })
    }

    /// Call `fill` with the whole buffer as records and the number already
    /// written; it returns the new number written.
    ///
    /// # Errors
    ///
    /// What `fill` returns.
    pub(crate) fn fill(
        &mut self,
        fill: impl FnOnce(&mut [PackedEvent], usize) -> PyResult<usize>,
    ) -> PyResult<()> {
        let mut rw = self.raw.readwrite();
        let records = as_records(rw.as_slice_mut()?)?;
        self.len = fill(records, self.len)?;
        Ok(())
    }

    /// Room for at least twice as many events.
    ///
    /// # Errors
    ///
    /// `MemoryError` when numpy cannot grow it.
    pub(crate) fn grow(&mut self) -> PyResult<()> {
        let capacity = self.raw.len() / RECORD_BYTES;
        self.resize(2 * capacity.max(1))
    }

    fn resize(&mut self, events: usize) -> PyResult<()> {
        let py = self.raw.py();
        let kwargs = PyDict::new(py);
        // Nothing else refers to the array yet, so numpy need not check.
        kwargs.set_item("refcheck", false)?;
        self.raw
            .call_method("resize", (events * RECORD_BYTES,), Some(&kwargs))?;
        Ok(())
    }

    /// The events written, as an array in [`event_dtype`] (the spare room
    /// given back).
    ///
    /// # Errors
    ///
    /// When numpy cannot shrink or view it (not expected).
    pub(crate) fn finish(mut self) -> PyResult<Bound<'py, PyAny>> {
        if self.len * RECORD_BYTES != self.raw.len() {
            self.resize(self.len)?;
        }
        let py = self.raw.py();
        self.raw.call_method1("view", (event_dtype(py)?,))
    }
}

#[inline(always)]
fn record(t: u64, x: u16, y: u16, on: bool) -> Record {
    PackedEvent::new(t as i64, x, y, on).to_bytes()
}

/// A byte buffer as event records.
fn as_records(bytes: &mut [u8]) -> PyResult<&mut [PackedEvent]> {
    let len = bytes.len();
    PackedEvent::slice_from_bytes_mut(bytes).ok_or_else(|| {
        PyValueError::new_err(format!(
            "an event buffer of {len} bytes is not whole {RECORD_BYTES}-byte records"
        ))
    })
}

/// What `read_into` needs of its array.
const OUT_EXPECTED: &str = "a writable, contiguous 1-D array of blurnav.EVENT_DTYPE (t <u8 at \
                            byte 0, x <u2 at 8, y <u2 at 10, on bool at 12; 13-byte records), \
                            e.g. numpy.empty(n, blurnav.EVENT_DTYPE)";

/// `out` as the bytes of a caller's event array to fill in place: a 1-D,
/// contiguous, writable array in [`event_dtype`]'s layout.
///
/// # Errors
///
/// `TypeError` for something that is not a numpy array, `ValueError`
/// naming the field that is missing, mistyped or misplaced, or what else
/// is wrong (shape, contiguity, read-only).
pub(crate) fn caller_buffer<'py>(out: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<u8>>> {
    let py = out.py();
    let array = structured(out, "out", OUT_EXPECTED)?;
    let dtype = array.dtype();
    if let Some((f, (at, _, _, want))) = misplaced(event_fields(&dtype)?) {
        let (fd, _) = dtype.get_field(f.name)?;
        return Err(PyValueError::new_err(format!(
            "out field {:?} is {} at byte {}; expected {want} at byte {at}: {OUT_EXPECTED}",
            f.name,
            fd.str()?,
            f.offset
        )));
    }
    if dtype.itemsize() != RECORD_BYTES {
        return Err(PyValueError::new_err(format!(
            "out records are {} bytes (padding?); expected {OUT_EXPECTED}",
            dtype.itemsize()
        )));
    }
    if array.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "out has {} dimensions (shape {:?}); expected {OUT_EXPECTED}",
            array.ndim(),
            array.shape()
        )));
    }
    if !array.is_c_contiguous() {
        return Err(PyValueError::new_err(format!(
            "out is not contiguous (a strided slice?); expected {OUT_EXPECTED}"
        )));
    }
    let writeable = out
        .getattr("flags")?
        .getattr("writeable")?
        .extract::<bool>()?;
    if !writeable {
        return Err(PyValueError::new_err(format!(
            "out is read-only; expected {OUT_EXPECTED}"
        )));
    }
    let numpy = py.import("numpy")?;
    let bytes = out.call_method1("view", (numpy.getattr("uint8")?,))?;
    Ok(bytes.cast_into::<PyArray1<u8>>()?)
}

/// Fill `bytes` (a caller's event array, see [`caller_buffer`]) through
/// `fill`, which gets its records.
///
/// # Errors
///
/// When the array is borrowed elsewhere, and what `fill` returns.
pub(crate) fn fill_caller_buffer<R>(
    bytes: &Bound<'_, PyArray1<u8>>,
    fill: impl FnOnce(&mut [PackedEvent]) -> PyResult<R>,
) -> PyResult<R> {
    let mut rw = bytes
        .try_readwrite()
        .map_err(|e| PyValueError::new_err(format!("out: {e}")))?;
    fill(as_records(rw.as_slice_mut()?)?)
}

/// The records as a numpy event array that owns them (no copy: the
/// array's base holds the Rust buffer).
///
/// # Errors
///
/// When numpy cannot make the view (not expected).
pub(crate) fn records_to_array(py: Python<'_>, records: Vec<Record>) -> PyResult<Bound<'_, PyAny>> {
    let raw = PyArray1::from_vec(py, records.into_flattened());
    raw.call_method1("view", (event_dtype(py)?,))
}

/// `events` as a new numpy event array.
///
/// # Errors
///
/// `ValueError` for a negative timestamp.
pub(crate) fn to_array<'py>(py: Python<'py>, events: &EventBuffer) -> PyResult<Bound<'py, PyAny>> {
    let mut records = Vec::with_capacity(events.len());
    append_records(events, &mut records, 0).map_err(NegativeTime::into_err)?;
    records_to_array(py, records)
}

/// How an input field is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Unsigned,
    Signed,
    Bool,
}

/// One field of an input array.
#[derive(Debug, Clone, Copy)]
struct Field {
    name: &'static str,
    offset: usize,
    kind: Kind,
    size: usize,
    big_endian: bool,
}

impl Field {
    /// The field as an integer, from its record.
    #[inline]
    fn load(&self, record: &[u8]) -> i128 {
        let b = &record[self.offset..self.offset + self.size];
        let mut w = [0u8; 8];
        if self.big_endian {
            w[8 - self.size..].copy_from_slice(b);
            w.reverse();
        } else {
            w[..self.size].copy_from_slice(b);
        }
        let v = u64::from_le_bytes(w);
        match self.kind {
            Kind::Signed => {
                // Sign-extend from the field's width.
                let shift = 64 - 8 * self.size as u32;
                i128::from(((v << shift) as i64) >> shift)
            }
            Kind::Unsigned | Kind::Bool => i128::from(v),
        }
    }
}

const EXPECTED: &str = "a 1-D numpy structured array with integer fields t (µs), x, y and a \
                        polarity on or p (bool or integer), e.g. blurnav.EVENT_DTYPE";

/// Look up field `name` of `dtype` and check its type.
fn field(
    dtype: &Bound<'_, PyArrayDescr>,
    name: &'static str,
    allow_bool: bool,
) -> PyResult<Option<Field>> {
    // Titles (faery names the polarity `on` with the title `p`) are keys of
    // `dtype.fields` too, so `get_field` finds either spelling.
    let Ok((fd, offset)) = dtype.get_field(name) else {
        return Ok(None);
    };
    let kind = match fd.kind() {
        b'u' => Kind::Unsigned,
        b'i' => Kind::Signed,
        b'b' if allow_bool => Kind::Bool,
        _ => {
            return Err(PyValueError::new_err(format!(
                "events field {name:?} has dtype {}; expected {}",
                fd.str()?,
                if allow_bool {
                    "bool or an integer type"
                } else if name == "t" {
                    "an integer type (microseconds; from seconds: (t * 1e6).astype('<u8'))"
                } else {
                    "an integer type"
                }
            )));
        }
    };
    if fd.has_subarray() || fd.itemsize() > 8 || fd.itemsize() == 0 {
        return Err(PyValueError::new_err(format!(
            "events field {name:?} has dtype {}; expected a scalar integer{}",
            fd.str()?,
            if allow_bool { " or bool" } else { "" }
        )));
    }
    let big_endian = match fd.byteorder() {
        b'>' => true,
        b'<' | b'|' => false,
        _ => cfg!(target_endian = "big"),
    };
    Ok(Some(Field {
        name,
        offset,
        kind,
        size: fd.itemsize(),
        big_endian,
    }))
}

fn required(dtype: &Bound<'_, PyArrayDescr>, name: &'static str) -> PyResult<Field> {
    field(dtype, name, false)?.ok_or_else(|| missing(dtype, name))
}

fn missing(dtype: &Bound<'_, PyArrayDescr>, name: &str) -> PyErr {
    let have = dtype.names().unwrap_or_default().join(", ");
    PyValueError::new_err(format!(
        "events array has no field {name:?} (fields: {have}); expected {EXPECTED}"
    ))
}

/// Where and as what faery's layout stores one field: offset, kind, size
/// and numpy's spelling.
type Placement = (usize, Kind, usize, &'static str);

/// faery's layout of the fields `t`, `x`, `y`, polarity.
const NATIVE: [Placement; 4] = [
    (T_AT, Kind::Unsigned, 8, "<u8"),
    (X_AT, Kind::Unsigned, 2, "<u2"),
    (Y_AT, Kind::Unsigned, 2, "<u2"),
    (ON_AT, Kind::Bool, 1, "bool"),
];

/// The first of `fields` (`t`, `x`, `y`, polarity) not where and as
/// faery's layout has it: the field and [`NATIVE`]'s entry for it.
fn misplaced(fields: [Field; 4]) -> Option<(Field, Placement)> {
    fields
        .into_iter()
        .zip(NATIVE)
        .find(|(f, (at, kind, size, _))| {
            f.offset != *at || f.kind != *kind || f.size != *size || f.big_endian
        })
}

/// `obj` as a numpy array with fields; `what` names it in the errors,
/// which say what was `expected`.
fn structured<'a, 'py>(
    obj: &'a Bound<'py, PyAny>,
    what: &str,
    expected: &str,
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let array = obj.cast::<PyUntypedArray>().map_err(|_| {
        let ty = obj
            .get_type()
            .name()
            .map_or_else(|_| "?".to_string(), |n| n.to_string());
        PyTypeError::new_err(format!("{what}: expected {expected}, got {ty}"))
    })?;
    let dtype = array.dtype();
    if !dtype.has_fields() {
        return Err(PyValueError::new_err(format!(
            "{what} has dtype {} without fields; expected {expected}",
            dtype.str()?
        )));
    }
    Ok(array)
}

/// The fields `t`, `x`, `y` and the polarity (`on`, else `p`) of `dtype`.
fn event_fields(dtype: &Bound<'_, PyArrayDescr>) -> PyResult<[Field; 4]> {
    let t = required(dtype, "t")?;
    let x = required(dtype, "x")?;
    let y = required(dtype, "y")?;
    let p = match field(dtype, "on", true)? {
        Some(f) => f,
        None => field(dtype, "p", true)?.ok_or_else(|| missing(dtype, "on"))?,
    };
    Ok([t, x, y, p])
}

/// Whether `fields` are faery's layout exactly (the fast path).
fn is_native_layout(t: &Field, x: &Field, y: &Field, p: &Field, itemsize: usize) -> bool {
    itemsize == RECORD_BYTES && misplaced([*t, *x, *y, *p]).is_none()
}

/// Parse a numpy event array (any layout as the module docs say) into an
/// [`EventBuffer`].
///
/// # Errors
///
/// `TypeError` for something that is not a numpy array; `ValueError` for
/// an array of another shape, a missing or mistyped field, or a value out
/// of range (naming the event).
pub(crate) fn from_array(obj: &Bound<'_, PyAny>) -> PyResult<EventBuffer> {
    let py = obj.py();
    let array = structured(obj, "events", EXPECTED)?;
    let dtype = array.dtype();
    if array.ndim() != 1 {
        return Err(PyValueError::new_err(format!(
            "events array has {} dimensions (shape {:?}); expected 1",
            array.ndim(),
            array.shape()
        )));
    }
    let [t, x, y, p] = event_fields(&dtype)?;
    let itemsize = dtype.itemsize();
    let n = array.len();
    // The records as bytes: a view when the array is contiguous (the usual
    // case), a compacted copy when it is strided (a slice `a[::2]`).
    let numpy = py.import("numpy")?;
    let contiguous = numpy.call_method1("ascontiguousarray", (array,))?;
    let bytes = contiguous.call_method1("view", (numpy.getattr("uint8")?,))?;
    let bytes = bytes.cast_into::<PyArray1<u8>>()?;
    let bytes = bytes.readonly();
    let bytes = bytes.as_slice()?;
    let mut out = EventBuffer::with_capacity(n);
    if is_native_layout(&t, &x, &y, &p, itemsize) {
        native_records(bytes, &mut out)?;
    } else {
        any_records(bytes, itemsize, [t, x, y, p], &mut out)?;
    }
    Ok(out)
}

fn native_records(bytes: &[u8], out: &mut EventBuffer) -> PyResult<()> {
    for (i, r) in bytes.chunks_exact(RECORD_BYTES).enumerate() {
        let mut t = [0u8; 8];
        t.copy_from_slice(&r[T_AT..X_AT]);
        let t = u64::from_le_bytes(t);
        let t = i64::try_from(t).map_err(|_| out_of_range(i, "t", i128::from(t)))?;
        out.t_us.push(t);
        out.x.push(u16::from_le_bytes([r[X_AT], r[X_AT + 1]]));
        out.y.push(u16::from_le_bytes([r[Y_AT], r[Y_AT + 1]]));
        out.on.push(r[ON_AT] != 0);
    }
    Ok(())
}

fn any_records(
    bytes: &[u8],
    itemsize: usize,
    [t, x, y, p]: [Field; 4],
    out: &mut EventBuffer,
) -> PyResult<()> {
    if itemsize == 0 {
        return Ok(());
    }
    let coordinate = |f: &Field, r: &[u8], i: usize| {
        let v = f.load(r);
        u16::try_from(v).map_err(|_| out_of_range(i, f.name, v))
    };
    for (i, r) in bytes.chunks_exact(itemsize).enumerate() {
        let tv = t.load(r);
        out.t_us
            .push(i64::try_from(tv).map_err(|_| out_of_range(i, "t", tv))?);
        out.x.push(coordinate(&x, r, i)?);
        out.y.push(coordinate(&y, r, i)?);
        // ON is any positive value: bool true, 1 of {0, 1}, 1 of {-1, 1}.
        let pv = if p.kind == Kind::Bool {
            i128::from(r[p.offset] != 0)
        } else {
            p.load(r)
        };
        out.on.push(pv > 0);
    }
    Ok(())
}

fn out_of_range(index: usize, name: &str, value: i128) -> PyErr {
    let range = if name == "t" {
        "a signed 64-bit µs timestamp".to_string()
    } else {
        "0..=65535".to_string()
    };
    PyValueError::new_err(format!(
        "event {index}: {name} = {value} does not fit {range}"
    ))
}

/// Any event array (fields `t`, `x`, `y` and `on` or `p`, any integer
/// types, order or padding) in blurnav's layout, `EVENT_DTYPE`.
#[pyfunction]
pub(crate) fn as_events<'py>(events: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let parsed = from_array(events)?;
    to_array(events.py(), &parsed)
}
