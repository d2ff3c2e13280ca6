"""docs/python.md's "Before deploying a steer" section runs as written (its python block, in a scratch
folder), and what it prints agrees with the output the page shows (each number within 0.01: the page is
not left behind by a change of the code), with the relations the page draws from it: on the random-weight
DiT the camera steer reaches little of the action error, and the gate cuts its clean change to a few
percent of the ungated one."""
import re
import unittest

from test_readme_pytorch import blocks, run_blocks
from wamsep_testing import SOURCE, WORK

HEADING = "## Before deploying a steer: reach, gating, several layers"
NUMBER = r"(-?[0-9.]+)"
LINE = (rf"^(ActAdd|gated ActAdd): reach {NUMBER} \[{NUMBER}, {NUMBER}\], clean change {NUMBER} \[{NUMBER}, {NUMBER}\] "
        rf"\(32 pairs, mean action error {NUMBER}, 95% bootstrap intervals\)$")


def parse(text):
    return {name: [float(x) for x in values] for name, *values in re.findall(LINE, text, flags=re.M)}


class SteeringChecksDoc(unittest.TestCase):
    def test_the_section_runs_and_prints_what_the_page_shows(self):
        page = (SOURCE / "docs" / "python.md").read_text()
        found = blocks(SOURCE / "docs" / "python.md", HEADING)
        self.assertEqual([language for language, _ in found], ["python"])
        printed = parse(list(run_blocks(self, found, WORK / "steering_checks"))[0])
        start = page.index(HEADING)
        shown = parse(page[start:page.find("\n## ", start + 1) if page.find("\n## ", start + 1) > 0 else len(page)])
        self.assertEqual(sorted(printed), ["ActAdd", "gated ActAdd"])
        self.assertEqual(sorted(shown), sorted(printed))
        for name in printed:
            for ran, doc in zip(printed[name], shown[name]):
                self.assertAlmostEqual(ran, doc, delta=0.01, msg=name)
        ungated, gated = printed["ActAdd"], printed["gated ActAdd"]
        self.assertLess(abs(ungated[0]), 0.2)
        self.assertGreater(ungated[3], 0.5)
        self.assertLess(gated[3], 0.1 * ungated[3])


if __name__ == "__main__":
    unittest.main(verbosity=2)
