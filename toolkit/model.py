"""Loading a URDF safely into Pinocchio (model, visual and collision geometry).

The XML is parsed once by lxml with entity expansion, DTD loading and network access off;
a file that declares a DOCTYPE or entities is refused rather than expanded. Mesh file names
are resolved inside the model's folder only, and rewritten to absolute paths before the
(already checked) XML text is handed to Pinocchio, so that no parser downstream reads a file
outside that folder or the network.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from .errors import ModelStructureError, UrdfError

__all__ = [
    "BUNDLED_URDF_NAME",
    "RobotModel",
    "bundled_urdf",
    "load_model",
    "parse_urdf_xml",
    "require_planar_2r",
]

BUNDLED_URDF_NAME = "scorbot_er2_2dof.urdf"
TIP_FRAME = "wrist"


def bundled_urdf() -> Path:
    """Path of the bundled Scorbot URDF, for editable and regular installs alike.

    A wheel carries it as ``toolkit/_urdf/`` (see ``pyproject.toml``); a source checkout
    or editable install finds it in the top-level ``urdf/`` folder.
    """
    installed = resources.files("toolkit").joinpath("_urdf").joinpath(BUNDLED_URDF_NAME)
    if installed.is_file():
        return Path(str(installed))
    source = Path(__file__).resolve().parent.parent / "urdf" / BUNDLED_URDF_NAME
    if source.is_file():
        return source
    raise UrdfError(f"bundled URDF {BUNDLED_URDF_NAME} not found (broken installation)")


_SAFE_PARSER_OPTIONS = dict(
    resolve_entities=False,
    load_dtd=False,
    no_network=True,
    dtd_validation=False,
    huge_tree=False,
    remove_comments=True,
)


def parse_urdf_xml(path: str | Path) -> tuple[etree._Element, bytes]:
    """Read and parse a URDF file safely.

    Returns (root element, raw bytes). Raises :class:`UrdfError` if the file is missing,
    unreadable, not well-formed XML, declares a DOCTYPE or entities, or is not ``<robot>``.
    """
    path = Path(path)
    if not path.is_file():
        raise UrdfError(f"URDF file not found: {path}")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise UrdfError(f"cannot read URDF {path}: {exc.strerror}") from None
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:
        raise UrdfError(f"URDF {path} declares a DOCTYPE or entities; refused (never expanded)")
    parser = etree.XMLParser(**_SAFE_PARSER_OPTIONS)
    try:
        root = etree.fromstring(raw, parser=parser)
    except etree.XMLSyntaxError as exc:
        raise UrdfError(f"malformed URDF {path}: {exc}") from None
    if root is None:
        raise UrdfError(f"malformed URDF {path}: empty document")
    tree = root.getroottree()
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        raise UrdfError(f"URDF {path} declares a DOCTYPE or entities; refused (never expanded)")
    if any(isinstance(el, etree._Entity) for el in root.iter()):
        raise UrdfError(f"URDF {path} contains entity references; refused (never expanded)")
    if root.tag != "robot":
        raise UrdfError(f"URDF {path}: root element is <{root.tag}>, expected <robot>")
    _check_inertials(root, path)
    return root, raw


def _check_inertials(root: etree._Element, path: Path) -> None:
    for link in root.findall("link"):
        mass_el = link.find("inertial/mass")
        if link.find("inertial") is None:
            continue
        name = link.get("name", "?")
        try:
            mass = float(mass_el.get("value")) if mass_el is not None else float("nan")
        except (TypeError, ValueError):
            mass = float("nan")
        if not math.isfinite(mass) or mass <= 0.0:
            raise UrdfError(
                f"URDF {path}: link '{name}' has a non-positive or invalid mass "
                f"({mass_el.get('value') if mass_el is not None else 'missing'}); "
                "omit <inertial> for a massless link"
            )


def _resolve_meshes(root: etree._Element, mesh_root: Path, path: Path) -> None:
    """Rewrite every ``<mesh filename>`` to an absolute path inside ``mesh_root``."""
    mesh_root = mesh_root.resolve()
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        rest = name.split("://", 1)[1] if "://" in name else name
        parts = [p for p in Path(rest).parts if p not in ("/", "")]
        found = None
        for k in range(len(parts)):
            cand = (mesh_root.joinpath(*parts[k:])).resolve()
            if cand.is_relative_to(mesh_root) and cand.is_file():
                found = cand
                break
        if found is None:
            raise UrdfError(f"URDF {path}: mesh '{name}' not found inside the model folder {mesh_root}")
        mesh.set("filename", str(found))


@dataclass(frozen=True)
class RobotModel:
    """A URDF loaded into Pinocchio.

    model: ``pin.Model`` (SI units; gravity [m/s^2] along -z of the world).
    visual_model, collision_model: ``pin.GeometryModel`` or None if geometry was not loaded.
    urdf_path: the file loaded; urdf_sha256: SHA-256 of its bytes (hex).
    joint_names: actuated joints in model order; lower, upper: joint limits [rad], (nq,).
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

    @property
    def nq(self) -> int:
        return self.model.nq

    def has_finite_limits(self) -> bool:
        """True when every joint has finite limits with lower < upper."""
        return bool(
            np.all(np.isfinite(self.lower)) and np.all(np.isfinite(self.upper)) and np.all(self.upper > self.lower)
        )


def load_model(
    path: str | Path | None = None, *, geometry: bool = True, mesh_root: str | Path | None = None
) -> RobotModel:
    """Load a URDF into Pinocchio.

    path: URDF file; default: the bundled Scorbot (:func:`bundled_urdf`).
    geometry: also build the visual and collision geometry models.
    mesh_root: folder meshes must lie in; default: the URDF's own folder.
    Raises :class:`UrdfError` on any problem with the file.
    """
    path = Path(path) if path is not None else bundled_urdf()
    root, raw = parse_urdf_xml(path)
    if geometry and root.find(".//mesh") is not None:
        _resolve_meshes(root, Path(mesh_root) if mesh_root else path.parent, path)
    xml = etree.tostring(root, encoding="unicode")
    try:
        model = pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError) as exc:
        raise UrdfError(f"Pinocchio cannot build a model from {path}: {exc}") from None
    visual = collision = None
    if geometry:
        try:
            visual = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.VISUAL)
            collision = pin.buildGeomFromUrdfString(model, xml, pin.GeometryType.COLLISION)
        except (RuntimeError, ValueError) as exc:
            raise UrdfError(f"Pinocchio cannot build the geometry of {path}: {exc}") from None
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
    )


_REVOLUTE_SHORTNAMES = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def require_planar_2r(robot: RobotModel) -> None:
    """Raise :class:`ModelStructureError` unless the model is a serial chain of two revolute
    joints with parallel axes (a planar 2R arm), joint 2 a child of joint 1."""
    m = robot.model
    where = robot.urdf_path.name
    if m.nq != 2 or m.nv != 2 or m.njoints != 3:
        raise ModelStructureError(f"{where}: not a 2-DoF chain (nq={m.nq}, nv={m.nv}, joints={m.njoints - 1})")
    for j in (1, 2):
        if m.joints[j].shortname() not in _REVOLUTE_SHORTNAMES:
            raise ModelStructureError(f"{where}: joint '{m.names[j]}' is {m.joints[j].shortname()}, not revolute")
    if m.parents[2] != 1:
        raise ModelStructureError(f"{where}: joint '{m.names[2]}' is not a child of '{m.names[1]}'")
    data = m.createData()
    pin.computeJointJacobians(m, data, pin.neutral(m))
    a1, a2 = data.J[3:, 0], data.J[3:, 1]
    if np.linalg.norm(np.cross(a1, a2)) > 1e-9:
        raise ModelStructureError(f"{where}: joint axes are not parallel, the arm is not planar")
