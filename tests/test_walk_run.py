"""archie_walk's process handling: the scheduling policy of the node processes (--sched)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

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


def test_the_walk_duration_comes_from_the_timeline_as_the_plan_has_it():
    """archie_walk gives the simulator the plan's duration without planning the walk (the gait
    node plans it, and refuses an unreachable step): the ticks of the gait's timeline of phases
    are what plan_walk's duration_s is."""
    from archie_description import load_model
    from archie_gait import GaitParams, plan_walk
    from archie_bringup.walk_run import planned_duration_s
    model = load_model()
    for lengths, rate in (((0.3, 0.3), 200.0), ((0.2, 0.25, 0.3), 100.0)):
        plan = plan_walk(model, GaitParams(step_lengths_m=lengths, control_dt_s=1.0 / rate))
        assert planned_duration_s(lengths, rate) == pytest.approx(plan.duration_s, abs=1e-12)


def _child(tmp_path, procs, name, code):
    procs.start_cmd(name, [sys.executable, "-c", code])
    for _ in range(200):
        if (tmp_path / f"{name}.log").read_text().strip():
            return
        time.sleep(0.05)
    raise AssertionError(f"{name} did not come up")


SIGINT_COUNTER = ("import signal, sys, time\n"
                  "n = [0]\n"
                  "def h(*_):\n    n[0] += 1; print('sigint', n[0], flush=True)\n"
                  "signal.signal(signal.SIGINT, h); print('up', flush=True)\n"
                  "t = None\n"
                  "while True:\n"
                  "    time.sleep(0.02)\n"
                  "    if n[0] and t is None: t = time.monotonic()\n"
                  "    if t is not None and time.monotonic() - t > DELAY: sys.exit(0)\n")


def test_a_process_gets_one_sigint_however_often_it_is_stopped(tmp_path):
    """interrupt() then stop_together(): a second SIGINT could cut a node's shutdown short."""
    procs = Processes(dict(os.environ), tmp_path)
    try:
        _child(tmp_path, procs, "a", SIGINT_COUNTER.replace("DELAY", "0.3"))
        procs.interrupt(["a"])
        time.sleep(0.1)
        assert procs.stop_together(["a"]) == {"a": 0}
        assert (tmp_path / "a.log").read_text().split() == ["up", "sigint", "1"]
        assert "a" in procs.exited and procs.procs == {}
    finally:
        procs.stop_all()


def test_grace_lets_a_process_end_by_itself_before_its_sigint(tmp_path):
    procs = Processes(dict(os.environ), tmp_path)
    try:
        _child(tmp_path, procs, "sim", "import time, sys; print('up', flush=True); time.sleep(0.4); sys.exit(7)")
        _child(tmp_path, procs, "late", SIGINT_COUNTER.replace("DELAY", "0.0") + "\n")
        t = time.monotonic()
        codes = procs.stop_together(["sim"], grace={"sim": 5.0})
        assert codes == {"sim": 7} and time.monotonic() - t < 3.0  # its own exit, not a SIGINT's
        # a process that does not end by itself gets its SIGINT when its grace is over
        t = time.monotonic()
        assert procs.stop_together(["late"], grace={"late": 0.3}) == {"late": 0}
        assert time.monotonic() - t >= 0.3
        assert (tmp_path / "late.log").read_text().split() == ["up", "sigint", "1"]
    finally:
        procs.stop_all()


def test_done_ends_the_wait_and_a_later_stop_reaps_the_process(tmp_path):
    """The recorder's bag is closed before its process has ended: the wait ends at `done()`."""
    flag = tmp_path / "closed"
    code = SIGINT_COUNTER.replace("DELAY", "1.0").replace(
        "print('sigint', n[0], flush=True)", f"print('sigint', n[0], flush=True); open({str(flag)!r}, 'w').close()")
    procs = Processes(dict(os.environ), tmp_path)
    try:
        _child(tmp_path, procs, "recorder", code)
        t = time.monotonic()
        assert procs.stop("recorder", done=flag.exists) is None
        assert time.monotonic() - t < 0.8 and "recorder" in procs.procs
        assert procs.stop("recorder") == 0  # not signalled again: it ends after its 1 s
        assert (tmp_path / "recorder.log").read_text().split() == ["up", "sigint", "1"]
    finally:
        procs.stop_all()


def test_bag_closed_needs_the_metadata_and_the_recorders_word(tmp_path):
    from archie_bringup.walk_run import _bag_closed
    bag, log = tmp_path / "bag", tmp_path / "recorder.log"
    bag.mkdir()
    log.write_text("[INFO] [1.0] [recorder_node]: recording 24 topics\n")
    assert not _bag_closed(bag, log)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    assert not _bag_closed(bag, log)
    log.write_text(log.read_text() + "[recorder_node] closed bag /x/bag: 10 messages (/clock: 10); 1 flushes\n")
    assert _bag_closed(bag, log)
    log.write_text(log.read_text() + "[recorder_node] closed bag /x/bag: 3 messages; NOT closed complete: run ...\n")
    assert not _bag_closed(bag, log)


def test_the_gait_nodes_refusal_is_the_reason(tmp_path):
    from archie_bringup.walk_run import _gait_refusal
    log = tmp_path / "gait.log"
    log.write_text("[FATAL] [1797441756.79] [gait_node]: refusing to start: step_lengths_m: unreachable at sample 833\n")
    assert _gait_refusal(log) == "step_lengths_m: unreachable at sample 833"
    assert _gait_refusal(tmp_path / "none.log") == ""


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="/proc is Linux only")
def test_the_timeline_starts_at_the_process_start():
    code = "import time; time.sleep(0.3); from archie_bringup.walk_run import process_age_s; print(process_age_s())"
    age = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert 0.3 <= age < 10.0


def test_node_exec_runs_the_script_and_keeps_its_exit_status(tmp_path):
    """archie_bringup.node_exec runs a console script as __main__ with its arguments and ends
    with the status of its SystemExit (without the interpreter's teardown)."""
    script = tmp_path / "fake_node"
    script.write_text("import sys\nprint('argv', sys.argv[1:], __name__, flush=True)\nsys.exit(int(sys.argv[1]))\n")
    for code in (0, 3):
        r = subprocess.run([sys.executable, "-P", "-m", "archie_bringup.node_exec", str(script), str(code), "x"],
                           capture_output=True, text=True, timeout=30)
        assert r.returncode == code and f"argv ['{code}', 'x'] __main__" in r.stdout
    script.write_text("raise ValueError('boom')\n")  # a crash keeps its traceback (the walk names it)
    r = subprocess.run([sys.executable, "-P", "-m", "archie_bringup.node_exec", str(script)],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 1 and "Traceback" in r.stderr and "ValueError: boom" in r.stderr
