"""The bulk (numpy) log decoder of logdata.read_log against the reference,
the generated LCM decoders one message at a time (decoder="generated").

On real logs (contact-sim's paper link-3 scenario replayed through
contactd: joint states, truth, residual, both estimates with alternatives,
particles, status) and on damaged and malformed copies of them, the two
must give the same LogData, array by array (values, dtypes, shapes), or the
same LogError message.
"""

import copy
import dataclasses
import os
import struct
import subprocess
import time

import numpy as np
import pytest
import yaml

from contact_tools import contract, logdata
from contact_tools import scenario as scn
from contact_tools import sim as simmod

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("CONTACT_BUILD_DIR", os.path.join(ROOT, "build"))
CONTACTD = os.path.join(BUILD, "daemon", "contactd")
CONFIG = os.path.join(ROOT, "config", "lwr4plus.yaml")
SCEN = os.path.join(ROOT, "config", "scenarios")
HEADER = struct.Struct(">IqqII")


def assert_same(a, b, where="LogData"):
    """a and b equal field by field; arrays with the same dtype and shape
    (NaN equal to NaN)."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), where
        assert (a.dtype, a.shape) == (b.dtype, b.shape), (where, a.dtype, b.dtype, a.shape, b.shape)
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, dict):
        assert list(a) == list(b) or set(a) == set(b), (where, list(a), list(b))
        for k in a:
            assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


def _no_fallback(*args, **kw):
    raise AssertionError("the bulk reader handed the whole log to the reference")


def both(path, **kw):
    """(bulk, reference) read_log results, or their LogError messages. The
    bulk reader must not fall back to reading the whole log the reference
    way (it does so only for a message it flags that then decodes)."""
    out = []
    reference = logdata._read_log_generated
    for decoder in ("numpy", "generated"):
        logdata._read_log_generated = _no_fallback if decoder == "numpy" else reference
        try:
            out.append(logdata.read_log(path, decoder=decoder, **kw))
        except logdata.LogError as exc:
            out.append(f"LogError: {exc}")
        finally:
            logdata._read_log_generated = reference
    return out


def assert_readers_agree(path, **kw):
    bulk, ref = both(path, **kw)
    if isinstance(ref, str):
        assert bulk == ref
    else:
        assert not isinstance(bulk, str), bulk
        assert_same(bulk, ref)
    return ref


@pytest.fixture(scope="module")
def estimate_log(tmp_path_factory):
    """contactd's output log for 4 s of the paper's link-3 scenario (push
    from 2 s: the filter reports alternatives)."""
    assert os.path.exists(CONTACTD), f"{CONTACTD} missing: build first"
    d = tmp_path_factory.mktemp("bulk")
    with open(os.path.join(SCEN, "paper_link3.yaml")) as f:
        sc = yaml.safe_load(f)
    sc = copy.deepcopy(sc)
    sc["duration"] = 4.0
    sim_log, est_log = d / "sim.lcmlog", d / "est.lcmlog"
    scenario = scn.scenario_from_dict(sc, SCEN, name="bulk_link3")
    simmod.write_log(simmod.build_simulation(scenario), sim_log)
    subprocess.run(
        [CONTACTD, "--config", CONFIG, "--replay", str(sim_log), "--output", str(est_log)]
        + ["--quiet"],
        check=True,
    )
    return sim_log, est_log


def events(path):
    """[(offset, channel, data start, data end)] of a log's events."""
    buf = path.read_bytes()
    out, off = [], 0
    while off < len(buf):
        _, _, _, chlen, datalen = HEADER.unpack_from(buf, off)
        start = off + HEADER.size + chlen
        out.append((off, buf[off + HEADER.size : start].decode(), start, start + datalen))
        off = start + datalen
    return out


def test_real_logs_read_the_same(estimate_log):
    sim_log, est_log = estimate_log
    ref = assert_readers_agree(est_log)
    # The log holds what the comparison is about.
    for role in ("joint", "truth", "residual", "pinv", "cpf", "particles", "status"):
        assert getattr(ref, role) is not None and len(getattr(ref, role)) > 0, role
    assert len(ref.joint) == 4001 and ref.cpf.num_modes >= 2
    assert np.count_nonzero(ref.cpf.num_alternatives) > 100
    assert ref.link_names[3] == "lwr_link_3"
    assert_readers_agree(sim_log)
    # Channel overrides: the filter's estimates read as the pseudoinverse's.
    assert_readers_agree(est_log, channels={"pinv": contract.CONTACT_CPF})
    # Several times faster (measured 5-15x; best of 3 against one run of
    # the reference, so that a load spike on a shared machine does not decide).
    bulk = min(_seconds(lambda: logdata.read_log(est_log)) for _ in range(3))
    generated = _seconds(lambda: logdata.read_log(est_log, decoder="generated"))
    assert bulk < 0.5 * generated, f"bulk {bulk:.3f} s, generated {generated:.3f} s"


def _seconds(f):
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def test_damaged_logs_read_the_same(estimate_log, tmp_path):
    _, est_log = estimate_log
    data = est_log.read_bytes()
    ev = events(est_log)
    cut_at = ev[len(ev) // 3][0]
    garbage_at = ev[2 * len(ev) // 3][0]
    damaged = tmp_path / "damaged.lcmlog"
    # Garbage between two events (with a sync word in it), and the file cut
    # in the middle of its last event.
    damaged.write_bytes(
        data[:cut_at]
        + b"\x00" * 100
        + b"\xed\xa1\xda\x01"
        + b"\x07" * 50
        + data[cut_at:garbage_at]
        + data[garbage_at : len(data) - 30]
    )
    bulk, ref = both(damaged)
    assert isinstance(ref, str) and "corrupt log" in ref and f"offset {cut_at}" in ref
    assert bulk == ref
    ref = assert_readers_agree(damaged, allow_damaged=True)
    assert [d.offset for d in ref.damage][0] == cut_at
    assert len(ref.damage) == 2
    # A cut file only.
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(data[: len(data) - 7])
    bulk, ref = both(cut)
    assert "truncated log" in ref and bulk == ref
    assert_readers_agree(cut, allow_damaged=True)


def _patched(src, dst, index, patch):
    """dst: src with event `index`'s data replaced by patch(data) (the
    event header's data length updated)."""
    buf = bytearray(src.read_bytes())
    off, channel, start, end = events(src)[index]
    new = patch(bytes(buf[start:end]))
    struct.pack_into(">I", buf, off + 24, len(new))
    buf[start:end] = new
    dst.write_bytes(bytes(buf))
    return channel


def _first(path, channel, pred=lambda data: True):
    return next(k for k, (_, ch, s, e) in enumerate(events(path)) if ch == channel and pred((s, e)))


@pytest.mark.parametrize(
    "case",
    [
        "estimate_fingerprint",
        "estimate_negative_alternatives",
        "estimate_name_too_long",
        "estimate_left_over",
        "estimate_short",
        "joint_num_joints",
        "joint_width_changes",
        "residual_left_over",
        "particles_count",
        "status_garbage",
        "decode_error_before_framing_error",
    ],
)
def test_bad_messages_give_the_same_error(estimate_log, tmp_path, case):
    _, est_log = estimate_log
    bad = tmp_path / f"{case}.lcmlog"
    ev = events(est_log)
    buf = est_log.read_bytes()

    def with_contact(se):
        s, e = se
        return struct.unpack_from(">i", buf, s + 8 + 25)[0] > 0

    if case == "estimate_fingerprint":
        k = _first(est_log, contract.CONTACT_CPF)
        _patched(est_log, bad, k, lambda d: b"\x01" * 8 + d[8:])
    elif case == "estimate_negative_alternatives":
        k = _first(est_log, contract.CONTACT_PINV)  # no contact: num_alternatives at 37
        _patched(est_log, bad, k, lambda d: d[:37] + struct.pack(">i", -2) + d[41:])
    elif case == "estimate_name_too_long":
        k = _first(est_log, contract.CONTACT_CPF, with_contact)
        _patched(est_log, bad, k, lambda d: d[:41] + struct.pack(">I", 5000) + d[45:])
    elif case == "estimate_left_over":
        k = _first(est_log, contract.CONTACT_TRUTH, with_contact)
        _patched(est_log, bad, k, lambda d: d + b"\x00\x00\x00")
    elif case == "estimate_short":
        k = _first(est_log, contract.CONTACT_CPF, with_contact)
        _patched(est_log, bad, k, lambda d: d[:-5])
    elif case == "joint_num_joints":
        k = _first(est_log, contract.JOINT_STATE)
        off = 8 + 8 if buf[ev[k][2] : ev[k][2] + 8] == _fp("joint_state_t") else 8 + 24
        _patched(est_log, bad, k, lambda d: d[:off] + struct.pack(">i", -1) + d[off + 4 :])
    elif case == "joint_width_changes":
        k = _first(est_log, contract.JOINT_STATE)
        _patched(
            est_log, bad, k, lambda d: contract.encode_joint_state(5, [1.0] * 6, [0] * 6, [0] * 6)
        )
    elif case == "residual_left_over":
        k = _first(est_log, contract.CONTACT_RESIDUAL)
        _patched(est_log, bad, k, lambda d: d + b"\x01")
    elif case == "particles_count":
        k = _first(est_log, contract.CONTACT_PARTICLES)
        _patched(est_log, bad, k, lambda d: d[:20] + struct.pack(">i", 3) + d[24:])
    elif case == "status_garbage":
        k = _first(est_log, contract.CONTACT_STATUS)
        _patched(est_log, bad, k, lambda d: d[:30])
    else:
        # A message that does not decode, then (later) a header that is not
        # one: the reference stops at the message.
        k = _first(est_log, contract.CONTACT_CPF, with_contact)
        _patched(est_log, bad, k, lambda d: d[:-5])
        data = bytearray(bad.read_bytes())
        far = events(bad)[(k + len(ev)) // 2][0]
        data[far : far + 4] = b"\x00\x00\x00\x00"
        bad.write_bytes(bytes(data))
    bulk, ref = both(bad)
    assert isinstance(ref, str), f"{case}: the reference read the bad log"
    assert bulk == ref
    assert str(bad) in ref and (f"event {k} " in ref or "inconsistent" in ref), ref
    assert "no sync word" not in ref
    # Damaged-log reading skips damaged framing, not bad messages: the same
    # error there too.
    bulk, ref = both(bad, allow_damaged=True)
    assert bulk == ref and isinstance(ref, str)


def _fp(name):
    return getattr(contract.lcm_types(), name)._get_packed_fingerprint()


def test_both_joint_state_versions_and_macs_read_the_same(tmp_path):
    path = tmp_path / "mixed.lcmlog"
    with logdata.LogWriter(path) as w:
        for k in range(20):
            q = [0.1 * k, -0.2, 0.3]
            if k % 3 == 0:
                data = contract.encode_joint_state(1000 * k, q, [0.0] * 3, [1.0] * 3)
            else:
                key = b"0123456789abcdef" if k % 3 == 1 else None
                data = contract.encode_joint_state_v2(
                    1000 * k, q, [0.5] * 3, [1.0] * 3, source_id=7, sequence=k, key=key
                )
            w.write_event(1000 * k + 3, contract.JOINT_STATE, data)
    ref = assert_readers_agree(path)
    assert list(ref.joint.mac_length[:3]) == [0, 32, 0]
    assert list(ref.joint.source_id[:3]) == [0, 7, 7]
    assert ref.joint.position.shape == (20, 3)
