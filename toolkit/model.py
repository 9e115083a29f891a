"""Loading a URDF safely into Pinocchio (model, visual and collision geometry).

The XML is checked by :mod:`toolkit.urdf_checks` (size caps, no DTD/entity/XInclude, tree
structure, urdfdom's number grammar, physical plausibility) before Pinocchio sees it, in
the order: safety and size, tree, degrees of freedom (when a caller needs a given number),
numbers, physics. Then:

* ``continuous`` joints become ``revolute`` joints with unbounded limits (the angle is q
  itself, nq = nv; Pinocchio's own continuous joint has nq = 2 per joint, a cos/sin pair,
  and identical dynamics: tests/test_erd_models.py checks M, C, G, ABA to 1e-12);
* mesh file names (``package://NAME/...``, relative or ``file://``) are resolved inside the
  model's package root only (:func:`package_root`), symlinks resolved, and rewritten to
  absolute paths;
* the checked text is handed to Pinocchio with the C-level stderr (urdfdom, assimp,
  console_bridge) captured, and the loaded masses compared with the XML's;
* joints named in ``lock`` are held at a stated position and folded into their parent body
  by Pinocchio's ``buildReducedModel`` (:mod:`toolkit.chain`); with ``chain=True`` the joints
  left moving must form one serial chain of 1 to 12 revolute or continuous joints, checked on
  the XML before any number or mass (:func:`toolkit.chain.chain_joints`).

Every problem is one :class:`~toolkit.errors.UrdfError` (or ``ModelStructureError``) line.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from ._cstderr import captured_stderr as _captured_stderr
from ._cstderr import first_message as _first_message
from .chain import MAX_CHAIN_DOF, chain_joints, lock_positions
from .errors import ModelStructureError, UrdfError
from .urdf_checks import check_numbers, check_physics, check_tree, one_line, read_urdf, require_dof

__all__ = [
    "BUNDLED_URDF_NAME",
    "RobotModel",
    "bundled_urdf",
    "load_model",
    "package_root",
    "parse_urdf_xml",
    "require_planar_2r",
    "require_revolute_2dof",
    "require_serial_chain",
]

BUNDLED_URDF_NAME = "scorbot_er2_2dof.urdf"
TIP_FRAME = "wrist"  # the bundled Scorbot's tip; other models: RobotModel.tip_frame


_BUNDLED_PATH: Path | None = None


def bundled_urdf() -> Path:
    """Path of the bundled Scorbot URDF, for editable and regular installs alike.

    A wheel carries it as ``toolkit/_urdf/`` (see ``pyproject.toml``); a source checkout
    or editable install finds it in the top-level ``urdf/`` folder.
    """
    global _BUNDLED_PATH
    if _BUNDLED_PATH is not None and _BUNDLED_PATH.is_file():  # one stat instead of a resource lookup
        return _BUNDLED_PATH
    installed = resources.files("toolkit").joinpath("_urdf").joinpath(BUNDLED_URDF_NAME)
    if installed.is_file():
        _BUNDLED_PATH = Path(str(installed))
        return _BUNDLED_PATH
    source = Path(__file__).resolve().parent.parent / "urdf" / BUNDLED_URDF_NAME
    if source.is_file():
        _BUNDLED_PATH = source
        return source
    raise UrdfError(f"bundled URDF {BUNDLED_URDF_NAME} not found (broken installation)")


def parse_urdf_xml(path: str | Path, dof: int | None = None) -> tuple[etree._Element, bytes]:
    """Read, parse and check a URDF (see :mod:`toolkit.urdf_checks`).

    Returns (root ``<robot>`` element, raw bytes). dof: if given, refuse with
    :class:`ModelStructureError` unless the joints declare that many degrees of freedom
    (checked before masses and numbers). Raises :class:`UrdfError` on any problem.
    """
    root, raw, _ = _parse_checked(Path(path), dof)
    return root, raw


def _parse_checked(
    path: Path, dof: int | None = None, lock=None, chain: bool = False
) -> tuple[etree._Element, bytes, dict[str, float]]:
    """:func:`parse_urdf_xml` with locks and the chain rule.

    Returns (root ``<robot>`` element, raw bytes, {locked joint: position [rad or m]}).
    lock: joints to lock (:func:`toolkit.chain.parse_locks`). dof: if given, refuse with
    :class:`ModelStructureError` unless the joints left moving declare that many degrees of
    freedom; chain: refuse unless they form one serial chain of revolute joints (both checked
    before masses and numbers). Raises :class:`UrdfError` on any problem.
    """
    path = Path(path)
    root, raw = read_urdf(path)
    check_tree(root, path)
    locks = lock_positions(root, path, lock)
    if chain:
        chain_joints(root, path, locks)
    if dof is not None:
        require_dof(root, path, dof, locks)
    check_numbers(root, path)
    check_physics(root, path)
    return root, raw, locks


def package_root(urdf: Path) -> Path:
    """The folder mesh files must lie in: the URDF's folder or its parent, whichever holds
    ``package.xml`` (ROS layout NAME/package.xml, NAME/urdf/X.urdf); else the parent when the
    URDF's folder is named ``urdf`` or ``robots`` (layouts of example-robot-data); else the
    URDF's own folder."""
    here = urdf.resolve().parent
    for cand in (here, here.parent):
        if (cand / "package.xml").is_file():
            return cand
    if here.name in ("urdf", "robots"):
        return here.parent
    return here


def _resolve_meshes(root: etree._Element, mesh_root: Path, path: Path) -> None:
    """Rewrite every ``<mesh filename>`` to an absolute path inside ``mesh_root``.

    A relative name is taken from the URDF's folder; ``package://NAME/a/b/c`` (or any
    ``scheme://``) as the longest tail ``a/b/c``, ``b/c``, ``c`` found under ``mesh_root``.
    Candidates are resolved (symlinks followed) and must stay inside ``mesh_root``.
    """
    mesh_root = mesh_root.resolve()
    here = path.resolve().parent
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        cands = []
        if "://" not in name and not name.startswith("/"):
            cands.append(here / name)
        rest = name.split("://", 1)[1] if "://" in name else name
        parts = [p for p in Path(rest).parts if p not in ("/", "", ".", "..")]
        cands += [mesh_root.joinpath(*parts[k:]) for k in range(len(parts))]
        found = None
        for cand in cands:
            real = cand.resolve()
            if real.is_relative_to(mesh_root) and real.is_file():
                found = real
                break
        if found is None:
            raise UrdfError(f"URDF {path}: mesh '{name}' not found inside the model folder {mesh_root}")
        mesh.set("filename", str(found))


def _continuous_to_revolute(root: etree._Element) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Turn every ``continuous`` joint into a ``revolute`` one (limits set after loading).
    Returns (names of the joints converted, names of those that had no <limit>)."""
    names, unlimited = [], []
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        names.append(joint.get("name"))
        limit = joint.find("limit")
        if limit is None:
            unlimited.append(joint.get("name"))
            limit = etree.SubElement(joint, "limit", effort="0", velocity="0")
        limit.set("lower", "0")
        limit.set("upper", "0")
    return tuple(names), tuple(unlimited)


@dataclass(frozen=True)
class RobotModel:
    """A URDF loaded into Pinocchio.

    model: ``pin.Model`` (SI units; gravity [m/s^2] along -z of the world).
    visual_model, collision_model: ``pin.GeometryModel`` or None if geometry was not loaded.
    urdf_path: the file loaded; urdf_sha256: SHA-256 of its bytes (hex).
    joint_names: actuated joints in model order; lower, upper: joint limits [rad], (nq,)
    (-inf, +inf for a continuous joint).
    tip_frame: the frame taken as the tip (``--tip`` or derived: the deepest body frame
    carried by the last joint). continuous: names of joints the URDF declares continuous
    (loaded as revolute joints with unbounded limits: q is the angle [rad]). locked: (name,
    position [rad or m]) of the joints held fixed (``lock``), in the URDF's order; ``model``
    is then Pinocchio's reduced model and ``xml`` still the whole checked URDF.
    """

    model: pin.Model
    visual_model: pin.GeometryModel | None
    collision_model: pin.GeometryModel | None
    urdf_path: Path
    urdf_sha256: str
    joint_names: tuple[str, ...]
    lower: np.ndarray = field(repr=False)
    upper: np.ndarray = field(repr=False)
    xml: str = field(repr=False, default="")
    tip_frame: str = TIP_FRAME
    continuous: tuple[str, ...] = ()
    locked: tuple[tuple[str, float], ...] = ()

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def n(self) -> int:
        """Degrees of freedom (joints left moving)."""
        return self.model.nv

    def has_finite_limits(self) -> bool:
        """True when every joint has finite limits with lower < upper."""
        return bool(
            np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper)) and np.all(self.upper > self.lower)
        )


def _xml_mass(root: etree._Element) -> float:
    """Total mass [kg] the XML gives its links (Pinocchio keeps them all: a fixed base's in
    the universe joint's inertia)."""
    return float(sum(float(m.get("value")) for m in root.findall("link/inertial/mass")))


def derive_tip_frame(model: pin.Model) -> str:
    """Name of the deepest body frame carried by the model's last joint (ties: the last)."""
    last = model.njoints - 1

    def depth(f):
        d = 0
        while f != 0 and d <= model.nframes:
            f, d = model.frames[f].parentFrame, d + 1
        return d

    cands = [f for f in range(model.nframes) if model.frames[f].parentJoint == last]
    bodies = [f for f in cands if model.frames[f].type == pin.FrameType.BODY] or cands
    best = max(bodies, key=lambda f: (depth(f), f))
    return model.frames[best].name


def load_model(
    path: str | Path | None = None,
    *,
    geometry: bool = True,
    mesh_root: str | Path | None = None,
    dof: int | None = None,
    tip: str | None = None,
    lock=None,
    chain: bool = False,
) -> RobotModel:
    """Load a URDF into Pinocchio.

    path: URDF file; default: the bundled Scorbot (:func:`bundled_urdf`).
    geometry: also build the visual and collision geometry models.
    mesh_root: folder meshes must lie in; default: :func:`package_root` of the URDF.
    dof: refuse (ModelStructureError) unless the joints have this many DoF, checked before
    any number or mass. tip: name of the tip frame (default: derived, see RobotModel).
    lock: joints held fixed, ``["NAME", "NAME=VALUE", ...]`` or {name: value or None}
    (VALUE [rad] or [m], inside the joint's limits; default 0 clipped into them); chain:
    require one serial chain of 1 to 12 revolute joints after locking (:mod:`toolkit.chain`).
    Raises :class:`UrdfError` (or ModelStructureError, InputError) on any problem.
    """
    path = Path(path) if path is not None else bundled_urdf()
    root, raw, locks = _parse_checked(path, dof=dof, lock=lock, chain=chain)
    continuous, unlimited = _continuous_to_revolute(root)
    if geometry and root.find(".//mesh") is not None:
        _resolve_meshes(root, Path(mesh_root) if mesh_root else package_root(path), path)
    xml = etree.tostring(root, encoding="unicode")
    with _captured_stderr() as printed:
        try:
            model = pin.buildModelFromXML(xml)
            error = None
        except (RuntimeError, ValueError) as exc:
            error = one_line(exc, 200)
    if error is not None:
        said = _first_message(printed["text"])
        raise UrdfError(f"Pinocchio cannot build a model from {path}: {said or error}")
    xml_mass, pin_mass = _xml_mass(root), float(sum(model.inertias[j].mass for j in range(model.njoints)))
    if abs(xml_mass - pin_mass) > 1e-9 * max(1.0, xml_mass):
        said = _first_message(printed["text"])
        raise UrdfError(
            f"URDF {path}: Pinocchio loaded {pin_mass:.9g} kg of links, the XML says {xml_mass:.9g} kg"
            + (f" ({said})" if said else "")
        )
    for name in continuous:
        jid = model.getJointId(name)
        iq, iv = model.joints[jid].idx_q, model.joints[jid].idx_v
        model.lowerPositionLimit[iq], model.upperPositionLimit[iq] = -np.inf, np.inf
        if name in unlimited:
            model.effortLimit[iv], model.velocityLimit[iv] = np.inf, np.inf
    visual = collision = None
    if geometry:
        with _captured_stderr() as printed:
            try:
                visual = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL)
                collision = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.COLLISION)
                error = None
            except (RuntimeError, ValueError) as exc:
                error = one_line(exc, 200)
        if error is not None:
            said = _first_message(printed["text"])
            raise UrdfError(f"Pinocchio cannot build the geometry of {path}: {said or error}")
    if locks:
        model, visual, collision = _reduce(model, visual, collision, locks)
    if tip is not None:
        if not model.existFrame(tip):
            raise UrdfError(f"URDF {path}: no frame named '{tip}' (--tip)")
        tip_frame = tip
    else:
        tip_frame = derive_tip_frame(model)
    names = tuple(model.names[j] for j in range(1, model.njoints) if model.joints[j].nv > 0)
    return RobotModel(
        model=model,
        visual_model=visual,
        collision_model=collision,
        urdf_path=path.resolve(),
        urdf_sha256=hashlib.sha256(raw).hexdigest(),
        joint_names=names,
        lower=np.array(model.lowerPositionLimit, dtype=float),
        upper=np.array(model.upperPositionLimit, dtype=float),
        xml=xml,
        tip_frame=tip_frame,
        continuous=tuple(c for c in continuous if c not in locks),
        locked=tuple((n, locks[n]) for n in (j.get("name") for j in root.findall("joint")) if n in locks),
    )


def _reduce(model: pin.Model, visual, collision, locks: dict[str, float]):
    """Pinocchio's ``buildReducedModel``: the joints of ``locks`` held at their positions
    [rad or m], their bodies (and geometry) welded to their parents; limits of the joints
    left moving are kept."""
    q_ref = pin.neutral(model)
    ids = []
    for name, value in locks.items():
        jid = model.getJointId(name)
        q_ref[model.joints[jid].idx_q] = value
        ids.append(jid)
    if visual is None:
        return pin.buildReducedModel(model, sorted(ids), q_ref), None, None
    reduced, (vis, col) = pin.buildReducedModel(model, [visual, collision], sorted(ids), q_ref)
    return reduced, vis, col


_REVOLUTE_SHORTNAMES = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def require_revolute_2dof(robot: RobotModel) -> None:
    """Raise :class:`ModelStructureError` unless the model is a serial chain of two revolute
    joints (continuous ones included), joint 2 a child of joint 1: what the plant, the
    simulator and the controllers serve (they write angles [rad] and torques [N m])."""
    m = robot.model
    where = robot.urdf_path.name if robot.urdf_path else "model"
    if m.nv != 2 or m.njoints != 3:
        raise ModelStructureError(f"{where}: not a 2-DoF chain (nv={m.nv}, joints={m.njoints - 1})")
    for j in (1, 2):
        kind = m.joints[j].shortname()
        if kind not in _REVOLUTE_SHORTNAMES:
            what = "prismatic (a length [m], not an angle [rad])" if "JointModelP" in kind else kind
            raise ModelStructureError(f"{where}: joint '{m.names[j]}' is {what}, not revolute")
    if m.nq != 2:
        raise ModelStructureError(f"{where}: nq={m.nq}, expected 2 angles")
    if m.parents[2] != 1:
        raise ModelStructureError(f"{where}: joint '{m.names[2]}' is not a child of '{m.names[1]}'")


def require_serial_chain(robot: RobotModel, max_dof: int = MAX_CHAIN_DOF) -> None:
    """Raise :class:`ModelStructureError` unless the model is a serial chain of 1 to
    ``max_dof`` revolute joints (continuous ones included), joint k a child of joint k-1: what
    the model commands serve (angles [rad], torques [N m]). :func:`toolkit.chain.chain_joints`
    says the same of the XML, with the reason, before loading."""
    m = robot.model
    where = robot.urdf_path.name if robot.urdf_path else "model"
    if not 1 <= m.nv <= max_dof or m.nq != m.nv or m.njoints != m.nv + 1:
        raise ModelStructureError(f"{where}: not a serial chain of 1 to {max_dof} revolute joints (nv={m.nv})")
    for j in range(1, m.njoints):
        kind = m.joints[j].shortname()
        if kind not in _REVOLUTE_SHORTNAMES:
            what = "prismatic (a length [m], not an angle [rad])" if "JointModelP" in kind else kind
            raise ModelStructureError(f"{where}: joint '{m.names[j]}' is {what}, not revolute")
        if m.parents[j] != j - 1:
            raise ModelStructureError(f"{where}: joint '{m.names[j]}' is not a child of '{m.names[j - 1]}'")


def require_planar_2r(robot: RobotModel) -> None:
    """Raise :class:`ModelStructureError` unless the model is a serial chain of two revolute
    joints with parallel axes (a planar 2R arm), joint 2 a child of joint 1."""
    require_revolute_2dof(robot)
    m = robot.model
    data = m.createData()
    pin.computeJointJacobians(m, data, pin.neutral(m))
    a1, a2 = data.J[3:, 0], data.J[3:, 1]
    if np.linalg.norm(np.cross(a1, a2)) > 1e-9:
        where = robot.urdf_path.name if robot.urdf_path else "model"
        raise ModelStructureError(f"{where}: joint axes are not parallel, the arm is not planar")
