"""Sampled matrices kept in the compile cache, so that a second run needs no scipy.linalg.

Importing scipy.linalg costs about 0.35 s of CPU, a third of a warm ``blocks run`` of
Figure 1, for two 4×4 matrix exponentials. The sampled matrices of a system are
kept as an entry of the compile cache (:mod:`blocks.engine.trace.compile_cache`: a
folder only the user can write), named by the SHA-256 of what they are computed from
(the method, the period, the continuous matrices' shapes and bits, and the versions of
scipy and numpy), so the next run reads them instead of computing them.

An entry is JSON text: each number as ``float.hex`` (exactly its bits) and the SHA-256
of the numbers, checked when it is read. Nothing in it is executed; an entry that is
damaged, of the wrong shape or missing is computed again and rewritten. A cache folder
that cannot be used (others can write it, a full disk) only means the matrices are
computed each time: the compiled engine says so when it uses the same folder.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Sequence

import numpy as np

from blocks.library.sampling import Matrices4, sample

#: The cache entries' kind (their files are ``sampled_<32 hex digits>.json``).
KIND = "sampled"


def sampled(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, dt: float,
            method: str = "zoh") -> Matrices4:  # fmt: skip
    """:func:`~blocks.library.sampling.sample` of the system, read from the cache if kept."""
    a, b, c, d = (np.ascontiguousarray(m, dtype=float) for m in (a, b, c, d))
    shapes = _shapes(a, b, c)
    name = f"{KIND}_{_key(a, b, c, d, float(dt), method)}.json"
    folder = _folder()
    if folder is not None:
        kept = _read(folder, name, shapes)
        if kept is not None:
            return kept
    matrices = sample(a, b, c, d, dt, method)
    if folder is not None:
        _write(folder, name, matrices)
    return matrices


def _shapes(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> list[tuple[int, int]]:
    """The shapes of Ad, Bd, Cd, Dd: n×n, n×m, p×n, p×m."""
    n, m, p = a.shape[0], b.shape[1], c.shape[0]
    return [(n, n), (n, m), (p, n), (p, m)]


def _key(a, b, c, d, dt: float, method: str) -> str:
    from blocks.engine.results import package_versions  # read once per process

    scipy, numpy = (package_versions()[name] for name in ("scipy", "numpy"))
    digest = hashlib.sha256(f"{method} {dt.hex()} scipy {scipy} numpy {numpy}".encode())
    for m in (a, b, c, d):
        digest.update(repr(m.shape).encode())
        digest.update(m.astype("<f8").tobytes())
    return digest.hexdigest()[:32]


def _folder():
    """The compile cache's folder, or None when it cannot be used."""
    from blocks.engine.trace import compile_cache as cache

    try:
        return cache.private_folder(cache.cache_folder())
    except (cache.UntrustedFolder, OSError):
        return None


def _numbers_digest(matrices: Sequence[list[list[str]]]) -> str:
    return hashlib.sha256(json.dumps(matrices).encode()).hexdigest()


def _read(folder, name: str, shapes: list[tuple[int, int]]) -> Matrices4 | None:
    """The entry's matrices if it is whole and of ``shapes``, else None."""
    from blocks.engine.trace import compile_cache as cache

    text = cache.read_text(folder, name)
    if text is None:
        return None
    try:
        entry = json.loads(text)
        numbers = entry["matrices"]
        if entry["sha256"] != _numbers_digest(numbers) or len(numbers) != 4:
            return None
        out = []
        for rows, (r, k) in zip(numbers, shapes, strict=True):
            if len(rows) != r or any(len(row) != k for row in rows):
                return None
            out.append(np.array([[float.fromhex(x) for x in row] for row in rows]).reshape(r, k))
    except (ValueError, TypeError, KeyError):
        return None
    return tuple(out)  # type: ignore[return-value]


def _write(folder, name: str, matrices: Matrices4) -> None:
    """Keep the entry; a cache that cannot be written keeps nothing (and says nothing)."""
    from blocks.engine.trace import compile_cache as cache

    numbers = [[[float(x).hex() for x in row] for row in m.tolist()] for m in matrices]
    text = json.dumps({"matrices": numbers, "sha256": _numbers_digest(numbers)})
    with contextlib.suppress(OSError):
        cache.write_text(folder, name, text)
