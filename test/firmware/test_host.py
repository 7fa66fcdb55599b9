"""
Run the firmware's host tests: protocol.c and watchdog.c against docs/protocol_vectors.json.

ctest runs four C programs built with AddressSanitizer and UndefinedBehaviorSanitizer:
test_protocol (CRC, COBS, every frame both ways, every bad frame with its reason, the mixed
stream), test_watchdog (every scenario event by event), test_app (the vectors' board frames
byte for byte from the application, the scenarios as wire frames) and test_fuzz (millions of
random, truncated, bit-flipped and spliced bytes against a reference classifier). The C
vectors header is generated from the JSON file at build time.
"""

import os
import re
import subprocess
import sys
import time

from firmware_harness import FIRMWARE_DIR, REPO_ROOT, run

SUITES = ('protocol', 'watchdog', 'app', 'fuzz')
_SUMMARY = re.compile(r'(test_\w+): (\d+) cases, (\d+) checks, (\d+) failures')


def test_ctest_passes(host_build):
    start = time.monotonic()
    result = run(['ctest', '--test-dir', host_build, '--output-on-failure', '-V'])
    elapsed = time.monotonic() - start
    summaries = {m.group(1): (int(m.group(2)), int(m.group(3)), int(m.group(4)))
                 for m in _SUMMARY.finditer(result.stdout)}
    assert set(summaries) == {f'test_{name}' for name in SUITES}, result.stdout
    assert all(failures == 0 for _, _, failures in summaries.values())
    fuzz = re.search(r'fuzz: seed \d+, (\d+) bytes, (\d+) frames ended: (\d+) accepted',
                     result.stdout)
    assert fuzz, result.stdout
    assert int(fuzz.group(1)) >= 1_000_000
    cases = sum(c for c, _, _ in summaries.values())
    checks = sum(k for _, k, _ in summaries.values())
    print(f'\nfirmware host tests: {cases} cases, {checks} checks in {elapsed:.2f} s; '
          f'{fuzz.group(0)}')


def test_vectors_header_rejects_unknown_keys(tmp_path):
    """The generator refuses a vector it cannot express in C instead of dropping it."""
    import json
    with open(os.path.join(REPO_ROOT, 'docs', 'protocol_vectors.json'), encoding='utf-8') as f:
        vectors = json.load(f)
    vectors['watchdog'][0]['events'][0]['brownout'] = True
    source = tmp_path / 'vectors.json'
    source.write_text(json.dumps(vectors), encoding='utf-8')
    result = subprocess.run([sys.executable, os.path.join(FIRMWARE_DIR, 'tools', 'gen_vectors.py'),
                             str(source), str(tmp_path / 'vectors.h')],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert 'brownout' in result.stderr
