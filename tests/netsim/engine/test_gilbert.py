"""Gilbert-Elliott burst loss through the medium: loss rate p/(p+r), mean burst 1/r."""

import numpy as np
import pytest

from netsim.engine import GilbertElliott

from .helpers import small_sim

# Each test runs on the compiled medium and on the reference (conftest.py, decision 0990).
pytestmark = pytest.mark.usefixtures("both_media")


def _bursts(lost: np.ndarray) -> np.ndarray:
    edges = np.diff(np.concatenate([[0], lost.astype(np.int8), [0]]))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


# Frames per case: the loss indicator is correlated (lag-1 correlation 1 - p - r), so the
# effective sample is n (p + r) / (2 - p - r); these n give a relative error of the loss rate
# of 1.2 % and 1.0 % and of the mean burst under 1 %: 5 % is >= 4 sigma.
@pytest.mark.parametrize(("p", "r", "n"), [(0.05, 0.25, 200_000), (0.1, 0.4, 120_000)])
def test_gilbert_elliott_loss_rate_and_mean_burst(p, r, n):
    sim = small_sim([[0.0, 0.0], [1.0, 0.0]], gilbert=GilbertElliott(p=p, r=r), seed=11)
    sim.add_traffic(0, np.arange(n, dtype=np.int64) * 1000, bytes(10))
    sim.run(n * 1000 + 10_000)
    rec = sim.receptions_df()
    assert len(rec) == n
    lost = (rec.outcome == "burst_loss").to_numpy()
    rate = lost.mean()
    assert abs(rate - p / (p + r)) / (p / (p + r)) < 0.05
    mean_burst = _bursts(lost).mean()
    assert abs(mean_burst - 1.0 / r) / (1.0 / r) < 0.05
    # Losses really come in bursts: far more consecutive pairs than independence gives.
    pairs = np.mean(lost[1:] & lost[:-1])
    assert pairs > 2 * rate * rate


def test_links_have_independent_chains():
    sim = small_sim([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], gilbert=GilbertElliott(0.1, 0.3))
    sim.add_traffic(0, np.arange(2000, dtype=np.int64) * 1000, bytes(10))
    sim.run(2_100_000)
    rec = sim.receptions_df()
    a = (rec[rec.receiver == 1].outcome == "burst_loss").to_numpy()
    b = (rec[rec.receiver == 2].outcome == "burst_loss").to_numpy()
    assert not np.array_equal(a, b)


def test_bad_gilbert_parameters_are_rejected():
    from netsim.errors import UsageError

    with pytest.raises(UsageError, match=r"Gilbert-Elliott p = 1.5; allowed: a number in 0.0..1.0"):
        GilbertElliott(p=1.5, r=0.1)
    with pytest.raises(UsageError, match="p \\+ r"):
        GilbertElliott(p=0.0, r=0.0)
