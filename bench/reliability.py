#!/usr/bin/env python3
"""The reliability table: contactd and its tools attacked as a hostile user
and a careless integrator would, each case with what is expected, what is
observed, the share of the good stream that is answered, the peak RSS of
contactd and the exit status.

    .venv/bin/python bench/reliability.py [--build build] [--out DIR] [--json F]

Input attacks go through `contactd --replay` (deterministic: the log's event
timestamps are the receive times), on a 1.5 s contact-free run of the
simulated plant (1,501 samples). "answered" is the share of the good samples
that contactd answered with a CONTACT_RESIDUAL of their own utime; "flagged"
counts those that said in_contact. File and signal cases run the real
binaries on damaged or special files. The network cases run inside network
namespaces this script creates (root), and nothing leaves them.
"""

import argparse
import json
import os
import pathlib
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from contact_tools import contract, logdata  # noqa: E402

CONFIG = ROOT / "config" / "lwr4plus.yaml"


class Bench:
    def __init__(self, build, work):
        self.build = pathlib.Path(build)
        self.contactd = self.build / "daemon" / "contactd"
        self.work = pathlib.Path(work)
        self.rows = []
        self.python = sys.executable

    # -- running --------------------------------------------------------------
    def run(
        self,
        cmd,
        timeout=120,
        stdin=None,
        env=None,
        preexec=None,
        signal_after=None,
        sig=None,
        stderr_pipe_closed=False,
    ):
        """Run cmd; returns (exit status or -signal, stderr text, peak RSS MiB
        (sampled every 10 ms), wall s). signal_after: send sig after that many seconds."""
        err_path = self.work / "stderr.txt"
        with open(err_path, "wb") as err:
            stderr = err
            if stderr_pipe_closed:
                r, w = os.pipe()
                os.close(r)  # reading end closed: writes to w raise SIGPIPE/EPIPE
                stderr = w
            t0 = time.monotonic()
            p = subprocess.Popen(
                [str(c) for c in cmd],
                stdout=subprocess.DEVNULL,
                stderr=stderr,
                stdin=stdin or subprocess.DEVNULL,
                env=env,
                preexec_fn=preexec,
            )
            if stderr_pipe_closed:
                os.close(w)
            if signal_after is not None:
                time.sleep(signal_after)
                os.kill(p.pid, sig)  # not p.send_signal: its poll() may reap the child
            deadline = time.monotonic() + timeout
            hwm_kib = 0
            while True:
                # Peak RSS of the program itself: VmHWM of its own address
                # space (ru_maxrss would include this Python's, which it was forked from).
                try:
                    with open(f"/proc/{p.pid}/status") as f:
                        for line in f:
                            if line.startswith("VmHWM:"):
                                hwm_kib = max(hwm_kib, int(line.split()[1]))
                except OSError:
                    pass
                pid, status, ru = os.wait4(p.pid, os.WNOHANG)
                if pid:
                    break
                if time.monotonic() > deadline:
                    p.kill()
                    pid, status, ru = os.wait4(p.pid, 0)
                    break
                time.sleep(0.01)
            wall = time.monotonic() - t0
        code = os.waitstatus_to_exitcode(status)
        return code, err_path.read_text(errors="replace"), hwm_kib / 1024.0, wall

    def add(
        self, group, case, expected, observed, ok, answered=None, rss=None, code=None, limit=False
    ):
        """limit: a known limit, reported as LIMIT (not a failure)."""
        self.rows.append(
            {
                "group": group,
                "case": case,
                "expected": expected,
                "observed": observed,
                "ok": bool(ok),
                "limit": bool(limit),
                "answered_pct": answered,
                "rss_mib": rss,
                "exit": code,
            }
        )
        mark = "LIMIT" if limit else ("PASS" if ok else "FAIL")
        print(f"[{mark}] {group}: {case}: {observed}", flush=True)

    # -- logs -----------------------------------------------------------------
    def simulate(self, name, duration, extra=()):
        out = self.work / f"{name}.lcmlog"
        subprocess.run(
            [
                self.python,
                "-m",
                "contact_tools.sim",
                str(ROOT / "config" / "scenarios" / "contact_free.yaml"),
                "-o",
                str(out),
                "--duration",
                str(duration),
                "--quiet",
                *extra,
            ],
            check=True,
            cwd=ROOT,
            env=dict(os.environ, PYTHONPATH=str(ROOT / "tools")),
        )
        return out

    def replay(self, log, out_name, cfg=CONFIG, extra=()):
        out = self.work / f"{out_name}.out.lcmlog"
        if out.exists():
            out.unlink()
        code, err, rss, wall = self.run(
            [
                self.contactd,
                "--config",
                cfg,
                "--replay",
                log,
                "--output",
                out,
                "--no-copy-input",
                *extra,
            ]
        )
        return code, err, rss, out

    def answered(self, good_utimes, out):
        """(answered share %, flagged, last status) of an output log."""
        data = logdata.read_log(out)
        res = data.residual
        got = {}
        if res is not None:
            for u, c in zip(res.utime, res.in_contact):
                got[int(u)] = bool(c)
        hit = [u for u in good_utimes if u in got]
        flagged = sum(got[u] for u in hit)
        return 100.0 * len(hit) / len(good_utimes), flagged, data.status


def joint_events(log):
    return [
        (ts, ch, bytes(d)) for ts, ch, d in logdata.read_events(log) if ch == contract.JOINT_STATE
    ]


def write_events(path, events):
    with logdata.LogWriter(path) as w:
        for ts, ch, d in events:
            w.publish(ch, ts, d)


def with_utime(data, utime):
    return data[:8] + struct.pack(">q", utime) + data[16:]


def with_source(data, source, seq):
    # joint_state_v2_t: fingerprint, utime, source_id, sequence, ...
    return data[:16] + struct.pack(">qq", source, seq) + data[32:]


def utime_of(data):
    return struct.unpack(">q", data[8:16])[0]


def input_cases(b):
    base_v1 = b.simulate("free_v1", 1.5, ["--legacy-joint-state"])
    base_v2 = b.simulate("free_v2", 1.5, ["--source-id", "1001"])
    ev1 = joint_events(base_v1)
    ev2 = joint_events(base_v2)
    good1 = [utime_of(d) for _, _, d in ev1]
    good2 = [utime_of(d) for _, _, d in ev2]

    def attack(name, events, good, expected, check, cfg=CONFIG, limit=False):
        log = b.work / f"{name}.lcmlog"
        write_events(log, events)
        code, err, rss, out = b.replay(log, name, cfg)
        pct, flagged, st = b.answered(good, out)
        reasons = {k: int(v[-1]) for k, v in st.rejected.items() if v[-1]}
        observed = (
            f"answered {pct:.1f} %, flagged {flagged}, resets "
            f"{int(st.resets[-1])}, rejected {reasons or 'none'}"
        )
        b.add(
            "input",
            name,
            expected,
            observed,
            code == 0 and check(pct, flagged, st),
            round(pct, 1),
            round(rss, 1),
            code,
            limit,
        )

    def inject(events, every, make, offset=25):
        out = []
        for k, (ts, ch, d) in enumerate(events):
            out.append((ts, ch, d))
            if k % every == offset:
                out.append((ts + 200, ch, make(k, ts, d)))
        return out

    clean = lambda pct, fl, st: pct == 100.0 and fl == 0  # noqa: E731
    attack("clean v1", ev1, good1, "100 % answered, none flagged", clean)
    for label, ahead in (("+1e12 us", 10**12), ("2^62-1", None)):
        ev = list(ev1)
        k = 500
        t = (2**62 - 1) if ahead is None else utime_of(ev[k][2]) + ahead
        ev.insert(k + 1, (ev[k][0] + 200, contract.JOINT_STATE, with_utime(ev[k][2], t)))
        attack(
            f"one sample at {label}", ev, good1, "the good stream answered in full, no reset", clean
        )
    for label, ahead in (("+1e12 us", 10**12), ("+20 ms", 20000)):
        ev = inject(ev1, 50, lambda k, ts, d, a=ahead: with_utime(d, utime_of(d) + a))
        attack(f"one sample {label} every 50 ms", ev, good1, "100 % answered, none flagged", clean)

    # A second publisher with the same clock + 0.5 ms, another arm state.
    def second(k, ts, d, legacy):
        u = utime_of(d) + 500
        x = with_utime(d, u)
        tau_at = (20 if legacy else 36) + 16 * 7 + 8  # torque of joint 2
        tau = struct.unpack(">d", x[tau_at : tau_at + 8])[0] + 5.0
        x = x[:tau_at] + struct.pack(">d", tau) + x[tau_at + 8 :]
        return x if legacy else with_source(x, 2002, k + 1)

    ev = inject(ev2, 1, lambda k, ts, d: second(k, ts, d, False), offset=0)
    attack(
        "second v2 publisher, same clock + 0.5 ms",
        ev,
        good2,
        "100 % answered, none flagged, the other counted",
        lambda pct, fl, st: (
            clean(pct, fl, st) and int(st.rejected["other_source"][-1]) == len(good2)
        ),
    )
    ev = inject(ev1, 1, lambda k, ts, d: second(k, ts, d, True), offset=0)
    attack(
        "second joint_state_t publisher, same clock + 0.5 ms (no source id)",
        ev,
        good1,
        "known limit: without a source id it cannot be told apart "
        "(publish joint_state_v2_t, set input.require_source)",
        lambda pct, fl, st: True,
        limit=True,
    )
    # Two runs back to back (a second log appended: the clock goes back).
    ev = list(ev1) + [(ts + 2_000_000, ch, d) for ts, ch, d in ev1]
    log = b.work / "concatenated.lcmlog"
    write_events(log, ev)
    code, err, rss, out = b.replay(log, "concatenated")
    st = logdata.read_log(out).status
    states = list(st.state)
    b.add(
        "time",
        "two runs concatenated (3 s of samples)",
        "about 15 statuses, one 'gap', no 'waiting'",
        f"{len(states)} statuses, {states.count('gap')} gap, "
        f"{states.count('waiting')} waiting, timelines {int(st.timelines[-1])}",
        code == 0
        and 14 <= len(states) <= 18
        and states.count("gap") == 1
        and states.count("waiting") == 0,
        None,
        round(rss, 1),
        code,
    )


def file_cases(b):
    good = b.work / "free_v1.lcmlog"
    data = good.read_bytes()
    cfg = CONFIG

    def replay_raw(args, name, **kw):
        return b.run([b.contactd, "--config", cfg, *args], **kw)

    # Input and output the same file, directly, through a symlink, a hard link.
    victim = b.work / "victim.lcmlog"
    for label, out in (("same path", None), ("symlink", "sym"), ("hard link", "hard")):
        victim.write_bytes(data)
        target = victim
        if out == "sym":
            target = b.work / "victim_sym.lcmlog"
            target.unlink(missing_ok=True)
            target.symlink_to(victim)
        elif out == "hard":
            target = b.work / "victim_hard.lcmlog"
            target.unlink(missing_ok=True)
            os.link(victim, target)
        code, err, rss, _ = replay_raw(["--replay", victim, "--output", target], label)
        intact = victim.read_bytes() == data
        b.add(
            "files",
            f"--replay X --output X ({label})",
            "refused (exit 2), input intact",
            f"exit {code}, input {'intact' if intact else 'DAMAGED'} "
            f"({len(victim.read_bytes())} bytes): "
            f"{err.strip().splitlines()[-1] if err.strip() else ''}",
            code == 2 and intact,
            rss=round(rss, 1),
            code=code,
        )
    existing = b.work / "existing.lcmlog"
    existing.write_bytes(b"keep me")
    code, err, rss, _ = replay_raw(["--replay", good, "--output", existing], "existing")
    b.add(
        "files",
        "--output over an existing file, no --force",
        "refused (exit 2), file intact",
        f"exit {code}, file {'intact' if existing.read_bytes() == b'keep me' else 'overwritten'}",
        code == 2 and existing.read_bytes() == b"keep me",
        rss=round(rss, 1),
        code=code,
    )

    # The 139-byte log whose header says datalen = 2^31-1.
    huge = b.work / "huge_header.lcmlog"
    huge.write_bytes(
        struct.pack(">IqqII", 0xEDA1DA01, 0, 0, 11, 2**31 - 1) + b"JOINT_STATE" + bytes(100)
    )
    out = b.work / "huge.out.lcmlog"
    out.unlink(missing_ok=True)
    code, err, rss, _ = replay_raw(["--replay", huge, "--output", out], "huge")
    b.add(
        "files",
        "139-byte log, datalen 2^31-1: replay",
        "clear error, no crash (exit 1)",
        f"exit {code}: {err.strip().splitlines()[0] if err.strip() else ''}",
        code == 1,
        rss=round(rss, 1),
        code=code,
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"), MPLBACKEND="Agg")
    for tool in ("plot", "evaluate"):
        code, err, rss, _ = b.run(
            [b.python, "-m", f"contact_tools.{tool}", huge, "--out", b.work / f"h_{tool}"], env=env
        )
        b.add(
            "files",
            f"139-byte log, datalen 2^31-1: contact-{'eval' if tool == 'evaluate' else tool}",
            "clear error, no crash (exit 2)",
            f"exit {code}: {err.strip().splitlines()[-1][:120] if err.strip() else ''}",
            code == 2,
            rss=round(rss, 1),
            code=code,
        )

    # Damaged logs: cut mid-event, garbage mid-file, one bad event header.
    events = list(logdata.read_events(good))
    offsets = [o for o, *_ in _offsets(good)]
    mid = offsets[len(offsets) // 2]
    total_joint = sum(1 for _, ch, _ in events if ch == contract.JOINT_STATE)
    damaged = {
        "cut mid-event": data[: offsets[-3] + 20],
        "garbage mid-file": data[:mid] + os.urandom(777) + data[mid:],
        "one bad event header": data[: mid + 20] + b"\x7f\xff\xff\xff" + data[mid + 24 :],
    }
    for label, blob in damaged.items():
        path = b.work / f"damaged_{label.replace(' ', '_')}.lcmlog"
        path.write_bytes(blob)
        for allow in (False, True):
            out = b.work / "damaged.out.lcmlog"
            out.unlink(missing_ok=True)
            args = ["--replay", path, "--output", out, "--no-copy-input"] + (
                ["--allow-damaged"] if allow else []
            )
            code, err, rss, _ = replay_raw(args, label)
            st = logdata.read_log(out).status if out.exists() else None
            acc = int(st.accepted[-1]) if st is not None else 0
            where = next((line for line in err.splitlines() if "damaged at byte" in line), "")[:110]
            want = 0 if allow else 1
            b.add(
                "files",
                f"{label}{' --allow-damaged' if allow else ''}",
                f"damage named, the rest processed, exit {want}",
                f"exit {code}, {acc} of {total_joint} samples processed; {where}",
                code == want and acc >= total_joint - 2 and "damaged at byte" in err,
                round(100.0 * acc / total_joint, 1),
                round(rss, 1),
                code,
            )

    # Not a regular file.
    for label, path in (("a folder", b.work), ("/dev/zero", "/dev/zero")):
        out = b.work / "nf.out.lcmlog"
        out.unlink(missing_ok=True)
        code, err, rss, wall = replay_raw(["--replay", path, "--output", out], label, timeout=20)
        b.add(
            "files",
            f"--replay {label}",
            "refused at once (exit 2)",
            f"exit {code} in {wall:.2f} s: {err.strip().splitlines()[0] if err.strip() else ''}",
            code == 2 and wall < 5,
            rss=round(rss, 1),
            code=code,
        )

    # Signals during a long replay; SIGPIPE from a closed stderr.
    long_log = b.work / "long.lcmlog"
    shift = 0
    with logdata.LogWriter(long_log) as w:
        for _rep in range(100):
            for ts, ch, d in events:
                w.publish(
                    ch,
                    ts + shift,
                    with_utime(d, utime_of(d) + shift) if ch == contract.JOINT_STATE else d,
                )
            shift += 1_501_000  # one sample period after the last: no gap
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        out = b.work / "sig.out.lcmlog"
        out.unlink(missing_ok=True)
        code, err, rss, _ = b.run(
            [b.contactd, "--config", cfg, "--replay", long_log, "--output", out],
            signal_after=0.7,
            sig=sig,
        )
        whole, last = False, None
        try:
            evs = list(logdata.read_events(out))
            whole = True
            last = evs[-1][1] if evs else None
        except (logdata.LogError, OSError):
            pass
        b.add(
            "signals",
            f"replay stopped by {sig.name}",
            "whole events, a last status, exit 1",
            f"exit {code}, output {'whole' if whole else 'DAMAGED'}, last event on {last}",
            code == 1 and whole and last == contract.CONTACT_STATUS,
            rss=round(rss, 1),
            code=code,
        )
    out = b.work / "pipe.out.lcmlog"
    out.unlink(missing_ok=True)
    code, err, rss, _ = b.run(
        [b.contactd, "--config", cfg, "--replay", good, "--output", out], stderr_pipe_closed=True
    )
    b.add(
        "signals",
        "replay, stderr into a closed pipe",
        "not killed by SIGPIPE (exit 0)",
        f"exit {code}",
        code == 0,
        rss=round(rss, 1),
        code=code,
    )
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        code, err, rss, _ = b.run(
            [b.contactd, "--config", cfg, "--lcm-url", "memq://"], signal_after=1.0, sig=sig
        )
        b.add(
            "signals",
            f"live stopped by {sig.name}",
            "clean stop (exit 0)",
            f"exit {code}: {err.strip().splitlines()[-1][:80] if err.strip() else ''}",
            code == 0,
            rss=round(rss, 1),
            code=code,
        )
    code, err, rss, _ = b.run(
        [b.contactd, "--config", cfg, "--lcm-url", "memq://"],
        signal_after=1.0,
        sig=signal.SIGINT,
        stderr_pipe_closed=True,
    )
    b.add(
        "signals",
        "live, stderr into a closed pipe",
        "not killed by SIGPIPE (exit 0)",
        f"exit {code}",
        code == 0,
        rss=round(rss, 1),
        code=code,
    )


def _offsets(path):
    """(offset, channel) of every event, from the checked reader's own walk."""
    out = []
    buf = pathlib.Path(path).read_bytes()
    off = 0
    while off + 28 <= len(buf):
        sync, _, _, chlen, dlen = struct.unpack(">IqqII", buf[off : off + 28])
        assert sync == 0xEDA1DA01
        out.append((off, buf[off + 28 : off + 28 + chlen].decode()))
        off += 28 + chlen + dlen
    return out


_RECORD_DRIVER = r"""
import subprocess, sys, time
import lcm
from contact_tools import contract
out, url = sys.argv[1], sys.argv[2]
rec = subprocess.Popen([sys.executable, "-m", "contact_tools.record", "-o", out, "--lcm-url", url,
                        "--duration", "4", "-q", "--channels", contract.JOINT_STATE],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
time.sleep(1.0)
lc = lcm.LCM(url)
payload = bytes(200)
t0 = time.monotonic()
for k in range(2000):
    while time.monotonic() < t0 + k * 1e-3:
        pass
    lc.publish(contract.JOINT_STATE, payload)
o, e = rec.communicate(timeout=30)
print(rec.returncode)
print(o.replace("\n", "|"))
print(e.replace("\n", "|"))
"""


def recorder_cases(b):
    small = b.work / "small"
    small.mkdir(exist_ok=True)
    driver = b.work / "record_driver.py"
    driver.write_text(_RECORD_DRIVER)
    setup = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo"
    for label, out in (
        ("a 128 KiB tmpfs", small / "full.lcmlog"),
        ("/dev/full", pathlib.Path("/dev/full")),
    ):
        cmd = (
            f"mount -t tmpfs -o size=128k tmpfs {small} && {setup} && "
            f"exec {b.python} {driver} {out} '{contract.DEFAULT_LCM_URL_BIG_BUFFER}'"
            f"{' && cp ' + str(out) + ' ' + str(b.work / 'full_copy.lcmlog') if False else ''}"
        )
        if out != pathlib.Path("/dev/full"):
            cmd = (
                f"mount -t tmpfs -o size=128k tmpfs {small} && {setup} && "
                f"{b.python} {driver} {out} '{contract.DEFAULT_LCM_URL_BIG_BUFFER}' && "
                f"cp {out} {b.work / 'full_copy.lcmlog'}"
            )
        else:
            cmd = (
                f"{setup} && exec {b.python} {driver} {out} '{contract.DEFAULT_LCM_URL_BIG_BUFFER}'"
            )
        proc = subprocess.run(
            ["unshare", "-m", "-n", "sh", "-c", cmd],
            capture_output=True,
            text=True,
            timeout=120,
            env=dict(os.environ, PYTHONPATH=str(ROOT / "tools")),
        )
        lines = proc.stdout.strip().splitlines()
        if proc.returncode != 0 or len(lines) < 3:
            b.add(
                "recorder",
                f"contact-record into {label}",
                "error, exit != 0, whole events",
                f"could not run: {proc.stderr.strip()[-200:]}",
                False,
            )
            continue
        code = int(lines[-3])
        printed = next(
            (int(x.split()[-1]) for x in lines[-2].split("|") if x.startswith("total")), -1
        )
        msg = next(
            (x for x in lines[-1].split("|") if "error" in x.lower() or "space" in x.lower()), ""
        )
        on_disk, whole = 0, True
        if label != "/dev/full":
            try:
                on_disk = sum(1 for _ in logdata.iter_events(b.work / "full_copy.lcmlog"))
            except logdata.LogError:
                whole = False
        ok = (
            code != 0
            and whole
            and ("No space" in msg)
            and (label == "/dev/full" or printed == on_disk)
        )
        b.add(
            "recorder",
            f"contact-record into {label}",
            "says why, exit != 0, whole events = printed count",
            f"exit {code}, printed {printed}, on disk {on_disk if label != '/dev/full' else '-'} "
            f"({'whole' if whole else 'DAMAGED'}); {msg[:200]}",
            ok,
            code=code,
        )


def script_cases(b):
    """The namespace-pair firewall test and the bad-config test, as they are."""
    for group, label, script, expected in (
        (
            "network",
            "firewall: unicast from another host",
            "test_firewall.sh",
            "other hosts' datagrams dropped, this host's pass",
        ),
        (
            "config",
            "configuration accepted and should not be",
            "test_bad_config.sh",
            "each refused (exit 2) naming file and key",
        ),
    ):
        res = subprocess.run(
            [
                "sh",
                str(ROOT / "tests" / "daemon" / script),
                str(b.contactd),
                str(ROOT),
                str(b.work / script),
            ],
            capture_output=True,
            text=True,
            timeout=180,
        )
        lines = res.stdout.splitlines()
        if group == "network":
            summary = "; ".join(x for x in lines if x.startswith(("with", "without", "the rule")))
        else:
            summary = (
                f"{sum(x.startswith('ok') for x in lines)} cases as expected, "
                f"{sum(x.startswith('FAIL') for x in lines)} not"
            )
        b.add(group, label, expected, summary, res.returncode == 0, code=res.returncode)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=str(ROOT / "build"))
    ap.add_argument("--out", help="keep the work files here (default: a temporary folder)")
    ap.add_argument("--json", help="write the rows as JSON here")
    args = ap.parse_args(argv)
    work = (
        pathlib.Path(args.out)
        if args.out
        else pathlib.Path(tempfile.mkdtemp(prefix="reliability-"))
    )
    work.mkdir(parents=True, exist_ok=True)
    b = Bench(args.build, work)
    t0 = time.monotonic()
    input_cases(b)
    file_cases(b)
    if os.geteuid() == 0 and shutil.which("unshare"):
        recorder_cases(b)
        script_cases(b)
    print()
    print("| group | case | expected | observed | answered % | RSS MiB | exit | |")
    print("|---|---|---|---|---|---|---|---|")
    for r in b.rows:
        ans = "" if r["answered_pct"] is None else f"{r['answered_pct']:.1f}"
        rss = "" if r["rss_mib"] is None else f"{r['rss_mib']:.0f}"
        code = "" if r["exit"] is None else str(r["exit"])
        print(
            f"| {r['group']} | {r['case']} | {r['expected']} | {r['observed']} | "
            f"{ans} | {rss} | {code} | "
            f"{'LIMIT' if r['limit'] else ('PASS' if r['ok'] else 'FAIL')} |"
        )
    failed = sum(not r["ok"] for r in b.rows)
    print(f"\n{len(b.rows) - failed} passed, {failed} failed ({time.monotonic() - t0:.0f} s)")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(b.rows, indent=1))
    if not args.out:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
