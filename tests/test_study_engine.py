"""Scenarios through the batch engine (toolkit.study_engine) equal run(scenario): every scenario
key that a study may vary reaches the kernels as the single-run path sees it."""

import numpy as np
import pytest

from toolkit.batch import simulate_batch
from toolkit.controllers import LAWS
from toolkit.runner import run
from toolkit.scenario import paper_scenario
from toolkit.study_engine import batch_inputs, run_scenarios

CHANGES = [
    [],
    ["robot.link_mass.forearm=4.5", "plant.friction.scale=1.7", "initial.q=[0.03,-0.08]"],
    ["robot.link_mass.upper_arm=9.0", "plant.disturbance.constant=[0.5,-0.3]", "plant.disturbance.amplitude=[1,2]",
     "plant.disturbance.frequency=[0.7,1.3]", "period=0.002", "initial.dq=[0.05,0]"],
    ["plant.gravity=0", "plant.friction.model=none", "reference.amplitude=[0.05,0.15]"],
    ["plant.gravity_compensation=true", "funnel.rho_ss=[0.01,0.008]", "plant.friction.sigma2=[5,6]"],
    ["funnel.alpha=[0.8,1.6]", "plant.disturbance.amplitude=[0,1.5]", "plant.disturbance.frequency=[3,2]"],
]  # fmt: skip
CASES = [(name, v) for name, law in sorted(LAWS.items()) for v in (law.variants or (None,))]


@pytest.mark.parametrize("name,variant", CASES)
def test_batch_of_scenarios_equals_single_runs(name, variant):
    scs = []
    for ch in CHANGES:
        sc = paper_scenario(name).with_changes(["duration=1", *ch])
        if variant is not None:
            sc = sc.set(f"controller.{LAWS[name].variant_key}", variant)
        scs.append(sc)
    structure, law, v, params = batch_inputs(scs)
    res = simulate_batch(structure, params, law, v, traces=1)
    rows = run_scenarios(scs)
    for i, sc in enumerate(scs):
        rec = run(sc)
        K = rec.steps
        assert bool(res.completed[i]) == rec.complete, f"{sc.name} {CHANGES[i]}: completion differs"
        assert int(res.stop_step[i]) == K, f"{sc.name} {CHANGES[i]}: stop step {res.stop_step[i]} vs {K}"
        err = np.abs(res.traces.q[i, : K + 1] - rec.q).max(axis=1)
        if name == "ftsmc":
            # FTSMC's sig(e')^(2 - gamma) has an unbounded derivative at e' = 0 and amplifies the few-ulp
            # difference between the closed form and Pinocchio's ABA: the 1e-12 rad does not hold
            # for FTSMC (tests/test_engines.py keeps it as a strict xfail); the paths agree to 1e-5 rad
            assert err.max() <= 1e-5, f"{sc.name} {CHANGES[i]}: max |q - q_run| = {err.max():.3g} rad"
        else:
            assert err.max() <= 1e-12, f"{sc.name} {CHANGES[i]}: max |q - q_run| = {err.max():.3g} rad"
        if name != "ftsmc":  # FTSMC's u is not Lipschitz in e' at 0: its 1e-12 rad differences give ~1e-4 N m in u
            du = np.nanmax(np.abs(res.traces.u[i, :K] - rec.u)) if K else 0.0
            assert du <= 1e-8 * max(1.0, np.abs(rec.u).max()), f"{sc.name} {CHANGES[i]}: |u - u_run| = {du:.3g} N m"
        assert rows[i][0] == rec.complete
        for nm in ("q_des", "dq_des", "ddq_des"):  # traced by the kernel (a full record needs no recomputation)
            ref = getattr(rec, nm)
            got = getattr(res.traces, nm)[i, : K + 1]
            assert np.abs(got - ref).max() <= 1e-14 * max(1.0, np.abs(ref).max()), f"{sc.name} {CHANGES[i]}: {nm}"
        if "rho" in rec.signals:
            got, ref = res.traces.rho[i, :K], rec.signals["rho"]
            assert np.abs(got - ref).max() <= 1e-15, f"{sc.name} {CHANGES[i]}: rho [rad]"
        d_ref = rec.tau_dist
        assert np.abs(res.traces.tau_dist[i, :K] - d_ref).max() <= 1e-14 * max(1.0, np.abs(d_ref).max()), "F_d"


@pytest.mark.parametrize("name,variant", CASES)
def test_run_on_the_kernels_is_the_batch_bit_for_bit(name, variant):
    """One implementation serves both paths: run(scenario, engine="kernels") and a parallel batch of
    the same scenarios give the same trajectories to the last bit over the paper's 10 s, for every
    law (the Pinocchio reference path is bound to them by the test above)."""
    scs = []
    for m in (2.5, 3.59, 5.0):
        sc = paper_scenario(name).with_changes([f"robot.link_mass.forearm={m}", "plant.friction.scale=1.3"])
        if variant is not None:
            sc = sc.set(f"controller.{LAWS[name].variant_key}", variant)
        scs.append(sc)
    structure, law, v, params = batch_inputs(scs)
    res = simulate_batch(structure, params, law, v, traces=1)
    for i, sc in enumerate(scs):
        rk = run(sc, engine="kernels")
        K = rk.steps
        assert int(res.stop_step[i]) == K
        assert np.array_equal(res.traces.q[i, : K + 1], rk.q), f"{sc.name}: batch and run(kernels) differ"
        assert np.array_equal(res.traces.u[i, :K], rk.u), f"{sc.name}: torques differ"


ROWS_SPEC = """
[study]
name = "rows"
runs = 60
seed = 5
[base]
"controller.name" = "bsmc"
"robot.link_mass.upper_arm" = 11.0
"plant.friction.scale" = 1.3
duration = 0.5
[grid]
"controller.reading" = ["printed", "consistent"]
[random]
"robot.link_mass.forearm" = { uniform = [1.0, 6.0] }
"plant.friction.scale" = { loguniform = [0.1, 3e4] }
"plant.friction.sigma1" = { normal = [5.0, 2.5] }
"plant.friction.Fs" = { uniform = [0.05, 0.08] }
"controller.varsigma" = { loguniform = [1.0, 100.0] }
"controller.M_n" = { uniform = [0.5, 3.0] }
"controller.rbf.q_scale" = { normal = [0.2, 0.08] }
"funnel.rho_ss" = { uniform = [0.001, 0.21] }
"initial.q" = { uniform = [-0.1, 0.1] }
"reference.omega" = { uniform = [1.0, 3.0] }
"plant.disturbance.amplitude" = { uniform = [0.0, 2.0] }
"plant.integrator.v_small" = { uniform = [0.01, 0.03] }
"plant.integrator.dv_rel" = { uniform = [0.1, 0.5] }
"""


def test_study_rows_without_a_scenario_per_run_equal_the_scenarios_rows():
    """A study's runs reach the batch from their grid point's scenario and their drawn values
    (toolkit.study_engine.RowMaker, no Scenario per run): every batch parameter equals, bit for bit,
    the one of the run's own scenario (StudySpec.scenario, toolkit.study_engine.scenario_row), and a
    run either path refuses is refused by both with the same message (here: negative sigma1 and
    rbf.q_scale draws, rho_ss above rho_0, a friction scale past the substeps cap), over every kind
    of key RowMaker takes."""
    from toolkit.errors import ToolkitError
    from toolkit.study import StudySpec
    from toolkit.study_chunk import _batch_rows
    from toolkit.study_engine import RowMaker, scenario_row

    st = StudySpec.from_toml(ROWS_SPEC, check=False)
    assert all(RowMaker(st.scenario(0, draws=False)).supports(k) for k, _, _ in st.random), "the premise"
    made = list(_batch_rows(st, list(range(st.total))))
    errors = set()
    for k, _, (_, row, error) in made:
        try:
            want = scenario_row(st.scenario(k), RowMaker(st.scenario(k)).structure)
        except ToolkitError as exc:
            assert error == str(exc), f"run {k}: refused with {error!r}, its scenario with {str(exc)!r}"
            errors.add(str(exc).split(" ")[0])
            continue
        assert error is None, f"run {k}: refused ({error}), its scenario is not"
        assert sorted(row) == sorted(want), f"run {k}: parameters {sorted(set(row) ^ set(want))}"
        for name, v in want.items():
            a, b = np.asarray(row[name], dtype=float), np.asarray(v, dtype=float)
            assert np.array_equal(a, b), f"run {k}: {name} = {a} without a scenario, {b} from its scenario"
    assert len(errors) >= 4, f"the premise: refusals of four kinds, {errors}"
    assert sum(e is None for _, _, (_, _, e) in made) >= st.total // 2, "the premise: most runs can be made"


def test_scenarios_locking_a_joint_at_other_angles_are_other_arms(tmp_path):
    """Two scenarios of one URDF that lock its third joint at -1 and +1 rad are two arms (the
    subtree of joint 2 differs): run together they equal each run alone, and they differ."""
    from toolkit.robots import repeated_chain_urdf

    urdf = tmp_path / "chain3.urdf"
    urdf.write_text(repeated_chain_urdf(3))
    base = paper_scenario("pd").set("robot.urdf", str(urdf)).set("duration", 0.2)
    scs = [base.set("robot.lock.j3", angle) for angle in (-1.0, 1.0)]
    together = run_scenarios(scs)
    alone = [run_scenarios([sc])[0] for sc in scs]
    assert together == alone, f"a batch of two locks differs from each alone: {together} != {alone}"
    a, b = (r[4]["rms_error"] for r in alone)
    assert a != b, f"locking j3 at -1 and +1 rad gave the same RMS error {a}: one arm ran twice"
