"""Another process that tries to run code on a sweep's local cluster (tests/sweep).

Run as ``python -m tests.sweep.intruder`` with a JSON request on stdin::

    {"ports": [34937, ...], "marker": "/tmp/.../markers", "timeout": 2,
     "credentials": "none" | "other" | {"ca": PEM, "cert": PEM, "key": PEM}}

For each port it tries what an intruder would: a Dask client that runs a
function on every worker (``Client.run``), and the ``run`` message a worker or
nanny answers, sent directly (``rpc(...).run``). The function touches
``MARKER/<attempt>``. ``none`` speaks plain TCP, ``other`` TLS with a key and
certificate of its own (``Security.temporary()``), a mapping TLS with the
credentials given (the test's control: with the sweep's own, code runs). It
prints ``{attempt: "ran" or the error}`` as JSON.
"""

from __future__ import annotations

import asyncio
import functools
import json
import pathlib
import pickle
import sys
from typing import Any


def _security(credentials: Any) -> Any:
    from distributed.security import Security

    if credentials == "none":
        return None
    if credentials == "other":
        return Security.temporary()
    return Security(
        tls_ca_file=credentials["ca"],
        tls_client_cert=credentials["cert"],
        tls_client_key=credentials["key"],
        require_encryption=True,
    )


async def _attempt(kind: str, address: str, security: Any, marker: pathlib.Path, timeout: float):
    from distributed import Client
    from distributed.core import rpc

    touch = functools.partial(pathlib.Path.touch, marker / f"{kind}-{address.rpartition(':')[2]}")

    async def client_run() -> None:
        async with Client(address, security=security, asynchronous=True, timeout=timeout) as c:
            await c.run(touch)

    async def rpc_run() -> None:
        args = security.get_connection_args("client") if security else {}
        async with rpc(address, timeout=timeout, connection_args=args) as remote:
            await remote.run(function=pickle.dumps(touch))

    try:  # a port that is not a comm (HTTP) never answers the handshake: the outer timeout
        await asyncio.wait_for(client_run() if kind == "client" else rpc_run(), 2 * timeout)
        return "ran"
    except (TimeoutError, Exception) as exc:
        return f"{type(exc).__name__}: {exc}"[:300]


async def _main(request: dict[str, Any]) -> dict[str, str]:
    security = _security(request["credentials"])
    scheme = "tcp" if security is None else "tls"
    marker = pathlib.Path(request["marker"])
    attempts = {
        f"{kind}-{port}": _attempt(
            kind, f"{scheme}://127.0.0.1:{port}", security, marker, request["timeout"]
        )
        for port in request["ports"]
        for kind in ("client", "rpc")
    }
    results = await asyncio.gather(*attempts.values())
    return dict(zip(attempts, results, strict=True))


if __name__ == "__main__":
    print(json.dumps(asyncio.run(_main(json.loads(sys.stdin.read())))))
