"""Every claim the toolkit decides, declared once (toolkit.claims): the paper's claims on its
experiment, the findings of the audit and of the robustness studies and searches. Each claim's
evidence is named (the analysis and the file that holds its numbers); its thresholds are declared
beside its rule, with where they come from (toolkit/_claims_common.py, _claims_paper.py,
_claims_audit.py). ``REGISTRY[key]`` is the claim; ``decide_key(key, numbers)`` decides it. The
window of every windowed measure is stated in the claim's domain."""

from __future__ import annotations

from . import _claims_audit, _claims_paper  # noqa: F401  (they declare the claims)
from ._claims_common import _C, SKEW_TOL  # noqa: F401
from .claims import decide

REGISTRY = {c.key: c for c in _C}
if len(REGISTRY) != len(_C):  # pragma: no cover - a declaration error
    raise RuntimeError("two claims share a key")


def decide_key(key: str, numbers: dict):
    """decide(REGISTRY[key], numbers)."""
    return decide(REGISTRY[key], numbers)
