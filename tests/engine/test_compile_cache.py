"""The compile cache: kept by structure, private to the user, rebuilt when damaged.

What the cache holds runs as the user (numba's index and data files are pickles), so a
folder that someone else could write is refused, a file that is not the user's own or
does not match its seal is removed unread, and a cache that cannot be written gives a
run compiled without it: a warning, never a traceback (docs/engine.md, "The compile
cache"). The tests may run as root, where owners cannot stop a write: the mode bits
are what they test then, and the owner checks are tested by giving files to another
user (``nobody``), which only root can do.

Compiling costs seconds, so the compiled entry of one small diagram is made once
(``pristine``) and copied into each test's own cache folder.
"""

from __future__ import annotations

import math
import os
import pickle
import shutil
import stat
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from blocks import Diagram, Simulator
from blocks.engine.trace import compile_cache, numba_module
from blocks.engine.trace.compile_cache import CompileCacheWarning, UntrustedFolder
from blocks.library import Gain, Sine, UnitDelay

ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
NOBODY = 65534
needs_root = pytest.mark.skipif(not ROOT, reason="only root can give a file to another user")


def loop(gain: float, extra: bool = False) -> Diagram:
    d = Diagram("cached")
    d.add("s", Sine(1.0, 2.0))
    d.add("g", Gain(gain))
    d.add("z", UnitDelay())
    d.connect("s.y", "g.u")
    d.connect("g.y", "z.u")
    d.record("z.y")
    if extra:
        d.add("extra", Gain(2.0))
        d.connect("z.y", "extra.u")
    return d


def compiled(gain: float = 3.0, extra: bool = False) -> Simulator:
    """A compiled simulator of ``loop``, its program compiled or loaded (here, not later)."""
    sim = Simulator(loop(gain, extra), base_step=0.01, engine="compiled")
    sim.prepare(None)
    return sim


def runs_as_interpreted(sim: Simulator, gain: float = 3.0) -> bool:
    interpreted = Simulator(loop(gain), base_step=0.01, engine="interpreted").run(0.2)
    return np.array_equal(sim.run(0.2)["z.y"], interpreted["z.y"])


@pytest.fixture
def new_process(monkeypatch):
    """The compile cache as a new process finds it: nothing loaded, nothing said yet."""
    monkeypatch.setattr(numba_module, "_loaded", {})
    monkeypatch.setattr(compile_cache, "_said", set())


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """A private cache folder holding the compiled entry of ``loop``, made once."""
    folder = tmp_path_factory.mktemp("pristine")
    folder.chmod(0o700)
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("BLOCKS_CACHE_DIR", str(folder))
        assert compiled().engine.cache_hit is False
    return folder


@pytest.fixture
def cache(tmp_path, pristine, monkeypatch, new_process):
    """This test's cache folder: a copy of the pristine one, $BLOCKS_CACHE_DIR."""
    folder = tmp_path / "cache"
    shutil.copytree(pristine, folder)
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(folder))
    return folder


def entry_name(folder: Path) -> str:
    (source,) = folder.glob("tick_loop_*.py")
    return source.stem


def machine_code(folder: Path) -> list[Path]:
    return sorted(folder.glob("__pycache__/*.nb[ic]"))


def tick_loop_index(folder: Path) -> Path:
    (index,) = folder.glob("__pycache__/tick_loop_*.tick_loop-*.nbi")
    return index


class Planted:
    """A pickle that creates ``marker`` when it is unpickled: code planted in the cache."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def plant(folder: Path, marker: Path) -> Path:
    """Put a live pickle in place of the entry's index, and seal it as if it were the entry's."""
    index = tick_loop_index(folder)
    index.write_bytes(pickle.dumps(Planted(marker)))
    with open(index, "rb") as file:  # the plant is live: unpickled, it runs
        pickle.load(file)
    assert marker.exists()
    marker.unlink()
    compile_cache.seal(folder, entry_name(folder), machine_code(folder))
    return index


def cache_warnings(caught: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in caught if issubclass(w.category, CompileCacheWarning)]


# ---- kept by structure ---------------------------------------------------------------------


def test_the_compiled_program_is_cached_by_structure_not_values(cache):
    other_values = compiled(-7.5)
    assert other_values.engine.cache_hit is True  # loaded from the copied folder
    run = other_values.run(0.1)
    assert run["z.y"][2, 0] == pytest.approx(-7.5 * math.sin(2 * math.pi * 2.0 * 0.01))
    assert compiled(extra=True).engine.cache_hit is False


def test_the_cache_folder_and_every_file_in_it_are_private(pristine):
    for path in [pristine, *pristine.rglob("*")]:
        info = path.lstat()
        assert info.st_uid == os.geteuid() and not stat.S_ISLNK(info.st_mode), path
        assert stat.S_IMODE(info.st_mode) & 0o077 == 0, (path, oct(info.st_mode))
    assert compile_cache.sealed(pristine, entry_name(pristine), machine_code(pristine))


def test_missing_folders_are_made_0700_one_by_one_whatever_the_umask(tmp_path):
    previous = os.umask(0)
    try:
        made = compile_cache.private_folder(tmp_path / "a" / "b" / "c")
    finally:
        os.umask(previous)
    assert made == tmp_path / "a" / "b" / "c"
    for path in (tmp_path / "a", tmp_path / "a" / "b", made):
        assert stat.S_IMODE(path.stat().st_mode) == 0o700, path


# ---- damaged entries are rebuilt -------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncated", "other code"])
def test_a_changed_source_file_never_runs_and_is_written_again(cache, tmp_path, damage):
    source = cache / f"{entry_name(cache)}.py"
    marker = tmp_path / "planted-code-ran"
    if damage == "truncated":
        source.write_bytes(source.read_bytes()[:40])
    else:
        source.write_text(f"open({str(marker)!r}, 'w')\n" + source.read_text())
    sim = compiled()
    assert not marker.exists()  # the module runs from the generated text, not from the file
    assert sim.engine.cache_hit is True  # the machine code is still the entry's
    assert runs_as_interpreted(sim)
    assert source.read_text() == sim.generated_source


@pytest.mark.parametrize("damage", ["truncated index", "corrupt data"])
def test_a_damaged_machine_code_file_is_removed_unread_and_rebuilt(cache, damage, monkeypatch):
    if damage == "truncated index":
        path = tick_loop_index(cache)
        path.write_bytes(path.read_bytes()[:25])
    else:
        (path,) = cache.glob("__pycache__/tick_loop_*.tick_loop-*.nbc")
        data = bytearray(path.read_bytes())
        data[len(data) // 2 : len(data) // 2 + 16] = bytes(16)
        path.write_bytes(bytes(data))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = compiled()
    assert cache_warnings(caught) == []  # a damaged entry is rebuilt, not worth a warning
    assert sim.engine.cache_hit is False
    assert runs_as_interpreted(sim)
    assert compile_cache.sealed(cache, entry_name(cache), machine_code(cache))
    monkeypatch.setattr(numba_module, "_loaded", {})  # the next process loads the new entry
    assert compiled().engine.cache_hit is True


# ---- a folder that others could write is refused ---------------------------------------------


def _open_to_others(folder: Path, tmp_path: Path) -> Path:
    folder.chmod(0o777)
    return folder


def _open_to_the_group(folder: Path, tmp_path: Path) -> Path:
    folder.chmod(0o770)
    return folder


def _below_a_folder_others_can_write(folder: Path, tmp_path: Path) -> Path:
    parent = tmp_path / "shared"
    parent.mkdir()
    moved = parent / "cache"
    folder.rename(moved)
    parent.chmod(0o777)  # not sticky: anyone could rename "cache" and put theirs there
    return moved


def _through_a_link_to_an_open_folder(folder: Path, tmp_path: Path) -> Path:
    folder.chmod(0o777)
    link = tmp_path / "link"
    link.symlink_to(folder)
    return link


def _owned_by_another_user(folder: Path, tmp_path: Path) -> Path:
    for path in [folder, *folder.rglob("*")]:
        os.chown(path, NOBODY, NOBODY)
    folder.chmod(0o755)
    return folder


def _through_a_link_of_another_user(folder: Path, tmp_path: Path) -> Path:
    link = tmp_path / "link"
    link.symlink_to(folder)
    os.lchown(link, NOBODY, NOBODY)
    return link


OPENINGS = [
    pytest.param(_open_to_others, "can be written by its group or by others", id="others"),
    pytest.param(_open_to_the_group, "can be written by its group", id="group-can-write"),
    pytest.param(_below_a_folder_others_can_write, "shared can be written by others", id="above"),
    pytest.param(_through_a_link_to_an_open_folder, "by its group or by others", id="link"),
    pytest.param(
        _owned_by_another_user, "owned by another user", id="foreign-owner", marks=needs_root
    ),
    pytest.param(
        _through_a_link_of_another_user,
        "symbolic link owned by another user",
        id="foreign-link",
        marks=needs_root,
    ),
]


@pytest.mark.parametrize(("open_up", "reason"), OPENINGS)
def test_a_pickle_planted_in_a_folder_others_could_write_never_runs(
    open_up, reason, tmp_path, pristine, monkeypatch
):
    monkeypatch.setattr(compile_cache, "_said", set())
    folder = tmp_path / "cache"
    shutil.copytree(pristine, folder)
    marker = tmp_path / "planted-code-ran"
    index = plant(folder, marker)
    planted = index.read_bytes()
    configured = open_up(folder, tmp_path)
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(configured))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = compiled()
    assert not marker.exists()
    (message,) = cache_warnings(caught)
    assert "compile cache is not used" in message and reason in message
    assert "\n" not in message
    assert sim.engine.name == "compiled"
    assert runs_as_interpreted(sim)
    assert not marker.exists()
    assert (configured / "__pycache__" / index.name).read_bytes() == planted  # left alone


@pytest.mark.parametrize(
    "make_untrusted",
    [
        pytest.param(lambda path: path.chmod(0o666), id="others-can-write-it"),
        pytest.param(lambda path: os.chown(path, NOBODY, NOBODY), id="foreign", marks=needs_root),
    ],
)
def test_a_planted_file_in_a_private_folder_is_removed_unread(cache, tmp_path, make_untrusted):
    marker = tmp_path / "planted-code-ran"
    index = plant(cache, marker)  # sealed: only the file's owner and mode give it away
    make_untrusted(index)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = compiled()
    assert not marker.exists()
    assert cache_warnings(caught) == []
    assert sim.engine.cache_hit is False  # rebuilt
    assert runs_as_interpreted(sim)
    assert tick_loop_index(cache).lstat().st_uid == os.geteuid()
    assert compile_cache.sealed(cache, entry_name(cache), machine_code(cache))


# ---- a cache that cannot be written ------------------------------------------------------------


def _a_file_in_the_way(tmp_path: Path) -> Path:
    path = tmp_path / "a-file"
    path.write_bytes(b"\xff\xfe not a folder")
    return path


def _read_only(tmp_path: Path) -> Path:
    folder = tmp_path / "read-only"
    folder.mkdir(0o500)
    return folder


@pytest.mark.parametrize(
    "unwritable",
    [
        pytest.param(_a_file_in_the_way, id="a-file-in-the-way"),
        pytest.param(
            _read_only,
            id="read-only",
            marks=pytest.mark.skipif(ROOT, reason="root writes into a read-only folder"),
        ),
    ],
)
def test_a_cache_that_cannot_be_written_gives_a_run_without_it_and_leaves_nothing(
    unwritable, tmp_path, monkeypatch
):
    monkeypatch.setattr(compile_cache, "_said", set())
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(temporary))
    folder = unwritable(tmp_path)
    monkeypatch.setenv("BLOCKS_CACHE_DIR", str(folder))
    before = sorted(folder.iterdir()) if folder.is_dir() else None
    with pytest.warns(CompileCacheWarning, match=str(folder)):
        sim = compiled()
    assert sim.engine.name == "compiled"
    assert runs_as_interpreted(sim)
    assert list(temporary.iterdir()) == []
    assert (sorted(folder.iterdir()) if folder.is_dir() else None) == before


FULL_DISK = """
import resource, signal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails (EFBIG) instead
resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, resource.RLIM_INFINITY))
from blocks import Diagram, Simulator
from blocks.library import Gain, Sine, UnitDelay
d = Diagram("cached")
d.add("s", Sine(1.0, 2.0))
d.add("g", Gain(3.0))
d.add("z", UnitDelay())
d.connect("s.y", "g.u")
d.connect("g.y", "z.u")
d.record("z.y")
print(Simulator(d, base_step=0.01, engine="compiled").run(0.1)["z.y"][2, 0])
"""


def test_a_full_cache_disk_gives_a_run_without_the_cache_and_a_warning(tmp_path):
    folder, temporary = tmp_path / "cache", tmp_path / "tmp"
    temporary.mkdir()
    limit = 8192  # the source file fits, numba's machine code does not
    script = FULL_DISK.format(limit=limit)
    env = {**os.environ, "BLOCKS_CACHE_DIR": str(folder), "TMPDIR": str(temporary)}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(script)], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "CompileCacheWarning" in done.stderr and "File too large" in done.stderr
    assert float(done.stdout) == pytest.approx(3.0 * math.sin(2 * math.pi * 2.0 * 0.01))
    (source,) = folder.glob("tick_loop_*.py")
    assert source.stat().st_size < limit
    assert [p.name for p in folder.rglob("*") if p.is_file()] == [source.name]  # no machine code
    assert list(temporary.iterdir()) == []


# ---- the rules, one by one (no compiling) -----------------------------------------------------


def test_a_folder_is_refused_when_others_could_write_it_or_what_is_above_it(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir(0o700)
    assert compile_cache.private_folder(folder) == folder
    for mode in (0o777, 0o720, 0o702, 0o1777):  # sticky or not, others could add files
        folder.chmod(mode)
        with pytest.raises(UntrustedFolder, match=f"its group or by others \\(mode {oct(mode)}"):
            compile_cache.private_folder(folder)
    folder.chmod(0o1777)
    inner = folder / "inner"
    inner.mkdir(0o700)
    assert compile_cache.private_folder(inner) == inner  # below a sticky folder, like /tmp
    folder.chmod(0o777)
    with pytest.raises(UntrustedFolder, match=f"{folder} can be written by others and is not"):
        compile_cache.private_folder(inner)
    with pytest.raises(UntrustedFolder, match="does not exist"):
        compile_cache.private_folder(tmp_path / "missing", create=False)
    assert not (tmp_path / "missing").exists()


def test_a_link_is_followed_only_to_a_private_folder(tmp_path):
    target = tmp_path / "target"
    target.mkdir(0o700)
    link = tmp_path / "link"
    link.symlink_to("target")
    assert compile_cache.private_folder(link) == target
    target.chmod(0o777)
    with pytest.raises(UntrustedFolder, match="target can be written by its group"):
        compile_cache.private_folder(link)
    (tmp_path / "loop").symlink_to("loop")
    with pytest.raises(UntrustedFolder, match="too many symbolic links"):
        compile_cache.private_folder(tmp_path / "loop")


def test_a_folder_made_below_a_refused_one_is_not_made(tmp_path):
    open_folder = tmp_path / "open"
    open_folder.mkdir(0o777)
    open_folder.chmod(0o777)
    with pytest.raises(UntrustedFolder, match="open can be written by others"):
        compile_cache.private_folder(open_folder / "cache")
    assert list(open_folder.iterdir()) == []


@needs_root
def test_a_folder_or_link_of_another_user_is_refused(tmp_path):
    theirs = tmp_path / "theirs"
    theirs.mkdir(0o700)
    os.chown(theirs, NOBODY, NOBODY)
    with pytest.raises(UntrustedFolder, match="owned by another user"):
        compile_cache.private_folder(theirs)
    with pytest.raises(UntrustedFolder, match="theirs is owned by another user"):
        compile_cache.private_folder(theirs / "mine")  # they could swap it
    mine = tmp_path / "mine"
    mine.mkdir(0o700)
    link = tmp_path / "link"
    link.symlink_to(mine)
    os.lchown(link, NOBODY, NOBODY)
    with pytest.raises(UntrustedFolder, match="symbolic link owned by another user"):
        compile_cache.private_folder(link)


def test_a_file_is_read_only_when_it_is_a_regular_file_only_the_user_can_write(tmp_path):
    mine = tmp_path / "mine"
    mine.write_bytes(b"ok")
    mine.chmod(0o600)
    assert compile_cache.read_bytes(mine) == b"ok"
    mine.chmod(0o620)
    assert compile_cache.read_bytes(mine) is None
    assert compile_cache.read_bytes(mine, make_private=True) == b"ok"
    assert stat.S_IMODE(mine.stat().st_mode) == 0o600
    link = tmp_path / "link"
    link.symlink_to(mine)
    assert compile_cache.read_bytes(link) is None
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo, 0o600)
    assert compile_cache.read_bytes(fifo) is None  # and no hang waiting for a writer
    assert compile_cache.read_bytes(tmp_path) is None
    if ROOT:
        os.chown(mine, NOBODY, NOBODY)
        assert compile_cache.read_bytes(mine) is None
        assert compile_cache.read_bytes(mine, make_private=True) is None


def test_reading_a_file_takes_the_memory_of_the_file_not_of_the_limit(tmp_path):
    """A sweep's chunk reads cache files (discretized filters) each time: each read holds the
    file, not a buffer of MAX_FILE_BYTES (256 MiB), as tracemalloc counts it."""
    import tracemalloc

    mine = tmp_path / "mine"
    mine.write_bytes(b"x" * 1000)
    mine.chmod(0o600)
    tracemalloc.start()
    try:
        assert compile_cache.read_bytes(mine) == b"x" * 1000
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 100_000


def test_a_seal_holds_only_for_the_files_it_was_made_of(tmp_path):
    files = [tmp_path / "e_0.nbi", tmp_path / "e_0.nbc"]
    for path, data in zip(files, (b"index", b"data" * 100), strict=True):
        path.write_bytes(data)
    compile_cache.seal(tmp_path, "e", files)
    assert compile_cache.sealed(tmp_path, "e", files)
    assert compile_cache.sealed_files(tmp_path, "e") == files
    assert not compile_cache.sealed(tmp_path, "e", files[:1])  # another set of files
    assert not compile_cache.sealed(tmp_path, "other", files)  # no seal
    copy = tmp_path / "copy"
    shutil.copy(files[1], copy)
    files[1].unlink()
    files[1].symlink_to(copy)  # the same bytes, through a link
    assert not compile_cache.sealed(tmp_path, "e", files)
    files[1].unlink()
    files[1].write_bytes(b"data" * 50)  # truncated
    assert not compile_cache.sealed(tmp_path, "e", files)
    (tmp_path / "e.seal.json").write_text("{not json")
    assert not compile_cache.sealed(tmp_path, "e", files)
    assert compile_cache.sealed_files(tmp_path, "e") == []


def test_clearing_the_cache_removes_its_entries_and_nothing_else(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    folder.mkdir(0o700)
    (folder / "__pycache__").mkdir(0o700)
    key = "0" * 32
    entries = [
        folder / f"tick_loop_{key}.py",
        folder / f"tick_loop_{key}.seal.json",
        folder / "__pycache__" / f"tick_loop_{key}.tick_loop-9.py311.nbi",
    ]
    for path in entries:
        path.write_text("x")
    other = folder / "notes.txt"
    other.write_text("mine")
    compile_cache.clear(folder)
    assert [p for p in entries if p.exists()] == []
    assert other.exists() and not (folder / "__pycache__").exists()
    other.unlink()
    folder.chmod(0o777)  # a folder that others can write is not touched
    entries[0].write_text("x")
    compile_cache.clear(folder)
    assert entries[0].exists()


def test_auto_counts_a_program_as_cached_only_when_its_machine_code_is_sealed(cache):
    from blocks.engine.trace.diagram_trace import trace_plan
    from blocks.engine.trace.numba_source import is_cached

    trace = trace_plan(Simulator(loop(-1.0), base_step=0.01).plan)
    assert is_cached(trace)
    assert not is_cached(trace_plan(Simulator(loop(1.0, extra=True), base_step=0.01).plan))
    index = tick_loop_index(cache)
    kept = index.read_bytes()
    index.write_bytes(kept[:-1])
    assert not is_cached(trace)
    index.write_bytes(kept)
    assert is_cached(trace)
    cache.chmod(0o777)
    assert not is_cached(trace)
    cache.chmod(0o700)
    index.unlink()
    compile_cache.seal(cache, entry_name(cache), machine_code(cache))
    assert not is_cached(trace)  # machine code without its index
