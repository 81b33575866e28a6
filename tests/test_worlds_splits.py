"""The committed train / test / hard50 split and the function that computes it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from adp.worlds import splits
from adp.worlds.splits import compute_splits, difficulty, hardest_first, split_ids


def test_committed_file_matches_the_official_metrics(barn_dir: Path) -> None:
    doc = json.loads(splits.SPLITS_FILE.read_text())
    fresh = splits.splits_document(splits.official_metrics(barn_dir))
    assert doc == json.loads(json.dumps(fresh))
    assert splits.main(["--check", "--barn-dir", str(barn_dir)]) == 0


def test_split_sizes_and_disjointness() -> None:
    train, test, hard = split_ids("train"), split_ids("test"), split_ids("hard50")
    assert len(train) == 75 and len(test) == 225 and len(hard) == 50
    assert not set(train) & set(test)
    assert sorted(train + test) == split_ids("all") == list(range(300))
    assert set(hard) <= set(test)
    assert train == sorted(train) and test == sorted(test) and hard == sorted(hard)
    with pytest.raises(ValueError, match="unknown split"):
        split_ids("validation")


def test_train_comes_from_the_150_hardest_and_hard50_is_hardest_of_test() -> None:
    doc = json.loads(splits.SPLITS_FILE.read_text())
    order = doc["hardest_first"]
    assert sorted(order) == list(range(300))
    assert set(doc["train"]) <= set(order[:150])
    test_order = [i for i in order if i in set(doc["test"])]
    assert set(doc["hard50"]) == set(test_order[:50])


def test_difficulty_is_a_rank_average_in_the_harder_direction() -> None:
    # world 1 is worse than world 0 in every metric: less clearance, visibility and
    # characteristic dimension, more dispersion and tortuosity
    m = np.array([[3.0, 7.0, 3.0, 5.0, 1.1], [1.0, 4.0, 5.0, 1.0, 1.6], [2.0, 5.0, 4.0, 2.0, 1.3]])
    assert difficulty(m).tolist() == [0.0, 2.0, 1.0]
    assert hardest_first(m) == [1, 2, 0]
    with pytest.raises(ValueError):
        difficulty(np.zeros((3, 4)))


def test_compute_splits_on_synthetic_metrics() -> None:
    rng = np.random.default_rng(3)
    m = rng.random((300, 5))
    s = compute_splits(m, seed=1)
    assert s == compute_splits(m, seed=1)  # deterministic
    assert s["train"] != compute_splits(m, seed=2)["train"]
    hardest = set(s["hardest_first"][:150])
    assert set(s["train"]) <= hardest and len(s["train"]) == 75
    # the 75 hardest-150 worlds not drawn are test worlds, and the hardest of them lead hard50
    assert len(hardest & set(s["test"])) == 75 and set(s["hard50"]) <= hardest
    with pytest.raises(ValueError):
        compute_splits(m[:10])
