"""Topics and message types of the solartrack graph and its bags (docs/design.md, "Topics")."""

from solartrack_bag.qos import QOS_DEFAULT, QOS_LATCHED

#: Joint names of ``/joint_states``, axis order 0 = azimuth, 1 = elevation.
JOINT_NAMES = ('azimuth_joint', 'elevation_joint')

SUN_REFERENCE = '/solartrack/sun_reference'
#: The joint reference's Hermite knots ahead of time (latched), docs/graph.md "Reference".
REFERENCE_TRAJECTORY = '/solartrack/reference_trajectory'
CLOCK = '/clock'
JOINT_STATES = '/joint_states'
EFFORT_COMMANDS = '/effort_controller/commands'
CONTROLLER_STATE = '/solartrack/controller_state'
ENERGY = '/solartrack/energy'
METRICS = '/solartrack/metrics'
METRICS_SETTLED = '/solartrack/metrics_settled'   # the same, after the start-up transient
GROUND_TRUTH = '/solartrack/sim/ground_truth'
DIAGNOSTICS = '/diagnostics'
#: The supervisor's active mode, one message per transition (latched), docs/operations.md.
SUPERVISOR_MODE = '/solartrack/supervisor/mode'
#: Wind speed samples (an anemometer, or the plant's wind model in simulation).
WIND_SPEED = '/solartrack/wind_speed'
#: ``solartrack replay``'s new commands, beside the recorded EFFORT_COMMANDS
#: (std_msgs/msg/Float64MultiArray, one per recorded measurement).
REPLAY_COMMANDS = '/solartrack/replay/effort_controller/commands'

#: Topic -> message type, as in the design contract.
TOPIC_TYPES = {
    SUN_REFERENCE: 'solartrack_msgs/msg/SunReference',
    JOINT_STATES: 'sensor_msgs/msg/JointState',
    EFFORT_COMMANDS: 'std_msgs/msg/Float64MultiArray',
    CONTROLLER_STATE: 'solartrack_msgs/msg/ControllerState',
    ENERGY: 'solartrack_msgs/msg/Energy',
    METRICS: 'solartrack_msgs/msg/TrackingMetrics',
    METRICS_SETTLED: 'solartrack_msgs/msg/TrackingMetrics',
    GROUND_TRUTH: 'sensor_msgs/msg/JointState',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}

#: Every topic of the live graph: the above, the latched reference trajectory, /clock and
#: the supervisor's topics.
GRAPH_TYPES = dict(TOPIC_TYPES, **{
    REFERENCE_TRAJECTORY: 'trajectory_msgs/msg/JointTrajectory',
    CLOCK: 'rosgraph_msgs/msg/Clock',
    SUPERVISOR_MODE: 'solartrack_msgs/msg/SupervisorMode',
    WIND_SPEED: 'solartrack_msgs/msg/WindSpeed',
})

#: Topic -> QoS offered by its publisher, as recorded in bags.
TOPIC_QOS = dict.fromkeys(GRAPH_TYPES, QOS_DEFAULT)
TOPIC_QOS[REFERENCE_TRAJECTORY] = QOS_LATCHED
TOPIC_QOS[SUPERVISOR_MODE] = QOS_LATCHED

#: The graph's topics a recording holds by default (``/clock`` is left out, as ``ros2 bag
#: record`` users do: a player regenerates it from the bag's time with ``--clock``).
GRAPH_TOPICS = (SUN_REFERENCE, REFERENCE_TRAJECTORY, JOINT_STATES, EFFORT_COMMANDS,
                CONTROLLER_STATE, ENERGY, METRICS, METRICS_SETTLED, GROUND_TRUTH, DIAGNOSTICS,
                SUPERVISOR_MODE, WIND_SPEED)
