"""Reading HDF5 files from elsewhere (read_gains, read_bases): h5py's HDF5 1.10 can crash (SIGSEGV)
or loop forever on damaged or crafted metadata before any check of ours sees the bytes, so a file
is first read, by the very code that reads it in-process, in a child process; only a file whose
child finished (with a result or with one of our errors) is then read here. This is the CLI's
defence ("Untrusted dumps" in README.md) for the Python readers.

The children are forked from one helper process per Python process (started at the first
contained read: one interpreter start with numpy and h5py, about 0.2 s; each read then costs a
fork, a few ms): the helper is single-threaded, so forking it is safe whatever threads (torch's)
the caller runs, and the caller's own process is never forked. The child sends the name of each
object before it touches it; a child that dies of a signal, or is silent for `timeout` seconds
(stopped), is a ValueError naming the file and that object. trusted=True skips the child.
"""
import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any, Callable, Dict, Optional, TypeVar, Union, cast

T = TypeVar("T")

_PACKAGE_PARENT = str(Path(__file__).resolve().parent.parent)

# The helper: one JSON request per line on stdin ({"kind", "path", "timeout"}), one JSON reply per line
# on stdout ({"object", "signal", "hung", "exit", "result"}: result "" when the child read the file
# whole, its one-line error otherwise, None when it sent none); it exits at the end of its stdin.
_HELPER = r"""
import json, os, select, signal, sys
sys.path.insert(0, sys.argv[1])
import numpy, h5py
from wamsep import gains, bases, _contained
readers = {"gains": gains._read_gains, "basis": bases._read_bases}
replies = os.fdopen(os.dup(1), "w")
os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
for line in sys.stdin:
    request = json.loads(line)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            os.chdir(request["cwd"])  # the caller's folder: its relative path, and its messages, as given
        except OSError:
            pass
        def send(line):
            os.write(w, (line.replace("\n", " ") + "\n").encode("utf-8", "surrogateescape"))
        try:
            _contained.read_converting(request["kind"], readers[request["kind"]], request["path"], lambda name: send("@" + name))
            send("=")
        except ValueError as error:  # ours, or h5py's turned into ours: the parent raises it without opening the file
            send("=" + json.dumps(str(error)))
        except BaseException as error:
            send("=" + json.dumps(f"{request['path']}: cannot be read ({type(error).__name__}: {error})"))
        os._exit(0)
    os.close(w)
    last, pending, hung, result = "/", b"", False, None
    while True:
        ready, _, _ = select.select([r], [], [], request["timeout"])
        if not ready:
            hung = True
            os.kill(pid, signal.SIGKILL)
            break
        chunk = os.read(r, 65536)
        if not chunk:
            break
        lines = (pending + chunk).split(b"\n")
        pending = lines.pop()
        for line in lines:
            text = line.decode("utf-8", "replace")
            if text.startswith("@"):
                last = text[1:]
            elif text.startswith("="):
                result = json.loads(text[1:]) if len(text) > 1 else ""
    os.close(r)
    _, status = os.waitpid(pid, 0)
    crashed = os.WIFSIGNALED(status) and not hung
    replies.write(json.dumps({"object": last, "hung": hung, "signal": os.WTERMSIG(status) if crashed else 0,
                              "exit": os.WEXITSTATUS(status) if os.WIFEXITED(status) else -1, "result": result}) + "\n")
    replies.flush()
"""

_lock = threading.Lock()
_helper: Optional["subprocess.Popen[str]"] = None
_helper_owner: Optional[int] = None  # the process that started it: a forked caller starts its own


def _start_helper() -> "subprocess.Popen[str]":
    if not sys.executable:
        raise OSError("no Python interpreter to run the validating child (sys.executable is empty); "
                      "trusted=True reads the file in-process")
    return subprocess.Popen([sys.executable, "-c", _HELPER, _PACKAGE_PARENT], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, close_fds=True)


def _ask(request: Dict[str, Any]) -> Dict[str, Any]:
    global _helper, _helper_owner
    for attempt in (0, 1):  # a helper that died (killed from outside) is started again once
        if _helper is None or _helper_owner != os.getpid() or _helper.poll() is not None:
            _helper, _helper_owner = _start_helper(), os.getpid()
        try:
            assert _helper.stdin is not None and _helper.stdout is not None  # Popen(stdin=PIPE, stdout=PIPE)
            _helper.stdin.write(json.dumps(request) + "\n")
            _helper.stdin.flush()
            reply = _helper.stdout.readline()
        except (BrokenPipeError, OSError):
            reply = ""
        if reply:
            return cast(Dict[str, Any], json.loads(reply))
        _helper = None
    raise OSError(f"{request['path']}: the process that validates files in a child did not answer; "
                  "trusted=True reads the file in-process")


def validate_in_child(kind: str, path: Union[str, "os.PathLike[str]"], timeout: float) -> None:
    """Reads `path` with the reader `kind` ("gains" or "basis") in a child process. Returns when the
    child read it whole without an error; a ValueError when it crashed, hung or met an error (its
    message: the in-process read is not tried)."""
    timeout = float(timeout)
    if not timeout > 0:
        raise ValueError(f"timeout: expected a positive number of seconds, got {timeout}")
    with _lock:
        reply = _ask({"kind": kind, "path": str(path), "cwd": os.getcwd(), "timeout": timeout})
    if reply["signal"]:
        raise ValueError(f"crashed while reading {path}:{reply['object']} (signal {reply['signal']} in the child process "
                         "that validates it): a damaged or crafted HDF5 file")
    if reply["hung"]:
        raise ValueError(f"hung while reading {path}:{reply['object']} (no progress for {timeout:g} s in the child "
                         "process that validates it; stopped; timeout= waits longer): a damaged or crafted HDF5 file")
    if reply["result"] is None:
        raise ValueError(f"{path}:{reply['object']}: the child process that validates it ended without a result "
                         f"(exit {reply['exit']}): a damaged or crafted HDF5 file?")
    if reply["result"]:
        # The file is refused without being opened here: a file HDF5 failed on may also be one whose
        # damage crashes this process (HDF5's failures on it depend on what its heap holds).
        raise ValueError(reply["result"])


class Reading:
    """What an in-process read is on (the object it touches), to name it when h5py fails."""

    def __init__(self, path: Union[str, "os.PathLike[str]"], trace: Optional[Callable[[str], None]] = None) -> None:
        self.path, self.object, self._trace = str(path), "/", trace

    def __call__(self, name: str) -> None:
        self.object = name
        if self._trace is not None:
            self._trace(name)


# h5py's errors on a damaged file: OSError (errno None) for HDF5's, RuntimeError, KeyError, and
# TypeError / IndexError / UnicodeError / struct errors from values of an unexpected type.
_H5PY_ERRORS = (OSError, RuntimeError, KeyError, TypeError, IndexError, UnicodeError, AttributeError, OverflowError,
                MemoryError)


def read_converting(kind: str, reader: Callable[[str, Reading], T], path: Union[str, "os.PathLike[str]"],
                    trace: Optional[Callable[[str], None]] = None) -> T:
    """reader(path, trace), h5py's errors turned into a ValueError naming the file and object (a
    missing or unreadable file stays the OSError it is)."""
    path = str(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{path}: no such file")
    if os.path.isdir(path):
        raise IsADirectoryError(f"{path}: is a folder; expected a file")
    with open(path, "rb"):  # permissions: the OSError of open(), not h5py's
        pass
    reading = Reading(path, trace)
    try:
        return reader(path, reading)
    except ValueError:
        raise
    except _H5PY_ERRORS as error:
        text = " ".join(str(error).split()) or type(error).__name__
        raise ValueError(f"{path}: {reading.object}: cannot be read ({text[:300]}): not a readable {kind} file") from None


def read_file(kind: str, reader: Callable[[str, Reading], T], path: Union[str, "os.PathLike[str]"], *, trusted: bool,
              timeout: float) -> T:
    """read_converting in-process, after a read in a child (validate_in_child) unless trusted."""
    path = str(path)
    if not trusted and os.path.isfile(path):
        validate_in_child(kind, path, timeout)
    return read_converting(kind, reader, path)
