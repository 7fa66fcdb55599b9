"""
What a ROS user types works: ``ros2 run``, ``ros2 launch``, ``ros2 param``, ``ros2 topic hz``.

Issue 7, "What must hold" 6, with ROS 2 Jazzy's own command line (a real install's ``ros2`` on
PATH, else ../shared/ros2-cli installed over the venv; skipped with the reason when neither
exists, and failed instead with ``SOLARTRACK_REQUIRE_ROS2_CLI=1``, as .ci/run sets it). The
daemon that graph verbs start is stopped at the end of each test.
"""

import os
import re
import signal
import subprocess
import time

import pytest

pytestmark = pytest.mark.graph

EXECUTABLES = {
    ('solartrack_bag', 'player'): "bag:=''",
    ('solartrack_bag', 'recorder'): "output:=''",
    ('solartrack_control', 'controller'): 'algorithm:=mpc',
    ('solartrack_ephemeris', 'sun_reference'): 'algorithm:=psa',
    ('solartrack_sim', 'plant'): 'case:=windy',
    ('solartrack_sim', 'stm32_bridge'): 'drive:=voltage',
    ('solartrack_engine', 'metrics'): 'join:=maybe',
}


@pytest.fixture(scope='module')
def ros2():
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        'solartrack_test_ros2cli', os.path.join(os.path.dirname(__file__), 'ros2cli.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    path, reason = module.find_ros2()
    if path is None:
        if os.environ.get('SOLARTRACK_REQUIRE_ROS2_CLI') == '1':
            pytest.fail(f'SOLARTRACK_REQUIRE_ROS2_CLI=1 and {reason}')
        pytest.skip(reason)
    return path, module.environment


@pytest.fixture
def cli(ros2, ros_env):
    path, environment = ros2
    env = environment(ros_env)
    started = []

    def run(*args, timeout=60, background=False):
        if background:
            # Own session: the node processes ros2 run starts are stopped with it.
            process = subprocess.Popen([path, *args], env=env, stdout=subprocess.PIPE,
                                       stderr=subprocess.STDOUT, text=True,
                                       start_new_session=True)
            started.append(process)
            return process
        return subprocess.run([path, *args], env=env, capture_output=True, text=True,
                              timeout=timeout)
    run.env = env
    yield run
    for process in started:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGINT)
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
    subprocess.run([path, 'daemon', 'stop'], env=env, capture_output=True, timeout=60)


def test_ros2_pkg_lists_every_node(cli):
    result = cli('pkg', 'executables')
    listed = {tuple(line.split()) for line in result.stdout.splitlines()}
    assert set(EXECUTABLES) <= listed, result.stdout


@pytest.mark.parametrize('package,executable', sorted(EXECUTABLES))
def test_ros2_run_starts_every_node(cli, package, executable):
    # The node starts through ros2 run, reads its parameters and refuses a bad one.
    result = cli('run', package, executable, '--ros-args', '-p',
                 EXECUTABLES[(package, executable)], timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert ': error: parameter ' in result.stderr, result.stderr


def test_ros2_launch_runs_the_graph_and_records_it(cli, tmp_path):
    bag = tmp_path / 'launched'
    result = cli('launch', 'solartrack_bringup', 'sim.launch.py', 'mode:=lockstep',
                 'duration_s:=3.0', 'record:=true', f'bag:={bag}', timeout=180)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    from solartrack_bag import read_bag
    data = read_bag(str(bag), topics=['/joint_states', '/solartrack/metrics'])
    assert len(data['/joint_states'].t_ns) == 3000
    assert len(data['/solartrack/metrics'].t_ns) >= 3
    assert 'process has died' not in result.stdout, result.stdout[-3000:]


def test_ros2_launch_gives_the_service_preset_the_cases_known_model(cli, tmp_path):
    # controller:= defaults to aadrc:service; on the test_bed case the launch gives it the
    # rotor inertia and the (viscous and back-EMF) damping, as `solartrack up` does.
    from solartrack_sim import cases
    known = cases.plant_setup('test_bed').known_model()
    result = cli('launch', 'solartrack_bringup', 'sim.launch.py', 'mode:=lockstep',
                 'case:=test_bed', 'duration_s:=1.0', timeout=180)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    out = result.stdout + result.stderr
    line = next((x for x in out.splitlines() if 'aadrc controller (service preset' in x), '')
    assert f'rotor inertia {known["rotor_inertia_kg_m2"]}' in line, out[-3000:]
    assert f'damping {known["damping_nm_s_rad"]}' in line, line
    paper = cli('launch', 'solartrack_bringup', 'sim.launch.py', 'mode:=lockstep',
                'controller:=aadrc', 'case:=test_bed', 'duration_s:=0.5', timeout=180)
    assert paper.returncode == 0, paper.stdout[-3000:] + paper.stderr[-3000:]
    assert 'aadrc controller (paper preset), trigger' in paper.stdout + paper.stderr


def test_ros2_launch_with_the_supervisor(cli, tmp_path):
    """supervisor:=true: the supervisor between the sun reference and the controller."""
    bag = tmp_path / 'supervised'
    result = cli('launch', 'solartrack_bringup', 'sim.launch.py', 'mode:=lockstep',
                 'duration_s:=3.0', 'supervisor:=true', 'record:=true', f'bag:={bag}',
                 timeout=180)
    out = result.stdout + result.stderr
    assert result.returncode == 0, out[-3000:]
    assert 'process has died' not in out, out[-3000:]
    assert 'TRACK: passing the sun reference through' in out, out[-3000:]
    from solartrack_bag import read_bag
    data = read_bag(str(bag), topics=['/joint_states', '/solartrack/supervisor/mode',
                                      '/solartrack/controller_state'])
    assert len(data['/joint_states'].t_ns) == 3000
    assert list(data['/solartrack/supervisor/mode'].fields['mode_name'])[0] == 'TRACK'
    # The controller followed the supervisor's reference: no faulty tick.
    assert not any(data['/solartrack/controller_state'].fields['fault'])


@pytest.mark.solo
def test_ros2_param_and_topic_hz_on_a_running_graph(cli, repo_root):
    params = os.path.join(repo_root, 'config', 'graph.yaml')
    for package, executable in (('solartrack_ephemeris', 'sun_reference'),
                                ('solartrack_control', 'controller'),
                                ('solartrack_sim', 'plant')):
        cli('run', package, executable, '--ros-args', '--params-file', params, '-p',
            'time_base:=now' if executable == 'sun_reference' else 'use_sim_time:=false',
            background=True)
    deadline = time.monotonic() + 60
    got = None
    while time.monotonic() < deadline:
        got = cli('param', 'get', '/controller', 'algorithm')
        if got.returncode == 0:
            break
        time.sleep(1.0)
    assert 'aadrc' in got.stdout, got.stdout + got.stderr
    assert 'Double value is: 0.1' in cli('param', 'get', '/controller', 'aadrc.l1').stdout
    changed = cli('param', 'set', '/controller', 'aadrc.l1', '0.2')
    assert 'Set parameter successful' in changed.stdout, changed.stdout + changed.stderr
    assert 'Double value is: 0.2' in cli('param', 'get', '/controller', 'aadrc.l1').stdout
    refused = cli('param', 'set', '/controller', 'algorithm', 'pid')
    assert 'read-only' in refused.stdout + refused.stderr
    bad = cli('param', 'set', '/controller', 'stale_after_s', '-1.0')
    assert 'failed' in (bad.stdout + bad.stderr).lower()
    rates = {}
    for topic in ('/joint_states', '/effort_controller/commands'):
        hz = cli('topic', 'hz', topic, background=True)
        time.sleep(8.0)
        os.killpg(hz.pid, signal.SIGINT)
        output, _ = hz.communicate(timeout=15)
        found = re.findall(r'average rate: ([0-9.]+)', output)
        assert found, output
        rates[topic] = float(found[-1])
    print('ros2 topic hz:', rates)
    # ros2 topic hz is itself a Python subscriber sharing the two cores: it reads about
    # 900-950 Hz of the 1 kHz topics here; far below would mean the loop is not at 1 kHz.
    for topic, rate in rates.items():
        assert 700.0 < rate < 1100.0, (topic, rate)


@pytest.mark.solo
def test_ros2_topic_hz_sees_the_player_at_the_recorded_rate(cli, tmp_path):
    """Solartrack play of a 1 kHz recording: ros2 topic hz reads about 1 kHz."""
    import sys
    solartrack = os.path.join(os.path.dirname(sys.executable), 'solartrack')
    runs = tmp_path / 'runs'
    made = subprocess.run([solartrack, 'simulate', '--controller', 'pid', '--start', '12:00',
                           '--end', '12:01', '--log-rate', 'full', '--out', str(runs)],
                          capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr
    player = subprocess.Popen([solartrack, 'play', str(runs / 'pid-undisturbed'), '--topics',
                               '/joint_states'], env=cli.env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        hz = cli('topic', 'hz', '/joint_states', background=True)
        time.sleep(10.0)
        os.killpg(hz.pid, signal.SIGINT)
        output, _ = hz.communicate(timeout=15)
    finally:
        os.killpg(player.pid, signal.SIGINT)
        player.wait(timeout=30)
    found = re.findall(r'average rate: ([0-9.]+)', output)
    assert found, output
    print('ros2 topic hz of the player:', found[-1])
    assert 700.0 < float(found[-1]) < 1100.0, output


def test_ros2_launch_swaps_the_plant_for_the_bridge_to_a_virtual_board(cli, tmp_path):
    port = tmp_path / 'board'
    result = cli('launch', 'solartrack_bringup', 'sim.launch.py', 'mode:=lockstep',
                 'duration_s:=2.0', 'plant:=board', f'port:={port}', timeout=180)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    out = result.stdout + result.stderr
    assert 'board: virtual firmware' in out and 'publishing the board' in out, out[-3000:]
    assert 'process has died' not in out, out[-3000:]


@pytest.mark.parametrize('when', ['importing', 'stepping'])
def test_ctrl_c_on_ros2_launch_stops_every_node_cleanly(cli, tmp_path, when):
    # Ctrl-C in a terminal sends SIGINT to the whole process group (launch and its nodes at
    # once); launch then signals each node again. Every node must finish cleanly, none "has
    # died": while stepping, and while the plant and the controller are still importing
    # (held there by solartrack_node.entry's test hook). Before the nodes' executables started
    # in solartrack_node.entry, a Ctrl-C during the imports gave a KeyboardInterrupt and
    # "process has died [exit code -2]".
    from solartrack_node.entry import IMPORT_DELAY_ENV
    if when == 'importing':
        cli.env[IMPORT_DELAY_ENV] = 'plant=6,controller=6'
    launch = cli('launch', 'solartrack_bringup', 'sim.launch.py', 'mode:=lockstep',
                 'duration_s:=600.0', 'record:=true', f'bag:={tmp_path / "bag"}',
                 background=True)
    cli.env.pop(IMPORT_DELAY_ENV, None)
    lines = []
    deadline = time.monotonic() + 120
    ready = 'stepping from tick' if when == 'stepping' else 'metrics every'
    while time.monotonic() < deadline:
        line = launch.stdout.readline()
        if not line:
            break
        lines.append(line)
        if ready in line:
            break
    assert any(ready in x for x in lines), ''.join(lines[-40:])
    if when == 'stepping':
        time.sleep(2.0)
    os.killpg(launch.pid, signal.SIGINT)
    out, _ = launch.communicate(timeout=60)
    out = ''.join(lines) + out
    assert 'process has died' not in out, out[-4000:]
    assert 'Traceback' not in out, out[-4000:]
    finished = re.findall(r'\[INFO\] \[(\w+)-\d+\]: process has finished cleanly', out)
    assert {'plant', 'controller', 'metrics', 'sun_reference', 'recorder'} <= set(finished), \
        out[-4000:]
