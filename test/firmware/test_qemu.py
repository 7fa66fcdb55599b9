"""
Boot the firmware's QEMU image (qemu-system-arm -M netduinoplus2) and talk to it over its pty.

The board is the firmware's application, protocol and watchdog with the plant model in place
of the peripherals (INFO variant 1). Frames are encoded with scripts/protocol_vectors.py (the
independent generator of the vectors) and parsed with struct. Board time is the t_us of the
frames: the watchdog checks hold whatever the host's scheduling does; only the printed
telemetry rate depends on the machine.
"""

import math
import os
import subprocess
import threading
import time

import firmware_harness as h
import pytest


class Commander(threading.Thread):
    """
    Send a COMMAND every interval_s until stopped; remember the last seq sent.

    2 ms by default: within the 5 ms watchdog with room for a scheduling hiccup, and half the
    bytes QEMU's one-byte receive register has to pass (12 bytes per command).
    """

    def __init__(self, fd, flags, duty, first_seq, interval_s=0.002):
        super().__init__(daemon=True)
        self.fd = fd
        self.flags = flags
        self.duty = duty
        self.seq = first_seq
        self.last_seq = None
        self.interval_s = interval_s
        self.stop_event = threading.Event()

    def run(self):
        while not self.stop_event.is_set():
            frame = h.command(self.seq, self.flags, *self.duty)
            try:
                os.write(self.fd, frame)
            except BlockingIOError:
                time.sleep(0.001)
                continue
            self.last_seq = self.seq
            self.seq = (self.seq + 1) & 0xFFFF
            time.sleep(self.interval_s)

    def stop(self):
        self.stop_event.set()
        self.join(timeout=5)


def telemetry(frames):
    return [f for f in frames if f[1] == h.TELEMETRY]


def of_type(frames, type_):
    return [f for f in frames if f[1] == type_]


def request_info(fd, reader):
    os.write(fd, h.wire(h.INFO_REQUEST, 0))
    _, info = reader.until(lambda f: f[1] == h.INFO, 3.0)
    return info


def test_boot_bytes(qemu_elf):
    """The first bytes on the wire: 0x00, then INFO (variant 1, seq 0), then TELEMETRY."""
    expected = [v for v in h.vectors.frames() if v['name'] == 'info of the QEMU build'][0]
    command = [h.qemu_board.QEMU, '-M', 'netduinoplus2', '-nographic', '-kernel', qemu_elf,
               '-serial', 'stdio', '-monitor', 'none']
    process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL)
    data = b''
    try:
        os.set_blocking(process.stdout.fileno(), False)
        deadline = time.monotonic() + 5
        while len(data) < 200 and time.monotonic() < deadline:
            try:
                data += os.read(process.stdout.fileno(), 4096)
            except BlockingIOError:
                time.sleep(0.01)
    finally:
        h.qemu_board.stop(process)
    info = bytes.fromhex(expected['wire_hex'])
    assert data[:1 + len(info)] == b'\x00' + info
    first_telemetry = h.FrameReader(None)._parse(data[1 + len(info):].split(b'\x00')[0])
    assert first_telemetry is not None
    type_, seq, fields = first_telemetry
    assert (type_, seq, fields['t_us']) == (h.TELEMETRY, 1, 1000)
    assert fields['status'] == h.ST_SIMULATED | h.ST_RESET | h.ST_NO_COMMAND


def test_info_and_idle_telemetry(qemu_pty):
    reader = h.FrameReader(qemu_pty)
    info = request_info(qemu_pty, reader)
    assert info is not None, 'no INFO in answer to INFO_REQUEST'
    fields = info[3]
    assert (fields['protocol'], fields['variant']) == (1, 1)
    assert (fields['fw_major'], fields['fw_minor'], fields['fw_patch']) == (0, 1, 0)
    assert (fields['period_us'], fields['watchdog_ms'], fields['duty_limit'],
            fields['current_limit_ma']) == (1000, 5, 10000, 0)

    frames = reader.read(0.3)
    tm = telemetry(frames)
    assert len(tm) > 20, f'{len(tm)} TELEMETRY frames in 0.3 s'
    steps = {b[3]['t_us'] - a[3]['t_us'] for a, b in zip(tm, tm[1:])}
    assert steps == {1000}, f'telemetry t_us steps {sorted(steps)[:10]}'
    for _, _, _, f in tm:
        assert f['status'] == h.ST_SIMULATED | h.ST_RESET | h.ST_NO_COMMAND
        assert (f['duty0'], f['duty1'], f['supply_mv'], f['rx_bad']) == (0, 0, 12000, 0)
    # Every TELEMETRY is followed by the SIM_TRUTH of the same t_us; seq counts every frame.
    pairs = [(a, b) for a, b in zip(frames, frames[1:]) if a[1] == h.TELEMETRY]
    assert all(b[1] == h.SIM_TRUTH and b[3]['t_us'] == a[3]['t_us'] for a, b in pairs[:-1])
    seqs = [f[2] for f in frames]
    assert all((b - a) & 0xFFFF == 1 for a, b in zip(seqs, seqs[1:]))
    assert reader.bad == 0


@pytest.mark.solo
def test_commanded_run_watchdog_trip_and_bad_crc(qemu_pty):
    """Run commanded, measure the telemetry rate (wall clock: a solo test), trip, bad CRC."""
    fd = qemu_pty
    reader = h.FrameReader(fd)
    assert request_info(fd, reader) is not None

    # SIM_RESET while disabled: the mount rests at the pose, the counts are floor(q / quantum).
    os.write(fd, h.wire(h.SIM_RESET, 1, q0=0.3, q1=0.6))
    _, truth = reader.until(lambda f: f[1] == h.SIM_TRUTH and abs(f[3]['q0'] - 0.3) < 1e-6,
                            2.0)
    assert truth is not None, 'SIM_RESET not applied'
    assert abs(truth[3]['q1'] - 0.6) < 1e-3
    _, tm = reader.until(lambda f: f[1] == h.TELEMETRY, 1.0)
    assert (tm[3]['counts0'], tm[3]['counts1']) == (math.floor(0.3 / h.QUANTUM_RAD),
                                                    math.floor(0.6 / h.QUANTUM_RAD))

    # Command at about 1 kHz: ENABLE | CLEAR_FAULTS with duties; the board enables.
    duty = (2500, 3000)
    commander = Commander(fd, h.ENABLE | h.CLEAR_FAULTS, duty, first_seq=100)
    start = time.monotonic()
    commander.start()
    run_frames = []
    try:
        while time.monotonic() - start < 0.6:
            run_frames += reader.read(0.05)
    finally:
        commander.stop()
    wall_s = time.monotonic() - start
    last_seq = commander.last_seq
    tm = telemetry(run_frames)
    enabled = [f for f in tm if f[3]['status'] & h.ST_ENABLED]
    assert len(enabled) > 50, f'{len(enabled)} enabled periods of {len(tm)}'
    for _, _, _, f in enabled:
        assert 100 <= f['last_cmd_seq'] <= last_seq
        assert f['status'] & h.ST_SIMULATED and not f['status'] & h.ST_RESET
    # TELEMETRY.duty is the duty of the period that ended: the command's from the second
    # enabled period on (these duties are below the model's torque limit, 30.9 %).
    steady = [b for a, b in zip(tm, tm[1:]) if a[3]['status'] & b[3]['status'] & h.ST_ENABLED]
    assert steady and all((f[3]['duty0'], f[3]['duty1']) == duty for f in steady)
    truths = of_type(run_frames, h.SIM_TRUTH)
    moved = [abs(truths[-1][3][q] - truths[0][3][q]) for q in ('q0', 'q1')]
    assert min(moved) > 5 * h.QUANTUM_RAD, f'SIM_TRUTH moved only {moved} rad'
    assert enabled[-1][3]['counts0'] > enabled[0][3]['counts0']
    board_s = (tm[-1][3]['t_us'] - tm[0][3]['t_us']) * 1e-6
    rate_hz = len(tm) / wall_s
    print(f'\nQEMU telemetry: {len(tm)} frames in {wall_s:.3f} s wall = {rate_hz:.0f} Hz; '
          f'board time {board_s:.3f} s ({board_s / wall_s:.2f} of real time); '
          f'{len(enabled)} periods enabled')
    assert rate_hz > 100, f'telemetry at {rate_hz:.0f} Hz'

    # Stop commanding: WATCHDOG latches 5 ms of board time after the last command (the first
    # period start more than 5 ms after its arrival, which lies in the period before the
    # telemetry that first shows its seq), the bridges at duty 0.
    _, tripped = reader.until(
        lambda f: f[1] == h.TELEMETRY and f[3]['status'] & h.ST_WATCHDOG
        and f[3]['last_cmd_seq'] == last_seq, 5.0)
    assert tripped is not None, 'no WATCHDOG after the commands stopped'
    shown = [f for f in telemetry(reader.log) if f[3]['last_cmd_seq'] == last_seq]
    t_first = shown[0][3]['t_us']
    t_trip = tripped[3]['t_us']
    print(f'QEMU watchdog: tripped {(t_trip - t_first) / 1000:.1f} ms of board time after the '
          f'period that first showed the last command (5 ms watchdog, 1 ms period)')
    assert 5000 <= (t_trip - t_first) % (1 << 32) <= 6000
    assert not tripped[3]['status'] & h.ST_ENABLED
    # The trip's TELEMETRY reports the duty of the period before it; the next one duty 0.
    _, after = reader.until(lambda f: f[1] == h.TELEMETRY and f[3]['t_us'] == t_trip + 1000,
                            2.0)
    assert after is not None and (after[3]['duty0'], after[3]['duty1']) == (0, 0)

    # A COMMAND with a bad CRC: counted in rx_bad, nothing applied.
    rx_bad = tripped[3]['rx_bad']
    bad = bytearray(h.command(last_seq + 1, h.ENABLE | h.CLEAR_FAULTS, 1000, 1000))
    bad[-2] = bad[-2] ^ 0x01 or 0x80   # a CRC byte; never a zero (it would split the frame)
    os.write(fd, bytes(bad))
    frames = reader.read(0.1)
    tm = telemetry(frames)
    assert tm, 'no telemetry after the bad frame'
    final = tm[-1][3]
    assert final['rx_bad'] == rx_bad + 1
    assert final['last_cmd_seq'] == last_seq
    assert final['status'] & h.ST_WATCHDOG and not final['status'] & h.ST_ENABLED
    assert (final['duty0'], final['duty1']) == (0, 0)


def test_config_clamping_busy_and_sim_reset_refused(qemu_pty):
    fd = qemu_pty
    reader = h.FrameReader(fd)
    assert request_info(fd, reader) is not None
    # The longest watchdog (1 s): the SIM_RESET below must reach the board while it is still
    # enabled (measured: with 200 ms, a loaded CI machine delivered it after the trip).
    os.write(fd, h.wire(h.CONFIG, 1, period_us=2000, watchdog_ms=1000, duty_limit=2000,
                        current_limit_ma=0))
    _, ack = reader.until(lambda f: f[1] == h.CONFIG_ACK, 2.0)
    assert ack is not None
    assert ack[3] == {'result': 0, 'field': 255, 'period_us': 2000, 'watchdog_ms': 1000,
                      'duty_limit': 2000, 'current_limit_ma': 0}
    frames = reader.read(0.1)
    tm = telemetry(frames)
    steps = {b[3]['t_us'] - a[3]['t_us'] for a, b in zip(tm[1:], tm[2:])}
    assert steps == {2000}

    commander = Commander(fd, h.ENABLE | h.CLEAR_FAULTS, (8000, -9000), first_seq=10)
    commander.start()
    try:
        _, on = reader.until(lambda f: f[1] == h.TELEMETRY and f[3]['status'] & h.ST_ENABLED
                             and f[3]['duty0'] != 0, 2.0)
        assert on is not None
        assert (on[3]['duty0'], on[3]['duty1']) == (2000, -2000)
        os.write(fd, h.wire(h.CONFIG, 2, period_us=1000, watchdog_ms=5, duty_limit=10000,
                            current_limit_ma=0))
        _, busy = reader.until(lambda f: f[1] == h.CONFIG_ACK, 2.0)
        assert busy is not None and (busy[3]['result'], busy[3]['period_us']) == (2, 2000)
    finally:
        commander.stop()
    # SIM_RESET while enabled (the 1 s watchdog keeps the board enabled meanwhile): ignored,
    # CMD_REJECTED until the next accepted COMMAND.
    os.write(fd, h.wire(h.SIM_RESET, 3, q0=-2.0, q1=-1.0))
    _, refused = reader.until(
        lambda f: f[1] == h.TELEMETRY and f[3]['status'] & h.ST_CMD_REJECTED, 1.0)
    assert refused is not None, 'SIM_RESET while enabled did not set CMD_REJECTED'
    assert refused[3]['status'] & h.ST_ENABLED
    truth = reader.until(lambda f: f[1] == h.SIM_TRUTH, 1.0)[1]
    assert truth[3]['q0'] > -1.0, 'SIM_RESET applied while enabled'
    # A 1000 ms watchdog at a 2 ms period trips 1000-1002 ms after the period showing the
    # last command.
    last_seq = commander.last_seq
    _, tripped = reader.until(
        lambda f: f[1] == h.TELEMETRY and f[3]['status'] & h.ST_WATCHDOG
        and f[3]['last_cmd_seq'] == last_seq, 5.0)
    assert tripped is not None
    shown = [f for f in telemetry(reader.log) if f[3]['last_cmd_seq'] == last_seq]
    assert 1000000 <= tripped[3]['t_us'] - shown[0][3]['t_us'] <= 1002000


def test_current_mode(qemu_pty):
    """COMMAND with CURRENT: the simulated current loop holds the currents; CURRENT_MODE."""
    fd = qemu_pty
    reader = h.FrameReader(fd)
    assert request_info(fd, reader) is not None
    os.write(fd, h.wire(h.CONFIG, 1, period_us=1000, watchdog_ms=100, duty_limit=10000,
                        current_limit_ma=0))
    assert reader.until(lambda f: f[1] == h.CONFIG_ACK, 2.0)[1] is not None
    currents = (500, -300)   # 50 mA and -30 mA, in 0.1 mA
    commander = Commander(fd, h.ENABLE | h.CLEAR_FAULTS | h.CURRENT, currents, first_seq=1)
    commander.start()
    try:
        seen, steady = reader.until(
            lambda f: f[1] == h.TELEMETRY and f[3]['status'] & h.ST_ENABLED
            and f[3]['current_ma0'] != 0, 3.0)
    finally:
        commander.stop()
    assert steady is not None, 'no current in current mode'
    f = steady[3]
    assert f['status'] & h.ST_CURRENT_MODE
    assert (f['current_ma0'], f['current_ma1']) == (50, -30)
    assert f['duty0'] > 0 > f['duty1'], 'the loop drives both ways'
    truths = [t for t in reader.log if t[1] == h.SIM_TRUTH]
    assert truths[-1][3]['tau0'] > 0 > truths[-1][3]['tau1']


def test_tcp_serial_keeps_the_boot_bytes(qemu_elf):
    """qemu_board.boot(serial='tcp'): the board starts once connected; INFO comes first."""
    with h.qemu_board.boot(qemu_elf, serial='tcp') as board:
        sock = h.qemu_board.connect(board.url)
        try:
            reader = h.FrameReader(sock.fileno())
            _, info = reader.until(lambda f: f[1] == h.INFO, 3.0)
        finally:
            sock.close()
    assert info is not None and info[2] == 0 and info[3]['variant'] == 1
    assert reader.log[0] is info


def test_helper_reports_missing_tools():
    assert h.qemu_board.missing_tools(('surely-not-a-tool-4711',)) == ['surely-not-a-tool-4711']
