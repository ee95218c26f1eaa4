"""Long calls release the GIL (two reads run at once, Python runs beside
them) and stop on Ctrl-C. Each check runs in a subprocess with a timeout,
so a regression (the GIL held, an interrupt ignored) fails the test instead
of hanging the suite."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

import blurnav

TIMEOUT_S = 120


#: Put first in every child: a job started in the background by a shell
#: without job control inherits SIGINT ignored, and Python then installs no
#: KeyboardInterrupt handler, so the Ctrl-C checks would test the launcher.
SIGINT_HANDLER = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"


def run_python(code: str) -> str:
    proc = subprocess.run(
        [sys.executable, "-c", SIGINT_HANDLER + textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_two_reads_run_at_once_beside_python(data_dir, tmp_path):
    """Two threads read two named pipes; a third (Python) thread feeds both
    in turns, a chunk at a time. A pipe holds 64 KiB, so the feeder can only
    finish if both reads are inside `blurnav.read` at the same time and
    neither holds the GIL; with the GIL held it would deadlock (timeout)."""
    out = run_python(f"""
        import os, threading
        import numpy as np
        import blurnav
        src = {str(data_dir / "evt2/gen3_faery.raw")!r}
        data = open(src, "rb").read()
        fifos = [os.path.join({str(tmp_path)!r}, f"p{{i}}.raw") for i in (0, 1)]
        for f in fifos:
            os.mkfifo(f)
        results, inside = {{}}, []
        barrier = threading.Barrier(3)
        def reader(i):
            barrier.wait()
            results[i] = blurnav.read(fifos[i], "evt2").events
        def feeder():
            barrier.wait()
            pipes = [open(f, "wb", buffering=0) for f in fifos]
            chunk = 256 * 1024
            for at in range(0, len(data), chunk):
                for i, p in enumerate(pipes):
                    p.write(data[at:at + chunk])
                    inside.append(i)
            for p in pipes:
                p.close()
        threads = [threading.Thread(target=reader, args=(i,)) for i in (0, 1)]
        threads.append(threading.Thread(target=feeder))
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        want = blurnav.read(src).events
        assert all(np.array_equal(results[i], want) for i in (0, 1))
        print("chunks", len(inside), "events", len(want))
    """)
    n_chunks = 2 * -(-(data_dir / "evt2/gen3_faery.raw").stat().st_size // (256 * 1024))
    assert out.split() == ["chunks", str(n_chunks), "events", "521252"]


def test_ctrl_c_interrupts_a_read(data_dir, tmp_path):
    """A read of a pipe fed forever is stopped by SIGINT with
    KeyboardInterrupt (without the signal check it would never return)."""
    out = run_python(f"""
        import os, signal, threading, time
        import blurnav
        data = open({str(data_dir / "evt2/gen3_faery.raw")!r}, "rb").read()
        header_end = 0
        while data[header_end:header_end + 1] == b"%":
            header_end = data.index(b"\\n", header_end) + 1
        fifo = os.path.join({str(tmp_path)!r}, "forever.raw")
        os.mkfifo(fifo)
        def feed():
            with open(fifo, "wb") as f:
                f.write(data[:header_end])
                while True:  # about 10 M events/s, so memory stays small
                    f.write(data[header_end:])
                    time.sleep(0.05)
        threading.Thread(target=feed, daemon=True).start()
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            blurnav.read(fifo, "evt2")
            print("returned")
        except KeyboardInterrupt:
            print("interrupted")
        os._exit(0)
    """)
    assert out.strip() == "interrupted"


def test_ctrl_c_interrupts_an_emulation():
    """100 000 frames (a zero-stride stack of one frame) stop on SIGINT."""
    out = run_python("""
        import os, signal, threading
        import numpy as np
        import blurnav
        frame = np.full((240, 320), 0.3, np.float32)
        frames = np.broadcast_to(frame, (100_000, 240, 320))
        times = np.arange(100_000, dtype=np.int64) * 1000
        emu = blurnav.Emulator(320, 240)
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            emu.emulate_frames(frames, times)
            print("returned")
        except KeyboardInterrupt:
            print("interrupted", emu.last_time_us < times[-1])
    """)
    assert out.strip() == "interrupted True"


def test_ctrl_c_interrupts_a_benchmark():
    """A 200-trial benchmark stops on SIGINT between its parts."""
    out = run_python("""
        import os, signal, threading
        import blurnav
        done = []
        threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT)).start()
        try:
            blurnav.run_trials(methods=["defocus"], trial_set={"trials": 200},
                               resolution="160x120", progress=lambda: done.append(1))
            print("returned")
        except KeyboardInterrupt:
            print("interrupted", len(done) < 200)
    """)
    assert out.strip() == "interrupted True"


def test_thread_count():
    default = blurnav.get_num_threads()
    try:
        blurnav.set_num_threads(1)
        assert blurnav.get_num_threads() == 1
        with pytest.raises(ValueError, match="at least 1"):
            blurnav.set_num_threads(0)
    finally:
        blurnav.set_num_threads(None)
    assert blurnav.get_num_threads() == default
