"""LCM log files of the contact estimator: the one checked reader and writer.

Every log file the tools read or write goes through this module; nothing
hands a log to lcm.EventLog, whose C reader trusts the event header (it
allocates datalen + 1 bytes straight from it: a damaged header crashes the
process).

The format (LCM event log): events back to back, each a big-endian header
-- uint32 sync word 0xEDA1DA01, int64 event number, int64 timestamp (us),
int32 channel length, int32 data length -- then the channel name and the
data. The reader (`iter_events`, `read_events`, `read_log`) parses it in pure
Python (iter_events from a memory map, read_log from the file's bytes) and
checks every header (channel length 1..1024, data length 0..min(bytes left,
64 MiB)). Damage (a bad header, bytes that
are not an event, a file cut mid-event) raises `LogError` naming the file,
the byte offset and the event; with allow_damaged=True the reader skips to
the next sync word whose header is valid, records a `Damage` (offset, bytes
skipped, reason) and goes on. The writer (`LogWriter`) encodes whole events
itself, buffers them, detects failed or short writes (`LogWriteError`) and
truncates the file back to its last whole event.

`read_log(path)` returns a `LogData` holding, for each channel it found,
time-ordered arrays (time along the first axis):

* ``joint``     JOINT_STATE        joint_state_v2_t / joint_state_t  `JointStates`
* ``truth``     CONTACT_TRUTH      contact_estimate_t (2)   `Estimates`
* ``residual``  CONTACT_RESIDUAL   residual_t               `Residuals`
* ``pinv``      CONTACT_PINV       contact_estimate_t (0)   `Estimates`
* ``cpf``       CONTACT_CPF        contact_estimate_t (1)   `Estimates`
* ``particles`` CONTACT_PARTICLES  contact_particles_t      `Particles`
* ``status``    CONTACT_STATUS     contactd_status_v2_t / contactd_status_t
  `Status`

(channel names: `contract`; a channel carrying two types is decoded by each
message's fingerprint). read_log decodes the messages of each channel in
bulk with numpy (big-endian structured dtypes; see `_read_log_bulk`); the
generated LCM decoders, one message at a time, stay as the reference
(`read_log(..., decoder="generated")`: the same LogData and the same
errors, tests/python/test_logdata_bulk.py). A channel missing from the log gives None (a log
recorded on the real robot has no truth). Times: ``utime`` is the message's
own utime (us), ``t`` is seconds from the log's first utime
(`LogData.t0_utime`: the earliest utime of the joint states, truth, residual
and estimates), ``recv_utime`` is the log event's timestamp (receive time,
us).

A log that cannot be read (missing, truncated mid-event, garbage between
events, an event that does not decode as its channel's type) raises
`LogError`, whose message names the file, the event number and the channel
or byte offset.
"""

import dataclasses
import errno
import io
import mmap
import os
import pathlib
import struct
import sys
import time
from collections import Counter

import numpy as np

from contact_tools import contract
from contact_tools.contract import lcm_types  # noqa: F401  (re-export)

#: Role in LogData -> default channel name.
DEFAULT_CHANNELS = dict(contract.ROLE_CHANNELS)

#: Role -> names of the generated LCM types carried on it (by fingerprint).
ROLE_TYPES = contract.ROLE_TYPES

#: contact_estimate_t method codes.
METHOD_PSEUDOINVERSE = contract.METHOD_PSEUDOINVERSE
METHOD_PARTICLE_FILTER = contract.METHOD_PARTICLE_FILTER
METHOD_GROUND_TRUTH = contract.METHOD_GROUND_TRUTH

#: Sync word opening every event.
SYNC = 0xEDA1DA01
_SYNC_BYTES = struct.pack(">I", SYNC)
# Event header: sync, event number, timestamp, channel length, data length.
_HEADER = struct.Struct(">Iqqii")
EVENT_HEADER_BYTES = _HEADER.size  # 28
#: Largest channel name length the reader accepts, bytes.
MAX_CHANNEL_BYTES = 1024
#: Largest event data the reader accepts, bytes.
MAX_DATA_BYTES = 64 * 2**20


class LogError(Exception):
    """A log that cannot be read; the message names file, offset, event."""


class LogWriteError(LogError, OSError):
    """A log write that failed (disk full, I/O error); the message names the
    file and the reason. The file ends on its last whole event."""


@dataclasses.dataclass
class Damage:
    """A damaged stretch of a log skipped by allow_damaged reading: byte
    offset, bytes skipped, why, and the index of the event before it (-1:
    none)."""

    offset: int
    skipped: int
    reason: str
    after_event: int


# --------------------------------------------------------------------------
# Arrays per channel.


@dataclasses.dataclass
class JointStates:
    """joint_state_v2_t / joint_state_t samples: utime (k,) us, t (k,) s,
    recv_utime (k,) us; position (k, n) rad, velocity (k, n) rad/s, torque
    (k, n) N m; source_id, sequence, mac_length (k,) int (0 for a
    joint_state_t sample)."""

    utime: np.ndarray
    t: np.ndarray
    recv_utime: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray
    source_id: np.ndarray | None = None
    sequence: np.ndarray | None = None
    mac_length: np.ndarray | None = None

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
    def from_arrays(
        cls,
        utime,
        link_index,
        point_link,
        force_base,
        point_base=None,
        probability=None,
        spread=None,
        alt_link=None,
        alt_point_link=None,
        alt_force_base=None,
        alt_probability=None,
        alt_spread=None,
        method=0,
        t0_utime=None,
    ):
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
            out[:, 0] = (
                np.broadcast_to(default, (k,) + tail)
                if first is None
                else np.asarray(first, float).reshape((k,) + tail)
            )
            if a:
                out[:, 1:] = (
                    np.broadcast_to(default, (k, a) + tail)
                    if alt is None
                    else np.asarray(alt, float).reshape((k, a) + tail)
                )
            out[~used] = np.nan
            return out

        t0 = t0_utime if t0_utime is not None else (utime[0] if k else 0)
        return cls(
            utime=utime,
            t=(utime - t0) * 1e-6,
            recv_utime=utime.copy(),
            method=np.full(k, method, dtype=np.int64),
            fit_error=np.zeros(k),
            condition_number=np.zeros(k),
            num_contacts=used[:, 0].astype(np.int64),
            num_alternatives=used[:, 1:].sum(axis=1).astype(np.int64),
            mode_link=np.where(used, mode_link, 0),
            mode_point_link=stack(point_link, alt_point_link, np.nan, 3),
            mode_point_base=stack(point_base, None, np.nan, 3),
            mode_force_base=stack(force_base, alt_force_base, np.nan, 3),
            mode_probability=stack(probability, alt_probability, 1.0, 0),
            mode_spread=stack(spread, alt_spread, 0.0, 0),
        )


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
    point_link: list[np.ndarray]
    weight: list[np.ndarray]

    def __len__(self):
        return len(self.utime)


@dataclasses.dataclass
class Status:
    """contactd_status_v2_t / contactd_status_t messages: utime, t,
    recv_utime (k,); received, accepted, resets (k,) totals; in_contact,
    filter_active (k,) bool; link_index, num_particles (k,);
    cycle_us_p50/p99/max (k,) us; state: list of str; rejected: per reason
    name, (k,) totals (0 where absent); v2 only (0 for a contactd_status_t
    message): timelines, source_id, source_changes, sequence_gaps (k,) int,
    authenticated (k,) bool; version (k,) 1 or 2."""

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
    state: list[str]
    rejected: dict[str, np.ndarray]
    timelines: np.ndarray | None = None
    source_id: np.ndarray | None = None
    source_changes: np.ndarray | None = None
    sequence_gaps: np.ndarray | None = None
    authenticated: np.ndarray | None = None
    version: np.ndarray | None = None

    def __len__(self):
        return len(self.utime)


@dataclasses.dataclass
class LogData:
    """Everything read from one log (channels absent from it are None).

    path; t0_utime (us, origin of every ``t``); counts: events per channel
    (all channels, known or not); link_names: link index -> URDF link name,
    as seen in the contact points; damage: the damaged stretches skipped
    (read with allow_damaged=True; empty otherwise).
    """

    path: pathlib.Path
    t0_utime: int
    counts: dict[str, int]
    link_names: dict[int, str]
    joint: JointStates | None = None
    truth: Estimates | None = None
    residual: Residuals | None = None
    pinv: Estimates | None = None
    cpf: Estimates | None = None
    particles: Particles | None = None
    status: Status | None = None
    damage: list[Damage] = dataclasses.field(default_factory=list)

    @property
    def name(self):
        """Scenario name: the log file's stem."""
        return log_stem(self.path)

    def estimates(self, method):
        """The Estimates of "pinv" or "cpf" (None if absent)."""
        return {"pinv": self.pinv, "cpf": self.cpf, "truth": self.truth}[method]


def log_stem(path):
    """File name without its extension(s) .lcmlog / .lcm / .log."""
    name = pathlib.Path(path).name
    for ext in (".lcmlog", ".lcm", ".log"):
        if name.endswith(ext) and len(name) > len(ext):
            return name[: -len(ext)]
    return pathlib.Path(path).stem


# --------------------------------------------------------------------------
# Reading.


def _check_header(buf, off, size):
    """(event number, timestamp, channel length, data length) of the event
    header at off, or a str saying why it is not a valid one."""
    if size - off < EVENT_HEADER_BYTES:
        return (
            f"{size - off} bytes left, less than an event header "
            f"({EVENT_HEADER_BYTES} bytes): the file is cut"
        )
    sync, number, stamp, chlen, datalen = _HEADER.unpack_from(buf, off)
    if sync != SYNC:
        return f"no sync word (0x{sync:08X} instead of 0x{SYNC:08X})"
    if not 1 <= chlen <= MAX_CHANNEL_BYTES:
        return f"bad header: channel length {chlen} not in [1, {MAX_CHANNEL_BYTES}]"
    left = size - off - EVENT_HEADER_BYTES - chlen
    if left < 0:
        return f"channel length {chlen} runs past the end of the file: the file is cut"
    if datalen < 0 or datalen > MAX_DATA_BYTES:
        return f"bad header: data length {datalen} not in [0, {MAX_DATA_BYTES}]"
    if datalen > left:
        return (
            f"data length {datalen} runs past the end of the file "
            f"({left} bytes left): the file is cut"
        )
    return number, stamp, chlen, datalen


def _resync(buf, off, size, channels):
    """Offset of the next sync word after off whose header is valid (and
    whose channel decodes), or size if none."""
    pos = off + 1
    while True:
        pos = buf.find(_SYNC_BYTES, pos)
        if pos < 0:
            return size
        header = _check_header(buf, pos, size)
        if not isinstance(header, str):
            start = pos + EVENT_HEADER_BYTES
            try:
                _channel(buf, start, header[2], channels)
                return pos
            except UnicodeDecodeError:
                pass
        pos += 1


def _channel(buf, start, chlen, cache):
    raw = buf[start : start + chlen]
    name = cache.get(raw)
    if name is None:
        name = raw.decode("ascii")
        cache[raw] = name
    return name


def _open_log(path):
    """(path, size) of a log file that exists and is not empty, else LogError."""
    path = pathlib.Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such log file")
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if size == 0:
        raise LogError(f"{path}: the log is empty (no events)")
    return path, size


def _scan(buf, size, path, progress, allow_damaged, damage):
    """Yield (event index, log timestamp us, channel, data start, data end)
    of the events in buf (the whole file, size bytes): the checked framing
    shared by iter_events and read_log (see iter_events)."""
    channels = {}
    check = _check_header
    header_bytes = EVENT_HEADER_BYTES
    off = 0
    index = 0
    last_number = None
    last_report = time.monotonic()
    while off < size:
        header = check(buf, off, size)
        name = None
        if not isinstance(header, str):
            number, stamp, chlen, datalen = header
            start = off + header_bytes
            try:
                name = _channel(buf, start, chlen, channels)
            except UnicodeDecodeError:
                header = "bad header: the channel name is not ASCII"
        if name is not None:
            start += chlen
            end = start + datalen
            yield index, stamp, name, start, end
            index += 1
            last_number = number
            off = end
            if progress is not None and time.monotonic() - last_report > 1.0:
                last_report = time.monotonic()
                progress(off / size)
            continue
        reason = header
        where = (
            "the first event" if index == 0 else f"event {index} (after event number {last_number})"
        )
        if not allow_damaged:
            if index == 0 and reason.startswith("no sync"):
                kind = "not an LCM log"
            elif "cut" in reason:
                kind = "truncated log"
            else:
                kind = "corrupt log"
            raise LogError(
                f"{path}: {kind}: {where} at byte offset {off}: {reason} ({size} bytes in the file)"
            )
        nxt = _resync(buf, off, size, channels)
        damage.append(Damage(offset=off, skipped=nxt - off, reason=reason, after_event=index - 1))
        off = nxt
    if index == 0:
        skipped = f"; {len(damage)} damaged stretch(es) skipped" if damage else ""
        raise LogError(f"{path}: not an LCM log ({size} bytes, no event found{skipped})")


def iter_events(path, progress=None, allow_damaged=False, damage=None):
    """Yield (event index, log timestamp us, channel, data bytes) of a log.

    Every header is checked before its lengths are used (see the module
    doc). Damage raises LogError naming the file, the byte offset and the
    event; with allow_damaged the reader resynchronises on the next valid
    header and appends a Damage to the list `damage` (if given).
    progress: optional callable(fraction 0..1) called about once a second.
    """
    path, _ = _open_log(path)
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size == 0:
                raise LogError(f"{path}: the log is empty (no events)")
            buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    if damage is None:
        damage = []
    try:
        for index, stamp, name, start, end in _scan(
            buf, size, path, progress, allow_damaged, damage
        ):
            yield index, stamp, name, buf[start:end]
    finally:
        buf.close()


def read_events(path, channels=None, allow_damaged=False, damage=None):
    """Yield (log utime us, channel, bytes) of a log, optionally filtered by
    a collection of channel names (checked reading, see iter_events)."""
    for _, stamp, channel, data in iter_events(path, allow_damaged=allow_damaged, damage=damage):
        if channels is None or channel in channels:
            yield stamp, channel, data


def describe_damage(path, damage):
    """One line per Damage, naming the file."""
    return [
        f"{path}: damaged log: skipped {d.skipped} bytes at byte offset "
        f"{d.offset} (after event {d.after_event}): {d.reason}"
        for d in damage
    ]


_CLASSES = {}  # type names -> {fingerprint: generated class}


def _decode(types, type_names, data, path, index, channel):
    """Decode one event as whichever of type_names its fingerprint names,
    checking it uses the whole buffer."""
    by_fingerprint = _CLASSES.get(type_names)
    if by_fingerprint is None:
        by_fingerprint = {
            getattr(types, name)._get_packed_fingerprint(): getattr(types, name)
            for name in type_names
        }
        _CLASSES[type_names] = by_fingerprint
    cls = by_fingerprint.get(data[:8])
    if cls is None:
        raise LogError(
            f"{path}: event {index} on channel {channel!r}: "
            f"cannot decode as {' or '.join(type_names)}: "
            "fingerprint mismatch (not a "
            f"{' or '.join(type_names)})"
        )
    type_name = cls.__name__
    buf = io.BytesIO(data)
    try:
        msg = cls.decode(buf)
    except Exception as exc:  # generated decode: ValueError, struct.error
        reason = str(exc) or type(exc).__name__
        raise LogError(
            f"{path}: event {index} on channel {channel!r}: cannot decode as {type_name}: {reason}"
        ) from exc
    if buf.tell() != len(data):
        raise LogError(
            f"{path}: event {index} on channel {channel!r}: "
            f"{len(data) - buf.tell()} bytes left over after "
            f"decoding a {type_name}"
        )
    bad = _check_sizes(type_name, msg)
    if bad:
        raise LogError(f"{path}: event {index} on channel {channel!r}: invalid {type_name}: {bad}")
    return msg


def _check_sizes(type_name, msg):
    """Why a decoded message's length fields are inconsistent, or ''."""
    if type_name in ("joint_state_t", "joint_state_v2_t", "residual_t"):
        if msg.num_joints < 0:
            return f"num_joints {msg.num_joints} < 0"
        if type_name == "joint_state_v2_t" and msg.mac_length not in (0, contract.MAC_LENGTH):
            return f"mac_length {msg.mac_length} (0 or {contract.MAC_LENGTH})"
    elif type_name == "contact_estimate_t":
        if msg.num_contacts < 0 or msg.num_alternatives < 0:
            return f"num_contacts {msg.num_contacts}, num_alternatives {msg.num_alternatives}"
    elif type_name == "contact_particles_t":
        if msg.num_particles < 0:
            return f"num_particles {msg.num_particles} < 0"
    elif type_name in ("contactd_status_t", "contactd_status_v2_t"):
        if msg.num_reasons < 0:
            return f"num_reasons {msg.num_reasons} < 0"
    return ""


def read_log(path, channels=None, progress=False, allow_damaged=False, decoder="numpy"):
    """Read a log into a LogData.

    channels: optional dict role -> channel name overriding DEFAULT_CHANNELS
    (roles: joint, truth, residual, pinv, cpf, particles, status).
    progress: True to print progress on stderr, or a callable(str).
    allow_damaged: skip damaged stretches of the file (listed in
    LogData.damage) instead of raising.
    decoder: "numpy" (default) decodes the messages of each channel in bulk
    (see `_read_log_bulk`); "generated" decodes them one at a time through the
    generated LCM classes (the reference: the same LogData, the same errors;
    on contactd's output for the paper's 12.6 s scenario, 63k events, 1.1 s
    against 0.07-0.1 s). With progress, the bulk reader reports once, at the
    end, for a log without damage (its framing loop does not stop to report).
    Raises LogError for an unreadable log (see module doc).
    """
    if decoder == "generated":
        return _read_log_generated(path, channels, progress, allow_damaged)
    if decoder != "numpy":
        raise ValueError(f"decoder must be 'numpy' or 'generated', not {decoder!r}")
    return _read_log_bulk(path, channels, progress, allow_damaged)


def _read_setup(path, channels):
    """(path, roles, channel -> roles, generated types) of a read_log call."""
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
        types = lcm_types()
    except ImportError as exc:
        raise LogError(str(exc)) from exc
    return path, roles, by_channel, types


def _read_log_generated(path, channels=None, progress=False, allow_damaged=False):
    """read_log through the generated LCM decoders, one message at a time
    (the reference the bulk decoder is tested against).

    channels: optional dict role -> channel name overriding DEFAULT_CHANNELS
    (roles: joint, truth, residual, pinv, cpf, particles, status).
    progress: True to print progress on stderr, or a callable(str).
    allow_damaged: skip damaged stretches of the file (listed in
    LogData.damage) instead of raising.
    Raises LogError for an unreadable log (see module doc).
    """
    path, roles, by_channel, types = _read_setup(path, channels)

    report = _progress_callback(progress, path)
    raw = {role: [] for role in roles}
    counts = Counter()
    damage = []
    for index, stamp, channel, data in iter_events(
        path, report, allow_damaged=allow_damaged, damage=damage
    ):
        counts[channel] += 1
        for role in by_channel.get(channel, ()):
            msg = _decode(types, ROLE_TYPES[role], data, path, index, channel)
            raw[role].append((stamp, msg, index))
    if report is not None:
        report(1.0)

    t0 = _time_origin(raw)
    link_names = {}
    out = LogData(path=path, t0_utime=t0, counts=dict(counts), link_names=link_names, damage=damage)
    builders = {
        "joint": _joint_states,
        "residual": _residuals,
        "particles": _particles,
        "status": _status,
    }
    for role, items in raw.items():
        if not items:
            continue
        try:
            if role in builders:
                value = builders[role](items, t0)
            else:
                value = _estimates(items, t0, link_names)
        except ValueError as exc:
            raise LogError(
                f"{path}: channel {roles[role]!r}: inconsistent messages: {exc}"
            ) from exc
        setattr(out, role, value)
    return out


# --------------------------------------------------------------------------
# Bulk decoding: the messages of a channel at once, with numpy.
#
# The framing is the same checked walk over the event headers (_scan); the
# events of each role are then decoded together: the fixed-layout messages
# (joint_state_t, joint_state_v2_t, residual_t) grouped by fingerprint and
# size and read through one big-endian structured dtype per group; the
# contact_estimate_t (variable: strings and two arrays of contact_point_t)
# all walked field by field in step, each step a vector over the messages;
# contact_particles_t one message at a time with struct.unpack_from and
# np.frombuffer; contactd_status_t (a few a second) through the generated
# decoder. A message the bulk decoders cannot take as it is (an unknown
# fingerprint, a size or length field that does not add up, a negative
# count) goes to the generated decoder, in event order, which raises the
# reference's LogError for it; should one of them decode there after all,
# the whole log is read the reference way (_read_log_generated).


@dataclasses.dataclass
class _RoleEvents:
    """The events of one role: event index, log timestamp, data start and
    end (byte offsets in the file), (k,) int64 each."""

    index: np.ndarray
    stamp: np.ndarray
    start: np.ndarray
    end: np.ndarray

    def __len__(self):
        return len(self.index)


def _take(u8, pos, width):
    """(len(pos), width) uint8: the bytes u8[pos_i : pos_i + width] (each
    pos_i + width <= len(u8)), one row copy each from a strided view."""
    if width == 0 or len(pos) == 0:
        return np.zeros((len(pos), width), dtype=np.uint8)
    return np.lib.stride_tricks.sliding_window_view(u8, width)[pos]


def _fingerprints(u8, ev):
    """(k,) uint64 fingerprint of each event's data (0 when shorter than 8)."""
    fp = np.zeros(len(ev), dtype=np.uint64)
    ok = ev.end - ev.start >= 8
    if ok.any():
        fp[ok] = _take(u8, ev.start[ok], 8).view(">u8").reshape(-1)
    return fp


def _records(u8, ev, rows, dtype):
    """The data of the events `rows` (all dtype.itemsize bytes) as (r,)
    records of dtype."""
    return np.ascontiguousarray(_take(u8, ev.start[rows], dtype.itemsize)).view(dtype)[:, 0]


def _fp_value(types, name):
    return np.uint64(int.from_bytes(getattr(types, name)._get_packed_fingerprint(), "big"))


def _joint_dtype(n, v2, mac):
    fields = [("fp", ">u8"), ("utime", ">i8")]
    if v2:
        fields += [("source_id", ">i8"), ("sequence", ">i8")]
    fields += [("num_joints", ">i4")]
    fields += [(f, ">f8", (n,)) for f in ("position", "velocity", "torque")]
    if v2:
        fields += [("mac_length", ">i4")]
        if mac:
            fields += [("mac", f"V{mac}")]
    return np.dtype(fields)


def _bulk_joint(types, mv, u8, ev):
    """Columns of joint_state_v2_t / joint_state_t events, and the (k,) bool
    of events to hand to the generated decoder."""
    k = len(ev)
    size = ev.end - ev.start
    fp = _fingerprints(u8, ev)
    bad = np.ones(k, dtype=bool)
    cols = {
        name: np.zeros(k, dtype=np.int64)
        for name in ("utime", "source_id", "sequence", "mac_length")
    }
    groups = []  # (rows, n, position, velocity, torque)
    for name, v2 in (("joint_state_v2_t", True), ("joint_state_t", False)):
        of_type = fp == _fp_value(types, name)
        base = 8 + (28 if v2 else 12) + (4 if v2 else 0)  # all but the arrays and mac
        for length in np.unique(size[of_type]).tolist():
            rows = np.flatnonzero(of_type & (size == length))
            layout = None
            for mac in (0, contract.MAC_LENGTH) if v2 else (0,):
                rest = length - base - mac
                if rest >= 0 and rest % 24 == 0:
                    layout = (rest // 24, mac)
                    break
            if layout is None:
                continue
            n, mac = layout
            rec = _records(u8, ev, rows, _joint_dtype(n, v2, mac))
            fits = rec["num_joints"] == n
            if v2:
                fits &= rec["mac_length"] == mac
            rows, rec = rows[fits], rec[fits]
            bad[rows] = False
            cols["utime"][rows] = rec["utime"]
            if v2:
                cols["source_id"][rows] = rec["source_id"]
                cols["sequence"][rows] = rec["sequence"]
                cols["mac_length"][rows] = rec["mac_length"]
            groups.append((rows, n, rec["position"], rec["velocity"], rec["torque"]))
    cols["groups"] = groups
    return cols, bad


def _bulk_residual(types, mv, u8, ev):
    """Columns of residual_t events, and the events for the generated decoder."""
    k = len(ev)
    size = ev.end - ev.start
    of_type = _fingerprints(u8, ev) == _fp_value(types, "residual_t")
    bad = np.ones(k, dtype=bool)
    cols = {"utime": np.zeros(k, dtype=np.int64), "in_contact": np.zeros(k, dtype=bool)}
    cols["link_index"] = np.zeros(k, dtype=np.int64)
    groups = []
    for length in np.unique(size[of_type]).tolist():
        rest = length - 8 - 12 - 5
        if rest < 0 or rest % 16:
            continue
        n = rest // 16
        rows = np.flatnonzero(of_type & (size == length))
        dtype = np.dtype(
            [("fp", ">u8"), ("utime", ">i8"), ("num_joints", ">i4")]
            + [(f, ">f8", (n,)) for f in ("residual", "threshold")]
            + [("in_contact", "i1"), ("link_index", ">i4")]
        )
        rec = _records(u8, ev, rows, dtype)
        fits = rec["num_joints"] == n
        rows, rec = rows[fits], rec[fits]
        bad[rows] = False
        cols["utime"][rows] = rec["utime"]
        cols["in_contact"][rows] = rec["in_contact"] != 0
        cols["link_index"][rows] = rec["link_index"]
        groups.append((rows, n, rec["residual"], rec["threshold"]))
    cols["groups"] = groups
    return cols, bad


_ESTIMATE_HEAD = np.dtype(
    [
        ("utime", ">i8"),
        ("method", "i1"),
        ("fit_error", ">f8"),
        ("condition_number", ">f8"),
        ("num_contacts", ">i4"),
    ]
)
_POINT_HEAD = np.dtype([("link_index", ">i4"), ("name_length", ">u4")])
#: point_link, point_base, force_base (3 each), probability, spread.
_POINT_VALUES = 11 * 8


def _bulk_estimates(types, mv, u8, ev):
    """Columns of contact_estimate_t events, and the events for the
    generated decoder. The messages are walked in step: the header of all,
    then contacts[0] of those that have one, contacts[1], ..., then
    num_alternatives, alternatives[0], ... (a vector operation each)."""
    k = len(ev)
    start, end = ev.start, ev.end
    head_bytes = 8 + _ESTIMATE_HEAD.itemsize
    bad = end - start < head_bytes + 4
    bad |= _fingerprints(u8, ev) != _fp_value(types, "contact_estimate_t")
    alive = np.flatnonzero(~bad)
    head = np.zeros(k, dtype=_ESTIMATE_HEAD)
    head[alive] = _take(u8, start[alive] + 8, _ESTIMATE_HEAD.itemsize).view(_ESTIMATE_HEAD)[:, 0]
    num_contacts = head["num_contacts"].astype(np.int64)
    bad |= num_contacts < 0
    pos = start + head_bytes

    def points(rows):
        """Decode the contact_point_t at pos[rows]; advance pos; mark the
        ones that do not fit in their message bad. Returns the rows that
        fit, their link index, (r, 11) values, name start and length."""
        fits = pos[rows] + _POINT_HEAD.itemsize <= end[rows]
        bad[rows[~fits]] = True
        rows = rows[fits]
        hdr = _take(u8, pos[rows], _POINT_HEAD.itemsize).view(_POINT_HEAD)[:, 0]
        name_start = pos[rows] + _POINT_HEAD.itemsize
        name_length = hdr["name_length"].astype(np.int64)
        values_at = name_start + name_length
        fits = values_at + _POINT_VALUES <= end[rows]
        bad[rows[~fits]] = True
        rows, values_at = rows[fits], values_at[fits]
        values = _take(u8, values_at, _POINT_VALUES).view(">f8").astype(np.float64)
        pos[rows] = values_at + _POINT_VALUES
        return (
            rows,
            hdr["link_index"][fits].astype(np.int64),
            values,
            name_start[fits],
            name_length[fits],
        )

    modes = {}  # column -> points(...) of that mode
    j = 0
    while True:  # contacts[j]: only contacts[0] is kept (the answer)
        rows = np.flatnonzero(~bad & (num_contacts > j))
        if rows.size == 0:
            break
        got = points(rows)
        if j == 0:
            modes[0] = got
        j += 1
    rows = np.flatnonzero(~bad)
    fits = pos[rows] + 4 <= end[rows]
    bad[rows[~fits]] = True
    rows = rows[fits]
    num_alternatives = np.zeros(k, dtype=np.int64)
    num_alternatives[rows] = _take(u8, pos[rows], 4).view(">i4")[:, 0]
    pos[rows] += 4
    bad |= num_alternatives < 0
    j = 0
    while True:
        rows = np.flatnonzero(~bad & (num_alternatives > j))
        if rows.size == 0:
            break
        modes[1 + j] = points(rows)
        j += 1
    bad |= pos != end  # bytes left over (or a short message)
    cols = {
        "utime": head["utime"].astype(np.int64),
        "method": head["method"].astype(np.int64),
        "fit_error": head["fit_error"].astype(np.float64),
        "condition_number": head["condition_number"].astype(np.float64),
        "num_contacts": num_contacts,
        "num_alternatives": num_alternatives,
        "modes": modes,
    }
    return cols, bad


def _bulk_particles(types, mv, u8, ev):
    """Columns of contact_particles_t events (one message at a time: a few
    hundred a log), and the events for the generated decoder."""
    k = len(ev)
    fp = types.contact_particles_t._get_packed_fingerprint()
    bad = np.zeros(k, dtype=bool)
    head = struct.Struct(">qii")
    utime = np.zeros(k, dtype=np.int64)
    link = np.zeros(k, dtype=np.int64)
    count = np.zeros(k, dtype=np.int64)
    points, weights = [], []
    for i, (s, e) in enumerate(zip(ev.start.tolist(), ev.end.tolist())):
        if e - s < 24 or mv[s : s + 8] != fp:
            bad[i] = True
            continue
        utime[i], link[i], m = head.unpack_from(mv, s + 8)
        if m < 0 or e - s != 24 + 32 * m:
            bad[i] = True
            continue
        count[i] = m
        points.append(np.frombuffer(mv, ">f8", 3 * m, s + 24).astype(np.float64).reshape(m, 3))
        weights.append(np.frombuffer(mv, ">f8", m, s + 24 + 24 * m).astype(np.float64))
    cols = {"utime": utime, "link_index": link, "num_particles": count}
    cols["point_link"], cols["weight"] = points, weights
    return cols, bad


_BULK = {
    "joint": _bulk_joint,
    "truth": _bulk_estimates,
    "residual": _bulk_residual,
    "pinv": _bulk_estimates,
    "cpf": _bulk_estimates,
    "particles": _bulk_particles,
    # status: a few messages a second, through the generated decoder.
}


def _read_log_bulk(path, channels, progress, allow_damaged):
    """read_log with the bulk decoders (see the section's comment)."""
    path, roles, _, types = _read_setup(path, channels)
    path, _ = _open_log(path)
    try:
        buf = path.read_bytes()
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    size = len(buf)
    if size == 0:
        raise LogError(f"{path}: the log is empty (no events)")
    report = _progress_callback(progress, path)
    damage = []
    framing_error = None
    framed = _frame_whole(buf, size)
    if framed is None:  # damage somewhere (or a non-ASCII name): the checked walk
        channel_ids = {}
        ev_channel, ev_stamp, ev_start, ev_end = [], [], [], []
        try:
            for _, stamp, name, start, end in _scan(buf, size, path, report, allow_damaged, damage):
                cid = channel_ids.get(name)
                if cid is None:
                    cid = channel_ids[name] = len(channel_ids)
                ev_channel.append(cid)
                ev_stamp.append(stamp)
                ev_start.append(start)
                ev_end.append(end)
        except LogError as exc:
            # The reference decodes as it goes: a message that does not
            # decode before this point is its error, not this one.
            framing_error = exc
    else:
        channel_ids, ev_channel, ev_stamp, ev_start, ev_end = framed
    ev_channel = np.array(ev_channel, dtype=np.int64)
    ev_stamp = np.array(ev_stamp, dtype=np.int64)
    ev_start = np.array(ev_start, dtype=np.int64)
    ev_end = np.array(ev_end, dtype=np.int64)
    per_channel = np.bincount(ev_channel, minlength=len(channel_ids))
    counts = {name: int(per_channel[cid]) for name, cid in channel_ids.items()}

    mv = memoryview(buf)
    u8 = np.frombuffer(buf, dtype=np.uint8)
    columns, events, generated = {}, {}, []
    for rank, (role, channel) in enumerate(roles.items()):
        cid = channel_ids.get(channel)
        if cid is None:
            continue
        sel = np.flatnonzero(ev_channel == cid)
        ev = _RoleEvents(index=sel, stamp=ev_stamp[sel], start=ev_start[sel], end=ev_end[sel])
        events[role] = ev
        if role in _BULK:
            columns[role], bad = _BULK[role](types, mv, u8, ev)
        else:
            bad = np.ones(len(ev), dtype=bool)
        generated += [(i, rank, role) for i in sel[bad].tolist()]
    decoded = {}  # role -> [(stamp, msg, index)] through the generated decoder
    for index, _, role in sorted(generated):
        msg = _decode(
            types,
            ROLE_TYPES[role],
            buf[ev_start[index] : ev_end[index]],
            path,
            index,
            roles[role],
        )
        if role in _BULK:
            # Decodes after all: read the reference way (never seen; kept
            # so that such a log reads the same either way).
            return _read_log_generated(path, channels, progress, allow_damaged)
        decoded.setdefault(role, []).append((int(ev_stamp[index]), msg, index))
    if framing_error is not None:
        raise framing_error
    if report is not None:
        report(1.0)

    t0 = _bulk_time_origin(columns, decoded)
    link_names = {}
    out = LogData(path=path, t0_utime=t0, counts=counts, link_names=link_names, damage=damage)
    for role in roles:
        if role not in events:
            continue
        try:
            if role in decoded:
                value = {"status": _status}[role](decoded[role], t0)
            elif role in ("joint", "residual", "particles"):
                build = {"joint": _joint_columns, "residual": _residual_columns}
                value = build.get(role, _particle_columns)(columns[role], events[role], t0)
            else:
                value = _estimate_columns(columns[role], events[role], t0, buf, link_names)
        except ValueError as exc:
            raise LogError(
                f"{path}: channel {roles[role]!r}: inconsistent messages: {exc}"
            ) from exc
        setattr(out, role, value)
    return out


def _frame_whole(buf, size):
    """The events of a log without damage, in one tight loop: (channel ->
    id, and per event the channel id, log timestamp, data start and end as
    lists), or None at the first header that _check_header would not take
    as it is (or a channel name that is not ASCII), for _scan to handle
    with its errors, damage records and resynchronisation."""
    unpack = _HEADER.unpack_from
    header_bytes = EVENT_HEADER_BYTES
    names = {}
    ids = {}
    ev_channel, ev_stamp, ev_start, ev_end = [], [], [], []
    add_channel, add_stamp = ev_channel.append, ev_stamp.append
    add_start, add_end = ev_start.append, ev_end.append
    off = 0
    while off < size:
        if size - off < header_bytes:
            return None
        sync, _, stamp, chlen, datalen = unpack(buf, off)
        start = off + header_bytes + chlen
        end = start + datalen
        if (
            sync != SYNC
            or not 1 <= chlen <= MAX_CHANNEL_BYTES
            or not 0 <= datalen <= MAX_DATA_BYTES
            or end > size
        ):
            return None
        raw = buf[off + header_bytes : start]
        cid = names.get(raw)
        if cid is None:
            if not raw.isascii():
                return None
            cid = names[raw] = len(names)
            ids[raw.decode("ascii")] = cid
        add_channel(cid)
        add_stamp(stamp)
        add_start(start)
        add_end(end)
        off = end
    return ids, ev_channel, ev_stamp, ev_start, ev_end


def _bulk_time_origin(columns, decoded):
    """_time_origin of the bulk columns (and the generated messages)."""
    firsts = [
        int(columns[role]["utime"].min())
        for role in ("joint", "truth", "residual", "pinv", "cpf")
        if role in columns
    ]
    if not firsts:
        firsts = [int(c["utime"].min()) for c in columns.values()]
        firsts += [min(msg.utime for _, msg, _ in items) for items in decoded.values()]
    return int(min(firsts)) if firsts else 0


def _column_times(cols, ev, t0):
    utime = cols["utime"]
    return utime, (utime - t0) * 1e-6, ev.stamp.copy()


def _stack(groups, k, field, width_name):
    """(k, n) float array of groups' field (index 2.. of each group),
    checking n is fixed (the reference's message when it is not)."""
    widths = {n for _, n, *_ in groups}
    if len(widths) > 1:
        raise ValueError(f"{width_name} changes within the log: {sorted(widths)}")
    n = widths.pop()
    out = np.empty((k, n))
    for group in groups:
        out[group[0]] = group[field]
    return out


def _joint_columns(cols, ev, t0):
    utime, t, recv = _column_times(cols, ev, t0)
    groups, k = cols["groups"], len(ev)
    return JointStates(
        utime=utime,
        t=t,
        recv_utime=recv,
        position=_stack(groups, k, 2, "num_joints"),
        velocity=_stack(groups, k, 3, "num_joints"),
        torque=_stack(groups, k, 4, "num_joints"),
        source_id=cols["source_id"],
        sequence=cols["sequence"],
        mac_length=cols["mac_length"],
    )


def _residual_columns(cols, ev, t0):
    utime, t, recv = _column_times(cols, ev, t0)
    groups, k = cols["groups"], len(ev)
    return Residuals(
        utime=utime,
        t=t,
        recv_utime=recv,
        residual=_stack(groups, k, 2, "num_joints"),
        threshold=_stack(groups, k, 3, "num_joints"),
        in_contact=cols["in_contact"],
        link_index=cols["link_index"],
    )


def _particle_columns(cols, ev, t0):
    utime, t, recv = _column_times(cols, ev, t0)
    return Particles(
        utime=utime,
        t=t,
        recv_utime=recv,
        link_index=cols["link_index"],
        num_particles=cols["num_particles"],
        point_link=cols["point_link"],
        weight=cols["weight"],
    )


def _estimate_columns(cols, ev, t0, buf, link_names):
    utime, t, recv = _column_times(cols, ev, t0)
    k = len(ev)
    m = 1 + int(cols["num_alternatives"].max())
    link = np.zeros((k, m), dtype=np.int64)
    p_link = np.full((k, m, 3), np.nan)
    p_base = np.full((k, m, 3), np.nan)
    f_base = np.full((k, m, 3), np.nan)
    prob = np.full((k, m), np.nan)
    spread = np.full((k, m), np.nan)
    named = []  # (row, column, link, name start, name length) of non-empty names
    for j, (rows, links, values, name_start, name_length) in cols["modes"].items():
        link[rows, j] = links
        p_link[rows, j] = values[:, 0:3]
        p_base[rows, j] = values[:, 3:6]
        f_base[rows, j] = values[:, 6:9]
        prob[rows, j] = values[:, 9]
        spread[rows, j] = values[:, 10]
        has = name_length >= 2  # the string's bytes end in its NUL
        named.append(
            np.stack(
                [rows[has], np.full(has.sum(), j), links[has], name_start[has], name_length[has]],
                axis=1,
            )
        )
    if named:
        # The first non-empty name of each link in (sample, mode) order, as
        # the reference fills link_names.
        named = np.concatenate(named)
        named = named[np.lexsort((named[:, 1], named[:, 0]))]
        _, first = np.unique(named[:, 2], return_index=True)
        for _, _, lk, ns, nl in sorted(named[first].tolist()):
            if lk not in link_names:
                link_names[lk] = buf[ns : ns + nl - 1].decode("utf-8", "replace")
    return Estimates(
        utime=utime,
        t=t,
        recv_utime=recv,
        method=cols["method"],
        fit_error=cols["fit_error"],
        condition_number=cols["condition_number"],
        num_contacts=cols["num_contacts"],
        num_alternatives=cols["num_alternatives"],
        mode_link=link,
        mode_point_link=p_link,
        mode_point_base=p_base,
        mode_force_base=f_base,
        mode_probability=prob,
        mode_spread=spread,
    )


# --------------------------------------------------------------------------
# Simple readers (dicts of arrays, lists of messages).


def read_joint_states(path, channel=contract.JOINT_STATE):
    """All joint_state_v2_t / joint_state_t of a channel as arrays.

    Returns a dict: utime (k,) int64 us, position, velocity, torque (k, n).
    """
    names = ROLE_TYPES["joint"]
    utime, pos, vel, tau = [], [], [], []
    for _, _, data in read_events(path, (channel,)):
        msg = contract.decode_any(data, names)
        utime.append(msg.utime)
        pos.append(msg.position)
        vel.append(msg.velocity)
        tau.append(msg.torque)
    return {
        "utime": np.array(utime, dtype=np.int64),
        "position": np.array(pos, dtype=float),
        "velocity": np.array(vel, dtype=float),
        "torque": np.array(tau, dtype=float),
    }


def read_contact_estimates(path, channel=contract.CONTACT_TRUTH):
    """All contact_estimate_t of a channel, decoded, in log order."""
    decode = lcm_types().contact_estimate_t.decode
    return [decode(data) for _, _, data in read_events(path, (channel,))]


def first_contact_arrays(estimates):
    """Arrays of the first contact of each contact_estimate_t.

    Returns a dict: utime (k,), num_contacts (k,), link_index (k,) (0 when
    none), point_link, point_base, force_base (k, 3) (NaN when none).
    """
    k = len(estimates)
    out = {
        "utime": np.array([e.utime for e in estimates], dtype=np.int64),
        "num_contacts": np.array([e.num_contacts for e in estimates], dtype=np.int64),
        "link_index": np.zeros(k, dtype=np.int64),
    }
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


# --------------------------------------------------------------------------
# Writing.


def encode_event(number, timestamp, channel, data):
    """The bytes of one log event."""
    name = channel.encode("ascii")
    return _HEADER.pack(SYNC, number, int(timestamp), len(name), len(data)) + name + bytes(data)


class LogWriter:
    """Writes whole events to an LCM log file (overwrites an existing file).

    Events are encoded here (not by lcm.EventLog) into a buffer of about
    buffer_bytes that is written out when full, by flush() and by close().
    A failed or short write raises LogWriteError (file, reason) after
    truncating the file back to its last whole event; the writer is then
    closed for writing. events, bytes: whole events / bytes on disk;
    counts: events on disk per channel; pending: events in the buffer.
    """

    def __init__(self, path, buffer_bytes=1 << 16):
        self.path = pathlib.Path(path)
        self.buffer_bytes = int(buffer_bytes)
        self._fd = os.open(str(self.path), os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._buf = bytearray()
        self._pending = []
        self._number = 0
        self.events = 0
        self.bytes = 0
        self.counts = Counter()
        self.error = None

    @property
    def pending(self):
        """Events buffered, not yet on disk."""
        return len(self._pending)

    @property
    def buffered_bytes(self):
        return len(self._buf)

    def write_event(self, timestamp, channel, data):
        """Append one event (log timestamp, us). Raises LogWriteError."""
        if self._fd is None:
            raise LogWriteError(
                f"{self.path}: the log is closed"
                + (f" after an error ({self.error})" if self.error else "")
            )
        name = channel.encode("ascii")
        buf = self._buf
        buf += _HEADER.pack(SYNC, self._number, int(timestamp), len(name), len(data))
        buf += name
        buf += data
        self._number += 1
        self._pending.append(channel)
        if len(buf) >= self.buffer_bytes:
            self.flush()

    @property
    def next_number(self):
        """The event number the next event gets (0, 1, 2, ...)."""
        return self._number

    def write_encoded(self, data, channels):
        """Append len(channels) whole events already encoded back to back in
        data (encode_event's bytes, numbered next_number on, on those
        channels, in order). Raises LogWriteError."""
        if self._fd is None:
            raise LogWriteError(
                f"{self.path}: the log is closed"
                + (f" after an error ({self.error})" if self.error else "")
            )
        self._buf += data
        self._number += len(channels)
        self._pending.extend(channels)
        if len(self._buf) >= self.buffer_bytes:
            self.flush()

    def publish(self, channel, utime, data):
        """write_event with log timestamp utime, us (sink interface)."""
        self.write_event(utime, channel, data)

    def flush(self):
        """Write the buffer out. Raises LogWriteError."""
        if self._fd is None or not self._buf:
            return
        buf, self._buf = self._buf, bytearray()
        view = memoryview(buf)
        done = 0
        try:
            while done < len(view):
                n = os.write(self._fd, view[done:])
                if n <= 0:
                    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
                done += n
        except OSError as exc:
            self._fail(exc)
        self.bytes += done
        self.events += len(self._pending)
        self.counts.update(self._pending)
        self._pending = []

    def _fail(self, exc):
        lost = len(self._pending)
        # Cut back to the last whole event; a device (/dev/full) cannot be.
        try:
            os.ftruncate(self._fd, self.bytes)
        except OSError:
            pass
        try:
            os.close(self._fd)
        except OSError:
            pass
        self._fd = None
        self._pending = []
        self._buf = bytearray()
        reason = exc.strerror or str(exc)
        self.error = reason
        raise LogWriteError(
            f"{self.path}: cannot write the log: {reason} (it keeps the "
            f"{self.events} whole events written before; {lost} lost)"
        ) from exc

    def close(self):
        """Flush and close. Raises LogWriteError if that fails."""
        if self._fd is None:
            return
        self.flush()
        try:
            os.fsync(self._fd)
        except OSError as exc:
            if exc.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EROFS):
                self._fail(exc)
        os.close(self._fd)
        self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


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
    firsts = [
        min(msg.utime for _, msg, _ in raw[role])
        for role in ("joint", "truth", "residual", "pinv", "cpf")
        if raw[role]
    ]
    if not firsts:
        firsts = [min(msg.utime for _, msg, _ in items) for items in raw.values() if items]
    return int(min(firsts)) if firsts else 0


def _times(items, t0):
    utime = np.array([msg.utime for _, msg, _ in items], dtype=np.int64)
    recv = np.array([stamp for stamp, _, _ in items], dtype=np.int64)
    return utime, (utime - t0) * 1e-6, recv


def _rows(items, field, width_field):
    """Stack a per-message array field into (k, n), checking n is fixed."""
    widths = {getattr(msg, width_field) for _, msg, _ in items}
    if len(widths) > 1:
        raise ValueError(f"{width_field} changes within the log: {sorted(widths)}")
    n = widths.pop()
    arr = np.array([getattr(msg, field) for _, msg, _ in items], dtype=float)
    return arr.reshape(len(items), n)


def _joint_states(items, t0):
    utime, t, recv = _times(items, t0)
    return JointStates(
        utime=utime,
        t=t,
        recv_utime=recv,
        position=_rows(items, "position", "num_joints"),
        velocity=_rows(items, "velocity", "num_joints"),
        torque=_rows(items, "torque", "num_joints"),
        source_id=_col(items, "source_id", np.int64),
        sequence=_col(items, "sequence", np.int64),
        mac_length=_col(items, "mac_length", np.int64),
    )


def _col(items, name, dtype):
    """(k,) array of a field, 0 in messages of the older type without it."""
    return np.array([getattr(msg, name, 0) for _, msg, _ in items], dtype=dtype)


def _residuals(items, t0):
    utime, t, recv = _times(items, t0)
    return Residuals(
        utime=utime,
        t=t,
        recv_utime=recv,
        residual=_rows(items, "residual", "num_joints"),
        threshold=_rows(items, "threshold", "num_joints"),
        in_contact=np.array([msg.in_contact != 0 for _, msg, _ in items], dtype=bool),
        link_index=np.array([msg.link_index for _, msg, _ in items], dtype=np.int64),
    )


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
        modes = [msg.contacts[0]] if msg.num_contacts > 0 else [None]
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
        [getattr(msg, name) for _, msg, _ in items], dtype=dtype
    )
    return Estimates(
        utime=utime,
        t=t,
        recv_utime=recv,
        method=col("method", np.int64),
        fit_error=col("fit_error", float),
        condition_number=col("condition_number", float),
        num_contacts=col("num_contacts", np.int64),
        num_alternatives=col("num_alternatives", np.int64),
        mode_link=link,
        mode_point_link=p_link,
        mode_point_base=p_base,
        mode_force_base=f_base,
        mode_probability=prob,
        mode_spread=spread,
    )


def _particles(items, t0):
    utime, t, recv = _times(items, t0)
    points, weights = [], []
    for _, msg, _ in items:
        m = msg.num_particles
        points.append(np.array(msg.point_link, dtype=float).reshape(m, 3))
        weights.append(np.array(msg.weight, dtype=float).reshape(m))
    return Particles(
        utime=utime,
        t=t,
        recv_utime=recv,
        link_index=np.array([msg.link_index for _, msg, _ in items], dtype=np.int64),
        num_particles=np.array([msg.num_particles for _, msg, _ in items], dtype=np.int64),
        point_link=points,
        weight=weights,
    )


def _status(items, t0):
    utime, t, recv = _times(items, t0)
    col = lambda name, dtype: np.array(  # noqa: E731
        [getattr(msg, name) for _, msg, _ in items], dtype=dtype
    )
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
        utime=utime,
        t=t,
        recv_utime=recv,
        received=col("received", np.int64),
        accepted=col("accepted", np.int64),
        resets=col("resets", np.int64),
        in_contact=col("in_contact", bool),
        link_index=col("link_index", np.int64),
        filter_active=col("filter_active", bool),
        num_particles=col("num_particles", np.int64),
        cycle_us_p50=col("cycle_us_p50", float),
        cycle_us_p99=col("cycle_us_p99", float),
        cycle_us_max=col("cycle_us_max", float),
        state=[msg.state for _, msg, _ in items],
        rejected=rejected,
        timelines=_col(items, "timelines", np.int64),
        source_id=_col(items, "source_id", np.int64),
        source_changes=_col(items, "source_changes", np.int64),
        sequence_gaps=_col(items, "sequence_gaps", np.int64),
        authenticated=_col(items, "authenticated", bool),
        version=np.array(
            [2 if hasattr(msg, "timelines") else 1 for _, msg, _ in items], dtype=np.int64
        ),
    )


def most_frequent_link(links):
    """Most frequent non-zero link index of an int array, 0 if none (ties:
    the smaller index)."""
    links = np.asarray(links)
    links = links[links > 0]
    if links.size == 0:
        return 0
    values, counts = np.unique(links, return_counts=True)
    return int(values[np.argmax(counts)])
