"""The packages' public names load their submodules on first use (segflow.lazy)."""

from __future__ import annotations

import importlib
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
