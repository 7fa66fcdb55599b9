"""
Build the comparison report of ``solartrack compare`` from bags.

- :mod:`~solartrack_report.runs` loads a bag into a :class:`~.runs.Run` (label, case,
  time axis, the topics read);
- :mod:`~solartrack_report.series` extracts what the figures draw;
- :mod:`~solartrack_report.figures` draws the paper's Figs. 3-9 and 16-17 (matplotlib,
  PNG);
- :mod:`~solartrack_report.table` computes the metrics table;
- :mod:`~solartrack_report.build` puts it together, :mod:`~solartrack_report.page`
  writes index.html, report.md, metrics.csv and metrics.json.

The modules import numpy and (inside the drawing functions) matplotlib, so import them only
when a report is built.
"""
