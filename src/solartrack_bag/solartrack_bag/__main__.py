"""
``python -m solartrack_bag info BAG...``: what a bag holds, like ``ros2 bag info``, without ROS.

A BAG may be a folder of bags (every bag under it). ``solartrack bag info`` is this command.
Exit codes: 0 all bags read, 1 some bag could not be read (a one-line error names it; the other
bags are still shown), 2 bad arguments.
"""

import argparse
import datetime
import json
import sys
import warnings

from solartrack_bag.errors import BagError
from solartrack_bag.reader import bag_info, find_bags


def _utc(t_ns):
    return datetime.datetime.fromtimestamp(t_ns / 1e9, datetime.timezone.utc).isoformat()


def _describe(info):
    lines = [f'bag:       {info.path}', f'files:     {", ".join(str(f) for f in info.files)}',
             f'writer:    {info.library}', f'messages:  {info.message_count}']
    if info.start_ns is not None:
        lines.append(f'start:     {_utc(info.start_ns)}')
        lines.append(f'duration:  {(info.end_ns - info.start_ns) / 1e9:.3f} s')
    if info.truncated:
        lines.append('truncated: yes (read up to the last complete chunk)')
    lines.append('topics:')
    width = max((len(name) for name in info.topics), default=0)
    for name, topic in sorted(info.topics.items()):
        lines.append(f'  {name:<{width}}  {topic.msgtype}  {topic.message_count} msgs')
    if info.run_metadata:
        lines.append('run:')
        for key, value in info.run_metadata.items():
            lines.append(f'  {key}: {json.dumps(value)}')
    if info.topics:
        lines.append('qos and type hash:')
        for name, topic in sorted(info.topics.items()):
            qos = ', '.join(
                f'{q.reliability}/{q.durability}'
                + (f'/{q.history} {q.depth}' if q.history != 'unknown' else '')
                for q in topic.offered_qos_profiles)
            lines.append(f'  {name:<{width}}  {qos}  {topic.type_description_hash or ""}'
                         .rstrip())
    return '\n'.join(lines)


def info_main(paths, prog='python -m solartrack_bag info'):
    """
    Print what each bag holds (folders: every bag under them); return the exit code.

    Parameters
    ----------
    paths : list of str
        Bag directories, ``.mcap`` files or folders of bags.
    prog : str
        Name in the error lines.

    Returns
    -------
    int
        0 when every bag was read, 1 otherwise.

    """
    status = 0
    shown = 0
    for path in paths:
        try:
            bags = find_bags(path)
        except BagError as error:
            print(f'{prog}: error: {error}', file=sys.stderr)
            status = 1
            continue
        for bag in bags:
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter('always')
                    info = bag_info(bag)
            except BagError as error:
                print(f'{prog}: error: {error}', file=sys.stderr)
                status = 1
                continue
            for warning in caught:
                print(f'{prog}: warning: {warning.message}', file=sys.stderr)
            if shown:
                print()
            print(_describe(info))
            shown += 1
    return status


def main(argv=None):
    """
    Run the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code.

    """
    parser = argparse.ArgumentParser(prog='python -m solartrack_bag',
                                     description='Inspect rosbag2 MCAP bags without ROS.')
    commands = parser.add_subparsers(dest='command', required=True)
    info_parser = commands.add_parser('info', help='topics, counts, times and run metadata')
    info_parser.add_argument('bags', nargs='+',
                             help='bag directories, .mcap files or folders of bags')
    args = parser.parse_args(argv)
    return info_main(args.bags)


if __name__ == '__main__':
    sys.exit(main())
