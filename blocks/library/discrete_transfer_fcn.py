"""A discrete SISO transfer function from its coefficients in z: a sampled ``lti``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from blocks.errors import ParameterError
from blocks.library.integrator import check_period
from blocks.library.lazy_import import control
from blocks.library.lti import LTI, Matrices
from blocks.library.registry import register
from blocks.library.transfer_fcn import proper_coefficients


@register("discrete_transfer_fcn")
class DiscreteTransferFcn(LTI):
    """A discrete transfer function, Y(z) = num(z)/den(z) U(z), sampled every dt seconds.

    Simulink's Discrete Transfer Fcn: ``num`` and ``den`` are the coefficients of the
    numerator and denominator polynomials in z, highest power first, as in
    ``control.tf(num, den, dt)`` and ``scipy.signal.dlti`` (``[1]`` and ``[1, -0.5]`` are
    1/(z − 0.5) = z⁻¹/(1 − 0.5 z⁻¹): y[k] = 0.5 y[k−1] + u[k−1]). A function in z⁻¹,
    b0 + b1 z⁻¹ + ... over a0 + a1 z⁻¹ + ..., has the same coefficients when both lists
    are padded with zeros to the same length.

    It runs as a sampled ``lti``: x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k] in the
    controllable canonical realization of the function normalized by a0 (``den`` monic,
    ``num`` padded in front to its length, as ``scipy.signal.tf2ss``): the first row of A
    is −a1..−an and the rows below it shift, B = (1, 0, ..., 0), C_i = b_i − a_i b0 and
    D = b0. The realization is computed here, without python-control (checking a diagram
    imports none of it); ``system`` is ``control.tf(num, den, dt)`` and
    ``discrete_system`` the ``control.ss`` of the matrices that run, for analysis. y
    depends directly on u exactly when the degrees are equal (D = b0 ≠ 0). Input ``u``,
    output ``y``, in the units the coefficients relate.

    Parameters
    ----------
    num
        Numerator coefficients, highest power of z first (finite numbers, not all 0).
    den
        Denominator coefficients, highest power of z first; the leading one non-zero and
        the degree at least the numerator's (a causal function: an improper one would need
        the input's next samples).
    dt
        Sample period, s.
    x0
        Initial state of the realization (one value per pole); default zeros (at rest).

    Example: ``DiscreteTransferFcn([0.2], [1, -0.8], dt=0.1)`` is a first-order lag of DC
    gain 1 (y[k] = 0.8 y[k−1] + 0.2 u[k−1]): its step response is 0, 0.2, 0.36, 0.488, ...
    """

    def __init__(
        self,
        num: Any = (1.0,),
        den: Any = (1.0, -0.5),
        dt: float = 0.01,
        x0: Sequence[float] | None = None,
    ) -> None:
        name = "discrete_transfer_fcn"
        self.num = num
        self.den = den
        n, d = proper_coefficients(
            name,
            num,
            den,
            "the function is not causal (y[k] would need u[k+1]) and has no state-space "
            "realization",
        )
        period = check_period(name, dt)
        A, B, C, D = controllable_realization(n, d)
        if x0 is not None and np.asarray(x0, dtype=float).size != A.shape[0]:
            raise ParameterError(
                f"{name}: x0 has {np.asarray(x0, dtype=float).size} entries, the realization "
                f"has {A.shape[0]} states (the degree of den)"
            )
        self._coefficients = (n, d)
        super().__init__(Matrices(A, B, C, D, sampled=True), dt=period, x0=x0)

    @property
    def system(self) -> Any:
        """The transfer function as written: ``control.tf(num, den, dt)``."""
        if self._system is None:
            n, d = self._coefficients
            self._system = control.tf(n, d, self.dt)
        return self._system


def controllable_realization(
    num: np.ndarray, den: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A, B, C, D of num(z)/den(z) in controllable canonical form (``scipy.signal.tf2ss``'s).

    ``den`` (a0 ≠ 0) is normalized to a0 = 1 and ``num`` padded in front to its length:
    with n = deg den, A has −a1..−an in its first row and ones below the diagonal, B is the
    first unit vector, C_i = b_i − a_i b0 and D = b0.
    """
    a = den / den[0]
    b = np.concatenate([np.zeros(len(den) - len(num)), num]) / den[0]
    order = len(a) - 1
    A = np.zeros((order, order))
    if order:
        A[0, :] = -a[1:]
        A[1:, :-1] = np.eye(order - 1)
    B = np.zeros((order, 1))
    if order:
        B[0, 0] = 1.0
    C = (b[1:] - a[1:] * b[0]).reshape(1, order)
    D = np.array([[b[0]]])
    return A, B, C, D


__all__ = ["DiscreteTransferFcn", "controllable_realization"]
