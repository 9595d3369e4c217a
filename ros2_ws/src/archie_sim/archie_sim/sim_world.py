"""What the hardware stand-in adds to the nominal world (ROS-free): pushes, terrain, model mismatch.

Pushes: an external force (world axes, N) on a named URDF link, at a point given in that
link's frame (m), from start_ns for duration_ns of sim time, applied at every physics step
whose start time lies in [start_ns, start_ns + duration_ns). A schedule is a YAML list of
mappings {t: s, link: name, force: [fx, fy, fz], point: [x, y, z], duration: s} (point
optional, default the link origin); `parse_push_schedule` validates it.

Terrain: the ground plane through the world origin tilted by slope_pitch_rad (positive: the
ground rises along +x) and slope_roll_rad (positive: rises along +y), and boxes (YAML list
{x, y, size: [sx, sy], height}, axis-aligned, resting on the ground under their centre).
`ground_height_m(x, y)` is the terrain's top surface.

Model mismatch: the simulated robot from its own parameter file and/or mass scales (all
bodies, or per body) and CoM offsets per body (m, body frame), while the controller keeps the
nominal model. Inertias scale with the mass (same shape, denser). Every simulated robot must
satisfy the triangle inequality on its principal moments exactly as pybullet reads them
(pybullet silently zeroes an inertia that does not): `check_sim_inertias` refuses one that
does not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import yaml


# --- pushes -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Push:
    link: str
    force_n: tuple[float, float, float]
    point_m: tuple[float, float, float]   # in the link frame
    start_ns: int
    duration_ns: int

    @property
    def end_ns(self) -> int:
        return self.start_ns + self.duration_ns

    def active(self, t_ns: int) -> bool:
        return self.start_ns <= t_ns < self.end_ns


def _vec3(value, what: str) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{what}: expected 3 numbers, got {value!r}")
    out = tuple(float(v) for v in value)
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{what}: non-finite value in {value!r}")
    return out


def _yaml_list(text: str, param: str) -> list:
    if not text.strip():
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"parameter {param}: not YAML: {exc}") from None
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(d, dict) for d in data):
        raise ValueError(f"parameter {param}: expected a YAML list of mappings, got {text!r}")
    return data


def push_from(entry: dict, where: str, links=None) -> Push:
    unknown = set(entry) - {"t", "link", "force", "point", "duration"}
    if unknown:
        raise ValueError(f"{where}: unknown keys {sorted(unknown)} (t, link, force, point, duration)")
    for key in ("t", "force", "duration"):
        if key not in entry:
            raise ValueError(f"{where}: missing {key!r}")
    link = str(entry.get("link", "pelvis"))
    if links is not None and link not in links:
        raise ValueError(f"{where}: unknown link {link!r}; one of {', '.join(sorted(links))}")
    t, d = float(entry["t"]), float(entry["duration"])
    if not (math.isfinite(t) and t >= 0):
        raise ValueError(f"{where}: t must be >= 0 s, got {entry['t']!r}")
    if not (math.isfinite(d) and d > 0):
        raise ValueError(f"{where}: duration must be > 0 s, got {entry['duration']!r}")
    return Push(link, _vec3(entry["force"], f"{where}.force"), _vec3(entry.get("point", [0, 0, 0]), f"{where}.point"),
                int(round(t * 1e9)), int(round(d * 1e9)))


def parse_push_schedule(text: str, links=None, param: str = "push_schedule") -> tuple[Push, ...]:
    """The validated push schedule of a YAML string (ValueError naming the entry)."""
    return tuple(push_from(e, f"parameter {param}[{i}]", links) for i, e in enumerate(_yaml_list(text, param)))


def schedule_yaml(pushes) -> str:
    """A schedule (dicts with t, link, force, point, duration) as the parameter string."""
    return yaml.safe_dump([dict(p) for p in pushes], default_flow_style=True, sort_keys=False).strip()


# --- terrain ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Box:
    x: float
    y: float
    size_x: float
    size_y: float
    height: float


def parse_boxes(text: str, param: str = "terrain_boxes") -> tuple[Box, ...]:
    out = []
    for i, e in enumerate(_yaml_list(text, param)):
        where = f"parameter {param}[{i}]"
        unknown = set(e) - {"x", "y", "size", "height"}
        if unknown or not {"x", "y", "size", "height"} <= set(e):
            raise ValueError(f"{where}: expected keys x, y, size: [sx, sy], height; got {sorted(e)}")
        size = e["size"]
        if not isinstance(size, (list, tuple)) or len(size) != 2:
            raise ValueError(f"{where}.size: expected [sx, sy], got {size!r}")
        b = Box(float(e["x"]), float(e["y"]), float(size[0]), float(size[1]), float(e["height"]))
        if not (b.size_x > 0 and b.size_y > 0 and b.height > 0) or not all(map(math.isfinite, (b.x, b.y))):
            raise ValueError(f"{where}: size and height must be > 0, x and y finite")
        out.append(b)
    return tuple(out)


def slope_rotation(pitch_rad: float, roll_rad: float) -> np.ndarray:
    """R = Ry(-pitch) Rx(roll): the ground's z axis tilted so the ground rises along +x / +y."""
    cp, sp, cr, sr = math.cos(-pitch_rad), math.sin(-pitch_rad), math.cos(roll_rad), math.sin(roll_rad)
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return ry @ rx


def slope_quat_xyzw(pitch_rad: float, roll_rad: float) -> list[float]:
    """slope_rotation as a quaternion (x, y, z, w): q = qy(-pitch) qx(roll)."""
    a, b = -pitch_rad / 2, roll_rad / 2
    w1, v1 = math.cos(a), np.array([0.0, math.sin(a), 0.0])
    w2, v2 = math.cos(b), np.array([math.sin(b), 0.0, 0.0])
    w = w1 * w2 - v1 @ v2
    v = w1 * v2 + w2 * v1 + np.cross(v1, v2)
    return [float(v[0]), float(v[1]), float(v[2]), float(w)]


@dataclass(frozen=True)
class Terrain:
    slope_pitch_rad: float = 0.0
    slope_roll_rad: float = 0.0
    boxes: tuple[Box, ...] = ()

    @property
    def flat(self) -> bool:
        return self.slope_pitch_rad == 0.0 and self.slope_roll_rad == 0.0 and not self.boxes

    @property
    def normal(self) -> np.ndarray:
        return slope_rotation(self.slope_pitch_rad, self.slope_roll_rad)[:, 2]

    def plane_height_m(self, x: float, y: float) -> float:
        n = self.normal
        return float(-(n[0] * x + n[1] * y) / n[2])

    def box_base_m(self, b: Box) -> float:
        """The lowest plane height under a box's footprint (the box is sunk to it, no gap)."""
        return min(self.plane_height_m(b.x + sx * b.size_x / 2, b.y + sy * b.size_y / 2)
                   for sx in (-1, 1) for sy in (-1, 1))

    def ground_height_m(self, x: float, y: float) -> float:
        h = self.plane_height_m(x, y)
        for b in self.boxes:
            if abs(x - b.x) <= b.size_x / 2 and abs(y - b.y) <= b.size_y / 2:
                h = max(h, self.box_base_m(b) + b.height)
        return h


# --- model mismatch ---------------------------------------------------------------------------
def _mapping(text: str, param: str) -> dict:
    if not text.strip():
        return {}
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"parameter {param}: not YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ValueError(f"parameter {param}: expected a YAML mapping body -> value, got {text!r}")
    return data


def check_sim_inertias(model) -> None:
    """ValueError naming the body if a principal-moment triangle inequality fails exactly
    (no tolerance: what pybullet checks before it zeroes the inertia) or a moment is <= 0."""
    for name, b in model.bodies.items():
        if b.mass_kg <= 0:
            continue
        m = np.diag(b.inertia_at_com_kgm2)
        if np.any(m <= 0):
            raise ValueError(f"simulated robot: body {name} has a non-positive principal moment {m.tolist()}")
        for c in range(3):
            a, bb = [i for i in range(3) if i != c]
            if m[a] + m[bb] < m[c]:
                raise ValueError(f"simulated robot: body {name} breaks the inertia triangle inequality "
                                 f"({m[a]!r} + {m[bb]!r} < {m[c]!r}); pybullet would zero it. Refusing.")


def _keep_triangle(inertia: np.ndarray) -> np.ndarray:
    """A scaled diagonal inertia whose rows sat exactly on the triangle bound can round to a
    violation of a few ulp: raise the smaller moments by that rounding (relative <= 1e-12), so
    the scaled body stays admissible. A larger violation is left for check_sim_inertias."""
    m = np.diag(inertia).astype(float).copy()
    for c in range(3):
        a, b = [i for i in range(3) if i != c]
        for _ in range(8):
            deficit = m[c] - (m[a] + m[b])
            if deficit <= 0 or deficit > 1e-12 * m[c]:
                break
            m[a] = np.nextafter(m[a] + deficit, np.inf)
    return np.diag(m)


def mismatched_model(model, mass_scale: float = 1.0, body_mass_scale: str = "", com_offset_m: str = ""):
    """The simulated robot: `model` with every mass (and inertia) times mass_scale, then per
    body times body_mass_scale[body] (YAML mapping), CoMs shifted by com_offset_m[body] (YAML
    mapping body -> [dx, dy, dz], body frame). Unchanged options return `model` itself."""
    per = {str(k): float(v) for k, v in _mapping(body_mass_scale, "body_mass_scale").items()}
    off = {str(k): _vec3(v, f"parameter com_offset_m.{k}") for k, v in _mapping(com_offset_m, "com_offset_m").items()}
    for what, keys in (("body_mass_scale", per), ("com_offset_m", off)):
        unknown = set(keys) - set(model.bodies)
        if unknown:
            raise ValueError(f"parameter {what}: unknown bodies {sorted(unknown)}; one of {', '.join(model.bodies)}")
    if not (math.isfinite(mass_scale) and mass_scale > 0) or any(not (math.isfinite(s) and s > 0) for s in per.values()):
        raise ValueError("mass scales must be > 0")
    if mass_scale == 1.0 and not per and not off:
        return model
    bodies = {}
    for name, b in model.bodies.items():
        s = mass_scale * per.get(name, 1.0)
        com = b.com_in_body_m + np.array(off.get(name, (0.0, 0.0, 0.0)))
        bodies[name] = replace(b, mass_kg=b.mass_kg * s, inertia_at_com_kgm2=_keep_triangle(b.inertia_at_com_kgm2 * s),
                               com_in_body_m=com) if s != 1.0 or name in off else b
    return replace(model, bodies=bodies)
