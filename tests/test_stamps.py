"""archie_interfaces.stamps: integer nanoseconds <-> (sec, nanosec) <-> builtin_interfaces/Time."""
import pytest

from archie_interfaces.stamps import from_time_msg, ns_of, split_ns, to_time_msg


@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, 12_345_678_901, 2**31 * 1_000_000_000 - 1])
def test_round_trip(ns):
    sec, nanosec = split_ns(ns)
    assert 0 <= nanosec < 1_000_000_000 and ns_of(sec, nanosec) == ns
    msg = to_time_msg(ns)
    assert (msg.sec, msg.nanosec) == (sec, nanosec) and from_time_msg(msg) == ns

