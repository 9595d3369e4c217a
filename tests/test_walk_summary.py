"""The walk's verdict on its bag (ROS-free): a bag missing simulator ticks fails the run."""
from __future__ import annotations

from archie_interfaces.topics import COMMAND_PER_TICK_TOPICS, SIM_PER_TICK_TOPICS
from archie_bringup.walk_summary import format_summary_md, lockstep_retries, missing_messages

BASE = {"success": False, "distance_walked_m": 0.6, "min_distance_m": 0.55, "planned_distance_m": 0.6,
        "fell": False, "worst_zmp_margin_m": 0.04, "zmp_margin_bound_m": 0.02, "share_margin_above_bound": 1.0,
        "real_time_factor": 1.5, "duration_s": 9.9, "wall_time_s": 7.0}


def test_a_complete_bag_misses_nothing():
    counts = ({t: 1981 for t in SIM_PER_TICK_TOPICS} | {t: 1984 for t in COMMAND_PER_TICK_TOPICS}
              | {"/clock": 1990, "/sim/status": 10})
    assert missing_messages(counts, 1980, lockstep=True) == {}
    s = BASE | {"message_counts": counts, "bag_missing_messages": {}}
    assert f"- bag: complete ({sum(counts.values())} messages)" in format_summary_md(s)


def test_missing_and_absent_topics_are_named_with_their_shortfall():
    counts = {t: 1981 for t in SIM_PER_TICK_TOPICS}
    counts["/sim/zmp"] = 1500
    del counts["/joint_states"]
    missing = missing_messages(counts, 1980, lockstep=False)  # realtime: references are not per tick
    assert missing == {"/joint_states": 1981, "/sim/zmp": 481}
    md = format_summary_md(BASE | {"message_counts": counts, "bag_missing_messages": missing})
    assert "- bag: **INCOMPLETE**, missing /joint_states: 1981, /sim/zmp: 481" in md


def test_unknown_tick_count_is_reported_as_unknown():
    md = format_summary_md(BASE | {"message_counts": {}, "bag_missing_messages": None})
    assert "completeness unknown" in md


def test_lockstep_needs_a_reference_and_command_per_stepped_tick():
    counts = {t: 1981 for t in SIM_PER_TICK_TOPICS} | {t: 1980 for t in COMMAND_PER_TICK_TOPICS}
    assert missing_messages(counts, 1980, lockstep=True) == {}  # ticks 0..1979 were commanded
    counts["/archie/joint_command"] = 1900
    del counts["/gait/reference"]
    assert missing_messages(counts, 1980, lockstep=True) == {"/archie/joint_command": 80, "/gait/reference": 1980}
    assert missing_messages(counts, 1980, lockstep=False) == {}


def test_completeness_counts_distinct_stamps_and_retries_are_reported():
    """A lockstep retry re-sends ticks: the bag then holds more messages than stamps, and a
    re-sent tick must not hide a lost one (missing_messages takes distinct stamps)."""
    stamps = {t: 1981 for t in SIM_PER_TICK_TOPICS} | {t: 1984 for t in COMMAND_PER_TICK_TOPICS} | {"/clock": 1981}
    counts = {t: n + 4 for t, n in stamps.items() if t in COMMAND_PER_TICK_TOPICS}
    counts |= {t: n for t, n in stamps.items() if t not in COMMAND_PER_TICK_TOPICS} | {"/clock": 1982}
    assert missing_messages(stamps, 1980, lockstep=True) == {}
    assert lockstep_retries(counts, stamps) == 1
    stamps["/gait/reference"] = 1979  # one tick lost, though its message count (1983) looks complete
    assert missing_messages(stamps, 1980, lockstep=True) == {"/gait/reference": 1}
    st = {"time_mode": "lockstep", "commands_applied": 1980, "ticks": 1980, "dropped_commands": 0, "stale_commands": 0}
    md = format_summary_md(BASE | {"message_counts": counts, "bag_missing_messages": {}, "lockstep_retries": 1,
                                   "live": {"status": st}})
    assert "1 lockstep retries (/clock re-published, the tick re-sent)" in md
