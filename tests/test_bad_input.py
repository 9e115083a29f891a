"""Bad input: one clear error (UrdfError / ModelStructureError / InputError), exit status 2
from the CLI, never a traceback; DOCTYPEs and entities are never expanded."""

import json

import numpy as np
import pytest
from inprocess import scorbot_here

from toolkit import InputError, ModelStructureError, UrdfError, load_model
from toolkit.closed_form import planar2r_from_model
from toolkit.dynamics import Dynamics


def scorbot_cli(*args, cwd=None):
    return scorbot_here(args, cwd=cwd)  # in this process: tests/inprocess.py


def assert_one_line_exit2(res, needle):
    assert res.returncode == 2, f"exit {res.returncode}, stderr: {res.stderr}"
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected one error line, got: {res.stderr}"
    assert "Traceback" not in res.stderr
    assert needle in lines[0], f"'{needle}' not in: {lines[0]}"


@pytest.fixture()
def scorbot_xml(scorbot):
    return scorbot.urdf_path.read_text()


def test_missing_file(tmp_path):
    with pytest.raises(UrdfError, match="not found"):
        load_model(tmp_path / "nope.urdf")
    assert_one_line_exit2(scorbot_cli("model", "--urdf", str(tmp_path / "nope.urdf")), "not found")


def test_malformed(tmp_path):
    p = tmp_path / "bad.urdf"
    p.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(UrdfError, match="malformed"):
        load_model(p)
    assert_one_line_exit2(scorbot_cli("dynamics", "--urdf", str(p), "--q", "0", "0", "--dq", "0", "0"), "malformed")


def test_not_a_robot(tmp_path):
    p = tmp_path / "x.urdf"
    p.write_text("<html/>")
    with pytest.raises(UrdfError, match="expected <robot>"):
        load_model(p)


@pytest.mark.parametrize(
    "decl",
    [
        '<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/hostname">]>',
        '<!DOCTYPE robot [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>',
        '<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd">',
    ],
)
def test_doctype_and_entities_refused(tmp_path, scorbot_xml, decl):
    body = scorbot_xml.split("?>", 1)[1].replace(
        'name="scorbot_er2_2dof"', 'name="&secret;"' if "secret" in decl else 'name="x"'
    )
    p = tmp_path / "ent.urdf"
    p.write_text('<?xml version="1.0"?>\n' + decl + body)
    with pytest.raises(UrdfError, match="DOCTYPE or entities"):
        load_model(p)
    assert_one_line_exit2(scorbot_cli("model", "--urdf", str(p)), "refused")


@pytest.mark.parametrize(
    "mass,needle", [("-3.59", "negative mass"), ("nan", "is not a number"), ("abc", "is not a number")]
)
def test_bad_mass(tmp_path, scorbot_xml, mass, needle):
    p = tmp_path / "m.urdf"
    p.write_text(scorbot_xml.replace('<mass value="3.59"/>', f'<mass value="{mass}"/>'))
    with pytest.raises(UrdfError, match=needle):
        load_model(p)
    assert_one_line_exit2(scorbot_cli("dynamics", "--urdf", str(p), "--q", "0", "0", "--dq", "0", "0"), "mass")


def test_zero_mass_is_massless(tmp_path, scorbot_xml, scorbot):
    """Mass 0 is valid URDF (a massless link): it loads, and M equals that of a model whose
    forearm has no inertial at all (Pinocchio on the edited XML as the reference)."""
    p = tmp_path / "m0.urdf"
    p.write_text(scorbot_xml.replace('<mass value="3.59"/>', '<mass value="0"/>'))
    robot = load_model(p)
    assert robot.model.inertias[2].mass == 0.0
    q = np.array([0.3, -0.2])
    M = Dynamics(robot).mass_matrix(q)
    np.testing.assert_allclose(M[0, 0], 12.1 * 0.3**2, rtol=1e-14, err_msg="M11 with a massless forearm [kg m^2]")
    np.testing.assert_allclose(M[1, 1], 0.0, atol=1e-15, err_msg="M22 with a massless forearm [kg m^2]")


def test_mesh_outside_model_folder_refused(tmp_path, scorbot_xml):
    outside = tmp_path / "outside.stl"
    outside.write_text("solid x\nendsolid x\n")
    sub = tmp_path / "model"
    sub.mkdir()
    p = sub / "mesh.urdf"
    p.write_text(
        scorbot_xml.replace(
            '<geometry><box size="0.05 0.06 0.06"/></geometry>',
            '<geometry><mesh filename="../outside.stl"/></geometry>',
        )
    )
    with pytest.raises(UrdfError, match="not found inside the model folder"):
        load_model(p)


def test_not_planar_2r(tmp_path, scorbot_xml):
    prismatic = scorbot_xml.replace('<joint name="elbow" type="revolute">', '<joint name="elbow" type="prismatic">')
    p = tmp_path / "p.urdf"
    p.write_text(prismatic)
    with pytest.raises(ModelStructureError, match="not revolute"):
        planar2r_from_model(load_model(p))
    assert_one_line_exit2(scorbot_cli("dynamics", "--urdf", str(p), "--q", "0", "0", "--dq", "0", "0"), "not revolute")
    skew = scorbot_xml.replace(
        '<axis xyz="0 -1 0"/>\n    <limit lower="-2.2689', '<axis xyz="1 0 0"/>\n    <limit lower="-2.2689'
    )
    p.write_text(skew)
    with pytest.raises(ModelStructureError, match="not parallel"):
        planar2r_from_model(load_model(p))
    one = scorbot_xml.replace('<joint name="elbow" type="revolute">', '<joint name="elbow" type="fixed">')
    p.write_text(one)
    # a 1-joint chain is served by the model commands: two angles for it are refused
    assert_one_line_exit2(scorbot_cli("dynamics", "--urdf", str(p), "--q", "0", "0", "--dq", "0", "0"), "--q needs 1")


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--q", "nan", "0", "--dq", "0", "0"], "finite"),
        (["--q", "0", "inf", "--dq", "0", "0"], "finite"),
        (["--q", "0", "0", "--dq", "0", "-inf"], "finite"),
        (["--q", "0", "--dq", "0", "0"], "--q needs 2 numbers (one per joint"),
        (["--q", "0", "0", "0", "--dq", "0", "0"], "--q needs 2 numbers (one per joint"),
        (["--q", "a", "0", "--dq", "0", "0"], "invalid float"),
    ],
)
def test_cli_bad_numbers(args, needle):
    assert_one_line_exit2(scorbot_cli("dynamics", *args), needle)


def test_dynamics_api_rejects_bad_shapes(dyn):
    with pytest.raises(InputError, match="shape"):
        dyn.mass_matrix(np.zeros(3))
    with pytest.raises(InputError, match="non-finite"):
        dyn.gravity(np.array([0.0, np.nan]))
    with pytest.raises(InputError, match="states"):
        dyn.coriolis(np.zeros((3, 2)), np.zeros((4, 2)))


def test_dynamics_json(tmp_path):
    res = scorbot_cli("dynamics", "--q", "0.1", "0.2", "--dq", "1", "-1", "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    for key in ("q", "dq", "M", "C", "G", "closed_form", "units"):
        assert key in out, f"missing key {key}"
    assert np.shape(out["M"]) == (2, 2) and np.shape(out["C"]) == (2, 2) and np.shape(out["G"]) == (2,)
    np.testing.assert_allclose(out["M"], out["closed_form"]["M"], rtol=1e-12, err_msg="JSON M vs closed form")
    np.testing.assert_allclose(out["G"], out["closed_form"]["G"], rtol=1e-12, err_msg="JSON G vs closed form")
    np.testing.assert_allclose(out["C"], out["closed_form"]["C_christoffel"], rtol=0, atol=1e-14, err_msg="JSON C")
    assert out["units"]["M"] == "kg m^2" and out["units"]["G"] == "N m"


def test_dynamics_other_urdf_uses_general_form(pendulum):
    res = scorbot_cli("dynamics", "--urdf", str(pendulum.urdf_path), "--q", "0.3", "-0.2", "--dq", "1", "2", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["closed_form"]["kind"] == "general planar 2R"
    ref = Dynamics(pendulum).mass_matrix(np.array([0.3, -0.2]))
    np.testing.assert_allclose(out["closed_form"]["M"], ref, rtol=1e-12, err_msg="general closed form M in JSON")
