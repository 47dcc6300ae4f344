"""The run summary of ``qcsmooth smooth``: what the run did, as a JSON-ready dict
(:func:`run_summary`, printed by ``smooth --json``) and as text (:func:`summary_lines`).

Everything comes from the :class:`~qcsmooth.SmoothReport` of the run and the quality of the mesh
before and after. What the core's report does not give is said, not estimated:

* ``placements.solved`` counts the vertex visits of optimal sweeps (the sum of ``visited`` over
  the sweeps of ``-m optimal``; a vertex whose star has not changed since it last stayed reuses
  that outcome). For ``-m combined`` the core's sweep log does not tell the smart-Laplacian
  sweeps from the optimal ones, so the count is ``None`` (except when the optimal stage had
  nothing to do: then it is 0).
* ``placements.approximate_or_local`` is the core's ``approximate`` count (solves that could
  not be certified optimal) plus its ``local`` count (placements made by a local method because
  the criterion is not quasi-convex: every placement of such a run, in ``-m combined`` too).
* ``placements.local`` is the core's ``local`` count alone.
* ``placements.global_certified`` is the rest: global optima returned with the solver's
  certificate (basis and multipliers; sweeps do not re-check them, the test suite does).
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Tuple

from .. import _api

#: Methods that solve optimal placements.
OPTIMAL_METHODS = ("optimal", "combined")


def _num(x: Any) -> Optional[float]:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _criterion_terms(report: Any) -> List[Tuple[str, float]]:
    """The (name, weight) terms the run optimised: the given criterion, else its judged_by
    (``name`` or ``name:w+name:w``)."""
    if report.criterion:
        return [(str(n), float(w)) for n, w in report.criterion]
    terms = []
    for part in str(report.judged_by).split("+"):
        name, _, w = part.partition(":")
        try:
            weight = float(w) if w else 1.0
        except ValueError:
            weight = 1.0
        if name:
            terms.append((name, weight))
    return terms


#: Criteria whose value means another angle on triangles and on quads: on a mixed mesh the run
#: reports their badness (1 on the equilateral triangle and the square, lower is better).
KIND_DEPENDENT = ("min-angle", "max-angle")


def judged_unit(report: Any, kinds: Optional[List[str]] = None) -> Tuple[str, Optional[bool], str]:
    """(unit, higher_is_better, what) of the worst values of ``report`` on a mesh of cell
    ``kinds``; ``what`` is ``"measure"``, ``"criterion"``, ``"badness"`` (an angle criterion on
    a mixed triangle and quad mesh, lower is better) or ``"mixture"`` (weighted badness, lower
    is better)."""
    if report.method not in OPTIMAL_METHODS:
        for m in _api.measures():
            if m["name"] == report.judged_by:
                return str(m.get("unit", "")), bool(m.get("higher_is_better", True)), "measure"
        return "", None, "measure"
    terms = _criterion_terms(report)
    if len(terms) != 1:
        return "", False, "mixture"
    name = terms[0][0]
    if name in KIND_DEPENDENT and {"triangle", "quad"} <= set(kinds or ()):
        return "", False, "badness"
    for c in _api.criteria():
        if c["name"] == name:
            # min-X raises the minimum of X (higher is better), max-X lowers its maximum.
            # (min-total-edge-length reports the total edge length over its start value:
            # lower is better.)
            higher = name.startswith("min-") and name != "min-total-edge-length"
            return str(c.get("unit", "")), higher, "criterion"
    return "", None, "criterion"


def _quasi_convex(report: Any) -> Tuple[Optional[bool], Optional[bool]]:
    """Whether the report's criterion is quasi-convex, and whether it is instead solved by the
    lifting (not quasi-convex, every term liftable: regions of lines, disks and complements of
    disks, which the core solves exactly by the lifting of Theorem 5, ``max-angle`` among
    them); ``None`` when a term is unknown."""
    cat = {c["name"]: c for c in _api.criteria()}
    terms = [cat.get(name) for name, _ in _criterion_terms(report)]
    if not terms or any(c is None for c in terms):
        return None, None
    qc = all(bool(c.get("quasi_convex")) for c in terms)
    return qc, (not qc) and all(bool(c.get("liftable")) for c in terms)


def placements(report: Any) -> Dict[str, Any]:
    """Counts of optimal placements (see the module docstring); ``None`` where the core's
    report does not say."""
    out: Dict[str, Any] = {"solved": 0, "global_certified": 0, "approximate_or_local": 0,
                           "approximate": int(report.approximate), "quasi_convex": None, "lifted": None,
                           "on_margin": len(report.on_margin), "local": int(getattr(report, "local", 0)),
                           "note": ""}
    if report.method not in OPTIMAL_METHODS:
        out["note"] = f"{report.method} makes no optimal placements: it moves vertices towards their neighbours' centroid"
        return out
    qc, lifted = _quasi_convex(report)
    out["quasi_convex"] = qc
    out["lifted"] = lifted
    if report.method == "optimal":
        solved: Optional[int] = sum(int(s.get("visited", 0)) for s in report.sweeps)
    elif report.stop == "nothing-to-do":
        solved = 0  # the optimal stage of combined ran no sweep
    else:
        solved = None
    out["solved"] = solved
    if qc is False and lifted is False:
        # Not quasi-convex, not lifted: every placement is a local method's (the core counts them).
        out["approximate_or_local"] = int(report.approximate) + out["local"]
        out["global_certified"] = 0
        if solved is None:
            out["solved"] = solved = out["approximate_or_local"]
        out["note"] = "the criterion is not quasi-convex: every placement is a local method's, never certified"
        return out
    out["approximate_or_local"] = int(report.approximate) + out["local"]
    out["global_certified"] = None if solved is None else max(solved - out["approximate_or_local"], 0)
    if solved is None:
        out["note"] = ("the core's report does not count the placements of combined (its sweep log does not tell "
                       "the smart-Laplacian sweeps from the optimal ones); approximate or local placements are "
                       "counted")
    elif qc is None:
        out["note"] = "criterion not in this build's list: quasi-convexity unknown"
    elif lifted:
        out["note"] = ("the criterion is not quasi-convex; its programs are solved exactly by the lifting "
                       "(Theorem 5), the approximate ones by the local method where the lifting could not decide")
    return out


def run_summary(report: Any, before: Any, after: Any, *, input: Optional[str] = None,
                output: Optional[str] = None, written: Optional[List[str]] = None,
                seconds_total: Optional[float] = None) -> Dict[str, Any]:
    """The JSON-ready summary of a smoothing run (printed by ``qcsmooth smooth --json``)."""
    unit, hib, what = judged_unit(report, list(getattr(before, "kinds", []) or []))
    return {
        "input": input,
        "output": output,
        "written": list(written or []),
        "method": report.method,
        "criterion": [list(c) for c in report.criterion] if report.criterion else None,
        "measure": report.measure,
        "judged_by": report.judged_by,
        "judged_kind": what,
        "unit": unit,
        "higher_is_better": hib,
        "worst_before": _num(report.worst_before),
        "worst_after": _num(report.worst_after),
        "sweeps": len(report.sweeps),
        "stop": report.stop,
        "seconds": _num(report.seconds),
        "seconds_total": _num(seconds_total),
        "vertices": int(report.n_vertices),
        "cells": int(report.n_cells),
        "fixed": int(report.n_fixed),
        "moved": int(report.moved),
        "max_displacement": _num(report.max_displacement),
        "placements": placements(report),
        "joint_steps": int(getattr(report, "joint", 0)),
        "on_margin": [int(v) for v in report.on_margin],
        "domain": domain(report),
        "sweep_log": report.to_dict()["sweeps"],
        "diagnostics": {k: report.diagnostics[k] for k in sorted(report.diagnostics)},
        "quality": {"before": before.to_dict(), "after": after.to_dict()},
    }


def domain(report: Any) -> Optional[Dict[str, Any]]:
    """The run's domain change (optimal and combined runs): area or volume before and after,
    their relative change, and how far vertices left the input boundary surface under a
    surface tolerance (absolute and relative to the local edge length); None otherwise."""
    d = getattr(report, "domain", None)
    if not d:
        return None
    before, after = float(d["measure_before"]), float(d["measure_after"])
    return {
        "measure_before": before,
        "measure_after": after,
        "measure_change_rel": (after - before) / abs(before) if before else None,
        "curved_vertices": int(d["curved_vertices"]),
        "max_surface_distance": float(d["max_surface_distance"]),
        "max_surface_distance_rel": float(d["max_surface_distance_rel"]),
    }


def _g(x: Optional[float]) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def summary_lines(s: Dict[str, Any]) -> List[str]:
    """The summary as text lines (what ``qcsmooth smooth`` prints under the quality table)."""
    n = s["sweeps"]
    lines = [
        f"{s['method']}: {n} sweep{'s' if n != 1 else ''} ({s['stop']}), {s['seconds']:.2f} s; "
        f"{s['moved']} of {s['vertices']} vertices moved ({s['fixed']} on the boundary or fixed), "
        f"largest move {_g(s['max_displacement'])}"
    ]
    if s["judged_by"] and s["worst_before"] is not None:
        unit = f" {s['unit']}" if s["unit"] else ""
        better = {True: "higher is better", False: "lower is better"}.get(s["higher_is_better"])
        if s["judged_kind"] == "mixture":
            better = "weighted badness, lower is better"
        elif s["judged_kind"] == "badness":
            better = "badness on triangles and quads, 1 on the equilateral triangle and the square, lower is better"
        lines.append(f"worst {s['judged_by']}: {_g(s['worst_before'])} -> {_g(s['worst_after'])}{unit}"
                     + (f" ({better})" if better else ""))
    p = s["placements"]
    if s["method"] not in OPTIMAL_METHODS:
        lines.append(f"placements: none; {s['method']} moves vertices towards their neighbours' centroid")
        return lines
    al = str(p["approximate_or_local"])
    if p["solved"] is None:
        counted = f"{al} approximate or local; the others " if p["approximate_or_local"] is not None else ""
        line = (f"placements: {counted}not counted (the core's report of combined does not tell its "
                "smart-Laplacian sweeps from its optimal ones)")
    else:
        line = f"placements: {p['solved']} solved, {p['global_certified']} global optima with a certificate, {al} approximate or local"
    if p.get("local"):
        line += f" ({p['local']} by a local method)"
    if p["quasi_convex"] is False and p.get("lifted"):
        line += "; the criterion is not quasi-convex and is solved exactly by the lifting"
    elif p["quasi_convex"] is False:
        line += "; the criterion is not quasi-convex, so every placement is a local method's, never certified"
    elif p["quasi_convex"] is None:
        line += "; quasi-convexity of the criterion unknown"
    lines.append(line)
    if s.get("joint_steps"):
        lines.append(f"joint steps: {s['joint_steps']} accepted (the free vertices around the worst cells moved together)")
    d = s.get("domain")
    if d and d["curved_vertices"]:
        lines.append(
            f"surface: {d['curved_vertices']} curved boundary vertices free within the tolerance; "
            f"largest distance from the input surface {d['max_surface_distance']:.3g} "
            f"({d['max_surface_distance_rel']:.3g} of the local edge length); "
            f"area/volume {d['measure_before']:.6g} -> {d['measure_after']:.6g} ({d['measure_change_rel']:+.2e})")
    return lines
