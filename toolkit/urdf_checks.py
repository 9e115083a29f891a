"""Checks of a URDF's XML before any C++ parser sees it.

Split from :mod:`toolkit.model` (which loads the checked text into Pinocchio). In order:

1. :func:`read_urdf`: size cap on the bytes, safe parse by lxml (no DTD, no entity, no
   network), refusal of any DOCTYPE, entity or XInclude in whatever encoding the file uses,
   a default namespace on ``<robot>`` stripped, caps on the number of links and joints
   (urdfdom and Pinocchio recurse over the tree: a chain of 5000 fixed links crashes them).
2. :func:`check_tree`: names, joint types, parent/child links, one root, no loop.
3. :func:`actuated_dof`: degrees of freedom the joints declare (for "not a 2-DoF chain"
   before anything about masses is said).
4. :func:`check_numbers`: every number urdfdom reads, parsed by urdfdom's own grammar
   (a C++ ``istream >> double`` that must consume the whole text: no blank around it, no
   ``nan``/``inf``, no ``_``), since urdfdom drops a whole ``<inertial>`` silently when
   one of its numbers does not parse.
5. :func:`check_physics`: masses >= 0, inertia positive semi-definite and obeying the
   triangle inequality, joint axes of non-zero length, joint limits lower <= upper.

Every failure is a :class:`~toolkit.errors.UrdfError` (or ``ModelStructureError``) with a
one-line message naming the file and the link, joint or attribute.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from lxml import etree

from .errors import ModelStructureError, UrdfError

__all__ = [
    "MAX_BYTES",
    "MAX_JOINTS",
    "MAX_LINKS",
    "actuated_dof",
    "check_numbers",
    "check_physics",
    "check_tree",
    "one_line",
    "read_urdf",
    "strict_float",
]

MAX_BYTES = 8 * 2**20  # cap on a URDF's size [bytes]; example-robot-data's largest is 211 KB
MAX_LINKS = 1000  # cap on <link> elements; example-robot-data's largest has < 200
MAX_JOINTS = 1000  # cap on <joint> elements

_XINCLUDE_NS = ("http://www.w3.org/2001/XInclude", "http://www.w3.org/2003/XInclude")
_JOINT_DOF = {"revolute": 1, "continuous": 1, "prismatic": 1, "fixed": 0, "planar": 3, "floating": 6}

_SAFE_PARSER_OPTIONS = dict(
    resolve_entities=False,
    load_dtd=False,
    no_network=True,
    dtd_validation=False,
    huge_tree=False,
    remove_comments=True,
    remove_pis=True,
)

# urdfdom's strToDouble: std::istringstream (classic locale) >> double, then the whole text
# must have been consumed. Measured against urdfdom 4 through Pinocchio 4.1: "12.1", "+12.1",
# ".5", "5.", "1E+1", "-0" parse; " 12.1 ", "12.1\t", "1_2.1", "0x10", "nan", "inf", "12,1"
# do not.
_FLOAT = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")


def one_line(text: str, limit: int = 300) -> str:
    """Collapse whitespace (newlines included) to single spaces, cut to ``limit`` characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 1] + "…"


def strict_float(text: str | None) -> float | None:
    """The value urdfdom reads from ``text``, or None where urdfdom refuses it."""
    if text is None or not _FLOAT.fullmatch(text):
        return None
    return float(text)


def _strict_vector(text: str) -> list[float] | None:
    """urdfdom's Vector3::init: split on ' ' only (runs of spaces collapse), exactly three
    strict numbers. A tab or newline between numbers is refused, as urdfdom does."""
    pieces = [p for p in text.split(" ") if p != ""]
    values = [strict_float(p) for p in pieces]
    if len(values) != 3 or any(v is None for v in values):
        return None
    return values


def read_urdf(path: Path) -> tuple[etree._Element, bytes]:
    """Read, cap and parse a URDF safely. Returns (``<robot>`` element, raw bytes)."""
    if not path.is_file():
        raise UrdfError(f"URDF file not found: {path}")
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise UrdfError(f"URDF {path} is {size} bytes, above the cap of {MAX_BYTES} bytes")
        with path.open("rb") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise UrdfError(f"cannot read URDF {path}: {exc.strerror}") from None
    if len(raw) > MAX_BYTES:
        raise UrdfError(f"URDF {path} is more than {MAX_BYTES} bytes, above the cap")
    parser = etree.XMLParser(**_SAFE_PARSER_OPTIONS)
    try:
        root = etree.fromstring(raw, parser=parser)
    except etree.XMLSyntaxError as exc:
        if "entity" in str(exc).lower():  # a declared or undeclared entity lxml would not expand
            raise UrdfError(f"URDF {path} declares a DOCTYPE or entities; refused (never expanded)") from None
        raise UrdfError(f"malformed URDF {path}: {one_line(exc)}") from None
    except ValueError as exc:  # e.g. an encoding lxml does not know
        raise UrdfError(f"malformed URDF {path}: {one_line(exc)}") from None
    if root is None:
        raise UrdfError(f"malformed URDF {path}: empty document")
    tree = root.getroottree()
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None or tree.docinfo.externalDTD is not None:
        raise UrdfError(f"URDF {path} declares a DOCTYPE or entities; refused (never expanded)")
    for el in root.iter():
        if isinstance(el, etree._Entity):
            raise UrdfError(f"URDF {path} contains entity references; refused (never expanded)")
        if isinstance(el.tag, str) and el.tag.startswith("{") and el.tag[1:].split("}")[0] in _XINCLUDE_NS:
            raise UrdfError(f"URDF {path} uses XInclude; refused (never followed)")
    _strip_default_namespace(root)
    if root.tag != "robot":
        raise UrdfError(f"URDF {path}: root element is <{etree.QName(root).localname}>, expected <robot>")
    n_links, n_joints = len(root.findall("link")), len(root.findall("joint"))
    if n_links > MAX_LINKS:
        raise UrdfError(f"URDF {path} has {n_links} links, above the cap of {MAX_LINKS} links")
    if n_joints > MAX_JOINTS:
        raise UrdfError(f"URDF {path} has {n_joints} joints, above the cap of {MAX_JOINTS} joints")
    return root, raw


def _strip_default_namespace(root: etree._Element) -> None:
    """``<robot xmlns="NS">``: move every element of NS out of it (urdfdom matches bare tag
    names), keep elements of other namespaces as they are."""
    if not (isinstance(root.tag, str) and root.tag.startswith("{")):
        return
    ns = root.tag[1:].split("}")[0]
    prefix = "{" + ns + "}"
    for el in root.iter():
        if isinstance(el.tag, str) and el.tag.startswith(prefix):
            el.tag = el.tag[len(prefix) :]
    etree.cleanup_namespaces(root)


def check_tree(root: etree._Element, path: Path) -> None:
    """Link and joint names, joint types, parent/child links: a single tree with one root."""
    links: list[str] = []
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise UrdfError(f"URDF {path}: a <link> has no name")
        if name in links:
            raise UrdfError(f"URDF {path}: link '{name}' is defined twice")
        links.append(name)
    if not links:
        raise UrdfError(f"URDF {path}: no <link>")
    link_set = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    joint_names: set[str] = set()
    for joint in root.findall("joint"):
        name = joint.get("name")
        if not name:
            raise UrdfError(f"URDF {path}: a <joint> has no name")
        if name in joint_names:
            raise UrdfError(f"URDF {path}: joint '{name}' is defined twice")
        joint_names.add(name)
        jtype = joint.get("type")
        if jtype not in _JOINT_DOF:
            raise UrdfError(f"URDF {path}: joint '{name}' has unknown type '{jtype}'")
        ends = {}
        for end in ("parent", "child"):
            el = joint.find(end)
            ends[end] = el.get("link") if el is not None else None
            if ends[end] not in link_set:
                raise UrdfError(f"URDF {path}: joint '{name}' names {end} link '{ends[end]}', which is not defined")
        child = ends["child"]
        if child in parent_of:
            raise UrdfError(f"URDF {path}: link '{child}' is the child of two joints")
        parent_of[child] = ends["parent"]
        children.setdefault(ends["parent"], []).append(child)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        shown = ", ".join(roots[:5]) or "none: a loop"
        raise UrdfError(f"URDF {path}: {len(roots)} root links ({shown}); expected one")
    seen, stack = {roots[0]}, [roots[0]]
    while stack:
        for c in children.get(stack.pop(), []):
            seen.add(c)
            stack.append(c)
    if len(seen) != len(links):
        loose = [n for n in links if n not in seen]
        raise UrdfError(f"URDF {path}: links not connected to the root (a loop?): {', '.join(loose[:5])}")


def actuated_dof(root: etree._Element, locked=()) -> tuple[int, list[str]]:
    """(degrees of freedom, names of the non-fixed joints) declared by the joints, those named
    in ``locked`` left out."""
    locked = set(locked)
    joints = [j for j in root.findall("joint") if _JOINT_DOF.get(j.get("type"), 0) > 0 and j.get("name") not in locked]
    return sum(_JOINT_DOF[j.get("type")] for j in joints), [j.get("name") for j in joints]


def require_dof(root: etree._Element, path: Path, dof: int, locked=()) -> None:
    """Raise :class:`ModelStructureError` unless the joints not in ``locked`` declare exactly
    ``dof`` DoF."""
    n, names = actuated_dof(root, locked)
    if n != dof:
        shown = ", ".join(names[:8]) + (", …" if len(names) > 8 else "")
        raise ModelStructureError(
            f"{path.name}: not a {dof}-DoF chain ({n} degrees of freedom in {len(names)} moving joints"
            f"{': ' + shown if names else ''}); this command serves {dof}-DoF arms only (dynamics, model and "
            "coupling take serial chains of 1 to 12 joints)"
        )


_VEC = "vector"
_NUM = "number"
# element path (relative to <link> / <joint>) -> {attribute: kind}; urdfdom's own fields
_LINK_FIELDS = {
    "inertial/origin": {"xyz": _VEC, "rpy": _VEC},
    "inertial/mass": {"value": _NUM},
    "inertial/inertia": {k: _NUM for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "visual/origin": {"xyz": _VEC, "rpy": _VEC},
    "collision/origin": {"xyz": _VEC, "rpy": _VEC},
    "visual/geometry/box": {"size": _VEC},
    "collision/geometry/box": {"size": _VEC},
    "visual/geometry/cylinder": {"radius": _NUM, "length": _NUM},
    "collision/geometry/cylinder": {"radius": _NUM, "length": _NUM},
    "visual/geometry/sphere": {"radius": _NUM},
    "collision/geometry/sphere": {"radius": _NUM},
    "visual/geometry/mesh": {"scale": _VEC},
    "collision/geometry/mesh": {"scale": _VEC},
}
_JOINT_FIELDS = {
    "origin": {"xyz": _VEC, "rpy": _VEC},
    "axis": {"xyz": _VEC},
    "limit": {k: _NUM for k in ("lower", "upper", "effort", "velocity")},
    "dynamics": {"damping": _NUM, "friction": _NUM},
    "mimic": {"multiplier": _NUM, "offset": _NUM},
    "safety_controller": {k: _NUM for k in ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")},
    "calibration": {"rising": _NUM, "falling": _NUM},
}
_REQUIRED = {"inertial/mass": ("value",), "inertial/inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}


def _check_fields(owner: etree._Element, kind: str, fields: dict, path: Path) -> None:
    name = owner.get("name")
    for sub, attrs in fields.items():
        for el in owner.findall(sub):
            for attr, what in attrs.items():
                text = el.get(attr)
                if text is None:
                    if attr in _REQUIRED.get(sub, ()):
                        raise UrdfError(f"URDF {path}: {kind} '{name}': <{sub}> has no {attr}")
                    continue
                ok = _strict_vector(text) if what == _VEC else strict_float(text)
                if ok is None:
                    form = "three numbers separated by spaces" if what == _VEC else "a number"
                    raise UrdfError(
                        f"URDF {path}: {kind} '{name}': <{sub} {attr}={text!r}> is not {form} as urdfdom "
                        "parses it (no blanks around, no nan/inf); refused rather than dropped"
                    )


def check_numbers(root: etree._Element, path: Path) -> None:
    """Every number urdfdom reads parses by urdfdom's grammar; an <inertial> has its mass
    and inertia (else urdfdom drops it silently)."""
    for link in root.findall("link"):
        inertials = link.findall("inertial")
        if len(inertials) > 1:
            raise UrdfError(f"URDF {path}: link '{link.get('name')}' has {len(inertials)} <inertial> elements")
        if inertials:
            for sub in ("mass", "inertia"):
                if inertials[0].find(sub) is None:
                    raise UrdfError(f"URDF {path}: link '{link.get('name')}': <inertial> has no <{sub}>")
        _check_fields(link, "link", _LINK_FIELDS, path)
    for joint in root.findall("joint"):
        _check_fields(joint, "joint", _JOINT_FIELDS, path)


def inertia_matrix(inertia: etree._Element) -> np.ndarray:
    """The 3x3 inertia [kg m^2] of an ``<inertia>`` element (numbers already checked)."""
    g = {k: float(inertia.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    return np.array(
        [[g["ixx"], g["ixy"], g["ixz"]], [g["ixy"], g["iyy"], g["iyz"]], [g["ixz"], g["iyz"], g["izz"]]], dtype=float
    )


# Relative tolerance on the inertia checks, to the largest principal moment: URDF exporters
# round to 4-5 significant digits, which can break the triangle inequality of a thin rod by
# about 1e-5 of its largest moment.
INERTIA_RTOL = 1e-4


INERTIA_ATOL = 1e-12  # absolute floor of that tolerance [kg m^2] (rounding noise of exporters)


def moving_links(root: etree._Element) -> set[str]:
    """Names of the links carried by at least one non-fixed joint: those whose inertia enters
    the dynamics (a link welded to the fixed base never moves). Needs :func:`check_tree`."""
    parent = {j.find("child").get("link"): (j.find("parent").get("link"), j.get("type")) for j in root.findall("joint")}
    moving = set()
    for link in root.findall("link"):
        name = cur = link.get("name")
        for _ in range(len(parent) + 1):
            if cur not in parent:
                break
            cur, jtype = parent[cur]
            if jtype != "fixed":
                moving.add(name)
                break
    return moving


def check_physics(root: etree._Element, path: Path) -> None:
    """Masses >= 0 [kg] (0: a massless frame link) on every link; on every link that moves
    (:func:`moving_links`; a fixed base's inertia never enters M, C or G), an inertia
    [kg m^2] positive semi-definite with principal moments obeying the triangle inequality
    (both to :data:`INERTIA_RTOL` of the largest moment plus :data:`INERTIA_ATOL`); joint
    axes of non-zero length; joint limits lower <= upper [rad or m]."""
    moving = moving_links(root)
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name")
        mass = float(inertial.find("mass").get("value"))
        if mass < 0:
            raise UrdfError(f"URDF {path}: link '{name}' has a negative mass ({mass} kg)")
        if name not in moving:
            continue
        eig = np.linalg.eigvalsh(inertia_matrix(inertial.find("inertia")))
        tol = INERTIA_RTOL * abs(eig).max() + INERTIA_ATOL
        if eig[0] < -tol:
            raise UrdfError(
                f"URDF {path}: link '{name}' has a physically impossible inertia: principal moment "
                f"{eig[0]:.6g} kg m^2 is negative"
            )
        if eig[2] > eig[0] + eig[1] + tol:
            raise UrdfError(
                f"URDF {path}: link '{name}' has a physically impossible inertia: principal moments "
                f"{eig[0]:.6g}, {eig[1]:.6g}, {eig[2]:.6g} kg m^2 break the triangle inequality"
            )
    for joint in root.findall("joint"):
        name, jtype = joint.get("name"), joint.get("type")
        if jtype in ("revolute", "continuous", "prismatic", "planar"):
            axis = joint.find("axis")
            if axis is not None and axis.get("xyz") is not None:
                v = np.array(_strict_vector(axis.get("xyz")))
                if not np.linalg.norm(v) > 1e-12:
                    raise UrdfError(f"URDF {path}: joint '{name}' has a zero-length axis ({axis.get('xyz')})")
        limit = joint.find("limit")
        if jtype in ("revolute", "prismatic") and limit is not None:
            lo, hi = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
            if lo > hi:
                raise UrdfError(f"URDF {path}: joint '{name}' has inverted limits (lower {lo} > upper {hi})")
