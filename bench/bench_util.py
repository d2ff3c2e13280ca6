"""What the bench scripts share: timing a child process with its peak RSS, the paper-scale dump, and the peers'
environment."""
import os
import subprocess
import sys
import tempfile
import time


def run(cmd, env=None):
    """Runs cmd, returns (seconds, peak RSS in MiB of that child, stdout); exits on failure."""
    seconds, _, rss, out = run_usage(cmd, env)
    return seconds, rss, out


def run_usage(cmd, env=None):
    """Runs cmd, returns (wall seconds, CPU seconds (user + system), peak RSS in MiB of that child,
    stdout); exits on failure. The output goes to temporary files, not pipes, so that a chatty child
    cannot fill a pipe and block while this waits for its rusage."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        child = subprocess.Popen(cmd, stdout=out, stderr=err, env=env, text=True)
        _, status, usage = os.wait4(child.pid, 0)
        seconds = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        if os.waitstatus_to_exitcode(status) != 0:
            sys.exit(f"failed: {' '.join(cmd)}\n{err.read()}")
        return seconds, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0, out.read()


def settle_page_cache(path):
    """Drops the file from the page cache and reads it back sequentially, so that every run finds
    it cached the same way. How the cache holds a file changes the time to read it a lot: on the
    development machine a dump just written by `synth` read at 6 GB/s and the same dump after a
    sequential re-read (larger page-cache folios) at 15 GB/s. Returns the seconds of that read."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)  # dirty pages are not dropped
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
        start = time.perf_counter()
        while os.read(fd, 16 << 20):
            pass
        return time.perf_counter() - start
    finally:
        os.close(fd)


PAPER_DUMP = "/tmp/wam-bench/paper_plain.h5"


def paper_dump(tool, path=PAPER_DUMP):
    """The paper-scale dump (10 tasks x 28 layers x 5 timesteps x 30 pairs, D = 2048, no checksums: the read
    floor of SPEC.md is an uncompressed, unfiltered dump), made once with `tool synth` and kept at path, then
    settled in the page cache (settle_page_cache). Returns (its size in MB, the seconds of the settling read)."""
    if not os.path.exists(path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        print(f"making {path} ...", flush=True)
        run([tool, "synth", "-o", path, "--n-tasks", "10", "--n-layers", "28", "--n-timesteps", "5", "--pairs", "30",
             "--dim", "2048", "--no-checksum"])
    return os.path.getsize(path) / 1e6, settle_page_cache(path)


def best_of(cmd, repeats=3, env=None):
    """run(cmd) repeats times; the fastest (seconds, peak RSS MiB, stdout). These machines are shared and noisy."""
    return min((run(cmd, env) for _ in range(repeats)), key=lambda r: r[0])


def peer_env(openblas_dir=None):
    """The environment for numpy / scikit-learn peers: without the machine's OPENBLAS_CORETYPE /
    OPENBLAS_L2_SIZE presets (their best kernels), and with OpenBLAS from openblas_dir first on
    the library path where the system has only the reference BLAS."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")}
    if openblas_dir:
        env["LD_LIBRARY_PATH"] = os.pathsep.join(filter(None, [openblas_dir, env.get("LD_LIBRARY_PATH")]))
    return env
