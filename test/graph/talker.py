"""
A test publisher: ``python talker.py TOPIC N HZ [--size BYTES] [--point]``.

Publishes N std_msgs/String messages "0", "1", ... (each followed by a space and random hex
digits up to --size bytes, so that compression cannot shrink them much)
at HZ, reliable keep-all, after a subscriber has matched; waits for their acknowledgements at
the end. With --point it also publishes geometry_msgs/Point on TOPIC/point (a type a test can
hide from a recorder).
"""

import argparse
import secrets
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String


def main():
    """Publish the messages."""
    parser = argparse.ArgumentParser()
    parser.add_argument('topic')
    parser.add_argument('n', type=int)
    parser.add_argument('hz', type=float)
    parser.add_argument('--size', type=int, default=0)
    parser.add_argument('--point', action='store_true')
    parser.add_argument('--no-wait', action='store_true', help='do not wait for the acks')
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node('talker')
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(String, args.topic, qos)
    point = None
    if args.point:
        from geometry_msgs.msg import Point
        point = node.create_publisher(Point, args.topic + '/point', qos)
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert pub.get_subscription_count() >= 1, 'no subscriber'
    t0 = time.monotonic()
    for i in range(args.n):
        delay = t0 + i / args.hz - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        text = str(i)
        if args.size > len(text) + 1:
            text += ' ' + secrets.token_hex(args.size)[:args.size - len(text) - 1]
        pub.publish(String(data=text))
        if point is not None:
            from geometry_msgs.msg import Point
            point.publish(Point(x=float(i)))
    if not args.no_wait:
        assert pub.wait_for_all_acked(Duration(seconds=10))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
