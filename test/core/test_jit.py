"""
solartrack_core.jit: kernels as numba's machine code or as plain Python (lean nodes).

The lean nodes (solartrack_node.entry.LEAN_NODES) must never import numba or scipy, and their
plain-Python kernels must give the numba kernels' numbers. The graph tests compare the lean
metrics node and sun reference with the engine bit for bit (test/graph/
test_graph_equivalence.py); here each lean node's import closure, and a sample of kernels
against their numba twins (issue 18, lean processes).
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from solartrack_node import entry

LEAN_PROBE = """
import json, sys
from solartrack_core import jit
jit.use_python()
import importlib
importlib.import_module(sys.argv[1])
heavy = sorted({m.split('.')[0] for m in sys.modules} & {'numba', 'llvmlite', 'scipy'})
rss = int(open('/proc/self/status').read().split('VmRSS:')[1].split()[0]) / 1024
print(json.dumps({'heavy': heavy, 'rss_mb': rss}))
"""


@pytest.mark.parametrize('name', sorted(entry.LEAN_NODES))
def test_a_lean_node_imports_neither_numba_nor_scipy(name):
    module = entry.NODES[name].partition(':')[0]
    result = subprocess.run([sys.executable, '-c', LEAN_PROBE, module], capture_output=True,
                            text=True, timeout=120, check=True)
    probe = json.loads(result.stdout.strip().splitlines()[-1])
    assert probe['heavy'] == [], f'{name} imports {probe["heavy"]}'
    assert probe['rss_mb'] < 100.0, probe       # 60-62 MB measured; numba alone is 94


def test_the_lean_nodes_are_nodes_and_the_loop_nodes_are_not_lean():
    assert entry.LEAN_NODES <= set(entry.NODES)
    assert not entry.LEAN_NODES & {'plant', 'controller', 'stm32_bridge'}


def test_use_python_after_a_numba_kernel_is_refused():
    probe = ('from solartrack_core import jit\nfrom solartrack_ephemeris import geometry\n'
             'try:\n    jit.use_python()\nexcept RuntimeError as e:\n    print(e)\n')
    result = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                            timeout=120, check=True)
    assert 'must come before the first kernel' in result.stdout


PYTHON_KERNELS = """
import json, sys
import numpy as np
from solartrack_core import jit
if sys.argv[1] == 'python':
    jit.use_python()
from solartrack_ephemeris import geometry, kernel, layout, paper
t = paper.paper_reference_table(start_h=8.0, end_h=9.0)
rng = np.random.default_rng(7)
out = [t.params.tolist(), t.coeffs.ravel().tolist()]
ref = np.empty(layout.N_OUT)
sun = np.empty(layout.N_SUN_OUT)
for ts in rng.uniform(-10.0, 3700.0, 200):
    kernel.reference_eval_kernel(t.params, t.coeffs, float(ts), ref)
    kernel.sun_eval_kernel(t.params, t.coeffs, float(ts), sun)
    out.append(ref.tolist() + sun.tolist())
angles = rng.uniform(-3.0, 3.0, (200, 4))
out.append([geometry.pointing_error_kernel(*a) for a in angles])
print(json.dumps(out))
"""


def test_plain_python_kernels_give_numbas_numbers():
    runs = {}
    for mode in ('numba', 'python'):
        result = subprocess.run([sys.executable, '-c', PYTHON_KERNELS, mode],
                                capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr[-2000:]
        rows = json.loads(result.stdout.strip().splitlines()[-1])
        runs[mode + '_table'] = np.array(rows[0] + rows[1])
        runs[mode] = np.array(rows[2:-1])
        runs[mode + '_pe'] = np.array(rows[-1])
    # The table the lean sun reference builds is the engine's, and so are its evaluations.
    np.testing.assert_array_equal(runs['python_table'], runs['numba_table'])
    assert np.isfinite(runs['numba']).any()
    np.testing.assert_array_equal(runs['python'], runs['numba'])
    worst = np.max(np.abs(runs['python_pe'] - runs['numba_pe']))
    # acos near 0 and pi: libm and LLVM agree here to the bit as well.
    assert worst == 0.0 or worst < 1e-15 * math.pi, worst
