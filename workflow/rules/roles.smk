# Which runs each prediction may see: calibration sets, roles, the inputs of the calibration
# and continuum jobs (functions only; the rules are in calibration.smk and continuum.smk).
#
# The calibration chutes of a dimension are the named ones (config calibration_chute: one case
# or a list, calibration_chute_2d) and their replicas (the same case but for run.seed). Where a
# dimension has
# several, each is predicted from parameters fitted on the others (leave-one-out: rule
# calibrate_without); a sole calibration chute is a fit (role "calibration"); every other chute
# is predicted from all of them. A judged chute's prediction reads only its rendered case and a
# calibration record fitted without it, never its own DEM.
#
# A rotating cell (annular, split-bottom) is predicted from the coupled model's fits on the
# other rotating runs of its grains (C_sr from all of them, the wall slip from those of its own
# kind: rule fit_radial); with no other run of its kind to take the slip from, it is a fit.


def _same_setup(a, b):
    """Two validated cases that differ at most in name and run.seed (replicas)."""

    def strip(case):
        run = case.run.model_copy(update={"seed": 1})
        return case.model_copy(update={"name": "-", "run": run})

    return strip(a) == strip(b)


def replicas(cid):
    """Chute cases with the same set-up as ``cid`` (another seed), ``cid`` excluded."""
    return [
        o
        for o in ids("chute")
        if o != cid and _same_setup(CASES[o]["model"], CASES[cid]["model"])
    ]


def _calibration_sets():
    """Config key -> the calibration chutes it names: the named ones and their replicas."""
    out = {}
    for key in ("calibration_chute", "calibration_chute_2d"):
        named = config.get(key)
        if named is not None:
            runs = []
            for one in [named] if isinstance(named, str) else named:
                runs += [c for c in (one, *replicas(one)) if c not in runs]
            out[key] = runs
    return out


CALIBRATION_SETS = _calibration_sets()
CALIBRATION_CHUTES = [c for runs in CALIBRATION_SETS.values() for c in runs]
#: chutes predicted leave-one-out (a calibration set of two or more)
LEAVE_ONE_OUT = [c for runs in CALIBRATION_SETS.values() if len(runs) > 1 for c in runs]


ROTATING = ("annular", "split_bottom")


def radial_sources(cid):
    """The other rotating runs whose fits predict ``cid``: the same grains; empty when none of
    them is of ``cid``'s kind (the wall slip has no source)."""
    grains = CASES[cid]["model"].grains
    same = [o for o in ids(*ROTATING) if o != cid and CASES[o]["model"].grains == grains]
    return same if any(CASES[o]["kind"] == CASES[cid]["kind"] for o in same) else []


def role(cid):
    """'calibration' for a sole calibration chute and for a rotating cell with no other run of
    its kind and grains (its coupled model fits C_sr and the wall slip on the run itself);
    'prediction' otherwise."""
    if CASES[cid]["kind"] in ROTATING:
        return "prediction" if radial_sources(cid) else "calibration"
    return (
        "calibration"
        if cid in CALIBRATION_CHUTES and cid not in LEAVE_ONE_OUT
        else "prediction"
    )


def calibration_file(cid):
    """The calibration record a case is predicted (or fitted) with."""
    if cid in LEAVE_ONE_OUT:
        return f"results/calibration/without/{cid}.yaml"
    return "results/calibration/calibration.yaml"


def _calibration_inputs(chutes):
    return {
        "shear": expand("results/measurements/{case}.json", case=ids("shear_cell")),
        "shear_fields": expand("results/fields/{case}.h5", case=ids("shear_cell")),
        "shear_cases": expand("results/cases/{case}.yaml", case=ids("shear_cell")),
        "chute_fields": expand("results/fields/{case}.h5", case=chutes),
        "chute_measurements": expand("results/measurements/{case}.json", case=chutes),
        "chute_cases": expand("results/cases/{case}.yaml", case=chutes),
    }


def calibration_without_inputs(wildcards):
    return _calibration_inputs([c for c in CALIBRATION_CHUTES if c != wildcards.case])


CALIBRATION_PARAMS = {
    "shear_ids": ids("shear_cell"),
    "calibration_chute": CALIBRATION_SETS["calibration_chute"],
    "calibration_chute_2d": CALIBRATION_SETS.get("calibration_chute_2d"),
    "paper": config["paper"],
    "selected": config["parameters"],
    "fit_points": config["continuum"]["fit_points"],
    "steps": config["continuum"]["steps"],
}


def continuum_inputs(wildcards):
    """A chute is predicted from its rendered case and a calibration fitted without it (no DEM
    of its own); a rotating cell's coupled model starts from its DEM's first window, with the
    other rotating runs' fits where it is predicted."""
    cid = wildcards.case
    if CASES[cid]["kind"] == "chute":
        return {
            "case": f"results/cases/{cid}.yaml",
            "calibration": calibration_file(cid),
        }
    return {
        "dem": f"results/dem/{cid}",
        "fields": f"results/fields/{cid}.h5",
        "calibration": calibration_file(cid),
        "radial": expand("results/calibration/radial/{case}.json", case=radial_sources(cid)),
    }


def compare_inputs(wildcards):
    """The run's fields, measurements (steady window), its prediction, and the fields of its
    replicas (replica noise)."""
    cid = wildcards.case
    return {
        "fields": f"results/fields/{cid}.h5",
        "measurements": f"results/measurements/{cid}.json",
        "continuum": f"results/continuum/{cid}.h5",
        "replicas": expand("results/fields/{case}.h5", case=replicas(cid)),
    }
