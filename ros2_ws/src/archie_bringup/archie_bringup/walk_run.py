"""`archie_walk`: the main job. Starts the hardware stand-in, the gait node, the torque node
and the recorder as separate processes talking over DDS on localhost, walks the robot,
closes the bag, analyses it, renders a video and writes a run folder:

    runs/<stamp>/bag/            rosbag2 (mcap by default)
    runs/<stamp>/params/         the parameter files each node was started with
    runs/<stamp>/logs/           each process's output
    runs/<stamp>/analysis/       figures, CSVs, report.md, summary.json (archie_analyze)
    runs/<stamp>/summary.json    distance, fell, worst ZMP margin, peak torques, real-time factor
    runs/<stamp>/summary.md
    runs/<stamp>/video.gif       the walk rendered from the bag (archie_video; --no-video skips it)

The node processes start together (the gait and torque nodes, whose start-ups are the longest,
a moment first; archie_walk plans nothing: the gait node does); tick 0 waits for matched endpoints
and the live monitor's discovery of every node; the walk ends with the simulator's final
/sim/status, the recorder is stopped last (docs/bringup.md, start-up and shutdown).
Supervision (archie_bringup.supervisor): every node process is watched every 0.1 s (exit, and a
stopped process: named at once, a fault after --stall-timeout), and every node of the per-tick
chain by its topics (the live monitor reports which node owes its message: a node that runs but
does not publish is named after 0.5 s, a fault after --stall-timeout); a node that dies or
stalls is named on stderr, the others are stopped (simulator, then the other nodes and the
monitor together, recorder last so the bag closes) and the summary says why. The node
processes get the parent-death signal SIGKILL (prctl), so none outlives archie_walk, even
after SIGKILL of it; SIGINT, SIGTERM and SIGHUP stop the nodes in the same order and write the
summary. ROS_DOMAIN_ID: --domain-id, else an
exported ROS_DOMAIN_ID, else a free one (a lock file /tmp/archie_walk_domain_<id>.lock held for
the run, so concurrent walks never share a domain). DDS binds to loopback only (a Fast DDS
profile, run/params/fastdds_localhost.xml; docs/bringup.md).

Exit status 0 only if the robot walked forward at least `--min-distance` (default: the
planned distance minus 5 cm, i.e. 0.55 m for the paper's 0.60 m walk), did not fall, and the
bag holds every tick the simulator stepped (its per-tick topics: ticks + 1 messages each; in
lockstep also at least one reference and command message per stepped tick).
"""
from __future__ import annotations

from archie_interfaces import topics
import argparse
import fcntl
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path

import yaml

from .supervisor import LIVENESS_TOPICS, LineReports, Supervisor, parent_death_signal
from .walk_summary import control_summary, format_summary_md, lockstep_retries, missing_messages, run_summary

EXIT_OK, EXIT_WALK_FAILED, EXIT_BAD_OPTIONS, EXIT_PIPELINE_FAILED = 0, 1, 2, 3
EXIT_NODE_DIED, EXIT_NODE_STALLED, EXIT_TIMEOUT = 4, 5, 6
EXIT_CODES_TEXT = """exit status:
  0    success: walked at least --min-distance, no fall, complete bag
  1    the walk failed: fell, too short, the simulator's state went non-finite, the bag is
       incomplete (the reason is on stderr and in summary.md)
  2    bad options (or the walk cannot be planned)
  3    pipeline failed: nodes did not come up, no bag or an unreadable bag
  4    a node process died during the walk (named on stderr and in summary.md)
  5    a node process stalled: stopped (SIGSTOP, a debugger) or silent (runs but does not publish
       its per-tick topic) for --stall-timeout
  6    the walk did not finish within --timeout
  128+N  ended by signal N (130 SIGINT, 143 SIGTERM, 129 SIGHUP): nodes stopped, summary written"""


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every option with its default; description and epilog as written."""


class _Refused(ValueError):
    """Bad options found after the first node started (a --sim-params value refused): exit 2.
    The walk's parameters refused by the gait's rules (archie_gait.params.validate) end the
    gait node with exit 2, reported the same way."""


class _Interrupted(Exception):
    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _install_signal_handlers() -> None:
    """SIGINT, SIGTERM, SIGHUP raise _Interrupted once (later ones are ignored while the nodes
    are stopped and the summary is written)."""
    def handler(signum, _frame):
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(sig, signal.SIG_IGN)
        raise _Interrupted(signum)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, handler)


MAX_DOMAIN_ID = 232  # the DDS port formula's limit; ROS 2 recommends 0..101 on Linux


def _valid_domain(domain: int, what: str) -> int:
    if not 0 <= domain <= MAX_DOMAIN_ID:
        raise ValueError(f"{what} {domain} is outside 0..{MAX_DOMAIN_ID} (ROS 2 recommends 0..101 on Linux)")
    return domain


def choose_domain_id(requested: int | None, environ: dict) -> tuple[int, object | None]:
    """(domain id, held lock file or None): `requested` (--domain-id), else an exported
    ROS_DOMAIN_ID, else the first free one of 1..100 in a random order, a free one being one
    whose lock file /tmp/archie_walk_domain_<id>.lock this process could lock (held for the run).
    ValueError for an id outside 0..MAX_DOMAIN_ID (Fast DDS computes no ports beyond it)."""
    if requested is not None:
        return _valid_domain(requested, "--domain-id"), None
    exported = environ.get("ROS_DOMAIN_ID", "").strip()
    if exported:
        if not exported.isdigit():
            raise ValueError(f"exported ROS_DOMAIN_ID={exported!r} is not a non-negative integer")
        return _valid_domain(int(exported), "exported ROS_DOMAIN_ID"), None
    ids = list(range(1, 101))
    random.shuffle(ids)
    for d in ids:
        f = open(Path(tempfile.gettempdir()) / f"archie_walk_domain_{d}.lock", "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        return d, f
    raise RuntimeError("no free ROS domain id in 1..100 (every /tmp/archie_walk_domain_*.lock is held)")


FASTDDS_LOCALHOST_PROFILE = """<?xml version="1.0" encoding="UTF-8"?>
<!-- archie_walk: Fast DDS over UDPv4 on the loopback interface only (docs/bringup.md): every
     socket bound to 127.0.0.1, discovery by unicast to the local participants (initial peers
     127.0.0.1, participant ids 0..31). For a multi-host setup do not use this file. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>archie_udp_loopback</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="archie_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>archie_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <defaultUnicastLocatorList>
        <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
      </defaultUnicastLocatorList>
      <builtin>
        <discovery_config>
          <!-- every node starts at once (archie_walk): a participant announces itself for 2 s
               (20 x 0.1 s, default 5 x 0.1 s), so one whose sockets were not yet open at the
               others' first announcements is found without waiting for the 3 s lease
               announcement; then every 1 s -->
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
        </discovery_config>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
      </builtin>
    </rtps>
  </participant>
  <!-- reliable writers send a heartbeat every 0.1 s (default 3 s): the readers' acknowledgement
       of the last samples comes within 0.1 s, so the simulator's wait for its final messages to
       be acknowledged (wait_for_all_acked at the end of the run) ends at once instead of after
       its 2 s limit, and a reader that fell behind is told of what it missed sooner -->
  <publisher profile_name="archie_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </publisher>
</profiles>
"""


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="archie_walk", description=__doc__, epilog=EXIT_CODES_TEXT,
                                formatter_class=_HelpFormatter)
    p.add_argument("--steps", type=int, default=2,
                   help="number of forward steps before the closing step (the paper's example: 2)")
    p.add_argument("--step-length", type=float, nargs="+", default=[0.30],
                   help="step length(s) in m: one value for all steps or one per step")
    p.add_argument("--mode", choices=("stabilized", "feedforward"), default="stabilized",
                   help="the torque node's mode: stabilized (the balance controller closes the loop on the IMU, "
                        "encoders and ankle F/T sensors; docs/control.md) or feedforward (the plan and its "
                        "Newton-Euler torques, open loop: the paper's example)")
    p.add_argument("--time-mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="lockstep: the simulator steps when the tick's command arrived (reproducible); "
                        "realtime: wall-clock paced")
    p.add_argument("--control-rate-hz", type=float, default=None,
                   help="control tick rate of gait, torque and sim nodes (default 200 lockstep, 100 realtime)")
    p.add_argument("--lookahead-ticks", type=int, default=None,
                   help="gait publishes this many ticks ahead of the clock (default 3 lockstep, 0 realtime; 0..10)")
    p.add_argument("--sched", choices=("auto", "batch", "other"), default="auto",
                   help="Linux scheduling policy of the node processes: batch (SCHED_BATCH: a woken process "
                        "does not preempt the running one; for throughput) or other (SCHED_OTHER, the usual "
                        "policy; for latency); auto (default) = batch in lockstep, other in realtime")
    p.add_argument("--gui", action="store_true", help="pybullet GUI (needs a display)")
    p.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="bag storage format")
    p.add_argument("--out", type=Path, default=None, help="run folder (default runs/<date-time>)")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (None: an exported ROS_DOMAIN_ID, else a free one of 1..100, locked for the run)")
    p.add_argument("--min-distance", type=float, default=None, help="success threshold in m (default: planned distance - 0.05)")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock limit of the walk in s")
    p.add_argument("--no-analysis", action="store_true", help="skip the figures (summary still written)")
    p.add_argument("--stall-timeout", type=float, default=5.0, metavar="S",
                   help="a node process stopped (SIGSTOP, a debugger) or silent (running, but its per-tick topic "
                        "missing: the gait's reference, the torque node's command, the simulator's clock, the "
                        f"state publisher's {topics.TF.name}) this long in wall seconds ends the walk (exit 5); a stop is named "
                        "on stderr at once, a silence after 0.5 s; a shorter one is ridden out")
    p.add_argument("--sim-params", type=Path, default=None, metavar="FILE",
                   help="YAML mapping of further sim_node parameters (pushes, terrain, model mismatch: docs/sim.md), "
                        "merged over the walk's own")
    p.add_argument("--no-video", action="store_true", help="skip the run's video (video.gif/.mp4 from the bag)")
    p.add_argument("--video-interval", type=float, default=0.1, help="sim time between video frames in s")
    p.add_argument("--foxglove", action="store_true",
                   help="start archie_foxglove_bridge: a live view for Foxglove at ws://127.0.0.1:PORT")
    p.add_argument("--foxglove-port", type=int, default=8765, help="the bridge's WebSocket port")
    a = p.parse_args(argv)
    if a.steps < 1:
        p.error("--steps must be at least 1")
    if len(a.step_length) not in (1, a.steps):
        p.error(f"--step-length takes 1 or {a.steps} values")
    if any(not 0.0 < s <= 0.45 for s in a.step_length):
        p.error("--step-length values must be in (0, 0.45] m")
    if a.lookahead_ticks is None:
        # lockstep buffers future commands: publishing ahead takes the gait -> torque -> sim
        # round trip off the critical path (measured: 1 tick 0.92x real time, 3 ticks 1.09x)
        a.lookahead_ticks = 3 if a.time_mode == "lockstep" else 0
    if not 0 <= a.lookahead_ticks <= 10:
        p.error("--lookahead-ticks must be in 0..10")
    if not 0.1 <= a.stall_timeout <= 600:
        p.error("--stall-timeout must be in [0.1, 600] s")
    if a.sched == "auto":
        # a lockstep run is a throughput job: measured 10-20 % faster under SCHED_BATCH (README)
        a.sched = "batch" if a.time_mode == "lockstep" else "other"
    if a.control_rate_hz is None:
        a.control_rate_hz = 200.0 if a.time_mode == "lockstep" else 100.0
    if a.control_rate_hz not in (50.0, 100.0, 200.0, 250.0, 500.0, 1000.0):
        p.error("--control-rate-hz must divide the 1 kHz physics rate: 50, 100, 200, 250, 500 or 1000")
    return a


def sched_policy(name: str) -> int | None:
    """os.SCHED_BATCH / os.SCHED_OTHER for 'batch' / 'other'; None where the OS has no such policy."""
    return getattr(os, {"batch": "SCHED_BATCH", "other": "SCHED_OTHER"}[name], None)


def _set_own_policy(policy: int) -> None:
    """In the child before exec; a refusal (a restricted container) leaves the policy as it was."""
    try:
        os.sched_setscheduler(0, policy, os.sched_param(0))
    except OSError:
        pass


def _policy_of(pid: int) -> int | None:
    try:
        return os.sched_getscheduler(pid)
    except OSError:  # the process has already ended
        return None


class Processes:
    """The node processes of one run; all are stopped by PID however the run ends.
    `sched`: Linux scheduling policy set in each child before exec, so all its threads inherit it."""

    def __init__(self, env: dict, log_dir: Path, sched: int | None = None):
        self.env, self.log_dir, self.procs, self.sched = env, log_dir, {}, sched
        self.sched_refused: list[str] = []  # processes that kept another policy
        self.stalled: set[str] = set()  # stalled nodes (the supervisor's fault): SIGKILL after stalled_grace_s
        self.stalled_grace_s = 2.0
        self.interrupted: set[str] = set()  # processes sent their SIGINT (interrupt)
        self.exited: dict[str, float] = {}  # monotonic time each stopped process was seen ended

    def start(self, name: str, exe: str, params_file: Path) -> subprocess.Popen:
        """Start console script `exe` of the venv with its parameter file, through
        archie_bringup.node_exec: the script as it is, its process ended without the
        interpreter's teardown once the node's main returned (0.2-0.35 s per node)."""
        cmd = [sys.executable, "-P", "-m", "archie_bringup.node_exec", str(Path(sys.executable).parent / exe),
               "--ros-args", "--params-file", str(params_file)]
        return self.start_cmd(name, cmd)

    def start_cmd(self, name: str, cmd: list[str], pass_fds=()) -> subprocess.Popen:
        log = open(self.log_dir / f"{name}.log", "wb")
        policy = self.sched

        def preexec():  # in the child: dies with archie_walk (SIGKILL included), scheduling policy
            parent_death_signal()
            if policy is not None:
                _set_own_policy(policy)
        proc = subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=preexec, pass_fds=tuple(pass_fds))
        if policy is not None and _policy_of(proc.pid) not in (policy, None):
            print(f"[archie_walk] {name}: could not set scheduling policy {policy}; runs with "
                  f"{_policy_of(proc.pid)}", file=sys.stderr)
            self.sched_refused.append(name)
        self.procs[name] = (proc, log)
        return proc

    def stop(self, name: str, timeout: float = 20.0, done=None) -> int | None:
        return self.stop_together([name], timeout, done=done).get(name)

    def interrupt(self, names) -> None:
        """SIGINT now to each running process of `names`, once (a process already told is not
        told again: a second SIGINT could cut its shutdown, e.g. the bag's close, short)."""
        for name in names:
            if name in self.procs and name not in self.interrupted:
                self.interrupted.add(name)
                proc = self.procs[name][0]
                if proc.poll() is None:
                    self._interrupt(proc)

    @staticmethod
    def _interrupt(proc: subprocess.Popen) -> None:
        """SIGINT; a stopped process (SIGSTOP, a debugger) is continued so it can act on it."""
        proc.send_signal(signal.SIGINT)
        from .supervisor import process_state
        if process_state(proc.pid) in ("T", "t"):
            try:
                os.kill(proc.pid, signal.SIGCONT)
            except ProcessLookupError:
                pass

    @staticmethod
    def _kill(name: str, proc: subprocess.Popen) -> None:
        """SIGKILL to the process group; waits at most 5 s (a process in an uninterruptible
        state, e.g. a frozen cgroup, dies only when it can: its parent-death signal is SIGKILL too)."""
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            from .supervisor import process_state
            print(f"[archie_walk] {name} (pid {proc.pid}) did not end after SIGKILL (state "
                  f"{process_state(proc.pid)}); it ends when the kernel lets it", file=sys.stderr, flush=True)

    def stop_together(self, names, timeout: float = 20.0, done=None, grace: dict | None = None) -> dict[str, int | None]:
        """SIGINT to every process of `names` at once, then wait for all of them (together at
        most `timeout` s; SIGKILL to the process group of any still running): the nodes' own
        shutdowns (rclpy, DDS participant) overlap instead of adding up. `grace` {name: s}: that
        process may end by itself first, its SIGINT comes only after that long (and its timeout
        then). `done()`: a condition that ends the wait early while processes still run: they
        stay in `procs`, signalled (a later stop reaps them), their codes None. Each exit is seen
        within 5 ms (`exited`: its monotonic time)."""
        grace = grace or {}
        self.interrupt([n for n in names if n not in grace])
        t_start = time.monotonic()
        waiting = {n: self.procs[n] for n in names if n in self.procs}
        # a stalled node (the supervisor's fault) gets `stalled_grace_s`: it may never act on SIGINT
        ends = {n: t_start + grace.get(n, 0.0) + (min(timeout, self.stalled_grace_s) if n in self.stalled else timeout)
                for n in waiting}
        pending = dict(waiting)
        while pending:
            now = time.monotonic()
            for name, (proc, _) in list(pending.items()):
                if name in grace and now - t_start >= grace[name]:
                    self.interrupt([name])
                killed = proc.poll() is None and now >= ends[name]
                if killed:
                    self._kill(name, proc)  # may leave it running (a frozen cgroup): not waited for again
                if proc.returncode is not None or killed:
                    self.exited[name] = time.monotonic()
                    del pending[name]
            if pending and done is not None and done():
                break
            if pending:
                time.sleep(0.005)
        codes = {}
        for name, (proc, log) in waiting.items():
            if name in pending:
                codes[name] = None
                continue
            self.procs.pop(name, None)
            log.close()
            codes[name] = proc.returncode
        return codes

    def cpu_seconds(self) -> dict[str, float]:
        """CPU time (user + system, s) used so far by each running process and its reaped
        children (the gait node's planning child, archie_gait.plan_worker) (Linux /proc; empty
        elsewhere)."""
        out = {}
        tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
        for name, (proc, _) in self.procs.items():
            try:
                fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
                out[name] = sum(int(f) for f in fields[11:15]) / tick  # utime, stime, cutime, cstime
            except (OSError, IndexError, ValueError):
                pass
        return out

    def stop_all(self, keep=()):
        for name in list(self.procs):
            if name not in keep:
                self.stop(name)


def _is_ready(ready: Path, monitor: subprocess.Popen) -> bool:
    """True once the monitor saw every node's endpoints (DDS discovery done; its ready file);
    RuntimeError if it gave up (its --timeout) or exited first."""
    if ready.exists():
        text = ready.read_text().strip()
        if text == "ready":
            return True
        if text:
            raise RuntimeError(f"nodes did not come up: {text}")
    if monitor.poll() is not None:
        raise RuntimeError(f"the live monitor exited with {monitor.returncode}")
    return False


SIM_EXIT_MEANING = {0: "run finished", 2: "bad parameters", 3: "the robot fell",
                    4: "lockstep timeout: a tick's command never came",
                    5: "non-finite simulator state: the physics diverged"}


def _log_tails(log_dir: Path, names=("sim", "gait", "torque", "recorder"), lines: int = 8) -> str:
    """The last lines of each node's log, for a failed run's message (CI shows only stderr)."""
    out = []
    for name in names:
        path = log_dir / f"{name}.log"
        if path.exists():
            tail = path.read_text(errors="replace").splitlines()[-lines:]
            out.append(f"--- {path.name} (last {len(tail)} lines)\n" + "\n".join(tail))
    return "\n".join(out)


def _render_video(bag_dir: Path, out: Path, interval_s: float) -> dict | None:
    """The run's video from its bag (archie_viz.video); a failure is reported, not fatal."""
    from archie_viz.video import render_video
    try:
        video = render_video(bag_dir, out, interval_s)
    except Exception as exc:  # noqa: BLE001 - the walk's result stands without its video
        print(f"[archie_walk] no video: {exc}", file=sys.stderr)
        return None
    print(f"[archie_walk] video {video['path']}: {video['frames']} frames every {interval_s} s, "
          f"rendered in {video['render_s']} s", flush=True)
    return video


# node processes whose end the recorder need not wait for: they publish no recorded topic
PUBLISHES_NOTHING = ("monitor",)
# wall s the simulator may take after its final /sim/status to end by itself (its wait for the last
# messages' acknowledgements is at most 2 s), before it is sent SIGINT
SIM_EXIT_GRACE_S = 10.0


def _bag_closed(bag_dir: Path, log: Path) -> bool:
    """The recorder closed the bag complete: its metadata.yaml is written and its log says
    'closed bag' without 'NOT closed complete' (what is left of its exit is the process's own)."""
    if not (bag_dir / "metadata.yaml").exists():
        return False
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return False
    lines = [ln for ln in text.splitlines() if "closed bag" in ln]
    return bool(lines) and "NOT closed complete" not in lines[-1]


# recorder_node's exit codes (docs/bags.md): a full disk stops the walk with its reason
RECORDER_EXIT_MEANING = {2: "bad parameters or output directory", 3: "disk full: the bag is readable after "
                         "archie_bag_info --repair", 4: "a bag write failed"}


def monitor_waits() -> list[str]:
    """The live monitor's start condition: every node's endpoints discovered ('[pub:]TOPIC=N':
    N subscribers, or with pub: N publishers). The gait plans in its constructor and can come
    up last."""
    # /joint_states and the pelvis odometry: the recorder and archie_state_publisher; /tf: the recorder
    # The simulator starts together with the other nodes and checks its own endpoints matched
    # (sim_node start_*); these are the others: /archie/joint_command's readers are the
    # simulator and the recorder; /sim/status: the recorder (the monitor subscribes once all
    # this holds, which opens the simulator's start gate); the torque node's /dynamics/*: the recorder.
    subs = {topics.JOINT_STATES: 2, topics.GAIT_REFERENCE: 2, topics.JOINT_COMMAND: 2,
            topics.SIM_PELVIS_ODOMETRY: 2, topics.SIM_STATUS: 1, topics.TF: 1,
            topics.DYNAMICS_ZMP: 1, topics.DYNAMICS_ADMISSIBILITY: 1,
            **{topics.DYNAMICS_FOOT_WRENCH[leg]: 1 for leg in topics.DYNAMICS_FOOT_WRENCH}}
    pubs = {topics.GAIT_REFERENCE: 1, topics.JOINT_COMMAND: 1, topics.TF: 1, topics.DYNAMICS_ZMP: 1}
    # the monitor counts its own liveness readers too (the graph holds its own endpoints): without
    # them /gait/reference's 2 could be the recorder alone, not the torque node (measured: tick 0
    # before the torque node was up, then a lockstep retry), and /tf's 1 the monitor alone
    own = {t.name for t in LIVENESS_TOPICS.values()}
    return ([f"{t.name}={n + (t.name in own)}" for t, n in subs.items()]
            + [f"pub:{t.name}={n}" for t, n in pubs.items()])


# the publishers of the liveness topics (archie_bringup.supervisor.TopicLiveness) -> process names
LIVENESS_NAMES = {topics.SIM: "sim", topics.GAIT: "gait", topics.TORQUE: "torque",
                  topics.STATE_PUBLISHER: "state_publisher"}


def clock_gap_s(time_mode: str, sim_params: dict) -> float:
    """Wall s without any /clock message after which the simulator is silent: in lockstep it
    re-publishes its clock every clock_republish_period_s (0.5 s) while it waits for a command,
    checked every 0.05 s (plus the monitor's 0.05 s sampling); in realtime it publishes every tick."""
    if time_mode == "lockstep":
        return float(sim_params.get("clock_republish_period_s", 0.5)) + 0.1
    return 0.1 + 1.0 / float(sim_params.get("control_rate_hz", 100.0))


# wall s between the simulator's start condition and tick 0 in lockstep (was 0.5 when the
# simulator was started after the other nodes' discovery)
LOCKSTEP_START_GRACE_S = 0.0
# realtime (no tick waits for its command): for the torque node's command publisher to be matched
# by the simulator too (the start gate sees it discovered by the monitor). Was 5.0 s, from when
# discovery itself was awaited this way; measured with the gate: 0.3 s and 5 s both lose the
# commands of the same first ticks (0.025-0.045 s: the pipeline's first round trips)
REALTIME_START_GRACE_S = 0.5


# sim s the simulator runs past the planned walk (the robot stands still)
SIM_EXTRA_S = 1.0


def node_parameters(a: argparse.Namespace, plan_duration_s: float | None, bag_dir: Path) -> dict[str, dict]:
    """Parameter files for the nodes (ROS params-file layout); the simulator's duration_s is the
    plan's duration + SIM_EXTRA_S (None: not known yet, to be set before its file is written)."""
    lengths = a.step_length * a.steps if len(a.step_length) == 1 else a.step_length
    sim_time = {"use_sim_time": True}
    return {
        "sim": {"sim_node": {"ros__parameters": {
            "time_mode": a.time_mode, "gui": bool(a.gui),
            "duration_s": None if plan_duration_s is None else float(plan_duration_s + SIM_EXTRA_S),
            "control_rate_hz": a.control_rate_hz,
            # tick 0 waits for matched endpoints (below, and the live monitor's subscription, which
            # it makes once every node's endpoints are discovered); in lockstep also the gait's first
            # reference for its matched readers, and a late tick is re-sent: no grace. Realtime does
            # not wait for commands: a short grace (REALTIME_START_GRACE_S)
            "start_grace_s": LOCKSTEP_START_GRACE_S if a.time_mode == "lockstep" else REALTIME_START_GRACE_S,
            # the recorder has matched every measurement topic before tick 0 (discovery can take
            # longer than start_grace_s on a loaded machine)
            "start_subscribers": 1, "start_wait_s": 60.0,
            # every clock reader matched before tick 0: gait (its own and rclpy's time source),
            # torque (time source), recorder (recorded and time source), state publisher (time
            # source), the live monitor's liveness reader; a reader discovered but not yet
            # matched would miss tick 0 and cost start-up retries
            "start_clock_subscribers": 7,
            # and both status readers, the recorder and the live monitor
            "start_status_subscribers": 2,
            # stabilized: tick 0's measurements must reach the torque node, which answers a tick only with them
            "start_sensor_subscribers": 2 if getattr(a, "mode", "feedforward") == "stabilized" else 0}}},
        "gait": {"gait_node": {"ros__parameters": {
            **sim_time, "autostart": True, "step_lengths_m": [float(x) for x in lengths],
            "lookahead_ticks": int(a.lookahead_ticks),
            # the recorder, the torque node and the live monitor's liveness reader matched on the
            # reference topic before the first reference (the bag must hold every tick; a
            # reference the torque node missed would cost a lockstep retry)
            "start_subscribers": 3 if a.time_mode == "lockstep" else 0,
            "control_rate_hz": a.control_rate_hz}}},
        "torque": {"torque_node": {"ros__parameters": {**sim_time, "mode": getattr(a, "mode", "feedforward")}}},
        "recorder": {"recorder_node": {"ros__parameters": {
            **sim_time, "output_dir": str(bag_dir), "storage": a.storage}}},
        "state_publisher": {"archie_state_publisher": {"ros__parameters": dict(sim_time)}},
        **({"foxglove": {"archie_foxglove_bridge": {"ros__parameters": {"port": int(a.foxglove_port)}}}}
           if getattr(a, "foxglove", False) else {}),
    }


def _preimport_analysis() -> threading.Thread:
    """Import the bag analysis (scipy & co., about 1 s) in a thread, so the summary waits less:
    in lockstep from tick 0 (the pipeline leaves most of a core idle and no tick runs without its
    command), in realtime while the nodes stop (after the simulator's end: no per-tick message is
    then at stake). Once per process: a second call returns the first thread."""
    if _PREIMPORT:
        return _PREIMPORT[0]

    def work():
        try:
            import archie_analysis.core  # noqa: F401
        except Exception:  # noqa: BLE001 - the summary imports it again and reports the error
            pass
    t = threading.Thread(target=work, name="preimport-analysis", daemon=True)
    t.start()
    _PREIMPORT.append(t)
    return t


_PREIMPORT: list[threading.Thread] = []  # joined before the analysis (it forks only with no other thread)


def process_age_s() -> float:
    """Wall s since this process was started (exec), from /proc/self/stat (10 ms resolution;
    0 where there is no /proc): the timeline then includes the interpreter's start and imports."""
    try:
        start_ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        return max(0.0, time.clock_gettime(time.CLOCK_BOOTTIME) - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, IndexError, ValueError, AttributeError):
        return 0.0


def planned_duration_s(lengths, control_rate_hz: float) -> float:
    """The walk's duration (sim s): the ticks of the gait's timeline of phases
    (GaitParams.walk_ticks: what plan_walk's duration_s is), without the model, numpy and the
    plan (0.7 s): the simulator starts without waiting for them. The gait node plans the walk
    itself and refuses a walk that breaks the plan's rules (an unreachable step: its exit 2,
    reported as the walk that cannot be planned)."""
    from archie_gait.params import GaitParams

    params = GaitParams(step_lengths_m=tuple(float(x) for x in lengths), control_dt_s=1.0 / control_rate_hz)
    return params.walk_ticks() * params.control_dt_s


def _gait_refusal(log: Path) -> str:
    """The gait node's reason for refusing to start ('refusing to start: ...' in its log), or ''."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return ""
    marker = "refusing to start: "
    lines = [ln for ln in text.splitlines() if marker in ln]
    return lines[-1].split(marker, 1)[1].strip() if lines else ""


def main(argv=None) -> int:
    t_main = time.monotonic()
    t_exec = t_main - process_age_s()  # the timeline's origin: the process's start
    a = parse_args(argv)
    lengths = a.step_length * a.steps if len(a.step_length) == 1 else a.step_length
    planned_distance = float(sum(lengths))
    min_distance = a.min_distance if a.min_distance is not None else planned_distance - 0.05

    run = a.out or Path("runs") / datetime.now().strftime("%Y%m%d-%H%M%S")
    for sub in ("params", "logs"):
        (run / sub).mkdir(parents=True, exist_ok=True)
    bag_dir = run / "bag"
    env = dict(os.environ)
    try:
        domain_id, domain_lock = choose_domain_id(a.domain_id, os.environ)
    except (RuntimeError, ValueError) as exc:
        print(f"archie_walk: error: {exc}", file=sys.stderr)
        return EXIT_BAD_OPTIONS
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if not (env.get("FASTDDS_DEFAULT_PROFILES_FILE") or env.get("FASTRTPS_DEFAULT_PROFILES_FILE")):
        profile = run / "params" / "fastdds_localhost.xml"  # sockets on loopback only (docs/bringup.md)
        profile.write_text(FASTDDS_LOCALHOST_PROFILE)
        # Fast DDS 2.x (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE, 3.x FASTDDS_DEFAULT_PROFILES_FILE
        env["FASTDDS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(profile.resolve())
        env.pop("FASTDDS_BUILTIN_TRANSPORTS", None)  # the profile's UDPv4 transport is the only one
        # The profile keeps discovery on this host by itself. rmw_fastrtps's LOCALHOST range would
        # add a transport of its own with sockets on every interface (measured with ss), so the
        # nodes get the range that leaves the transports to the profile.
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    # Fast DDS over UDP loopback, not shared memory: a reader that falls behind (the recorder
    # stopped 0.5-1.5 s mid-walk) gets what it missed re-sent from the writers' history over
    # UDP, while over shared memory the writer's 512 KB segment is overwritten and those
    # samples are lost for good (measured; CPU within the noise of the default transports).
    if "FASTDDS_DEFAULT_PROFILES_FILE" not in env:
        env.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    env.setdefault("ROS_LOG_DIR", str(run / "logs" / "ros"))
    env["PYTHONUNBUFFERED"] = "1"

    params = node_parameters(a, None, bag_dir)  # the simulator's duration_s: once the walk's duration is known
    extra_sim = None
    if a.sim_params is not None:
        try:
            extra_sim = yaml.safe_load(a.sim_params.read_text())
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            print(f"archie_walk: error: --sim-params {a.sim_params}: {str(exc).splitlines()[0]}", file=sys.stderr)
            return EXIT_BAD_OPTIONS
    files = {name: run / "params" / f"{name}.yaml" for name in params}

    def write_params(name: str) -> Path:
        files[name].write_text(yaml.safe_dump(params[name], sort_keys=False))
        return files[name]

    procs = Processes(env, run / "logs", sched_policy(a.sched))
    live_path = run / "live.json"
    sim = None
    sim_code = None
    liveness = None
    wall = 0.0
    cpu_walk: dict[str, float] = {}
    cpu_startup: dict[str, float] = {}  # CPU s of each process from its start to the start gate
    sim_finished = [False]  # the monitor saw the simulator's final /sim/status
    failure, failure_code = None, None  # why the run failed (one line) and the exit status
    supervisor = Supervisor(period_s=0.1, stall_timeout_s=a.stall_timeout)
    _install_signal_handlers()
    # wall s since archie_walk's process started: where the run's time goes
    timeline: dict[str, float] = {"imported": round(t_main - t_exec, 3)}

    def mark(event: str) -> None:
        timeline[event] = round(time.monotonic() - t_exec, 3)
    try:
        # The gait and torque nodes first: their start-ups are among the longest (the gait imports
        # scipy and plans the walk: with the simulator's start-up the critical path to tick 0).
        # Then every other node at once, the simulator first (its duration_s: the ticks of the
        # gait's timeline, planned_duration_s, no model or plan). Tick 0 waits for matched
        # endpoints (sim_node start_*), the gait's first reference for its matched readers, and
        # the simulator's start for the live monitor, which subscribes to /sim/status only once
        # it has discovered every node's endpoints (monitor_waits). No fixed waits.
        t0 = time.monotonic()
        mark("start")
        procs.start("gait", "gait_node", write_params("gait"))
        procs.start("torque", "torque_node", write_params("torque"))
        if extra_sim is not None:
            from archie_sim.sim_config import flat_sim_parameters
            try:
                extra_sim = flat_sim_parameters(extra_sim)
            except ValueError as exc:
                raise _Refused(f"--sim-params {a.sim_params}: {exc}") from None
            params["sim"]["sim_node"]["ros__parameters"].update(extra_sim)  # the node's spec validates them
        duration_s = planned_duration_s(lengths, a.control_rate_hz)
        mark("planned")
        sim_parameters = params["sim"]["sim_node"]["ros__parameters"]
        if sim_parameters.get("duration_s") is None:  # not set by --sim-params
            sim_parameters["duration_s"] = float(duration_s + SIM_EXTRA_S)
        sim = procs.start("sim", "sim_node", write_params("sim"))
        procs.start("recorder", "recorder_node", write_params("recorder"))
        procs.start("state_publisher", "archie_state_publisher", write_params("state_publisher"))
        if a.foxglove:
            procs.start("foxglove", "archie_foxglove_bridge", write_params("foxglove"))
            print(f"[archie_walk] Foxglove live view: open ws://127.0.0.1:{a.foxglove_port} "
                  "(layout: docs/foxglove_layout.json)", flush=True)
        # topic liveness: the monitor reports who owes a per-tick message through a pipe
        liveness_read, liveness_write = os.pipe()
        try:
            monitor = procs.start_cmd("monitor", [
                sys.executable, "-m", "archie_bringup.walk_monitor", "--ready", str(run / "logs" / "ready"),
                "--out", str(live_path), "--timeout", "60", "--liveness-fd", str(liveness_write),
                "--clock-gap", str(clock_gap_s(a.time_mode, params["sim"]["sim_node"]["ros__parameters"])),
                "--wait", *monitor_waits()], pass_fds=(liveness_write,))
        finally:
            os.close(liveness_write)
        print(f"[archie_walk] run folder {run}  (ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, {a.time_mode}, "
              f"{len(lengths)} steps {lengths} m, plan {duration_s:.2f} s, sched {a.sched})", flush=True)
        liveness = LineReports(liveness_read)
        mark("nodes_started")
        for name, (proc, _) in procs.procs.items():
            meanings = RECORDER_EXIT_MEANING if name == "recorder" else None
            supervisor.watch(name, proc, may_exit=name == "sim", exit_meanings=meanings)

        def read_liveness():  # the monitor's reports; the first with a /clock marks tick 0 (0.05 s sampling)
            report = liveness.read()
            if report is not None and report.get("clock_s") is not None and "first_clock" not in timeline:
                timeline["first_clock"] = round(float(report.get("t", time.monotonic())) - t_exec, 3)
                if a.time_mode == "lockstep":
                    _preimport_analysis()  # beside the walk (see there)
            if report is not None and report.get("finished"):
                sim_finished[0] = True
            return report
        supervisor.watch_liveness(read_liveness, LIVENESS_NAMES, source="monitor")
        cpu_start: dict[str, float] = {}
        cpu_now: dict[str, float] = {}
        last_cpu = [0.0]

        def on_tick():  # the start gate, then CPU sampled: a process's last value is <= 0.25 s old
            if "ready" not in timeline:
                if _is_ready(run / "logs" / "ready", monitor):
                    mark("ready")
                    supervisor.period_s = 0.05
                    cpu_start.update(procs.cpu_seconds())
                    cpu_now.update(cpu_start)
                return
            if time.monotonic() - last_cpu[0] >= 0.25:
                cpu_now.update(procs.cpu_seconds())
                last_cpu[0] = time.monotonic()
        # start-up is bounded by the monitor's --timeout (60 s); --timeout is for the walk
        supervisor.period_s = 0.02
        # the walk ends with the simulator's final /sim/status (the monitor's report: the simulator
        # then only waits for its last messages to be acknowledged and exits) or its exit
        fault = supervisor.wait(lambda: sim_finished[0] or sim.poll() is not None, a.timeout + 90.0,
                                on_tick=on_tick)
        sim_code = sim.poll()
        mark("sim_end")
        _preimport_analysis()  # while the nodes stop (in lockstep: under way since tick 0)
        if fault is not None and fault.name == "gait" and procs.procs["gait"][0].returncode == 2:
            # the gait node plans the walk in its constructor and refuses an unreachable step
            failure = f"the walk cannot be planned: {_gait_refusal(run / 'logs' / 'gait.log') or fault.reason}"
            failure_code = EXIT_BAD_OPTIONS
            print(f"archie_walk: error: {failure}", file=sys.stderr, flush=True)
        elif fault is not None:
            failure = f"{fault.reason} at {time.monotonic() - t0:.1f} s after the nodes were started"
            failure_code = EXIT_NODE_DIED if fault.kind == "died" else EXIT_NODE_STALLED
            if fault.kind == "stalled":
                procs.stalled.add(fault.name)
            print(f"[archie_walk] FAULT: {failure}; stopping the other nodes", file=sys.stderr, flush=True)
        elif sim_code is None and not sim_finished[0]:
            failure, failure_code = f"walk did not finish within {a.timeout} s", EXIT_TIMEOUT
        wall = time.monotonic() - t0
        cpu_walk = {n: round(v - cpu_start.get(n, 0.0), 2) for n, v in cpu_now.items()}
        cpu_startup = {n: round(v, 2) for n, v in cpu_start.items()}
    except _Refused as exc:
        failure, failure_code = str(exc), EXIT_BAD_OPTIONS
        print(f"archie_walk: error: {failure}", file=sys.stderr, flush=True)
    except RuntimeError as exc:
        failure, failure_code = str(exc), EXIT_PIPELINE_FAILED
    except _Interrupted as exc:
        failure, failure_code = f"interrupted by {exc}", 128 + exc.signum
        print(f"[archie_walk] {failure}: stopping the nodes", file=sys.stderr, flush=True)
    finally:
        try:
            # The simulator first: after its final status it ends by itself (SIGINT only if it has
            # not within SIM_EXIT_GRACE_S) while every other node and the monitor get SIGINT at
            # once (their shutdowns overlap); otherwise (a fault, an interrupt) it is stopped before
            # them. The recorder last, so it drains and closes the bag: its SIGINT as soon as every
            # node that publishes a recorded topic has ended (not the monitor, which publishes
            # nothing; it writes live.json meanwhile).
            rest = [n for n in procs.procs if n not in ("sim", "recorder")]
            publishers = [n for n in rest if n not in PUBLISHES_NOTHING]
            if sim is not None and sim_finished[0] and failure is None:  # (it may have ended meanwhile)
                procs.interrupt(rest)
                sim_exit = procs.stop_together(["sim", *publishers], grace={"sim": SIM_EXIT_GRACE_S}).get("sim")
                if sim_code is None:
                    sim_code = sim_exit
            else:
                procs.stop("sim")
                procs.interrupt(rest)
            procs.stop_together(publishers)
            mark("nodes_stopped")
            # its bag closed complete, the recorder's own exit overlaps with the summary (reaped there)
            recorder_code = procs.stop("recorder", done=lambda: _bag_closed(bag_dir, run / "logs" / "recorder.log"))
            mark("recorder_stopped")
            procs.stop_together(rest)
            procs.stop_all(keep=("recorder",))
            if liveness is not None:
                liveness.close()
        except _Interrupted:  # a signal during the stop: finish stopping, without waiting
            for proc, _ in procs.procs.values():
                proc.kill()
            recorder_code = None
    try:
        timeline.update({f"exit_{n}": round(t - t_exec, 3) for n, t in procs.exited.items()})
        return _conclude(a, run, bag_dir, live_path, procs, sim_code, recorder_code, wall, cpu_walk, failure,
                         failure_code, planned_distance, min_distance, lengths, timeline=timeline, mark=mark,
                         cpu_startup=cpu_startup)
    except _Interrupted as exc:
        return 128 + exc.signum
    finally:
        try:
            procs.stop_all()  # the recorder, if its exit overlapped with the summary
        except _Interrupted:
            pass


def _crash_line(log: Path) -> str:
    """The last line of a Python traceback in a process's log ('ValueError: ...'), or ''."""
    try:
        lines = log.read_text(errors="replace").splitlines()
    except OSError:
        return ""
    for i in range(len(lines) - 1, -1, -1):
        if lines[i].startswith("Traceback (most recent call last)"):
            rest = [ln for ln in lines[i + 1:] if ln.strip() and not ln.startswith((" ", "\t"))]
            return rest[0].strip() if rest else ""
    return ""


def _write_outputs(files: dict[Path, str]) -> None:
    """Write the run's summary files; a failure (a full disk) is one line on stderr, not a traceback."""
    for path, text in files.items():
        try:
            path.write_text(text)
        except OSError as exc:
            print(f"[archie_walk] cannot write {path}: {exc.strerror or exc}", file=sys.stderr, flush=True)
            try:
                path.unlink()  # not a truncated file that looks like a summary
            except OSError:
                pass


def _failure_summary(run: Path, reason: str, extra: dict) -> None:
    """summary.json/.md of a run whose bag cannot be analysed: the reason and what is known."""
    summary = {"success": False, "failure_reason": reason, **extra}
    _write_outputs({run / "summary.json": json.dumps(summary, indent=2, default=str),
                    run / "summary.md": f"# Archie walk\n\n- result: **FAILED**: {reason}\n"
                                        + "".join(f"- {k}: {v}\n" for k, v in extra.items())})


def _conclude(a, run, bag_dir, live_path, procs, sim_code, recorder_code, wall, cpu_walk, failure, failure_code,
              planned_distance, min_distance, lengths, timeline=None, mark=None, cpu_startup=None) -> int:
    """After the nodes stopped: the summary (with the failure's reason) and the exit status.
    timeline: wall s since archie_walk started of each start-up and shutdown event (`mark`)."""
    timeline = {} if timeline is None else timeline
    mark = mark or (lambda _event: None)
    try:
        live = json.loads(live_path.read_text()) if live_path.exists() else None
    except (OSError, ValueError):  # the monitor could not write it (a full disk)
        live = None
    sim_reason = ((live or {}).get("status") or {}).get("exit_reason") or ""
    if failure is None and sim_code not in (0, None):
        if sim_code in SIM_EXIT_MEANING:
            failure = (f"sim_node exited with {sim_code} ({SIM_EXIT_MEANING[sim_code]})"
                       + (f": {sim_reason}" if sim_reason else ""))
            failure_code = EXIT_WALK_FAILED
        else:  # not one of its own exit codes: it crashed (an uncaught exception: the log's last line)
            crash = _crash_line(run / "logs" / "sim.log")
            failure = f"sim_node crashed: exited with {sim_code}" + (f": {crash}" if crash else "")
            failure_code = EXIT_NODE_DIED
    known = {"sim_exit_code": sim_code, "recorder_exit_code": recorder_code, "time_mode": a.time_mode,
             "mode": getattr(a, "mode", None), "live": live, "logs": str(run / "logs")}

    def reap_recorder() -> None:  # it closed the bag complete and was ending meanwhile
        nonlocal recorder_code
        if "recorder" in procs.procs:
            recorder_code = known["recorder_exit_code"] = procs.stop("recorder")
            if recorder_code not in (0, None):
                print(f"[archie_walk] recorder exited with {recorder_code} after closing the bag complete",
                      file=sys.stderr, flush=True)
    if failure_code == EXIT_BAD_OPTIONS:  # refused options or walk (the gait node): no walk to judge
        reap_recorder()
        _failure_summary(run, failure, known)
        return EXIT_BAD_OPTIONS
    if recorder_code not in (0, None) and bag_dir.exists():
        # the recorder was killed or ran out of disk: recover what its periodic flushes put on
        # disk (archie_bag_info --repair) before the bag is judged
        from archie_bags.reader import BagError as RepairError
        from archie_bags.repair import repair_bag
        try:
            if repair_bag(bag_dir).repaired:
                print(f"[archie_walk] recorder exited with {recorder_code}: bag {bag_dir} repaired", file=sys.stderr)
        except (RepairError, FileNotFoundError, ValueError) as exc:
            print(f"[archie_walk] recorder exited with {recorder_code}: bag not repaired: {exc}", file=sys.stderr)
        except OSError as exc:  # e.g. the disk is still full: repair needs room for the rewritten file
            print(f"[archie_walk] recorder exited with {recorder_code}: bag not repaired here: "
                  f"{exc.strerror or exc}; copy {bag_dir} to a disk with room and run "
                  "`archie_bag_info --repair` there", file=sys.stderr)
    if not (bag_dir / "metadata.yaml").exists():
        stored = [f for f in bag_dir.glob("*") if f.suffix in (".mcap", ".db3") and f.stat().st_size > 0] \
            if bag_dir.is_dir() else []
        reason = (failure + "; " if failure else "") + (
            f"the bag was not closed complete (recorder exit {recorder_code}): run `archie_bag_info --repair "
            f"{bag_dir}` once there is room, or on a copy elsewhere" if stored
            else f"no bag written (recorder exit {recorder_code})")
        print(f"[archie_walk] FAILED: {reason}; see {run / 'logs'}\n{_log_tails(run / 'logs')}", file=sys.stderr)
        _failure_summary(run, reason, known)
        return failure_code if failure_code not in (None, EXIT_WALK_FAILED) else EXIT_PIPELINE_FAILED

    from archie_bags.reader import BagError
    for t in _PREIMPORT:
        t.join(60.0)
    try:
        summary = run_summary(bag_dir, run / "analysis", analysis=not a.no_analysis, wall_time_s=wall)
    except (BagError, OSError) as exc:
        reap_recorder()
        what = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        reason = (failure + "; " if failure else "") + f"the run's bag cannot be analysed: {what}"
        print(f"[archie_walk] FAILED: {reason}; see {run / 'logs'}\n{_log_tails(run / 'logs')}", file=sys.stderr)
        _failure_summary(run, reason, known)
        return failure_code if failure_code not in (None, EXIT_WALK_FAILED) else EXIT_PIPELINE_FAILED
    # CPU seconds per process from the simulator's start to its end (the sim's own includes
    # its start-up): where the pipeline's time goes, beside the real-time factor
    reap_recorder()
    summary["recorder_exit_code"] = recorder_code
    summary["cpu_s_during_walk"] = cpu_walk
    summary["cpu_s_start_up"] = cpu_startup or {}  # from each process's start to the start gate
    mark("bag_analysed")
    summary.update({"planned_distance_m": planned_distance, "min_distance_m": min_distance,
                    "sim_exit_code": sim_code, "time_mode": a.time_mode,
                    "sched": a.sched if not procs.sched_refused else f"{a.sched} (refused: {', '.join(procs.sched_refused)})",
                    "step_lengths_m": list(lengths)})
    summary["live"] = live
    # the controller mode, and from the simulator's final status its measurement-to-command latency
    # and (realtime) the share of ticks that held the previous command
    summary.update(control_summary((live or {}).get("status"), getattr(a, "mode", None), a.time_mode,
                                   a.control_rate_hz))
    # The bag must hold every tick the simulator stepped (no data silently lost).
    ticks = ((summary["live"] or {}).get("status") or {}).get("ticks")
    summary["bag_missing_messages"] = (None if ticks in (None, "") else
                                       missing_messages(summary.get("stamp_counts") or {}, int(ticks),
                                                        lockstep=a.time_mode == "lockstep"))
    if a.time_mode == "lockstep":
        summary["lockstep_retries"] = lockstep_retries(summary.get("message_counts") or {},
                                                       summary.get("stamp_counts") or {})
    # Unknown (no /sim/status in the bag) counts as a fall: success must be shown, not assumed.
    ok = (summary["fell"] is False and (summary["distance_walked_m"] or 0.0) >= min_distance and sim_code == 0
          and summary["bag_missing_messages"] == {})
    summary["success"] = bool(ok)
    if failure is None and not ok:
        failure = ("the robot fell" + (f": {summary.get('fall_message')}" if summary.get("fall_message") else "")
                   if summary["fell"] is not False else
                   f"the bag is incomplete: missing {summary['bag_missing_messages']}" if summary["bag_missing_messages"]
                   else f"walked {summary['distance_walked_m'] or 0.0:.3f} m, less than {min_distance:.3f} m")
    summary["failure_reason"] = failure
    if failure:
        summary["success"], ok = False, False
        print(f"[archie_walk] FAILED: {failure}", file=sys.stderr, flush=True)
    if not a.no_video:
        summary["video"] = _render_video(bag_dir, run / "video", a.video_interval)
        mark("video")
    # tick 0 (about): the simulator's end minus its stepping time (summary wall_time_s)
    if summary.get("wall_time_s") and "sim_end" in timeline:
        timeline["first_tick"] = round(timeline["sim_end"] - summary["wall_time_s"], 3)
    summary["timeline_s"] = dict(sorted(timeline.items(), key=lambda kv: kv[1]))
    _write_outputs({run / "summary.json": json.dumps(summary, indent=2), run / "summary.md": format_summary_md(summary)})
    print(format_summary_md(summary))
    return EXIT_OK if ok else (failure_code or EXIT_WALK_FAILED)


def cli() -> None:
    """The console script `archie_walk`: main(), then the process ends without the interpreter's
    teardown of the modules the summary loaded (the bag analysis: 0.4-0.5 s measured here, as
    long as the bag's analysis itself), its output flushed and every file closed first."""
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":
    cli()
