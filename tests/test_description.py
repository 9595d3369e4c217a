"""Foundation checks: the parameter file, its loader, the URDF and the DH chain."""
from __future__ import annotations

import copy
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
import yaml

from archie_description import ModelError, default_params_path, load_model
from archie_description.dh import dh_matrix, dh_table, fk_dh
from archie_description.inertia import check_principal_moments
from archie_description.model import model_from_dict
from archie_description.pinocchio_model import build_pinocchio_model, configuration
from archie_description.urdf import default_urdf_path, urdf_string

MODEL = load_model()
RAW = yaml.safe_load(default_params_path().read_text())


def test_total_mass_is_sum_of_table3():
    table3 = sum(r["mass_kg"] for r in RAW["paper"]["table3_mass"].values())
    assert table3 == pytest.approx(4.006, abs=1e-12)
    assert MODEL.total_mass_kg == pytest.approx(table3, abs=1e-12)


def test_every_table_row_is_used_exactly_once():
    rows3 = [r for b in RAW["bodies"].values() for r in (b["table3_rows"] or [])]
    assert sorted(rows3) == list(range(1, 11))
    rows2 = []
    for b in RAW["bodies"].values():
        t2 = b["table2_row"]
        rows2 += list(t2.values()) if isinstance(t2, dict) else ([] if t2 is None else [t2])
    assert sorted(rows2) == list(range(1, 11))


def test_legs_are_mirror_images_in_mass():
    for kind in ("hip", "thigh", "shank", "ankle", "foot"):
        left, right = MODEL.bodies[f"left_{kind}"], MODEL.bodies[f"right_{kind}"]
        assert left.mass_kg == right.mass_kg
        assert np.allclose(left.com_in_body_m * [1, -1, 1], right.com_in_body_m)


def test_triangle_violations_detected_and_corrected_minimally():
    corrected = {c.table2_row: c for c in MODEL.inertia_corrections}
    assert sorted(corrected) == [2, 6, 7, 9]
    for row, c in corrected.items():
        printed = np.array(RAW["paper"]["table2_inertia_kgm2"][row])
        assert np.array_equal(c.printed_kgm2, printed)
        assert check_principal_moments(printed)  # broken as printed
        assert not check_principal_moments(c.corrected_kgm2)
        # Minimal: the correction is the projection onto the violated face of the cone, so the
        # change is normal to it (+v/3, +v/3, -v/3 pattern) and the result lies on the face.
        delta = c.corrected_kgm2 - printed
        assert np.allclose(np.abs(delta), np.abs(delta[0]), rtol=1e-9)
        assert abs(delta.sum()) == pytest.approx(abs(delta[0]), rel=1e-9)
    for name, body in MODEL.bodies.items():
        if body.mass_kg > 0:
            assert np.all(np.linalg.eigvalsh(body.inertia_at_com_kgm2) > 0), name
            assert not check_principal_moments(np.diag(body.inertia_at_com_kgm2)), name


def _bad(mutate):
    raw = copy.deepcopy(RAW)
    mutate(raw)
    with pytest.raises(ModelError) as exc:
        model_from_dict(raw)
    return str(exc.value)


def test_bad_inputs_name_the_field():
    assert "table3_mass.4.mass_kg" in _bad(lambda r: r["paper"]["table3_mass"][4].pop("mass_kg"))
    assert "table3_mass.5.mass_kg" in _bad(lambda r: r["paper"]["table3_mass"][5].__setitem__("mass_kg", -0.1))
    msg = _bad(lambda r: r["paper"]["table2_inertia_kgm2"].__setitem__(3, [1e-4, -1e-4, 1e-4]))
    assert "table2_inertia_kgm2.3" in msg and "positive definite" in msg
    msg = _bad(lambda r: r["paper"]["table2_inertia_kgm2"].__setitem__(1, [1e-4, 1e-4, 1e-2]))
    assert "table2_inertia_kgm2.1" in msg and "triangle" in msg
    msg = _bad(lambda r: r["joints"][2].__setitem__("name", "left_elbow"))
    assert "joints[2].name" in msg and "left_elbow" in msg
    assert "geometry.thigh_length_m" in _bad(lambda r: r["geometry"]["thigh_length_m"].__setitem__("value", 0))
    assert "bodies.thigh.table3_rows" in _bad(lambda r: r["bodies"]["thigh"].__setitem__("table3_rows", [1, 2, 11]))


def test_malformed_yaml_file(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("paper: [unclosed\n")
    with pytest.raises(ModelError, match="not valid YAML"):
        load_model(p)
    # The CLI reports it without a traceback.
    r = subprocess.run([sys.executable, "-m", "archie_description.summary", "--params", str(p)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "not valid YAML" in r.stderr and "Traceback" not in r.stderr


def test_committed_urdf_matches_generator():
    assert default_urdf_path().read_text() == urdf_string(MODEL), \
        "urdf/archie.urdf is stale: run archie_generate_urdf"


def _body_inertia_in_joint_frame(names):
    """Composite spatial inertia of URDF bodies `names` (all in the same link frame)."""
    total = pin.Inertia.Zero()
    for n in names:
        b = MODEL.bodies[n]
        total += pin.Inertia(b.mass_kg, b.com_in_body_m, b.inertia_at_com_kgm2)
    return total


def test_pinocchio_mass_and_inertias_match_parameter_file():
    pm = build_pinocchio_model(MODEL)
    assert pin.computeTotalMass(pm) == pytest.approx(MODEL.total_mass_kg, abs=1e-12)
    # Root joint carries pelvis + trunk (fixed joint merged); the others their child link.
    expected = {"root_joint": _body_inertia_in_joint_frame(["pelvis", "trunk"])}
    for j in MODEL.joints:
        expected[j.name] = _body_inertia_in_joint_frame([j.child])
    for name, inertia in expected.items():
        got = pm.inertias[pm.getJointId(name)]
        assert np.allclose(got.matrix(), inertia.matrix(), atol=1e-14), name


@pytest.fixture(scope="module")
def bullet():
    import pybullet as p
    cid = p.connect(p.DIRECT)
    yield p, cid
    p.disconnect(cid)


def test_pybullet_mass_inertias_and_standing(bullet):
    p, cid = bullet
    p.resetSimulation(physicsClientId=cid)
    p.setGravity(0, 0, -MODEL.gravity_m_s2, physicsClientId=cid)
    p.setTimeStep(1e-3, physicsClientId=cid)
    p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid), physicsClientId=cid)
    rid = p.loadURDF(str(default_urdf_path()), [0, 0, 0], flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    links = {p.getJointInfo(rid, i, physicsClientId=cid)[12].decode(): i for i in range(p.getNumJoints(rid, physicsClientId=cid))}
    links["pelvis"] = -1
    total = 0.0
    for name, idx in links.items():
        info = p.getDynamicsInfo(rid, idx, physicsClientId=cid)
        total += info[0]
        if name in MODEL.bodies:
            b = MODEL.bodies[name]
            assert info[0] == pytest.approx(b.mass_kg, abs=1e-12), name
            assert np.allclose(info[2], np.diag(b.inertia_at_com_kgm2), atol=1e-12), name
            assert np.allclose(info[3], b.com_in_body_m, atol=1e-9), name
        else:
            assert info[0] == 0.0, name  # sole frames are massless
    assert total == pytest.approx(MODEL.total_mass_kg, abs=1e-12)

    # Nominal posture under position hold for 5 s: stays upright at its height.
    q0 = MODEL.nominal_joint_positions_rad()
    com_offset = np.array(p.getDynamicsInfo(rid, -1, physicsClientId=cid)[3])
    p.resetBasePositionAndOrientation(rid, com_offset + [0, 0, MODEL.nominal_pelvis_height_m], [0, 0, 0, 1], physicsClientId=cid)
    joint_idx = [links[j.child] for j in MODEL.joints]
    for k, i in enumerate(joint_idx):
        p.resetJointState(rid, i, q0[k], physicsClientId=cid)
    p.setJointMotorControlArray(rid, joint_idx, p.POSITION_CONTROL, targetPositions=q0,
                                forces=[j.effort_nm for j in MODEL.joints], physicsClientId=cid)
    for _ in range(5000):
        p.stepSimulation(physicsClientId=cid)
    pos, orn = p.getBasePositionAndOrientation(rid, physicsClientId=cid)
    pelvis_z = pos[2] - com_offset[2]
    tilt = np.degrees(np.abs(p.getEulerFromQuaternion(orn)[:2])).max()
    assert abs(pelvis_z - MODEL.nominal_pelvis_height_m) < 0.02
    assert tilt < 2.0


def test_dh_matrix_is_the_papers():
    a, alpha, d, th = 0.3, 0.4, -0.2, 1.1
    expected = np.array([
        [np.cos(th), -np.sin(th) * np.cos(alpha), np.sin(th) * np.sin(alpha), a * np.cos(th)],
        [np.sin(th), np.cos(th) * np.cos(alpha), -np.cos(th) * np.sin(alpha), a * np.sin(th)],
        [0, np.sin(alpha), np.cos(alpha), d], [0, 0, 0, 1]])
    assert np.allclose(dh_matrix(a, alpha, d, th), expected, atol=0)
    assert len(dh_table(MODEL, "left")) == 10


@pytest.mark.parametrize("stance", ["left", "right"])
def test_dh_fk_equals_pinocchio(stance):
    pm = build_pinocchio_model(MODEL)
    data = pm.createData()
    swing = "right" if stance == "left" else "left"
    lo = np.array([j.lower_rad for j in MODEL.joints])
    hi = np.array([j.upper_rad for j in MODEL.joints])
    rng = np.random.default_rng(7 if stance == "left" else 11)
    worst_pos = worst_rot = 0.0
    for _ in range(1000):
        q = rng.uniform(lo, hi)
        pin.framesForwardKinematics(pm, data, configuration(np.eye(4), q))
        stance_sole = data.oMf[pm.getFrameId(f"{stance}_sole")]
        swing_ref = stance_sole.actInv(data.oMf[pm.getFrameId(f"{swing}_sole")])
        pelvis_ref = stance_sole.inverse()  # pelvis is at the world origin here
        got = fk_dh(MODEL, q, stance)
        for ref, t in ((swing_ref, got["swing_sole_in_stance_sole"]), (pelvis_ref, got["pelvis_in_stance_sole"])):
            worst_pos = max(worst_pos, np.abs(ref.translation - t[:3, 3]).max())
            worst_rot = max(worst_rot, np.linalg.norm(pin.log3(ref.rotation.T @ t[:3, :3])))
    assert worst_pos < 1e-9 and worst_rot < 1e-9, (worst_pos, worst_rot)


def test_summary_command_prints_model():
    r = subprocess.run([sys.executable, "-m", "archie_description.summary"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    for text in ("total mass_kg        4.0060", "leg_length_m", "standing com_in_world_m", "left_thigh", "row 7"):
        assert text in r.stdout


def test_urdf_quoteattr_is_the_standard_librarys():
    """archie_description.urdf quotes attribute values as xml.sax.saxutils.quoteattr does."""
    from xml.sax.saxutils import quoteattr as standard

    from archie_description.urdf import quoteattr
    for value in ("left_hip_roll", "a&b<c>d", 'say "hi"', "it's", "both \" and '", "tab\tnl\ncr\r", "", "&amp;"):
        assert quoteattr(value) == standard(value), value
