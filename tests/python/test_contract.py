"""The LCM contract in Python (contact_tools.contract): it agrees with the
C++ header, joint_state_v2_t's encoding and HMAC against an independent
computation, key-file permissions, and contact-sim's joint_state_v2_t output.
"""

import hashlib
import hmac
import os
import pathlib
import re
import struct

import pytest

from contact_tools import contract, logdata, sim

ROOT = pathlib.Path(__file__).resolve().parents[2]
HEADER = ROOT / "daemon" / "include" / "contactd" / "contract.hpp"
SCENARIOS = ROOT / "config" / "scenarios"


def _cpp_constants():
    text = HEADER.read_text()
    out = {}
    for name, value in re.findall(
        r'inline\s+constexpr\s+const\s+char\s*\*\s*(\w+)\s*=\s*"([^"]*)"', text
    ):
        out[name] = value
    for name, value in re.findall(r"inline\s+constexpr\s+int\s+(\w+)\s*=\s*(-?\d+)\s*;", text):
        out[name] = int(value)
    return out


def test_python_contract_agrees_with_cpp_header():
    cpp = _cpp_constants()
    assert len(cpp) >= 9, cpp
    assert set(cpp) == set(contract.CPP_NAMES), (
        "contract.hpp and contract.CPP_NAMES name different constants"
    )
    for cpp_name, py_name in contract.CPP_NAMES.items():
        assert getattr(contract, py_name) == cpp[cpp_name], cpp_name
    # Every channel of the Python side is one of the header's.
    assert set(contract.ROLE_CHANNELS.values()) == {
        v for k, v in cpp.items() if k.endswith("Channel")
    }


# --------------------------------------------------------------------------
# joint_state_v2_t

Q = [0.1, -0.2, 0.3]
V = [1.0, 2.0, -3.0]
TAU = [10.0, -20.5, 0.25]
KEY = b"0123456789abcdef-shared-secret"


def _expected_v2(types, utime, source_id, sequence, key, channel):
    """joint_state_v2_t bytes built by hand from lcm_types/joint_state_v2_t.lcm."""
    fp = types.joint_state_v2_t._get_packed_fingerprint()
    body = struct.pack(">qqqi", utime, source_id, sequence, len(Q))
    body += struct.pack(">3d", *Q) + struct.pack(">3d", *V)
    body += struct.pack(">3d", *TAU)
    signed = fp + body
    if key is None:
        return signed + struct.pack(">i", 0)
    mac = hmac.new(key, channel.encode() + b"\x00" + signed, hashlib.sha256).digest()
    return signed + struct.pack(">i", 32) + mac


def test_v2_encoding_with_and_without_mac(lcm_types):
    plain = contract.encode_joint_state_v2(1234, Q, V, TAU, -5, 7)
    assert plain == _expected_v2(lcm_types, 1234, -5, 7, None, None)
    msg = lcm_types.joint_state_v2_t.decode(plain)
    assert (msg.source_id, msg.sequence, msg.mac_length) == (-5, 7, 0)

    signed = contract.encode_joint_state_v2(1234, Q, V, TAU, -5, 7, key=KEY)
    assert signed == _expected_v2(lcm_types, 1234, -5, 7, KEY, contract.JOINT_STATE)
    msg = lcm_types.joint_state_v2_t.decode(signed)
    assert msg.mac_length == contract.MAC_LENGTH == 32
    assert msg.mac == signed[-32:]
    # The channel is part of what is signed.
    other = contract.encode_joint_state_v2(1234, Q, V, TAU, -5, 7, key=KEY, channel="JS2")
    assert other == _expected_v2(lcm_types, 1234, -5, 7, KEY, "JS2")
    assert other[-32:] != signed[-32:]
    with pytest.raises(ValueError):
        contract.encode_joint_state_v2(0, Q, V, TAU, 0, 1)


def test_v2_known_answer(lcm_types):
    """A fixed vector: HMAC-SHA256 from hmac.new over the channel, a zero
    byte and the message bytes before mac_length."""
    data = contract.encode_joint_state_v2(1, [0.0], [0.0], [0.0], 1, 1, key=b"k")
    signed = data[:-36]
    assert struct.unpack(">i", data[-36:-32])[0] == 32
    # The channel spelled out: the default of encode_joint_state_v2.
    assert data[-32:] == hmac.new(b"k", b"JOINT_STATE\x00" + signed, hashlib.sha256).digest()
    assert len(signed) == 8 + 8 + 8 + 8 + 4 + 3 * 8


# --------------------------------------------------------------------------
# Key files


def test_key_file_permissions(tmp_path):
    path = tmp_path / "key"
    path.write_bytes(KEY)
    os.chmod(path, 0o600)
    assert contract.read_key_file(path) == KEY
    os.chmod(path, 0o400)
    assert contract.read_key_file(path) == KEY
    for mode in (0o640, 0o604, 0o660, 0o644, 0o601):
        os.chmod(path, mode)
        with pytest.raises(contract.KeyFileError) as err:
            contract.read_key_file(path)
        text = str(err.value)
        assert str(path) in text and "chmod 600" in text, text
    # Trailing white space is not part of the key (as contactd reads it).
    os.chmod(path, 0o600)
    path.write_bytes(KEY + b"\n")
    assert contract.read_key_file(path) == KEY
    short = tmp_path / "short"
    short.write_bytes(b"0123456789abcde\n")
    os.chmod(short, 0o600)
    with pytest.raises(contract.KeyFileError, match="at least 16 bytes"):
        contract.read_key_file(short)
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    os.chmod(empty, 0o600)
    with pytest.raises(contract.KeyFileError, match="empty"):
        contract.read_key_file(empty)
    with pytest.raises(contract.KeyFileError, match="cannot open"):
        contract.read_key_file(tmp_path / "missing")
    with pytest.raises(contract.KeyFileError, match="not a regular file"):
        os.chmod(tmp_path, 0o700)
        contract.read_key_file(tmp_path)


# --------------------------------------------------------------------------
# contact-sim


def _sim(tmp_path, *extra):
    out = tmp_path / "sim.lcmlog"
    status = sim.main(
        [
            str(SCENARIOS / "contact_free.yaml"),
            "-o",
            str(out),
            "--duration",
            "0.05",
            "--quiet",
            *extra,
        ]
    )
    return status, out


def test_sim_publishes_v2_with_random_source(tmp_path, lcm_types):
    sources = set()
    for _ in range(2):
        status, out = _sim(tmp_path)
        assert status == 0
        data = logdata.read_log(out)
        assert list(data.joint.sequence) == list(range(1, 52))
        assert set(data.joint.mac_length) == {0}
        assert len(set(data.joint.source_id)) == 1
        sources.add(int(data.joint.source_id[0]))
    assert 0 not in sources and len(sources) == 2


def test_sim_auth_key_and_legacy(tmp_path, lcm_types, capsys):
    key = tmp_path / "key"
    key.write_bytes(KEY)
    os.chmod(key, 0o600)
    status, out = _sim(tmp_path, "--auth-key", str(key), "--source-id", "42")
    assert status == 0
    joints = [d for _, ch, d in logdata.read_events(out) if ch == contract.JOINT_STATE]
    assert len(joints) == 51
    for data in joints:
        msg = lcm_types.joint_state_v2_t.decode(data)
        assert msg.source_id == 42 and msg.mac_length == 32
        assert (
            msg.mac
            == hmac.new(
                KEY, contract.JOINT_STATE.encode() + b"\x00" + data[:-36], hashlib.sha256
            ).digest()
        )

    status, out = _sim(tmp_path, "--legacy-joint-state")
    assert status == 0
    first = next(d for _, ch, d in logdata.read_events(out) if ch == contract.JOINT_STATE)
    assert first[:8] == lcm_types.joint_state_t._get_packed_fingerprint()
    data = logdata.read_log(out)
    assert len(data.joint) == 51 and set(data.joint.source_id) == {0}

    os.chmod(key, 0o644)
    capsys.readouterr()
    status, _ = _sim(tmp_path, "--auth-key", str(key))
    assert status == 2
    assert "chmod 600" in capsys.readouterr().err


# --------------------------------------------------------------------------
# Python signs, contactd verifies (the two HMAC implementations agree)

BUILD = pathlib.Path(os.environ.get("CONTACT_BUILD_DIR", ROOT / "build"))


def _replay_with_key(tmp_path, log, key_path, name):
    import subprocess

    cfg = tmp_path / f"{name}.yaml"
    text = (ROOT / "config" / "lwr4plus.yaml").read_text()
    text = text.replace(
        "urdf: lwr4plus/lwr4plus.urdf", f"urdf: {ROOT / 'config' / 'lwr4plus' / 'lwr4plus.urdf'}"
    )
    text = text.replace('auth_key_file: ""', f'auth_key_file: "{key_path}"')
    assert f'auth_key_file: "{key_path}"' in text
    cfg.write_text(text)
    out = tmp_path / f"{name}.out.lcmlog"
    run = subprocess.run(
        [
            str(BUILD / "daemon" / "contactd"),
            "--config",
            str(cfg),
            "--replay",
            str(log),
            "--output",
            str(out),
            "--no-copy-input",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    return logdata.read_log(out).status


def test_contactd_verifies_what_python_signs(tmp_path, lcm_types):
    key = tmp_path / "key"
    key.write_bytes(KEY + b"\n")
    os.chmod(key, 0o600)
    status, log = _sim(tmp_path, "--auth-key", str(key), "--duration", "0.5")
    assert status == 0
    n = len(logdata.read_log(log).joint)
    assert n == 501
    good = _replay_with_key(tmp_path, log, key, "good")
    assert good.accepted[-1] == n and good.received[-1] == n
    assert good.authenticated[-1] == 1
    # Another key: every message refused as "auth", nothing accepted.
    other = tmp_path / "other"
    other.write_bytes(b"another-key-of-enough-length\n")
    os.chmod(other, 0o600)
    bad = _replay_with_key(tmp_path, log, other, "bad")
    assert bad.accepted[-1] == 0 and bad.received[-1] == n
    assert bad.rejected["auth"][-1] == n
