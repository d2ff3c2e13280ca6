"""The analysis functions of the compiled extension wamsep._core with their signatures spelled out:
named, typed, with the library's defaults, so that `inspect.signature`, `help` and a type checker
see them (a pybind11 function has no signature Python can read, and takes the metric options as
**kwargs). Each forwards its arguments to the compiled function unchanged: the numbers, the checks
and the error messages are the extension's (README.md, "Python binding"). The defaults are the
library's; CTest `python_api` compares them with the compiled docstrings.
"""
from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _extension

PathLike = Union[str, "os.PathLike[str]"]
Paths = Union[PathLike, Sequence[PathLike]]
Names = Union[None, str, Sequence[str]]
Numbers = Union[None, float, Sequence[float]]
Integers = Union[None, int, Sequence[int]]
ArrayLike = Any  # a numpy array, or anything numpy.asarray takes

# The metric options' defaults (the CLI's separability options; python/options.cpp).
COMPONENTS, CENTER, SCALE, C_DEFAULT, SVM_TOLERANCE, MAX_ITERATIONS = 3, False, "rms", 10.0, 1e-07, 200000
PERMUTATIONS, CV, SEED, SAVE_NULL, ALPHA = 100, 0, 20260101, False, 0.05
# The basis options' defaults (analysis::BasisOptions).
K, OVERSAMPLING, POWER_ITERATIONS, BASIS_SEED, MEMORY = 64, 10, -1, 20260101, 536870912


def _core(name: str) -> Any:
    functions: Dict[str, Any] = _extension.functions
    return functions[name]


def separability(pos: ArrayLike, neg: ArrayLike, pairs: Optional[ArrayLike] = None, *,
                 names: Optional[Sequence[str]] = None, components: int = COMPONENTS, center: bool = CENTER,
                 scale: str = SCALE, C: float = C_DEFAULT, svm_tolerance: float = SVM_TOLERANCE,
                 max_iterations: int = MAX_ITERATIONS, permutations: int = PERMUTATIONS, cv: int = CV,
                 seed: int = SEED, save_null: bool = SAVE_NULL, alpha: float = ALPHA) -> Dict[str, Any]:
    """The separability metric of one task at one (layer, timestep) (README.md, "The separability metric").

    Args:
        pos: (N+, D) float16 or float32 activations of the clean side.
        neg: (N-, D) of the perturbed side.
        pairs: optional (P, 2) integer array of (pos index, neg index); default: the CLI's pairing
            rule (by index if N+ = N-, else cyclic).
        names: optional (model, perturbation, task) seeding the permutations and folds as a sweep does.
        components: principal directions k, 1 to 16.
        center: subtract the mean contrastive direction first (textbook PCA).
        scale: scaling of the projected points: "rms", "standardize" or "none".
        C: SVM regularisation constant.
        svm_tolerance: relative duality gap at which the SVM stops, in (0, 0.1].
        max_iterations: SVM iteration limit.
        permutations: relabelled copies for the chance level and p-values (0: none).
        cv: F-fold held-out loss over pairs (0: none).
        seed: seed of the permutations and the CV folds.
        save_null: also return every permutation's labels and the folds.
        alpha: significance level of beats_chance.

    Returns:
        Every column of a CLI separability row and the arrays behind it (points, labels, null_hinge, ...).

    Raises:
        ValueError: arrays of the wrong shape or not finite, an option out of range.

    Example:
        >>> import numpy as np, wamsep
        >>> rng = np.random.default_rng(0)
        >>> pos = rng.normal(size=(12, 64)).astype(np.float32)
        >>> neg = pos + rng.normal(size=(12, 64)).astype(np.float32) + 0.5  # pairs: pos[i], neg[i]
        >>> row = wamsep.separability(pos, neg, permutations=20)
        >>> row["points"].shape, round(row["hinge_loss"], 3), round(row["null_hinge_median"], 3), row["beats_chance"]
        ((24, 3), 0.05, 0.74, 1)
    """
    return _core("separability")(pos, neg, pairs, names=names, components=components, center=center, scale=scale, C=C,
                                 svm_tolerance=svm_tolerance, max_iterations=max_iterations, permutations=permutations,
                                 cv=cv, seed=seed, save_null=save_null, alpha=alpha)


def sweep(paths: Paths, *, perturbations: Names = None, tasks: Names = None, layers: Integers = None,
          timesteps: Numbers = None, threads: int = 1, drop_nonfinite: bool = False, components: int = COMPONENTS,
          center: bool = CENTER, scale: str = SCALE, C: float = C_DEFAULT, svm_tolerance: float = SVM_TOLERANCE,
          max_iterations: int = MAX_ITERATIONS, permutations: int = PERMUTATIONS, cv: int = CV, seed: int = SEED,
          save_null: bool = SAVE_NULL, alpha: float = ALPHA) -> Dict[str, Any]:
    """`wam-separability separability`: the metric per task x layer x timestep of the dumps.

    Args:
        paths: a dump or a sequence of dumps (opened in this process, as the CLI's --trusted).
        perturbations: a name or names (default: all); so is tasks.
        tasks: task names.
        layers: real layer indices (default: all stored).
        timesteps: timestep values (default: all stored).
        threads: worker threads (results identical for any number).
        drop_nonfinite: leave out every sample holding a NaN or Inf in a selected slab.
        components: as separability(); so are the other metric options.
        center: see separability().
        scale: see separability().
        C: see separability().
        svm_tolerance: see separability().
        max_iterations: see separability().
        permutations: see separability().
        cv: see separability().
        seed: see separability().
        save_null: see separability().
        alpha: see separability().

    Returns:
        'rows' (OUT.csv's columns as arrays), 'summary', the arrays of OUT.h5, 'warnings', 'dropped_samples'.

    Raises:
        wamsep.InputError: a bad or unreadable dump (the CLI's exit 1), named by file and object.
        ValueError: an option out of range.

    Example:
        >>> import wamsep
        >>> result = wamsep.sweep("noise.h5", tasks="task_0", layers=[1, 3], permutations=0)  # a TinyDiT dump
        >>> result["rows"]["layer"], result["rows"]["hinge_loss"].round(3)[:3]  # 2 layers x 5 timesteps
        (array([1, 1, 1, 1, 1, 3, 3, 3, 3, 3]), array([0.465, 0.259, 0.322]))
    """
    return _core("sweep")(paths, perturbations=perturbations, tasks=tasks, layers=layers, timesteps=timesteps,
                          threads=threads, drop_nonfinite=drop_nonfinite, components=components, center=center,
                          scale=scale, C=C, svm_tolerance=svm_tolerance, max_iterations=max_iterations,
                          permutations=permutations, cv=cv, seed=seed, save_null=save_null, alpha=alpha)


def pairwise(paths: Paths, *, perturbations: Names = None, tasks: Names = None, layers: Integers = None,
             timesteps: Numbers = None, threads: int = 1, drop_nonfinite: bool = False, components: int = COMPONENTS,
             center: bool = CENTER, scale: str = SCALE, C: float = C_DEFAULT, svm_tolerance: float = SVM_TOLERANCE,
             max_iterations: int = MAX_ITERATIONS, permutations: int = PERMUTATIONS, cv: int = CV, seed: int = SEED,
             save_null: bool = SAVE_NULL, alpha: float = ALPHA) -> Dict[str, Any]:
    """`wam-separability pairwise`: the metric on every task alone and every pair of tasks pooled.

    Args:
        paths: as sweep(); so are the selections, threads, drop_nonfinite and the metric options.
        perturbations: see sweep().
        tasks: see sweep().
        layers: see sweep().
        timesteps: see sweep().
        threads: see sweep().
        drop_nonfinite: see sweep().
        components: see separability().
        center: see separability().
        scale: see separability().
        C: see separability().
        svm_tolerance: see separability().
        max_iterations: see separability().
        permutations: see separability().
        cv: see separability().
        seed: see separability().
        save_null: see separability().
        alpha: see separability().

    Returns:
        'rows', 'matrices' (one dict per (model, perturbation)), 'warnings', 'dropped_samples'.

    Raises:
        wamsep.InputError: a bad or unreadable dump, named by file and object.

    Example:
        >>> import wamsep
        >>> result = wamsep.pairwise("noise.h5", layers=[3], timesteps=[999], permutations=0)  # 2 tasks
        >>> list(zip(result["rows"]["task_a"], result["rows"]["task_b"]))  # each task alone, then the pair pooled
        [('task_0', 'task_0'), ('task_1', 'task_1'), ('task_0', 'task_1')]
        >>> result["rows"]["hinge_loss"].round(3)
        array([0.406, 0.659, 0.873])
    """
    return _core("pairwise")(paths, perturbations=perturbations, tasks=tasks, layers=layers, timesteps=timesteps,
                             threads=threads, drop_nonfinite=drop_nonfinite, components=components, center=center,
                             scale=scale, C=C, svm_tolerance=svm_tolerance, max_iterations=max_iterations,
                             permutations=permutations, cv=cv, seed=seed, save_null=save_null, alpha=alpha)


def basis(rows: Optional[ArrayLike] = None, *, pos: Optional[ArrayLike] = None, neg: Optional[ArrayLike] = None,
          pairs: Optional[ArrayLike] = None, k: int = K, oversampling: int = OVERSAMPLING,
          power_iterations: int = POWER_ITERATIONS, seed: int = BASIS_SEED, threads: int = 1,
          memory: int = MEMORY) -> Dict[str, Any]:
    """One rank-k steering subspace basis (README.md, "basis") by the library's randomized SVD.

    Args:
        rows: the contrast rows d (n, D), or None and pos / neg.
        pos: (N+, D) clean activations: d = pos[i] - neg[j] for each pair.
        neg: (N-, D) perturbed activations.
        pairs: as separability()'s.
        k: the rank.
        oversampling: extra random directions of the SVD.
        power_iterations: power iterations (-1: the library's choice).
        seed: the SVD's seed.
        threads: worker threads.
        memory: bytes per row block (the CLI's --memory; same blocks, same basis).

    Returns:
        V (D, k) float64, singular_values, ez, vz, ez_norm, actadd, n_rows, rank, ...

    Raises:
        ValueError: arrays of the wrong shape or not finite, k out of range.

    Example:
        >>> import numpy as np, wamsep
        >>> rng = np.random.default_rng(0)
        >>> clean = rng.normal(size=(40, 32)).astype(np.float32)  # float16 / float32, as a dump holds
        >>> b = wamsep.basis(pos=clean, neg=clean + rng.normal(size=(40, 32)).astype(np.float32) + 1, k=8)
        >>> b["V"].shape, bool(np.allclose(b["V"].T @ b["V"], np.eye(8)))  # orthonormal columns
        ((32, 8), True)
    """
    return _core("basis")(rows, pos=pos, neg=neg, pairs=pairs, k=k, oversampling=oversampling,
                          power_iterations=power_iterations, seed=seed, threads=threads, memory=memory)


def basis_sweep(paths: Paths, *, perturbations: Names = None, tasks: Names = None, layers: Integers = None,
                timesteps: Numbers = None, layer_groups: Optional[Sequence[Sequence[int]]] = None,
                pool_tasks: bool = False, k: int = K, oversampling: int = OVERSAMPLING,
                power_iterations: int = POWER_ITERATIONS, seed: int = BASIS_SEED, threads: int = 1,
                memory: int = MEMORY) -> List[Dict[str, Any]]:
    """`wam-separability basis`: one basis per task (or pool_tasks) x layer (or group) x timestep.

    Args:
        paths: as sweep(); so are the selections.
        perturbations: see sweep().
        tasks: see sweep().
        layers: see sweep().
        timesteps: see sweep().
        layer_groups: groups of layers pooled into one basis, e.g. [range(0, 10), range(10, 20)].
        pool_tasks: one basis over all the selected tasks.
        k: as basis(); so are oversampling, power_iterations, seed, threads and memory.
        oversampling: see basis().
        power_iterations: see basis().
        seed: see basis().
        threads: see basis().
        memory: see basis().

    Returns:
        One dict per basis, basis()'s plus model, perturbation, task, layer_group, layers and timestep.

    Raises:
        wamsep.InputError: a bad or unreadable dump, named by file and object.

    Example:
        >>> import wamsep
        >>> bases = wamsep.basis_sweep("noise.h5", tasks="task_0", layers=[3], k=4)  # a TinyDiT dump
        >>> [(b["layer_group"], b["timestep"], b["V"].shape) for b in bases][:2]  # one per timestep
        [('3', 999.0, (32, 4)), ('3', 749.0, (32, 4))]
    """
    return _core("basis_sweep")(paths, perturbations=perturbations, tasks=tasks, layers=layers, timesteps=timesteps,
                                layer_groups=layer_groups, pool_tasks=pool_tasks, k=k, oversampling=oversampling,
                                power_iterations=power_iterations, seed=seed, threads=threads, memory=memory)


def benjamini_hochberg(p: ArrayLike) -> np.ndarray:
    """Benjamini-Hochberg q-values of p-values in [0, 1] (ValueError for NaN or outside), in their order.

    Args:
        p: a sequence of p-values.

    Returns:
        The q-values, float64.

    Raises:
        ValueError: a p-value that is NaN or outside [0, 1].

    Example:
        >>> import wamsep
        >>> wamsep.benjamini_hochberg([0.01, 0.04, 0.03, 0.5])
        array([0.04      , 0.05333333, 0.05333333, 0.5       ])
    """
    return _core("benjamini_hochberg")(p)


_functions: Dict[str, Any] = _extension.functions
for _function in (separability, sweep, pairwise, basis, basis_sweep, benjamini_hochberg):
    _compiled = _functions[_function.__name__]
    setattr(_function, "_compiled", _compiled)
    if _extension.available() and _compiled.__doc__:
        _function.__doc__ = f"{_function.__doc__}\n\n    The compiled function (wamsep._core.{_function.__name__}):\n\n" + \
            "\n".join("    " + line for line in _compiled.__doc__.splitlines())
del _function, _compiled, _functions
