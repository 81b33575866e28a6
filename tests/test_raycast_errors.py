"""Bad inputs to adp._core.RayIndex raise TypeError/ValueError naming the argument; never a crash."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from adp._core import RayIndex

C = np.array([[0.0, 0.0], [1.0, 1.0]])


@pytest.mark.parametrize(
    ("centres", "exc", "match"),
    [
        ([[0.0, 0.0]], TypeError, "centres"),
        (np.zeros((3, 2), dtype=np.float32), TypeError, "centres must have dtype float64"),
        (np.zeros((3, 2), dtype=np.int64), TypeError, "centres"),
        (np.zeros((4, 4))[:, ::2], TypeError, "C-contiguous"),
        (np.zeros((3, 3)), ValueError, "centres has length 3 in dimension 1"),
        (np.zeros(6), ValueError, "centres must have 2 dimension"),
        (np.array([[0.0, math.nan]]), ValueError, r"centres\[1\] is not finite"),
        (np.array([[math.inf, 0.0]]), ValueError, "centres"),
        ("abc", TypeError, "centres"),
        (None, TypeError, "centres"),
    ],
)
def test_bad_centres(centres: object, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        RayIndex(centres, 0.075)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"radius": -0.1}, ValueError, "radius must be >= 0"),
        ({"radius": math.nan}, ValueError, "radius must be finite"),
        ({"radius": "x"}, TypeError, None),
        ({"radius": 0.1, "cell": 0.0}, ValueError, "cell must be > 0"),
        ({"radius": 0.1, "cell": math.inf}, ValueError, "cell must be finite"),
        ({"radius": 0.1, "cell": 1e-9}, ValueError, "grid too large"),
        ({"radius": 0.1, "segments": np.zeros((2, 3))}, ValueError, "segments has length 3"),
        ({"radius": 0.1, "segments": [[0.0, 0, 1, 1]]}, TypeError, "segments"),
        ({"radius": 0.1, "segments": np.array([[0.0, 0, 1, math.nan]])}, ValueError, "segments"),
    ],
)
def test_bad_index_arguments(kwargs: dict, exc: type, match: str | None) -> None:
    with pytest.raises(exc, match=match):
        RayIndex(C, **kwargs)


def test_far_apart_shapes_with_a_small_cell_are_refused_not_allocated() -> None:
    with pytest.raises(ValueError, match="grid too large"):
        RayIndex(np.array([[0.0, 0.0], [1e6, 1e6]]), 0.075, cell=0.15)


def good() -> tuple[RayIndex, np.ndarray, np.ndarray]:
    return RayIndex(C, 0.1), np.zeros(5), np.empty(5)


@pytest.mark.parametrize(
    ("change", "exc", "match"),
    [
        ({"x": math.nan}, ValueError, "x must be finite"),
        ({"y": math.inf}, ValueError, "y must be finite"),
        ({"heading": math.nan}, ValueError, "heading must be finite"),
        ({"max_range": math.nan}, ValueError, "max_range"),
        ({"max_range": -1.0}, ValueError, "max_range"),
        ({"x": "a"}, TypeError, None),
        ({"angles": np.zeros(5, dtype=np.float32)}, TypeError, "angles must have dtype float64"),
        ({"angles": np.zeros((5, 1))}, ValueError, "angles must have 1 dimension"),
        ({"angles": np.zeros(10)[::2]}, TypeError, "angles must be C-contiguous"),
        ({"angles": np.array([0.0, math.nan, 0, 0, 0])}, ValueError, r"angles\[1\] is not finite"),
        ({"angles": [0.0] * 5}, TypeError, "angles"),
        ({"out": np.empty(4)}, ValueError, "out has length 4"),
        ({"out": np.empty(5, dtype=np.float32)}, TypeError, "out must have dtype float64"),
        ({"out": np.empty(10)[::2]}, TypeError, "out must be C-contiguous"),
        ({"out": bytes(40)}, TypeError, "out"),
        ({"out": None}, TypeError, "out"),
    ],
)
def test_bad_cast_arguments(change: dict, exc: type, match: str | None) -> None:
    ix, angles, out = good()
    args: dict[str, Any] = {
        "x": 0.5,
        "y": 0.5,
        "heading": 0.0,
        "angles": angles,
        "out": out,
        "max_range": 30.0,
    }
    args.update(change)
    with pytest.raises(exc, match=match):
        ix.cast(**args)


def test_read_only_out_is_refused() -> None:
    ix, angles, out = good()
    out.flags.writeable = False
    with pytest.raises(TypeError, match="out must be writable"):
        ix.cast(0.5, 0.5, 0.0, angles, out, 30.0)


def test_wrong_arity_and_empty_arrays() -> None:
    ix, angles, out = good()
    with pytest.raises(TypeError):
        ix.cast(0.5, 0.5, 0.0, angles, out)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        RayIndex()  # type: ignore[call-arg]
    ix.cast(0.5, 0.5, 0.0, np.empty(0), np.empty(0), 30.0)  # zero rays is fine


def test_noisy_ranges_follows_the_laser_conventions() -> None:
    from adp._core import noisy_ranges

    exact = np.array([1.0, np.inf, 0.05, 29.9995, np.inf])
    noise = np.array([0.01, 0.0, 0.001])
    out = np.empty(5)
    noisy_ranges(exact, noise, 0.1, 30.0, out)
    np.testing.assert_array_equal(out, [1.01, 30.0, 0.1, 30.0, 30.0])
    with pytest.raises(ValueError, match="noise has 2 values for 3 finite distances"):
        noisy_ranges(exact, noise[:2], 0.1, 30.0, out)
    with pytest.raises(ValueError, match="range limits"):
        noisy_ranges(exact, noise, 30.0, 0.1, out)
    with pytest.raises(ValueError, match="out"):
        noisy_ranges(exact, noise, 0.1, 30.0, np.empty(4))
    with pytest.raises(TypeError, match="noise"):
        noisy_ranges(exact, noise.astype(np.float32), 0.1, 30.0, out)
    noisy_ranges(exact, noise, 0.1, 30.0, exact)  # in place
    np.testing.assert_array_equal(exact, out)
