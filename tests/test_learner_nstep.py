"""n-step transitions, specified by a table of expected rows (in the style of Acme's adder tests).

Episodes use 1-d observations obs_t = t, actions a_t = 10 + t, and a final next_obs of 99 (a
value no obs takes), so every row shows which observation it bootstraps from.
"""

from __future__ import annotations

import numpy as np
import pytest

from learner.nstep import nstep_transitions

FINAL = 99.0


def episode(rewards: list[float], end: str) -> dict[str, np.ndarray]:
    length = len(rewards)
    obs = np.arange(length, dtype=np.float32)[:, None]
    next_obs = np.append(np.arange(1, length, dtype=np.float32), FINAL)[:, None]
    term = np.zeros(length, bool)
    trunc = np.zeros(length, bool)
    if end == "terminated":
        term[-1] = True
    elif end == "truncated":
        trunc[-1] = True
    else:
        assert end == "open"  # the file stops without an end flag: bootstrap like truncation
    return dict(
        obs=obs,
        action=(10.0 + obs).astype(np.float32),
        reward=np.asarray(rewards, np.float32),
        next_obs=next_obs,
        terminated=term,
        truncated=trunc,
    )


# (case id, rewards, end, n, gamma, rows); row = (obs, action, return, discount, next_obs, terminated)
T, F = True, False
CASES = [
    ("len1-terminated", [5.0], "terminated", 6, 0.95, [(0, 10, 5.0, 0.95, FINAL, T)]),
    ("len1-truncated", [5.0], "truncated", 6, 0.95, [(0, 10, 5.0, 0.95, FINAL, F)]),
    ("len1-open", [5.0], "open", 6, 0.95, [(0, 10, 5.0, 0.95, FINAL, F)]),
    (
        "len2=n-1-terminated",
        [1.0, 2.0],
        "terminated",
        3,
        0.5,
        [(0, 10, 1 + 0.5 * 2, 0.25, FINAL, T), (1, 11, 2.0, 0.5, FINAL, T)],
    ),
    (
        "len3=n-terminated",
        [1.0, 2.0, 4.0],
        "terminated",
        3,
        0.5,
        [
            (0, 10, 1 + 1 + 1, 0.125, FINAL, T),
            (1, 11, 2 + 2, 0.25, FINAL, T),
            (2, 12, 4.0, 0.5, FINAL, T),
        ],
    ),
    (
        "len5=n+2-terminated",
        [1.0, 2.0, 4.0, 8.0, 16.0],
        "terminated",
        3,
        0.5,
        [
            (0, 10, 1 + 1 + 1, 0.125, 3, F),
            (1, 11, 2 + 2 + 2, 0.125, 4, F),
            (2, 12, 4 + 4 + 4, 0.125, FINAL, T),
            (3, 13, 8 + 8, 0.25, FINAL, T),
            (4, 14, 16.0, 0.5, FINAL, T),
        ],
    ),
    (
        "len5=n+2-truncated",
        [1.0, 2.0, 4.0, 8.0, 16.0],
        "truncated",
        3,
        0.5,
        [
            (0, 10, 3.0, 0.125, 3, F),
            (1, 11, 6.0, 0.125, 4, F),
            (2, 12, 12.0, 0.125, FINAL, F),
            (3, 13, 16.0, 0.25, FINAL, F),
            (4, 14, 16.0, 0.5, FINAL, F),
        ],
    ),
    (
        "n1-is-one-step",
        [1.0, 2.0, 3.0],
        "terminated",
        1,
        0.9,
        [(0, 10, 1.0, 0.9, 1, F), (1, 11, 2.0, 0.9, 2, F), (2, 12, 3.0, 0.9, FINAL, T)],
    ),
    (
        "gamma1-sums",
        [1.0, 2.0, 3.0, 4.0],
        "truncated",
        2,
        1.0,
        [
            (0, 10, 3.0, 1.0, 2, F),
            (1, 11, 5.0, 1.0, 3, F),
            (2, 12, 7.0, 1.0, FINAL, F),
            (3, 13, 4.0, 1.0, FINAL, F),
        ],
    ),
    (
        "gamma0-no-future",
        [1.0, 2.0, 3.0],
        "terminated",
        2,
        0.0,
        [(0, 10, 1.0, 0.0, 2, F), (1, 11, 2.0, 0.0, FINAL, T), (2, 12, 3.0, 0.0, FINAL, T)],
    ),
    (
        # paper defaults: the bootstrap discount is gamma^6, not gamma^7 (public-code defect)
        "paper-n6-len8",
        [1.0] * 8,
        "terminated",
        6,
        0.95,
        [
            (0, 10, sum(0.95**i for i in range(6)), 0.95**6, 6, F),
            (1, 11, sum(0.95**i for i in range(6)), 0.95**6, 7, F),
            (2, 12, sum(0.95**i for i in range(6)), 0.95**6, FINAL, T),
            (3, 13, sum(0.95**i for i in range(5)), 0.95**5, FINAL, T),
            (4, 14, sum(0.95**i for i in range(4)), 0.95**4, FINAL, T),
            (5, 15, sum(0.95**i for i in range(3)), 0.95**3, FINAL, T),
            (6, 16, sum(0.95**i for i in range(2)), 0.95**2, FINAL, T),
            (7, 17, 1.0, 0.95, FINAL, T),
        ],
    ),
]


@pytest.mark.parametrize(
    ("rewards", "end", "n", "gamma", "rows"),
    [c[1:] for c in CASES],
    ids=[c[0] for c in CASES],
)
def test_nstep_table(rewards, end, n, gamma, rows) -> None:
    out = nstep_transitions(**episode(rewards, end), n=n, gamma=gamma)
    expected = np.asarray([r[:5] for r in rows], dtype=np.float64)
    got = np.stack(
        [out.obs[:, 0], out.action[:, 0], out.reward, out.discount, out.next_obs[:, 0]], axis=1
    )
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6)
    assert out.terminated.tolist() == [r[5] for r in rows]
    assert len(out) == len(rewards)
    # steps m is consistent with the discount column
    np.testing.assert_allclose(gamma ** out.steps.astype(np.float64), expected[:, 3], atol=1e-7)
    assert out.obs.dtype == out.next_obs.dtype == out.reward.dtype == np.float32


def naive_nstep(ep: dict[str, np.ndarray], n: int, gamma: float) -> list[tuple]:
    """Plain loop reference: the definition, written the slow way."""
    length = len(ep["reward"])
    rows = []
    for t in range(length):
        ret, disc, m = 0.0, 1.0, 0
        while m < n and t + m < length:
            ret += disc * float(ep["reward"][t + m])
            disc *= gamma
            m += 1
        done = bool(ep["terminated"][-1]) and t + m == length
        rows.append((ret, disc, ep["next_obs"][t + m - 1].copy(), done))
    return rows


@pytest.mark.parametrize("seed", range(5))
def test_nstep_matches_naive_loop(seed: int) -> None:
    rng = np.random.default_rng(seed)
    length = int(rng.integers(1, 40))
    n = int(rng.integers(1, 9))
    gamma = float(rng.uniform(0.5, 1.0))
    obs = rng.normal(size=(length + 1, 3)).astype(np.float32)
    term = np.zeros(length, bool)
    term[-1] = bool(rng.integers(2))
    ep = dict(
        obs=obs[:-1],
        action=rng.normal(size=(length, 2)).astype(np.float32),
        reward=rng.normal(size=length).astype(np.float32),
        next_obs=obs[1:],
        terminated=term,
        truncated=~term & (np.arange(length) == length - 1),
    )
    out = nstep_transitions(**ep, n=n, gamma=gamma)
    ref = naive_nstep(ep, n, gamma)
    np.testing.assert_allclose(out.reward, [r[0] for r in ref], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(out.discount, [r[1] for r in ref], rtol=1e-6)
    np.testing.assert_array_equal(out.next_obs, np.stack([r[2] for r in ref]))
    assert out.terminated.tolist() == [r[3] for r in ref]
    assert out.done.tolist() == [t + n >= length for t in range(length)]
    np.testing.assert_array_equal(out.action, ep["action"])


def test_nstep_rejects_bad_input() -> None:
    ep = episode([1.0, 2.0, 3.0], "terminated")
    with pytest.raises(ValueError, match="n must be a positive int"):
        nstep_transitions(**ep, n=0, gamma=0.9)
    with pytest.raises(ValueError, match="gamma"):
        nstep_transitions(**ep, n=2, gamma=1.5)
    early = dict(ep, terminated=np.array([False, True, False]))
    with pytest.raises(ValueError, match="ends at step 1"):
        nstep_transitions(**early, n=2, gamma=0.9)
    short = dict(ep, action=ep["action"][:2])
    with pytest.raises(ValueError, match="action"):
        nstep_transitions(**short, n=2, gamma=0.9)
    with pytest.raises(ValueError, match="L >= 1"):
        nstep_transitions(**dict(ep, reward=np.zeros(0)), n=2, gamma=0.9)
    nan = dict(ep, reward=np.array([1.0, np.nan, 0.0], np.float32))
    with pytest.raises(ValueError, match="non-finite"):
        nstep_transitions(**nan, n=2, gamma=0.9)
