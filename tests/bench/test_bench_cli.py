"""The benchmarks' command lines: a mistyped option stops bench_daemon and
bench_daemon_latency with a message (until stop 31 bench_daemon ignored an
unknown option or a missing value and ran the whole benchmark with the
defaults, and bench_daemon_latency a missing last value or a number it could
not read), and bench_daemon --sections runs only the sections asked for."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR") or REPO / "build")
BENCH = BUILD / "bench" / "bench_daemon"
LATENCY = BUILD / "bench" / "bench_daemon_latency"


def run(*args, timeout=120, exe=BENCH):
    assert exe.is_file(), f"{exe} not built (build the project first)"
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--bogus", "1"], "unknown option '--bogus'"),
        (["--seconds"], "--seconds needs a value"),
        (["--seconds", "abc"], "--seconds must be a number in [0.1, 3600], got 'abc'"),
        (["--seconds", "0"], "--seconds must be a number in [0.1, 3600], got '0'"),
        (["--sections", "1,9"], "unknown section '9'"),
        (["--sections", ""], "unknown section ''"),
        (["--collect", "medium"], "--collect must be heavy or light, got 'medium'"),
        (["--sections", "2", "--least-dump", "/tmp/x"], "--least-dump writes section 1a's times"),
        (["--collect", "light", "--sections", "1"], "--collect runs no section"),
    ],
)
def test_bad_arguments_stop_with_a_message(args, message):
    r = run(*args, timeout=30)
    assert r.returncode == 2, (r.returncode, r.stdout[-500:])
    assert message in r.stderr
    assert r.stdout == ""  # nothing was measured


def test_help_prints_usage():
    r = run("--help", timeout=30)
    assert r.returncode == 0
    assert r.stdout.startswith("usage: bench_daemon")
    assert "--sections LIST" in r.stdout


def test_sections_runs_only_those_asked_for():
    r = run("--sections", "3", "--seconds", "1")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "\n3. replay throughput" in out
    for other in ("\n1. per-cycle", "\n1b. ", "\n2. filter running", "\n4. cost against"):
        assert other not in out
    runs = [line for line in out.splitlines() if line.strip().startswith("run ")]
    assert len(runs) == 2  # the replay's two timed runs


@pytest.mark.parametrize(
    "args, message",
    [
        (["--bogus", "1"], "unknown option --bogus"),
        (["--seconds"], "--seconds needs a value"),
        (["--url", "udpm://239.255.76.67:7667?ttl=0", "--rate"], "--rate needs a value"),
        (["--seconds", "ten"], "--seconds must be a number in [0.1, 3600], got 'ten'"),
        (["--rate", "0"], "--rate must be a number in [1, 100000], got '0'"),
        (["--rate", "1e3x"], "--rate must be a number in [1, 100000], got '1e3x'"),
    ],
)
def test_latency_tool_bad_arguments_stop_with_a_message(args, message):
    # Stopped before any LCM is created: nothing is sent.
    r = run(*args, timeout=30, exe=LATENCY)
    assert r.returncode == 2, (r.returncode, r.stdout[-500:])
    assert message in r.stderr
    assert r.stdout == ""
