"""Gives the tasks of a 4-task synth dump names with spaces (FORMAT.md: task names are free) and
writes a measured-outcomes table for every pair of them (tests/test_analyze.cpp).

usage: named_dump.py DUMP OUTCOMES.csv [BROKEN_NOTEBOOK_DIR NOTEBOOK_DIR]
With the last two: copies the notebooks of NOTEBOOK_DIR into BROKEN_NOTEBOOK_DIR, pairwise.ipynb
with a cell that raises, for the test of a failing notebook.
"""
import csv
import json
import shutil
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
    for notebook in notebooks.glob("*.ipynb"):
        shutil.copy(notebook, broken / notebook.name)
    path = broken / "pairwise.ipynb"
    document = json.loads(path.read_text())
    document["cells"].insert(2, {"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [],
                                 "source": ["raise RuntimeError('a planted failure')"]})
    path.write_text(json.dumps(document))
