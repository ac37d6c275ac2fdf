"""Bounded search over study keys with scipy's differential evolution, evaluations in parallel.

Shared by :mod:`.optimize` and :mod:`.calibrate`. A generation's candidates are evaluated
as one batch on a ``concurrent.futures`` executor (scipy's ``workers=`` map-like hook, with
``updating="deferred"``); constraints are cheap (modal analysis) and run in the calling
process, so infeasible candidates cost no simulation. Repeated candidates are memoised.

Keys with bounds ``0 < LO`` and ``HI / LO >= 10`` are searched in log10 space (scales,
dampings spanning decades); integer keys are searched as integers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import keys as K


@dataclass(frozen=True)
class Dim:
    info: K.KeyInfo
    lo: float
    hi: float
    log: bool


class SearchSpace:
    """Bounded keys <-> DE coordinates."""

    def __init__(self, infos: dict, bounds: list[tuple[str, float, float]]):
        self.dims = []
        for key, lo, hi in bounds:
            info = infos[key]
            log = (not info.is_int) and lo > 0 and hi / lo >= 10.0
            self.dims.append(Dim(info, float(lo), float(hi), log))

    @property
    def keys(self) -> list[str]:
        return [d.info.key for d in self.dims]

    def de_bounds(self) -> list[tuple[float, float]]:
        return [(math.log10(d.lo), math.log10(d.hi)) if d.log else (d.lo, d.hi) for d in self.dims]

    def integrality(self):
        flags = [d.info.is_int for d in self.dims]
        return flags if any(flags) else None

    def decode(self, z) -> dict:
        out = {}
        for d, v in zip(self.dims, z, strict=True):
            x = 10.0 ** float(v) if d.log else float(v)
            x = min(max(x, d.lo), d.hi)
            out[d.info.key] = int(round(x)) if d.info.is_int else x
        return out

    def encode(self, assignment: dict) -> list[float]:
        return [math.log10(assignment[d.info.key]) if d.log else float(assignment[d.info.key]) for d in self.dims]

    def contains(self, assignment: dict) -> bool:
        return all(d.lo <= assignment[d.info.key] <= d.hi for d in self.dims)


def memo_key(assignment: dict) -> tuple:
    return tuple((k, round(float(v), 12)) for k, v in sorted(assignment.items()))


def differential_evolution_search(space: SearchSpace, evaluate_batch, *, maxiter: int, popsize: int, seed: int,
                                  constraint=None, x0: dict | None = None, callback=None):
    """Run scipy's differential evolution.

    Parameters
    ----------
    evaluate_batch : callable(list of assignment dicts) -> list of float
        Costs (finite; failed evaluations should return a large penalty).
    constraint : tuple (fun(assignment) -> sequence, lb, ub), optional
        Feasible when ``lb <= fun(assignment) <= ub`` element-wise.
    x0 : dict, optional
        A starting assignment put into the initial population.
    callback : callable(generation: int, best_cost: float), optional

    Returns
    -------
    scipy.optimize.OptimizeResult
    """
    import numpy as np
    from scipy.optimize import NonlinearConstraint, differential_evolution

    def mapper(_func, zs):
        zs = list(zs)
        if not zs:
            return []
        return list(evaluate_batch([space.decode(z) for z in zs]))

    cons = ()
    if constraint is not None:
        fun, lb, ub = constraint
        cons = NonlinearConstraint(lambda z: np.asarray(fun(space.decode(z)), float), lb, ub)
    state = {"gen": 0}

    def cb(intermediate_result):
        state["gen"] += 1
        if callback is not None:
            fun_val = getattr(intermediate_result, "fun", float("nan"))
            callback(state["gen"], float(fun_val))

    return differential_evolution(
        lambda z: evaluate_batch([space.decode(z)])[0],
        space.de_bounds(), maxiter=maxiter, popsize=popsize, seed=seed, polish=False,
        init="latinhypercube", updating="deferred", workers=mapper, constraints=cons,
        x0=None if x0 is None else space.encode(x0), integrality=space.integrality(), callback=cb,
    )


def population_size(space: SearchSpace, popsize: int) -> int:
    """Members of a DE population (scipy's rule)."""
    return max(5, popsize * max(1, len(space.dims)))
