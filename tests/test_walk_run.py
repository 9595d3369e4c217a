"""archie_walk's process handling: the scheduling policy of the node processes (--sched)."""
from __future__ import annotations

import os
import sys
import time

import pytest

from archie_bringup.walk_run import Processes, parse_args, sched_policy

linux_only = pytest.mark.skipif(not hasattr(os, "SCHED_BATCH"), reason="SCHED_BATCH is Linux only")


def test_sched_auto_is_batch_in_lockstep_and_other_in_realtime():
    assert parse_args([]).sched == "batch"
    assert parse_args(["--time-mode", "realtime"]).sched == "other"
    assert parse_args(["--time-mode", "realtime", "--sched", "batch"]).sched == "batch"
    with pytest.raises(SystemExit):
        parse_args(["--sched", "fifo"])


@linux_only
@pytest.mark.parametrize("name", ["batch", "other"])
def test_children_and_their_threads_run_with_the_chosen_policy(tmp_path, name):
    """The policy is set before exec, so threads the node starts later (DDS) inherit it."""
    code = ("import os, threading, time; t = threading.Thread(target=time.sleep, args=(30,), daemon=True); t.start(); "
            "print(os.sched_getscheduler(0), os.sched_getscheduler(t.native_id), flush=True); t.join()")
    procs = Processes(dict(os.environ), tmp_path, sched_policy(name))
    try:
        proc = procs.start_cmd("probe", [sys.executable, "-c", code])
        log = tmp_path / "probe.log"
        for _ in range(200):
            if log.exists() and log.read_text().strip():
                break
            time.sleep(0.05)
        main_policy, thread_policy = (int(v) for v in log.read_text().split())
        assert main_policy == thread_policy == sched_policy(name)
        assert os.sched_getscheduler(proc.pid) == sched_policy(name)
    finally:
        procs.stop_all()


def test_stop_together_signals_all_at_once_and_waits_for_each(tmp_path):
    """Each child takes 0.5 s to end after SIGINT: stopped together, three take ~0.5 s, not 1.5 s."""
    code = ("import signal, sys, time\n"
            "def h(*_):\n    time.sleep(0.5); sys.exit(0)\n"
            "signal.signal(signal.SIGINT, h); print('up', flush=True)\nwhile True: time.sleep(0.05)\n")
    procs = Processes(dict(os.environ), tmp_path)
    try:
        for n in ("a", "b", "c"):
            procs.start_cmd(n, [sys.executable, "-c", code])
        for n in ("a", "b", "c"):
            for _ in range(200):
                if (tmp_path / f"{n}.log").read_text().strip():
                    break
                time.sleep(0.05)
        t = time.monotonic()
        codes = procs.stop_together(["a", "b", "c"])
        assert codes == {"a": 0, "b": 0, "c": 0}
        assert time.monotonic() - t < 1.2
        assert procs.procs == {}
    finally:
        procs.stop_all()
