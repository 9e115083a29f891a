"""A study's identity: everything that decides its runs (the spec's text, the chunk size, the
toolkit's version and the SHA-256 of every file its runs read), and the one line that names what
changed between two identities (see :mod:`toolkit.store`)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from . import __version__
from .errors import InputError, ToolkitError

__all__ = ["study_identity", "file_sha256"]


BUNDLED = "bundled:"  # the key of a file shipped with the toolkit: the same wherever the toolkit is installed


def file_path(key: str) -> Path:
    """The file an identity's key names (a path, or ``bundled:NAME`` beside the bundled URDF)."""
    from .model import bundled_urdf

    return bundled_urdf().parent / key[len(BUNDLED) :] if key.startswith(BUNDLED) else Path(key)


def _key(p: Path) -> str:
    from .model import bundled_urdf

    home = bundled_urdf().parent.resolve()
    return BUNDLED + str(p.relative_to(home)) if p.is_relative_to(home) else str(p)


def file_sha256(path) -> str | None:
    """SHA-256 (hex) of a file's bytes (``path`` a path or an identity's key); None if it cannot be read."""
    try:
        with open(file_path(str(path)), "rb") as f:
            return hashlib.file_digest(f, "sha256").hexdigest()
    except OSError:
        return None


def _run_files(st) -> list[Path]:
    """The files the study's runs read: every URDF on its base or grid, and the meshes each names
    (resolved as toolkit.model resolves them; a mesh it cannot resolve is not read by a run)."""
    from .model import bundled_urdf

    base = dict(st.base).get("robot.urdf", "bundled")
    urdfs = list(dict(st.grid).get("robot.urdf", [base]))
    out = []
    for u in dict.fromkeys(str(x) for x in urdfs):
        p = bundled_urdf() if u == "bundled" else Path(u)
        out.append(p.resolve())
        try:
            from .model import _resolve_meshes, package_root, parse_urdf_xml

            root, _ = parse_urdf_xml(p)
            if root.find(".//mesh") is not None:
                _resolve_meshes(root, package_root(p), p)
                out += [Path(m.get("filename")) for m in root.iter("mesh")]
        except (ToolkitError, OSError):
            pass  # the URDF itself was checked by StudySpec.check; its meshes are not read by a run
    return list(dict.fromkeys(out))


def study_identity(st, chunk_size: int) -> dict:
    """The identity of a study run in chunks of ``chunk_size``: {"id": SHA-256 of the rest,
    "spec_sha256", "chunk_size", "toolkit_version", "files": {key: sha256}} (see the module docstring).
    A key is the file's resolved path, or ``bundled:NAME`` for a file shipped with the toolkit."""
    files = {}
    for p in _run_files(st):
        sha = file_sha256(p)
        if sha is None:
            raise InputError(f"study '{st.name}': cannot read {p}, a file its runs read")
        files[_key(p)] = sha
    ident = {
        "spec_sha256": hashlib.sha256(st.text.encode("utf-8")).hexdigest(),
        "chunk_size": int(chunk_size),
        "toolkit_version": __version__,
        "files": files,
    }
    return {"id": hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()} | ident


def _what_changed(old: dict, new: dict) -> str:
    if old.get("spec_sha256") != new["spec_sha256"]:
        return "the spec (with --runs and --set) is another"
    if old.get("chunk_size") != new["chunk_size"]:
        return f"the chunk size changed ({old.get('chunk_size')} -> {new['chunk_size']})"
    if old.get("toolkit_version") != new["toolkit_version"]:
        return f"the toolkit's version changed ({old.get('toolkit_version')} -> {new['toolkit_version']})"
    of, nf = old.get("files") or {}, new["files"]
    for p in sorted(set(of) | set(nf)):
        if of.get(p) != nf.get(p):
            if p not in nf:
                return f"its runs no longer read {p}"
            if p not in of:
                return f"its runs now read {p}"
            return f"{p} changed (sha256 {str(of[p])[:12]}... -> {nf[p][:12]}...)"
    return "its identity differs"
