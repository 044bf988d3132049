"""cpf.scale_challenge on the MuJoCo plant (issue 9): a press the filter
started from a wrong point, which the per-snapshot magnitudes measured
against that point held there, and which a point drawn over the link frees
once one shared magnitude explains the window better.

bench/contacts.py's press_r10_22 (link 6, 1 cm fingertip, 300 N/m, friction
1.0): simulated here (about 15 s), replayed by contactd with the shipped
configuration and with the challenge off. Off, the published point stays
5.4 cm from the truth over the scored span (stops 30-31 reported it); on, it
is 0.19 cm."""

import pathlib

import numpy as np
import pytest
import yaml
from bench_modules import load

contacts = load("contacts", "contacts_bench")


def _config(out_dir, tag, **cpf):
    cfg = yaml.safe_load(contacts.CONFIG.read_text())
    cfg["robot"]["urdf"] = str((contacts.CONFIG.parent / cfg["robot"]["urdf"]).resolve())
    cfg["cpf"].update(cpf)
    (out_dir / f"contactd{tag}.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return [cfg, tag]


def test_a_push_held_at_its_first_point_is_freed(tmp_path: pathlib.Path):
    if not contacts.CONTACTD.exists() or not contacts.PROBE.exists():
        pytest.fail(f"{contacts.CONTACTD} or {contacts.PROBE} is missing: build the project first")
    (case,) = [c for c in contacts.more_presses() if c[0] == "press_r10_22"]
    name, family, d, spec = case
    medians = {}
    for tag, cpf in (("-on", {}), ("-off", {"scale_challenge": False})):
        key = _config(tmp_path, tag, **cpf)
        res = contacts.job((name, family, d, spec, str(tmp_path), tag, key))
        assert res["unanswered"] == 0
        assert res["surface"]["max_mm"] <= 0.5
        err = np.array(res["err"], float)  # m, NaN where the published link is wrong
        assert err.size >= 400  # the scored span, 9.3-9.8 s, at 5 N or more
        assert np.isfinite(err).all(), "the published link must be right throughout"
        medians[tag] = float(np.median(err))
    assert medians["-off"] >= 0.03, medians  # the lock-in this push shows
    assert medians["-on"] <= 0.005, medians
