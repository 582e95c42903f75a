"""The files of a folder from elsewhere: regular files of the folder only, within their caps.

Each refusal is checked by what it says (a FIFO is refused as a FIFO, not for its size), and
the cases that would hang or exhaust memory if read are set up so that a reader that did open
them gets data back and fails the test instead (the FIFO's write end is held open by the test
with bytes in it).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from blocks.engine import untrusted_files
from blocks.engine.untrusted_files import (
    MissingFileError,
    UntrustedFileError,
    UntrustedFolder,
    read_file,
)

SECRET = b"root:$6$the-hash-of-a-password:19000:0:99999:7:::\n"


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A folder holding ``data.json`` (a regular file), next to a secret outside it."""
    (tmp_path / "secret").write_bytes(SECRET)
    inside = tmp_path / "folder"
    inside.mkdir()
    (inside / "data.json").write_bytes(b'{"a": 1}')
    return inside


@pytest.fixture
def fifo_with_bytes(folder: Path):
    """``folder/pipe``, a FIFO whose write end the test holds, with bytes waiting in it.

    A reader that opened it would get those bytes at once (it cannot block on the open: a
    writer is there), so a wrong reader fails the test rather than hanging it.
    """
    path = folder / "pipe"
    os.mkfifo(path)
    fd = os.open(path, os.O_RDWR | os.O_NONBLOCK)
    os.write(fd, b"x" * 1000)
    yield path
    os.close(fd)


def test_a_regular_file_is_read(folder):
    with UntrustedFolder(folder) as files:
        assert files.read("data.json", 100) == b'{"a": 1}'
        assert files.is_file("data.json") and files.exists("data.json")
        assert files.names() == ["data.json"]


def test_a_symbolic_link_is_refused_and_the_target_is_never_read(folder, tmp_path):
    (folder / "link.json").symlink_to(tmp_path / "secret")
    (folder / "dangling.json").symlink_to(tmp_path / "nowhere")
    with UntrustedFolder(folder) as files:
        for name in ("link.json", "dangling.json"):
            with pytest.raises(UntrustedFileError) as info:
                files.read(name, 10_000)
            assert str(info.value) == f"{folder / name}: is a symbolic link, which is not followed"
            assert files.exists(name) and not files.is_file(name)
        with pytest.raises(UntrustedFileError, match="link.json: is a symbolic link"):
            files.check_files(["data.json", "absent", "link.json"])
    # A link to a file of the folder itself is refused too: no link is followed at all.
    (folder / "same.json").symlink_to("data.json")
    with UntrustedFolder(folder) as files, pytest.raises(UntrustedFileError, match="symbolic"):
        files.read("same.json", 100)


def test_a_fifo_is_refused_without_being_opened(folder, fifo_with_bytes):
    with UntrustedFolder(folder) as files, pytest.raises(UntrustedFileError) as info:
        files.read("pipe", 10_000)
    assert (
        str(info.value) == f"{fifo_with_bytes}: is a FIFO (named pipe), not a file; it is not read"
    )
    # The bytes are still in the pipe: nobody read them.
    fd = os.open(fifo_with_bytes, os.O_RDONLY | os.O_NONBLOCK)
    try:
        assert len(os.read(fd, 5000)) == 1000
    finally:
        os.close(fd)


def test_a_device_is_refused(tmp_path):
    with pytest.raises(UntrustedFileError, match="/dev/zero: is a device, not a file"):
        read_file("/dev/zero", 1 << 20, follow_symlinks=True)
    (tmp_path / "zero").symlink_to("/dev/zero")
    with pytest.raises(UntrustedFileError, match="is a symbolic link"):
        read_file(tmp_path / "zero", 1 << 20)
    with pytest.raises(UntrustedFileError, match="is a device"):
        read_file(tmp_path / "zero", 1 << 20, follow_symlinks=True)


def test_a_folder_is_not_a_file_and_a_file_is_not_a_folder(folder):
    (folder / "sub").mkdir()
    with UntrustedFolder(folder) as files, pytest.raises(UntrustedFileError, match="is a folder"):
        files.read("sub", 100)
    with pytest.raises(UntrustedFileError, match="data.json: is not a folder"):
        UntrustedFolder(folder / "data.json")


def test_the_size_is_capped_before_reading(folder):
    with UntrustedFolder(folder) as files:
        with pytest.raises(UntrustedFileError) as info:
            files.read("data.json", 7)
        assert str(info.value) == f"{folder}/data.json: is 8 bytes, more than the cap of 7 bytes"
        assert files.read("data.json", 8) == b'{"a": 1}'


def test_a_file_that_grows_past_its_cap_while_read_is_refused(folder, monkeypatch):
    """The size is checked when the file is opened; what is read stops one byte past the cap
    all the same (here the check passes as if the file grew only after it)."""
    (folder / "data.json").write_bytes(b"x" * 100)
    checked = untrusted_files._check
    monkeypatch.setattr(
        untrusted_files, "_check", lambda where, status, cap: checked(where, status, 1 << 20)
    )
    with UntrustedFolder(folder) as files, pytest.raises(UntrustedFileError) as info:
        files.read("data.json", 10)
    assert str(info.value) == f"{folder}/data.json: grew to more than 10 bytes while being read"


def looks_regular(monkeypatch, folder: Path, name: str) -> None:
    """Make the look before the open see ``name`` as a regular file: as if it were swapped
    for what it is only after it was looked at."""
    real_stat = os.stat
    regular = real_stat(folder / "data.json")
    monkeypatch.setattr(
        untrusted_files.os,
        "stat",
        lambda entry, **k: regular if entry == name else real_stat(entry, **k),
    )


def test_a_link_swapped_in_after_the_look_is_refused_on_what_was_opened(
    folder, tmp_path, monkeypatch
):
    """The entry is looked at, then opened: what is opened is checked again (O_NOFOLLOW)."""
    (folder / "swapped.json").symlink_to(tmp_path / "secret")
    looks_regular(monkeypatch, folder, "swapped.json")
    with UntrustedFolder(folder) as files, pytest.raises(UntrustedFileError) as info:
        files.read("swapped.json", 10_000)
    assert str(info.value).endswith("swapped.json: is a symbolic link, which is not followed")


def test_a_fifo_swapped_in_after_the_look_is_refused_on_what_was_opened(
    folder, fifo_with_bytes, monkeypatch
):
    looks_regular(monkeypatch, folder, "pipe")
    with UntrustedFolder(folder) as files, pytest.raises(UntrustedFileError, match="is a FIFO"):
        files.read("pipe", 10_000)


def test_missing_is_a_typed_error_that_is_also_file_not_found(tmp_path, folder):
    with pytest.raises(MissingFileError) as info:
        UntrustedFolder(tmp_path / "nowhere")
    assert str(info.value) == f"{tmp_path}/nowhere: no such folder"
    assert isinstance(info.value, FileNotFoundError)
    with UntrustedFolder(folder) as files, pytest.raises(MissingFileError, match="no such file"):
        files.read("absent.json", 10)


@pytest.mark.parametrize("name", ["", ".", "..", "../secret", "a/b", "x\0y"])
def test_only_entries_of_the_folder_itself_can_be_named(folder, name):
    with UntrustedFolder(folder) as files, pytest.raises(ValueError, match="not the name of an"):
        files.read(name, 10)


def test_the_folder_handle_is_closed_on_leaving(folder):
    before = len(os.listdir("/proc/self/fd"))
    for _ in range(50):
        with UntrustedFolder(folder) as files:
            files.read("data.json", 100)
    assert len(os.listdir("/proc/self/fd")) == before
