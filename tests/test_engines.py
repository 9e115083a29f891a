"""The two engines of toolkit.batch against each other: the compiled loop with the planar closed form
("numba") and with Pinocchio's ABA as the rigid-body solve ("pinocchio", the reference path). They
share the law's step, the physics and the metrics, so what differs, and is measured here, is the
rigid-body solve. Tolerances: trajectories max |q - q_run| <= 1e-12 rad and the same stop step;
metrics rtol 1e-9. Short horizons (0.4-1 s) except the 10 s BSMC and FTSMC runs. An independent
Python PD law on the Python driver is the reference of the non-planar case.
"""

from __future__ import annotations

import numpy as np
import pytest

from toolkit import load_model
from toolkit.batch import STOP_REASONS, batch_structure, check_closed_form, simulate_batch
from toolkit.batch.structure import model_variant
from toolkit.closed_form import planar2r_from_model
from toolkit.errors import InputError, ModelStructureError

Q_TOL = 1e-12  # rad
M_RTOL = 1e-9

CASES = [
    ("zero", None),
    ("pd", None),
    ("smc", "consistent"),
    ("smc", "printed"),
    ("ftsmc", "consistent"),
    ("ftsmc", "printed"),
    ("bsmc", "printed"),
    ("bsmc", "consistent"),
    ("known_model", None),
    ("ftsmc_model", None),
    ("logblf", "rbf"),
    ("logblf", "exact"),
]

# three runs that differ in everything a run holds
VARIED = {
    "m2": [3.59, 4.6, 2.7],
    "m1": [12.1, 11.0, 13.0],
    "sigma1": [[5.4, 6.2], [4.0, 5.0], [8.0, 9.0]],
    "Fc": [[0.061, 0.06], [0.08, 0.05], [0.061, 0.07]],
    "period": [1e-3, 2e-3, 5e-4],
    "q0": [[-0.05, 0.05], [0.02, -0.03], [-0.04, 0.06]],
    "dq0": [[0.0, 0.0], [0.1, -0.2], [0.0, 0.05]],
    "dist_constant": [[0.0, 0.0], [0.5, -0.3], [0.0, 0.2]],
    "dist_amplitude": [[0.0, 0.0], [0.3, 0.2], [0.1, 0.0]],
    "dist_frequency": [[0.0, 0.0], [2.0, 3.0], [5.0, 0.0]],
    "duration": [1.0, 0.8, 0.4],
}
LAW_VARIED = {
    "pd": {"kp": [[300.0, 60.0], [200.0, 80.0], [400.0, 40.0]]},
    "smc": {"c": [[70.0, 50.0], [50.0, 40.0], [90.0, 60.0]], "varsigma": [0.05, 0.1, 0.02]},
    "ftsmc": {"K1": [[140.0, 100.0], [100.0, 80.0], [200.0, 150.0]]},
    # BSMC at 2 ms chatters into a runaway (see test_runaway_run_same_stop_step): 1.25 ms instead
    "bsmc": {"varsigma": [10.0, 20.0, 3.0], "k": [[2.0, 2.0], [3.0, 1.0], [1.0, 2.5]], "period": [1e-3, 1.25e-3, 5e-4]},
    "known_model": {"c": [[70.0, 50.0], [40.0, 30.0], [90.0, 70.0]], "friction": 0.0},
    "logblf": {"k1": [[70.0, 50.0], [40.0, 30.0], [90.0, 70.0]], "varsigma": [0.05, 0.1, 0.02]},
}


@pytest.fixture(scope="module")
def st(scorbot):
    return batch_structure(scorbot)


def _compare(a, b, what):
    assert a.traces is not None and b.traces is not None
    np.testing.assert_array_equal(a.stop_step, b.stop_step, err_msg=f"{what}: stop steps")
    np.testing.assert_array_equal(a.stop_code, b.stop_code, err_msg=f"{what}: stop codes")
    dq = np.abs(a.traces.q - b.traces.q)
    assert np.array_equal(np.isnan(a.traces.q), np.isnan(b.traces.q)), f"{what}: traced samples differ"
    worst = float(np.nanmax(dq)) if np.any(np.isfinite(dq)) else 0.0
    assert worst <= Q_TOL, f"{what}: max |q - q_run| = {worst:.3g} rad > {Q_TOL:g}"
    for name in a.metrics:
        np.testing.assert_allclose(
            a.metrics[name], b.metrics[name], rtol=M_RTOL, atol=1e-14, equal_nan=True, err_msg=f"{what}: {name}"
        )
    for name in ("q_des", "dq_des", "ddq_des", "rho"):  # the reference and the funnel (eq. 8): no state in them
        np.testing.assert_allclose(
            getattr(a.traces, name), getattr(b.traces, name), rtol=1e-14, atol=1e-15, equal_nan=True,
            err_msg=f"{what}: traced {name}",
        )  # fmt: skip
    return worst


@pytest.mark.parametrize("law,variant", CASES, ids=[f"{law}-{v}" for law, v in CASES])
def test_engines_agree(st, law, variant):
    params = dict(VARIED, **LAW_VARIED.get(law.split("_")[0] if law != "known_model" else law, {}))
    a = simulate_batch(st, params, law, variant, traces=1, threads=1)
    b = simulate_batch(st, params, law, variant, traces=1, engine="pinocchio")
    assert a.engine == "numba" and b.engine == "pinocchio"
    _compare(a, b, f"{law} {variant}")
    assert a.completed.all(), [a.stop_reason(i) for i in range(a.n)]


def test_bsmc_10s(st):
    """The paper's 10 s BSMC run (both readings' default, printed) agrees over its whole length."""
    a = simulate_batch(st, {}, "bsmc", "printed", traces=1, threads=1)
    b = simulate_batch(st, {}, "bsmc", "printed", traces=1, engine="pinocchio")
    assert a.steps[0] == 10_000 and a.completed[0]
    _compare(a, b, "bsmc 10 s")


def test_runs_that_leave_the_funnel(st):
    """BSMC at 5 ms sampling with heavier forearms and logblf at 5 ms stop when the error leaves the
    funnel; SMC in the printed form leaves it without stopping: same stop steps, same first
    violation times, trajectories to 1e-12 rad."""
    p = {"period": 5e-3, "m2": [3.59, 5.5, 6.0], "duration": 1.0}
    for law, variant in (("bsmc", "printed"), ("logblf", "rbf")):
        a = simulate_batch(st, p, law, variant, traces=1, threads=1)
        b = simulate_batch(st, p, law, variant, traces=1, engine="pinocchio")
        assert (a.stop_code == 1).all(), f"{law}: expected every run to leave the funnel, got {a.stop_code}"
        assert STOP_REASONS[1] == "left the funnel"
        assert a.stop_words(0).startswith("the error left the funnel: |e_"), a.stop_words(0)
        _compare(a, b, f"{law} leaving the funnel")
    p = {"dist_constant": [[0.0, 2.0], [0.0, 6.0]], "duration": 0.5}
    a = simulate_batch(st, p, "smc", "printed", traces=1, threads=1)
    b = simulate_batch(st, p, "smc", "printed", traces=1, engine="pinocchio")
    assert np.all(a.metrics["violation_fraction"] > 0), "printed SMC should leave the funnel"
    _compare(a, b, "smc printed leaving the funnel")


def test_gravity_compensation(st):
    """plant.gravity_compensation: G(q_k) added to the held torque outside the law (zero law: the arm
    then only sags under friction and the RK4 drift), batch against simulate."""
    p = {"gravity_compensation": [1.0, 0.0], "duration": 0.5, "m2": [3.59, 4.5]}
    for law in ("zero", "bsmc"):
        a = simulate_batch(st, p, law, traces=1, threads=1)
        b = simulate_batch(st, p, law, traces=1, engine="pinocchio")
        _compare(a, b, f"{law} with gravity compensation")
    assert np.abs(a.traces.q[0] - a.traces.q[1]).max() > 1e-6, "the flag must change the run"


def test_initial_error_outside_the_funnel(st):
    a = simulate_batch(st, {"q0": [[0.3, 0.0], [-0.05, 0.05]], "duration": 0.1}, "bsmc", threads=1)
    b = simulate_batch(st, {"q0": [[0.3, 0.0], [-0.05, 0.05]], "duration": 0.1}, "bsmc", engine="pinocchio")
    np.testing.assert_array_equal(a.stop_code, [4, 0], err_msg="refused start")
    np.testing.assert_array_equal(b.stop_code, [4, 0], err_msg="refused start (python)")


def test_parallel_equals_serial_and_traces_decimate(st):
    rng = np.random.default_rng(3)
    n = 8
    p = {"m2": rng.uniform(2.0, 5.0, n), "varsigma": rng.uniform(1.0, 30.0, n), "duration": 0.5}
    s = simulate_batch(st, p, "bsmc", threads=1, traces=1)
    par = simulate_batch(st, p, "bsmc", threads=2, traces=10, trace_runs=[1, 5])
    for name in s.metrics:
        np.testing.assert_array_equal(s.metrics[name], par.metrics[name], err_msg=f"parallel {name}")
    np.testing.assert_array_equal(par.traces.q, s.traces.q[[1, 5], ::10], err_msg="decimated traces")
    np.testing.assert_array_equal(par.traces.u[:, :50], s.traces.u[[1, 5], ::10][:, :50], err_msg="decimated u")
    assert par.traces.q.shape == (2, 51, 2)


def test_closed_form_check_and_variants(st, scorbot):
    assert max(st.check.values()) < 1e-12, st.check
    cf = {"m1": 11.0, "m2": 5.0, "I1": 0.01, "I2": 0.02, "c1": [0.2, 0.01], "p": [0.3, 0.0], "c2": [0.35, -0.02]}
    robot = model_variant(scorbot, **cf, gravity=9.81)
    back = planar2r_from_model(robot)
    for k in ("m1", "m2", "I1", "I2", "c1", "p", "c2"):
        np.testing.assert_allclose(getattr(back, k), cf[k], rtol=0, atol=1e-12, err_msg=f"variant {k}")
    err = check_closed_form(robot, dict(cf, s2=1.0), st.g_down, 9.81)
    assert max(err.values()) < 1e-12, err
    with pytest.raises(ModelStructureError, match="disagrees with Pinocchio"):
        check_closed_form(robot, dict(cf, m2=5.001, s2=1.0), st.g_down, 9.81)


def test_non_planar_model_runs_on_the_compiled_chain(tmp_path):
    """A 2-DoF arm with perpendicular axes: no closed form; the kernels run the compiled serial chain,
    checked against a PD written independently in Python on Pinocchio's ABA (toolkit.simulate)."""
    link = '<link name="{n}"><inertial><origin xyz="{x} 0 0"/><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'  # noqa: E501
    joint = '<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><origin xyz="{x} 0 0"/><axis xyz="{a}"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>'  # noqa: E501
    urdf = (
        '<robot name="bent">'
        + '<link name="base"/>'
        + link.format(n="l1", x=0.15, m=2.0)
        + link.format(n="l2", x=0.2, m=1.0)
        + joint.format(n="j1", p="base", c="l1", x=0, a="0 0 1")
        + joint.format(n="j2", p="l1", c="l2", x=0.3, a="0 1 0")
        + "</robot>"
    )
    path = tmp_path / "bent.urdf"
    path.write_text(urdf)
    robot = load_model(path, geometry=False)
    st = batch_structure(robot)
    assert st.planar is None and "parallel" in st.reason
    p = {"duration": 0.2, "friction": 0.0, "kp": [[50.0, 20.0], [80.0, 30.0]]}
    res = simulate_batch(st, p, "pd", traces=1)
    assert res.engine == "numba" and res.completed.all() and st.check["M"] <= 1e-12
    import pinocchio as pin

    from toolkit.plant import Plant
    from toolkit.reference import PAPER_REFERENCE
    from toolkit.simulate import simulate

    m = robot.model
    d = m.createData()
    kd = res.params["kd"][1]

    class PythonPD:  # the same law written independently in Python: u = G(q) - kp e - kd e'
        name, signal_names = "pd-python", ()

        def reset(self):
            pass

        def control(self, t, q, dq, qd, dqd, ddqd):
            return pin.computeGeneralizedGravity(m, d, q) - np.array([80.0, 30.0]) * (q - qd) - kd * (dq - dqd), {}

        def describe(self):
            return {"name": self.name, "parameters": {}}

    rec = simulate(Plant(robot), PythonPD(), duration=0.2, reference=PAPER_REFERENCE)
    np.testing.assert_allclose(res.traces.q[1], rec.q, rtol=0, atol=1e-12, err_msg="compiled PD = a Python PD")
    with pytest.raises(InputError, match="planar 2R"):
        simulate_batch(st, {"m2": 2.0, "duration": 0.1}, "pd")


def test_bad_parameters(st):
    with pytest.raises(InputError, match="bsmc takes no batch parameter 'varsgima'"):
        simulate_batch(st, {"varsgima": 1.0}, "bsmc")
    with pytest.raises(InputError, match="bsmc takes no batch parameter 'kp'"):
        simulate_batch(st, {"kp": 1.0}, "bsmc")
    with pytest.raises(InputError, match="unknown law 'satpd'"):
        simulate_batch(st, {}, "satpd")
    with pytest.raises(InputError, match="whole number of periods"):
        simulate_batch(st, {"duration": 0.0105}, "bsmc")
    with pytest.raises(InputError, match="bsmc reading must be one of printed, consistent"):
        simulate_batch(st, {}, "bsmc", "sideways")


def test_runaway_run_same_stop_step(st):
    """A BSMC run that goes unstable at 2 ms sampling (varsigma 3 1/s, k = (3, 1) 1/s) before it
    leaves the funnel: the torque grows ~20x per step, which amplifies the few-ulp difference of the
    closed form and Pinocchio's ABA just as fast, so no two implementations can agree to 1e-12 in its
    last steps (measured: 1.4e-12 rad two steps before the stop, and the state at the stop sample,
    ~1e60 rad, differs entirely). What holds, and is checked: the same stop step and code, and
    1e-12 rad until 5 steps before the stop. (The controller's model is given the plant's masses:
    the run that was measured, with M_n of the heavier arm.)"""
    p = {"period": 2e-3, "varsigma": 3.0, "k": [3.0, 1.0], "m2": 4.6, "m1": 11.0, "sigma1": [4.0, 5.0],
         "Fc": [0.08, 0.05], "q0": [0.02, -0.03], "dq0": [0.1, -0.2], "dist_constant": [0.5, -0.3],
         "dist_amplitude": [0.3, 0.2], "dist_frequency": [2.0, 3.0], "duration": 0.8,
         "model_m2": 4.6, "model_m1": 11.0}  # fmt: skip
    a = simulate_batch(st, p, "bsmc", "printed", traces=1, threads=1)
    b = simulate_batch(st, p, "bsmc", "printed", traces=1, engine="pinocchio")
    assert a.stop_code[0] == 1 and b.stop_code[0] == 1
    assert a.stop_step[0] == b.stop_step[0], (a.stop_step, b.stop_step)
    k = int(a.stop_step[0])
    worst = float(np.abs(a.traces.q[0, : k - 4] - b.traces.q[0, : k - 4]).max())
    assert worst <= Q_TOL, f"runaway run: {worst:.3g} rad before its last 5 steps"


def test_cache_dir_fallback(monkeypatch, tmp_path):
    """Where the package folder is read-only and NUMBA_CACHE_DIR is unset, the cache goes to
    $XDG_CACHE_HOME/scorbot-toolkit/numba (numba's config too, since numba is imported)."""
    import os

    import numba

    import toolkit.batch as tb

    # setenv first, so that monkeypatch restores the variable (or its absence) for every later test
    monkeypatch.setenv("NUMBA_CACHE_DIR", os.environ.get("NUMBA_CACHE_DIR", ""))
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(numba.config, "CACHE_DIR", numba.config.CACHE_DIR)
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if "batch" in str(p) else real_access(p, mode))
    tb._cache_dir()
    want = str(tmp_path / "scorbot-toolkit" / "numba")
    assert os.environ["NUMBA_CACHE_DIR"] == want and numba.config.CACHE_DIR == want
    assert (tmp_path / "scorbot-toolkit" / "numba").is_dir()


def test_threads_setting(st):
    from toolkit.batch import get_threads, set_threads

    before = get_threads()
    try:
        assert set_threads(1) == 1
        r = simulate_batch(st, {"duration": 0.05, "m2": [3.0, 4.0, 5.0]}, "pd")
        assert r.threads == 1 and r.completed.all()
    finally:
        set_threads(before)
    r = simulate_batch(st, {"duration": 0.05, "m2": [3.0, 4.0, 5.0]}, "pd", threads=1)
    assert r.threads == 1


@pytest.fixture(scope="module")
def ftsmc_10s(st):
    a = simulate_batch(st, {}, "ftsmc", "consistent", traces=1, threads=1)
    b = simulate_batch(st, {}, "ftsmc", "consistent", traces=1, engine="pinocchio")
    return np.nanmax(np.abs(a.traces.q - b.traces.q), axis=2)[0], a, b


@pytest.mark.xfail(
    strict=True,
    reason="FTSMC's sig(e')^(2 - gamma) = |e'|^0.5 sign(e') has an unbounded derivative at e' = 0, which "
    "amplifies the few-ulp difference of the closed form and Pinocchio's ABA: measured 8e-8 to 1.5e-6 rad "
    "over 10 s (crossing 1e-12 after ~1 s), both forms; 1e-12 holds over 0.8 s (test_engines_agree)",
)
def test_ftsmc_10s_to_1e12(ftsmc_10s):
    d, _, _ = ftsmc_10s
    assert d.max() <= Q_TOL, f"FTSMC 10 s: max |q - q_run| = {d.max():.3g} rad"


def test_ftsmc_10s_bounded_divergence(ftsmc_10s):
    """What does hold for FTSMC over 10 s: 1e-12 rad for the first 0.8 s, 1e-5 rad throughout, same
    completion (the reported number, not a loosened 1e-12: see the xfail above)."""
    d, a, b = ftsmc_10s
    assert d[:800].max() <= Q_TOL, d[:800].max()
    assert d.max() <= 1e-5, d.max()
    assert a.completed[0] and b.completed[0]


def test_stage_angles_by_angle_addition_equal_libm():
    """The closed form's RK4 stages 2-4 take cos, sin of q + d from those of q (_plant_cf._turn): the
    Taylor branch (|d| <= 0.1 rad) and the libm branch against cos, sin of q + d in extended
    precision (numpy longdouble: q + d rounded to 64 bits, not 53), to 4e-16 (two roundings of the
    inputs cos q, sin q and of the products)."""
    import math

    from toolkit.batch._plant_cf import _turn

    rng = np.random.default_rng(5)
    qs = rng.uniform(-7, 7, 4000)
    ds = np.concatenate([rng.uniform(-0.1, 0.1, 3000), rng.uniform(-3, 3, 1000)])
    x = qs.astype(np.longdouble) + ds.astype(np.longdouble)
    ref_c, ref_s = np.cos(x), np.sin(x)
    got = np.array([_turn(math.cos(q), math.sin(q), d) for q, d in zip(qs, ds, strict=True)])
    worst = float(max(np.abs(got[:, 0] - ref_c).max(), np.abs(got[:, 1] - ref_s).max()))
    assert worst <= 4e-16, f"cos/sin of q + d by angle addition: worst {worst:.3g}"


@pytest.mark.parametrize("plant", ["cf", "pin"])
def test_the_loop_cache_key_covers_every_source_it_compiles(plant):
    """numba keys a cached function by its own file's stamp, and a compiled loop carries the code of
    everything it calls. So the generated loop's name carries a hash of the sources it compiles: every
    toolkit module the generated module imports, and every toolkit module those import, must be in
    the hash (an edit of any of them is then a new module, never a stale cache entry)."""
    import ast
    import importlib
    import inspect
    from pathlib import Path

    from toolkit.batch import compile as cp
    from toolkit.controllers import LAWS

    root = Path(cp.__file__).resolve().parents[1]

    def toolkit_imports(path: Path) -> set[Path]:
        out = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module is not None:
                base = node.module if node.level == 0 else None
                if node.level:
                    pkg = path.relative_to(root.parent).with_suffix("").parts[: -node.level]
                    base = ".".join((*pkg, node.module))
                if base.startswith("toolkit"):
                    mod = importlib.import_module(base)
                    names = [a.name for a in node.names]
                    for n in names:
                        sub = getattr(mod, n, None)
                        if inspect.ismodule(sub):
                            out.add(Path(sub.__file__).resolve())
                    out.add(Path(mod.__file__).resolve())
        return out

    for law in LAWS.values():
        mod = cp.loop_module(law, plant)
        seen, todo = set(), {Path(mod.__file__).resolve()}
        while todo:
            f = todo.pop()
            seen.add(f)
            todo |= {g for g in toolkit_imports(f) if g not in seen and g.name not in ("__init__.py",)}
        compiled = {f for f in seen if f != Path(mod.__file__).resolve()}
        # only the modules that define compiled code matter; pure-Python ones (errors, params, spec) do not
        jitted = {f for f in compiled if "njit" in f.read_text() or "@step" in f.read_text()}
        hashed = {Path(p).resolve() for p in cp._SHARED} | {
            (Path(cp.__file__).parent / f"{cp.PLANTS[plant]}.py").resolve(),
            Path(inspect.getfile(law.step.py_func)).resolve(),
        }
        missing = sorted(str(f.relative_to(root)) for f in jitted - hashed)
        assert not missing, f"{law.name} on {plant}: compiled sources outside the cache key: {missing}"
    # the plant's step module is cached on its own, under the hash of its own sources; every loop's
    # hash covers the step's template too (a loop links the step's compiled code)
    with cp._LOCK:
        step = cp._step_module(plant, 2)
    seen, todo = set(), {Path(step.__file__).resolve()}
    while todo:
        f = todo.pop()
        seen.add(f)
        todo |= {g for g in toolkit_imports(f) if g not in seen and g.name not in ("__init__.py",)}
    jitted = {f for f in seen - {Path(step.__file__).resolve()} if "njit" in f.read_text()}
    hashed = {Path(p).resolve() for p in cp._STEP_SHARED} | {
        (Path(cp.__file__).parent / f"{cp.PLANTS[plant]}.py").resolve()
    }
    missing = sorted(str(f.relative_to(root)) for f in jitted - hashed)
    assert not missing, f"the plant step on {plant}: compiled sources outside its cache key: {missing}"
    assert all(Path(p).resolve() in {Path(q).resolve() for q in cp._SHARED} for p in cp._STEP_SHARED), (
        "a loop's hash must cover the sources of the plant step it links"
    )


def test_the_first_use_of_a_law_says_it_compiles(tmp_path):
    """A fresh kernel folder: the first run of a law says on stderr that it compiles, the second not
    (stderr is a pipe here: SCORBOT_COMPILE_NOTICE=1 asks for the notice a terminal gets)."""
    import subprocess
    import sys

    code = (
        "from toolkit.batch import batch_structure, simulate_batch; "
        "simulate_batch(batch_structure(), {'duration': 0.01}, 'pd', threads=1)"
    )
    env = {**__import__("os").environ, "SCORBOT_KERNEL_DIR": str(tmp_path), "SCORBOT_COMPILE_NOTICE": "1"}
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert "compiling the kernels of pd on the closed form (first use)" in first.stderr, first.stderr
    assert "compiling" not in second.stderr, second.stderr
    assert len(list(tmp_path.glob("loop_pd_cf2_*.py"))) == 1, "one generated module, for the one law used"


_HALVES_REPORT = """
import json, sys
from toolkit.batch import batch_structure, compile as cp, simulate_batch
from toolkit.robots import repeated_chain_urdf
from toolkit import load_model
cp.compile_first(int(sys.argv[1]))
if sys.argv[2] == "loop":
    simulate_batch(batch_structure(), {"duration": 0.01}, "known_model", threads=1)
    path = sys.argv[3] + "/c3.urdf"
    open(path, "w").write(repeated_chain_urdf(3))
    chain = batch_structure(load_model(path, geometry=False, chain=True))
    simulate_batch(chain, {"duration": 0.01}, "known_model", threads=1)
else:  # only what loop_module compiles before the loop: the half asked for
    from toolkit.controllers import LAWS
    cp.loop_module(LAWS["known_model"], "cf", 2)
out = {}
for plant, n in (("cf", 2), ("chain", 3)):
    with cp._LOCK:
        halves = cp._halves(plant, n)
    for h, half in enumerate(halves):
        for fn, sig in half:
            name = f"{plant}{n}:{fn.py_func.__module__.rsplit('.', 1)[-1]}.{fn.py_func.__name__}"
            out[name] = {"half": h, "declared": str(tuple(sig)), "compiled": [str(tuple(s)) for s in fn.signatures],
                         "hits": sum(fn._cache_hits.values()), "misses": sum(fn._cache_misses.values())}
print(json.dumps(out))
"""


def test_two_processes_share_the_first_compile_of_a_loop(tmp_path):
    """compile_first: a process that compiles the second half of an uncached loop's callees leaves
    them in numba's cache, and a later process compiling the loop (first half first) loads them
    instead of compiling them again. Both halves' declared argument types are the ones the loop
    calls them with (each callee has that one signature after the loop compiled), on the closed
    form and on the compiled chain (fresh kernel folder and numba cache; the computed-torque law,
    whose loop calls every callee, the inverse model too)."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "SCORBOT_KERNEL_DIR": str(tmp_path / "k"), "NUMBA_CACHE_DIR": str(tmp_path / "n")}
    run = [sys.executable, "-c", _HALVES_REPORT]
    first = subprocess.run([*run, "1", "half"], capture_output=True, text=True, env=env, timeout=600)
    assert first.returncode == 0, first.stderr
    second = subprocess.run([*run, "0", "loop", str(tmp_path)], capture_output=True, text=True, env=env, timeout=600)
    assert second.returncode == 0, second.stderr
    rep = json.loads(second.stdout.strip().splitlines()[-1])
    for name, r in rep.items():
        assert r["compiled"] == [r["declared"]], f"{name}: called with {r['compiled']}, declared {r['declared']}"
    shared = [k for k, r in rep.items() if k.startswith("cf2:") and r["half"] == 1]
    assert "cf2:metric_defs.acc_step" in shared, f"the closed form's second half: {shared}"
    for name in shared:
        r = rep[name]
        assert (r["hits"], r["misses"]) == (1, 0), f"{name}: {r['hits']} cache loads, {r['misses']} compiles"
    step = next(r for k, r in rep.items() if k.startswith("cf2:") and k.endswith(".plant_step"))
    assert step["misses"] == 1, f"the first half compiles where it is asked for first: {step}"


def test_traces_of_refused_and_stopped_runs_are_the_same_on_both_engines(st):
    """A run refused at its start (|e(0)| >= rho(0)) traces its one sample (state and reference
    at t = 0) on both engines, and t is NaN past each run's last sample (not its planned one):
    BSMC with a start outside the funnel, PD with kp = 1e7 N m/rad (non-finite state at step 3)."""
    cases = (
        ("bsmc", "printed", {"q0": [[0.5, 0.05], [-0.05, 0.05]], "duration": 0.2}, [0, 200], 4),
        ("pd", None, {"kp": [[1e7, 1e7], [100.0, 100.0]], "duration": 0.2}, [3, 200], 3),
    )
    for law, variant, p, stops, code in cases:
        a = simulate_batch(st, p, law, variant, traces=1, threads=1)
        b = simulate_batch(st, p, law, variant, traces=1, engine="pinocchio")
        assert a.stop_step.tolist() == b.stop_step.tolist() == stops, f"{law}: stop steps {a.stop_step}, {b.stop_step}"
        assert a.stop_code[0] == b.stop_code[0] == code, f"{law}: stop codes {a.stop_code}, {b.stop_code}"
        for i, last in enumerate(stops):
            t = a.traces.t[i]
            assert np.isfinite(t[: last + 1]).all() and np.isnan(t[last + 1 :]).all(), f"{law} {i}: t past {last}"
            np.testing.assert_array_equal(a.traces.t[i], b.traces.t[i], err_msg=f"{law} run {i}: t")
            for name in ("q", "dq", "z", "q_des", "dq_des", "ddq_des"):
                # the states up to the one before a blow-up (its 1e16 rad differ in the 7th digit)
                end = last if name in ("q", "dq", "z") and a.stop_code[i] == 3 else last + 1
                x, y = getattr(a.traces, name)[i, :end], getattr(b.traces, name)[i, :end]
                np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12, err_msg=f"{law} run {i}: {name}")
        rec = b.record_arrays(0)
        assert np.isfinite(rec["q_des"]).all(), f"{law}: the stopped run's record has its reference"


def test_a_derived_default_follows_the_runs_own_leaves(st):
    """PD's kp, kd = M_ii(0) omega_n^2, 2 M_ii(0) omega_n are derived from each run's omega_n when
    omega_n is given per run (reference: Pinocchio's CRBA at q = 0 of the bundled model)."""
    import pinocchio as pin

    m = st.robot.model
    M0 = np.diag(pin.crba(m, m.createData(), np.zeros(2)))
    r = simulate_batch(st, {"omega_n": [5.0, 10.0], "duration": 0.01}, "pd", n=2)
    for i, w in enumerate((5.0, 10.0)):
        np.testing.assert_allclose(r.params["kp"][i], M0 * w**2, rtol=1e-12, err_msg=f"kp of run {i}")
        np.testing.assert_allclose(r.params["kd"][i], 2 * M0 * w, rtol=1e-12, err_msg=f"kd of run {i}")
