"""Engines as modules: capabilities table, refusals during validation, LAMMPS discovery."""

from __future__ import annotations

import re

import pytest

from segflow.case import CaseError, load_case
from segflow.cells import CELLS
from segflow.engines import ENGINES, capabilities, engine_for, lammps, liggghts
from segflow.presets import PRESETS, preset

PROTOCOL = ("NAME", "INSTALL_HINT", "CELLS", "CONTACT_MODELS", "available", "binary", "env",
            "version", "command", "refusal", "template_name", "template_context",
            "finish_outputs")


@pytest.mark.parametrize("name", sorted(ENGINES))
def test_every_engine_module_follows_the_protocol(name):
    mod = ENGINES[name]
    missing = [a for a in PROTOCOL if not hasattr(mod, a)]
    assert not missing, f"engine {name} lacks {missing}"
    assert name == mod.NAME
    assert set(mod.CELLS) <= set(CELLS)


def test_capabilities_table():
    table = capabilities()
    assert table["lammps"]["cells"] == tuple(CELLS)  # LAMMPS runs every segflow cell
    assert set(table["lammps"]["contact_models"]) == {"linear", "hertz"}
    assert "shear_cell" not in table["liggghts"]["cells"]
    assert table["liggghts"]["contact_models"] == ("hertz",)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_lammps_accepts_every_preset(name):
    """LAMMPS is every preset's engine and its capabilities table refuses none (the runs
    themselves are in the cell tests, on the reduced presets)."""
    case = load_case(PRESETS[name])
    assert engine_for(case) is lammps
    assert lammps.refusal(case) is None


REFUSED = [
    # (preset, overrides, field, words of the reason, words of the alternative)
    ("shear-bancroft-johnson-2021-reduced", {}, "cell.kind", "ghost atoms", "use engine 'lammps'"),
    ("chute2d-large-grains-friction-reduced", {}, "cell.dimension", "dimension 2",
     "use engine 'lammps'"),
    ("chute-coupled-ngf-reduced", {}, "contact.model", "linear", "hertz"),
    ("chute-dem-segregation-reduced", {"contact": {"youngs_modulus": 1.0e6,
                                           "tangential_damping": 0.0}},
     "contact.youngs_modulus", "5e+06 Pa", "youngs_modulus >= 5e+06"),
]


@pytest.mark.parametrize(("name", "over", "field", "reason", "alternative"), REFUSED)
def test_engine_refuses_in_validation_with_reason_and_alternative(name, over, field, reason,
                                                                  alternative):
    with pytest.raises(CaseError) as err:
        load_case(preset(name, engine="liggghts", **over))
    msg = str(err.value)
    assert f"field '{field}'" in msg, msg
    assert "engine 'liggghts' cannot run this case" in msg, msg
    assert reason in msg and alternative in msg, msg


def test_engine_capabilities_gate_unknown_cells():
    # a cell an engine has no template for is refused by the capabilities table
    case = load_case(preset("annular-coupled-ngf-reduced"))
    fake = type("FakeEngine", (), {"NAME": "fake", "CELLS": ("chute",),
                                   "CONTACT_MODELS": ("linear",)})
    from segflow.engines.base import generic_refusal

    field, reason, value, alternative = generic_refusal(fake, case)
    assert (field, value) == ("cell.kind", "annular")
    assert "runs chute" in reason
    assert "another engine" in alternative


def test_lammps_discovery_and_command_line():
    exe = lammps.binary()
    assert exe.exists()
    assert re.fullmatch(r"\d{1,2} \w{3} \d{4}.*", lammps.version())
    assert lammps.command(1) == [str(exe), "-in", "in.segflow", "-log", "log.lammps",
                                 "-screen", "none", "-nocite"]
    cmd = lammps.command(3, "in.resume")
    assert cmd[1:3] == ["-n", "3"] and cmd[3] == str(exe) and "in.resume" in cmd
    assert lammps.env()["OMP_NUM_THREADS"]
    with pytest.raises(lammps.EngineError, match="launcher"):
        lammps.command(2, launcher="ssh")


def test_liggghts_slot_names_install_hint():
    assert "apt-get install liggghts" in liggghts.INSTALL_HINT
