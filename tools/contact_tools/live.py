"""contact-live: a terminal dashboard of a running contact estimator.

Redraws (plain ANSI text, 5 Hz by default) the residual of every joint as
a bar against its threshold, the detector's state and isolated link, the
particle filter's and pseudoinversion's point and force magnitude, and the
daemon's status counters. Ctrl-C or --duration ends it.
"""

import argparse
import signal
import sys
import time

import lcm
import numpy as np

from contact_tools import contract

BAR_WIDTH = 32  # characters for 0 .. 2 x threshold
CLEAR = "\x1b[H\x1b[J"  # cursor home, clear to the end of the screen


class Dashboard:
    """Latest messages of the estimator's channels, and their rates."""

    def __init__(self, lc):
        contract.lcm_types()

        def decoder(role):
            names = contract.ROLE_TYPES[role]
            return lambda data: contract.decode_any(data, names)

        # contactd_status_v2_t or contactd_status_t, by fingerprint.
        self.decoders = {
            contract.ROLE_CHANNELS[role]: decoder(role)
            for role in ("residual", "pinv", "cpf", "status")
        }
        self.latest = {}
        self.counts = {c: 0 for c in self.decoders}
        self.bad = 0
        for channel in self.decoders:
            lc.subscribe(channel, self._handle)

    def _handle(self, channel, data):
        try:
            self.latest[channel] = self.decoders[channel](data)
            self.counts[channel] += 1
        except Exception:  # a bad message must not end the dashboard
            self.bad += 1

    def render(self, rates):
        """The dashboard as text lines."""
        lines = []
        res = self.latest.get(contract.CONTACT_RESIDUAL)
        if res is None:
            lines.append(f"residual: (no {contract.CONTACT_RESIDUAL} yet)")
        else:
            state = f"IN CONTACT, link {res.link_index}" if res.in_contact else "no contact"
            lines.append(f"residual at utime {res.utime}: {state}")
            for j, (r, th) in enumerate(zip(res.residual, res.threshold)):
                lines.append(
                    f"  joint {j + 1} {r:+8.3f} N m {_bar(abs(r), th)} threshold {th:6.3f}"
                )
        for name, channel in (("CPF ", contract.CONTACT_CPF), ("PINV", contract.CONTACT_PINV)):
            lines.append(f"{name}: " + _estimate_text(self.latest.get(channel)))
        st = self.latest.get(contract.CONTACT_STATUS)
        if st is None:
            lines.append(f"status: (no {contract.CONTACT_STATUS} yet)")
        else:
            rejected = ", ".join(f"{r} {n}" for r, n in zip(st.reject_reason, st.rejected)) or "-"
            lines.append(
                f"status: {st.state}, received {st.received}, accepted "
                f"{st.accepted}, resets {st.resets}, rejected: {rejected}"
            )
            lines.append(
                f"        filter {'on' if st.filter_active else 'off'} "
                f"({st.num_particles} particles), cycle p50 "
                f"{st.cycle_us_p50:.0f} us, p99 {st.cycle_us_p99:.0f} us, "
                f"max {st.cycle_us_max:.0f} us"
            )
            if hasattr(st, "source_id"):  # contactd_status_v2_t
                lines.append(
                    f"        source {st.source_id} (changes "
                    f"{st.source_changes}), sequence gaps "
                    f"{st.sequence_gaps}, timelines {st.timelines}, "
                    f"{'authenticated' if st.authenticated else 'no MAC'}"
                )
        lines.append(
            "rates: "
            + ", ".join(f"{c} {rates.get(c, 0.0):.0f} Hz" for c in self.decoders)
            + (f"; {self.bad} undecodable" if self.bad else "")
        )
        return lines


def _bar(value, threshold):
    """|####....|...| : value against threshold (the '|' at the middle)."""
    if threshold <= 0:
        return "[" + "?" * BAR_WIDTH + "]"
    filled = int(round(min(value / (2.0 * threshold), 1.0) * BAR_WIDTH))
    cells = ["#" if i < filled else "." for i in range(BAR_WIDTH)]
    cells[BAR_WIDTH // 2] = "|" if filled <= BAR_WIDTH // 2 else "!"
    return "[" + "".join(cells) + "]"


def _estimate_text(msg):
    if msg is None:
        return "(nothing yet)"
    if msg.num_contacts == 0:
        return "no contact"
    c = msg.contacts[0]
    p = ", ".join(f"{x:+.4f}" for x in c.point_link)
    f = float(np.linalg.norm(c.force_base))
    text = f"link {c.link_index} point ({p}) m |f| {f:6.2f} N p={c.probability:.2f}"
    if c.spread:
        text += f" spread {c.spread * 100:.2f} cm"
    if msg.num_alternatives:
        text += f", {msg.num_alternatives} alternative(s)"
    return text


def parse_args(argv=None):
    parser = argparse.ArgumentParser(
        prog="contact-live",
        description="Terminal dashboard of a running contact estimator: "
        "residual bars vs threshold, detection, estimates, "
        "status counters.",
    )
    parser.add_argument(
        "--lcm-url", default=contract.DEFAULT_LCM_URL, help="LCM URL (default %(default)s)"
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=5.0,
        metavar="HZ",
        help="redraw rate, Hz (default %(default)s)",
    )
    parser.add_argument(
        "--duration", type=float, metavar="S", help="exit after S seconds (default: on Ctrl-C)"
    )
    parser.add_argument(
        "--no-clear",
        action="store_true",
        help="print frames one after another, no ANSI (default when stdout is not a terminal)",
    )
    args = parser.parse_args(argv)
    if args.rate <= 0:
        parser.error("--rate must be > 0")
    return args


def main(argv=None):
    """Entry point of contact-live; returns the exit status."""
    args = parse_args(argv)
    try:
        lc = lcm.LCM(args.lcm_url)
        board = Dashboard(lc)
    except (RuntimeError, OSError, ImportError) as exc:
        print(f"contact-live: error: {exc}", file=sys.stderr)
        return 2
    clear = sys.stdout.isatty() and not args.no_clear
    stop = []
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    start = last = time.monotonic()
    last_counts = dict(board.counts)
    period = 1.0 / args.rate
    try:
        while not stop:
            now = time.monotonic()
            if args.duration is not None and now - start >= args.duration:
                break
            wake = last + period
            if args.duration is not None:
                wake = min(wake, start + args.duration)
            lc.handle_timeout(max(1, int(1000 * (wake - now))))
            now = time.monotonic()
            if now - last < period:
                continue
            rates = {c: (board.counts[c] - last_counts[c]) / (now - last) for c in board.counts}
            last, last_counts = now, dict(board.counts)
            header = f"contact-live  {args.lcm_url}  {now - start:6.1f} s  (Ctrl-C to quit)"
            text = "\n".join([header] + board.render(rates)) + "\n"
            sys.stdout.write((CLEAR if clear else "\n") + text)
            sys.stdout.flush()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


if __name__ == "__main__":
    sys.exit(main())
