"""The contract is written once (archie_interfaces): no topic name is spelled outside it in the
packages, and docs/interfaces.md's topic table is the one the records generate."""
from __future__ import annotations

import ast
import re
from pathlib import Path

from archie_interfaces import topics

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros2_ws" / "src"
CONTRACT = SRC / "archie_interfaces" / "archie_interfaces"
NAMES = sorted({t.name for t in topics.ALL} | {s.name for s in topics.SERVICES}, key=len, reverse=True)
# a topic name as a token; per-leg names also in their f-string form ('/sim/{leg}_foot_wrench')
PATTERNS = [re.compile(r"(?<![\w/.])" + re.escape(n) + r"(?![\w/])") for n in NAMES]
PATTERNS += [re.compile(r"\{[^}]*\}".join(re.escape(part) for part in t.name.split(leg, 1)))
             for group in (topics.SIM_FOOT_WRENCH, topics.SIM_ANKLE_WRENCH, topics.DYNAMICS_FOOT_WRENCH)
             for leg, t in group.items()]


def _docstrings(tree) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                ids.add(id(first.value))
    return ids


def topic_literals(path: Path) -> list[str]:
    """'file:line: text' for every string literal (docstrings aside) naming a suite topic."""
    tree = ast.parse(path.read_text())
    skip = _docstrings(tree)
    for node in ast.walk(tree):  # an f-string is checked whole, its placeholders as '{}'
        if isinstance(node, ast.JoinedStr):
            skip |= {id(v) for v in node.values}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.JoinedStr):
            text = "".join(v.value if isinstance(v, ast.Constant) else "{}" for v in node.values)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip:
            text = node.value
        else:
            continue
        if any(p.search(text) for p in PATTERNS):
            out.append(f"{path.relative_to(ROOT)}:{node.lineno}: {text[:70]!r}")
    return out


def test_no_topic_name_literal_outside_the_interface_package():
    found = [hit for f in sorted(SRC.rglob("*.py")) if CONTRACT not in f.parents and ".egg-info" not in str(f)
             for hit in topic_literals(f)]
    assert found == [], "topic names spelled outside archie_interfaces:\n" + "\n".join(found)


def test_the_check_sees_a_literal(tmp_path):
    f = tmp_path / "x.py"
    f.write_text('"""mentions /joint_states in a docstring: fine"""\n'
                 'a = "/joint_states"\nb = f"/sim/{leg}_foot_wrench"\nc = "waiting for /clock"\n')
    f = f.rename(ROOT / "tests" / f"_tmp_contract_probe_{id(f)}.py")
    try:
        assert [h.split(":")[1] for h in topic_literals(f)] == ["2", "3", "4"]
    finally:
        f.unlink()


def test_docs_topic_table_is_generated_from_the_records():
    text = (ROOT / "docs" / "interfaces.md").read_text()
    m = re.search(r"<!-- topics:begin -->\n(.*?)<!-- topics:end -->", text, re.S)
    assert m, "docs/interfaces.md: no <!-- topics:begin --> ... <!-- topics:end --> block"
    assert m.group(1) == topics.markdown_table(), (
        "docs/interfaces.md's topic table differs from archie_interfaces.topics; regenerate it with "
        "python -m archie_interfaces.topics")


def test_records_are_consistent():
    assert len(topics.BY_NAME) == len(topics.ALL)
    for t in topics.ALL:
        assert t.name.startswith("/") and t.msgtype.count("/") == 2, t
        assert t.msg_class().__name__ == t.msgtype.rsplit("/", 1)[1]
        assert t.per_tick in ("", "command", "measurement")
