"""How the package installs: `cmake --install build --prefix P` puts the CLI in P/bin and the package
(the .py modules and, where built, the extension) in P/WAM_PYTHON_INSTALL_DIR/wamsep; Python imports it
from there alone and captures a dump the installed CLI validates. `pip install --no-build-isolation
--no-deps` of python/ installs the pure-Python part."""
import os
import shutil
import subprocess
import sys
import unittest
from pathlib import Path

from wamsep_testing import SOURCE, WORK

BUILD = Path(os.environ["WAM_BUILD_DIR"])
CMAKE = os.environ.get("WAM_CMAKE", "cmake")
SITE = os.environ["WAM_PYTHON_INSTALL_DIR"]
EXTENSION = os.environ.get("WAM_EXTENSION") == "1"

CAPTURE = """
import sys
from pathlib import Path
import numpy as np
import wamsep
dump = sys.argv[1]
assert Path(wamsep.__file__).is_relative_to(sys.argv[2]), wamsep.__file__
print("extension", wamsep.extension_available())
try:
    import torch
except ImportError:
    torch = None
if torch is None:  # the writer alone
    with wamsep.DumpWriter(dump, model="m", module="action", layers=[0, 1], timesteps=[1.0, 0.0]) as w:
        for side in ("pos", "neg"):
            w.append("p", "task_0", side, np.random.default_rng(side == "neg").normal(size=(6, 2, 2, 8)) + (side == "neg"))
    print("captured without torch")
else:
    blocks = torch.nn.ModuleList(torch.nn.Linear(8, 8) for _ in range(2))
    with wamsep.DumpWriter(dump, model="m", module="action", layers=[0, 1], timesteps=[1.0, 0.0]) as w, \\
         wamsep.Recorder(blocks, w) as recorder:
        for side in ("pos", "neg"):
            x = torch.randn(6, 5, 8) + (side == "neg")
            with recorder.sample(side, "task_0", "p"):
                for t in recorder.steps([1.0, 0.0]):
                    h = x * (1 + t)
                    for block in blocks:
                        h = block(h)
    print("captured with torch")
if wamsep.extension_available():
    print("rows", len(wamsep.sweep(dump, permutations=0)["rows"]["hinge_loss"]))
"""


def run(cmd, **kwargs):
    result = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    if result.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, cmd))}: exit {result.returncode}\n{result.stdout}\n{result.stderr}")
    return result


def clean_env(pythonpath):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(pythonpath)
    return env


class Install(unittest.TestCase):
    def test_cmake_install(self):
        prefix = WORK / "prefix"
        shutil.rmtree(prefix, ignore_errors=True)
        run([CMAKE, "--install", str(BUILD), "--prefix", str(prefix)])
        site = prefix / SITE
        cli = prefix / "bin" / "wam-separability"
        self.assertTrue(cli.is_file())
        installed = sorted(p.name for p in (site / "wamsep").iterdir())
        self.assertIn("__init__.py", installed)
        self.assertIn("dump_writer.py", installed)
        self.assertEqual(any(name.startswith("_core.") and name.endswith(".so") for name in installed), EXTENSION)
        dump = WORK / "installed.h5"
        out = run([sys.executable, "-c", CAPTURE, str(dump), str(site)], env=clean_env(site), cwd=WORK).stdout
        print(out)
        self.assertIn(f"extension {EXTENSION}", out)
        if EXTENSION:
            self.assertIn("rows 4", out)
        self.assertIn("valid: 1 file", run([str(cli), "inspect", str(dump)]).stdout)

    def test_pip_install_of_the_pure_python_part(self):
        if subprocess.run([sys.executable, "-m", "pip", "--version"], capture_output=True).returncode != 0:
            print("pip route SKIPPED: python3 -m pip is not available (Debian's python3-pip)")
            return
        source, target = WORK / "pip-source", WORK / "pip-site"
        shutil.rmtree(source, ignore_errors=True)
        shutil.rmtree(target, ignore_errors=True)
        shutil.copytree(SOURCE / "python", source, ignore=shutil.ignore_patterns("tests", "*.cpp", "*.hpp", "*.cmake",
                                                                                  "CMakeLists.txt", "__pycache__", "build"))
        run([sys.executable, "-m", "pip", "install", "--no-build-isolation", "--no-deps", "--no-index", "--quiet",
             "--target", str(target), str(source)], env=clean_env(""))
        dump = WORK / "pip.h5"
        out = run([sys.executable, "-c", CAPTURE, str(dump), str(target)], env=clean_env(target), cwd=WORK).stdout
        self.assertIn("extension False", out)
        self.assertTrue(dump.is_file())


if __name__ == "__main__":
    unittest.main(verbosity=2)
