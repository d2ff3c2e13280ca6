"""Gives the tasks of a 4-task synth dump names with spaces (FORMAT.md: task names are free) and
writes a measured-outcomes table for every pair of them (tests/test_analyze.cpp).

usage: named_dump.py DUMP OUTCOMES.csv [BROKEN_DIR NOTEBOOK_DIR]
With the last two: copies NOTEBOOK_DIR's report_figures.py (analyze --figures' drawing code) into
BROKEN_DIR with its pairwise figure replaced by one that raises, for the test of a failing figure.
"""
import csv
import sys
from pathlib import Path

import h5py

NAMES = ["pick up cup", "open drawer", "push button", "stack blocks"]  # synth groups 0,1 and 2,3

dump, outcomes = sys.argv[1:3]
with h5py.File(dump, "r+") as f:
    for perturbation in f["perturbations"].values():
        for i, name in enumerate(NAMES):
            perturbation.move(f"task_{i}", name)
    model = f.attrs["model"]
    model = model.decode() if isinstance(model, bytes) else str(model)
    perturbations = list(f["perturbations"])
with open(outcomes, "w", newline="") as out:
    table = csv.writer(out)
    table.writerow(["model", "perturbation", "source_task", "target_task", "success_unsteered", "success_steered"])
    for perturbation in perturbations:
        for i, source in enumerate(NAMES):
            for j, target in enumerate(NAMES):
                same_group = (i < 2) == (j < 2)
                table.writerow([model, perturbation, source, target, 0.3, 0.3 + (0.5 if same_group else 0.05) + 0.02 * ((7 * i + 3 * j) % 5)])
if len(sys.argv) > 3:
    broken, notebooks = Path(sys.argv[3]), Path(sys.argv[4])
    broken.mkdir(parents=True, exist_ok=True)
    script = (notebooks / "report_figures.py").read_text()
    planted = ("def planted_failure(*args, **kwargs):\n    raise RuntimeError('a planted failure')\n\n\n"
               "pairwise_figure = planted_failure\n\n\n")
    main = 'if __name__ == "__main__":'
    assert main in script, "report_figures.py has no main block"
    (broken / "report_figures.py").write_text(script.replace(main, planted + main))
