"""The packages' public names load their submodules on first use (segflow.lazy)."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("package", ["postprocess", "continuum"])
def test_every_public_name_is_the_submodule_object(package):
    pkg = importlib.import_module(package)
    for name in pkg.__all__:
        value = getattr(pkg, name)
        where = pkg._LAZY[name]
        owner = importlib.import_module(f"{package}.{name}" if where == package else where)
        assert value is (owner if where == package else getattr(owner, name)), name
        assert name in dir(pkg)
    with pytest.raises(AttributeError, match=f"module '{package}' has no attribute 'nope'"):
        pkg.nope  # noqa: B018


def test_importing_the_packages_or_the_steady_test_loads_no_scipy_optimize():
    """A fresh interpreter: ``import postprocess, continuum`` loads neither SciPy nor
    MDAnalysis, and the steady-state test (closed-form line fit) runs without
    scipy.optimize, the heaviest import of a short post-processing job."""
    code = (
        "import sys, numpy as np\n"
        "import postprocess, continuum\n"
        "assert not [m for m in sys.modules if m.split('.')[0] in ('scipy', 'MDAnalysis')]\n"
        "from postprocess.steady import steady_window\n"
        "rng = np.random.default_rng(1); t = np.arange(400.0)\n"
        "st = steady_window(t, 5 + rng.normal(0, 0.1, t.size))\n"
        "assert st.verdict == 'steady', st.criterion\n"
        "assert 'scipy.optimize' not in sys.modules\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=False)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr


def test_the_mpi_library_loads_with_lammps_not_with_the_packages():
    """``import segflow, postprocess, continuum`` maps no ``libmpi``; the first ``import
    lammps`` does (the start-up hook segflow_mpi_preload), without LD_LIBRARY_PATH."""
    code = (
        "def mapped():\n"
        "    return 'libmpi.so' in open('/proc/self/maps').read()\n"
        "import segflow, postprocess, continuum\n"
        "import postprocess.fields, continuum.segregation\n"
        "assert not mapped(), 'libmpi mapped by the packages'\n"
        "import lammps\n"
        "assert mapped(), 'libmpi not mapped by import lammps'\n"
        "print('ok')\n")
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=False)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
