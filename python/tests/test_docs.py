"""The manual holds together: README.md is a front door (at most 250 lines, short table rows, the test
command that .ci/run runs, word for word), and every relative link of README.md, docs/*.md,
notebooks/README.md and data/FORMAT.md names a file of the tree and, after a '#', a heading of it
(GitHub's anchors: lower case, punctuation dropped, spaces to '-')."""
import re
import unittest

from wamsep_testing import SOURCE

PAGES = [SOURCE / "README.md", SOURCE / "notebooks" / "README.md", SOURCE / "data" / "FORMAT.md",
         *sorted((SOURCE / "docs").glob("*.md"))]


def prose(text):
    """The text without its fenced code blocks (a '#' line there is a comment, a link is code)."""
    return re.sub(r"^```.*?^```", "", text, flags=re.S | re.M)


def anchors(path):
    found = set()
    for heading in re.findall(r"^#{1,6} (.+)$", prose(path.read_text()), flags=re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        found.add(slug)
    return found


class Docs(unittest.TestCase):
    def test_readme_is_a_front_door(self):
        text = (SOURCE / "README.md").read_text()
        self.assertLessEqual(len(text.splitlines()), 250)
        long_rows = [line[:60] for line in text.splitlines() if line.startswith("|") and len(line) > 250]
        self.assertEqual(long_rows, [])
        ci = (SOURCE / ".ci" / "run").read_text().strip().splitlines()[-1]
        self.assertTrue(ci.startswith("bash .ci/setup && "), ci)
        self.assertIn(f"\n{ci}\n", text)  # the README's test command is exactly what CI runs

    def test_relative_links_resolve(self):
        checked = 0
        for page in PAGES:
            for target in re.findall(r"\]\(([^)\s]+)\)", prose(page.read_text())):
                if re.match(r"[a-z]+:", target):
                    continue  # https:, mailto:
                path, _, anchor = target.partition("#")
                file = (page.parent / path).resolve() if path else page
                with self.subTest(page=page.name, link=target):
                    self.assertTrue(file.exists(), f"{page}: {target}: no such file")
                    if anchor and file.suffix == ".md":
                        self.assertIn(anchor, anchors(file), f"{page}: {target}: no such heading")
                checked += 1
        self.assertGreater(checked, 50)


if __name__ == "__main__":
    unittest.main(verbosity=2)
