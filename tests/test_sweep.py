"""archie_sweep on a local Ray with 2 workers: table, figures, error rows, resume; sim_world checks."""
from __future__ import annotations

import math

import numpy as np
import pytest

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_sweep_table_figures_and_resume(tmp_path, local_ray):
    from archie_sweep.sweep import run_sweep
    spec = {"name": "t", "backend": "inprocess", "base": {"steps": 1, "push_time_s": 2.5},
            "grid": {"push_direction_deg": [0, 90], "push_impulse_ns": [0.2, 30.0]}}
    s = run_sweep(spec, tmp_path, figures=True)
    assert s["ran"] == 4 and len(s["rows"]) == 4
    assert all(r["status"] == "ok" for r in s["rows"])
    by = {(r["push_direction_deg"], r["push_impulse_ns"]): r for r in s["rows"]}
    print({k: (r["success"], r["fell"], r["distance_m"], r["error"]) for k, r in by.items()})
    assert by[(90, 30.0)]["fell"] is True and by[(0, 0.2)]["success"] is True
    assert (tmp_path / "results.csv").exists() and (tmp_path / "report.md").exists()
    assert (tmp_path / "figures" / "push_recovery_map.png").exists()
    again = run_sweep(spec, tmp_path, figures=False)
    assert again["ran"] == 0 and again["skipped"] == 4 and len(again["rows"]) == 4


def test_crashing_runs_become_error_rows(tmp_path, local_ray):
    from archie_sweep.sweep import run_sweep
    s = run_sweep({"name": "c", "grid": {"crash": ["raise", "exit"]}}, tmp_path, figures=False)
    rows = {r["crash"]: r for r in s["rows"]}
    assert rows["raise"]["status"] == "error" and "deliberate crash" in rows["raise"]["error"]
    assert rows["exit"]["status"] == "error" and rows["exit"]["error"]


def test_terrain_contact_heights():
    from archie_description.model import load_model
    from archie_sim.sim_config import SimConfig
    from archie_sim.sim_core import SimCore
    model = load_model()
    core = SimCore(model, SimConfig(slope_pitch_rad=0.08, slope_roll_rad=-0.05,
                                    terrain_boxes="[{x: 0.8, y: 0.3, size: [0.2, 0.2], height: 0.07}]"))
    try:
        for _ in range(40):
            core.step_tick()
        import pybullet as pb
        for leg in ("left", "right"):
            pts = pb.getContactPoints(core.robot, core.plane, core.foot_link[leg], -1, physicsClientId=core.client)
            assert pts
            for p in pts:  # positionOnB: on the plane
                x, y, z = p[6]
                assert z == pytest.approx(core.terrain.plane_height_m(x, y), abs=2e-3)
        assert core.terrain.plane_height_m(1.0, 0.0) == pytest.approx(math.tan(0.08), rel=1e-3)
        assert core.terrain.ground_height_m(0.8, 0.3) == pytest.approx(core.terrain.box_base_m(core.terrain.boxes[0]) + 0.07)
        ray_hit = pb.rayTest([0.8, 0.3, 1.0], [0.8, 0.3, -1.0], physicsClientId=core.client)[0]
        assert ray_hit[0] == core.ground[1] and ray_hit[3][2] == pytest.approx(core.terrain.ground_height_m(0.8, 0.3), abs=1e-6)
    finally:
        core.close()


def test_mismatched_total_mass_and_triangle():
    from archie_description.model import load_model
    from archie_sim.sim_config import SimConfig
    from archie_sim.sim_core import SimCore
    from archie_sim.sim_world import check_sim_inertias, mismatched_model
    import pybullet as pb
    model = load_model()
    for s in (0.8, 1.05, 1.2, 1.65, 1.9):  # these scales round some on-bound rows to a violation
        check_sim_inertias(mismatched_model(model, s))
    core = SimCore(model, SimConfig(mass_scale=1.3, body_mass_scale="{trunk: 1.5}", com_offset_m="{trunk: [0.02, 0, 0]}"))
    try:
        masses = [pb.getDynamicsInfo(core.robot, i, physicsClientId=core.client)[0] for i in range(-1, 13)]
        want = 1.3 * model.total_mass_kg + 0.5 * 1.3 * model.bodies["trunk"].mass_kg
        assert sum(masses) == pytest.approx(want, rel=1e-9)
        assert core.model.total_mass_kg == pytest.approx(want, rel=1e-12)
    finally:
        core.close()
    bad = mismatched_model(model, 1.0, com_offset_m="{trunk: [0.01, 0, 0]}")
    from dataclasses import replace
    b = bad.bodies["trunk"]
    broken = replace(bad, bodies={**bad.bodies, "trunk": replace(b, inertia_at_com_kgm2=np.diag([1.0, 0.1, 0.1]))})
    with pytest.raises(ValueError, match="triangle"):
        check_sim_inertias(broken)
