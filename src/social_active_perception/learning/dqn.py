"""DQN for the movement task (thesis 5.8.2-5.8.3, Tables 5.20 / 5.21, Fig 5.36, Algorithm 17).

Q-learning with a replay memory and a target network: every env step the transition enters the
memory, a batch of 16 is drawn, the online network is moved towards
``r + gamma * max_a' Q_target(s', a')`` (Huber loss, Adam, lr 1e-3, gamma 0.999), and epsilon
decays linearly from 1.0 to 0.1 over 80k steps (Table 5.20). The target network is copied from
the online one every ``target_update`` steps (not in the thesis; PyTorch's DQN tutorial, which
the thesis' openai_ros template follows). Table 5.21's tabular Q-learning parameters (alpha 0.1,
gamma 1.0, epsilon 0.9, discount 0.999, 500 episodes x 1000 steps) belong to the openai_ros
Q-learning template; the defaults here are Table 5.20's 150k steps in episodes of
``max_episode_steps`` (300: 500 episodes).

Checkpoints (:func:`save_checkpoint`) hold state dicts and primitive metadata only, written
atomically, loaded with ``torch.load(weights_only=True)``; :func:`train` resumes from the last one
(the replay memory is not saved: after a resume learning waits for ``learning_starts`` new
transitions again). Learning curves: ``steps.csv`` (loss, epsilon every ``log_every`` steps),
``episodes.csv`` (reward, length, people found per episode), ``learning_curves.png``.
"""
from __future__ import annotations

import csv
import io
import math
import os
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np
import torch
import torch.nn.functional as F

from social_active_perception.io_utils import atomic_write_bytes, atomic_write_json
from social_active_perception.learning.networks import DQNNet
from social_active_perception.learning.state import STATE_SHAPE

CHECKPOINT_FORMAT = "social_active_perception.learning.dqn.v1"


@dataclass
class DQNConfig:
    """Table 5.20 plus the unstated parts (``config/learning.yaml`` section ``dqn``)."""

    gamma: float = 0.999
    total_steps: int = 150_000
    batch_size: int = 16
    lr: float = 1e-3
    eps_start: float = 1.0
    eps_end: float = 0.1
    eps_decay_steps: int = 80_000
    replay_capacity: int = 20_000        # transitions (~5 kB each); not in the thesis
    learning_starts: int = 500           # random transitions before the first update
    train_every: int = 1                 # env steps per gradient step
    target_update: int = 1000            # steps between target-network copies
    grad_clip: float = 10.0              # max gradient norm
    reward_scale: float = 1.0            # rewards are multiplied by this for learning (1 = thesis)
    hidden: List[int] = field(default_factory=lambda: [256, 128, 64])
    coord_scale: float = 0.04            # 1 / 25 m
    checkpoint_every: int = 5000
    log_every: int = 100
    seed: int = 0

    @classmethod
    def from_dict(cls, d: Optional[Dict[str, Any]]) -> DQNConfig:
        d = dict(d or {})
        names = {f.name for f in fields(cls)}
        bad = sorted(set(d) - names)
        if bad:
            raise ValueError("dqn config: unknown key(s) %s (allowed: %s)" % (bad, sorted(names)))
        return cls(**d)

    def epsilon(self, step: int) -> float:
        """Linear decay ``eps_start -> eps_end`` over ``eps_decay_steps``, then constant."""
        frac = min(1.0, max(0.0, step / float(max(1, self.eps_decay_steps))))
        return self.eps_start + frac * (self.eps_end - self.eps_start)


class ReplayMemory:
    """Uniform replay of (s, a, r, s', done) in preallocated float32 arrays."""

    def __init__(self, capacity: int, state_shape=STATE_SHAPE) -> None:
        self.capacity = int(capacity)
        self.s = np.zeros((self.capacity,) + tuple(state_shape), dtype=np.float32)
        self.s2 = np.zeros_like(self.s)
        self.a = np.zeros(self.capacity, dtype=np.int64)
        self.r = np.zeros(self.capacity, dtype=np.float32)
        self.done = np.zeros(self.capacity, dtype=np.float32)
        self.n = 0
        self.pos = 0

    def __len__(self) -> int:
        return self.n

    def push(self, s, a, r, s2, done) -> None:
        i = self.pos
        self.s[i], self.a[i], self.r[i], self.s2[i], self.done[i] = s, a, r, s2, float(done)
        self.pos = (i + 1) % self.capacity
        self.n = min(self.n + 1, self.capacity)

    def sample(self, rng: np.random.Generator, batch: int):
        idx = rng.integers(0, self.n, size=batch)
        return (torch.from_numpy(self.s[idx]), torch.from_numpy(self.a[idx]), torch.from_numpy(self.r[idx]),
                torch.from_numpy(self.s2[idx]), torch.from_numpy(self.done[idx]))


class DQNAgent:
    """Online + target :class:`DQNNet`, epsilon-greedy acting, one optimisation step per call."""

    def __init__(self, cfg: DQNConfig, n_actions: int = 4) -> None:
        self.cfg = cfg
        self.n_actions = n_actions
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(cfg.seed)
            self.net = DQNNet(STATE_SHAPE[0], cfg.hidden, n_actions, cfg.coord_scale)
        self.target = DQNNet(STATE_SHAPE[0], cfg.hidden, n_actions, cfg.coord_scale)
        self.target.load_state_dict(self.net.state_dict())
        self.target.eval()
        self.optim = torch.optim.Adam(self.net.parameters(), lr=cfg.lr)
        self.updates = 0

    def q_values(self, states: np.ndarray) -> np.ndarray:
        self.net.eval()
        with torch.no_grad():
            q = self.net(torch.as_tensor(np.asarray(states, dtype=np.float32).reshape((-1,) + STATE_SHAPE)))
        return q.numpy()

    def act(self, state: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
        if rng.random() < epsilon:
            return int(rng.integers(self.n_actions))
        return int(np.argmax(self.q_values(state)[0]))

    def optimize(self, batch) -> float:
        s, a, r, s2, done = batch
        self.net.train()
        q = self.net(s).gather(1, a.view(-1, 1)).squeeze(1)
        with torch.no_grad():
            q2 = self.target(s2).max(dim=1).values
            y = r * self.cfg.reward_scale + self.cfg.gamma * (1.0 - done) * q2
        loss = F.smooth_l1_loss(q, y)
        self.optim.zero_grad()
        loss.backward()
        if self.cfg.grad_clip > 0:
            torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.cfg.grad_clip)
        self.optim.step()
        self.updates += 1
        if self.updates % self.cfg.target_update == 0:
            self.sync_target()
        return float(loss.item())

    def sync_target(self) -> None:
        self.target.load_state_dict(self.net.state_dict())


# ---------------------------------------------------------------------------- checkpoints
def save_checkpoint(path: str, agent: DQNAgent, step: int, meta: Dict[str, Any], with_optimizer: bool = True) -> None:
    """Atomic ``torch.save`` of state dicts + primitive metadata (loadable with weights_only=True)."""
    obj = {"format": CHECKPOINT_FORMAT, "step": int(step), "config": asdict(agent.cfg), "meta": dict(meta),
           "n_actions": int(agent.n_actions), "net": agent.net.state_dict(), "target": agent.target.state_dict(),
           "updates": int(agent.updates)}
    if with_optimizer:
        obj["optim"] = agent.optim.state_dict()
    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


def export_model(src: str, dst: str) -> None:
    """Inference copy of a checkpoint: online network + config + metadata (no target, no optimizer)."""
    ck = load_checkpoint(src)
    obj = {k: ck[k] for k in ("format", "step", "config", "meta", "n_actions", "net", "updates") if k in ck}
    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(dst, buf.getvalue())


def load_checkpoint(path: str) -> Dict[str, Any]:
    obj = torch.load(path, map_location="cpu", weights_only=True)
    if obj.get("format") != CHECKPOINT_FORMAT:
        raise ValueError("%s: not a DQN checkpoint (format %r)" % (path, obj.get("format")))
    return obj


def agent_from_checkpoint(path: str) -> DQNAgent:
    ck = load_checkpoint(path)
    agent = DQNAgent(DQNConfig.from_dict(ck["config"]), int(ck["n_actions"]))
    agent.net.load_state_dict(ck["net"])
    agent.target.load_state_dict(ck.get("target", ck["net"]))
    if "optim" in ck:
        agent.optim.load_state_dict(ck["optim"])
    agent.updates = int(ck.get("updates", 0))
    agent.net.eval()
    return agent


# ---------------------------------------------------------------------------- training
STEP_FIELDS = ["step", "loss", "epsilon", "updates", "steps_per_s"]
EPISODE_FIELDS = ["episode", "step", "reward", "length", "people_found", "n_true_people", "done_reason"]


def _truncate_csv(path: str, fields_: Sequence[str], max_step: int) -> int:
    """Keep the header and the rows with ``step <= max_step`` (after a resume); returns rows kept."""
    if not os.path.exists(path):
        return 0
    with open(path, encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r.get("step") and int(float(r["step"])) <= max_step]
    out = io.StringIO()
    w = csv.DictWriter(out, fieldnames=list(fields_))
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in fields_})
    atomic_write_bytes(path, out.getvalue().encode("utf-8"))
    return len(rows)


class _CsvAppender:
    def __init__(self, path: str, fields_: Sequence[str]) -> None:
        new = not os.path.exists(path) or os.path.getsize(path) == 0
        self.f = open(path, "a", encoding="utf-8", newline="")
        self.w = csv.DictWriter(self.f, fieldnames=list(fields_))
        if new:
            self.w.writeheader()

    def write(self, row: Dict[str, Any]) -> None:
        self.w.writerow(row)
        self.f.flush()

    def close(self) -> None:
        self.f.close()


def train(env, cfg: DQNConfig, out_dir: str, meta: Optional[Dict[str, Any]] = None, resume: bool = True,
          progress: bool = True, total_steps: Optional[int] = None,
          on_checkpoint: Optional[Callable[[int], None]] = None) -> Dict[str, Any]:
    """Train on a gymnasium ``env`` (single env or a SAME_STEP vector env); see module docstring.

    Writes ``out_dir/{checkpoint.pt, final.pt, steps.csv, episodes.csv, learning_curves.png,
    summary.json}``. Returns the summary.
    """
    torch.set_num_threads(1)
    os.makedirs(out_dir, exist_ok=True)
    total = int(total_steps or cfg.total_steps)
    ck_path = os.path.join(out_dir, "checkpoint.pt")
    agent = DQNAgent(cfg, int(getattr(env, "single_action_space", env.action_space).n))
    step, episode = 0, 0
    if resume and os.path.exists(ck_path):
        ck = load_checkpoint(ck_path)
        agent = agent_from_checkpoint(ck_path)
        step = int(ck["step"])
        episode = int(ck["meta"].get("episodes", 0))
    steps_csv = os.path.join(out_dir, "steps.csv")
    eps_csv = os.path.join(out_dir, "episodes.csv")
    if step:
        _truncate_csv(steps_csv, STEP_FIELDS, step)
        episode = _truncate_csv(eps_csv, EPISODE_FIELDS, step)
    else:
        for p in (steps_csv, eps_csv):
            if os.path.exists(p):
                os.remove(p)
    log_steps = _CsvAppender(steps_csv, STEP_FIELDS)
    log_eps = _CsvAppender(eps_csv, EPISODE_FIELDS)
    rng = np.random.default_rng([cfg.seed, step])
    memory = ReplayMemory(cfg.replay_capacity)
    vector = hasattr(env, "num_envs")
    n_envs = int(env.num_envs) if vector else 1
    obs, _ = env.reset(seed=int(cfg.seed * 100_003 + step))
    obs = np.asarray(obs, dtype=np.float32).reshape((n_envs,) + STATE_SHAPE)
    ep_reward = np.zeros(n_envs)
    ep_len = np.zeros(n_envs, dtype=np.int64)
    losses: List[float] = []
    t0, s0 = time.time(), step
    start_step = step
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, initial=step, desc="train_dqn", unit="step", dynamic_ncols=True)
    meta = dict(meta or {})
    last_rewards: List[float] = []
    try:
        while step < total:
            eps = cfg.epsilon(step)
            if rng.random() < eps:
                actions = rng.integers(agent.n_actions, size=n_envs)
            else:
                actions = np.argmax(agent.q_values(obs), axis=1)
            if vector:
                obs2, rew, term, trunc, infos = env.step(actions)
                final_obs = infos.get("final_obs")
            else:
                o2, r, te, tr, info = env.step(int(actions[0]))
                obs2, rew, term, trunc = o2[None], np.array([r]), np.array([te]), np.array([tr])
                infos = {k: np.array([v]) for k, v in info.items()}
                final_obs = None
            obs2 = np.asarray(obs2, dtype=np.float32).reshape((n_envs,) + STATE_SHAPE)
            for i in range(n_envs):
                done = bool(term[i] or trunc[i])
                nxt = obs2[i]
                if vector and done and final_obs is not None:
                    nxt = np.asarray(final_obs[i], dtype=np.float32)
                memory.push(obs[i], int(actions[i]), float(rew[i]), nxt, bool(term[i]))
                ep_reward[i] += float(rew[i])
                ep_len[i] += 1
                step += 1
                if done:
                    episode += 1
                    fi = infos["final_info"][i] if vector and "final_info" in infos else {
                        k: v[i] for k, v in infos.items()}
                    log_eps.write({"episode": episode, "step": step, "reward": round(float(ep_reward[i]), 3),
                                   "length": int(ep_len[i]), "people_found": int(fi.get("people_found", 0)),
                                   "n_true_people": int(fi.get("n_true_people", 0)),
                                   "done_reason": str(fi.get("done_reason", ""))})
                    last_rewards = (last_rewards + [float(ep_reward[i])])[-20:]
                    ep_reward[i], ep_len[i] = 0.0, 0
            if not vector and bool(term[0] or trunc[0]):
                o, _ = env.reset()
                obs2 = np.asarray(o, dtype=np.float32)[None]
            obs = obs2
            if len(memory) >= max(cfg.learning_starts, cfg.batch_size) and step % cfg.train_every < n_envs:
                losses.append(agent.optimize(memory.sample(rng, cfg.batch_size)))
            if bar is not None:
                bar.update(n_envs)
            if step // cfg.log_every != (step - n_envs) // cfg.log_every:
                rate = (step - s0) / max(1e-9, time.time() - t0)
                log_steps.write({"step": step, "loss": round(float(np.mean(losses)), 6) if losses else "",
                                 "epsilon": round(eps, 5), "updates": agent.updates, "steps_per_s": round(rate, 2)})
                if bar is not None:
                    bar.set_postfix(loss="%.3g" % (np.mean(losses) if losses else float("nan")), eps="%.2f" % eps,
                                    R="%.0f" % (np.mean(last_rewards) if last_rewards else float("nan")))
                losses = []
            if step // cfg.checkpoint_every != (step - n_envs) // cfg.checkpoint_every:
                save_checkpoint(ck_path, agent, step, dict(meta, episodes=episode))
                if on_checkpoint is not None:
                    on_checkpoint(step)
    finally:
        if bar is not None:
            bar.close()
        log_steps.close()
        log_eps.close()
    elapsed = time.time() - t0
    save_checkpoint(ck_path, agent, step, dict(meta, episodes=episode))
    save_checkpoint(os.path.join(out_dir, "final.pt"), agent, step, dict(meta, episodes=episode), with_optimizer=False)
    summary = {"steps": step, "episodes": episode, "steps_this_run": step - start_step,
               "wall_time_s": round(elapsed, 1), "steps_per_s": round((step - start_step) / max(1e-9, elapsed), 2),
               "config": asdict(cfg), "meta": meta}
    atomic_write_json(os.path.join(out_dir, "summary.json"), summary)
    plot_learning_curves(out_dir)
    return summary


def read_csv(path: str) -> List[Dict[str, str]]:
    if not os.path.exists(path):
        return []
    with open(path, encoding="utf-8") as f:
        return list(csv.DictReader(f))


def moving_average(x: Sequence[float], window: int = 10) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return x
    w = max(1, min(int(window), x.size))
    c = np.cumsum(np.insert(x, 0, 0.0))
    out = np.empty_like(x)
    for i in range(x.size):  # loop over episodes (hundreds), not over points
        lo = max(0, i - w + 1)
        out[i] = (c[i + 1] - c[lo]) / (i + 1 - lo)
    return out


def plot_learning_curves(out_dir: str, random_reward: Optional[float] = None, path: Optional[str] = None) -> str:
    """Figs 5.37 / 5.38: loss per logged step and reward per episode (+ moving average, random line)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [r for r in read_csv(os.path.join(out_dir, "steps.csv")) if r.get("loss")]
    eps = read_csv(os.path.join(out_dir, "episodes.csv"))
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    if steps:
        x = [int(r["step"]) for r in steps]
        y = [float(r["loss"]) for r in steps]
        axes[0].plot(x, y, lw=0.6, color="tab:blue", label="loss (mean per %s steps)" % "log interval")
        axes[0].plot(x, moving_average(y, 10), color="tab:red", label="moving average (10)")
        axes[0].set_yscale("log")
    axes[0].set_xlabel("step")
    axes[0].set_title("DQN loss (Fig 5.37)")
    axes[0].legend()
    if eps:
        x = [int(r["step"]) for r in eps]
        y = [float(r["reward"]) for r in eps]
        axes[1].plot(x, y, lw=0.5, color="tab:blue", alpha=0.6, label="episode reward")
        axes[1].plot(x, moving_average(y, 20), color="tab:red", label="moving average (20)")
    if random_reward is not None and math.isfinite(random_reward):
        axes[1].axhline(random_reward, color="k", ls="--", label="random policy (mean)")
    axes[1].set_xlabel("step")
    axes[1].set_title("DQN episode reward (Fig 5.38)")
    axes[1].legend()
    fig.tight_layout()
    path = path or os.path.join(out_dir, "learning_curves.png")
    buf = io.BytesIO()
    fig.savefig(buf, dpi=90, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path
