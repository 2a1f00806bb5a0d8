"""Figures of a repertoire: feature maps of each set's first gait and its basin fraction.

Example:
    >>> import numpy as np
    >>> grid_slices([("a", [1, 2]), ("b", [0, 1, 2]), ("c", [5, 6, 7])])
    (('a', 'b'), {'c': 1})
"""

from __future__ import annotations

import json

import numpy as np

from qcmotion.viz.plots import save_figure

__all__ = ["plot_repertoire", "grid_slices", "PANELS"]

#: Panels: five features of attractor slot 0 and its basin fraction.
PANELS = ("speed", "cadence", "step_length", "cost_of_transport", "max_multiplier",
          "basin_fraction")


def grid_slices(grid) -> tuple[tuple[str, ...], dict[str, int]]:
    """The (at most two) grid names drawn, and the middle index of every other one."""
    names = [n for n, _ in grid]
    shown = tuple(names[:2])
    return shown, {n: len(v) // 2 for n, v in grid[2:]}


def _panel_values(ds, name: str, shape) -> np.ndarray:
    """Slot 0's value per set, NaN (blank) where the set has no stable gait."""
    if name == "basin_fraction":
        v = np.mean(np.asarray(ds["labels"].values) == 0, axis=1).astype(float)
    else:
        v = np.array(ds[name].values, dtype=float)[:, 0]
    v[np.asarray(ds["att_stable"].values)[:, 0] != 1] = np.nan
    return v.reshape(shape)


def plot_repertoire(ds, path: str | None = None):
    """Feature maps over the first two grid parameters (others at their middle value) of
    each set's attractor slot 0 (its first stable gait; blank where the set has none), and
    the fraction of basin samples that reach it; a one-parameter repertoire draws lines.

    Arguments:
        ds: a repertoire dataset (:func:`qcmotion.control.build_repertoire`).
        path: write a PNG there when given.

    Returns:
        ``path`` when written, else the figure.
    """
    import matplotlib.pyplot as plt

    grid = [(n, list(v)) for n, v in json.loads(ds.attrs["grid"])]
    shape = tuple(len(v) for _, v in grid)
    shown, rest = grid_slices(grid)
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.4), constrained_layout=True)
    for ax, name in zip(axes.ravel(), PANELS, strict=True):
        v = _panel_values(ds, name, shape)
        idx = tuple(slice(None) if n in shown else rest[n] for n, _ in grid)
        v = v[idx]
        x = np.array(grid[0][1])
        if len(shown) == 1:
            ax.plot(x, v, "o-", ms=3)
            ax.set_ylabel(name)
        else:
            y = np.array(grid[1][1])
            mesh = ax.pcolormesh(x, y, v.T, shading="nearest")
            fig.colorbar(mesh, ax=ax, label=name)
            ax.set_ylabel(shown[1])
        ax.set_xlabel(shown[0])
        ax.set_title(name, fontsize=9)
    where = ", ".join(f"{n} = {grid[[g for g, _ in grid].index(n)][1][k]:g}"
                      for n, k in rest.items())
    fig.suptitle(f"{ds.attrs.get('model', '')} repertoire: first stable gait of each set"
                 + (f" ({where})" if where else ""), fontsize=10)
    return save_figure(fig, path, svg=False)[0] if path else fig
