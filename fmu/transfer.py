"""What a live FMU's ports need per hit: ``send(flat)`` the inputs, ``read()`` the outputs.

``send`` takes the input ports' components flattened in port order (floats);
``read`` returns the output ports' values as the engine wants them, a tuple of
one tuple of floats per port. Both are closures prepared once per run:

* when every port variable is Real/Float64 (the common case) they call the
  FMU's ``SetReal``/``GetReal`` (``SetFloat64``/``GetFloat64``) directly
  through ctypes on preallocated arrays, every status checked;
* otherwise they go through one :class:`~fmu.channels.Channel` per FMI type,
  which converts and checks integer and Boolean values.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence

from fmpy.model_description import ModelVariable

from fmu.channels import Channel
from fmu.instance import FMUInstance
from fmu.ports import MappedPort

Send = Callable[[Sequence[float]], None]
Read = Callable[[], tuple]


def channels(
    inst: FMUInstance,
    ports: Sequence[MappedPort],
    side: str,
    split: Callable[[ModelVariable], Hashable] | None = None,
) -> list[tuple[list[int], Channel]]:
    """One channel per FMI type of ``ports``' variables, with the flat positions it serves.

    ``split(variable)``, if given, parts each type's variables further: one channel
    per type and value of ``split`` (a model-exchange FMU's discrete inputs apart
    from its continuous ones).
    """
    groups: dict[Hashable, list[tuple[object, int, list[int], list[str]]]] = {}
    position = 0
    for mp in ports:
        k = 0
        for var, size in zip(mp.variables, mp.sizes, strict=True):
            where = [_component(side, mp, k + j) for j in range(size)]
            group = (var.type, split(var) if split is not None else None)
            groups.setdefault(group, []).append(
                (var, size, list(range(position, position + size)), where)
            )
            position += size
            k += size
    result = []
    for members in groups.values():
        variables = [m[0] for m in members]
        sizes = [m[1] for m in members]
        positions = [p for m in members for p in m[2]]
        components = [w for m in members for w in m[3]]
        result.append((positions, Channel(inst, variables, sizes, components)))
    return result


def _component(side: str, mp: MappedPort, i: int) -> str:
    port = mp.port
    return f"{side} port {port.name!r}" + (f" component [{i}]" if port.width > 1 else "")


def make_send(inst: FMUInstance, ports: Sequence[MappedPort]) -> Send:
    """``send(flat)``: write the input components into the FMU."""
    chans = channels(inst, ports, "input")
    if not chans:
        return lambda flat: None
    if len(chans) == 1:
        ((_, channel),) = chans
        if channel.real:
            return _fast_send(inst, channel)
        return channel.set

    def send(flat: Sequence[float]) -> None:
        for positions, channel in chans:
            channel.set([flat[i] for i in positions])

    return send


def make_read(inst: FMUInstance, ports: Sequence[MappedPort]) -> Read:
    """``read()``: the output ports' values, one tuple of floats per port."""
    bounds, lo = [], 0
    for mp in ports:
        bounds.append((lo, lo + mp.port.width))
        lo += mp.port.width
    chans = channels(inst, ports, "output")
    single = len(bounds) == 1
    if len(chans) == 1 and chans[0][1].real:
        get = _fast_get(inst, chans[0][1])
    elif len(chans) == 1:
        get = chans[0][1].get
    else:
        n = lo

        def get() -> list[float]:
            values = [0.0] * n
            for positions, channel in chans:
                for i, v in zip(positions, channel.get(), strict=True):
                    values[i] = v
            return values

    if single:
        return lambda: (tuple(get()),)

    def read() -> tuple:
        values = get()
        return tuple([tuple(values[a:b]) for a, b in bounds])

    return read


def _fast_send(inst: FMUInstance, channel: Channel) -> Send:
    set_fn, comp, vrs, values = channel.set_fn, inst.component, channel.vrs, channel.values
    n_refs, n = channel.n_refs, channel.size
    name, fail = channel.set_name, inst.fail
    if inst.fmi3:

        def send3(flat: Sequence[float]) -> None:
            values[:] = flat
            status = set_fn(comp, vrs, n_refs, values, n)
            if status > 1:
                fail(name, status)

        return send3

    def send2(flat: Sequence[float]) -> None:
        values[:] = flat
        status = set_fn(comp, vrs, n_refs, values)
        if status > 1:
            fail(name, status)

    return send2


def _fast_get(inst: FMUInstance, channel: Channel) -> Callable[[], list[float]]:
    get_fn, comp, vrs, values = channel.get_fn, inst.component, channel.vrs, channel.values
    n_refs, n = channel.n_refs, channel.size
    name, fail = channel.get_name, inst.fail
    if inst.fmi3:

        def get3() -> list[float]:
            status = get_fn(comp, vrs, n_refs, values, n)
            if status > 1:
                fail(name, status)
            return values[:]

        return get3

    def get2() -> list[float]:
        status = get_fn(comp, vrs, n_refs, values)
        if status > 1:
            fail(name, status)
        return values[:]

    return get2
