"""
Record topics into a rosbag2 MCAP bag, as ros2 bag record does.

Runs the recorder node (solartrack_bag.nodes.recorder) in this process until Ctrl-C or
SIGTERM, which finalise the bag (metadata.yaml, summary). Topics by name, by regular
expression (-e) or all (-a, hidden topics only with --include-hidden-topics), discovered while
running: a topic that appears later is recorded from then on, with its publishers' offered
QoS and type hash. Log times come from the node's clock (--use-sim-time: /clock), publish
times and publication sequence numbers from the middleware. A killed recorder leaves every
complete chunk readable: solartrack bag recover DIR.

Typical uses:
  solartrack record -a -o runs/live
  solartrack record /joint_states /effort_controller/commands -o runs/loop --max-bag-duration 60
  solartrack record -e '^/solartrack/' -x metrics -o runs/solartrack

"""

import datetime

from solartrack_cli.errors import ArgumentError


def add_arguments(parser):
    """Add the options of ``solartrack record``."""
    parser.add_argument('topics', nargs='*', metavar='TOPIC', help='topics to record')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic')
    parser.add_argument('-e', '--regex', default='', help='also every topic matching this')
    parser.add_argument('-x', '--exclude-regex', default='', help='never a topic matching this')
    parser.add_argument('--include-hidden-topics', action='store_true',
                        help='with -a or -e, hidden topics too')
    parser.add_argument('-o', '--output', metavar='DIR',
                        help='bag directory to create (default rosbag2_YYYY_MM_DD-HH_MM_SS)')
    parser.add_argument('-b', '--max-bag-size', type=int, default=0, metavar='BYTES',
                        help='split when a file reaches this size (0: never)')
    parser.add_argument('-d', '--max-bag-duration', type=float, default=0.0, metavar='S',
                        help='split when a file spans this many seconds (0: never)')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'), default='zstd',
                        help='chunk compression (default zstd)')
    parser.add_argument('--polling-interval', type=float, default=0.1, metavar='S',
                        help='how often the graph is searched for new topics (default 0.1)')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log times from /clock')
    parser.add_argument('--node-name', default='recorder', help='node name (default recorder)')


def run(args):
    """Run ``solartrack record``; return the exit status."""
    if not (args.topics or args.all or args.regex):
        raise ArgumentError('TOPIC', 'name topics, or use -a (all) or -e REGEX')
    if args.max_bag_size < 0:
        raise ArgumentError('--max-bag-size', f'must be >= 0, got {args.max_bag_size}')
    if not args.max_bag_duration >= 0.0:
        raise ArgumentError('--max-bag-duration', f'must be >= 0, got {args.max_bag_duration}')
    output = args.output or datetime.datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    from solartrack_bag.nodes.recorder import RecorderNode
    from solartrack_node.spin import run_with_parameters
    parameters = {
        'output': output, 'topics': list(args.topics), 'all': bool(args.all),
        'regex': args.regex, 'exclude_regex': args.exclude_regex,
        'include_hidden_topics': bool(args.include_hidden_topics),
        'compression': args.compression, 'max_bag_size': int(args.max_bag_size),
        'max_bag_duration_s': float(args.max_bag_duration),
        'topic_polling_interval_s': float(args.polling_interval),
        'use_sim_time': bool(args.use_sim_time)}
    if not args.topics:
        del parameters['topics']
    return run_with_parameters(RecorderNode, args.node_name, parameters,
                               executable='solartrack record')
