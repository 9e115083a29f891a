"""Benchmark of the compiled serial-chain plant (not a test: timings are reported, never asserted).

Time per call of the plant's ``accel`` (ABA), ``gravity`` and ``inverse`` (RNEA), called from
a compiled loop that copies each of 64 stored states into fixed buffers first (copy included),
for a chain of n repeated links (n = 2, 4, 6, 7, 8, 10, 12; joint axes z, y, x in turn, 0.1 m
apart, 1 kg links) and for the Panda (fingers locked) and the UR5. Beside them: the alternative
forward dynamics RNEA (bias) + CRBA + Cholesky, compiled the same way; Pinocchio's ``aba``,
``rnea`` and ``computeGeneralizedGravity`` called from Python once per state (the Python call
overhead included) and ``abaInParallel`` / ``rneaInParallel`` (its own C++ loop, 1 thread); and,
when MuJoCo is installed, MuJoCo's ``mj_step`` with the RK4 integrator on the same URDF (open
loop, no control, contacts and constraints (joint limits) disabled, zero joint damping), whose
step evaluates the forward dynamics four times. Medians over repeats, the cases timed in turn in
each repeat; the shortest of the repeats too (the machine is shared: the least disturbed). The
growth of each cost with n is the least-squares slope of log(time) against log(n) over the
repeated-link chains.

    python analyses/bench_chain.py [--calls N] [--repeat R] [--out DIR]
Writes ``results/bench/bench_chain.json``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree
from numba import njit

from toolkit.batch import _plant_chain as plant
from toolkit.io import write_json
from toolkit.model import load_model
from toolkit.robots import example_robot_data_urdf, repeated_chain_urdf

SIZES = (2, 4, 6, 7, 8, 10, 12)
ARMS = {
    "panda": ("panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2")),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", ()),
}
N_STORED = 64  # states the compiled loops cycle through


@njit(cache=False)
def _accel_crba(pm, ws, M, q, v, tau, out):
    """The alternative forward dynamics: C v + G by the RNEA, M by the CRBA, Cholesky solve."""
    n = int(pm[0])
    plant._rnea(pm, ws, q, v, v, False, out)
    plant._crba(pm, ws, n, M)
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        d = math.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= M[i, k] * M[j, k]
            M[i, j] = s / d
    for i in range(n):
        s = tau[i] - out[i]
        for k in range(i):
            s -= M[i, k] * out[k]
        out[i] = s / M[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= M[k, i] * out[k]
        out[i] = s / M[i, i]


@njit(cache=False)
def _pick(src, s, dst):
    """dst[:] = src[s] (the loops pass the plant fixed buffers, as a run loop does)."""
    for j in range(dst.shape[0]):
        dst[j] = src[s, j]


@njit(cache=False)
def _loop(which, pm, ws, Q, V, X, calls):
    """calls calls of one function (0 accel, 1 RNEA + CRBA + Cholesky, 2 inverse, 3 gravity) at the
    stored states Q [rad], V [rad/s], X (tau [N m] or a [rad/s^2]) in turn."""
    n = int(pm[0])
    q, v, x, out, M = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n))
    acc = 0.0
    for k in range(calls):
        s = k % Q.shape[0]
        _pick(Q, s, q)
        _pick(V, s, v)
        _pick(X, s, x)
        if which == 0:
            plant.aba(pm, ws, q, v, x, out)
        elif which == 1:
            _accel_crba(pm, ws, M, q, v, x, out)
        elif which == 2:
            plant.inverse(pm, ws, q, v, x, out)
        else:
            plant.gravity(pm, ws, q, out)
        acc += out[0]
    return acc


def mujoco_step(xml: str, steps: int):
    """A function making ``steps`` mj_step calls (RK4, contacts and constraints off) from rest on
    the URDF text, or None without MuJoCo."""
    try:
        import mujoco
    except ImportError:
        return None
    root = etree.fromstring(xml.encode())
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    for joint in root.findall("joint"):
        for sub in ("dynamics", "mimic"):
            for el in joint.findall(sub):
                joint.remove(el)
    extra = etree.SubElement(root, "mujoco")
    etree.SubElement(extra, "compiler", discardvisual="true", fusestatic="false", balanceinertia="false",
                     inertiafromgeom="false")  # fmt: skip
    m = mujoco.MjModel.from_xml_string(etree.tostring(root, encoding="unicode"))
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    d = mujoco.MjData(m)

    def run():
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, nstep=steps)

    return run


def _locked_xml(rel: str, lock) -> str:
    """The arm's URDF text with the locked joints fixed (a finger locked at 0 m is the identity)."""
    root = etree.parse(str(example_robot_data_urdf(rel))).getroot()
    for joint in root.findall("joint"):
        if joint.get("name") in lock:
            joint.set("type", "fixed")
    return etree.tostring(root, encoding="unicode")


def time_model(model: pin.Model, xml: str, calls: int, repeat: int) -> dict:
    """Median times per call [s] of every case on one model, and under "best" the shortest."""
    n = model.nv
    pm = plant.chain_row(model)
    ws = plant.workspace(pm)
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (N_STORED, n))
    v = rng.uniform(-3.0, 3.0, (N_STORED, n))
    a = rng.uniform(-5.0, 5.0, (N_STORED, n))
    d = model.createData()
    tau = np.array([pin.rnea(model, d, q[s], v[s], a[s]) for s in range(N_STORED)])
    cases = []  # (key, function, calls it makes)
    for which, (key, third) in enumerate(
        (("accel (ABA)", tau), ("accel (RNEA+CRBA+Cholesky)", tau), ("inverse (RNEA)", a), ("gravity", a))
    ):
        cases.append((key, lambda w=which, x=third: _loop(w, pm, ws, q, v, x, calls), calls))

    def per_state(f):
        def run():
            for s in range(N_STORED):
                f(s)

        return run

    cases += [
        ("pin.aba from Python", per_state(lambda s: pin.aba(model, d, q[s], v[s], tau[s])), N_STORED),
        ("pin.rnea from Python", per_state(lambda s: pin.rnea(model, d, q[s], v[s], a[s])), N_STORED),
        (
            "pin.computeGeneralizedGravity from Python",
            per_state(lambda s: pin.computeGeneralizedGravity(model, d, q[s])),
            N_STORED,
        ),
    ]
    pool, reps = pin.ModelPool(model, 1), max(1, calls // (10 * N_STORED))
    Qb, Vb, Tb, Ab = (np.tile(x, (reps, 1)).T.copy() for x in (q, v, tau, a))
    cases += [
        ("pin.abaInParallel, 1 thread", lambda: pin.abaInParallel(1, pool, Qb, Vb, Tb), Qb.shape[1]),
        ("pin.rneaInParallel, 1 thread", lambda: pin.rneaInParallel(1, pool, Qb, Vb, Ab), Qb.shape[1]),
    ]
    steps = max(1000, calls // 10)
    step = mujoco_step(xml, steps)
    if step is not None:
        cases.append(("mujoco mj_step RK4", step, steps))
    times = {key: [] for key, _, _ in cases}
    for _, f, _ in cases:
        f()  # compile, warm up
    for _ in range(repeat):  # round robin: a busy spell of the machine hits every case alike
        for key, f, count in cases:
            t0 = time.perf_counter()
            f()
            times[key].append((time.perf_counter() - t0) / count)
    res = {"n": n, "best": {key: min(t) for key, t in times.items()}}
    res.update({key: statistics.median(t) for key, t in times.items()})
    res.setdefault("mujoco mj_step RK4", None)
    return res


COLUMNS = (
    ("accel (ABA)", "accel"),
    ("accel (RNEA+CRBA+Cholesky)", "CRBA+Chol"),
    ("inverse (RNEA)", "inverse"),
    ("gravity", "gravity"),
    ("pin.aba from Python", "pin.aba*"),
    ("pin.rnea from Python", "pin.rnea*"),
    ("pin.computeGeneralizedGravity from Python", "pin.G*"),
    ("pin.abaInParallel, 1 thread", "pin.abaPar"),
    ("pin.rneaInParallel, 1 thread", "pin.rneaPar"),
    ("mujoco mj_step RK4", "mj_step RK4"),
)


def growth(rows: list[dict], key: str) -> float:
    """Least-squares slope of log(time) against log(n)."""
    n = np.log([r["n"] for r in rows])
    t = np.log([r[key] for r in rows])
    return float(np.polyfit(n, t, 1)[0])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--calls", type=int, default=100_000, help="compiled calls per timing (default 100000)")
    p.add_argument("--repeat", type=int, default=7, help="timings per case; the median is reported (default 7)")
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    args = p.parse_args(argv)
    if args.calls < 1 or args.repeat < 1:
        print("bench_chain: error: --calls and --repeat must be positive", file=sys.stderr)
        return 2
    rows = []
    for n in SIZES:
        xml = repeated_chain_urdf(n)
        rows.append({"model": f"chain{n}", **time_model(pin.buildModelFromXML(xml), xml, args.calls, args.repeat)})
    for name, (rel, lock) in ARMS.items():
        robot = load_model(example_robot_data_urdf(rel), geometry=False, lock=list(lock), chain=True)
        rows.append({"model": name, **time_model(robot.model, _locked_xml(rel, lock), args.calls, args.repeat)})
    print("time per call [us]; * = called from Python once per state, the call overhead included;")
    print("Par = Pinocchio's batched C++ loop (abaInParallel / rneaInParallel, 1 thread), per state;")
    print("mj_step RK4: one step (4 forward dynamics), contacts and constraints off")
    print(f"{'model':<8} {'n':>3} " + " ".join(f"{short:>11}" for _, short in COLUMNS) + f" {'mj_step/s':>11}")
    for r in rows:
        cells = " ".join("{:>11}".format("-" if r[k] is None else f"{r[k] * 1e6:.3f}") for k, _ in COLUMNS)
        mj = r["mujoco mj_step RK4"]
        print(f"{r['model']:<8} {r['n']:>3} {cells} {('-' if mj is None else f'{1 / mj:,.0f}'):>11}")
    own = [k for k, _ in COLUMNS[:4]]
    print("shortest of the repeats [us]:")
    print(f"{'model':<8} {'n':>3} " + " ".join(f"{short:>11}" for _, short in COLUMNS[:4]))
    for r in rows:
        print(f"{r['model']:<8} {r['n']:>3} " + " ".join(f"{r['best'][k] * 1e6:>11.3f}" for k in own))
    chains = [r for r in rows if r["model"].startswith("chain")]
    slopes = {k: growth(chains, k) for k in own}
    slopes_best = {k: growth([{"n": r["n"], k: r["best"][k]} for r in chains], k) for k in own}
    for k in own:
        print(
            f"growth with n (repeated-link chains, n = {SIZES[0]}..{SIZES[-1]}): {k} ~ n^{slopes[k]:.2f} "
            f"(medians), n^{slopes_best[k]:.2f} (shortest)"
        )
    write_json(Path(args.out) / "bench_chain.json", {"calls": args.calls, "repeat": args.repeat, "rows": rows,
                                                      "growth_exponent": slopes,
                                                      "growth_exponent_shortest": slopes_best})  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
