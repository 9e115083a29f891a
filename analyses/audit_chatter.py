"""Chattering in three measures (toolkit.metrics: TV(u), high-frequency RMS of u about a 51 ms
moving average, fraction of steps with |du| > 1 N m; all over 2-10 s) for every law under every
plant hypothesis, and the paper's claim (Fig. 6: "the proposed BSMC does not undergo severe
chattering inputs unlike the FTSMC system") judged per measure."""

from __future__ import annotations

from audit_common import Context, fmt, item
from audit_hypotheses import hypothesis_runs

from toolkit.io import write_csv
from toolkit.metrics import HF_WINDOW, JUMP_THRESHOLD, rms_window, run_metrics
from toolkit.stats import fraction

MEASURES = ("chatter_tv_u", "chatter_hf_rms_u", "chatter_jump_fraction")
UNITS = {"chatter_tv_u": "N m", "chatter_hf_rms_u": "N m", "chatter_jump_fraction": "1"}


def item_chattering(ctx: Context) -> dict:
    runs = hypothesis_runs(ctx)
    rows, table = [], {}
    for h, rr in runs.items():
        table[h] = {}
        for name, rec in rr.items():
            m = run_metrics(rec)
            table[h][name] = {k: [x[k] for x in m] for k in MEASURES}
            lo, hi = rms_window(rec)
            tu = rec.t[: len(rec.u)]
            n = max(int(((tu >= lo - 1e-12) & (tu <= hi + 1e-12)).sum()) - 1, 0)  # steps of du in the window
            for j in range(2):
                fr = fraction(round(m[j]["chatter_jump_fraction"] * n), n)
                rows.append([h, name, j + 1, rec.complete, *[m[j][k] for k in MEASURES], fr.k, fr.n, fr.lo, fr.hi])
    write_csv(
        ctx.out / "chattering.csv",
        ["hypothesis", "run", "joint", "complete", "tv_u_2_10s_N_m", f"hf_rms_u_{HF_WINDOW}ms_2_10s_N_m"]
        + [f"jump_fraction_du_gt_{JUMP_THRESHOLD:g}_N_m_2_10s", "jump_steps_k", "steps_n", "jump_ci_lo", "jump_ci_hi"],
        rows,
    )
    cases = {
        f"{k.removeprefix('chatter_')} [{UNITS[k]}], ({h[0]})": {"bsmc": t["bsmc"][k], "ftsmc": t["ftsmc"][k]}
        for h, t in table.items()
        for k in MEASURES
    }
    return item(
        "chattering, three measures (Fig. 6)",
        "BSMC's inputs chatter less than FTSMC's (Fig. 6); measured over 2-10 s: TV(u) [N m], RMS of u about its "
        f"{HF_WINDOW}-sample moving average [N m], fraction of steps with |du| > {JUMP_THRESHOLD:g} N m [1]",
        {"measures": table},
        "SMC's measures: "
        + "; ".join(f"({h[0]}) " + ", ".join(f"{k} {fmt(t['smc'][k], 3)}" for k in MEASURES) for h, t in table.items()),
        claims=[("bsmc-smoother", {"cases": cases})],
        table="chattering.csv",
    )


def variants(ctx: Context) -> list:
    """The runs this module's items make (those of the plant hypotheses)."""
    import audit_hypotheses

    return audit_hypotheses.variants(ctx)


ITEMS = (item_chattering,)
