"""README.md's second worked example, "A real client: diffusers' DiT pipeline, captured and steered",
runs as written under torch 2.x (.venv-torch2, run by torch2_runner.py): its one python block, in a
scratch folder, with the package on PYTHONPATH. It prints the captured shape and two checks that
the block computes itself (ActAdd moved block 1 by its vector; block 0 unchanged); this test reads
them and also fails when the block's printed claim differs from what it prints."""
import os
import re
import subprocess
import sys
import unittest
from pathlib import Path

HEADING = "### A real client: diffusers' DiT pipeline, captured and steered"


def section_blocks(text, heading):
    start = text.index(f"\n{heading}\n")
    end = re.compile(r"\n##+ ").search(text, start + len(heading) + 2)  # the next heading (## or ###)
    section = text[start:end.start() if end else len(text)]
    return section, re.findall(r"```(\w+)\n(.*?)```", section, flags=re.S)


class Readme(unittest.TestCase):
    def test_the_diffusers_example_runs_as_written(self):
        section, found = section_blocks((Path(os.environ["WAM_SOURCE_DIR"]) / "README.md").read_text(), HEADING)
        self.assertEqual([language for language, _ in found], ["python"])
        code = found[0][1]
        self.assertIn("pipe(class_labels=", code)  # diffusers' own loop, called as is
        self.assertNotIn("transformer(", code.split("pipe = DiTPipeline")[1])  # no hand-written sampler
        work = Path(os.environ["WAM_TEST_DIR"])
        work.mkdir(parents=True, exist_ok=True)
        result = subprocess.run([sys.executable, "-c", code], cwd=work, capture_output=True, text=True)
        print(result.stdout, result.stderr[-3000:])
        self.assertEqual(result.returncode, 0, result.stderr)
        printed = result.stdout.splitlines()
        self.assertEqual(printed, ["(2, 3, 4, 16)", "block 1 moved by a: True, block 0 unchanged: True"])
        for line in printed:  # the prose after the block quotes what it prints
            self.assertIn(f"`{line}`", section)


if __name__ == "__main__":
    unittest.main(verbosity=2)
