"""
Start the simulated solartrack graph: sun reference, plant, controller, metrics, recorder.

ros2 launch solartrack_bringup sim.launch.py controller:=aadrc case:=disturbed mode:=lockstep
ros2 launch solartrack_bringup sim.launch.py record:=true bag:=/tmp/run1 duration_s:=60.0
ros2 launch solartrack_bringup sim.launch.py plant:=stm32 port:=/dev/ttyACM0
ros2 launch solartrack_bringup sim.launch.py plant:=board port:=/tmp/board mode:=lockstep
ros2 launch solartrack_bringup sim.launch.py supervisor:=true     # modes, stow, operator

The same graph as ``solartrack up`` (solartrack_bringup.graph): in lockstep the plant publishes
/clock and every other node uses sim time; in realtime the window is replayed from the start
of the sun reference node (plus start_delay_s) on the wall clock. ``plant:=stm32`` puts the
bridge to the board on ``port`` in the plant's place (docs/hardware.md); ``plant:=board`` also
starts the virtual board on that path (a pty). ``supervisor:=true`` puts the supervisor
between the sun reference (then publishing on /solartrack/sun_trajectory) and the controller
(docs/operations.md). The parameters file
(default: this package's config/graph.yaml) holds the scenario; the arguments override it.
"""

import os
import sys

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction, Shutdown
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from solartrack_control import controller_names


def known_model_parameters(controller, case, plant):
    """
    Return the controller's known-model parameters for a preset that takes one.

    The service preset's nominal model carries the mount's rotor inertia and damping
    (docs/control.md 5.3): those of the case, behind a board its default current loop (no
    back-EMF damping), as ``solartrack up`` gives them (graph.controller_parameters). They come
    before the params file, so a ``controller.aadrc.model.*`` there wins.
    """
    from solartrack_control import parse_controller

    spec, preset = parse_controller(controller)
    if preset not in spec.model_presets:
        return {}
    from solartrack_sim import cases

    known = cases.plant_setup(case).known_model(None if plant == 'sim' else 'torque')
    return {f'{spec.name}.model.{name}': [float(v) for v in value]
            for name, value in known.items()}


def _controller(context, params_file, lockstep, consumers):
    controller = LaunchConfiguration('controller').perform(context)
    known = known_model_parameters(controller, LaunchConfiguration('case').perform(context),
                                   LaunchConfiguration('plant').perform(context))
    return [Node(package='solartrack_control', executable='controller', name='controller',
                 parameters=([known] if known else []) + [params_file, {
                     'use_sim_time': lockstep, 'algorithm': controller,
                     'min_subscribers.commands': consumers,
                     'min_subscribers.controller_state': consumers,
                     'wait_for.commands': 'plant' if LaunchConfiguration('plant').perform(
                         context) == 'sim' else 'stm32_bridge',
                     'wait_for.controller_state': 'metrics'}])]


def generate_launch_description():
    """Return the graph's launch description."""
    default_params = os.path.join(get_package_share_directory('solartrack_bringup'), 'config',
                                  'graph.yaml')
    params_file = LaunchConfiguration('params_file')
    mode = LaunchConfiguration('mode')
    record = LaunchConfiguration('record')
    duration = ParameterValue(LaunchConfiguration('duration_s'), value_type=float)
    lockstep = PythonExpression(["'", mode, "' == 'lockstep'"])
    # Readiness: each producer waits for its consumers; the recorder is one more.
    consumers = PythonExpression(["2 if '", record, "' == 'true' else 1"])
    metrics_consumers = PythonExpression(["1 if '", record, "' == 'true' else 0"])
    plant = LaunchConfiguration('plant')
    simulated = PythonExpression(["'", plant, "' == 'sim'"])
    virtual = PythonExpression(["'", plant, "' == 'board'"])
    supervised = LaunchConfiguration('supervisor')
    sun_topic = PythonExpression(["'/solartrack/sun_trajectory' if '", supervised,
                                  "' == 'true' else '/solartrack/reference_trajectory'"])
    # The supervisor reads /joint_states too: one more consumer the plant waits for.
    js_consumers = PythonExpression(["(2 if '", record, "' == 'true' else 1) + (1 if '",
                                     supervised, "' == 'true' else 0)"])
    # The named consumers the producers wait for (solartrack_node.readiness).
    js_names = PythonExpression(["'controller,supervisor' if '", supervised,
                                 "' == 'true' else 'controller'"])
    # Supervised, the sun's azimuth starts on the branch nearest the supervisor's stow azimuth
    # (pi, the middle of its cable wrap [0, 2 pi]); otherwise the table's default (pi / 2).
    sun_stow_azimuth = ParameterValue(PythonExpression(
        ["3.141592653589793 if '", supervised, "' == 'true' else 1.5707963267948966"]),
        value_type=float)
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='ROS 2 parameters file of the graph'),
        DeclareLaunchArgument('mode', default_value='realtime',
                              choices=['realtime', 'lockstep'],
                              description='lockstep: the plant publishes /clock'),
        DeclareLaunchArgument('controller', default_value='aadrc:service',
                              choices=list(controller_names()),
                              description='algorithm or algorithm:preset; plain aadrc is the '
                              "paper's configuration, aadrc:service the service design"),
        DeclareLaunchArgument('case', default_value='undisturbed',
                              choices=['undisturbed', 'disturbed', 'test_bed']),
        DeclareLaunchArgument('duration_s', default_value='0.0',
                              description='seconds of the window to run (0: until stopped)'),
        DeclareLaunchArgument('start_delay_s', default_value='5.0',
                              description='realtime: the window starts this long after launch'),
        DeclareLaunchArgument('record', default_value='false', choices=['true', 'false']),
        DeclareLaunchArgument('bag', default_value='',
                              description='bag directory of the recorder (record:=true)'),
        DeclareLaunchArgument('plant', default_value='sim', choices=['sim', 'stm32', 'board'],
                              description='sim: the plant node; stm32: the bridge to the '
                              'board on port; board: the bridge and a virtual board on port'),
        DeclareLaunchArgument('port', default_value='/dev/ttyACM0',
                              description="the board's serial port (plant:=stm32|board)"),
        DeclareLaunchArgument('supervisor', default_value='false', choices=['true', 'false'],
                              description='the supervisor between the sun reference and '
                              'the controller (docs/operations.md)'),
        ExecuteProcess(cmd=[sys.executable, '-m', 'solartrack_sim.link.virtual_board',
                            '--port-link', LaunchConfiguration('port'), '--clock', mode,
                            '--case', LaunchConfiguration('case')],
                       condition=IfCondition(virtual), output='screen'),
        Node(package='solartrack_bag', executable='recorder', name='recorder',
             condition=IfCondition(record),
             parameters=[{'use_sim_time': lockstep, 'output': LaunchConfiguration('bag')}]),
        Node(package='solartrack_engine', executable='metrics', name='metrics',
             parameters=[params_file, {
                 'use_sim_time': lockstep, 'duration_s': duration,
                 'join': PythonExpression(["'stamp' if '", mode, "' == 'lockstep' else 'latest'"]),
                 'min_subscribers.metrics': metrics_consumers}]),
        Node(package='solartrack_ephemeris', executable='sun_reference', name='sun_reference',
             parameters=[params_file, {
                 'use_sim_time': lockstep,
                 'time_base': PythonExpression(["'table' if '", mode,
                                                "' == 'lockstep' else 'now'"]),
                 'start_delay_s': ParameterValue(LaunchConfiguration('start_delay_s'),
                                                 value_type=float),
                 'trajectory_topic': sun_topic, 'stow_azimuth_rad': sun_stow_azimuth}]),
        Node(package='solartrack_supervisor', executable='supervisor', name='supervisor',
             condition=IfCondition(supervised), parameters=[params_file, {
                 'use_sim_time': lockstep,
                 'sun_trajectory_topic': '/solartrack/sun_trajectory',
                 'supervisor.joint_states_timeout_s': ParameterValue(PythonExpression([
                     "5.0 if '", mode, "' == 'lockstep' else 0.5"]), value_type=float)}]),
        OpaqueFunction(function=_controller, args=[params_file, lockstep, consumers]),
        # The plant ends the run (duration_s): the launch shuts the graph down with it.
        Node(package='solartrack_sim', executable='plant', name='plant', on_exit=Shutdown(),
             condition=IfCondition(simulated), parameters=[params_file, {
                 'mode': mode, 'case': LaunchConfiguration('case'), 'duration_s': duration,
                 'min_subscribers.joint_states': js_consumers,
                 'min_subscribers.ground_truth': consumers,
                 'min_subscribers.energy': consumers,
                 'wait_for.joint_states': js_names, 'wait_for.ground_truth': 'metrics',
                 'wait_for.energy': 'metrics'}]),
        # The board in the plant's place: the same topics, the same controller.
        Node(package='solartrack_sim', executable='stm32_bridge', name='stm32_bridge',
             on_exit=Shutdown(), condition=UnlessCondition(simulated), parameters=[{
                 'mode': mode, 'port': LaunchConfiguration('port'), 'duration_s': duration,
                 'min_subscribers.joint_states': js_consumers,
                 'min_subscribers.energy': consumers,
                 'wait_for.joint_states': js_names, 'wait_for.energy': 'metrics'}]),
    ])
