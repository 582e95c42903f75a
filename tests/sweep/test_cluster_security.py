"""The local cluster of a sweep is the sweep's alone: TLS with its own credentials, on 127.0.0.1.

While a sweep runs (between two chunks), another process tries every port the
cluster listens on, as an intruder would: a Dask client that runs a function on
the workers, and the ``run`` message sent to a worker or nanny directly
(tests/sweep/intruder.py). Without TLS, and with TLS of other credentials, no
code runs (its marker file is never written); with the sweep's own
credentials (the control: the same attempts can run code) it does.
"""

from __future__ import annotations

import http.client
import json
import os
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import psutil
import pytest

from blocks.sweep import distributed
from blocks.sweep.distributed import run_sweep
from tests.sweep.test_distributed import (
    PYTHONPATH,
    FolderStore,
    failed_stand_in,
    plan,
    run_stand_in,
)

pytestmark = pytest.mark.slow

#: Seconds an intruder's attempt may wait for an answer (a failure guard, not a bound).
ATTEMPT_TIMEOUT = 5


@pytest.fixture(autouse=True)
def stand_in(monkeypatch):
    monkeypatch.setattr(distributed, "failed_result", failed_stand_in)
    monkeypatch.setenv("PYTHONPATH", PYTHONPATH)


def intrude(ports: list[int], marker: Path, credentials) -> dict[str, str]:
    """What tests/sweep/intruder.py, run as another process, achieved on each port."""
    request = {
        "ports": ports,
        "marker": str(marker),
        "timeout": ATTEMPT_TIMEOUT,
        "credentials": credentials,
    }
    done = subprocess.run(
        [sys.executable, "-m", "tests.sweep.intruder"],
        input=json.dumps(request),
        capture_output=True,
        text=True,
        cwd=PYTHONPATH,
        env={**os.environ, "PYTHONPATH": PYTHONPATH},
        timeout=120,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def listening(pids: list[int]) -> list[tuple[str, int]]:
    """The (address, port) of every TCP socket these processes listen on."""
    found = []
    for pid in pids:
        for conn in psutil.Process(pid).net_connections(kind="inet"):
            if conn.status == psutil.CONN_LISTEN:
                found.append((conn.laddr.ip, conn.laddr.port))
    return found


def http_status(port: int, route: str) -> int | str:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}{route}", timeout=5) as answer:
            return answer.status
    except urllib.error.HTTPError as exc:
        return exc.code
    except (OSError, ValueError, http.client.HTTPException) as exc:  # a comm port: no HTTP
        return type(exc).__name__


def test_no_other_process_can_run_code_on_a_sweeps_local_cluster(monkeypatch, tmp_path):
    made = []
    original = distributed.local_cluster

    def keep(stack, workers):
        made.append(original(stack, workers))
        return made[-1]

    monkeypatch.setattr(distributed, "local_cluster", keep)
    seen: dict[str, object] = {}

    def attack(k: int, n: int) -> None:
        if k == 0 or seen:  # before the cluster starts, or attacked already
            return
        cluster, security = made[0]
        seen["folder"] = Path(cluster.workers[0].local_directory).parent
        seen["mode"] = seen["folder"].stat().st_mode & 0o777
        workers = list(cluster.scheduler.workers.values())
        pids = [os.getpid(), *(w.pid for w in workers)]
        sockets = listening(pids)
        seen["sockets"] = sockets
        seen["addresses"] = [cluster.scheduler_address, *(w.address for w in workers)]
        ports = sorted({port for _, port in sockets})
        for kind in ("none", "other"):
            marker = tmp_path / kind
            marker.mkdir()
            seen[kind] = intrude(ports, marker, kind)
            seen[f"{kind} markers"] = sorted(p.name for p in marker.iterdir())
        own = {
            "ca": security.tls_ca_file,
            "cert": security.tls_client_cert,
            "key": security.tls_client_key,
        }
        marker = tmp_path / "own"
        marker.mkdir()
        seen["own"] = intrude(ports, marker, own)
        seen["own markers"] = sorted(p.name for p in marker.iterdir())
        seen["http"] = {
            (port, route): http_status(port, route)
            for port in ports
            for route in ("/info/main/workers.html", "/metrics", "/json/identity.json")
        }

    the_plan = plan(members=8, chunk=4)
    summary = run_sweep(
        the_plan, FolderStore(tmp_path / "store"), workers=1, progress=attack, run=run_stand_in
    )
    assert summary.complete and seen, "the attack ran while the sweep did"
    # what the workers spill is the sweep's too: a folder of mode 0700, removed at the end
    assert seen["folder"].name.startswith("blocks-sweep-") and seen["mode"] == 0o700
    assert not seen["folder"].exists()
    assert all(address.startswith("tls://127.0.0.1:") for address in seen["addresses"])
    assert seen["sockets"] and all(ip == "127.0.0.1" for ip, _ in seen["sockets"])
    for kind in ("none", "other"):
        assert seen[f"{kind} markers"] == [], seen[kind]
        assert "ran" not in seen[kind].values(), seen[kind]
    # The control: the same attempts with the sweep's own credentials run code, in the
    # worker by the scheduler (Client.run) and by the worker's own port (rpc run).
    scheduler_port = int(seen["addresses"][0].rpartition(":")[2])
    worker_port = int(seen["addresses"][1].rpartition(":")[2])
    assert seen["own"][f"client-{scheduler_port}"] == "ran", seen["own"]
    assert seen["own"][f"rpc-{worker_port}"] == "ran", seen["own"]
    assert {f"client-{scheduler_port}", f"rpc-{worker_port}"} <= set(seen["own markers"])
    assert 200 not in seen["http"].values(), seen["http"]  # no page but the health route
