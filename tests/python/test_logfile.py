"""The checked LCM log reader and writer (contact_tools.logdata) on damaged
files, and the tools that read logs (contact-plot, contact-eval) on them.

LCM's own reader trusts the event header (calloc(datalen + 1)): a 139-byte
file whose header claims datalen = 2^31 - 1 crashes it with SIGSEGV. These
logs must give a clear error naming the file and byte offset, or with
allow_damaged / --allow-damaged the events after the damage.
"""

import errno
import os
import pathlib
import struct
import subprocess
import sys
import time

import lcm
import numpy as np
import pytest

from contact_tools import contract, live, logdata

ROOT = pathlib.Path(__file__).resolve().parents[2]
TOOLS = ROOT / "tools"
HEADER = struct.Struct(">IqqII")


def _env():
    lcm_py = os.environ.get("CONTACT_LCM_PY", str(ROOT / "build" / "lcm_py"))
    return dict(
        os.environ,
        MPLBACKEND="Agg",
        PYTHONPATH=os.pathsep.join([str(TOOLS), lcm_py, os.environ.get("PYTHONPATH", "")]),
    )


def _write(path, n=50, payload=100):
    """n events on RAW (8-byte index + zeros); returns the offsets
    of the events and the file size."""
    offsets = []
    with logdata.LogWriter(path) as log:
        for k in range(n):
            offsets.append(log.bytes + log.buffered_bytes)
            log.write_event(1000 * k, "RAW", k.to_bytes(8, "big") + bytes(payload))
    return offsets, path.stat().st_size


def _indices(path, allow_damaged=False, damage=None):
    return [
        int.from_bytes(d[:8], "big")
        for _, _, _, d in logdata.iter_events(path, allow_damaged=allow_damaged, damage=damage)
    ]


def test_writer_matches_lcm_eventlog(tmp_path):
    """LogWriter's file is what lcm.EventLog writes, and both read back."""
    ours, theirs = tmp_path / "ours.lcmlog", tmp_path / "theirs.lcmlog"
    with logdata.LogWriter(ours, buffer_bytes=300) as w:
        for k in range(20):
            w.write_event(77 + k, "CH%d" % (k % 3), bytes([k]) * (k * 13))
    log = lcm.EventLog(str(theirs), "w", overwrite=True)
    for k in range(20):
        log.write_event(77 + k, "CH%d" % (k % 3), bytes([k]) * (k * 13))
    log.close()
    assert ours.read_bytes() == theirs.read_bytes()
    got = [(t, c, bytes(d)) for _, t, c, d in logdata.iter_events(theirs)]
    assert got == [(77 + k, "CH%d" % (k % 3), bytes([k]) * (k * 13)) for k in range(20)]
    assert w.events == 20 and w.counts["CH0"] == 7


# --------------------------------------------------------------------------
# The 139-byte header that crashes LCM's reader.


def _huge_header(path):
    path.write_bytes(
        HEADER.pack(0xEDA1DA01, 0, 0, 11, 2**31 - 1) + contract.JOINT_STATE.encode() + bytes(100)
    )
    assert path.stat().st_size == 139


def test_huge_datalen_is_an_error_not_a_crash(tmp_path):
    path = tmp_path / "h.lcmlog"
    _huge_header(path)
    with pytest.raises(logdata.LogError) as err:
        logdata.read_log(path)
    text = str(err.value)
    assert str(path) in text and "offset 0" in text and "2147483647" in text
    damage = []
    with pytest.raises(logdata.LogError, match="no event found"):
        list(logdata.iter_events(path, allow_damaged=True, damage=damage))
    assert [(d.offset, d.skipped) for d in damage] == [(0, 139)]


@pytest.mark.parametrize("module", ["contact_tools.plot", "contact_tools.evaluate"])
@pytest.mark.parametrize("allow", [False, True])
def test_tools_on_huge_header_exit_cleanly(tmp_path, module, allow):
    path = tmp_path / "h.lcmlog"
    _huge_header(path)
    cmd = [sys.executable, "-m", module, str(path), "--out", str(tmp_path / "out"), "-q"] + (
        ["--allow-damaged"] if allow else []
    )
    proc = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode not in (0, -11), proc
    assert proc.returncode == 2, proc.stderr
    assert str(path) in proc.stderr and "Traceback" not in proc.stderr
    if not allow:
        assert "offset 0" in proc.stderr


# --------------------------------------------------------------------------
# Cut, garbage, bad header.


def test_cut_mid_event(tmp_path):
    path = tmp_path / "cut.lcmlog"
    offsets, size = _write(path)
    data = path.read_bytes()
    cut = offsets[-1] + 30  # header and part of the channel
    path.write_bytes(data[:cut])
    with pytest.raises(logdata.LogError) as err:
        _indices(path)
    text = str(err.value)
    assert "truncated" in text and f"offset {offsets[-1]}" in text
    assert "event 49" in text and str(path) in text
    damage = []
    assert _indices(path, True, damage) == list(range(49))
    assert [(d.offset, d.skipped) for d in damage] == [(offsets[-1], 30)]
    # Cut inside the data.
    path.write_bytes(data[: size - 5])
    with pytest.raises(logdata.LogError, match=r"truncated.*event 49"):
        _indices(path)


def test_garbage_mid_file(tmp_path):
    path = tmp_path / "garbage.lcmlog"
    offsets, _ = _write(path)
    data = path.read_bytes()
    junk = np.random.default_rng(3).bytes(1000).replace(b"\xed", b"\x00")
    where = offsets[20]
    path.write_bytes(data[:where] + junk + data[where:])
    with pytest.raises(logdata.LogError) as err:
        _indices(path)
    text = str(err.value)
    assert f"offset {where}" in text and "event 20" in text
    assert "corrupt" in text and str(path) in text
    damage = []
    assert _indices(path, True, damage) == list(range(50))
    assert [(d.offset, d.skipped, d.after_event) for d in damage] == [(where, 1000, 19)]


def test_bad_header_mid_file(tmp_path):
    path = tmp_path / "bad.lcmlog"
    offsets, _ = _write(path)
    data = bytearray(path.read_bytes())
    k = 30
    # data length of event 30 -> 2^31 - 1
    struct.pack_into(">I", data, offsets[k] + 24, 2**31 - 1)
    path.write_bytes(bytes(data))
    with pytest.raises(logdata.LogError) as err:
        logdata.read_log(path)
    text = str(err.value)
    assert f"offset {offsets[k]}" in text and f"event {k}" in text
    assert "data length 2147483647" in text
    out = logdata.read_log(path, allow_damaged=True)
    assert out.counts == {"RAW": 49}
    assert [(d.offset, d.skipped) for d in out.damage] == [
        (offsets[k], offsets[k + 1] - offsets[k])
    ]
    assert _indices(path, True) == [i for i in range(50) if i != k]
    # A channel length out of range, too.
    struct.pack_into(">I", data, offsets[k] + 24, 108)
    struct.pack_into(">I", data, offsets[k] + 20, 5000)
    path.write_bytes(bytes(data))
    with pytest.raises(logdata.LogError, match="channel length 5000"):
        _indices(path)


def test_eval_allow_damaged_warns_and_goes_on(tmp_path):
    from test_tools import write_synthetic_log

    good = tmp_path / "case.lcmlog"
    write_synthetic_log(good)
    data = good.read_bytes()
    where = data.index(b"\xed\xa1\xda\x01", len(data) // 2)
    bad = tmp_path / "case_damaged.lcmlog"
    bad.write_bytes(data[:where] + b"\x00" * 333 + data[where:])
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "contact_tools.evaluate",
            str(bad),
            "--out",
            str(tmp_path / "e"),
            "-q",
            "--no-targets",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2 and f"offset {where}" in proc.stderr
    assert "Traceback" not in proc.stderr
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "contact_tools.evaluate",
            str(bad),
            "--out",
            str(tmp_path / "e"),
            "-q",
            "--no-targets",
            "--allow-damaged",
        ],
        env=_env(),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "warning" in proc.stderr and "skipped 333 bytes" in proc.stderr
    assert (tmp_path / "e" / "eval.json").is_file()


def test_reading_is_fast(tmp_path):
    path = tmp_path / "big.lcmlog"
    n = 600_000
    with logdata.LogWriter(path) as w:
        for k in range(n):
            w.write_event(k, contract.JOINT_STATE, b"x" * 40)
    start = time.perf_counter()
    count = sum(1 for _ in logdata.iter_events(path))
    elapsed = time.perf_counter() - start
    assert count == n
    assert elapsed < 10.0, f"{elapsed:.1f} s for {n} events"


# --------------------------------------------------------------------------
# Both versions of joint states and status.


def _status(types, v2, received):
    st = (types.contactd_status_v2_t if v2 else types.contactd_status_t)()
    st.utime = received
    st.received = st.accepted = received
    st.num_reasons = 0
    st.reject_reason, st.rejected = [], []
    st.state = "running"
    if v2:
        st.source_id, st.sequence_gaps, st.authenticated = 9, 2, 1
    return st.encode()


def test_both_versions_decode(tmp_path, lcm_types):
    path = tmp_path / "mixed.lcmlog"
    with logdata.LogWriter(path) as w:
        w.write_event(0, contract.JOINT_STATE, contract.encode_joint_state(0, [1.0], [0.0], [0.0]))
        w.write_event(
            1,
            contract.JOINT_STATE,
            contract.encode_joint_state_v2(1000, [2.0], [0.0], [0.0], 5, 1, key=b"k"),
        )
        w.write_event(2, contract.CONTACT_STATUS, _status(lcm_types, False, 1))
        w.write_event(3, contract.CONTACT_STATUS, _status(lcm_types, True, 2))
    data = logdata.read_log(path)
    assert list(data.joint.position[:, 0]) == [1.0, 2.0]
    assert list(data.joint.source_id) == [0, 5]
    assert list(data.joint.mac_length) == [0, 32]
    assert list(data.status.received) == [1, 2]
    assert list(data.status.version) == [1, 2]
    assert list(data.status.sequence_gaps) == [0, 2]
    board = live.Dashboard(lcm.LCM("memq://"))
    board._handle(contract.CONTACT_STATUS, _status(lcm_types, False, 1))
    board._handle(contract.CONTACT_STATUS, _status(lcm_types, True, 2))
    assert board.bad == 0 and board.counts[contract.CONTACT_STATUS] == 2
    assert any("sequence gaps 2" in line for line in board.render({}))


# --------------------------------------------------------------------------
# Write errors.


def test_writer_on_dev_full():
    w = logdata.LogWriter("/dev/full")
    with pytest.raises(logdata.LogWriteError) as err:
        w.write_event(0, "A", bytes(10))
        w.close()
    assert "/dev/full" in str(err.value)
    assert "No space left" in str(err.value)
    assert w.events == 0


def test_short_write_is_cut_back_to_whole_events(tmp_path, monkeypatch):
    path = tmp_path / "short.lcmlog"
    w = logdata.LogWriter(path, buffer_bytes=1000)
    real_write = os.write
    calls = []

    def write(fd, data):
        calls.append(len(data))
        if len(calls) == 3:  # the third flush: half, then full
            return real_write(fd, bytes(data)[: len(data) // 2])
        if len(calls) == 4:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", write)
    with pytest.raises(logdata.LogWriteError, match="No space left"):
        for k in range(100):
            w.write_event(k, "CH", k.to_bytes(8, "big") + bytes(92))
    monkeypatch.setattr(os, "write", real_write)
    assert w.events > 0 and path.stat().st_size == w.bytes
    assert _indices(path) == list(range(w.events))
    with pytest.raises(logdata.LogWriteError):
        w.write_event(0, "CH", b"")
