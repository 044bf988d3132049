"""contact-record: record live LCM traffic of the contact estimator to a log.

Subscribes to the chosen channels (default: the joint states, the truth and
every output of the estimator daemon) and writes each event, stamped with
its receive time, to a standard LCM log (readable by lcm-logplayer and
lcm.EventLog). Stops after --duration or on SIGINT/SIGTERM, then prints the
number of events per channel on disk.

Why not stock lcm-logger: it does not check its writes (on a full disk it
goes on, and the file ends in a half-written event), it keeps LCM's
default 30-message subscription queue (30 ms at 1 kHz: a short disk stall
loses messages) and LCM 1.3.1's `-l URL` is broken. contact-record writes
whole events through logdata.LogWriter, on a failed or short write cuts the
file back to its last whole event, says why on stderr and exits 1, with the
printed counts equal to what the file holds; it also rotates files.

The handler appends each event to LogWriter's buffer (written out at 64 KiB
and every `FLUSH_PERIOD` s), so the handler stays cheap; LCM's subscription
queue is raised to `QUEUE_CAPACITY` messages so a short stall of the disk
loses nothing at 1 kHz.

With --rotate-mb the output is split into NAME.00000.lcmlog,
NAME.00001.lcmlog, ... of at most about that size each (MiB).
"""

import argparse
import pathlib
import re
import signal
import sys
import time
from collections import Counter

import lcm

from contact_tools import contract, logdata

#: Channels recorded by default.
DEFAULT_CHANNELS = tuple(contract.ROLE_CHANNELS.values())
DEFAULT_LCM_URL = contract.DEFAULT_LCM_URL_BIG_BUFFER
#: LCM subscription queue, messages (LCM's default of 30 is 30 ms at 1 kHz).
QUEUE_CAPACITY = 100000
#: Longest time an event waits in the write buffer, s.
FLUSH_PERIOD = 0.25
_EVENT_HEADER_BYTES = logdata.EVENT_HEADER_BYTES


def channel_regex(channels):
    """One LCM subscription regex for a list of channel names / regexes
    (items may also be comma-separated). LCM anchors it (^...$)."""
    items = [c.strip() for item in channels for c in item.split(",") if c.strip()]
    if not items:
        raise ValueError("no channel given")
    for item in items:
        try:
            re.compile(item)
        except re.error as exc:
            raise ValueError(f"bad channel regex {item!r}: {exc}") from exc
    return "(" + "|".join(items) + ")"


def rotated_path(base, index):
    """NAME.<index:05d>.lcmlog for the output NAME.lcmlog."""
    base = pathlib.Path(base)
    return base.with_name(f"{logdata.log_stem(base)}.{index:05d}.lcmlog")


class Recorder:
    """Writes every event of the channels matching regex to a log.

    lc: an lcm.LCM; output: log path; rotate_bytes: split the log into
    numbered files of at most about this size (None: one file).
    counts: events per channel on disk (after close(): all of them); files:
    the files written; error: the LogWriteError that stopped recording, or
    None.
    """

    def __init__(self, lc, regex, output, rotate_bytes=None):
        self.lc = lc
        self.output = pathlib.Path(output)
        self.rotate_bytes = rotate_bytes
        self.files = []
        self.error = None
        self._closed_counts = Counter()
        self._closed_bytes = 0
        self._log = None
        self._file_bytes = 0
        self._open_next()
        self._subscription = lc.subscribe(regex, self._handle)
        self._subscription.set_queue_capacity(QUEUE_CAPACITY)
        self._stop = False

    @property
    def counts(self):
        """Events per channel written to disk."""
        out = Counter(self._closed_counts)
        if self._log is not None:
            out.update(self._log.counts)
        return out

    @property
    def bytes_total(self):
        """Bytes recorded (on disk or buffered)."""
        if self._log is None:
            return self._closed_bytes
        return self._closed_bytes + self._log.bytes + self._log.buffered_bytes

    def _close_log(self):
        log, self._log = self._log, None
        if log is None:
            return
        try:
            log.close()
        finally:
            self._closed_counts.update(log.counts)
            self._closed_bytes += log.bytes

    def _open_next(self):
        self._close_log()
        path = rotated_path(self.output, len(self.files)) if self.rotate_bytes else self.output
        self._log = logdata.LogWriter(path)
        self.files.append(path)
        self._file_bytes = 0

    def _fail(self, exc):
        """Stop recording after a write error (kept in self.error)."""
        if self.error is None:
            self.error = exc
        self._stop = True
        if self._log is not None:
            self._closed_counts.update(self._log.counts)
            self._closed_bytes += self._log.bytes
            self._log = None
        if self._subscription is not None:
            self.lc.unsubscribe(self._subscription)
            self._subscription = None

    def _handle(self, channel, data):
        if self._log is None:
            return
        size = _EVENT_HEADER_BYTES + len(channel) + len(data)
        try:
            if (
                self.rotate_bytes
                and self._file_bytes
                and self._file_bytes + size > self.rotate_bytes
            ):
                self._open_next()
            self._log.write_event(time.time_ns() // 1000, channel, data)
        except OSError as exc:  # LogWriteError, or opening the next file
            self._fail(exc)
            return
        self._file_bytes += size

    def flush(self):
        """Write out what is buffered (errors: see self.error)."""
        if self._log is not None:
            try:
                self._log.flush()
            except OSError as exc:
                self._fail(exc)

    def stop(self, *_):
        """Ask run() to return (safe from a signal handler)."""
        self._stop = True

    def run(self, duration=None, progress=None, progress_period=1.0):
        """Handle events until stop() or duration (s) has elapsed, then
        drain what LCM has already received. progress: callable(str)."""
        start = time.monotonic()
        next_report = start + progress_period
        next_flush = start + FLUSH_PERIOD
        errors = 0
        while not self._stop:
            now = time.monotonic()
            if duration is not None and now - start >= duration:
                break
            if now >= next_flush:
                next_flush = now + FLUSH_PERIOD
                self.flush()
            try:
                self.lc.handle_timeout(50)
                errors = 0
            except OSError:
                # A signal interrupts LCM's select (-1, EINTR) before the
                # Python handler has run: retry, and the loop condition
                # sees the stop. Only a persistent failure is an error.
                errors += 1
                if errors > 100:
                    raise
            if progress is not None and now >= next_report:
                next_report += progress_period
                progress(
                    f"{now - start:.0f} s: {sum(self.counts.values())}"
                    f" events, {self.bytes_total / 2**20:.1f} MiB"
                )
        drain_end = time.monotonic() + 0.5
        while self.error is None and time.monotonic() < drain_end:
            try:
                if self.lc.handle_timeout(0) <= 0:
                    break
            except OSError:
                break

    def close(self):
        """Unsubscribe and close the current file (a failure to write it
        out is kept in self.error)."""
        if self._subscription is not None:
            self.lc.unsubscribe(self._subscription)
            self._subscription = None
        try:
            self._close_log()
        except OSError as exc:
            if self.error is None:
                self.error = exc


def parse_args(argv=None):
    parser = argparse.ArgumentParser(
        prog="contact-record",
        description="Record live LCM channels of the contact estimator to "
        "an LCM log file (lcm-logplayer compatible).",
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="FILE.lcmlog",
        help="log file (default contact-YYYYmmdd-HHMMSS.lcmlog); overwritten",
    )
    parser.add_argument(
        "--channels",
        nargs="+",
        metavar="CH",
        default=list(DEFAULT_CHANNELS),
        help="channel names or regexes, space or comma separated (default: %(default)s)",
    )
    parser.add_argument(
        "--lcm-url",
        default=DEFAULT_LCM_URL,
        help="LCM URL (default %(default)s); append "
        "&recv_buf_size=4194304 for a larger kernel "
        "receive buffer on a loaded machine",
    )
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="stop after S seconds (default: on SIGINT or SIGTERM)",
    )
    parser.add_argument(
        "--rotate-mb",
        type=float,
        metavar="MIB",
        help="split into NAME.00000.lcmlog, ... of at most this many MiB",
    )
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    args = parser.parse_args(argv)
    if args.duration is not None and args.duration <= 0:
        parser.error("--duration must be > 0")
    if args.rotate_mb is not None and args.rotate_mb <= 0:
        parser.error("--rotate-mb must be > 0")
    try:
        args.regex = channel_regex(args.channels)
    except ValueError as exc:
        parser.error(f"--channels: {exc}")
    if args.output is None:
        args.output = time.strftime("contact-%Y%m%d-%H%M%S.lcmlog")
    return args


def main(argv=None):
    """Entry point of contact-record; returns the exit status."""
    args = parse_args(argv)

    def say(text):
        print(f"contact-record: {text}", file=sys.stderr, flush=True)

    try:
        lc = lcm.LCM(args.lcm_url)
    except (RuntimeError, OSError) as exc:
        say(f"error: cannot open LCM URL {args.lcm_url}: {exc}")
        return 2
    try:
        rec = Recorder(
            lc, args.regex, args.output, int(args.rotate_mb * 2**20) if args.rotate_mb else None
        )
    except OSError as exc:
        say(f"error: cannot write {args.output}: {getattr(exc, 'strerror', None) or exc}")
        return 2
    previous = {sig: signal.signal(sig, rec.stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    say(
        f"recording {args.regex} from {args.lcm_url} to {rec.files[0]}"
        + (f" for {args.duration:g} s" if args.duration else " until SIGINT/SIGTERM")
    )
    try:
        rec.run(args.duration, None if args.quiet else say)
    finally:
        rec.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    counts = rec.counts
    width = max([len(c) for c in counts] + [len("total")])
    for channel in sorted(counts):
        print(f"{channel.ljust(width)}  {counts[channel]}")
    print(f"{'total'.ljust(width)}  {sum(counts.values())}")
    for path in rec.files:
        print(f"file {path}")
    sys.stdout.flush()
    if rec.error is not None:
        say(f"error: recording stopped: {rec.error}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
