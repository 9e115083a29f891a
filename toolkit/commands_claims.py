"""``scorbot falsify CLAIM``: a universal claim decided by a search for its worst case
(toolkit.falsify), the worst case stored as a scenario and a record, and the claim's verdict
(toolkit.claims_registry) on the search's points."""

from __future__ import annotations

__all__ = ["add_claims_parser", "cmd_falsify"]


def add_claims_parser(sub, parser_class) -> None:
    from .falsify import PROBLEMS

    f = sub.add_parser("falsify", help="search a universal claim's worst case (differential evolution)")
    f.add_argument("claim", metavar="CLAIM", choices=PROBLEMS, help=f"one of: {', '.join(PROBLEMS)}")
    f.add_argument("--budget", type=int, default=200, help="runs of the search (default 200)")
    f.add_argument("--seed", type=int, default=0, help="the optimiser's seed (default 0)")
    f.add_argument("--out", default="results/falsify", metavar="DIR", help="output folder (default results/falsify)")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.set_defaults(func=cmd_falsify)


def cmd_falsify(args) -> dict:
    from .claims_registry import decide_key
    from .falsify import falsify

    if args.seed < 0:
        from .errors import InputError

        raise InputError(f"--seed must be >= 0, got {args.seed}")
    d = falsify(args.claim, args.out, args.budget, args.seed)
    f = decide_key(args.claim, {"points": d["points"]})
    out = {k: v for k, v in d.items() if k != "points"} | {"verdict": f.verdict, "sentence": f.sentence}
    if not args.json:
        print(f.sentence[:2000])
        print(
            f"worst case: {d['worst_point']} (robustness {d['worst_robustness']:.6g}); scenario "
            f"{args.out}/{args.claim}/worst.json, record {args.out}/{args.claim}/worst.npz; replayed max |xi| "
            f"{d['replay_max_abs_xi']:.12g}"
        )
    return out
