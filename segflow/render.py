"""Render a validated case into an engine input folder: script, initial grains, description.

Safety: every value that reaches a LAMMPS script passes :func:`_safe_value` — numbers (bool,
int, finite float) and names from the fixed token list of the templates. A string from a case
description can never reach the script (LAMMPS has a ``shell`` command): the case model only
admits strings from fixed ``Literal`` lists, and the renderer refuses anything else.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from segflow import __version__
from segflow.case import (
    AnnularCell,
    Case,
    ChuteCell,
    LinearContact,
    ShearCell,
    case_to_dict,
    derive,
)
from segflow.h5io import write_text_atomic
from segflow.packing import (
    Footprint,
    base_layer,
    cubic_lattice,
    cylinder_layer,
    draw_diameters,
    pour_deposit,
)

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"

#: The only strings a template may print: LAMMPS keywords and names used by the templates.
_SAFE_TOKENS = frozenset({
    "si", "lj", "linear", "hertz", "granular", "gran/hooke/history", "p p fm", "p fm p",
    "p p p", "f f fm", "rough", "flat", "yes", "no", "z", "y", "zplane", "yplane",
    "0.0 -1.0", "-1.0 0.0", "inner", "outer", "bottom", "layered", "mixed",
    "chute, 3D", "chute, 2D", "restart.a", "restart.b",
})
_NAME = re.compile(r"[A-Za-z0-9_.+-]{1,64}")
#: context keys whose (single-word) values the templates print only in comment lines
_COMMENT_ONLY = frozenset({"context.name", "context.version"})


class RenderError(ValueError):
    """A value that is not allowed in an engine script reached the renderer."""


def check_context(value: Any, where: str = "context") -> Any:
    """Refuse anything but finite numbers, booleans and fixed tokens, recursively."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        if not math.isfinite(value):
            raise RenderError(f"{where} = {value!r}: non-finite numbers cannot be rendered")
        return float(value)
    if isinstance(value, str):
        if value in _SAFE_TOKENS or _NUMBERS.fullmatch(value):
            return value
        if where in _COMMENT_ONLY and _NAME.fullmatch(value):
            return value  # single-word names, printed only inside '#' comment lines
        raise RenderError(
            f"{where} = {value!r}: not an allowed engine-script token; only validated numbers "
            "and names from a fixed list may be rendered"
        )
    if isinstance(value, dict):
        return {k: check_context(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [check_context(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise RenderError(f"{where}: a value of type {type(value).__name__} cannot be rendered")


# a space-separated list of plain numbers (e.g. a gravity vector)
_NUMBERS = re.compile(r"-?\d+(\.\d*)?(e[-+]?\d+)?( -?\d+(\.\d*)?(e[-+]?\d+)?)*")


def _finalize(value: Any) -> Any:
    """Numbers print with full precision; strings are checked tokens or macro output."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise RenderError(f"non-finite number {value!r} in an engine script")
        return repr(value)
    return value


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        finalize=_finalize,
        keep_trailing_newline=True,
        autoescape=False,
    )


# --------------------------------------------------------------------------- initial grains
def _initial_grains(case: Case, derived: dict[str, Any]) -> dict[str, Any]:
    """Positions, diameters and types of the initial deposit, and the box, from the seed."""
    rng = np.random.default_rng(case.run.seed)
    g = case.grains
    cell = case.cell
    dim = derived["dimension"]
    d_small = draw_diameters(rng, g.d_small, g.spread, derived["n_small"])
    d_large = draw_diameters(rng, g.d_large, g.spread, derived["n_large"])
    d_max = max(g.d_large * (1 + g.spread), g.d_small * (1 + g.spread))
    geom = derived["geometry"]
    if isinstance(cell, ShearCell):
        diam = np.concatenate([d_small, d_large])
        types = np.concatenate([np.ones(len(d_small), int), np.full(len(d_large), 2)])
        pos, side = cubic_lattice(rng, diam)
        box = {"lo": [0.0, 0.0, 0.0], "hi": [side] * 3, "tilt": [0.0, 0.0, 0.0]}
        return {"pos": pos, "diam": diam, "type": types, "box": box}

    # rough base: a loose jittered monolayer of frozen grains on the floor
    if isinstance(cell, ChuteCell):
        horiz_hi = (geom["length"], geom["width"]) if dim == 3 else (geom["length"],)
        fp = Footprint(lo=(0.0,) * (dim - 1), hi=horiz_hi, periodic=True)
        d_base = geom["base_diameter"]
    else:
        Ri, Ro = geom["inner_radius"], geom["outer_radius"]
        # wall grains (radial jitter 0.1 d) reach 0.6 d into the cell; keep 2 % clearance
        face = 0.62 * geom["wall_grain_diameter"]

        def annulus(xy: np.ndarray, r: float) -> np.ndarray:
            rr = np.hypot(xy[:, 0], xy[:, 1])
            return (rr > Ri + face + r) & (rr < Ro - face - r)

        fp = Footprint(lo=(-Ro, -Ro), hi=(Ro, Ro), periodic=False, mask=annulus)
        d_base = g.d_small
    parts_pos, parts_d, parts_t = [], [], []
    z0 = 0.0
    rough = isinstance(cell, ChuteCell) or cell.bottom == "rough"
    if rough:
        # a jittered monolayer of frozen grains: a random slice of a loose packing
        base_pos = base_layer(rng, fp, d_base, dim=dim)
        parts_pos.append(base_pos)
        parts_d.append(np.full(len(base_pos), d_base))
        parts_t.append(np.full(len(base_pos), 3))
        z0 = float(base_pos[:, -1].max()) + 0.5 * d_base
    classes = [d_large, d_small]  # layered: large below small (seed 003 set-up)
    pf = cell.pour_fraction
    pos, lab, top = pour_deposit(rng, classes, fp, z0=z0, pour_fraction=pf,
                                 arrangement=cell.initial, dim=dim)
    diam = np.empty(len(lab))
    diam[lab == 0] = d_large[: int(np.sum(lab == 0))]
    diam[lab == 1] = d_small[: int(np.sum(lab == 1))]
    parts_pos.append(pos)
    parts_d.append(diam)
    parts_t.append(np.where(lab == 0, 2, 1))
    ztop = top + 2.0 * d_max
    if isinstance(cell, AnnularCell) and cell.walls == "rough":
        dw = geom["wall_grain_diameter"]
        for radius, wall_type in ((geom["inner_radius"], 4), (geom["outer_radius"], 3)):
            layer = cylinder_layer(rng, radius, dw, 0.0, ztop)
            parts_pos.append(layer)
            parts_d.append(np.full(len(layer), dw))
            parts_t.append(np.full(len(layer), wall_type))
    pos = np.vstack(parts_pos)
    diam = np.concatenate(parts_d)
    types = np.concatenate(parts_t)
    if isinstance(cell, ChuteCell):
        hi = [geom["length"], geom["width"], ztop] if dim == 3 else [geom["length"], ztop, 0.5]
        lo = [0.0, 0.0, 0.0] if dim == 3 else [0.0, 0.0, -0.5]
        if dim == 2:
            pos = np.column_stack([pos, np.zeros(len(pos))])
    else:
        pad = 2.0 * d_max + geom["wall_grain_diameter"]
        lo = [-geom["outer_radius"] - pad, -geom["outer_radius"] - pad, 0.0]
        hi = [geom["outer_radius"] + pad, geom["outer_radius"] + pad, ztop]
    return {"pos": pos, "diam": diam, "type": types, "box": {"lo": lo, "hi": hi, "tilt": None}}


def realised_buoyancy(case: Case, grains: dict[str, Any]) -> dict[str, float]:
    """Seed 001 buoyancy from the realised species masses: sum over grains of m b = 0.

    ``b_r = 2 b M_f / M`` and ``b_f = -2 b M_r / M`` (M: species masses), i.e.
    ``b_i = +-2 b (1 - phi_i)`` with the realised volume fractions; the template computes the
    same values in LAMMPS from ``mass(group)``.
    """
    cell = case.cell
    assert isinstance(cell, ShearCell)
    rising_type = 2 if cell.rising == "large" else 1
    vol = grains["diam"] ** 3
    m_r = float(vol[grains["type"] == rising_type].sum())
    m_f = float(vol[grains["type"] != rising_type].sum())
    falling = "small" if cell.rising == "large" else "large"
    return {cell.rising: 2.0 * cell.buoyancy * m_f / (m_r + m_f),
            falling: -2.0 * cell.buoyancy * m_r / (m_r + m_f)}


def _data_file(grains: dict[str, Any], density: float) -> str:
    """A LAMMPS data file (atom_style sphere: id type diameter density x y z)."""
    box = grains["box"]
    lines = ["segflow initial deposit (generated from the case seed)", "",
             f"{len(grains['pos'])} atoms", "4 atom types", ""]
    for ax, name in enumerate("xyz"):
        lines.append(f"{box['lo'][ax]!r} {box['hi'][ax]!r} {name}lo {name}hi")
    if box["tilt"] is not None:
        lines.append("0.0 0.0 0.0 xy xz yz")
    lines += ["", "Atoms # sphere", ""]
    pos, diam, types = grains["pos"], grains["diam"], grains["type"]
    body = [
        f"{i + 1} {int(t)} {d!r} {density!r} {x!r} {y!r} {z!r}"
        for i, (t, d, (x, y, z)) in enumerate(
            zip(types, diam.tolist(), pos.tolist(), strict=True))
    ]
    return "\n".join(lines + body) + "\n"


# --------------------------------------------------------------------------- context
def template_context(case: Case, derived: dict[str, Any], box_info: dict[str, Any],
                     restart_file: str | None = None) -> dict[str, Any]:
    """Everything a template may use: validated numbers and fixed-list names only.

    ``restart_file`` (``"restart.a"`` or ``"restart.b"``) renders the resume variant: the
    production stage continued from that checkpoint up to the planned last step.
    """
    g = case.grains
    c = case.contact
    dmax = g.d_large * (1 + g.spread)
    contact: dict[str, Any] = {
        "model": c.model, "restitution": c.restitution, "friction": c.friction,
        "tangential_damping": c.tangential_damping,
        "pair_style": derived["contact"]["pair_style"],
    }
    if isinstance(c, LinearContact):
        contact.update(kn=c.kn, kt=c.kt, gamma_n=derived["contact"]["gamma_n"],
                       gamma_t=c.tangential_damping * derived["contact"]["gamma_n"])
    else:
        contact.update(youngs_modulus=c.youngs_modulus, poisson_ratio=c.poisson_ratio)
    ctx: dict[str, Any] = {
        "version": __version__,
        "name": case.name,
        "units": case.units,
        "contact": contact,
        "contacts": case.output.contacts,
        "skin": 0.1 * dmax,
        "dt": derived["timestep"],
        "gravity": derived["gravity"],
        "settle_steps": derived["settle_steps"],
        "run_steps": derived["run_steps"],
        "dump_every": derived["dump_every"],
        "thermo_every": derived["thermo_every"],
        "restart_every": derived["restart_every"],
        "d_max": dmax,
        "resume": restart_file is not None,
    }
    if restart_file is not None:
        if restart_file not in ("restart.a", "restart.b"):
            raise RenderError(f"restart_file = {restart_file!r}: allowed 'restart.a', 'restart.b'")
        ctx["restart_file"] = restart_file
    cell = case.cell
    if isinstance(cell, ChuteCell):
        th = math.radians(cell.angle_deg)
        ctx["dimension"] = cell.dimension
        ctx["angle_deg"] = cell.angle_deg
        ctx["floor_wall"] = derived["geometry"]["floor_wall"]
        if cell.dimension == 3:
            ctx["slope_vector"] = f"{math.sin(th)!r} 0.0 {-math.cos(th)!r}"
        else:
            ctx["slope_vector"] = f"{math.sin(th)!r} {-math.cos(th)!r} 0.0"
    elif isinstance(cell, ShearCell):
        ctx.update(
            box=derived["geometry"]["box"], shear_rate=cell.shear_rate, buoyancy=cell.buoyancy,
            rising_type=1 if cell.rising == "small" else 2,
            falling_type=2 if cell.rising == "small" else 1,
            flip=cell.box_tilt_flip,
            compress_steps=max(derived["settle_steps"] // 2, 1),
        )
    elif isinstance(cell, AnnularCell):
        geom = derived["geometry"]
        backstop = 0.5 * geom["wall_grain_diameter"]
        ctx.update(inner_radius=geom["inner_radius"], outer_radius=geom["outer_radius"],
                   inner_backstop=geom["inner_radius"] - backstop,
                   outer_backstop=geom["outer_radius"] + backstop,
                   omega=geom["omega"], period=2.0 * math.pi / geom["omega"],
                   bottom=cell.bottom, rough_walls=cell.walls == "rough",
                   zhi=4.0 * box_info["hi"][2])  # walls far above any bouncing grain
    return ctx


def render_script(case: Case, derived: dict[str, Any] | None = None,
                  box_info: dict[str, Any] | None = None,
                  restart_file: str | None = None) -> str:
    """The engine script for a case (no files written); see :func:`template_context`."""
    derived = derived if derived is not None else derive(case)
    if box_info is None:
        box_info = _initial_grains(case, derived)["box"]
    ctx = template_context(case, derived, box_info, restart_file)
    template = {"chute": "chute", "shear_cell": "shear_cell", "annular": "annular"}[
        case.cell.kind]
    return render_template(f"lammps/{template}.lmp.j2", ctx)


def render_template(name: str, context: dict[str, Any]) -> str:
    """Render one template with StrictUndefined and the safe-value filter."""
    return _environment().get_template(name).render(**check_context(context))


def render_case(case: Case, outdir: str | Path) -> dict[str, Path]:
    """Write ``in.segflow``, ``data.init`` and ``case.json`` into ``outdir`` (atomically).

    Returns the paths written. ``case.json`` holds the case description, the derived
    quantities, the species table and the cell facts the post-processing reads.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    derived = derive(case)
    grains = _initial_grains(case, derived)
    script = render_script(case, derived, grains["box"])
    data = _data_file(grains, case.grains.density)
    derived["n_base"] = int(np.sum(grains["type"] == 3))
    derived["n_wall_moving"] = int(np.sum(grains["type"] == 4))
    derived["n_atoms"] = len(grains["type"])
    if isinstance(case.cell, ShearCell):
        derived["buoyancy_acceleration"] = realised_buoyancy(case, grains)
    for sp in derived["species"]:
        if sp["name"] == "base":
            sp["count"] = derived["n_base"]
        if sp["name"] == "inner_wall":
            sp["count"] = derived["n_wall_moving"]
    write_text_atomic(out / "in.segflow", script)
    write_text_atomic(out / "data.init", data)
    write_text_atomic(out / "case.json", json.dumps(case_json(case, derived), indent=2))
    return {"script": out / "in.segflow", "data": out / "data.init",
            "case": out / "case.json"}


def case_json(case: Case, derived: dict[str, Any]) -> dict[str, Any]:
    """The self-description of a case folder (read by ``postprocess``)."""
    cell = case.cell
    depth_axis = "y" if isinstance(cell, ChuteCell) and cell.dimension == 2 else "z"
    gvec: list[float]
    if isinstance(cell, ChuteCell):
        th = math.radians(cell.angle_deg)
        gmag = derived["gravity"]
        gvec = ([gmag * math.sin(th), 0.0, -gmag * math.cos(th)] if cell.dimension == 3
                else [gmag * math.sin(th), -gmag * math.cos(th), 0.0])
    elif isinstance(cell, AnnularCell):
        gvec = [0.0, 0.0, -derived["gravity"]]
    else:
        gvec = [0.0, 0.0, 0.0]
    return {
        "segflow_version": __version__,
        "case": case_to_dict(case),
        "derived": derived,
        "engine": {"name": case.engine},
        "species": derived["species"],
        "cell": ("chute2d" if isinstance(cell, ChuteCell) and cell.dimension == 2
                 else cell.kind),
        "dimension": derived["dimension"],
        "units": case.units,
        "timestep": derived["timestep"],
        "gravity": gvec,
        "shear_rate": derived.get("shear_rate"),
        "flow_axis": "x",
        "depth_axis": depth_axis,
    }
