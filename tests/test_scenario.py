"""Scenarios as data: dotted keys refused when wrong, exact JSON round trip, the
record's scenario reruns the run array for array, keys documented from the object, and the
robot-specific values (link masses, gravity, friction, disturbance) applied as stated."""

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from inprocess import scorbot_here
from numpy.testing import assert_allclose, assert_array_equal

from toolkit import InputError
from toolkit.controllers import LAWS
from toolkit.record import load_record
from toolkit.runner import build, load_robot, run
from toolkit.scenario import Scenario, keys_markdown, paper_scenario

ARRAYS = ("t", "q", "dq", "z", "q_des", "dq_des", "ddq_des", "u", "tau_dist")
README = Path(__file__).resolve().parent.parent / "README.md"


def cli(*args, cwd=None):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


@pytest.mark.parametrize("name", sorted(LAWS))
def test_json_round_trip_is_exact(name):
    sc = paper_scenario(name).with_changes(["initial.q=[0.01,-0.02]", "plant.friction.sigma2=[5,6]", "duration=0.5"])
    back = Scenario.from_json(sc.to_json())
    assert back == sc, f"{name}: the scenario changed through JSON"
    assert back.flat() == sc.flat()


@pytest.mark.parametrize(
    "key,value,needle",
    [
        ("controller.varsigm", 3, "unknown key 'controller.varsigm'"),
        ("controller.varsigma", -1, "must be positive"),
        ("controller.varsigma", "3 rad", "unit 'rad'"),
        ("initial.q", [0.1] * 13, "1 to 12 values"),
        ("initial.q", "x", "expected a number"),
        ("funnel.rho_ss", [0.5, 0.5], "rho_0 >= rho_ss"),
        ("controller.form", "printed", "takes no controller.form"),
        ("controller.reading", "other", "must be one of printed, consistent"),
        ("controller.rbf.grid", 3000, "integer in [2, 30]"),
        ("plant.friction.model", "coulomb", "must be one of lugre, none"),
        ("period", 0, "must be positive"),
        ("nope.x", 1, "unknown key 'nope.x'"),
        ("plant", 1, "is a section"),
    ],
)
def test_bad_keys_refused(key, value, needle):
    with pytest.raises(InputError, match=None) as exc:
        paper_scenario("bsmc").set(key, value)
    assert needle in str(exc.value), str(exc.value)


def test_a_change_carries_its_provenance():
    sc = paper_scenario("bsmc").set("controller.varsigma", 3)
    assert [p.value for p in sc.controller.varsigma] == [3.0, 3.0]
    assert sc.controller.varsigma[0].source == "choice: user (--set controller.varsigma)"
    assert sc.controller.c[0].source.startswith("reading: gains of Section 4"), "untouched keys keep theirs"
    assert sc.initial.dq[0].source.startswith("reading:"), "q'(0) carries a provenance"
    assert sc.plant.disturbance.constant[0].source.startswith("reading:"), "F_d carries a provenance"


def test_readme_documents_every_key_from_the_object():
    text = README.read_text(encoding="utf-8")
    assert keys_markdown() in text, (
        "README's 'Scenario keys' section is not the generated table (scorbot scenario --keys)"
    )


def test_link_mass_equals_an_edited_urdf(tmp_path):
    """robot.link_mass.forearm = 4.0 gives the same M, G as the URDF with the mass edited (reference:
    Pinocchio on the edited file)."""
    sc = paper_scenario("pd").set("robot.link_mass.forearm", 4.0)
    robot = load_robot(sc)
    base = load_robot(paper_scenario("pd"))
    text = base.urdf_path.read_text(encoding="utf-8").replace('<mass value="3.59"/>', '<mass value="4.0"/>')
    assert text != base.urdf_path.read_text(encoding="utf-8")
    (tmp_path / "edited.urdf").write_text(text, encoding="utf-8")
    ref = pin.buildModelFromUrdf(str(tmp_path / "edited.urdf"))
    for q in (np.array([0.3, -0.7]), np.array([-0.2, 1.1])):
        assert_allclose(
            pin.crba(robot.model, robot.model.createData(), q), pin.crba(ref, ref.createData(), q), atol=1e-12
        )
        assert_allclose(
            pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q),
            pin.computeGeneralizedGravity(ref, ref.createData(), q),
            atol=1e-12,
        )
    with pytest.raises(InputError, match="no link 'nope'"):
        load_robot(paper_scenario("pd").set("robot.link_mass.nope", 1.0))


def test_gravity_zero_and_disturbance_reach_the_plant():
    b = build(paper_scenario("pd").with_changes(["plant.gravity=0", "plant.disturbance.constant=[1.5,-2]"]))
    m = b.robot.model
    assert_allclose(pin.computeGeneralizedGravity(m, m.createData(), np.array([0.3, 0.2])), 0.0, atol=1e-15)
    assert_allclose(b.disturbance(0.37), [1.5, -2.0], rtol=0, atol=0)
    rec = run(b.scenario.set("duration", 0.01))
    assert_allclose(rec.tau_dist, np.tile([1.5, -2.0], (10, 1)), rtol=0, atol=0, err_msg="F_d recorded as held")


def test_duration_not_a_multiple_of_the_period_is_refused():
    with pytest.raises(InputError, match="not a whole number of sample periods"):
        run(paper_scenario("pd").with_changes(["duration=1", "period=0.4"]))


def test_foreign_robot_gets_no_friction_by_default(pendulum):
    sc = paper_scenario("pd", urdf=pendulum.urdf_path)
    assert sc.plant.friction.model.value == "none"
    assert "belongs to the Scorbot" in sc.plant.friction.model.source


@pytest.mark.parametrize(
    "name,changes",
    [
        ("smc", []),
        ("ftsmc", []),
        ("bsmc", []),
        ("bsmc", ["controller.reading=consistent"]),
        ("logblf", []),
    ],
)
def test_cli_rerun_from_the_record_is_identical(tmp_path, name, changes):
    """scorbot simulate --scenario <(scorbot inspect RUN --scenario --json) reproduces RUN exactly."""
    first = tmp_path / "first.npz"
    sets = [a for c in ["duration=0.05", *changes] for a in ("--set", c)]
    res = cli("simulate", "--controller", name, *sets, "--out", str(first), "--json")
    assert res.returncode == 0, res.stderr
    res = cli("inspect", str(first), "--scenario", "--json")
    assert res.returncode == 0, res.stderr
    (tmp_path / "sc.json").write_text(res.stdout)
    second = tmp_path / "second.npz"
    res = cli("simulate", "--scenario", str(tmp_path / "sc.json"), "--out", str(second), "--json")
    assert res.returncode == 0, res.stderr
    a, b = load_record(first), load_record(second)
    for key in ARRAYS:
        assert_array_equal(getattr(a, key), getattr(b, key), err_msg=f"{name}: {key} differs on rerun")
    assert a.signals.keys() == b.signals.keys()
    for key in a.signals:
        assert_array_equal(a.signals[key], b.signals[key], err_msg=f"{name}: signal {key} differs on rerun")
    assert a.meta["scenario"] == b.meta["scenario"]


def test_smc_forms_differ_and_say_which_ran(tmp_path):
    recs = {}
    for form in ("printed", "consistent"):
        out = tmp_path / f"{form}.npz"
        res = cli("simulate", "--controller", "smc", "--reading", form, "--duration", "0.05", "--out", str(out))
        assert res.returncode == 0, res.stderr
        recs[form] = load_record(out)
        assert recs[form].meta["controller"]["form"] == form
        assert recs[form].meta["scenario"]["controller"]["form"]["value"] == form
    du = np.abs(recs["printed"].u - recs["consistent"].u).max()
    assert du > 1e-3, f"the two forms gave the same torques (max |du| = {du:g} N m)"


@pytest.mark.parametrize(
    "args,needle",
    [
        (["simulate", "--controller", "pd", "--varsigma", "3"], "unknown key 'controller.varsigma'"),
        (["simulate", "--controller", "pd", "--reading", "printed"], "pd has a single form"),
        (["simulate", "--controller", "ftsmc", "--set", "controller.eta_s=0.1"], "unknown key 'controller.eta_s'"),
        (["scenario", "--set", "initial.q=[1,2,3]"], "initial.q: 3 values for an arm of 2 joints"),
        (["scenario", "--set", "novalue"], "KEY=VALUE"),
    ],
)
def test_cli_refuses_what_a_law_does_not_take(args, needle):
    res = cli(*args)
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], res.stderr


def test_cli_scenario_json_is_what_simulate_reads(tmp_path):
    res = cli("scenario", "--controller", "smc", "--set", "controller.varsigma=0.1", "--json")
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["controller"]["varsigma"]["value"] == [0.1, 0.1]
    assert Scenario.from_dict(d) == paper_scenario("smc").set("controller.varsigma", 0.1)


def test_simulate_refuses_a_prismatic_joint(tmp_path, scorbot):
    """The simulator writes rad and N m: a prismatic elbow is refused with one line, not run."""
    text = scorbot.urdf_path.read_text(encoding="utf-8").replace(
        '<joint name="elbow" type="revolute">', '<joint name="elbow" type="prismatic">'
    )
    assert 'type="prismatic"' in text
    (tmp_path / "p.urdf").write_text(text, encoding="utf-8")
    res = cli(
        "simulate",
        "--controller",
        "pd",
        "--urdf",
        str(tmp_path / "p.urdf"),
        "--duration",
        "0.01",
        "--out",
        str(tmp_path / "r.npz"),
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "prismatic" in lines[0], res.stderr
    assert not (tmp_path / "r.npz").exists()


@pytest.mark.parametrize("name", ["bsmc", "smc", "logblf", "pd"])
def test_kernel_engine_record_equals_the_reference_path(name):
    """run(scenario, engine="kernels") gives the record of the Pinocchio path: the same arrays to
    1e-12 rad (states) and the same signals, and a record that saves and loads."""
    sc = paper_scenario(name).with_changes(["duration=1", "robot.link_mass.forearm=4.0"])
    a, b = run(sc), run(sc, engine="kernels")
    assert a.steps == b.steps and a.complete == b.complete
    for key in ("q", "dq", "z"):
        assert_allclose(b.__dict__[key], a.__dict__[key], rtol=0, atol=1e-12, err_msg=key)
    assert_allclose(b.u, a.u, rtol=1e-9, atol=1e-9, err_msg="u [N m]")
    for key in ("t", "q_des", "dq_des", "ddq_des", "tau_dist"):
        assert_allclose(b.__dict__[key], a.__dict__[key], rtol=1e-14, atol=1e-15, err_msg=key)
    assert set(a.signals) == set(b.signals)
    for key in set(a.signals) & {"e", "xi", "rho"}:  # from the states and the funnel: to the states' 1e-12 rad
        assert_allclose(b.signals[key], a.signals[key], rtol=0, atol=1e-11, err_msg=key)
    assert b.meta["scenario"] == a.meta["scenario"]


def test_scenario_file_units_of_period_and_duration_are_checked(tmp_path):
    d = paper_scenario("pd").to_dict()
    d["duration"] = {"value": 20, "unit": "ms", "source": "x"}
    (tmp_path / "s.json").write_text(json.dumps(d))
    res = cli("simulate", "--scenario", str(tmp_path / "s.json"), "--out", str(tmp_path / "r.npz"))
    assert res.returncode == 2 and "unit 'ms'" in res.stderr, res.stderr


@pytest.mark.parametrize(
    "sets,needle",
    [
        (["plant.friction.scale=1e6"], "above the cap of 1000"),
        (["robot.link_mass.forearm=1e-12"], "above the cap of 1000"),
        (["robot.link_mass.forearm=0"], "robot.link_mass.forearm must be positive"),
    ],
)
def test_a_plant_too_stiff_for_the_period_is_refused_not_run_forever(sets, needle, tmp_path):
    args = [a for s in sets for a in ("--set", s)]
    for engine in ("pinocchio", "kernels"):
        res = cli("simulate", *args, "--duration", "0.01", "--engine", engine, "--out", str(tmp_path / "r.npz"))
        assert res.returncode == 2, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1 and needle in res.stderr, res.stderr


def test_kernel_engine_keeps_the_step_cap(tmp_path):
    res = cli("simulate", "--engine", "kernels", "--set", "period=1e-9", "--set", "duration=0.1")
    assert res.returncode == 2 and "limit of 5e+07 steps" in res.stderr, res.stderr


def test_funnel_pickles_and_copies_with_its_read_only_caches():
    """Dask sends scenarios to workers by pickle: the funnel's caches are rebuilt read-only there,
    and rho, rho', rho'' equal the original's."""
    import copy
    import pickle

    f = paper_scenario("bsmc").with_changes(["funnel.alpha=[2,5]"]).funnel
    t = np.linspace(0.0, 1.0, 7)
    for g in (pickle.loads(pickle.dumps(f)), copy.deepcopy(f)):
        assert g == f
        assert not any(x.flags.writeable for x in g.arrays()), "the cached arrays stay read-only"
        for x, y in zip(g(t), f(t), strict=True):
            assert_array_equal(x, y)


def test_an_overflowing_disturbance_phase_stops_both_engines_alike():
    """A zero-amplitude sine whose phase 2 pi f t overflows gives 0 sin(inf) = NaN on the reference
    path; the kernels, which skip a zero-amplitude sine, do not skip it then: the same stop."""
    sc = paper_scenario("bsmc").with_changes(
        ["duration=0.05", "plant.disturbance.frequency=[1e308,1]", "plant.disturbance.amplitude=[0,0.5]"]
    )
    a, b = run(sc), run(sc, engine="kernels")
    assert not a.complete and not b.complete, "a NaN disturbance ends the run"
    assert a.steps == b.steps, f"stop steps {a.steps} vs {b.steps}"


@pytest.mark.parametrize(
    "name,changes,needle",
    [
        ("bsmc", ["initial.q=[0.3,0.05]"], "the start is outside the funnel: |e_1(0)| / rho_1(0) = 1.5 >= 1"),
        ("logblf", ["initial.q=[0.3,0.05]"], "the start is outside the funnel: |e_1(0)| / rho_1(0) = 1.5 >= 1"),
        ("bsmc", ["duration=1", "period=0.4"], "sample period"),
        ("bsmc", ["duration=0.0005"], "sample period"),
    ],
)
def test_both_engines_refuse_bad_input_in_the_same_words(name, changes, needle):
    """A start outside the funnel or a bad duration is refused (InputError, exit 2 on the command
    line) on both engines with the same message; the kernels do not run it into a record stopped
    at step 0."""
    sc = paper_scenario(name).with_changes(changes)
    msgs = []
    for engine in ("pinocchio", "kernels"):
        with pytest.raises(InputError) as exc:
            run(sc, engine=engine)
        msgs.append(str(exc.value))
    assert msgs[0] == msgs[1] and needle in msgs[0], msgs
