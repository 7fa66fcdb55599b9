"""
The report of a study: ``solartrack sweep report DIR`` writes DIR/report/.

- **Pareto fronts** per controller of tracking error (settled max and RMS pointing error)
  against energy (electrical Wh and integral u^2 dt): the runs no other run of the same
  controller beats on both (:func:`pareto_mask`), as four panels of ``pareto.png`` and a
  table.
- **Best configuration** per site, season and case under the error bound: a configuration is
  the controller and every varied parameter but the site, the day and the case; among those
  whose every run in the season has a settled max pointing error within ``error_bound_deg``,
  the one with the least mean electrical energy over its runs (seasons by day of year:
  Dec-Feb, Mar-May, Jun-Aug, Sep-Nov, named for the northern hemisphere).
- **Sensitivity** of each metric to each varied numeric parameter (each component of a
  list-valued one, ``aadrc.k_poles_rad_s[1]``): Spearman's rank correlation within each
  controller (a monotone effect of +-1, none 0), ``sensitivity.png``.

PNG figures (matplotlib, Agg), ``index.html`` and ``report.md`` with the same content, and
``pareto.csv``, ``best.csv``, ``sensitivity.csv``.
"""

import html
import json
import math
from pathlib import Path

import numpy as np

#: (column, label, scale to the shown unit) of the error and energy axes.
ERRORS = (('settled_pointing_error_max_rad', 'settled max pointing error [deg]',
           180.0 / math.pi),
          ('settled_pointing_error_rms_rad', 'settled RMS pointing error [deg]',
           180.0 / math.pi))
ENERGIES = (('electrical_energy_wh', 'electrical energy [Wh]', 1.0),
            ('control_effort_nm2_s', 'integral u^2 dt [N^2 m^2 s]', 1.0))
#: Metrics whose sensitivity is reported.
SENSITIVITY_METRICS = ('settled_pointing_error_max_rad', 'settled_pointing_error_rms_rad',
                       'electrical_energy_wh', 'control_effort_nm2_s', 'dni_loss_wh_m2')
_SITE_AXES = ('day_of_year', 'latitude_deg', 'longitude_deg', 'window')
SEASONS = ('Dec-Feb', 'Mar-May', 'Jun-Aug', 'Sep-Nov')
_MONTH_STARTS = (1, 32, 60, 91, 121, 152, 182, 213, 244, 274, 305, 335)


def pareto_mask(x, y):
    """
    Return which points are Pareto-optimal when both coordinates are minimised.

    A point is on the front if no other point is at least as good in both and better in one.
    NaN points are never on the front. Sort by x then y, and keep each point whose y is below
    every y before it: O(n log n).

    Parameters
    ----------
    x, y : array_like
        Coordinates (n,).

    Returns
    -------
    numpy.ndarray
        bool (n,).

    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    mask = np.zeros(x.shape, dtype=bool)
    finite = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    order = finite[np.lexsort((y[finite], x[finite]))]
    best = math.inf
    previous = None
    for i in order:
        if y[i] < best:
            mask[i] = True
            best = y[i]
        elif previous is not None and x[i] == x[previous] and y[i] == y[previous] \
                and mask[previous]:
            mask[i] = True   # an exact duplicate of a front point is not dominated
        previous = i
    return mask


def season(day_of_year):
    """Return the season name of a day of year (2021, no leap day)."""
    month = int(np.searchsorted(_MONTH_STARTS, day_of_year, side='right'))   # 1..12
    return SEASONS[(month % 12) // 3]


def spearman(x, y):
    """
    Return Spearman's rank correlation of two samples (average ranks for ties).

    Parameters
    ----------
    x, y : array_like
        Samples (n,); pairs with a NaN are left out.

    Returns
    -------
    float
        In [-1, 1]; NaN with fewer than 3 pairs or a constant sample.

    """
    from scipy.stats import rankdata

    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    keep = np.isfinite(x) & np.isfinite(y)
    if keep.sum() < 3:
        return math.nan
    rx, ry = rankdata(x[keep]), rankdata(y[keep])
    if np.ptp(rx) == 0 or np.ptp(ry) == 0:
        return math.nan
    return float(np.corrcoef(rx, ry)[0, 1])


def _expand_lists(frame, axes):
    """Add a column ``axis[i]`` per component of an axis whose values are lists of numbers."""
    out = []
    for axis in axes:
        out.append(axis)
        if axis not in frame.columns or frame[axis].dtype.kind in 'fiub':
            continue
        try:
            values = [json.loads(v) if isinstance(v, str) else None for v in frame[axis]]
        except ValueError:
            continue
        lists = [v for v in values if v is not None]
        if not lists or not all(isinstance(v, list) and len(v) == len(lists[0])
                                and all(isinstance(x, (int, float)) for x in v)
                                for v in lists):
            continue
        for i in range(len(lists[0])):
            frame[f'{axis}[{i}]'] = [float(v[i]) if v is not None else math.nan
                                     for v in values]
            out.append(f'{axis}[{i}]')
    return out


def _numeric_axes(frame, axes):
    out = []
    for axis in _expand_lists(frame, axes):
        column = axis if axis in frame.columns else None
        if column is None or axis in ('controller', 'case'):
            continue
        values = frame[column]
        if values.dtype.kind in 'fiu' and values.nunique(dropna=True) > 1:
            out.append(axis)
    return out


def analyse(frame, axes, error_bound_deg):
    """
    Compute the report's tables from a results table.

    Parameters
    ----------
    frame : pandas.DataFrame
        The study's rows (solartrack_studies.store.read).
    axes : list of str
        The varied axes (sweep.json).
    error_bound_deg : float
        Bound on the settled max pointing error for the best configurations. [deg]

    Returns
    -------
    dict
        ``ok`` (rows with status ok), ``pareto``, ``best``, ``sensitivity`` (DataFrames),
        ``params`` (the parameter columns shown), ``failed`` count.

    """
    import pandas as pd

    ok = frame[frame['status'] == 'ok'].copy()
    # A run shorter than its settling time has no settled samples: its whole window stands in.
    short = int(ok['settled_pointing_error_max_rad'].isna().sum())
    for err, _, _ in ERRORS:
        ok[err] = ok[err].fillna(ok[err.replace('settled_', '', 1)])
    params = [a for a in axes if a in ok.columns and a != 'controller']
    pareto_rows = []
    for controller, group in ok.groupby('controller', sort=True):
        for err, err_label, err_scale in ERRORS:
            for energy, energy_label, energy_scale in ENERGIES:
                mask = pareto_mask(group[energy], group[err])
                for _, row in group[mask].sort_values(energy).iterrows():
                    pareto_rows.append({'controller': controller, 'error': err_label,
                                        'energy': energy_label, 'key': row['key'],
                                        'error_value': row[err] * err_scale,
                                        'energy_value': row[energy] * energy_scale,
                                        **{p: row[p] for p in params}})
    pareto = pd.DataFrame(pareto_rows)
    ok['season'] = [season(int(d)) for d in ok['day_of_year']]
    ok['site'] = [f'{lat:.2f}, {lon:.2f}' for lat, lon in zip(ok['latitude_deg'],
                                                              ok['longitude_deg'])]
    bound_rad = math.radians(error_bound_deg)
    # A configuration: the controller and every varied parameter but the site, the day and
    # the case (conditions, not choices). Its runs in a site, season and case must all be
    # within the bound; the least mean energy wins.
    config_cols = ['controller'] + [p for p in params if p not in _SITE_AXES
                                    and p != 'case']
    best_rows = []
    for (site, name, case), group in ok.groupby(['site', 'season', 'case'], sort=True):
        candidates = []
        for _, config in group.groupby(config_cols, dropna=False, sort=True):
            worst = config['settled_pointing_error_max_rad'].max()
            if worst <= bound_rad:
                candidates.append((config['electrical_energy_wh'].mean(), config))
        entry = {'site': site, 'season': name, 'case': case, 'runs': len(group),
                 'configurations': group.groupby(config_cols, dropna=False).ngroups,
                 'within_bound': len(candidates)}
        if candidates:
            energy, config = min(candidates, key=lambda c: (c[0], sorted(c[1]['key'])))
            first = config.iloc[0]
            entry.update({**{c: first[c] for c in config_cols},
                          'days': ' '.join(str(int(d)) for d in sorted(config['day_of_year'])),
                          'worst_settled_max_deg':
                              math.degrees(config['settled_pointing_error_max_rad'].max()),
                          'mean_electrical_energy_wh': energy,
                          'mean_dni_loss_wh_m2': config['dni_loss_wh_m2'].mean()})
        best_rows.append(entry)
    best = pd.DataFrame(best_rows)
    sens_rows = []
    for axis in _numeric_axes(ok, axes):
        for controller, group in ok.groupby('controller', sort=True):
            if group[axis].nunique(dropna=True) < 2:
                continue
            sens_rows.append({'parameter': axis, 'controller': controller,
                              'runs': int(group[axis].notna().sum()),
                              **{m: spearman(group[axis], group[m])
                                 for m in SENSITIVITY_METRICS}})
    sensitivity = pd.DataFrame(sens_rows)
    return {'ok': ok, 'pareto': pareto, 'best': best, 'sensitivity': sensitivity,
            'params': params, 'failed': int((frame['status'] != 'ok').sum()),
            'unsettled': short}


def _pareto_figure(ok, path, dpi):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 8), layout='constrained')
    axes = fig.subplots(2, 2)
    for r, (err, err_label, err_scale) in enumerate(ERRORS):
        for c, (energy, energy_label, energy_scale) in enumerate(ENERGIES):
            ax = axes[r][c]
            for controller, group in ok.groupby('controller', sort=True):
                x = group[energy].to_numpy() * energy_scale
                y = group[err].to_numpy() * err_scale
                points = ax.scatter(x, y, s=12, alpha=0.5, label=controller.upper())
                mask = pareto_mask(x, y)
                order = np.argsort(x[mask])
                ax.plot(x[mask][order], y[mask][order], '-', color=points.get_facecolor()[0],
                        alpha=1.0, drawstyle='steps-post')
            ax.set_xlabel(energy_label)
            ax.set_ylabel(err_label)
            if (ok[err] > 0).any():
                ax.set_yscale('log')
            ax.grid(True, alpha=0.3)
    axes[0][0].legend()
    fig.suptitle('Tracking error against energy; lines: Pareto front per controller')
    fig.savefig(path, dpi=dpi)


def _sensitivity_figure(sensitivity, path, dpi):
    from matplotlib.figure import Figure

    labels = [f'{p} ({c})' for p, c in zip(sensitivity['parameter'], sensitivity['controller'])]
    values = sensitivity[list(SENSITIVITY_METRICS)].to_numpy(dtype=np.float64)
    fig = Figure(figsize=(9, 1.5 + 0.35 * len(labels)), layout='constrained')
    ax = fig.subplots()
    image = ax.imshow(values, cmap='RdBu_r', vmin=-1.0, vmax=1.0, aspect='auto')
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xticks(range(len(SENSITIVITY_METRICS)), SENSITIVITY_METRICS, rotation=30,
                  ha='right')
    for (i, j), v in np.ndenumerate(values):
        if math.isfinite(v):
            ax.text(j, i, f'{v:+.2f}', ha='center', va='center', fontsize=8)
    fig.colorbar(image, ax=ax, label="Spearman's rank correlation")
    fig.savefig(path, dpi=dpi)


def _cell(value):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ''
    if isinstance(value, float):
        return f'{value:.5g}'
    return str(value)


def _markdown_table(frame):
    if frame.empty:
        return '(none)\n'
    columns = list(frame.columns)
    lines = ['| ' + ' | '.join(columns) + ' |', '|' + '---|' * len(columns)]
    for _, row in frame.iterrows():
        lines.append('| ' + ' | '.join(_cell(row[c]) for c in columns) + ' |')
    return '\n'.join(lines) + '\n'


def _html_table(frame):
    if frame.empty:
        return '<p>(none)</p>'
    head = ''.join(f'<th>{html.escape(str(c))}</th>' for c in frame.columns)
    body = ''.join('<tr>' + ''.join(f'<td>{html.escape(_cell(row[c]))}</td>'
                                    for c in frame.columns) + '</tr>'
                   for _, row in frame.iterrows())
    return f'<table><tr>{head}</tr>{body}</table>'


def write_report(directory, error_bound_deg=None, dpi=110):
    """
    Write the report of a sweep directory into DIR/report/.

    Parameters
    ----------
    directory : path-like
        The sweep's output directory (results/, sweep.json).
    error_bound_deg : float, optional
        Bound on the settled max pointing error (default: the spec's, else 0.5). [deg]
    dpi : int
        Figure resolution.

    Returns
    -------
    pathlib.Path
        The report's index.html.

    Raises
    ------
    solartrack_cli.errors.ReportError
        If the directory holds no results.

    """
    from solartrack_cli.errors import ReportError
    from solartrack_studies import store

    directory = Path(directory)
    frame = store.read(directory)
    if frame.empty:
        raise ReportError(f'{directory}: no results (expected {store.results_dir(directory)})')
    meta_path = directory / 'sweep.json'
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    axes = meta.get('axes') or []
    bound = error_bound_deg if error_bound_deg is not None else meta.get('error_bound_deg',
                                                                         0.5)
    result = analyse(frame, axes, bound)
    out = directory / 'report'
    out.mkdir(exist_ok=True)
    ok = result['ok']
    figures = []
    if not ok.empty:
        _pareto_figure(ok, out / 'pareto.png', dpi)
        figures.append(('pareto.png', 'Pareto fronts of error against energy per controller'))
    if not result['sensitivity'].empty:
        _sensitivity_figure(result['sensitivity'], out / 'sensitivity.png', dpi)
        figures.append(('sensitivity.png', 'Sensitivity: rank correlation of metric and '
                        'parameter within each controller'))
    for name in ('pareto', 'best', 'sensitivity'):
        result[name].to_csv(out / f'{name}.csv', index=False)
    pareto_short = result['pareto']
    if not pareto_short.empty:
        pareto_short = pareto_short[(pareto_short['error'] == ERRORS[0][1])
                                    & (pareto_short['energy'] == ENERGIES[0][1])]
    title = f'Study {html.escape(str(meta.get("spec_path", directory)))}'
    intro = (f'{len(frame)} runs ({len(ok)} ok, {result["failed"]} failed); varied: '
             f'{", ".join(axes) or "nothing"}; software {meta.get("version", "?")}. '
             f'Error bound for the best configurations: settled max pointing error <= '
             f'{bound:g} deg in every run of the season; best = least mean electrical energy '
             'among the configurations within it.')
    if result['unsettled']:
        intro += (f' {result["unsettled"]} runs are shorter than their settling time: their '
                  'whole-window errors stand in for the settled ones.')
    sections = [
        ('Pareto front (settled max pointing error vs electrical energy)', pareto_short,
         'All four combinations of error and energy are in pareto.csv.'),
        ('Best configuration per site, season and case', result['best'], ''),
        ('Sensitivity (Spearman rank correlation, per controller)', result['sensitivity'],
         '+1: the metric rises with the parameter, -1: it falls, 0: no monotone effect.'),
    ]
    md = [f'# {title}\n', intro + '\n']
    body = [f'<h1>{title}</h1>', f'<p>{html.escape(intro)}</p>']
    for name, caption in figures:
        md.append(f'![{caption}]({name})\n')
        body.append(f'<figure><img src="{name}" alt="{html.escape(caption)}">'
                    f'<figcaption>{html.escape(caption)}</figcaption></figure>')
    for heading, table, note in sections:
        md += [f'## {heading}\n', _markdown_table(table), note + '\n' if note else '']
        body += [f'<h2>{html.escape(heading)}</h2>', _html_table(table),
                 f'<p>{html.escape(note)}</p>' if note else '']
    (out / 'report.md').write_text('\n'.join(md))
    style = ('body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:'
             'collapse;font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}'
             'img{max-width:100%}')
    (out / 'index.html').write_text(
        f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{title}</title>'
        f'<style>{style}</style></head><body>{"".join(body)}</body></html>\n')
    return out / 'index.html'
