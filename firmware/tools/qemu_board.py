"""
Build and boot the firmware's QEMU image; hand its serial port (a pty) to the caller.

Standard library only, so that any test or tool can import it by path::

    spec = importlib.util.spec_from_file_location('qemu_board', 'firmware/tools/qemu_board.py')
    qemu_board = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(qemu_board)

    elf = qemu_board.build_image('/tmp/fw')             # make -C firmware qemu BUILD=/tmp/fw
    with qemu_board.boot(elf) as board:                 # qemu-system-arm -M netduinoplus2 ...
        fd = qemu_board.open_raw(board.pty)             # the board's USART1, raw mode
        ...

QEMU prints the pty it chose ("char device redirected to /dev/pts/N (label serial0)"); ``boot``
waits for that line, yields a :class:`Board`, and stops QEMU (SIGTERM, then SIGKILL) when the
block ends, whatever happens inside. Bytes the board sends before a reader opens the pty are
lost (QEMU's pty backend drops output while nobody is connected): the boot INFO may be gone by
the time the caller reads, so ask with INFO_REQUEST.

``boot(elf, serial='tcp')`` serves the port on a local TCP socket instead (``board.url`` is
``socket://127.0.0.1:PORT``, which pyserial's ``serial_for_url`` opens): QEMU waits for the
client before it starts the board, so the boot bytes are not lost, and a socket costs QEMU
less than a pty for the board's byte-at-a-time output (the QEMU build sends 72 bytes a
period, each a separate write).
"""

import contextlib
import dataclasses
import os
import re
import select
import shutil
import socket
import subprocess
import termios
import time
import tty

FIRMWARE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
QEMU = 'qemu-system-arm'
ARM_GCC = 'arm-none-eabi-gcc'
_PTY_LINE = re.compile(r'char device redirected to (\S+)')


class QemuBoardError(RuntimeError):
    """QEMU did not start, or did not say which pty it uses."""


@dataclasses.dataclass
class Board:
    """A running QEMU board: its serial port (a pty path or a socket URL) and the process."""

    pty: str            # /dev/pts/N, or None with serial='tcp'
    process: subprocess.Popen
    command: list
    url: str = None     # socket://127.0.0.1:PORT with serial='tcp'; the pty path otherwise


def missing_tools(names=(ARM_GCC, QEMU)):
    """Return the names of the tools that are not on PATH."""
    return [name for name in names if shutil.which(name) is None]


def build_image(build_dir, jobs=2, target='qemu', env=None, timeout_s=300):
    """
    Build a firmware image with the firmware's Makefile.

    Parameters
    ----------
    build_dir : str
        The Makefile's BUILD directory (created).
    jobs : int
        Parallel jobs for make.
    target : str
        ``'qemu'``, ``'qemu-lockstep'``, ``'nucleo'`` or ``'all'``.
    env : dict, optional
        Environment for make.
    timeout_s : float
        Time limit. [s]

    Returns
    -------
    str
        Path of build_dir/qemu/solartrack.elf (or of the Nucleo or the lockstep image).

    Raises
    ------
    subprocess.CalledProcessError
        If the build fails (its output is in the exception).

    """
    subprocess.run(['make', '-C', FIRMWARE_DIR, f'-j{jobs}', target, f'BUILD={build_dir}'],
                   check=True, capture_output=True, text=True, env=env, timeout=timeout_s)
    image = target if target in ('nucleo', 'qemu-lockstep') else 'qemu'
    return os.path.join(build_dir, image, 'solartrack.elf')


@contextlib.contextmanager
def boot(elf, timeout_s=10.0, extra_args=(), serial='pty'):
    """
    Boot the QEMU image and yield a :class:`Board`.

    Parameters
    ----------
    elf : str
        The QEMU image (build/qemu/solartrack.elf).
    timeout_s : float
        How long to wait for QEMU to name its pty (or open its socket). [s]
    extra_args : sequence of str
        More QEMU arguments.
    serial : {'pty', 'tcp'}
        The board's serial port: a pty (``board.pty``), or a local TCP server that QEMU
        starts the board behind once a client has connected (``board.url``).

    Yields
    ------
    Board
        The port and the process; QEMU is stopped when the block ends.

    Raises
    ------
    QemuBoardError
        If QEMU exits or names no pty within timeout_s.

    """
    if serial == 'pty':
        port_arg = 'pty'
    elif serial == 'tcp':
        port = free_tcp_port()
        port_arg = f'tcp:127.0.0.1:{port},server=on,wait=on'
    else:
        raise ValueError(f"serial={serial!r} must be 'pty' or 'tcp'")
    command = [QEMU, '-M', 'netduinoplus2', '-nographic', '-kernel', os.fspath(elf),
               '-serial', port_arg, '-monitor', 'none', *extra_args]
    process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT)
    try:
        if serial == 'pty':
            pty = _wait_for_pty(process, timeout_s)
            yield Board(pty=pty, process=process, command=command, url=pty)
        else:
            yield Board(pty=None, process=process, command=command,
                        url=f'socket://127.0.0.1:{port}')
    finally:
        stop(process)


def free_tcp_port():
    """Return a TCP port on 127.0.0.1 that nothing listens on (now)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def connect(url, timeout_s=10.0):
    """
    Connect to a board served with serial='tcp'; return a non-blocking socket.

    Parameters
    ----------
    url : str
        ``socket://127.0.0.1:PORT`` from :class:`Board`.
    timeout_s : float
        How long QEMU may take to listen. [s]

    Returns
    -------
    socket.socket
        Connected and non-blocking; its ``fileno()`` reads like the pty's fd.

    """
    host, port = url.removeprefix('socket://').rsplit(':', 1)
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            sock = socket.create_connection((host, int(port)), timeout=1.0)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)
    sock.setblocking(False)
    return sock


def _wait_for_pty(process, timeout_s):
    deadline = time.monotonic() + timeout_s
    seen = b''
    fd = process.stdout.fileno()
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.05)
        if ready:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            seen += chunk
            match = _PTY_LINE.search(seen.decode('utf-8', 'replace'))
            if match:
                return match.group(1)
        elif process.poll() is not None:
            break
    text = seen.decode('utf-8', 'replace').strip()
    message = f'QEMU named no pty within {timeout_s} s (exit status {process.poll()}): {text!r}'
    raise QemuBoardError(message)


def stop(process, timeout_s=5.0):
    """Stop a QEMU process: SIGTERM, then SIGKILL; always reaped."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    if process.stdout is not None:
        process.stdout.close()


def open_raw(path):
    """
    Open a serial device (the board's pty) read-write in raw mode, without a controlling tty.

    Returns
    -------
    int
        The file descriptor (non-blocking); the caller closes it.

    """
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd, termios.TCSANOW)
    return fd
