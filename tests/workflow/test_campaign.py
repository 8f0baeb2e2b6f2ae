"""The tiny campaign run for real: numbers of every stage checked."""

import hashlib
import json
import math
import re
from pathlib import Path

import h5py
import numpy as np
import yaml
from pytest import approx

TINY = yaml.safe_load(Path(__file__).with_name("tiny.yaml").read_text())


def case_ids():
    ids = list(TINY["cases"])
    for sid, sw in TINY["sweeps"].items():
        for row in sw["rows"]:
            ids.append(sid + "/" + "_".join(f"{k}~{v}" for k, v in row.items()))
    return ids


def test_dem_folders_finished_and_no_running_leftovers(tiny_campaign):
    dem = tiny_campaign / "results" / "dem"
    for cid in case_ids():
        run = json.loads((dem / cid / "run.json").read_text())
        assert run["run"]["status"] == "finished"
    assert not list(dem.rglob("*.running"))


def test_fields_are_physical(tiny_campaign):
    for cid in case_ids():
        with h5py.File(tiny_campaign / "results" / "fields" / f"{cid}.h5") as fh:
            c = fh["fields/c_large"][()]
            phi = fh["fields/phi"][()]
        finite = c[np.isfinite(c)]
        assert finite.size > 0.5 * c.size, cid
        assert np.all((finite >= -1e-9) & (finite <= 1 + 1e-9)), cid
        p = phi[np.isfinite(phi)]
        # the tiny annular gap is 3 d wide: wall layers and the kernel keep phi lower there
        assert np.all((p >= 0) & (p <= 1)) and p.max() > (0.2 if cid == "annular" else 0.3), cid


def test_calibration_kappa_and_diffusivity(tiny_campaign):
    cal = yaml.safe_load((tiny_campaign / "results/calibration/calibration.yaml").read_text())
    c = cal["calibrated"]
    assert math.isfinite(c["kappa"]) and c["kappa"] > 0
    assert math.isfinite(c["kappa_err"]) and 0 < c["kappa_err"] < c["kappa"]
    # same order as Bancroft & Johnson 2021 (0.17 +- 0.03); the tiny runs are short, so a factor 3
    assert 0.17 / 3 < c["kappa"] < 0.17 * 3
    # D_z / (d^2 gdot) ~ 0.05 over 0.01 < I < 0.8 (Bancroft & Johnson 2021 eq. 3.18)
    for run in cal["shear_runs"]:
        assert 0.01 < run["Dz_scaled"] < 0.2, run
    assert c["S_r"] > 0 and math.isfinite(c["S_r_err"])
    assert cal["paper"]["kappa"] == 0.17 and cal["selected"] == "calibrated"


def test_comparison_errors_computed(tiny_campaign):
    lines = (tiny_campaign / "results/comparison/summary.tsv").read_text().strip().splitlines()
    header = lines[0].split("\t")
    rows = [dict(zip(header, ln.split("\t"), strict=True)) for ln in lines[1:]]
    compared = [i for i in case_ids() if not i.startswith("shear")]
    assert sorted(r["case"] for r in rows) == sorted(compared)
    for r in rows:
        assert 0 <= float(r["rms_c"]) < 0.3, r
        assert 0 <= float(r["com_err"]) < 0.3, r
        # chutes: RMS error / max DEM speed. Annular: RMS v_theta error / inner-wall speed,
        # where the steady NGF annular flow converged (the tiny 2-d gap at R_i Omega = sqrt(gd)
        # has none: the solver says so with its residual history and the error stays NaN)
        err = float(r["velocity_err"])
        if r["case"] == "annular":
            assert math.isnan(err) or 0 <= err < 0.5, r
        else:
            assert 0 <= err < 2.0, r
    for cid in compared:
        with h5py.File(tiny_campaign / "results/continuum" / f"{cid}.h5") as fh:
            cc = fh["c"][()]
            info = json.loads(fh.attrs["info"])
            phi = fh["phi"][()] if "phi" in fh else None
        assert np.all((cc >= -1e-9) & (cc <= 1 + 1e-9))
        if cid == "annular":
            # the coupled annular model starts from the DEM's first window
            with h5py.File(tiny_campaign / "results/fields" / f"{cid}.h5") as fh:
                c0 = fh["fields/c_large"][0]
            ok = np.isfinite(c0)
            assert np.allclose(cc[0][ok], c0[ok], atol=1e-6)
            continue
        # a chute prediction starts from the case's own initial state, holding its share of
        # large grains (volume fraction of the solids), and is a 3-member S_r +- sigma ensemble
        case = yaml.safe_load((tiny_campaign / "results/cases" / f"{cid}.yaml").read_text())
        f_l = case["grains"]["volume_fractions"]["large"]
        assert cc.shape[0] == 3
        assert np.sum(cc[1, 0] * phi) / np.sum(phi) == approx(f_l, rel=1e-9)
        if case["cell"]["initial"] == "mixed":
            assert np.allclose(cc[1, 0], f_l)
        else:
            assert cc[1, 0, 0] == 1.0 and cc[1, 0, -1] == 0.0
        assert info["inputs_sha256"]["case"] == hashlib.sha256(
            (tiny_campaign / "results/cases" / f"{cid}.yaml").read_bytes()).hexdigest()


def test_comparison_records_roles_bands_and_hashes(tiny_campaign):
    """The comparison record (docs/continuum.md): the tiny campaign's 3D chute and 2D chute at
    c = 0.3 are its sole calibration chutes (fits), the 2D chute at c = 0.5 a prediction from
    parameters fitted without it; every chute carries a band and a finite, non-zero ratio_err;
    the prediction's hash is the continuum file's."""
    roles = {"chute": "calibration", "chute2d/large~0.3_small~0.7": "calibration",
             "chute2d/large~0.5_small~0.5": "prediction", "annular": "calibration"}
    for cid, role in roles.items():
        rec = json.loads((tiny_campaign / "results/comparison" / f"{cid}.json").read_text())
        assert rec["role"] == role, (cid, rec["role"])
        assert (cid in rec["fitted_on"]) == (role == "calibration"), (cid, rec["fitted_on"])
        assert rec["prediction_sha256"] == hashlib.sha256(
            (tiny_campaign / "results/continuum" / f"{cid}.h5").read_bytes()).hexdigest()
        assert rec["ratio"] == approx(rec["rms_c"] / rec["baseline_rms"], rel=1e-12)
        if cid == "annular":
            continue
        assert set(rec["inputs_sha256"]) == {"calibration", "case"}
        assert math.isfinite(rec["rms_c_band"]) and rec["rms_c_band"] > 0, rec
        assert math.isfinite(rec["ratio_err"]) and rec["ratio_err"] > 0, rec
        lo, _, hi = rec["rms_c_members"]
        assert rec["rms_c_band"] == approx(abs(hi - lo) / 2, rel=1e-12)


def test_annular_coupled_model(tiny_campaign):
    """The annular continuum stage runs the coupled axisymmetric model (continuum.coupled_dem):
    c stays in [0, 1], its mass (integral of c dV) is conserved to 1e-10, the centroid and the
    wall/bulk velocity errors are finite (bulk: NaN where no bin lies a grain from every wall),
    and C_sr is either fitted with a finite error or its sensitivity (C_sr = 0 and >= 2 more
    values) is reported with the reason."""
    for cid in [i for i in case_ids() if i.startswith("annular")]:
        cmp_ = json.loads((tiny_campaign / "results/comparison" / f"{cid}.json").read_text())
        co = cmp_["coupled"]
        assert isinstance(co, dict), co                 # the coupled model ran, not the fallback
        assert co["mass_drift"] < 1e-10
        assert math.isfinite(co["centroid_r_err"]) and math.isfinite(co["centroid_z_err"])
        assert math.isfinite(co["v_rms_wall"]) and co["v_rms_wall"] >= 0
        assert co["slip_length"]["inner"] >= 0 and co["slip_length"]["outer"] >= 0
        if co["C_sr_resolved"]:
            assert math.isfinite(co["C_sr_err"]) and co["C_sr"] > 2 * co["C_sr_err"]
        else:
            assert "not" in co["C_sr_reason"] and co["C_sr_used"] == 0.0
            sweep = [s["C_sr"] for s in co["sensitivity"]]
            assert 0.0 in sweep and len(sweep) >= 3
        with h5py.File(tiny_campaign / "results/continuum" / f"{cid}.h5") as fh:
            assert json.loads(fh.attrs["info"])["model"] == "coupled_annular"
            cs = fh["c_sweep"][()]
        assert np.all((cs >= -1e-9) & (cs <= 1 + 1e-9))
        figs = json.loads((tiny_campaign / "results/plots" / cid / "figures.json").read_text())
        assert "coupled_rz.png" in [f["file"] for f in figs], figs


def test_report_has_every_case_and_renders(tiny_campaign, require_tool):
    html = (tiny_campaign / "results/report/report.html").read_text()
    for cid in case_ids():
        assert f'id="case-{cid}"' in html, cid
    assert "http://" not in html.replace("http://www.w3.org", "")  # self-contained
    n_img = len(re.findall(r'<img [^>]*src="data:image/png;base64,', html))
    assert n_img >= 4 * 4 + 4  # chute-like pages have >= 4 figures, plus calibration
    assert html.count("provenance:") == n_img
    shot = json.loads((tiny_campaign / "results/report/screenshot.json").read_text())
    if shot["status"].startswith("skipped"):  # no browser: skipped here, a CI failure
        require_tool("chromium", f"report not rendered in a browser: {shot['status']}")
    assert shot["status"] == "rendered"
    assert shot["pixel_std"] > 0.05 and shot["nonwhite_fraction"] > 0.02


def test_paper_parameters_selectable_rerun_only_downstream(tiny_campaign):
    """Switching to the literature parameters reruns continuum and later stages, not the DEM."""
    from .conftest import TINY as tiny_cfg
    from .conftest import snakemake

    proc = snakemake(tiny_campaign, "--configfile", tiny_cfg, "--config", "parameters=paper", "-n")
    assert proc.returncode == 0, proc.stderr[-2000:]
    plan = proc.stdout.split("Job stats:")[1].split("\n\n")[0]
    assert "continuum" in plan and "report_html" in plan
    assert "dem " not in plan and "fields " not in plan


def test_validation_rows_from_the_tiny_runs(tiny_campaign):
    """claims.json: every claim present, resolved rows finite, verdicts follow the rules."""
    from postprocess import validation as V

    doc = json.loads((tiny_campaign / "results/validation/claims.json").read_text())
    rows = {r["id"]: r for r in doc["claims"]}
    expected = {"bj-kappa", "bj-kappa-rising", "bj-linear-B", "bj-drag-exponent", "bj-Dz",
                "bj-Dy", "bj-pressure", "chute-inverts", "chute-slope", "chute-friction",
                "chute-contacts", "chute2d-qp", "chute2d-qp-contacts", "chute2d-mu_s",
                "poster-bagnold",
                "gray-peclet", "continuum-chute", "continuum-annular"}
    assert expected <= set(rows), sorted(expected - set(rows))
    assert doc["provenance"]["stage"] == "validation"
    assert sum(doc["counts"].values()) == len(rows)
    for r in rows.values():
        assert r["verdict"] in V.VERDICTS, r
        if r["verdict"] != V.AGREES:
            assert r["reason"], r                      # a row that does not agree says why
        if r["verdict"] in (V.AGREES, V.DISAGREES):
            assert math.isfinite(r["value"]) and math.isfinite(r["err"]) and r["err"] >= 0, r
            # the verdict follows from the published claim, the value and the steadiness
            pub = V.Published(**r["published"])
            steady = not (r["gated"] and any(run["steady"] is False for run in r["runs"]))
            assert V.verdict(pub, r["value"], r["err"], steady=steady)[0] == r["verdict"], r
        assert r["runs"] or "no run" in r["reason"], r
        for run in r["runs"]:
            assert run["grains"] > 0 and run["duration"] > 0, run
    # measured in every campaign with a shear sweep and a layered chute: finite numbers
    for cid in ("bj-kappa", "bj-Dz", "bj-Dy", "chute-inverts", "chute-contacts"):
        assert math.isfinite(rows[cid]["value"]) and math.isfinite(rows[cid]["err"]), rows[cid]
    # D_z over Bancroft & Johnson's eq. 3.18 at each run's I: the same order (the tiny runs
    # are short)
    assert 0.3 < rows["bj-Dz"]["value"] < 3.0
    # two tiny shear runs span I by less than a decade: the drag exponent cannot be resolved
    assert rows["bj-drag-exponent"]["verdict"] == V.UNRESOLVED
    # the tiny campaign has one 3D chute: slope and friction trends are not testable
    assert "no two layered chutes" in rows["chute-slope"]["reason"]
    html = (tiny_campaign / "results/report/report.html").read_text()
    assert 'id="validation"' in html
    for cid in rows:
        assert f'id="claim-{cid}"' in html, cid
    assert "± nan" not in html and "±nan" not in html


def _dry_run_jobs(workdir):
    """The default campaign's dry-run plan: [(rule, wildcards case or None, inputs, outputs)]."""
    from .conftest import snakemake

    proc = snakemake(workdir, "-n")
    assert proc.returncode == 0, proc.stderr[-2000:]
    jobs = []
    for block in re.split(r"\n(?=(?:local)?rule \w+:)", proc.stdout):
        m = re.match(r"(?:local)?rule (\w+):", block)
        if not m:
            continue
        field = {k: v.strip() for k, v in re.findall(r"^\s+(\w+): (.*)$", block, re.M)}
        case = re.search(r"case=([^,\s]+)", field.get("wildcards", ""))
        jobs.append((m.group(1), case.group(1) if case else None,
                     [p.strip() for p in field.get("input", "").split(",") if p.strip()],
                     [p.strip() for p in field.get("output", "").split(",") if p.strip()]))
    return jobs


def test_predictions_are_made_without_the_judged_runs_dem(tmp_path):
    """Snakemake dry-run of the default campaign: each judged chute's prediction job depends,
    through every job upstream of it, on no file of that run's DEM (its folder, fields,
    measurements); the 3D replicas are predicted leave-one-out, the 2D chute at c = 0.5 out of
    sample, and the sole 2D calibration chute is a fit."""
    jobs = _dry_run_jobs(tmp_path)
    producer = {out: (rule, case, inputs) for rule, case, inputs, outs in jobs for out in outs}

    def upstream(path, seen):
        if path in seen or path not in producer:
            return seen
        seen.add(path)
        for p in producer[path][2]:
            upstream(p, seen)
        return seen

    cont = {case: inputs for rule, case, inputs, _ in jobs if rule == "continuum"}
    judged = ["chute", "chute_replica", "chute2d/large~0.5_small~0.5"]
    assert set(judged) <= set(cont)
    for cid in judged:
        files = set()
        for p in cont[cid]:
            files |= upstream(p, set()) | {p}
        own = {f"results/dem/{cid}", f"results/fields/{cid}.h5",
               f"results/measurements/{cid}.json"}
        assert not files & own, (cid, sorted(files & own))
        assert f"results/cases/{cid}.yaml" in cont[cid]
    assert "results/calibration/without/chute.yaml" in cont["chute"]
    assert "results/calibration/without/chute_replica.yaml" in cont["chute_replica"]
    # the other replica's DEM does enter (it is what the parameters are fitted on)
    assert "results/fields/chute_replica.h5" in upstream(
        "results/calibration/without/chute.yaml", set())
    # the sole 2D calibration chute is fitted on itself: its fit may see its own DEM
    fit = "chute2d/large~0.3_small~0.7"
    assert f"results/fields/{fit}.h5" in upstream("results/calibration/calibration.yaml", set())
