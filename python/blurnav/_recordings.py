"""Recordings: read, stream, write and summarise event files."""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Optional, Union

import numpy as np

from . import _blurnav

if TYPE_CHECKING:
    from typing_extensions import Self

PathLike = Union[str, "os.PathLike[str]"]

#: A recording being written batch by batch: ``blurnav.create(...)`` makes
#: one; ``.write(events)`` appends, ``.close()`` (or leaving a ``with``
#: block) finishes the file.
Writer = _blurnav.Writer


@dataclass(frozen=True)
class Metadata:
    """What a recording's header says besides the events.

    Fields the format does not carry are ``None``.
    """

    #: The format's name (``blurnav.formats()`` lists them), e.g. ``"aedat4"``.
    format: str
    #: Sensor width, px (from the header, or the ``resolution`` fallback).
    width: Optional[int]
    #: Sensor height, px.
    height: Optional[int]
    #: Camera name as the file gives it, e.g. ``"DVXplorer_DXB00010"``.
    camera: Optional[str]
    #: Camera or sensor model, e.g. ``"DVXplorer"``, ``"Prophesee EVK3 Gen4.1"``.
    camera_model: Optional[str]
    #: The camera's serial number.
    camera_serial: Optional[str]
    #: Wall-clock start of the recording, µs since the Unix epoch (UTC).
    start_time_us: Optional[int]
    #: Number of events when the header tells it (npy shape, AEDAT4 data table).
    event_count: Optional[int]
    #: Raw header fields in file order, ``(key, value)``.
    header: tuple[tuple[str, str], ...]

    @property
    def resolution(self) -> Optional[tuple[int, int]]:
        """``(width, height)`` when both are known."""
        if self.width is None or self.height is None:
            return None
        return (self.width, self.height)

    @classmethod
    def _from_dict(cls, d: dict[str, Any]) -> Metadata:
        return cls(**{**d, "header": tuple(tuple(kv) for kv in d["header"])})


class Recording(NamedTuple):
    """A whole recording in memory: ``events, metadata = blurnav.read(path)``."""

    #: The events, in :data:`blurnav.EVENT_DTYPE`, in file order.
    events: np.ndarray
    #: The header's facts.
    metadata: Metadata


@dataclass(frozen=True)
class Info:
    """A recording's summary: what ``blurnav info --json`` prints."""

    file: str
    format: str
    camera: Optional[str]
    camera_model: Optional[str]
    camera_serial: Optional[str]
    #: ``(width, height)`` from the header, if it tells.
    resolution: Optional[tuple[int, int]]
    start_time_us: Optional[int]
    #: Number of events.
    count: int
    #: Number of ON events.
    on_count: int
    #: Fraction of ON events (0 when empty).
    on_share: float
    t_first_us: Optional[int]
    t_last_us: Optional[int]
    t_min_us: Optional[int]
    t_max_us: Optional[int]
    x_max: Optional[int]
    y_max: Optional[int]
    #: True when timestamps never decrease.
    time_sorted: bool
    #: ``t_max_us - t_min_us`` (0 for fewer than two events).
    duration_us: int
    #: Events per second over the duration.
    mean_rate_hz: float
    #: Most events in one bin of ``peak_bin_us``, as events per second.
    peak_rate_hz: float
    peak_bin_us: int

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (``resolution`` as a list, as in the CLI's JSON)."""
        d = asdict(self)
        if d["resolution"] is not None:
            d["resolution"] = list(d["resolution"])
        return d


@dataclass(frozen=True)
class FormatInfo:
    """One row of the format table."""

    #: The name ``format=`` takes, e.g. ``"evt3"``.
    name: str
    #: Other spellings accepted.
    aliases: tuple[str, ...]
    #: File extensions, without the dot; the first is the one written.
    extensions: tuple[str, ...]
    #: One line about the format.
    summary: str
    #: Whether this build reads it.
    read: bool
    #: Whether this build writes it.
    write: bool
    #: The cargo feature reading and writing need (``"hdf5"``), if any.
    feature: Optional[str]


def formats() -> list[FormatInfo]:
    """The formats blurnav knows, with what this build reads and writes."""
    return [
        FormatInfo(**{**d, "aliases": tuple(d["aliases"]), "extensions": tuple(d["extensions"])})
        for d in _blurnav.formats()
    ]


def read(
    path: PathLike,
    format: Optional[str] = None,
    *,
    resolution: Optional[tuple[int, int]] = None,
    t_start_us: Optional[int] = None,
    t_end_us: Optional[int] = None,
) -> Recording:
    """Read a whole recording into one event array.

    The format is told by the file's content (magic bytes, the ``%``
    header), the extension only as a hint; ``format`` (a name from
    :func:`formats`, e.g. ``"evt3"``) overrides it. ``resolution=(w, h)`` is
    reported when the header gives none. ``t_start_us``/``t_end_us`` keep
    the events with ``t_start_us <= t < t_end_us`` (AEDAT4 files with a data
    table skip the rest undecoded; other formats scan).

    Returns ``Recording(events, metadata)``; unpack it as ``events, meta =
    blurnav.read(path)``. The events are one array in
    :data:`blurnav.EVENT_DTYPE`, filled by Rust without intermediate copies.
    The GIL is released while decoding; Ctrl-C interrupts.

    Raises ``FileNotFoundError``/``OSError`` when the file cannot be opened
    or its content breaks the format (the message names the file and the
    byte offset), ``io.UnsupportedOperation`` for a format this build cannot
    read, ``ValueError`` for a bad format name or an event with a negative
    timestamp (which the uint64 layout cannot hold).
    """
    events, meta = _blurnav.read(
        path, format, resolution=resolution, t_start_us=t_start_us, t_end_us=t_end_us
    )
    return Recording(events, Metadata._from_dict(meta))


class TimeWindow(NamedTuple):
    """One fixed time window of a recording: its events with
    ``t_start_us <= t < t_end_us``."""

    t_start_us: int
    t_end_us: int
    #: The window's events, in :data:`blurnav.EVENT_DTYPE` (may be empty).
    events: np.ndarray


class Reader:
    """A recording opened for streaming (made by :func:`blurnav.open`).

    Iterate to get its events batch by batch, each batch a new event array,
    or, opened with ``window_us``, window by window (:class:`TimeWindow`);
    :meth:`read_into` fills an array the caller owns instead. Use it as a
    context manager to close the file at the end::

        with blurnav.open("rec.raw", batch_events=100_000) as r:
            for batch in r:
                ...
        with blurnav.open("rec.aedat4", window_us=1000) as r:
            for t0, t1, events in r:
                ...
    """

    def __init__(self, inner: _blurnav.Reader) -> None:
        self._inner = inner
        #: The header's facts.
        self.metadata = Metadata._from_dict(inner.metadata)

    @property
    def window_us(self) -> Optional[int]:
        """The window length in window mode, µs; ``None`` when iterating batches."""
        return self._inner.window_us

    @property
    def path(self) -> str:
        """The file being read."""
        return os.fspath(self._inner.path)

    @property
    def batch_events(self) -> int:
        """Events per batch: the most one batch array holds."""
        return self._inner.batch_events

    @property
    def has_time_index(self) -> bool:
        """Whether :meth:`seek` works (AEDAT4 files with a data table)."""
        return self._inner.has_time_index

    @property
    def closed(self) -> bool:
        """True once closed."""
        return self._inner.closed

    def seek(self, t_us: int) -> None:
        """Continue at the first event with ``t >= t_us``, through the file's
        time index. Raises ``io.UnsupportedOperation`` for a file without one
        (open it with ``t_start_us`` instead, which scans)."""
        self._inner.seek(t_us)

    def next_batch(self) -> Optional[np.ndarray]:
        """The next batch, or ``None`` at the end (batch mode)."""
        return self._inner.next_batch()

    def next_window(self) -> Optional[TimeWindow]:
        """The next window, or ``None`` at the end (window mode)."""
        w = self._inner.next_window()
        return None if w is None else TimeWindow(*w)

    def read_all(self) -> np.ndarray:
        """Everything not read yet, as one event array."""
        return self._inner.read_all()

    def read_into(self, out: np.ndarray) -> int:
        """Fill the caller's event array ``out`` from the front with the next
        events and return how many were written (batch mode).

        Rust's decoder writes the records straight into ``out``'s memory: no
        array is allocated per call, so one buffer can be reused for a whole
        recording::

            buf = np.empty(1 << 16, blurnav.EVENT_DTYPE)
            with blurnav.open("rec.raw") as r:
                while n := r.read_into(buf):
                    process(buf[:n])

        Fewer than ``len(out)`` events only at the end of the recording (then
        0 on every later call). ``out`` must be a writable, contiguous 1-D
        array of :data:`blurnav.EVENT_DTYPE` (or its tonic view, the same
        memory layout); anything else raises
        ``ValueError`` naming the field (or what else) that differs. Errors
        while decoding as for :func:`read`; the GIL is released and Ctrl-C
        interrupts.
        """
        return self._inner.read_into(out)

    def close(self) -> None:
        """Close the file (iteration then ends; reading raises ``ValueError``)."""
        self._inner.close()

    def __iter__(self) -> Iterator[Any]:
        return self

    def __next__(self) -> Any:
        item = self.next_batch() if self.window_us is None else self.next_window()
        if item is None:
            raise StopIteration
        return item

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return repr(self._inner)


def open(
    path: PathLike,
    format: Optional[str] = None,
    *,
    resolution: Optional[tuple[int, int]] = None,
    t_start_us: Optional[int] = None,
    t_end_us: Optional[int] = None,
    batch_events: Optional[int] = None,
    window_us: Optional[int] = None,
    window_origin: str = "clock",
) -> Reader:
    """Open a recording for streaming: a :class:`Reader` that yields event
    arrays of ``batch_events`` events (default 16384), with memory bounded
    by one batch whatever the file size.

    With ``window_us`` it yields fixed time windows instead, as
    :class:`TimeWindow` ``(t_start_us, t_end_us, events)``, cut by the
    perception step's slicer: windows start at multiples of ``window_us``
    (``window_origin="clock"``) or at the first event (``"first-event"``);
    windows without events come too (up to 1000 in a row; longer quiet
    gaps are skipped). Events out of time order or off the sensor raise
    ``ValueError`` naming the event.

    ``format``, ``resolution``, ``t_start_us`` and ``t_end_us`` as for
    :func:`read`. Errors as for :func:`read`, raised by ``open`` for the
    header and by iteration for the events.
    """
    return Reader(
        _blurnav.Reader(
            path,
            format,
            resolution=resolution,
            t_start_us=t_start_us,
            t_end_us=t_end_us,
            batch_events=batch_events,
            window_us=window_us,
            window_origin=window_origin,
        )
    )


def write(
    path: PathLike,
    events: np.ndarray,
    *,
    resolution: Optional[tuple[int, int]] = None,
    format: Optional[str] = None,
    compression: Optional[str] = None,
    camera: Optional[str] = None,
) -> None:
    """Write an event array to a file.

    The format is the one ``path``'s extension names (``.raw`` is EVT 3.0)
    unless ``format`` is given; writable: aedat4, evt3, evt2, text, csv, npy
    (and hdf5 in builds with the feature; :func:`formats` tells).
    ``resolution=(w, h)`` is stored in the header (AEDAT4 otherwise stores
    the largest x and y + 1). ``compression`` is AEDAT4's packet compression:
    ``"lz4"`` (default), ``"lz4-high"``, ``"zstd"``, ``"zstd-high"``,
    ``"none"``. ``camera`` is stored as the camera name where the format has
    room for one.

    ``events``: any array with fields ``t``, ``x``, ``y`` and ``on`` or
    ``p`` (any integer types, any field order; a tonic array works).
    Raises ``ValueError`` naming a missing or mistyped field, an event the
    format cannot hold, or a read-only format; ``OSError`` when the file
    cannot be written.
    """
    _blurnav.write(
        path,
        events,
        resolution=resolution,
        format=format,
        compression=compression,
        camera=camera,
    )


def create(
    path: PathLike,
    *,
    resolution: Optional[tuple[int, int]] = None,
    format: Optional[str] = None,
    compression: Optional[str] = None,
    camera: Optional[str] = None,
) -> _blurnav.Writer:
    """Create a recording to write batch by batch (keywords as :func:`write`)::

    with blurnav.create("out.aedat4", resolution=(640, 480)) as w:
        for batch in batches:
            w.write(batch)
    """
    return _blurnav.Writer(
        path, resolution=resolution, format=format, compression=compression, camera=camera
    )


def info(
    path: PathLike,
    format: Optional[str] = None,
    *,
    resolution: Optional[tuple[int, int]] = None,
    peak_bin_us: int = 1000,
) -> Info:
    """Summarise a recording without holding it in memory: format, camera
    (name, model, serial), resolution, event count, ON share, time span,
    mean and peak rate (peak: most events in one ``peak_bin_us`` bin).

    The same figures as ``blurnav info --json``. Errors as for :func:`read`.
    """
    d = _blurnav.info(path, format, resolution=resolution, peak_bin_us=peak_bin_us)
    if d["resolution"] is not None:
        d["resolution"] = tuple(d["resolution"])
    d["file"] = os.fspath(d["file"])
    return Info(**d)
