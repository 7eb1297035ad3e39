"""longarm._util.io: atomic files and folders, debris of killed runs, output-place checks."""

from __future__ import annotations

import errno
import os
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

from longarm._util import io
from longarm._util.io import (
    atomic_dir,
    atomic_write,
    atomic_write_text,
    check_output_dir,
    check_output_file,
    clean_debris,
)
from longarm.errors import LongArmError, OutputError

SRC = Path(__file__).resolve().parents[2] / "src"


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_atomic_write_gives_the_usual_permissions(tmp_path):
    path = atomic_write_text(tmp_path / "a.txt", "hello\n")
    assert path.read_text() == "hello\n"
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~_umask()
    assert _names(tmp_path) == ["a.txt"]


def test_a_full_disk_is_an_output_error_naming_the_file(tmp_path):
    def full(fh):
        fh.write(b"part")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OutputError, match=r"cannot write .*a\.bin: No space left on device") as e:
        atomic_write(tmp_path / "a.bin", full)
    assert e.value.errno == errno.ENOSPC and e.value.path == tmp_path / "a.bin"
    assert isinstance(e.value, LongArmError) and isinstance(e.value, OSError)
    assert _names(tmp_path) == []  # no temporary file left


def test_a_folder_is_replaced_as_a_whole(tmp_path):
    out = tmp_path / "out"
    with atomic_dir(out) as tmp:
        (tmp / "a.csv").write_text("old")
        (tmp / "fig.png").write_text("old figure")
    with atomic_dir(out) as tmp:
        assert tmp.parent == tmp_path and tmp != out
        (tmp / "a.csv").write_text("new")
        assert (out / "a.csv").read_text() == "old"  # readers see the old set until the end
    assert _names(out) == ["a.csv"]  # the old figure went with the old set
    assert (out / "a.csv").read_text() == "new"
    assert _names(tmp_path) == ["out"]  # no temporary folder left
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~_umask()


def test_the_fallback_without_an_atomic_exchange_replaces_too(tmp_path, monkeypatch):
    monkeypatch.setattr(io, "_exchange", lambda a, b: False)
    out = tmp_path / "out"
    for content in ("old", "new"):
        with atomic_dir(out) as tmp:
            (tmp / content).write_text(content)
    assert _names(out) == ["new"] and _names(tmp_path) == ["out"]


def test_a_failure_in_the_block_keeps_the_previous_set(tmp_path):
    out = tmp_path / "out"
    with atomic_dir(out) as tmp:
        (tmp / "a.csv").write_text("old")
    with pytest.raises(OutputError, match=r"cannot write .*out/b\.npz: No space left") as e:
        with atomic_dir(out) as tmp:
            (tmp / "a.csv").write_text("new")
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp / "b.npz"))
    assert ".longarm-" not in str(e.value)  # the user's path, not the temporary one
    assert _names(out) == ["a.csv"] and (out / "a.csv").read_text() == "old"
    assert _names(tmp_path) == ["out"]


def test_other_errors_pass_through_and_clean_up(tmp_path):
    with pytest.raises(ZeroDivisionError):
        with atomic_dir(tmp_path / "out"):
            1 / 0
    assert _names(tmp_path) == []


def test_debris_of_dead_processes_is_removed_and_live_ones_kept(tmp_path):
    target = tmp_path / "out"
    dead, alive = _dead_pid(), os.getppid()
    (tmp_path / f".out.longarm-{dead}-abc123.new").mkdir()
    (tmp_path / f".out.longarm-{dead}-abc124.old").mkdir()
    (tmp_path / f".out.longarm-{alive}-abc125.new").mkdir()
    legacy = tmp_path / ".out.k3j4h5g6.tmp"  # the older mkstemp name, from before this run
    legacy.write_text("x")
    os.utime(legacy, (time.time() - 3600, time.time() - 3600))
    (tmp_path / "unrelated.new").mkdir()
    removed = clean_debris(target)
    assert sorted(p.name for p in removed) == sorted(
        [f".out.longarm-{dead}-abc123.new", f".out.longarm-{dead}-abc124.old", legacy.name]
    )
    assert _names(tmp_path) == sorted([f".out.longarm-{alive}-abc125.new", "unrelated.new"])


def test_a_write_cleans_the_debris_of_a_killed_file_write(tmp_path):
    (tmp_path / f".page.html.longarm-{_dead_pid()}-zz9.tmp").write_text("half")
    atomic_write_text(tmp_path / "page.html", "<html></html>")
    assert _names(tmp_path) == ["page.html"]


def test_a_swap_interrupted_between_its_renames_is_undone(tmp_path):
    # a run killed after moving the old set aside and before moving the new one in
    old = tmp_path / f".out.longarm-{_dead_pid()}-q1w2e3.old"
    old.mkdir()
    (old / "a.csv").write_text("previous")
    with pytest.raises(RuntimeError):
        with atomic_dir(tmp_path / "out"):
            raise RuntimeError("this run fails too")
    assert _names(tmp_path) == ["out"] and (tmp_path / "out" / "a.csv").read_text() == "previous"


def test_a_killed_run_leaves_the_previous_set_and_the_next_run_cleans_up(tmp_path):
    out = tmp_path / "out"
    with atomic_dir(out) as tmp:
        (tmp / "a.csv").write_text("previous")
    script = textwrap.dedent(
        f"""
        import sys, time
        from longarm._util.io import atomic_dir
        with atomic_dir({str(out)!r}) as tmp:
            (tmp / "a.csv").write_text("half of a new set")
            print("writing", flush=True)
            time.sleep(60)
        """
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert proc.stdout.readline().strip() == "writing"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    assert (out / "a.csv").read_text() == "previous"
    assert len(_names(tmp_path)) == 2  # out and the killed run's temporary folder
    with atomic_dir(out) as tmp:
        (tmp / "a.csv").write_text("next")
    assert _names(tmp_path) == ["out"] and (out / "a.csv").read_text() == "next"


@pytest.mark.parametrize(
    ("target", "pattern"),
    [
        ("/proc/longarm-out", r"special file system /proc"),
        ("/sys/longarm-out", r"special file system /sys"),
        ("/dev/null", r"special file system /dev"),
        ("/dev/shm/../null", r"special file system /dev"),
    ],
)
def test_special_file_systems_are_refused(target, pattern):
    with pytest.raises(OutputError, match=pattern):
        check_output_dir(target, name="--out")


def test_a_file_is_not_a_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match=r"--out .*f: is a file"):
        check_output_dir(tmp_path / "f", name="--out")
    with pytest.raises(OutputError, match=r"cannot be created: .*f is not a folder"):
        check_output_dir(tmp_path / "f" / "sub")


def test_a_folder_of_something_else_is_not_replaced(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"not a longarm result \(notes\.txt\)"):
        check_output_dir(tmp_path, replaceable=lambda name: name.endswith(".csv"))
    assert _names(tmp_path) == ["notes.txt"]


def test_an_unwritable_place_is_found_before_writing(tmp_path, monkeypatch):
    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkdtemp", read_only)
    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    with pytest.raises(OutputError, match=r"--out .*: cannot be written: .*Read-only file system"):
        check_output_dir(tmp_path / "a" / "b", name="--out")
    with pytest.raises(OutputError, match=r"--html .*: cannot be written: .*Read-only file system"):
        check_output_file(tmp_path / "p.html", name="--html")
    assert _names(tmp_path) == []  # nothing created, not even the parents


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a read-only file system needs root")
def test_a_real_read_only_file_system(tmp_path):
    mnt = tmp_path / "ro"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro", "tmpfs", str(mnt)]).returncode:
        pytest.skip("cannot mount here")
    try:
        with pytest.raises(OutputError, match="Read-only file system"):
            check_output_dir(mnt / "out")
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


def test_check_output_file(tmp_path):
    assert check_output_file(tmp_path / "p.html") == tmp_path / "p.html"
    with pytest.raises(OutputError, match="is a folder"):
        check_output_file(tmp_path)
    with pytest.raises(OutputError, match="does not exist"):
        check_output_file(tmp_path / "nope" / "p.html")
    assert _names(tmp_path) == []


def test_the_current_folder_is_not_replaced(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for target in (".", str(tmp_path), str(tmp_path.parent)):
        with pytest.raises(OutputError, match="is the current folder or holds it"):
            check_output_dir(target, name="--out")
