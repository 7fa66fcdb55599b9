"""
Presets where a controller is chosen (issue 17, item 4).

The engine, the graph's plan, the controller node's parameters and the command lines build the
same configuration.

The node's side is reproduced with solartrack_node.params, the functions the node builds its
configuration with, from the parameters the plan gives it (no ROS process).
"""

import argparse
import math

import pytest
from solartrack_bringup import graph
from solartrack_cli.errors import ArgumentError, ScenarioError
import solartrack_control as sc
from solartrack_engine import engine, simulate
from solartrack_node.params import build_dataclass, dataclass_params


def _node_config(params):
    """Build what the controller node builds from its parameters (nodes/controller.py)."""
    spec, preset = sc.parse_controller(params['algorithm'])
    preset = params.get('preset') or preset
    defaults = spec.configure(preset)
    values = {p.name: p.default for p in dataclass_params(defaults, spec.name)}
    values.update({k: v for k, v in params.items() if k.startswith(spec.name + '.')})
    return build_dataclass(spec.config_class, defaults, values, spec.name)


@pytest.mark.parametrize('controller,case', [
    ('aadrc', 'undisturbed'), ('aadrc:service', 'undisturbed'), ('aadrc:service', 'test_bed'),
    ('pid', 'disturbed'), ('ladrc', 'undisturbed')])
def test_the_graph_runs_the_configuration_the_engine_runs(controller, case):
    scenario = engine.Scenario(controller=controller, case=case, start_h=12.0, end_h=12.01,
                               controller_fields=(('l1', 0.2),) if 'aadrc' in controller
                               else ())
    params = graph.plan(scenario).node('controller').parameters
    assert _node_config(params) == engine.controller_config(scenario)


def test_the_service_preset_knows_the_test_bed_and_the_paper_preset_does_not():
    bed = engine.controller_config(engine.Scenario(controller='aadrc:service', case='test_bed'))
    assert bed.model.rotor_inertia_kg_m2 == pytest.approx((9.6605e-3, 9.6605e-3))
    # Viscous 0.0626 plus back-EMF N^2 eta Kt Ke / R = 139^2 0.73 0.0435^2 / 8.33 = 3.20.
    back_emf = 139.0 ** 2 * 0.73 * 0.04349061298906082 ** 2 / 8.333333333333334
    assert bed.model.damping_nm_s_rad[1] == pytest.approx(0.06264751726688876 + back_emf)
    paper = engine.controller_config(engine.Scenario(controller='aadrc', case='test_bed'))
    assert paper == sc.AadrcConfig.paper()
    plain = engine.controller_config(engine.Scenario(controller='aadrc:service'))
    assert plain.model.is_paper


def test_behind_a_board_the_drive_decides_the_known_damping():
    scenario = engine.Scenario(controller='aadrc:service', case='test_bed', start_h=12.0,
                               end_h=12.01)
    current = graph.controller_parameters(scenario, 'board')
    duty = graph.controller_parameters(scenario, 'board', 'duty')
    assert current['aadrc.model.damping_nm_s_rad'] == pytest.approx([0.0626475] * 2, rel=1e-5)
    assert duty['aadrc.model.damping_nm_s_rad'] == pytest.approx([3.2639356] * 2, rel=1e-6)


def test_plain_names_are_the_paper_preset_and_name_runs():
    assert engine.Scenario(controller='aadrc:paper').controller == 'aadrc'
    assert engine.Scenario(controller='aadrc:service', case='disturbed').name == (
        'aadrc-service-disturbed')
    with pytest.raises(ScenarioError, match="'quick' is not a preset of aadrc"):
        engine.Scenario(controller='aadrc:quick')
    with pytest.raises(ScenarioError, match='window_s'):
        engine.Scenario(controller='aadrc:service', controller_fields=(('window_s', -1.0),))
    with pytest.raises(ScenarioError, match='start_offset_rad'):
        engine.Scenario(start_offset_rad=(0.0, math.nan))


def _args(*argv):
    parser = argparse.ArgumentParser()
    simulate.add_arguments(parser)
    return simulate.scenarios_from_args(parser.parse_args([*argv, '--out', 'x']))[0]


def test_simulate_takes_presets_fields_and_offsets():
    scenarios = _args('--controller', 'aadrc:service,pid', '--set', 'aadrc.window_s=0.05',
                      '--set', 'pid.kp_nm_rad=[2.0, 3.0]', '--start-offset-deg=-2.5,10')
    assert [s.controller for s in scenarios] == ['aadrc:service', 'pid']
    assert scenarios[0].controller_fields == (('window_s', 0.05),)
    assert scenarios[1].controller_fields == (('kp_nm_rad', (2.0, 3.0)),)
    assert scenarios[0].start_offset_rad == pytest.approx((math.radians(-2.5),
                                                           math.radians(10.0)))


@pytest.mark.parametrize('argv,text', [
    (('--set', 'aadrc.window_s'), 'expected CONTROLLER.FIELD=VALUE'),
    (('--set', 'mpc.x=1'), "'mpc' is not one of"),
    (('--set', 'pid.kp_nm_rad=[1, 1]'), 'no --controller of this run is pid'),
    (('--set', 'aadrc.nope=1'), "aadrc has no field 'nope'"),
    (('--set', 'aadrc.window_s=[1'), 'not valid YAML'),
    (('--set', 'aadrc.window_s=-1'), 'window_s=-1'),
    (('--start-offset-deg', '1'), 'expected AZ,EL in degrees'),
    (('--start-offset-deg', '1,200'), r'within \+-180 deg'),
    (('--controller', 'aadrc:fast'), "'aadrc:fast' is not one of"),
])
def test_bad_options_are_refused_on_one_line(argv, text):
    with pytest.raises(ArgumentError, match=text) as error:
        _args(*argv)
    assert '\n' not in str(error.value)
