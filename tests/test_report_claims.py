"""The findings page's claims are decided from the files' numbers: a count moved across the threshold
changes the verdict the page shows (analyses/_report_claims.py over toolkit.claims_registry)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "analyses"))

import _report_claims as rc  # noqa: E402


def _maps(k_nominal: int, n: int = 300) -> dict:
    leave = [{"k": 30, "n": 100}, {"k": k_nominal // 3, "n": 100}, {"k": 0, "n": 100}]
    axis = {
        "label": "m2",
        "values": [2.5, 3.59, 4.7],
        "nominal_value": 3.59,
        "mismatch": True,
        "bsmc": {"leave": leave},
    }
    return {"mass_forearm": axis, "nominal": {"bsmc": {"k": k_nominal, "n": n}}}


def test_robustness_claims_follow_the_counts():
    by = {c["key"]: c for c in rc.robustness_claims(_maps(0))}
    assert by["bsmc-every-start"]["verdict"] == "holds", by["bsmc-every-start"]["number"]
    assert by["bsmc-rarely-leaves"]["verdict"] == "holds", "0/300: Wilson upper end 0.0126 <= 0.05"
    assert "0/300 = 0 [0, 0.0126]" in by["bsmc-rarely-leaves"]["number"], by["bsmc-rarely-leaves"]["number"]
    by = {c["key"]: c for c in rc.robustness_claims(_maps(160))}
    assert by["bsmc-every-start"]["verdict"] == "does not hold"
    assert by["bsmc-rarely-leaves"]["verdict"] == "does not hold", by["bsmc-rarely-leaves"]["number"]
    by = {c["key"]: c for c in rc.robustness_claims(_maps(9))}  # 3 % [1.6, 5.6]: straddles 5 %
    assert by["bsmc-rarely-leaves"]["verdict"] == "undecided at this budget"
    assert by["bsmc-rarely-leaves"]["runs_to_decide"] > 0
    assert "m2 = 3.59" not in by["bsmc-mismatch"]["number"], "the nominal point is not a mismatch point"


def test_audit_claims_are_decided_again_from_the_file():
    item = {"item": "x", "claims": [{"key": "objective-2", "numbers": {"adapted": 26}}]}
    c = rc.audit_claims({"items": [item]})[0]
    assert c["verdict"] == "does not hold" and "26" in c["number"], c
    item["claims"][0]["numbers"]["adapted"] = 0
    assert rc.audit_claims({"items": [item]})[0]["verdict"] == "holds"
