# Helpers: config validation with readable messages, the case table, job sizing.

import json
import math
import re
from pathlib import Path

import pandas as pd
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import Paramspace, validate

from segflow.campaign import ConfigError, read_sweep_table, sweep_rows
from segflow.campaign import check_config as campaign_check
from segflow.case import CaseError, case_to_dict, derive, load_case, read_case_file
from segflow.cells import CELLS
from segflow.cost import estimate
from segflow.presets import PRESETS, merge, preset, resolve

SCHEMA = workflow.source_path("../schemas/config.schema.yaml")
KINDS = tuple(CELLS)  # cell kinds: "chute", "shear_cell", "annular", ...
#: the kinds the campaign's analysis, continuum and plot rules handle
CAMPAIGN_KINDS = ("chute", "shear_cell", "annular", "split_bottom")


def _where(path):
    return ".".join(str(p) for p in path) or "(top level)"


def check_config(cfg):
    """Raise WorkflowError naming each offending key and the reason (before any job).

    segflow.campaign.check_config: alias-bomb size limit, NaN/inf anywhere, the JSON schema;
    each case and sweep names exactly one of 'preset' and 'file' (checked first for its
    plainer message). A section of the wrong shape (``cases:`` as a list) is left to the
    schema, which names the key.
    """
    for group in ("cases", "sweeps"):
        section = cfg.get(group)
        for cid, spec in section.items() if isinstance(section, dict) else ():
            if isinstance(spec, dict) and ("preset" in spec) == ("file" in spec):
                raise WorkflowError(
                    f"config key '{group}.{cid}': give exactly one of 'preset' (a segflow "
                    "preset name) or 'file' (a case description, YAML or JSON)"
                )
    with open(SCHEMA) as fh:
        schema = yaml.safe_load(fh)
    try:
        campaign_check(cfg, schema)
    except ConfigError as err:
        raise WorkflowError(str(err)) from None
    validate(cfg, SCHEMA, set_default=True)


def _set_dotted(tree, dotted, value):
    keys = dotted.split(".")
    node = tree
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value


def _sweep_table(sid, spec):
    where = f"config key 'sweeps.{sid}'"
    if bool(spec.get("table")) == bool(spec.get("rows")):
        raise WorkflowError(
            f"{where}: give exactly one of 'table' (a file) or 'rows' (inline)"
        )
    if spec.get("table"):
        path = Path(spec["table"])
        if not path.is_file() and not path.is_absolute():
            path = Path(workflow.basedir) / path  # tables shipped with the workflow
        if not path.is_file():
            raise WorkflowError(f"{where}.table: file {str(path)!r} does not exist")
        try:  # decoded and checked safely: UTF-8, finite numbers, no duplicate rows
            header, rows = read_sweep_table(path, f"{where}.table")
        except ConfigError as err:
            raise WorkflowError(str(err)) from None
        df = pd.DataFrame(rows, columns=header)
    else:
        try:
            rows = sweep_rows(spec["rows"], f"{where}.rows")
        except ConfigError as err:
            raise WorkflowError(str(err)) from None
        df = pd.DataFrame(rows)
    wanted = list(spec["columns"])
    missing = [c for c in wanted if c not in df.columns]
    extra = [c for c in df.columns if c not in wanted]
    if missing or extra:
        raise WorkflowError(
            f"{where}: table columns {list(df.columns)} do not match 'columns' {wanted}"
            + (f"; missing column(s) {missing}" if missing else "")
            + (f"; unexpected column(s) {extra}" if extra else "")
        )
    if df.isna().any().any():
        raise WorkflowError(f"{where}: the table has empty cells")
    return df[wanted]


def _source(spec):
    """How the case names its starting point: 'preset NAME' or 'file PATH'."""
    if spec.get("file"):
        return f"file {spec['file']}"
    return f"preset {spec['preset']}"


def _case_file(cid, path):
    p = Path(path)
    if not p.is_file() and not p.is_absolute():
        p = Path(workflow.basedir) / p  # case files shipped with the workflow
    if not p.is_file():
        raise WorkflowError(f"case '{cid}': file {str(path)!r} does not exist")
    try:
        return read_case_file(p)
    except CaseError as err:
        raise WorkflowError(f"case '{cid}': {err}") from None


def _base(cid, spec, engine="lammps"):
    """The preset or case file of a case or sweep on the campaign's engine, merged with its
    overrides (an ``engine`` the file sets wins over the campaign's, as overrides do).
    """
    if spec.get("file"):
        raw = _case_file(cid, spec["file"])
        data = merge({"engine": engine}, raw)
    else:
        try:
            name = resolve(spec["preset"])
        except KeyError as err:
            raise WorkflowError(f"case '{cid}': {err.args[0]}") from None
        data = merge(preset(name), {"engine": engine})
    return merge(data, spec.get("overrides", {}))


def _add_case(table, cid, spec, data, sweep=None):
    data["name"] = re.sub(r"[~/]", "-", cid)[:64]
    try:
        case = load_case(data)
    except CaseError as err:
        raise WorkflowError(f"case '{cid}' ({_source(spec)}): {err}") from None
    d = derive(case)
    if d.cell.kind not in CAMPAIGN_KINDS:
        raise WorkflowError(
            f"case '{cid}' ({_source(spec)}): cell kind {d.cell.kind!r} has no campaign "
            f"analysis yet (allowed: {', '.join(CAMPAIGN_KINDS)}); run it with 'segflow run'"
        )
    same = case_to_dict(case)
    for other_id, other in table.items():
        if {**other["case"], "name": same["name"]} == same:
            raise WorkflowError(
                f"case '{cid}' is the same case as '{other_id}' (duplicate row or case); "
                "remove one"
            )
    table[cid] = {
        "cost": estimate(case, d),
        "case": case_to_dict(case),  # JSON-able: params, provenance
        "model": case,  # the validated case: read its attributes
        "kind": d.cell.kind,
        "dimension": d.dimension,
        "sweep": sweep,
        "description": spec.get("description", ""),
        "n_flowing": d.n_flowing,
        "steps": d.total_steps,  # all stages, as the cell counts them
    }


def build_cases(cfg):
    """Case id -> {case (validated dict), model (the Case), kind, dimension, sweep, description,
    n_flowing, steps}."""
    table = {}
    for cid, spec in cfg["cases"].items():
        _add_case(table, cid, spec, _base(cid, spec, cfg.get("engine", "lammps")))
    for sid, spec in cfg["sweeps"].items():
        df = _sweep_table(sid, spec)
        space = Paramspace(df, filename_params="*")
        base = _base(sid, spec, cfg.get("engine", "lammps"))
        # rows as records: each column keeps its own type (an integer column such as a seed
        # stays integer; iterrows would turn a row of mixed columns into floats)
        records = df.to_dict("records")
        for pattern, row in zip(space.instance_patterns, records):
            data = merge(base, {})
            for col, dotted in spec["columns"].items():
                value = row[col]
                _set_dotted(
                    data, dotted, value.item() if hasattr(value, "item") else value
                )
            _add_case(table, f"{sid}/{pattern}", spec, data, sweep=sid)
    if not table:
        raise WorkflowError("invalid campaign configuration: no cases and no sweeps")
    cal = cfg["calibration_chute"]
    # without a shear-cell case the calibration takes kappa and the D_z law from config
    # 'paper' (continuum.calibration.calibrate says so in its notes)
    for one in [cal] if isinstance(cal, str) else cal:
        if one not in table or table[one]["kind"] != "chute":
            raise WorkflowError(
                f"config key 'calibration_chute' = {one!r}: must name a chute case (or a "
                f"list of them); chute cases: "
                f"{[c for c, r in table.items() if r['kind'] == 'chute']}"
            )
    cal2 = cfg.get("calibration_chute_2d")
    if cal2 is not None and (
        cal2 not in table
        or table[cal2]["kind"] != "chute"
        or table[cal2]["dimension"] != 2
    ):
        raise WorkflowError(
            f"config key 'calibration_chute_2d' = {cal2!r}: must name a 2D chute case or be "
            f"null; 2D chute cases: "
            f"{[c for c, r in table.items() if r['kind'] == 'chute' and r['dimension'] == 2]}"
        )
    return table


def ids(*kinds):
    """Case ids of the given cell kinds (all dimensions)."""
    unknown = set(kinds) - set(KINDS)
    if unknown:
        raise WorkflowError(
            f"unknown cell kind(s) {sorted(unknown)}; allowed: {list(KINDS)}"
        )
    return [cid for cid, rec in CASES.items() if rec["kind"] in kinds]


# ----------------------------------------------------------------------- job sizing
def dem_tasks(wildcards):
    n = CASES[wildcards.case]["n_flowing"]
    m = config["mpi"]
    return max(1, min(m["max_tasks"], math.ceil(n / m["atoms_per_task"])))


def dem_runtime(wildcards, attempt=1):
    """Minutes: grains * steps / (rate * tasks) * safety, at least mpi.min_runtime, times
    mpi.retry_runtime_factor ** (attempt - 1), at most mpi.max_runtime: a job killed at its
    time limit is resubmitted with a longer one and resumes from its checkpoint.
    """
    rec, m = CASES[wildcards.case], config["mpi"]
    seconds = (
        rec["n_flowing"]
        * rec["steps"]
        / (m["atom_steps_per_second"] * dem_tasks(wildcards))
    )
    base = max(m["min_runtime"], math.ceil(seconds * m["runtime_safety"] / 60))
    # never above the partition's limit: a longer run is a chain of resubmissions, each
    # resuming from the last checkpoint (--retries)
    return min(m["max_runtime"], math.ceil(base * m["retry_runtime_factor"] ** (attempt - 1)))


def dem_mem_mb(wildcards):
    """MB: the job's own overhead + per rank + per thousand grains."""
    n, m = CASES[wildcards.case]["n_flowing"], config["mpi"]
    per_task = m["mem_mb_per_task"] * dem_tasks(wildcards)
    return int(m["job_overhead_mb"] + per_task + m["mem_mb_per_kgrain"] * n / 1000)


# ----------------------------------------------------------------------- lookups
def dem_mpi(wildcards):
    """The launcher command of a multi-rank DEM job; None (no MPI job) for one rank.

    The SLURM executor refuses an MPI job with one task, and a 1-rank run needs no launcher.
    """
    if dem_tasks(wildcards) == 1:
        return None
    m = config["mpi"]
    return " ".join([m["launcher"], *m["launcher_args"]])


def validation_ids():
    """Case ids by the role they play in the validation rows."""
    chutes = ids("chute")
    return {
        "shear": ids("shear_cell"),
        "chute": [c for c in chutes if CASES[c]["dimension"] == 3],
        "chute2d": [c for c in chutes if CASES[c]["dimension"] == 2],
        "annular": ids("annular"),
        "split_bottom": ids("split_bottom"),
    }


def tracked_chutes():
    """Layered 3D chutes: their tracked grains' contact counts need the DEM folder."""
    return [
        cid
        for cid in validation_ids()["chute"]
        if CASES[cid]["model"].cell.initial == "layered"
    ]


def case_dict(wildcards):
    """The validated case as canonical JSON (sorted keys): a params change means a real change."""
    return json.dumps(CASES[wildcards.case]["case"], sort_keys=True)


def case_cell(wildcards):
    """The case's cell kind and dimension, e.g. {"kind": "chute", "dimension": 2}."""
    rec = CASES[wildcards.case]
    return {"kind": rec["kind"], "dimension": rec["dimension"]}


def plot_inputs(wildcards):
    case = wildcards.case
    inp = {
        "fields": f"results/fields/{case}.h5",
        "measurements": f"results/measurements/{case}.json",
    }
    if CASES[case]["kind"] != "shear_cell":
        inp["continuum"] = f"results/continuum/{case}.h5"
        inp["comparison"] = f"results/comparison/{case}.json"
    return inp


# ----------------------------------------------------------------------- in-process jobs
def write_case_yaml(case, path, log):
    """Validate a case mapping and write it as YAML (rule render_case)."""
    from segflow.h5io import write_text_atomic

    validated = load_case(json.loads(case))
    write_text_atomic(path, yaml.safe_dump(case_to_dict(validated), sort_keys=False))
    Path(log).write_text(f"rendered {validated.name}\n")


def comparison_table(paths, out):
    """Collect per-case comparison errors into one TSV (rule comparison_table)."""
    from segflow.h5io import write_text_atomic

    cols = (
        "case parameters role rms_c rms_c_band baseline_rms ratio ratio_err rms_c_static "
        "com_err velocity_err"
    ).split()
    lines = ["\t".join(cols)]
    for path in paths:
        rec = json.loads(Path(path).read_text())
        cells = [rec[c] if isinstance(rec[c], str) else f"{rec[c]:.4g}" for c in cols]
        lines.append("\t".join(cells))
    write_text_atomic(out, "\n".join(lines) + "\n")


def campaign_cost(table, cfg, dryrun, main_process=True):
    """Print each case's cost and the total (stderr); above config 'confirm' thresholds a
    real run (not a dry run) needs confirm.yes = true."""
    import sys

    costs = [rec.pop("cost") for rec in table.values()]
    hours = sum(c.core_hours for c in costs)
    gb = sum(c.dump_gb for c in costs)
    if main_process:
        print(
            "segflow campaign cost (segflow.cost: 1-rank estimate, within the factor shown "
            "of measured runs):",
            file=sys.stderr,
        )
        for cid, c in zip(table, costs):
            print(f"  {cid}: {c.line()}", file=sys.stderr)
        print(
            f"  total: {len(costs)} DEM runs, {sum(c.atom_steps for c in costs):.3g} "
            f"atom-steps, ~{hours:.3g} core-hours, ~{gb:.3g} GB of dumps",
            file=sys.stderr,
        )
    conf = cfg.get("confirm") or {}
    max_h, max_gb = conf.get("core_hours", 50), conf.get("dump_gb", 20)
    why = [f"~{hours:.3g} core-hours > {max_h:g}"] if hours > max_h else []
    why += [f"~{gb:.3g} GB of dumps > {max_gb:g}"] if gb > max_gb else []
    if why and not conf.get("yes", False) and not dryrun and main_process:
        raise WorkflowError(
            f"this campaign is large ({'; '.join(why)}): rerun with "
            "--config confirm='{yes: true}' to start it, or raise confirm.core_hours / "
            "confirm.dump_gb (a dry run, -n, only prints the cost)"
        )
    return {"core_hours": hours, "dump_gb": gb}


check_config(config)
CASES = build_cases(config)
COST = campaign_cost(
    CASES,
    config,
    workflow.dryrun or getattr(workflow.output_settings, "dryrun", False),
    not workflow.remote_exec,
)
