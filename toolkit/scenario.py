"""A scenario: everything that decides a run, and nothing else, as frozen data.

Sections (every leaf a :class:`~toolkit.params.Param` with unit and provenance):

* ``robot``: the URDF (``"bundled"``: the Scorbot of Section 4), its SHA-256 (filled in when a
  run is made; a rerun refuses another file) and per-link mass overrides ``robot.link_mass.<link>``;
* ``plant``: gravity [m/s^2], joint friction (``plant.friction.model`` lugre | none and the LuGre
  parameters of Table 1), a disturbance F_d(t) = constant + amplitude sin(2 pi frequency t), and
  the integrator settings;
* ``reference``: q_d(t) = offset + amplitude sin(omega t) (Section 4);
* ``initial``: q(0), q'(0), z(0);
* ``funnel``: rho(t) of eq. 8 (eq. 41);
* ``period``, ``duration`` [s];
* ``controller``: ``name`` (a registered law), its reading or form, and every parameter of the law
  (the law's own parameter dataclass, :data:`toolkit.controllers.LAWS`).

A change is a dotted key (``controller.varsigma=3``, ``initial.q=[0.1,-0.1]``,
``plant.friction.sigma2=[5,5]``, ``robot.link_mass.forearm=4.0``), refused with one clear error
when the key does not exist or the value has the wrong shape, unit or sign. A scenario
round-trips through JSON (:meth:`Scenario.to_dict` / :meth:`Scenario.from_dict`, with a schema
version). :func:`toolkit.runner.run` turns it into a run record.
"""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass, field

from . import spec
from .errors import InputError
from .friction import PAPER_LUGRE
from .funnel import Funnel
from .inputs import expect_object, expect_str, load_json, parse_set_value
from .params import Param
from .spec import joint, leaf

__all__ = ["Scenario", "SCENARIO_SCHEMA", "paper_scenario", "keys_markdown", "is_element_key"]

SCENARIO_SCHEMA = 1
BUNDLED = "bundled"
_ELEMENT = re.compile(r"^(.+)\[(\d+)\]$")  # KEY[i]: joint i of a per-joint key
_S4 = "paper: Section 4"


def is_element_key(key: str) -> bool:
    """Whether ``key`` is KEY[i]: joint i (1-based) of a per-joint key, set once the scenario has
    its arm's joint count."""
    return isinstance(key, str) and _ELEMENT.match(key) is not None


@dataclass(frozen=True)
class RobotSpec:
    """urdf: path of the URDF, or "bundled"; sha256: of its bytes (hex; set by run());
    link_mass: per-link mass overrides [kg] (the link's inertia tensor is scaled with it); lock:
    joints held fixed at a position [rad] (the moving ones must form one serial chain of 1-12
    revolute joints)."""

    urdf: Param = leaf(
        Param(BUNDLED, "path", "paper: the Scorbot ER-II of Section 4 (bundled urdf/scorbot_er2_2dof.urdf, eq. 40)"),
        "path",
        "str",
        doc='URDF file, or "bundled" (the Scorbot of the paper)',
    )
    sha256: Param | None = leaf(
        None, "hex", "str", optional=True, doc="SHA-256 of the URDF; filled in by a run, checked by a rerun"
    )
    link_mass: tuple = leaf(
        (), "kg", "map", "positive", doc="robot.link_mass.<link>: mass of a link [kg], its inertia scaled with it"
    )
    lock: tuple = leaf(
        (),
        "rad",
        "map",
        "any",
        doc="robot.lock.<joint>: hold a joint fixed at this position [rad; m for a prismatic joint] "
        "(Pinocchio's buildReducedModel), e.g. the Panda's finger joints",
    )


def _lugre(name):
    p = getattr(PAPER_LUGRE, name)
    return tuple(p)


@dataclass(frozen=True)
class FrictionSpec:
    """model: "lugre" or "none"; the LuGre parameters per joint (toolkit.friction): Fs, Fc [N m],
    vs [rad/s], sigma0 [N m/rad], sigma1, sigma2 [N m s/rad]."""

    model: Param = leaf(
        Param("lugre", "1", "paper: eq. 40 with ref. [26] (LuGre, Table 1)"),
        "1",
        "str",
        choices=("lugre", "none"),
        doc="joint friction model",
    )
    scale: Param = leaf(
        Param(1.0, "1", "choice: 1 (Table 1 as printed)"),
        "1",
        "scalar",
        "positive",
        doc="multiplies every friction torque parameter (Fs, Fc, sigma0, sigma1, sigma2; not vs): a mismatch axis",
    )
    Fs: tuple = leaf(_lugre("Fs"), "N m", check="positive", doc="stiction level")
    Fc: tuple = leaf(_lugre("Fc"), "N m", check="positive", doc="Coulomb level")
    vs: tuple = leaf(_lugre("vs"), "rad/s", check="positive", doc="Stribeck velocity")
    sigma0: tuple = leaf(_lugre("sigma0"), "N m/rad", check="positive", doc="bristle stiffness")
    sigma1: tuple = leaf(_lugre("sigma1"), "N m s/rad", check="nonnegative", doc="bristle damping")
    sigma2: tuple = leaf(_lugre("sigma2"), "N m s/rad", check="nonnegative", doc="viscous damping")


_FD = "reading: F_d appears in eq. 1 but Section 4 gives none; zero"


@dataclass(frozen=True)
class DisturbanceSpec:
    """F_d(t) = constant + amplitude sin(2 pi frequency t) per joint [N m], sampled and held."""

    constant: tuple = leaf(joint(0.0, "N m", _FD), "N m", doc="constant part of F_d")
    amplitude: tuple = leaf(joint(0.0, "N m", _FD), "N m", doc="amplitude of the sinusoidal part of F_d")
    frequency: tuple = leaf(joint(0.0, "Hz", _FD), "Hz", check="nonnegative", doc="frequency of the sinusoidal part")


_INT = "choice: measured against the Radau reference (analyses/bench_simulate.py)"


@dataclass(frozen=True)
class IntegratorSpec:
    """substeps: plain substeps per period (unset: chosen from the model and the friction so that
    the explicit stages are stable, toolkit.loading.auto_substeps); refine: substeps of a refined
    step; v_small [rad/s], dv_rel [1]: when a step is refined (toolkit.plant)."""

    substeps: Param | None = leaf(
        None, "1", "int", lo=1, hi=1000, optional=True, doc="RK4 substeps per period; unset: the stability rule"
    )
    refine: Param = leaf(Param(2, "1", _INT), "1", "int", lo=1, hi=100, doc="substeps of a refined step")
    v_small: Param = leaf(Param(0.02, "rad/s", _INT), "rad/s", "scalar", "nonnegative", doc="refine below this rate")
    dv_rel: Param = leaf(Param(0.25, "1", _INT), "1", "scalar", "positive", doc="refine above this relative change")


@dataclass(frozen=True)
class PlantSpec:
    """gravity: magnitude of g along -z of the world [m/s^2] (0: the arm in a horizontal plane);
    gravity_compensation: true adds the model's G(q_k) [N m] to the held torque outside the
    controller (the recorded u is then the controller's output, i.e. the plant's torque minus
    G(q_k): the hypothesis that the paper's Fig. 6 plots u - G(q))."""

    gravity: Param = leaf(
        Param(9.81, "m/s^2", "reading: g is not given in the paper; standard gravity"),
        "m/s^2",
        "scalar",
        "nonnegative",
        doc="gravity along -z of the world",
    )
    gravity_compensation: Param = leaf(
        Param(False, "1", "reading: eq. 1 as printed, no compensation outside the controller"),
        "1",
        "bool",
        doc="add G(q) of the model to the held torque outside the controller (recorded u excludes it)",
    )
    friction: FrictionSpec = field(default_factory=FrictionSpec)
    disturbance: DisturbanceSpec = field(default_factory=DisturbanceSpec)
    integrator: IntegratorSpec = field(default_factory=IntegratorSpec)


_REF = "paper: Section 4, q_d(t) = 0.1 sin(2.5132 t) rad on both joints"


@dataclass(frozen=True)
class ReferenceSpec:
    """q_d(t) = offset + amplitude sin(omega t) per joint."""

    amplitude: tuple = leaf(joint(0.1, "rad", _REF), "rad", doc="amplitude of q_d")
    omega: tuple = leaf(joint(2.5132, "rad/s", _REF), "rad/s", doc="angular frequency of q_d")
    offset: tuple = leaf(joint(0.0, "rad", _REF), "rad", doc="offset of q_d")


@dataclass(frozen=True)
class InitialSpec:
    """q(0) [rad], q'(0) [rad/s], z(0) [rad] (LuGre bristle deflection)."""

    q: tuple = leaf(
        (Param(-0.05, "rad", f"{_S4}, q1(0)"), Param(0.05, "rad", f"{_S4}, q2(0)")), "rad", doc="initial angles"
    )
    dq: tuple = leaf(joint(0.0, "rad/s", "reading: Section 4 gives no q'(0); at rest"), "rad/s", doc="initial rates")
    z: tuple = leaf(
        joint(0.0, "rad", "reading: the paper gives no z(0); relaxed bristles"), "rad", doc="initial bristle state"
    )


@dataclass(frozen=True)
class Scenario:
    """Everything that decides a run. Build with :func:`paper_scenario`, change with
    :meth:`set` (dotted keys), serialise with :meth:`to_dict` / :meth:`to_json`."""

    controller_name: Param = Param("bsmc", "1", "paper: the proposed BSMC (eqs. 27-29)")
    variant: Param | None = None
    controller: object = None
    robot: RobotSpec = field(default_factory=RobotSpec)
    plant: PlantSpec = field(default_factory=PlantSpec)
    reference: ReferenceSpec = field(default_factory=ReferenceSpec)
    initial: InitialSpec = field(default_factory=InitialSpec)
    funnel: Funnel = field(default_factory=Funnel)
    period: Param = Param(1e-3, "s", "paper: Section 4 (1 kHz sampling)")
    duration: Param = Param(10.0, "s", "paper: Figs. 3-6 (10 s runs)")

    # -- the law --------------------------------------------------------------------------------
    @property
    def law(self):
        from .controllers import LAWS

        return LAWS[self.controller_name.value]

    @property
    def name(self) -> str:
        """The law's name and variant, e.g. "bsmc (reading printed)"."""
        v = self.variant
        return self.controller_name.value + (f" ({self.law.variant_key} {v.value})" if v is not None else "")

    # -- changes --------------------------------------------------------------------------------
    def set(self, key: str, raw, source: str | None = None) -> Scenario:
        """A copy with one dotted key changed (see the module docstring and :func:`keys_markdown`)."""
        if not isinstance(key, str) or not key:
            raise InputError(f"a scenario key must be a non-empty string, got {key!r}")
        source = source or spec.USER.format(key=key)
        m = _ELEMENT.match(key)
        if m:
            return self._set_element(m.group(1), int(m.group(2)), raw, source, key)
        head, _, rest = key.partition(".")
        if head == "controller":
            return self._set_controller(rest, raw, source, key)
        if head in ("period", "duration"):
            if rest:
                raise InputError(f"unknown key '{key}'")
            x = spec.make_leaf(key, spec.LeafInfo("s", "scalar", "positive"), raw, source)
            return dataclasses.replace(self, **{head: x})
        sections = ("robot", "plant", "reference", "initial", "funnel")
        if head not in sections:
            raise InputError(
                f"unknown key '{key}': a scenario key starts with one of controller, {', '.join(sections)}, "
                "period, duration"
            )
        if not rest:
            raise InputError(f"'{key}' is a section; set one of its keys (scorbot scenario --keys)")
        out = dataclasses.replace(self, **{head: spec.set_key(getattr(self, head), rest, raw, source, head + ".")})
        if key == "robot.urdf" and out.robot.urdf.value != self.robot.urdf.value and self.robot.sha256 is not None:
            # another file: the recorded SHA-256 was the old file's (a rerun of that file still checks it)
            out = dataclasses.replace(out, robot=dataclasses.replace(out.robot, sha256=None))
        return out

    def _set_element(self, base: str, i: int, raw, source: str, key: str) -> Scenario:
        """KEY[i]: joint i (1-based) of the per-joint key KEY, the other joints kept (the value as
        the key checks it: unit, sign)."""
        infos = {k: info for k, info, _ in self.keys()}
        info = infos.get(base)
        if info is None or info.kind != "joint":
            raise InputError(f"unknown key '{key}': KEY[i] names joint i of a per-joint key")
        head, _, rest = base.partition(".")
        cur = spec.get_leaf(getattr(self, head), rest)
        if not 1 <= i <= len(cur):
            raise InputError(f"{key}: joint {i} of {len(cur)} (joints count from 1; the arm's own count once its "
                             "robot is loaded: scorbot scenario --urdf ...)")  # fmt: skip
        one = spec.make_leaf(key, dataclasses.replace(info, kind="scalar"), raw, source)
        new = tuple(one if j == i - 1 else p for j, p in enumerate(cur))
        if head == "controller":
            return dataclasses.replace(self, controller=spec.put_leaf(self.controller, rest, new))
        return dataclasses.replace(self, **{head: spec.put_leaf(getattr(self, head), rest, new)})

    def _set_controller(self, rest, raw, source, key) -> Scenario:
        from .controllers import LAWS

        law = self.law
        if rest == "name":
            expect_str(raw, "controller.name", tuple(sorted(LAWS)))
            if raw == self.controller_name.value:
                return self  # the law set to itself keeps its parameters and its variant
            return _change_law(self, raw, source)
        if law.variant_key is not None and rest == law.variant_key:
            if not isinstance(raw, str) or raw not in law.variants:
                raise InputError(
                    f"controller.{rest} of {law.name} must be one of {', '.join(law.variants)}, got {raw!r}"
                )
            return dataclasses.replace(self, variant=Param(raw, "1", source))
        if rest in ("reading", "form"):
            has = f"its variant key is '{law.variant_key}'" if law.variant_key else "it has a single form"
            raise InputError(f"{law.name} takes no controller.{rest} ({has})")
        if not rest:
            raise InputError("'controller' is a section; set controller.name or one of the law's parameters")
        try:
            params = spec.set_key(self.controller, rest, raw, source, "controller.")
        except InputError as exc:
            if str(exc).startswith("unknown key"):
                raise InputError(f"{exc} ({law.name} takes: {', '.join(_param_keys(self.controller))})") from None
            raise
        return dataclasses.replace(self, controller=params)

    def with_changes(self, changes) -> Scenario:
        """Apply "KEY=VALUE" strings or (key, value) pairs in order (controller.name first)."""
        pairs = []
        for c in changes:
            if isinstance(c, str):
                k, sep, v = c.partition("=")
                if not sep:
                    raise InputError(f"--set needs KEY=VALUE, got {c!r}")
                pairs.append((k.strip(), _parse_value(v.strip(), k.strip())))
            else:
                pairs.append(tuple(c))
        pairs.sort(key=lambda kv: kv[0] != "controller.name")
        out = self
        for k, v in pairs:
            out = out.set(k, v)
        return out

    # -- JSON -----------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        law = self.law
        ctrl = {"name": {"value": self.controller_name.value, "unit": "1", "source": self.controller_name.source}}
        if law.variant_key is not None:
            ctrl[law.variant_key] = {"value": self.variant.value, "unit": "1", "source": self.variant.source}
        ctrl.update(spec.to_dict(self.controller))
        return {
            "schema": "scorbot-scenario",
            "schema_version": SCENARIO_SCHEMA,
            "controller": ctrl,
            "robot": spec.to_dict(self.robot),
            "plant": spec.to_dict(self.plant),
            "reference": spec.to_dict(self.reference),
            "initial": spec.to_dict(self.initial),
            "funnel": spec.to_dict(self.funnel),
            "period": spec._leaf_to_json(self.period),
            "duration": spec._leaf_to_json(self.duration),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, allow_nan=False)

    @classmethod
    def from_dict(cls, d) -> Scenario:
        from .controllers import LAWS

        if not isinstance(d, dict):
            raise InputError("a scenario must be a JSON object")
        if type(d.get("schema_version")) is not int or d["schema_version"] != SCENARIO_SCHEMA:  # not 1.0, not True
            raise InputError(f"scenario schema version {d.get('schema_version')!r}, expected {SCENARIO_SCHEMA}")
        if d.get("schema", "scorbot-scenario") != "scorbot-scenario":
            raise InputError(f"not a scenario: schema {d.get('schema')!r}, expected 'scorbot-scenario'")
        allowed = {"schema", "schema_version", "controller", "robot", "plant", "reference", "initial", "funnel"}
        allowed |= {"period", "duration"}
        unknown = sorted(set(d) - allowed)
        if unknown:
            raise InputError(f"unknown key '{unknown[0]}' in scenario")
        ctrl = dict(expect_object(d.get("controller", {}), "scenario controller"))
        if "name" in ctrl:
            entry = expect_object(ctrl.pop("name"), "scenario controller.name")
            name = expect_str(entry.get("value"), "scenario controller.name", tuple(sorted(LAWS)))
            src = str(entry.get("source", ""))
        else:  # as every other key: the default (the paper's BSMC)
            name, src = "bsmc", None
        sc = paper_scenario(name, source=src)
        law = LAWS[name]
        variant = sc.variant  # absent: the law's default variant, as every other key defaults
        if law.variant_key is not None and law.variant_key in ctrl:
            v = expect_object(ctrl.pop(law.variant_key), f"scenario controller.{law.variant_key}")
            value = expect_str(v.get("value"), f"scenario controller.{law.variant_key} of {name}", law.variants)
            variant = Param(value, "1", str(v.get("source", "")))
        kw = {
            "controller": spec.from_dict(law.params, ctrl, "controller."),
            "variant": variant,
            "controller_name": sc.controller_name if src is None else Param(name, "1", src),
        }
        for sec in ("robot", "plant", "reference", "initial", "funnel"):
            if sec in d:
                kw[sec] = spec.from_dict(type(getattr(sc, sec)), d[sec], sec + ".")
        for k in ("period", "duration"):
            if k in d:
                v = d[k]
                if not isinstance(v, dict) or "value" not in v or isinstance(v["value"], (dict, list)):
                    raise InputError(f"scenario {k} must be {{'value', 'unit', 'source'}}")
                if v.get("unit", "s") != "s":  # absent: the key's unit, as for every other key
                    raise InputError(f"scenario {k}: unit {v.get('unit')!r} given, the key's unit is 's'")
                kw[k] = spec.make_leaf(
                    k, spec.LeafInfo("s", "scalar", "positive"), v["value"], str(v.get("source", ""))
                )
        return dataclasses.replace(sc, **kw)

    @classmethod
    def from_json(cls, text: str) -> Scenario:
        return cls.from_dict(load_json(text, "scenario"))

    # -- listing --------------------------------------------------------------------------------
    def keys(self):
        """(dotted key, LeafInfo, value) of every key of this scenario (the law's parameters included)."""
        law = self.law
        yield "controller.name", spec.LeafInfo("1", "str", doc="the law (registered laws)"), self.controller_name
        if law.variant_key is not None:
            info = spec.LeafInfo("1", "str", choices=law.variants, doc=f"{law.name}'s {law.variant_key}")
            yield f"controller.{law.variant_key}", info, self.variant
        yield from spec.keys(self.controller, "controller.")
        for sec in ("robot", "plant", "reference", "initial", "funnel"):
            yield from spec.keys(getattr(self, sec), sec + ".")
        yield "period", spec.LeafInfo("s", "scalar", "positive", doc="control sample period"), self.period
        yield "duration", spec.LeafInfo("s", "scalar", "positive", doc="simulated time"), self.duration

    def flat(self) -> dict:
        """{dotted key: plain value} of every key."""
        return {k: spec.plain(v) for k, _, v in self.keys()}


def _param_keys(params) -> list[str]:
    return [k for k, _, _ in spec.keys(params)]


def _parse_value(text: str, key: str = "--set"):
    """A --set value: JSON when it parses (numbers, lists, true/false, null), checked by the
    input layer (toolkit.inputs: depth, integer range, duplicate keys), else the string."""
    return parse_set_value(text, key)


def _change_law(sc: Scenario, name: str, source: str) -> Scenario:
    """``sc`` run with another law: the new law's defaults, except the parameters (and the
    variant) that ``sc`` set away from its own law's defaults, which are kept when the new law
    has them with the same unit and range, and refused with one line when it has not."""
    from .controllers import LAWS

    old, new = sc.law, LAWS[name]
    out = paper_scenario(name, base=sc, source=source)
    defaults = old.params()
    params = out.controller
    new_keys = dict((k, info) for k, info, _ in spec.keys(params))
    for key, info, value in spec.keys(sc.controller):
        if value == spec.get_leaf(defaults, key):
            continue  # the old law's default: the new law's own default applies
        full = f"controller.{key}"
        if key not in new_keys or new_keys[key].unit != info.unit or new_keys[key].kind != info.kind:
            raise InputError(
                f"controller.name={name}: the scenario sets {full} for {old.name}, which {name} does not take "
                f"({name} takes: {', '.join(new_keys) or 'no parameters'}); remove it or start from {name}'s defaults"
            )
        try:
            spec.set_key(params, key, spec.plain(value), "check", "controller.")  # the new law's range
        except InputError as exc:
            raise InputError(f"controller.name={name}: the scenario's {full} cannot be kept: {exc}") from None
        params = spec.put_leaf(params, key, value)
    variant = out.variant
    default_variant = Param(old.default_variant, "1", f"choice: the default {old.variant_key} of {old.name}")
    if old.variant_key is not None and sc.variant != default_variant:
        if new.variant_key != old.variant_key or sc.variant.value not in new.variants:
            has = f"its {new.variant_key} is one of {', '.join(new.variants)}" if new.variant_key else "one form"
            raise InputError(
                f"controller.name={name}: the scenario sets controller.{old.variant_key}={sc.variant.value} for "
                f"{old.name}, which {name} does not take ({has}); remove it or start from {name}'s defaults"
            )
        variant = sc.variant
    return dataclasses.replace(out, controller=params, variant=variant)


def paper_scenario(controller: str = "bsmc", *, urdf=None, base: Scenario | None = None, source=None) -> Scenario:
    """The paper's scenario (Section 4) run with ``controller`` (a registered law, its default
    variant and the paper's or the law's default parameters). ``urdf``: another robot; Table 1's
    LuGre friction belongs to the Scorbot, so another robot gets ``plant.friction.model = none``.
    ``base``: keep everything but the controller from this scenario."""
    from .controllers import LAWS

    expect_str(controller, "controller.name", tuple(sorted(LAWS)))
    law = LAWS[controller]
    src = source or ("paper: the proposed BSMC" if controller == "bsmc" else f"choice: the {controller} law")
    sc = base or Scenario()
    variant = (
        Param(law.default_variant, "1", f"choice: the default {law.variant_key} of {controller}")
        if law.variant_key
        else None
    )
    sc = dataclasses.replace(sc, controller_name=Param(controller, "1", src), variant=variant, controller=law.params())
    if urdf is not None and str(urdf) != BUNDLED:
        sc = sc.set("robot.urdf", str(urdf), "choice: user (--urdf)")
        sc = sc.set(
            "plant.friction.model",
            "none",
            "choice: Table 1's LuGre belongs to the Scorbot; another arm gets none unless the scenario gives one",
        )
    return sc


def keys_markdown() -> str:
    """The table of every scenario key (README), generated from the scenario object: the shared
    keys once, then each law's parameters."""
    from .controllers import LAWS

    def row(k, info, v):
        val = spec.plain(v)
        val = "(derived)" if val is None else json.dumps(val)
        shape = {"joint": "2 values", "map": "per link"}.get(info.kind, info.kind)
        return f"| `{k}` | {info.unit} | {shape} | {val} | {info.doc} |"

    head = "| key | unit | shape | default | meaning |\n|---|---|---|---|---|"
    base = paper_scenario("bsmc")
    shared = [row(k, i, v) for k, i, v in base.keys() if not k.startswith("controller.") or k == "controller.name"]
    out = [
        "Shared by every law (`controller.name` is one of " + ", ".join(f"`{n}`" for n in sorted(LAWS)) + "):",
        "",
        head,
    ]
    out += shared
    for name in sorted(LAWS):
        sc = paper_scenario(name)
        rows = [row(k, i, v) for k, i, v in sc.keys() if k.startswith("controller.") and k != "controller.name"]
        out += ["", f"`controller.name = {name}`: {LAWS[name].summary}", ""]
        out += [head] + rows if rows else ["(no parameters)"]
    return "\n".join(out) + "\n"
