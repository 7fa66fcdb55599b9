"""
Provide the fixtures of the firmware tests: the host build, the QEMU image, a booted board.

Helpers (tool checks, build locks, frame encoding and decoding) are in firmware_harness.py.
"""

import importlib
import os
import subprocess
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
harness = importlib.import_module('firmware_harness')


@pytest.fixture(scope='session')
def host_build():
    """
    Build the host tests and the plant library (CMake, gcc) and return the build directory.

    Returns
    -------
    str
        firmware/build/pytest-host, holding test_* and libsolartrack_plant.so.

    """
    harness.require_tools('gcc', 'cmake', 'ctest')
    build = os.path.join(harness.BUILD_DIR, 'pytest-host')
    with harness.build_lock('pytest-host'):
        harness.run(['cmake', '-S', os.path.join(harness.FIRMWARE_DIR, 'test'), '-B', build,
                     f'-DPython3_EXECUTABLE={sys.executable}'])
        harness.run(['cmake', '--build', build, '-j2'])
    return build


@pytest.fixture(scope='session')
def qemu_elf():
    """
    Build the QEMU image and return its path.

    Returns
    -------
    str
        firmware/build/pytest/qemu/solartrack.elf.

    """
    harness.require_tools(harness.qemu_board.ARM_GCC, harness.qemu_board.QEMU, 'make')
    build = os.path.join(harness.BUILD_DIR, 'pytest')
    with harness.build_lock('pytest'):
        try:
            return harness.qemu_board.build_image(build)
        except subprocess.CalledProcessError as error:
            pytest.fail(f'QEMU image build failed:\n{error.stdout}\n{error.stderr}')


@pytest.fixture(scope='session')
def qemu_lockstep_elf():
    """
    Build the QEMU lockstep image (``make qemu-lockstep``) and return its path.

    Returns
    -------
    str
        firmware/build/pytest/qemu-lockstep/solartrack.elf.

    """
    harness.require_tools(harness.qemu_board.ARM_GCC, harness.qemu_board.QEMU, 'make')
    build = os.path.join(harness.BUILD_DIR, 'pytest')
    with harness.build_lock('pytest'):
        try:
            return harness.qemu_board.build_image(build, target='qemu-lockstep')
        except subprocess.CalledProcessError as error:
            pytest.fail(f'QEMU lockstep image build failed:\n{error.stdout}\n{error.stderr}')


@pytest.fixture
def qemu_pty(qemu_elf):
    """
    Boot the QEMU image and yield the raw file descriptor of its serial port.

    Yields
    ------
    int
        Non-blocking fd of the board's pty; QEMU is stopped and the fd closed afterwards.

    """
    with harness.qemu_board.boot(qemu_elf) as board:
        fd = harness.qemu_board.open_raw(board.pty)
        try:
            yield fd
        finally:
            os.close(fd)
