"""Recordings: the real files against their expected figures and the CLI,
round trips through every writable format, streaming, seeking, errors."""

from __future__ import annotations

import io
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

import blurnav

WRITABLE = [f.name for f in blurnav.formats() if f.write]
READABLE = [f.name for f in blurnav.formats() if f.read]


def sample(n: int = 5000, width: int = 640, height: int = 480) -> np.ndarray:
    i = np.arange(n)
    return blurnav.make_events(
        1_000_000 + 37 * i + (i % 5), (i * 7) % width, (i * 13) % height, i % 3 == 0
    )


def data_files(data_dir: Path) -> list[Path]:
    return sorted(
        p
        for p in data_dir.rglob("*")
        if p.is_file() and p.suffix != ".md" and p.name != "expected.json"
    )


def test_every_expected_figure_of_every_real_file(data_dir, expected):
    for rel, want in expected.items():
        ev, meta = blurnav.read(data_dir / rel)
        assert len(ev) == want["count"], rel
        assert int(ev["t"][0]) == want["t_first_us"], rel
        assert int(ev["t"][-1]) == want["t_last_us"], rel
        assert int(ev["t"].min()) == want["t_min_us"], rel
        assert int(ev["t"].max()) == want["t_max_us"], rel
        assert int(ev["x"].sum(dtype=np.int64)) == want["sum_x"], rel
        assert int(ev["y"].sum(dtype=np.int64)) == want["sum_y"], rel
        assert int(ev["on"].sum()) == want["on_count"], rel
        assert int(ev["x"].max()) == want["x_max"], rel
        assert int(ev["y"].max()) == want["y_max"], rel
        assert list(ev[0].tolist()) == [*want["first"][:3], bool(want["first"][3])], rel
        assert list(ev[-1].tolist()) == [*want["last"][:3], bool(want["last"][3])], rel
        if "resolution" in want:
            assert meta.resolution == tuple(want["resolution"]), rel
        if "camera" in want:
            assert meta.camera == want["camera"], rel


def test_info_matches_expected_and_the_cli(data_dir, expected, cli):
    for rel, want in expected.items():
        got = blurnav.info(data_dir / rel)
        assert got.count == want["count"]
        assert got.on_count == want["on_count"]
        assert (got.t_min_us, got.t_max_us) == (want["t_min_us"], want["t_max_us"])
        assert got.duration_us == want["t_max_us"] - want["t_min_us"]
        from_cli = json.loads(run_cli(cli, "info", "--json", data_dir / rel))
        assert got.to_dict() == from_cli, rel


def test_every_real_file_equals_the_cli_conversion(data_dir, cli, tmp_path):
    """The values blurnav.read returns are the Rust reader's: the CLI's
    `convert FILE out.npy` of every shared recording holds the same events."""
    checked = 0
    for path in data_files(data_dir):
        out = tmp_path / (path.name + ".npy")
        if path.suffix in (".h5", ".hdf5"):
            # The CLI of the default build has no HDF5; this module may.
            if blurnav.HDF5:
                assert len(blurnav.read(path).events) == 17
            else:
                with pytest.raises(io.UnsupportedOperation, match="`hdf5` feature"):
                    blurnav.read(path)
            continue
        proc = subprocess.run([cli, "convert", path, out], capture_output=True, text=True)
        if proc.returncode != 0:
            # A file the Rust reader refuses: Python raises the same message.
            with pytest.raises(OSError) as raised:
                blurnav.read(path)
            assert proc.stderr.strip() == f"error: {raised.value}", path
        else:
            from_cli = blurnav.as_events(np.load(out))
            ev = blurnav.read(path).events
            np.testing.assert_array_equal(ev, from_cli, err_msg=str(path))
        checked += 1
    assert checked >= 7


def test_truncated_aedat2_gives_its_header_then_the_offset(data_dir):
    path = data_dir / "aedat2/davis240c_header_only.aedat"
    with blurnav.open(path) as r:
        meta = r.metadata
        assert meta.format == "aedat2"
        assert meta.resolution == (240, 180)
        assert meta.camera_model == "DAVIS240C"
        with pytest.raises(OSError, match=r"byte 303893: file ends 4 bytes into a 8-byte"):
            r.read_all()


def test_metadata_of_a_prophesee_file(data_dir):
    meta = blurnav.read(data_dir / "evt3/gen41_evk3_expelliarmus.raw").metadata
    assert meta.format == "evt3"
    assert meta.camera_model == "Prophesee EVK3 Gen4.1"
    assert meta.camera_serial == "00000307"
    assert dict(meta.header)["system_ID"] == "48"
    assert meta.start_time_us == 1_601_020_109_000_000


@pytest.mark.parametrize("fmt", WRITABLE)
def test_round_trip_of_every_writable_format(fmt, tmp_path):
    ev = sample()
    ext = next(f.extensions[0] for f in blurnav.formats() if f.name == fmt)
    path = tmp_path / f"events.{ext}"
    blurnav.write(path, ev, resolution=(640, 480), format=fmt, camera="test_cam")
    back, meta = blurnav.read(path, fmt)
    np.testing.assert_array_equal(back, ev)
    assert meta.format == fmt
    if fmt in ("aedat4", "evt2", "evt3"):
        assert meta.resolution == (640, 480)


@pytest.mark.parametrize("compression", blurnav._blurnav.aedat4_compressions())
def test_aedat4_round_trip_with_every_compression(compression, tmp_path):
    ev = sample(20000)
    path = tmp_path / "c.aedat4"
    blurnav.write(path, ev, resolution=(640, 480), compression=compression)
    np.testing.assert_array_equal(blurnav.read(path).events, ev)


def test_real_recording_survives_every_writable_format(data_dir, tmp_path):
    ev, meta = blurnav.read(data_dir / "aedat4/dvxplorer_lite_tonic.aedat4")
    # From t = 0: EVT 3.0 words carry 24 bits of time, so an epoch-based
    # first timestamp does not survive that format.
    ev["t"] -= ev["t"][0]
    for fmt in WRITABLE:
        path = tmp_path / f"r.{fmt}"
        blurnav.write(path, ev, resolution=meta.resolution, format=fmt)
        np.testing.assert_array_equal(blurnav.read(path, fmt).events, ev, err_msg=fmt)


def test_streaming_batches_concatenate_to_the_whole(data_dir):
    path = data_dir / "evt2/gen3_faery.raw"
    whole = blurnav.read(path).events
    with blurnav.open(path, batch_events=10_000) as r:
        assert r.metadata.format == "evt2"
        batches = list(r)
        assert r.next_batch() is None
    assert r.closed
    assert all(len(b) <= 10_000 + 31 for b in batches)
    assert len(batches) > 10
    np.testing.assert_array_equal(np.concatenate(batches), whole)


def test_read_all_continues_after_the_batches_read(data_dir):
    path = data_dir / "evt3/gen41_evk3_expelliarmus.raw"
    whole = blurnav.read(path).events
    r = blurnav.open(path, batch_events=1000)
    first = r.next_batch()
    rest = r.read_all()
    np.testing.assert_array_equal(np.concatenate([first, rest]), whole)
    assert len(r.read_all()) == 0
    r.close()
    with pytest.raises(ValueError, match="closed"):
        r.read_all()


def test_read_into_fills_the_callers_array_in_place(data_dir):
    for rel in (
        "evt3/gen41_evk3_expelliarmus.raw",
        "evt2/gen3_faery.raw",
        "aedat4/dvxplorer_lite_tonic.aedat4",
        "dat/ncars_tonic.dat",
    ):
        whole = blurnav.read(data_dir / rel).events
        for size in (1, 12, 4099, 1 << 16):
            buf = np.empty(size, blurnav.EVENT_DTYPE)
            before = buf.__array_interface__["data"][0]
            parts = []
            with blurnav.open(data_dir / rel, batch_events=1000) as r:
                while n := r.read_into(buf):
                    assert n == size or len(whole) - sum(map(len, parts)) == n
                    parts.append(buf[:n].copy())
                assert r.read_into(buf) == 0
            assert buf.__array_interface__["data"][0] == before
            np.testing.assert_array_equal(np.concatenate(parts), whole, err_msg=f"{rel} {size}")


def test_read_into_writes_no_copy_and_mixes_with_batches(data_dir):
    path = data_dir / "evt2/gen3_faery.raw"
    whole = blurnav.read(path).events
    big = np.empty(len(whole) + 10, blurnav.EVENT_DTYPE)
    with blurnav.open(path, t_start_us=int(whole["t"][100])) as r:
        first = r.next_batch()
        window = big[5:]
        n = r.read_into(window)
        assert np.shares_memory(window, big)
        kept = whole[whole["t"] >= whole["t"][100]]
        assert len(first) + n == len(kept)
        np.testing.assert_array_equal(np.concatenate([first, big[5 : 5 + n]]), kept)


def test_read_into_rejects_other_arrays_naming_the_field(data_dir):
    path = data_dir / "evt3/gen41_evk3_expelliarmus.raw"
    with blurnav.open(path) as r:
        wrong_t = np.dtype([("t", "<i8"), ("x", "<u2"), ("y", "<u2"), ("on", "?")])
        with pytest.raises(ValueError, match=r'field "t" is int64 at byte 0; expected <u8'):
            r.read_into(np.empty(10, wrong_t))
        wrong_x = np.dtype([("t", "<u8"), ("x", "<u4"), ("y", "<u2"), ("on", "?")])
        with pytest.raises(ValueError, match=r'field "x" is uint32'):
            r.read_into(np.empty(10, wrong_x))
        int_p = np.dtype([("t", "<u8"), ("x", "<u2"), ("y", "<u2"), ("p", "i1")])
        with pytest.raises(ValueError, match=r'field "p" is int8 at byte 12; expected bool'):
            r.read_into(np.empty(10, int_p))
        no_y = np.dtype([("t", "<u8"), ("x", "<u2"), ("on", "?")])
        with pytest.raises(ValueError, match=r'no field "y"'):
            r.read_into(np.empty(10, no_y))
        with pytest.raises(ValueError, match="without fields"):
            r.read_into(np.empty(10, np.uint8))
        with pytest.raises(ValueError, match="not contiguous"):
            r.read_into(np.empty(10, blurnav.EVENT_DTYPE)[::2])
        ro = np.empty(10, blurnav.EVENT_DTYPE)
        ro.flags.writeable = False
        with pytest.raises(ValueError, match="read-only"):
            r.read_into(ro)
        with pytest.raises(TypeError, match="out: expected"):
            r.read_into([1, 2, 3])
        # Nothing was consumed by the refusals; tonic's view of the layout
        # is the same memory, so it is filled as well.
        buf = np.empty(100, blurnav.EVENT_DTYPE)
        assert r.read_into(buf) == 100
        assert r.read_into(blurnav.tonic_view(buf[50:])) == 50
        whole = blurnav.read(path).events
        np.testing.assert_array_equal(buf, np.concatenate([whole[:50], whole[100:150]]))
    with blurnav.open(path, window_us=1000) as r, pytest.raises(ValueError, match="next_window"):
        r.read_into(np.empty(10, blurnav.EVENT_DTYPE))


def test_negative_times_name_the_event_on_every_path(tmp_path):
    path = tmp_path / "neg.csv"
    path.write_text("t_us,x,y,p\n5,1,1,1\n6,1,1,1\n-3,2,2,0\n")
    with blurnav.open(path) as r, pytest.raises(ValueError, match=r"event 2: t = -3 µs"):
        r.next_batch()
    with blurnav.open(path) as r:
        buf = np.empty(1, blurnav.EVENT_DTYPE)
        assert r.read_into(buf) == 1
        assert r.read_into(buf) == 1
        with pytest.raises(ValueError, match=r"event 2: t = -3 µs"):
            r.read_into(buf)


def test_time_window_keeps_the_events_inside(data_dir):
    for rel in ("aedat4/davis346_aestream.aedat4", "evt2/gen3_faery.raw"):
        whole = blurnav.read(data_dir / rel).events
        t0 = int(whole["t"][0]) + 20_000
        t1 = t0 + 30_000
        part = blurnav.read(data_dir / rel, t_start_us=t0, t_end_us=t1).events
        keep = (whole["t"] >= t0) & (whole["t"] < t1)
        np.testing.assert_array_equal(part, whole[keep])
        only_start = blurnav.read(data_dir / rel, t_start_us=t0).events
        np.testing.assert_array_equal(only_start, whole[whole["t"] >= t0])
    with pytest.raises(ValueError, match="before t_start_us"):
        blurnav.read(data_dir / rel, t_start_us=10, t_end_us=5)


def test_seek_by_the_aedat4_time_index(data_dir, tmp_path):
    whole = blurnav.read(data_dir / "aedat4/dvxplorer_lite_tonic.aedat4").events
    path = tmp_path / "indexed.aedat4"
    blurnav.write(path, whole, resolution=(320, 240))
    t = int(whole["t"][len(whole) // 2])
    with blurnav.open(path) as r:
        assert r.has_time_index
        r.seek(t)
        rest = r.read_all()
    np.testing.assert_array_equal(rest, whole[np.argmax(whole["t"] >= t) :])


def test_seek_without_an_index_is_unsupported(data_dir):
    with blurnav.open(data_dir / "evt3/gen41_evk3_expelliarmus.raw") as r:
        assert not r.has_time_index
        with pytest.raises(io.UnsupportedOperation, match="no time index"):
            r.seek(11_720_000)


def test_streaming_writer(tmp_path):
    ev = sample(30000)
    path = tmp_path / "w.raw"
    with blurnav.create(path, resolution=(640, 480), format="evt2") as w:
        assert w.format == "evt2"
        for part in np.array_split(ev, 7):
            w.write(part)
        assert w.events_written == len(ev)
    assert w.closed
    with pytest.raises(ValueError, match="closed"):
        w.write(ev)
    np.testing.assert_array_equal(blurnav.read(path).events, ev)


def test_a_tonic_view_and_other_layouts_can_be_written(tmp_path):
    ev = sample()
    blurnav.write(tmp_path / "a.raw", blurnav.tonic_view(ev))
    other = np.zeros(len(ev), dtype=[("t", "<i8"), ("x", "<i2"), ("y", "<i2"), ("p", "i1")])
    for name in "txy":
        other[name] = ev[name]
    other["p"] = np.where(ev["on"], 1, -1)
    blurnav.write(tmp_path / "b.raw", other)
    for name in ("a.raw", "b.raw"):
        np.testing.assert_array_equal(blurnav.read(tmp_path / name).events, ev)


def test_missing_file_is_file_not_found(tmp_path):
    missing = tmp_path / "nope.aedat4"
    with pytest.raises(FileNotFoundError, match="nope.aedat4"):
        blurnav.read(missing)
    with pytest.raises(FileNotFoundError):
        blurnav.open(missing)
    with pytest.raises(FileNotFoundError):
        blurnav.info(missing)


def test_damaged_file_is_an_os_error_naming_the_offset(data_dir, tmp_path):
    good = (data_dir / "aedat4/dvxplorer_lite_tonic.aedat4").read_bytes()
    bad = tmp_path / "bad.aedat4"
    bad.write_bytes(good[:500_000])
    with pytest.raises(OSError, match=r"bad\.aedat4: byte 494094: packet of stream 0 declares"):
        blurnav.read(bad)
    # Streaming: the header opens, the batch that reaches the damage raises.
    with blurnav.open(bad) as r, pytest.raises(OSError, match="byte 494094"):
        for _ in r:
            pass
    unknown = tmp_path / "noise.bin"
    unknown.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(OSError, match="cannot tell the format"):
        blurnav.read(unknown)


def test_argument_errors_are_value_errors(tmp_path):
    ev = sample(10)
    with pytest.raises(ValueError, match=r'unknown format name "evt9"'):
        blurnav.read(tmp_path / "x.raw", "evt9")
    with pytest.raises(ValueError, match="unknown AEDAT4 compression"):
        blurnav.write(tmp_path / "x.aedat4", ev, compression="brotli")
    with pytest.raises(io.UnsupportedOperation, match="read-only"):
        blurnav.write(tmp_path / "x.dat", ev)
    with pytest.raises(ValueError, match="x = 3000"):
        big = ev.copy()
        big["x"][4] = 3000
        blurnav.write(tmp_path / "x.raw", big, format="evt2")
    with pytest.raises(ValueError, match="batch_events"):
        blurnav.open(tmp_path / "x.raw", batch_events=0)


def test_negative_times_from_a_file_name_the_event(tmp_path):
    path = tmp_path / "neg.csv"
    path.write_text("t_us,x,y,p\n5,1,1,1\n-3,2,2,0\n")
    with pytest.raises(ValueError, match=r"event 1: t = -3 µs is negative"):
        blurnav.read(path)


def test_negative_times_in_aedat4_are_caught_on_every_path(tmp_path, cli):
    # AEDAT4's decoder checks each packet's signs as it reads it, and the
    # separate check is skipped while it found none: the event must still
    # be named, whichever path reads it.
    csv = tmp_path / "neg.csv"
    csv.write_text("t_us,x,y,p\n5,1,1,1\n-3,2,2,0\n7,3,3,1\n")
    path = tmp_path / "neg.aedat4"
    run_cli(cli, "convert", csv, path)
    with pytest.raises(ValueError, match=r"event 1: t = -3 µs is negative"):
        blurnav.read(path)
    with blurnav.open(path) as r, pytest.raises(ValueError, match=r"event 1: t = -3 µs"):
        r.next_batch()
    with blurnav.open(path) as r, pytest.raises(ValueError, match=r"event 1: t = -3 µs"):
        r.read_into(np.empty(4, blurnav.EVENT_DTYPE))
    fine = tmp_path / "fine.aedat4"
    csv.write_text("t_us,x,y,p\n5,1,1,1\n6,2,2,0\n7,3,3,1\n")
    run_cli(cli, "convert", csv, fine)
    assert blurnav.read(fine).events["t"].tolist() == [5, 6, 7]


def test_formats_table():
    names = {f.name: f for f in blurnav.formats()}
    assert {"aedat4", "evt2", "evt3", "text", "csv", "npy"} <= set(WRITABLE)
    assert {"aedat2", "aedat3", "evt21", "dat"} <= set(READABLE) - set(WRITABLE)
    assert names["hdf5"].feature == "hdf5"
    assert names["hdf5"].read is blurnav.HDF5
    assert "raw" in names["evt3"].extensions
