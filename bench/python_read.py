"""Reading recordings into numpy from Python: blurnav against the Rust
decoder and against faery, dv-processing and expelliarmus, in one run.

    pip install "./[test]"            # blurnav and the peers (from the checkout)
    python bench/python_read.py       # builds the Rust examples, then times

Inputs: the shared recordings (../shared/data) repeated, shifted in time, to
at least --min-events events (10 M by default; 26-81 MB files) and written
by blurnav: AEDAT4 with LZ4 (the DVXplorer recording), EVT 3.0 (the Gen4.1
recording) and EVT 2.0 (the Gen3 recording). Every reader runs once per
round, rounds alternate readers, and each reader's best round is reported
(events / wall-clock seconds, the file in the page cache); the ratios to
the Rust decoder are given both as best over best and as the median of
each round's ratio to the decoder's run in the same round (paired: what
slows one round of a shared machine slows both sides). The readers:

- blurnav.read: the whole file into one numpy array (Rust's decoder writes
  the records straight into numpy's memory);
- blurnav.open: the file batch by batch (16 Ki events), a new array each;
- blurnav.read_into: `Reader.read_into` refilling one caller-owned array of
  16 Ki events (no allocation per batch);
- Rust decode: the `decode_file` example of blurnav-io, the decoder alone
  into one reused batch, from the bytes in memory (the README's figure;
  the batch stays in cache, so this measures the decoder alone);
- Rust decode, whole file: the same example with `--whole`, the decoder
  filling one new buffer of the whole recording's records (the memory
  from the allocator, as numpy.empty gives blurnav.read): the Rust form of
  blurnav.read's job, paying for fresh memory as it does;
- Rust read_all: the `read_file` example, `OpenOptions::read_all`, the whole
  file into one `EventBuffer` (columns, grown as it fills);
- faery (`events_stream_from_file(...).to_array()`), dv-processing
  (`MonoCameraRecording`, batches concatenated) and expelliarmus
  (`Wizard(...).read()`), each on the formats it reads.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Optional

import numpy as np

import blurnav

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"

#: name, shared recording, blurnav format written, file name.
INPUTS = [
    ("AEDAT4 (LZ4)", "aedat4/dvxplorer_lite_tonic.aedat4", "aedat4", "lz4.aedat4"),
    ("EVT 3.0", "evt3/gen41_evk3_expelliarmus.raw", "evt3", "evt3.raw"),
    ("EVT 2.0", "evt2/gen3_faery.raw", "evt2", "evt2.raw"),
]


#: The Rust run each blurnav reader is held against: the same job. A whole
#: recording into new memory against the decoder filling new memory; a
#: stream into reused memory against the decoder into its reused batch.
BASELINES = {"blurnav.read": "Rust decode, whole"}


def make_input(src: Path, fmt: str, out: Path, min_events: int) -> int:
    """The recording repeated (each copy shifted past the previous) to at
    least `min_events` events, written by blurnav as `fmt`."""
    events, meta = blurnav.read(src)
    span = int(events["t"][-1]) - int(events["t"][0]) + 1
    reps = -(-min_events // len(events))
    longer = np.concatenate([events] * reps)
    longer["t"] += np.repeat(np.arange(reps, dtype=np.uint64) * np.uint64(span), len(events))
    if fmt != "aedat4":
        # EVT words carry 24 (EVT 3.0) or 34 (EVT 2.0) bits of time.
        longer["t"] -= longer["t"][0]
    blurnav.write(out, longer, format=fmt, resolution=meta.resolution)
    return len(longer)


def rust_example(name: str) -> Path:
    return REPO / "target" / "release" / "examples" / name


def rust_rate(example: str, path: Path, repeat: int, *flags: str) -> float:
    """Mev/s the example prints (`… : X Mev/s`)."""
    out = subprocess.run(
        [os.fspath(rust_example(example)), os.fspath(path), str(repeat), *flags],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    match = re.search(r"([0-9.]+) Mev/s", out)
    if match is None:
        raise RuntimeError(f"{example}: no rate in {out!r}")
    return float(match.group(1))


def timed(read: Callable[[], int]) -> float:
    """Mev/s of one call that returns the events it read."""
    t0 = time.perf_counter()
    n = read()
    return n / (time.perf_counter() - t0) / 1e6


def blurnav_batches(path: Path) -> int:
    n = 0
    with blurnav.open(path) as r:
        for batch in r:
            n += len(batch)
    return n


def blurnav_read_into(path: Path) -> int:
    n = 0
    buf = np.empty(1 << 14, blurnav.EVENT_DTYPE)
    with blurnav.open(path) as r:
        while k := r.read_into(buf):
            n += k
    return n


def peers(path: Path, fmt: str) -> dict[str, Callable[[], int]]:
    """The peer readers of this format that are installed."""
    out: dict[str, Callable[[], int]] = {}
    try:
        import faery

        out["faery"] = lambda: len(faery.events_stream_from_file(path).to_array())
    except ImportError:
        pass
    if fmt == "aedat4":
        try:
            import dv_processing as dv

            def dv_read() -> int:
                rec = dv.io.MonoCameraRecording(os.fspath(path))
                parts = []
                while (batch := rec.getNextEventBatch()) is not None:
                    parts.append(batch.numpy())
                return len(np.concatenate(parts))

            out["dv-processing"] = dv_read
        except ImportError:
            pass
    else:
        try:
            import expelliarmus

            wizard = expelliarmus.Wizard(encoding=fmt, fpath=os.fspath(path))
            out["expelliarmus"] = lambda: len(wizard.read())
        except ImportError:
            pass
    return out


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=5, help="rounds (best one counts)")
    ap.add_argument("--min-events", type=int, default=10_000_000)
    ap.add_argument("--dir", type=Path, default=Path("/tmp/blurnav-python-read"))
    ap.add_argument("--no-build", action="store_true", help="use the built examples as they are")
    args = ap.parse_args(argv)
    if not (DATA / "expected.json").is_file():
        print(f"{DATA} is absent: nothing to benchmark", file=sys.stderr)
        return 1
    if not args.no_build:
        subprocess.run(
            [
                "cargo",
                "build",
                "--release",
                "-p",
                "blurnav-io",
                "--example",
                "decode_file",
                "--example",
                "read_file",
            ],
            cwd=REPO,
            check=True,
        )
    args.dir.mkdir(parents=True, exist_ok=True)
    print(f"blurnav {blurnav.__version__}, numpy {np.__version__}, Python {sys.version.split()[0]}")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    results: list[tuple[str, int, int, list[dict[str, float]]]] = []
    for name, src, fmt, file in INPUTS:
        path = args.dir / file
        n = make_input(DATA / src, fmt, path, args.min_events)
        readers: dict[str, Callable[[], float]] = {
            "blurnav.read": lambda p=path: timed(lambda: len(blurnav.read(p).events)),
            "blurnav.open": lambda p=path: timed(lambda: blurnav_batches(p)),
            "blurnav.read_into": lambda p=path: timed(lambda: blurnav_read_into(p)),
            "Rust decode": lambda p=path: rust_rate("decode_file", p, 1),
            "Rust decode, whole": lambda p=path: rust_rate("decode_file", p, 1, "--whole"),
            "Rust read_all": lambda p=path: rust_rate("read_file", p, 1),
        }
        for peer, read in peers(path, fmt).items():
            readers[peer] = lambda r=read: timed(r)
        rounds = [{k: run() for k, run in readers.items()} for _ in range(args.rounds)]
        results.append((name, n, path.stat().st_size, rounds))
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"\nbest of {args.rounds} rounds, Mev/s (events / wall-clock s, files cached)\n")
    for name, n, size, rounds in results:
        best = {k: max(r[k] for r in rounds) for k in rounds[0]}
        print(f"{name}: {n / 1e6:.2f} M events, {size / 1e6:.1f} MB")
        for k, v in best.items():
            print(f"  {k:19} {v:8.1f}")
        print(f"  {'ratio':40} best/best  median of rounds")
        for k in ("blurnav.read", "blurnav.open", "blurnav.read_into"):
            own = BASELINES.get(k, "Rust decode")
            for base in dict.fromkeys((own, "Rust decode")):
                med = statistics.median(r[k] / r[base] for r in rounds)
                target = ""
                if base == own:
                    target = "  (>= 0.8x)" if med >= 0.8 else "  (under 0.8x)"
                ratio = best[k] / best[base]
                print(f"  {k + ' / ' + base:40} {ratio:5.2f}x     {med:5.2f}x{target}")
        read = best["blurnav.read"]
        print(f"  {'blurnav.read / Rust read_all':40} {read / best['Rust read_all']:5.2f}x")
        for k in best:
            if k.startswith(("blurnav", "Rust")):
                continue
            print(f"  {'blurnav.read / ' + k:40} {read / best[k]:5.2f}x")
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
