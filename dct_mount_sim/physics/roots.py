"""Root of a scalar function on a sign-changing bracket, to the last representable float.

The initial state needs a few one-dimensional roots (the throttle that gives a mean engine
torque, the dual-mass flywheel twist that carries a torque). Importing ``scipy.optimize`` for them
took 0.34-0.58 s of a 2-3 s launch start-up (``python -X importtime``, docs/lockstep.md), so the
root is found here by bisection down to two adjacent floats; the end with the smaller ``|f|`` is
returned. That is the best root a float can hold, so it does not depend on a tolerance.
"""

from __future__ import annotations

import math


class RootError(ValueError):
    """The function does not change sign over the bracket (or is not finite there)."""


def bracketed_root(f, a: float, b: float, what: str = "root") -> float:
    """Float ``x`` in ``[a, b]`` where ``f`` changes sign, ``|f(x)|`` the smaller of the last two.

    ``f(a)`` and ``f(b)`` must be finite with opposite signs (or one of them zero). At most
    about 1100 evaluations (the bisection halves the float interval); about 60 for an interval
    of order one.
    """
    a, b = float(a), float(b)
    if a > b:
        a, b = b, a
    fa, fb = float(f(a)), float(f(b))
    if not (math.isfinite(fa) and math.isfinite(fb)):
        raise RootError(f"{what}: f is not finite at the bracket ends ({a!r}: {fa!r}, {b!r}: {fb!r})")
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa < 0.0) == (fb < 0.0):
        raise RootError(f"{what}: f has the same sign at both ends of [{a!r}, {b!r}] ({fa!r}, {fb!r})")
    while True:
        m = 0.5 * (a + b)
        if not a < m < b:  # a and b are adjacent floats
            return a if abs(fa) <= abs(fb) else b
        fm = float(f(m))
        if fm == 0.0:
            return m
        if not math.isfinite(fm):
            raise RootError(f"{what}: f is not finite at {m!r}")
        if (fm < 0.0) == (fa < 0.0):
            a, fa = m, fm
        else:
            b, fb = m, fm
