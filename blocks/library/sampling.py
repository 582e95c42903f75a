"""Sampling a continuous state space at a period: zoh, foh and tustin with scipy.linalg alone.

The arithmetic is ``scipy.signal.cont2discrete``'s, operation for operation, which is what
``control.sample_system`` calls: so the matrices are the same bits as python-control's
(``tests/library/test_sampling.py`` compares them on many systems), without importing
python-control (with scipy.signal, scipy.stats and matplotlib.pyplot, about two seconds of
CPU). A run of the Figure 1 filters needs only this; python-control is imported when
someone asks for a block's ``system`` or ``discrete_system``.
"""

from __future__ import annotations

import numpy as np

from blocks.errors import ParameterError

#: The methods (``tustin`` is what ``scipy.signal.cont2discrete`` calls ``bilinear``).
METHODS = ("zoh", "foh", "tustin")

Matrices4 = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def sample(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, dt: float,
           method: str = "zoh") -> Matrices4:  # fmt: skip
    """Ad, Bd, Cd, Dd of ẋ = a x + b u, y = c x + d u sampled every ``dt`` seconds.

    ``zoh``: the input held between samples (exact for a piecewise-constant input);
    ``foh``: the input interpolated linearly between samples (a triangle hold);
    ``tustin``: the bilinear transform s = (2/dt)(z − 1)/(z + 1). The matrices are
    float arrays of python-control's shapes (n×n, n×m, p×n, p×m).
    """
    a, b, c, d = (np.asarray(m, dtype=float) for m in (a, b, c, d))
    if method == "zoh":
        return _zoh(a, b, c, d, dt)
    if method == "foh":
        return _foh(a, b, c, d, dt)
    if method == "tustin":
        return _bilinear(a, b, c, d, dt, 0.5)
    raise ParameterError(f"sampling: method must be one of {', '.join(METHODS)}, got {method!r}")


def _zoh(a, b, c, d, dt) -> Matrices4:
    """expm(dt·[[a, b], [0, 0]]): its top rows are [Ad, Bd]."""
    from scipy import linalg

    n, m = a.shape[0], b.shape[1]
    em = np.vstack((np.hstack((a, b)), np.hstack((np.zeros((m, n)), np.zeros((m, m))))))
    ms = linalg.expm(dt * em)[:n, :]
    return ms[:, 0 : a.shape[1]], ms[:, a.shape[1] :], c, d


def _foh(a, b, c, d, dt) -> Matrices4:
    """expm of [[a·dt, b·dt, 0], [0, 0, I], [0, 0, 0]]: Ad, and Bd and Dd from its blocks."""
    from scipy import linalg

    n, m = a.shape[0], b.shape[1]
    upper = linalg.block_diag(np.block([a, b]) * dt, np.eye(m))
    ms = linalg.expm(np.block([[upper], [np.zeros((m, n + 2 * m))]]))
    ms11, ms12, ms13 = ms[:n, 0:n], ms[:n, n : n + m], ms[:n, n + m :]
    return ms11, ms12 - ms13 + ms11 @ ms13, c, d + c @ ms13


def _bilinear(a, b, c, d, dt, alpha) -> Matrices4:
    """The generalized bilinear transform of weight ``alpha`` (0.5: Tustin)."""
    from scipy import linalg

    ima = np.eye(a.shape[0]) - alpha * dt * a
    ad = linalg.solve(ima, np.eye(a.shape[0]) + (1.0 - alpha) * dt * a)
    bd = linalg.solve(ima, dt * b)
    cd = linalg.solve(ima.transpose(), c.transpose()).transpose()
    return ad, bd, cd, d + alpha * np.dot(c, bd)
