"""replay_node over DDS: record -> replay -> record again gives the same messages (types,
counts, payloads) with the timing the rate factor implies; topic selection, start offset,
loop, /clock from the bag's time, and refused parameters."""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from archie_bags.reader import open_bag
from archie_interfaces.stamps import from_time_msg, split_ns
from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag
from ros_helpers import NodeProcess, next_domain_id, ros_env, wait_for


@pytest.fixture(scope="module")
def source_bag(tmp_path_factory):
    """The first recording: a 2 s run of every suite topic at 200 Hz."""
    bag = tmp_path_factory.mktemp("replay") / "bag1"
    write_synthetic_bag(bag, synthetic_walk(duration_s=2.0))
    return bag


def read_raw(bag: Path) -> dict[str, list[tuple[int, bytes, str]]]:
    out: dict[str, list] = {}
    with open_bag(bag) as b:
        for topic, msgtype, t, raw in b.raw_messages():
            out.setdefault(topic, []).append((t, bytes(raw), msgtype))
    return out


def same_payloads(got: list[bytes], want: list[bytes]) -> bool:
    """Equal CDR payloads; DDS may append up to 3 alignment zero bytes to a payload whose
    length is not a multiple of 4 (the first bag came from the rosbags serialiser)."""
    return len(got) == len(want) and all(
        g == w or (len(g) - len(w) in (1, 2, 3) and g == w + bytes(len(g) - len(w))) for g, w in zip(got, want))


def record_replay(tmp_path: Path, source: Path, replay_args: list[str], recorder_topics: str | None = None,
                  timeout: float = 90.0, stop_replay_when=None):
    """Start a recorder, replay `source` into it, stop both; returns (bag2 path, replay log)."""
    domain = next_domain_id()
    env = ros_env(domain)
    bag2 = tmp_path / "bag2"
    (tmp_path / "rec").mkdir(exist_ok=True)
    (tmp_path / "play").mkdir(exist_ok=True)
    rec_args = ["--ros-args", "-p", f"output_dir:={bag2}"]
    if recorder_topics:
        rec_args += ["-p", f"topics:={recorder_topics}"]
    with NodeProcess("recorder_node", rec_args, env=env, log_dir=tmp_path / "rec") as rec:
        with NodeProcess("replay_node", ["--ros-args", "-p", f"bag_path:={source}", "-p", "wait_for_subscribers:=1",
                                         *replay_args], env=env, log_dir=tmp_path / "play") as play:
            if stop_replay_when is None:
                play.proc.wait(timeout)
            else:
                wait_for(lambda: stop_replay_when(rec), timeout, "the looping replay to deliver")
            code = play.stop()
        time.sleep(0.5)
        assert rec.stop() == 0
    play_log = play.log_path.read_text()
    assert "Traceback" not in play_log, play_log
    return bag2, code, play_log, rec.log_path.read_text()


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_record_replay_record_gives_the_same_messages(tmp_path, source_bag):
    rate = 2.0
    bag2, code, log, _ = record_replay(tmp_path, source_bag, ["-p", f"rate:={rate}"])
    assert code == 0, log
    first, second = read_raw(source_bag), read_raw(bag2)
    assert set(second) == set(first)
    for topic in first:
        if topic == "/clock":
            continue
        assert [m for _, _, m in second[topic]] == [m for _, _, m in first[topic]], topic     # types
        assert same_payloads([r for _, r, _ in second[topic]], [r for _, r, _ in first[topic]]), topic  # counts, payloads, order
    # timing: receive time against recorded time has slope 1/rate (least squares over every
    # /joint_states message; a constant start-up delay does not matter). Generous band: the
    # machine is shared, the check is that the rate factor is applied, not a latency bound.
    t1 = np.array([t for t, _, _ in first["/joint_states"]], dtype=float) * 1e-9
    t2 = np.array([t for t, _, _ in second["/joint_states"]], dtype=float) * 1e-9
    slope = np.polyfit(t1 - t1[0], t2 - t2[0], 1)[0]
    assert 0.9 / rate <= slope <= 1.5 / rate, slope  # rate 2: [0.45, 0.75], excludes rate 1
    # /clock comes from the bag's time: monotonic, from the start to the last message time
    with open_bag(bag2) as b:
        clocks = [from_time_msg(m.clock) for topic, _, m in b.messages(["/clock"])]
    with open_bag(source_bag) as b1:
        start, end = b1.start_ns, b1.end_ns
    assert clocks == sorted(clocks) and len(clocks) > 100
    assert clocks[0] >= start and clocks[-1] == end


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_topic_selection_offset_and_latched_description(tmp_path, source_bag):
    bag2, code, log, _ = record_replay(
        tmp_path, source_bag,
        ["-p", "rate:=4.0", "-p", "start_offset_s:=1.0", "-p", "topics:=['/joint_states','/robot_description']"])
    assert code == 0, log
    first, second = read_raw(source_bag), read_raw(bag2)
    assert set(second) == {"/joint_states", "/robot_description", "/clock"}
    with open_bag(source_bag) as b:
        cut = b.start_ns + 10**9
    expected = [r for t, r, _ in first["/joint_states"] if t >= cut]
    assert [r for _, r, _ in second["/joint_states"]] == expected
    assert same_payloads([r for _, r, _ in second["/robot_description"]], [r for _, r, _ in first["/robot_description"]])
    assert "replayed" in log and f"/joint_states: {len(expected)}" in log


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_loop_replays_again(tmp_path):
    small = tmp_path / "small"
    write_synthetic_bag(small, synthetic_walk(duration_s=0.2))
    n_pass = len(read_raw(small)["/sim/zmp"])

    t_start = time.monotonic()
    bag2, code, log, _ = record_replay(
        tmp_path, small, ["-p", "rate:=2.0", "-p", "loop:=true", "-p", "topics:=['/sim/zmp']"],
        recorder_topics="['/sim/zmp']",
        stop_replay_when=lambda rec: time.monotonic() - t_start > 5.0)
    got = [r for _, r, _ in read_raw(bag2)["/sim/zmp"]]
    one = [r for _, r, _ in read_raw(small)["/sim/zmp"]]
    assert len(got) > 2 * n_pass, len(got)
    whole = len(got) // n_pass
    assert got[: whole * n_pass] == one * whole
    assert got[whole * n_pass:] == one[: len(got) - whole * n_pass]


@pytest.mark.timeout(60)
@pytest.mark.parametrize("args, needle", [
    (["-p", "rate:=0.0"], "parameter rate"),
    (["-p", "start_offset_s:=-1.0"], "start_offset_s"),
    (["-p", "topics:=['/not/recorded']"], "/not/recorded"),
    (["-p", "start_offset_s:=100.0"], "past the bag's end"),
])
def test_bad_parameters_refuse_to_start(tmp_path, source_bag, args, needle):
    with NodeProcess("replay_node", ["--ros-args", "-p", f"bag_path:={source_bag}", *args],
                     env=ros_env(next_domain_id()), log_dir=tmp_path) as proc:
        proc.proc.wait(30)
    log = proc.log_path.read_text()
    assert proc.proc.returncode != 0 and needle in log and "refusing to start" in log, log
    assert "Traceback" not in log


@pytest.mark.timeout(60)
def test_not_a_bag_refused(tmp_path):
    with NodeProcess("replay_node", ["--ros-args", "-p", f"bag_path:={tmp_path}"],
                     env=ros_env(next_domain_id()), log_dir=tmp_path) as proc:
        proc.proc.wait(30)
    log = proc.log_path.read_text()
    assert proc.proc.returncode != 0 and "not a rosbag2 bag" in log and "Traceback" not in log


def test_header_timing_orders_by_stamp_and_keeps_ties_in_recorded_order():
    from archie_bags.replay import header_timed, leading_stamp_ns, leads_with_stamp
    from archie_bags.writer import jazzy_typestore
    ts = jazzy_typestore()
    H = ts.types["std_msgs/msg/Header"]
    T = ts.types["builtin_interfaces/msg/Time"]

    def hdr(ns, frame):
        return ts.serialize_cdr(H(stamp=T(*split_ns(ns)), frame_id=frame), "std_msgs/msg/Header")
    assert leading_stamp_ns(hdr(5_005_000_000, "x")) == 5_005_000_000
    assert leads_with_stamp(ts, "sensor_msgs/msg/JointState") and leads_with_stamp(ts, "rosgraph_msgs/msg/Clock")
    assert not leads_with_stamp(ts, "std_msgs/msg/String")
    # receive times swapped ticks across topics (a recorder's sim clock racing the data)
    msgs = [("/a", 10, hdr(20, "a2")), ("/b", 10, hdr(10, "b1")), ("/a", 11, hdr(10, "a1")),
            ("/s", 15, b"\x00\x01\x00\x00" + b"\x00" * 8), ("/b", 30, hdr(20, "b2"))]
    out = header_timed(msgs, {"/a", "/b"})
    assert [(t, topic) for topic, t, _ in out] == [(10, "/b"), (10, "/a"), (15, "/s"), (20, "/a"), (20, "/b")]


@pytest.mark.slow
@pytest.mark.timeout(150)
def test_torque_node_reruns_against_a_replayed_reference(tmp_path, source_bag):
    """A node under use_sim_time re-run against a recording: the torque node answers every
    replayed reference tick (/gait/reference, /clock from the bag) with one
    command of the same stamp and the reference's positions."""
    domain = next_domain_id()
    env = ros_env(domain)
    for sub in ("torque", "rec", "play"):
        (tmp_path / sub).mkdir()
    bag2 = tmp_path / "bag2"
    refs = ["/gait/reference"]
    with NodeProcess("torque_node", ["--ros-args", "-p", "use_sim_time:=true"], env=env, log_dir=tmp_path / "torque"):
        with NodeProcess("recorder_node", ["--ros-args", "-p", f"output_dir:={bag2}", "-p", "use_sim_time:=true",
                                           "-p", "topics:=['/archie/joint_command']"], env=env,
                         log_dir=tmp_path / "rec") as rec:
            with NodeProcess("replay_node", ["--ros-args", "-p", f"bag_path:={source_bag}", "-p", "timing:=header",
                                             "-p", "rate:=2.0", "-p", "wait_for_subscribers:=1",
                                             "-p", "topics:=[" + ",".join(f"'{t}'" for t in refs) + "]"],
                             env=env, log_dir=tmp_path / "play") as play:
                assert play.proc.wait(90) == 0
            time.sleep(1.0)                   # the last commands reach the recorder
            assert rec.stop() == 0
    with open_bag(source_bag) as b:
        ref = {from_time_msg(m.header.stamp): list(m.position)
               for _, _, m in b.messages(["/gait/reference"])}
    with open_bag(bag2) as b:
        cmd = {from_time_msg(m.header.stamp): list(m.position)
               for _, _, m in b.messages(["/archie/joint_command"])}
    assert sorted(cmd) == sorted(ref)
    for stamp, q in ref.items():
        assert cmd[stamp] == pytest.approx(q)
