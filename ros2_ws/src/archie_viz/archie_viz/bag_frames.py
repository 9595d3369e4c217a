"""The robot's state per tick from a bag: joint positions and pelvis pose paired by stamp,
the recorded /tf and /tf_static, feet contact, ZMP. Shared by the /tf check and the video."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from archie_bags.reader import open_bag
from archie_interfaces import topics
from archie_interfaces.stamps import from_time_msg
from archie_interfaces.vocabulary import LEGS

from .tf_core import pose_matrix


@dataclass
class BagStates:
    stamps_ns: np.ndarray                      # ticks with both joint states and pelvis pose
    q: np.ndarray                              # (N, 10) model joint order
    pelvis: np.ndarray                         # (N, 4, 4) world -> pelvis
    tf: dict = field(default_factory=dict)     # stamp -> [(parent, child, 4x4)]
    tf_static: list = field(default_factory=list)
    normal_force_n: dict = field(default_factory=dict)   # leg -> {stamp: Fz}
    zmp: dict = field(default_factory=dict)              # stamp -> xyz (NaN without contact)
    duration_ns: int = 0


def _transforms(msg) -> list:
    out = []
    for t in msg.transforms:
        tr, r = t.transform.translation, t.transform.rotation
        out.append((t.header.frame_id, t.child_frame_id,
                    pose_matrix((tr.x, tr.y, tr.z), (r.x, r.y, r.z, r.w)), from_time_msg(t.header.stamp)))
    return out


def read_states(bag_path, joint_names) -> BagStates:
    wanted = [topics.JOINT_STATES.name, topics.SIM_PELVIS_ODOMETRY.name, topics.TF.name, topics.TF_STATIC.name,
              topics.SIM_ZMP.name, *(topics.SIM_FOOT_WRENCH[leg].name for leg in LEGS)]
    js, od, tf, static, zmp = {}, {}, {}, [], {}
    force = {leg: {} for leg in LEGS}
    wrench_leg = {topics.SIM_FOOT_WRENCH[leg].name: leg for leg in LEGS}
    index = {n: i for i, n in enumerate(joint_names)}
    with open_bag(bag_path) as bag:
        present = [t for t in wanted if t in bag.topics]
        for topic, _, msg in bag.messages(present):
            if topic == topics.JOINT_STATES.name:
                pos = np.full(len(joint_names), np.nan)
                for n, v in zip(msg.name, msg.position):
                    if n in index:
                        pos[index[n]] = v
                js[from_time_msg(msg.header.stamp)] = pos
            elif topic == topics.SIM_PELVIS_ODOMETRY.name:
                p, o = msg.pose.pose.position, msg.pose.pose.orientation
                od[from_time_msg(msg.header.stamp)] = pose_matrix((p.x, p.y, p.z), (o.x, o.y, o.z, o.w))
            elif topic == topics.TF.name:
                for parent, child, T, ns in _transforms(msg):
                    tf.setdefault(ns, []).append((parent, child, T))
            elif topic == topics.TF_STATIC.name:
                static.extend((p, c, T) for p, c, T, _ in _transforms(msg))
            elif topic == topics.SIM_ZMP.name:
                zmp[from_time_msg(msg.header.stamp)] = np.array([msg.point.x, msg.point.y, msg.point.z])
            else:
                force[wrench_leg[topic]][from_time_msg(msg.header.stamp)] = float(msg.wrench.force.z)
        duration = bag.duration_ns
    stamps = np.array(sorted(set(js) & set(od)), dtype=np.int64)
    return BagStates(stamps, np.array([js[s] for s in stamps]).reshape(-1, len(joint_names)),
                     np.array([od[s] for s in stamps]).reshape(-1, 4, 4), tf, static, force, zmp, duration)
