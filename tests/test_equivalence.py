"""The exact equivalence that claim C8 rests on: in the NLC (Eq 22) the model's beta_e
scales f_F (Eq 16) and g_F (Eq 17) alike, so beta_e x r in the controller gives the same
current as k_o / r with the feed-forward gain on dF_d/dt set to 1 / r:

    (dF_d/dt - k_o e - r f_F) / (r g_F) = ((1/r) dF_d/dt - (k_o/r) e - f_F) / g_F.

Closed loop on the paper rig (noise-free sensors, so both runs see the same signals), the
two current sequences agree to rounding; without the feed-forward gain they do not."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehbench import load_spec, simulate

NOMINAL = Path(__file__).resolve().parents[1] / "experiments" / "nominal.yaml"
BETA = 850e6  # the nominal model's beta_e [Pa]
#: agreement "to rounding": the two forms round differently (r f_F vs f_F, r g_F vs g_F),
#: and the closed loop carries those 1e-16 relative differences along; observed 2.4e-14
#: (r = 0.75) and 6.5e-15 (r = 1.5) of the peak current; the bound is 40x the larger. The
#: negative control (no feed-forward gain) differs by 1.3e-2 and 2.7e-2 of the peak.
RTOL = 1e-12


def _current(*overrides: str) -> np.ndarray:
    case = load_spec(NOMINAL, list(overrides)).base
    traj = simulate(case)
    assert traj.status == "ok"
    return traj["i_cmd"]


@pytest.mark.parametrize("r", [0.75, 1.5])
def test_beta_e_times_r_is_k_o_over_r_with_feed_forward_one_over_r(r):
    a = _current(f"controller.model.beta_e={BETA * r!r} Pa")
    b = _current(f"controller.k_o={750.0 / r!r} 1/s", f"controller.ff={1.0 / r!r}")
    peak = np.max(np.abs(a))
    assert np.max(np.abs(a - b)) <= RTOL * peak
    # negative control: the gain alone (feed-forward left at 1) is another controller
    c = _current(f"controller.k_o={750.0 / r!r} 1/s")
    assert np.max(np.abs(a - c)) > 1e-3 * peak


def test_feed_forward_one_is_the_paper_law_bitwise():
    """ff = 1 multiplies dF_d/dt by 1.0: the paper's Eq (22), bit for bit."""
    assert np.array_equal(_current(), _current("controller.ff=1"))
