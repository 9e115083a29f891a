"""Scenarios to the batch engine: the per-run parameter arrays of :func:`toolkit.batch.simulate_batch`
from a list of :class:`~toolkit.scenario.Scenario` (one robot file, one law, variant and RBF
lattice per group), and the per-run rows of a study from a :class:`~toolkit.batch.BatchResult`.

Every scenario key maps to a batch parameter: the robot's link masses through the planar closed
form read off the model the scenario loads (:func:`toolkit.runner.load_robot`, so a changed forearm
mass changes m2, I2 and c2 exactly as the single-run path sees it), gravity, friction (with
``plant.friction.scale``), the integrator (with the substep rule of
:func:`toolkit.loading.auto_substeps` when unset), the disturbance, the period, the duration, the
initial state, the reference, the funnel and every parameter of the law.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from .errors import InputError
from .friction import LuGre
from .scenario import Scenario
from .simulate import MAX_STEPS
from .spec import plain

__all__ = ["group_key", "batch_inputs", "run_scenarios", "METRIC_NAMES"]


def _metric_names() -> tuple[str, ...]:
    """The per-joint metric columns of every study: toolkit.metric_defs' metrics and the final signals
    any registered law declares (NaN where a run's law has none), so that every chunk of every
    study has the same columns."""
    from .controllers import LAWS
    from .metric_defs import metric_columns

    finals = sorted({f for law in LAWS.values() for f in law.finals})
    return metric_columns(tuple(finals))


METRIC_NAMES = _metric_names()
_FRICTION = ("Fs", "Fc", "vs", "sigma0", "sigma1", "sigma2")


def group_key(sc: Scenario) -> tuple:
    """Scenarios with the same key run in one batch: the URDF, the law, its variant, the RBF lattice."""
    from .rbf import RBFDesign

    rbf = getattr(sc.controller, "rbf", None)  # a law without a network: the design's default (unused)
    grid = (rbf if isinstance(rbf, RBFDesign) else RBFDesign()).grid.value
    return (sc.robot.urdf.value, sc.controller_name.value, None if sc.variant is None else sc.variant.value, grid)


_bases: dict = {}


def _base(sc: Scenario):
    """(robot without link-mass changes, its Planar2R or None, {link: (m_old [kg], delta)}) of the
    scenario's URDF and gravity, cached."""
    from .closed_form import planar2r_from_model
    from .errors import ToolkitError
    from .loading import load_robot

    key = (sc.robot.urdf.value, sc.robot.sha256, float(sc.plant.gravity))
    if key not in _bases:
        robot = load_robot(_without_masses(sc))
        try:
            planar = planar2r_from_model(robot)
        except ToolkitError:
            planar = None
        if len(_bases) > 64:
            _bases.clear()
        _bases[key] = (robot, planar, {})
    return _bases[key]


def _lin(pl) -> dict:
    """The closed form's parameters as quantities linear in every link's mass: mass m, first
    moment h = m c [kg m], inertia about the joint J = I + m |c|^2 [kg m^2] of each body."""
    out = {"p": np.array(pl.p, dtype=float)}
    for i, (m, I, c) in enumerate(((pl.m1, pl.I1, pl.c1), (pl.m2, pl.I2, pl.c2)), 1):
        c = np.asarray(c, dtype=float)
        out[f"m{i}"], out[f"h{i}"], out[f"J{i}"] = float(m), float(m) * c, float(I) + float(m) * float(c @ c)
    return out


def _link_delta(sc: Scenario, link: str):
    """(m_old [kg], the change of :func:`_lin` when the link's mass doubles) for one link."""
    import dataclasses

    import pinocchio as pin

    from .closed_form import planar2r_from_model
    from .loading import set_link_masses

    robot, planar, links = _base(sc)
    if link not in links:
        from lxml import etree

        root = etree.fromstring(robot.xml.encode("utf-8"))
        el = next((e for e in root.iter("link") if e.get("name") == link), None)
        mass = None if el is None else el.find("inertial/mass")
        m_old = float(mass.get("value")) if mass is not None else 0.0
        model = pin.Model(robot.model)
        set_link_masses(model, robot, {link: 2.0 * m_old})  # refuses an unknown or massless link
        twice = _lin(planar2r_from_model(dataclasses.replace(robot, model=model)))
        base = _lin(planar)
        links[link] = (m_old, {k: twice[k] - base[k] for k in base})
    return links[link]


def _cf(sc: Scenario):
    """(closed-form parameters {m1, m2, I1, I2, c1, p, c2} or None, the Planar2R) of the scenario's
    robot: the base model's, with each changed link mass added through the linear quantities of
    :func:`_lin` (exact: the dynamic parameters are linear in a link's mass when its inertia is
    scaled with it, as toolkit.runner does)."""
    import dataclasses

    robot, planar, _ = _base(sc)
    if planar is None:
        if sc.robot.link_mass:
            raise InputError("robot.link_mass needs the planar closed form in a batch")
        return None, None
    lin = _lin(planar)
    for link, p in sc.robot.link_mass:
        m_old, delta = _link_delta(sc, link)
        r = float(p) / m_old - 1.0
        lin = {k: lin[k] + r * delta[k] for k in lin}
    out = {"p": lin["p"]}
    for i in (1, 2):
        m, h, J = lin[f"m{i}"], lin[f"h{i}"], lin[f"J{i}"]
        c = h / m if m > 0 else np.zeros(2)
        I = J - m * float(c @ c)
        if -1e-12 * max(J, 1e-300) <= I < 0.0:  # a point mass: zero up to the rounding of J - m |c|^2
            I = 0.0
        out[f"m{i}"], out[f"c{i}"], out[f"I{i}"] = m, c, I
    pl = dataclasses.replace(planar, m1=out["m1"], m2=out["m2"], I1=out["I1"], I2=out["I2"], c1=out["c1"], c2=out["c2"])
    return out, pl


_grids: dict = {}


def _lambda_min(sc: Scenario, pl) -> float:
    """The lightest inertia [kg m^2] over the substep rule's configurations (toolkit.loading.rule_grid),
    from the closed form."""
    from .loading import rule_grid

    robot, _, _ = _base(sc)
    key = robot.urdf_sha256
    if key not in _grids:
        g1, g2 = rule_grid(robot)
        _grids[key] = np.array([[a, b] for a in g1 for b in g2])
    return float(np.linalg.eigvalsh(pl.mass_matrix(_grids[key]))[:, 0].min())


def batch_inputs(scenarios: list[Scenario]):
    """(structure, law, variant, params) for one group of scenarios (same :func:`group_key`)."""
    from .loading import auto_substeps, lugre_params, substeps_for

    keys = {group_key(s) for s in scenarios}
    if len(keys) != 1:
        raise InputError(f"one batch needs one robot, law, variant and RBF lattice; got {sorted(map(str, keys))}")
    urdf, law, variant, grid = keys.pop()
    structure = _structure(scenarios[0], grid)
    rows = defaultdict(list)
    for sc in scenarios:
        cf, pl = _cf(sc)
        if structure.planar is not None:
            for k, v in cf.items():
                rows[k].append(v)
        rows["gravity_compensation"].append(1.0 if sc.plant.gravity_compensation.value else 0.0)
        fr = sc.plant.friction
        on = fr.model.value == "lugre"
        rows["friction"].append(1.0 if on else 0.0)
        lp = lugre_params(fr)
        lug = {k: lp.array(k) for k in _FRICTION}
        for k, v in lug.items():
            rows[k].append(v)
        integ = sc.plant.integrator
        if integ.substeps is not None:
            n_sub = int(integ.substeps.value)
        elif not on:
            n_sub = 1
        elif pl is not None:
            n_sub = substeps_for(_lambda_min(sc, pl), lug["sigma0"], lug["sigma1"], lug["sigma2"], float(sc.period))[0]
        else:
            n_sub = auto_substeps(_base(sc)[0], LuGre(lp), float(sc.period))[0]
        rows["substeps"].append(n_sub)
        rows["refine"].append(int(integ.refine.value))
        rows["v_small"].append(float(integ.v_small))
        rows["dv_rel"].append(float(integ.dv_rel))
        rows["gravity"].append(float(sc.plant.gravity))
        rows["model_gravity"].append(float(sc.plant.gravity))  # the controller's model: the same world
        d = sc.plant.disturbance
        rows["dist_constant"].append(plain(d.constant))
        rows["dist_amplitude"].append(plain(d.amplitude))
        rows["dist_frequency"].append(plain(d.frequency))
        if float(sc.duration) / float(sc.period) > MAX_STEPS:
            raise InputError(
                f"{float(sc.duration):g} s at {float(sc.period):g} s is more than the limit of "
                f"{MAX_STEPS:.0e} steps per run"
            )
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

    key = (sc.robot.urdf.value, sc.robot.sha256, float(sc.plant.gravity), grid)  # the robot _base loads
    if key not in _structures:
        _structures[key] = batch_structure(_base(sc)[0], rbf_grid=int(grid))
    return _structures[key]


def _without_masses(sc: Scenario) -> Scenario:
    import dataclasses

    return dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, link_mass=()))


def _law_params(sc: Scenario) -> dict:
    """The law's parameters by their dotted leaf names, as the batch takes them (None: derived by the
    batch from the controller's model, by the law's own rule; the lattice is one per batch)."""
    from .spec import keys

    out = {}
    for key, info, v in keys(sc.controller):
        if key == "rbf.grid" or info.kind not in ("joint", "scalar", "int", "bool"):
            continue
        val = plain(v)
        if val is not None:
            out[key] = val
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
            m = {
                name: [_f(x) for x in res.metrics[name][j]] if name in res.metrics else [None, None]
                for name in METRIC_NAMES
            }
            t_end = float(res.stop_time[j])
            reason = "" if res.completed[j] else res.stop_reason(j)
            out[i] = (bool(res.completed[j]), t_end, reason, t_end, m, res.engine)
    return out


def _f(x):
    x = float(x)
    return None if not np.isfinite(x) else x
