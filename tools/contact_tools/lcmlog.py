"""LCM helpers: the generated types, encoding, log writing and reading.

The Python LCM types (package `contact_estimation`) are generated at build
time by CMake into build/lcm_py. `lcm_types()` finds them on sys.path, else
in the directory named by the environment variable CONTACT_LCM_PY, else in
<repo>/build/lcm_py next to this source tree.
"""

import importlib
import os
import pathlib
import sys

import lcm
import numpy as np

#: Default channel of joint_state_t.
JOINT_CHANNEL = "JOINT_STATE"
#: Default channel of the simulator's ground truth (contact_estimate_t).
TRUTH_CHANNEL = "CONTACT_TRUTH"
#: Default LCM URL: multicast that stays on this host.
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"

_TYPES = None


def lcm_types():
    """The generated `contact_estimation` package (imported once)."""
    global _TYPES
    if _TYPES is not None:
        return _TYPES
    candidates = []
    if os.environ.get("CONTACT_LCM_PY"):
        candidates.append(pathlib.Path(os.environ["CONTACT_LCM_PY"]))
    candidates.append(pathlib.Path(__file__).resolve().parents[2]
                      / "build" / "lcm_py")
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
        "holding contact_estimation/ (looked in "
        + ", ".join(str(c) for c in candidates) + ")")


def encode_joint_state(utime, q, v, tau):
    """joint_state_t bytes for one sample (sizes n, rad, rad/s, N m)."""
    msg = lcm_types().joint_state_t()
    msg.utime = int(utime)
    msg.num_joints = len(q)
    msg.position = [float(x) for x in q]
    msg.velocity = [float(x) for x in v]
    msg.torque = [float(x) for x in tau]
    return msg.encode()


def make_contact_point(link_index, link_name, point_link, point_base,
                       force_base, probability=1.0, spread=0.0):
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


def encode_ground_truth(utime, contacts):
    """contact_estimate_t bytes, METHOD_GROUND_TRUTH, for a list of
    contact_point_t (empty: no contact)."""
    types = lcm_types()
    msg = types.contact_estimate_t()
    msg.utime = int(utime)
    msg.method = types.contact_estimate_t.METHOD_GROUND_TRUTH
    msg.fit_error = 0.0
    msg.condition_number = 0.0
    msg.num_contacts = len(contacts)
    msg.contacts = list(contacts)
    msg.num_alternatives = 0
    msg.alternatives = []
    return msg.encode()


class LogWriter:
    """Writes events to an LCM log file (overwrites an existing file)."""

    def __init__(self, path):
        self.path = pathlib.Path(path)
        self._log = lcm.EventLog(str(self.path), "w", overwrite=True)

    def publish(self, channel, utime, data):
        """Write one event with log timestamp utime, us."""
        self._log.write_event(int(utime), channel, data)

    def close(self):
        self._log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class LcmPublisher:
    """Publishes events on an LCM URL (the utime argument is unused)."""

    def __init__(self, url=DEFAULT_LCM_URL):
        self.url = url
        self._lcm = lcm.LCM(url)

    def publish(self, channel, utime, data):
        del utime
        self._lcm.publish(channel, data)

    def close(self):
        self._lcm = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_events(path, channels=None):
    """Yield (log utime us, channel, bytes) of a log, optionally filtered by
    a collection of channel names."""
    log = lcm.EventLog(str(path), "r")
    try:
        for event in log:
            if channels is None or event.channel in channels:
                yield event.timestamp, event.channel, event.data
    finally:
        log.close()


def read_joint_states(path, channel=JOINT_CHANNEL):
    """All joint_state_t of a channel as arrays.

    Returns a dict: utime (k,) int64 us, position, velocity, torque (k, n).
    """
    decode = lcm_types().joint_state_t.decode
    utime, pos, vel, tau = [], [], [], []
    for _, _, data in read_events(path, (channel,)):
        msg = decode(data)
        utime.append(msg.utime)
        pos.append(msg.position)
        vel.append(msg.velocity)
        tau.append(msg.torque)
    return {"utime": np.array(utime, dtype=np.int64),
            "position": np.array(pos, dtype=float),
            "velocity": np.array(vel, dtype=float),
            "torque": np.array(tau, dtype=float)}


def read_contact_estimates(path, channel=TRUTH_CHANNEL):
    """All contact_estimate_t of a channel, decoded, in log order."""
    decode = lcm_types().contact_estimate_t.decode
    return [decode(data) for _, _, data in read_events(path, (channel,))]


def first_contact_arrays(estimates):
    """Arrays of the first contact of each contact_estimate_t.

    Returns a dict: utime (k,), num_contacts (k,), link_index (k,) (0 when
    none), point_link, point_base, force_base (k, 3) (NaN when none).
    """
    k = len(estimates)
    out = {"utime": np.array([e.utime for e in estimates], dtype=np.int64),
           "num_contacts": np.array([e.num_contacts for e in estimates],
                                    dtype=np.int64),
           "link_index": np.zeros(k, dtype=np.int64)}
    for key in ("point_link", "point_base", "force_base"):
        out[key] = np.full((k, 3), np.nan)
    for i, e in enumerate(estimates):
        if e.num_contacts > 0:
            c = e.contacts[0]
            out["link_index"][i] = c.link_index
            out["point_link"][i] = c.point_link
            out["point_base"][i] = c.point_base
            out["force_base"][i] = c.force_base
    return out
