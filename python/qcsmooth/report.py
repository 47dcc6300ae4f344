"""Quality tables (rich) and before/after figures (matplotlib, Agg backend).

Figures (:func:`build_figure` makes the matplotlib Figure, :func:`plot_report` writes it):

* planar meshes: the mesh drawn with each element coloured by its smallest angle and the worst
  1% of the elements outlined in red, and histograms of all corner angles and of the
  per-element smallest angle with the worst 1% marked (before and after overlaid when two
  meshes are given);
* tetrahedral meshes: a histogram of all dihedral angles on a logarithmic count axis with the
  worst 1% of the tetrahedra (by smallest dihedral) marked, a table of key measures, and a 3D
  picture of the worst tetrahedra and their neighbourhoods (the tetrahedra sharing a vertex
  with them), before and after: the same cells in both, so that one sees where the slivers
  were and what became of them.

The angles in the histograms are computed here directly from the coordinates (plain vector
geometry); the per-element measures in the tables come from the core.
"""

from __future__ import annotations

import math
import os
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
_TET_FACES = ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3))

#: The share of the elements a figure marks as the worst.
WORST_FRACTION = 0.01
#: At most this many of the worst tetrahedra are drawn in 3D (worst first).
WORST_TETS_DRAWN = 12
#: The dihedral angle of the regular tetrahedron (degrees): the top of the 3D colour scale.
REGULAR_DIHEDRAL = math.degrees(math.acos(1.0 / 3.0))


def worst_cells(values: np.ndarray, fraction: float = WORST_FRACTION, higher_is_better: bool = True) -> np.ndarray:
    """Indices of the worst ``ceil(fraction * n)`` cells (at least one), worst first, by a
    per-cell measure; cells without a value (NaN: inverted or degenerate) are the worst of
    all. Ties keep the lower index first."""
    v = np.asarray(values, dtype=np.float64)
    if len(v) == 0:
        return np.zeros(0, dtype=np.int64)
    k = max(1, math.ceil(fraction * len(v)))
    key = np.where(np.isfinite(v), v if higher_is_better else -v, -np.inf)
    return np.argsort(key, kind="stable")[:k].astype(np.int64)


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


def build_figure(items: Sequence[FigureInput], title: Optional[str] = None) -> Any:
    """The matplotlib Figure for one mesh or a before/after pair (Agg backend; the caller
    closes it). The marked worst cells are on their collections (``gid`` ``"worst-cells"``,
    attribute ``cell_index``: positions in the concatenated blocks)."""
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
    return fig


def plot_report(items: Sequence[FigureInput], path: Any, title: Optional[str] = None) -> None:
    """Writes the figure for one mesh or a before/after pair to ``path`` (PNG, via Agg)."""
    import matplotlib.pyplot as plt

    fig = build_figure(items, title)
    try:
        ext = str(path).rsplit(".", 1)[-1].lower()
        # Leave out dates, versions, file names and random ids so that the same input gives the
        # same bytes: SVG's clip-path ids from a fixed salt, PostScript's date from
        # SOURCE_DATE_EPOCH and no title (the file name, which is a temporary one here), SVGZ's
        # gzip header without time or name.
        svg = {"Date": None, "Creator": None}
        metadata = {"png": {"Software": None}, "svg": svg, "svgz": svg, "ps": {"Creator": "qcsmooth"},
                    "eps": {"Creator": "qcsmooth"},
                    "pdf": {"CreationDate": None, "Creator": None, "Producer": None}}.get(ext)
        with plt.rc_context({"svg.hashsalt": "qcsmooth"}):
            if ext in ("ps", "eps"):
                saved = os.environ.get("SOURCE_DATE_EPOCH")
                os.environ["SOURCE_DATE_EPOCH"] = "0"
                try:
                    with open(path, "wb") as fh:
                        fig.savefig(fh, format=ext, dpi=110, metadata=metadata)
                finally:
                    if saved is None:
                        del os.environ["SOURCE_DATE_EPOCH"]
                    else:
                        os.environ["SOURCE_DATE_EPOCH"] = saved
            elif ext == "svgz":
                # (gzip's header would hold the time and the file name)
                import gzip
                import io

                buf = io.BytesIO()
                fig.savefig(buf, format="svg", dpi=110, metadata=metadata)
                with open(path, "wb") as fh:
                    fh.write(gzip.compress(buf.getvalue(), mtime=0))
            else:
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
        worst_ids = worst_cells(ma)
        outline = PolyCollection([polys[j] for j in worst_ids], facecolors="none", edgecolors="red",
                                 linewidths=1.6, zorder=3)
        outline.set_gid("worst-cells")
        outline.cell_index = worst_ids
        ax.add_collection(outline)
        ax.autoscale_view()
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        s = it.quality.stats.get("min-angle")
        worst = f", min angle {s.min:.2f}°" if s is not None and s.count else ""
        ax.set_title(f"{it.label}: {it.quality.n_cells} cells{worst}\nworst 1% outlined in red ({len(worst_ids)} cells)")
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
        cut = _worst_threshold(m)
        if cut is not None:
            ax2.axvline(cut, color=colours[i % len(colours)], linestyle="--", linewidth=1.2,
                        label=f"{it.label}: worst 1%, ≤ {cut:.2f}°")
    ax1.set_xlabel("corner angle (°)")
    ax1.set_ylabel("corners")
    ax1.set_title("all corner angles")
    ax2.set_xlabel("smallest angle of the element (°)")
    ax2.set_ylabel("elements")
    ax2.set_title("per-element smallest angle")
    for ax in (ax1, ax2):
        ax.legend()
    return fig


def _worst_threshold(per_cell: np.ndarray) -> Optional[float]:
    """The largest per-cell value among the worst 1% of the cells (NaN cells count among the
    worst but have no value), or None when none of the worst has one."""
    ids = worst_cells(per_cell)
    vals = np.asarray(per_cell, dtype=np.float64)[ids]
    vals = vals[np.isfinite(vals)]
    return float(vals.max()) if len(vals) else None


def _tets(item: FigureInput) -> np.ndarray:
    blocks = [np.asarray(d) for k, d in item.blocks if k == "tetra"]
    return np.concatenate(blocks) if blocks else np.zeros((0, 4), dtype=np.int64)


def _min_dihedral_per_cell(item: FigureInput, tets: np.ndarray) -> np.ndarray:
    if "min-dihedral" in item.quality.values and len(item.quality.values["min-dihedral"]) == len(tets):
        return np.asarray(item.quality.values["min-dihedral"], dtype=np.float64)
    out = dihedral_angles(item.points, tets).min(axis=1) if len(tets) else np.zeros(0)
    out[item.quality.validity[: len(tets)] != 0] = np.nan
    return out


def neighbourhood(tets: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """Indices of the tetrahedra that share a vertex with ``cells`` (``cells`` excluded)."""
    if len(cells) == 0:
        return np.zeros(0, dtype=np.int64)
    touch = np.isin(tets, np.unique(tets[cells])).any(axis=1)
    touch[cells] = False
    return np.flatnonzero(touch)


def _plot_tetra(plt: Any, items: Sequence[FigureInput], colours: Sequence[str]) -> Any:
    from matplotlib.colors import Normalize

    n = len(items)
    fig = plt.figure(figsize=(12.0, 11.0), layout="constrained")
    gs = fig.add_gridspec(2, max(n, 2), height_ratios=[1.0, 1.25])
    ax = fig.add_subplot(gs[0, 0])
    bins = np.linspace(0, 180, 73)
    tets_of = [_tets(it) for it in items]
    mins = [_min_dihedral_per_cell(it, t) for it, t in zip(items, tets_of)]
    counted = 0
    for i, it in enumerate(items):
        valid = it.quality.validity == 0
        tets = tets_of[i]
        ang = dihedral_angles(it.points, tets[valid[: len(tets)]]).ravel()
        counted += len(ang)
        colour = colours[i % len(colours)]
        ax.hist(ang, bins=bins, histtype="stepfilled", alpha=0.35, color=colour, label=f"{it.label} ({len(tets)} tets)")
        cut = _worst_threshold(mins[i])
        if cut is not None:
            ax.axvline(cut, color=colour, linestyle="--", linewidth=1.2,
                       label=f"{it.label}: worst 1% of tets, smallest dihedral ≤ {cut:.2f}°")
            ax.axvspan(0.0, cut, color=colour, alpha=0.08)
    if counted:  # (no valid tetrahedron: nothing to log-scale, and matplotlib would warn)
        ax.set_yscale("log", nonpositive="clip")
    ax.set_xlim(0, 180)
    ax.set_xlabel("dihedral angle (°)")
    ax.set_ylabel("edges of tetrahedra (log scale)" if counted else "edges of tetrahedra")
    ax.set_title("dihedral angles")
    ax.legend(fontsize=7, loc="upper right")
    tab = fig.add_subplot(gs[0, 1:])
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

    # The worst tets of the first mesh, drawn in every mesh of the same cells (what became of
    # them); a mesh with other cells shows its own worst.
    first = tets_of[0]
    shown = worst_cells(mins[0])[:WORST_TETS_DRAWN]
    norm = Normalize(vmin=0.0, vmax=REGULAR_DIHEDRAL)
    cmap = plt.get_cmap("viridis")
    axes3d = []
    patches = []
    for i, it in enumerate(items):
        same = tets_of[i].shape == first.shape and np.array_equal(tets_of[i], first)
        cells = shown if same else worst_cells(mins[i])[:WORST_TETS_DRAWN]
        patches.append((cells, neighbourhood(tets_of[i], cells), same and i > 0))
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for it, tets, (cells, near, _) in zip(items, tets_of, patches):
        if len(cells):
            pts = np.asarray(it.points, dtype=np.float64)[np.unique(tets[np.concatenate([cells, near])])]
            lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    for i, it in enumerate(items):
        ax3 = fig.add_subplot(gs[1, i] if n > 1 else gs[1, :], projection="3d")
        axes3d.append(ax3)
        cells, near, followed = patches[i]
        _draw_patch(ax3, np.asarray(it.points, dtype=np.float64), tets_of[i], cells, near, mins[i], norm, cmap)
        if np.all(np.isfinite(lo)):
            span = np.maximum(hi - lo, 1e-12 * max(1.0, float(np.abs(hi).max())))
            ax3.set_xlim(lo[0], lo[0] + span[0])
            ax3.set_ylim(lo[1], lo[1] + span[1])
            ax3.set_zlim(lo[2], lo[2] + span[2])
            ax3.set_box_aspect(tuple(span / span.max()))
        ax3.set_xlabel("x")
        ax3.set_ylabel("y")
        ax3.set_zlabel("z")
        vals = mins[i][cells] if len(cells) else np.zeros(0)
        worst_txt = f"{np.nanmin(vals):.2f}°" if np.isfinite(vals).any() else "inverted or degenerate"
        if followed:
            s = it.quality.stats.get("min-dihedral")
            mesh_worst = f"; the mesh's worst: {s.min:.2f}°" if s is not None and s.count else ""
            what = f"the same {len(cells)} tets, now at {worst_txt}{mesh_worst}"
        else:
            what = f"the {len(cells)} worst tets ({worst_txt}) and their {len(near)} neighbours"
        ax3.set_title(f"{it.label}: {what}", fontsize=9)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes3d, shrink=0.6, label="smallest dihedral angle of the tet (°)", location="right")
    return fig


def _draw_patch(ax: Any, pts: np.ndarray, tets: np.ndarray, cells: np.ndarray, near: np.ndarray,
                per_cell: np.ndarray, norm: Any, cmap: Any) -> None:
    """The worst tets filled (four faces each, coloured by their smallest dihedral; red when
    invalid) and the edges of their neighbourhood as a grey wireframe."""
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    faces = [pts[tets[c][list(f)]] for c in cells for f in _TET_FACES]
    vals = np.asarray(per_cell, dtype=np.float64)[cells] if len(cells) else np.zeros(0)
    colour = cmap(norm(np.nan_to_num(vals, nan=0.0)))
    colour[~np.isfinite(vals)] = (1.0, 0.0, 0.0, 1.0)
    poly = Poly3DCollection(faces, facecolors=np.repeat(colour, len(_TET_FACES), axis=0), edgecolors="darkred",
                            linewidths=0.8, alpha=0.85)
    poly.set_gid("worst-cells")
    poly.cell_index = np.asarray(cells, dtype=np.int64)
    ax.add_collection3d(poly)
    if len(near):
        e = np.concatenate([tets[near][:, list(pair)] for pair in _TET_EDGES])
        e = np.unique(np.sort(e, axis=1), axis=0)
        lines = Line3DCollection(pts[e], colors="0.55", linewidths=0.4, alpha=0.6)
        lines.set_gid("neighbourhood")
        lines.cell_index = np.asarray(near, dtype=np.int64)
        ax.add_collection3d(lines)
