"""Results.load trusts nothing: zip headers, npy headers and metadata are checked before use."""

from __future__ import annotations

import json
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from blocks import Diagram, Results, Simulator
from blocks.engine.results import ReadLimits, ResultsFileError
from blocks.library import Constant


def bomb_npz(path: Path, declared: int, payload: bytes = b"") -> Path:
    """A zip of one deflated member ``c.y.npy`` that declares ``declared`` bytes inflated.

    Written by hand (zip64 sizes), since zipfile writes only the sizes of what it is given:
    the reader must refuse it on the declared size alone, before inflating anything.
    """
    name = b"c.y.npy"
    data = zlib.compressobj(9, zlib.DEFLATED, -15)
    compressed = data.compress(payload) + data.flush()
    crc = zlib.crc32(payload)
    zip64 = struct.pack("<HHQQ", 0x0001, 16, declared, len(compressed))
    local = (
        struct.pack(
            "<IHHHHHIIIHH", 0x04034B50, 45, 0, 8, 0, 0, crc, 0xFFFFFFFF, 0xFFFFFFFF, len(name), 20
        )
        + name
        + zip64
    )
    central = (
        struct.pack(
            "<IHHHHHHIIIHHHHHII",
            0x02014B50,
            45,
            45,
            0,
            8,
            0,
            0,
            crc,
            0xFFFFFFFF,
            0xFFFFFFFF,
            len(name),
            20,
            0,
            0,
            0,
            0,
            0,
        )
        + name
        + zip64
    )
    end = struct.pack(
        "<IHHHHIIH", 0x06054B50, 0, 0, 1, 1, len(central), len(local) + len(compressed), 0
    )
    path.write_bytes(local + compressed + central + end)
    return path


@pytest.fixture
def saved(tmp_path: Path) -> Path:
    d = Diagram("small")
    d.add("c", Constant([1.0, 2.0]))
    d.record("c.y")
    folder = tmp_path / "results"
    Simulator(d, base_step=0.01).run(0.1).save(folder)
    return folder


def rewrite_npz(folder: Path, **arrays: np.ndarray) -> None:
    with np.load(folder / "results.npz") as data:
        current = {k: data[k] for k in data.files}
    np.savez(folder / "results.npz", **(current | arrays))


def test_a_zip_bomb_is_refused_on_its_declared_size(saved):
    bomb_npz(saved / "results.npz", declared=int(4.5 * 2**30), payload=b"\0" * 1000)
    with pytest.raises(ResultsFileError) as info:
        Results.load(saved)
    assert str(info.value) == (
        f"{saved}/results.npz: array 'c.y.npy' inflates to 4.5 GiB, "
        "more than the cap of 1 GiB per array"
    )


def test_the_caps_are_named_and_can_be_set(saved):
    with pytest.raises(ResultsFileError, match="more than the cap of 100 bytes per array"):
        Results.load(saved, ReadLimits(max_array_bytes=100))
    with pytest.raises(ResultsFileError, match="more than the cap of 300 bytes in all"):
        Results.load(saved, ReadLimits(max_total_bytes=300))
    with pytest.raises(ResultsFileError, match="holds 2 arrays, more than the cap of 1 arrays"):
        Results.load(saved, ReadLimits(max_arrays=1))
    with pytest.raises(ResultsFileError, match=r"metadata.json: is \d+ bytes, more than the cap"):
        Results.load(saved, ReadLimits(max_metadata_bytes=100))


def test_an_npy_header_that_claims_more_than_its_size_is_refused(saved):
    """A tiny member whose header claims a huge shape must not allocate that shape."""
    import io

    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buffer, {"descr": "<f8", "fortran_order": False, "shape": (10**12, 2)}
    )
    with zipfile.ZipFile(saved / "results.npz", "w") as archive:
        archive.writestr("t.npy", _npy(np.zeros(11)))
        archive.writestr("c.y.npy", buffer.getvalue() + b"\0" * 16)
    with pytest.raises(ResultsFileError, match=r"'c.y.npy' declares shape \(1000000000000, 2\)"):
        Results.load(saved)


def _npy(array: np.ndarray) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("array", "message"),
    [
        (np.array([object()], dtype=object), "holds object, not numbers"),
        (np.array(["text"]), "holds <U4, not numbers"),
        (np.zeros(3, dtype=[("a", "<f8")]), "not numbers"),
    ],
)
def test_arrays_of_other_things_than_numbers_are_refused(saved, array, message):
    with zipfile.ZipFile(saved / "results.npz", "a") as archive:
        archive.writestr("x.npy", _npy(array) if array.dtype != object else _pickled(array))
    with pytest.raises(ResultsFileError, match=message):
        Results.load(saved)


def _pickled(array: np.ndarray) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=True)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("arrays", "message"),
    [
        ({"t": np.zeros((11, 1))}, "has no time array t of one dimension"),
        ({"c.y": np.zeros(11)}, r"signal 'c.y' has shape \(11,\), not \(samples, width\)"),
        ({"c.y": np.zeros((5, 2))}, "with 11 samples"),
        ({"t@c.y": np.zeros(3)}, "with 3 samples"),
        ({"t@ghost": np.zeros(3)}, "holds a time base t@ghost but no signal ghost"),
    ],
)
def test_arrays_of_other_shapes_than_a_run_writes_are_refused(saved, arrays, message):
    rewrite_npz(saved, **arrays)
    with pytest.raises(ResultsFileError, match=message):
        Results.load(saved)


def test_other_files_in_the_zip_are_refused(saved):
    with zipfile.ZipFile(saved / "results.npz", "a") as archive:
        archive.writestr("../../evil.sh", b"#!/bin/sh")
    with pytest.raises(ResultsFileError, match="holds '../../evil.sh', which is not an array"):
        Results.load(saved)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[1, 2]", "holds a list, not a JSON object"),
        ('"x"', "holds the string 'x', not a JSON object"),
        ('{"status": 5}', "status: expected a string, got the number 5"),
        ('{"members": "x"}', "members: expected a positive integer or null, got the string 'x'"),
        ('{"members": true}', "members: expected a positive integer or null, got the boolean"),
        ('{"members": 3}', "signal 'c.y' has shape"),
        ("[" * 100_000 + "]" * 100_000, "is nested too deeply"),
        ("{bad", "is not valid JSON"),
        (b"\xff\xfe{".decode("latin-1"), "is not valid JSON"),
    ],
)
def test_metadata_of_another_shape_is_refused_naming_the_file(saved, text, message):
    (saved / "metadata.json").write_text(text, encoding="latin-1")
    with pytest.raises(ResultsFileError) as info:
        Results.load(saved)
    assert str(info.value).startswith(str(saved))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_what_a_run_writes_loads(saved):
    back = Results.load(saved)
    assert back["c.y"].shape == (11, 2)
    assert back["c.y"].flags.writeable
    assert json.loads((saved / "metadata.json").read_text())["status"] == "completed"


# -- the folder's files: regular files of it only (see blocks/engine/untrusted_files.py) -------


def test_a_missing_folder_is_a_typed_error_of_one_line(tmp_path):
    from blocks.engine.results import MissingResultsError

    with pytest.raises(MissingResultsError) as info:
        Results.load(tmp_path / "nowhere")
    assert str(info.value) == f"{tmp_path}/nowhere: no such folder"
    assert isinstance(info.value, ResultsFileError) and isinstance(info.value, FileNotFoundError)
    (tmp_path / "empty").mkdir()
    with pytest.raises(MissingResultsError, match=r"empty/results.npz: no such file"):
        Results.load(tmp_path / "empty")


@pytest.mark.parametrize("name", ["results.npz", "metadata.json"])
def test_a_file_that_is_a_link_out_of_the_folder_is_refused(saved, tmp_path, name):
    outside = tmp_path / "outside"
    outside.write_bytes((saved / name).read_bytes())  # even a link to a good file
    (saved / name).unlink()
    (saved / name).symlink_to(outside)
    with pytest.raises(ResultsFileError) as info:
        Results.load(saved)
    assert str(info.value) == f"{saved}/{name}: is a symbolic link, which is not followed"


def test_metadata_that_is_a_link_to_an_endless_device_is_refused(saved):
    (saved / "metadata.json").unlink()
    (saved / "metadata.json").symlink_to("/dev/zero")
    with pytest.raises(ResultsFileError, match="metadata.json: is a symbolic link"):
        Results.load(saved)


def test_metadata_that_is_a_fifo_is_refused_without_being_opened(saved):
    import os

    (saved / "metadata.json").unlink()
    os.mkfifo(saved / "metadata.json")
    writer = os.open(saved / "metadata.json", os.O_RDWR | os.O_NONBLOCK)  # a reader gets bytes
    try:
        os.write(writer, b'{"status": "from the pipe"}')
        with pytest.raises(ResultsFileError, match="metadata.json: is a FIFO"):
            Results.load(saved)
    finally:
        os.close(writer)


def _zip_of(path: Path, n: int, monkeypatch=None) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("t.npy", _npy(np.zeros(3)))
        for i in range(1, n):
            archive.writestr(f"s{i}.npy", _npy(np.zeros((3, 1))))


def test_the_number_of_arrays_is_refused_before_the_zip_directory_is_read(saved, monkeypatch):
    """zipfile spends memory on every entry it lists: the count comes from the end record."""
    from blocks.engine import results_reading

    _zip_of(saved / "results.npz", 3)

    def never(*args, **kwargs):
        raise AssertionError("the zip's directory was read")

    monkeypatch.setattr(results_reading.zipfile, "ZipFile", never)
    with pytest.raises(ResultsFileError, match="holds 3 arrays, more than the cap of 2 arrays"):
        Results.load(saved, ReadLimits(max_arrays=2))
    with pytest.raises(ResultsFileError, match=r"its table of contents is \d+ bytes, more than"):
        Results.load(saved, ReadLimits(max_directory_bytes=50))


def test_the_count_of_a_zip64_end_record_is_the_one_checked(saved, monkeypatch):
    """Past 65535 entries a zip says 0xFFFF in its classic end record and the count in zip64's."""
    monkeypatch.setattr(zipfile, "ZIP_FILECOUNT_LIMIT", 1)  # write the zip64 records for 3
    _zip_of(saved / "results.npz", 3)
    monkeypatch.undo()
    data = bytearray((saved / "results.npz").read_bytes())
    assert data[-22:-18] == b"PK\x05\x06" and data[-42:-38] == b"PK\x06\x07"
    data[-14:-10] = b"\xff" * 4  # the classic record's counts, as past 65535 entries
    (saved / "results.npz").write_bytes(bytes(data))
    assert len(Results.load(saved).signals) == 2  # zipfile reads it so too
    with pytest.raises(ResultsFileError, match="holds 3 arrays, more than the cap of 2 arrays"):
        Results.load(saved, ReadLimits(max_arrays=2))


def test_an_array_is_read_without_a_second_copy_of_it(saved):
    """A zip member's reader fills a request through a temporary copy: requests are chunked."""
    import tracemalloc

    n = 8 << 20  # 64 MiB of float64
    rewrite_npz(saved, t=np.zeros(n), **{"c.y": np.zeros((n, 1))})
    tracemalloc.start()
    try:
        Results.load(saved)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    arrays = 2 * 8 * n
    assert arrays <= peak < arrays + (48 << 20), peak


def test_a_count_that_lies_is_not_believed(saved):
    """zipfile reads records until the directory's size is used up, whatever the count says:
    the records are counted."""
    _zip_of(saved / "results.npz", 5)
    data = bytearray((saved / "results.npz").read_bytes())
    data[-14:-10] = (2).to_bytes(2, "little") * 2  # "2 entries"
    (saved / "results.npz").write_bytes(bytes(data))
    with zipfile.ZipFile(saved / "results.npz") as archive:
        assert len(archive.infolist()) == 5
    with pytest.raises(ResultsFileError) as info:
        Results.load(saved, ReadLimits(max_arrays=3))
    assert str(info.value) == (
        f"{saved}/results.npz: declares 2 arrays but lists more than the cap of 3 arrays"
    )
