"""Interop with the real packages from PyPI: faery, tonic, dv-processing and
expelliarmus read what blurnav writes, blurnav reads what they write, and
tonic's transforms run on blurnav's arrays through the documented view."""

from __future__ import annotations

import numpy as np
import pytest

import blurnav

faery = pytest.importorskip("faery")
dv = pytest.importorskip("dv_processing")
tonic_transforms = pytest.importorskip("tonic.transforms")
expelliarmus = pytest.importorskip("expelliarmus")


@pytest.fixture(scope="module")
def prophesee(data_dir):
    """A real Gen3 recording (640×480, 521 252 events)."""
    return blurnav.read(data_dir / "evt2/gen3_faery.raw")


@pytest.fixture(scope="module")
def dvxplorer(data_dir):
    """A real DVXplorer recording (320×240, 111 954 events)."""
    return blurnav.read(data_dir / "aedat4/dvxplorer_lite_tonic.aedat4")


@pytest.mark.parametrize(
    ("name", "fmt"), [("a.aedat4", "aedat4"), ("a.raw", "evt3"), ("b.raw", "evt2")]
)
def test_faery_reads_what_blurnav_wrote(prophesee, tmp_path, name, fmt):
    ev, meta = prophesee
    path = tmp_path / name
    blurnav.write(path, ev, resolution=meta.resolution, format=fmt)
    from_faery = faery.events_stream_from_file(path).to_array()
    assert from_faery.dtype == blurnav.EVENT_DTYPE
    # The same events as blurnav reads back (EVT 3.0 orders the events of
    # one timestamp by row and column, so compare with the file, not `ev`).
    np.testing.assert_array_equal(from_faery, blurnav.read(path).events)
    if fmt != "evt3":
        np.testing.assert_array_equal(from_faery, ev)


@pytest.mark.parametrize(
    ("name", "version", "fmt"),
    [
        ("f.aedat4", None, "aedat4"),
        ("f.raw", "evt3", "evt3"),
        ("g.raw", "evt2", "evt2"),
        ("f.dat", None, "dat"),
    ],
)
def test_blurnav_reads_what_faery_wrote(prophesee, tmp_path, name, version, fmt):
    ev, meta = prophesee
    path = tmp_path / name
    stream = faery.events_stream_from_array(ev, dimensions=meta.resolution)
    stream.to_file(path, zero_t0=False, **({"version": version} if version else {}))
    back, back_meta = blurnav.read(path)
    assert back_meta.format == fmt
    assert back_meta.resolution == meta.resolution
    np.testing.assert_array_equal(back, ev)


def test_tonic_to_frame_runs_on_the_view(dvxplorer):
    ev, meta = dvxplorer
    w, h = meta.resolution
    window_us = 50_000
    frames = tonic_transforms.ToFrame(sensor_size=(w, h, 2), time_window=window_us)(
        blurnav.tonic_view(ev)
    )
    # The same histogram by hand: per window, polarity and pixel.
    k = ((ev["t"] - ev["t"][0]) // window_us).astype(np.int64)
    want = np.zeros((k.max() + 1, 2, h, w), dtype=np.int64)
    np.add.at(want, (k, ev["on"].astype(np.int64), ev["y"], ev["x"]), 1)
    assert frames.shape[1:] == (2, h, w)
    n = min(len(frames), len(want))
    assert n >= len(want) - 1
    np.testing.assert_array_equal(frames[:n], want[:n])
    assert frames.sum() >= want[:n].sum() > 0.9 * len(ev)


def test_tonic_denoise_runs_on_the_view_and_writes_back(dvxplorer, tmp_path):
    ev, meta = dvxplorer
    kept = tonic_transforms.Denoise(filter_time=10_000)(blurnav.tonic_view(ev))
    assert 0 < len(kept) < len(ev)
    # tonic's output is in the view's dtype: blurnav writes it as it is.
    path = tmp_path / "denoised.aedat4"
    blurnav.write(path, kept, resolution=meta.resolution)
    back = blurnav.read(path).events
    np.testing.assert_array_equal(blurnav.tonic_view(back), kept)


def dv_events(path) -> tuple[np.ndarray, object]:
    """Every event of an AEDAT4 file as dv-processing reads it."""
    rec = dv.io.MonoCameraRecording(str(path))
    parts = []
    while True:
        batch = rec.getNextEventBatch()
        if batch is None:
            break
        parts.append(batch.numpy())
    return np.concatenate(parts), rec


def test_dv_processing_reads_blurnavs_aedat4(dvxplorer, tmp_path):
    ev, meta = dvxplorer
    for compression in ("lz4", "zstd", "none"):
        path = tmp_path / f"for_dv_{compression}.aedat4"
        blurnav.write(
            path, ev, resolution=meta.resolution, camera=meta.camera, compression=compression
        )
        got, rec = dv_events(path)
        assert rec.getCameraName() == meta.camera
        assert tuple(rec.getEventResolution()) == meta.resolution
        assert len(got) == len(ev)
        np.testing.assert_array_equal(got["timestamp"], ev["t"].astype(np.int64))
        np.testing.assert_array_equal(got["x"], ev["x"])
        np.testing.assert_array_equal(got["y"], ev["y"])
        np.testing.assert_array_equal(got["polarity"] == 1, ev["on"])


def test_blurnav_reads_dv_processings_aedat4(data_dir, dvxplorer, tmp_path):
    ev, meta = dvxplorer
    source = dv.io.MonoCameraRecording(str(data_dir / "aedat4/dvxplorer_lite_tonic.aedat4"))
    path = tmp_path / "from_dv.aedat4"
    config = dv.io.MonoCameraWriter.EventOnlyConfig("DVXplorer_DXB00010", meta.resolution)
    writer = dv.io.MonoCameraWriter(str(path), config)
    while True:
        batch = source.getNextEventBatch()
        if batch is None:
            break
        writer.writeEvents(batch)
    del writer  # dv-processing finishes the file when the writer goes
    back, back_meta = blurnav.read(path)
    assert back_meta.camera == "DVXplorer_DXB00010"
    assert back_meta.camera_model == "DVXplorer"
    assert back_meta.resolution == meta.resolution
    np.testing.assert_array_equal(back, ev)


@pytest.mark.parametrize("fmt", ["evt2", "evt3"])
def test_expelliarmus_reads_blurnavs_raw_files(prophesee, tmp_path, fmt):
    ev, meta = prophesee
    path = tmp_path / f"{fmt}.raw"
    blurnav.write(path, ev, resolution=meta.resolution, format=fmt)
    got = blurnav.as_events(expelliarmus.Wizard(encoding=fmt, fpath=str(path)).read())
    want = blurnav.read(path).events
    if fmt == "evt2":
        # expelliarmus' layout (t i8, x i2, y i2, p u1, aligned) reads as is.
        np.testing.assert_array_equal(got, want)
    else:
        # expelliarmus 1.1.12 misplaces EVT 3.0 TIME_HIGH steps: on the
        # shared Gen4.1 recording its timestamps spread the recording over
        # several times its real span. The events themselves (x, y,
        # polarity, order) agree.
        for name in ("x", "y", "on"):
            np.testing.assert_array_equal(got[name], want[name])
