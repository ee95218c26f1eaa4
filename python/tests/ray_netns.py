"""A small Ray cluster on 127.0.0.1 inside a network namespace that has only
``lo``, for the tests and the measurements under bench/.

Ray announces and binds the host's external address even when told
127.0.0.1, so the only way to keep every packet on loopback is a namespace
without any other interface (docs/dependencies.md, "Ray binds to the
machine's own interface address"). Everything runs
under ``ip netns exec`` (root): the head, more nodes, and the drivers.

Nothing here stops processes by name (``ray stop`` would stop every Ray
process on the machine, other people's included): a process belongs to
the cluster when its network namespace is this one, and only those are
signalled, by pid.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

#: Ray's command line, run by this interpreter (so that the workers the
#: raylets start run it too and import the same blurnav).
RAY_CLI = [sys.executable, "-c", "from ray.scripts.scripts import main; main()"]

#: The environment of every process in the namespace: no token auth (2.61
#: enables it by default), no usage reports, and a node declared dead
#: after a few missed health checks rather than the default half minute.
RAY_ENV = {
    "RAY_AUTH_MODE": "disabled",
    "RAY_USAGE_STATS_ENABLED": "0",
    "RAY_health_check_initial_delay_ms": "1000",
    "RAY_health_check_period_ms": "1000",
    "RAY_health_check_timeout_ms": "1000",
    "RAY_health_check_failure_threshold": "3",
}

#: Object store per node: far below Ray's default share of the RAM, this
#: machine is shared; rows and plans are small.
OBJECT_STORE_BYTES = 100_000_000


def usable() -> Optional[str]:
    """None when a namespace can be made here, else why not."""
    if os.geteuid() != 0:
        return "network namespaces need root (CI runs as root)"
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    try:
        import ray  # noqa: F401
    except ImportError:
        return "Ray is not installed: pip install 'blurnav[ray]'"
    return None


class Cluster:
    """A head node and `nodes - 1` more, `cpus` CPUs each, on port `port`
    of 127.0.0.1 in a fresh namespace. Use as a context manager, or call
    :meth:`shutdown`."""

    def __init__(
        self,
        nodes: int = 2,
        cpus: int = 1,
        port: int = 6390,
        patience_s: float = 120,
        worker_niceness: Optional[int] = None,
    ):
        self.name = f"blurnav-ray-{os.getpid()}"
        self.port, self.cpus, self.patience_s = port, cpus, patience_s
        self.address = f"127.0.0.1:{port}"
        # Short: Ray's Unix socket paths live under it (at most 107 bytes).
        self.temp_dir = tempfile.mkdtemp(prefix="bnray", dir="/tmp")
        self.env = {**os.environ, **RAY_ENV}
        if worker_niceness is not None:
            # Ray starts workers at niceness 15: on a machine shared with
            # other work they then get a fraction of a core, and a
            # measurement against a plain process compares priorities.
            self.env["RAY_worker_niceness"] = str(worker_niceness)
        self.raylets: list[int] = []
        subprocess.run(["ip", "netns", "add", self.name], check=True, timeout=30)
        try:
            self.exec(["ip", "link", "set", "lo", "up"])
            self._start(["--head", "--port", str(port), "--include-dashboard", "false"])
            for _ in range(nodes - 1):
                self.add_node()
        except BaseException:
            self.shutdown()
            raise

    def __enter__(self) -> Cluster:  # noqa: PYI034 (typing.Self is 3.11+)
        return self

    def __exit__(self, *_: object) -> None:
        self.shutdown()

    def command(self, argv: list[str]) -> list[str]:
        """`argv` run inside the namespace."""
        return ["ip", "netns", "exec", self.name, *argv]

    def exec(self, argv: list[str], timeout: Optional[float] = None) -> str:
        """Run `argv` in the namespace to its end; its stdout."""
        proc = subprocess.run(
            self.command(argv),
            env=self.env,
            capture_output=True,
            text=True,
            timeout=timeout or self.patience_s,
            check=False,
        )
        if proc.returncode != 0:
            raise RuntimeError(f"{argv} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
        return proc.stdout

    def popen(self, argv: list[str], **kwargs: object) -> subprocess.Popen[str]:
        """Start `argv` in the namespace (``ip netns exec`` execs it: the
        pid is the command's own)."""
        return subprocess.Popen(self.command(argv), env=self.env, text=True, **kwargs)  # type: ignore[call-overload]

    def _start(self, role: list[str]) -> int:
        before = set(self.pids("raylet"))
        self.exec(
            [
                *RAY_CLI,
                "start",
                *role,
                "--num-cpus",
                str(self.cpus),
                "--object-store-memory",
                str(OBJECT_STORE_BYTES),
                "--disable-usage-stats",
                *(["--temp-dir", self.temp_dir] if "--head" in role else []),
            ]
        )
        started = [p for p in self.pids("raylet") if p not in before]
        if len(started) != 1:
            raise RuntimeError(f"ray start left {len(started)} new raylets")
        self.raylets.append(started[0])
        return started[0]

    def add_node(self) -> int:
        """Start one more node; the pid of its raylet (the process whose
        death is the node's)."""
        pid = self._start(["--address", self.address])
        self.wait_nodes(len(self.raylets))
        return pid

    def wait_nodes(self, n: int) -> None:
        """Wait until the cluster counts `n` live nodes."""
        script = (
            "import ray, time\n"
            f"ray.init(address={self.address!r}, logging_level='error')\n"
            f"end = time.monotonic() + {self.patience_s}\n"
            f"while sum(x['Alive'] for x in ray.nodes()) != {n}:\n"
            "    assert time.monotonic() < end, ray.nodes()\n"
            "    time.sleep(0.2)\n"
        )
        self.exec([sys.executable, "-c", script])

    def members(self) -> list[int]:
        """Pids of every process in the namespace."""
        ns = os.stat(f"/run/netns/{self.name}").st_ino
        found = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                if os.stat(f"/proc/{entry}/ns/net").st_ino == ns:
                    found.append(int(entry))
            except OSError:
                continue
        return found

    def pids(self, title: str, parent: Optional[int] = None) -> list[int]:
        """Pids of the namespace's processes whose command line starts
        with `title` (Ray names a worker ``ray::FUNCTION`` while it runs
        a task), children of `parent` if given."""
        found = []
        for pid in self.members():
            try:
                argv0 = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[0].decode()
                ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            name = os.path.basename(argv0.split(" ")[0])
            if (argv0.startswith(title) or name == title) and parent in (None, ppid):
                found.append(pid)
        return found

    def wait_pid(self, title: str, parent: Optional[int] = None) -> int:
        """The first process as :meth:`pids` finds it, waited for."""
        end = time.monotonic() + self.patience_s
        while True:
            found = self.pids(title, parent)
            if found:
                return found[0]
            if time.monotonic() > end:
                raise TimeoutError(f"no {title} process in {self.patience_s} s")
            time.sleep(0.02)

    def shutdown(self) -> None:
        """Stop every process of the namespace (by pid: TERM, then KILL),
        delete the namespace and the temporary folder."""
        if os.path.exists(f"/run/netns/{self.name}"):
            for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 10.0)):
                for pid in self.members():
                    try:
                        os.kill(pid, sig)
                    except ProcessLookupError:
                        pass
                end = time.monotonic() + wait_s
                while self.members() and time.monotonic() < end:
                    time.sleep(0.1)
            subprocess.run(["ip", "netns", "delete", self.name], check=False, timeout=30)
        shutil.rmtree(self.temp_dir, ignore_errors=True)
