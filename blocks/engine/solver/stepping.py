"""The explicit ODE integrators of the hybrid solver: ``advance`` and its rules.

The engine integrates all continuous states of a diagram between two ticks
with one call ``advance(method, t0, t1, y, ...)``. This module and the ones it
imports (constants, tableaus, rows, dense, initial_step, events, rk4, embedded)
are the *integrator source*: plain functions on numpy arrays, floats and ints
that run as they are in Python and compiled by numba in nopython mode.
``binding.solver_source`` turns them into one source text; the caller binds
``rhs(t, y, args, out)`` and ``crossings(t, y, args, out)`` as its globals.

Methods (``method``)
--------------------
- 0, RK4: the classical 4th-order Runge–Kutta method with a fixed step: the
  interval is cut into n = max(1, ceil((t1 - t0)/h - 1e-9)) equal steps.
- 1, DOPRI5: the Dormand–Prince 5(4) pair (7 stages, first same as last, so 6
  rhs calls per step), advancing with the 5th-order solution, with Shampine's
  4th-order dense output.
- 2, DOP853: Hairer's Dormand–Prince 8(5,3) (12 stages, FSAL, 12 rhs calls per
  accepted step and 11 per rejected one) with the 7th-order dense output, whose
  3 extra stages are evaluated only for a step in which a crossing is located.

Error norm
----------
sc = atol + rtol * max(|y|, |y_new|) per entry and
err = sqrt(mean((h Σ_j E_j k_j / sc)²)) over *all* entries of y (RMS; with an
(n, members) state all members share one step sequence). DOP853 blends its 5th
and 3rd-order estimates as in Hairer's code: err = |h| S5 / sqrt(N (S5 + 0.01 S3)),
S5, S3 the sums of the squared scaled estimates. A step is accepted if err <= 1.

Step control
------------
h_new = h * clamp(0.9 * err^(-1/(q+1)), fac_min, fac_max), q + 1 = 5 for DOPRI5
and 8 for DOP853; [fac_min, fac_max] = [0.2, 10] for DOPRI5 (scipy's and
Hairer's defaults) and [0.333, 6] for DOP853 (Hairer's DOP853 defaults). After a
rejection the next accepted step may not grow (factor <= 1); no PI (Lund)
stabilisation. A trial with a non-finite state, error or (DOP853) f(y_new) is
rejected and retried 5 times shorter. Steps never exceed ``max_step``; a step
that reaches t1 or falls short of it by at most 1 % (and so stays within
``max_step``) is set to end exactly on t1. When ``h`` <= 0 on entry the first
step comes from the Hairer–Nørsett–Wanner starting-step algorithm
(``initial_step``), limited to max_step, t1 - t0 and, when ``h`` < 0, to -h; a
proposal below the minimum step (see STEP_TOO_SMALL) is raised to it.
``h_next``, the step the controller proposes for the next call, is the uncut
step when the last one was cut to land on t1 and did not ask for a smaller one.

Statuses
--------
REACHED (0) t1 reached; CROSSED (1) stopped at a zero crossing; STEP_TOO_SMALL
(-1) the step fell below 10 eps max(1, |t|); STIFF (-2) Hairer's stiffness
test (h ρ, with ρ = ‖f(y_new) - k_last‖ / ‖y_new - Y_last‖ from the last stage
at t + h and the new state, above 3.25 for DOPRI5 or 6.1 for DOP853 on 15
accepted steps of the call with never 6 non-stiff ones in a row between them;
tested on every accepted step, except DOP853's step onto t1 whose f(y_new) is
not evaluated); NOT_FINITE (-3) the derivative at t0 is not finite, or a trial
stayed non-finite until the step could not shrink (RK4: at once);
TOO_MANY_STEPS (-4) ``max_steps`` steps (accepted plus rejected) did not reach
t1. On every status but CROSSED, ``y`` is the last accepted state and
``t_end`` its time.

Zero crossings
--------------
``g`` holds on entry the surface references at t0 (their values, 0.0 for a
masked one), ``band`` each surface's band (0.0: none; see ``events``). After
each accepted step [ta, tb] the surfaces are evaluated at tb. Surface i has
crossed when g_i < 0 <= v_i or g_i > 0 >= v_i; a reference of exactly 0 takes
its sign from the first value after it outside its band. If none crossed, ``g``
takes the new values as references and the integration goes on. Otherwise the
earliest crossing in the step is located on the step's dense output (RK4: the
cubic Hermite interpolant from y and f at both ends) by a bracketing
Illinois-type secant method (``events``) to a bracket of at most
1e-12 max(1, |t|) s; ``y`` becomes the dense-output state at the bracket's right
end t*, where the crossed surfaces already have their new sign, ``crossed[i]`` is
+1.0 / -1.0 for a surface that went up / down through zero by t* (else 0.0),
``band[i]`` is set for each crossed surface (the values that t* cannot tell from
zero), ``g`` holds the references at t* (so a crossed surface is masked, 0.0, and
cannot fire again before it has left its band), and the call returns
(CROSSED, t*, h_next). With no surfaces (len(g) == 0) ``crossings`` is never
called.

``stats`` (int64, length 4, or 6) is incremented in place: accepted steps, rejected
steps, rhs calls, crossings calls; entries 4 and 5, when present, carry the
stiffness test's counters from one call to the next (one call per tick interval
may take fewer than the test's 15 steps).
"""

import numpy as np

from blocks.engine.solver.constants import DOP853, DOPRI5, RK4
from blocks.engine.solver.embedded import advance_embedded
from blocks.engine.solver.rk4 import advance_rk4


def advance(
    method: int,
    t0: float,
    t1: float,
    y: np.ndarray,
    h: float,
    args: object,
    rtol: float,
    atol: float,
    max_step: float,
    g: np.ndarray,
    crossed: np.ndarray,
    stats: np.ndarray,
    max_steps: int,
    band: np.ndarray,
) -> tuple[int, float, float]:
    """Integrate ``y`` in place from ``t0`` toward ``t1`` (s); returns (status, t_end, h_next).

    ``method``: 0 RK4 (``h`` is the fixed step), 1 DOPRI5, 2 DOP853 (``h`` is the
    proposed first step, 0 to choose it, -c to choose it at most c s long).
    ``rtol``, ``atol``: relative and absolute tolerances (atol in the units of
    y). ``max_step`` (s, inf allowed) bounds every step. ``g``: surface
    references at t0 on entry, at t_end on return. ``crossed``: per surface
    +1.0 / -1.0 / 0.0 on CROSSED, else all 0.0. ``stats``: counters incremented
    in place. ``max_steps``: step budget of the call. ``band``: each surface's
    band, updated in place. See the module docstring for the rules.
    """
    for i in range(crossed.shape[0]):
        crossed[i] = 0.0
    if method == RK4:
        return advance_rk4(method, t0, t1, y, h, args, max_step, g, crossed, stats, max_steps, band)
    if method != DOPRI5 and method != DOP853:
        raise ValueError("unknown integration method number")
    return advance_embedded(
        method, t0, t1, y, h, args, rtol, atol, max_step, g, crossed, stats, max_steps, band
    )
