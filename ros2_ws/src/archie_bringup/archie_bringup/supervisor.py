"""Supervisor: watches a set of node processes, names the first that dies or stalls, stops
the rest in order. Usable without archie_walk (any Popen objects).

Liveness, checked every `period_s` (0.1 s), so a fault is named within about 0.1 s (< 1 s):
- exit: `Popen.poll()` of each watched process (a process expected to end, like the simulator
  at the end of its run, is marked `may_exit`);
- stall: the process state in /proc/<pid>/stat: 'T'/'t' (stopped, SIGSTOP, a debugger) or
  'Z' (zombie). A node alive but deadlocked in lockstep is caught by the simulator's own
  lockstep timeout (its exit names the tick); this is the process-level watch, not a heartbeat
  of each topic.

`parent_death_signal()` is a preexec_fn that makes the kernel SIGKILL a child when its parent
(archie_walk) dies, however it dies (prctl PR_SET_PDEATHSIG; Linux).
"""
from __future__ import annotations

import ctypes
import os
import signal
import sys
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

PR_SET_PDEATHSIG = 1


def parent_death_signal(sig: int = signal.SIGKILL) -> None:
    """In the child before exec: the kernel sends `sig` when the parent exits (kept across
    exec). A refusal (no prctl) is ignored."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)
        if os.getppid() == 1:  # the parent died before prctl took effect
            os._exit(1)
    except (OSError, AttributeError):
        pass


def process_state(pid: int) -> str | None:
    """The one-letter state of /proc/<pid>/stat (R, S, D, T, t, Z, ...); None if unknown."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


@dataclass(frozen=True)
class Fault:
    """What the supervisor found: `kind` 'died' or 'stalled', the process name, the reason."""

    kind: str
    name: str
    reason: str
    t_monotonic: float


class Supervisor:
    """Watch named processes: `watch(name, proc, may_exit=False)`, then `check()` (returns the
    first Fault or None) or `wait(until, timeout)`."""

    def __init__(self, period_s: float = 0.1, stall_timeout_s: float = 5.0, log=None):
        """stall_timeout_s: a process stopped (SIGSTOP, a debugger) is named at once through `log`
        and is a fault only when it stays stopped this long (a short stop is a hiccup the
        pipeline rides out: reliable streams catch up from the writers' history)."""
        self.period_s = period_s
        self.stall_timeout_s = float(stall_timeout_s)
        self.log = log or (lambda text: print(text, file=sys.stderr, flush=True))
        self.procs: dict[str, tuple[subprocess.Popen, bool]] = {}
        self.meanings: dict[str, dict[int, str]] = {}
        self.stopped_since: dict[str, float] = {}
        self.fault: Fault | None = None

    def watch(self, name: str, proc: subprocess.Popen, may_exit: bool = False,
              exit_meanings: dict[int, str] | None = None) -> None:
        """exit_meanings: what the process's own exit codes mean, named in the fault."""
        self.procs[name] = (proc, may_exit)
        if exit_meanings:
            self.meanings[name] = dict(exit_meanings)

    def unwatch(self, name: str) -> None:
        self.procs.pop(name, None)

    def check(self) -> Fault | None:
        if self.fault is not None:
            return self.fault
        now = time.monotonic()
        for name, (proc, may_exit) in self.procs.items():
            # the state is read before poll(): a process that exited in between is then reaped by
            # poll() and judged by its exit code (and may_exit), never reported as a zombie
            state = process_state(proc.pid)
            code = proc.poll()
            if code is not None:
                if may_exit and code >= 0:  # a process allowed to end may exit, not be killed
                    continue
                how = f"killed by signal {signal.Signals(-code).name}" if code < 0 else f"exited with {code}"
                if code in self.meanings.get(name, {}):
                    how += f" ({self.meanings[name][code]})"
                self.fault = Fault("died", name, f"{name} (pid {proc.pid}) {how}", now)
                return self.fault
            if state in ("T", "t"):
                since = self.stopped_since.setdefault(name, now)
                if since == now:
                    self.log(f"[archie_walk] WARNING: {name} (pid {proc.pid}) is stopped (state {state}); "
                             f"a fault if it stays stopped {self.stall_timeout_s:g} s")
                if now - since >= self.stall_timeout_s:
                    self.fault = Fault("stalled", name, f"{name} (pid {proc.pid}) stalled: process stopped "
                                       f"(state {state}) for {now - since:.1f} s", now)
                    return self.fault
            elif name in self.stopped_since:
                self.log(f"[archie_walk] {name} (pid {proc.pid}) runs again after "
                         f"{now - self.stopped_since.pop(name):.1f} s stopped")
        return None

    def wait(self, done, timeout_s: float, on_tick=None) -> Fault | None:
        """Poll until `done()` is true, a fault, or `timeout_s`; `on_tick()` each period."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not done():
            fault = self.check()
            if fault is not None:
                return fault
            if on_tick is not None:
                on_tick()
            time.sleep(self.period_s)
        return self.check()
