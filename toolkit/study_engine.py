"""Scenarios to the batch engine: the per-run parameter arrays of :func:`toolkit.batch.simulate_batch`
from a list of :class:`~toolkit.scenario.Scenario` (one robot file, one law, variant and RBF
lattice per group), and the per-run rows of a study from a :class:`~toolkit.batch.BatchResult`.

Every scenario key maps to a batch parameter: the robot's link masses through the planar closed
form read off the model the scenario loads (:func:`toolkit.runner.load_robot`, so a changed forearm
mass changes m2, I2 and c2 exactly as the single-run path sees it), gravity, friction (with
``plant.friction.scale``), the integrator (with the substep rule of
:func:`toolkit.runner.auto_substeps` when unset), the disturbance, the period, the duration, the
initial state, the reference, the funnel and every parameter of the law.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from .errors import InputError
from .friction import LuGre, LuGreParams
from .scenario import Scenario
from .spec import plain

__all__ = ["group_key", "batch_inputs", "run_scenarios", "METRIC_NAMES"]

METRIC_NAMES = (
    "max_abs_xi",
    "violation_fraction",
    "first_violation_time",
    "rms_error",
    "max_abs_xi_window",
    "max_abs_u",
    "total_variation_u",
    "hf_rms_u",
    "du_fraction",
    "final_W_norm",
    "final_sigma_hat",
)
_FRICTION = ("Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2")


def group_key(sc: Scenario) -> tuple:
    """Scenarios with the same key run in one batch: the URDF, the law, its variant, the RBF lattice."""
    grid = sc.controller.rbf.grid.value if hasattr(sc.controller, "rbf") else 5
    return (sc.robot.urdf.value, sc.controller_name.value, None if sc.variant is None else sc.variant.value, grid)


_robots: dict = {}


def _robot(sc: Scenario):
    """(robot, closed-form parameters or None) of the scenario's robot (cached per robot spec and gravity)."""
    from .closed_form import planar2r_from_model
    from .errors import ToolkitError
    from .runner import load_robot

    key = (sc.robot, float(sc.plant.gravity))
    if key not in _robots:
        robot = load_robot(sc)
        try:
            p = planar2r_from_model(robot)
            cf = {"m1": p.m1, "m2": p.m2, "I1": p.I1, "I2": p.I2, "c1": np.array(p.c1), "p": np.array(p.p)}
            cf["c2"] = np.array(p.c2)
        except ToolkitError:
            cf = None
        if len(_robots) > 256:
            _robots.clear()
        _robots[key] = (robot, cf)
    return _robots[key]


def batch_inputs(scenarios: list[Scenario]):
    """(structure, law, variant, params) for one group of scenarios (same :func:`group_key`)."""
    from .runner import auto_substeps

    keys = {group_key(s) for s in scenarios}
    if len(keys) != 1:
        raise InputError(f"one batch needs one robot, law, variant and RBF lattice; got {sorted(map(str, keys))}")
    urdf, law, variant, grid = keys.pop()
    structure = _structure(scenarios[0], grid)
    rows = defaultdict(list)
    for sc in scenarios:
        robot, cf = _robot(sc)
        if structure.planar is not None:
            for k, v in cf.items():
                rows[k].append(v)
        elif sc.robot.link_mass:
            raise InputError("robot.link_mass needs the planar closed form in a batch; run such a study per scenario")
        fr = sc.plant.friction
        on = fr.model.value == "lugre"
        f = float(fr.scale)
        rows["friction"].append(1.0 if on else 0.0)
        lug = {k: np.array(plain(getattr(fr, k)), dtype=float) * (1.0 if k == "vs" else f) for k in _FRICTION}
        for k, v in lug.items():
            rows[k].append(v)
        integ = sc.plant.integrator
        if integ.substeps is None:
            friction = None
            if on:
                from .params import Param

                friction = LuGre(LuGreParams(**{k: tuple(Param(float(x), "", "") for x in v) for k, v in lug.items()}))
            n_sub = auto_substeps(robot, friction, float(sc.period))[0]
        else:
            n_sub = int(integ.substeps.value)
        rows["substeps"].append(n_sub)
        rows["refine"].append(int(integ.refine.value))
        rows["v_small"].append(float(integ.v_small))
        rows["dv_rel"].append(float(integ.dv_rel))
        rows["gravity"].append(float(sc.plant.gravity))
        d = sc.plant.disturbance
        rows["dist_constant"].append(plain(d.constant))
        rows["dist_amplitude"].append(plain(d.amplitude))
        rows["dist_frequency"].append(plain(d.frequency))
        rows["period"].append(float(sc.period))
        rows["duration"].append(float(sc.duration))
        rows["q0"].append(plain(sc.initial.q))
        rows["dq0"].append(plain(sc.initial.dq))
        rows["z0"].append(plain(sc.initial.z))
        rows["ref_amplitude"].append(plain(sc.reference.amplitude))
        rows["ref_omega"].append(plain(sc.reference.omega))
        rows["ref_offset"].append(plain(sc.reference.offset))
        for k in ("rho_0", "rho_ss", "alpha"):
            rows[k].append(plain(getattr(sc.funnel, k)))
        for k, v in _law_params(sc).items():
            rows[k].append(v)
    lens = {k: len(v) for k, v in rows.items()}
    if len(set(lens.values())) != 1:
        missing = sorted(k for k, n in lens.items() if n != len(scenarios))
        raise InputError(f"the batch parameters {missing} are set in some scenarios and not in others")
    params = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    return structure, law, variant, params


_structures: dict = {}


def _structure(sc: Scenario, grid: int):
    from .batch import batch_structure

    key = (sc.robot.urdf.value, sc.robot.sha256, grid)
    if key not in _structures:
        robot, _ = _robot(_without_masses(sc))
        _structures[key] = batch_structure(robot, rbf_grid=int(grid))
    return _structures[key]


def _without_masses(sc: Scenario) -> Scenario:
    import dataclasses

    return dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, link_mass=()))


def _law_params(sc: Scenario) -> dict:
    """The law's parameters as the batch names them (None: derived by the batch, as by the law)."""
    from .spec import keys

    out = {}
    for key, _info, v in keys(sc.controller):
        name = key.split(".")[-1]
        if name == "grid":
            continue
        val = plain(v)
        if val is None:
            continue
        if name == "beta" and not isinstance(val, list):
            val = [val, val]
        out[name] = val
    return out


def run_scenarios(scenarios: list[Scenario], *, threads: int | None = None, engine: str = "auto"):
    """Run scenarios through the batch engine, grouped by :func:`group_key`; returns a list of
    (completed, stop_time [s], stop_reason, sim_seconds [s], {metric: [joint 1, joint 2]}, engine)
    in the order given."""
    from .batch import simulate_batch

    groups = defaultdict(list)
    for i, sc in enumerate(scenarios):
        groups[group_key(sc)].append(i)
    out = [None] * len(scenarios)
    for idx in groups.values():
        structure, law, variant, params = batch_inputs([scenarios[i] for i in idx])
        res = simulate_batch(structure, params, law, variant, threads=threads, engine=engine, check_runs=2)
        for j, i in enumerate(idx):
            m = {name: [_f(x) for x in res.metrics[name][j]] for name in METRIC_NAMES if name in res.metrics}
            t_end = float(res.stop_time[j])
            reason = "" if res.completed[j] else res.stop_reason(j)
            out[i] = (bool(res.completed[j]), t_end, reason, t_end, m, res.engine)
    return out


def _f(x):
    x = float(x)
    return None if not np.isfinite(x) else x
