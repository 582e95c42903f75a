"""Fuzz ``blocks plot`` with random metadata and npz files.

Whatever the files hold, the command exits 0 or 2, raises nothing (no
traceback), says what is wrong in one line, and writes nothing outside the
results folder (nor leaves anything beside it). BLOCKS_FUZZ_EXAMPLES=2000 in
the environment runs a longer campaign than the 40 examples of the suite.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from blocks.cli.main import main

PID = Path(__file__).resolve().parents[2] / "diagrams" / "pid_multirate.yaml"

#: Absolute names the fuzzer offers as plot files; none may ever be written.
ESCAPES = ["/tmp/blocks-fuzz-escape", "../../blocks-fuzz-escape", "../x", "..", "a/../../y"]

SIGNALS = ["reference.y", "plant.y", "limit.y", "nothing.y", "t", ""]


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("fuzz") / "results"
    argv = ["run", str(PID), "--out", str(folder), "--duration", "0.05", "--no-plots"]
    assert main(argv) == 0
    return folder


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**20), 10**20) | st.floats() | st.text(max_size=30),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def maybe(strategy):
    """A well-typed value most of the time, any JSON value sometimes."""
    return st.one_of(strategy, strategy, strategy, json_values)


signal_specs = st.fixed_dictionaries(
    {"name": maybe(st.sampled_from(SIGNALS))},
    optional={
        "component": maybe(st.none() | st.integers(-2, 4)),
        "label": maybe(st.text(max_size=20)),
    },
)

axes_specs = st.fixed_dictionaries(
    {"signals": maybe(st.lists(signal_specs, max_size=3))},
    optional={
        "title": maybe(st.text(max_size=30)),
        "x": maybe(st.none() | signal_specs),
        "xlabel": maybe(st.text(max_size=30)),
        "ylabel": maybe(st.text(max_size=30)),
        "hlines": maybe(
            st.lists(
                st.fixed_dictionaries(
                    {"value": maybe(st.floats())}, optional={"label": maybe(st.text(max_size=10))}
                ),
                max_size=2,
            )
        ),
    },
)

plot_specs = st.fixed_dictionaries(
    {"axes": maybe(st.lists(axes_specs, min_size=1, max_size=2))},
    optional={
        "title": maybe(st.text(max_size=300)),
        "file": maybe(st.sampled_from(ESCAPES) | st.text(max_size=300)),
    },
)

metadata = st.one_of(
    json_values,
    *[
        st.fixed_dictionaries(
            {"plots": maybe(st.lists(plot_specs, min_size=1, max_size=3))},
            optional={
                "members": maybe(st.none() | st.integers(0, 3)),
                "status": maybe(st.sampled_from(["completed", "interrupted"])),
            },
        )
    ]
    * 3,
)

arrays = st.one_of(
    st.integers(0, 12).map(lambda n: np.linspace(0, 1, n)),
    st.tuples(st.integers(0, 12), st.integers(0, 3)).map(lambda s: np.ones(s)),
    st.tuples(st.integers(1, 2), st.integers(0, 12), st.integers(1, 2)).map(np.zeros),
    st.sampled_from([np.array(["text"]), np.array([1, 2], dtype=np.int8), np.zeros((2, 2, 2, 2))]),
)


@st.composite
def npz_files(draw) -> bytes | None:
    """None (keep the good file), random bytes, a mangled good file, or random arrays."""
    kind = draw(st.sampled_from(["good", "good", "good", "bytes", "mangled", "arrays"]))
    if kind == "good":
        return None
    if kind == "bytes":
        return draw(st.binary(max_size=200))
    if kind == "arrays":
        names = st.sampled_from(["t", *SIGNALS, "t@plant.y", "t@nothing.y", "x/../y"])
        content = draw(st.dictionaries(names, arrays, max_size=4))
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w") as archive:
            for name, array in content.items():
                with archive.open(f"{name}.npy", "w") as member:
                    np.save(member, array)
        return buffer.getvalue()
    return b"mangled"  # replaced by the test with a mangled copy of the good file


@settings(
    max_examples=int(os.environ.get("BLOCKS_FUZZ_EXAMPLES", "40")),
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(
    meta=metadata,
    npz=npz_files(),
    cuts=st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), max_size=4),
    use_good_metadata=st.booleans(),
    use_out=st.booleans(),
)
def test_plot_never_crashes_nor_writes_outside(good, meta, npz, cuts, use_good_metadata, use_out):
    sandbox = Path(tempfile.mkdtemp(prefix="blocks-fuzz-"))
    try:
        folder = sandbox / "a" / "b" / "results"
        shutil.copytree(good, folder)
        if not use_good_metadata:
            (folder / "metadata.json").write_text(json.dumps(meta))
        if npz == b"mangled":
            data = bytearray((good / "results.npz").read_bytes())
            for position, value in cuts:
                data[position % len(data)] = value
            npz = bytes(data)
        if npz is not None:
            (folder / "results.npz").write_bytes(npz)
        (sandbox / "cwd").mkdir()
        before = {p for p in sandbox.rglob("*") if folder not in p.parents}

        out = sandbox / "png"
        code, err = _plot(folder, *(["--out", str(out)] if use_out else []), cwd=sandbox / "cwd")

        event(f"exit {code}: {err.replace(str(folder), 'F')[20:70]}")
        assert code in (0, 2), err
        if code == 2:
            assert err.startswith("blocks plot: error: ") and err.count("\n") == 1, err
        after = {p for p in sandbox.rglob("*") if folder not in p.parents}
        if use_out:  # --out gets PNGs (only), and nothing else is made
            assert all(p.name.endswith(".png") for p in out.glob("*"))
            after -= {out, *out.glob("*")}
        assert after == before, after - before
        assert not Path("/tmp/blocks-fuzz-escape.png").exists()
        for png in folder.glob("*.png"):
            assert png.parent == folder and not png.name.startswith(".")
    finally:
        shutil.rmtree(sandbox)


def _plot(folder: Path, *options: str, cwd: Path) -> tuple[int, str]:
    here = os.getcwd()
    out, err = io.StringIO(), io.StringIO()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(["plot", str(folder), *options])
    finally:
        os.chdir(here)
    return code, err.getvalue()
