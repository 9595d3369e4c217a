"""Bag reading core and archie_bag_info: both storage formats, and every bag problem gives
a one-line message naming it, exit status 2 and no traceback (CLI run as a subprocess)."""
from __future__ import annotations

import json
import random
import shutil
import subprocess
from pathlib import Path

import pytest

from archie_bags.reader import BagError, open_bag
from fixtures.bag_synthetic import synthetic_walk, write_synthetic_bag
from archie_interfaces.topics import SUITE_TOPICS
from archie_bags.writer import BagWriter
from ros_helpers import VENV_BIN

pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module")
def walk():
    return synthetic_walk(duration_s=1.5)


@pytest.fixture(scope="module")
def bags(tmp_path_factory, walk):
    root = tmp_path_factory.mktemp("bags")
    out = {}
    for storage in ("mcap", "sqlite3"):
        out[storage] = root / f"walk_{storage}"
        out[storage + "_counts"] = write_synthetic_bag(out[storage], walk, storage)
    return out


def run_cli(exe: str, *args) -> subprocess.CompletedProcess:
    return subprocess.run([str(VENV_BIN / exe), *map(str, args)], capture_output=True, text=True, timeout=120)


def assert_clean_error(r: subprocess.CompletedProcess, *needles: str):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    err = r.stderr.strip().splitlines()
    assert err and "error:" in err[-1], r.stderr
    for needle in needles:
        assert needle in r.stderr, (needle, r.stderr)


def storage_file(bag: Path) -> Path:
    return next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_reader_reads_every_topic_of_both_formats(bags, walk, storage):
    counts = bags[storage + "_counts"]
    with open_bag(bags[storage]) as bag:
        assert bag.storage == storage
        assert set(bag.topics) == set(SUITE_TOPICS)
        for topic, info in bag.topics.items():
            assert info.msgtype == SUITE_TOPICS[topic] and info.count == counts[topic]
        seen = {}
        first_js = None
        for topic, _, msg in bag.messages():
            seen[topic] = seen.get(topic, 0) + 1
            if topic == "/joint_states" and first_js is None:
                first_js = msg
        assert seen == {t: n for t, n in counts.items() if n}   # topics registered without messages (/sim/push)
        assert list(first_js.position) == pytest.approx(list(walk.q_meas[0]))
        assert bag.duration_ns == int(walk.stamps_ns[-1] - walk.stamps_ns[0])


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_info_prints_what_ros2_bag_info_shows(bags, storage):
    r = run_cli("archie_bag_info", bags[storage])
    assert r.returncode == 0, r.stderr
    assert f"Storage id:        {storage}" in r.stdout
    assert "Duration:          1.500000000s" in r.stdout
    for topic, msgtype in SUITE_TOPICS.items():
        line = next(ln for ln in r.stdout.splitlines() if f"Topic: {topic} " in ln)
        assert f"Type: {msgtype}" in line and f"Count: {bags[storage + '_counts'][topic]}" in line
    js = next(ln for ln in r.stdout.splitlines() if "Topic: /joint_states " in ln)
    assert "Rate: 200.0 Hz" in js and "QoS: reliable/volatile" in js
    desc = next(ln for ln in r.stdout.splitlines() if "Topic: /robot_description " in ln)
    assert "transient_local" in desc
    j = json.loads(run_cli("archie_bag_info", bags[storage], "--json").stdout)
    assert j["message_count"] == sum(bags[storage + "_counts"].values())
    rates = {t["topic"]: t["rate_hz"] for t in j["topics"]}
    assert rates["/sim/zmp"] == pytest.approx(200.0, rel=1e-6)


def _make_empty(path: Path, storage: str):
    with BagWriter(path, storage) as w:
        w.add_topic("/joint_states", SUITE_TOPICS["/joint_states"])


def _make_unknown(path: Path, storage: str):
    with BagWriter(path, storage) as w:
        w.add_topic("/joint_states", "archie_private/msg/Mystery", msgdef="", rihs01="RIHS01_" + "0" * 64)
        w.write_raw("/joint_states", 1, b"\x00\x01\x00\x00\x05\x00\x00\x00")


def _truncate(src: Path, dst: Path):
    shutil.copytree(src, dst)
    f = storage_file(dst)
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])


def _corrupt(src: Path, dst: Path):
    shutil.copytree(src, dst)
    f = storage_file(dst)
    d = f.read_bytes()
    rnd = random.Random(7)
    third = len(d) // 3
    f.write_bytes(d[:third] + bytes(rnd.getrandbits(8) for _ in range(third)) + d[2 * third:])


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
@pytest.mark.parametrize("exe", ["archie_bag_info", "archie_analyze"])
@pytest.mark.parametrize("case", ["empty", "truncated", "corrupt", "unknown_type"])
def test_bad_bags_give_clean_errors(tmp_path, bags, storage, exe, case):
    bag = tmp_path / case
    needle = {"empty": "is empty", "truncated": "truncated", "corrupt": "corrupt",
              "unknown_type": "unknown message type"}[case]
    if case == "empty":
        _make_empty(bag, storage)
    elif case == "truncated":
        _truncate(bags[storage], bag)
    elif case == "corrupt":
        _corrupt(bags[storage], bag)
    else:
        _make_unknown(bag, storage)
        needle = "archie_private/msg/Mystery"
    r = run_cli(exe, bag, *(["--out", tmp_path / "out"] if exe == "archie_analyze" else []))
    assert_clean_error(r, needle)
    if case != "unknown_type":
        with pytest.raises(BagError):
            with open_bag(bag) as b:
                for _ in b.raw_messages():
                    pass


@pytest.mark.parametrize("exe", ["archie_bag_info", "archie_analyze"])
def test_paths_that_are_not_bags(tmp_path, exe):
    plain_dir = tmp_path / "plain"
    plain_dir.mkdir()
    (plain_dir / "notes.txt").write_text("hello")
    assert_clean_error(run_cli(exe, tmp_path / "does_not_exist"), "no such file or directory")
    assert_clean_error(run_cli(exe, plain_dir), "not a rosbag2 bag", "metadata.yaml")
    assert_clean_error(run_cli(exe, plain_dir / "notes.txt"), "not a rosbag2 bag")
    broken = tmp_path / "broken_meta"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    (broken / "broken_meta_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64 + b"\x89MCAP0\r\n")
    assert_clean_error(run_cli(exe, broken), "cannot be read")


def test_storage_file_path_is_accepted(bags):
    r = run_cli("archie_bag_info", storage_file(bags["mcap"]))
    assert r.returncode == 0 and "Topic: /joint_states" in r.stdout


def test_require_names_missing_and_wrong_topics(tmp_path, walk):
    bag = tmp_path / "partial"
    write_synthetic_bag(bag, walk, exclude=("/sim/zmp", "/gait/reference"))
    with open_bag(bag) as b:
        with pytest.raises(BagError, match=r"missing topics: /sim/zmp, /gait/reference"):
            b.require({"/sim/zmp": SUITE_TOPICS["/sim/zmp"], "/gait/reference": SUITE_TOPICS["/sim/zmp"],
                       "/joint_states": SUITE_TOPICS["/joint_states"]})
        with pytest.raises(BagError, match=r"/joint_states has type sensor_msgs/msg/JointState, expected"):
            b.require({"/joint_states": "std_msgs/msg/String"})
        b.require({"/joint_states": SUITE_TOPICS["/joint_states"]})


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_raw_by_topic_is_raw_messages_per_topic(bags, storage, monkeypatch):
    """raw_by_topic: each topic's bag times and CDR bytes in raw_messages' order, whether the
    mcap file is read with numpy (mcap_columns) or, when it cannot be, through rosbags."""
    import archie_bags.mcap_columns as mc
    import archie_bags.reader as reader
    with open_bag(bags[storage]) as b:
        ref: dict = {}
        for topic, _, t, raw in b.raw_messages():
            ref.setdefault(topic, ([], []))
            ref[topic][0].append(t)
            ref[topic][1].append(raw)
        assert b.raw_by_topic() == ref
        assert b.raw_by_topic(["/sim/zmp", "/clock"]) == {t: ref[t] for t in ("/sim/zmp", "/clock")}
        if storage == "mcap":
            files = sorted(bags[storage].glob("*.mcap"))
            assert mc.read_columns(files[0], set(ref)) == ref            # the numpy path itself
            indexed = mc._indexed
            for keep in (lambda at: at[::3], lambda at: at[:0]):   # records no index lists: walked
                monkeypatch.setattr(mc, "_indexed", lambda *a, keep=keep: keep(indexed(*a)))
                assert mc.read_columns(files[0], set(ref)) == ref
            monkeypatch.setattr(mc, "_indexed", indexed)

            def unsupported(*_):
                raise mc.Unsupported("test")
            monkeypatch.setattr(reader, "read_columns", unsupported)
            assert b.raw_by_topic() == ref
