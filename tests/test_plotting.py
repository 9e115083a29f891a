"""Run figures draw what a record holds, with no case per controller name: the funnel
comes from the record in any of the layouts its meta has had, a law without W^ or sigma^ is drawn
without error, and a run keeps its colour across figures."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from toolkit import plotting
from toolkit.record import RunRecord

T = np.linspace(0.0, 1.0, 101)


def _record(meta=None, signals=None) -> RunRecord:
    qd = 0.1 * np.sin(2.5 * T)[:, None] * np.ones(2)
    q = qd + 0.01
    z = np.zeros_like(q)
    u = np.ones((len(T) - 1, 2))
    return RunRecord(T, q, z, z, qd, z, z, u, u, signals or {}, {"complete": True, **(meta or {})})


RHO = (0.2 - 0.005) * np.exp(-4.0 * T) + 0.005
_P = lambda v, unit: {"value": v, "unit": unit, "source": "test"}  # noqa: E731
LAYOUTS = {
    "scenario, plain numbers": {"scenario": {"funnel": {"rho_0": 0.2, "rho_ss": 0.005, "alpha": 4.0}}},
    "record funnel, value lists": {
        "funnel": {"rho_0": _P([0.2, 0.2], "rad"), "rho_ss": _P([0.005, 0.005], "rad"), "alpha": _P([4, 4], "1/s")}
    },
    "controller parameters, per-joint Params": {
        "controller": {
            "parameters": {
                "funnel": {
                    "rho_0": [_P(0.2, "rad")] * 2,
                    "rho_ss": [_P(0.005, "rad")] * 2,
                    "alpha": [_P(4.0, "1/s")] * 2,
                }
            }
        }
    },
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_rho_from_the_record_meta(layout):
    rho = plotting.rho_of(_record(LAYOUTS[layout]))
    assert rho is not None, f"no funnel found in the layout '{layout}'"
    assert_allclose(rho, np.stack([RHO, RHO], 1), rtol=1e-12, err_msg=layout)


def test_rho_from_a_signal_and_none_without_one():
    sig = np.stack([RHO, RHO], 1)[:-1]  # K rows (sampled at t_0 .. t_K-1)
    rho = plotting.rho_of(_record(signals={"rho": sig}))
    assert rho.shape == (len(T), 2), rho.shape
    assert_allclose(rho[:-1], sig, rtol=0, atol=0, err_msg="the recorded rho is used as it is")
    assert plotting.rho_of(_record()) is None, "a record without a funnel has no rho"


def test_adaptation_figure_draws_only_the_signals_each_run_has():
    w = np.ones((len(T) - 1, 2))
    runs = {
        "with_both": _record(signals={"W_norm": w, "sigma_hat": w}),
        "with_W": _record(signals={"W_norm": w}),
        "none": _record(),
    }
    fig = plotting.adaptation_figure(runs)  # used to raise KeyError for a law without W_norm
    lines = {ax.get_ylabel(): len(ax.lines) for ax in fig.axes}
    plotting.plt.close(fig)
    assert lines["‖Ŵ_1‖ [-]"] == 2 and lines["σ̂_1 [rad/s²]"] == 1, lines


def test_a_run_keeps_its_colour_and_runs_differ():
    a, b = plotting.colour_of("test-run-a"), plotting.colour_of("test-run-b")
    assert a != b and plotting.colour_of("test-run-a") == a
    fig = plotting.xi_figure({"test-run-b": _record(LAYOUTS["scenario, plain numbers"]), "nofunnel": _record()})
    drawn = {line.get_color() for ax in fig.axes for line in ax.lines}
    title = fig.axes[0].get_title(loc="left")
    plotting.plt.close(fig)
    assert b in drawn, f"xi figure did not use the run's colour {b}: {drawn}"
    assert "nofunnel" in title, f"a run without a funnel must be named as left out: {title!r}"
