"""
A pytest plugin that lists every skip reason a run met, and fails a strict run on any unlisted one.

A skipped test is a promise not checked. Every run's summary ends with the skip reasons it met
(``solartrack skips: ...``), counted. With ``SOLARTRACK_STRICT_SKIPS=1`` (.ci/run sets it) the
run fails if any skip reason matches none of the ``ALLOWED`` patterns below, each with why it
may be skipped in CI. Skips at collection (``pytest.importorskip`` at module level) count too.
test/conftest.py registers the plugin; test/infra/test_skip_policy.py checks it with pytester.
"""

import os
import re

import pytest

STRICT_ENV = 'SOLARTRACK_STRICT_SKIPS'

#: (pattern searched in the skip reason, why CI may skip it). CI (.ci/run) has every tool the
#: suite needs (the firmware tools, strace, ../shared/ros2-cli), so nothing is allowed today;
#: add a pattern here only with the reason CI cannot run the test.
ALLOWED = []


class SkipPolicy:
    """Collect skip reasons from test and collection reports; judge them at the end."""

    def __init__(self, allowed=None, strict=None):
        self.allowed = [(re.compile(p), why) for p, why in (ALLOWED if allowed is None
                                                            else allowed)]
        self.strict = (os.environ.get(STRICT_ENV) == '1') if strict is None else strict
        self.reasons = {}

    def record(self, report):
        if not report.skipped or hasattr(report, 'wasxfail'):
            return
        longrepr = report.longrepr
        if isinstance(longrepr, tuple) and len(longrepr) == 3:
            reason = str(longrepr[2])
        else:
            reason = str(longrepr)
        reason = reason.removeprefix('Skipped: ')
        self.reasons.setdefault(reason, []).append(report.nodeid)

    def pytest_runtest_logreport(self, report):
        self.record(report)

    def pytest_collectreport(self, report):
        self.record(report)

    def unlisted(self):
        return {reason: ids for reason, ids in self.reasons.items()
                if not any(pattern.search(reason) for pattern, _ in self.allowed)}

    @pytest.hookimpl(tryfirst=True)
    def pytest_sessionfinish(self, session, exitstatus):
        if hasattr(session.config, 'workerinput'):
            return      # an xdist worker: its reports reach the controller, which judges
        if self.strict and self.unlisted() and exitstatus in (0, 5):
            session.exitstatus = pytest.ExitCode.TESTS_FAILED

    def pytest_terminal_summary(self, terminalreporter):
        if hasattr(terminalreporter.config, 'workerinput') or not self.reasons:
            return
        unlisted = self.unlisted()
        terminalreporter.section('solartrack skips')
        for reason, ids in sorted(self.reasons.items()):
            mark = 'NOT ALLOWED' if reason in unlisted else 'allowed'
            terminalreporter.line(f'{len(ids):4d} x {mark}: {reason} (e.g. {ids[0]})')
        if unlisted and self.strict:
            terminalreporter.line(
                f'{STRICT_ENV}=1: {len(unlisted)} skip reason(s) not on the allow-list of '
                'test/skip_policy.py; the run fails', red=True)
