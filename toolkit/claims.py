"""Claims as data: a statement, its quantifier and domain, its evidence and a decision rule with
every threshold declared beside it; the verdict and the sentence are computed from the numbers.

A :class:`Claim` is declared once (the paper's claims and the toolkit's findings are in
:mod:`toolkit.claims_registry`). :func:`decide` takes the claim and a dict of numbers (its evidence,
read from an analysis' JSON file) and returns a :class:`Finding`: one of the verdicts
:data:`HOLDS`, :data:`FAILS`, ``depends on <X>`` (:func:`depends`) or :data:`UNDECIDED`, and a
sentence built from the rule's template and the numbers. No verdict word or causal sentence is
written anywhere else: the words live in this module and the causes are claims of the registry,
decided like any other.

Rules (each a frozen dataclass with ``decide(numbers) -> Outcome``, ``flip(numbers) -> numbers``
moving the deciding number to the other side of its threshold, for the tests, and ``text()``
stating the rule with its thresholds):

* :class:`Bound`: an aggregate (max or min over the joints) of one number against a threshold;
* :class:`Less`: a < b element by element (e.g. RMS of FTSMC below SMC's on every joint);
* :class:`Flag`: a boolean the evidence states (a file present, a run complete);
* :class:`Probability`: k of n with its Wilson 95 % interval (:mod:`toolkit.stats`) against a
  threshold, decided only when the interval is on one side; else the runs that would decide it;
* :class:`Every`: a universal claim over points of its domain, each with a robustness
  (> 0: the point satisfies the claim); the points with robustness <= 0 are its counterexamples;
  with ``k``/``n`` counts instead of points (a study's draws), k > 0 is a counterexample count;
* :class:`Across`: a rule under each case of an axis (plant hypothesis, reading, threshold,
  window): the claim holds if it holds in every case, does not if in none, else depends on the
  axis (the cases named);
* :class:`AllOf`: a conjunction.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from .stats import decide_probability, fraction, runs_to_decide

__all__ = [
    "HOLDS",
    "FAILS",
    "UNDECIDED",
    "depends",
    "verdict_class",
    "Outcome",
    "Bound",
    "Less",
    "Flag",
    "Probability",
    "Every",
    "Across",
    "AllOf",
    "Claim",
    "Finding",
    "decide",
]

HOLDS = "holds"
FAILS = "does not hold"
UNDECIDED = "undecided at this budget"
_OPS = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}
_NEG = {"<": ">=", "<=": ">", ">": "<=", ">=": "<"}
_SYM = {"<": "<", "<=": "≤", ">": ">", ">=": "≥"}


def depends(on: str) -> str:
    """The verdict of a claim that holds under some cases of ``on`` and not under others."""
    return f"depends on {on}"


def verdict_class(verdict: str) -> str:
    """'holds', 'fails', 'depends' or 'undecided' (the page's badge classes)."""
    if verdict == HOLDS:
        return "holds"
    if verdict == FAILS:
        return "fails"
    if verdict.startswith("depends on"):
        return "depends"
    return "undecided"


def g(x, digits: int = 3) -> str:
    """A number (or a list of them, joined by ' / ') for a sentence; None as '–'."""
    if x is None:
        return "–"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return x
    if isinstance(x, (list, tuple)):
        return " / ".join(g(v, digits) for v in x)
    x = float(x)
    return f"{x:.{digits}g}" if math.isfinite(x) else str(x)


def _num(x) -> float:
    return math.inf if x is None else float(x)


@dataclass(frozen=True)
class Outcome:
    """verdict: one of the module's verdicts; detail: the numbers against the rule's thresholds;
    more: the runs that would decide an undecided probability (None otherwise)."""

    verdict: str
    detail: str
    more: int | None = None


@dataclass(frozen=True)
class Bound:
    """agg(numbers[key]) op threshold [unit]; agg 'max' or 'min' over a list (a scalar as is);
    scale multiplies the shown value (e.g. 100 for %, 1e3 for mrad); why: where the threshold
    comes from."""

    key: str
    op: str
    threshold: float
    label: str
    unit: str = ""
    agg: str = "max"
    why: str = ""
    scale: float = 1.0

    def value(self, numbers) -> float:
        v = numbers[self.key]
        if isinstance(v, (list, tuple)):
            vals = [_num(x) for x in v]
            return max(vals) if self.agg == "max" else min(vals)
        return _num(v)

    def decide(self, numbers) -> Outcome:
        v = self.value(numbers)
        ok = _OPS[self.op](v, self.threshold)
        op = self.op if ok else _NEG[self.op]
        u = f" {self.unit}" if self.unit else ""
        shown = numbers[self.key]
        scaled = [None if x is None else x * self.scale for x in shown] if isinstance(shown, list) else v * self.scale
        why = f" ({self.why})" if self.why else ""
        return Outcome(
            HOLDS if ok else FAILS,
            f"{self.label} = {g(scaled)}{u}, {self.agg if isinstance(shown, list) else 'value'} "
            f"{_SYM[op]} {g(self.threshold * self.scale)}{u}{why}",
        )

    def flip(self, numbers) -> dict:
        out = copy.deepcopy(numbers)
        ok = _OPS[self.op](self.value(numbers), self.threshold)
        d = max(abs(self.threshold) * 0.5, 1e-3)
        above = self.threshold + d
        below = self.threshold - d
        want_above = (self.op in ("<", "<=")) == ok  # holds for '<': move above to fail
        new = above if want_above else below
        out[self.key] = [new] * len(numbers[self.key]) if isinstance(numbers[self.key], list) else new
        return out

    def text(self) -> str:
        thr = g(self.threshold * self.scale)
        return f"{self.label} {_SYM[self.op]} {thr} {self.unit} (a list: its {self.agg})".strip()


@dataclass(frozen=True)
class Less:
    """numbers[a][j] < numbers[b][j] for every j (joints)."""

    a: str
    b: str
    label_a: str
    label_b: str
    unit: str = ""
    scale: float = 1.0

    def decide(self, numbers) -> Outcome:
        a, b = numbers[self.a], numbers[self.b]
        a, b = (a if isinstance(a, list) else [a]), (b if isinstance(b, list) else [b])
        ok = all(_num(x) < _num(y) for x, y in zip(a, b, strict=True))
        u = f" {self.unit}" if self.unit else ""
        sa = [None if x is None else x * self.scale for x in a]
        sb = [None if x is None else x * self.scale for x in b]
        return Outcome(
            HOLDS if ok else FAILS,
            f"{self.label_a} {g(sa)}{u} {'<' if ok else 'not <'} {self.label_b} {g(sb)}{u} on every joint"
            if ok
            else f"{self.label_a} {g(sa)}{u} against {self.label_b} {g(sb)}{u}: not below on every joint",
        )

    def flip(self, numbers) -> dict:
        out = copy.deepcopy(numbers)
        a, b = numbers[self.a], numbers[self.b]
        if self.decide(numbers).verdict == HOLDS:
            out[self.a], out[self.b] = b, a
        else:
            lo = [min(_num(x), _num(y)) for x, y in zip(_l(a), _l(b), strict=True)]
            hi = [max(_num(x), _num(y)) for x, y in zip(_l(a), _l(b), strict=True)]
            hi = [h if h > lo_ else lo_ + 1.0 for lo_, h in zip(lo, hi, strict=True)]
            out[self.a], out[self.b] = lo, hi
        return out

    def text(self) -> str:
        return f"{self.label_a} < {self.label_b} on every joint"


def _l(x):
    return x if isinstance(x, list) else [x]


@dataclass(frozen=True)
class Flag:
    """numbers[key] is True (when the statement is that something is so) or False (expect=False)."""

    key: str
    label: str
    expect: bool = True

    def decide(self, numbers) -> Outcome:
        v = bool(numbers[self.key])
        return Outcome(HOLDS if v == self.expect else FAILS, f"{self.label}: {g(v)}")

    def flip(self, numbers) -> dict:
        out = copy.deepcopy(numbers)
        out[self.key] = not bool(numbers[self.key])
        return out

    def text(self) -> str:
        return f"{self.label} is {g(self.expect)}"


@dataclass(frozen=True)
class Probability:
    """P = k / n (numbers[key] = {"k": k, "n": n}) sense threshold, decided by the Wilson 95 %
    interval (toolkit.stats.decide_probability); undecided: the runs that would decide it
    (toolkit.stats.runs_to_decide, at the same estimate)."""

    key: str
    sense: str
    threshold: float
    label: str
    why: str = ""

    def decide(self, numbers) -> Outcome:
        d = numbers[self.key]
        fr = fraction(d["k"], d["n"])
        v = decide_probability(fr, self.threshold, self.sense)
        why = f" ({self.why})" if self.why else ""
        head = f"{self.label} = {fr.text()} (95 % Wilson), claim {_SYM[self.sense]} {g(self.threshold)}{why}"
        if v is None:
            more = runs_to_decide(fr, self.threshold, self.sense)
            tail = (
                f"; the interval straddles the threshold: about {more} more runs at this estimate would decide it"
                if more is not None
                else "; the estimate sits on the threshold: no number of runs at this estimate decides it"
            )
            return Outcome(UNDECIDED, head + tail, more)
        return Outcome(HOLDS if v == "holds" else FAILS, head)

    def flip(self, numbers) -> dict:
        out = copy.deepcopy(numbers)
        d = numbers[self.key]
        n = max(int(d["n"]), 400)
        v = self.decide(numbers).verdict
        low_holds = self.sense == "<="
        go_high = (v == HOLDS) == low_holds
        out[self.key] = {"k": n if go_high else 0, "n": n}
        return out

    def text(self) -> str:
        return f"{self.label} {_SYM[self.sense]} {g(self.threshold)}, decided by its 95 % interval"


@dataclass(frozen=True)
class Every:
    """A universal claim. numbers[key]: a list of {"point": text, "robustness": r} (r > 0: the point
    satisfies the claim; r <= 0: a counterexample), or {"k": counterexamples, "n": points tried}.
    Holds when no point tried is a counterexample (the sentence gives how many were tried and, for
    counts, the 95 % interval of the share that would fail); budget: how the points were found."""

    key: str
    label: str
    budget: str = ""
    show: int = 6

    def decide(self, numbers) -> Outcome:
        d = numbers[self.key]
        b = f" ({self.budget})" if self.budget else ""
        if isinstance(d, dict):
            fr = fraction(d["k"], d["n"])
            if fr.k == 0:
                return Outcome(HOLDS, f"no counterexample in {fr.n} {self.label}{b}; share failing {fr.text()}")
            word = "counterexample" if fr.k == 1 else "counterexamples"
            return Outcome(FAILS, f"{fr.k} {word} in {fr.n} {self.label}{b}; share failing {fr.text()}")
        bad = sorted((p for p in d if _num(p["robustness"]) <= 0), key=lambda p: _num(p["robustness"]))
        worst = min((_num(p["robustness"]) for p in d), default=math.nan)
        if not bad:
            return Outcome(HOLDS, f"no counterexample in {len(d)} {self.label}{b}; least robustness {g(worst)}")
        listed = " · ".join(str(p["point"]) for p in bad[: self.show]) + (" …" if len(bad) > self.show else "")
        word = "counterexample" if len(bad) == 1 else "counterexamples"
        return Outcome(FAILS, f"{len(bad)} {word} in {len(d)} {self.label}{b}: {listed}; least robustness {g(worst)}")

    def flip(self, numbers) -> dict:
        out = copy.deepcopy(numbers)
        d = numbers[self.key]
        holds = self.decide(numbers).verdict == HOLDS
        if isinstance(d, dict):
            out[self.key] = {"k": 1 if holds else 0, "n": d["n"]}
        else:
            out[self.key] = [dict(p, robustness=(-0.5 if (holds and k == 0) else 0.5)) for k, p in enumerate(d)]
        return out

    def text(self) -> str:
        return f"no counterexample among the {self.label}"


@dataclass(frozen=True)
class Across:
    """``rule`` under each case of numbers[key] = {case: numbers}; axis: what the cases are."""

    key: str
    axis: str
    rule: object

    def parts(self, numbers) -> dict:
        return {c: self.rule.decide(n) for c, n in numbers[self.key].items()}

    def decide(self, numbers) -> Outcome:
        parts = self.parts(numbers)
        vs = {o.verdict for o in parts.values()}
        detail = "; ".join(f"{c}: {o.verdict} ({o.detail})" for c, o in parts.items())
        if vs == {HOLDS}:
            return Outcome(HOLDS, f"under every {self.axis}: {detail}")
        if vs == {FAILS}:
            return Outcome(FAILS, f"under no {self.axis}: {detail}")
        if HOLDS in vs and FAILS in vs:
            yes = " · ".join(c for c, o in parts.items() if o.verdict == HOLDS)
            no = " · ".join(c for c, o in parts.items() if o.verdict == FAILS)
            return Outcome(depends(f"the {self.axis}"), f"{HOLDS} under {yes}; {FAILS} under {no}. {detail}")
        return Outcome(UNDECIDED, detail)

    def flip(self, numbers) -> dict:
        out = copy.deepcopy(numbers)
        v = self.decide(numbers).verdict
        for c, o in self.parts(numbers).items():
            if v in (HOLDS, FAILS) or o.verdict != HOLDS:
                out[self.key][c] = self.rule.flip(numbers[self.key][c])
        return out

    def text(self) -> str:
        return f"under each {self.axis}: {self.rule.text()}"


@dataclass(frozen=True)
class AllOf:
    rules: tuple

    def decide(self, numbers) -> Outcome:
        outs = [r.decide(numbers) for r in self.rules]
        vs = [o.verdict for o in outs]
        detail = "; ".join(o.detail for o in outs)
        if all(v == HOLDS for v in vs):
            return Outcome(HOLDS, detail)
        if any(v == FAILS for v in vs):
            return Outcome(FAILS, detail)
        return Outcome(UNDECIDED, detail)

    def flip(self, numbers) -> dict:
        if self.decide(numbers).verdict == HOLDS:
            return self.rules[0].flip(numbers)
        out = copy.deepcopy(numbers)
        for r in self.rules:
            if r.decide(out).verdict != HOLDS:
                out = r.flip(out)
        return out

    def text(self) -> str:
        return " and ".join(r.text() for r in self.rules)


@dataclass(frozen=True)
class Claim:
    """key: identifier; statement: what is claimed; where: in the paper (or "toolkit finding");
    quantifier: over what (e.g. "for every start inside 0.95 rho(0)"); domain: the plant
    hypothesis, gains, reading and window the claim is evaluated on; evidence: what it is decided
    from (a study spec, runs, a fit, a file); rule: the decision rule; show: extra numbers shown
    (key, label, unit) that do not decide the verdict; example: evidence of the right shape (the
    tests decide it, flip it and decide again)."""

    key: str
    statement: str
    where: str
    quantifier: str
    domain: str
    evidence: str
    rule: object
    show: tuple = field(default_factory=tuple)
    example: dict = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Finding:
    """A decided claim: verdict, the sentence, the detail (numbers against thresholds), the
    rule's text, and what would decide an undecided probability (more runs)."""

    claim: Claim
    verdict: str
    sentence: str
    detail: str
    rule: str
    more: int | None = None

    def as_dict(self) -> dict:
        c = self.claim
        return {
            "key": c.key,
            "claim": c.statement,
            "where": c.where,
            "quantifier": c.quantifier,
            "domain": c.domain,
            "evidence": c.evidence,
            "rule": self.rule,
            "verdict": self.verdict,
            "sentence": self.sentence,
            "number": self.detail,
            "runs_to_decide": self.more,
        }


def decide(claim: Claim, numbers: dict) -> Finding:
    """The verdict and sentence of ``claim`` on the evidence ``numbers``."""
    o = claim.rule.decide(numbers)
    shown = "; ".join(
        f"{label} {g(numbers[k])}{(' ' + unit) if unit else ''}" for k, label, unit in claim.show if k in numbers
    )
    detail = o.detail + (f"; {shown}" if shown else "")
    sentence = f"{claim.statement} ({claim.quantifier}; {claim.domain}): {o.verdict}. {detail}."
    return Finding(claim, o.verdict, sentence, detail, claim.rule.text(), o.more)
