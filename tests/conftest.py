"""Settings of the whole test session.

Compiled runs: numba compiles each traced diagram of the tests once. At
``NUMBA_OPT=0`` that takes about half as long, and the results are the same
bits at every optimisation level (the generated code uses no fastmath: each
operation is the IEEE operation the block wrote), which the engine tests check
against the interpreted loop. Benchmarks run at numba's default level.
"""

import os

os.environ.setdefault("NUMBA_OPT", "0")
