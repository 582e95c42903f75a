"""from_file reads files that anyone can hand over: its cost is capped before anything is parsed,
and a diagram file reads only the tables in its own folder.

The reproducers: a 430 kB CSV with 40,000 columns made ``blocks check`` take 82 s; a 2.3 MB
npz made it use 3.85 GB; ``file: /etc/passwd`` and ``file: ../x.csv`` were read. Costs are
bounded by counts (numbers parsed, lookup tables built, bytes allocated), never by the clock.
"""

from __future__ import annotations

import contextlib
import functools
import tracemalloc
import zipfile
from pathlib import Path

import numpy as np
import pytest

from blocks.cli.main import main
from blocks.diagram_file import DiagramFileError, load_diagram
from blocks.errors import ParameterError
from blocks.library import FromFile
from blocks.library import from_file as module
from blocks.library.sorted_table import SortedTable
from tests.library.driving import drive

DIAGRAM = """\
base_step: 0.1
duration: 1
blocks:
  f: {type: from_file, file: FILE}
record: [f.y]
"""


def wide_csv(path: Path, columns: int, rows: int = 3, value: str = "1.5") -> Path:
    header = ",".join(["t", *(f"c{k}" for k in range(columns))])
    body = "\n".join(",".join([str(r), *([value] * columns)]) for r in range(rows))
    path.write_text(f"{header}\n{body}\n")
    return path


class Counted:
    """Wraps a function and adds the size of each result (numbers parsed) to ``total``."""

    def __init__(self, function):
        self.function, self.calls, self.total = function, 0, 0

    def __call__(self, *args, **kwargs):
        self.calls += 1
        result = self.function(*args, **kwargs)
        self.total += getattr(result, "size", 0)
        return result


@pytest.fixture
def parsed(monkeypatch) -> Counted:
    """The numbers np.loadtxt parses for from_file (0 when a file is refused from its header)."""
    counted = Counted(np.loadtxt)
    monkeypatch.setattr(module.np, "loadtxt", counted)
    return counted


@pytest.fixture
def tables_built(monkeypatch) -> list[int]:
    """One entry per sorted table built (a from_file block builds one, for all its columns)."""
    built: list[int] = []
    init = SortedTable.__init__

    @functools.wraps(init)
    def counted(self, *args, **kwargs):
        built.append(1)
        init(self, *args, **kwargs)

    monkeypatch.setattr(SortedTable, "__init__", counted)
    return built


@pytest.fixture
def small_caps(monkeypatch) -> tuple[int, int]:
    """The reading caps at a tenth, and at most 256 samples, so that the tests of the
    mechanism write files of a few megabytes (the caps are constants of the module)."""
    monkeypatch.setattr(module, "MAX_VALUES", 1_000_000)
    monkeypatch.setattr(module, "MAX_BREAKPOINTS", 256)
    return module.MAX_VALUES, module.MAX_BREAKPOINTS


def peak_bytes(function, *args) -> int:
    """The most memory Python and numpy held at once while ``function(*args)`` ran."""
    tracemalloc.start()
    try:
        with contextlib.suppress(ParameterError, DiagramFileError):
            function(*args)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


# -- columns, rows and values capped before parsing ---------------------------------------------


def test_a_csv_with_40000_columns_is_refused_from_its_first_row(tmp_path, parsed, capsys):
    path = wide_csv(tmp_path / "wide.csv", 40_000, rows=2, value="1")
    assert 400_000 < path.stat().st_size < 500_000  # the 430 kB of the report
    with pytest.raises(ParameterError) as refused:
        FromFile(str(path))
    assert str(refused.value) == (
        f"from_file: wide.csv has 40000 signal columns, more than the cap of {module.MAX_COLUMNS}"
    )
    (tmp_path / "d.yaml").write_text(DIAGRAM.replace("FILE", "wide.csv"))
    assert main(["check", str(tmp_path / "d.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{tmp_path / 'd.yaml'}:4:30: block 'f': from_file: wide.csv has 40000")
    assert parsed.calls == 0  # refused from the first row: no number parsed
    assert peak_bytes(FromFile, str(path)) < 4 * path.stat().st_size


def test_a_csv_with_more_values_than_the_cap_is_refused_before_parsing(
    tmp_path, parsed, small_caps
):
    rows = module.MAX_VALUES // 200 + 1
    path = wide_csv(tmp_path / "long.csv", 199, rows)  # 200 numbers a row, times included
    with pytest.raises(ParameterError, match=rf"long.csv has {rows} rows of 200 numbers \("):
        FromFile(str(path))
    assert parsed.calls == 0


def test_a_csv_with_more_samples_than_a_table_takes_is_refused_before_parsing(
    tmp_path, parsed, small_caps
):
    _values, samples = small_caps
    path = wide_csv(tmp_path / "long.csv", 1, samples + 1)
    with pytest.raises(ParameterError, match=f"long.csv has {samples + 1} samples; a"):
        FromFile(str(path))
    assert parsed.calls == 0


def test_a_file_larger_than_the_cap_is_refused_from_its_size(tmp_path, monkeypatch, parsed):
    monkeypatch.setattr(module, "MAX_FILE_BYTES", 1000)
    path = wide_csv(tmp_path / "big.csv", 1, 200)
    size = path.stat().st_size
    with pytest.raises(ParameterError, match=f"big.csv is {size} bytes, more than the cap of 1000"):
        FromFile(str(path))
    assert parsed.calls == 0


def test_checking_a_table_at_the_caps_costs_the_parse_alone(
    tmp_path, parsed, tables_built, small_caps
):
    """``check`` of the widest table allowed parses its numbers once and builds no table:
    the sorted table (one for all columns) is built when the block first runs."""
    _values, samples = small_caps
    path = wide_csv(tmp_path / "wide.csv", module.MAX_COLUMNS, samples)
    (tmp_path / "d.yaml").write_text(DIAGRAM.replace("FILE", "wide.csv"))
    assert main(["check", str(tmp_path / "d.yaml")]) == 0
    assert parsed.total == (module.MAX_COLUMNS + 1) * samples
    assert tables_built == []
    block = FromFile(str(path))
    assert drive(block, times=[0.5])[0].tolist() == [1.5] * module.MAX_COLUMNS
    assert len(tables_built) == 1  # built once, when first run
    drive(block, times=[1.5])
    assert len(tables_built) == 1


def inflating_npz(path: Path, values: int) -> Path:
    """An npz whose array ``x`` of ``values`` zeros is deflated to a few kilobytes."""
    from numpy.lib import format as npy

    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("t.npy", _npy(np.array([0.0, 1.0])))
        with archive.open("x.npy", "w", force_zip64=True) as member:
            npy.write_array_header_1_0(
                member, {"descr": "<f8", "fortran_order": False, "shape": (values,)}
            )
            chunk = bytes(1 << 20)
            left = values * 8
            while left:
                member.write(chunk[: min(left, len(chunk))])
                left -= min(left, len(chunk))
    return path


def _npy(array: np.ndarray) -> bytes:
    import io

    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def test_an_npz_that_inflates_past_the_cap_is_refused_from_its_headers(tmp_path, small_caps):
    values = 4 * module.MAX_VALUES  # 32 MB inflated, from under 100 kB
    path = inflating_npz(tmp_path / "bomb.npz", values)
    assert path.stat().st_size < 100_000
    with pytest.raises(ParameterError, match=r"from_file: .*bomb.npz: array 'x.npy' inflates to"):
        FromFile(str(path))
    assert peak_bytes(FromFile, str(path)) < 2 * 2**20  # nothing inflated


def test_an_npz_of_small_numbers_past_the_value_cap_is_refused(tmp_path, small_caps):
    """int8 values: within the byte cap, but eight times the numbers once read as floats."""
    x = np.zeros(2 * module.MAX_VALUES, dtype=np.int8)
    np.savez(tmp_path / "ints.npz", t=np.arange(x.size, dtype=np.int8), x=x)
    with pytest.raises(ParameterError, match=r"ints.npz holds 4000000 numbers, more than the cap"):
        FromFile(str(tmp_path / "ints.npz"))


def test_an_npz_with_more_arrays_than_the_cap_is_refused_from_its_end_record(tmp_path):
    path = tmp_path / "many.npz"
    with zipfile.ZipFile(path, "w") as archive:
        for k in range(module.MAX_ARRAYS + 1):
            archive.writestr(f"a{k}.npy", b"")
    opened: list[str] = []
    real = zipfile.ZipFile

    class Watched(real):  # the archive's directory is not read: its end record says enough
        def __init__(self, *args, **kwargs):
            opened.append(str(args[0]))
            super().__init__(*args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(zipfile, "ZipFile", Watched)
        with pytest.raises(ParameterError, match=f"many.npz:? holds {module.MAX_ARRAYS + 1} arr"):
            FromFile(str(path))
    assert opened == []


def test_an_npz_of_objects_is_refused_without_unpickling(tmp_path):
    np.savez(tmp_path / "objects.npz", t=np.array([0.0, 1.0]), x=np.array([{}, {}], dtype=object))
    with pytest.raises(ParameterError, match=r"array 'x.npy' holds object, not numbers"):
        FromFile(str(tmp_path / "objects.npz"))


def test_a_csv_that_is_not_utf8_is_refused(tmp_path):
    (tmp_path / "latin.csv").write_bytes(b"t,\xe9\n0,1\n1,2\n")
    with pytest.raises(ParameterError, match="from_file: latin.csv is not UTF-8 text"):
        FromFile(str(tmp_path / "latin.csv"))


# -- a diagram file reads the tables of its own folder ------------------------------------------


def diagram_in(folder: Path, file: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "d.yaml"
    path.write_text(DIAGRAM.replace("FILE", file))
    return path


def refusal(path: Path) -> str:
    with pytest.raises(DiagramFileError) as refused:
        load_diagram(path)
    (line,) = str(refused.value).splitlines()
    return line


@pytest.fixture
def outside(tmp_path) -> Path:
    """A readable table outside the diagram's folder."""
    path = tmp_path / "secret.csv"
    path.write_text("t,x\n0,1\n1,2\n")
    return path


def test_an_absolute_path_is_refused_at_its_line(tmp_path, outside):
    line = refusal(diagram_in(tmp_path / "project", str(outside)))
    assert line == (
        f"{tmp_path / 'project' / 'd.yaml'}:4:30: block 'f' parameter 'file': {str(outside)!r} is "
        "an absolute path; a diagram file reads its tables from its own folder: give a path "
        "relative to it"
    )


@pytest.mark.parametrize("file", ["../secret.csv", "data/../../secret.csv"])
def test_a_path_that_leaves_the_folder_is_refused_at_its_line(tmp_path, outside, file):
    (tmp_path / "project" / "data").mkdir(parents=True)
    line = refusal(diagram_in(tmp_path / "project", file))
    assert line.startswith(f"{tmp_path / 'project' / 'd.yaml'}:4:30: block 'f' parameter 'file'")
    assert f"{file!r} leads out of the diagram's folder" in line


def test_a_symlink_out_of_the_folder_is_refused(tmp_path, outside):
    project = tmp_path / "project"
    project.mkdir()
    (project / "data.csv").symlink_to(outside)
    line = refusal(diagram_in(project, "data.csv"))
    assert line.startswith(f"{project / 'd.yaml'}:4:30: block 'f' parameter 'file'")
    assert f"'data.csv' leads out of the diagram's folder (to {outside})" in line
    (project / "link").symlink_to(tmp_path, target_is_directory=True)
    assert "leads out of the diagram's folder" in refusal(diagram_in(project, "link/secret.csv"))


def test_paths_inside_the_folder_are_read_through_symlinks_and_subfolders(tmp_path):
    project = tmp_path / "project"
    (project / "data").mkdir(parents=True)
    (project / "data" / "drive.csv").write_text("t,x\n0,1\n1,3\n")
    (project / "drive.csv").symlink_to(project / "data" / "drive.csv")
    for file in ("data/drive.csv", "drive.csv", "./data/../drive.csv"):
        block = load_diagram(diagram_in(project, file)).diagram.blocks["f"]
        assert drive(block, times=[0.5])[0].tolist() == [2.0], file


def test_the_python_api_reads_any_path_it_is_given(tmp_path, outside):
    """The containment is the diagram file's: a program names its own files."""
    assert drive(FromFile(str(outside)), times=[0.5])[0].tolist() == [1.5]


def test_a_fifo_is_not_read(tmp_path):
    import os

    os.mkfifo(tmp_path / "pipe.csv")
    with pytest.raises(ParameterError, match="is not a regular file"):
        FromFile(str(tmp_path / "pipe.csv"))


def test_a_set_option_is_held_to_the_folder_too(tmp_path, outside, capsys):
    path = diagram_in(tmp_path / "project", "x.csv")
    assert main(["check", str(path), "--set", f"f.file={outside}"]) == 2
    assert "is an absolute path; a diagram file reads its tables" in capsys.readouterr().err


def test_the_docs_give_the_caps_the_code_has():
    doc = " ".join((FromFile.__doc__ or "").split())
    assert (
        f"at most {module.MAX_FILE_BYTES >> 20} MiB, {module.MAX_COLUMNS:,} signal columns" in doc
    )
    assert f"and {module.MAX_VALUES:,} numbers" in doc
    reference = (Path(__file__).resolve().parents[2] / "docs" / "yaml-reference.md").read_text()
    caps = f"{module.MAX_FILE_BYTES >> 20} MiB, {module.MAX_COLUMNS:,} signal columns"
    assert f"| a `from_file` table | {caps}, {module.MAX_VALUES:,} numbers" in reference


def test_a_damaged_npz_is_named(tmp_path):
    path = tmp_path / "cut.npz"
    np.savez(path, t=np.array([0.0, 1.0]), x=np.array([1.0, 2.0]))
    data = bytearray(path.read_bytes())
    start = data.index(b"\x93NUMPY", data.index(b"x.npy")) + 128  # x's numbers, past its header
    data[start : start + 8] = b"\xff" * 8  # its CRC no longer matches
    path.write_bytes(bytes(data))
    with pytest.raises(ParameterError, match=r"from_file: cut.npz is not an .npz archive \(a dam"):
        FromFile(str(path))
