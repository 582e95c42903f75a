"""The integer codes and the step-control constants of the integrator source.

Part of the integrator source text (see ``binding.solver_source``): only literal
int and float assignments, which numba folds into the compiled code as
constants. The meaning of each constant is documented in ``stepping``.
"""

# Method numbers (the ``method`` argument of ``advance``).
RK4 = 0
DOPRI5 = 1
DOP853 = 2

# Status codes (the first item ``advance`` returns).
REACHED = 0
CROSSED = 1
STEP_TOO_SMALL = -1
STIFF = -2
NOT_FINITE = -3
TOO_MANY_STEPS = -4
ZENO = -5

# IEEE double machine epsilon (2**-52), dimensionless.
EPS = 2.220446049250313e-16
# A step below MIN_STEP_EPS * EPS * max(1, |t|) seconds is too small to advance t.
MIN_STEP_EPS = 10.0

# Step-size controller: h_new = h * clamp(SAFETY * err**(-1/(q+1)), FAC_MIN, FAC_MAX).
SAFETY = 0.9
DP5_FAC_MIN = 0.2
DP5_FAC_MAX = 10.0
DP5_EXPONENT = 0.2  # 1/(q+1) with q = 4, the order of the embedded error estimate
D853_FAC_MIN = 0.333
D853_FAC_MAX = 6.0
D853_EXPONENT = 0.125  # 1/(q+1) with q = 7
# A trial step with a non-finite state or error is retried this much shorter.
NONFINITE_SHRINK = 0.2
# A final step up to STRETCH times the proposed one is stretched to land on t1.
STRETCH = 1.01

# Initial-step heuristic (Hairer, Nørsett & Wanner, Solving ODE I, II.4).
INIT_SMALL_NORM = 1e-5
INIT_DEFAULT_STEP = 1e-6
INIT_FLAT_DERIVATIVE = 1e-15

# Stiffness detection: h*rho above the bound counts one stiff step; STIFF_STEPS of
# them, with never NONSTIFF_RESET non-stiff steps in a row in between, is stiff.
DP5_STIFF_BOUND = 3.25
D853_STIFF_BOUND = 6.1
STIFF_STEPS = 15
NONSTIFF_RESET = 6

# Zero crossings: the final bracket is at most ROOT_TOL * max(1, |t|) seconds wide.
ROOT_TOL = 1e-12
ROOT_MAX_PASSES = 200
# After its event a surface is masked while |g| <= EVENT_BAND times its change across a
# bracket of ROOT_TOL * max(1, |t|) s: the values the located time cannot tell from zero.
EVENT_BAND = 2.0
# Zeno (blocks.engine.continuous.interval): a gap between two events of a surface is short
# below ZENO_GAP * max(1, |t|) s (rk4: or its step); a surface chatters when the next gap,
# extrapolated from ZENO_SHRINKS shrinking gaps in a row, is short, or after ZENO_EVENTS
# short gaps in a row.
ZENO_GAP = 1e-9
ZENO_SHRINKS = 2
ZENO_EVENTS = 10

# Work arrays of one advance call: rows 0..15 are stage derivatives k1..k16,
# 16..19 the DOP853 dense-output coefficients, then these.
N_WORK = 24
W_DENSE_COEF = 16
W_YNEW = 20
W_STAGE = 21
W_SQUARES = 22
W_SCRATCH = 23
