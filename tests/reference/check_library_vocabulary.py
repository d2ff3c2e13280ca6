"""The library speaks its own terms: no string literal in include/, io/, pca/, svm/ or analysis/ names a
command-line option (issue 14). Errors name the library's parameter (io/error.hpp, Parameter) and
cli/parameter_flags.cpp maps it to the option; the CLI adds an option as context where it needs one.

A literal is refused when it starts with an option ("--tasks: ...", "-C: ...") or holds a long
option anywhere ("(use --cv 0)"). ALLOWED lists the exceptions, each with its reason.

usage: check_library_vocabulary.py SOURCE_DIR
"""
import pathlib
import re
import sys

LAYERS = ("include", "io", "pca", "svm", "analysis")  # include/: the public headers, once they exist

# (file, literal) -> why the literal may name an option.
ALLOWED = {
    ("io/layout_advice.cpp", "h5repack --low=2 --high=2 {} {} {}"): "h5repack's options, in the command it advises",
    ("io/layout_advice.cpp", "-l "): "h5repack's options, in the command it advises",
    ("io/layout_advice.cpp", "-f NONE -f FLET"): "h5repack's options, in the command it advises",
    ("analysis/steerability.cpp", "no p-value (run with --permutations > 0, or give p_value in --cases)"):
        "a result (predict's reason column), not an error; rewording it changes predict's outputs",
    ("analysis/controller_verdicts.cpp",
     "pooled contrasts' energy): `wam-separability basis DUMP --perturbations {} --tasks {} --layers {} -k {}`, "):
        "advice: the basis command the report tells the user to run, as io/layout_advice.cpp's h5repack command",
    ("analysis/pairwise_tables.cpp", "the summary hinge_loss is (predict --cases groups by it)"):
        "a column's description in pairwise's outputs, not an error; rewording it changes those outputs",
}

STARTS_WITH_OPTION = re.compile(r"^(--[A-Za-z]|-[A-Za-z](?:$|[:\s]))")
HOLDS_LONG_OPTION = re.compile(r"(?:^|[\s(\"'])--[a-z]")


def literals(text):
    """(line, literal) for every ordinary string literal, skipping comments and char literals."""
    i, line, n = 0, 1, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif text.startswith("//", i):
            i = text.find("\n", i)
            i = n if i < 0 else i
        elif text.startswith("/*", i):
            end = text.find("*/", i + 2)
            end = n if end < 0 else end + 2
            line += text.count("\n", i, end)
            i = end
        elif c == "'":
            j = i + 1
            while j < n and text[j] != "'":
                j += 2 if text[j] == "\\" else 1
            i = j + 1
        elif c == '"':
            j, start = i + 1, line
            chars = []
            while j < n and text[j] != '"':
                if text[j] == "\\":
                    chars.append(text[j:j + 2])
                    j += 2
                else:
                    chars.append(text[j])
                    j += 1
            yield start, "".join(chars)
            i = j + 1
        else:
            i += 1


def main():
    root = pathlib.Path(sys.argv[1])
    problems, used = [], set()
    for layer in LAYERS:
        for path in sorted((root / layer).rglob("*")):
            if path.suffix not in (".cpp", ".hpp", ".h"):
                continue
            relative = path.relative_to(root).as_posix()
            for line, literal in literals(path.read_text(encoding="utf-8")):
                if not (STARTS_WITH_OPTION.search(literal) or HOLDS_LONG_OPTION.search(literal)):
                    continue
                if (relative, literal) in ALLOWED:
                    used.add((relative, literal))
                    continue
                problems.append(f"{relative}:{line}: \"{literal}\" names a command-line option")
    for key in sorted(set(ALLOWED) - used):
        problems.append(f"{key[0]}: the allowed literal \"{key[1]}\" is gone; remove it from ALLOWED")
    for problem in problems:
        print(problem)
    if problems:
        print(f"{len(problems)} problem(s): the library names its own parameters (io/error.hpp); cli/ maps them to options")
        return 1
    print("no literal in " + ", ".join(LAYERS) + " names a command-line option")
    return 0


if __name__ == "__main__":
    sys.exit(main())
