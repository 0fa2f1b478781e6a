"""Every metric moves within its tolerance under a rounding-level change of the trace.

The perturbation: each channel c of a simulated trace (F, F_ref, i, x) gets seeded
Gaussian noise of standard deviation ``1e-12 max|c|``, the size of rounding in a
simulation whose state has that scale (the ``-j 1`` and ``-j 2`` runs of the reference
integrator differed by 3e-13 relative). Tolerances (docs/metrics.md, "Robustness"):

- continuous metrics: ``1e-9 max(|value|, scale)``, the scale being the unit's natural
  size on this rig (the 3 kN step for N and N s, 100 % for %, 1 ms, the sample period,
  for s, the 50 mA rated current, 1 mm): 1000 times the perturbation, far below any
  physical change a baseline has to see;
- counts (band_exits, oscillates, oscillation_count, chatter_rate_hz) and peak_time_s:
  not at all.

Negative control: the former chatter definition (raw sign changes of i) does move.
"""

import math

import numpy as np
import pytest

from ehbench import load_spec, simulate
from ehbench.sim.metrics import ALL_METRIC_KEYS, run_metrics

REL = 1e-12  #: perturbation, relative to each channel's peak magnitude [-]
TOL = 1e-9  #: allowed move of a continuous metric, relative [-]
SEEDS = (1, 2, 3)
#: natural size of each unit (see the module docstring)
SCALE = {"_pct": 100.0, "_s": 1e-3, "_N": 3e3, "_Ns": 3e3, "_mA": 50.0, "_mm": 1.0}
EXACT = {"band_exits", "oscillates", "oscillation_count", "chatter_rate_hz", "peak_time_s"}

#: (spec, overrides): the nominal NLC and its reference-integrator rerun (robustness.yaml's
#: integrator_check group), k_o at the ends of the sweep (2000: a limit cycle at the
#: current limit), the PID and the LSFI
CASES = [
    ("robustness", []),
    ("robustness", ["sim.integrator=reference"]),
    ("robustness", ["controller.k_o=250"]),
    ("robustness", ["controller.k_o=1000"]),
    ("robustness", ["controller.k_o=2000"]),
    ("comparison", ["controller.kind=pid"]),
    ("comparison", ["controller.kind=lsfi"]),
]


def _base(key: str) -> str:
    return key.removesuffix("_down")


def _scale(key: str) -> float:
    return next(v for suffix, v in SCALE.items() if _base(key).endswith(suffix))


@pytest.fixture(scope="module", params=CASES, ids=lambda c: " ".join([c[0], *c[1]]))
def trace(request):
    spec, overrides = request.param
    traj = simulate(load_spec(f"experiments/{spec}.yaml", overrides).base)
    t = traj["t"]
    t_end = t[0] + (traj.n_planned - 1) * (t[1] - t[0])
    return t, {c: traj[c] for c in ("F", "F_d", "i", "x_p")}, traj.events, t_end


def _perturbed(channels, seed):
    rng = np.random.default_rng(seed)
    return {
        c: v + REL * np.max(np.abs(v)) * rng.standard_normal(v.size) for c, v in channels.items()
    }


def _metrics(t, ch, events, t_end):
    return run_metrics(t, ch["F"], ch["F_d"], ch["i"], ch["x_p"], events, t_end=t_end)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


def test_every_metric_moves_within_its_tolerance(trace):
    t, ch, events, t_end = trace
    m0 = _metrics(t, ch, events, t_end)
    for seed in SEEDS:
        m = _metrics(t, _perturbed(ch, seed), events, t_end)
        for key in ALL_METRIC_KEYS:
            a, b = m0[key], m[key]
            if _base(key) in EXACT:
                assert _same(a, b), (key, seed, a, b)
            elif math.isnan(a) or math.isnan(b):
                assert _same(a, b), (key, seed, a, b)
            else:
                assert abs(b - a) <= TOL * max(abs(a), _scale(key)), (key, seed, a, b)


def _raw_sign_changes_hz(t, i):
    """The former chatter_rate_hz: every sign change of i, exact zeros skipped [1/s]."""
    s = np.sign(i)
    s = s[s != 0]
    return float(np.count_nonzero(s[1:] != s[:-1])) / float(t[-1] - t[0])


def test_negative_control_raw_sign_changes_move():
    """On the reference-integrator run the removal hold's current is ~1e-16 A: its raw
    sign changes are decided by rounding and move under the same perturbation."""
    spec = load_spec("experiments/robustness.yaml", ["sim.integrator=reference"]).base
    traj = simulate(spec)
    t, i = traj["t"], traj["i"]
    late = t > traj.events[-1].t0  # the removal step's window, to the end of the run
    base = _raw_sign_changes_hz(t[late], i[late])
    moved = [_raw_sign_changes_hz(t[late], _perturbed({"i": i}, seed)["i"][late]) for seed in SEEDS]
    assert any(abs(r - base) > 1.0 for r in moved), (base, moved)
    # the metric as defined now does not
    m0 = run_metrics(t, traj["F"], traj["F_d"], i, traj["x_p"], traj.events)
    for seed in SEEDS:
        ip = _perturbed({"i": i}, seed)["i"]
        m = run_metrics(t, traj["F"], traj["F_d"], ip, traj["x_p"], traj.events)
        assert m["chatter_rate_hz_down"] == m0["chatter_rate_hz_down"]
