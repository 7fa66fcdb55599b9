"""
An operator who asks too early: ``python early_request.py MODE [--again-while TEXT]``.

Waits for the supervisor's ~/set_mode service, calls it with MODE as soon as it is there
(again every 0.1 s while the answer contains TEXT), and prints ``accepted=<bool>
message=<text>`` of the last answer (exit 0), or exits 1 without an answer.
"""

import argparse
import sys
import time

import rclpy
from solartrack_msgs.srv import SetMode


def main():
    """Make the request."""
    parser = argparse.ArgumentParser()
    parser.add_argument('mode')
    parser.add_argument('--timeout', type=float, default=60.0)
    parser.add_argument('--again-while', default=None)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('early_operator')
    client = node.create_client(SetMode, '/supervisor/set_mode')
    deadline = time.monotonic() + args.timeout
    while not client.wait_for_service(timeout_sec=0.05):
        if time.monotonic() > deadline:
            return 1
    while True:
        future = client.call_async(SetMode.Request(mode=args.mode))
        rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
        reply = future.result()
        if reply is None:
            return 1
        if not args.again_while or args.again_while not in reply.message:
            break
        if time.monotonic() > deadline:
            return 1
        time.sleep(0.1)
    print(f'accepted={reply.accepted} message={reply.message}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
