"""
Build the report's metrics table: one row per run, in degrees and watt-hours.

Every number comes from the last ``/solartrack/metrics``, ``/solartrack/metrics_settled``
(the same after the scenario's settling time, leaving out the start-up transient) and
``/solartrack/energy`` message of the bag. The producer (the offline engine, or a recorder
that sees every sample) integrates them at every control sample, so they are exact at the
full 1 kHz rate and do not depend on the bag's log rate; they cover the run up to the time of
that last message.
"""

import math

from solartrack_bag import topics

J_PER_WH = 3600.0

#: (key, header, unit, number format) of every column after the run's identity.
COLUMNS = (
    ('error_rms_az_deg', 'RMS e1', 'deg', '.4f'),
    ('error_rms_el_deg', 'RMS e2', 'deg', '.4f'),
    ('error_max_az_deg', 'max |e1|', 'deg', '.4f'),
    ('error_max_el_deg', 'max |e2|', 'deg', '.4f'),
    ('settled_rms_az_deg', 'RMS e1 settled', 'deg', '.4f'),
    ('settled_rms_el_deg', 'RMS e2 settled', 'deg', '.4f'),
    ('settled_max_az_deg', 'max |e1| settled', 'deg', '.4f'),
    ('settled_max_el_deg', 'max |e2| settled', 'deg', '.4f'),
    ('pointing_rms_deg', 'pointing RMS', 'deg', '.4f'),
    ('pointing_max_deg', 'pointing max', 'deg', '.4f'),
    ('estimation_index', 'J', 'rad² s', '.4g'),
    ('dni_loss_wh_m2', 'collector loss', 'Wh/m²', '.4g'),
    ('settled_dni_loss_wh_m2', 'collector loss settled', 'Wh/m²', '.4g'),
    ('effort_az_nm2s', '∫u1² dt', 'N² m² s', '.4g'),
    ('effort_el_nm2s', '∫u2² dt', 'N² m² s', '.4g'),
    ('mechanical_az_j', 'mech. 1', 'J', '.4g'),
    ('mechanical_el_j', 'mech. 2', 'J', '.4g'),
    ('electrical_az_wh', 'elec. 1', 'Wh', '.4f'),
    ('electrical_el_wh', 'elec. 2', 'Wh', '.4f'),
    ('electrical_total_wh', 'elec. total', 'Wh', '.4f'),
    ('samples', 'samples', '', 'd'),
    ('duration_s', 'duration', 's', '.1f'),
)

#: Identity columns (key, header).
ID_COLUMNS = (('label', 'run'), ('case', 'case'), ('bag', 'bag'))

#: Columns filled from each topic.
TOPIC_COLUMNS = {
    topics.METRICS: ('error_rms_az_deg', 'error_rms_el_deg', 'error_max_az_deg',
                     'error_max_el_deg', 'pointing_rms_deg', 'pointing_max_deg',
                     'estimation_index', 'dni_loss_wh_m2', 'samples', 'duration_s'),
    topics.ENERGY: ('effort_az_nm2s', 'effort_el_nm2s', 'mechanical_az_j', 'mechanical_el_j',
                    'electrical_az_wh', 'electrical_el_wh', 'electrical_total_wh'),
}


def _number(value):
    value = float(value)
    return value if math.isfinite(value) else None


def _last(data, field):
    return data[field][-1]


def _loss(data):
    # The collector loss (TrackingMetrics.dni_loss_wh_m2) is absent from older bags.
    return _number(_last(data, 'dni_loss_wh_m2')) if 'dni_loss_wh_m2' in data.fields else None


def metrics_row(run):
    """
    Compute a run's row of the metrics table.

    Parameters
    ----------
    run : solartrack_report.runs.Run
        The run.

    Returns
    -------
    tuple
        ``(row, missing)``: ``row`` maps every key of :data:`ID_COLUMNS` and :data:`COLUMNS`
        to a value (None where unknown or not finite); ``missing`` lists the topics that
        were not in the bag (their columns are None).

    """
    row = {'label': run.display, 'case': run.case, 'bag': str(run.path)}
    row.update(dict.fromkeys(key for key, *_ in COLUMNS))
    missing = []
    if run.has(topics.METRICS):
        m = run.topics[topics.METRICS]
        rms, mx = _last(m, 'error_rms_rad'), _last(m, 'error_max_abs_rad')
        row.update({
            'error_rms_az_deg': _number(math.degrees(rms[0])),
            'error_rms_el_deg': _number(math.degrees(rms[1])),
            'error_max_az_deg': _number(math.degrees(mx[0])),
            'error_max_el_deg': _number(math.degrees(mx[1])),
            'pointing_rms_deg': _number(math.degrees(_last(m, 'pointing_error_rms_rad'))),
            'pointing_max_deg': _number(math.degrees(_last(m, 'pointing_error_max_rad'))),
            'estimation_index': _number(_last(m, 'estimation_index')),
            'dni_loss_wh_m2': _loss(m),
            'samples': int(_last(m, 'samples')),
            'duration_s': _number(_last(m, 'duration_s')),
        })
    else:
        missing.append(topics.METRICS)
    if run.has(topics.METRICS_SETTLED):
        # Optional (only the offline engine writes it): the metrics after the start-up
        # transient; an absent topic leaves the columns empty without a message.
        m = run.topics[topics.METRICS_SETTLED]
        rms, mx = _last(m, 'error_rms_rad'), _last(m, 'error_max_abs_rad')
        row.update({
            'settled_rms_az_deg': _number(math.degrees(rms[0])),
            'settled_rms_el_deg': _number(math.degrees(rms[1])),
            'settled_max_az_deg': _number(math.degrees(mx[0])),
            'settled_max_el_deg': _number(math.degrees(mx[1])),
            'settled_dni_loss_wh_m2': _loss(m),
        })
    if run.has(topics.ENERGY):
        e = run.topics[topics.ENERGY]
        effort, mech = _last(e, 'control_effort_nm2_s'), _last(e, 'mechanical_energy_j')
        elec = _last(e, 'electrical_energy_j')
        row.update({
            'effort_az_nm2s': _number(effort[0]), 'effort_el_nm2s': _number(effort[1]),
            'mechanical_az_j': _number(mech[0]), 'mechanical_el_j': _number(mech[1]),
            'electrical_az_wh': _number(elec[0] / J_PER_WH),
            'electrical_el_wh': _number(elec[1] / J_PER_WH),
            'electrical_total_wh': _number((elec[0] + elec[1]) / J_PER_WH),
        })
    else:
        missing.append(topics.ENERGY)
    return row, missing


def format_value(value, fmt):
    """
    Format one table cell.

    Parameters
    ----------
    value : float, int or None
        The value.
    fmt : str
        A format specification (``'.4f'``).

    Returns
    -------
    str
        The formatted number, or ``'n/a'`` for None.

    """
    if value is None:
        return 'n/a'
    return format(value, fmt)


def headers():
    """
    Return the column headers with their units.

    Returns
    -------
    list of str
        ``'run'``, ``'case'``, ``'bag'``, then ``'RMS e1 [deg]'`` and so on.

    """
    return [h for _, h in ID_COLUMNS] + [f'{h} [{u}]' if u else h for _, h, u, _ in COLUMNS]


def csv_fieldnames():
    """
    Return the machine-readable column names of metrics.csv and metrics.json.

    Returns
    -------
    list of str
        Keys of :data:`ID_COLUMNS` and :data:`COLUMNS` (units are in the key names).

    """
    return [k for k, _ in ID_COLUMNS] + [k for k, *_ in COLUMNS]


PAPER_NOTE = (
    'Paper, for comparison: Section 4.2 reports that LADRC needs around five times the energy '
    'of the proposal (AADRC) in simulation (Figs. 7-8) and ASSC somewhat more than AADRC; '
    'Section 4.3 measured on the test bed over a complete cycle AADRC 95.35 Wh (azimuth) + '
    '94.68 Wh (elevation), total given as 189.46 Wh (the sum is 190.03 Wh), and PID 104.65 + '
    '105.88 = 210.53 Wh, "about a 10% energy saving". The ratios below put the runs on the '
    "same footing: each run's totals divided by those of the AADRC run of the same case.")


def relative_rows(rows, runs):
    """
    Express each run's total control effort, mechanical and electrical energy relative to AADRC.

    Parameters
    ----------
    rows : list of dict
        Metrics rows (:func:`metrics_row`), in the order of `runs`.
    runs : list of solartrack_report.runs.Run
        The runs of the rows.

    Returns
    -------
    list of dict
        One per run whose case has exactly one AADRC run with energy: ``label``, ``case``,
        ``bag``, ``effort_ratio``, ``mechanical_ratio`` and ``electrical_ratio`` (None where
        unknown).

    """
    def total(row, first, second):
        return None if row[first] is None or row[second] is None else row[first] + row[second]

    def totals(row):
        return (total(row, 'effort_az_nm2s', 'effort_el_nm2s'),
                total(row, 'mechanical_az_j', 'mechanical_el_j'), row['electrical_total_wh'])

    base = {}
    for row, run in zip(rows, runs):
        if run.label == 'aadrc':
            base.setdefault(run.case, []).append(totals(row))
    out = []
    for row, run in zip(rows, runs):
        reference = base.get(run.case)
        if not reference or len(reference) != 1:
            continue
        ratios = []
        for value, ref in zip(totals(row), reference[0]):
            ratios.append(None if value is None or not ref else value / ref)
        out.append({'label': row['label'], 'case': row['case'], 'bag': row['bag'],
                    'effort_ratio': ratios[0], 'mechanical_ratio': ratios[1],
                    'electrical_ratio': ratios[2]})
    return out
