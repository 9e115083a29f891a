"""Every registered law: the registry is built from the law files, each law satisfies
the protocol, runs 0.05 s on the paper's scenario, records exactly the signals it declares, and
refuses an option it does not take. The log-type barrier law (Remark 1) is checked against its
own derivation with the known model."""

import numpy as np
import pinocchio as pin
import pytest

from toolkit import InputError
from toolkit.controllers import LAWS, Controller
from toolkit.runner import build, run
from toolkit.scenario import paper_scenario

CASES = [(name, v) for name, law in sorted(LAWS.items()) for v in (law.variants or (None,))]


def test_registry_is_built_from_the_files():
    import pkgutil

    import toolkit.controllers as pkg

    files = {m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_")}
    declared = {getattr(__import__(f"toolkit.controllers.{f}", fromlist=["LAW"]), "LAW", None) for f in files}
    assert {law.name for law in declared if law is not None} == set(LAWS), "every LAW in a file is registered"
    assert {"pd", "zero", "smc", "ftsmc", "bsmc", "logblf", "known_model"} <= set(LAWS)


@pytest.mark.parametrize("name,variant", CASES)
def test_every_law_runs_and_records_what_it_declares(name, variant):
    sc = paper_scenario(name).set("duration", 0.05)
    if variant is not None:
        sc = sc.set(f"controller.{LAWS[name].variant_key}", variant)
    b = build(sc)
    assert isinstance(b.controller, Controller), f"{name} does not satisfy the Controller protocol"
    rec = run(sc)
    assert rec.complete, rec.meta["stop_reason"]
    assert rec.steps == 50
    declared = set(b.controller.signal_names)
    assert declared <= set(LAWS[name].signals), f"{name}: instance signals outside the law's declaration"
    assert set(rec.signals) == declared, f"{name}: recorded {sorted(rec.signals)} != declared {sorted(declared)}"
    assert np.isfinite(rec.u).all()
    assert rec.meta["controller"]["name"] == name
    if variant is not None:
        assert rec.meta["controller"][LAWS[name].variant_key] == variant, "the record says which variant ran"


@pytest.mark.parametrize("name", sorted(LAWS))
def test_every_law_refuses_an_option_it_does_not_take(name):
    with pytest.raises(InputError, match="unknown key 'controller.no_such_gain'"):
        paper_scenario(name).set("controller.no_such_gain", 1.0)
    other = {"reading": "form", "form": "reading", None: "reading", "estimate": "form"}[LAWS[name].variant_key]
    with pytest.raises(InputError, match=f"takes no controller.{other}"):
        paper_scenario(name).set(f"controller.{other}", "printed")


def _terms(ctrl, t, e, de):
    """The derivation's (rho, D, alpha, alpha', z2, kappa, r) at t [s] for e [rad], e' [rad/s]
    (toolkit/controllers/logblf.py, written out here from its docstring, apart from the law's step)."""
    rho, drho, ddrho = ctrl.funnel(t)
    D = rho * rho - e * e
    r = drho / rho
    dr = (ddrho * rho - drho * drho) / (rho * rho)
    kappa = np.sqrt(r * r + ctrl.beta)
    dkappa = r * dr / kappa
    alpha = -(ctrl.k1 + kappa) * e
    dalpha = -dkappa * e - (ctrl.k1 + kappa) * de
    return rho, D, alpha, dalpha, de - alpha, kappa, r


def test_logblf_oracle_keeps_the_funnel_and_its_derived_bound():
    """Known model (estimate = exact), frictionless plant: |e| < rho throughout, and at every
    sample V' <= -k1 e^2 / D - k2 z2^2 (derivation in toolkit/controllers/logblf.py), with V' computed
    independently: e'' from Pinocchio's ABA with the recorded torque at the recorded state, and
    alpha' by central differences of alpha(t, e, e') along the recorded samples' derivatives."""
    sc = paper_scenario("logblf").with_changes(["controller.estimate=exact", "plant.friction.model=none", "duration=1"])
    b = build(sc)
    rec = run(sc)
    assert rec.complete, rec.meta["stop_reason"]
    ctrl, m = b.controller, b.robot.model
    d = m.createData()
    rho = ctrl.funnel(rec.t)[0]
    e = rec.q - rec.q_des
    assert (np.abs(e) / rho).max() < 1.0
    k1, k2 = ctrl.k1, ctrl.k2
    worst = -np.inf
    for k in range(0, rec.steps, 7):
        tk, ek, dek = rec.t[k], e[k], rec.dq[k] - rec.dq_des[k]
        ddq = pin.aba(m, d, rec.q[k], rec.dq[k], rec.u[k])
        dde = ddq - rec.ddq_des[k]
        h = 1e-6  # alpha' along the actual motion, by central differences (independent of the law's formula)
        a_plus = _terms(ctrl, tk + h, ek + h * dek, dek + h * dde)[2]
        a_minus = _terms(ctrl, tk - h, ek - h * dek, dek - h * dde)[2]
        dalpha = (a_plus - a_minus) / (2 * h)
        r_k, D, alpha, _, z2, _, r = _terms(ctrl, tk, ek, dek)
        dz2 = dde - dalpha
        Vdot = ek * (dek - r * ek) / D + z2 * dz2
        bound = -k1 * ek**2 / D - k2 * z2**2
        scale = np.abs(ek * (dek - r * ek) / D) + np.abs(z2 * dz2) + 1e-12
        worst = max(worst, float(np.max((Vdot - bound) / scale)))
        assert np.all(Vdot <= bound + 1e-5 * scale), f"t = {tk:.3f} s: V' = {Vdot} above the bound {bound}"
        assert np.allclose(rec.signals["V"][k], 0.5 * np.log(rho[k] ** 2 / D) + 0.5 * z2**2, rtol=1e-12, atol=0)
    assert worst <= 1e-5, worst
