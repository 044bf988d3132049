"""contract.pack_joint_state / pack_ground_truth (one struct.pack a message,
what contact-sim writes) give the generated LCM encoders' bytes exactly."""

import copy
import os

import numpy as np
import pytest
import yaml

from contact_tools import contract
from contact_tools import scenario as scn
from contact_tools import sim as simmod

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCEN = os.path.join(ROOT, "config", "scenarios")


@pytest.mark.parametrize("n", [0, 1, 7, 12])
def test_joint_state_bytes(n):
    rng = np.random.default_rng(n)
    for _ in range(50):
        q, v, tau = rng.normal(size=(3, n)) * 10.0 ** rng.integers(-300, 300, size=(3, n))
        utime = int(rng.integers(-(2**62), 2**62))
        assert contract.pack_joint_state(utime, q, v, tau) == contract.encode_joint_state(
            utime, q, v, tau
        )
    special = [np.nan, np.inf, -np.inf, -0.0, 5e-324][: max(n, 1)][:n]
    q = np.array(special + [0.0] * (n - len(special)))
    assert contract.pack_joint_state(1, q, q, q) == contract.encode_joint_state(1, q, q, q)
    with pytest.raises(ValueError, match="sizes differ"):
        contract.pack_joint_state(1, q, list(q) + [0.0], q)


@pytest.mark.parametrize("name", ["lwr_link_6", "", "l\u00e9ngth_\u00fc"])
def test_ground_truth_bytes(name):
    rng = np.random.default_rng(3)
    for k in range(30):
        p_link, p_base, f = rng.normal(size=(3, 3))
        args = (int(rng.integers(0, 8)), name, p_link, p_base, f)
        extra = [(), (0.25,), (0.25, 0.003)][k % 3]
        ref = contract.encode_ground_truth(k, [contract.make_contact_point(*args, *extra)])
        assert contract.pack_ground_truth(k, args + extra) == ref
    assert contract.pack_ground_truth(77) == contract.encode_ground_truth(77, [])
    with pytest.raises(ValueError, match="point_base has 2 components"):
        contract.pack_ground_truth(1, (6, name, [0.0] * 3, [0.0] * 2, [0.0] * 3))


def test_contact_sim_samples_encode_as_before():
    """sim._encode_sample on the paper's link-6 scenario (no force, the ramp,
    the plateau) against the generated encoders of the same sample."""
    with open(os.path.join(SCEN, "paper_link6.yaml")) as f:
        d = copy.deepcopy(yaml.safe_load(f))
    d["duration"] = 2.2
    d["force"].update({"onset": 1.0, "ramp": 0.5})
    sim = simmod.build_simulation(scn.scenario_from_dict(d, SCEN, name="enc"))
    forced = 0
    for s in sim.samples():
        utime = int(round(s.t * 1e6))
        joint, truth = simmod._encode_sample(sim, s, utime)
        assert (joint, truth) == simmod._encode_sample(sim, s, utime, generated=True)
        assert joint == contract.encode_joint_state(utime, s.q, s.v, s.tau_meas)
        contacts = []
        if np.linalg.norm(s.force_base) > 0.0:
            forced += 1
            contacts = [
                contract.make_contact_point(
                    sim.link_index,
                    sim.force.link_name,
                    sim.force.point_L,
                    s.point_base,
                    s.force_base,
                )
            ]
        assert truth == contract.encode_ground_truth(utime, contacts)
    assert 1100 <= forced <= 1300


def _scenario(name, **force):
    with open(os.path.join(SCEN, name + ".yaml")) as f:
        d = copy.deepcopy(yaml.safe_load(f))
    d["duration"] = 2.0
    if force:
        d["force"].update(force)
    return scn.scenario_from_dict(d, SCEN, name=name)


@pytest.mark.parametrize(
    "name, force, start",
    [
        ("paper_link6", {"onset": 0.5, "ramp": 0.2, "end": 1.4}, 0.0),  # on and off mid-chunk
        ("paper_link3", {"onset": 0.9, "ramp": 0.05}, 0.75),  # a start inside a chunk
        ("contact_free", {}, 0.0),  # no force at all
    ],
)
def test_write_log_in_chunks_is_byte_identical(tmp_path, name, force, start):
    """sim.write_log's chunked writer (numpy records per chunk) against the
    per-sample writer through the generated LCM encoders: the same file."""
    bulk, ref = tmp_path / "bulk.lcmlog", tmp_path / "ref.lcmlog"
    sim = simmod.build_simulation(_scenario(name, **force))
    assert sim.fast_plant is not None, "the C++ plant is needed here"
    simmod.write_log(sim, bulk, start=start)
    simmod.write_log(simmod.build_simulation(_scenario(name, **force)), ref, start, generated=True)
    a, b = bulk.read_bytes(), ref.read_bytes()
    assert len(a) == len(b) and a == b
    from contact_tools import logdata

    data = logdata.read_log(bulk)
    assert len(data.joint) == round((2.0 - start) / sim.dt) + 1
    forced = np.count_nonzero(data.truth.num_contacts)
    if force:
        assert 0 < forced < len(data.truth)
    else:
        assert forced == 0


@pytest.mark.parametrize(
    "extra",
    [
        ["--source-id", "7"],
        ["--source-id", "-3", "--auth-key", "KEY"],
        ["--legacy-joint-state"],
        ["--source-id", "9", "--joint-channel", "ARM_JS", "--truth-channel", "ARM_TRUTH"],
        ["--source-id", "5", "--start-utime", "1700000000123457"],
    ],
)
def test_contact_sim_log_in_chunks_is_byte_identical(tmp_path, monkeypatch, capsys, extra):
    """contact-sim to a file writes a chunk at a time (_chunk_events, also
    for joint_state_v2_t: source, sequence, MAC, channels): the same bytes
    and the same summary line as a sample at a time (_encode_sample)."""
    scen = tmp_path / "s.yaml"
    with open(os.path.join(SCEN, "paper_link6.yaml")) as f:
        d = yaml.safe_load(f)
    # On and off inside chunks, and a last chunk that is not full.
    d.update({"duration": 1.7})
    d["force"].update({"onset": 0.61, "ramp": 0.2, "end": 1.33})
    d["model"]["urdf"] = os.path.join(SCEN, d["model"]["urdf"])
    scen.write_text(yaml.safe_dump(d))
    if "KEY" in extra:
        key = tmp_path / "key"
        key.write_bytes(b"k" * 32)
        os.chmod(key, 0o600)
        extra = [str(key) if x == "KEY" else x for x in extra]
    out = {}
    for bulk in (True, False):
        monkeypatch.setattr(simmod, "BULK_LOG", bulk)
        log = tmp_path / f"{bulk}.lcmlog"
        capsys.readouterr()
        assert simmod.main([str(scen), "-o", str(log), "-q", *extra]) == 0
        line = capsys.readouterr().err
        out[bulk] = (log.read_bytes(), line.split(";")[0])
    assert out[True][1] == out[False][1] and "1701 samples" in out[True][1]
    a, b = out[True][0], out[False][0]
    assert len(a) == len(b) and a == b
    from contact_tools import logdata

    events = list(logdata.read_events(tmp_path / "True.lcmlog"))
    channels = {ch for _, ch, _ in events}
    want = {"ARM_JS", "ARM_TRUTH"} if "ARM_JS" in extra else {"JOINT_STATE", "CONTACT_TRUTH"}
    assert channels == want and len(events) == 2 * 1701


def test_collect_chunks_is_collect():
    """sim.collect_chunks (contact-sim's result from its chunks) equals
    collect over the samples of the same chunks, field by field."""
    sim = simmod.build_simulation(_scenario("paper_link6", onset=0.5, ramp=0.2, end=1.4))
    chunks = list(sim.sample_chunks())
    a = simmod.collect_chunks(sim, chunks)
    other = simmod.build_simulation(_scenario("paper_link6", onset=0.5, ramp=0.2, end=1.4))
    b = simmod.collect(other, other.samples())
    fields = ("t", "q", "v", "tau_meas", "q_true", "v_true", "q_des", "tau_cmd")
    fields += ("tau_ext_true", "force_base", "point_base", "qdd_true", "tau_sensor")
    for field in fields:
        x, y = getattr(a, field), getattr(b, field)
        assert x.shape == y.shape and np.array_equal(x, y), field
    assert a.link_index == b.link_index and a.link_name == b.link_name
    assert np.array_equal(a.point_link, b.point_link)
    assert simmod.collect_chunks(sim, []).q.shape == (0, sim.n)
