"""The case-folder contract (segflow.contract): exported JSON schemas, committed copies, and
the reader and the schema agreeing on what a case folder is.

* The committed schemas under ``docs/schema/`` equal what the code exports (``make schema``).
* Every preset's rendered ``case.json`` validates against the committed schema (jsonschema,
  draft 2020-12) and reads back; its species counts are the atoms of each type placed in
  ``data.init``.
* A folder written from the schema alone (minimal ``case.json``, a hand-written particle and
  contact dump) is read by ``postprocess.read_case`` / ``profile_fields`` with exact numbers:
  concentration 8/9 in every bin, grid mass = grain mass, contact stress integral = f (x) b.
* Malformed ``case.json`` files are refused by the schema, by ``validate_case_json`` and by
  ``read_case``, whose message names the key.
"""

from __future__ import annotations

import copy
import functools
import json
import re
import warnings
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import postprocess as pp
from segflow import __version__
from segflow.case import derive, load_case
from segflow.cli import main
from segflow.contract import (
    CONTACT_COLUMNS,
    PARTICLE_REQUIRED,
    SCHEMAS,
    ContractError,
    schema_text,
    validate_case_json,
)
from segflow.presets import PRESETS
from segflow.render import case_json, initial_grains, render_case

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "schema"


@functools.cache
def _validator(name: str) -> jsonschema.Draft202012Validator:
    doc = json.loads((DOCS / f"{name}.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(doc)
    return jsonschema.Draft202012Validator(doc)


# --------------------------------------------------------------------------- the files
@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_committed_schema_equals_export(name):
    committed = (DOCS / f"{name}.schema.json").read_text()
    assert committed == schema_text(name), (
        f"docs/schema/{name}.schema.json is out of date with the models; run `make schema` "
        "and commit the result")
    doc = json.loads(committed)
    assert doc["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert doc["$id"].startswith(f"urn:segflow:schema:{name}:")
    assert doc["x-segflow-version"] == __version__
    assert doc["title"] and len(doc["description"]) > 100
    jsonschema.Draft202012Validator.check_schema(doc)


def test_schema_command_prints_and_writes(tmp_path, capsys):
    assert main(["schema"]) == 0
    assert capsys.readouterr().out == schema_text("case-folder")
    out = tmp_path / "spec.json"
    assert main(["schema", "fields-spec", "-o", str(out)]) == 0
    assert out.read_text() == schema_text("fields-spec")
    with pytest.raises(SystemExit):
        main(["schema", "nonsense"])
    assert "invalid choice: 'nonsense'" in capsys.readouterr().err


def test_case_folder_schema_documents_required_keys_and_dump_columns():
    doc = json.loads(schema_text("case-folder"))
    # exactly what read_case requires, nothing invented
    assert sorted(doc["required"]) == ["dimension", "species", "timestep"]
    assert sorted(doc["$defs"]["SpeciesEntry"]["required"]) == [
        "density", "diameter", "name", "type"]
    assert sorted(doc["$defs"]["CellFactsRecord"]["required"]) == ["dimension", "kind"]
    # every typed field says what it is; physical fields say their units
    for name in ("CaseFolder", "SpeciesEntry", "CellFactsRecord", "DerivedRecord"):
        props = doc["properties"] if name == "CaseFolder" else doc["$defs"][name]["properties"]
        for key, prop in props.items():
            assert len(prop.get("description", "")) > 10, f"{name}.{key} has no description"
    for key in ("timestep", "gravity", "shear_rate"):
        assert "[" in doc["properties"][key]["description"], key
    files = {f["name"]: f for f in doc["x-segflow-files"]}
    assert files["particles.dump"]["required"] and not files["contacts.dump"]["required"]
    assert files["particles.dump"]["columns"]["required"] == list(PARTICLE_REQUIRED)
    assert files["contacts.dump"]["columns"]["required"] == list(CONTACT_COLUMNS)
    assert "2D" in files["particles.dump"]["description"]
    units = doc["x-segflow-units"]
    assert (units["si"]["length"], units["si"]["acceleration"], units["lj"]["time"]) == (
        "m", "m s-2", "tau")


# --------------------------------------------------------------------------- the presets
@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_case_json_follows_the_schema(name, tmp_path):
    """What render_case writes as case.json (the same call, without the large data files)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_case(PRESETS[name])
    derived = derive(case)
    grains = initial_grains(case, derived)
    (tmp_path / "case.json").write_text(json.dumps(case_json(case, derived, grains), indent=2))
    raw = json.loads((tmp_path / "case.json").read_text())
    errors = [f"{'/'.join(map(str, e.path))}: {e.message}"
              for e in _validator("case-folder").iter_errors(raw)]
    assert not errors, errors
    cd = pp.read_case(tmp_path)
    assert (cd.kind, cd.dimension) == (case.cell.kind, raw["cell"]["dimension"])
    assert cd.geometry == derived.geometry
    # every species' count is the number of its atoms placed (frozen included)
    types, counts = np.unique(grains.type, return_counts=True)
    assert {s["type"]: s["count"] for s in raw["species"]} == dict(
        zip(types.tolist(), counts.tolist(), strict=True))


def test_render_case_writes_the_validated_case_json(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_case(PRESETS["shear-bancroft-johnson-2021-reduced"])
    render_case(case, tmp_path)
    raw = json.loads((tmp_path / "case.json").read_text())
    assert not list(_validator("case-folder").iter_errors(raw))
    assert validate_case_json(raw).derived.buoyancy_acceleration == pytest.approx(
        {"large": 2.0, "small": -2.0}, rel=1e-12)


# --------------------------------------------------------------------------- a folder by hand
L = 6.0                      # periodic cube [0, L)^3
D_SMALL, D_LARGE = 0.5, 1.0
#: written from the schema's required keys alone, plus the cell facts
MINIMAL = {
    "species": [{"type": 1, "name": "small", "diameter": D_SMALL, "density": 2.0},
                {"type": 2, "name": "large", "diameter": D_LARGE, "density": 2.0}],
    "dimension": 3,
    "timestep": 0.001,
    "cell": {"kind": "chute", "dimension": 3, "flow_axis": "x", "depth_axis": "z"},
}
FN, FT = np.array([0.0, 0.0, 2.0]), np.array([0.3, 0.0, 0.0])


def _dump(step: int, columns: list[str], rows: list[list[float]], item: str) -> str:
    head = [f"ITEM: TIMESTEP\n{step}", f"ITEM: NUMBER OF {item}\n{len(rows)}",
            "ITEM: BOX BOUNDS pp pp pp", f"0 {L}", f"0 {L}", f"0 {L}",
            f"ITEM: {item} " + " ".join(columns)]
    return "\n".join(head + [" ".join(repr(float(v)) for v in r) for r in rows]) + "\n"


def _hand_written_folder(folder: Path, case_json: dict) -> list[list[float]]:
    """Six z levels, each with two small and two large grains: every level has the same
    composition, so the volume concentration of the large grains is 8/9 at every depth."""
    rows = []
    for k in range(6):
        z = 0.5 + k
        for x, y, t, d in ((0.75, 0.75, 1, D_SMALL), (3.75, 3.75, 1, D_SMALL),
                           (2.25, 0.75, 2, D_LARGE), (5.25, 3.75, 2, D_LARGE)):
            rows.append([len(rows) + 1, t, 0.5 * d, x, y, z, 0.5, 0.0, 0.0])
    cols = ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"]
    assert set(cols) - {"x", "y", "z"} == set(PARTICLE_REQUIRED)
    (folder / "particles.dump").write_text(_dump(0, cols, rows, "ATOMS"))
    # one contact: atoms 3 and 7 (large, z 0.5 and 1.5), b = x_3 - x_7 = (0, 0, -1)
    contact = [3, 7, *FN, *FT, 0.0, 0.0, -1.0]
    (folder / "contacts.dump").write_text(_dump(0, list(CONTACT_COLUMNS), [contact],
                                                "ENTRIES"))
    (folder / "case.json").write_text(json.dumps(case_json))
    return rows


def test_minimal_folder_written_from_the_schema_reads_exactly(tmp_path):
    assert not list(_validator("case-folder").iter_errors(MINIMAL))
    validate_case_json(MINIMAL)
    _hand_written_folder(tmp_path, MINIMAL)
    case = pp.read_case(tmp_path)
    assert (case.kind, case.units, case.depth_axis, case.flow_axis) == ("chute", "lj", 2, 0)
    assert case.engine == {} and case.shear_rate is None
    f = pp.profile_fields(tmp_path, nbins=6, width=0.5)
    c_exact = 2 * D_LARGE**3 / (2 * D_LARGE**3 + 2 * D_SMALL**3)        # = 8/9
    np.testing.assert_allclose(f.c_large[0], c_exact, rtol=1e-12)
    np.testing.assert_allclose(f.velocity[0][:, 0], 0.5, rtol=1e-12)
    vol_bin = L * L * np.diff(f.edges)
    m = 6 * 2.0 * np.pi / 6 * 2 * (D_SMALL**3 + D_LARGE**3)
    assert float(np.sum(f.density[0] * vol_bin)) == pytest.approx(m, rel=1e-12)
    integral = np.einsum("kij,k->ij", f.stress_contact[0], vol_bin)
    np.testing.assert_allclose(integral, np.outer(FN + FT, [0.0, 0.0, -1.0]), rtol=1e-10,
                               atol=1e-14)


@pytest.mark.parametrize("column", PARTICLE_REQUIRED)
def test_each_required_particle_column_is_needed(column, tmp_path):
    _hand_written_folder(tmp_path, MINIMAL)
    p = tmp_path / "particles.dump"
    p.write_text(p.read_text().replace(f" {column} ", " other ", 1)
                 if f" {column} " in p.read_text() else
                 p.read_text().replace(f" {column}\n", " other\n", 1))
    with pytest.raises(pp.DumpFormatError, match=rf"missing columns \['{column}'\]"):
        next(pp.iter_frames(tmp_path))


# --------------------------------------------------------------------------- malformed
def _without(key: str) -> dict:
    d = copy.deepcopy(MINIMAL)
    del d[key]
    return d


def _with(path: tuple, value) -> dict:
    d = copy.deepcopy(MINIMAL)
    node = d
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return d


def _no_density() -> dict:
    d = copy.deepcopy(MINIMAL)
    del d["species"][1]["density"]
    return d


MALFORMED = {
    # name: (case.json, what read_case's message names)
    "missing timestep": (_without("timestep"), r"missing key 'timestep'"),
    "missing species": (_without("species"), r"missing key 'species'"),
    "missing dimension": (_without("dimension"), r"missing key 'dimension'"),
    "dimension 4": (_with(("dimension",), 4), r"dimension=4; allowed 2 or 3"),
    "dimension as text": (_with(("dimension",), "3"), r"dimension='3'; allowed 2 or 3"),
    "unknown cell kind": (_with(("cell", "kind"), "hopper"),
                          r"cell\.kind='hopper': unknown cell kind; allowed chute"),
    "unknown legacy cell": (_with(("cell",), "hopper"), r"cell='hopper': unknown cell kind"),
    "species without density": (_no_density(), r"species entry .* lacks 'density'"),
    "empty species": (_with(("species",), []), r"species=\[\]: a non-empty list"),
    "negative diameter": (_with(("species", 0, "diameter"), -0.5),
                          r"species type 1: diameter=-0\.5"),
    "zero timestep": (_with(("timestep",), 0.0), r"timestep=0\.0; a positive"),
    "unknown units": (_with(("units",), "cgs"), r"units='cgs'; allowed 'si', 'lj'"),
    "cell without dimension": (_with(("cell",), {"kind": "chute"}),
                               r"cell facts unreadable \('dimension'\)"),
    "unknown grain shape": (_with(("grain_shape",), "cube"), r"grain_shape='cube'"),
    "engine as text": (_with(("engine",), "lammps"), r"engine='lammps'; a JSON object"),
    "atom type 0": (_with(("species", 0, "type"), 0), r"type=0; atom types are 1 or more"),
    "shear cell geometry without box": (
        {**_with(("cell",), {"kind": "shear_cell", "dimension": 3}),
         "derived": {"geometry": {"side": 7.0}}},
        r"derived\.geometry unreadable for cell kind 'shear_cell'"),
}


#: what validate_case_json's message names (literal text)
KEY = {
    "missing timestep": "key 'timestep': missing", "missing species": "key 'species': missing",
    "missing dimension": "key 'dimension': missing", "dimension 4": "key 'dimension' = 4",
    "dimension as text": "key 'dimension' = '3'", "unknown cell kind": "key 'cell.kind' = 'hopper'",
    "unknown legacy cell": "key 'cell' = 'hopper'",
    "species without density": "key 'species.1.density': missing",
    "empty species": "key 'species' = []", "negative diameter": "key 'species.0.diameter'",
    "zero timestep": "key 'timestep' = 0.0", "unknown units": "key 'units' = 'cgs'",
    "cell without dimension": "key 'cell.dimension': missing",
    "unknown grain shape": "key 'grain_shape' = 'cube'", "engine as text": "key 'engine'",
    "atom type 0": "key 'species.0.type' = 0",
    "shear cell geometry without box": "derived.geometry lacks ['box']",
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_case_json_is_refused_by_schema_and_reader(name, tmp_path):
    raw, message = MALFORMED[name]
    assert list(_validator("case-folder").iter_errors(raw)), f"{name}: the schema accepts it"
    with pytest.raises(ContractError, match=re.escape(KEY[name])):
        validate_case_json(raw)
    _hand_written_folder(tmp_path, raw)
    with pytest.raises(pp.DumpFormatError, match=message):
        pp.read_case(tmp_path)


@pytest.mark.parametrize(("change", "value", "contract", "reader"), [
    (("cell", "dimension"), 2, r"cell\.dimension = 2 but dimension = 3",
     r"cell\.dimension=2 but dimension=3"),
    (("cell", "depth_axis"), "x", r"cell\.flow_axis = cell\.depth_axis = 'x'",
     r"flow_axis = depth_axis = 'x'"),
    (("species", 1, "type"), 1, r"atom types \[1, 1\] repeat", r"atom types \[1, 1\] repeat"),
])
def test_what_a_json_schema_cannot_say_is_checked_by_both_readers(change, value, contract,
                                                                   reader, tmp_path):
    """Cross-key rules: the model (validate_case_json) and read_case refuse them alike."""
    raw = _with(change, value)
    with pytest.raises(ContractError, match=contract):
        validate_case_json(raw)
    _hand_written_folder(tmp_path, raw)
    with pytest.raises(pp.DumpFormatError, match=reader):
        pp.read_case(tmp_path)


#: the README's example spec ("Your own dumps")
README_SPEC = {
    "particles": "particles.dump.gz", "columns": {},
    "contacts": {"file": "contacts.dump", "format": "lammps",
                 "columns": {"c_ids[1]": "id1", "c_ids[2]": "id2", "c_pl[1]": "bx"}},
    "units": "lj", "dimension": 3, "timestep": 1.0e-4, "axes": {"flow": "x", "depth": "z"},
    "species": [{"type": 1, "name": "grains", "diameter": "from_dump", "density": 1.0},
                {"type": 2, "name": "base", "diameter": 1.0, "density": 1.0, "frozen": True}],
    "boundaries": {"x": "periodic", "y": "periodic", "z": "wall"},
    "engine": {"name": "lammps", "version": "22 Jul 2025"},
}


def test_fields_spec_schema_and_reader_agree_on_the_documented_spec():
    from postprocess.foreign import SpecError, read_spec

    v = _validator("fields-spec")
    assert not list(v.iter_errors(README_SPEC))
    read_spec(README_SPEC)
    for bad, key in (({**README_SPEC, "timestep_s": 1e-6}, "timestep_s"),
                     ({**README_SPEC, "dimension": 4}, "dimension"),
                     ({**README_SPEC, "boundaries": {"z": ["wall", "shelf"]}}, "boundaries")):
        assert list(v.iter_errors(bad)), key
        with pytest.raises(SpecError, match=key):
            read_spec(bad)


def test_committed_case_reference_equals_export():
    """docs/case.md is generated from the case model (make schema) and lists every field
    --set can reach, optional ones and every cell kind's included, with its default."""
    from segflow.cli import settable_fields
    from segflow.contract import case_reference
    from segflow.presets import PRESETS

    committed = (ROOT / "docs" / "case.md").read_text()
    assert committed == case_reference(), (
        "docs/case.md is out of date with the case model; run `make schema` and commit it")
    rows = {ln.split("|")[1].strip().strip("`"): ln for ln in committed.splitlines()
            if ln.startswith("| `")}
    for name in PRESETS:
        for path in settable_fields(PRESETS[name]):
            # a mapping's keys (grains.volume_fractions.small) are in its row
            assert path in rows or path.rsplit(".", 1)[0] in rows, (
                f"{name}: {path} missing from docs/case.md")
    assert "| derived (see description) |" in rows["run.timestep"]
    assert "| `12345` |" in rows["run.seed"] and "(>= 1, <= 9e+08)" in rows["run.seed"]
    assert "optional (null: off)" in rows["run.steady"]
    assert "`\"ke\"`, `\"com_large\"`" in rows["run.steady.observable"]
