"""Do no harm: a controller that applies another controller's correction only to the samples whose
contrast coordinate says "perturbed" (issue 29, item 6).

    actadd = wamsep.ActAdd.from_bases(bases, perturbation="camera", task="task_0", layers=[2])
    gated = wamsep.Gated.from_dump(actadd, "dump.h5", perturbation="camera", task="task_0", layers=[2], fpr=0.05)
    with wamsep.Steering(model.blocks, gated, tokens=model.action_tokens) as steering: ...

The contrast coordinate of a sample at a hooked (layer, timestep) is
    s = (x - mu) . m_hat
with x the sample's pooled activation there (context.pooled: the hooked block's output, before this
hook's corrections, after those of earlier blocks), mu the clean samples' mean and m_hat the unit
mean contrast pointing from clean to perturbed (mean(perturbed) - mean(clean); from a dump: mean(neg)
- mean(pos)). A sample is gated on, per sample and per forward pass (so per denoising step), when
s > threshold; the wrapped controller's correction is then added to it, and nothing to the others.

The threshold, from N clean samples at a stated false-positive rate f (default 0.05): the
ceil((1 - f)(N + 1))-th smallest of their coordinates (the split-conformal quantile). For a new clean
input exchangeable with them, P(s > threshold) <= f, averaged over the draw of the N clean samples
(conditionally on them the rate is Beta(N + 1 - r, r)-distributed with r that rank, mean <= f). It
needs N >= ceil(1/f) - 1 clean samples (19 at f = 0.05); fewer is a ValueError. Samples the gate is
calibrated on should be held out from those it is judged on. The pooling must be the one the dump was
captured with (the same tokens).
"""
import dataclasses
import math
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Tuple, Union

import numpy as np

from .steering import Controller, Correction, Key, SteeringContext, _Keyed


@dataclasses.dataclass(frozen=True)
class Gate:
    """One (layer, timestep)'s test: perturbed when (x - centre) . direction > threshold.

    Example:
        >>> import numpy as np, wamsep
        >>> rng = np.random.default_rng(0)
        >>> clean, perturbed = rng.normal(size=(199, 8)), rng.normal(size=(50, 8)) + 3 * np.eye(8)[0]
        >>> gate = wamsep.Gate.fit(clean, direction=np.eye(8)[0], fpr=0.05)  # the threshold: clean quantile
        >>> int((gate.coordinates(clean) > gate.threshold).sum()), int((gate.coordinates(perturbed) > gate.threshold).sum())
        (9, 45)
    """

    direction: np.ndarray   # [D], unit: from the clean mean toward the perturbed one
    centre: np.ndarray      # [D]: the clean samples' mean
    threshold: float
    fpr: float = float("nan")       # the false-positive rate it was set at (nan: given, not fitted)
    clean_samples: int = 0          # how many clean samples set it

    def coordinates(self, pooled: Any) -> np.ndarray:
        """The contrast coordinate of each row of pooled ([N, D]), as numpy float64."""
        return (np.asarray(pooled, dtype=np.float64) - self.centre) @ self.direction

    @classmethod
    def fit(cls, clean: Any, direction: Any, fpr: float = 0.05) -> "Gate":
        """The gate at false-positive rate fpr from clean samples [N, D] and a direction [D] (any norm)."""
        clean = np.asarray(clean, dtype=np.float64)
        direction = np.asarray(direction, dtype=np.float64).reshape(-1)
        if clean.ndim != 2 or clean.shape[1] != direction.shape[0]:
            raise ValueError(f"clean samples of shape {clean.shape} for a direction of {direction.shape[0]} components: "
                             "expected [N, D]")
        if not (np.isfinite(clean).all() and np.isfinite(direction).all()):
            raise ValueError("clean samples or direction: a value is not finite")
        norm = np.linalg.norm(direction)
        if not norm > 0:
            raise ValueError("direction: the mean contrast is 0 (the clean and perturbed means coincide): no gate")
        if not 0 < fpr < 1:
            raise ValueError(f"fpr: expected a rate in (0, 1), got {fpr}")
        n = clean.shape[0]
        rank = math.ceil((1 - fpr) * (n + 1) - 1e-12)
        if rank > n:
            raise ValueError(f"{n} clean samples cannot set a threshold at false-positive rate {fpr:g}: it needs at "
                             f"least {math.ceil(1 / fpr - 1 - 1e-12)}")
        centre = clean.mean(0)
        unit = direction / norm
        scores = np.sort((clean - centre) @ unit)
        return cls(direction=unit, centre=centre, threshold=float(scores[rank - 1]), fpr=float(fpr), clean_samples=n)


class Gated(Controller):
    """controller's correction, applied only to the samples a gate calls perturbed (module docstring).

    gates: {(layer, timestep): Gate} (timestep None: every step), or {layer: Gate}. Where the wrapped
    controller corrects at a (layer, timestep) without a gate, that is a RuntimeError. record=True
    keeps `log`: per corrected hook call, (timestep, layer, gated on [B] bool, coordinates [B]).
    `applied` counts (samples gated on, samples seen) over all calls since the last reset_counts().

    Args:
        controller: the controller whose correction is gated.
        gates: the Gate of each (layer, timestep), or of each layer.
        record: keep `log`.

    Raises:
        TypeError: the controller has no correction().
        RuntimeError: (while steering) a correction where no gate was set.

    Example:
        >>> import wamsep
        >>> from wamsep.tinydit import TinyDiT, episodes
        >>> model = TinyDiT(seed=0)  # 6 blocks, D = 32, DDIM over 999, 749, 500, 250, 0
        >>> actadd = wamsep.ActAdd.from_bases(wamsep.read_bases("noise_basis.h5"), perturbation="noise",
        ...                                   task="task_0", layers=[3])
        >>> gated = wamsep.Gated.from_dump(actadd, "noise.h5", perturbation="noise", task="task_0", layers=[3], fpr=0.2)
        >>> with wamsep.Steering(model.blocks, gated, tokens=model.action_tokens) as steering:
        ...     for perturbation in (None, "noise"):  # 8 clean, then 8 perturbed samples, 5 steps each
        ...         actions = model.sample(episodes(model, 0, 8, seed=5, perturbation=perturbation),
        ...                                steps=steering.steps(model.timesteps))
        >>> gated.applied  # (samples gated on, samples seen) at block 3: 40 clean, 40 perturbed
        (32, 80)
    """

    def __init__(self, controller: Any, gates: Mapping[Key, Gate], *, record: bool = False) -> None:
        if not callable(getattr(controller, "correction", None)):
            raise TypeError(f"controller: {type(controller).__name__} has no correction(context) method")
        self.controller = controller
        self.gates = _Keyed([((k if isinstance(k, tuple) else (k, None)), g) for k, g in gates.items()])
        self.record = bool(record)
        self.log: List[Tuple[Optional[float], int, np.ndarray, np.ndarray]] = []
        self._tensors: Dict[Tuple[int, Any], Tuple[Any, Any]] = {}
        self.applied: Tuple[int, int] = (0, 0)

    @classmethod
    def from_samples(cls, controller: Any, clean: Mapping[Key, Any], perturbed: Optional[Mapping[Key, Any]] = None, *,
                     directions: Optional[Mapping[Key, Any]] = None, fpr: float = 0.05, record: bool = False) -> "Gated":
        """Gates from clean samples {(layer, timestep): [N, D]} and either perturbed samples (the
        direction: mean(perturbed) - mean(clean)) or directions {(layer, timestep): [D]}."""
        if (perturbed is None) == (directions is None):
            raise ValueError("give perturbed samples or directions, one of the two")
        gates: Dict[Key, Gate] = {}
        for key, x in clean.items():
            if directions is not None:
                d = directions[key]
            else:
                assert perturbed is not None  # one of the two, checked above
                d = np.asarray(perturbed[key], dtype=np.float64).mean(0) - np.asarray(x, dtype=np.float64).mean(0)
            gates[key] = Gate.fit(x, d, fpr)
        return cls(controller, gates, record=record)

    @classmethod
    def from_dump(cls, controller: Any, path: Union[str, "os.PathLike[str]"], *, perturbation: str, task: str, layers: Iterable[int],
                  timesteps: Optional[Iterable[float]] = None, fpr: float = 0.05, record: bool = False) -> "Gated":
        """Gates from a dump's clean (pos) and perturbed (neg) samples of one perturbation and task, at
        these layers (real block indices, as in /layers) and timesteps (values; None: every stored one)."""
        import h5py

        where = f"{path}:/perturbations/{perturbation}/{task}"
        try:
            with h5py.File(path, "r") as f:
                stored_layers = [int(x) for x in f["layers"][()]]
                stored_steps = [float(t) for t in f["timesteps"][()]]
                group = f[f"perturbations/{perturbation}/{task}"]
                pos, neg = group["pos"], group["neg"]
                from .timesteps import find_timestep

                steps = stored_steps if timesteps is None else [float(t) for t in timesteps]
                clean: Dict[Key, np.ndarray] = {}
                perturbed: Dict[Key, np.ndarray] = {}
                for layer in layers:
                    if int(layer) not in stored_layers:
                        raise ValueError(f"{path}: layer {layer} is not among its /layers {stored_layers}")
                    li = stored_layers.index(int(layer))
                    for t in steps:
                        ti = find_timestep(stored_steps, t)
                        if ti is None:
                            raise ValueError(f"{path}: timestep {t:g} is not among its /timesteps {stored_steps}")
                        clean[int(layer), stored_steps[ti]] = pos[:, li, ti].astype(np.float64)
                        perturbed[int(layer), stored_steps[ti]] = neg[:, li, ti].astype(np.float64)
        except KeyError as error:
            raise ValueError(f"{where}: {error.args[0] if error.args else error} (expected FORMAT.md's /layers, "
                             "/timesteps and pos / neg [N, L, T, D])") from None
        except (OSError, RuntimeError) as error:
            raise ValueError(f"{where}: {error}") from None
        return cls.from_samples(controller, clean, perturbed, fpr=fpr, record=record)

    def reset(self) -> None:
        if hasattr(self.controller, "reset"):
            self.controller.reset()

    def reset_counts(self) -> None:
        """Sets `applied` back to (0, 0)."""
        self.applied = (0, 0)

    def _tensor(self, gate: Gate, device: Any) -> Tuple[Any, Any]:
        import torch

        key = (id(gate), device)
        if key not in self._tensors:
            self._tensors[key] = (torch.as_tensor(gate.direction, dtype=torch.float64, device=device),
                                  torch.as_tensor(gate.centre, dtype=torch.float64, device=device))
        return self._tensors[key]

    def correction(self, context: SteeringContext) -> Correction:
        import torch

        c = self.controller.correction(context)
        if c is None:
            return None
        gate = self.gates.get(context.layer, context.timestep)
        if gate is None:
            raise RuntimeError(f"layer {context.layer} at timestep {context.timestep}: the wrapped controller corrects "
                               "there, but no gate was set for it")
        pooled = context.pooled.double()
        direction, centre = self._tensor(gate, pooled.device)
        scores = (pooled - centre) @ direction                                   # [B]
        on = scores > gate.threshold
        count = int(on.sum())
        self.applied = (self.applied[0] + count, self.applied[1] + int(on.numel()))
        if self.record:
            self.log.append((context.timestep, int(context.layer), on.cpu().numpy(), scores.cpu().numpy()))
        if count == 0:
            return None
        c = torch.as_tensor(np.asarray(c) if not isinstance(c, torch.Tensor) else c, device=pooled.device).double()
        if c.dim() == 1:
            c = c.expand(on.shape[0], -1)
        return c * on[:, None].to(c.dtype)
