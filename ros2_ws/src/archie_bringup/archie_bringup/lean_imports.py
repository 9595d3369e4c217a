"""Import rosidl_generator_py without its code generator, for node processes.

Every generated ROS message module imports `rosidl_generator_py.import_type_support` when its
type support is loaded (the first publisher or subscription of a process). The package's
`__init__` also imports its code generator (`generate_py`: empy, lark, rosidl_parser), which a
running node never calls: 0.06-0.12 s per process measured, in each of the walk's six node
processes starting together on the same cores. `lean_rosidl_generator_py()` registers the
package without running its `__init__`, with `import_type_support` from its own submodule;
`generate_py` is still there, imported on first use (PEP 562 module `__getattr__`).
"""
from __future__ import annotations

import importlib
import importlib.util
import sys

PACKAGE = "rosidl_generator_py"


def lean_rosidl_generator_py() -> bool:
    """Register rosidl_generator_py (not yet imported) with import_type_support only; False
    (nothing done) if it is imported already, not installed or not laid out as expected."""
    if PACKAGE in sys.modules:
        return False
    try:
        spec = importlib.util.find_spec(PACKAGE)
    except (ImportError, ValueError):
        return False
    if spec is None or not spec.submodule_search_locations:
        return False
    package = importlib.util.module_from_spec(spec)  # the package object, its __init__ not run
    sys.modules[PACKAGE] = package
    try:
        impl = importlib.import_module(f"{PACKAGE}.import_type_support_impl")
    except ImportError:
        del sys.modules[PACKAGE]
        return False
    package.import_type_support = impl.import_type_support
    package.__all__ = ["import_type_support", "generate_py"]

    def __getattr__(name: str):
        if name == "generate_py":
            value = importlib.import_module(f"{PACKAGE}.generate_py_impl").generate_py
            package.generate_py = value
            return value
        raise AttributeError(f"module {PACKAGE!r} has no attribute {name!r}")
    package.__getattr__ = __getattr__
    return True
