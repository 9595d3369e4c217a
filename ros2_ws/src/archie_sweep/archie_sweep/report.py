"""report.md of a sweep: counts, cost, per-axis success, bisected critical values."""
from __future__ import annotations

from pathlib import Path

from .figures import critical_values


def write_report(path: Path, spec: dict, s: dict) -> None:
    rows = s["rows"]
    ok = [r for r in rows if r.get("status") == "ok"]
    err = [r for r in rows if r.get("status") == "error"]
    walls = [float(r["wall_time_s"]) for r in ok if r.get("wall_time_s") not in (None, "")]
    lines = [f"# Sweep {spec['name']} ({spec['backend']})", "",
             f"- rows: {len(rows)} ({s['ran']} run now, {s['skipped']} resumed), errors: {len(err)}",
             f"- survived: {sum(1 for r in ok if r.get('success') is True)} of {len(ok)}",
             f"- sweep wall time: {s['wall_s']:.1f} s; mean run wall time "
             f"{(sum(walls) / len(walls)) if walls else float('nan'):.2f} s", ""]
    for axis, values in spec["grid"].items():
        lines += [f"## {axis}", "", "| value | runs | survived |", "|---|---|---|"]
        for v in values:
            sel = [r for r in ok if str(r.get(axis)) in (str(v), str(float(v)) if isinstance(v, (int, float)) else v)]
            lines.append(f"| {v} | {len(sel)} | {sum(1 for r in sel if r.get('success') is True)} |")
        lines.append("")
    b = spec.get("bisect")
    if b:
        lines += [f"## critical {b['axis']} (bisection)", "", "| line | other axes | survives up to | fails from |",
                  "|---|---|---|---|"]
        for line, (lo, hi, p) in sorted(critical_values(rows, b["axis"]).items(), key=lambda x: str(x[0])):
            others = ", ".join(f"{k}={p.get(k)}" for k in spec["grid"])
            lines.append(f"| {line} | {others} | {lo:.4g} | {hi:.4g} |")
        lines.append("")
    if err:
        lines += ["## errors", ""] + [f"- {r['key']}: {r.get('error')}" for r in err] + [""]
    for f in s.get("figures", []):
        lines.append(f"![{Path(f).stem}](figures/{Path(f).name})")
    path.write_text("\n".join(lines) + "\n")
