"""Test plumbing: an isolated ROS environment and node processes stopped by PID.

Every test that talks DDS uses `ros_env()` (LOCALHOST discovery, its own ROS_DOMAIN_ID)
and starts nodes with `NodeProcess`, which the fixture/`with` block always stops.
"""
from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VENV_BIN = Path(sys.executable).parent
_domain = itertools.count(int(os.environ.get("ARCHIE_TEST_DOMAIN_BASE", str(20 + os.getpid() % 60))))


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID for one test (0..101 are safe with Fast DDS port math)."""
    return next(_domain) % 100 + 1


def ros_env(domain_id: int | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id if domain_id is not None else next_domain_id())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="archie-roslog-"))
    env["PYTHONUNBUFFERED"] = "1"
    return env


class NodeProcess:
    """A node (console script in the venv) as a subprocess; stop() by its own PID."""

    def __init__(self, exe: str, args: list[str] | None = None, env: dict | None = None,
                 log_dir: Path | None = None):
        self.exe = exe
        log_dir = Path(log_dir or tempfile.mkdtemp(prefix="archie-node-"))
        self.log_path = log_dir / f"{exe}.log"
        self._log = open(self.log_path, "wb")
        cmd = [str(VENV_BIN / exe)] + list(args or [])
        self.proc = subprocess.Popen(cmd, env=env or ros_env(), stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, then SIGKILL after `timeout`; returns the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._log.close()
        return self.proc.returncode

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def wait_for(predicate, timeout: float, what: str, poll: float = 0.05):
    """Poll `predicate` until true; fail (AssertionError) after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
