"""Unpacked FMU folders carry their owner's pid and never outlive it; archives are bounded.

A folder is ``blocks-fmu-<pid>-*``; the first unpacking in a process removes those
whose process is gone (one killed by a signal cannot clean up). An archive may hold
at most 10,000 members, refused on its zip directory before zipfile parses it (a
million members cost 10 s and 614 MB before); a model description may declare at
most 100,000 variables, refused while streaming, and reading it is linear in their
number. The costs are bounded by counts (records and XML events read, bytes
allocated) and CPU-time ratios, never by the wall clock.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
import zipfile

import pytest

import fmu.description as description
import fmu.scratch as scratch
from fmu.archive import MAX_DIRECTORY_BYTES, MAX_FILES, check_archive
from fmu.block import FMUBlock
from fmu.description import MAX_VARIABLES, load_description
from fmu.errors import FMUFileError
from fmu.scratch import new_folder, owner, remove_stale_folders

from .zip_directories import directory_zip


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    folder = tmp_path / "tmpdir"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def dead_pid() -> int:
    """The pid of a process that has ended."""
    done = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"],
        check=True,
        capture_output=True,
        text=True,
    )
    return int(done.stdout)


def test_folders_are_named_after_their_owner_and_stale_ones_are_swept(private_tmp, monkeypatch):
    stale = private_tmp / f"blocks-fmu-{dead_pid()}-abcd"
    (stale / "binaries").mkdir(parents=True)
    alive = private_tmp / f"blocks-fmu-{os.getppid()}-efgh"  # our parent runs
    alive.mkdir()
    other = private_tmp / "blocks-fmu-export-xyz"  # not one of ours: no pid
    other.mkdir()
    monkeypatch.setattr(scratch, "_swept_in", None)  # as in a fresh process
    folder = new_folder()
    assert owner(folder) == os.getpid()
    assert not stale.exists() and alive.exists() and other.exists()
    assert remove_stale_folders(private_tmp) == []
    scratch.remove_folder(folder)


def test_a_killed_process_leaves_a_folder_the_next_one_removes(counter_fmu, private_tmp):
    code = (
        "import os, signal, tempfile, sys\n"
        f"tempfile.tempdir = {str(private_tmp)!r}\n"
        "from fmu.block import FMUBlock\n"
        f"block = FMUBlock({str(counter_fmu)!r}, dt=0.01, isolate=False)\n"
        "block.prepare()\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True)
    assert done.returncode == -9
    (left,) = private_tmp.iterdir()
    assert owner(left) is not None and owner(left) != os.getpid()
    assert remove_stale_folders(private_tmp) == [left]
    assert list(private_tmp.iterdir()) == []


def test_the_first_block_made_in_a_process_sweeps(counter_fmu, private_tmp, monkeypatch):
    stale = private_tmp / f"blocks-fmu-{dead_pid()}-left"
    stale.mkdir()
    monkeypatch.setattr(scratch, "_swept_in", None)  # as in a fresh process
    FMUBlock(str(counter_fmu), dt=0.01).close()  # no run: only the archive is read
    assert not stale.exists()


def big_fmu(path, n: int):
    variables = "".join(
        f'<ScalarVariable name="x[{i}]" valueReference="{i}" causality="output" '
        f'variability="continuous" initial="exact"><Real start="0"/></ScalarVariable>'
        for i in range(1, n + 1)
    )
    outputs = "".join(f'<Unknown index="{i}" dependencies=""/>' for i in range(1, n + 1))
    xml = (
        '<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="2.0" '
        'modelName="big" guid="{0}" variableNamingConvention="structured">'
        '<CoSimulation modelIdentifier="big"/>'
        f"<ModelVariables>{variables}</ModelVariables><ModelStructure><Outputs>{outputs}"
        "</Outputs></ModelStructure></fmiModelDescription>"
    )
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        z.writestr("binaries/linux64/big.so", b"not loaded")
    return path


def test_more_variables_than_the_cap_are_refused_while_streaming(tmp_path, monkeypatch):
    """Refused after reading the first 100,001 variables' XML events, before FMPy parses it."""
    path = big_fmu(tmp_path / "huge.fmu", MAX_VARIABLES + 1_000)
    events = [0]
    iterparse = description.etree.iterparse

    def counted(*args, **kwargs):
        for event in iterparse(*args, **kwargs):
            events[0] += 1
            yield event

    def not_reached(*args, **kwargs):
        raise AssertionError("the description was parsed in full")

    monkeypatch.setattr(description.etree, "iterparse", counted)
    monkeypatch.setattr(description, "read_model_description", not_reached)
    with pytest.raises(FMUFileError, match="huge.fmu: declares more than 100000 variables"):
        FMUBlock(str(path), dt=0.01)
    # start and end of each variable and of its <Real>, and the few elements before
    assert events[0] <= 4 * (MAX_VARIABLES + 1) + 10


def _cpu_seconds(path) -> float:
    """The CPU time of making the block on ``path``, the best of two tries, s."""
    best = float("inf")
    for _ in range(2):
        started = time.process_time()
        FMUBlock(str(path), dt=0.01).close()
        best = min(best, time.process_time() - started)
    return best


def test_reading_a_description_is_linear(tmp_path):
    """Five times the variables cost about five times the CPU time (FMPy's name parser: 17 s
    for 20,000, growing faster); bounded at twice that, far below a square law's 25."""
    small = big_fmu(tmp_path / "small.fmu", 4_000)
    big = big_fmu(tmp_path / "big.fmu", 20_000)
    block = FMUBlock(str(big), dt=0.01)
    assert [(p.name, p.width) for p in block.output_ports] == [("x", 20_000)]
    block.close()
    ratio = _cpu_seconds(big) / _cpu_seconds(small)
    # Linear is 5x, quadratic 25x; a loaded machine inflates the larger one (shared caches).
    assert ratio < 17.0, f"CPU time grows {ratio:.1f} times for 5 times the variables"


def _refused_cheaply(path, said: str, monkeypatch) -> int:
    """Check that ``path`` is refused with ``said`` before zipfile lists it; peak bytes."""

    def not_listed(*args, **kwargs):
        raise AssertionError("zipfile parsed the directory")

    monkeypatch.setattr(zipfile, "ZipFile", not_listed)
    tracemalloc.start()
    try:
        with pytest.raises(FMUFileError, match=said):
            check_archive(path)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        monkeypatch.undo()


def test_a_million_members_are_refused_on_the_declared_count(tmp_path, monkeypatch):
    path = directory_zip(tmp_path / "million.fmu", 1_000_000)  # 47 MB of directory records
    peak = _refused_cheaply(path, "holds 1000000 files, more than 10000", monkeypatch)
    assert peak < 1 << 20  # the end record read, not the directory


def test_a_zip64_count_is_read_too(tmp_path, monkeypatch):
    path = directory_zip(tmp_path / "zip64.fmu", 20_000, zip64=True)
    peak = _refused_cheaply(path, "holds 20000 files, more than 10000", monkeypatch)
    assert peak < 1 << 20


def test_a_lying_count_is_not_believed(tmp_path, monkeypatch):
    """The end record says 3 members; the directory's records are counted up to the limit."""
    path = directory_zip(tmp_path / "liar.fmu", MAX_FILES + 2_000, declared=3)
    peak = _refused_cheaply(path, "holds more than 10000 files", monkeypatch)
    assert peak < 2 * path.stat().st_size  # the directory read once, no object per member


def test_a_directory_past_its_size_bound_is_not_read(tmp_path, monkeypatch):
    path = directory_zip(tmp_path / "wide.fmu", 5, declared_size=MAX_DIRECTORY_BYTES + 1)
    peak = _refused_cheaply(
        path, f"its zip directory has {MAX_DIRECTORY_BYTES + 1} bytes", monkeypatch
    )
    assert peak < 1 << 20


@pytest.mark.parametrize("zip64", [False, True], ids=["zip", "zip64"])
def test_an_archive_within_the_bounds_is_listed(tmp_path, zip64):
    path = directory_zip(tmp_path / "small.fmu", 5, zip64=zip64)
    assert [info.filename for info in check_archive(path)] == [f"m{i:07d}" for i in range(5)]
    with pytest.raises(FMUFileError, match="holds more than 4 files"):
        check_archive(directory_zip(tmp_path / "liar.fmu", 5, declared=4), max_files=4)


def test_an_illegal_structured_name_is_a_problem(tmp_path):
    path = big_fmu(tmp_path / "names.fmu", 2)
    with zipfile.ZipFile(path) as z:
        xml = z.read("modelDescription.xml").decode().replace('name="x[2]"', 'name="2x"')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
    with pytest.raises(FMUFileError, match="'2x' is not legal under the structured naming"):
        load_description(str(path), "names.fmu")
