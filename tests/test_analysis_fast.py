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


def test_vectorised_hulls_are_convex_hulls():
    """hulls_ccw (all ticks at once) gives archie_dynamics' convex_hull of each tick:
    the same vertices in the same order, for generic feet and for the degenerate cases handed
    to the monotone chain (feet side by side at equal x, repeated corners, collinear points)."""
    from archie_analysis.core import hulls_ccw
    from archie_dynamics.admissibility import convex_hull, sole_corners
    rng = np.random.default_rng(7)
    n = 400
    yaw = rng.uniform(-0.4, 0.4, (n, 2))
    rot = np.zeros((n, 2, 3, 3))
    rot[..., 0, 0] = rot[..., 1, 1] = np.cos(yaw)
    rot[..., 1, 0] = np.sin(yaw)
    rot[..., 0, 1] = -np.sin(yaw)
    rot[..., 2, 2] = 1.0
    pos = np.zeros((n, 2, 3))
    pos[:, 0, :2] = rng.uniform(-0.2, 0.8, (n, 2))
    pos[:, 1, :2] = pos[:, 0, :2] + rng.uniform(-0.25, 0.25, (n, 2))
    pos[:50, 1, 0] = pos[:50, 0, 0]                     # side by side, equal x: collinear front edges
    pos[:50, 1, 1] = pos[:50, 0, 1] - 0.14
    rot[:50, 1] = rot[:50, 0] = np.eye(3)
    pos[50:60, 1] = pos[50:60, 0]                       # both soles in one place: repeated corners
    rot[50:60, 1] = rot[50:60, 0]
    both = np.concatenate([sole_corners(rot[:, i], pos[:, i], 0.18, 0.10) for i in range(2)], axis=1)
    cases = [np.round(both, 15), np.round(both[:, :4], 15)]
    line = np.zeros((5, 4, 2))
    line[..., 0] = np.arange(4) * 0.1                    # all on one line
    cases.append(np.round(line, 15))
    for pts in cases:
        verts, counts = hulls_ccw(pts)
        for r in range(len(pts)):
            ref = convex_hull(pts[r])
            assert counts[r] == len(ref), r
            assert np.array_equal(verts[r, :counts[r]], ref), r


def test_thinning_keeps_every_extreme_and_every_gap():
    """Long lines are drawn through min/max per bucket: every bucket's extremes and edges stay,
    so do the NaN gaps (one sample per gap), and the line is thinned to a few thousand points."""
    from archie_analysis.figures import THIN_BUCKETS, thin_indices
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(size=12001))
    y[3000:3400] = np.nan
    y[7000] = np.inf
    k = thin_indices(y)
    assert np.all(np.diff(k) > 0) and len(k) <= 4 * THIN_BUCKETS + 10
    assert k[0] == 0 and k[-1] == len(y) - 1
    fin = np.isfinite(y)
    assert np.nanmax(y[k][np.isfinite(y[k])]) == np.max(y[fin]) and np.min(y[k][np.isfinite(y[k])]) == np.min(y[fin])
    # the same runs of finite samples (a gap stays a gap, none is bridged)
    runs = lambda f: np.count_nonzero(np.diff(f.astype(int)) == 1) + int(f[0])   # noqa: E731
    assert runs(np.isfinite(y[k])) == runs(fin)
    bucket = (np.arange(len(y)) * THIN_BUCKETS) // len(y)
    for b in rng.integers(0, THIN_BUCKETS, 40):
        sel = (bucket == b) & fin
        if sel.any():
            kept = k[(bucket[k] == b) & fin[k]]
            assert y[kept].max() == y[sel].max() and y[kept].min() == y[sel].min()


def test_a_failing_figure_worker_leaves_the_figures_to_the_analysis(tmp_path, walk, monkeypatch):
    """The figure worker (forked before the bag is read, matplotlib imported there) dying at once
    costs nothing but time: analyze_bag draws every figure itself, the same files."""
    import os

    import archie_analysis.core as core
    bag = _bag(tmp_path, walk)
    ok = analyze_bag(bag, tmp_path / "ok", csv=False)
    monkeypatch.setattr(core, "_figure_worker", lambda conn: os._exit(3))
    s = analyze_bag(bag, tmp_path / "dead", csv=False)
    assert s["figures"] == ok["figures"] and len(s["figures"]) == 8
    for name in s["figures"].values():
        assert (tmp_path / "dead" / name).read_bytes() == (tmp_path / "ok" / name).read_bytes(), name


def test_diagnostic_arrays_are_parsed_like_the_deserialiser():
    """tables.diagnostic_fields (the CDR read directly) gives flatten()'s columns: levels,
    numeric and boolean values, texts (cut to 200 characters), unnamed statuses, empty and
    non-ASCII strings, several statuses."""
    from rosbags.typesys import Stores, get_typestore

    from archie_analysis.tables import _same, diagnostic_fields, flatten
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    def msg(statuses, frame="base"):
        st = [T["diagnostic_msgs/msg/DiagnosticStatus"](
            level=level, name=name, message=message, hardware_id=hw,
            values=[T["diagnostic_msgs/msg/KeyValue"](key=k, value=v) for k, v in values])
            for level, name, message, hw, values in statuses]
        return T["diagnostic_msgs/msg/DiagnosticArray"](header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=3, nanosec=7), frame_id=frame), status=st)
    cases = [msg([]), msg([(0, "a", "", "", [])]),
             msg([(2, "sim", "fell: x", "hw", [("fallen", "true"), ("x", "1.5"), ("s", "abc"), ("e", "")]),
                  (1, "", "m", "h2", [("k", "nan"), ("k2", " False ")])], frame=""),
             msg([(0, "xyz", "é ü", "", [("ä", "ö")])]), msg([(0, "n", "m" * 300, "", [("t", "z" * 300)])])]
    for m in cases:
        raw = ts.serialize_cdr(m, "diagnostic_msgs/msg/DiagnosticArray")
        nums: dict = {}
        texts: dict = {}
        flatten(ts.deserialize_cdr(raw, "diagnostic_msgs/msg/DiagnosticArray"), nums, texts)
        got_nums, got_texts = diagnostic_fields(raw)
        assert _same(nums, got_nums) and list(texts.items()) == list(got_texts.items())
    with pytest.raises(ValueError):
        diagnostic_fields(b"\x00\x00\x00\x00" + raw[4:])            # big-endian: not this parser's


def test_csv_float_texts_are_repr():
    """The CSV text of a float is repr() ('' for NaN) whether Arrow's cast writes it (1e-4 <=
    |x| < 1e10 and zero, '.0' added to integers) or repr itself (the rest): random bit patterns,
    scaled normals, decimals, the bounds, the powers of ten and their neighbours."""
    from archie_analysis.tables import _arrow, float_texts
    rng = np.random.default_rng(11)
    parts = [rng.integers(0, 2**64, 200_000, dtype=np.uint64).view(np.float64),
             rng.normal(size=100_000) * 10.0 ** rng.integers(-7, 17, 100_000),
             rng.integers(1, 10**9, 50_000) / 10.0 ** rng.integers(0, 9, 50_000),
             rng.integers(-10**6, 10**6, 20_000).astype(float)]
    edges = [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, 0.1 + 0.2, 1 / 3]
    for e in range(-6, 18):
        p = 10.0 ** e
        edges += [p, -p, np.nextafter(p, 0), np.nextafter(p, np.inf), 0.5 * p, 1.5 * p]
    vals = np.concatenate(parts + [np.array(edges)])
    want = ["" if v != v else repr(v) for v in vals.tolist()]
    assert float_texts(vals, arrow=False) == want
    if _arrow() is None:
        pytest.skip("pyarrow not installed: the repr path only")
    assert float_texts(vals) == want

    from archie_analysis.csv_arrow import column_texts
    pa, pc = _arrow()
    assert column_texts(pa, pc, vals).to_pylist() == want


def test_csv_rows_built_in_arrow_are_csv_writers():
    """csv_arrow's rows are what csv.writer writes from tables._cells: numpy float, int, bool
    columns (few distinct values, -0.0, NaN), columns added row by row (floats, ints, mixed,
    ints beyond int64) and text columns."""
    import csv
    import io
    from archie_analysis.csv_arrow import csv_rows
    from archie_analysis.tables import _arrow
    if _arrow() is None:
        pytest.skip("pyarrow not installed")
    rng = np.random.default_rng(5)
    n = 600
    floats = rng.normal(size=n) * 10.0 ** rng.integers(-8, 12, n)
    floats[::7] = np.nan
    floats[3] = -0.0
    few = np.repeat([0.0, 1.5, np.nan, 2e-5], n // 4)
    nums = [floats, few, rng.integers(-10**12, 10**12, n), rng.integers(0, 2, n).astype(bool),
            np.arange(n, dtype=np.uint64) + np.uint64(2**63), list(floats), list(range(n)),
            [1, 2.5, True, float("nan")] * (n // 4), [2**64 + i for i in range(n)]]
    texts = [[f"status {i % 3}" for i in range(n)], [""] * n]
    cells = [_cells(c) for c in nums] + texts
    want = io.StringIO(newline="")
    csv.writer(want).writerows(zip(*cells))
    assert bytes(csv_rows(_arrow(), nums, texts, memo={})) == want.getvalue().encode()


def test_savgol_derivative_is_scipys_bit_for_bit():
    """savgol.savgol_derivative (numpy) gives scipy.signal.savgol_filter(deriv=1, axis=0,
    mode='interp') to the bit: windows 3-7, 1-D and 2-D, the tick of the bags and steps whose
    coefficients take ndimage's antisymmetric loop (1 s, 10 s), NaN inside; NaN in an edge
    window raises as scipy does."""
    from scipy.signal import savgol_filter
    from archie_analysis.savgol import savgol_derivative
    rng = np.random.default_rng(3)
    for delta in (0.005, 0.005000000000000001, 0.001, 1.0, 10.0):
        for trial in range(30):
            n = int(rng.integers(3, 300))
            win = min(7, n if n % 2 else n - 1)
            x = rng.normal(size=(n,) if trial % 3 == 0 else (n, int(rng.integers(1, 11)))) * 10 ** rng.uniform(-3, 3)
            if trial % 5 == 0 and n > 20:
                x[10] = np.nan
            ref = savgol_filter(x, win, min(3, win - 1), deriv=1, delta=delta, axis=0, mode="interp")
            assert np.array_equal(savgol_derivative(x, win, min(3, win - 1), delta), ref, equal_nan=True), (delta, n)
    x = np.ones((10, 2))
    x[0, 0] = np.nan
    with pytest.raises(ValueError):
        savgol_derivative(x, 7, 3, 0.005)
