"""The package wamsep: `import wamsep` needs neither torch nor h5py (the pure-Python parts load on
first use), its version is the extension's, and without the compiled extension the pure-Python parts
work while each analysis function raises an ImportError that says how to get it."""
import os
import shutil
import subprocess
import sys
import unittest
from pathlib import Path

from wamsep_testing import CLI, WORK

import wamsep

PACKAGE = Path(wamsep.__file__).parent


def python(code, path):
    env = dict(os.environ, PYTHONPATH=str(path))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)


class Package(unittest.TestCase):
    def test_import_is_light_and_the_names_are_there(self):
        result = python("import sys, wamsep; print('torch' in sys.modules, 'h5py' in sys.modules); "
                        "import wamsep.dump_writer; print(sorted(n for n in dir(wamsep) if n[0].isupper()))", PACKAGE.parent)
        self.assertEqual(result.returncode, 0, result.stderr)
        light, names = result.stdout.splitlines()
        self.assertEqual(light, "False False")
        for name in ("Recorder", "DumpWriter", "MemorySink", "Clock", "BasisFile", "Steering", "ActAdd", "Controller",
                     "SubspaceActAdd", "SubspaceFeedback", "InputError"):
            self.assertIn(f"'{name}'", names)
        with self.assertRaisesRegex(AttributeError, "module 'wamsep' has no attribute 'Nothing'"):
            wamsep.Nothing

    def test_version_and_extension(self):
        built = os.environ.get("WAM_EXTENSION") == "1"
        self.assertEqual(wamsep.extension_available(), built)
        self.assertTrue(issubclass(wamsep.InputError, OSError))
        if built:
            from wamsep import _core

            self.assertEqual(wamsep.__version__, _core.__version__)
            self.assertIs(wamsep.separability._compiled, _core.separability)  # behind its Python signature
            self.assertIn("sweep(paths, ...)", wamsep.__doc__)

    def test_without_the_extension(self):
        copy = WORK / "no_extension"
        shutil.rmtree(copy, ignore_errors=True)
        (copy / "wamsep").mkdir(parents=True)
        for source in PACKAGE.glob("*.py"):
            shutil.copy(source, copy / "wamsep" / source.name)
        dump = WORK / "no_extension.h5"
        code = f"""
import numpy as np, wamsep
assert not wamsep.extension_available()
try:
    wamsep.sweep("x.h5")
except ImportError as error:
    print(error)
with wamsep.DumpWriter({str(dump)!r}, model="m", module="action", layers=[0], timesteps=[0.0]) as w:
    for side in ("pos", "neg"):
        w.append("p", "task_0", side, np.ones((3, 1, 1, 4)) * (side == "neg"))
"""
        result = python(code, copy)
        self.assertEqual(result.returncode, 0, result.stderr)
        self.assertRegex(result.stdout, r"^wamsep\.sweep needs the compiled extension wamsep\._core, which is not in .*no_extension/wamsep "
                                        r"\(ImportError: .*\): build it with `cmake -S \. -B build && cmake --build build`")
        self.assertEqual(len(result.stdout.splitlines()), 1)
        self.assertEqual(subprocess.run([CLI, "inspect", str(dump)], capture_output=True).returncode, 0)


if __name__ == "__main__":
    unittest.main(verbosity=2)
