"""Zero-crossing detection and location inside one accepted step (part of the integrator source).

A surface i with reference value g_i (its value at the start of the step, as
the caller or the previous step left it) *has crossed* at a later time where
its value v satisfies g_i < 0 <= v or g_i > 0 >= v. A reference of exactly 0
never crosses; it takes its sign from the first value after it outside the
surface's band (``take_references``; a band of 0 outside events, so from the
first non-zero value).

Location: the bracket [tlo, thi] starts as the step; at tlo no surface has
crossed, at thi some have. Each pass proposes a time by the secant rule of the
crossed surface whose secant root is earliest, with the Illinois weighting of
the stuck end (the "modified secant" of Hiebert & Shampine as CVODE uses it:
weight α on g(tlo), 1 on the first two passes, then halved or doubled after two
moves of the same end, reset to 1 otherwise). A proposal within half the
tolerance of an end is moved to half the tolerance from it (as Brent's method
steps at least the tolerance), so that a converged estimate closes the bracket
in one more pass; a bisection replaces the proposal when three passes shrank
the bracket by less than half. The surfaces are evaluated on the step's dense
output there, and whichever end the crossings fall on moves. The loop ends when
the bracket is at most ROOT_TOL * max(1, |t|) wide (1e-12 s near t = 1 s); the
crossing time is its right end, where the surfaces that crossed already have
their new sign.

The mask: at the located time a crossed surface lies just past zero, by up to
its change across the final bracket. An event that turns it back (a bounce:
v -> -e v) would see it cross again about a bracket later, at once. So each
crossed surface gets a *band*, EVENT_BAND times its change across a bracket of
the location tolerance (its secant slope over the final bracket times
ROOT_TOL * max(1, |t|)): while its value stays within the band, its reference is
0 (masked, it cannot cross); the first value outside the band gives the
reference its sign and clears the band (CVODE masks a root function that stays
at zero after a root in the same way; Modelica tools evaluate relations with a
hysteresis after an event).
"""

import numpy as np

from blocks.engine.solver.constants import (
    EVENT_BAND,
    ROOT_MAX_PASSES,
    ROOT_TOL,
    W_SCRATCH,
    W_YNEW,
)
from blocks.engine.solver.dense import dense_state
from blocks.engine.solver.hooks import crossings
from blocks.engine.solver.rows import copy_rows


def any_crossed(ref: np.ndarray, values: np.ndarray) -> bool:
    """Whether any surface with reference values ``ref`` has crossed zero at ``values``."""
    for i in range(ref.shape[0]):
        if (ref[i] < 0.0 and values[i] >= 0.0) or (ref[i] > 0.0 and values[i] <= 0.0):
            return True
    return False


def take_references(g: np.ndarray, band: np.ndarray) -> None:
    """Make the surface values ``g`` the references: 0.0 where a surface is within its band.

    A surface outside its band (every surface with a band of 0, unless it is 0)
    keeps its value and has its band cleared for good.
    """
    for i in range(g.shape[0]):
        if band[i] > 0.0:
            if abs(g[i]) <= band[i]:
                g[i] = 0.0
            else:
                band[i] = 0.0


def set_bands(
    crossed: np.ndarray,
    glo: np.ndarray,
    ghi: np.ndarray,
    width: float,
    tol: float,
    band: np.ndarray,
) -> None:
    """The band of each crossed surface, from its values at the ends of the final bracket.

    EVENT_BAND times its change across the bracket, scaled to a bracket ``tol``
    seconds wide where the bracket is wider (``width``, s).
    """
    for i in range(crossed.shape[0]):
        if crossed[i] != 0.0:
            change = abs(ghi[i] - glo[i])
            if width > tol:
                change = change * (tol / width)
            band[i] = EVENT_BAND * change


def settle_crossing(
    method: int,
    ta: float,
    tb: float,
    h: float,
    t_lo: float,
    t_hi: float,
    y: np.ndarray,
    W: np.ndarray,
    args: object,
    g: np.ndarray,
    G: np.ndarray,
    crossed: np.ndarray,
    stats: np.ndarray,
    band: np.ndarray,
    out: np.ndarray,
) -> float:
    """Locate the earliest crossing in (t_lo, t_hi] of the step (ta, y) -> (tb, W[W_YNEW]).

    On entry ``g`` holds the reference values at ta, ``G[1]`` the values at t_lo (no
    surface crossed there; ``g`` itself when t_lo = ta) and ``G[0]`` the values at
    t_hi (some crossed; t_hi = tb for the whole step). On return ``out`` (which may be
    ``y``) is the dense-output state at the crossing time t*, ``crossed[i]`` +1.0 / -1.0
    for a surface that went up / down through zero by t*, else 0.0, ``band[i]`` the band
    of each crossed surface and ``g`` the references at t* (``take_references``: 0.0 for
    a masked surface); returns t* (s). The dense output must be ready (DOP853:
    ``prepare_dop853_dense``).
    """
    glo = G[1]
    ghi = G[2]
    gmid = G[3]
    copy_rows(ghi, G[0])
    y1 = W[W_YNEW]
    ym = W[W_SCRATCH]
    tlo = t_lo
    thi = t_hi
    alpha = 1.0
    side = 0
    side_prev = 0
    width_1 = thi - tlo  # the bracket's width at the start of the pass before, ...
    width_2 = width_1  # ... two passes before
    width_3 = width_1  # ... and three passes before
    passes = 0
    while passes < ROOT_MAX_PASSES:
        width = thi - tlo
        tol = ROOT_TOL * max(1.0, abs(thi))
        if width <= tol:
            break
        if passes >= 2:
            if side != side_prev:
                alpha = 1.0
            elif side == 2:
                alpha = 2.0 * alpha
            else:
                alpha = 0.5 * alpha
        # The crossed surface whose weighted secant root, at thi - width * frac with
        # frac = ghi / (ghi - alpha glo) in [0, 1] (glo, ghi of opposite signs or
        # ghi = 0), lies earliest.
        frac = 0.0
        for i in range(g.shape[0]):
            if (g[i] < 0.0 and ghi[i] >= 0.0) or (g[i] > 0.0 and ghi[i] <= 0.0):
                frac = max(frac, ghi[i] / (ghi[i] - alpha * glo[i]))
        if frac <= 0.0:
            # The crossed surfaces are exactly zero at thi: the crossing is thi itself.
            break
        tmid = thi - width * frac
        if passes >= 3 and width > 0.5 * width_3:
            tmid = tlo + 0.5 * width
        if tmid - tlo < 0.5 * tol:
            tmid = tlo + 0.5 * tol
        elif thi - tmid < 0.5 * tol:
            tmid = thi - 0.5 * tol
        dense_state(method, (tmid - ta) / h, h, y, y1, W, ym)
        crossings(tmid, ym, args, gmid)
        stats[3] += 1
        side_prev = side
        if any_crossed(g, gmid):
            thi = tmid
            copy_rows(ghi, gmid)
            side = 1
        else:
            tlo = tmid
            copy_rows(glo, gmid)
            side = 2
        width_3 = width_2
        width_2 = width_1
        width_1 = width
        passes += 1
    for i in range(g.shape[0]):
        if g[i] < 0.0 and ghi[i] >= 0.0:
            crossed[i] = 1.0
        elif g[i] > 0.0 and ghi[i] <= 0.0:
            crossed[i] = -1.0
        else:
            crossed[i] = 0.0
    set_bands(crossed, glo, ghi, thi - tlo, ROOT_TOL * max(1.0, abs(thi)), band)
    if thi == tb:
        copy_rows(out, y1)
    else:
        dense_state(method, (thi - ta) / h, h, y, y1, W, ym)
        copy_rows(out, ym)
    copy_rows(g, ghi)
    take_references(g, band)
    return thi
