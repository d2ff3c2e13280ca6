"""A policy as a user writes one, not the package's: the tests hook it without editing its loop.

UserPolicy: action tokens that self-attend and cross-attend to an observation memory, FiLM on the
task and the timestep, blocks that return tuples (hidden, attention weights) and take the memory
and conditioning as extra arguments (one by keyword), and a 6-step Euler sampler on float
timesteps 1.0 .. 1/6 inside select_action(), with classifier-free guidance as two separate calls
of the denoiser per step (conditional first, then unconditional: task None). A toy scheduler object
(set_timesteps / timesteps / step, as diffusers' are) runs the steps when `use_scheduler`."""
import math

import torch
from torch import nn


class CrossBlock(nn.Module):
    def __init__(self, dim, heads=4):
        super().__init__()
        self.heads = heads
        self.norm1 = nn.LayerNorm(dim)
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.norm2 = nn.LayerNorm(dim)
        self.cross_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.norm3 = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(nn.Linear(dim, 2 * dim), nn.GELU(), nn.Linear(2 * dim, dim))
        self.film = nn.Linear(dim, 2 * dim)

    def forward(self, x, memory, *, cond):
        scale, shift = self.film(cond)[:, None, :].chunk(2, dim=2)
        h = self.norm1(x) * (1 + scale) + shift
        attended, _ = self.self_attn(h, h, h, need_weights=False)
        x = x + attended
        crossed, weights = self.cross_attn(self.norm2(x), memory, memory)
        x = x + crossed
        x = x + self.mlp(self.norm3(x))
        return x, weights


class EulerScheduler:
    """What the sampler loop sees of a diffusers scheduler: set_timesteps, timesteps, step."""

    def set_timesteps(self, steps):
        self.timesteps = torch.linspace(1.0, 0.0, steps + 1)[:-1]
        self.dt = 1.0 / steps

    def step(self, velocity, timestep, sample):
        return sample - self.dt * velocity


class UserPolicy(nn.Module):
    def __init__(self, dim=32, depth=4, tasks=3, horizon=5, action_dim=4, obs_dim=6, memory_tokens=3, steps=6,
                 guidance=2.0, use_scheduler=False, seed=0):
        super().__init__()
        torch.manual_seed(seed)
        self.dim, self.horizon, self.action_dim, self.steps, self.guidance = dim, horizon, action_dim, steps, guidance
        self.memory_tokens = memory_tokens
        self.obs_encoder = nn.Linear(obs_dim, memory_tokens * dim)
        self.action_in = nn.Linear(action_dim, dim)
        self.position = nn.Parameter(0.1 * torch.randn(1, horizon, dim))
        self.time_mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))
        self.task_embed = nn.Embedding(tasks + 1, dim)  # the last row: no task (the unconditional pass)
        self.blocks = nn.ModuleList(CrossBlock(dim) for _ in range(depth))
        self.head = nn.Linear(dim, action_dim)
        self.tasks = tasks
        self.scheduler = EulerScheduler() if use_scheduler else None
        self.eval()

    def time_embedding(self, t):
        half = self.dim // 2
        frequencies = torch.exp(-math.log(1000.0) * torch.arange(half, dtype=t.dtype) / half)
        angles = 100.0 * t[:, None] * frequencies[None, :]
        return torch.cat([torch.cos(angles), torch.sin(angles)], dim=1)

    def forward(self, noisy_actions, timestep, memory, task=None):
        B = noisy_actions.shape[0]
        t = torch.as_tensor(timestep, dtype=self.position.dtype).reshape(-1).expand(B)  # float64 after .double()
        task_index = torch.full((B,), self.tasks) if task is None else torch.as_tensor(task).reshape(-1).expand(B)
        cond = self.time_mlp(self.time_embedding(t)) + self.task_embed(task_index)
        x = self.action_in(noisy_actions) + self.position
        for block in self.blocks:
            x, _ = block(x, memory, cond=cond)
        return self.head(x)

    def memory(self, observation):
        return self.obs_encoder(observation).reshape(observation.shape[0], self.memory_tokens, self.dim)

    @torch.no_grad()
    def select_action(self, observation, task, noise):
        """The action chunk [B, horizon, action_dim]: Euler steps of classifier-free guidance."""
        memory = self.memory(observation)
        x = noise.clone()
        if self.scheduler is not None:
            self.scheduler.set_timesteps(self.steps)
            timesteps = self.scheduler.timesteps
        else:
            timesteps = [1.0 - i / self.steps for i in range(self.steps)]
        for t in timesteps:
            conditional = self(x, t, memory, task)
            unconditional = self(x, t, memory)
            velocity = unconditional + self.guidance * (conditional - unconditional)
            x = self.scheduler.step(velocity, t, x) if self.scheduler is not None else x - velocity / self.steps
        return x

    @property
    def schedule(self):
        return [1.0 - i / self.steps for i in range(self.steps)]
