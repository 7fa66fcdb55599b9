"""
Draw the report's figures with matplotlib (Agg, PNG), one per figure of the paper.

Palomino-Resendiz et al., Mathematics 9 (2021) 2871, doi:10.3390/math9222871, Section 4:
Figs. 3-4 tracking error, 5-6 control inputs, 7-8 energy per actuator, 9 estimation index,
16-17 observer gains. Each drawing function takes the runs of one case (or of the paper's two
cases), draws what they have, and returns a :class:`FigureResult` that lists the runs left
out for a missing topic. Figures are built with :class:`matplotlib.figure.Figure` (no pyplot,
no global state) and written with the Agg canvas.
"""

import dataclasses
import math
import re

import numpy as np
from solartrack_report import series as S
from solartrack_report.runs import PAPER_CASES

#: Colours of the paper's controllers; other labels take the remaining tab10 colours.
CONTROLLER_COLORS = {'aadrc': '#1f77b4', 'assc': '#ff7f0e', 'ladrc': '#2ca02c',
                     'pid': '#d62728'}
_OTHER_COLORS = ('#9467bd', '#8c564b', '#e377c2', '#7f7f7f', '#bcbd22', '#17becf')

#: Curves longer than this are reduced to a min/max envelope before drawing (the picture is
#: the same at the report's resolution; a day at 1 Hz, 43 200 points, is drawn in full).
MAX_POINTS = 200_000
LINE_WIDTH = 0.8
AXIS_NAMES = ('azimuth', 'elevation')
#: Line styles of the gain figures, whose curves often coincide (AADRC and ASSC share L*).
LINE_STYLES = ('-', '--', '-.', ':')
#: Length of the zoomed start of the gain figures, where the adaptive gains move. [s]
GAIN_ZOOM_S = 60.0


@dataclasses.dataclass
class FigureResult:
    """
    One drawn figure.

    Attributes
    ----------
    file : str
        PNG file name inside the report directory.
    title : str
        Title (also the heading in the report).
    paper : str
        The paper's figure it follows (``'Fig. 3'``).
    caption : str
        Definition of what is drawn, with sources and units.
    drawn : list of str
        Legend names of the runs drawn.
    left_out : list of tuple
        ``(run, reason)`` of runs left out, reason naming the missing topic.
    notes : list of str
        Remarks shown under the figure (runs without gains, clipped axes...).

    """

    file: str
    title: str
    paper: str
    caption: str
    drawn: list = dataclasses.field(default_factory=list)
    left_out: list = dataclasses.field(default_factory=list)
    notes: list = dataclasses.field(default_factory=list)


def case_slug(case):
    """
    Return a case name usable in a file name.

    Parameters
    ----------
    case : str
        The case.

    Returns
    -------
    str
        Letters, digits, ``_`` and ``-`` only.

    """
    return re.sub(r'[^A-Za-z0-9_-]+', '_', case).strip('_') or 'case'


def assign_colors(runs):
    """
    Give every label one colour for the whole report.

    Parameters
    ----------
    runs : list of solartrack_report.runs.Run
        All runs.

    Returns
    -------
    dict
        Legend name -> colour.

    """
    colors = {}
    spare = 0
    for run in sorted(runs, key=lambda r: r.sort_key()):
        if run.display in colors:
            continue
        if run.label in CONTROLLER_COLORS and not run.suffix:
            colors[run.display] = CONTROLLER_COLORS[run.label]
        else:
            colors[run.display] = _OTHER_COLORS[spare % len(_OTHER_COLORS)]
            spare += 1
    return colors


def reduce_curve(t, y, max_points=MAX_POINTS):
    """
    Reduce a long curve to the minimum and maximum of each of ``max_points / 2`` buckets.

    Parameters
    ----------
    t : numpy.ndarray
        (N,) abscissae, ascending.
    y : numpy.ndarray
        (N,) ordinates.
    max_points : int
        Largest number of points returned.

    Returns
    -------
    tuple of numpy.ndarray
        ``(t, y)``, unchanged when N <= max_points.

    """
    n = len(t)
    if n <= max_points:
        return t, y
    buckets = max_points // 2
    edges = np.linspace(0, n, buckets + 1).astype(np.int64)
    starts = edges[:-1]
    with np.errstate(invalid='ignore'):
        lo = np.fmin.reduceat(y, starts)
        hi = np.fmax.reduceat(y, starts)
    t_mid = t[starts]
    return np.repeat(t_mid, 2), np.column_stack([lo, hi]).ravel()


def time_label(runs):
    """
    Return the label of the time axis for the runs drawn together.

    Parameters
    ----------
    runs : list of solartrack_report.runs.Run
        The runs of one figure.

    Returns
    -------
    str
        Local solar time, hours since the bag's start, or both with the runs named.

    """
    solar = [run for run in runs if run.solar_time]
    if len(solar) == len(runs):
        return 't, local solar time [h]'
    if not solar:
        return "time since the bag's start [h]"
    others = ', '.join(run.display for run in runs if not run.solar_time)
    return f"t, local solar time [h] (hours since the bag's start: {others})"


def robust_limits(arrays, central=99.8, ratio=4.0):
    """
    Choose y limits that a short transient does not flatten.

    Parameters
    ----------
    arrays : list of numpy.ndarray
        The values drawn on one axes.
    central : float
        Percentage of the samples kept inside the limits. [%]
    ratio : float
        Limits are clipped only when the full range exceeds the central range this many
        times.

    Returns
    -------
    tuple or None
        ``(low, high)`` when clipping pays, else None (matplotlib's autoscale).

    """
    values = np.concatenate([np.ravel(a) for a in arrays]) if arrays else np.empty(0)
    values = values[np.isfinite(values)]
    if values.size < 20:
        return None
    tail = (100.0 - central) / 2.0
    p_lo, p_hi = np.percentile(values, [tail, 100.0 - tail])
    span = p_hi - p_lo
    if span <= 0.0 or (values.max() - values.min()) <= ratio * span:
        return None
    return p_lo - 0.25 * span, p_hi + 0.25 * span


def figure_title(paper, text):
    """
    Compose a figure title from the paper's figure and what is drawn.

    Parameters
    ----------
    paper : str
        ``'Fig. 3'`` for the paper's own figures, ``'as Figs. 3-4'`` for another case's.
    text : str
        What is drawn (``'tracking error, test_bed case'``).

    Returns
    -------
    str
        ``'Fig. 3: tracking error, ...'`` or ``'Tracking error, test_bed case (as Figs. 3-4)'``.

    """
    if paper.startswith('as '):
        return f'{text[:1].upper()}{text[1:]} ({paper})'
    return f'{paper}: {text}'


def _new_figure(rows, cols, width_in=10.0, height_in=None, sharex=True):
    from matplotlib.figure import Figure

    height_in = height_in or 1.2 + 2.4 * rows
    fig = Figure(figsize=(width_in, height_in), layout='constrained')
    axes = fig.subplots(rows, cols, sharex=sharex, squeeze=False)
    return fig, axes


def _line(ax, t, y, color, label, **style):
    t, y = reduce_curve(t, y)
    style.setdefault('lw', LINE_WIDTH)
    return ax.plot(t, y, color=color, label=label, rasterized=True, **style)[0]


def _stack_order(curves):
    """Return a z-order per curve: the widest spread lowest, so narrow bands stay visible."""
    spread = [float(np.nanstd(y)) if np.isfinite(y).any() else 0.0 for y in curves]
    order = np.argsort(spread)[::-1]
    zorder = np.empty(len(curves))
    zorder[order] = 2.0 + np.arange(len(curves)) * 0.01
    return zorder


def _clip(ax, curves, unit):
    """Clip the y axis to the central samples; return a note naming what is cut off."""
    limits = robust_limits([y for _, y in curves])
    if limits is None:
        return None
    ax.set_ylim(*limits)
    cut = []
    for name, y in curves:
        finite = y[np.isfinite(y)]
        if finite.size == 0:
            continue
        low, high = float(finite.min()), float(finite.max())
        if low < limits[0] or high > limits[1]:
            extreme = low if -low > high else high
            cut.append(f'{name} {extreme:+.3g} {unit}')
    ax.text(0.995, 0.02, 'axis clipped; extremes: ' + ', '.join(cut), transform=ax.transAxes,
            ha='right', va='bottom', fontsize=7, color='0.3')
    return f'{ax.get_ylabel()}: y axis clipped to the central 99.8 % of the samples ' \
           f'(extremes: {", ".join(cut)}; see the metrics table)'


def _figure_legend(fig, handles):
    if handles:
        fig.legend(handles=handles, loc='outside lower center', ncol=min(len(handles), 6),
                   frameon=False)


def _save(fig, path, dpi):
    fig.savefig(path, dpi=dpi, metadata={'Software': 'solartrack compare (matplotlib)'})


def _collect(runs, extractor, result, what):
    """Call an extractor on every run; runs without the data are left out, with a reason."""
    got = []
    for run in runs:
        try:
            got.append((run, extractor(run)))
        except S.MissingData as exc:
            result.left_out.append((run, f'{exc}: left out of {what}'))
    return got


def _kinds_suffix(got):
    kinds = sorted({s.kind for _, s in got})
    return f' ({kinds[0]})' if len(kinds) == 1 and kinds[0] else ''


#: Shading of the supervisor's modes on the time axes (TRACK is not shaded).
MODE_COLORS = {'STOW': '#1f77b4', 'MANUAL': '#2ca02c', 'HOLD': '#9467bd', 'FAULT': '#d62728'}


def shade_modes(axes, runs):
    """
    Shade the intervals of the supervisor's modes other than TRACK on time axes.

    Returns
    -------
    list
        Legend handles, one per mode drawn.

    """
    from matplotlib.patches import Patch

    drawn = {}
    for run in runs:
        for start_h, end_h, name in S.mode_intervals(run):
            color = MODE_COLORS.get(name, '#7f7f7f')
            for ax in axes:
                lo, hi = ax.get_xlim()
                ax.axvspan(start_h, min(end_h, hi), color=color, alpha=0.12, lw=0,
                           zorder=0)
                ax.set_xlim(lo, hi)
            drawn[name] = color
    return [Patch(color=c, alpha=0.3, label=f'supervisor: {n}') for n, c in drawn.items()]


def _two_axes_figure(runs, result, extractor, what, ylabels, scale, unit, text, colors,
                     out_dir, dpi):
    got = _collect(runs, extractor, result, what)
    fig, axes = _new_figure(2, 1)
    per_label = len({s.kind for _, s in got}) > 1
    handles = []
    for i, ax in enumerate(axes[:, 0]):
        curves = [(run, s, s.values[:, i] * scale) for run, s in got]
        zorder = _stack_order([y for _, _, y in curves])
        for (run, s, y), z in zip(curves, zorder):
            name = f'{run.display} ({s.kind})' if per_label else run.display
            line = _line(ax, s.t_h, y, colors.get(run.display), name, zorder=z)
            if i == 0:
                handles.append(line)
        curves = [(run.display, y) for run, _, y in curves]
        ax.set_ylabel(ylabels[i])
        ax.grid(True, lw=0.3, alpha=0.6)
        note = _clip(ax, curves, unit)
        if note:
            result.notes.append(note)
        if not got:
            ax.text(0.5, 0.5, 'no run has the data', transform=ax.transAxes, ha='center')
    axes[-1, 0].set_xlabel(time_label([run for run, _ in got] or runs))
    shaded = shade_modes(axes[:, 0], [run for run, _ in got])
    if shaded:
        handles += shaded
        result.notes.append("shaded: the supervisor's modes other than TRACK "
                            '(/solartrack/supervisor/mode)')
    result.title = figure_title(result.paper, text + _kinds_suffix(got))
    fig.suptitle(result.title)
    _figure_legend(fig, handles)
    result.drawn = [run.display for run, _ in got]
    _save(fig, out_dir / result.file, dpi)
    return fig, got


def draw_tracking_error(runs, case, file, paper, out_dir, colors, dpi=120):
    """
    Draw the tracking error per axis (as the paper's Figs. 3 and 4).

    Parameters
    ----------
    runs : list of solartrack_report.runs.Run
        Runs of one case.
    case : str
        The case, for the title.
    file : str
        PNG file name.
    paper : str
        The paper's figure (``'Fig. 3'``).
    out_dir : pathlib.Path
        Report directory.
    colors : dict
        Legend name -> colour.
    dpi : int
        Resolution of the PNG. [dots per inch]

    Returns
    -------
    tuple
        ``(FigureResult, matplotlib.figure.Figure)``.

    """
    result = FigureResult(
        file, figure_title(paper, f'tracking error, {case} case'), paper,
        'Tracking error e = q - q* of the azimuth axis (q1, top) and the elevation axis (q2, '
        'bottom) in degrees, one curve per controller. "True error": the simulated joint '
        'angle (/solartrack/sim/ground_truth position) minus the reference q* '
        '(/solartrack/sun_reference q_ref_rad). "Measured error": the controller\'s own '
        'tracking_error_rad (/solartrack/controller_state, quantised encoder angle minus q*), '
        'used when a bag has no ground truth.')
    fig, got = _two_axes_figure(
        runs, result, S.tracking_error, result.file,
        ('e1 = q1 - q1* (azimuth) [deg]', 'e2 = q2 - q2* (elevation) [deg]'),
        math.degrees(1.0), 'deg', f'tracking error, {case} case', colors, out_dir, dpi)
    return result, fig


def draw_control_input(runs, case, file, paper, out_dir, colors, dpi=120):
    """
    Draw the control inputs u1, u2 (as the paper's Figs. 5 and 6).

    Parameters
    ----------
    runs : list of solartrack_report.runs.Run
        Runs of one case.
    case : str
        The case, for the title.
    file : str
        PNG file name.
    paper : str
        The paper's figure.
    out_dir : pathlib.Path
        Report directory.
    colors : dict
        Legend name -> colour.
    dpi : int
        Resolution of the PNG. [dots per inch]

    Returns
    -------
    tuple
        ``(FigureResult, matplotlib.figure.Figure)``.

    """
    result = FigureResult(
        file, figure_title(paper, f'control inputs, {case} case'), paper,
        "Control input (joint torque command sent to the actuator, after the controller's "
        'saturation) u1 of the azimuth axis (top) and u2 of the elevation axis (bottom) in '
        'N m: effort_nm of /solartrack/controller_state, else /effort_controller/commands.')
    fig, _ = _two_axes_figure(
        runs, result, S.control_input, result.file,
        ('u1 (azimuth) [N m]', 'u2 (elevation) [N m]'), 1.0, 'N m',
        f'control inputs, {case} case', colors, out_dir, dpi)
    return result, fig


def draw_energy(runs, case, file, paper, out_dir, colors, dpi=120):
    """
    Draw the energy per actuator over time (as the paper's Figs. 7 and 8).

    The top row is the cumulative control effort integral u^2 dt; the middle row the
    mechanical energy integral abs(u qdot) dt at the joints (the measure under which LADRC
    costs about five times the adaptive ADRC, docs/reproduction.md); the bottom row the
    cumulative electrical energy from the motor model (or the board's meter) in Wh, the
    measure of the paper's test bed. The paper does not say which one its Figs. 7-8 plot.

    Parameters
    ----------
    runs : list of solartrack_report.runs.Run
        Runs of one case.
    case : str
        The case, for the title.
    file : str
        PNG file name.
    paper : str
        The paper's figure.
    out_dir : pathlib.Path
        Report directory.
    colors : dict
        Legend name -> colour.
    dpi : int
        Resolution of the PNG. [dots per inch]

    Returns
    -------
    tuple
        ``(FigureResult, matplotlib.figure.Figure)``.

    """
    result = FigureResult(
        file, figure_title(paper, f'energy per actuator, {case} case'), paper,
        'Energy per actuator accumulated from the start of the run (left: azimuth actuator, '
        'right: elevation actuator). Top: control effort, the integral of u^2 dt [N^2 m^2 s] '
        'of the applied joint torque. Middle: mechanical energy, the integral of |u qdot| dt '
        '[J] at the joint. Bottom: electrical energy, the integral of the supply power of the '
        'motor model [Wh]. All from /solartrack/energy, integrated by the producer at every '
        "control sample; the legend gives each run's final value. The paper does not define "
        'the energy of its Figs. 7-8.')
    got = _collect(runs, S.energy, result, result.file)
    fig, axes = _new_figure(3, 2, height_in=9.0)
    rows = (('control effort ∫u{i}² dt [N² m² s]', 1.0, 'N² m² s', 'control effort'),
            ('mechanical ∫|u{i} q̇{i}| dt [J]', 1.0, 'J', 'mechanical energy'),
            ('electrical energy E{i} [Wh]', 1.0 / 3600.0, 'Wh', 'electrical energy'))
    for r, (ylabel, scale, unit, what) in enumerate(rows):
        for j in range(2):
            ax = axes[r, j]
            for run, pair in got:
                s = pair[r]
                y = s.values[:, j] * scale
                final = y[np.isfinite(y)][-1] if np.isfinite(y).any() else math.nan
                _line(ax, s.t_h, y, colors.get(run.display), f'{run.display}: {final:.4g} {unit}')
            ax.set_ylabel(ylabel.format(i=j + 1))
            ax.set_title(f'{what}, {AXIS_NAMES[j]} actuator', fontsize=10)
            ax.grid(True, lw=0.3, alpha=0.6)
            if got:
                ax.legend(loc='upper left', fontsize=8, framealpha=0.8)
            else:
                ax.text(0.5, 0.5, 'no run has the data', transform=ax.transAxes, ha='center')
    label = time_label([run for run, _ in got] or runs)
    for j in range(2):
        axes[-1, j].set_xlabel(label)
    shaded = shade_modes(axes.ravel(), [run for run, _ in got])
    if shaded:
        _figure_legend(fig, shaded)
        result.notes.append("shaded: the supervisor's modes other than TRACK "
                            '(/solartrack/supervisor/mode)')
    fig.suptitle(result.title)
    result.drawn = [run.display for run, _ in got]
    _save(fig, out_dir / result.file, dpi)
    return result, fig


def draw_estimation_index(cases, file, paper, out_dir, colors, dpi=120):
    """
    Draw the estimation index J(t) (as the paper's Fig. 9), one panel per case.

    Parameters
    ----------
    cases : dict
        Case -> runs; the paper's figure has the undisturbed case left and the disturbed
        case right.
    file : str
        PNG file name.
    paper : str
        The paper's figure.
    out_dir : pathlib.Path
        Report directory.
    colors : dict
        Legend name -> colour.
    dpi : int
        Resolution of the PNG. [dots per inch]

    Returns
    -------
    tuple
        ``(FigureResult, matplotlib.figure.Figure)``.

    """
    names = list(cases)
    result = FigureResult(
        file, figure_title(paper, f'estimation index J, {" / ".join(names)}'), paper,
        'Estimation index J(t), the integral from the start of the run of ||x - x_hat||^2 dt '
        '(paper, Section 4.2) over the full state x = [q1, q2, q1dot, q2dot] and the '
        "observer's estimate x_hat; from estimation_index of /solartrack/metrics, integrated "
        'by the producer at every control sample (it needs the true state, so it is defined '
        'in simulation only). Units mix rad^2 s and rad^2/s. '
        + ('Left: undisturbed case, right: disturbed case.' if names == list(PAPER_CASES)
           else ''))
    fig, axes = _new_figure(1, len(names), height_in=4.2, sharex=False)
    all_runs = []
    for j, case in enumerate(names):
        ax = axes[0, j]
        got = _collect(cases[case], S.estimation_index, result, result.file)
        undefined = []
        for run, s in got:
            if not np.isfinite(s.values).any():
                undefined.append(run.display)
                continue
            final = s.values[np.isfinite(s.values)][-1]
            _line(ax, s.t_h, s.values, colors.get(run.display), f'{run.display}: {final:.4g}')
            result.drawn.append(f'{run.display} ({case})')
            all_runs.append(run)
        if undefined:
            note = f'{case}: J undefined (no true state) for {", ".join(undefined)}'
            result.notes.append(note)
            ax.text(0.5, 0.5, note, transform=ax.transAxes, ha='center', fontsize=8)
        ax.set_title(f'{case} case', fontsize=10)
        ax.set_ylabel('J = ∫‖x - x̂‖² dt [rad² s, mixed]')
        ax.set_xlabel(time_label([run for run, _ in got] or cases[case]))
        ax.grid(True, lw=0.3, alpha=0.6)
        if ax.get_lines():
            ax.legend(loc='upper left', fontsize=8, framealpha=0.8)
        elif not undefined:
            ax.text(0.5, 0.5, 'no run has the data', transform=ax.transAxes, ha='center')
    fig.suptitle(result.title)
    _save(fig, out_dir / result.file, dpi)
    return result, fig


def draw_observer_gains(cases, axis, file, paper, out_dir, colors, dpi=120):
    """
    Draw the observer gains L(t) of one axis (as the paper's Figs. 16 and 17).

    One row of panels per observer state row r with a non-zero entry L[r, axis] in some run;
    per case two columns, the whole run and its first :data:`GAIN_ZOOM_S` seconds (where the
    adaptive gains move). Rows that are zero in every run are named in a note, and
    controllers without an observer gain (PID) are listed.

    Parameters
    ----------
    cases : dict
        Case -> runs.
    axis : int
        0 = azimuth (the injection column of the q1 error), 1 = elevation.
    file : str
        PNG file name.
    paper : str
        The paper's figure.
    out_dir : pathlib.Path
        Report directory.
    colors : dict
        Legend name -> colour.
    dpi : int
        Resolution of the PNG. [dots per inch]

    Returns
    -------
    tuple
        ``(FigureResult, matplotlib.figure.Figure)``.

    """
    names = list(cases)
    axis_name = AXIS_NAMES[axis]
    result = FigureResult(
        file, figure_title(paper, f'observer gains, {axis_name} axis, {" / ".join(names)}'),
        paper,
        f'Observer injection gain L(t) (Eq. 8) for the {axis_name} axis: the entries '
        f'L[r, {axis + 1}] of column {axis + 1} of the gain matrix (the injection of the '
        f'q{axis + 1} output error), one row of panels per observer state row r (q1, q2, '
        'q1dot, q2dot; xi1, xi2 for the LADRC extended state observer), from observer_gain of '
        '/solartrack/controller_state (observer_gain_rows x 2, row-major). For each case the '
        f'left panel shows the whole run, the right one its first {GAIN_ZOOM_S:.0f} s. Rows '
        'that are zero for every run are not drawn.')
    got = {case: _collect(cases[case], S.observer_gains, result, result.file) for case in names}
    without = sorted({run.display for case in names for run, s in got[case] if s is None})
    rows = []
    zero_rows = []
    for r, row_name in enumerate(S.GAIN_ROW_NAMES):
        present = [s.values[:, r, axis] for case in names for _, s in got[case]
                   if s is not None and s.values.shape[1] > r]
        if not present:
            continue
        if all(np.all((v == 0.0) | ~np.isfinite(v)) for v in present):
            zero_rows.append(row_name)
        else:
            rows.append(r)
    n_rows = max(len(rows), 1)
    fig, axes = _new_figure(n_rows, 2 * len(names), height_in=1.4 + 2.0 * n_rows,
                            width_in=14.0 if len(names) > 1 else 9.0, sharex='col')
    handles = {}
    styles = {}
    for j, case in enumerate(names):
        whole, zoom = 2 * j, 2 * j + 1
        for i, r in enumerate(rows):
            row_name = S.GAIN_ROW_NAMES[r]
            for run, s in got[case]:
                if s is None or s.values.shape[1] <= r:
                    continue
                style = styles.setdefault(run.display, LINE_STYLES[len(styles) %
                                                                   len(LINE_STYLES)])
                y = s.values[:, r, axis]
                line = _line(axes[i, whole], s.t_h, y, colors.get(run.display), run.display,
                             ls=style, lw=1.2)
                handles.setdefault(run.display, line)
                t_s = (s.t_h - s.t_h[0]) * 3600.0
                keep = t_s <= GAIN_ZOOM_S
                _line(axes[i, zoom], t_s[keep], y[keep], colors.get(run.display),
                      run.display, ls=style, lw=1.2)
            axes[i, whole].set_ylabel(f'L[{row_name}, {axis_name}] '
                                      f'[{S.GAIN_ROW_UNITS[row_name]}]')
            for k in (whole, zoom):
                axes[i, k].grid(True, lw=0.3, alpha=0.6)
        axes[0, whole].set_title(f'{case} case, whole run', fontsize=10)
        axes[0, zoom].set_title(f'{case} case, first {GAIN_ZOOM_S:.0f} s', fontsize=10)
        axes[-1, whole].set_xlabel(time_label([run for run, _ in got[case]] or cases[case]))
        axes[-1, zoom].set_xlabel("time since the run's first message [s]")
        if not rows:
            axes[0, whole].text(0.5, 0.5, 'no run has observer gains',
                                transform=axes[0, whole].transAxes, ha='center')
    if without:
        note = f'controllers without observer gains: {", ".join(without)}'
        result.notes.append(note)
        fig.text(0.99, 0.995, note, ha='right', va='top', fontsize=8, color='0.3')
    if zero_rows:
        result.notes.append(f'rows zero in every run (not drawn): '
                            f'{", ".join(f"L[{n}, {axis_name}]" for n in zero_rows)}')
    result.drawn = sorted({f'{run.display} ({case})' for case in names
                           for run, s in got[case] if s is not None})
    fig.suptitle(result.title)
    _figure_legend(fig, list(handles.values()))
    _save(fig, out_dir / result.file, dpi)
    return result, fig
