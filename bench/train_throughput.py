"""End-to-end training throughput on Baoding's first SDS stage, against its limits and sb3-contrib.

Each measurement runs in its own subprocess (so peak memory is its own), one after the other in
one invocation, and the ratios are computed from that same run:

* **ours**: the production trainer (`curriculum_rl.train.trainer.train`, evaluation off) for a
  few batches; collection, update and end-to-end frames/s from its own ``time/*`` metrics,
  first batch discarded;
* **sb3**: sb3-contrib ``RecurrentPPO`` on the same env through gymnasium
  (``curriculum_rl/BaodingP1-v0`` with the first stage's params, a ``DummyVecEnv`` of the
  setting's envs — on 2 cores faster than subprocesses — and ``VecNormalize`` as in the
  reference), the same PPO settings and networks; collection and update timed around its
  ``collect_rollouts`` and ``train``;
* **update limit**: raw PyTorch forward + backward + fused Adam of the same LSTM actor and
  critic on the same minibatch shapes (no episode resets, no TensorDicts), as frames/s at the
  setting's epochs;
* **physics limit**: raw ``mj_step`` of the setting's envs (first-stage params, uniform random
  actions) on both cores, the better of one process with a 2-thread pool and two processes with
  half the envs each, as control steps/s (mj_step/s ÷ frame skip), with resets at the random
  policy's episode length.

The machine's speed drifts over minutes, so both limits are measured right before and right
after each setting's runs, and each setting's ratios use the means of its own two samples.

Ours runs in two layouts: one process stepping all envs with a 2-thread physics pool, and two
env worker processes (``MultiSyncCollector``) with half the envs each, single-threaded.

Settings: **(a)** the paper's Table 2 (16 envs × 128 steps, minibatch 32 = sequences of 32,
10 epochs, LSTM 256 actor and critic); **(b)** our throughput preset ``algo=throughput``
(64 envs × 128 steps, minibatches of 8 whole env rows × 128 steps = 1,024 frames, 10 epochs);
**(f)**, not run by default, the wall-clock preset ``algo=fast`` (64 envs × 32 steps = Table 2's
2,048-frame batch, minibatches of 16 sequences of 32 steps, 5 epochs); **(a1)**, not run by
default, (a) with a one-thread update (``algo.update_threads=1``; the default 2 runs the
critic's loss on a second thread). The update limit is the one-thread raw-PyTorch one in every
setting, so an update/limit above 1 is what the second thread buys.

Usage::

    python bench/train_throughput.py                 # everything (needs pip install sb3-contrib)
    python bench/train_throughput.py --skip-sb3 --batches 3
    python bench/train_throughput.py --settings b16 b   # what the preset's 64 envs buy
    python bench/train_throughput.py --settings a f --skip-sb3   # algo=fast against Table 2
    python bench/train_throughput.py --settings a1 a     # one update thread against two
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SETTINGS = {
    "a": {
        "algo": "algo=default",
        "minibatch": 32,
        "seq": 32,
        "envs": 16,
        "label": "Table 2: 16 envs, minibatch 32 (1x32), 10 epochs",
    },
    "b": {
        "algo": "algo=throughput",
        "minibatch": 1024,
        "seq": 128,
        "envs": 64,
        "label": "throughput preset: 64 envs, minibatch 1024 (8 rows x 128), 10 epochs",
    },
}
# Not run by default: the wall-clock preset (Table 2's 2,048-frame batches from 64 envs x 32
# steps, minibatches of 16 sequences of 32 steps), for bench/time_to_skill.py's decomposition.
SETTINGS["f"] = {
    "algo": "algo=fast",
    "minibatch": 512,
    "seq": 32,
    "envs": 64,
    "steps": 32,
    "lr": 2.0e-4,
    "epochs": 5,
    "label": "fast preset: 64 envs x 32 steps, minibatch 512 (16 x 32), 5 epochs",
}
# Not run by default: the preset at Table 2's 16 envs, to show what its env count buys.
SETTINGS["b16"] = {
    **SETTINGS["b"],
    "envs": 16,
    "label": "throughput preset at 16 envs: minibatch 1024 (8 rows x 128), 10 epochs",
}
# Not run by default: Table 2 with a one-thread update, as before algo.update_threads=2 (the
# critic's loss on a second thread beside the actor's, the same gradients) became the default.
SETTINGS["a1"] = {
    **SETTINGS["a"],
    "overrides": ["algo.update_threads=1"],
    "label": "Table 2, one update thread (algo.update_threads=1)",
}
STEPS, EPOCHS = 128, 10


def _status_kb(pid: int | str, field: str) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field):
                return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        pass
    return 0


def _descendants(root: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (FileNotFoundError, ProcessLookupError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    out, todo = [], [root]
    while todo:
        pid = todo.pop()
        out += children.get(pid, [])
        todo += children.get(pid, [])
    return out


class TreeMemory:
    """Peak resident memory of this process plus its descendants (env worker processes),
    sampled every 0.2 s; shared pages count once per process, so this is an upper bound."""

    def __init__(self) -> None:
        self.peak_kb = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()

    def _sample(self) -> None:
        me = os.getpid()
        while not self._stop.wait(0.2):
            total = sum(_status_kb(p, "VmRSS:") for p in [me, *_descendants(me)])
            self.peak_kb = max(self.peak_kb, total)

    def peak_gb(self) -> float:
        self._stop.set()
        own_peak = _status_kb("self", "VmHWM:")  # catches spikes between samples
        return max(self.peak_kb, own_peak) / 1024**2


MEMORY: TreeMemory | None = None


def _emit(result: dict) -> None:
    result["peak_rss_gb"] = MEMORY.peak_gb() if MEMORY else _status_kb("self", "VmHWM:") / 1024**2
    print("RESULT " + json.dumps(result))


# --------------------------------------------------------------------------- measurements
def measure_ours(setting: str, batches: int, workers: int, physics_threads: int) -> None:
    import torch

    torch.set_num_threads(1)
    sys.path.insert(0, str(HERE.parent / "tests"))
    from helpers import compose  # the config the CLI would build

    from curriculum_rl.train.run_dir import read_metrics
    from curriculum_rl.train.trainer import train

    num_envs, steps = SETTINGS[setting]["envs"], SETTINGS[setting].get("steps", STEPS)
    frames = num_envs * steps
    batches *= STEPS // steps  # as many frames as a 128-step setting's batches
    with tempfile.TemporaryDirectory() as tmp:
        cfg = compose(
            [
                "task=baoding",
                "curriculum=sds",
                SETTINGS[setting]["algo"],
                "eval.every_frames=0",
                "logger.progress=false",
                "logger.plot=false",
                f"checkpoint.every_frames={10**12}",
                f"collector.num_envs={num_envs}",
                f"algo.steps_per_env={steps}",
                f"collector.rollout_length={steps}",
                f"algo.epochs={SETTINGS[setting].get('epochs', EPOCHS)}",
                f"total_frames={frames * batches}",
                f"collector.workers={workers}",
                f"task.env.physics_threads={physics_threads}",
                *SETTINGS[setting].get("overrides", []),
            ]
        )
        assert (cfg.collector.workers, cfg.task.env.physics_threads) == (workers, physics_threads)
        assert cfg.collector.num_envs == num_envs
        assert (cfg.algo.minibatch_size, cfg.algo.sequence_length) == (
            SETTINGS[setting]["minibatch"],
            SETTINGS[setting]["seq"],
        )
        train(cfg, Path(tmp) / "run")
        m = read_metrics(Path(tmp) / "run" / "metrics.csv")
    skip = 1  # the first batch pays for warm-up
    collect = [v for _, v in m["time/collect_fps"][skip:]]
    update = [v for _, v in m["time/update_fps"][skip:]]
    n = len(collect)
    t_c = sum(frames / v for v in collect)
    t_u = sum(frames / v for v in update)
    _emit(
        {
            "collect_fps": n * frames / t_c,
            "update_fps": n * frames / t_u,
            "e2e_fps": n * frames / (t_c + t_u),
            "batches": n,
        }
    )


def measure_sb3(setting: str, batches: int, physics_threads: int) -> None:
    import numpy as np
    import torch

    torch.set_num_threads(1)
    try:
        from sb3_contrib import RecurrentPPO
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ImportError:
        _emit({"error": "sb3-contrib is not installed (pip install 'curriculum-rl[bench]')"})
        return
    import curriculum_rl_tasks.baoding  # noqa: F401  (registers the gymnasium ids)
    from curriculum_rl.envs.gym_adapter import GymTaskEnv
    from curriculum_rl_tasks.baoding.curricula import sds
    from curriculum_rl_tasks.baoding.env import BaodingEnv
    from curriculum_rl_tasks.baoding.params import BaodingEnvConfig

    params = sds()[0].params
    config = BaodingEnvConfig(physics_threads=1)

    def one(i: int):
        return lambda: GymTaskEnv(lambda n: BaodingEnv(n, params, config, 1000 + i))

    s = SETTINGS[setting]
    venv = VecNormalize(DummyVecEnv([one(i) for i in range(s["envs"])]), gamma=0.99)
    model = RecurrentPPO(
        "MlpLstmPolicy",
        venv,
        n_steps=s.get("steps", STEPS),
        batch_size=s["minibatch"],
        n_epochs=s.get("epochs", EPOCHS),
        learning_rate=s.get("lr", 2.55673e-5),
        gamma=0.99,
        gae_lambda=0.9,
        clip_range=0.3,
        ent_coef=3.62109e-6,
        vf_coef=0.835671,
        max_grad_norm=0.7,
        verbose=0,
        device="cpu",
        policy_kwargs={
            "lstm_hidden_size": 256,
            "enable_critic_lstm": True,
            "net_arch": {"pi": [256, 256], "vf": [256, 256]},
            "log_std_init": -2.0,
            "ortho_init": False,
        },
    )
    times = {"collect": [], "train": []}
    for name in ("collect_rollouts", "train"):
        original = getattr(model, name)

        def timed(*a, _f=original, _k="collect" if name == "collect_rollouts" else "train", **k):
            t = time.perf_counter()
            out = _f(*a, **k)
            times[_k].append(time.perf_counter() - t)
            return out

        setattr(model, name, timed)
    frames = s["envs"] * s.get("steps", STEPS)
    model.learn(total_timesteps=frames * batches * (STEPS // s.get("steps", STEPS)))
    t_c, t_u = sum(times["collect"][1:]), sum(times["train"][1:])
    n = len(times["train"][1:])
    _emit(
        {
            "collect_fps": len(times["collect"][1:]) * frames / t_c,
            "update_fps": n * frames / t_u,
            "e2e_fps": n * frames / (t_c + t_u),
            "batches": n,
            "note": f"{np.mean(times['train'][1:]):.1f} s per update",
        }
    )


def measure_update_limit(setting: str, repeats: int) -> None:
    import torch
    from torch import nn

    torch.set_num_threads(1)
    s = SETTINGS[setting]
    rows, length = s["minibatch"] // s["seq"], s["seq"]

    def net(out: int) -> nn.ModuleDict:
        return nn.ModuleDict(
            {
                "lstm": nn.LSTM(86, 256, batch_first=True),
                "mlp": nn.Sequential(
                    nn.Linear(256, 256),
                    nn.ReLU(),
                    nn.Linear(256, 256),
                    nn.ReLU(),
                    nn.Linear(256, out),
                ),
            }
        )

    actor, critic = net(39), net(1)
    log_std = nn.Parameter(torch.full((39,), -2.0))
    params = [*actor.parameters(), *critic.parameters(), log_std]
    opt = torch.optim.Adam(params, lr=2.5e-5, eps=1e-5, fused=True)
    obs, act = torch.randn(rows, length, 86), torch.randn(rows, length, 39)
    adv, ret, old = torch.randn(rows, length), torch.randn(rows, length), torch.randn(rows, length)
    h0 = torch.zeros(1, rows, 256)

    def step() -> None:
        y, _ = actor["lstm"](obs, (h0, h0))
        dist = torch.distributions.Normal(actor["mlp"](y), log_std.exp())
        ratio = (dist.log_prob(act).sum(-1) - old).exp()
        policy = -torch.min(ratio * adv, ratio.clamp(0.7, 1.3) * adv).mean()
        v, _ = critic["lstm"](obs, (h0, h0))
        value = (critic["mlp"](v).squeeze(-1) - ret).square().mean()
        loss = policy + 0.835671 * value - 3.6e-6 * dist.entropy().mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        nn.utils.clip_grad_norm_(params, 0.7)
        opt.step()

    for _ in range(3):
        step()
    t = time.perf_counter()
    for _ in range(repeats):
        step()
    per_mb = (time.perf_counter() - t) / repeats
    epochs = s.get("epochs", EPOCHS)
    _emit({"ms_per_minibatch": per_mb * 1e3, "update_fps": s["minibatch"] / (epochs * per_mb)})


def measure_physics(num_envs: int, physics_threads: int, steps: int) -> None:
    import numpy as np

    sys.path.insert(0, str(HERE))
    from env_throughput import EnvRunner, RawRunner

    from curriculum_rl.envs.mujoco_batch import ThreadPool
    from curriculum_rl_tasks.baoding.curricula import sds
    from curriculum_rl_tasks.baoding.env import BaodingEnv
    from curriculum_rl_tasks.baoding.params import BaodingEnvConfig

    config = BaodingEnvConfig(physics_threads=physics_threads)
    env = BaodingEnv(num_envs, sds()[0].params, config, 0)
    rng = np.random.default_rng(0)
    runner = EnvRunner(env, rng)
    runner.run(100)
    pool = ThreadPool(physics_threads)
    raw = RawRunner(env, pool, round(float(np.mean(runner.lengths))), rng)
    raw.run(10)
    seconds = raw.run(steps)
    env.close()
    pool.close()
    _emit({"physics_fps": num_envs * steps / seconds})


# ------------------------------------------------------------------------------- driver
def _child(args: list[str]) -> dict:
    return _wait(_spawn(args))


def _spawn(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, __file__, "--child", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate()
    for line in out.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return {"error": (err.strip().splitlines() or ["no output"])[-1]}


def physics_limit(num_envs: int, steps: int) -> tuple[float, str]:
    """The best raw physics rate of ``num_envs`` envs on both cores: one process with a 2-thread
    pool, or two processes with half the envs each, single-threaded, run at the same time."""
    pool = _child(["physics", str(num_envs), "2", str(steps)]).get("physics_fps", 0.0)
    pair = [_spawn(["physics", str(num_envs // 2), "1", str(steps)]) for _ in range(2)]
    split = sum(_wait(p).get("physics_fps", 0.0) for p in pair)
    print(
        f"physics, {num_envs} envs: 1 process x 2 threads {pool:.0f} frames/s; "
        f"2 processes x 1 thread {split:.0f} frames/s"
    )
    return (pool, "pool") if pool >= split else (split, "processes")


# (collector workers, physics threads per worker): in-process with a thread pool, or one env
# worker process per core.
LAYOUTS = ((1, 2), (2, 1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--batches", type=int, default=4, help="PPO batches per trainer run")
    parser.add_argument("--settings", nargs="*", default=["a", "b"], choices=list(SETTINGS))
    parser.add_argument("--skip-sb3", action="store_true")
    parser.add_argument("--child", nargs=argparse.REMAINDER)
    args = parser.parse_args()
    if args.child:
        global MEMORY
        MEMORY = TreeMemory()
        kind, *rest = args.child
        {
            "ours": lambda: measure_ours(rest[0], *map(int, rest[1:4])),
            "sb3": lambda: measure_sb3(rest[0], int(rest[1]), 1),
            "limit": lambda: measure_update_limit(rest[0], int(rest[1])),
            "physics": lambda: measure_physics(*map(int, rest[:3])),
        }[kind]()
        return
    started = time.time()
    # The machine's speed drifts over minutes: each setting's limits are measured right before
    # and right after its runs, and their means are the limits its ratios use.
    rows = []
    for setting in args.settings:
        repeats = "30" if SETTINGS[setting]["minibatch"] < 1024 else "6"
        num_envs = SETTINGS[setting]["envs"]
        samples = [physics_limit(num_envs, 300)[0]]
        before = _child(["limit", setting, repeats])
        ours = {
            f"ours {w}x{t}": _child(["ours", setting, str(args.batches), str(w), str(t)])
            for w, t in LAYOUTS
        }
        sb3 = {} if args.skip_sb3 else _child(["sb3", setting, "3"])
        after = _child(["limit", setting, repeats])
        samples.append(physics_limit(num_envs, 300)[0])
        limit = {
            k: statistics.mean([before.get(k, float("nan")), after.get(k, float("nan"))])
            for k in ("update_fps", "ms_per_minibatch")
        }
        limit["samples"] = [r.get("update_fps", float("nan")) for r in (before, after)]
        physics = statistics.mean(samples[-2:])
        rows.append((setting, limit, ours, sb3, physics, samples[-2:]))
    print(
        f"\n{'':<4}{'':<12}{'collect':>9}{'update':>9}{'e2e':>9}{'peak GB':>9}"
        "   (ours WxT: W env worker processes x T physics threads; peak GB: resident memory of"
        " the measuring process and its workers)"
    )
    for setting, limit, ours, sb3, physics, around in rows:
        print(f"({setting}) {SETTINGS[setting]['label']}")
        for name, r in (*ours.items(), ("sb3", sb3)):
            if not r:
                continue
            if "error" in r:
                print(f"    {name:<12}error: {r['error']}")
                continue
            print(
                f"    {name:<12}{r['collect_fps']:>9.0f}{r['update_fps']:>9.0f}"
                f"{r['e2e_fps']:>9.0f}{r['peak_rss_gb']:>9.2f}"
            )
        u = limit.get("update_fps", float("nan"))
        bound = 1.0 / (1.0 / physics + 1.0 / u)
        print(
            f"    limits: physics {physics:.0f} (mean of {around[0]:.0f} before and "
            f"{around[1]:.0f} after), update {u:.0f} frames/s (mean of "
            f"{limit['samples'][0]:.0f} and {limit['samples'][1]:.0f}; "
            f"{limit.get('ms_per_minibatch', 0):.1f} ms per minibatch), sequential bound "
            f"1/(1/physics + 1/update) {bound:.0f} frames/s"
        )
        for name, r in ours.items():
            if "e2e_fps" not in r:
                continue
            vs_sb3 = f", ours/sb3 {r['e2e_fps'] / sb3['e2e_fps']:.2f}" if sb3.get("e2e_fps") else ""
            print(
                f"    {name}: update/limit {r['update_fps'] / u:.2f} (>= 0.8), "
                f"collect/physics {r['collect_fps'] / physics:.2f} (>= 0.7), "
                f"e2e/bound {r['e2e_fps'] / bound:.2f} (>= 0.7){vs_sb3}"
            )
    print(f"\ntotal {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
