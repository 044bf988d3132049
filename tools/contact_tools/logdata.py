"""Read one LCM log of the contact estimator into numpy arrays per channel.

`read_log(path)` returns a `LogData` holding, for each channel it found,
time-ordered arrays (time along the first axis):

* ``joint``     JOINT_STATE        joint_state_t            `JointStates`
* ``truth``     CONTACT_TRUTH      contact_estimate_t (2)   `Estimates`
* ``residual``  CONTACT_RESIDUAL   residual_t               `Residuals`
* ``pinv``      CONTACT_PINV       contact_estimate_t (0)   `Estimates`
* ``cpf``       CONTACT_CPF        contact_estimate_t (1)   `Estimates`
* ``particles`` CONTACT_PARTICLES  contact_particles_t      `Particles`
* ``status``    CONTACT_STATUS     contactd_status_t        `Status`

A channel missing from the log gives None (a log recorded on the real robot
has no truth). Times: ``utime`` is the message's own utime (us), ``t`` is
seconds from the log's first utime (`LogData.t0_utime`: the earliest utime of
the joint states, truth, residual and estimates), ``recv_utime`` is the log
event's timestamp (receive time, us).

A log that cannot be read (missing, truncated mid-event, garbage between
events, an event that does not decode as its channel's type) raises
`LogError`, whose message names the file, the event number and the channel.
"""

import dataclasses
import io
import pathlib
import sys
import time
from collections import Counter
from typing import Dict, List, Optional

import lcm
import numpy as np

from contact_tools import lcmlog

#: Channel names of the system (platform contract).
JOINT_CHANNEL = "JOINT_STATE"
TRUTH_CHANNEL = "CONTACT_TRUTH"
RESIDUAL_CHANNEL = "CONTACT_RESIDUAL"
PINV_CHANNEL = "CONTACT_PINV"
CPF_CHANNEL = "CONTACT_CPF"
PARTICLES_CHANNEL = "CONTACT_PARTICLES"
STATUS_CHANNEL = "CONTACT_STATUS"

#: Role in LogData -> default channel name.
DEFAULT_CHANNELS = {
    "joint": JOINT_CHANNEL,
    "truth": TRUTH_CHANNEL,
    "residual": RESIDUAL_CHANNEL,
    "pinv": PINV_CHANNEL,
    "cpf": CPF_CHANNEL,
    "particles": PARTICLES_CHANNEL,
    "status": STATUS_CHANNEL,
}

#: Role -> name of the generated LCM type carried on it.
ROLE_TYPES = {
    "joint": "joint_state_t",
    "truth": "contact_estimate_t",
    "residual": "residual_t",
    "pinv": "contact_estimate_t",
    "cpf": "contact_estimate_t",
    "particles": "contact_particles_t",
    "status": "contactd_status_t",
}

#: contact_estimate_t method codes.
METHOD_PSEUDOINVERSE = 0
METHOD_PARTICLE_FILTER = 1
METHOD_GROUND_TRUTH = 2

# Size of an LCM log event header: sync word, event number, timestamp,
# channel length, data length (4 + 8 + 8 + 4 + 4 bytes).
_EVENT_HEADER_BYTES = 28


class LogError(Exception):
    """A log that cannot be read; the message names file, event, channel."""


# --------------------------------------------------------------------------
# Arrays per channel.

@dataclasses.dataclass
class JointStates:
    """joint_state_t samples: utime (k,) us, t (k,) s, recv_utime (k,) us;
    position (k, n) rad, velocity (k, n) rad/s, torque (k, n) N m."""

    utime: np.ndarray
    t: np.ndarray
    recv_utime: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray

    def __len__(self):
        return len(self.utime)


@dataclasses.dataclass
class Residuals:
    """residual_t samples: utime, t, recv_utime (k,); residual (k, n) N m;
    threshold (k, n) N m; in_contact (k,) bool; link_index (k,) (0 none)."""

    utime: np.ndarray
    t: np.ndarray
    recv_utime: np.ndarray
    residual: np.ndarray
    threshold: np.ndarray
    in_contact: np.ndarray
    link_index: np.ndarray

    def __len__(self):
        return len(self.utime)


@dataclasses.dataclass
class Estimates:
    """contact_estimate_t samples of one method, as arrays.

    Modes: mode 0 is contacts[0] (the answer; for the particle filter the
    most probable mode), modes 1..M-1 are alternatives[0..] (most probable
    first). Width M = 1 + the largest num_alternatives in the log. Unused
    entries are link 0, NaN points/forces, probability and spread NaN.

    utime, t, recv_utime (k,); method (k,) int; fit_error (k,) N m;
    condition_number (k,); num_contacts (k,) int; num_alternatives (k,) int;
    mode_link (k, M) int (1..n, 0 none); mode_point_link (k, M, 3) m, link
    frame; mode_point_base (k, M, 3) m; mode_force_base (k, M, 3) N;
    mode_probability (k, M); mode_spread (k, M) m.
    """

    utime: np.ndarray
    t: np.ndarray
    recv_utime: np.ndarray
    method: np.ndarray
    fit_error: np.ndarray
    condition_number: np.ndarray
    num_contacts: np.ndarray
    num_alternatives: np.ndarray
    mode_link: np.ndarray
    mode_point_link: np.ndarray
    mode_point_base: np.ndarray
    mode_force_base: np.ndarray
    mode_probability: np.ndarray
    mode_spread: np.ndarray

    def __len__(self):
        return len(self.utime)

    @property
    def num_modes(self):
        """M: 1 + the largest number of alternatives."""
        return self.mode_link.shape[1]

    @property
    def has_contact(self):
        """(k,) bool: the estimate reports a contact."""
        return self.num_contacts > 0

    @property
    def link_index(self):
        """(k,) link of contacts[0] (0 none)."""
        return self.mode_link[:, 0]

    @property
    def point_link(self):
        """(k, 3) m, contacts[0] in its link's frame (NaN none)."""
        return self.mode_point_link[:, 0]

    @property
    def point_base(self):
        """(k, 3) m, contacts[0] in the base frame (NaN none)."""
        return self.mode_point_base[:, 0]

    @property
    def force_base(self):
        """(k, 3) N, force of contacts[0], base frame (NaN none)."""
        return self.mode_force_base[:, 0]

    @property
    def probability(self):
        """(k,) probability of contacts[0] (NaN none)."""
        return self.mode_probability[:, 0]

    @property
    def spread(self):
        """(k,) m, spread of contacts[0] (NaN none)."""
        return self.mode_spread[:, 0]

    @property
    def alternatives(self):
        """Number of alternative mode columns (M - 1)."""
        return self.num_modes - 1

    @classmethod
    def from_arrays(cls, utime, link_index, point_link, force_base,
                    point_base=None, probability=None, spread=None,
                    alt_link=None, alt_point_link=None, alt_force_base=None,
                    alt_probability=None, alt_spread=None, method=0,
                    t0_utime=None):
        """Estimates from plain arrays (for benchmarks without a log).

        utime (k,) us; link_index (k,) (0: no contact that sample);
        point_link, force_base, point_base (k, 3) m, N, m; probability,
        spread (k,) (default 1 and 0); alt_link (k, A) (0: no alternative
        in that column), alt_point_link, alt_force_base (k, A, 3),
        alt_probability, alt_spread (k, A): optional alternatives.
        """
        utime = np.asarray(utime, dtype=np.int64).reshape(-1)
        k = len(utime)
        first_link = np.asarray(link_index, dtype=np.int64).reshape(k)
        if alt_link is None:
            alt_link = np.zeros((k, 0), dtype=np.int64)
        alt_link = np.asarray(alt_link, dtype=np.int64).reshape(k, -1)
        a = alt_link.shape[1]
        mode_link = np.concatenate([first_link[:, None], alt_link], axis=1)
        used = mode_link > 0

        def stack(first, alt, default, width):
            tail = (width,) if width else ()
            out = np.full((k, 1 + a) + tail, np.nan)
            out[:, 0] = (np.broadcast_to(default, (k,) + tail)
                         if first is None
                         else np.asarray(first, float).reshape((k,) + tail))
            if a:
                out[:, 1:] = (np.broadcast_to(default, (k, a) + tail)
                              if alt is None
                              else np.asarray(alt, float).reshape(
                                  (k, a) + tail))
            out[~used] = np.nan
            return out

        t0 = t0_utime if t0_utime is not None else (utime[0] if k else 0)
        return cls(
            utime=utime, t=(utime - t0) * 1e-6, recv_utime=utime.copy(),
            method=np.full(k, method, dtype=np.int64),
            fit_error=np.zeros(k), condition_number=np.zeros(k),
            num_contacts=used[:, 0].astype(np.int64),
            num_alternatives=used[:, 1:].sum(axis=1).astype(np.int64),
            mode_link=np.where(used, mode_link, 0),
            mode_point_link=stack(point_link, alt_point_link, np.nan, 3),
            mode_point_base=stack(point_base, None, np.nan, 3),
            mode_force_base=stack(force_base, alt_force_base, np.nan, 3),
            mode_probability=stack(probability, alt_probability, 1.0, 0),
            mode_spread=stack(spread, alt_spread, 0.0, 0))


@dataclasses.dataclass
class Particles:
    """contact_particles_t messages (decimated): utime, t, recv_utime,
    link_index, num_particles (k,); point_link: list of (m_i, 3) arrays, m,
    link frame; weight: list of (m_i,) arrays."""

    utime: np.ndarray
    t: np.ndarray
    recv_utime: np.ndarray
    link_index: np.ndarray
    num_particles: np.ndarray
    point_link: List[np.ndarray]
    weight: List[np.ndarray]

    def __len__(self):
        return len(self.utime)


@dataclasses.dataclass
class Status:
    """contactd_status_t messages: utime, t, recv_utime (k,); received,
    accepted, resets (k,) totals; in_contact, filter_active (k,) bool;
    link_index, num_particles (k,); cycle_us_p50/p99/max (k,) us; state:
    list of str; rejected: per reason name, (k,) totals (0 where absent)."""

    utime: np.ndarray
    t: np.ndarray
    recv_utime: np.ndarray
    received: np.ndarray
    accepted: np.ndarray
    resets: np.ndarray
    in_contact: np.ndarray
    link_index: np.ndarray
    filter_active: np.ndarray
    num_particles: np.ndarray
    cycle_us_p50: np.ndarray
    cycle_us_p99: np.ndarray
    cycle_us_max: np.ndarray
    state: List[str]
    rejected: Dict[str, np.ndarray]

    def __len__(self):
        return len(self.utime)


@dataclasses.dataclass
class LogData:
    """Everything read from one log (channels absent from it are None).

    path; t0_utime (us, origin of every ``t``); counts: events per channel
    (all channels, known or not); link_names: link index -> URDF link name,
    as seen in the contact points.
    """

    path: pathlib.Path
    t0_utime: int
    counts: Dict[str, int]
    link_names: Dict[int, str]
    joint: Optional[JointStates] = None
    truth: Optional[Estimates] = None
    residual: Optional[Residuals] = None
    pinv: Optional[Estimates] = None
    cpf: Optional[Estimates] = None
    particles: Optional[Particles] = None
    status: Optional[Status] = None

    @property
    def name(self):
        """Scenario name: the log file's stem."""
        return log_stem(self.path)

    def estimates(self, method):
        """The Estimates of "pinv" or "cpf" (None if absent)."""
        return {"pinv": self.pinv, "cpf": self.cpf, "truth": self.truth}[
            method]


def log_stem(path):
    """File name without its extension(s) .lcmlog / .lcm / .log."""
    name = pathlib.Path(path).name
    for ext in (".lcmlog", ".lcm", ".log"):
        if name.endswith(ext) and len(name) > len(ext):
            return name[:-len(ext)]
    return pathlib.Path(path).stem


# --------------------------------------------------------------------------
# Reading.

def iter_events(path, progress=None):
    """Yield (event number, log timestamp us, channel, data) of a log.

    Checks that the events tile the file exactly: bytes skipped between
    events (garbage, a damaged header) or a file that ends mid-event raise
    LogError naming the file, the event number and the byte offset.
    progress: optional callable(fraction 0..1) called about once a second.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such log file")
    try:
        log = lcm.EventLog(str(path), "r")
    except (IOError, OSError, ValueError) as exc:
        raise LogError(f"{path}: cannot open as an LCM log: {exc}") from exc
    try:
        size = log.size()
        end = 0
        index = 0
        last_report = time.monotonic()
        while True:
            event = log.read_next_event()
            if event is None:
                break
            channel = event.channel
            if isinstance(channel, bytes):
                channel = channel.decode("utf-8", "replace")
            length = (_EVENT_HEADER_BYTES + len(channel.encode("utf-8"))
                      + len(event.data))
            start = log.tell() - length
            if start != end:
                where = ("before the first event" if index == 0
                         else f"after event {index - 1}")
                raise LogError(
                    f"{path}: corrupt log: {start - end} bytes that are not "
                    f"an LCM event at offset {end} ({where}; next event "
                    f"{index} on channel {channel!r} at offset {start})")
            end = start + length
            yield index, event.timestamp, channel, event.data
            index += 1
            if progress is not None and time.monotonic() - last_report > 1.0:
                last_report = time.monotonic()
                progress(end / size if size else 1.0)
        if end != size:
            if index == 0:
                raise LogError(
                    f"{path}: not an LCM log ({size} bytes, no event found)")
            raise LogError(
                f"{path}: truncated or corrupt log: event {index} (after "
                f"event {index - 1}) at offset {end} is incomplete or "
                f"unreadable ({size - end} bytes left of {size})")
        if index == 0:
            raise LogError(f"{path}: the log is empty (no events)")
    finally:
        log.close()


def _decode(types, type_name, data, path, index, channel):
    """Decode one event, checking it uses the whole buffer."""
    cls = getattr(types, type_name)
    buf = io.BytesIO(data)
    try:
        msg = cls.decode(buf)
    except Exception as exc:  # generated decode: ValueError, struct.error
        reason = str(exc) or type(exc).__name__
        if len(data) >= 8 and data[:8] != cls._get_packed_fingerprint():
            reason = "fingerprint mismatch (not a " + type_name + ")"
        raise LogError(f"{path}: event {index} on channel {channel!r}: "
                       f"cannot decode as {type_name}: {reason}") from exc
    if buf.tell() != len(data):
        raise LogError(f"{path}: event {index} on channel {channel!r}: "
                       f"{len(data) - buf.tell()} bytes left over after "
                       f"decoding a {type_name}")
    bad = _check_sizes(type_name, msg)
    if bad:
        raise LogError(f"{path}: event {index} on channel {channel!r}: "
                       f"invalid {type_name}: {bad}")
    return msg


def _check_sizes(type_name, msg):
    """Why a decoded message's length fields are inconsistent, or ''."""
    if type_name in ("joint_state_t", "residual_t"):
        if msg.num_joints < 0:
            return f"num_joints {msg.num_joints} < 0"
    elif type_name == "contact_estimate_t":
        if msg.num_contacts < 0 or msg.num_alternatives < 0:
            return (f"num_contacts {msg.num_contacts}, num_alternatives "
                    f"{msg.num_alternatives}")
    elif type_name == "contact_particles_t":
        if msg.num_particles < 0:
            return f"num_particles {msg.num_particles} < 0"
    elif type_name == "contactd_status_t":
        if msg.num_reasons < 0:
            return f"num_reasons {msg.num_reasons} < 0"
    return ""


def read_log(path, channels=None, progress=False):
    """Read a log into a LogData.

    channels: optional dict role -> channel name overriding DEFAULT_CHANNELS
    (roles: joint, truth, residual, pinv, cpf, particles, status).
    progress: True to print progress on stderr, or a callable(str).
    Raises LogError for an unreadable log (see module doc).
    """
    path = pathlib.Path(path)
    roles = dict(DEFAULT_CHANNELS)
    if channels:
        unknown = set(channels) - set(roles)
        if unknown:
            raise ValueError(f"unknown channel roles: {sorted(unknown)}")
        roles.update(channels)
    by_channel = {}
    for role, channel in roles.items():
        by_channel.setdefault(channel, []).append(role)
    try:
        types = lcmlog.lcm_types()
    except ImportError as exc:
        raise LogError(str(exc)) from exc

    report = _progress_callback(progress, path)
    raw = {role: [] for role in roles}
    counts = Counter()
    for index, stamp, channel, data in iter_events(path, report):
        counts[channel] += 1
        for role in by_channel.get(channel, ()):
            msg = _decode(types, ROLE_TYPES[role], data, path, index, channel)
            raw[role].append((stamp, msg, index))
    if report is not None:
        report(1.0)

    t0 = _time_origin(raw)
    link_names = {}
    out = LogData(path=path, t0_utime=t0, counts=dict(counts),
                  link_names=link_names)
    builders = {"joint": _joint_states, "residual": _residuals,
                "particles": _particles, "status": _status}
    for role, items in raw.items():
        if not items:
            continue
        try:
            if role in builders:
                value = builders[role](items, t0)
            else:
                value = _estimates(items, t0, link_names)
        except ValueError as exc:
            raise LogError(f"{path}: channel {roles[role]!r}: inconsistent "
                           f"messages: {exc}") from exc
        setattr(out, role, value)
    return out


def _progress_callback(progress, path):
    if not progress:
        return None
    if callable(progress):
        say = progress
    else:
        def say(text):
            print(text, file=sys.stderr, flush=True)

    def report(fraction):
        say(f"reading {path.name}: {100.0 * fraction:.0f} %")
    return report


def _time_origin(raw):
    """Earliest utime of the time-series channels (status excluded: its
    utime is 0 before the first accepted sample)."""
    firsts = [min(msg.utime for _, msg, _ in raw[role])
              for role in ("joint", "truth", "residual", "pinv", "cpf")
              if raw[role]]
    if not firsts:
        firsts = [min(msg.utime for _, msg, _ in items)
                  for items in raw.values() if items]
    return int(min(firsts)) if firsts else 0


def _times(items, t0):
    utime = np.array([msg.utime for _, msg, _ in items], dtype=np.int64)
    recv = np.array([stamp for stamp, _, _ in items], dtype=np.int64)
    return utime, (utime - t0) * 1e-6, recv


def _rows(items, field, width_field):
    """Stack a per-message array field into (k, n), checking n is fixed."""
    widths = {getattr(msg, width_field) for _, msg, _ in items}
    if len(widths) > 1:
        raise ValueError(f"{width_field} changes within the log: "
                         f"{sorted(widths)}")
    n = widths.pop()
    arr = np.array([getattr(msg, field) for _, msg, _ in items], dtype=float)
    return arr.reshape(len(items), n)


def _joint_states(items, t0):
    utime, t, recv = _times(items, t0)
    return JointStates(utime=utime, t=t, recv_utime=recv,
                       position=_rows(items, "position", "num_joints"),
                       velocity=_rows(items, "velocity", "num_joints"),
                       torque=_rows(items, "torque", "num_joints"))


def _residuals(items, t0):
    utime, t, recv = _times(items, t0)
    return Residuals(
        utime=utime, t=t, recv_utime=recv,
        residual=_rows(items, "residual", "num_joints"),
        threshold=_rows(items, "threshold", "num_joints"),
        in_contact=np.array([msg.in_contact != 0 for _, msg, _ in items],
                            dtype=bool),
        link_index=np.array([msg.link_index for _, msg, _ in items],
                            dtype=np.int64))


def _estimates(items, t0, link_names):
    utime, t, recv = _times(items, t0)
    k = len(items)
    m = 1 + max(msg.num_alternatives for _, msg, _ in items)
    link = np.zeros((k, m), dtype=np.int64)
    p_link = np.full((k, m, 3), np.nan)
    p_base = np.full((k, m, 3), np.nan)
    f_base = np.full((k, m, 3), np.nan)
    prob = np.full((k, m), np.nan)
    spread = np.full((k, m), np.nan)
    for i, (_, msg, _) in enumerate(items):
        modes = ([msg.contacts[0]] if msg.num_contacts > 0 else [None])
        modes += list(msg.alternatives)
        for j, c in enumerate(modes):
            if c is None:
                continue
            link[i, j] = c.link_index
            p_link[i, j] = c.point_link
            p_base[i, j] = c.point_base
            f_base[i, j] = c.force_base
            prob[i, j] = c.probability
            spread[i, j] = c.spread
            if c.link_name and c.link_index not in link_names:
                link_names[c.link_index] = c.link_name
    col = lambda name, dtype: np.array(  # noqa: E731
        [getattr(msg, name) for _, msg, _ in items], dtype=dtype)
    return Estimates(
        utime=utime, t=t, recv_utime=recv, method=col("method", np.int64),
        fit_error=col("fit_error", float),
        condition_number=col("condition_number", float),
        num_contacts=col("num_contacts", np.int64),
        num_alternatives=col("num_alternatives", np.int64),
        mode_link=link, mode_point_link=p_link, mode_point_base=p_base,
        mode_force_base=f_base, mode_probability=prob, mode_spread=spread)


def _particles(items, t0):
    utime, t, recv = _times(items, t0)
    points, weights = [], []
    for _, msg, _ in items:
        m = msg.num_particles
        points.append(np.array(msg.point_link, dtype=float).reshape(m, 3))
        weights.append(np.array(msg.weight, dtype=float).reshape(m))
    return Particles(
        utime=utime, t=t, recv_utime=recv,
        link_index=np.array([msg.link_index for _, msg, _ in items],
                            dtype=np.int64),
        num_particles=np.array([msg.num_particles for _, msg, _ in items],
                               dtype=np.int64),
        point_link=points, weight=weights)


def _status(items, t0):
    utime, t, recv = _times(items, t0)
    col = lambda name, dtype: np.array(  # noqa: E731
        [getattr(msg, name) for _, msg, _ in items], dtype=dtype)
    reasons = []
    for _, msg, _ in items:
        for reason in msg.reject_reason:
            if reason not in reasons:
                reasons.append(reason)
    rejected = {r: np.zeros(len(items), dtype=np.int64) for r in reasons}
    for i, (_, msg, _) in enumerate(items):
        for reason, count in zip(msg.reject_reason, msg.rejected):
            rejected[reason][i] = count
    return Status(
        utime=utime, t=t, recv_utime=recv, received=col("received", np.int64),
        accepted=col("accepted", np.int64), resets=col("resets", np.int64),
        in_contact=col("in_contact", bool),
        link_index=col("link_index", np.int64),
        filter_active=col("filter_active", bool),
        num_particles=col("num_particles", np.int64),
        cycle_us_p50=col("cycle_us_p50", float),
        cycle_us_p99=col("cycle_us_p99", float),
        cycle_us_max=col("cycle_us_max", float),
        state=[msg.state for _, msg, _ in items], rejected=rejected)


def most_frequent_link(links):
    """Most frequent non-zero link index of an int array, 0 if none (ties:
    the smaller index)."""
    links = np.asarray(links)
    links = links[links > 0]
    if links.size == 0:
        return 0
    values, counts = np.unique(links, return_counts=True)
    return int(values[np.argmax(counts)])
