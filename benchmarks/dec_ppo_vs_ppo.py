"""DecPPO vs SB3 PPO on the joint onion-sorting env: training throughput and DecPPO's learning curve.

Run ``python -m benchmarks.dec_ppo_vs_ppo [--quick]``.

(a) Throughput. SB3 ``PPO("MlpPolicy")`` with ``net_arch=dict(pi=[64, 64], vf=[64, 64])`` and
``DecPPO("MlpPolicy")`` with the same ``net_arch`` (so *each* of its two actors is pi=[64, 64] on its local
observation, and its centralized critic vf=[64, 64] on the global state) are trained on
``OnionSortingVecEnv`` with the same ``n_envs``, ``n_steps``, ``batch_size`` and ``n_epochs``. Runs alternate
(PPO, DecPPO, PPO, DecPPO, ...); each times one ``learn()`` of a fixed number of steps (model construction
excluded) with ``time.perf_counter``. Reported: median steps/s of each and the median of the per-pair ratios
DecPPO/PPO (goal >= 0.95). DecPPO reads the env's invalid-action masks at every step (it always does when the
env offers them); PPO ignores them. When the ratio is below 0.95 one DecPPO ``learn()`` is profiled with
cProfile and the top functions are saved.

(b) Learning curve. DecPPO (lr 1e-3, 16 envs) on the true reward, several seeds; every ``--eval-every``
rollouts the deterministic policy is evaluated with ``evaluate_team`` (masks, 50 episodes, fixed seed) on a
separate ``OnionSortingVecEnv``. The expert's exact mean return is drawn as a horizontal line.

Writes ``benchmarks/results/dec_ppo_vs_ppo.json`` and ``benchmarks/results/dec_ppo_learning_curve.png``;
``--replot`` redraws the PNG from that JSON alone.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import os
import platform
import pstats
import re
import statistics
import time
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback

from sb3_decairl.evaluation import evaluate_team
from sb3_decairl.dec_ppo import DecPPO
from sb3_decairl.envs.onion.model import OnionSortingExpert
from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

RESULTS = Path(__file__).parent / "results"
NET_ARCH = dict(pi=[64, 64], vf=[64, 64])
CURVE_HPARAMS = dict(learning_rate=1e-3, n_steps=128, batch_size=256, n_epochs=10, ent_coef=0.01)


def n_params(module: th.nn.Module) -> int:
    return int(sum(p.numel() for p in module.parameters()))


def make_model(kind: str, n_envs: int, n_steps: int, batch_size: int, n_epochs: int, seed: int):
    env = OnionSortingVecEnv(n_envs, seed=seed)
    cls = PPO if kind == "ppo" else DecPPO
    return cls(
        "MlpPolicy",
        env,
        n_steps=n_steps,
        batch_size=batch_size,
        n_epochs=n_epochs,
        ent_coef=0.01,
        policy_kwargs=dict(net_arch=NET_ARCH),
        seed=seed,
        device="cpu",
    )


def time_learn(kind: str, steps: int, seed: int, cfg: dict[str, int]) -> float:
    model = make_model(kind, cfg["n_envs"], cfg["n_steps"], cfg["batch_size"], cfg["n_epochs"], seed)
    start = time.perf_counter()
    model.learn(steps)
    return time.perf_counter() - start


def profile_dec_ppo(steps: int, cfg: dict[str, int], top: int = 25) -> str:
    model = make_model("dec_ppo", cfg["n_envs"], cfg["n_steps"], cfg["batch_size"], cfg["n_epochs"], 0)
    profiler = cProfile.Profile()
    profiler.enable()
    model.learn(steps)
    profiler.disable()
    out = io.StringIO()
    stats = pstats.Stats(profiler, stream=out).sort_stats("tottime")
    stats.print_stats(top)
    # Keep paths relative (site-packages/..., sb3_decairl/...) so the committed output names no machine.
    return re.sub(r"/\S*/(site-packages|sb3_decairl)/", r"\1/", out.getvalue())


class CurveCallback(BaseCallback):
    """Deterministic masked evaluation every ``every`` rollouts (and before training)."""

    def __init__(self, every: int, n_episodes: int, eval_seed: int) -> None:
        super().__init__()
        self.every, self.n_episodes, self.eval_seed = every, n_episodes, eval_seed
        self.rollouts = 0
        self.steps: list[int] = []
        self.returns: list[float] = []
        self.eval_env = OnionSortingVecEnv(n_episodes)

    def evaluate(self) -> None:
        result = evaluate_team(self.eval_env, self.model, self.n_episodes, seed=self.eval_seed, use_action_masks=True)
        self.steps.append(int(self.model.num_timesteps))
        self.returns.append(float(result["mean_reward"]))

    def _on_training_start(self) -> None:
        self.evaluate()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        # Called after the rollout is collected and before its update: the evaluation at N steps is of the
        # policy trained on the previous N - n_steps * n_envs steps; the final one follows after learn().
        self.rollouts += 1
        if self.rollouts > 1 and (self.rollouts - 1) % self.every == 0:
            self.evaluate()


def learning_curve(seed: int, steps: int, n_envs: int, every: int, n_episodes: int, eval_seed: int) -> dict[str, Any]:
    model = DecPPO("MlpPolicy", OnionSortingVecEnv(n_envs, seed=seed), seed=seed, device="cpu", **CURVE_HPARAMS)
    callback = CurveCallback(every, n_episodes, eval_seed)
    start = time.perf_counter()
    model.learn(steps, callback=callback)
    elapsed = time.perf_counter() - start
    callback.evaluate()
    return {"seed": seed, "steps": callback.steps, "mean_return": callback.returns, "wall_s_incl_eval": elapsed}


def _curve_title(record: dict[str, Any]) -> str:
    """What the learning curve shows: seeds, budget, hyperparameters and how each point was measured."""
    hp, ev, curves = record["hparams"], record["eval"], record["curves"]
    seeds = ", ".join(str(c["seed"]) for c in curves)
    budget = max(c["steps"][-1] for c in curves)
    return (f"DecPPO on onion sorting, true reward: {len(curves)} seed{'s' if len(curves) > 1 else ''} ({seeds}), "
            f"{budget:,} env steps each\nlr {hp['learning_rate']:g}, {hp['n_envs']} envs x {hp['n_steps']} steps per rollout\n"
            f"every {ev['every_rollouts']} rollouts: mean of {ev['n_episodes']} deterministic episodes with action masks "
            f"(eval seed {ev['seed']})")


def plot(record: dict[str, Any], path: Path) -> None:
    """DecPPO's evaluation return against env steps, one line per seed, with the expert's exact mean return."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import StrMethodFormatter

    expert = record["expert_mean_return"]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for c in record["curves"]:
        ax.plot(c["steps"], c["mean_return"], marker=".", label=f"DecPPO seed {c['seed']}")
    ax.axhline(expert, color="k", ls="--", label=f"scripted expert {expert:.2f} (exact mean)")
    ax.axhline(0.9 * expert, color="gray", ls=":", label="90% of the expert")
    ax.set_xlabel("env steps (all envs together)")
    ax.set_ylabel("mean episode return (reward per episode)")
    ax.xaxis.set_major_formatter(StrMethodFormatter("{x:,.0f}"))
    ax.set_title(_curve_title(record), fontsize=9)
    ax.legend(loc="lower right", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def replot() -> None:
    """Redraw the learning curve from the committed JSON (no training)."""
    record = json.loads((RESULTS / "dec_ppo_vs_ppo.json").read_text())["learning_curve"]
    plot(record, RESULTS / "dec_ppo_learning_curve.png")
    print(f"-> {RESULTS / 'dec_ppo_learning_curve.png'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer/shorter runs (smoke test)")
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--n-steps", type=int, default=128)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--n-epochs", type=int, default=10)
    parser.add_argument("--replot", action="store_true", help="only redraw the learning curve from the committed JSON")
    parser.add_argument("--eval-every", type=int, default=2, help="rollouts between curve evaluations")
    args = parser.parse_args()
    if args.replot:
        replot()
        return
    th.set_num_threads(1)

    cfg = dict(n_envs=args.n_envs, n_steps=args.n_steps, batch_size=args.batch_size, n_epochs=args.n_epochs)
    rollout = args.n_envs * args.n_steps
    repeats = 5 if args.quick else 7
    steps = rollout * (2 if args.quick else 6)
    curve_seeds = [0] if args.quick else [0, 1, 2]
    curve_steps = rollout * (8 if args.quick else 24)
    n_eval_episodes = 50

    # ---------------------------------------------------------------- (a) throughput
    ppo = make_model("ppo", **cfg, seed=0)
    dec = make_model("dec_ppo", **cfg, seed=0)
    params = {
        "ppo_total": n_params(ppo.policy),
        "ppo_actor": n_params(ppo.policy.mlp_extractor.policy_net) + n_params(ppo.policy.action_net),
        "ppo_critic": n_params(ppo.policy.mlp_extractor.value_net) + n_params(ppo.policy.value_net),
        "dec_ppo_total": n_params(dec.policy),
        "dec_ppo_actors": n_params(dec.policy.mlp_extractor.actor_nets) + n_params(dec.policy.action_nets),
        "dec_ppo_critic": n_params(dec.policy.mlp_extractor.value_net) + n_params(dec.policy.value_net),
    }
    print(f"params: {params}")
    del ppo, dec
    time_learn("ppo", rollout, 0, cfg)  # warm-up (imports, allocator)
    time_learn("dec_ppo", rollout, 0, cfg)
    times: dict[str, list[float]] = {"ppo": [], "dec_ppo": []}
    for r in range(repeats):
        for kind in ("ppo", "dec_ppo"):
            times[kind].append(time_learn(kind, steps, r, cfg))
        print(
            f"  run {r}: PPO {steps / times['ppo'][-1]:.0f} steps/s, DecPPO {steps / times['dec_ppo'][-1]:.0f} steps/s",
            flush=True,
        )
    sps = {k: [steps / t for t in v] for k, v in times.items()}
    ratios = [d / p for d, p in zip(sps["dec_ppo"], sps["ppo"])]
    median_sps = {k: statistics.median(v) for k, v in sps.items()}
    ratio = statistics.median(ratios)
    print(
        f"throughput ({steps} steps/learn, {repeats} alternating runs each): PPO {median_sps['ppo']:.0f} steps/s, "
        f"DecPPO {median_sps['dec_ppo']:.0f} steps/s, median ratio DecPPO/PPO {ratio:.3f} (goal >= 0.95)"
    )
    profile = None
    if ratio < 0.95:
        profile = profile_dec_ppo(steps, cfg)
        print("ratio below 0.95; cProfile of one DecPPO learn (by tottime):")
        print(profile)

    # ---------------------------------------------------------------- (b) learning curve
    expert = float(OnionSortingExpert().mean_return())
    curves = []
    for seed in curve_seeds:
        curve = learning_curve(seed, curve_steps, 16, args.eval_every, n_eval_episodes, eval_seed=1000)
        first = next((s for s, v in zip(curve["steps"], curve["mean_return"]) if v >= 0.9 * expert), None)
        curve["first_step_at_90pct"] = first
        curves.append(curve)
        print(
            f"curve seed {seed}: final {curve['mean_return'][-1]:.2f} ({curve['mean_return'][-1] / expert:.1%} of "
            f"expert {expert:.2f}), first >= 90% at {first} steps, {curve['wall_s_incl_eval']:.1f} s incl. eval"
        )

    RESULTS.mkdir(parents=True, exist_ok=True)
    out = {
        "config": {
            **cfg,
            "steps_per_learn": steps,
            "repeats": repeats,
            "net_arch": NET_ARCH,
            "ent_coef": 0.01,
            "device": "cpu",
            "torch_threads": th.get_num_threads(),
            "quick": args.quick,
            "note": "DecPPO uses the env's action masks; PPO does not; model construction not timed",
        },
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
        "params": params,
        "throughput": {
            "seconds": times,
            "steps_per_s": sps,
            "median_steps_per_s": median_sps,
            "ratios_dec_ppo_over_ppo": ratios,
            "median_ratio": ratio,
            "goal": 0.95,
            "profile_dec_ppo": profile,
        },
        "learning_curve": {
            "hparams": {**CURVE_HPARAMS, "n_envs": 16},
            "eval": {"n_episodes": n_eval_episodes, "seed": 1000, "deterministic": True, "masks": True,
                     "every_rollouts": args.eval_every},
            "expert_mean_return": expert,
            "curves": curves,
        },
    }
    (RESULTS / "dec_ppo_vs_ppo.json").write_text(json.dumps(out, indent=2))
    plot(out["learning_curve"], RESULTS / "dec_ppo_learning_curve.png")
    print(f"wrote {RESULTS / 'dec_ppo_vs_ppo.json'} and {RESULTS / 'dec_ppo_learning_curve.png'}")


if __name__ == "__main__":
    main()
