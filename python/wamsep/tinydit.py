"""A small but real diffusion-transformer policy, for the examples, tests and benchmarks (CPU, seconds).

TinyDiT: a camera image cut into patches (a convolutional patch embedding), one proprio / gripper
token and a chunk of noised action tokens form the sequence; adaLN-Zero blocks (DiT: LayerNorm
without affine parameters, shift / scale / gate from the conditioning) are conditioned on the
denoising timestep (sinusoidal embedding + MLP) plus a task embedding; the output head predicts the
noise of the action tokens. sample() runs a deterministic DDIM sampler over the model's timesteps
(x0 clipped to [-1, 1], as diffusers' clip_sample does).
Weights are random with a fixed seed (the gates are not zero as in a freshly initialised DiT, so
that the blocks do something); the numbers mean nothing, the structure is the real one.

episodes() makes inputs for a task: a smooth random scene per task plus per-episode variation,
seen through a camera crop, a proprio vector and the sampler's initial action noise, clean or with a
perturbation: "noise" (Gaussian image noise), "camera" (the crop shifted), "gripper" (an offset on
the proprio token's gripper entry).
"""
import math
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple

import numpy as np
import torch
from torch import nn

Tensor = Any  # torch.Tensor (torch is read as Any by the package's mypy check: its stubs are large)
Inputs = Dict[str, Any]  # episodes(...): image, proprio, noise, task tensors


def timestep_embedding(t: Tensor, dim: int) -> Tensor:
    """The sinusoidal embedding [B, dim] of timesteps t [B] (cosines, then sines)."""
    half = dim // 2
    dtype = t.dtype if t.is_floating_point() else torch.float32  # float32, or float64 for a model after .double()
    frequencies = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=dtype) / half)
    angles = t.to(dtype)[:, None] * frequencies[None, :]
    return torch.cat([torch.cos(angles), torch.sin(angles)], dim=1)


class Block(nn.Module):
    """A DiT block with adaLN-Zero conditioning: x + g1 * attn(mod(LN(x))) then x + g2 * mlp(mod(LN(x)))."""

    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)
        self.norm2 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.mlp = nn.Sequential(nn.Linear(dim, 4 * dim), nn.GELU(approximate="tanh"), nn.Linear(4 * dim, dim))
        self.modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 6 * dim))

    def attention(self, x: Tensor) -> Tensor:
        B, S, D = x.shape
        q, k, v = self.qkv(x).reshape(B, S, 3, self.heads, D // self.heads).permute(2, 0, 3, 1, 4)
        weights = torch.softmax(q @ k.transpose(-2, -1) / math.sqrt(D // self.heads), dim=-1)
        return self.proj((weights @ v).transpose(1, 2).reshape(B, S, D))

    def forward(self, x: Tensor, c: Tensor) -> Tensor:
        shift1, scale1, gate1, shift2, scale2, gate2 = self.modulation(c)[:, None, :].chunk(6, dim=2)
        x = x + gate1 * self.attention(self.norm1(x) * (1 + scale1) + shift1)
        return x + gate2 * self.mlp(self.norm2(x) * (1 + scale2) + shift2)


def register_ddim_schedule(module: Any, steps: int) -> None:
    """DDIM over `steps` of a 1000-step linear beta schedule on `module`: the buffer alphas_cumprod and the
    list timesteps (the stored timesteps are these values)."""
    betas = torch.linspace(1e-4, 0.02, 1000, dtype=torch.float64)
    module.register_buffer("alphas_cumprod", torch.cumprod(1 - betas, 0), persistent=False)
    module.timesteps = [float(t) for t in np.linspace(999, 0, steps).round()]


class TinyDiT(nn.Module):
    """image [B, 3, H, W] -> patches; proprio [B, P]; actions [B, A, action_dim]; t [B]; task [B] (ints)."""

    def __init__(self, *, image_size: int = 16, patch: int = 4, dim: int = 32, depth: int = 6, heads: int = 2,
                 action_dim: int = 7, chunk: int = 4, proprio_dim: int = 8, tasks: int = 3, steps: int = 5,
                 seed: int = 0) -> None:
        super().__init__()
        generator = torch.Generator().manual_seed(seed)
        self.image_size, self.patch, self.chunk, self.action_dim, self.proprio_dim = image_size, patch, chunk, action_dim, proprio_dim
        self.patches = (image_size // patch) ** 2
        self.dim = dim
        self.patch_embed = nn.Conv2d(3, dim, patch, stride=patch)
        self.proprio_embed = nn.Linear(proprio_dim, dim)
        self.action_embed = nn.Linear(action_dim, dim)
        self.position = nn.Parameter(torch.zeros(1, self.patches + 1 + chunk, dim))
        self.time_mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))
        self.task_embed = nn.Embedding(tasks, dim)
        self.blocks = nn.ModuleList(Block(dim, heads) for _ in range(depth))
        self.final_norm = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.final_modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 2 * dim))
        self.head = nn.Linear(dim, action_dim)
        with torch.no_grad():
            for name, p in self.named_parameters():
                fan_in = p.shape[1] if p.dim() > 1 else p.shape[0]
                if p.dim() == 4:
                    fan_in = p.shape[1] * p.shape[2] * p.shape[3]
                scale = 0.02 if name == "position" else 0.3 if "modulation" in name else 1.0 / math.sqrt(fan_in)
                p.copy_(torch.randn(p.shape, generator=generator) * scale)
        register_ddim_schedule(self, steps)
        self.eval()

    @property
    def action_tokens(self) -> slice:
        """The positions of the action tokens in the sequence (a slice)."""
        return slice(self.patches + 1, self.patches + 1 + self.chunk)

    @property
    def proprio_token(self) -> int:
        """The position of the proprio token in the sequence."""
        return self.patches

    def tokens(self, image: Tensor, proprio: Tensor, actions: Tensor) -> Tensor:
        """The token sequence [B, S, D] the first block reads: patches, the proprio token, the action tokens."""
        patches = self.patch_embed(image).flatten(2).transpose(1, 2)
        return torch.cat([patches, self.proprio_embed(proprio)[:, None], self.action_embed(actions)], dim=1) + self.position

    def forward(self, image: Tensor, proprio: Tensor, actions: Tensor, t: Any, task: Any,
                return_hidden: bool = False) -> Any:
        """The predicted noise of the action tokens [B, A, action_dim] (and each block's output if return_hidden)."""
        c = self.conditioning(t, task, image.shape[0])
        x = self.tokens(image, proprio, actions)
        hidden: List[Tensor] = []
        for block in self.blocks:
            x = block(x, c)
            hidden.append(x)
        shift, scale = self.final_modulation(c)[:, None, :].chunk(2, dim=2)
        eps = self.head(self.final_norm(x) * (1 + scale) + shift)[:, self.action_tokens]
        return (eps, hidden) if return_hidden else eps

    def conditioning(self, t: Any, task: Any, batch: int) -> Tensor:
        """The blocks' conditioning c [batch, D] at timestep t for the tasks (an int or [batch])."""
        t = torch.as_tensor(t, dtype=self.position.dtype).reshape(-1).expand(batch)  # float32, or float64 after .double()
        return self.time_mlp(timestep_embedding(t, self.dim)) + self.task_embed(torch.as_tensor(task).reshape(-1).expand(batch))

    @torch.no_grad()
    def trajectory(self, episode: Inputs) -> List[Tuple[Tensor, List[Tensor]]]:
        """The nominal trajectory of one sampler run: per timestep of self.timesteps, (c [B, D], the
        output of every block [B, S, D]): the states and conditioning wamsep.dynamics linearises at."""
        _, hidden = self.sample(episode, return_hidden=True)
        batch = episode["image"].shape[0]
        return [(self.conditioning(t, episode["task"], batch), h) for t, h in zip(self.timesteps, hidden)]

    def stage_map(self, c: Tensor, layers: Sequence[int]) -> Callable[[int, Tensor], Tensor]:
        """stage_map(l, x) for wamsep.dynamics: the blocks after block layers[l] up to block layers[l + 1],
        conditioned on c, applied to x (the output of block layers[l])."""
        def apply(l: int, x: Tensor) -> Tensor:
            for block in self.blocks[layers[l] + 1:layers[l + 1] + 1]:
                x = block(x, c)
            return x
        return apply

    @torch.no_grad()
    def sample(self, episode: Inputs, steps: Optional[Iterable[Any]] = None, return_hidden: bool = False) -> Any:
        """Deterministic DDIM from the episode's initial action noise: the action chunk [B, A, action_dim].
        steps: the timesteps to run, default self.timesteps; pass recorder.steps(model.timesteps) to
        run each step inside the recorder's timestep context. return_hidden: also every step's block
        outputs, [step][block] -> [B, S, D] (the direct forward pass the tests compare hooks with)."""
        x = episode["noise"].clone()
        hidden: List[List[Tensor]] = []
        schedule = self.timesteps
        for t in (schedule if steps is None else steps):
            i = schedule.index(float(t))
            a_t = self.alphas_cumprod[int(t)]
            a_prev = self.alphas_cumprod[int(schedule[i + 1])] if i + 1 < len(schedule) else torch.tensor(1.0, dtype=torch.float64)
            out = self(episode["image"], episode["proprio"], x, t, episode["task"], return_hidden=return_hidden)
            eps = out[0] if return_hidden else out
            if return_hidden:
                hidden.append(out[1])
            x0 = ((x - math.sqrt(1 - a_t) * eps) / math.sqrt(a_t)).clamp(-1, 1)  # actions live in [-1, 1]
            x = (math.sqrt(a_prev) * x0 + math.sqrt(1 - a_prev) * eps).to(eps.dtype)
        return (x, hidden) if return_hidden else x


PERTURBATIONS = ("noise", "camera", "gripper")


def episodes(model: TinyDiT, task: int, n: int, *, seed: int, perturbation: Optional[str] = None,
             strength: Optional[float] = None) -> Inputs:
    """n episodes of `task` (an int) as a dict of tensors: image, proprio, noise (the sampler's initial
    actions), task. The same seed gives the same scenes, proprio and noise, so that a clean and a
    perturbed call with one seed are pairs that differ by the perturbation only. perturbation: None,
    "noise" (Gaussian image noise of std strength, default 1), "camera" (the crop shifted by strength
    pixels, default 2) or "gripper" (strength, default 1, added to the proprio token's last entry)."""
    g = np.random.default_rng([seed, task])
    size, margin = model.image_size, 4
    full = size + 2 * margin
    scene_rng = np.random.default_rng([1000, task])
    coarse = scene_rng.normal(size=(3, 5, 5))
    base = np.kron(coarse, np.ones((full // 5 + 1, full // 5 + 1)))[:, :full, :full]
    variation = np.kron(g.normal(size=(n, 3, 4, 4)), np.ones((full // 4 + 1, full // 4 + 1)))[:, :, :full, :full]
    scenes = base[None] + 0.5 * variation
    dx = 0
    if perturbation == "camera":
        dx = int(2 if strength is None else strength)
    image = scenes[:, :, margin:margin + size, margin + dx:margin + dx + size].copy()
    proprio = g.normal(size=(n, model.proprio_dim)) * 0.5
    noise = g.normal(size=(n, model.chunk, model.action_dim))
    if perturbation == "noise":
        image = image + (1.0 if strength is None else strength) * np.random.default_rng([seed, task, 7]).normal(size=image.shape)
    elif perturbation == "gripper":
        proprio[:, -1] += 1.0 if strength is None else strength
    elif perturbation not in (None, "camera"):
        raise ValueError(f"perturbation: expected None or one of {PERTURBATIONS}, got {perturbation!r}")
    return {"image": torch.tensor(image, dtype=torch.float32), "proprio": torch.tensor(proprio, dtype=torch.float32),
            "noise": torch.tensor(noise, dtype=torch.float32), "task": torch.full((n,), task, dtype=torch.long)}
