"""Models shipped by other packages, found through their installed files."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

from .errors import UrdfError

__all__ = [
    "ERD_ARMS", "erd_relative", "example_robot_data_urdf", "example_robot_data_urdfs", "repeated_chain_urdf",
    "mujoco_urdf",
]  # fmt: skip

# Serial arms of example-robot-data the model commands serve: (name, path under robots/, joints to lock)
ERD_ARMS = (
    ("ur5", "ur_description/urdf/ur5_robot.urdf", ()),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", ()),
    ("panda", "panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")),
    ("z1", "z1_description/urdf/z1.urdf", ()),
    ("so101", "so_arm_description/urdf/so101.urdf", ()),
)


def example_robot_data_urdfs() -> list[Path]:
    """Every ``.urdf`` file of the installed example-robot-data, sorted by path."""
    try:
        files = md.distribution("example-robot-data").files or []
    except md.PackageNotFoundError:
        raise UrdfError("example-robot-data is not installed") from None
    return sorted(Path(f.locate()) for f in files if str(f).endswith(".urdf"))


def example_robot_data_urdf(name: str = "double_pendulum") -> Path:
    """Path of an URDF installed by the ``example-robot-data`` package (robot files only; its
    Python loader lives in another package, example-robot-data-loaders): ``name`` is a file name without
    ``.urdf`` (the first in path order where two packages share it) or a path under
    ``robots/``, e.g. ``ur_description/urdf/ur5_robot.urdf``."""
    for path in example_robot_data_urdfs():
        rel = erd_relative(path)
        if rel == name or ("/" not in name and path.name == f"{name}.urdf"):
            return path
    raise UrdfError(f"example-robot-data has no {name if '/' in name else name + '.urdf'}")


def erd_relative(path: Path) -> str:
    """The part of an example-robot-data path under its ``robots/`` folder (the first one
    after ``example-robot-data``), e.g. ``ur_description/urdf/ur5_robot.urdf``."""
    parts = path.parts
    start = parts.index("example-robot-data") + 1 if "example-robot-data" in parts else 0
    if "robots" in parts[start:]:
        start = parts.index("robots", start) + 1
    return "/".join(parts[start:])


_AXES = ("0 0 1", "0 1 0", "1 0 0")


def repeated_chain_urdf(n: int, *, branch=False, floating=False, first_limits=(-3.0, 3.0)) -> str:
    """The URDF text of a serial chain of n revolute joints j1..jn (axes z, y, x in turn, 0.1 m apart,
    1 kg links with their centre of mass at (0.05, 0, 0.02) m and 0.01 kg m^2 inertia; limits
    +-3 rad, joint 1's ``first_limits``), for tests and benchmarks of n-joint arms; branch: a
    revolute joint jb off link l1 (a tree); floating: a floating joint between a world link and the base."""
    links, joints = ['<link name="l0"/>'], []
    for k in range(1, n + 1):
        links.append(
            f'<link name="l{k}"><inertial><origin xyz="0.05 0 0.02"/><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        )
        lo, hi = first_limits if k == 1 else (-3.0, 3.0)
        joints.append(
            f'<joint name="j{k}" type="revolute"><parent link="l{k - 1}"/><child link="l{k}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="{_AXES[k % 3]}"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="10" velocity="3"/></joint>'
        )
    if branch:
        links.append(
            '<link name="lb"><inertial><mass value="1"/>'
            '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>'
        )
        joints.append(
            '<joint name="jb" type="revolute"><parent link="l1"/><child link="lb"/><axis xyz="0 0 1"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        )
    if floating:
        links.append('<link name="world"/>')
        joints.append('<joint name="free" type="floating"><parent link="world"/><child link="l0"/></joint>')
    return '<robot name="chain">' + "".join(links) + "".join(joints) + "</robot>"


def mujoco_urdf(path, lock=()) -> str:
    """The URDF at ``path`` as MuJoCo's loader should read it to model the same rigid bodies as
    Pinocchio (for comparisons): visuals and collisions dropped (no meshes, no inertia from
    geometry), static bodies kept (``fusestatic="false"``), inertias as written
    (``balanceinertia="false"``), joint damping and mimic tags removed, the joints in ``lock``
    fixed (a joint locked at 0: the identity transform)."""
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True, load_dtd=False)
    root = etree.parse(str(path), parser).getroot()
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for joint in root.findall("joint"):
        if joint.get("name") in lock:
            joint.set("type", "fixed")
        for sub in ("dynamics", "mimic"):
            for el in joint.findall(sub):
                joint.remove(el)
    for el in root.findall("mujoco"):
        root.remove(el)
    extra = etree.SubElement(root, "mujoco")
    etree.SubElement(
        extra, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false", inertiafromgeom="false"
    )
    return etree.tostring(root, encoding="unicode")
