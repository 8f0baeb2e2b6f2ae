"""One contact law, two engines: two-grain collisions on LAMMPS and LIGGGHTS.

Both engines run the two-grain probe (``templates/{lammps,liggghts}/collision.*.j2``) with the
contact blocks of the production templates, from the same ``E, nu, e, mu`` (README "Contact
parameters across engines"). Measured here on the real binaries: the normal restitution, the
contact duration and the rebound spin of both grains agree within 2 % for equal (5/5 mm) and
unequal (5/10 mm) grains, head-on and oblique.
"""

from __future__ import annotations

import math
import subprocess
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from segflow.engines import liggghts
from segflow.engines.lammps import engine_env, lammps_binary
from segflow.render import render_template

pytestmark = pytest.mark.requires("liggghts")

E, NU, E_REST, MU, RHO = 5.0e6, 0.45, 0.4, 0.4, 2500.0
#: the comparable setting: with tangential damping on, the engines cap it differently at the
#: Coulomb limit (README "Contact parameters across engines"): the rebound spin differs by 3 %
#: at 30 deg and LAMMPS gives 41 % less at 70 deg (sliding), measured with this probe
TANGENTIAL_DAMPING = 0.0


def _contact(tangential_damping: float | None = None) -> SimpleNamespace:
    td = liggghts.tangential_damping_ratio(NU) if tangential_damping is None else \
        tangential_damping
    return SimpleNamespace(model="hertz", youngs_modulus=E, poisson_ratio=NU,
                           restitution=E_REST, friction=MU, tangential_damping=td)


def _hertz_tc(d1: float, d2: float, v: float) -> float:
    r_eff = 0.25 * d1 * d2 / (0.5 * (d1 + d2))
    m1, m2 = RHO * math.pi * d1**3 / 6, RHO * math.pi * d2**3 / 6
    m_eff = m1 * m2 / (m1 + m2)
    e_star = E / (2 * (1 - NU**2))
    return 2.87 * (m_eff**2 / (r_eff * e_star**2 * v)) ** 0.2


def collide(engine: str, d1: float, d2: float, speed: float, angle_deg: float,
            work: Path) -> dict[str, float]:
    """Run one collision; return restitution, contact duration and rebound spins."""
    work.mkdir(parents=True, exist_ok=True)
    gap = 1e-6
    x1 = -(0.5 * (d1 + d2) + gap)
    data = ["two-grain probe", "", "2 atoms", "4 atom types", "",
            "-0.05 0.05 xlo xhi", "-0.05 0.05 ylo yhi", "-0.05 0.05 zlo zhi", "",
            "Atoms # sphere", "",
            f"1 1 {d1!r} {RHO!r} {x1!r} 0.0 0.0", f"2 2 {d2!r} {RHO!r} 0.0 0.0 0.0"]
    (work / "data.init").write_text("\n".join(data) + "\n")
    a = math.radians(angle_deg)
    tc = _hertz_tc(d1, d2, speed * math.cos(a))  # normal impact speed
    dt = tc / 400.0
    c = _contact(TANGENTIAL_DAMPING)
    ctx = {"version": "test", "name": "probe", "units": "si", "n_types": 4, "dt": dt,
           "skin": 0.2 * d1, "steps": int(1.6 * tc / dt),
           "velocity": f"{speed * math.cos(a)!r} {speed * math.sin(a)!r} 0.0"}
    if engine == "lammps":
        ctx["contact"] = {"model": "hertz", "pair_style": "granular", "youngs_modulus": E,
                          "poisson_ratio": NU, "restitution": E_REST, "friction": MU,
                          "tangential_damping": c.tangential_damping}
        script = render_template("lammps/collision.lmp.j2", ctx)
        cmd = [str(lammps_binary()), "-in", "in.probe", "-log", "log.probe", "-screen", "none",
               "-nocite"]
        env = engine_env()
    else:
        ctx["contact"] = liggghts.contact_context(c)
        script = render_template("liggghts/collision.liggghts.j2", ctx)
        cmd = liggghts.command(1, "in.probe")
        cmd[cmd.index("log.lammps")] = "log.probe"
        env = liggghts.env()
    (work / "in.probe").write_text(script)
    out = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=120,
                         check=False, stdin=subprocess.DEVNULL)
    assert out.returncode == 0, (engine, (work / "log.probe").read_text()[-2000:])
    p = np.loadtxt(work / "probe.txt", comments="#")
    t, x1v, x2v, v1, v2, w1, w2 = p[:, 0], p[:, 1:4], p[:, 4:7], p[:, 7:10], p[:, 10:13], \
        p[:, 13:16], p[:, 16:19]
    sep = np.linalg.norm(x2v - x1v, axis=1) - 0.5 * (d1 + d2)
    inside = np.flatnonzero(sep < 0)
    assert inside.size > 10 and inside[-1] < len(t) - 5, "collision not resolved"
    i0, i1 = inside[0], inside[-1]
    # linear interpolation of the touching instants
    t_in = t[i0 - 1] + (t[i0] - t[i0 - 1]) * sep[i0 - 1] / (sep[i0 - 1] - sep[i0])
    t_out = t[i1] + (t[i1 + 1] - t[i1]) * sep[i1] / (sep[i1] - sep[i1 + 1])

    def vn(i: int) -> float:
        n = (x2v[i] - x1v[i]) / np.linalg.norm(x2v[i] - x1v[i])
        return float(np.dot(v1[i] - v2[i], n))

    return {"restitution": -vn(-1) / vn(0), "duration": t_out - t_in,
            "spin1": float(w1[-1, 2]), "spin2": float(w2[-1, 2]),
            "vt1": float(v1[-1, 1]), "tc_estimate": tc}


CASES = [  # (d1, d2, speed m/s, impact angle from the line of centres)
    (0.005, 0.005, 0.5, 0.0),     # head-on
    (0.005, 0.010, 0.5, 0.0),
    (0.005, 0.005, 0.5, 30.0),    # oblique, sticking for most of the contact
    (0.005, 0.010, 0.5, 30.0),
    (0.005, 0.005, 0.5, 70.0),    # oblique, sliding throughout
    (0.005, 0.010, 0.5, 70.0),
]


@pytest.mark.parametrize(("d1", "d2", "speed", "angle"), CASES)
def test_collision_same_on_both_engines(tmp_path: Path, d1: float, d2: float, speed: float,
                                        angle: float) -> None:
    lmp = collide("lammps", d1, d2, speed, angle, tmp_path / "lammps")
    lig = collide("liggghts", d1, d2, speed, angle, tmp_path / "liggghts")
    # the Hertz law itself: the elastic duration is Johnson's 2.87 (m*^2 / (R* E*^2 v_n))^(1/5);
    # the damping of e = 0.4 lengthens it by 13-16 % (measured); head-on, the viscoelastic
    # damping from beta(e) returns the nominal e (0.3997 measured)
    assert 1.0 < lmp["duration"] / lmp["tc_estimate"] < 1.2
    if angle == 0.0:
        assert lmp["restitution"] == pytest.approx(E_REST, abs=0.002)
    for key in ("restitution", "duration"):
        assert lig[key] == pytest.approx(lmp[key], rel=0.02), (key, lmp, lig)
    if angle == 0.0:
        assert abs(lmp["spin1"]) < 1e-9 and abs(lig["spin1"]) < 1e-9
    else:
        # a real spin-up: the contact point's tangential slip is a sizable fraction of v
        assert abs(lmp["spin1"]) * 0.5 * d1 > 0.02 * speed
        for key in ("spin1", "spin2", "vt1"):
            assert lig[key] == pytest.approx(lmp[key], rel=0.02), (key, lmp, lig)


def test_tangential_damping_ratio_formula() -> None:
    # sqrt(4 G*/E*) with E* = E/(2(1-nu^2)), G* = E/(4(2-nu)(1+nu)) (one material)
    for nu in (0.0, 0.25, 0.3, 0.45):
        e_star = 1.0 / (2 * (1 - nu**2))
        g_star = 1.0 / (4 * (2 - nu) * (1 + nu))
        assert liggghts.tangential_damping_ratio(nu) == pytest.approx(
            math.sqrt(4 * g_star / e_star), rel=1e-12)
    assert liggghts.tangential_damping_ratio(0.45) == pytest.approx(0.8424, abs=1e-4)
