"""A rosbags typestore of only the message types in use, from their installed .msg files.

The CDR templates (archie_interfaces.cdr_template) serialize a prototype message with rosbags.
rosbags' ROS2_JAZZY store imports the definitions of all its types (0.15-0.3 s in each of the
simulator, gait and torque processes, at start-up). `typestore_with(typename)` instead returns
one store to which each type used is added on first use, with the types its fields name, parsed
from the .msg files the message packages install (share/<package>/msg/<Name>.msg, the
definitions ROS2_JAZZY was generated from; tests/test_cdr_template.py checks they agree). If a
.msg file is not installed, the store is ROS2_JAZZY with the suite's own types.
"""
from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

_STORE = None
_JAZZY = False  # _STORE is the full ROS2_JAZZY store (a .msg file was not found)


def msg_file(package: str, name: str) -> Path:
    """The installed share/<package>/msg/<name>.msg (ament index, else the prefix of the
    Python environment the message package is installed in)."""
    candidates = []
    if os.environ.get("AMENT_PREFIX_PATH"):
        try:
            from ament_index_python.packages import get_package_share_directory
            candidates.append(Path(get_package_share_directory(package)))
        except (LookupError, OSError, ValueError):
            pass
    candidates.append(Path(sys.prefix) / "share" / package)
    try:
        spec = importlib.util.find_spec(package)
        if spec is not None and spec.origin:  # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
            candidates.append(Path(spec.origin).resolve().parents[4] / "share" / package)
    except (ImportError, IndexError, ValueError):
        pass
    for share in candidates:
        path = share / "msg" / f"{name}.msg"
        if path.is_file():
            return path
    raise FileNotFoundError(f"{package}/msg/{name}.msg not found (looked in {', '.join(map(str, candidates))}); "
                            "build the interface packages with `bash scripts/build_interfaces.sh`")


def _named_types(fielddef) -> list[str]:
    """The message types that the fields of one rosbags field definition refer to (also as
    array and sequence elements)."""
    from rosbags.typesys.base import Nodetype
    out = []
    for _field, (kind, detail) in fielddef[1]:
        while kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (kind, detail), _length = detail
        if kind == Nodetype.NAME:
            out.append(detail)
    return out


def _EMPTY_MEMBER():
    from rosbags.typesys.base import Nodetype
    return ("structure_needs_at_least_one_member", (Nodetype.BASE, ("uint8", 0)))


def definitions(typename: str, known=()) -> dict:
    """rosbags field definitions of `typename` ('pkg/msg/Name') and of every type it needs
    that is not in `known`, from the installed .msg files; FileNotFoundError if one is missing."""
    from rosbags.typesys import get_types_from_msg
    out: dict = {}
    todo = [typename]
    while todo:
        name = todo.pop()
        if name in out or name in known:
            continue
        package, _, short = name.split("/")
        found = get_types_from_msg(msg_file(package, short).read_text(), name)
        for key, (consts, fields) in found.items():
            # an empty message: the member rosidl adds to its IDL struct (1 byte on the wire)
            found[key] = (consts, fields or [_EMPTY_MEMBER()])
        out.update(found)
        for fielddef in found.values():
            todo.extend(_named_types(fielddef))
    return out


def typestore_with(typename: str):
    """The process's rosbags typestore, holding `typename` (added now if it is new)."""
    global _STORE, _JAZZY
    from rosbags.typesys import Stores, get_typestore
    if _STORE is None:
        _STORE = get_typestore(Stores.EMPTY)
    if _JAZZY or typename in _STORE.fielddefs:
        return _STORE
    try:
        _STORE.register(definitions(typename, _STORE.fielddefs))
    except FileNotFoundError:
        from .gait_reference import register_archie_types
        _STORE, _JAZZY = register_archie_types(get_typestore(Stores.ROS2_JAZZY)), True
    return _STORE
