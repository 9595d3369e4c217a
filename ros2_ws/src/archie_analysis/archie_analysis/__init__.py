"""Run analysis of Archie bags (ROS-free): the paper's figures, ZMP margins, torques,
tracking errors, summary.json, report.md and CSV export. Entry: `analyze_bag(path, out_dir)`."""


def analyze_bag(path, out_dir, **kwargs) -> dict:
    """Analyse the bag at `path`, write figures/CSVs/report into `out_dir`; return the summary."""
    from .core import analyze_bag as _analyze
    return _analyze(path, out_dir, **kwargs)


__all__ = ["analyze_bag"]
