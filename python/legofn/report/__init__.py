"""Per-run HTML report: trajectory vs ground truth, error over distance, loops, map, timing.

`write_report(run_dir, gt_path)` writes report.html (self-contained) and its PNGs into the run
folder.
"""

from legofn.report.report import write_report

__all__ = ["write_report"]
