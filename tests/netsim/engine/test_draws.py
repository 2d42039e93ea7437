"""netsim.engine.draws: variates from uniforms with the project's own functions.

Distribution checks use bounds computed from n (5 standard errors: a false failure about
once in 1.7 million runs), not tuned to the draws; determinism checks recompute the first
variates with the scalar functions in pure Python and pin the bits of a longer stream.
"""

import hashlib
import math

import numpy as np
import pytest
from netsim_protocol import detmath as dm

from netsim.engine import draws
from netsim.engine.rng import Streams

N = 200_000
Z = 5.0  # standard errors allowed


def gen(k=0):
    return Streams(1234).generator(99, k)  # a category no run uses: test-only stream


def test_normal_moments_and_one_sigma_share():
    z = draws.standard_normal(gen(), N)
    assert z.shape == (N,)
    assert abs(math.fsum(z.tolist()) / N) < Z / math.sqrt(N)
    var = math.fsum((z * z).tolist()) / N
    assert abs(var - 1.0) < Z * math.sqrt(2.0 / N)  # var of z^2 is 2
    p = math.erf(1 / math.sqrt(2))  # P(|z| < 1)
    share = np.count_nonzero(np.abs(z) < 1.0) / N
    assert abs(share - p) < Z * math.sqrt(p * (1 - p) / N)
    # Both halves of each Box-Muller pair are normal (cos and sin outputs).
    for half in (z[0::2], z[1::2]):
        assert abs(math.fsum(half.tolist()) / len(half)) < Z / math.sqrt(len(half))


def test_normal_loc_scale_and_shape():
    x = draws.normal(gen(1), 3.0, 0.5, (400, 500))
    assert x.shape == (400, 500)
    n = x.size
    assert abs(math.fsum(x.ravel().tolist()) / n - 3.0) < Z * 0.5 / math.sqrt(n)


def test_exponential_moments():
    scale = 2.5
    x = draws.exponential(gen(2), scale, N)
    assert (x >= 0).all() and not np.signbit(x).any()
    mean = math.fsum(x.tolist()) / N
    assert abs(mean - scale) < Z * scale / math.sqrt(N)
    var = math.fsum(((x - scale) ** 2).tolist()) / N
    assert abs(var - scale**2) < Z * scale**2 * math.sqrt(8.0 / N)  # var of (x - mu)^2 is 8


def test_uniform_range_and_mean():
    x = draws.uniform(gen(3), -2.0, 6.0, N)
    assert x.min() >= -2.0 and x.max() < 6.0
    assert abs(math.fsum(x.tolist()) / N - 2.0) < Z * (8.0 / math.sqrt(12)) / math.sqrt(N)
    one = draws.uniform_one(gen(3), -2.0, 6.0)
    assert isinstance(one, float) and one == x[0]


def test_first_variates_equal_the_scalar_recipe():
    # Recomputed from the same uniforms with math.sqrt and the scalar detmath functions.
    u = gen(4).random(6).tolist()
    z = draws.standard_normal(gen(4), 5)
    want = []
    for u1, u2 in zip(u[0::2], u[1::2], strict=True):
        rho = math.sqrt(-2.0 * dm.log(1.0 - u1))
        s, c = dm.sincos(draws.TWO_PI * u2)
        want += [rho * c, rho * s]
    assert z.tolist() == want[:5]  # == on floats: bit for bit (no NaN here)
    e = draws.exponential(gen(4), 7.0, 3)
    assert e.tolist() == [0.0 - 7.0 * dm.log(1.0 - v) for v in u[:3]]


def test_box_muller_rows_are_per_generator_streams():
    rows = np.stack([gen(10 + k).random(draws.normal_uniforms(7)) for k in range(3)])
    block = draws.box_muller(rows)[:, :7]
    for k in range(3):
        assert block[k].tobytes() == draws.standard_normal(gen(10 + k), 7).tobytes()
    with pytest.raises(ValueError):
        draws.box_muller(np.zeros(3))


def test_fixed_seed_fixed_bits():
    # PCG64 and the IEEE operations are exact, so these bits are the same on every machine
    # and interpreter; a change here changes every run (re-pin only on purpose).
    g = gen(20)
    blob = (draws.standard_normal(g, 1001).tobytes() + draws.exponential(g, 1.0, 1000).tobytes()
            + draws.uniform(g, -1.0, 1.0, 1000).tobytes())
    assert hashlib.sha256(blob).hexdigest()[:16] == PINNED


PINNED = "ca3776bda4db185f"
