"""Quality tables (rich) and before/after figures (matplotlib, Agg backend).

Figures:

* planar meshes: the mesh drawn with each element coloured by its smallest angle, and
  histograms of all corner angles and of the per-element smallest angle (before and after
  overlaid when two meshes are given);
* tetrahedral meshes: a histogram of all dihedral angles and a table of key measures.

The angles in the histograms are computed here directly from the coordinates (plain vector
geometry); the per-element measures in the tables come from the core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, List, Optional, Sequence

import numpy as np

from ._reports import QualityReport

#: Preferred measures of the quality table, in order; only those the core provides for the
#: mesh's kinds are shown.
KEY_MEASURES_PLANAR = ("min-angle", "max-angle", "aspect-ratio", "radius-ratio", "mean-ratio")
KEY_MEASURES_TETRA = ("min-dihedral", "max-dihedral", "min-solid-angle", "mean-ratio", "radius-ratio", "aspect-ratio")


def key_measures(report: QualityReport, extra: Optional[str] = None, limit: int = 5) -> List[str]:
    """The measures worth a line in a summary table, available in ``report``."""
    prefer = KEY_MEASURES_TETRA if "tetra" in report.kinds else KEY_MEASURES_PLANAR
    names = [m for m in prefer if m in report.values and report.stats[m].count]
    if extra and extra in report.values and extra not in names:
        names.insert(0, extra)
    if not names:  # fall back on whatever the core measured
        names = [m for m in report.values if report.stats[m].count]
    return names[:limit]


def fmt(x: float, unit: str = "") -> str:
    """Compact number formatting for tables."""
    if x is None or not math.isfinite(x):
        return "-"
    a = abs(x)
    if a != 0 and (a >= 1e5 or a < 1e-3):
        return f"{x:.3g}"
    if unit in ("deg", "degrees", "°") or a >= 100:
        return f"{x:.2f}"
    return f"{x:.4g}"


def _better(before: float, after: float, higher_is_better: bool) -> int:
    if not (math.isfinite(before) and math.isfinite(after)) or before == after:
        return 0
    return 1 if (after > before) == higher_is_better else -1


def quality_table(before: QualityReport, after: Optional[QualityReport] = None, title: Optional[str] = None,
                  extra: Optional[str] = None) -> Any:
    """A :class:`rich.table.Table`: key measures (min / mean / max), before -> after if given,
    plus the counts of inverted and degenerate elements."""
    from rich import box
    from rich.table import Table

    table = Table(title=title, box=box.SIMPLE_HEAD, title_justify="left", pad_edge=False)
    table.add_column("measure", style="bold")
    table.add_column("unit")
    for col in ("min", "mean", "max"):
        table.add_column(col, justify="right")
    for name in key_measures(before, extra):
        sb = before.stats[name]
        row = [name, sb.unit]
        for attr in ("min", "mean", "max"):
            vb = getattr(sb, attr)
            if after is None or name not in after.stats:
                row.append(fmt(vb, sb.unit))
                continue
            va = getattr(after.stats[name], attr)
            # Colour the worst side and the mean; the best side moving is no verdict.
            best_side = "max" if sb.higher_is_better else "min"
            same = fmt(vb, sb.unit) == fmt(va, sb.unit)
            verdict = 0 if attr == best_side or same else _better(vb, va, sb.higher_is_better)
            style = {1: "green", -1: "red", 0: ""}[verdict]
            cell = f"{fmt(vb, sb.unit)} -> {fmt(va, sb.unit)}"
            row.append(f"[{style}]{cell}[/{style}]" if style else cell)
        table.add_row(*row)
    counts = [("inverted", "n_inverted"), ("degenerate", "n_degenerate")]
    for label, attr in counts:
        vb = getattr(before, attr)
        if after is None:
            table.add_row(label, "cells", str(vb), "", "")
        else:
            va = getattr(after, attr)
            style = "red" if va > vb else ("green" if va < vb else "")
            cell = f"{vb} -> {va}"
            table.add_row(label, "cells", f"[{style}]{cell}[/{style}]" if style else cell, "", "")
    return table


# ---------------------------------------------------------------------------------------------
# Geometry for the figures (independent of the core).


def plane_coords(points: np.ndarray) -> np.ndarray:
    """2D drawing coordinates of a planar mesh: x, y as given, a constant axis dropped, or an
    orthonormal frame of the best-fit plane."""
    p = np.asarray(points, dtype=np.float64)
    if p.shape[1] == 2:
        return p
    for axis in (2, 1, 0):
        if np.all(p[:, axis] == p[0, axis]):
            return np.delete(p, axis, axis=1)
    c = p - p.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return c @ vt[:2].T


def corner_angles(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(m, k) interior angles in degrees of planar polygons (triangles k=3, quads k=4), from
    the coordinates in any dimension."""
    p = np.asarray(points, dtype=np.float64)
    c = np.asarray(cells)
    k = c.shape[1]
    out = np.empty(c.shape, dtype=np.float64)
    for i in range(k):
        a, b, d = p[c[:, (i - 1) % k]], p[c[:, i]], p[c[:, (i + 1) % k]]
        u, v = a - b, d - b
        nu, nv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.einsum("ij,ij->i", u, v) / (nu * nv)
        out[:, i] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


_TET_EDGES = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def dihedral_angles(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """(m, 6) dihedral angles in degrees of tetrahedra, one per edge (between the two faces
    that meet at it)."""
    p = np.asarray(points, dtype=np.float64)
    t = np.asarray(tets)
    out = np.empty((len(t), 6), dtype=np.float64)
    for j, (a, b) in enumerate(_TET_EDGES):
        c, d = [x for x in range(4) if x not in (a, b)]
        pa, pb, pc, pd = p[t[:, a]], p[t[:, b]], p[t[:, c]], p[t[:, d]]
        e = pb - pa
        n1 = np.cross(e, pc - pa)
        n2 = np.cross(e, pd - pa)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.einsum("ij,ij->i", n1, n2) / (np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1))
        out[:, j] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


@dataclass
class FigureInput:
    """One mesh for :func:`plot_report`: a label, its points, its smoothed blocks and quality."""

    label: str
    points: np.ndarray
    blocks: Sequence
    quality: QualityReport


def _planar_polys(pts2: np.ndarray, blocks: Sequence) -> list:
    polys = []
    for _, data in blocks:
        for cell in np.asarray(data):
            polys.append(pts2[cell])
    return polys


def _min_angle_per_cell(item: FigureInput) -> np.ndarray:
    if "min-angle" in item.quality.values:
        return item.quality.values["min-angle"]
    vals = [corner_angles(item.points, d).min(axis=1) for _, d in item.blocks]
    out = np.concatenate(vals) if vals else np.zeros(0)
    out[item.quality.validity != 0] = np.nan
    return out


def plot_report(items: Sequence[FigureInput], path: Any, title: Optional[str] = None) -> None:
    """Writes the figure for one mesh or a before/after pair to ``path`` (PNG, via Agg)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    if not items:
        raise ValueError("plot_report needs at least one mesh")
    tetra = any("tetra" in it.quality.kinds for it in items)
    colours = ["tab:red", "tab:blue", "tab:green", "tab:orange"]
    if tetra:
        fig = _plot_tetra(plt, items, colours)
    else:
        fig = _plot_planar(plt, items, colours)
    if title:
        fig.suptitle(title)
    try:
        ext = str(path).rsplit(".", 1)[-1].lower()
        # Leave out dates and versions so that the same input gives the same bytes.
        metadata = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None},
                    "pdf": {"CreationDate": None, "Creator": None, "Producer": None}}.get(ext)
        fig.savefig(path, dpi=110, metadata=metadata)
    finally:
        plt.close(fig)


def _plot_planar(plt: Any, items: Sequence[FigureInput], colours: Sequence[str]) -> Any:
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize

    n = len(items)
    ncol = max(n, 2)
    fig = plt.figure(figsize=(5.0 * ncol + 1.0, 9.0), layout="constrained")
    gs = fig.add_gridspec(2, ncol, height_ratios=[1.4, 1.0])
    has_quads = any(k == "quad" for it in items for k, _ in it.blocks)
    norm = Normalize(vmin=0.0, vmax=90.0 if has_quads else 60.0)
    cmap = plt.get_cmap("viridis")
    mins = []
    mesh_axes = []
    for i, it in enumerate(items):
        ax = fig.add_subplot(gs[0, i] if n > 1 else gs[0, :])
        mesh_axes.append(ax)
        pts2 = plane_coords(it.points)
        polys = _planar_polys(pts2, it.blocks)
        ma = _min_angle_per_cell(it)
        mins.append(ma)
        face = cmap(norm(np.nan_to_num(ma, nan=0.0)))
        face[~np.isfinite(ma)] = (1.0, 0.0, 0.0, 1.0)
        coll = PolyCollection(polys, facecolors=face, edgecolors="k", linewidths=0.25)
        ax.add_collection(coll)
        ax.autoscale_view()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xticks([])
        ax.set_yticks([])
        s = it.quality.stats.get("min-angle")
        worst = f", min angle {s.min:.2f}°" if s is not None and s.count else ""
        ax.set_title(f"{it.label}: {it.quality.n_cells} cells{worst}")
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=mesh_axes, shrink=0.85, label="smallest angle of the element (°)", location="right")
    ax1 = fig.add_subplot(gs[1, 0])
    ax2 = fig.add_subplot(gs[1, 1])
    bins = np.linspace(0, 180, 73)
    bins_min = np.linspace(0, 90 if has_quads else 60, 61)
    for i, it in enumerate(items):
        valid = it.quality.validity == 0
        angles = []
        offset = 0
        for _, data in it.blocks:
            d = np.asarray(data)
            ok = valid[offset: offset + len(d)]
            angles.append(corner_angles(it.points, d[ok]).ravel())
            offset += len(d)
        a = np.concatenate(angles) if angles else np.zeros(0)
        kw = dict(histtype="stepfilled", alpha=0.35, color=colours[i % len(colours)], label=it.label)
        ax1.hist(a, bins=bins, **kw)
        m = mins[i]
        ax2.hist(m[np.isfinite(m)], bins=bins_min, **kw)
    ax1.set_xlabel("corner angle (°)")
    ax1.set_ylabel("corners")
    ax1.set_title("all corner angles")
    ax2.set_xlabel("smallest angle of the element (°)")
    ax2.set_ylabel("elements")
    ax2.set_title("per-element smallest angle")
    for ax in (ax1, ax2):
        ax.legend()
    return fig


def _plot_tetra(plt: Any, items: Sequence[FigureInput], colours: Sequence[str]) -> Any:
    fig = plt.figure(figsize=(12.0, 5.0), layout="constrained")
    gs = fig.add_gridspec(1, 2, width_ratios=[1.2, 1.0])
    ax = fig.add_subplot(gs[0, 0])
    bins = np.linspace(0, 180, 73)
    for i, it in enumerate(items):
        valid = it.quality.validity == 0
        tets = np.concatenate([np.asarray(d) for k, d in it.blocks if k == "tetra"])
        ang = dihedral_angles(it.points, tets[valid[: len(tets)]]).ravel()
        ax.hist(ang, bins=bins, histtype="stepfilled", alpha=0.35, color=colours[i % len(colours)],
                label=f"{it.label} ({len(tets)} tets)")
    ax.set_xlabel("dihedral angle (°)")
    ax.set_ylabel("edges of tetrahedra")
    ax.set_title("dihedral angles")
    ax.legend()
    tab = fig.add_subplot(gs[0, 1])
    tab.axis("off")
    names = key_measures(items[0].quality, limit=6)
    col_labels = ["measure"]
    short = len(items) == 1 or all(len(it.label) <= 8 for it in items)
    tags = [it.label if short else str(i + 1) for i, it in enumerate(items)]
    for tag in tags:
        col_labels += ["min", "mean", "max"] if len(items) == 1 else [f"{tag}: min", f"{tag}: mean", f"{tag}: max"]
    rows = []
    for name in names:
        row = [name]
        for it in items:
            s = it.quality.stats.get(name)
            row += [fmt(s.min, s.unit), fmt(s.mean, s.unit), fmt(s.max, s.unit)] if s else ["-"] * 3
        rows.append(row)
    rows.append(["inverted"] + sum(([str(it.quality.n_inverted), "", ""] for it in items), []))
    rows.append(["degenerate"] + sum(([str(it.quality.n_degenerate), "", ""] for it in items), []))
    t = tab.table(cellText=rows, colLabels=col_labels, loc="center")
    t.auto_set_font_size(False)
    t.set_fontsize(8)
    t.auto_set_column_width(col=list(range(len(col_labels))))
    t.scale(1.0, 1.4)
    legend = "" if short else " (" + ", ".join(f"{t}: {it.label}" for t, it in zip(tags, items)) + ")"
    tab.set_title("key measures" + legend, fontsize=9 if legend else None)
    return fig
