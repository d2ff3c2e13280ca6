"""MetaWorld tasks for the closed-loop benchmark: observations (an offscreen-rendered colour image from a
free camera plus the proprio / state vector), the perturbations, the scripted experts, and rollouts of a
batch of episodes in lockstep (one batched policy call per action chunk for every live episode).

Rendering: MuJoCo's own renderer (mujoco.Renderer) through EGL on Mesa's llvmpipe (MUJOCO_GL=egl, set
here unless the caller set it), shadows, reflections and the skybox off, multisampling off. The Sawyer
arm's visual meshes (67 000 triangles, 80% of llvmpipe's time) are hidden: the image shows the table,
the objects, the goal and the hand's collision box, ~3.5 ms a frame at 32 x 32 instead of ~19 ms with
the meshes. An image is rendered only when the policy is called (once per action chunk).
"""
import atexit
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import mujoco  # noqa: E402
from metaworld.env_dict import ALL_V3_ENVIRONMENTS_GOAL_OBSERVABLE  # noqa: E402
from metaworld.policies import ENV_POLICY_MAP  # noqa: E402

IMAGE = 32
# The camera: a free camera looking down the table from the far side (the robot on the left of the image).
CAMERA = dict(lookat=(0.0, 0.65, 0.1), distance=1.2, azimuth=180.0, elevation=-45.0)
PROPRIO_DIM = 10  # hand xyz, gripper opening, object xyz, goal xyz (MetaWorld's observation 0:4, 4:7, 36:39)

# The perturbations' strengths (STRENGTH) and name -> (kind, description). "consistent" moves every sample
# the same way, "random" draws a fresh corruption per observation (from the episode's seed). The strengths
# were set on probe seeds (600000+, disjoint from every seed run.py uses) so that each perturbation costs
# at least 30 points of unsteered success on some task of some model (issue 27).
STRENGTH = {
    "camera": dict(azimuth=60.0, elevation=20.0, lookat=(0.0, 0.1, 0.0)),  # degrees, degrees, metres
    "gripper": (0.08, -0.06, 0.05),  # the initial hand position's offset, metres
    "proprio": (0.06, 0.06, 0.0),  # the offset of the hand xyz the proprio vector reports, metres
    "lighting": (0.2, 0.15, 0.1),  # per-channel gain of the rendered image
    "noise": 2.0,  # std of Gaussian pixel noise, of the [0, 1] range
    "occlusion": 30,  # side of a grey square at a random place, pixels
    "dropout": 0.7,  # probability that an observation's image is all zeros
}


def describe(name):
    """(kind, what) of a perturbation at its STRENGTH."""
    s = STRENGTH[name]
    if name == "camera":
        return "consistent", (f"camera azimuth turned by {s['azimuth']:g} degrees, elevation by {s['elevation']:g}, "
                              f"its look-at point moved by {tuple(s['lookat'])} m")
    if name in ("gripper", "proprio"):
        what = "initial hand position moved" if name == "gripper" else "hand xyz in the proprio vector offset"
        return "consistent", f"{what} by ({', '.join(f'{100 * v:+g}' for v in s)}) cm"
    if name == "lighting":
        return "consistent", f"rendered image scaled per channel by {s} (dimmed and tinted)"
    if name == "noise":
        return "random", f"Gaussian image noise, std {s:g} of the [0, 1] range"
    if name == "occlusion":
        return "random", f"a {s} x {s} grey patch at a random place over the image"
    return "random", f"each observation's image replaced by zeros with probability {s:g}"


PERTURBATIONS = {name: describe(name) for name in STRENGTH}


def proprio_of(obs):
    return np.concatenate([obs[0:4], obs[4:7], obs[36:39]]).astype(np.float32)


ROBOT_ROOTS = ("pedestal", "torso", "right_arm_base_link")


def robot_meshes(model):
    """The mesh geoms of the Sawyer (on a body in the subtree of one of ROBOT_ROOTS): the task's own objects
    (drawer, door, window: meshes of a few hundred triangles) stay visible."""
    roots = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) for name in ROBOT_ROOTS}

    def on_robot(body):
        while body > 0:
            if body in roots:
                return True
            body = model.body_parentid[body]
        return False

    return [g for g in range(model.ngeom) if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
            and on_robot(model.geom_bodyid[g])]


class Task:
    """One MetaWorld task: a pool of simulator instances (one per episode of a lockstep batch; a MetaWorld
    env keeps per-episode state in the env and its model, so episodes cannot share one) and one renderer
    for all of them (the scene is drawn from each instance's data: checked identical to an own renderer).
    The object and goal positions are randomised per episode seed, as MetaWorld does."""

    def __init__(self, name, pool):
        self.name = name
        make = ALL_V3_ENVIRONMENTS_GOAL_OBSERVABLE[f"{name}-goal-observable"]
        self.envs = [make(seed=0) for _ in range(pool)]
        for env in self.envs:
            # MetaWorld ignores reset(seed=): it draws the object / goal positions from the global np.random
            # unless seeded_rand_vec is set, then from env.np_random, which env.seed(seed) reseeds (checked:
            # the same seed gives the same episode in any instance, in any order).
            env._freeze_rand_vec = False
            env.seeded_rand_vec = True
        self.hand_init = np.array(self.envs[0].hand_init_pos, dtype=np.float64)
        self.expert = ENV_POLICY_MAP[name]()
        model = self.envs[0].model
        model.vis.quality.shadowsize = 0
        model.vis.quality.offsamples = 0
        model.geom_rgba[robot_meshes(model), 3] = 0.0  # alpha 0: mjv_addGeoms skips it; physics ignores rgba
        self.renderer = mujoco.Renderer(model, IMAGE, IMAGE)
        self.obs = [None] * pool
        # Registered after the renderer's EGL context, whose eglTerminate mujoco registers at the first
        # context: atexit runs in reverse, so the context is freed before the display goes (else noise at exit).
        atexit.register(self.close)

    def close(self):
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None

    def reset(self, i, seed, perturbation=None):
        offset = np.array(STRENGTH["gripper"]) if perturbation == "gripper" else np.zeros(3)
        self.envs[i].hand_init_pos = self.hand_init + offset
        self.envs[i].seed(int(seed))
        self.obs[i], _ = self.envs[i].reset()
        return self.obs[i]

    def step(self, i, action):
        self.obs[i], _, _, _, info = self.envs[i].step(np.clip(action, -1, 1))
        return bool(info["success"])

    def render(self, i, camera_shift=False):
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = CAMERA["lookat"]
        cam.distance, cam.azimuth, cam.elevation = CAMERA["distance"], CAMERA["azimuth"], CAMERA["elevation"]
        if camera_shift:
            shift = STRENGTH["camera"]
            cam.azimuth += shift["azimuth"]
            cam.elevation += shift["elevation"]
            cam.lookat[:] = np.array(CAMERA["lookat"]) + np.array(shift["lookat"])
        self.renderer.update_scene(self.envs[i].data, camera=cam)
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
            self.renderer.scene.flags[flag] = 0
        return self.renderer.render().astype(np.float32) / 255.0  # [H, W, 3] in [0, 1]


def observe(task, i, perturbation, rng):
    """The policy's observation of episode i's current state: (image [3, H, W] in [0, 1], proprio [P])."""
    image = task.render(i, camera_shift=perturbation == "camera")
    proprio = proprio_of(task.obs[i])
    if perturbation == "proprio":
        proprio[0:3] += np.array(STRENGTH["proprio"], dtype=np.float32)
    elif perturbation == "lighting":
        image = image * np.array(STRENGTH["lighting"], dtype=np.float32)
    elif perturbation == "noise":
        image = image + STRENGTH["noise"] * rng.normal(size=image.shape).astype(np.float32)
    elif perturbation == "occlusion":
        side = STRENGTH["occlusion"]
        y, x = rng.integers(0, IMAGE - side, size=2)
        image = image.copy()
        image[y:y + side, x:x + side] = 0.5
    elif perturbation == "dropout":
        if rng.random() < STRENGTH["dropout"]:
            image = np.zeros_like(image)
    elif perturbation not in (None, "camera", "gripper"):
        raise ValueError(f"perturbation: expected None or one of {sorted(PERTURBATIONS)}, got {perturbation!r}")
    return image.transpose(2, 0, 1).copy(), proprio


def expert_demos(task, seeds, horizon, chunk, *, every=1, action_noise=0.0):
    """Scripted expert episodes (on the pool's first instance). Every `every` steps: the clean observation
    and the expert's next `chunk` actions (the last one repeated past the episode's end). With action_noise
    > 0 the executed action is the expert's plus Gaussian noise of that std (DART: the states a policy's
    errors lead to get labels), the recorded labels stay the expert's own actions.
    Returns image [M, 3, H, W], proprio [M, P], actions [M, chunk, 4], and the expert's success rate."""
    images, proprios, actions, successes = [], [], [], 0
    for seed in seeds:
        task.reset(0, seed)
        rng = np.random.default_rng([int(seed), 5])
        steps, obs_at, done = [], [], False
        for t in range(horizon):
            if t % every == 0:
                obs_at.append((len(steps),) + observe(task, 0, None, None))
            a = np.clip(task.expert.get_action(task.obs[0]), -1, 1).astype(np.float32)
            steps.append(a)
            executed = a + action_noise * rng.normal(size=a.shape) if action_noise > 0 else a
            if task.step(0, executed):
                done = True
                break
        successes += done
        steps = np.array(steps)
        for start, image, proprio in obs_at:
            idx = np.minimum(np.arange(start, start + chunk), len(steps) - 1)
            images.append(image), proprios.append(proprio), actions.append(steps[idx])
    return np.array(images), np.array(proprios), np.array(actions), successes / len(seeds)


def rollouts(task, seeds, policy, *, perturbation=None, horizon, chunk, on_chunk=None, observations=None,
             clean_observations=None):
    """Run the episodes of `seeds` in lockstep, len(task.envs) at a time: at every chunk boundary all live
    episodes are observed and the policy is called once on them (policy(images [B,3,H,W], proprio [B,P],
    noise_seeds [B]) -> actions [B, chunk, 4]); then each live episode executes its chunk. An episode ends
    at success or after `horizon` steps. on_chunk(k) is called before the k-th policy call of a batch
    (WA-LQR's chunk index). observations: a list that receives (seed, k, image, proprio) of every call.
    clean_observations: a list that receives the same of the same state observed without the perturbation
    (what a clean sensor would have shown; for "gripper", a state change, the observation itself).
    Returns a bool array of successes, one per seed."""
    seeds = np.asarray(seeds)
    success = np.zeros(len(seeds), dtype=bool)
    pool = len(task.envs)
    for first in range(0, len(seeds), pool):
        batch = seeds[first:first + pool]
        rngs = [np.random.default_rng([int(s), 99]) for s in batch]
        done = np.zeros(len(batch), dtype=bool)
        for i, s in enumerate(batch):
            task.reset(i, s, perturbation)
        for k, start in enumerate(range(0, horizon, chunk)):
            live = np.flatnonzero(~done)
            if live.size == 0:
                break
            images, proprios = [], []
            for i in live:
                image, proprio = observe(task, i, perturbation, rngs[i])
                images.append(image), proprios.append(proprio)
                if observations is not None:
                    observations.append((int(batch[i]), k, image, proprio))
                if clean_observations is not None:
                    clean_observations.append((int(batch[i]), k, *observe(task, i, None, None)))
            if on_chunk is not None:
                on_chunk(k)
            actions = policy(np.array(images), np.array(proprios), batch[live] * 1000 + k)
            for row, i in enumerate(live):
                for a in actions[row][:min(chunk, horizon - start)]:
                    if task.step(i, a):
                        done[i] = True
                        break
        success[first:first + pool] = done
    return success
