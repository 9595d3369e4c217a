"""Lockstep start-up race (seen in CI): the simulator starts as soon as the torque node is
discovered, and the gait node comes up later (it plans its walk in the constructor). Its first
references can then be sent before DDS has matched the torque node's readers and be lost.
The lockstep retry (the simulator re-publishes /clock while it waits; the gait re-sends that
tick; the torque node re-sends its command) must carry the run through: no stall, exit 0."""
from __future__ import annotations

import time

import pytest

from ros_helpers import NodeProcess, next_domain_id, ros_env, wait_for

pytestmark = pytest.mark.timeout(240)


def test_a_late_gait_node_does_not_stall_the_lockstep_run(tmp_path):
    env = ros_env(next_domain_id())
    sim_args = ["--ros-args", "-p", "time_mode:=lockstep", "-p", "duration_s:=1.0", "-p", "start_grace_s:=0.0",
                "-p", "lockstep_timeout_s:=20.0"]
    late = ["--ros-args", "-p", "use_sim_time:=true", "-p", "lookahead_ticks:=1"]
    with NodeProcess("torque_node", ["--ros-args", "-p", "use_sim_time:=true"], env=env, log_dir=tmp_path) as torque, \
            NodeProcess("sim_node", sim_args, env=env, log_dir=tmp_path) as sim:
        wait_for(lambda: "start: tick 0" in sim.log() or sim.proc.poll() is not None, 60.0,
                 f"the simulator to start tick 0\n{sim.log()}")
        assert sim.proc.poll() is None, sim.log()
        with NodeProcess("gait_node", late, env=env, log_dir=tmp_path) as gait:
            deadline = time.monotonic() + 60.0
            while sim.proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.1)
            code = sim.proc.poll()
            assert code == 0, f"sim exit {code}\n--- sim\n{sim.log()[-3000:]}\n--- gait\n{gait.log()[-2000:]}" \
                              f"\n--- torque\n{torque.log()[-2000:]}"
            assert "run finished: 1.000 s of sim time" in sim.log()
