"""
The node runtime's two shared endings: a loop thread that fails, and a node's shutdown.

solartrack_node.spin.start_loop_thread runs the plant's 1 kHz loop and the STM32 bridge's
serial thread; solartrack_node.spin.shut_down ends every node of ``run`` and of the
container. Fake nodes stand in for rclpy's: the helpers use only ``get_logger()`` and the
node's own attributes.
"""

import pytest

pytest.importorskip('rclpy')
from solartrack_node import spin  # noqa: E402


class Logger:
    def __init__(self):
        self.lines = []

    def fatal(self, text):
        self.lines.append(('fatal', text))

    def error(self, text):
        self.lines.append(('error', text))


class FakeNode:
    def __init__(self, exit_code=None, fail_shutdown=False):
        self.logger = Logger()
        self.finished = False
        self.shut = False
        self.fail_shutdown = fail_shutdown
        if exit_code is not None:
            self.exit_code = exit_code

    def get_logger(self):
        return self.logger

    def shutdown(self):
        self.shut = True
        if self.fail_shutdown:
            raise RuntimeError('the port would not close')


def test_a_failing_loop_thread_stops_the_node_with_status_1_and_its_traceback():
    node = FakeNode()

    def loop():
        raise ZeroDivisionError('tick 17')

    spin.start_loop_thread(node, loop, 'test-loop', 'the test loop').join(5.0)
    assert node.finished and node.exit_code == 1
    [(level, text)] = node.logger.lines
    assert level == 'fatal' and text.startswith('the test loop failed, stopping:')
    assert 'ZeroDivisionError: tick 17' in text and 'Traceback' in text


def test_a_loop_thread_that_ends_leaves_the_node_alone():
    node = FakeNode()
    thread = spin.start_loop_thread(node, lambda: None, 'test-loop', 'the test loop')
    thread.join(5.0)
    assert thread.daemon and thread.name == 'test-loop'
    assert not node.finished and not hasattr(node, 'exit_code') and node.logger.lines == []


@pytest.mark.parametrize('status, exit_code, fail, expected', [
    (0, None, False, 0),      # a clean end
    (0, 3, False, 3),         # the node's own exit code
    (0, 3, True, 1),          # shutdown() raised: 1, logged
    (1, 3, False, 1),         # an earlier error in a callback wins
    (2, None, True, 2),
])
def test_shut_down_calls_shutdown_and_gives_the_first_failure(status, exit_code, fail, expected):
    node = FakeNode(exit_code, fail)
    assert spin.shut_down(node, status) == expected
    assert node.shut
    errors = [text for level, text in node.logger.lines if level == 'error']
    assert bool(errors) == fail
    if fail:
        assert 'RuntimeError: the port would not close' in errors[0]


def test_shut_down_of_a_node_without_shutdown():
    class Bare:
        exit_code = 0
    assert spin.shut_down(Bare(), 0) == 0
