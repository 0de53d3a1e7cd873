import numpy as np

from npulse.host.learn.features import (MIN_SCALE_PX, N_FEATURES, denormalise, make_points, normalise,
                                        pixel_counts, refine, select_pixels, window_points)


def test_pixel_counts_ignores_events_outside():
    c = pixel_counts(np.array([0, 1, 1, 5000]), np.array([0, 0, 0, 0]), 4, 2)
    assert c.tolist() == [1, 2, 0, 0, 0, 0, 0, 0]


def test_selection_keeps_the_busiest_pixels_deterministically():
    counts = np.zeros(100, dtype=np.int64)
    counts[[3, 10, 20, 30, 40]] = [5, 9, 1, 9, 7]
    pix, c = select_pixels(counts, 3)
    assert sorted(pix.tolist()) == [10, 30, 40] and sorted(c.tolist()) == [7, 9, 9]
    counts[:] = 1  # all tied: the hash decides, always the same way
    a, _ = select_pixels(counts, 10)
    b, _ = select_pixels(counts.copy(), 10)
    assert a.tolist() == b.tolist() and len(set(a.tolist())) == 10


def test_points_are_normalised_and_padded():
    rng = np.random.default_rng(0)
    x = rng.integers(100, 140, 500)
    y = rng.integers(200, 230, 500)
    ps, counts = window_points(x, y, 320, 240, 2000)  # fewer active pixels than points: repeats
    assert ps.pts.shape == (2000, N_FEATURES) and ps.pts.dtype == np.float32
    n = ps.n_pixels
    w = ps.pts[:n, 2]
    assert abs(np.average(ps.pts[:n, 0], weights=w)) < 1e-5 and abs(np.average(ps.pts[:n, 1], weights=w)) < 1e-5
    assert np.average(ps.pts[:n, 0] ** 2 + ps.pts[:n, 1] ** 2, weights=w) == np.float32(1.0) or \
        abs(np.average(ps.pts[:n, 0] ** 2 + ps.pts[:n, 1] ** 2, weights=w) - 1.0) < 1e-4
    assert ps.pts[:, 2].max() == 1.0
    xy = np.array([[120.0, 215.0]])
    np.testing.assert_allclose(denormalise(ps, normalise(ps, xy)), xy)
    assert make_points(np.zeros(0, dtype=np.int64), np.zeros(0), 320, 16) is None


def test_tiny_window_has_the_minimum_scale():
    ps, _ = window_points(np.array([5, 5, 5]), np.array([7, 7, 7]), 16, 16, 8)
    assert ps.scale == MIN_SCALE_PX and (ps.cx, ps.cy) == (5.0, 7.0)


def test_refine_moves_onto_the_blob():
    counts = np.zeros(50 * 40, dtype=np.int64)
    img = counts.reshape(40, 50)
    img[20, 30] = 10
    img[20, 31] = 10
    out = refine(counts, 50, 40, np.array([[29.0, 21.0]]))
    (x, y, w, r) = out[0]
    assert abs(x - 30.5) < 1e-9 and abs(y - 20.0) < 1e-9 and w == 20 and abs(r - 0.5) < 1e-9
