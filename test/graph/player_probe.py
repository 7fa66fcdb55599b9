"""
A test subscriber for the player: ``python player_probe.py OUT.json [options]``.

Subscribes (reliable keep-all) to each ``--topic NAME=pkg/msg/Type``, records every message's
receive time (monotonic) and payload, and writes them to OUT.json as
``{topic: [[t_s, payload_hex], ...], "services": [...]}`` when ``--count`` messages arrived
in total or ``--timeout`` passed. ``--steps`` drives the player's services on the way:
a comma-separated list of ``wait:S`` (sleep S s while receiving), ``call:NAME`` (a
std_srvs/Trigger service of /player; its answer is recorded), ``count`` (record the number
of messages so far).
"""

import argparse
import importlib
import json
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger


def main():
    """Subscribe, drive the services, write what arrived."""
    parser = argparse.ArgumentParser()
    parser.add_argument('out')
    parser.add_argument('--topic', action='append', default=[])
    parser.add_argument('--latched', action='append', default=[])
    parser.add_argument('--count', type=int, default=0)
    parser.add_argument('--timeout', type=float, default=30.0)
    parser.add_argument('--steps', default='')
    parser.add_argument('--player', default='/player')
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('player_probe')
    got = {}
    total = [0]

    def subscribe(spec, latched):
        name, msgtype = spec.split('=')
        package, _, type_name = msgtype.split('/')
        cls = getattr(importlib.import_module(f'{package}.msg'), type_name)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                         else DurabilityPolicy.VOLATILE)
        got[name] = []

        def on_message(data):
            got[name].append([time.monotonic(), bytes(data).hex()])
            total[0] += 1
        node.create_subscription(cls, name, on_message, qos, raw=True)

    for spec in args.topic:
        subscribe(spec, False)
    for spec in args.latched:
        subscribe(spec, True)
    services = []

    def spin_for(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.01)

    deadline = time.monotonic() + args.timeout
    for step in filter(None, args.steps.split(',')):
        kind, _, value = step.partition(':')
        if kind == 'wait':
            spin_for(float(value))
        elif kind == 'count':
            services.append(['count', total[0]])
        elif kind == 'call':
            client = node.create_client(Trigger, f'{args.player}/{value}')
            assert client.wait_for_service(timeout_sec=20.0), value
            future = client.call_async(Trigger.Request())
            while not future.done():
                rclpy.spin_once(node, timeout_sec=0.01)
            services.append([value, future.result().success, future.result().message])
    while time.monotonic() < deadline and (not args.count or total[0] < args.count):
        rclpy.spin_once(node, timeout_sec=0.01)
    with open(args.out, 'w', encoding='utf-8') as handle:
        json.dump({'topics': got, 'services': services}, handle)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
