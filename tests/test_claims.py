"""toolkit.claims: every declared claim's verdict and sentence follow its evidence (a number moved to
the other side of its threshold flips both), and the rules against hand-computed references."""

from __future__ import annotations

import pytest

from toolkit.claims import FAILS, HOLDS, UNDECIDED, Across, Bound, Every, Probability, decide, depends
from toolkit.claims_registry import REGISTRY


@pytest.mark.parametrize("key", sorted(REGISTRY))
def test_flipped_evidence_flips_verdict_and_sentence(key):
    c = REGISTRY[key]
    assert c.example, f"{key}: no example evidence declared"
    before = decide(c, c.example)
    flipped = c.rule.flip(c.example)
    after = decide(c, flipped)
    assert before.verdict != after.verdict, f"{key}: verdict {before.verdict!r} unchanged by {flipped}"
    assert before.sentence != after.sentence, f"{key}: sentence unchanged"
    assert before.verdict in before.sentence and after.verdict in after.sentence, key
    back = decide(c, c.rule.flip(flipped))
    assert back.verdict in (before.verdict, HOLDS, FAILS), f"{key}: a second flip gives {back.verdict!r}"


def test_bound_at_and_across_threshold():
    r = Bound("x", "<", 1.0, "max |ξ|")
    assert r.decide({"x": [0.999, 0.5]}).verdict == HOLDS
    assert r.decide({"x": [1.0, 0.5]}).verdict == FAILS, "|ξ| = 1 is on the barrier: not inside"
    assert r.decide({"x": [None, 0.5]}).verdict == FAILS, "a missing (non-finite) number cannot hold"


def test_probability_decided_only_off_the_threshold():
    r = Probability("p", "<=", 0.05, "P(leave)")
    # 73/2000: Wilson 95 % [0.0291, 0.0457] (tests/test_stats.py): wholly below 5 %
    assert r.decide({"p": {"k": 73, "n": 2000}}).verdict == HOLDS
    o = r.decide({"p": {"k": 1, "n": 20}})  # 5 % [0.009, 0.24]: straddles
    assert o.verdict == UNDECIDED and o.more is None, "an estimate on the threshold is never decided"
    o = r.decide({"p": {"k": 2, "n": 100}})  # 2 % [0.0055, 0.07]: straddles, decided with more runs
    assert o.verdict == UNDECIDED and o.more > 0 and f"{o.more} more runs" in o.detail
    assert r.decide({"p": {"k": 22, "n": 40}}).verdict == FAILS


def test_across_depends_names_the_cases():
    r = Across("c", "plant hypothesis", Bound("x", "<=", 1.0, "ratio"))
    o = r.decide({"c": {"a": {"x": 20.0}, "b": {"x": 0.5}}})
    assert o.verdict == depends("the plant hypothesis"), o.verdict
    assert "holds under b" in o.detail and "does not hold under a" in o.detail, o.detail


def test_every_lists_counterexamples():
    r = Every("p", "values of ς")
    pts = [{"point": f"ς = {v}", "robustness": rb} for v, rb in ((0.3, -0.2), (1.0, -0.01), (5.0, 0.7))]
    o = r.decide({"p": pts})
    assert o.verdict == FAILS and "2 counterexamples in 3" in o.detail and "ς = 0.3" in o.detail, o.detail
    assert r.decide({"p": {"k": 0, "n": 100}}).verdict == HOLDS
