"""Names of the method numbers and sentences for the status codes of ``advance``.

Kept out of the integrator source, which may hold no dicts.
"""

from blocks.engine.solver.constants import (
    CROSSED,
    DOP853,
    DOPRI5,
    NOT_FINITE,
    REACHED,
    RK4,
    STEP_TOO_SMALL,
    STIFF,
    TOO_MANY_STEPS,
    ZENO,
)

METHODS: dict[str, int] = {"rk4": RK4, "dopri5": DOPRI5, "dop853": DOP853}

STATUS_MESSAGES: dict[int, str] = {
    REACHED: "The integration reached the end of the interval.",
    CROSSED: (
        "A zero-crossing surface changed sign; the integration stopped at the "
        "crossing time, with the state there."
    ),
    STEP_TOO_SMALL: (
        "The step size fell below 10 machine epsilons of the time; the solution "
        "is probably singular there (it escapes to infinity or is not smooth), "
        "or the tolerances are too tight."
    ),
    STIFF: (
        "The problem is stiff: for 15 accepted steps the step size was limited "
        "by the stability of the explicit method rather than by its accuracy; "
        "an explicit method would crawl through it."
    ),
    NOT_FINITE: (
        "A derivative or a new state was infinite or NaN, and shortening the step did not help."
    ),
    TOO_MANY_STEPS: (
        "The integration took more than the allowed number of steps (accepted "
        "plus rejected) in one call without reaching the end of the interval."
    ),
    ZENO: (
        "The events of a surface came ever closer together (Zeno behaviour) or "
        "chattered, at gaps the run cannot resolve; the integration stopped at the "
        "last of them (returned by the interval loop, not by one call)."
    ),
}
