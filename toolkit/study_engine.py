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

import dataclasses
from collections import defaultdict

import numpy as np

from .errors import InputError, ToolkitError
from .friction import LuGre
from .loading import fit_to_robot, lock_pairs, robot_identity
from .scenario import Scenario
from .simulate import MAX_STEPS
from .spec import plain

__all__ = [
    "Plan",
    "plan",
    "run_plan",
    "group_key",
    "batch_inputs",
    "scenario_row",
    "RowMaker",
    "run_rows",
    "run_scenarios",
    "METRIC_NAMES",
]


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
    """Scenarios with the same key run in one batch: the URDF and its locked joints, the law, its
    variant, the RBF lattice."""
    from .rbf import RBFDesign

    rbf = getattr(sc.controller, "rbf", None)  # a law without a network: the design's default (unused)
    grid = (rbf if isinstance(rbf, RBFDesign) else RBFDesign()).grid.value
    return (
        sc.robot.urdf.value,
        lock_pairs(sc),
        sc.controller_name.value,
        None if sc.variant is None else sc.variant.value,
        grid,
    )


_bases: dict = {}


def _base_key(sc) -> tuple:
    """What the robot of :func:`_base` depends on: the arm (toolkit.loading.robot_identity), the
    recorded SHA-256 and gravity."""
    return (*robot_identity(sc), sc.robot.sha256, float(sc.plant.gravity))


def _base(sc: Scenario):
    """(robot without link-mass changes, its Planar2R or None, {link: (m_old [kg], delta)}) of the
    scenario's URDF and gravity, cached."""
    from .closed_form import planar2r_from_model
    from .errors import ToolkitError
    from .loading import load_robot

    key = _base_key(sc)
    if key not in _bases:
        robot = load_robot(_without_masses(getattr(sc, "scenario", sc)))  # a _View: the scenario it views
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
    """Closed-form parameters {m1, m2, I1, I2, c1, p, c2} of the scenario's robot (:func:`_cf_masses`
    of its ``robot.link_mass``), or None for a model without the closed form."""
    return _cf_masses(sc, [(link, float(p)) for link, p in sc.robot.link_mass])


def _cf_masses(sc, masses):
    """Closed-form parameters {m1, m2, I1, I2, c1, p, c2} of the scenario's robot with the link
    masses ``masses`` [(link, kg)] in order, or None for a model without the closed form: the base
    model's, with each changed link mass added through the linear quantities of :func:`_lin`
    (exact: the dynamic parameters are linear in a link's mass when its inertia is scaled with it,
    as toolkit.runner does)."""
    robot, planar, links = _base(sc)
    if planar is None:
        if masses:
            raise InputError("robot.link_mass needs the planar closed form in a batch")
        return None
    if None not in links:
        links[None] = _lin(planar)  # the base model's (each link's change is under its name)
    lin = links[None]
    for link, p in masses:
        m_old, delta = _link_delta(sc, link)
        r = p / m_old - 1.0
        lin = {k: lin[k] + r * delta[k] for k in lin}
    out = {"p": lin["p"]}
    for i in (1, 2):
        m, h, J = lin[f"m{i}"], lin[f"h{i}"], lin[f"J{i}"]
        c = h / m if m > 0 else np.zeros(2)
        I = J - m * float(c @ c)
        if -1e-12 * max(J, 1e-300) <= I < 0.0:  # a point mass: zero up to the rounding of J - m |c|^2
            I = 0.0
        out[f"m{i}"], out[f"c{i}"], out[f"I{i}"] = m, c, I
    return out


_grids: dict = {}


def _lambda_min(sc, cfs: list[dict]) -> np.ndarray:
    """The lightest inertia [kg m^2] over the substep rule's configurations (toolkit.loading.rule_grid)
    of each closed form in ``cfs`` (:func:`_cf_masses`), as :meth:`toolkit.closed_form.Planar2R.mass_matrix`
    computes M, for many at once: every run's value is the one it has alone (elementwise
    operations, and one eigenvalue problem per matrix)."""
    from .closed_form import as_states
    from .loading import rule_grid

    robot, planar, _ = _base(sc)
    key = robot.urdf_sha256
    if key not in _grids:
        g1, g2 = rule_grid(robot)
        q2 = as_states(np.array([[a, b] for a in g1 for b in g2]))[0][:, 1]
        _grids[key] = (np.cos(q2), np.sin(q2))
    cos, sin = _grids[key]
    s2 = planar.s2
    A, B, a, b, m2 = (np.empty((len(cfs), 1)) for _ in range(5))
    for j, cf in enumerate(cfs):  # Planar2R._AB and mass_matrix's a, b, with its dot products
        p, c1, c2 = cf["p"], cf["c1"], cf["c2"]
        A[j] = float(p @ c2)
        B[j] = float(p[0] * c2[1] - p[1] * c2[0])
        b[j] = cf["I2"] + cf["m2"] * float(c2 @ c2)
        a[j] = cf["I1"] + cf["m1"] * float(c1 @ c1) + cf["m2"] * float(p @ p) + b[j]
        m2[j] = cf["m2"]
    k = A * cos - s2 * B * sin
    M = np.empty((len(cfs), cos.size, 2, 2))
    M[..., 0, 0] = a + 2 * m2 * k
    M[..., 0, 1] = M[..., 1, 0] = s2 * (b + m2 * k)
    M[..., 1, 1] = b
    return np.linalg.eigvalsh(M)[..., 0].min(axis=1)


@dataclasses.dataclass(frozen=True)
class Plan:
    """Scenarios compiled for the engines, every key resolved and checked once: the arm's batch
    structure (robot, closed form or serial chain, RBF lattice), the law and its variant, and the
    batch parameters, one row per scenario (the plant, friction, substeps, reference, funnel,
    period, duration, initial state and the law's parameters, in SI units). Both engines run it
    (:func:`run_plan`); a study's chunk makes the same rows without a Scenario per run
    (:class:`RowMaker`)."""

    structure: object
    law: str
    variant: str | None
    params: dict


def plan(scenarios: list[Scenario], *, fitted: bool = False) -> Plan:
    """The :class:`Plan` of one group of scenarios (same :func:`group_key`). fitted: the scenarios
    already hold a value per joint of their arm (toolkit.loading.fit_to_robot)."""
    return Plan(*batch_inputs(scenarios, fitted=fitted))


def run_plan(p: Plan, **options):
    """Run a plan on the batch engine (``options``: those of :func:`toolkit.batch.simulate_batch`:
    engine, threads, traces, ...); returns its BatchResult."""
    from .batch import simulate_batch

    return simulate_batch(p.structure, p.params, p.law, p.variant, **options)


def batch_inputs(scenarios: list[Scenario], *, fitted: bool = False):
    """(structure, law, variant, params) for one group of scenarios (same :func:`group_key`), the
    fields of their :class:`Plan`. fitted: the scenarios already hold a value per joint of their
    arm (toolkit.loading.fit_to_robot)."""
    keys = {group_key(s) for s in scenarios}
    if len(keys) != 1:
        raise InputError(f"one batch needs one robot, law, variant and RBF lattice; got {sorted(map(str, keys))}")
    urdf, _, law, variant, grid = keys.pop()
    structure = _structure(scenarios[0], grid)
    rows = defaultdict(list)
    for sc in scenarios:
        if not fitted:
            sc = fit_to_robot(sc, structure.robot)  # every per-joint value for the arm's n joints
        for k, v in scenario_row(sc, structure).items():
            rows[k].append(v)
    lens = {k: len(v) for k, v in rows.items()}
    if len(set(lens.values())) != 1:
        missing = sorted(k for k, n in lens.items() if n != len(scenarios))
        raise InputError(f"the batch parameters {missing} are set in some scenarios and not in others")
    params = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    return structure, law, variant, params


def scenario_row(sc, structure) -> dict:
    """The batch parameters of one scenario (one value per parameter, as the batch takes them):
    the robot's closed form, the friction, the substeps, the plain keys and the law's parameters."""
    cf = _cf(sc)
    row = dict(cf) if structure.planar is not None else {}
    lug = _friction_columns(sc.plant.friction)
    row.update(lug)
    lam = None if cf is None or not _needs_rule(sc, lug) else float(_lambda_min(sc, [cf])[0])
    row["substeps"] = _substeps(sc, lug, lam)
    row.update(_plain_columns(sc))
    row.update(_law_params(sc))
    return row


def _friction_columns(fr) -> dict:
    """{"friction": 1 (LuGre) or 0, Fs, Fc, vs, sigma0, sigma1, sigma2 [SI] with plant.friction.scale applied}."""
    from .loading import lugre_params

    lp = lugre_params(fr)
    return {"friction": 1.0 if fr.model.value == "lugre" else 0.0} | {k: lp.array(k) for k in _FRICTION}


def _needs_rule(sc, lug) -> bool:
    """True when the substeps come from the stability rule (unset, and friction on)."""
    return sc.plant.integrator.substeps is None and bool(lug["friction"])


def _substeps(sc, lug, lam) -> int:
    """RK4 substeps per period: the scenario's, else 1 without friction, else the stability rule
    (toolkit.loading.auto_substeps) for the lightest inertia ``lam`` [kg m^2] of the closed form
    (None: no closed form, Pinocchio's CRBA)."""
    from .loading import auto_substeps, lugre_params, substeps_for

    integ = sc.plant.integrator
    if integ.substeps is not None:
        return int(integ.substeps.value)
    if not lug["friction"]:
        return 1
    if lam is not None:
        return substeps_for(lam, lug["sigma0"], lug["sigma1"], lug["sigma2"], float(sc.period))[0]
    return auto_substeps(_base(sc)[0], LuGre(lugre_params(sc.plant.friction)), float(sc.period))[0]


def _plain_columns(sc) -> dict:
    """The batch parameters that are scenario keys as they are (the integrator's refinement, gravity,
    the disturbance, period, duration, the initial state, the reference, the funnel)."""
    integ, d = sc.plant.integrator, sc.plant.disturbance
    if float(sc.duration) / float(sc.period) > MAX_STEPS:
        raise InputError(
            f"{float(sc.duration):g} s at {float(sc.period):g} s is more than the limit of "
            f"{MAX_STEPS:.0e} steps per run"
        )
    row = {
        "gravity_compensation": 1.0 if sc.plant.gravity_compensation.value else 0.0,
        "refine": int(integ.refine.value),
        "v_small": float(integ.v_small),
        "dv_rel": float(integ.dv_rel),
        "gravity": float(sc.plant.gravity),
        "model_gravity": float(sc.plant.gravity),  # the controller's model: the same world
        "dist_constant": plain(d.constant),
        "dist_amplitude": plain(d.amplitude),
        "dist_frequency": plain(d.frequency),
        "period": float(sc.period),
        "duration": float(sc.duration),
    }
    for key, col in _PLAIN.items():
        if col is not None:
            head, _, rest = key.partition(".")
            row[col] = plain(getattr(getattr(sc, head), rest))
    return row


# The keys RowMaker sets without a Scenario, with the batch parameter each one is (None: its own
# conversion in _plain_columns), besides the law's parameters, robot.link_mass.<link> and the
# friction's numbers (which change the closed form, the friction columns and the substeps). Any
# other key (period, duration, gravity, the substeps, the friction model, the RBF lattice, a law or
# a URDF) makes a Scenario per run.
_PLAIN = {
    "initial.q": "q0", "initial.dq": "dq0", "initial.z": "z0",
    "reference.amplitude": "ref_amplitude", "reference.omega": "ref_omega", "reference.offset": "ref_offset",
    "funnel.rho_0": "rho_0", "funnel.rho_ss": "rho_ss", "funnel.alpha": "alpha",
    "plant.disturbance.constant": None, "plant.disturbance.amplitude": None, "plant.disturbance.frequency": None,
    "plant.integrator.refine": None, "plant.integrator.v_small": None, "plant.integrator.dv_rel": None,
}  # fmt: skip
_FRICTION_KEYS = tuple(f"plant.friction.{k}" for k in ("scale", *_FRICTION))


class _View:
    """The sections of a scenario that :func:`_plain_columns` and :func:`_substeps` read, a key at
    a time changed as :meth:`toolkit.scenario.Scenario.set` changes them."""

    _SECTIONS = ("controller", "robot", "plant", "reference", "initial", "funnel", "period", "duration")
    __slots__ = (*_SECTIONS, "scenario")

    def __init__(self, sc):
        self.scenario = sc
        for k in self._SECTIONS:
            setattr(self, k, getattr(sc, k))


class RowMaker:
    """The batch rows of runs that differ from one scenario ``sc`` (a study's grid point) only in
    some keys (:meth:`supports`), without a Scenario per run: the scenario's row
    (:func:`scenario_row`) is made once, each run's values are checked as :meth:`Scenario.set`
    checks them (:func:`toolkit.spec.make_leaf` with the key's declaration, or
    :func:`toolkit.spec.set_key` on a section that checks its leaves together: the funnel, the RBF
    design), with the same messages, and change only the parameters that depend on them.
    ``batch_key``: runs with the same key run in one batch (robot, law, variant, lattice, names)."""

    def __init__(self, sc: Scenario):
        key = group_key(sc)
        _, _, self.law, self.variant, grid = key
        self.structure = _structure(sc, grid)
        sc = fit_to_robot(sc, self.structure.robot)  # every per-joint value for the arm's n joints
        self.sc = sc
        self.row = scenario_row(sc, self.structure)
        self.batch_key = (key, id(self.structure), tuple(sorted(self.row)))
        self._infos = {k: info for k, info, _ in sc.keys()}
        self._law_keys = {k for k, _, _ in _law_leaves(sc)}
        self._cf = _cf(sc)
        self._lam = None  # the scenario's lightest inertia, when a run needs it
        fr = sc.plant.friction
        self._friction = (fr.model.value == "lugre", {k: plain(getattr(fr, k)) for k in _FRICTION}, float(fr.scale))
        self._setters: dict = {}

    def supports(self, key: str) -> bool:
        head, _, rest = key.partition(".")
        if head == "controller":
            return rest in self._law_keys
        if key.startswith("robot.link_mass.") or key in _FRICTION_KEYS:  # through the closed form
            return self._cf is not None and (key in _FRICTION_KEYS or "." not in key[len("robot.link_mass.") :])
        return key in _PLAIN

    def _setter(self, key: str):
        """(what, name, declaration) of a supported key: what is "law", "section" (a leaf of a
        section that checks its leaves together), "plain", "mass" or "friction"."""
        if key not in self._setters:
            head, _, rest = key.partition(".")
            if key.startswith("robot.link_mass."):
                info = dataclasses.replace(self._infos["robot.link_mass"], kind="scalar")
                self._setters[key] = ("mass", rest.partition(".")[2], info)
            elif _checked_together(getattr(self.sc, head), rest):
                self._setters[key] = ("section", rest, None)
            elif head == "controller":
                self._setters[key] = ("law", rest, self._infos[key])
            elif key in _FRICTION_KEYS:
                self._setters[key] = ("friction", key.rpartition(".")[2], self._infos[key])
            else:
                self._setters[key] = ("plain", _PLAIN[key], self._infos[key])
        return self._setters[key]

    def make(self, runs: list[dict], source: str = "") -> list:
        """The batch row of the scenario with each run's values ({key: value}, every key supported)
        set in order, or the error that :meth:`Scenario.set` or :func:`scenario_row` gives for it
        (the same message), one per run."""
        from .loading import substeps_for
        from .spec import get_leaf, make_leaf, set_key

        out, rule = [], []  # rule: (index in out, closed form) of the runs whose substeps need lambda_min
        for values in runs:
            try:
                row = dict(self.row)
                view = masses = friction = None
                for key, raw in values.items():
                    what, name, info = self._setter(key)
                    if what == "law":
                        row[name] = plain(make_leaf(key, info, raw, source))
                    elif what == "plain":
                        view = view or _View(self.sc)
                        head, _, rest = key.partition(".")
                        sec = set_key(getattr(view, head), rest, raw, source or None, head + ".")
                        setattr(view, head, sec)
                    elif what == "section":
                        view = view or _View(self.sc)
                        head = key.partition(".")[0]
                        sec = set_key(getattr(view, head), name, raw, source or None, head + ".")
                        setattr(view, head, sec)
                        if head == "controller":
                            row[name] = plain(get_leaf(sec, name))
                    elif what == "mass":
                        if masses is None:
                            masses = {link: float(p) for link, p in self.sc.robot.link_mass}
                        masses[name] = float(make_leaf(key, info, raw, source).value)
                    else:
                        if friction is None:
                            friction = (self._friction[0], dict(self._friction[1]), self._friction[2])
                        v = plain(make_leaf(key, info, raw, source))
                        if name == "scale":
                            friction = (friction[0], friction[1], v)
                        else:
                            friction[1][name] = v
                if view is not None:
                    row.update(_plain_columns(view))
                cf = self._cf
                if masses is not None:
                    cf = _cf_masses(self.sc, sorted(masses.items()))
                    row.update(cf)
                if friction is not None:
                    row.update(_lugre_columns(*friction))
                if (masses is not None or friction is not None) and _needs_rule(self.sc, row):
                    rule.append((len(out), cf))
                out.append(row)
            except ToolkitError as exc:
                out.append(exc)
        if rule:
            fresh = [(j, cf) for j, cf in rule if cf is not self._cf]
            lams = dict(zip([j for j, _ in fresh], _lambda_min(self.sc, [cf for _, cf in fresh]), strict=True))
            if len(fresh) < len(rule) and self._lam is None:
                self._lam = float(_lambda_min(self.sc, [self._cf])[0])
            period = float(self.sc.period)
            for j, _ in rule:
                row = out[j]
                try:
                    lam = float(lams[j]) if j in lams else self._lam
                    row["substeps"] = substeps_for(lam, row["sigma0"], row["sigma1"], row["sigma2"], period)[0]
                except InputError as exc:
                    out[j] = exc
        return out


def _checked_together(section, rest: str) -> bool:
    """True when a dataclass on the path of ``rest`` in ``section`` checks its fields together
    (``__post_init__``: the funnel, the RBF design), so that a leaf is set with set_key."""
    obj = section
    for part in rest.split("."):
        if hasattr(type(obj), "__post_init__"):
            return True
        if not dataclasses.is_dataclass(obj):
            return False
        obj = getattr(obj, part, None)
    return False


def _lugre_columns(on: bool, raw: dict, scale: float) -> dict:
    """:func:`_friction_columns` of a friction given as numbers: raw {Fs, ...: per joint}, scale
    (every torque parameter times it, vs kept; the products of toolkit.loading.lugre_params)."""
    out = {"friction": 1.0 if on else 0.0}
    for k in _FRICTION:
        a = np.array(raw[k], dtype=float)
        out[k] = a * scale if scale != 1.0 and k != "vs" else a
    return out


def _law_leaves(sc):
    from .spec import keys

    return [(k, info, x) for k, info, x in keys(sc.controller) if k != "rbf.grid" and info.kind in _LAW_KINDS]


_LAW_KINDS = ("joint", "scalar", "int", "bool")


def run_rows(structure, law, variant, rows: list[dict], *, threads: int | None = None, engine: str = "auto"):
    """Run batch rows (:func:`scenario_row`, :meth:`RowMaker.make`; one robot, law, variant and
    lattice, the same parameter names) in one batch; returns the per-run results of
    :func:`run_scenarios`, in order: the rows are a :class:`Plan`'s."""
    params = {k: np.asarray([r[k] for r in rows], dtype=float) for k in rows[0]}
    res = run_plan(Plan(structure, law, variant, params), threads=threads, engine=engine, check_runs=2)
    return [_result(res, j) for j in range(len(rows))]


_structures: dict = {}


def _structure(sc: Scenario, grid: int):
    from .batch import batch_structure

    key = (*_base_key(sc), grid)  # the robot _base loads
    if key not in _structures:
        _structures[key] = batch_structure(_base(sc)[0], rbf_grid=int(grid))
    return _structures[key]


def _without_masses(sc: Scenario) -> Scenario:
    import dataclasses

    return dataclasses.replace(sc, robot=dataclasses.replace(sc.robot, link_mass=()))


def _law_params(sc: Scenario) -> dict:
    """The law's parameters by their dotted leaf names, as the batch takes them (None: derived by the
    batch from the controller's model, by the law's own rule; the lattice is one per batch)."""
    out = {}
    for key, _, v in _law_leaves(sc):
        val = plain(v)
        if val is not None:
            out[key] = val
    return out


def run_scenarios(scenarios: list[Scenario], *, threads: int | None = None, engine: str = "auto"):
    """Run scenarios through the batch engine, grouped by :func:`group_key`; returns a list of
    (completed, stop_time [s], stop_reason, sim_seconds [s], {metric: [joint 1, joint 2]}, engine)
    in the order given."""
    groups = defaultdict(list)
    for i, sc in enumerate(scenarios):
        groups[group_key(sc)].append(i)
    out = [None] * len(scenarios)
    for idx in groups.values():
        res = run_plan(plan([scenarios[i] for i in idx]), threads=threads, engine=engine, check_runs=2)
        for j, i in enumerate(idx):
            out[i] = _result(res, j)
    return out


def _result(res, j: int):
    """(completed, stop_time [s], stop_reason, sim_seconds [s], {metric: [joint 1, joint 2]}, engine) of run j."""
    m = {name: [_f(x) for x in res.metrics[name][j]] if name in res.metrics else [None, None] for name in METRIC_NAMES}
    t_end = float(res.stop_time[j])
    reason = "" if res.completed[j] else res.stop_reason(j)
    return (bool(res.completed[j]), t_end, reason, t_end, m, res.engine)


def _f(x):
    x = float(x)
    return None if not np.isfinite(x) else x
