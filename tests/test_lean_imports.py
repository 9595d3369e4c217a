"""archie_bringup.lean_imports: a node process gets the message type support without
rosidl_generator_py's code generator, which stays importable on first use."""
from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
from archie_bringup.lean_imports import lean_rosidl_generator_py
assert lean_rosidl_generator_py()
assert not lean_rosidl_generator_py()  # once only
from std_msgs.msg import String
String.__class__.__import_type_support__()  # what the first publisher of a process does
import rosidl_generator_py
assert String._TYPE_SUPPORT is not None
assert "em" not in sys.modules and "rosidl_generator_py.generate_py_impl" not in sys.modules
assert callable(rosidl_generator_py.generate_py) and "em" in sys.modules
print("ok")
"""


def test_type_support_without_the_code_generator():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
