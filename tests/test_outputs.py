"""Output files (:mod:`icr_opt._outputs`): signals, stale temporaries, special files, transactions.

The special-file targets live in a private ``/dev``-like folder (a FIFO, a symlink to
``/proc/self/fd/1`` and, as root, private device nodes); the real ``/dev`` is never touched.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from icr_opt import _outputs
from icr_opt.exceptions import OutputError

GOOD = Path(__file__).parent / "data" / "bad" / "ok_icosphere.obj"
QUALITY = ["quality", str(GOOD), "--centers", "28,25,33,38", "--quiet"]
ROOT = os.geteuid() == 0


def icr(*args: str, **kw: object) -> subprocess.CompletedProcess[bytes]:
    env = {k: v for k, v in os.environ.items() if k != "ICR_OPT_DEBUG"}
    return subprocess.run(
        [sys.executable, "-m", "icr_opt.cli", *args], capture_output=True, timeout=120, env=env,
        **kw,  # type: ignore[call-overload]
    )  # fmt: skip


def temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".icr-"))


# -- signals -------------------------------------------------------------------------------


def _kill_demo_mid_write(folder: Path, signum: int) -> tuple[int, list[str]]:
    """Start ``icr-opt demo``, send ``signum`` once a temporary file of it appears; return its
    exit code and the temporaries seen."""
    env = {k: v for k, v in os.environ.items() if k != "ICR_OPT_DEBUG"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "icr_opt.cli", "demo", "--out", str(folder), "-q"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
    )  # fmt: skip
    seen: list[str] = []
    deadline = time.monotonic() + 300
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            if folder.is_dir():
                seen = temporaries(folder)
                if seen:
                    proc.send_signal(signum)
                    break
            time.sleep(0.002)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        assert proc.stderr is not None
        proc.stderr.close()
    assert seen, "the demo ended before any write was caught"
    return proc.returncode, seen


def _assert_complete(folder: Path) -> None:
    """Every target in ``folder`` is whole: JSON parses, a PNG ends with IEND, a PLY loads."""
    import trimesh

    for p in folder.iterdir():
        if p.suffix == ".json":
            json.loads(p.read_text())
        elif p.suffix == ".png":
            assert p.read_bytes()[-8:-4] == b"IEND", p
        elif p.suffix == ".ply":
            assert len(trimesh.load(p, process=False, force="mesh").vertices) > 0, p


@pytest.mark.slow
def test_sigterm_mid_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    rc, seen = _kill_demo_mid_write(out, signal.SIGTERM)
    assert rc == 128 + signal.SIGTERM
    assert temporaries(out) == [], seen  # removed by the handler
    _assert_complete(out)
    proc = icr(*QUALITY, "--json", str(out / "q.json"))  # the next run into the same folder
    assert proc.returncode == 0, proc.stderr
    assert temporaries(out) == []
    _assert_complete(out)


@pytest.mark.slow
def test_sigkill_mid_write_temporaries_go_with_the_next_run(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    rc, seen = _kill_demo_mid_write(out, signal.SIGKILL)
    assert rc == -signal.SIGKILL
    _assert_complete(out)  # a target is absent or whole, never half-written
    left = temporaries(out)  # SIGKILL cannot be caught: its temporary may stay ...
    assert all(_outputs.TEMP_PATTERN.match(n) for n in left), left
    proc = icr(*QUALITY, "--json", str(out / "q.json"))
    assert proc.returncode == 0, proc.stderr
    assert temporaries(out) == []  # ... until the next write into the folder
    _assert_complete(out)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_mid_render_leaves_nothing(tmp_path: Path, signum: int) -> None:
    """A signal while ``render`` is inside its transaction removes every temporary file, and
    neither output appears (all or nothing).

    The PLY target is a FIFO that nobody reads, so the commit blocks on it for good, with the
    PNG written to its temporary file: the signal is sure to land mid-write, never after.
    """
    doc = {"object": "builtin:cup", "centers": [11, 113, 531], "regions": [[11], [113], [531]]}
    (tmp_path / "r.json").write_text(json.dumps(doc))
    out, spool = tmp_path / "out", tmp_path / "spool"
    out.mkdir()
    spool.mkdir()
    fifo = tmp_path / "cup.ply"
    os.mkfifo(fifo)
    env = {k: v for k, v in os.environ.items() if k != "ICR_OPT_DEBUG"}
    env["TMPDIR"] = str(spool)  # where the FIFO's bytes wait for the commit
    proc = subprocess.Popen(
        [sys.executable, "-m", "icr_opt.cli", "render", str(tmp_path / "r.json"),
         "--png", str(out / "cup.png"), "--ply", str(fifo)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while proc.poll() is None and time.monotonic() < deadline:
            if temporaries(out) and temporaries(spool):
                break
            time.sleep(0.01)
        assert temporaries(out) and temporaries(spool), "render never reached its commit"
        time.sleep(0.2)  # the spooled PLY is complete; the commit now waits on the FIFO
        assert proc.poll() is None
        proc.send_signal(signum)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        assert proc.stderr is not None
        err = proc.stderr.read().decode()
        proc.stderr.close()
    assert proc.returncode == (130 if signum == signal.SIGINT else 128 + signum), err
    assert "internal error" not in err and "Traceback" not in err, err
    assert list(out.iterdir()) == []
    assert list(spool.iterdir()) == []
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)  # written through, never replaced


def test_a_signal_while_the_main_thread_renames_waits_for_the_renames(tmp_path: Path) -> None:
    """The renames of a commit are one step: a SIGTERM handled meanwhile in the main thread
    ends the process only after every file of the transaction is in place."""
    script = f"""
import os, signal, sys
from icr_opt import _outputs
real = os.replace
def replace(src, dst):  # a signal arrives between the two renames
    real(src, dst)
    if dst.endswith("a.txt"):
        os.kill(os.getpid(), signal.SIGTERM)
os.replace = replace
with _outputs.signal_cleanup("t"):
    with _outputs.transaction():
        _outputs.write_bytes({str(tmp_path / "a.txt")!r}, b"a")
        _outputs.write_bytes({str(tmp_path / "b.txt")!r}, b"b")
sys.exit(3)  # not reached: the deferred SIGTERM ends the process
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
    assert (tmp_path / "b.txt").read_bytes() == b"b"


def test_stale_temporaries_go_only_when_their_process_is_gone(tmp_path: Path) -> None:
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    alive = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        names = {
            "dead": f".icr-{dead.pid}-0123abcd.tmp",
            "alive": f".icr-{alive.pid}-0123abcd.tmp",
            "mine": f".icr-{os.getpid()}-0123abcd.tmp",
            "other": ".icr-notours.json",  # not this module's pattern: never removed
            "plain": "result.json",
        }
        for n in names.values():
            (tmp_path / n).write_text("x")
        removed = _outputs.remove_stale_temporaries(str(tmp_path))
        assert [Path(r).name for r in removed] == [names["dead"]]
        left = {p.name for p in tmp_path.iterdir()}
        assert left == set(names.values()) - {names["dead"]}
    finally:
        alive.kill()
        alive.wait()


def test_broken_pipe_ends_quietly() -> None:
    script = (
        "import subprocess, sys\n"
        "p = subprocess.Popen([sys.executable, '-m', 'icr_opt.cli', *sys.argv[1:]],"
        " stdout=subprocess.PIPE, stderr=subprocess.PIPE)\n"
        "p.stdout.read(5); p.stdout.close()\n"
        "err = p.stderr.read().decode(); p.wait()\n"
        "print(p.returncode); print(err, end='')\n"
    )
    for args in (["objects"], [*QUALITY, "--json", "-"]):
        # enough output that the pipe fills: the command is mid-write when the reader leaves
        proc = subprocess.run(
            [sys.executable, "-c", script, *args], capture_output=True, text=True, timeout=120
        )
        rc, *err = proc.stdout.splitlines()  # with --json -, the table goes to stderr
        assert rc in ("0", "141"), proc.stdout
        for word in ("Traceback", "error", "Exception ignored", "BrokenPipe"):
            assert word not in proc.stdout, proc.stdout


# -- special files ---------------------------------------------------------------------------


@pytest.fixture
def dev(tmp_path: Path) -> Path:
    """A private /dev: a FIFO, ``stdout`` -> /proc/self/fd/1 and, as root, null and full."""
    d = tmp_path / "dev"
    d.mkdir()
    os.mkfifo(d / "fifo")
    (d / "stdout").symlink_to("/proc/self/fd/1")
    if ROOT:
        os.mknod(d / "null", stat.S_IFCHR | 0o666, os.makedev(1, 3))
        os.mknod(d / "full", stat.S_IFCHR | 0o666, os.makedev(1, 7))
    return d


def _read_fifo(path: Path, box: dict[str, bytes]) -> threading.Thread:
    def read() -> None:
        with open(path, "rb") as fh:
            box["data"] = fh.read()

    t = threading.Thread(target=read, daemon=True)
    t.start()
    return t


def test_special_files_are_written_through_never_replaced(dev: Path, tmp_path: Path) -> None:
    # a FIFO gets the JSON and stays a FIFO
    box: dict[str, bytes] = {}
    reader = _read_fifo(dev / "fifo", box)
    proc = icr(*QUALITY, "--json", str(dev / "fifo"))
    reader.join(30)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(box["data"])["prototype"]["force_closure"] is True
    assert stat.S_ISFIFO(os.lstat(dev / "fifo").st_mode)

    # a symlink to /proc/self/fd/1: the JSON follows the table on this process's stdout
    proc = icr(*QUALITY, "--json", str(dev / "stdout"))
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout.decode()
    assert json.loads(text[text.index("\n{") :])["centers"] == [28, 25, 33, 38]
    assert os.readlink(dev / "stdout") == "/proc/self/fd/1"

    # render writes a PNG into the FIFO
    doc = {"object": str(GOOD), "centers": [28, 25], "regions": [[28], [25, 1]]}
    (tmp_path / "r.json").write_text(json.dumps(doc))
    box.clear()
    reader = _read_fifo(dev / "fifo", box)
    proc = icr("render", str(tmp_path / "r.json"), "--png", str(dev / "fifo"))
    reader.join(60)
    assert proc.returncode == 0, proc.stderr
    assert box["data"][:8] == b"\x89PNG\r\n\x1a\n"
    assert stat.S_ISFIFO(os.lstat(dev / "fifo").st_mode)
    assert temporaries(dev) == [] and temporaries(tmp_path) == []


@pytest.mark.skipif(not ROOT, reason="private device nodes need root")
def test_private_devices_are_written_through(dev: Path) -> None:
    proc = icr(*QUALITY, "--json", str(dev / "null"))
    assert proc.returncode == 0, proc.stderr
    assert stat.S_ISCHR(os.lstat(dev / "null").st_mode)
    proc = icr(*QUALITY, "--json", str(dev / "full"))
    assert proc.returncode == 2
    err = proc.stderr.decode().splitlines()
    assert len(err) == 1 and "no space" in err[0], err
    assert stat.S_ISCHR(os.lstat(dev / "full").st_mode)
    assert temporaries(dev) == []


def test_a_symlink_to_a_regular_file_stays_a_symlink(tmp_path: Path) -> None:
    (tmp_path / "real.json").write_text("old")
    (tmp_path / "link.json").symlink_to("real.json")
    _outputs.write_bytes(tmp_path / "link.json", b"new")
    assert os.readlink(tmp_path / "link.json") == "real.json"
    assert (tmp_path / "real.json").read_text() == "new"


# -- transactions and checks -----------------------------------------------------------------


def test_a_transaction_is_all_or_nothing(tmp_path: Path) -> None:
    (tmp_path / "b.txt").write_text("old")
    with pytest.raises(RuntimeError), _outputs.transaction():
        _outputs.write_bytes(tmp_path / "a.txt", b"a")
        _outputs.write_bytes(tmp_path / "b.txt", b"b")
        raise RuntimeError("the third output fails")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.txt"]
    assert (tmp_path / "b.txt").read_text() == "old"
    with _outputs.transaction():
        _outputs.write_bytes(tmp_path / "a.txt", b"a")
        assert not (tmp_path / "a.txt").exists()  # renamed at the end of the block
        _outputs.write_bytes(tmp_path / "b.txt", b"b")
    assert (tmp_path / "a.txt").read_text() == "a" and (tmp_path / "b.txt").read_text() == "b"
    assert temporaries(tmp_path) == []


def test_a_replaced_file_keeps_its_mode(tmp_path: Path) -> None:
    p = tmp_path / "x.json"
    p.write_text("{}")
    p.chmod(0o640)
    _outputs.write_bytes(p, b"[]")
    assert stat.S_IMODE(p.stat().st_mode) == 0o640 and p.read_text() == "[]"


@pytest.mark.parametrize(
    "name, word",
    [
        ("", "empty"),
        (".", "directory"),
        ("sub/", "folder"),
        ("missing/x.json", "does not exist"),
        ("n" * 256, "too long"),
    ],
)
def test_check_output_names_the_path_and_the_reason(tmp_path: Path, name: str, word: str) -> None:
    (tmp_path / "sub").mkdir()
    target = str(tmp_path / name) if name not in ("",) else name
    if name == "sub/":
        target = str(tmp_path / "nosuch") + "/"
    with pytest.raises(OutputError) as info:
        _outputs.check_output(target, "--json")
    msg = str(info.value)
    assert msg.startswith("--json: ") and word in msg, msg
    assert temporaries(tmp_path) == []


class _ClosedPipe:
    """A stdout whose reader has gone: every write raises BrokenPipeError."""

    def write(self, text: str) -> int:
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self) -> None:
        pass


@pytest.mark.parametrize("argv", [["objects"], ["backends"], [*QUALITY, "--json", "-"]])
def test_a_closed_stdout_ends_quietly_in_process(
    argv: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from icr_opt.cli import main

    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 141
    assert "error" not in err and "Traceback" not in err, err


def test_a_descriptor_link_to_a_regular_file_is_written_through(tmp_path: Path) -> None:
    """``/proc/self/fd/N`` is the descriptor's file: written into, never renamed over."""
    target = tmp_path / "fd.json"
    with open(target, "wb") as fh:
        inode = os.fstat(fh.fileno()).st_ino
        proc = icr(*QUALITY, "--json", f"/proc/self/fd/{fh.fileno()}", pass_fds=(fh.fileno(),))
    assert proc.returncode == 0, proc.stderr
    assert json.loads(target.read_text())["centers"] == [28, 25, 33, 38]
    assert target.stat().st_ino == inode  # the same file, not a new one renamed over it
    assert temporaries(tmp_path) == []
