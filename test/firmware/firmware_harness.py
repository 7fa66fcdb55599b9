"""
Helpers of the firmware tests: tool checks, build locks, the QEMU board module, frames.

The firmware needs gcc and cmake (host tests) and arm-none-eabi-gcc and qemu-system-arm
(images, QEMU). A missing tool skips the tests that need it, with the reason, unless
``SOLARTRACK_REQUIRE_FIRMWARE_TOOLS=1`` (CI, .ci/run): then it fails them.

Builds go to firmware/build/pytest-* under an exclusive lock (two pytest workers, or two
engineers' runs, never build into the same directory at once); make and CMake rebuild only
what changed. The image-size test builds from scratch in its own temporary directory.
"""

import contextlib
import fcntl
import importlib.util
import os
import shutil
import struct
import subprocess
import time

from cobs import cobs
import pytest

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FIRMWARE_DIR = os.path.join(REPO_ROOT, 'firmware')
BUILD_DIR = os.path.join(FIRMWARE_DIR, 'build')
REQUIRE_ENV = 'SOLARTRACK_REQUIRE_FIRMWARE_TOOLS'


def load_by_path(name, path):
    """Import a module from a file path (firmware/tools and scripts/ are not packages)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


qemu_board = load_by_path('solartrack_qemu_board',
                          os.path.join(FIRMWARE_DIR, 'tools', 'qemu_board.py'))
# The vectors' generator: a plain implementation of the framing, independent of the firmware.
vectors = load_by_path('solartrack_protocol_vectors',
                       os.path.join(REPO_ROOT, 'scripts', 'protocol_vectors.py'))

TELEMETRY, COMMAND, CONFIG, CONFIG_ACK, INFO, INFO_REQUEST = 1, 2, 3, 4, 5, 6
SIM_TRUTH, SIM_RESET = 0x10, 0x11
ST_ENABLED, ST_WATCHDOG, ST_RESET, ST_NO_COMMAND, ST_SIMULATED = 1, 2, 64, 32, 256
ST_CMD_REJECTED = 128
ST_CURRENT_MODE = 512
ENABLE, CLEAR_FAULTS, CURRENT = 1, 2, 4
QUANTUM_RAD = 2.0 * 3.141592653589793 / 1440


def require_tools(*names):
    """
    Skip the calling test when a tool is missing, or fail it when CI requires the tools.

    Parameters
    ----------
    *names : str
        Executables that must be on PATH.

    """
    missing = [name for name in names if shutil.which(name) is None]
    if not missing:
        return
    reason = f'firmware tools missing: {", ".join(missing)}'
    if os.environ.get(REQUIRE_ENV) == '1':
        pytest.fail(f'{reason} ({REQUIRE_ENV}=1)')
    pytest.skip(f'{reason} (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi '
                f'qemu-system-arm cmake gcc)')


@contextlib.contextmanager
def build_lock(name):
    """Hold an exclusive lock on firmware/build/<name>.lock."""
    os.makedirs(BUILD_DIR, exist_ok=True)
    with open(os.path.join(BUILD_DIR, f'{name}.lock'), 'w') as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def run(command, timeout_s=300, **kwargs):
    """Run a command, failing the test with its output if it fails."""
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s,
                            **kwargs)
    if result.returncode != 0:
        pytest.fail(f'{" ".join(command)} exited with {result.returncode}:\n'
                    f'{result.stdout}\n{result.stderr}')
    return result


def wire(type_, seq, **fields):
    """Encode a host -> board frame with the vectors' generator (delimiter included)."""
    return vectors.wire(vectors.payload(type_, seq, fields))


def command(seq, flags, duty0, duty1):
    """Return the wire bytes of a COMMAND."""
    return wire(COMMAND, seq, flags=flags, duty0=duty0, duty1=duty1)


def decode_body(type_, body):
    """Unpack a body with the vectors' struct layout into a dict."""
    _, layout, names = vectors.LAYOUTS[type_]
    return dict(zip(names, struct.unpack(layout, body)))


class FrameReader:
    """
    Read frames from a non-blocking fd: COBS segments, CRC checked, bodies unpacked.

    Each frame is ``(arrival_monotonic_s, type, seq, fields)``; frames that fail COBS, the
    CRC or the layout are counted in ``bad``; ``log`` keeps every frame read. ``read`` and
    ``until`` hand each frame out once, in order.
    """

    def __init__(self, fd):
        self.fd = fd
        self.pending = b''
        self.bad = 0
        self.bytes = 0
        self.log = []       # every frame read so far
        self.cursor = 0     # frames of the log handed out

    def _parse(self, segment):
        try:
            data = cobs.decode(segment)
        except cobs.DecodeError:
            return None
        if len(data) < 6 or vectors.crc16_ccitt_false(data[:-2]) != \
                struct.unpack('<H', data[-2:])[0]:
            return None
        version, type_, seq = struct.unpack_from('<BBH', data)
        if version != 1 or type_ not in vectors.LAYOUTS:
            return None
        try:
            return type_, seq, decode_body(type_, data[4:-2])
        except struct.error:
            return None

    def _fill(self):
        try:
            chunk = os.read(self.fd, 65536)
        except BlockingIOError:
            return
        if not chunk:
            return
        now = time.monotonic()
        self.bytes += len(chunk)
        self.pending += chunk
        *segments, self.pending = self.pending.split(b'\x00')
        for segment in segments:
            if not segment:
                continue
            parsed = self._parse(segment)
            if parsed is None:
                self.bad += 1
            else:
                self.log.append((now, *parsed))

    def read(self, timeout_s, batch_s=0.005):
        """
        Return the frames not handed out yet, reading for timeout_s.

        The fd is read every batch_s rather than on every byte's arrival: the board writes
        its output one byte at a time, and a reader woken for each byte would take the CPU
        that QEMU needs (on two cores under load it slowed the board to half real time).
        """
        deadline = time.monotonic() + timeout_s
        while True:
            self._fill()
            left = deadline - time.monotonic()
            if left <= 0:
                frames = self.log[self.cursor:]
                self.cursor = len(self.log)
                return frames
            time.sleep(min(batch_s, left))

    def until(self, predicate, timeout_s, batch_s=0.005):
        """Hand out frames until one satisfies predicate; return (those frames, that frame)."""
        seen = []
        deadline = time.monotonic() + timeout_s
        while True:
            while self.cursor < len(self.log):
                frame = self.log[self.cursor]
                self.cursor += 1
                seen.append(frame)
                if predicate(frame):
                    return seen, frame
            if time.monotonic() >= deadline:
                return seen, None
            time.sleep(batch_s)
            self._fill()
