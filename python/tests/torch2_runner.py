"""Runs a test in .venv-torch2 (the torch 2.x environment .ci/setup makes: python/requirements-torch2.txt),
or the mypy check there. Where that environment is missing: skipped (exit 77, one line saying so) only
when WAM_NO_VENV=1 asked .ci/setup not to make it; otherwise a failure that says to run .ci/setup.

    torch2_runner.py mypy                 mypy over python/ (its pyproject.toml's [tool.mypy])
    torch2_runner.py peers                bench/peers_bench.py --require, short: wamsep = nnsight = pyvene
    torch2_runner.py test_torch2_x.py     that test with the environment's python"""
import os
import subprocess
import sys
from pathlib import Path

SOURCE = Path(os.environ["WAM_SOURCE_DIR"])
VENV = Path(os.environ.get("WAM_TORCH2_VENV", SOURCE / ".venv-torch2"))
python = VENV / "bin" / "python"
if not python.exists():
    if os.environ.get("WAM_NO_VENV") == "1":
        print(f"SKIPPED: {VENV} is absent because WAM_NO_VENV=1 (.ci/setup makes it otherwise)", flush=True)
        sys.exit(77)
    print(f"FAILED: {VENV} is missing: run `bash .ci/setup` (it makes the torch 2.x environment; "
          "WAM_NO_VENV=1 skips it and these tests)", flush=True)
    sys.exit(1)
work = Path(os.environ["WAM_TEST_DIR"])
work.mkdir(parents=True, exist_ok=True)
if sys.argv[1] == "mypy":
    command = [str(python), "-m", "mypy", "--cache-dir", str(work / "mypy-cache"), "--config-file",
               str(SOURCE / "python" / "pyproject.toml")]
    sys.exit(subprocess.run(command, cwd=SOURCE / "python").returncode)
if sys.argv[1] == "peers":  # bench/peers_bench.py's check: the three captures agree (a short run)
    bench = SOURCE / "bench" / "peers_bench.py"
    sys.exit(subprocess.run([str(python), str(bench), "--require", "--repeats", "3", "--batch", "4"]).returncode)
sys.exit(subprocess.run([str(python), str(Path(__file__).parent / sys.argv[1]), *sys.argv[2:]]).returncode)
