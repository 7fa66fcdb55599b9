"""The board's state machine (solartrack_sim.link.board.Watchdog) against the vectors."""

import json
import pathlib

import pytest
from solartrack_sim.link import board
from solartrack_sim.link import protocol as p

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = json.loads((ROOT / 'docs' / 'protocol_vectors.json').read_text())['watchdog']


@pytest.mark.parametrize('scenario', SCENARIOS, ids=lambda s: s['name'][:40])
def test_scenario(scenario):
    wd = board.Watchdog(p.Config(*scenario['config']))
    for index, event in enumerate(scenario['events']):
        t = event['t_us']
        where = f'event {index} ({event["event"]} at {t} us)'
        if event['event'] == 'tick':
            wd.tick(t, tuple(event.get('current_ma', (0, 0))), event.get('supply_mv', 0),
                    event.get('driver_fault', False))
        elif event['event'] == 'command':
            wd.command(t, event['seq'], p.Command(event['flags'], *event['duty']))
        else:
            result, field = wd.configure(p.Config(*event['config']))
            assert (result, field) == (event['expect']['result'], event['expect']['field']), where
            assert list(wd.config) == event['expect']['config'], where
            continue
        expect = event['expect']
        assert wd.status == expect['status'], (where, p.status_names(wd.status),
                                               p.status_names(expect['status']))
        assert list(wd.duty) == expect['duty'], where
        if 'last_cmd_seq' in expect:
            assert wd.last_cmd_seq == expect['last_cmd_seq'], where


def test_invalid_initial_config_is_refused_with_the_field():
    with pytest.raises(ValueError, match='watchdog_ms=0'):
        board.Watchdog(p.Config(watchdog_ms=0))
