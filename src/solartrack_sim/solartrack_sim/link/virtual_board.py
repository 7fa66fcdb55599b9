"""
The virtual board: a process that behaves like the STM32 test bed on a pseudo-terminal.

``solartrack board --port-link /tmp/solartrack-board`` opens a pty, links its device to the
given path (what the bridge opens instead of /dev/ttyACM0) and runs
:class:`solartrack_sim.link.board.VirtualBoard` (the engine's plant kernels behind the test bed's
voltage-mode driver, encoders, the watchdog) speaking docs/protocol.md:

- ``--clock realtime``: a period every 1 ms of the wall clock; commands act from the next
  period start, as on the board.
- ``--clock lockstep``: the board sends a period's TELEMETRY, waits for the COMMAND (up to
  ``--step-timeout-s``; before the first command it waits as long as it takes) and applies it
  over that same period, as the lockstep plant node does: no transport delay, deterministic,
  as fast as the loop goes.

Faults on request (``--fault KIND@START-END[:VALUE]``, times in seconds of board time,
repeatable): ``corrupt`` (outgoing bytes flipped with probability VALUE, default 0.01),
``corrupt_rx`` (incoming bytes, the same), ``drop`` (outgoing periods' frames dropped with
probability VALUE, default 1), ``delay`` (outgoing frames held VALUE ms of wall time, default 5),
``garbage`` (VALUE random bytes per period between frames, default 8), ``disconnect`` (the pty
closes and its link disappears; a new one appears at the end), ``stuck_encoder`` (axis VALUE's
count freezes, default 0). Every fault's start and end is logged on stderr; ``--log PATH``
writes every frame sent and every command taken, ``--summary PATH`` a JSON summary at exit.
"""

import dataclasses
import errno
import json
import os
import random
import select
import signal
import sys
import time
import tty

from solartrack_sim import cases
from solartrack_sim.errors import ConfigError, SimError
from solartrack_sim.link import board as sb
from solartrack_sim.link import protocol as p

FAULT_KINDS = {'corrupt': 0.01, 'corrupt_rx': 0.01, 'drop': 1.0, 'delay': 5.0, 'garbage': 8,
               'disconnect': None, 'stuck_encoder': 0}
FW_VERSION = (0, 1, 0)


@dataclasses.dataclass(frozen=True)
class Fault:
    """A fault injected over [start_s, end_s) of board time."""

    kind: str
    start_s: float
    end_s: float
    value: float

    @classmethod
    def parse(cls, text):
        """Parse ``KIND@START-END[:VALUE]``; raise ConfigError naming what is wrong."""
        try:
            kind, rest = text.split('@', 1)
            span, _, value = rest.partition(':')
            start, end = (float(x) for x in span.split('-', 1))
        except ValueError:
            raise ConfigError(f'--fault {text!r}: expected KIND@START-END[:VALUE]') from None
        if kind not in FAULT_KINDS:
            raise ConfigError(f'--fault {text!r}: kind must be one of {sorted(FAULT_KINDS)}')
        if not 0.0 <= start < end:
            raise ConfigError(f'--fault {text!r}: need 0 <= START < END')
        default = FAULT_KINDS[kind]
        try:
            number = float(value) if value else (default if default is not None else 0.0)
        except ValueError:
            raise ConfigError(f'--fault {text!r}: VALUE must be a number') from None
        if kind in ('corrupt', 'corrupt_rx', 'drop') and not 0.0 <= number <= 1.0:
            raise ConfigError(f'--fault {text!r}: a probability must be in [0, 1]')
        if kind == 'stuck_encoder' and number not in (0.0, 1.0):
            raise ConfigError(f'--fault {text!r}: the axis must be 0 or 1')
        if number < 0.0:
            raise ConfigError(f'--fault {text!r}: VALUE must be >= 0')
        return cls(kind, start, end, number)


class PtyLink:
    """A pseudo-terminal whose device path is linked at ``link_path`` (raw, non-blocking)."""

    def __init__(self, link_path):
        self.link_path = link_path
        self.master = None
        self.slave = None
        self.open_pty()

    def open_pty(self):
        """Open a new pty and point the link at it."""
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        tty.setraw(self.master)
        os.set_blocking(self.master, False)
        name = os.ttyname(self.slave)
        tmp = f'{self.link_path}.{os.getpid()}.tmp'
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(name, tmp)
        os.replace(tmp, self.link_path)
        return name

    def close(self):
        """Close the pty and remove the link (the bridge sees its port vanish)."""
        if self.master is None:
            return
        try:
            if os.path.islink(self.link_path):
                os.unlink(self.link_path)
        except OSError:
            pass
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self.master = self.slave = None

    @property
    def up(self):
        """Return whether the pty is open."""
        return self.master is not None

    def read(self):
        """Return the bytes waiting (b'' if none or the link is down)."""
        if self.master is None:
            return b''
        try:
            return os.read(self.master, 65536)
        except BlockingIOError:
            return b''
        except OSError as error:
            if error.errno == errno.EIO:     # no reader on the other side yet
                return b''
            raise

    def write(self, data):
        """Write bytes; return False if the pty's buffer is full (nobody reads): dropped."""
        if self.master is None:
            return False
        try:
            written = os.write(self.master, data)
        except BlockingIOError:
            return False
        except OSError as error:
            if error.errno == errno.EIO:
                return False
            raise
        return written == len(data)

    def wait_readable(self, timeout_s):
        """Block until bytes arrive or the time-out passes."""
        if self.master is None:
            time.sleep(timeout_s)
            return
        select.select([self.master], [], [], max(0.0, timeout_s))


class BoardProcess:
    """The virtual board's main loop: link, protocol, faults, the two clocks."""

    def __init__(self, args):
        self.args = args
        self.faults = [Fault.parse(text) for text in args.fault]
        setup = cases.plant_setup(args.case, 'encoder', args.noise_std_rad, drive='voltage')
        self.board = sb.VirtualBoard(setup, args.initial_position_rad, args.period_us,
                                     args.seed, args.supply_mv)
        self.decoder = p.Decoder(accept='host')
        self.rng = random.Random(args.seed)
        self.seq = 0
        self.link = PtyLink(args.port_link)
        self.active = set()
        self.delayed = []                       # (release monotonic ns, bytes)
        self.stop = False
        self.commanded = False
        self.log = open(args.log, 'w', buffering=1 << 16) if args.log else None
        self.hold = None                        # realtime: a period's frames, one write
        self.stats = {'periods': 0, 'writes': 0, 'writes_lost_full_buffer': 0,
                      'commands_accepted': 0, 'commands_rejected': 0, 'configs': 0,
                      'sim_resets': 0, 'watchdog_trips': 0, 'disconnects': 0,
                      'faults': {f.kind: 0 for f in self.faults}}
        self._was_faulted = False
        print(f'board: {args.case} plant behind the voltage-mode driver on '
              f'{args.port_link} -> {os.ttyname(self.link.slave)}, {args.clock} clock, '
              f'q0 = {tuple(args.initial_position_rad)} rad', file=sys.stderr, flush=True)
        self.send(self.info())

    # ------------------------------------------------------------------ frames
    def info(self):
        c = self.board.watchdog.config
        return p.Info(p.VERSION, *FW_VERSION, p.VARIANT_VIRTUAL, *c)

    def send(self, message, flush=False):
        data = p.encode(message, self.seq)
        self.seq = (self.seq + 1) % p.SEQ_MOD
        if flush:
            data = b'\x00' + data
        if 'corrupt' in self.active:
            prob = self.fault_value('corrupt')
            data = bytes(b ^ self.rng.randrange(1, 256) if self.rng.random() < prob else b
                         for b in data)
        if 'delay' in self.active:
            release = time.monotonic_ns() + int(self.fault_value('delay') * 1e6)
            self.delayed.append((release, data))
            return
        self._write(data)
        if self.log is not None and type(message) is p.Telemetry:
            self.log.write(f'tx {self.seq - 1} {message.t_us} {message.counts0} '
                           f'{message.counts1} {message.status}\n')

    def _write(self, data):
        if self.hold is not None:
            self.hold += data                 # sent with the period's other frames
            return
        if self.link.write(data):
            self.stats['writes'] += 1
        else:
            self.stats['writes_lost_full_buffer'] += 1

    def flush_delayed(self):
        if not self.delayed:
            return
        now = time.monotonic_ns()
        while self.delayed and self.delayed[0][0] <= now:
            self._write(self.delayed.pop(0)[1])

    def receive(self):
        """Take the frames that arrived; return whether a COMMAND was among them."""
        data = self.link.read()
        if not data:
            return False
        if 'corrupt_rx' in self.active:
            prob = self.fault_value('corrupt_rx')
            data = bytes(b ^ self.rng.randrange(1, 256) if self.rng.random() < prob else b
                         for b in data)
        got_command = False
        wd = self.board.watchdog
        for frame in self.decoder.feed(data):
            msg = frame.message
            if frame.type == p.COMMAND:
                got_command = True
                wd.command(self.board.t_us, frame.seq, msg)
                key = 'commands_rejected' if wd.rejected else 'commands_accepted'
                self.stats[key] += 1
                if self.log is not None:
                    self.log.write(f'cmd {frame.seq} {msg.flags} {msg.duty0} {msg.duty1} '
                                   f'{int(wd.rejected)}\n')
            elif frame.type == p.CONFIG:
                result, field = wd.configure(msg)
                self.stats['configs'] += 1
                if result == p.ACK_OK:
                    self.board.period_us = msg.period_us
                self.send(p.ConfigAck(result, field, *wd.config))
            elif frame.type == p.INFO_REQUEST:
                self.send(self.info())
            elif frame.type == p.SIM_RESET:
                if wd.enabled:
                    wd.rejected = True
                else:
                    self.board.reset_plant((msg.q0, msg.q1))
                    self.stats['sim_resets'] += 1
        return got_command

    # ------------------------------------------------------------------ faults
    def fault_value(self, kind):
        return max(f.value for f in self.faults if f.kind == kind and f.kind in self.active)

    def update_faults(self):
        t_s = self.board.t_us * 1e-6
        now = {f.kind for f in self.faults if f.start_s <= t_s < f.end_s}
        for kind in sorted(now - self.active):
            print(f'board: fault {kind} starts at {t_s:.3f} s', file=sys.stderr, flush=True)
            self.stats['faults'][kind] += 1
            if kind == 'disconnect':
                self.link.close()
                self.stats['disconnects'] += 1
            if kind == 'stuck_encoder':
                axis = int(max(f.value for f in self.faults if f.kind == kind))
                self.board.set_stuck(axis, True)
        for kind in sorted(self.active - now):
            print(f'board: fault {kind} ends at {t_s:.3f} s', file=sys.stderr, flush=True)
            if kind == 'disconnect':
                name = self.link.open_pty()
                print(f'board: link back on {name}', file=sys.stderr, flush=True)
            if kind == 'stuck_encoder':
                self.board.set_stuck(0, False)
                self.board.set_stuck(1, False)
        self.active = now

    # ------------------------------------------------------------------ periods
    def period_start(self):
        """Sample and send this period's TELEMETRY (rx_bad filled in)."""
        self.update_faults()
        tel = self.board.sample()
        faulted = self.board.watchdog.faulted
        if faulted and not self._was_faulted and self.board.watchdog.latched & p.ST_WATCHDOG:
            self.stats['watchdog_trips'] += 1
            print(f'board: watchdog tripped at {self.board.t_us * 1e-6:.3f} s: motors off',
                  file=sys.stderr, flush=True)
        self._was_faulted = faulted
        tel = tel._replace(rx_bad=self.decoder.bad % p.SEQ_MOD)
        self.dropping = 'drop' in self.active and self.rng.random() < self.fault_value('drop')
        if not self.dropping:
            if 'garbage' in self.active:
                self._write(bytes(self.rng.randrange(1, 256)
                                  for _ in range(int(self.fault_value('garbage')))))
            self.send(tel)
        return tel

    def period_end(self):
        """Integrate the period; send its SIM_TRUTH."""
        truth = self.board.actuate()
        if self.args.truth and not self.dropping:
            self.send(truth)
        self.stats['periods'] += 1

    def run(self):
        args = self.args
        n_end = int(round(args.duration_s * 1e6 / args.period_us)) if args.duration_s else None
        try:
            if args.clock == 'lockstep':
                self.run_lockstep(n_end)
            else:
                self.run_realtime(n_end)
        except SimError as error:
            print(f'board: plant integration failed: {error}', file=sys.stderr, flush=True)
            return 1
        finally:
            self.finish()
        return 0

    def run_lockstep(self, n_end):
        timeout = self.args.step_timeout_s
        while not self.stop and (n_end is None or self.stats['periods'] < n_end):
            self.period_start()
            waited_since = time.monotonic()
            resend_at = waited_since + 0.5
            while not self.stop:
                if not self.link.up:
                    break                         # a disconnected board runs on
                if self.receive():
                    self.commanded = True
                    break
                now = time.monotonic()
                if self.commanded and now - waited_since > timeout:
                    break
                if not self.commanded and now > resend_at:
                    # Nobody has commanded yet: repeat the period's frames for a late reader.
                    resend_at = now + 0.5
                    tel = self.board.sample()._replace(rx_bad=self.decoder.bad % p.SEQ_MOD)
                    self.send(tel)
                self.link.wait_readable(0.01)
            self.period_end()

    def run_realtime(self, n_end):
        period_ns = self.board.period_us * 1000
        t0 = time.monotonic_ns()
        k = 0
        while not self.stop and (n_end is None or k < n_end):
            deadline = t0 + k * period_ns
            now = time.monotonic_ns()
            while now < deadline:
                self.flush_delayed()
                self.receive()
                wait_s = (deadline - now) / 1e9
                self.link.wait_readable(min(wait_s, 0.0005) if self.delayed else wait_s)
                now = time.monotonic_ns()
            if now - deadline > 1_000_000_000:
                print('board: stalled for over a second: clock resynchronised',
                      file=sys.stderr, flush=True)
                t0 = now - k * period_ns
            self.receive()
            self.flush_delayed()
            # TELEMETRY and SIM_TRUTH leave in one write: the bridge wakes once a period.
            self.hold = bytearray()
            try:
                self.period_start()
                self.period_end()
            finally:
                data, self.hold = bytes(self.hold), None
            if data:
                self._write(data)
            k += 1

    def finish(self):
        if self.log is not None:
            self.log.close()
        self.stats['rx_frames'] = self.decoder.frames
        self.stats['rx_dropped'] = dict(self.decoder.dropped)
        self.stats['board_time_s'] = self.board.t_us * 1e-6
        self.stats['final_status'] = p.status_names(self.board.watchdog.status)
        if self.args.summary:
            with open(self.args.summary, 'w') as f:
                json.dump(self.stats, f, indent=1)
        self.link.close()
        print(f'board: stopped after {self.stats["periods"]} periods, '
              f'{self.decoder.frames} frames received, {self.decoder.bad} dropped',
              file=sys.stderr, flush=True)


def add_arguments(parser):
    """Add the virtual board's options."""
    parser.add_argument('--port-link', required=True, metavar='PATH',
                        help="symlink to create to the pty device (the bridge's port)")
    parser.add_argument('--case', default='undisturbed', choices=cases.CASES,
                        help='plant behind the driver (default undisturbed)')
    parser.add_argument('--clock', default='realtime', choices=('realtime', 'lockstep'))
    parser.add_argument('--initial-position-rad', type=float, nargs=2, default=(0.0, 0.0),
                        metavar=('AZ', 'EL'), help='start pose (the bridge may send SIM_RESET)')
    parser.add_argument('--noise-std-rad', type=float, default=0.0,
                        help='encoder noise before quantisation [rad]')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--period-us', type=int, default=1000)
    parser.add_argument('--supply-mv', type=int, default=12000)
    parser.add_argument('--duration-s', type=float, default=0.0,
                        help='stop after this much board time (0: until SIGINT/SIGTERM)')
    parser.add_argument('--step-timeout-s', type=float, default=0.2,
                        help='lockstep: advance without a command after this long')
    parser.add_argument('--no-truth', dest='truth', action='store_false',
                        help='do not send SIM_TRUTH frames')
    parser.add_argument('--fault', action='append', default=[], metavar='KIND@START-END[:V]',
                        help=f'inject a fault; kinds: {", ".join(sorted(FAULT_KINDS))}')
    parser.add_argument('--log', metavar='PATH', help='write every frame sent and command taken')
    parser.add_argument('--summary', metavar='PATH', help='write a JSON summary at exit')


def run(args):
    """Run the virtual board until its duration, SIGINT or SIGTERM."""
    if not 250 <= args.period_us <= 10000:
        raise ConfigError(f'--period-us={args.period_us} must be in [250, 10000]')
    if args.step_timeout_s <= 0.0:
        raise ConfigError(f'--step-timeout-s={args.step_timeout_s} must be > 0')
    process = BoardProcess(args)

    def handler(signum, frame):
        process.stop = True

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return process.run()


def main(argv=None):
    """Run the virtual board (``python -m solartrack_sim.link.virtual_board``)."""
    import argparse
    parser = argparse.ArgumentParser(prog='solartrack board',
                                     description=__doc__.splitlines()[1])
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except ConfigError as error:
        print(f'solartrack board: error: {error}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
