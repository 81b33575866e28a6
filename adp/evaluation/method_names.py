"""The names of the navigation methods, in the order the paper's tables list them.

One definition, shared by the evaluation tables and by the code that maps a method name to a
planner and a schedule source.  Plain tuples of strings so that importing this is free.
"""

from __future__ import annotations

from collections.abc import Iterable

METHOD_NAMES: tuple[str, ...] = (
    "DWA",
    "DWA-DDP",
    "DWA-ADP",
    "MPPI",
    "MPPI-DDP",
    "MPPI-ADP",
    "Log-MPPI",
    "Log-MPPI-DDP",
    "Log-MPPI-ADP",
    "DDP",
    "ADP",
)
"""The paper's methods (Table I order; the vanilla planners precede their DDP/ADP variants)."""

ABLATION_MODEL_NAMES: tuple[str, ...] = ("ADP-Unc", "ADP-Dec", "ADP-Inc")
"""Table III, top: ADP with an unconstrained, decremental or incremental schedule."""

ABLATION_TRAIN_NAMES: tuple[str, ...] = ("ADP-25", "ADP-75", "ADP-125", "ADP-175")
"""Table III, bottom: ADP trained on 25, 75, 125 or 175 worlds."""

ABLATION_NAMES: tuple[str, ...] = ABLATION_MODEL_NAMES + ABLATION_TRAIN_NAMES


def method_sort_key(name: str) -> tuple[int, str]:
    """Sort key: the paper's methods (then the ablation variants) first, any others alphabetically."""
    known = METHOD_NAMES + ABLATION_NAMES
    if name in known:
        return (known.index(name), "")
    return (len(known), name.casefold())


def ordered_methods(names: Iterable[str]) -> list[str]:
    """The distinct names of ``names`` in table order (see :func:`method_sort_key`)."""
    return sorted(set(names), key=method_sort_key)
