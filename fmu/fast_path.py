"""The hot path of the common case: a co-simulation FMU whose port variables are all Float64.

``output`` writes the inputs with one ``SetReal`` (``SetFloat64``) and reads the
outputs with one ``GetReal``; ``update`` writes the inputs again only if they
changed since ``output`` (a non-feedthrough input computed later in the tick)
and calls ``DoStep``. Each is a single closure over the raw ctypes functions and
preallocated arrays, with no Python call in between; a status other than OK
goes to the general handlers (:mod:`fmu.cosim`, :meth:`FMUInstance.fail`).
Any other FMU takes :meth:`fmu.run.FMURun._kernels`' general path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from fmu.channels import Channel
from fmu.cosim import fmi2_step_check
from fmu.instance import FMUInstance

Kernel = Callable[[float, tuple, Sequence], tuple]


def fast_kernels(
    run,
    inst: FMUInstance,
    inputs: Channel | None,
    outputs: Channel,
    bounds: list[tuple[int, int]],
    n_ports: int,
    step: Callable[[float], None],
    h: float,
) -> tuple[Kernel, Kernel]:
    """The ``output`` and ``update`` closures of ``run`` (an FMURun) for a started ``inst``.

    ``inputs``/``outputs`` are the Float64 channels of all input and output
    components (``inputs`` None without inputs), ``bounds`` the output ports'
    slices of the flat outputs, ``n_ports`` the number of input ports, ``step``
    the FMU's general ``DoStep`` (used as is for FMI 3.0) and ``h`` the
    communication step (s).
    """
    comp, fail, fmi3 = inst.component, inst.fail, inst.fmi3
    get_fn, out_vrs, out_vals = outputs.get_fn, outputs.vrs, outputs.values
    n_out_refs, n_out = outputs.n_refs, outputs.size
    get_name = outputs.get_name
    single_out = len(bounds) == 1
    if inputs is not None:
        set_fn, in_vrs, in_vals = inputs.set_fn, inputs.vrs, inputs.values
        n_in_refs, n_in, set_name = inputs.n_refs, inputs.size, inputs.set_name
    has_inputs = inputs is not None
    single_in = n_ports == 1
    do_step = None if fmi3 else inst.function("fmi2DoStep")
    check = None if fmi3 else fmi2_step_check(inst)
    sent = [None]

    def output(t: float, state: tuple, u: Sequence) -> tuple:
        if state[0] != run.n:
            return run._resync_output(t, state, u)
        try:
            if has_inputs:
                flat = u[0] if single_in else [x for p in u for x in p]
                in_vals[:] = flat
                if fmi3:
                    status = set_fn(comp, in_vrs, n_in_refs, in_vals, n_in)
                else:
                    status = set_fn(comp, in_vrs, n_in_refs, in_vals)
                if status > 1:
                    fail(set_name, status)
                sent[0] = flat[:]  # a copy, should the engine reuse its lists
            if fmi3:
                status = get_fn(comp, out_vrs, n_out_refs, out_vals, n_out)
            else:
                status = get_fn(comp, out_vrs, n_out_refs, out_vals)
            if status > 1:
                fail(get_name, status)
        except Exception as exc:
            run._answer_with(exc, exc)
            raise
        values = out_vals[:]
        result = (tuple(values),) if single_out else tuple([tuple(values[a:b]) for a, b in bounds])
        run.last = result
        return result

    def update(t: float, state: tuple, u: Sequence) -> tuple:
        if state[0] != run.n:
            return run._resync_update(t, state, u)
        try:
            if has_inputs:
                flat = u[0] if single_in else [x for p in u for x in p]
                if flat != sent[0]:  # a non-feedthrough input changed since output()
                    in_vals[:] = flat
                    if fmi3:
                        status = set_fn(comp, in_vrs, n_in_refs, in_vals, n_in)
                    else:
                        status = set_fn(comp, in_vrs, n_in_refs, in_vals)
                    if status > 1:
                        fail(set_name, status)
                    sent[0] = flat[:]  # a copy, should the engine reuse its lists
            if fmi3:
                step(t)
            else:
                status = do_step(comp, t, h, 1)
                if status:
                    check(status, t)
        except Exception as exc:  # a failure, or the FMU's request to end (StopRequested)
            run._answer_with(None, exc)
            raise
        run.n += 1
        return (run.n,)

    return output, update
