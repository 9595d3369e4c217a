"""Generate the Archie URDF from the model (the committed urdf/archie.urdf is its output).

Links: pelvis (root, floating in use), trunk (fixed to pelvis), per leg hip, thigh,
shank, ankle, foot, and a massless `<leg>_sole` frame at the sole centre; last the massless IMU
frame (`imu_link`, fixed to the pelvis at the mount of the parameter file's sensors.imu).
Collision: a box per foot only (the sole), so contacts are the foot-ground ones. Visual: simple
shapes sized from the parameter file (rods, servo cylinders, the soles), coloured per side.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .model import LEGS, ArchieModel, load_model

_FMT = "{:.12g}"


def quoteattr(value: str) -> str:
    """An XML attribute value with its quotes, as xml.sax.saxutils.quoteattr gives it (here:
    that module imports urllib.request, http.client and ssl, 0.02 s in each node process that
    builds the URDF)."""
    for raw, entity in (("&", "&amp;"), (">", "&gt;"), ("<", "&lt;"), ("\n", "&#10;"), ("\r", "&#13;"), ("\t", "&#9;")):
        value = value.replace(raw, entity)
    if '"' not in value:
        return f'"{value}"'
    if "'" not in value:
        return f"'{value}'"
    return '"{}"'.format(value.replace('"', "&quot;"))


def _v(x) -> str:
    return " ".join(_FMT.format(float(c)) for c in x)


def _inertial(body) -> str:
    i = body.inertia_at_com_kgm2
    return (f'    <inertial>\n      <origin xyz="{_v(body.com_in_body_m)}" rpy="0 0 0"/>\n'
            f'      <mass value="{_FMT.format(body.mass_kg)}"/>\n'
            f'      <inertia ixx="{_FMT.format(i[0, 0])}" ixy="{_FMT.format(i[0, 1])}" ixz="{_FMT.format(i[0, 2])}" '
            f'iyy="{_FMT.format(i[1, 1])}" iyz="{_FMT.format(i[1, 2])}" izz="{_FMT.format(i[2, 2])}"/>\n'
            f'    </inertial>\n')


def _box(size, xyz, tag: str, material: str = "grey") -> str:
    geometry = f'<geometry><box size="{_v(size)}"/></geometry>'
    mat = f'<material name="{material}"/>' if tag == "visual" else ""
    return f'    <{tag}>\n      <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n      {geometry}{mat}\n    </{tag}>\n'


def _cylinder(radius: float, length: float, xyz, rpy, material: str) -> str:
    """A visual cylinder (URDF cylinders lie along their z axis: rpy turns them)."""
    return (f'    <visual>\n      <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>\n'
            f'      <geometry><cylinder radius="{_FMT.format(radius)}" length="{_FMT.format(length)}"/></geometry>'
            f'<material name="{material}"/>\n    </visual>\n')


# Visual colours (visual geometry only; collision is the soles alone).
MATERIALS = {"grey": "0.6 0.6 0.65 1", "body": "0.85 0.85 0.88 1", "servo": "0.15 0.15 0.18 1",
             "left": "0.20 0.45 0.85 1", "right": "0.85 0.30 0.20 1", "sole": "0.25 0.25 0.25 1"}


def _visuals(model: ArchieModel, kind: str, side: str) -> str:
    """Visual shapes of one link, sized from the parameter file: links as rods between their
    joints, servos as dark cylinders on the joint axes, the feet as the real soles."""
    pi2 = 1.5707963267948966
    half_hip = model.hip_width_m / 2
    colour = side or "body"
    if kind == "pelvis":  # the hip bar between the two hip-roll axes, the hip servo housing
        return (_box([0.06, model.hip_width_m + 0.04, 0.04], [0, 0, 0], "visual", "body")
                + _cylinder(0.018, 0.05, [0, half_hip, 0], [0, pi2, 0], "servo")
                + _cylinder(0.018, 0.05, [0, -half_hip, 0], [0, pi2, 0], "servo"))
    if kind == "trunk":  # the upper body: its CoM (Table 3, 249 mm up) at its middle height
        top = 2 * float(model.bodies["trunk"].com_in_body_m[2])
        return (_box([0.08, model.hip_width_m, top - 0.04], [0, 0, (top + 0.04) / 2], "visual", "body")
                + _cylinder(0.035, 0.02, [0, 0, top + 0.01], [0, 0, 0], "servo"))
    if kind == "hip":  # bracket between hip roll and hip pitch: the pitch servo along y
        return _cylinder(0.018, 0.045, [0, 0, 0], [pi2, 0, 0], "servo")
    if kind in ("thigh", "shank"):
        length = model.thigh_length_m if kind == "thigh" else model.shank_length_m
        return (_cylinder(0.014, length, [0, 0, -length / 2], [0, 0, 0], colour)
                + _cylinder(0.018, 0.045, [0, 0, -length], [pi2, 0, 0], "servo"))
    if kind == "ankle":  # the ankle-roll servo along x
        return _cylinder(0.016, 0.05, [0, 0, 0], [0, pi2, 0], "servo")
    if kind == "foot":  # the sole (the collision box) and a post from the ankle down to it
        post = model.ankle_height_m - model.sole_thickness_m
        return (_box([model.sole_length_m, model.sole_width_m, model.sole_thickness_m],
                     [0, 0, -model.ankle_height_m + model.sole_thickness_m / 2], "visual", "sole")
                + _box([0.04, 0.03, post], [0, 0, -post / 2], "visual", colour))
    return ""


def urdf_string(model: ArchieModel) -> str:
    """The URDF text of the model (deterministic: same model, same bytes)."""
    out = ['<?xml version="1.0"?>\n',
           "<!-- Generated by archie_description.urdf from config/archie.yaml: do not edit. -->\n",
           '<robot name="archie">\n',
           *(f'  <material name="{n}"><color rgba="{c}"/></material>\n' for n, c in MATERIALS.items())]
    foot_box = ([model.sole_length_m, model.sole_width_m, model.sole_thickness_m],
                [0, 0, -model.ankle_height_m + model.sole_thickness_m / 2])

    def link(name: str, kind: str) -> str:
        body = model.bodies[name]
        s = f'  <link name="{name}">\n' + _inertial(body)
        s += _visuals(model, kind, name.split("_", 1)[0] if name.split("_", 1)[0] in LEGS else "")
        if kind == "foot":
            s += _box(*foot_box, "collision")
        return s + "  </link>\n"

    out.append(link("pelvis", "pelvis"))
    out.append(link("trunk", "trunk"))
    out.append('  <joint name="trunk_fixed" type="fixed">\n    <parent link="pelvis"/>\n    <child link="trunk"/>\n'
               '    <origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>\n')
    for j in model.joints:
        out.append(link(j.child, j.child.split("_", 1)[1]))
        out.append(f'  <joint name={quoteattr(j.name)} type="revolute">\n'
                   f'    <parent link="{j.parent}"/>\n    <child link="{j.child}"/>\n'
                   f'    <origin xyz="{_v(j.origin_in_parent_m)}" rpy="0 0 0"/>\n    <axis xyz="{_v(j.axis)}"/>\n'
                   f'    <limit lower="{_FMT.format(j.lower_rad)}" upper="{_FMT.format(j.upper_rad)}" '
                   f'effort="{_FMT.format(j.effort_nm)}" velocity="{_FMT.format(j.velocity_rad_s)}"/>\n'
                   f'    <dynamics damping="0" friction="0"/>\n  </joint>\n')
    for leg in LEGS:
        out.append(f'  <link name="{leg}_sole">\n    <inertial>\n      <mass value="0"/>\n'
                   f'      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>\n    </inertial>\n  </link>\n'
                   f'  <joint name="{leg}_sole_fixed" type="fixed">\n    <parent link="{leg}_foot"/>\n'
                   f'    <child link="{leg}_sole"/>\n    <origin xyz="0 0 {_FMT.format(-model.ankle_height_m)}" rpy="0 0 0"/>\n'
                   f'  </joint>\n')
    imu = model.imu  # last, so the links above keep their pybullet indices
    out.append(f'  <link name="{imu.frame}">\n    <inertial>\n      <mass value="0"/>\n'
               f'      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>\n    </inertial>\n  </link>\n'
               f'  <joint name="imu_fixed" type="fixed">\n    <parent link="{imu.parent}"/>\n'
               f'    <child link="{imu.frame}"/>\n    <origin xyz="{_v(imu.position_in_parent_m)}" rpy="{_v(imu.rpy_rad)}"/>\n'
               f'  </joint>\n')
    out.append("</robot>\n")
    return "".join(out)


def default_urdf_path() -> Path:
    from importlib import resources
    return Path(str(resources.files("archie_description") / "urdf" / "archie.urdf"))


def main(argv=None) -> int:
    """CLI: write (or --check) the URDF generated from the parameter file."""
    p = argparse.ArgumentParser(description="Generate urdf/archie.urdf from config/archie.yaml")
    p.add_argument("--params", help="parameter file (default: packaged archie.yaml)")
    p.add_argument("--output", help="output path (default: the packaged urdf/archie.urdf); '-' for stdout")
    p.add_argument("--check", action="store_true", help="exit 1 if the output file differs")
    a = p.parse_args(argv)
    text = urdf_string(load_model(a.params))
    if a.output == "-":
        sys.stdout.write(text)
        return 0
    path = Path(a.output) if a.output else default_urdf_path()
    if a.check:
        same = path.exists() and path.read_text() == text
        print(f"{path}: {'up to date' if same else 'DIFFERS from the parameter file; regenerate'}")
        return 0 if same else 1
    path.write_text(text)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
