"""The pulse stage's disc kernel (``pulses._disc_radii``) gives exactly the floats of the numpy rule
it replaced (``pulses.disc_radii_numpy``): same centres, radii and LED offsets, bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.host.receiver.pulses import _disc_radii, disc_radii_numpy

coord = st.floats(min_value=-50.0, max_value=700.0, allow_nan=False)


@st.composite
def discs(draw):
    n_others = draw(st.integers(1, 12))
    xy = np.array([[draw(coord), draw(coord)] for _ in range(n_others)], dtype=float)
    rank = np.array([draw(st.integers(0, 2)) for _ in range(n_others)], dtype=np.int64)
    oi = np.array(draw(st.permutations(range(n_others)))[: draw(st.integers(1, n_others))], dtype=np.int64)
    rad = np.array([draw(st.floats(0.0, 10.0)) for _ in oi], dtype=float)
    return xy, rank, oi, rad


@settings(max_examples=200, deadline=None)
@given(discs(), st.sampled_from([(5.0, 8.0), (2.0, 3.5), (1.0, 12.0)]))
def test_disc_kernel_equals_numpy_rule(d, bounds):
    xy, rank, oi, rad = d
    r_min, r_max = bounds
    n = oi.size
    prow = np.arange(n, dtype=np.int32)[::-1].copy()
    pcx, pcy, pr = np.empty(n), np.empty(n), np.empty(n)
    cx, cy, off = np.zeros(n), np.zeros(n), np.zeros(n)
    cap = _disc_radii(xy, rank, oi, rad, r_min, r_max, 2.0, 0.6, prow, pcx, pcy, pr, cx, cy, off)
    ecx, ecy, er = disc_radii_numpy(xy, rank, oi, rad, r_min, r_max)
    assert pcx.tobytes() == ecx.tobytes() and pcy.tobytes() == ecy.tobytes() and pr.tobytes() == er.tobytes()
    assert cx[prow].tobytes() == ecx.tobytes() and cy[prow].tobytes() == ecy.tobytes()
    assert off[prow].tobytes() == np.maximum(2.0, 0.6 * er).tobytes()
    assert cap == int(np.sum((2 * np.ceil(er) + 2) ** 2))


def test_disc_kernel_bounds_by_ranked_neighbours_only():
    """A ranked (locked) disc is shrunk by tracks of at least its rank only; an unranked one by all."""
    xy = np.array([[100.0, 100.0], [104.0, 100.0], [130.0, 100.0]])
    rank = np.array([1, 0, 1], dtype=np.int64)
    oi = np.array([0, 1], dtype=np.int64)
    rad = np.array([5.0, 5.0])
    pcx, pcy, pr = np.empty(2), np.empty(2), np.empty(2)
    z = np.zeros(2)
    _disc_radii(xy, rank, oi, rad, 5.0, 8.0, 2.0, 0.6, np.arange(2, dtype=np.int32), pcx, pcy, pr, z, z.copy(), z.copy())
    assert pr[0] == 8.0  # its nearest ranked neighbour is 30 px away: 0.45 x 30 > 8
    assert pr[1] == 0.45 * 4.0  # the unranked one is bounded by the LED 4 px away
