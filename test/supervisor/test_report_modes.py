"""The comparison report shades the supervisor's modes on its time axes (no ROS)."""

import types

import numpy as np
from solartrack_bag import topics
from solartrack_report import figures, series

NS_PER_H = 3_600_000_000_000


class FakeRun:
    """A run with only the supervisor's mode topic, on an hours axis from 12:00."""

    def __init__(self, stamps_h, names):
        self.topics = {topics.SUPERVISOR_MODE: types.SimpleNamespace(
            stamp_ns=np.array([round(h * NS_PER_H) for h in stamps_h], dtype=np.int64),
            fields={'mode_name': np.array(names)})}

    def has(self, topic):
        return topic in self.topics

    def hours(self, t_ns):
        return np.asarray(t_ns) / NS_PER_H + 12.0


def test_mode_intervals_leave_out_track_and_end_at_the_next_transition():
    run = FakeRun([0.0, 0.1, 0.2, 0.3, 0.5], ['TRACK', 'STOW', 'TRACK', 'MANUAL', 'FAULT'])
    assert series.mode_intervals(run) == [(12.1, 12.2, 'STOW'), (12.3, 12.5, 'MANUAL'),
                                          (12.5, np.inf, 'FAULT')]


def test_shading_draws_one_span_per_interval_and_keeps_the_axis():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.subplots()
    ax.plot([12.0, 12.6], [0.0, 1.0])
    limits = ax.get_xlim()
    handles = figures.shade_modes([ax], [FakeRun([0.0, 0.1, 0.2, 0.5],
                                                 ['TRACK', 'STOW', 'TRACK', 'FAULT'])])
    assert [h.get_label() for h in handles] == ['supervisor: STOW', 'supervisor: FAULT']
    spans = list(ax.patches)
    assert len(spans) == 2
    assert ax.get_xlim() == limits


def test_a_bag_without_a_supervisor_is_not_shaded():
    run = types.SimpleNamespace(has=lambda topic: False, topics={})
    assert series.mode_intervals(run) == []
