"""The analysis' fast paths give what the per-message path gives (numpy decoding of the
fixed-layout topics, the forked CSV/figure writers, the vectorised margins), and the
feedforward-vs-applied comparison pairs each effort with the command it answers."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from archie_analysis import analyze_bag
from archie_analysis.tables import _cells, read_tables
from archie_bags.reader import open_bag
from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag

pytestmark = pytest.mark.timeout(300)

PER_TICK = ("/joint_states", "/archie/joint_command", "/gait/reference", "/sim/pelvis_odometry", "/sim/zmp",
            "/dynamics/zmp", "/sim/left_foot_wrench", "/sim/right_foot_wrench", "/clock", "/tf")


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk(duration_s=2.0, distance_m=0.08)


@pytest.fixture(scope="module", params=["mcap", "sqlite3"])
def bag(request, tmp_path_factory, walk):
    path = tmp_path_factory.mktemp(f"fast_{request.param}") / "bag"
    write_synthetic_bag(path, walk, request.param)
    return path


def test_numpy_decoding_equals_the_deserialiser(bag):
    with open_bag(bag) as b:
        ref = read_tables(b, progress=False, decode="objects")
    with open_bag(bag) as b:
        fast = read_tables(b, progress=False)
    assert list(ref) == list(fast)
    for topic in PER_TICK:
        assert getattr(fast[topic], "decoded_by", "") == "numpy", topic
    for topic, a in ref.items():
        b = fast[topic]
        assert a.n == b.n and list(a.num) == list(b.num) and list(a.text) == list(b.text), topic
        for key in a.num:
            ca, cb = a.column(key), b.column(key)
            assert ca.dtype == cb.dtype and np.array_equal(ca, cb, equal_nan=True), (topic, key)
            assert _cells(a.num[key]) == _cells(b.num[key]), (topic, key)       # CSV text
        for key in a.text:
            assert a.text_column(key) == b.text_column(key), (topic, key)


def test_fast_analysis_writes_the_same_files(bag, tmp_path):
    slow = analyze_bag(bag, tmp_path / "slow", decode="objects", parallel=False)
    fast = analyze_bag(bag, tmp_path / "fast")
    assert json.dumps(slow, sort_keys=True) == json.dumps(fast, sort_keys=True)
    names = sorted(p.relative_to(tmp_path / "slow") for p in (tmp_path / "slow").rglob("*") if p.is_file())
    assert names == sorted(p.relative_to(tmp_path / "fast") for p in (tmp_path / "fast").rglob("*") if p.is_file())
    for name in names:       # CSVs, summary, report and the PNGs byte for byte
        assert (tmp_path / "slow" / name).read_bytes() == (tmp_path / "fast" / name).read_bytes(), name


def test_a_layout_change_falls_back_to_per_message(tmp_path, walk):
    """Offsets from the first message; a payload of another length or other layout bytes
    (frame id, string or sequence lengths) is refused (read_tables then decodes the topic
    message by message)."""
    from archie_analysis.fastcdr import NotFixed, decode, layout
    with open_bag(_bag(tmp_path, walk)) as b:
        raws = [raw for _, _, _, raw in b.raw_messages(["/sim/zmp"])]
        lay = layout(b.typestore, "geometry_msgs/msg/PointStamped", raws[0])
        cols = decode(lay, raws)
        assert set(cols) == {"header.stamp_ns", "point.x", "point.y", "point.z"}
        msg = b.deserialize("/sim/zmp", "geometry_msgs/msg/PointStamped", raws[3])
        assert cols["point.y"][3] == msg.point.y and cols["header.stamp_ns"][3] == \
            msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        other = b.typestore.serialize_cdr(dataclasses.replace(msg, header=dataclasses.replace(
            msg.header, frame_id="a_longer_frame_id")), "geometry_msgs/msg/PointStamped")
        with pytest.raises(NotFixed):
            decode(lay, raws[:5] + [other])
        same_len = bytearray(raws[1])
        x_off = next(off for key, off, *_ in lay.nums if key == "point.x")
        same_len[x_off + 7] ^= 0x40                  # a number changes: still the layout, decoded
        assert decode(lay, [raws[0], bytes(same_len)])["point.x"][1] != cols["point.x"][1]
        bad = bytearray(raws[1])
        bad[lay.fixed[0][0]] ^= 0x01                 # the frame id's length word
        with pytest.raises(NotFixed):
            decode(lay, [raws[0], bytes(bad)])


def _bag(tmp_path, walk):
    path = tmp_path / "bag"
    write_synthetic_bag(path, walk, "mcap")
    return path


def test_feedforward_is_compared_with_the_effort_that_answers_it(tmp_path, walk):
    """The applied effort at stamp t is the mean over the tick that ended at t: the response to
    the command stamped t - dt. A run whose effort is exactly the previous tick's command (and 0
    at tick 0) compares as equal; pairing equal stamps would not."""
    lagged = np.vstack([np.zeros((1, walk.tau_ff.shape[1])), walk.tau_ff[:-1]])
    w = dataclasses.replace(walk, tau_applied=lagged)
    write_synthetic_bag(tmp_path / "bag", w)
    s = analyze_bag(tmp_path / "bag", tmp_path / "out", csv=False)
    ffa = s["feedforward_vs_applied"]
    assert ffa["overall_rms_nm"] == 0.0 and ffa["overall_max_nm"] == 0.0
    equal_stamps = walk.tau_ff - lagged
    assert np.sqrt(np.mean(equal_stamps ** 2)) > 0.01      # what the old pairing reported (tick 0 included)
    report = (tmp_path / "out" / "report.md").read_text()
    assert "command of tick k-1 vs effort of tick k" in report
