"""PNG figures of a run (matplotlib, Agg canvas: no display needed), in the style of the paper's figures.

All lengths and stresses are in the scene's units (the presets: lengths in asperity radii r, stresses in
G_long); reduced stresses are referred to E_long as in physics.md §2.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bem.grid import PressurePatch
from elastowear.output.files import coarse_pressure

DPI = 130
#: Most lines of a figure title (a longer scene title is cut, with " ...").
TITLE_LINES = 3
#: Largest pressure-map image (blocks): beyond, k x k lattice cells are averaged (asperities far apart, or
#: a field of thousands of asperities: about 1000 x 1000 blocks stay readable).
MAP_MAX_CELLS = 1_000_000
#: Most delaminations marked on a wear curve; beyond, only their number is given.
MAX_MARKED_EVENTS = 40


def _new(figsize: tuple[float, float] = (7.0, 4.2)) -> tuple[Figure, Any]:
    fig = Figure(figsize=figsize, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def _title(fig: Figure, ax: Any, text: str) -> None:
    """A title wrapped to the figure width (at most ``TITLE_LINES`` lines), drawn literally: free text
    (the scene's title) is never parsed as mathtext or TeX, so ``$``, ``\\`` and braces appear as typed."""
    ax.set_title(textwrap.fill(text, width=int(fig.get_figwidth() * 12), max_lines=TITLE_LINES,
                               placeholder=" ..."), fontsize=9, usetex=False, parse_math=False)


def _save(fig: Figure, path: Path) -> None:
    """Write the PNG to a temporary name and rename it (no half-written PNG under the final name)."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.png")
    try:
        fig.savefig(tmp, format="png", bbox_inches="tight")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def pressure_map(path: str | Path, patches: Sequence[PressurePatch],
                 asperities: Sequence[Mapping[str, float]], title: str = "") -> None:
    """Contact pressure p(x, y) on the surface, all asperities, white contact outlines (p > 0) and a cross
    at each asperity centre. ``asperities``: the ``contact.asperities`` summary entries."""
    x0, y0, h, k, P, _ = coarse_pressure(patches, MAP_MAX_CELLS)
    xe = x0 - 0.5 * h + k * h * np.arange(P.shape[0] + 1)
    ye = y0 - 0.5 * h + k * h * np.arange(P.shape[1] + 1)
    span = (xe[-1] - xe[0], ye[-1] - ye[0])
    width = float(np.clip(2.5 + 3.2 * span[0] / span[1], 5.0, 12.0))
    height = float(np.clip((width - 2.2) * span[1] / span[0] + 1.4, 2.6, 8.0))
    fig, ax = _new((width, height))
    mesh = ax.imshow(P.T, cmap="viridis", origin="lower", interpolation="nearest", aspect="equal",
                     extent=(xe[0], xe[-1], ye[0], ye[-1]))
    # A colorbar as tall as the (equal-aspect) map, just right of it.
    fig.colorbar(mesh, cax=ax.inset_axes((1.02, 0.0, 0.025, 1.0)),
                 label="contact pressure p (scene stress unit)")
    if P.max() > 0 and min(P.shape) > 1:
        xc = x0 + (0.5 * (k - 1) + k * np.arange(P.shape[0])) * h  # block centres
        yc = y0 + (0.5 * (k - 1) + k * np.arange(P.shape[1])) * h
        ax.contour(xc, yc, (P.T > 0).astype(float), levels=[0.5], colors="white", linewidths=1.0)
    ax.plot([a["x"] for a in asperities], [a["y"] for a in asperities], "+", color="red",
            ms=8 if len(asperities) <= 50 else 3, lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x, sliding direction (scene length unit)")
    ax.set_ylabel("y (scene length unit)")
    _title(fig, ax, title or "Contact pressure (asperities move in +x; white: contact outline)")
    _save(fig, Path(path))


def stress_xz(path: str | Path, x: np.ndarray, z: np.ndarray, von_mises: np.ndarray, E_long: float,
              asperities: Sequence[Mapping[str, float]], title: str = "") -> None:
    """Reduced stress sigma_p/E_long in the XZ plane (paper Fig. 2 style), depth downward; each asperity's
    contact extent on y = 0 drawn as a bar on the surface."""
    fig, ax = _new((8.0, 4.0))
    dx, dz = x[1] - x[0], z[1] - z[0]
    mesh = ax.imshow((von_mises / E_long).T, cmap="jet", interpolation="bilinear", aspect="auto",
                     origin="upper", extent=(x[0] - dx / 2, x[-1] + dx / 2, z[-1] + dz / 2, z[0] - dz / 2))
    fig.colorbar(mesh, ax=ax, label=r"reduced stress $\sigma_p / E_{long}$")
    for a in asperities:
        ax.plot([a["x_min"], a["x_max"]], [0.0, 0.0], color="black", lw=4, solid_capstyle="butt")
        ax.axvline(a["x"], color="white", lw=0.6, ls=":")
    ax.set_ylim(z[-1], z[0])
    ax.set_xlim(x[0], x[-1])
    ax.set_xlabel("x, sliding direction (scene length unit)")
    ax.set_ylabel("depth z (scene length unit)")
    _title(fig, ax, title or "Reduced (von Mises) stress in the plane y = 0 (black bars: contacts)")
    _save(fig, Path(path))


def stress_profile(path: str | Path, depth: np.ndarray, sigma_tilde: np.ndarray, title: str = "") -> None:
    """Max-over-x reduced stress sigma~_p(z) = max_x sigma_p / E_long against depth (Figs. 3-4 style)."""
    fig, ax = _new((5.5, 4.5))
    ax.plot(sigma_tilde, depth, color="C0", lw=1.8)
    k = int(np.argmax(sigma_tilde))
    ax.plot([sigma_tilde[k]], [depth[k]], "o", color="C3",
            label=fr"max {sigma_tilde[k]:.4g} at depth {depth[k]:.4g}")
    ax.set_ylim(depth[-1], 0.0)
    ax.set_xlim(left=0.0)
    ax.set_xlabel(r"$\tilde\sigma_p = \max_x \sigma_p / E_{long}$")
    ax.set_ylabel("depth z (scene length unit)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    _title(fig, ax, title or "Reduced-stress profile")
    _save(fig, Path(path))


def wear_curve(path: str | Path, s_path: np.ndarray, wear: np.ndarray, events: Sequence[Mapping[str, Any]],
               window: float, title: str = "", threshold: float = 0.0) -> None:
    """Wear displacement h against the friction path S' = g N dt L' (paper Figs. 5-6 style); delamination
    events marked; the legend names the damage window W (length) and the fatigue threshold (over E_long)."""
    fig, ax = _new((6.5, 4.2))
    law = f", threshold {threshold:g}" if threshold > 0 else ""
    ax.plot(s_path, wear, color="C0", lw=1.8, label=f"h(S'), damage window W = {window:g}{law}")
    dl = [e for e in events if e.get("kind") == "delamination"]
    if len(dl) > MAX_MARKED_EVENTS:  # a train of thin layers: markers would hide the curve
        ax.plot([], [], " ", label=f"{len(dl)} delaminations (a train of thin layers, not marked)")
    elif dl:
        ax.plot([e["path"] for e in dl], np.interp([e["path"] for e in dl], s_path, wear), "v", color="C3",
                label=f"delamination ({len(dl)})")
    ax.set_xlabel(r"friction path $S' = g N \Delta t L'$")
    ax.set_ylabel("wear displacement h (scene length unit)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    _title(fig, ax, title or "Fatigue wear")
    _save(fig, Path(path))


def load_shares(path: str | Path, loads: Sequence[float], total: float, title: str = "") -> None:
    """Histogram of the asperities' load shares ``P_i / P`` (in per cent of the total ``total``), the
    asperities carrying nothing counted separately in the legend."""
    share = 100.0 * np.asarray(loads, dtype=float) / total
    fig, ax = _new((6.0, 4.0))
    carrying = share[share > 0]
    bins = max(5, min(40, int(np.sqrt(max(1, carrying.size))) * 2))
    ax.hist(carrying, bins=bins, color="C0", edgecolor="white",
            label=f"{carrying.size} carrying (mean {carrying.mean() if carrying.size else 0.0:.3g} %)")
    ax.plot([], [], " ", label=f"{int((share == 0).sum())} carrying nothing")
    ax.set_xlabel("load share P_i / P (%)")
    ax.set_ylabel("asperities")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    _title(fig, ax, title or "Load shares")
    _save(fig, Path(path))


def contact_spots(path: str | Path, heights: np.ndarray, pressure: np.ndarray, pixel: float,
                  title: str = "") -> None:
    """The height map (grey, higher = lighter) with the contact spots (p > 0) over it in red: where the
    rigid surface touches the elastomer. ``heights``, ``pressure`` (nx, ny) on pixels of side ``pixel``."""
    nx, ny = heights.shape
    k = max(1, int(np.ceil(np.sqrt(nx * ny / MAP_MAX_CELLS))))
    h = heights[: nx // k * k, : ny // k * k].reshape(nx // k, k, ny // k, k).mean(axis=(1, 3))
    c = (pressure[: nx // k * k, : ny // k * k] > 0).reshape(nx // k, k, ny // k, k).any(axis=(1, 3))
    width = float(np.clip(2.5 + 3.2 * nx / ny, 5.0, 12.0))
    fig, ax = _new((width, float(np.clip((width - 2.2) * ny / nx + 1.4, 2.6, 8.0))))
    extent = (-0.5 * pixel, (nx - 0.5) * pixel, -0.5 * pixel, (ny - 0.5) * pixel)
    mesh = ax.imshow(h.T, cmap="gray", origin="lower", interpolation="nearest", aspect="equal", extent=extent)
    fig.colorbar(mesh, cax=ax.inset_axes((1.02, 0.0, 0.025, 1.0)), label="height (scene length unit)")
    overlay = np.zeros((*c.T.shape, 4))
    overlay[c.T] = (0.9, 0.1, 0.1, 0.85)
    ax.imshow(overlay, origin="lower", interpolation="nearest", aspect="equal", extent=extent)
    ax.set_xlabel("x, sliding direction (scene length unit)")
    ax.set_ylabel("y (scene length unit)")
    _title(fig, ax, title or "Contact spots (red) over the height map")
    _save(fig, Path(path))
