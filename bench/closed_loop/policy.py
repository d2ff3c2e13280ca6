"""The benchmark's two diffusion policies, their behaviour-cloning loss and the batched policy call.

- "joint": JointDiT, wamsep.tinydit.TinyDiT's network, one DiT over image-patch + proprio + action-chunk
  tokens together (adaLN-Zero blocks conditioned on the denoising timestep + a task embedding).
- "cross": CrossDiT, whose action tokens cross-attend at every block to an observation encoding (image
  patches + proprio, encoded once per sampler call by two plain transformer layers that steering never
  touches); the blocks carry only the action tokens, so a shift at one block may be re-read away by the
  next one's cross-attention.
Both predict the clean action chunk x0 from the noisy one and sample with the same deterministic DDIM over
5 of a 1000-step linear beta schedule (see ddim); sample(episode, steps=) is TinyDiT's interface
(episode: image, proprio, noise, task), so wamsep.Recorder / wamsep.Steering hook `model.blocks` alike.
"""
import math

import numpy as np
import torch
from torch import nn

from wamsep.tinydit import TinyDiT, register_ddim_schedule, timestep_embedding


class CrossBlock(nn.Module):
    """adaLN-Zero self-attention over the action tokens, cross-attention to the observation, an MLP."""

    def __init__(self, dim, heads):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.norm2 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.cross_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.norm3 = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.mlp = nn.Sequential(nn.Linear(dim, 4 * dim), nn.GELU(approximate="tanh"), nn.Linear(4 * dim, dim))
        self.modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 9 * dim))
        self.memory = None  # the observation encoding of the current forward pass, set by CrossDiT

    def forward(self, x, c):
        s1, m1, g1, s2, m2, g2, s3, m3, g3 = self.modulation(c)[:, None, :].chunk(9, dim=2)
        h = self.norm1(x) * (1 + m1) + s1
        x = x + g1 * self.self_attn(h, h, h, need_weights=False)[0]
        h = self.norm2(x) * (1 + m2) + s2
        x = x + g2 * self.cross_attn(h, self.memory, self.memory, need_weights=False)[0]
        return x + g3 * self.mlp(self.norm3(x) * (1 + m3) + s3)


class CrossDiT(nn.Module):
    def __init__(self, *, image_size=32, patch=8, dim=64, depth=4, heads=4, action_dim=4, chunk=8, proprio_dim=10,
                 tasks=2, steps=5, seed=0):
        super().__init__()
        torch.manual_seed(seed)
        self.image_size, self.patch, self.chunk, self.action_dim, self.proprio_dim, self.dim = (
            image_size, patch, chunk, action_dim, proprio_dim, dim)
        self.patches = (image_size // patch) ** 2
        self.patch_embed = nn.Conv2d(3, dim, patch, stride=patch)
        self.proprio_embed = nn.Linear(proprio_dim, dim)
        self.obs_position = nn.Parameter(torch.randn(1, self.patches + 2, dim) * 0.02)
        layer = nn.TransformerEncoderLayer(dim, heads, 4 * dim, dropout=0.0, batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, 2, enable_nested_tensor=False)
        self.action_embed = nn.Linear(action_dim, dim)
        self.action_position = nn.Parameter(torch.randn(1, chunk, dim) * 0.02)
        self.time_mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))
        self.task_embed = nn.Embedding(tasks, dim)
        self.blocks = nn.ModuleList(CrossBlock(dim, heads) for _ in range(depth))
        self.final_norm = nn.LayerNorm(dim, elementwise_affine=False, eps=1e-6)
        self.final_modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 2 * dim))
        self.head = nn.Linear(dim, action_dim)
        register_ddim_schedule(self, steps)
        self.eval()

    @property
    def action_tokens(self):
        return slice(0, self.chunk)

    def encode(self, image, proprio, task):
        patches = self.patch_embed(image).flatten(2).transpose(1, 2)
        tokens = torch.cat([patches, self.proprio_embed(proprio)[:, None], self.task_embed(task)[:, None]], dim=1)
        return self.encoder(tokens + self.obs_position)

    def conditioning(self, t, task, batch):
        t = torch.as_tensor(t, dtype=torch.float32).reshape(-1).expand(batch)
        return self.time_mlp(timestep_embedding(t, self.dim)) + self.task_embed(torch.as_tensor(task).reshape(-1).expand(batch))

    def forward(self, image, proprio, actions, t, task, memory=None, return_hidden=False):
        memory = self.encode(image, proprio, task) if memory is None else memory
        c = self.conditioning(t, task, image.shape[0])
        x = self.action_embed(actions) + self.action_position
        hidden = []
        for block in self.blocks:
            block.memory = memory
            x = block(x, c)
            hidden.append(x)
        shift, scale = self.final_modulation(c)[:, None, :].chunk(2, dim=2)
        eps = self.head(self.final_norm(x) * (1 + scale) + shift)
        return (eps, hidden) if return_hidden else eps

    @torch.no_grad()
    def sample(self, episode, steps=None):
        memory = self.encode(episode["image"], episode["proprio"], episode["task"])
        return ddim(self, episode, steps, lambda x, t: self(episode["image"], episode["proprio"], x, t, episode["task"],
                                                            memory=memory))

    @torch.no_grad()
    def trajectory(self, episode):
        """As TinyDiT.trajectory: per timestep ((c, memory), every block's output [B, chunk, D]); the
        conditioning carries the observation encoding the blocks cross-attend to."""
        memory = self.encode(episode["image"], episode["proprio"], episode["task"])
        batch, states = episode["image"].shape[0], []

        def x0_of(x, t):
            x0, hidden = self(episode["image"], episode["proprio"], x, t, episode["task"], memory=memory,
                              return_hidden=True)
            states.append(((self.conditioning(t, episode["task"], batch), memory), hidden))
            return x0

        ddim(self, episode, None, x0_of)
        return states

    def stage_map(self, conditioning, layers):
        """As TinyDiT.stage_map, for a conditioning of trajectory()."""
        c, memory = conditioning

        def apply(l, x):
            for block in self.blocks[layers[l] + 1:layers[l + 1] + 1]:
                block.memory = memory
                x = block(x, c)
            return x
        return apply


def ddim(model, episode, steps, x0_of):
    """Deterministic DDIM over the model's schedule (or `steps`, e.g. a Recorder's clock over it) for a model that
    predicts the clean action chunk x0 (clipped to [-1, 1], where actions live); the noise it implies drives the
    update. x0- rather than noise-prediction: at t = 999 a noise estimate is divided by sqrt(alpha_bar) = 0.006, so
    a 5-step sampler of a small noise-predicting model shrinks its actions towards 0 (measured: mean |error|
    0.30 against expert actions of mean |a| 0.78 on door-open); an x0 estimate is a regression onto the expert."""
    x = episode["noise"].clone()
    schedule = model.timesteps
    for t in (schedule if steps is None else steps):
        i = schedule.index(float(t))
        a_t = float(model.alphas_cumprod[int(t)])
        a_prev = float(model.alphas_cumprod[int(schedule[i + 1])]) if i + 1 < len(schedule) else 1.0
        x0 = x0_of(x, t).clamp(-1, 1)
        eps = (x - math.sqrt(a_t) * x0) / math.sqrt(1 - a_t)
        x = (math.sqrt(a_prev) * x0 + math.sqrt(1 - a_prev) * eps).to(x0.dtype)
    return x


class JointDiT(TinyDiT):
    """wamsep.tinydit.TinyDiT (image patches + proprio + action tokens in one sequence, adaLN-Zero
    conditioning on the timestep and the task) with its head read as the clean action chunk (see ddim)."""

    @torch.no_grad()
    def sample(self, episode, steps=None, return_hidden=False):
        hidden = []

        def x0_of(x, t):
            out = self(episode["image"], episode["proprio"], x, t, episode["task"], return_hidden=return_hidden)
            if return_hidden:
                hidden.append(out[1])
                return out[0]
            return out

        x = ddim(self, episode, steps, x0_of)
        return (x, hidden) if return_hidden else x


ARCHITECTURES = ("joint", "cross")
FEATURES = 16


def features(proprio):
    """The policies' proprio input [B, 16]: the proprio vector [B, 10] (hand xyz, gripper, object xyz, goal xyz)
    and the goal and the object relative to the hand, as the hand sensor reports it (a proprio offset moves
    them too). Without the differences the 5-step sampler stopped 5-12 cm short of reach-v3's goals
    (clean success 0.20 on 20 episodes; the other five tasks 0.95-1.00)."""
    proprio = np.asarray(proprio, dtype=np.float32)
    hand = proprio[:, 0:3]
    return np.concatenate([proprio, proprio[:, 7:10] - hand, proprio[:, 4:7] - hand], axis=1)


def make_model(architecture, tasks, seed):
    if architecture == "joint":
        return JointDiT(image_size=32, patch=8, dim=32, depth=4, heads=2, action_dim=4, chunk=8, proprio_dim=FEATURES,
                       tasks=tasks, steps=5, seed=seed)
    if architecture == "cross":
        return CrossDiT(dim=32, heads=2, tasks=tasks, seed=seed, proprio_dim=FEATURES)
    raise ValueError(f"architecture: expected one of {ARCHITECTURES}, got {architecture!r}")


def denoising_loss(model, image, proprio, actions, task, generator):
    """The x0-prediction loss at uniformly drawn timesteps of the 1000-step schedule."""
    b = actions.shape[0]
    t = torch.randint(0, 1000, (b,), generator=generator)
    a = model.alphas_cumprod[t].float()[:, None, None]
    noise = torch.randn(actions.shape, generator=generator)
    noisy = a.sqrt() * actions + (1 - a).sqrt() * noise
    return ((model(image, proprio, noisy, t.float(), task) - actions) ** 2).mean()


class Policy:
    """A trained model with its input normalisation: policy(images, proprio, noise_seeds) -> actions [B, chunk, 4].
    The sampler's initial noise of each call comes from its seed, so a call is a function of its inputs."""

    def __init__(self, model, proprio_mean, proprio_std, task_index):
        self.model, self.mean, self.std, self.task = model, proprio_mean, proprio_std, task_index
        self.steps = None  # a Recorder's steps(...) for capture; None: the model's schedule

    def episode(self, images, proprio, noise_seeds):
        noise = np.stack([np.random.default_rng([int(s), 7]).normal(size=(self.model.chunk, self.model.action_dim))
                          for s in noise_seeds])
        return {"image": torch.tensor(images, dtype=torch.float32),
                "proprio": torch.tensor((features(proprio) - self.mean) / self.std, dtype=torch.float32),
                "noise": torch.tensor(noise, dtype=torch.float32),
                "task": torch.full((len(images),), self.task, dtype=torch.long)}

    def __call__(self, images, proprio, noise_seeds):
        episode = self.episode(images, proprio, noise_seeds)
        steps = None if self.steps is None else self.steps()
        with torch.no_grad():
            return self.model.sample(episode, steps=steps).numpy()
