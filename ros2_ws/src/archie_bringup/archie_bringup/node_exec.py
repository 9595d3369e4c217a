"""Run a node's console script as it is, and end the process without the interpreter's
teardown once the node's main has returned:

    python -P -m archie_bringup.node_exec SCRIPT [ARG ...]

SCRIPT is the console script (e.g. `.venv/bin/torque_node`, the file pip generated from the
package's entry point); it runs as `__main__` with sys.argv = [SCRIPT, ARG ...], exactly as when
started directly. When it ends with SystemExit (every node's main: `sys.exit(main())`, after
its node is destroyed and rclpy shut down; the recorder has closed its bag by then), stdout and
stderr are flushed and the process ends with os._exit and the same exit status. That skips the
teardown of the node's modules (numpy, scipy, pinocchio, pybullet, rclpy), which took 0.2-0.35 s
per node after its main had returned (measured: torque 0.29 s, gait 0.34 s, state publisher
0.20 s; 0.01-0.02 s with os._exit), on the 2 cores the other nodes' shutdowns and the walk's
summary share. Anything else that ends the script (an exception, KeyboardInterrupt) takes the
usual way out, traceback and all. Before the script runs, rosidl_generator_py is registered
without its code generator (archie_bringup.lean_imports: 0.06-0.12 s per process). archie_walk
starts its nodes this way (docs/bringup.md).
"""
from __future__ import annotations

import os
import runpy
import sys

from archie_bringup.lean_imports import lean_rosidl_generator_py


def exit_status(code) -> int:
    """The process exit status of SystemExit(code), as the interpreter would give it (None: 0,
    an int: itself, anything else: printed to stderr, 1)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code & 0xFF
    print(code, file=sys.stderr)
    return 1


def main() -> None:
    if len(sys.argv) < 2:
        print("usage: python -m archie_bringup.node_exec SCRIPT [ARG ...]", file=sys.stderr)
        os._exit(2)
    script = sys.argv[1]
    sys.argv = sys.argv[1:]
    lean_rosidl_generator_py()  # the message type support without the code generator's imports
    try:
        runpy.run_path(script, run_name="__main__")
        status = 0
    except SystemExit as exc:
        status = exit_status(exc.code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)


if __name__ == "__main__":
    main()
