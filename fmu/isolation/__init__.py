"""Running an FMU in a child process (the fmu block's default, ``isolate: true``).

The child (:mod:`fmu.isolation.server`) makes the same :class:`~fmu.run.FMURun`
the block would make in-process and answers the block's calls over a socket
pair; the parent's :class:`~fmu.isolation.client.IsolatedRun` forwards
``output``/``update`` and waits at most ``timeout`` seconds for each answer. A
crash of the FMU (segfault, abort, exit) or a hang then kills only the child:
the run stops with an :class:`~fmu.errors.FMUCrashError` naming the call, and
the simulator adds the block and the time and keeps the rows so far. The child
runs the FMU's native code, so what it sends is untrusted: the messages are
data only (:mod:`fmu.isolation.protocol`: numbers and text, no pickle), each
checked before it is used; anything else is an :class:`~fmu.errors.FMUProtocolError`.
"""
