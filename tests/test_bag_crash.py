"""Crash-safe recording (issue 15 item 4): SIGKILL of recorder_node and a full disk leave a bag
that `archie_bag_info --repair` makes readable by rosbags and by mcap's reader, holding every
message delivered up to flush_period_s (1 s) before the kill; the bag tools' clear errors.

Publishers: an in-process rclpy node in the test's own domain sends numbered messages
(header.frame_id = sequence number) at ~200 Hz per topic and notes the wall time of each.
"""
from __future__ import annotations

import errno
import os
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from ros_helpers import NodeProcess, VENV_BIN, next_domain_id, ros_env, wait_for

SEQ_TOPICS = ["/joint_states", "/sim/zmp", "/test/header"]
TOPICS = ["/joint_states", "/sim/zmp", "/test/header:std_msgs/msg/Header"]
RATE_HZ = 200.0
RECORD_S = 3.15             # flushes come ~0.8 s apart from the first message: a kill just before one
FLUSH_PERIOD_S = 1.0


class StreamPublisher:
    """Numbered messages on SEQ_TOPICS at RATE_HZ each, from a thread; `sent_at[topic][i]` is
    the monotonic time message i was published."""

    def __init__(self, domain_id: int, monkeypatch, joints: int = 10):
        import rclpy
        from rclpy.context import Context
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Header

        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("crash_test_publisher", context=self.context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.types = {"/joint_states": JointState, "/sim/zmp": PointStamped, "/test/header": Header}
        self.pubs = {t: self.node.create_publisher(c, t, qos) for t, c in self.types.items()}
        self.joints = joints
        self.sent_at: dict[str, list[float]] = {t: [] for t in SEQ_TOPICS}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def wait_matched(self, timeout=30.0):
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in self.pubs.values()), timeout,
                 "the recorder's subscriptions to match")
        time.sleep(0.5)                      # the recorder's side of the match too

    def _publish(self, topic: str):
        i = len(self.sent_at[topic])
        msg = self.types[topic]()
        header = msg if topic == "/test/header" else msg.header
        header.frame_id = str(i)
        header.stamp.sec = i
        if topic == "/joint_states":
            msg.name = [f"joint_{k:04d}" for k in range(self.joints)]
            msg.position = [0.001 * i + k for k in range(self.joints)]
            msg.velocity = [0.0] * self.joints
            msg.effort = [float(k) for k in range(self.joints)]
        self.pubs[topic].publish(msg)
        self.sent_at[topic].append(time.monotonic())

    def start(self):
        def run():
            t_next = time.monotonic()
            while not self._stop.is_set():
                for topic in SEQ_TOPICS:
                    self._publish(topic)
                t_next += 1.0 / RATE_HZ
                time.sleep(max(0.0, t_next - time.monotonic()))
        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5)

    def close(self):
        self.stop()
        self.node.destroy_node()
        self.context.try_shutdown()


@pytest.fixture
def domain():
    return next_domain_id()


@pytest.fixture
def publisher(domain, monkeypatch):
    pub = StreamPublisher(domain, monkeypatch)
    yield pub
    pub.close()


def start_recorder(bag: Path, domain: int, log_dir: Path, storage: str) -> NodeProcess:
    topics = "[" + ",".join(f"'{t}'" for t in TOPICS) + "]"
    return NodeProcess("recorder_node", ["--ros-args", "-p", f"output_dir:={bag}", "-p", f"topics:={topics}",
                                         "-p", f"storage:={storage}", "-p", f"flush_period_s:={FLUSH_PERIOD_S}"],
                       env=ros_env(domain), log_dir=log_dir)


def run_cli(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([str(VENV_BIN / "archie_bag_info"), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def repair(bag: Path) -> subprocess.CompletedProcess:
    r = run_cli("--repair", bag)
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert "Traceback" not in r.stdout + r.stderr
    return r


def read_seqs_rosbags(bag: Path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            frame_id = (msg if conn.topic == "/test/header" else msg.header).frame_id
            out.setdefault(conn.topic, []).append(int(frame_id.rstrip("x")))
    return out


def read_raw_mcap(bag: Path) -> dict[str, list[bytes]]:
    """topic -> raw messages with mcap's seeking reader (needs the summary: a complete file)."""
    from mcap.reader import make_reader
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1, files
    out: dict[str, list[bytes]] = {}
    with open(files[0], "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None, "mcap file without summary"
        for _, channel, message in reader.iter_messages(log_time_order=True):
            out.setdefault(channel.topic, []).append(bytes(message.data))
    return out


def check_readable(bag: Path, storage: str) -> dict[str, list[int]]:
    """Both readers (mcap: rosbags and mcap's own) see the same messages; returns seqs per topic."""
    seqs = read_seqs_rosbags(bag)
    info = run_cli(bag)
    assert info.returncode == 0, info.stderr            # archie_bag_info's full scan: complete
    if storage == "mcap":
        raw = read_raw_mcap(bag)
        assert {t: len(v) for t, v in raw.items()} == {t: len(v) for t, v in seqs.items()}
    return seqs


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_sigkill_loses_at_most_the_flush_period(tmp_path, domain, publisher, storage):
    bag = tmp_path / "bag"
    rec = start_recorder(bag, domain, tmp_path, storage)
    with rec:
        publisher.wait_matched()
        publisher.start()
        time.sleep(RECORD_S)
        t_kill = time.monotonic()
        os.kill(rec.proc.pid, signal.SIGKILL)
        rec.proc.wait(10)
        publisher.stop()
    assert rec.proc.returncode == -signal.SIGKILL

    r = repair(bag)
    assert "repaired bag" in r.stdout, r.stdout          # a killed recorder's bag needs the repair
    seqs = check_readable(bag, storage)
    report = []
    for topic in SEQ_TOPICS:
        got = seqs.get(topic, [])
        sent_at = publisher.sent_at[topic]
        assert got, f"{topic}: nothing recovered"
        # reliable delivery, one publisher: a gap-free run of its sequence from (about) the start
        assert got == list(range(got[0], got[0] + len(got))), topic
        assert got[0] <= 5, f"{topic}: the bag starts at message {got[0]}"
        due = [i for i, t in enumerate(sent_at) if t <= t_kill - FLUSH_PERIOD_S and i >= got[0]]
        missing = sorted(set(due) - set(got))
        assert not missing, (f"{topic}: messages sent over {FLUSH_PERIOD_S} s before the kill are missing: "
                             f"{missing[:5]}... ({len(missing)})")
        lost = len(sent_at) - got[-1] - 1
        lost_s = t_kill - sent_at[got[-1] + 1] if lost else 0.0
        report.append(f"{topic}: sent {len(sent_at)}, in bag {len(got)}, lost {lost} = last {lost_s:.3f} s")
    print(f"[{storage}] SIGKILL after {RECORD_S} s at {RATE_HZ:g} Hz/topic: " + "; ".join(report))


def _mount_tmpfs(path: Path, options: str):
    if os.geteuid() != 0:
        pytest.skip("needs root to mount a tmpfs (not root)")
    path.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True,
                       timeout=30)
    if r.returncode != 0:
        pytest.skip(f"mount -t tmpfs -o {options} failed: {r.stderr.strip()}")


def _umount(path: Path):
    subprocess.run(["umount", str(path)], capture_output=True, timeout=30)


@pytest.fixture
def small_disk(tmp_path):
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, "size=1m")
    yield disk
    _umount(disk)


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_disk_full_stops_with_one_line_and_exit_3(tmp_path, domain, monkeypatch, small_disk, storage):
    pub = StreamPublisher(domain, monkeypatch, joints=25)       # ~1 kB JointStates: 1 MiB in a few s
    try:
        bag = small_disk / "bag"
        rec = start_recorder(bag, domain, tmp_path, storage)
        with rec:
            pub.wait_matched()
            pub.start()
            rec.proc.wait(60)                                   # the recorder ends by itself
            pub.stop()
    finally:
        pub.close()
    log = rec.log_path.read_text(errors="replace")
    assert rec.proc.returncode == 3, log
    assert "Traceback" not in log, log
    errors = [ln for ln in log.splitlines() if "ERROR" in ln]
    assert len(errors) == 1 and "disk full" in errors[0] and "No space left on device" in errors[0], log
    m = re.search(r"closed bag [^:]*: (\d+) messages", log)
    assert m, log
    in_bag = int(m.group(1))
    assert in_bag > 100, log

    copy = tmp_path / "bag_copy"                                # repair needs space: on another disk
    shutil.copytree(bag, copy)
    repaired = repair(copy).stdout.splitlines()[0]
    seqs = check_readable(copy, storage)
    assert sum(len(v) for v in seqs.values()) == in_bag, (seqs.keys(), log)
    for topic in SEQ_TOPICS:
        got = seqs[topic]
        assert got == list(range(got[0], got[0] + len(got))), topic
    print(f"[{storage}] disk full: {errors[0].split(']: ')[-1]} | {repaired}")


@pytest.fixture
def read_only_dir(tmp_path):
    ro = tmp_path / "ro"
    if os.geteuid() == 0:                # root writes through permission bits: a read-only mount
        _mount_tmpfs(ro, "size=64k,ro")
        yield ro
        _umount(ro)
    else:
        ro.mkdir()
        ro.chmod(0o555)
        yield ro
        ro.chmod(0o755)


@pytest.mark.timeout(60)
def test_unwritable_output_dir_is_one_line_exit_2(tmp_path, domain, read_only_dir):
    bag = read_only_dir / "bag"
    with NodeProcess("recorder_node", ["--ros-args", "-p", f"output_dir:={bag}"], env=ros_env(domain),
                     log_dir=tmp_path) as proc:
        proc.proc.wait(30)
    log = proc.log_path.read_text(errors="replace")
    assert proc.proc.returncode == 2, log
    assert "Traceback" not in log, log
    lines = [ln for ln in log.splitlines() if ln.strip()]
    assert len(lines) == 1 and "refusing to start" in lines[0] and str(bag) in lines[0], log
    assert "Read-only file system" in lines[0] or "Permission denied" in lines[0], log
    assert not bag.exists()


# --- offline: no DDS ---------------------------------------------------------------------------
def test_flush_bound_from_a_wall_clock_period(tmp_path):
    """Recorder core with a fake clock: no message waits longer than flush_period_s, measured."""
    from archie_bags.recording import Recorder
    now = [0.0]
    rec = Recorder(tmp_path / "bag", {"/test/header": "std_msgs/msg/Header"}, "mcap", flush_period_s=0.5,
                   now=lambda: now[0])
    cdr = bytes(rec.writer.typestore.serialize_cdr(rec.writer.typestore.types["std_msgs/msg/Header"](
        stamp=rec.writer.typestore.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="0"),
        "std_msgs/msg/Header"))
    for i in range(400):                       # 200 Hz for 2 s, polled every tick as the node's timer does
        now[0] = i * 0.005
        rec.on_message("/test/header", i, cdr)
        if i % 20 == 0:
            rec.poll()
    assert rec.flushes >= 4 and rec.max_unflushed_s <= 0.5
    now[0] += 0.3                              # no more messages: the timer alone flushes
    rec.poll()
    now[0] += 0.3
    rec.poll()
    assert rec.writer.counts["/test/header"] == 400 and rec._oldest is None
    rec.close()
    with pytest.raises(ValueError):
        Recorder(tmp_path / "bag2", {}, "mcap", flush_period_s=0.0)


@pytest.mark.parametrize("room_after_failure", [True, False])
def test_mcap_disk_full_keeps_complete_chunks_and_closes(tmp_path, monkeypatch, room_after_failure):
    """ENOSPC (simulated: the file may not grow past a limit): BagStorageError(disk_full), the
    partial chunk is cut off; the file gets its summary and footer when they fit in the space
    that frees, else `--repair` recovers every complete chunk."""
    import archie_bags.writer as writer_mod
    from archie_bags.writer import BagStorageError, BagWriter
    w = BagWriter(tmp_path / "bag", "mcap")
    fd = w._rw.storage.bio.fd
    real_write = os.write
    limit = [300_000]

    def write(f, data):
        if f != fd:
            return real_write(f, data)
        room = limit[0] - os.lseek(fd, 0, os.SEEK_CUR)
        if room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(f, bytes(data[:room]))
    monkeypatch.setattr(writer_mod.os, "write", write)
    w.add_topic("/test/header", "std_msgs/msg/Header")
    H, T = w.typestore.types["std_msgs/msg/Header"], w.typestore.types["builtin_interfaces/msg/Time"]
    n_ok = 0
    with pytest.raises(BagStorageError) as info:
        for i in range(100_000):
            w.write_msg("/test/header", i, H(stamp=T(sec=i, nanosec=0), frame_id=str(i) + "x" * 200))
            if i % 100 == 99:
                w.flush()
                n_ok = i + 1
    assert info.value.disk_full and "No space left on device" in str(info.value)
    assert n_ok > 500 and w.counts["/test/header"] == n_ok            # exactly what was flushed
    assert os.path.getsize(w._rw.storage.path) < limit[0]            # the partial chunk is cut off
    if not room_after_failure:
        limit[0] = os.path.getsize(w._rw.storage.path)               # not a byte more
    complete = w.close()
    monkeypatch.undo()
    assert complete == room_after_failure
    if not complete:
        assert not (tmp_path / "bag" / "metadata.yaml").exists()
        repair(tmp_path / "bag")
    seqs = check_readable(tmp_path / "bag", "mcap")
    assert seqs["/test/header"] == list(range(n_ok))


# --- clear errors of the bag tools ---------------------------------------------------------------
def test_repair_of_paths_that_are_not_bags(tmp_path):
    for path, needle in [(tmp_path / "missing", "no such file or directory"), (tmp_path, "not a rosbag2 bag")]:
        r = run_cli("--repair", path)
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr


def test_info_into_a_closed_pipe_has_no_traceback(tmp_path):
    import sys
    sys.path.insert(0, str(Path(__file__).parent))
    from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag
    bag = tmp_path / "bag"
    write_synthetic_bag(bag, synthetic_walk(duration_s=0.2), "mcap")
    # `archie_bag_info --json BAG | head -c1`, with the reader gone before the writer writes
    p = subprocess.Popen([str(VENV_BIN / "archie_bag_info"), "--json", str(bag)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()
    _, err = p.communicate(timeout=60)
    assert b"Traceback" not in err and b"BrokenPipe" not in err, err.decode()
    assert p.returncode in (-signal.SIGPIPE, 0), (p.returncode, err.decode())
