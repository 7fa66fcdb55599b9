"""
The live graph in lockstep computes the offline engine's numbers (issue 7, "What must hold" 1).

Each controller in both of the paper's cases runs the paper's scenario (day 93 at 19.12 N,
99.12 W, Cooper, the plant of Eq. (38), the joint encoders) across noon as a graph of separate
nodes, and the metrics the metrics node integrated from the messages must equal, bit for bit,
those of ``solartrack simulate`` (solartrack_engine.engine) over the same window: 20 s for the
adaptive ADRC (80 of its 0.25 s estimation windows), 10 s for the three baselines (the suite's
time budget: a 60 s graph run costs about 30 s here; ``benchmarks/bench_graph.py
--equivalence`` runs all eight for 60 s). The
plant and the controller share a container process here (``--layout composed``: three times
real time instead of 1.8 times); test_graph_bag.py checks the one-process-per-node layout
message by message.
"""

import math

import numpy as np
import pytest
from solartrack_engine import engine as E

pytestmark = [pytest.mark.graph, pytest.mark.slow]

FIELDS = ('error_rms_rad', 'error_max_abs_rad', 'pointing_error_rms_rad',
          'pointing_error_max_rad', 'estimation_index')


DURATION_S = {'aadrc': 20, 'assc': 10, 'ladrc': 10, 'pid': 10}


@pytest.mark.parametrize('case', ['undisturbed', 'disturbed'])
@pytest.mark.parametrize('controller', ['aadrc', 'assc', 'ladrc', 'pid'])
def test_lockstep_graph_metrics_equal_the_engine_bit_for_bit(run_up, controller, case):
    duration = DURATION_S[controller]
    run = run_up('--controller', controller, '--case', case, '--mode', 'lockstep',
                 '--layout', 'composed', '--start', '12:00', '--duration', str(duration),
                 '--settle', str(duration / 2), record=False)
    assert run.returncode == 0, run.explain()
    graph = run.summary
    result = E.run(E.Scenario(controller=controller, case=case, start_h=12.0,
                              end_h=12.0 + duration / 3600.0, settle_s=duration / 2))
    assert graph['samples'] == result.metrics.samples == duration * 1000
    engine = result.metrics
    for field in FIELDS:
        assert np.array_equal(np.asarray(graph[field]), np.asarray(getattr(engine, field))), (
            field, graph[field], getattr(engine, field))
    settled = result.metrics_settled
    assert graph['settled']['samples'] == settled.samples == duration * 500
    assert graph['settled']['error_max_abs_rad'] == settled.error_max_abs_rad.tolist()
    assert graph['settled']['error_rms_rad'] == settled.error_rms_rad.tolist()
    # The collector loss (clear-sky DNI x (1 - cos p)): the metrics node integrates it with
    # the engine's DNI table, so it is the engine's to the last bit as well.
    assert (graph['dni_loss_wh_m2'], graph['settled']['dni_loss_wh_m2']) == \
        result.dni_loss_wh_m2
    # The figure people read: the tracking error, printed for the record.
    print(f'{controller}-{case}: settled max error az/el '
          f'{math.degrees(settled.error_max_abs_rad[0]):.4f}/'
          f'{math.degrees(settled.error_max_abs_rad[1]):.4f} deg, graph at '
          f'{graph["sim_s_per_wall_s"]:.2f} x real time')
