"""
Inspect and repair bags: solartrack bag info BAG..., solartrack bag recover BAG.

info prints what ros2 bag info prints (files, messages, start, duration, each topic's type,
count, QoS and type hash) and the run's metadata, for bag directories, .mcap files and
folders of bags (every bag under them). recover copies every readable message of a bag left
by a killed recorder (each complete chunk) into a complete bag that ros2 bag play accepts;
the original is left untouched.

Typical uses:
  solartrack bag info runs/live
  solartrack bag info runs/day            (a folder of bags)
  solartrack bag recover runs/killed -o runs/killed_recovered

"""

import sys
import warnings

from solartrack_cli.errors import ArgumentError


def add_arguments(parser):
    """Add the ``info`` and ``recover`` subcommands."""
    commands = parser.add_subparsers(dest='bag_command', metavar='{info,recover}',
                                     required=True)
    info = commands.add_parser('info', help='topics, counts, times, QoS and run metadata')
    info.add_argument('bags', nargs='+', metavar='BAG',
                      help='bag directories, .mcap files or folders of bags')
    recover = commands.add_parser('recover', help='make a killed recording a complete bag')
    recover.add_argument('bag', metavar='BAG', help='bag directory or .mcap file')
    recover.add_argument('-o', '--output', metavar='DIR',
                         help='new bag directory (default BAG_recovered)')


def run(args):
    """Run ``solartrack bag``; return the exit status."""
    from solartrack_bag import recover_bag
    from solartrack_bag.errors import BagError
    if args.bag_command == 'recover':
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            try:
                info = recover_bag(args.bag, args.output)
            except BagError as error:
                raise ArgumentError('BAG', str(error)) from None
        for warning in caught:
            print(f'solartrack bag recover: warning: {warning.message}', file=sys.stderr)
        print(f'recovered {info.message_count} messages into {info.path}')
        return 0
    from solartrack_bag.__main__ import info_main
    return info_main(args.bags, prog='solartrack bag info')
