"""The fmu block's hot path: output and update closures over raw ctypes calls.

For a co-simulation FMU whose ports are all Real (Float64), each hit costs one
``SetReal`` (skipped in ``update`` when the inputs did not change since
``output``), one ``GetReal`` and one ``DoStep``, with preallocated arrays and
every status checked. Other FMUs (model exchange, integer or Boolean ports) go
through :class:`~fmu.run.FMURun`'s general methods.
"""

from __future__ import annotations

from ctypes import byref, c_bool, c_double

from blocks.engine.block import Block
from fmu.run import FMURun


def fast_kernels(block: Block, run: FMURun):
    """The (output, update) functions of an fmu ``block`` whose run is ``run``."""
    if not run.all_real:
        return block.output, block.update
    bounds = run.out_bounds
    follow, step = run.follow, run.step
    single = len(block.input_ports) == 1
    has_inputs = bool(block.input_ports)
    dt = block.dt

    fmi3 = block.model_description.fmiVersion.startswith("3")
    prefix = "fmi3" if fmi3 else "fmi2"
    set_call, get_call, step_call = (f"{prefix}{n}" for n in ("SetReal", "GetReal", "DoStep"))
    if fmi3:
        set_call, get_call = "fmi3SetFloat64", "fmi3GetFloat64"
    terminated = c_bool()
    event, terminate, early = byref(c_bool()), byref(terminated), byref(c_bool())
    last = byref(c_double())

    def flatten(inputs):
        return inputs[0] if single else [x for u in inputs for x in u]

    def send(fast, flat):
        """Set the FMU's Real inputs to ``flat``, status checked."""
        comp, set_real, in_vrs, in_vals, n_in = fast[:5]
        in_vals[:] = flat
        if fmi3:
            status = set_real(comp, in_vrs, n_in, in_vals, n_in)
        else:
            status = set_real(comp, in_vrs, n_in, in_vals)
        if status > 1:
            run.inst.fail(set_call, status)
        run.last_inputs = flat

    def output(t, state, inputs):
        if state[0] != run.n or not run.started:
            follow(t, state[0], inputs)
        fast = run.fast
        if fast is None:
            if has_inputs:
                run.real_in.set(flatten(inputs))
            values = run.real_out.get()
            return tuple([tuple(values[a:b]) for a, b in bounds])
        comp, _, _, _, n_in, get_real, out_vrs, out_vals, n_out, _ = fast
        if n_in:
            send(fast, flatten(inputs))
        status = (
            get_real(comp, out_vrs, n_out, out_vals, n_out)
            if fmi3
            else get_real(comp, out_vrs, n_out, out_vals)
        )
        if status > 1:
            run.inst.fail(get_call, status)
        values = out_vals[:]
        return tuple([tuple(values[a:b]) for a, b in bounds])

    def update(t, state, inputs):
        if state[0] != run.n or not run.started:
            follow(t, state[0], inputs)
        fast = run.fast
        if fast is None:
            if has_inputs:
                run.real_in.set(flatten(inputs))
            step(t, dt)
            return (run.n,)
        comp, _, _, _, n_in, _, _, _, _, do_step = fast
        if n_in:
            flat = flatten(inputs)
            if flat != run.last_inputs:  # a non-feedthrough input changed since output()
                send(fast, flat)
        if fmi3:
            status = do_step(comp, t, dt, True, event, terminate, early, last)
            if terminated.value:
                run.inst.fail(step_call, status, f"asked to terminate at t = {t:g} s")
        else:
            status = do_step(comp, t, dt, 1)
        if status > 1:
            run.inst.fail(step_call, status)
        run.n += 1
        return (run.n,)

    return output, update
