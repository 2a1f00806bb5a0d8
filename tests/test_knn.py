"""The compiled k-nearest scan and majority vote of the repertoire's basin labels."""

import numpy as np

from qcmotion.control.knn import nearest, vote


def test_nearest_equals_a_stable_full_sort():
    rng = np.random.default_rng(0)
    S = rng.normal(size=(576, 7))
    scale = rng.uniform(0.5, 2.0, 7)
    for _ in range(200):
        z = rng.normal(size=7)
        d = (((S - z) / scale) ** 2).sum(axis=1)
        assert nearest(S, scale, z, 5).tolist() == np.argsort(d, kind="stable")[:5].tolist()
    # equal distances: the lower sample index first
    assert nearest(np.zeros((10, 2)), np.ones(2), np.zeros(2), 3).tolist() == [0, 1, 2]


def test_vote_is_the_majority_and_a_tie_goes_to_the_nearest():
    L = np.array([[0, 0, 1, 1, -1, 2]], dtype=np.int8)
    assert vote(L, 0, np.array([2, 0, 1, 4, 5])) == 0        # 0 x2 beats 1, -1, 2
    assert vote(L, 0, np.array([2, 0, 1, 3, 4])) == 1        # tie 0/1: nearest (1) wins
    assert vote(L, 0, np.array([4, 0, 2, 1, 3])) == 0        # nearest -1 not tied: smallest
    assert vote(L, 0, np.array([4])) == -1
