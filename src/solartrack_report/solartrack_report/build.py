"""
Build the comparison report: read the bags, draw every figure, fill the metrics table.

Nothing here stops at the first bad input. A path that is not a bag, a run without a topic a
figure needs, or a figure that fails to draw gives one error line (naming the bag and the
topic) and the rest of the report is still built; :attr:`Report.problems` lists them all.
"""

import dataclasses
from pathlib import Path
import time

from solartrack_bag import topics
from solartrack_report import figures as F
from solartrack_report import runs as R
from solartrack_report import table as T


@dataclasses.dataclass
class Report:
    """
    Everything the report pages show.

    Attributes
    ----------
    title : str
        Page title.
    paths : list of str
        The bags as given.
    runs : list of solartrack_report.runs.Run
        The bags that could be read, in report order.
    rows : list of dict
        Metrics table rows (:func:`solartrack_report.table.metrics_row`).
    figures : list of solartrack_report.figures.FigureResult
        The figures written.
    problems : list of str
        One line per error (unreadable bag, run left out of a figure, missing table data).
    warnings : list of str
        One line per warning (a truncated bag read up to its last complete chunk).
    timings : dict
        Wall time of reading and drawing. [s]

    """

    title: str
    paths: list
    runs: list = dataclasses.field(default_factory=list)
    rows: list = dataclasses.field(default_factory=list)
    figures: list = dataclasses.field(default_factory=list)
    problems: list = dataclasses.field(default_factory=list)
    warnings: list = dataclasses.field(default_factory=list)
    timings: dict = dataclasses.field(default_factory=dict)


def plan_figures(cases):
    """
    List the figures to draw for the runs grouped by case.

    The paper's two cases give its figures: Figs. 3, 5, 7 for the undisturbed runs, 4, 6, 8
    for the disturbed runs, and Figs. 9, 16 and 17 with one column per case. Every other case
    gets its own set, with the case in the file name and the title.

    Parameters
    ----------
    cases : dict
        Case -> runs (:func:`solartrack_report.runs.group_cases`).

    Returns
    -------
    list of tuple
        ``(drawer, kwargs)``; ``drawer(**kwargs, out_dir=..., colors=..., dpi=...)``.

    """
    plan = []
    per_case = (
        ('undisturbed', (('fig03_tracking_error_undisturbed.png', 'Fig. 3', F.draw_tracking_error),
                         ('fig05_control_input_undisturbed.png', 'Fig. 5', F.draw_control_input),
                         ('fig07_energy_undisturbed.png', 'Fig. 7', F.draw_energy))),
        ('disturbed', (('fig04_tracking_error_disturbed.png', 'Fig. 4', F.draw_tracking_error),
                       ('fig06_control_input_disturbed.png', 'Fig. 6', F.draw_control_input),
                       ('fig08_energy_disturbed.png', 'Fig. 8', F.draw_energy))),
    )
    for case, items in per_case:
        if case in cases:
            for file, paper, drawer in items:
                plan.append((drawer, {'runs': cases[case], 'case': case, 'file': file,
                                      'paper': paper}))
    # Order by figure number, as the paper does.
    plan.sort(key=lambda item: item[1]['file'])
    paper_cases = {case: cases[case] for case in R.PAPER_CASES if case in cases}
    if paper_cases:
        plan.append((F.draw_estimation_index, {'cases': paper_cases,
                                               'file': 'fig09_estimation_index.png',
                                               'paper': 'Fig. 9'}))
        for axis, (number, name) in enumerate((('16', 'azimuth'), ('17', 'elevation'))):
            plan.append((F.draw_observer_gains, {
                'cases': paper_cases, 'axis': axis,
                'file': f'fig{number}_observer_gain_{name}.png', 'paper': f'Fig. {number}'}))
    for case, runs in cases.items():
        if case in R.PAPER_CASES:
            continue
        slug = F.case_slug(case)
        plan.extend([
            (F.draw_tracking_error, {'runs': runs, 'case': case, 'paper': 'as Figs. 3-4',
                                     'file': f'{slug}_tracking_error.png'}),
            (F.draw_control_input, {'runs': runs, 'case': case, 'paper': 'as Figs. 5-6',
                                    'file': f'{slug}_control_input.png'}),
            (F.draw_energy, {'runs': runs, 'case': case, 'paper': 'as Figs. 7-8',
                             'file': f'{slug}_energy.png'}),
            (F.draw_estimation_index, {'cases': {case: runs}, 'paper': 'as Fig. 9',
                                       'file': f'{slug}_estimation_index.png'}),
            (F.draw_observer_gains, {'cases': {case: runs}, 'axis': 0, 'paper': 'as Fig. 16',
                                     'file': f'{slug}_observer_gain_azimuth.png'}),
            (F.draw_observer_gains, {'cases': {case: runs}, 'axis': 1, 'paper': 'as Fig. 17',
                                     'file': f'{slug}_observer_gain_elevation.png'}),
        ])
    return plan


def _silent(_line):
    return None


def build_report(paths, out_dir, title='solartrack controller comparison', dpi=120,
                 progress=None, error=None, warning=None):
    """
    Read the bags, draw the figures into a directory and compute the metrics table.

    Parameters
    ----------
    paths : list of path-like
        The bags.
    out_dir : path-like
        Report directory (created if needed).
    title : str
        Report title.
    dpi : int
        Resolution of the PNGs. [dots per inch]
    progress : callable, optional
        ``progress(line)`` for progress lines.
    error : callable, optional
        ``error(line)`` for each one-line error, at the moment it happens.
    warning : callable, optional
        ``warning(line)`` for each one-line warning.

    Returns
    -------
    Report
        What the pages show; the PNGs are already written.

    """
    progress = progress or _silent
    error = error or _silent
    warning = warning or _silent
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    report = Report(title=title, paths=[str(p) for p in paths])

    def fail(line):
        report.problems.append(line)
        error(line)

    t0 = time.perf_counter()
    for i, path in enumerate(paths, 1):
        t_bag = time.perf_counter()
        progress(f'reading bag {i}/{len(paths)}: {path}')
        try:
            run = R.load_run(path)
        except R.BagUnreadable as exc:
            fail(f'{exc} (left out of the report)')
            continue
        for kind, line in run.warnings:
            if kind == 'data':
                fail(line)
            else:
                report.warnings.append(line)
                warning(line)
        report.runs.append(run)
        progress(f'  {run.display} ({run.case}): {sum(len(d) for d in run.topics.values())} '
                 f'messages on {len(run.topics)} topics in {time.perf_counter() - t_bag:.2f} s')
    R.disambiguate(report.runs)
    case_order = list(R.group_cases(report.runs))
    report.runs.sort(key=lambda r: (case_order.index(r.case), r.sort_key()))
    report.timings['read_s'] = time.perf_counter() - t0

    for run in report.runs:
        row, missing = T.metrics_row(run)
        report.rows.append(row)
        for topic in missing:
            columns = 'tracking and estimation' if topic == topics.METRICS else 'energy'
            fail(f'{run.path}: no {topic}: the {columns} columns of the metrics table are n/a')

    t1 = time.perf_counter()
    cases = R.group_cases(report.runs)
    colors = F.assign_colors(report.runs)
    plan = plan_figures(cases)
    for i, (drawer, kwargs) in enumerate(plan, 1):
        t_fig = time.perf_counter()
        progress(f'drawing figure {i}/{len(plan)}: {kwargs["file"]}')
        try:
            result, _ = drawer(out_dir=out_dir, colors=colors, dpi=dpi, **kwargs)
        except Exception as exc:  # one figure failing must not lose the others
            fail(f'{kwargs["file"]}: could not be drawn: {type(exc).__name__}: '
                 f'{" ".join(str(exc).split())}')
            continue
        for run, reason in result.left_out:
            fail(f'{run.path}: {reason}')
        report.figures.append(result)
        progress(f'  {len(result.drawn)} curve sets in {time.perf_counter() - t_fig:.2f} s')
    report.timings['figures_s'] = time.perf_counter() - t1
    return report
