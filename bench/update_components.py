"""What the PPO update's design choices buy, measured side by side in one run.

The production update (``curriculum_rl.train.ppo.PPO.update``, TorchRL ``ClipPPOLoss`` over our
sequence-mode LSTM actor and critic) on one Baoding-shaped batch (16 envs x 128 steps, 86
observations, 39 actions), in variants that each undo one choice:

* **ours** -- episodes cut inside a minibatch's rows: segments of similar length run side by
  side in a few padded ``nn.LSTM`` calls (``length_buckets``); fused Adam;
* **one padded call** -- every segment padded to the longest, one call per minibatch;
* **per-step loop** -- where an episode starts inside a row, the LSTM steps one time step at a
  time (what sb3-contrib's ``RecurrentPPO`` does, the cause of its 37 frames/s update);
* **critic thread** -- an addition rather than an undone choice, and the trainer's default
  (``algo.update_threads=2``): the critic's loss forward and backward on a second thread beside
  the actor's (the other rows run on one);
* **Adam foreach** / **Adam for-loop** -- PyTorch's default multi-tensor and the per-tensor
  Adam instead of the fused kernel.

Episode starts follow the first SDS stage early in training (episode lengths drawn
geometrically, mean ``--episode-length`` steps, 21 by default as measured in the first batches of a
Baoding run). Variants run interleaved for ``--rounds`` rounds of one epoch each (same batch,
same minibatch order per round); the table gives the median ms per minibatch, the update's
frames/s at 10 epochs and the time relative to ours. One torch thread (the trainer's default).
Then, per minibatch shape (T, B) = (32, 1), (16, 2), (128, 8), (200, 16):

* the recurrent core: the fused C++ LSTM (``algo.recurrent_core=fused``,
  ``curriculum_rl/models/lstm_core.py``) against ``nn.LSTM``, forward and backward of the actor's
  and the critic's LSTM layers as the update runs them (normalised observations without
  gradient, a loss on the outputs), with the largest relative difference of their gradients;
* a whole minibatch step (both networks, TorchRL's loss, clip, Adam) with the fused core against
  ``nn.LSTM``;
* a whole minibatch step with the critic thread against one thread. The critic thread needs a
  second core that nothing else uses while the update runs; on a loaded machine it measures the
  contention.

The rows above use the trainer's default core (``auto``: fused where it builds).

Usage::

    python bench/update_components.py            # ~2 minutes
    python bench/update_components.py --settings b --rounds 3
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import torch
from tensordict import TensorDict

from curriculum_rl.models import lstm_core, recurrent
from curriculum_rl.models.lstm_core import run_lstm
from curriculum_rl.models.normalization import RunningMeanStd
from curriculum_rl.models.policy import CollectorPolicy
from curriculum_rl.models.recurrent import RecurrentActor, RecurrentCritic, RecurrentTrunk
from curriculum_rl.train.ppo import PPO

NUM_ENVS, STEPS, OBS, ACT, EPOCHS = 16, 128, 86, 39, 10
SETTINGS = {"a": (32, 32), "b": (1024, 128)}  # minibatch frames, sequence length
LABELS = {
    "a": "(a) Table 2: minibatch 32 (1 x 32)",
    "b": "(b) throughput preset: minibatch 1024 (8 x 128)",
}
PPO_SETTINGS = {
    "lr": 2.55673e-5,
    "clip_epsilon": 0.3,
    "entropy_coeff": 3.62109e-6,
    "critic_coeff": 0.835671,
    "gamma": 0.99,
    "gae_lambda": 0.9,
    "max_grad_norm": 0.7,
    "epochs": 1,
}


def make_batch(
    mean_length: float, seed: int, num_envs: int = NUM_ENVS, steps_per_env: int = STEPS
) -> tuple[TensorDict, RecurrentActor, RecurrentCritic]:
    """A collected-looking batch: the collection policy run step by step over random
    observations with episode starts, so the stored recurrent states are the true ones."""
    g = torch.Generator().manual_seed(seed)
    norm = RunningMeanStd(OBS, clip=10.0)
    actor = RecurrentActor(norm, OBS, ACT)
    critic = RecurrentCritic(norm, OBS, 256, (256, 256))
    policy = CollectorPolicy(actor, critic)
    p_start = 1.0 / mean_length
    h = {k: torch.zeros(num_envs, 1, 256) for k in ("actor_h", "actor_c", "critic_h", "critic_c")}
    steps = []
    for t in range(steps_per_env):
        is_init = torch.rand(num_envs, 1, generator=g) < p_start
        if t == 0:
            is_init[:] = True
        td = TensorDict(
            {"observation": torch.randn(num_envs, OBS, generator=g), "is_init": is_init, **h},
            batch_size=[num_envs],
        )
        policy(td)
        h = {k: td.get(("next", k)) for k in h}
        steps.append(td.exclude("next"))
    batch = torch.stack(steps, dim=1)
    set_core(actor, critic, "auto")  # the trainer's default (build_networks)
    batch.set("advantage", torch.randn(num_envs, steps_per_env, 1, generator=g))
    batch.set("value_target", torch.randn(num_envs, steps_per_env, 1, generator=g))
    return batch, actor, critic


ORIGINAL_SEQUENCE = RecurrentTrunk.sequence


def per_step_sequence(self: RecurrentTrunk, obs, h, c, is_init):  # noqa: ANN001, ANN202
    """Sequence mode as sb3-contrib runs it: one plain call when no episode starts inside the
    rows, otherwise one LSTM step per time step (state zeroed at episode starts)."""
    b, t = obs.shape[:2]
    is_init = is_init.reshape(b, t)
    if not is_init[:, 1:].any():
        return ORIGINAL_SEQUENCE(self, obs, h, c, is_init)
    hs, cs = h[:, 0], c[:, 0]
    outs = []
    for i in range(t):
        features, _, hs, cs = self.step(obs[:, i], hs, cs, is_init[:, i])
        outs.append(features)
    return torch.stack(outs, dim=1)


@contextmanager
def variant(name: str, ppo: PPO) -> Iterator[None]:
    """Undo one design choice for the duration of the block."""
    cost, optimizer = recurrent._CALL_COST, ppo.optimizer
    try:
        if name == "one padded call":
            recurrent._CALL_COST = 10**12
        elif name == "per-step loop":
            RecurrentTrunk.sequence = per_step_sequence
        elif name == "critic thread":
            ppo.apply_settings({"update_threads": 2})
        elif name in ("Adam foreach", "Adam for-loop"):
            ppo.optimizer = torch.optim.Adam(
                ppo.parameters,
                lr=optimizer.defaults["lr"],
                eps=optimizer.defaults["eps"],
                foreach=name == "Adam foreach",
            )
        yield
    finally:
        recurrent._CALL_COST, ppo.optimizer = cost, optimizer
        RecurrentTrunk.sequence = ORIGINAL_SEQUENCE
        ppo.apply_settings({"update_threads": 1})


VARIANTS = (
    "ours",
    "critic thread",
    "one padded call",
    "per-step loop",
    "Adam foreach",
    "Adam for-loop",
)


def time_epoch(update: Callable[[], dict], seed: int) -> tuple[float, int]:
    torch.manual_seed(seed)  # the same minibatch order for every variant in a round
    t = time.perf_counter()
    stats = update()
    return time.perf_counter() - t, int(stats["train/updates"])


def run(setting: str, rounds: int, mean_length: float) -> None:
    minibatch, seq = SETTINGS[setting]
    batch, actor, critic = make_batch(mean_length, seed=0)
    starts = int(batch.get("is_init")[:, 1:].sum())
    ppo = PPO(actor, critic, {**PPO_SETTINGS, "minibatch_size": minibatch, "sequence_length": seq})
    update = lambda: ppo.update(batch)  # noqa: E731
    with variant("ours", ppo):
        time_epoch(update, 0)  # warm-up
    per_mb: dict[str, list[float]] = {v: [] for v in VARIANTS}
    for r in range(rounds):
        for name in VARIANTS:
            with variant(name, ppo):
                seconds, count = time_epoch(update, r + 1)
            per_mb[name].append(seconds / count)
    print(
        f"\n{LABELS[setting]}; {starts} episode starts inside the batch's rows "
        f"(mean episode length {mean_length:g})"
    )
    print(f"    {'variant':<18}{'ms/minibatch':>14}{'frames/s':>10}{'time/ours':>11}")
    ours = statistics.median(per_mb["ours"])
    for name in VARIANTS:
        t = statistics.median(per_mb[name])
        print(f"    {name:<18}{t * 1e3:>14.1f}{minibatch / (EPOCHS * t):>10.0f}{t / ours:>10.2f}x")


SHAPES = ((32, 1), (16, 2), (128, 8), (200, 16))  # (T, B) of a minibatch


def core_ratios(rounds: int, input_grad: bool = False) -> None:
    """The fused core against nn.LSTM on the actor's and critic's LSTM layers, interleaved.
    ``input_grad``: the input needs its gradient too (the update's observations do not)."""
    if lstm_core.fused_core() is None:
        print(f"\nrecurrent core: unavailable here ({lstm_core.fused_core_unavailable()})")
        return
    what = "with the input's gradient" if input_grad else "as the update runs them"
    print(f"\nrecurrent core (fused C++ LSTM) against nn.LSTM, LSTM layers only, {what}:")
    for steps, envs in SHAPES:
        native, fused, error = core_ratio(steps, envs, rounds, input_grad)
        print(
            f"    recurrent core vs nn.LSTM at ({steps}, {envs}): {native / fused:.2f}x "
            f"(fwd+bwd, actor+critic; {native * 1e3:.2f} -> {fused * 1e3:.2f} ms; "
            f"gradients equal to {error:.0e})"
        )


def core_ratio(
    steps: int, envs: int, rounds: int, input_grad: bool, reps: int = 10
) -> tuple[float, float, float]:
    """``(nn.LSTM s, fused s, largest relative gradient difference)`` at one shape."""
    torch.manual_seed(0)
    layers = [torch.nn.LSTM(OBS, 256, batch_first=True) for _ in range(2)]  # actor's, critic's
    x = torch.randn(envs, steps, OBS, requires_grad=input_grad)
    state = (0.1 * torch.randn(1, envs, 256), 0.1 * torch.randn(1, envs, 256))

    def step(core: str) -> list[torch.Tensor]:
        for layer in layers:
            layer.zero_grad(set_to_none=True)
        loss = sum(run_lstm(layer, x, state, core).square().sum() for layer in layers)
        loss.backward()
        return [p.grad for layer in layers for p in layer.parameters()]

    error = max(
        float((a - b).abs().max() / a.abs().max())
        for a, b in zip(step("native"), step("fused"), strict=True)
    )
    times: dict[str, list[float]] = {"native": [], "fused": []}
    for _ in range(rounds):
        for core in times:
            t = time.perf_counter()
            for _ in range(reps):
                step(core)
            times[core].append((time.perf_counter() - t) / reps)
    return statistics.median(times["native"]), statistics.median(times["fused"]), error


def set_core(actor: RecurrentActor, critic: RecurrentCritic, core: str) -> None:
    actor.trunk.core = critic.trunk.core = core


def step_ratios(rounds: int, mean_length: float, reps: int = 20) -> None:
    """One minibatch step with the fused core against nn.LSTM at each shape, interleaved."""
    if lstm_core.fused_core() is None:
        return
    print("\nminibatch step (critic thread), fused core against nn.LSTM:")
    for steps, envs in SHAPES:
        batch, actor, critic = make_batch(mean_length, seed=1, num_envs=envs, steps_per_env=steps)
        settings = {**PPO_SETTINGS, "minibatch_size": steps * envs, "sequence_length": steps}
        ppo = PPO(actor, critic, {**settings, "update_threads": 2})
        times: dict[str, list[float]] = {"native": [], "fused": []}
        for r in range(rounds + 1):
            for core in times:
                set_core(actor, critic, core)
                t = time.perf_counter()
                for _ in range(reps):
                    ppo.update(batch)
                if r:  # round 0 warms up
                    times[core].append((time.perf_counter() - t) / reps)
        native, fused = statistics.median(times["native"]), statistics.median(times["fused"])
        print(
            f"    fused core vs nn.LSTM, minibatch step at ({steps}, {envs}): "
            f"{native / fused:.2f}x ({native * 1e3:.1f} -> {fused * 1e3:.1f} ms)"
        )


def thread_ratios(rounds: int, mean_length: float, reps: int = 20) -> None:
    """One minibatch step (actor and critic forward and backward, gradient clip, Adam) at each
    minibatch shape, with the critic on a second thread against one thread, interleaved."""
    print("\ncritic thread (algo.update_threads=2) against one thread, per minibatch step:")
    for steps, envs in SHAPES:
        batch, actor, critic = make_batch(mean_length, seed=1, num_envs=envs, steps_per_env=steps)
        settings = {**PPO_SETTINGS, "minibatch_size": steps * envs, "sequence_length": steps}
        ppo = PPO(actor, critic, settings)
        times: dict[int, list[float]] = {1: [], 2: []}
        for r in range(rounds + 1):
            for threads in (1, 2):
                ppo.apply_settings({"update_threads": threads})
                t = time.perf_counter()
                for _ in range(reps):
                    ppo.update(batch)
                if r:  # round 0 warms up
                    times[threads].append((time.perf_counter() - t) / reps)
        one, two = statistics.median(times[1]), statistics.median(times[2])
        print(
            f"    critic thread vs one thread at ({steps}, {envs}): {one / two:.2f}x "
            f"(fwd+bwd, actor+critic; {one * 1e3:.1f} -> {two * 1e3:.1f} ms)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--settings", nargs="*", default=["a", "b"], choices=list(SETTINGS))
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--episode-length", type=float, default=21.0)
    parser.add_argument(
        "--no-shapes", action="store_true", help="skip the per-shape core and thread ratios"
    )
    parser.add_argument(
        "--input-grad",
        action="store_true",
        help="time the core with the LSTM input's gradient too (a layer inside a larger network)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    started = time.time()
    for setting in args.settings:
        run(setting, args.rounds, args.episode_length)
    if not args.no_shapes:
        core_ratios(args.rounds, args.input_grad)
        step_ratios(args.rounds, args.episode_length)
        thread_ratios(args.rounds, args.episode_length)
    print(f"\ntotal {time.time() - started:.0f} s")


if __name__ == "__main__":
    main()
