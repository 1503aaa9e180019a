"""imitation's own AIRL with DecPPO as ``gen_algo`` on the onion line: does it learn, and what does it take?

Same demonstrations, generator (DecPPO with DecAIRL's defaults), budget and discriminator batch as DecAIRL's
README run (10k expert pairs, 300k env steps, ``demo_batch_size=1024``, 4 discriminator steps per round), with
imitation's ``BasicShapedRewardNet`` (input ``RunningNorm``) and ``allow_variable_horizon=True`` where episodes can
end early. Variants (``--variants``):

- ``as_is``: imitation's AIRL as a user would call it. Its ``log pi`` in ``D = sigmoid(f - log pi)`` comes from
  ``policy.evaluate_actions(obs, acts)`` without the env's action masks, while the generator acts under them (the
  onion line masks invalid actions), and the generator's reward is ``f`` alone (``f <= 0`` at AIRL's optimum: with
  no entropy term, ending an episode early pays);
- ``masked``: the same with ``log pi`` under the masks the env's ``action_mask_rule`` gives
  (:func:`sb3_decairl.interop.imitation.masked_airl`);
- ``masked_fixed_horizon``: ``masked`` on the onion line without its early end on a wrong placement
  (``terminate_on_negative_reward=False``: every episode lasts 100 steps, which is what imitation's AIRL assumes
  without ``allow_variable_horizon``); the expert's demonstrations are the same (it never places wrongly);
- ``masked_logit``: ``masked`` on the normal onion line, with the generator rewarded by the AIRL logit
  ``f - log pi`` (the paper's eq. 2, DecAIRL's default ``gen_reward="airl"``) instead of imitation's ``f``;
- ``dec_airl``: DecAIRL with its defaults on the same data and budget (the reference).

Reported at the end of the budget: LBA of each agent on every expert-reachable state, adverse interactions there,
the generator's mean training episode length, the true return over 100 masked deterministic episodes (expert:
86.44) and the wall-clock time.

    python -m benchmarks.imitation_airl --seeds 0

Writes ``benchmarks/results/imitation_airl.json`` (``--output`` to change). Needs imitation
(``pip install -e ".[imitation]"``).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time
from typing import Any

import numpy as np

RESULTS = pathlib.Path(__file__).resolve().parent / "results"
AGENTS = ("robot", "human")
VARIANTS = ("as_is", "masked", "masked_fixed_horizon", "masked_logit", "dec_airl")


def _measure(policy_owner: Any, seed: int, episode_lengths: list[float]) -> dict[str, Any]:
    from sb3_decairl.evaluation import evaluate_team
    from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv
    from sb3_decairl.tasks import onion_static_metrics

    static = onion_static_metrics(policy_owner)
    rollout = evaluate_team(OnionSortingVecEnv(16, seed=10_000 + seed), policy_owner, n_episodes=100, seed=10_000 + seed,
                            use_action_masks=True, vec_adverse=lambda venv: venv.last_adverse)
    return {
        **{f"lba_reachable_{a}": float(static[f"lba_reachable_{a}"]) for a in AGENTS},
        "adverse_reachable": int(static["adverse_reachable"]),
        "mean_return": float(rollout["mean_reward"]),
        "eval_mean_steps": float(rollout["mean_steps"]),
        "train_episode_length_last": float(np.mean(episode_lengths[-100:])) if episode_lengths else None,
    }


def run(variant: str, seed: int, args: argparse.Namespace) -> dict[str, Any]:
    """One variant on one seed."""
    import torch

    torch.set_num_threads(1)
    from sb3_decairl import DecAIRL, DecPPO
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS, DEFAULT_ROLLOUT_SIZE
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv

    demos = JointDemos.record(OnionSortingVecEnv(32, seed=seed), OnionSortingExpert(), n_pairs=args.pairs, seed=seed)
    start = time.perf_counter()
    if variant == "dec_airl":
        trainer = DecAIRL(OnionSortingVecEnv(32, seed=seed), demos, seed=seed).learn(args.timesteps)
        lengths = [info["l"] for info in trainer.gen_algo.ep_info_buffer]
        return {"variant": variant, "seed": seed, "seconds": round(time.perf_counter() - start, 1), **_measure(trainer, seed, lengths)}

    from imitation.algorithms.adversarial.airl import AIRL
    from imitation.rewards.reward_nets import BasicShapedRewardNet
    from imitation.util.networks import RunningNorm

    from sb3_decairl.interop.imitation import masked_airl

    env_kwargs = {"terminate_on_negative_reward": False} if variant == "masked_fixed_horizon" else {}
    venv = OnionSortingVecEnv(32, seed=seed, **env_kwargs)
    gen_kwargs = {**DEFAULT_GEN_KWARGS, "n_steps": -(-DEFAULT_ROLLOUT_SIZE // venv.num_envs)}
    gen_algo = DecPPO("DecMlpPolicy", venv, policy_kwargs=dict(DEFAULT_POLICY_KWARGS), seed=seed, **gen_kwargs)
    reward_net = BasicShapedRewardNet(venv.observation_space, venv.action_space, normalize_input_layer=RunningNorm)
    cls = AIRL if variant == "as_is" else masked_airl(venv.action_mask_rule, "logit" if variant == "masked_logit" else "f")
    import tempfile

    from imitation.util import logger as imitation_logger

    log = imitation_logger.configure(folder=tempfile.mkdtemp(prefix="imitation_airl_"), format_strs=[])
    trainer = cls(
        custom_logger=log,
        demonstrations=demos.to_trajectories(),
        demo_batch_size=args.demo_batch_size,
        n_disc_updates_per_round=args.n_disc_updates,
        venv=venv,
        gen_algo=gen_algo,
        reward_net=reward_net,
        allow_variable_horizon=variant != "masked_fixed_horizon",
        init_tensorboard=False,
    )
    lengths: list[float] = []
    trainer.train(args.timesteps, callback=lambda _round: lengths.extend(info["l"] for info in gen_algo.ep_info_buffer))
    return {"variant": variant, "seed": seed, "seconds": round(time.perf_counter() - start, 1),
            "timesteps": int(gen_algo.num_timesteps), **_measure(gen_algo, seed, lengths)}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--variants", nargs="+", choices=VARIANTS, default=list(VARIANTS))
    parser.add_argument("--pairs", type=int, default=10_000)
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--demo-batch-size", type=int, default=1024)
    parser.add_argument("--n-disc-updates", type=int, default=4)
    parser.add_argument("--output", default=str(RESULTS / "imitation_airl.json"))
    args = parser.parse_args(argv)
    from sb3_decairl.common.compat import stack_description

    rows = []
    for seed in args.seeds:
        for variant in args.variants:
            rows.append(run(variant, seed, args))
            print(json.dumps(rows[-1]), flush=True)
    results = {"what": "imitation's AIRL with DecPPO as gen_algo on the onion line, vs DecAIRL",
               "stack": stack_description(), "config": {k: v for k, v in vars(args).items() if k != "output"}, "runs": rows}
    out = pathlib.Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
