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
