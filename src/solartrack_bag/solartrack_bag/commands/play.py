"""
Play bags back into the graph, as ros2 bag play does.

Runs the player node (solartrack_bag.nodes.player) in this process: every (or each --topics)
topic published serialized with its recorded QoS and timing, scaled by --rate; --clock
publishes /clock from the bag's time so nodes with use_sim_time follow it. Plays bags of
solartrack record, solartrack up --record, solartrack simulate and ros2 bag record (MCAP, and
sqlite3 through rosbags), split bags, and truncated ones to their last complete chunk. A
folder of bags plays each bag under it in turn (sorted by path). While it plays:
  ros2 service call /player/pause std_srvs/srv/Trigger       (also resume, toggle_paused,
  ros2 service call /player/play_next std_srvs/srv/Trigger    play_next, is_paused)
  ros2 param set /player rate 0.5

Typical uses:
  solartrack play runs/live
  solartrack play runs/live --rate 10 --topics /joint_states /solartrack/reference_trajectory
  solartrack play runs/live --clock --remap /joint_states:=/replayed/joint_states --loop

"""

from solartrack_cli.errors import ArgumentError


def add_arguments(parser):
    """Add the options of ``solartrack play``."""
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bag directory, .mcap file, or a folder of bags')
    parser.add_argument('-r', '--rate', type=float, default=1.0, help='speed factor (1.0)')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='start this many seconds into the bag')
    parser.add_argument('-l', '--loop', action='store_true', help='play again at the end')
    parser.add_argument('--topics', nargs='+', default=[], metavar='TOPIC',
                        help='only these topics')
    parser.add_argument('--remap', nargs='+', default=[], metavar='OLD:=NEW',
                        help='rename topics')
    parser.add_argument('--clock', nargs='?', type=float, const=40.0, default=None,
                        metavar='HZ', help='publish /clock from the bag time (default 40 Hz)')
    parser.add_argument('--read-ahead', type=int, default=1000, metavar='N',
                        help='messages read ahead of their time (1000)')
    parser.add_argument('--delay', type=float, default=0.0, metavar='S',
                        help='wait this long before playing')
    parser.add_argument('--start-paused', action='store_true',
                        help='start paused (resume or play_next through the services)')
    parser.add_argument('--wait-for-subscribers', type=int, default=0, metavar='N',
                        help='before playing, wait until every topic has N subscribers '
                             '(at most 10 s)')
    parser.add_argument('--node-name', default='player', help='node name (default player)')


def run(args):
    """Run ``solartrack play``; return the exit status."""
    from solartrack_bag import find_bags
    from solartrack_bag.errors import BagError
    from solartrack_bag.nodes.player import parse_remap, PlayerNode
    from solartrack_node.spin import run_with_parameters
    if not 0.001 <= args.rate <= 1000.0:
        raise ArgumentError('--rate', f'must be in [0.001, 1000], got {args.rate}')
    if args.clock is not None and not 0.1 <= args.clock <= 10000.0:
        raise ArgumentError('--clock', f'must be in [0.1, 10000] Hz, got {args.clock}')
    if not args.start_offset >= 0.0:
        raise ArgumentError('--start-offset', f'must be >= 0, got {args.start_offset}')
    if args.read_ahead < 1:
        raise ArgumentError('--read-ahead', f'must be >= 1, got {args.read_ahead}')
    try:
        parse_remap(args.remap)
    except ValueError as error:
        raise ArgumentError('--remap', str(error)) from None
    bags = []
    for path in args.bags:
        try:
            bags.extend(find_bags(path))
        except BagError as error:
            raise ArgumentError('BAG', str(error)) from None
    status = 0
    for bag in bags:
        parameters = {'bag': str(bag), 'rate': float(args.rate),
                      'start_offset_s': float(args.start_offset), 'loop': bool(args.loop),
                      'clock': args.clock is not None,
                      'clock_hz': float(args.clock or 40.0), 'read_ahead': int(args.read_ahead),
                      'delay_s': float(args.delay), 'start_paused': bool(args.start_paused),
                      'wait_for_subscribers': int(args.wait_for_subscribers)}
        if args.topics:
            parameters['topics'] = list(args.topics)
        if args.remap:
            parameters['remap'] = list(args.remap)
        status = run_with_parameters(PlayerNode, args.node_name, parameters,
                                     executable='solartrack play') or status
        if status:
            break
    return status
