"""docs/python.md's "From PyTorch" section (moved there from README.md) runs as written: its code blocks, in order, in a scratch folder
(python blocks with this python and the package on PYTHONPATH, sh blocks with bash, build/cli/ there
holding the CLI); and so does FORMAT.md's wamsep example."""
import os
import re
import subprocess
import sys
import unittest

from wamsep_testing import CLI, SOURCE, WORK, require_torch

require_torch()


def blocks(path, heading):
    text = path.read_text()
    start = text.index(f"\n{heading}\n")
    end = text.find("\n## ", start + len(heading) + 2)
    section = text[start:end if end >= 0 else len(text)]
    return re.findall(r"```(python|sh)\n(.*?)```", section, flags=re.S)


def run_blocks(test, found, folder):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "build" / "cli").mkdir(parents=True, exist_ok=True)
    link = folder / "build" / "cli" / "wam-separability"
    if not link.exists():
        link.symlink_to(CLI)
    for number, (language, code) in enumerate(found):
        command = [sys.executable, "-c", code] if language == "python" else ["bash", "-euo", "pipefail", "-c", code]
        result = subprocess.run(command, cwd=folder, capture_output=True, text=True, env=dict(os.environ))
        print(f"--- block {number} ({language}): exit {result.returncode}\n{result.stdout[-1500:]}{result.stderr[-1500:]}")
        test.assertEqual(result.returncode, 0, f"block {number}:\n{code}\n{result.stderr}")
        yield result.stdout


class Readme(unittest.TestCase):
    def test_from_pytorch_runs_as_written(self):
        found = blocks(SOURCE / "docs" / "python.md", "## From PyTorch")
        self.assertEqual([language for language, _ in found], ["python", "sh", "python", "sh", "python", "sh", "python"])
        outputs = list(run_blocks(self, found, WORK / "readme"))
        self.assertIn("valid: 1 file", outputs[1])
        self.assertIn("(32, 8)", outputs[2])
        steered = re.search(r"steered \[([^\]]*)\]", outputs[2]).group(1).split()
        perturbed = re.search(r"perturbed \[([^\]]*)\]", outputs[2]).group(1).split()
        self.assertEqual(float(steered[0]), 0.0)   # the first step: exactly onto the clean mean (to 3 decimals)
        self.assertGreater(float(perturbed[0]), 0.1)
        # WA-LQR: basis -> Jacobians -> lqr -> steering; its tracking error at the last block is below
        # half the unsteered one, and below ActAdd's.
        self.assertTrue((WORK / "readme" / "gains.h5").is_file())
        error = {name: float(value) for name, value in re.findall(r"^(\S+): \|alpha\| at block 5 ([0-9.]+)$", outputs[6], flags=re.M)}
        self.assertEqual(sorted(error), ["ActAdd", "WA-LQR", "unsteered"])
        self.assertLess(error["WA-LQR"], 0.5 * error["unsteered"])
        self.assertLess(error["WA-LQR"], error["ActAdd"])

    def test_samplers_you_do_not_edit_runs_as_written(self):
        found = blocks(SOURCE / "docs" / "python.md", "## Samplers you do not edit, guidance and episodes")
        self.assertEqual([language for language, _ in found], ["python", "python"])
        outputs = list(run_blocks(self, found, WORK / "samplers"))
        self.assertIn("(4, 6, 5, 32)", outputs[0])
        self.assertIn("[999.0, 749.0, 500.0, 250.0, 0.0] (4, 2, 3, 3)", outputs[1])

    def test_format_md_example_runs_as_written(self):
        found = [(language, code) for language, code in blocks(SOURCE / "data" / "FORMAT.md", "## Writing a dump from a PyTorch hook")
                 if "wamsep" in code]
        self.assertEqual(len(found), 1)
        list(run_blocks(self, found, WORK / "format_md"))
        self.assertTrue((WORK / "format_md" / "capture.h5").is_file())


if __name__ == "__main__":
    unittest.main(verbosity=2)
