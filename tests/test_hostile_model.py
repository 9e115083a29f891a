"""Hostile and unusual URDFs against the real ``scorbot`` command (model loading).

Every refused case runs ``python -m toolkit.cli`` in a subprocess and checks: exit status 2,
stderr exactly one line naming the problem (the link, joint, attribute or cap), no
traceback, and nothing left behind (the working folder stays empty, the input folder
unchanged). Every valid-but-unusual case must load with exit 0 and an empty stderr, and
its numbers are compared with Pinocchio's own reading of the same XML.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from inprocess import scorbot_here
from numpy.testing import assert_allclose

from toolkit import ModelStructureError, UrdfError, bundled_urdf, load_model
from toolkit.urdf_checks import MAX_BYTES, MAX_LINKS

XML = bundled_urdf().read_text()
DYN = ("dynamics", "--q", "0.3", "-0.2", "--dq", "1", "2")
MEMORY_CAP = 3 * 2**30  # address-space limit of a child run on a size cap [bytes]


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def run_cli(args, cwd: Path, timeout=120, limit_memory=False):
    """``scorbot ARGS``: in this process (tests/inprocess.py), or in a process of its own under a
    memory limit."""
    if not limit_memory:
        return scorbot_here(args, cwd=cwd)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent.parent))
    return subprocess.run(
        [sys.executable, "-m", "toolkit.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env=env,
        preexec_fn=_limit_memory if limit_memory else None,
    )


def refused(tmp_path: Path, text: str | bytes, needles, args=DYN, name="m.urdf", **kw):
    """Write the URDF, run the command on it, check the one-line refusal; return the line."""
    src = tmp_path / "in"
    src.mkdir(exist_ok=True)
    p = src / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    before = sorted(os.listdir(src))
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    res = run_cli([*args, "--urdf", str(p)], cwd=work, **kw)
    assert res.returncode == 2, f"exit {res.returncode}; stderr: {res.stderr[-2000:]}"
    lines = res.stderr.splitlines()
    assert len(lines) == 1, f"expected exactly one stderr line, got {len(lines)}: {res.stderr[-2000:]}"
    assert "Traceback" not in res.stderr
    for needle in [needles] if isinstance(needles, str) else needles:
        assert needle in lines[0], f"{needle!r} not in: {lines[0]}"
    assert res.stdout == "", f"stdout not empty: {res.stdout[:500]}"
    assert os.listdir(work) == [], f"left behind in the working folder: {os.listdir(work)}"
    assert sorted(os.listdir(src)) == before, "the input folder changed"
    return lines[0]


def loads(tmp_path: Path, text: str | bytes, args=DYN, name="m.urdf") -> dict:
    """Write the URDF, run the command with --json; exit 0, empty stderr; return the JSON."""
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    res = run_cli([*args, "--urdf", str(p), "--json"], cwd=tmp_path)
    assert res.returncode == 0, f"exit {res.returncode}; stderr: {res.stderr[-2000:]}"
    assert res.stderr == "", f"stderr not empty: {res.stderr[-2000:]}"
    return json.loads(res.stdout)


def sub(old: str, new: str, text: str = XML, count: int = 1) -> str:
    assert text.count(old) == count, f"{old!r} occurs {text.count(old)} times, expected {count}"
    return text.replace(old, new)


# -- numbers urdfdom would drop: refused, naming the link -----------------------------------


@pytest.mark.parametrize("mass", [" 12.1 ", "1_2.1", "12.1\t", "nan", "inf", "0x10", "12,1", "abc"])
def test_mass_urdfdom_cannot_parse_refused(tmp_path, mass):
    # reference: Pinocchio itself drops the inertial for these (mass 0 where the XML says 12.1)
    model = pin.buildModelFromXML(sub('<mass value="12.1"/>', f'<mass value="{mass}"/>'))
    assert model.inertias[1].mass == 0.0, "urdfdom's behaviour changed: it no longer drops this inertial"
    refused(tmp_path, sub('<mass value="12.1"/>', f'<mass value="{mass}"/>'), ["upper_arm", "mass", "refused"])


def test_inertial_origin_nan_refused(tmp_path):
    xml = sub('<origin xyz="0.3 0 0" rpy="0 0 0"/>\n      <mass', '<origin xyz="nan 0 0" rpy="0 0 0"/>\n      <mass')
    refused(tmp_path, xml, ["upper_arm", "inertial/origin", "xyz"])


@pytest.mark.parametrize("xyz", ["0.3 0", "0.3 0 0 0", "0.3,0,0", "0.3 0 nan"])
def test_vector_urdfdom_cannot_parse_refused(tmp_path, xyz):
    xml = sub('<origin xyz="0.3 0 0" rpy="0 0 0"/>\n      <mass', f'<origin xyz="{xyz}" rpy="0 0 0"/>\n      <mass')
    refused(tmp_path, xml, ["upper_arm", "three numbers"])


def test_joint_number_refused(tmp_path):
    refused(
        tmp_path,
        sub(
            'effort="150" velocity="3"/>\n  </joint>\n\n  <link name="forearm">',
            'effort="150 " velocity="3"/>\n  </joint>\n\n  <link name="forearm">',
        ),
        ["elbow", "effort"],
    )


def test_inertial_without_inertia_refused(tmp_path):
    xml = sub(
        '<mass value="3.59"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>', '<mass value="3.59"/>'
    )
    refused(tmp_path, xml, ["forearm", "no <inertia>"])


# -- physically impossible ------------------------------------------------------------------


def test_negative_mass_refused(tmp_path):
    refused(tmp_path, sub('<mass value="3.59"/>', '<mass value="-3.59"/>'), ["forearm", "negative mass"])


@pytest.mark.parametrize(
    "inertia,needle",
    [
        ('ixx="-0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"', "is negative"),
        ('ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.3"', "triangle inequality"),
        ('ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.2"', "is negative"),
    ],
)
def test_impossible_inertia_refused(tmp_path, inertia, needle):
    xml = sub(
        '<mass value="3.59"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
        f'<mass value="3.59"/>\n      <inertia {inertia}/>',
    )
    # reference: Pinocchio loads it and M11 goes wrong (negative for a large enough defect)
    assert pin.buildModelFromXML(xml).nq == 2
    refused(tmp_path, xml, ["forearm", "physically impossible", needle])


def test_zero_axis_refused(tmp_path):
    xml = sub('<axis xyz="0 -1 0"/>\n    <limit lower="-2.2689', '<axis xyz="0 0 0"/>\n    <limit lower="-2.2689')
    refused(tmp_path, xml, ["elbow", "zero-length axis"])


def test_inverted_limits_refused(tmp_path):
    xml = sub(
        '<limit lower="-2.2689280275926285" upper="2.2689280275926285"',
        '<limit lower="2.2689280275926285" upper="-2.2689280275926285"',
    )
    refused(tmp_path, xml, ["elbow", "inverted limits"])


# -- structure first: a 6-DoF arm is told it is not a 2-DoF chain -----------------------------


def _chain(n_moving: int, n_fixed: int = 0, bad_mass: str | None = None) -> str:
    parts = ['<robot name="chain"><link name="l0"/>']
    for i in range(1, n_moving + n_fixed + 1):
        moving = i <= n_moving
        kind = "revolute" if moving else "fixed"
        limit = '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>' if moving else ""
        mass = bad_mass if (bad_mass and i == 1) else "1"
        inertial = (
            f'<inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
            if moving
            else ""
        )
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0.2 0 0"/>{limit}</joint><link name="l{i}">{inertial}</link>'
        )
    parts.append("</robot>")
    return "\n".join(parts)


_SIM = ("simulate", "--duration", "0.01")


@pytest.mark.parametrize("cmd", [DYN, ("model", "--states", "10"), _SIM])
def test_six_dof_arm_with_bad_mass_is_told_its_mass(tmp_path, cmd):
    """The model commands and the simulation serve a 6-joint chain: its negative mass is what they refuse."""
    refused(tmp_path, _chain(6, bad_mass="-1"), ["negative mass"], args=cmd)


@pytest.mark.parametrize("cmd", [DYN, ("model", "--states", "10"), _SIM])
def test_structure_is_said_before_a_bad_mass(tmp_path, cmd):
    """13 joints: the structure (above the cap of 12 joints), not the mass."""
    refused(tmp_path, _chain(13, bad_mass="-1"), ["cap of 12"], args=cmd)


def test_prismatic_refused_for_units(tmp_path):
    xml = sub('<joint name="elbow" type="revolute">', '<joint name="elbow" type="prismatic">')
    refused(tmp_path, xml, ["elbow", "prismatic", "not revolute"])


@pytest.mark.parametrize(
    "old,new,needle",
    [
        ('<child link="forearm"/>', '<child link="nowhere"/>', "not defined"),
        ('<link name="wrist">', '<link name="forearm">', "defined twice"),
        ('<joint name="wrist_fixed" type="fixed">', '<joint name="wrist_fixed" type="hinge">', "unknown type"),
        ('<parent link="forearm"/>', '<parent link="wrist"/>', "root"),
    ],
)
def test_broken_tree_refused(tmp_path, old, new, needle):
    refused(tmp_path, sub(old, new), needle)


def test_urdfdom_error_is_one_line(tmp_path):
    # a revolute joint without <limit>: urdfdom refuses it and prints 2-4 lines on fd 2
    xml = sub(
        '<limit lower="-2.2689280275926285" upper="2.2689280275926285" effort="150" velocity="3"/>\n  </joint>\n\n'
        '  <link name="forearm">',
        '</joint>\n\n  <link name="forearm">',
    )
    refused(tmp_path, xml, ["Pinocchio cannot build", "limit"])


# -- size caps: refused before Pinocchio sees the file, in bounded time and memory --------------


def test_5000_fixed_links_refused_bounded(tmp_path):
    xml = _chain(2, n_fixed=4998)
    assert len(xml) < MAX_BYTES
    t0 = time.monotonic()
    refused(tmp_path, xml, ["5001 links", f"cap of {MAX_LINKS} links"], timeout=60, limit_memory=True)
    assert time.monotonic() - t0 < 60


def test_byte_cap_refused_bounded(tmp_path):
    pad = "<!--" + "x" * (MAX_BYTES + 10) + "-->"
    xml = sub("<robot name=", pad + "\n<robot name=")
    t0 = time.monotonic()
    refused(tmp_path, xml, ["bytes", f"cap of {MAX_BYTES} bytes"], timeout=60, limit_memory=True)
    assert time.monotonic() - t0 < 60


# -- DTDs, entities, XInclude: refused in every encoding -------------------------------------------


BODY = XML.split("?>", 1)[1]


@pytest.mark.parametrize(
    "decl,body",
    [
        (
            '<!DOCTYPE robot [<!ENTITY secret SYSTEM "file:///etc/hostname">]>',
            sub('name="scorbot_er2_2dof"', 'name="&secret;"', BODY),
        ),
        ('<!DOCTYPE robot [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;">]>', BODY),
        ('<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd">', BODY),
        ('<!DOCTYPE robot [<!ENTITY % p SYSTEM "file:///etc/hostname"> %p;]>', BODY),
        ("", sub('name="scorbot_er2_2dof"', 'name="&undeclared;"', BODY)),
    ],
)
@pytest.mark.parametrize("encoding", ["utf-8", "utf-16", "utf-16-be", "utf-32"])
def test_dtd_and_entities_refused_in_every_encoding(tmp_path, decl, body, encoding):
    text = f'<?xml version="1.0" encoding="{encoding}"?>\n{decl}{body}'
    refused(tmp_path, text.encode(encoding), "refused")


def test_xinclude_refused(tmp_path):
    (tmp_path / "part.xml").write_text("<link name='x'/>")
    xml = sub(
        '<robot name="scorbot_er2_2dof">',
        '<robot name="scorbot_er2_2dof" xmlns:xi="http://www.w3.org/2001/XInclude"><xi:include href="../part.xml"/>',
    )
    refused(tmp_path, xml, "XInclude")


# -- valid but unusual: must load, numbers equal to Pinocchio's own reading -----------------------


def _reference_M(xml: str, q) -> np.ndarray:
    m = pin.buildModelFromXML(xml)
    return pin.crba(m, m.createData(), np.asarray(q, dtype=float))


def test_massless_tip_link_loads(tmp_path):
    xml = sub(
        '<link name="wrist">',
        '<link name="wrist">\n    <inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>',
    )
    out = loads(tmp_path, xml)
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg="M with a massless tip [kg m^2]")


@pytest.mark.parametrize(
    "extra",
    [
        "<!-- an example: <!DOCTYPE robot [<!ENTITY x 'y'>]> is refused -->",
        "<material name='note'><![CDATA[<!DOCTYPE robot [<!ENTITY x 'y'>]> &x;]]></material>",
    ],
)
def test_doctype_text_in_comment_or_cdata_loads(tmp_path, extra):
    out = loads(tmp_path, sub('<robot name="scorbot_er2_2dof">', '<robot name="scorbot_er2_2dof">\n' + extra))
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg="M [kg m^2]")


def test_default_namespace_loads(tmp_path):
    xml = sub('<robot name="scorbot_er2_2dof">', '<robot name="scorbot_er2_2dof" xmlns="http://www.ros.org">')
    out = loads(tmp_path, xml)
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg="M, default namespace")
    assert_allclose(out["M"], out["closed_form"]["M"], rtol=1e-12, err_msg="M vs eq. 40-equivalent closed form")


@pytest.mark.parametrize("encoding", ["utf-16", "utf-32"])
def test_other_encodings_load(tmp_path, encoding):
    text = f'<?xml version="1.0" encoding="{encoding}"?>\n{BODY}'
    out = loads(tmp_path, text.encode(encoding))
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg=f"M, {encoding}")


def test_whitespace_normalised_attribute_loads(tmp_path):
    """XML normalises a tab or newline inside an attribute to a space (lxml does, tinyxml2
    does not): the text handed to Pinocchio carries the normalised value, so the inertial
    is kept, with the value the XML means."""
    xml = sub('<origin xyz="0.3 0 0" rpy="0 0 0"/>\n      <mass', '<origin xyz="0.3\t0\n0" rpy="0 0 0"/>\n      <mass')
    out = loads(tmp_path, xml)
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg="M, tab/newline in xyz [kg m^2]")


def test_strict_but_valid_numbers_load(tmp_path):
    xml = sub('<mass value="12.1"/>', '<mass value="+1.21E+1"/>')
    xml = sub(
        '<origin xyz="0.3 0 0" rpy="0 0 0"/>\n      <mass',
        '<origin xyz="  .3   0  0. " rpy="0 0 0"/>\n      <mass',
        xml,
    )
    out = loads(tmp_path, xml)
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg="M, unusual number forms")


def test_model_tip_option(tmp_path):
    out = loads(tmp_path, XML, args=("model", "--states", "50", "--tip", "forearm"))
    assert out["tip_frame"] == "forearm"
    row = [r for r in out["consistency"]["rows"] if r["quantity"] == "tip position (Pinocchio)"][0]
    assert row["max_abs"] <= 1e-12, f"tip (forearm origin) vs closed form: {row['max_abs']} m"
    derived = loads(tmp_path, XML, args=("model", "--states", "50"))
    assert derived["tip_frame"] == "wrist", "derived tip of the Scorbot: its wrist link"


def test_model_tip_missing_refused(tmp_path):
    refused(tmp_path, XML, ["no frame named 'hand'"], args=("model", "--states", "10", "--tip", "hand"))


def test_non_planar_2r_dynamics_says_closed_form_not_applicable(tmp_path):
    xml = sub('<axis xyz="0 -1 0"/>\n    <limit lower="-2.2689', '<axis xyz="0 0 1"/>\n    <limit lower="-2.2689')
    out = loads(tmp_path, xml)
    assert out["closed_form"]["kind"] == "not applicable" and "not parallel" in out["closed_form"]["reason"]
    assert_allclose(out["M"], _reference_M(xml, [0.3, -0.2]), rtol=1e-14, err_msg="M, non-planar 2R [kg m^2]")
    model = loads(tmp_path, xml, args=("model", "--states", "200"))
    rows = model["consistency"]["rows"]
    assert model["consistency"]["closed_form"].startswith("not applicable")
    assert {r["quantity"] for r in rows} >= {"M (CRBA)", "ABA", "RNEA", "dM/dt"}
    for r in rows:
        assert r["max_rel"] is not None and r["max_rel"] < 1e-10, f"{r['quantity']} vs {r['reference']}: {r}"


# -- meshes: ROS package layout, looked up inside the package root only ---------------------------


STL = (
    "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n"
)


def _package(tmp_path: Path, mesh_name: str, with_package_xml=True) -> Path:
    pkg = tmp_path / "my_arm"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    (pkg / "meshes" / "box.stl").write_text(STL)
    if with_package_xml:
        (pkg / "package.xml").write_text("<package><name>my_arm</name></package>")
    p = pkg / "urdf" / "arm.urdf"
    p.write_text(
        sub(
            '<geometry><box size="0.05 0.06 0.06"/></geometry>',
            f'<geometry><mesh filename="{mesh_name}"/></geometry>',
        )
    )
    return p


@pytest.mark.parametrize("with_package_xml", [True, False])
@pytest.mark.parametrize(
    "name",
    [
        "package://my_arm/meshes/box.stl",
        "../meshes/box.stl",
        "package://example-robot-data/robots/my_arm/meshes/box.stl",
    ],
)
def test_package_meshes_found(tmp_path, name, with_package_xml):
    p = _package(tmp_path, name, with_package_xml)
    robot = load_model(p, geometry=True)
    want = str((tmp_path / "my_arm" / "meshes" / "box.stl").resolve())
    files = [g.meshPath for g in robot.visual_model.geometryObjects if g.meshPath.endswith(".stl")]
    assert files == [want], f"mesh paths {files}, expected [{want}]"


def test_mesh_outside_package_refused(tmp_path):
    (tmp_path / "secret.stl").write_text(STL)
    p = _package(tmp_path, "package://my_arm/../../secret.stl")
    with pytest.raises(UrdfError, match="not found inside the model folder"):
        load_model(p, geometry=True)
    p.write_text(p.read_text().replace("package://my_arm/../../secret.stl", "../../secret.stl"))
    with pytest.raises(UrdfError, match="not found inside the model folder"):
        load_model(p, geometry=True)


def test_mesh_symlink_out_of_package_refused(tmp_path):
    (tmp_path / "secret.stl").write_text(STL)
    p = _package(tmp_path, "package://my_arm/meshes/link.stl")
    (tmp_path / "my_arm" / "meshes" / "link.stl").symlink_to(tmp_path / "secret.stl")
    with pytest.raises(UrdfError, match="not found inside the model folder"):
        load_model(p, geometry=True)


def test_structure_checked_before_masses_in_process(tmp_path):
    p = tmp_path / "six.urdf"
    p.write_text(_chain(6, bad_mass="-1"))
    with pytest.raises(ModelStructureError, match="not a 2-DoF chain"):
        load_model(p, dof=2)
    with pytest.raises(UrdfError, match="negative mass"):
        load_model(p)


def test_impossible_inertia_on_fixed_base_loads(tmp_path):
    """The base welded to the world never moves: its inertia enters neither M, C nor G, so a
    sloppy one (as on several example-robot-data bases) is not a reason to refuse."""
    xml = sub(
        '<link name="base_link">',
        '<link name="base_link">\n    <inertial><mass value="1"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="3e-6"/></inertial>',
    )
    out = loads(tmp_path, xml)
    assert_allclose(out["M"], _reference_M(XML, [0.3, -0.2]), rtol=1e-14, err_msg="M with a sloppy fixed base")


def test_unreadable_mesh_is_one_error_and_silent(tmp_path, capfd):
    """assimp's own complaint about a broken mesh never reaches fd 2; the error says what failed."""
    p = _package(tmp_path, "package://my_arm/meshes/box.stl")
    (tmp_path / "my_arm" / "meshes" / "box.stl").write_bytes(b"\x00garbage, not a mesh\x00" * 3)
    try:
        load_model(p, geometry=True)
    except UrdfError as exc:
        assert "\n" not in str(exc) and "geometry" in str(exc), str(exc)
    else:
        pytest.fail("a broken mesh loaded")
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == "", f"printed: {captured.err!r} {captured.out!r}"


def test_urdfdom_messages_silent_in_process(tmp_path, capfd):
    """urdfdom prints its complaint about a revolute joint without <limit> on fd 2 (checked
    on raw Pinocchio in a child process); through load_model nothing reaches fd 1 or 2, and
    the one-line error carries urdfdom's words."""
    xml = sub(
        '<limit lower="-2.2689280275926285" upper="2.2689280275926285" effort="150" velocity="3"/>\n  </joint>\n\n'
        '  <link name="forearm">',
        '</joint>\n\n  <link name="forearm">',
    )
    p = tmp_path / "nolimit.urdf"
    p.write_text(xml)
    raw = subprocess.run(
        [
            sys.executable,
            "-c",
            "import sys, pinocchio as pin\ntry: pin.buildModelFromUrdf(sys.argv[1])\nexcept Exception: pass",
            str(p),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert len(raw.stderr.splitlines()) >= 2, f"reference: urdfdom should print here, got {raw.stderr!r}"
    with pytest.raises(UrdfError, match="limit") as err:
        load_model(p, geometry=False)
    assert "\n" not in str(err.value)
    captured = capfd.readouterr()
    assert captured.err == "" and captured.out == "", f"printed: {captured.err!r} {captured.out!r}"


def test_coupling_on_non_planar_2r(tmp_path):
    """A non-planar 2R arm: coupling runs on Pinocchio (no closed form), its sweep (which needs the
    planar closed form) is refused with one line."""
    xml = sub('<axis xyz="0 -1 0"/>\n    <limit lower="-2.2689', '<axis xyz="0 0 1"/>\n    <limit lower="-2.2689')
    refused(tmp_path, xml, ["--sweep runs on the planar 2R closed form", "not parallel"], args=("coupling", "--sweep"))
    out = loads(tmp_path, xml, args=("coupling", "--bound-samples", "50"))
    assert out["dynamics"] == "Pinocchio" and len(out["joints"]) == 2
