"""Output files: checked before the work, written atomically, and cleaned up after a signal.

Every file icr_opt writes goes through here.

- :func:`check_output` says up front whether a path can be written (a folder, an empty name, a
  missing or read-only folder, a name too long, ``/proc``): an :class:`OutputError` naming the
  path and the reason, before anything is computed.
- A regular file (or a new one) is written to a temporary file beside it, then renamed over it:
  a reader never sees half a file. A target that exists and is not a regular file (a device, a
  FIFO, a symlink to one, ``/proc/self/fd/N``) is written through directly, never replaced.
- Temporary files are named ``.icr-<pid>-<random>.tmp``. Those of writes in progress are
  removed on SIGTERM and SIGINT (:func:`signal_cleanup`); a later write into the same folder
  removes the ones whose creating process is gone (an earlier run killed with SIGKILL).
- :func:`transaction` groups several writes all or nothing: each one writes its temporary file,
  and only when all have succeeded are they renamed into place.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import signal
import stat
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

from .exceptions import OutputError

__all__ = [
    "Target",
    "check_output",
    "check_output_folder",
    "atomic_write",
    "write_bytes",
    "transaction",
    "remove_live_temporaries",
    "remove_stale_temporaries",
    "signal_cleanup",
    "TEMP_PATTERN",
]

#: The temporary files of this module: ``.icr-<pid>-<hex>.tmp``; nothing else is ever removed.
TEMP_PATTERN = re.compile(r"^\.icr-(\d+)-[0-9a-f]{8,32}\.tmp$")


class Target(NamedTuple):
    """Where an output goes.

    ``path`` is the name as given; ``real`` the file the bytes end in (symbolic links resolved,
    so a link to a regular file keeps being a link); ``special`` a target written through
    directly (device, FIFO, ``/proc/self/fd/N``); ``stdout`` the name ``-``.
    """

    path: str
    real: str
    special: bool = False
    stdout: bool = False


def _name(path: Any, what: str) -> str:
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, (str, os.PathLike)):
        raise OutputError(f"{what}: an output path must be a string, not {type(path).__name__}")
    p = os.fspath(path)
    return p if isinstance(p, str) else os.fsdecode(p)


def _reason(exc: OSError) -> str:
    code = exc.errno
    if code == errno.ENOSPC:
        return "no space left on the device (disk full)"
    if code == errno.EFBIG:
        return "file too large (a file size limit, ulimit -f?)"
    if code == errno.EROFS:
        return "read-only file system"
    if code == errno.EDQUOT:
        return "disk quota exceeded"
    return (exc.strerror or type(exc).__name__).lower()


def _no_write_bits(st: os.stat_result) -> bool:
    """A folder or file whose mode allows nobody to write (refused even for root)."""
    return not (st.st_mode & 0o222)


def _probe_folder(folder: str, what: str, path: str) -> None:
    """Raise unless a file can be created in ``folder`` (tried with a real, removed, temp file)."""
    try:
        st = os.stat(folder)
    except FileNotFoundError:
        raise OutputError(f"{what}: cannot write {path}: folder {folder} does not exist") from None
    except NotADirectoryError:
        raise OutputError(f"{what}: cannot write {path}: {folder} is not a folder") from None
    except OSError as exc:
        raise OutputError(f"{what}: cannot write {path}: {folder}: {_reason(exc)}") from None
    if not stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{what}: cannot write {path}: {folder} is not a folder")
    if _no_write_bits(st) or not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{what}: cannot write {path}: folder {folder} is read-only")
    try:
        probe = _new_temp(folder)  # registered live, so that a signal's clean-up removes it
    except OSError as exc:
        raise OutputError(
            f"{what}: cannot write {path}: cannot create files in {folder} ({_reason(exc)})"
        ) from None
    _forget(probe, remove=True)


def _check_name_length(path: str, folder: str, what: str) -> None:
    name = os.path.basename(path)
    try:
        name_max = os.pathconf(folder, "PC_NAME_MAX")
        path_max = os.pathconf(folder, "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError):
        name_max, path_max = 255, 4096
    n = len(os.fsencode(name))
    if n > name_max:
        raise OutputError(
            f"{what}: cannot write {path[:60]}...: the file name is too long ({n} bytes, the file "
            f"system allows {name_max})"
        )
    full = len(os.fsencode(os.path.join(folder, name)))
    if full >= path_max:
        raise OutputError(
            f"{what}: cannot write {path[:60]}...: the path is too long ({full} bytes, at most "
            f"{path_max - 1})"
        )


_FD_LINK = re.compile(r"^/proc/(self|thread-self|\d+)(/task/\d+)?/fd/\d+$")


def _through_fd_link(path: str) -> bool:
    """Whether ``path`` is, or links to, a ``/proc/<pid>/fd/N`` file descriptor link (written
    through as the descriptor's file, even when that is a regular file)."""
    p = os.path.abspath(path)
    for _ in range(40):
        if _FD_LINK.match(p):
            return True
        if not os.path.islink(p):
            return False
        p = os.path.normpath(os.path.join(os.path.dirname(p), os.readlink(p)))
    return False


def check_output(path: Any, what: str = "output", *, allow_stdout: bool = False) -> Target:
    """Check that ``path`` can be written, before any work; return where the bytes will go.

    Raises
    ------
    OutputError
        One line naming the path and the reason: an empty name, a directory, a name ending in
        ``/``, a missing folder or one that is not a folder, a read-only folder or file, a name
        or path too long, a socket, or a folder where no file can be created (``/proc``).
    """
    p = _name(path, what)
    if p == "-" and allow_stdout:
        return Target(p, p, stdout=True)
    if p == "":
        raise OutputError(f"{what}: the output file name is empty")
    if "\0" in p:
        raise OutputError(f"{what}: the output file name {p!r} contains a NUL byte")
    try:
        st: os.stat_result | None = os.stat(p)  # follows symbolic links
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise OutputError(f"{what}: cannot write {p}: a folder in the path is a file") from None
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            folder = os.path.dirname(os.path.abspath(p)) or "/"
            _check_name_length(p, folder if os.path.isdir(folder) else "/", what)
            raise OutputError(f"{what}: cannot write {p[:60]}...: the name is too long") from None
        raise OutputError(f"{what}: cannot write {p}: {_reason(exc)}") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{what}: cannot write {p}: it is a directory")
        if stat.S_ISSOCK(st.st_mode):
            raise OutputError(f"{what}: cannot write {p}: it is a socket")
        if not stat.S_ISREG(st.st_mode):  # a device or a FIFO: written through, never replaced
            if not os.access(p, os.W_OK):
                raise OutputError(f"{what}: cannot write {p}: permission denied")
            return Target(p, p, special=True)
        real = os.path.realpath(p)
        if _through_fd_link(p) or not os.path.isfile(real):  # /proc/self/fd/N: written through
            if not os.access(p, os.W_OK):
                raise OutputError(f"{what}: cannot write {p}: permission denied")
            return Target(p, p, special=True)
        if _no_write_bits(st) or not os.access(real, os.W_OK):
            raise OutputError(f"{what}: cannot write {p}: the file is read-only")
        _probe_folder(os.path.dirname(real), what, p)
        return Target(p, real)
    if p.endswith(os.sep) or os.path.basename(p) in ("", ".", ".."):
        raise OutputError(f"{what}: cannot write {p}: the name is a folder, not a file")
    if os.path.islink(p):  # a dangling link: the file it names is created
        p_real = os.path.realpath(p)
    else:
        p_real = os.path.abspath(p)
    folder = os.path.dirname(p_real)
    _check_name_length(p, folder if os.path.isdir(folder) else "/", what)
    _probe_folder(folder, what, p)
    return Target(p, p_real)


def check_output_folder(path: Any, what: str = "output folder") -> str:
    """Check that ``path`` is, or can be made, a folder files can be written into.

    Missing folders are fine as long as the nearest existing one is a writable folder.
    """
    p = _name(path, what)
    if p == "":
        raise OutputError(f"{what}: the folder name is empty")
    if "\0" in p:
        raise OutputError(f"{what}: the folder name {p!r} contains a NUL byte")
    absolute = os.path.abspath(p)
    probe = absolute
    while True:
        try:
            st = os.stat(probe)
        except FileNotFoundError:
            parent = os.path.dirname(probe)
            if parent == probe:
                raise OutputError(f"{what}: cannot write into {p}: no folder exists") from None
            _check_name_length(probe, parent if os.path.isdir(parent) else "/", what)
            probe = parent
            continue
        except NotADirectoryError:
            raise OutputError(
                f"{what}: cannot write into {p}: a folder in the path is a file"
            ) from None
        except OSError as exc:
            raise OutputError(f"{what}: cannot write into {p}: {_reason(exc)}") from None
        break
    if not stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{what}: cannot write into {p}: {probe} is not a folder")
    _probe_folder(probe, what, p)
    return p


# -- temporary files -----------------------------------------------------------------------

_LOCK = threading.RLock()
_LIVE: set[str] = set()  # temporary files of writes in progress, in this process
_CLOSING = False  # set by a signal: no new temporary file may be made
_SWEPT: set[str] = set()  # folders already cleared of stale temporaries
_STATE = threading.local()  # ``renaming``: this thread is moving a commit's files into place
_DEFERRED: list[int] = []  # signals that reached the main thread while it renamed


def _temp_name() -> str:
    return f".icr-{os.getpid()}-{os.urandom(4).hex()}.tmp"


def _process_gone(pid: int) -> bool:
    """Whether process ``pid`` no longer runs (a zombie counts as gone)."""
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # EPERM: it exists, under another user
        return False
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            state = fh.read().rsplit(b")", 1)[1].split()[0]
        return state in (b"Z", b"X")
    except (OSError, IndexError):
        return False


def remove_stale_temporaries(folder: str) -> list[str]:
    """Remove the ``.icr-<pid>-*.tmp`` files in ``folder`` whose process is gone; return them."""
    removed: list[str] = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    for name in names:
        m = TEMP_PATTERN.match(name)
        if m is None or not _process_gone(int(m.group(1))):
            continue
        full = os.path.join(folder, name)
        with contextlib.suppress(OSError):
            if stat.S_ISREG(os.lstat(full).st_mode):
                os.unlink(full)
                removed.append(full)
    return removed


def _new_temp(folder: str) -> str:
    """Create an empty temporary file in ``folder`` (mode from the umask), registered live."""
    with _LOCK:
        if _CLOSING:
            raise KeyboardInterrupt  # the process is ending on a signal
        if folder not in _SWEPT:
            _SWEPT.add(folder)
            remove_stale_temporaries(folder)
        tmp = os.path.join(folder, _temp_name())
        _LIVE.add(tmp)
        try:  # made under the lock: a clean-up in another thread finds the file made
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
        except BaseException:
            _LIVE.discard(tmp)
            raise
    os.close(fd)
    return tmp


def _forget(tmp: str, remove: bool = False) -> None:
    with _LOCK:
        _LIVE.discard(tmp)
    if remove:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def remove_live_temporaries() -> None:
    """Remove the temporary files of every write in progress; no new one is made after this.

    Called when the process ends on a signal. Safe from a signal handler: it only unlinks.
    """
    global _CLOSING
    with _LOCK:
        _CLOSING = True
        live = list(_LIVE)
        _LIVE.clear()
    for _ in range(2):  # twice: a writer in another thread may open one by name in between
        for tmp in live:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


@contextlib.contextmanager
def signal_cleanup(prog: str = "icr-opt") -> Iterator[None]:
    """While the block runs, SIGTERM (and SIGHUP) remove the live temporary files and end the
    process with ``128 + signal``; SIGINT stays a KeyboardInterrupt (the caller then calls
    :func:`remove_live_temporaries`). Either waits while the main thread renames a commit's
    files into place (:func:`_one_step`). Only in the main thread; a no-op elsewhere.
    """
    global _CLOSING
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int) -> None:
        remove_live_temporaries()
        with contextlib.suppress(Exception):
            os.write(2, f"{prog}: terminated by signal {signum}\n".encode())
        os._exit(128 + signum)

    def handler(signum: int, frame: Any) -> None:
        if getattr(_STATE, "renaming", False):  # the main thread is mid-commit: after it
            _DEFERRED.append(signum)
            return
        terminate(signum)

    def interrupt(signum: int, frame: Any) -> None:
        if getattr(_STATE, "renaming", False):
            _DEFERRED.append(signum)
            return
        raise KeyboardInterrupt

    _STATE.terminate = terminate
    signums = [s for s in (getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None)) if s]
    old = {}
    for s in signums:
        try:
            old[s] = signal.signal(s, handler)
        except (ValueError, OSError):
            pass
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not a caller's own
        old[signal.SIGINT] = signal.signal(signal.SIGINT, interrupt)
    with _LOCK:
        _CLOSING = False
    try:
        yield
    finally:
        for s, h in old.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(s, h)
        with _LOCK:  # the command is over: later writes (a library caller's) may go ahead
            _CLOSING = False
        _STATE.terminate = None
        _DEFERRED.clear()


@contextlib.contextmanager
def _one_step() -> Iterator[None]:
    """The renames of a commit, as one step that a signal cannot split.

    Another thread's signal cleanup (:func:`remove_live_temporaries`) waits for the lock held
    here; a signal handled in this thread (the main one) is deferred to the end of the step.
    A process already closing on a signal renames nothing.
    """
    with _LOCK:
        if _CLOSING:
            raise KeyboardInterrupt  # the process is ending on a signal
        _STATE.renaming = True
        try:
            yield
        finally:
            _STATE.renaming = False
    if _DEFERRED and threading.current_thread() is threading.main_thread():  # its own signal
        signum = _DEFERRED[0]
        _DEFERRED.clear()
        terminate = getattr(_STATE, "terminate", None)
        if signum != signal.SIGINT and terminate is not None:
            terminate(signum)
        raise KeyboardInterrupt


# -- writing -------------------------------------------------------------------------------


def _fail(target: Target, exc: OSError) -> OutputError:
    return OutputError(f"cannot write {target.path}: {_reason(exc)}")


def _copy_into(src: str, target: Target) -> None:
    """Write the bytes of ``src`` through to the special file or stdout ``target``."""
    with open(src, "rb") as fh:
        data = fh.read()
    if target.stdout:
        out = sys.stdout
        buf = getattr(out, "buffer", None)
        if buf is not None:
            out.flush()
            buf.write(data)
            buf.flush()
        else:
            out.write(data.decode("utf-8", "replace"))
            out.flush()
        return
    try:
        with open(target.real, "wb") as fh:  # no O_TRUNC on a FIFO or device matters
            fh.write(data)
    except BrokenPipeError:
        raise  # the reader went away: the command line ends quietly, as Unix tools do
    except OSError as exc:
        raise _fail(target, exc) from None


class _Transaction:
    """Temporary files written so far, renamed into place (or removed) together."""

    def __init__(self) -> None:
        self.pending: list[tuple[Target, str, int | None]] = []  # target, temp file, mode

    def add(self, target: Target, write: Callable[[str], None]) -> None:
        real = os.path.realpath(target.real) if not target.stdout else "-"
        for t, _, _ in self.pending:
            if not target.stdout and os.path.realpath(t.real) == real:
                raise OutputError(f"{t.path} and {target.path} name the same file")
        if target.special or target.stdout:  # buffered in the temp folder until the commit
            import tempfile

            folder = tempfile.gettempdir()
        else:
            folder = os.path.dirname(real)
        try:
            tmp = _new_temp(folder)
        except OSError as exc:
            raise _fail(target, exc) from None
        mode = None
        if not (target.special or target.stdout):
            with contextlib.suppress(OSError):
                mode = stat.S_IMODE(os.stat(real).st_mode)  # keep the mode of a replaced file
        self.pending.append((target, tmp, mode))
        try:
            write(tmp)
        except OSError as exc:
            raise _fail(target, exc) from None

    def commit(self) -> None:
        # devices and FIFOs first: they cannot be undone, and a failure there leaves no file
        for target, tmp, _ in self.pending:
            if target.special or target.stdout:
                _copy_into(tmp, target)
        with _one_step():
            for target, tmp, mode in self.pending:
                if target.special or target.stdout:
                    continue
                try:
                    if mode is not None:
                        os.chmod(tmp, mode)
                    os.replace(tmp, target.real)
                except OSError as exc:
                    raise _fail(target, exc) from None
                _forget(tmp)
        self.abort()

    def abort(self) -> None:
        for _, tmp, _ in self.pending:
            _forget(tmp, remove=True)
        self.pending.clear()


_ACTIVE = threading.local()


@contextlib.contextmanager
def transaction() -> Iterator[None]:
    """Group the writes made in this block (this thread): all renamed into place at its end,
    or, if anything in it raises, none (every temporary file removed)."""
    outer = getattr(_ACTIVE, "tx", None)
    if outer is not None:  # nested: part of the outer transaction
        yield
        return
    tx = _Transaction()
    _ACTIVE.tx = tx
    try:
        yield
        _ACTIVE.tx = None
        tx.commit()
    except BaseException:
        tx.abort()
        raise
    finally:
        _ACTIVE.tx = None


def atomic_write(
    path: Any, write: Callable[[str], None], *, what: str = "output", allow_stdout: bool = False
) -> str:
    """Call ``write(tmp)`` on a fresh temporary file, then move its bytes to ``path``.

    A regular or new file is replaced by a rename (atomic); a device, FIFO or ``/proc/self/fd/N``
    is written through. Inside :func:`transaction` the move waits for the end of the block.
    Nothing half-written stays. Returns ``path``.

    Raises
    ------
    OutputError
        ``path`` cannot be written (see :func:`check_output`), or the write fails (disk full,
        a file size limit, a broken pipe).
    """
    target = check_output(path, what, allow_stdout=allow_stdout)
    tx = getattr(_ACTIVE, "tx", None)
    if tx is not None:
        tx.add(target, write)
        return target.path
    one = _Transaction()
    try:
        one.add(target, write)
        one.commit()
    except BaseException:
        one.abort()
        raise
    return target.path


def write_bytes(path: Any, data: bytes, *, what: str = "output", allow_stdout: bool = False) -> str:
    """Write ``data`` to ``path`` as :func:`atomic_write` does."""

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:
            fh.write(data)

    return atomic_write(path, write, what=what, allow_stdout=allow_stdout)
