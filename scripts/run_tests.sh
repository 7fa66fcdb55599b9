#!/usr/bin/env bash
# Run the whole test suite in the workspace venv (`make test`; lint is test/infra/test_lint.py).
# Extra arguments go to pytest. DDS is confined to the loopback interface for every process.
set -uo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv=${SOLARTRACK_VENV:-$root/.venv}
cd "$root" || exit 1

if [[ ! -x $venv/bin/python ]]; then
  echo "run_tests: no venv at $venv; run 'make setup' first" >&2
  exit 1
fi

# Loopback-only DDS; the tests' ros_env fixture also gives every test its own ROS_DOMAIN_ID.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-10}
unset ROS_LOCALHOST_ONLY ROS_STATIC_PEERS ROS_DISCOVERY_SERVER
export ROS_PYTHON_CHECK_FIELDS=1

# pytest-xdist spreads the tests over the cores: one worker more than there are cores (at most
# 4; SOLARTRACK_TEST_WORKERS=0 runs them in this process), since a graph test waits for its
# nodes' discovery part of the time (measured on 2 cores, the eight graph-equivalence tests:
# 111 s with 2 workers at 74 % CPU, 85 s with 3 at 96 %). The ROS fixtures lock their domain
# ids across processes, so workers never share a domain.
cores=$(nproc 2>/dev/null || echo 1)
workers=${SOLARTRACK_TEST_WORKERS:-$(( cores + 1 < 4 ? cores + 1 : 4 ))}
# Tests marked `solo` measure wall-clock timing (a realtime 1 kHz graph): they run alone,
# after the parallel part, so no other test competes for the two cores.
"$venv/bin/python" -m pytest -n "$workers" --dist loadgroup -m 'not solo' --durations=20 "$@"
status=$?
if [[ $status -eq 5 ]]; then
  # pytest's "no tests were collected": a broken collection, never a pass.
  echo "run_tests: pytest collected no tests (exit status 5); treating it as a failure" >&2
  exit 1
fi
"$venv/bin/python" -m pytest -m solo "$@"
solo=$?
if [[ $solo -ne 0 && $solo -ne 5 ]]; then
  exit $solo
fi
exit $status
