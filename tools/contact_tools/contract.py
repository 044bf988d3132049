"""The LCM contract of the contact estimator in Python: channel names, the
default LCM URL, the generated message types and their encoders.

The C++ side holds the same names in daemon/include/contactd/contract.hpp
(tests/python/test_contract.py checks that the two agree); the message types
are lcm_types/*.lcm.

The Python LCM types (package `contact_estimation`) are generated at build
time by CMake into build/lcm_py. `lcm_types()` finds them on sys.path, else
in the directory named by the environment variable CONTACT_LCM_PY, else in
<repo>/build/lcm_py next to this source tree.

joint_state_v2_t authentication: ``mac`` is HMAC-SHA256(key, channel name
encoded as UTF-8 || 0x00 || the encoded message bytes before the mac_length
field), the encoded bytes starting with the type's 8-byte fingerprint;
mac_length is 32 with a key, else 0 (no mac).
"""

import hashlib
import hmac
import importlib
import os
import pathlib
import stat
import struct
import sys

#: joint_state_v2_t or joint_state_t.
JOINT_STATE = "JOINT_STATE"
#: contact_estimate_t, METHOD_GROUND_TRUTH (simulator).
CONTACT_TRUTH = "CONTACT_TRUTH"
#: residual_t.
CONTACT_RESIDUAL = "CONTACT_RESIDUAL"
#: contact_estimate_t, METHOD_PSEUDOINVERSE.
CONTACT_PINV = "CONTACT_PINV"
#: contact_estimate_t, METHOD_PARTICLE_FILTER.
CONTACT_CPF = "CONTACT_CPF"
#: contact_particles_t.
CONTACT_PARTICLES = "CONTACT_PARTICLES"
#: contactd_status_v2_t or contactd_status_t.
CONTACT_STATUS = "CONTACT_STATUS"

#: Multicast that stays on this host for what is sent (ttl=0).
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
#: DEFAULT_LCM_URL with a 4 MB kernel receive buffer (for receivers that
#: must not lose messages at 1 kHz on a loaded machine).
DEFAULT_LCM_URL_BIG_BUFFER = DEFAULT_LCM_URL + "&recv_buf_size=4194304"

#: Length of the HMAC-SHA256 tag in joint_state_v2_t.mac, bytes.
MAC_LENGTH = 32

#: Role in a log (logdata.LogData attribute) -> default channel.
ROLE_CHANNELS = {
    "joint": JOINT_STATE,
    "truth": CONTACT_TRUTH,
    "residual": CONTACT_RESIDUAL,
    "pinv": CONTACT_PINV,
    "cpf": CONTACT_CPF,
    "particles": CONTACT_PARTICLES,
    "status": CONTACT_STATUS,
}

#: Role -> names of the generated types it may carry (newest first); a
#: message is told apart by its 8-byte fingerprint.
ROLE_TYPES = {
    "joint": ("joint_state_v2_t", "joint_state_t"),
    "truth": ("contact_estimate_t",),
    "residual": ("residual_t",),
    "pinv": ("contact_estimate_t",),
    "cpf": ("contact_estimate_t",),
    "particles": ("contact_particles_t",),
    "status": ("contactd_status_v2_t", "contactd_status_t"),
}

#: Name in contract.hpp -> name here (checked by the tests).
CPP_NAMES = {
    "kJointStateChannel": "JOINT_STATE",
    "kTruthChannel": "CONTACT_TRUTH",
    "kResidualChannel": "CONTACT_RESIDUAL",
    "kPinvChannel": "CONTACT_PINV",
    "kCpfChannel": "CONTACT_CPF",
    "kParticlesChannel": "CONTACT_PARTICLES",
    "kStatusChannel": "CONTACT_STATUS",
    "kDefaultLcmUrl": "DEFAULT_LCM_URL",
    "kMacLength": "MAC_LENGTH",
}

#: contact_estimate_t method codes.
METHOD_PSEUDOINVERSE = 0
METHOD_PARTICLE_FILTER = 1
METHOD_GROUND_TRUTH = 2

_TYPES = None


def lcm_types():
    """The generated `contact_estimation` package (imported once)."""
    global _TYPES
    if _TYPES is not None:
        return _TYPES
    candidates = []
    if os.environ.get("CONTACT_LCM_PY"):
        candidates.append(pathlib.Path(os.environ["CONTACT_LCM_PY"]))
    candidates.append(pathlib.Path(__file__).resolve().parents[2] / "build" / "lcm_py")
    try:
        _TYPES = importlib.import_module("contact_estimation")
        return _TYPES
    except ImportError:
        pass
    for directory in candidates:
        if (directory / "contact_estimation" / "__init__.py").is_file():
            sys.path.insert(0, str(directory))
            _TYPES = importlib.import_module("contact_estimation")
            return _TYPES
    raise ImportError(
        "the generated LCM types (package contact_estimation) were not found:"
        " build the project (cmake) or set CONTACT_LCM_PY to the directory "
        "holding contact_estimation/ (looked in " + ", ".join(str(c) for c in candidates) + ")"
    )


def type_by_fingerprint(data, type_names):
    """The generated class among type_names (names in contact_estimation)
    whose fingerprint starts data, or None."""
    types = lcm_types()
    head = bytes(data[:8])
    for name in type_names:
        cls = getattr(types, name)
        if cls._get_packed_fingerprint() == head:
            return cls
    return None


def decode_any(data, type_names):
    """Decode data as whichever of type_names its fingerprint names.
    Raises ValueError when it is none of them."""
    cls = type_by_fingerprint(data, type_names)
    if cls is None:
        raise ValueError("fingerprint is none of " + ", ".join(type_names))
    return cls.decode(data)


# --------------------------------------------------------------------------
# Encoders.


def encode_joint_state(utime, q, v, tau):
    """joint_state_t bytes for one sample (sizes n, rad, rad/s, N m)."""
    msg = lcm_types().joint_state_t()
    msg.utime = int(utime)
    msg.num_joints = len(q)
    msg.position = [float(x) for x in q]
    msg.velocity = [float(x) for x in v]
    msg.torque = [float(x) for x in tau]
    return msg.encode()


def joint_state_mac(key, channel, signed_bytes):
    """HMAC-SHA256 of channel || 0x00 || signed_bytes (32 bytes)."""
    return hmac.new(
        bytes(key), channel.encode("utf-8") + b"\0" + bytes(signed_bytes), hashlib.sha256
    ).digest()


def encode_joint_state_v2(utime, q, v, tau, source_id, sequence, key=None, channel=JOINT_STATE):
    """joint_state_v2_t bytes for one sample (sizes n, rad, rad/s, N m).

    source_id: the publisher's non-zero int64; sequence: 1, 2, 3, ...; key:
    bytes of the shared secret (then mac_length 32 and the HMAC-SHA256 over
    channel || 0x00 || the encoded bytes before mac_length), else no mac.
    """
    if int(source_id) == 0:
        raise ValueError("source_id must be non-zero")
    msg = lcm_types().joint_state_v2_t()
    msg.utime = int(utime)
    msg.source_id = int(source_id)
    msg.sequence = int(sequence)
    msg.num_joints = len(q)
    msg.position = [float(x) for x in q]
    msg.velocity = [float(x) for x in v]
    msg.torque = [float(x) for x in tau]
    msg.mac_length = 0
    msg.mac = b""
    unsigned = msg.encode()  # ends in mac_length = 0 (4 bytes)
    if key is None:
        return unsigned
    signed = unsigned[:-4]
    mac = joint_state_mac(key, channel, signed)
    return signed + struct.pack(">i", len(mac)) + mac


def make_contact_point(
    link_index, link_name, point_link, point_base, force_base, probability=1.0, spread=0.0
):
    """A contact_point_t (m, m, N; probability 0..1, spread m)."""
    pt = lcm_types().contact_point_t()
    pt.link_index = int(link_index)
    pt.link_name = str(link_name)
    pt.point_link = [float(x) for x in point_link]
    pt.point_base = [float(x) for x in point_base]
    pt.force_base = [float(x) for x in force_base]
    pt.probability = float(probability)
    pt.spread = float(spread)
    return pt


def encode_ground_truth(utime, contacts, alternatives=()):
    """contact_estimate_t bytes, METHOD_GROUND_TRUTH, for a list of
    contact_point_t (empty: no contact); alternatives: more contact_point_t
    (the MuJoCo engine: its individual contact points)."""
    types = lcm_types()
    msg = types.contact_estimate_t()
    msg.utime = int(utime)
    msg.method = types.contact_estimate_t.METHOD_GROUND_TRUTH
    msg.fit_error = 0.0
    msg.condition_number = 0.0
    msg.num_contacts = len(contacts)
    msg.contacts = list(contacts)
    msg.num_alternatives = len(alternatives)
    msg.alternatives = list(alternatives)
    return msg.encode()


# The same bytes with one struct.pack per message: contact-sim writes two
# messages a sample, and the generated encoders (an object, a BytesIO and
# a pack per field) were a third of its time. tests/python/
# test_fast_encoders.py holds them to the generated encoders byte for byte.

_JOINT_STATE_STRUCTS = {}  # n -> struct of joint_state_t with n joints
_ESTIMATE_HEAD = struct.Struct(">8sqbddi")  # fingerprint .. num_contacts
_POINT_HEAD = struct.Struct(">iI")  # link_index, link_name length + 1
_POINT_VALUES = struct.Struct(">11d")  # point_link, point_base, force_base, probability, spread
_NO_ALTERNATIVES = struct.pack(">i", 0)


def pack_joint_state(utime, q, v, tau):
    """encode_joint_state's bytes (joint_state_t) by one struct.pack; q, v
    and tau of the same length n."""
    n = len(q)
    if len(v) != n or len(tau) != n:
        raise ValueError(f"joint state sizes differ: q {n}, v {len(v)}, tau {len(tau)}")
    packer = _JOINT_STATE_STRUCTS.get(n)
    if packer is None:
        packer = struct.Struct(">8sqi%dd" % (3 * n))
        _JOINT_STATE_STRUCTS[n] = packer
    fingerprint = lcm_types().joint_state_t._get_packed_fingerprint()
    return packer.pack(fingerprint, int(utime), n, *q, *v, *tau)


def pack_ground_truth(utime, contact=None):
    """encode_ground_truth's bytes for no contact (contact None) or one:
    contact = (link_index, link_name, point_link, point_base, force_base[,
    probability 1.0[, spread 0.0]]), the arguments of make_contact_point."""
    types = lcm_types()
    fingerprint = types.contact_estimate_t._get_packed_fingerprint()
    method = types.contact_estimate_t.METHOD_GROUND_TRUTH
    head = _ESTIMATE_HEAD.pack(
        fingerprint, int(utime), method, 0.0, 0.0, 0 if contact is None else 1
    )
    if contact is None:
        return head + _NO_ALTERNATIVES
    link_index, link_name, point_link, point_base, force_base, *rest = contact
    probability, spread = (list(rest) + [1.0, 0.0][len(rest) :])[:2]
    for name, value in (
        ("point_link", point_link),
        ("point_base", point_base),
        ("force_base", force_base),
    ):
        if len(value) != 3:
            raise ValueError(f"{name} has {len(value)} components, not 3")
    name = str(link_name).encode("utf-8")
    return b"".join(
        (
            head,
            _POINT_HEAD.pack(int(link_index), len(name) + 1),
            name,
            b"\0",
            _POINT_VALUES.pack(
                *point_link, *point_base, *force_base, float(probability), float(spread)
            ),
            _NO_ALTERNATIVES,
        )
    )


# --------------------------------------------------------------------------
# Keys.


class KeyFileError(ValueError):
    """A key file that must not be used; the message says why."""


#: Shortest key contactd accepts, bytes.
MIN_KEY_BYTES = 16


def read_key_file(path):
    """The bytes of a shared-secret key file.

    Refuses (KeyFileError) a file that is missing, not a regular file,
    readable or writable by group or others (mode & 0o077: chmod 600 it), or
    shorter than 16 bytes. The key is the content with trailing white space
    (newline, carriage return, space, tab) removed, as contactd reads it
    (`openssl rand -hex 32 > FILE` makes a good one).
    """
    path = pathlib.Path(path)
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError as exc:
        raise KeyFileError(f"key file {path}: cannot open: {exc.strerror}") from exc
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {path}: not a regular file")
        if st.st_mode & 0o077:
            raise KeyFileError(
                f"key file {path}: permissions {st.st_mode & 0o777:04o} let "
                f"group or others access the key; chmod 600 {path}"
            )
        chunks = []
        while True:
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            chunks.append(chunk)
    finally:
        os.close(fd)
    key = b"".join(chunks).rstrip(b"\n\r \t")
    if not key:
        raise KeyFileError(f"key file {path}: empty")
    if len(key) < MIN_KEY_BYTES:
        raise KeyFileError(
            f"key file {path}: a key needs at least {MIN_KEY_BYTES} bytes, got {len(key)}"
        )
    return key
