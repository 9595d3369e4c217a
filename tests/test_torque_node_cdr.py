"""The torque node's per-tick messages written as CDR directly (archie_dynamics.balance_messages
BalanceStateTemplates, diagnostics_cdr) decode to the messages they replace: BalanceState field
by field bit for bit (on a short stabilized walk in process, every contact/ZMP case it has), and
DiagnosticArray byte for byte against cdr_template.serialize."""
from __future__ import annotations

import array
import itertools
import struct

import numpy as np

from archie_dynamics.balance_messages import BalanceStateTemplates, balance_state_msg
from archie_dynamics.diagnostics_cdr import diagnostic_array_cdr
from archie_interfaces import cdr_template as cdr
from archie_interfaces.stamps import to_time_msg


def _fields(msg, prefix=""):
    """(path, value) of every leaf; floats as their bytes (so -0.0 and 0.0 differ)."""
    out = []
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            out += _fields(v, prefix + name + ".")
        elif isinstance(v, float):
            out.append((prefix + name, struct.pack("<d", v)))
        elif isinstance(v, (array.array, np.ndarray, list)):
            out.append((prefix + name, np.asarray(v, dtype=float).tobytes()))
        else:
            out.append((prefix + name, v))
    return out


def test_balance_state_templates_equal_the_message():
    from archie_msgs.msg import BalanceState
    from archie_sweep.runner import RunSpec, run
    from rclpy.serialization import deserialize_message
    trace = []
    run(RunSpec(torque={"mode": "stabilized"}, extra_s=-7.0), trace=trace)
    templates = BalanceStateTemplates()
    stamp_ns = 123_456_789_012
    for m, est, cor in trace:
        got = deserialize_message(templates.encode(m.time_ns + stamp_ns, est, cor), BalanceState)
        assert _fields(got) == _fields(balance_state_msg(m.time_ns + stamp_ns, est, cor)), m.time_ns
    # a foot off the ground and no loaded foot (NaN ZMP: invalid, zero) as well
    _, est, cor = trace[-1]
    est = type(est)(**{**est.__dict__, "contact": {"left": False, "right": True},
                       "zmp_in_world_m": np.full(3, np.nan)})
    got = deserialize_message(templates.encode(5, est, cor), BalanceState)
    assert _fields(got) == _fields(balance_state_msg(5, est, cor))
    assert not got.zmp_measured_valid and got.right_contact and not got.left_contact


def test_diagnostic_array_cdr_equals_the_serialized_message():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from std_msgs.msg import Header
    cases = itertools.product([0, 5_000_000, 12_345_678_901], ["", "world"], ["torque_node: admissibility", "ab"],
                              ["admissible", "", "not admissible: ZMP 0.01 m outside"], ["archie", "a"],
                              [[], [("k", "v")], [("zmp_margin_m", "0.0123"), ("phase", "double_support"), ("x", "")]],
                              [0, 1, 2])
    for stamp_ns, frame, name, message, hw, values, level in cases:
        status = DiagnosticStatus(level=bytes([level]), name=name, message=message, hardware_id=hw,
                                  values=[KeyValue(key=k, value=v) for k, v in values])
        msg = DiagnosticArray(header=Header(stamp=to_time_msg(stamp_ns), frame_id=frame), status=[status])
        assert diagnostic_array_cdr(stamp_ns, frame, [(level, name, message, hw, values)]) == cdr.serialize(msg)
    assert diagnostic_array_cdr(7, "", []) == cdr.serialize(DiagnosticArray(header=Header(stamp=to_time_msg(7))))
