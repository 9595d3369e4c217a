"""archie_bag_info BAG: what `ros2 bag info` shows, without ROS tools; --repair makes a bag
that was not closed (recorder killed, disk full) readable first.

Files, size, storage, duration, start/end, message count, and per topic: type, count,
serialization format, rate (Hz, from the topic's first and last receive time) and the
offered QoS. The storage file is scanned once (raw, nothing decoded), which also proves it
complete. Bag problems: one-line message, exit status 2. Output into a closed pipe
(`archie_bag_info --json BAG | head`) ends the command quietly, as SIGPIPE ends other tools.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
from datetime import datetime, timezone
from pathlib import Path

from archie_interfaces.stamps import split_ns

from .reader import BagError, cli_errors, open_bag


def topic_stats(bag) -> dict[str, dict]:
    """Per topic: count, first/last bag time (ns), rate (Hz) from a raw scan."""
    stats = {t: {"count": 0, "first_ns": None, "last_ns": None} for t in bag.topics}
    for topic, _, t, _ in bag.raw_messages():
        s = stats[topic]
        s["count"] += 1
        if s["first_ns"] is None:
            s["first_ns"] = t
        s["last_ns"] = t
    for s in stats.values():
        span = (s["last_ns"] - s["first_ns"]) if s["count"] > 1 else 0
        s["rate_hz"] = (s["count"] - 1) / (span * 1e-9) if span > 0 else None
    return stats


def bag_summary(path) -> dict:
    """Everything archie_bag_info prints, as a dict (BagError on a bad bag)."""
    with open_bag(path) as bag:
        stats = topic_stats(bag)
        files = [p for p in sorted(bag.path.iterdir()) if p.suffix in (".mcap", ".db3")]
        topics = []
        for name, info in sorted(bag.topics.items()):
            qos = [q._asdict() if hasattr(q, "_asdict") else q for q in info.offered_qos_profiles]
            topics.append({"topic": name, "type": info.msgtype, "count": stats[name]["count"],
                           "rate_hz": stats[name]["rate_hz"], "known_type": info.known_type,
                           "serialization_format": "cdr",
                           "qos": [{"reliability": q["reliability"].name.lower(),
                                    "durability": q["durability"].name.lower(),
                                    "history": q["history"].name.lower(), "depth": q["depth"]} for q in qos]})
        return {"path": str(bag.path), "files": [p.name for p in files],
                "size_bytes": sum(p.stat().st_size for p in bag.path.iterdir() if p.is_file()),
                "storage": bag.storage, "start_ns": bag.start_ns, "end_ns": bag.end_ns,
                "duration_s": bag.duration_ns * 1e-9, "message_count": bag.message_count,
                "topics": topics, "unknown_types": bag.unknown_types()}


def _fmt_time(ns: int) -> str:
    sec, nanosec = split_ns(ns)
    dt = datetime.fromtimestamp(sec, tz=timezone.utc)
    return f"{dt:%b %d %Y %H:%M:%S}.{nanosec:09d} ({sec}.{nanosec:09d})"


def _fmt_size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def format_summary(s: dict) -> str:
    lines = [
        f"Files:             {', '.join(s['files'])}",
        f"Bag size:          {_fmt_size(s['size_bytes'])}",
        f"Storage id:        {s['storage']}",
        f"Duration:          {s['duration_s']:.9f}s",
        f"Start:             {_fmt_time(s['start_ns'])}",
        f"End:               {_fmt_time(s['end_ns'])}",
        f"Messages:          {s['message_count']}",
        "Topic information:",
    ]
    width = max((len(t["topic"]) for t in s["topics"]), default=0)
    for t in s["topics"]:
        rate = f"{t['rate_hz']:.1f} Hz" if t["rate_hz"] is not None else "-"
        qos = t["qos"][0] if t["qos"] else None
        qos_txt = f"{qos['reliability']}/{qos['durability']}" if qos else "-"
        mark = "" if t["known_type"] else "  (UNKNOWN TYPE)"
        lines.append(f"  Topic: {t['topic']:<{width}} | Type: {t['type']} | Count: {t['count']} | "
                     f"Serialization Format: {t['serialization_format']} | Rate: {rate} | QoS: {qos_txt}{mark}")
    return "\n".join(lines)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(prog="archie_bag_info", description=__doc__.split("\n\n")[0])
    p.add_argument("bag", type=Path, help="bag directory (or its .mcap/.db3 file)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--repair", action="store_true",
                   help="first make a bag that was not closed readable, in place (like `ros2 bag reindex`): "
                        "sqlite3: merge the write-ahead log, rebuild metadata.yaml; mcap: copy every complete "
                        "message into a new complete file (the original is kept as <file>.damaged); "
                        "a complete bag is left as it is")
    a = p.parse_args(argv)
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)   # `| head`: end quietly, no BrokenPipeError
    with cli_errors("archie_bag_info"):
        repaired = None
        if a.repair:
            from .repair import repair_bag
            repaired = repair_bag(a.bag)
            if not a.json:
                print(repaired.line())
        s = bag_summary(a.bag)
        if repaired is not None and a.json:
            s["repair"] = {"repaired": repaired.repaired, "counts": repaired.counts, "note": repaired.note}
        print(json.dumps(s, indent=2) if a.json else format_summary(s))
        if s["unknown_types"]:
            listed = ", ".join(f"{t} ({m})" for t, m in s["unknown_types"].items())
            raise BagError(f"unknown message types (not ROS 2 Jazzy, no definition in the bag): {listed}")
    sys.exit(0)


if __name__ == "__main__":
    main()
