"""Parameters of the paper's scenario, each value with its unit and provenance.

Provenance strings follow ``toolkit/PAPER.md`` (last section):
``paper: <where>`` (printed in the paper), ``reading: <why>`` (the paper is ambiguous
or silent and this is the natural reading), ``choice: <rule>`` (not in the paper).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

__all__ = ["Param", "ArmParams", "PAPER_ARM"]


@dataclass(frozen=True)
class Param:
    """One scalar parameter.

    value: the number, in SI units given by ``unit`` (or, for a choice, a string or a bool;
        None where the value is derived when a run is built, e.g. M_n from the loaded model).
    unit: SI unit string, e.g. ``"kg"``, ``"m"``, ``"m/s^2"``.
    source: provenance, ``"paper: ..."``, ``"reading: ..."`` or ``"choice: ..."``.
    """

    value: float | int | str | bool | None
    unit: str
    source: str

    def __float__(self) -> float:
        return float(self.value)


@dataclass(frozen=True)
class ArmParams:
    """The two-link arm of eq. 40 (point masses at the distal ends of the links).

    m1, m2: link masses [kg]; L1, L2: link lengths [m]; g: gravity [m/s^2].
    """

    m1: Param
    m2: Param
    L1: Param
    L2: Param
    g: Param

    def values(self) -> dict[str, float]:
        """Plain ``{name: value}`` in SI units."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    def as_dict(self) -> dict[str, dict]:
        """``{name: {"value", "unit", "source"}}`` for metadata and reports."""
        return {
            f.name: {"value": p.value, "unit": p.unit, "source": p.source}
            for f in fields(self)
            for p in [getattr(self, f.name)]
        }


PAPER_ARM = ArmParams(
    m1=Param(12.1, "kg", "paper: Table 1 (link mass m1)"),
    m2=Param(3.59, "kg", "paper: Table 1 (link mass m2)"),
    L1=Param(0.3, "m", "paper: Table 1 (link length L1, printed under 'mass')"),
    L2=Param(0.41, "m", "paper: Table 1 (link length L2, printed under 'mass')"),
    g=Param(9.81, "m/s^2", "reading: not given in the paper; standard gravity"),
)
