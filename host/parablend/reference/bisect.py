"""Fixed-step bisection (docs/algorithm.md sec. 2: S steps and V steps).

Every search of the algorithm looks for the boundary of a predicate that is
true on one side and false on the other; the step count, not a tolerance,
ends it, as the specification fixes.
"""


def bracket(pred, lo, hi, steps, true_end="lo"):
    """Halves ``[lo, hi]`` ``steps`` times, ``mid = (lo + hi) / 2``: where
    ``pred(mid)`` holds, ``mid`` becomes the end ``true_end`` names (``"lo"``:
    ``pred(lo)`` true and ``pred(hi)`` false; ``"hi"``: the mirror image),
    else the other one. Neither end is evaluated. Returns the last bracket
    ``(lo, hi)``."""
    keep_low = true_end == "lo"
    for _ in range(steps):
        mid = (lo + hi) / 2.0
        if bool(pred(mid)) == keep_low:
            lo = mid
        else:
            hi = mid
    return lo, hi


def bracket_lo(pred, lo, hi, steps):
    """``bracket`` with ``pred(lo)`` true: the last bracket ``(lo, hi)``."""
    return bracket(pred, lo, hi, steps, "lo")


def keep_lo(pred, lo, hi, steps):
    """``bracket_lo``'s ``lo``: a point where ``pred`` holds."""
    return bracket(pred, lo, hi, steps, "lo")[0]


def keep_hi(pred, lo, hi, steps):
    """The mirror image: ``pred(lo)`` false, ``pred(hi)`` true; returns ``hi``."""
    return bracket(pred, lo, hi, steps, "hi")[1]
