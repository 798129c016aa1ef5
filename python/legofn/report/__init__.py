"""HTML reports.

`write_report(run_dir, gt_path)` writes a run's report.html (self-contained) and its PNGs into
the run folder; `write_comparison_report(out_dir, rows, gt_path, title)` writes one page for a
`legofn compare` folder: Table 1 and every method's trajectory, error and loops side by side.
"""

from legofn.report.comparison import write_comparison_report
from legofn.report.report import write_report

__all__ = ["write_comparison_report", "write_report"]
