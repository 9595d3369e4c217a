"""`archie_tf_check BAG`: does the bag's /tf explain the robot? For every tick with joint
states and a pelvis pose: a /tf message with that stamp, every URDF link reachable from the
world frame through /tf and /tf_static, and each link's composed pose equal to Pinocchio
forward kinematics of the recorded joint states (default tolerance 1e-9 m and rad).
Exit 0 if so, 1 if not."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from archie_description import load_model

from .bag_frames import read_states
from .tf_core import RobotTree, chain_to_world


def check_bag_tf(bag_path, tree: RobotTree | None = None, every: int = 1) -> dict:
    """Numbers of the check (see module doc); `every`: check every n-th tick."""
    tree = tree or RobotTree(load_model())
    st = read_states(bag_path, tree.model.joint_names)
    static = {c: (p, T) for p, c, T in st.tf_static}
    worst_pos = worst_rot = 0.0
    no_tf, no_path = [], {}
    checked = 0
    for k in range(0, len(st.stamps_ns), every):
        ns = int(st.stamps_ns[k])
        if ns not in st.tf:
            no_tf.append(ns)
            continue
        chain = dict(static)
        chain.update({c: (p, T) for p, c, T in st.tf[ns]})
        fk = tree.link_poses(st.pelvis[k], st.q[k])
        checked += 1
        for link in tree.links:
            T = chain_to_world(chain, link)
            if T is None:
                no_path.setdefault(link, 0)
                no_path[link] += 1
                continue
            worst_pos = max(worst_pos, float(np.abs(T[:3, 3] - fk[link][:3, 3]).max()))
            worst_rot = max(worst_rot, float(np.abs(T[:3, :3] - fk[link][:3, :3]).max()))
    return {"ticks": len(st.stamps_ns), "checked_ticks": checked, "ticks_without_tf": len(no_tf),
            "first_ticks_without_tf_ns": no_tf[:5], "links": len(tree.links), "links_without_path": no_path,
            "tf_static_transforms": len(st.tf_static), "max_position_error_m": worst_pos,
            "max_rotation_error": worst_rot}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="archie_tf_check", description=__doc__)
    ap.add_argument("bag", help="bag directory")
    ap.add_argument("--tolerance", type=float, default=1e-9, help="m and rotation-matrix entries (default 1e-9)")
    ap.add_argument("--every", type=int, default=1, help="check every n-th tick (default 1: all)")
    a = ap.parse_args(argv)
    r = check_bag_tf(a.bag, every=a.every)
    print(json.dumps(r, indent=2))
    ok = (r["checked_ticks"] > 0 and r["ticks_without_tf"] == 0 and not r["links_without_path"]
          and r["max_position_error_m"] <= a.tolerance and r["max_rotation_error"] <= a.tolerance)
    print("tf check: " + ("OK" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
