"""Broken FMUs: each a clear error naming the FMU (and the FMI call); nothing is left behind."""

from __future__ import annotations

import gc
import stat
import tempfile
import zipfile
from pathlib import Path

import pytest

from blocks.engine import Diagram, Members, Simulator
from blocks.errors import DiagramError, SimulationError
from blocks.library import Constant
from fmu.archive import check_archive
from fmu.block import FMUBlock
from fmu.errors import FMUError, FMUFileError

from .conftest import HERE, build_lag_fmu

GUID = "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"


@pytest.fixture(autouse=True)
def no_leftovers(tmp_path, monkeypatch):
    """Every test here must leave its (private) temporary folder empty."""
    private = tmp_path / "tmpdir"
    private.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    yield
    gc.collect()
    assert list(private.iterdir()) == []


def with_extra_member(source: Path, target: Path, info: zipfile.ZipInfo, data: bytes) -> Path:
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, src.read(item))
        dst.writestr(info, data)
    return target


def lag_run(path: Path, duration: float = 0.2, **options):
    d = Diagram()
    d.add("u", Constant(1.0))
    d.add("lag", FMUBlock(str(path), dt=0.01, **options))
    d.connect("u.y", "lag.u")
    d.record("lag.y")
    return Simulator(d).run(duration)


@pytest.mark.parametrize(
    ("member", "message"),
    [
        ("../evil.txt", "points outside the FMU's folder"),
        ("resources/../../evil.txt", "points outside the FMU's folder"),
        ("/tmp/evil.txt", "absolute path"),
        ("C:/evil.txt", "absolute path"),
        ("resources\\..\\..\\evil.txt", "backslash"),
    ],
)
def test_a_member_outside_the_folder_is_refused_before_unpacking(
    lag_fmu, tmp_path, member, message
):
    bad = with_extra_member(lag_fmu, tmp_path / "bad.fmu", zipfile.ZipInfo(member), b"pwned")
    with pytest.raises(FMUFileError, match=message) as error:
        FMUBlock(str(bad), dt=0.01)
    assert "bad.fmu" in str(error.value)
    assert not (tmp_path.parent / "evil.txt").exists()
    assert not Path("/tmp/evil.txt").exists()


def test_a_symbolic_link_is_refused(lag_fmu, tmp_path):
    info = zipfile.ZipInfo("resources/link")
    info.create_system = 3
    info.external_attr = (stat.S_IFLNK | 0o777) << 16
    bad = with_extra_member(lag_fmu, tmp_path / "link.fmu", info, b"/etc/passwd")
    with pytest.raises(FMUFileError, match="symbolic link"):
        FMUBlock(str(bad), dt=0.01)


def test_the_unpacked_size_and_file_count_are_bounded(lag_fmu):
    with pytest.raises(FMUFileError, match="more than 1000 bytes"):
        check_archive(lag_fmu, max_bytes=1000)
    with pytest.raises(FMUFileError, match="more than 2"):
        check_archive(lag_fmu, max_files=2)


def test_not_a_zip_and_no_such_file(tmp_path):
    text = tmp_path / "plain.fmu"
    text.write_text("not a zip")
    with pytest.raises(FMUFileError, match="plain.fmu: is not a zip archive"):
        FMUBlock(str(text), dt=0.01)
    with pytest.raises(FMUFileError, match="missing.fmu: no such file"):
        FMUBlock(str(tmp_path / "missing.fmu"), dt=0.01)


def test_a_missing_binary_is_named(tmp_path):
    bad = build_lag_fmu(tmp_path / "nobinary.fmu", binary=False)
    with pytest.raises(FMUFileError, match=r"nobinary.fmu: cannot load its binary.*lag\.so"):
        FMUBlock(str(bad), dt=0.01)


def test_a_wrong_guid_names_fmi2instantiate_and_the_fmus_message(tmp_path):
    text = (HERE / "lag" / "modelDescription.xml").read_text().replace(GUID, "{not-the-guid}")
    bad = build_lag_fmu(tmp_path / "guid.fmu", model_description=text)
    with pytest.raises(SimulationError) as error:
        lag_run(bad)
    message = str(error.value)
    assert "block 'lag'" in message
    assert "guid.fmu: fmi2Instantiate returned NULL" in message
    assert "wrong GUID" in message  # the FMU's own log message
    assert isinstance(error.value.__cause__, FMUError)


def test_an_invalid_model_description_lists_the_problems(tmp_path):
    text = (HERE / "lag" / "modelDescription.xml").read_text()
    text = text.replace('<Unknown index="2" dependencies=""/>', "")  # output y missing
    bad = build_lag_fmu(tmp_path / "invalid.fmu", model_description=text)
    with pytest.raises(FMUFileError, match="invalid.fmu: invalid model description"):
        FMUBlock(str(bad), dt=0.01)


def test_a_variable_that_does_not_exist_is_named_with_a_hint(lag_fmu):
    with pytest.raises(FMUFileError, match=r"lag.fmu: has no variable 'yy'.*did you mean y"):
        FMUBlock(str(lag_fmu), dt=0.01, outputs=["yy"])
    with pytest.raises(FMUFileError, match="has no variable 'nope'"):
        FMUBlock(str(lag_fmu), dt=0.01, start_values={"nope": 1.0})
    with pytest.raises(FMUFileError, match="causality 'parameter'; a block input"):
        FMUBlock(str(lag_fmu), dt=0.01, inputs=["T"])
    with pytest.raises(FMUFileError, match=r"parameter 'T' is of type Real; 'fast' is not"):
        FMUBlock(str(lag_fmu), dt=0.01, start_values={"T": "fast"})
    with pytest.raises(DiagramError, match="interface must be one of"):
        FMUBlock(str(lag_fmu), dt=0.01, interface="Scheduled")


def test_a_failing_do_step_stops_the_run_naming_the_call_and_keeping_the_results(lag_fmu):
    with pytest.raises(SimulationError) as error:
        lag_run(lag_fmu, duration=1.0, start_values={"fail_at": 0.05})
    message = str(error.value)
    assert "t = 0.05 s" in message and "block 'lag'" in message
    assert "lag.fmu: fmi2DoStep returned status Error (3)" in message
    assert "doStep failed on purpose" in message
    assert error.value.results is not None
    t = error.value.results.t  # every row before the failing step (the engine decides on t's own)
    assert list(t[:5]) == [0.0, 0.01, 0.02, 0.03, 0.04] and len(t) in (5, 6)


def test_a_failing_do_step_is_named_in_fmi2_and_fmi3(any_lag_fmu):
    with pytest.raises(
        SimulationError, match=r"fmi[23]DoStep returned status Error \(3\)"
    ) as error:
        lag_run(any_lag_fmu, duration=1.0, start_values={"fail_at": 0.05})
    assert "doStep failed on purpose" in str(error.value)


def test_a_failing_initialization_names_the_call(lag_fmu):
    with pytest.raises(SimulationError, match="fmi2ExitInitializationMode.*T must be positive"):
        lag_run(lag_fmu, start_values={"T": 0.0})


def test_a_members_run_is_refused(lag_fmu):
    """One FMU instance cannot take one input per member (a shared input is fine)."""
    d = Diagram()
    d.add("u", Constant(Members([1.0, 2.0, 3.0])))
    d.add("lag", FMUBlock(str(lag_fmu), dt=0.01))
    d.connect("u.y", "lag.u")
    d.record("lag.y")
    with pytest.raises(SimulationError, match="block 'lag'.*runs a single member"):
        Simulator(d, members=3).run(0.1)
