"""The plant is not the controller's model: a perturbed link mass changes the plant, never the M_n a
law derives (the nominal robot's M_ii(q = 0), against Pinocchio's CRBA of the bundled URDF)."""

import subprocess
import sys

import numpy as np
import pinocchio as pin

from toolkit import load_model

CLI = [sys.executable, "-m", "toolkit.cli"]


def test_a_heavier_forearm_leaves_the_controllers_M_n_nominal(tmp_path):
    nominal = load_model(geometry=False).model
    want = np.diag(pin.crba(nominal, nominal.createData(), pin.neutral(nominal)))
    res = subprocess.run(
        [*CLI, "simulate", "--set", "robot.link_mass.forearm=5.0", "--duration", "0.05", "--out",
         str(tmp_path / "a.npz"), "--json"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    from toolkit.record import load_record

    rec = load_record(tmp_path / "a.npz")
    got = rec.meta["controller"]["parameters"]["M_n"]["value"]
    np.testing.assert_allclose(got, want, rtol=1e-12, err_msg="M_n is the nominal robot's M_ii(0) [kg m^2]")
    assert rec.meta["scenario"]["robot"]["link_mass"]["forearm"]["value"] == 5.0, "the plant carries 5 kg"
    # and the run is not the nominal one: the plant's dynamics changed
    base = subprocess.run(
        [*CLI, "simulate", "--duration", "0.05", "--out", str(tmp_path / "b.npz")], capture_output=True, text=True
    )
    assert base.returncode == 0, base.stderr
    assert np.abs(load_record(tmp_path / "b.npz").q - rec.q).max() > 1e-9, "the heavier forearm moves differently"


def test_the_controllers_model_has_the_scenarios_gravity_whatever_ran_before():
    """The batch inputs cache the robot of a scenario: a zero-gravity run before must not leave the
    next run's controller (here the known model's inverse dynamics) without gravity (the same torques
    as with fresh caches, bit for bit)."""
    import toolkit.study_engine as se
    from toolkit.runner import run
    from toolkit.scenario import paper_scenario

    run(paper_scenario("bsmc").with_changes(["plant.gravity=0", "duration=0.05"]))
    sc = paper_scenario("known_model").with_changes(["plant.friction.model=none", "duration=0.2"])
    after = run(sc)
    se._structures.clear()
    se._bases.clear()
    fresh = run(sc)
    np.testing.assert_array_equal(after.u, fresh.u, err_msg="the controller's model kept another run's gravity")
