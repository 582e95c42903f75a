"""The input-output channels of a MIMO state-space system, named after a block's ports.

A channel is one (output component, input component) pair. Analysis tables and
plots show only the channels that are not identically zero (the impedance
filter's x axis does not drive its y outputs), found from the Markov parameters
D, CB, CAB, ... which vanish together exactly when the transfer is zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import control
import numpy as np

from blocks.engine.block import Port


@dataclass(frozen=True)
class Channel:
    """Output ``output_index`` driven by input ``input_index``, with port-based names."""

    output_index: int
    input_index: int
    output_name: str
    input_name: str

    @property
    def label(self) -> str:
        """``input -> output``, e.g. ``F[0] -> xa[0]``."""
        return f"{self.input_name} -> {self.output_name}"


def component_names(ports: Sequence[Port]) -> list[str]:
    """``port[i]`` for each component of each port (``port`` alone when the width is 1)."""
    names = []
    for port in ports:
        if port.width == 1:
            names.append(port.name)
        else:
            names.extend(f"{port.name}[{i}]" for i in range(port.width))
    return names


def nonzero_channels(
    system: control.StateSpace, input_names: Sequence[str], output_names: Sequence[str]
) -> list[Channel]:
    """The channels of ``system`` whose transfer is not identically zero, outputs first."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    markov = [D]
    power = B
    for _ in range(A.shape[0]):
        markov.append(C @ power)
        power = A @ power
    size = np.max(np.abs(np.stack(markov)), axis=0) if markov else np.zeros(D.shape)
    scale = max(float(np.max(size, initial=0.0)), 1e-300)
    channels = []
    for i in range(D.shape[0]):
        for j in range(D.shape[1]):
            if size[i, j] > 1e-12 * scale:
                channels.append(Channel(i, j, output_names[i], input_names[j]))
    return channels


def channel_system(system: control.StateSpace, channel: Channel) -> control.StateSpace:
    """The SISO state space of one channel (same states, one input, one output)."""
    i, j = channel.output_index, channel.input_index
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    return control.ss(A, B[:, [j]], C[[i], :], D[[i], [j]].reshape(1, 1), system.dt)


def dc_gain(system: control.StateSpace) -> np.ndarray:
    """The steady-state gain matrix: at s = 0, or at z = 1 for a discrete system.

    Entries are ±inf where the system has a pole there (an integrator).
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    n = A.shape[0]
    if n == 0:
        return D.copy()
    pencil = (np.eye(n) - A) if control.isdtime(system, strict=True) else -A
    try:
        if np.linalg.cond(pencil) > 1e12:
            raise np.linalg.LinAlgError
        return C @ np.linalg.solve(pencil, B) + D
    except np.linalg.LinAlgError:
        # A pole at s = 0 (z = 1): the gain is infinite where the channel sees it.
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = np.full(D.shape, np.inf)
        return gain


def channel_zeros(system: control.StateSpace) -> list[complex]:
    """The finite transmission zeros of a SISO state space.

    The channel is first reduced to its controllable and observable part, so
    that states the channel neither drives nor sees (the other axis of a
    two-axis filter) do not show up as zeros cancelling their own poles; the
    zeros are then the finite generalized eigenvalues of the system matrix
    [[A, B], [C, D]] against [[I, 0], [0, 0]].
    """
    from scipy.linalg import eigvals

    A, B, C, D = minimal_part(system)
    n = A.shape[0]
    if n == 0:
        return []
    pencil_a = np.block([[A, B], [C, D]])
    pencil_b = np.zeros_like(pencil_a)
    pencil_b[:n, :n] = np.eye(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = eigvals(pencil_a, pencil_b)
    finite = values[np.isfinite(values)]
    return sorted((complex(v) for v in finite if abs(v) < 1e12), key=lambda v: (abs(v), v.imag))


def input_poles(system: control.StateSpace, inputs: Sequence[int]) -> list[complex]:
    """The poles that the input components ``inputs`` excite and the outputs see.

    For a two-axis filter, the poles seen from each axis's input: the modes
    written per axis, rather than all of them in one list.
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    part = control.ss(A, B[:, list(inputs)], C, D[:, list(inputs)], system.dt)
    reduced = minimal_part(part)[0]
    values = np.linalg.eigvals(reduced) if reduced.size else np.zeros(0, dtype=complex)
    return sorted((complex(v) for v in values), key=lambda v: (abs(v), v.imag))


def minimal_part(system: control.StateSpace, rtol: float = 1e-9) -> tuple[np.ndarray, ...]:
    """(A, B, C, D) restricted to the controllable, then observable, subspace (orthonormal)."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (system.A, system.B, system.C, system.D))
    basis = _range_basis(_krylov(A, B), rtol)
    A, B, C = basis.T @ A @ basis, basis.T @ B, C @ basis
    basis = _range_basis(_krylov(A.T, C.T), rtol)
    return basis.T @ A @ basis, basis.T @ B, C @ basis, D


def _krylov(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    blocks_, power = [], B
    for _ in range(A.shape[0]):
        blocks_.append(power)
        power = A @ power
    return np.hstack(blocks_) if blocks_ else np.zeros((A.shape[0], 0))


def _range_basis(matrix: np.ndarray, rtol: float) -> np.ndarray:
    if matrix.size == 0:
        return np.zeros((matrix.shape[0], 0))
    u, sv, _ = np.linalg.svd(matrix, full_matrices=False)
    rank = int(np.sum(sv > rtol * max(sv[0], 1e-300)))
    return u[:, :rank]
