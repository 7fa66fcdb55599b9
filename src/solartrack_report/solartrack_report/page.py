"""
Write the report's pages: index.html, report.md, metrics.csv and metrics.json.

The HTML page is self-contained apart from the PNGs next to it (inline style, figures as
``<img>``); the Markdown page has the same content. CSV and JSON hold the metrics table with
the units in the column names, and JSON also the problems and warnings.
"""

import csv
import datetime
import html
import json

from solartrack_bag import topics
from solartrack_report import table as T

METRICS_NOTE = (
    f'Every number comes from the last {topics.METRICS} and {topics.ENERGY} message of the bag. '
    'The producer (the offline engine) integrates these metrics at every control sample '
    "(1 ms), not from the logged samples, so they do not depend on the bag's log rate; they "
    'cover the run up to the time of that last message. e1, e2: tracking error q - q* of the '
    'azimuth and elevation axes (on the true joint angle in simulation); pointing: '
    'great-circle angle between the pointing direction and the reference direction; J: '
    'estimation index, the integral of ||x - x_hat||^2 dt (units mix rad^2 s and rad^2/s); '
    '∫u² dt: control effort of the applied torque per actuator; mech.: integral of |u qdot| '
    'dt; elec.: electrical energy from the motor model, 1 Wh = 3600 J; samples and duration: '
    'what was integrated.')

STYLE = """
body { font-family: sans-serif; max-width: 1200px; margin: 1em auto; padding: 0 1em;
       color: #222; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.45em; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
img { max-width: 100%; border: 1px solid #ddd; }
.problem { color: #a00; }
.note { color: #555; font-size: 0.9em; }
figure { margin: 1.5em 0; }
figcaption { font-size: 0.9em; }
"""


def _time_axis(run):
    if run.solar_time:
        return f'local solar time (start {run.start_h:.4g} h)'
    return "hours since the bag's start"


def _error_source(run):
    from solartrack_report import series as S

    try:
        return S.tracking_error(run).kind
    except S.MissingData:
        return 'none'


def run_rows(report):
    """
    Describe the runs read, one row per bag.

    Parameters
    ----------
    report : solartrack_report.build.Report
        The report.

    Returns
    -------
    list of list of str
        Cells under :data:`RUN_HEADERS`.

    """
    rows = []
    for run in report.runs:
        read = ', '.join(f'{topic} ({len(data)})' for topic, data in run.topics.items())
        state = 'truncated: read up to its last complete chunk' if run.truncated else 'complete'
        rows.append([run.display, run.case, run.controller or '(no run metadata)',
                     str(run.path), run.source, _time_axis(run), _error_source(run),
                     read or 'none', state])
    return rows


RUN_HEADERS = ('run', 'case', 'controller', 'bag', 'kind of bag', 'time axis',
               'tracking error', 'topics read (messages)', 'bag state')


def _summary(report, elapsed_s, version):
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    return (f'Generated {stamp} by solartrack compare {version} from {len(report.paths)} '
            f'bag(s), {len(report.runs)} read, in {elapsed_s:.1f} s (reading '
            f'{report.timings.get("read_s", 0.0):.1f} s, figures '
            f'{report.timings.get("figures_s", 0.0):.1f} s). Paper: Palomino-Resendiz et al., '
            '"Adaptive Active Disturbance Rejection Control of Solar Tracking Systems with '
            'Partially Known Model", Mathematics 9 (2021) 2871, doi:10.3390/math9222871. '
            'Figure definitions: docs/report.md.')


RELATIVE_HEADERS = ('run', 'case', 'bag', '(∫u1² dt + ∫u2² dt) / AADRC',
                    'mech. total / AADRC', 'elec. total / AADRC')


def _relative_cells(report):
    return [[item['label'], item['case'], item['bag'],
             T.format_value(item['effort_ratio'], '.3f'),
             T.format_value(item['mechanical_ratio'], '.3f'),
             T.format_value(item['electrical_ratio'], '.3f')]
            for item in T.relative_rows(report.rows, report.runs)]


def _metric_cells(row):
    return [row[k] for k, _ in T.ID_COLUMNS] + [T.format_value(row[k], fmt)
                                                for k, _, _, fmt in T.COLUMNS]


def write_html(report, path, elapsed_s, version):
    """
    Write the HTML page.

    Parameters
    ----------
    report : solartrack_report.build.Report
        The report.
    path : pathlib.Path
        File to write (``DIR/index.html``).
    elapsed_s : float
        Wall time of the whole report. [s]
    version : str
        Version of the solartrack packages (solartrack_cli).

    """
    e = html.escape
    out = ['<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
           f'<title>{e(report.title)}</title><style>{STYLE}</style></head><body>',
           f'<h1>{e(report.title)}</h1>',
           f'<p class="note">{e(_summary(report, elapsed_s, version))}</p>']
    out.append('<h2>Runs</h2><table><tr>' + ''.join(f'<th>{e(h)}</th>' for h in RUN_HEADERS)
               + '</tr>')
    for cells in run_rows(report):
        out.append('<tr>' + ''.join(f'<td>{e(c)}</td>' for c in cells) + '</tr>')
    out.append('</table>')
    if report.problems or report.warnings:
        out.append('<h2>Problems</h2><ul>')
        out.extend(f'<li class="problem">error: {e(line)}</li>' for line in report.problems)
        out.extend(f'<li>warning: {e(line)}</li>' for line in report.warnings)
        out.append('</ul>')
    out.append(f'<h2>Metrics</h2><p class="note">{e(METRICS_NOTE)}</p><table><tr>'
               + ''.join(f'<th>{e(h)}</th>' for h in T.headers()) + '</tr>')
    n_id = len(T.ID_COLUMNS)
    for row in report.rows:
        cells = _metric_cells(row)
        out.append('<tr>' + ''.join(
            f'<td>{e(str(c))}</td>' if i < n_id else f'<td class="num">{e(c)}</td>'
            for i, c in enumerate(cells)) + '</tr>')
    out.append('</table><p class="note">Also as <a href="metrics.csv">metrics.csv</a> and '
               '<a href="metrics.json">metrics.json</a>.</p>')
    relative = _relative_cells(report)
    if relative:
        out.append(f'<h3>Relative to AADRC</h3><p class="note">{e(T.PAPER_NOTE)}</p><table><tr>'
                   + ''.join(f'<th>{e(h)}</th>' for h in RELATIVE_HEADERS) + '</tr>')
        for cells in relative:
            out.append('<tr>' + ''.join(
                f'<td>{e(c)}</td>' if i < 3 else f'<td class="num">{e(c)}</td>'
                for i, c in enumerate(cells)) + '</tr>')
        out.append('</table>')
    out.append('<h2>Figures</h2>')
    for fig in report.figures:
        out.append(f'<figure id="{e(fig.file[:-4])}"><h3>{e(fig.title)}</h3>'
                   f'<img src="{e(fig.file)}" alt="{e(fig.title)}">'
                   f'<figcaption>{e(fig.caption)}')
        out.append(f'<br><span class="note">Drawn: {e(", ".join(fig.drawn) or "no run")}.'
                   '</span>')
        for note in fig.notes:
            out.append(f'<br><span class="note">{e(note)}.</span>')
        for run, reason in fig.left_out:
            out.append(f'<br><span class="problem">Left out: {e(str(run.path))}: {e(reason)}.'
                       '</span>')
        out.append('</figcaption></figure>')
    out.append('</body></html>')
    path.write_text('\n'.join(out) + '\n', encoding='utf-8')


def _md_cell(value):
    return str(value).replace('|', '\\|').replace('\n', ' ')


def _md_table(headers, rows):
    lines = ['| ' + ' | '.join(_md_cell(h) for h in headers) + ' |',
             '|' + '---|' * len(headers)]
    lines.extend('| ' + ' | '.join(_md_cell(c) for c in row) + ' |' for row in rows)
    return lines


def write_markdown(report, path, elapsed_s, version):
    """
    Write the Markdown page (the same content as the HTML page).

    Parameters
    ----------
    report : solartrack_report.build.Report
        The report.
    path : pathlib.Path
        File to write (``DIR/report.md``).
    elapsed_s : float
        Wall time of the whole report. [s]
    version : str
        Version of the solartrack packages (solartrack_cli).

    """
    out = [f'# {report.title}', '', _summary(report, elapsed_s, version), '', '## Runs', '']
    out.extend(_md_table(RUN_HEADERS, run_rows(report)))
    if report.problems or report.warnings:
        out.extend(['', '## Problems', ''])
        out.extend(f'- error: {line}' for line in report.problems)
        out.extend(f'- warning: {line}' for line in report.warnings)
    out.extend(['', '## Metrics', '', METRICS_NOTE, ''])
    out.extend(_md_table(T.headers(), [_metric_cells(row) for row in report.rows]))
    out.extend(['', 'Also as [metrics.csv](metrics.csv) and [metrics.json](metrics.json).'])
    relative = _relative_cells(report)
    if relative:
        out.extend(['', '### Relative to AADRC', '', T.PAPER_NOTE, ''])
        out.extend(_md_table(RELATIVE_HEADERS, relative))
    out.extend(['', '## Figures'])
    for fig in report.figures:
        out.extend(['', f'### {fig.title}', '', f'![{fig.title}]({fig.file})', '', fig.caption,
                    '', f'Drawn: {", ".join(fig.drawn) or "no run"}.'])
        out.extend(f'{note}.' for note in fig.notes)
        out.extend(f'Left out: {run.path}: {reason}.' for run, reason in fig.left_out)
    path.write_text('\n'.join(out) + '\n', encoding='utf-8')


def write_csv(report, path):
    """
    Write the metrics table as CSV (units in the column names, empty cells where unknown).

    Parameters
    ----------
    report : solartrack_report.build.Report
        The report.
    path : pathlib.Path
        File to write (``DIR/metrics.csv``).

    """
    with open(path, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.DictWriter(stream, fieldnames=T.csv_fieldnames())
        writer.writeheader()
        for row in report.rows:
            writer.writerow({k: '' if v is None else (repr(v) if isinstance(v, float) else v)
                             for k, v in row.items()})


def write_json(report, path, elapsed_s, version):
    """
    Write the metrics table, problems and warnings as JSON (null where unknown).

    Parameters
    ----------
    report : solartrack_report.build.Report
        The report.
    path : pathlib.Path
        File to write (``DIR/metrics.json``).
    elapsed_s : float
        Wall time of the whole report. [s]
    version : str
        Version of the solartrack packages (solartrack_cli).

    """
    document = {
        'title': report.title, 'version': version, 'elapsed_s': elapsed_s,
        'note': METRICS_NOTE, 'columns': T.csv_fieldnames(),
        'units': {k: u for k, _, u, _ in T.COLUMNS},
        'runs': report.rows,
        'relative_to_aadrc': T.relative_rows(report.rows, report.runs),
        'figures': [fig.file for fig in report.figures],
        'problems': report.problems, 'warnings': report.warnings,
    }
    path.write_text(json.dumps(document, indent=2, allow_nan=False) + '\n', encoding='utf-8')
