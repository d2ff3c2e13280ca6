"""The API explains itself: inspect.signature works on every public callable of wamsep (the names in
__all__, the public methods of its classes, the submodules' public functions), the analysis
functions' defaults equal the compiled extension's (its docstrings, which the C++ writes from the
library's defaults), and the package is marked typed (py.typed)."""
import inspect
import os
import re
import unittest
from pathlib import Path

from wamsep_testing import require_torch

require_torch()
import wamsep  # noqa: E402
from wamsep import analysis, dynamics, episodes, timesteps, trajectory  # noqa: E402

EXTENSION = os.environ.get("WAM_EXTENSION", "1").upper() in ("1", "ON", "TRUE")


def public_callables():
    for name in wamsep.__all__:
        value = getattr(wamsep, name)
        if not callable(value) or isinstance(value, type) and issubclass(value, BaseException):
            continue
        yield f"wamsep.{name}", value
        if isinstance(value, type):
            for attribute, member in vars(value).items():
                if not attribute.startswith("_") and callable(member):
                    yield f"wamsep.{name}.{attribute}", member
    for module in (analysis, dynamics, episodes, timesteps, trajectory):
        for attribute, member in vars(module).items():
            if not attribute.startswith("_") and inspect.isfunction(member) and member.__module__ == module.__name__:
                yield f"{module.__name__}.{attribute}", member


class Api(unittest.TestCase):
    def test_every_public_callable_has_a_signature(self):
        names = []
        for name, value in public_callables():
            with self.subTest(name):
                signature = inspect.signature(value)
                names.append(name)
                self.assertNotIn("**options", str(signature).replace("**kwargs", ""), name)
        self.assertIn("wamsep.separability", names)
        self.assertIn("wamsep.Recorder", names)
        self.assertIn("wamsep.ForwardTimesteps", names)
        parameters = inspect.signature(wamsep.separability).parameters
        self.assertEqual(parameters["permutations"].kind, inspect.Parameter.KEYWORD_ONLY)
        self.assertEqual(parameters["permutations"].annotation, "int")  # postponed annotations: strings
        self.assertEqual(inspect.signature(wamsep.basis).parameters["k"].default, 64)

    def test_the_defaults_are_the_extensions(self):
        if not EXTENSION:
            self.skipTest("built without the extension")
        for name in ("separability", "sweep", "pairwise"):
            doc = getattr(wamsep, name)._compiled.__doc__
            compiled = dict(re.findall(r"^  (\w+)=(\S+)", doc, flags=re.M))
            self.assertEqual(len(compiled), 11, name)
            parameters = inspect.signature(getattr(wamsep, name)).parameters
            for option, value in compiled.items():
                self.assertEqual(repr(parameters[option].default), value, (name, option))
        for name in ("basis", "basis_sweep"):
            first = getattr(wamsep, name)._compiled.__doc__.splitlines()[0]
            compiled = dict(re.findall(r"(\w+): \w+ = ([^,)]+)", first))
            parameters = inspect.signature(getattr(wamsep, name)).parameters
            self.assertEqual(set(compiled) | {"paths"}, set(parameters) | ({"paths"} if name == "basis" else set()), name)
            for option, value in compiled.items():
                self.assertEqual(repr(parameters[option].default), value, (name, option))

    def test_the_package_is_typed(self):
        self.assertTrue((Path(wamsep.__file__).parent / "py.typed").is_file())


if __name__ == "__main__":
    unittest.main(verbosity=2)
