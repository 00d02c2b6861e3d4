"""The decentralized bids (5.3-5.7) and the conditional expectation beyond the thesis."""

import numpy as np

from jaxmrta.decentral.bids import _conditional_expectation, default_w2, expected_collisions, mcta_bids


def test_expected_collisions_hand_worked():
    """N = 3; robot 0's trajectory to goal 1 collides with robot 1's to goals 0 and 2 and
    robot 2's to goal 0.  With N_0 = {1, 2}, p = 1/2: b_01 = (2 + 1) / 2 / 2 = 0.75."""
    A = np.zeros((3, 3, 3, 3), dtype=bool)
    for k, h in ((1, 0), (1, 2), (2, 0)):
        A[0, 1, k, h] = A[k, h, 0, 1] = True
    b = expected_collisions(A[0][:, [1, 2], :])
    assert b.tolist() == [0.0, 0.75, 0.0]
    # Only robot 1 in the neighbourhood: (2 collisions) * 1/2 / 1.
    assert expected_collisions(A[0][:, [1], :]).tolist() == [0.0, 1.0, 0.0]
    assert expected_collisions(A[0][:, [], :]).tolist() == [0.0, 0.0, 0.0]


def test_mcta_bids_are_lexicographic():
    """Fewer expected collisions win over any distance difference (w1 << w2)."""
    rng = np.random.default_rng(0)
    N = 5
    D = rng.integers(0, 10, size=(N, N))
    A = rng.random((N, N, N, N)) < 0.3
    A = A | A.transpose(2, 3, 0, 1)
    for i in range(N):
        A[i, :, i, :] = False
    for j in range(N):
        A[:, j, :, j] = False
    nbrs = [frozenset(set(range(N)) - {i} - {(i + 2) % N}) for i in range(N)]
    busy = np.zeros(N)
    F = mcta_bids(D, lambda i: A[i][:, sorted(nbrs[i]), :], busy=busy)
    b = np.stack([expected_collisions(A[i][:, sorted(nbrs[i]), :]) for i in range(N)])
    assert (busy > 0).all()  # each robot is charged for building its rows and bids
    keys = sorted(((b[i, j], D[i, j]), F[i, j]) for i in range(N) for j in range(N))
    bids = [f for _, f in keys]
    assert bids == sorted(bids)
    assert default_w2(D) == (N - 1) ** 3 * (D.max() + 1)


def test_conditional_expectation_without_knowledge_is_the_thesis_bid():
    """With no goal known held (the first round), the conditional expectation is (5.3)."""
    rng = np.random.default_rng(3)
    N = 6
    rows = rng.random((N, 3, N)) < 0.4
    rows[np.arange(N), :, np.arange(N)] = False
    z = np.full(N, N)
    got = _conditional_expectation(rows, np.array([1, 2, 4]), z)
    assert np.allclose(got, expected_collisions(rows))


def test_conditional_expectation_hand_worked():
    """N = 4, robot 0 with neighbours 1 and 2.  Robot 0's list names robot 1 the holder of
    goal 3; robot 2 holds nothing known, so it takes goal 0, 1 or 2 but the one robot 0
    bids on.  Rows: xi_01 meets robot 1's trajectory to goal 3 and robot 2's to goals 0
    and 2; xi_02 meets robot 1's to goal 0 (which robot 1 does not hold) and robot 2's to
    goal 1."""
    N = 4
    rows = np.zeros((N, 2, N), dtype=bool)
    rows[1, 0, 3] = rows[1, 1, 0] = rows[1, 1, 2] = True
    rows[2, 0, 0] = rows[2, 1, 1] = True
    z = np.array([N, N, N, 1])  # goal 3's winner is robot 1
    got = _conditional_expectation(rows, np.array([1, 2]), z)
    # goal 1: robot 1 certain (1), robot 2 on {0, 2} (2 of 2): (1 + 1) / 2
    # goal 2: robot 1 misses, robot 2 on {0, 1}: 1 of 2 -> (0 + 0.5) / 2
    assert got.tolist() == [0.0, 1.0, 0.25, 0.0]
