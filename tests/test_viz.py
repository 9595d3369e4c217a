"""archie_viz: /tf from the state publisher (live, recorded) agrees with Pinocchio FK and
reaches every URDF link; the run video; the Foxglove bridge over WebSocket; archie_topic."""
from __future__ import annotations

import asyncio
import json
import socket
import struct
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from archie_viz.tf_check import check_bag_tf
from archie_viz.video import frame_ticks, render_video
from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag
from ros_helpers import VENV_BIN, NodeProcess, ros_env, wait_for

SIM_REALTIME = ["--ros-args", "-p", "time_mode:=realtime", "-p", "start_wait_s:=0.5"]


@pytest.fixture(scope="module")
def synthetic_bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("viz") / "bag"
    write_synthetic_bag(path, synthetic_walk(duration_s=2.0))
    return path


def test_tf_of_a_synthetic_bag_is_the_fk(synthetic_bag):
    r = check_bag_tf(synthetic_bag)
    assert r["ticks"] == 401 and r["checked_ticks"] == 401 and r["ticks_without_tf"] == 0
    assert r["links_without_path"] == {} and r["links"] == 15 and r["tf_static_transforms"] == 4
    assert r["max_position_error_m"] < 1e-9 and r["max_rotation_error"] < 1e-9


def test_video_has_a_frame_per_interval_not_blank_and_moving(synthetic_bag, tmp_path):
    from PIL import Image, ImageSequence
    t0 = time.monotonic()
    r = render_video(synthetic_bag, tmp_path / "video", interval_s=0.1, fmt="gif", strip=tmp_path / "strip.png")
    assert time.monotonic() - t0 < 15
    assert r["frames"] == int(round(r["duration_s"] / 0.1)) + 1 == 21
    frames = [np.asarray(f.convert("L"), dtype=float) for f in ImageSequence.Iterator(Image.open(r["path"]))]
    assert len(frames) == r["frames"]
    assert all(f.var() > 20 for f in frames), "blank frame"
    diffs = [np.abs(a - b).mean() for a, b in zip(frames[1:], frames[:-1])]
    assert min(diffs) > 0.05, diffs  # the synthetic walk moves every 0.1 s
    assert Image.open(tmp_path / "strip.png").size[0] > Image.open(r["path"]).size[0] * 3


def test_frame_ticks_one_per_interval():
    stamps = np.arange(0, 1_000_000_001, 5_000_000, dtype=np.int64)  # 1 s at 200 Hz
    ticks = frame_ticks(stamps, 0.1)
    assert len(ticks) == 11 and ticks[:3] == [0, 20, 40] and ticks[-1] == 200


def test_state_publisher_tf_recorded_and_equal_to_fk(tmp_path):
    env = ros_env()
    bag = tmp_path / "bag"
    procs = [NodeProcess("archie_state_publisher", ["--ros-args", "-p", "use_sim_time:=true"], env=env,
                         log_dir=tmp_path),
             NodeProcess("recorder_node", ["--ros-args", "-p", f"output_dir:={bag}"], env=env, log_dir=tmp_path)]
    try:
        time.sleep(1.5)  # discovery of the recorder and the state publisher
        sim = NodeProcess("sim_node", SIM_REALTIME + ["-p", "duration_s:=2.0", "-p", "start_clock_subscribers:=2",
                                                      "-p", "start_wait_s:=8.0"], env=env, log_dir=tmp_path)
        procs.insert(0, sim)
        sim.proc.wait(25)
    finally:
        codes = [p.stop() for p in procs]
    assert codes[0] == 0, procs[0].log()
    r = check_bag_tf(bag)
    assert r["checked_ticks"] >= 300, r  # 2 s at 200 Hz
    # discovery may cost the first ticks' /tf in a realtime run; none after the first
    first_tf = r["ticks"] - r["checked_ticks"]
    assert r["ticks_without_tf"] == first_tf < 20, r
    assert r["links_without_path"] == {} and r["tf_static_transforms"] == 4
    assert r["max_position_error_m"] < 1e-9 and r["max_rotation_error"] < 1e-9


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _foxglove_client(port: int, wanted: set[str], timeout: float) -> dict[str, list[bytes]]:
    import websockets
    got: dict[str, list[bytes]] = {}
    # the Foxglove WebSocket protocol; foxglove-sdk 0.30 names its subprotocol foxglove.sdk.v1
    protocols = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=protocols, max_size=None) as ws:
        assert ws.subprotocol in protocols
        channels, subscribed, sub_topic = {}, set(), {}
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not wanted <= {t for t, v in got.items() if v}:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.1, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg["op"] == "advertise":
                    for ch in msg["channels"]:
                        channels[ch["topic"]] = ch
                    todo = [channels[t] for t in wanted if t in channels and t not in subscribed]
                    if todo:
                        subs = [{"id": i + len(sub_topic), "channelId": ch["id"]} for i, ch in enumerate(todo)]
                        for s, ch in zip(subs, todo):
                            sub_topic[s["id"]] = ch["topic"]
                            subscribed.add(ch["topic"])
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == 0x01:  # message data: opcode, subscription id u32, log time u64, payload
                sub_id, _ = struct.unpack_from("<IQ", frame, 1)
                got.setdefault(sub_topic[sub_id], []).append(bytes(frame[13:]))
        got["_channels"] = channels
    return got


def test_foxglove_bridge_forwards_tf_joint_states_and_description(tmp_path):
    from archie_bags.writer import jazzy_typestore
    env, port = ros_env(), _free_port()
    procs = [NodeProcess("archie_foxglove_bridge", ["--ros-args", "-p", f"port:={port}"], env=env, log_dir=tmp_path),
             NodeProcess("archie_state_publisher", [], env=env, log_dir=tmp_path)]
    try:
        # long enough to outlast slow discovery on a loaded machine; stopped as soon as the client has all
        procs.append(NodeProcess("sim_node", SIM_REALTIME + ["-p", "duration_s:=60.0"], env=env, log_dir=tmp_path))

        def listening():
            with socket.socket() as s:
                return s.connect_ex(("127.0.0.1", port)) == 0
        wait_for(listening, 15, "the bridge's WebSocket server")
        wanted = {"/tf", "/joint_states", "/robot_description", "/tf_static"}
        got = asyncio.run(_foxglove_client(port, wanted, timeout=45))
    finally:
        for p in procs:
            p.stop()
    channels = got.pop("_channels")
    assert {c["encoding"] for c in channels.values()} == {"cdr"}
    assert channels["/tf"]["schemaName"] == "tf2_msgs/msg/TFMessage"
    assert channels["/tf"]["schemaEncoding"] == "ros2msg" and "MSG: geometry_msgs/TransformStamped" in \
        channels["/tf"]["schema"]
    assert wanted <= set(got), (set(got), procs[0].log()[-2000:])
    ts = jazzy_typestore()
    tf = ts.deserialize_cdr(got["/tf"][-1], "tf2_msgs/msg/TFMessage")
    assert {t.child_frame_id for t in tf.transforms} >= {"pelvis", "left_foot", "right_ankle"}
    js = ts.deserialize_cdr(got["/joint_states"][-1], "sensor_msgs/msg/JointState")
    assert len(js.name) == 10 and len(js.position) == 10
    desc = ts.deserialize_cdr(got["/robot_description"][0], "std_msgs/msg/String")
    assert desc.data.lstrip().startswith("<?xml") and "<visual>" in desc.data
    static = ts.deserialize_cdr(got["/tf_static"][0], "tf2_msgs/msg/TFMessage")
    assert {t.child_frame_id for t in static.transforms} == {"trunk", "left_sole", "right_sole", "imu_link"}


def _run(args, env, timeout):
    return subprocess.run([str(VENV_BIN / "archie_topic"), *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_archie_topic_echo_hz_info_list_on_a_running_sim(tmp_path):
    env = ros_env()
    sim = NodeProcess("sim_node", SIM_REALTIME + ["-p", "duration_s:=15.0"], env=env, log_dir=tmp_path)
    try:
        hz = subprocess.Popen([str(VENV_BIN / "archie_topic"), "hz", "/joint_states", "--window", "3", "-n", "1",
                               "--timeout", "20"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        echo = _run(["echo", "/joint_states", "-n", "2", "--timeout", "20"], env, 25)
        info = _run(["info", "/joint_states", "-v", "--discovery", "3"], env, 15)
        listed = _run(["list", "-t", "--discovery", "3"], env, 15)
        out, err = hz.communicate(timeout=25)
    finally:
        sim.stop()
        if hz.poll() is None:
            hz.kill()
    assert echo.returncode == 0, echo.stderr
    assert echo.stdout.count("---") == 2 and "name: ['left_hip_roll'" in echo.stdout and "sec:" in echo.stdout
    assert hz.returncode == 0, err
    rate = float(out.split("average rate:")[1].split()[0])
    # the control rate's order: a realtime simulator on a loaded 2-core machine lags by up to about
    # 10 % (181 Hz seen), so this checks what hz measures, not the simulator's timing
    assert abs(rate - 200.0) / 200.0 < 0.2, out
    assert info.returncode == 0 and "Type: sensor_msgs/msg/JointState" in info.stdout, info.stderr
    assert "Publisher count: 1" in info.stdout and "node /sim_node" in info.stdout, info.stdout
    assert "reliability reliable, durability volatile" in info.stdout
    assert "/joint_states [sensor_msgs/msg/JointState]" in listed.stdout


def test_archie_topic_unknown_topic_and_bad_command(tmp_path):
    env = ros_env()
    r = _run(["echo", "/nothing_here", "--discovery", "0.3", "--timeout", "1"], env, 15)
    assert r.returncode == 1 and "not found" in r.stderr
    r = _run(["frobnicate"], env, 15)
    assert r.returncode == 2


def test_walk_layout_file_is_valid_json():
    layout = json.loads((Path(__file__).resolve().parents[1] / "docs" / "foxglove_layout.json").read_text())
    kinds = {k.split("!")[0] for k in layout["configById"]}
    assert {"3D", "Plot"} <= kinds
    text = json.dumps(layout)
    assert "/joint_states" in text and "/sim/zmp" in text
