"""Reward transfer on the onion line: does the reward Dec-AIRL learned train a FRESH learner to the expert's return?

Per seed ``s``:

1. record ``--pairs`` expert pairs, ``JointDemos.record(OnionSortingVecEnv(32, seed=s), OnionSortingExpert(),
   n_pairs=10_000, seed=s)``, and train ``DecAIRL(OnionSortingVecEnv(32, seed=s), demos, seed=s).learn(300_000)``
   (the README's defaults); its LBA on every expert-reachable state is reported;
2. train a fresh ``DecPPO`` (DecAIRL's generator defaults, new weights, its own seed) from scratch for
   ``--transfer-steps`` env steps on the learned reward alone: the env's reward never reaches it (DecPPO's
   ``reward_fn`` hook replaces every rollout reward; with ``--route wrapper`` imitation's ``RewardVecEnvWrapper``
   around the env does, with the learned reward as an imitation ``RewardNet``). Rewards (``--rewards``):

   - ``g_maxent``: the learned common reward ``g(s, a)`` (``DecAIRL.reward``) under the maximum-entropy objective
     AIRL's reward is defined for: the learner gets ``g(s, a) - log pi(a | s)`` with its OWN log-probs (DecPPO's
     hook passes them); no env reward, no expert information;
   - ``f_maxent``: the same with the shaped ``f = g + gamma (1 - terminated) h(s') - h(s)``;
   - ``g``, ``f``: the rewards alone, without the learner's entropy term: AIRL's ``f`` tends to ``log pi_E <= 0``,
     so a learner on an env whose episodes end early (the onion line ends on a wrong placement) learns to end them;
   - ``env``: the env's true reward (the control: the same learner and budget on the real reward);

3. measure the learner's TRUE return: the env's reward over 100 episodes (deterministic, with the env's action
   masks), against the expert's exact mean return (86.44), and the untrained learner's return as the floor.

``--sb3-ppo`` adds SB3's PPO over SuperSuit's PettingZoo-to-VecEnv conversion (one shared network, each agent a
VecEnv entry on its local observation; no action masks), trained on ``g`` of the pair's joint state and action
(``g_maxent``: minus the learner's joint log-prob, the two entries' summed; ``env``: the control on the env's reward).

    python -m benchmarks.reward_transfer --seeds 0 1 2

Writes ``benchmarks/results/reward_transfer.json`` (``--output`` to change).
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
REWARDS = ("g_maxent", "f_maxent", "g", "f", "env")


def _evaluate(learner: Any, seed: int, episodes: int) -> dict[str, float]:
    from sb3_decairl.evaluation import evaluate_team
    from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

    out = evaluate_team(OnionSortingVecEnv(16, seed=10_000 + seed), learner, n_episodes=episodes, seed=10_000 + seed,
                        use_action_masks=True, vec_adverse=lambda venv: venv.last_adverse)
    return {"mean_return": float(out["mean_reward"]), "std_return": float(out["std_reward"]),
            "mean_steps": float(out["mean_steps"]), "mean_adverse": float(out["mean_adverse"])}


def _fresh_learner(env: Any, seed: int, reward_fn: Any) -> Any:
    from sb3_decairl import DecPPO
    from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS, DEFAULT_ROLLOUT_SIZE

    kwargs = {**DEFAULT_GEN_KWARGS, "n_steps": -(-DEFAULT_ROLLOUT_SIZE // env.num_envs)}
    return DecPPO("DecMlpPolicy", env, policy_kwargs=dict(DEFAULT_POLICY_KWARGS), seed=seed, reward_fn=reward_fn, **kwargs)


def _transfer(trainer: Any, reward: str, route: str, seed: int, steps: int, episodes: int) -> dict[str, Any]:
    from sb3_decairl.interop.imitation import reward_fn_of
    from sb3_decairl.envs.onion.vec_env import OnionSortingVecEnv

    learner_seed = 1_000 + seed
    env: Any = OnionSortingVecEnv(32, seed=learner_seed)
    reward_fn = None
    shaped, maxent = reward.startswith("f"), reward.endswith("_maxent")
    if reward != "env":
        if route == "wrapper":
            if maxent:
                raise ValueError("the _maxent rewards need the learner's log-probs: use --routes hook")
            from imitation.rewards.reward_wrapper import RewardVecEnvWrapper

            env = RewardVecEnvWrapper(env, trainer.imitation_reward_net(shaped=shaped).predict_processed)
        else:
            reward_fn = reward_fn_of(trainer, shaped=shaped, entropy_bonus=maxent)
    learner = _fresh_learner(env, learner_seed, reward_fn)
    untrained = _evaluate(learner, seed, episodes)
    start = time.perf_counter()
    learner.learn(steps)
    seconds = time.perf_counter() - start
    return {"reward": reward, "route": route if reward != "env" else "env", "steps": steps, "train_seconds": round(seconds, 1),
            "untrained": untrained, **_evaluate(learner, seed, episodes)}


class _PairRewardVecEnv:
    """Builds the SuperSuit VecEnv of the onion line with its rewards replaced by ``g`` of each team's joint state
    and action (entries ``2k`` and ``2k + 1`` are the robot and the human of copy ``k``)."""

    @staticmethod
    def make(trainer: Any, n_copies: int, seed: int, learner: list[Any], env_reward: bool = False) -> Any:
        import supersuit as ss
        from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

        from sb3_decairl.envs.onion.env import OnionSortingEnv

        class PairReward(VecEnvWrapper):
            def seed(self, seed: int | None = None) -> list[int | None]:
                # SuperSuit's ConcatVecEnv has no seed(); its reset takes one (SB3's next reset() goes on from there)
                concat.reset(seed=seed)
                return [seed] * self.num_envs

            def reset(self) -> Any:
                self._obs = self.venv.reset()
                return self._obs

            def step_async(self, actions: np.ndarray) -> None:
                self._acts = np.asarray(actions).reshape(-1)
                self.venv.step_async(actions)

            def step_wait(self) -> Any:
                obs, rews, dones, infos = self.venv.step_wait()
                if env_reward:  # the control: the env's own (common) reward
                    self._obs = obs
                    return obs, rews, dones, infos
                joint_obs = self._obs.reshape(-1, 2 * self._obs.shape[1])
                joint_acts = self._acts.reshape(-1, 2)
                g = trainer.reward(joint_obs, joint_acts).astype(np.float32)
                if learner:  # max-ent: minus the learner's own joint log-prob (the two entries' log-probs summed)
                    import torch as th

                    policy = learner[0].policy
                    with th.no_grad():
                        dist = policy.get_distribution(th.as_tensor(self._obs, dtype=th.float32, device=policy.device))
                        log_prob = dist.log_prob(th.as_tensor(self._acts, device=policy.device)).cpu().numpy()
                    g = g - log_prob.reshape(-1, 2).sum(axis=1).astype(np.float32)
                for i, info in enumerate(infos):
                    info["true_reward"] = float(rews[i])
                self._obs = obs
                return obs, np.repeat(g, 2), dones, infos

        base = ss.pettingzoo_env_to_vec_env_v1(OnionSortingEnv())
        venv = ss.concat_vec_envs_v1(base, n_copies, num_cpus=0, base_class="stable_baselines3")
        concat = venv.venv
        wrapped = PairReward(VecMonitor(venv))
        wrapped.seed(seed)
        return wrapped


def _sb3_ppo_transfer(trainer: Any, seed: int, steps: int, episodes: int, reward: str) -> dict[str, Any]:
    from stable_baselines3 import PPO

    from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS

    learner: list[Any] = []
    env = _PairRewardVecEnv.make(trainer, 16, 1_000 + seed, learner, env_reward=reward == "env")
    kwargs = {**DEFAULT_GEN_KWARGS, "n_steps": 128}
    model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]}}, seed=1_000 + seed, **kwargs)
    if reward == "g_maxent":
        learner.append(model)

    class Team:
        """The shared PPO network acting for each agent on its own local slice (no masks: SB3's PPO has none)."""

        def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True,
                    action_masks: Any = None) -> tuple[np.ndarray, Any]:
            obs = np.asarray(obs, dtype=np.float32)
            local = obs.reshape(-1, obs.shape[-1] // 2)
            acts, _ = model.predict(local, deterministic=deterministic)
            return np.asarray(acts).reshape(-1, 2), None

    untrained = _evaluate(Team(), seed, episodes)
    start = time.perf_counter()
    model.learn(steps)
    return {"reward": reward, "route": "sb3_ppo_supersuit", "steps": steps, "train_seconds": round(time.perf_counter() - start, 1),
            "untrained": untrained, **_evaluate(Team(), seed, episodes)}


def run_seed(seed: int, args: argparse.Namespace) -> dict[str, Any]:
    """DecAIRL on seed ``seed``, then every transfer asked for."""
    import torch

    torch.set_num_threads(1)
    from sb3_decairl import DecAIRL
    from sb3_decairl.demos import JointDemos
    from sb3_decairl.envs import OnionSortingExpert, OnionSortingVecEnv
    from sb3_decairl.tasks import onion_static_metrics

    demos = JointDemos.record(OnionSortingVecEnv(32, seed=seed), OnionSortingExpert(), n_pairs=args.pairs, seed=seed)
    cached = None if args.trainer_cache is None else pathlib.Path(args.trainer_cache) / f"dec_airl_{args.pairs}_{args.timesteps}_seed{seed}.zip"
    start = time.perf_counter()
    if cached is not None and cached.exists():
        trainer = DecAIRL.load(cached, env=OnionSortingVecEnv(32, seed=seed), demos=demos)
        airl_seconds = None  # loaded from --trainer-cache
    else:
        trainer = DecAIRL(OnionSortingVecEnv(32, seed=seed), demos, seed=seed).learn(args.timesteps)
        airl_seconds = time.perf_counter() - start
        if cached is not None:
            trainer.save(cached)
    static = onion_static_metrics(trainer)
    row: dict[str, Any] = {
        "seed": seed,
        "dec_airl": {"timesteps": args.timesteps, "train_seconds": None if airl_seconds is None else round(airl_seconds, 1),
                     **{f"lba_reachable_{a}": float(static[f"lba_reachable_{a}"]) for a in AGENTS},
                     "adverse_reachable": int(static["adverse_reachable"]), **_evaluate(trainer, seed, args.episodes)},
        "transfer": [],
    }
    for reward in args.rewards:
        routes = ["env"] if reward == "env" else [r for r in args.routes if r == "hook" or not reward.endswith("_maxent")]
        for route in routes:
            result = _transfer(trainer, reward, route, seed, args.transfer_steps, args.episodes)
            result["fraction_of_expert"] = result["mean_return"] / args.expert_return
            row["transfer"].append(result)
            print(json.dumps({"seed": seed, **result}), flush=True)
    for reward in args.sb3_ppo or []:
        result = _sb3_ppo_transfer(trainer, seed, args.transfer_steps, args.episodes, reward)
        result["fraction_of_expert"] = result["mean_return"] / args.expert_return
        row["transfer"].append(result)
        print(json.dumps({"seed": seed, **result}), flush=True)
    return row


def summarize(rows: list[dict[str, Any]], expert_return: float, goal: float) -> dict[str, Any]:
    """Mean and per-seed fraction of the expert's return per (reward, route)."""
    groups: dict[str, list[float]] = {}
    for row in rows:
        for result in row["transfer"]:
            groups.setdefault(f"{result['reward']}/{result['route']}", []).append(result["mean_return"])
    return {
        key: {"mean_return": float(np.mean(v)), "per_seed": [round(x, 2) for x in v],
              "fraction_of_expert": float(np.mean(v) / expert_return),
              "seeds_at_goal": int(sum(x >= goal * expert_return for x in v)), "n_seeds": len(v)}
        for key, v in groups.items()
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--pairs", type=int, default=10_000)
    parser.add_argument("--timesteps", type=int, default=300_000, help="DecAIRL's budget")
    parser.add_argument("--transfer-steps", type=int, default=200_000, help="the fresh learner's budget")
    parser.add_argument("--rewards", nargs="*", choices=REWARDS, default=list(REWARDS))
    parser.add_argument("--routes", nargs="+", choices=("hook", "wrapper"), default=["hook"],
                        help="hook: DecPPO's reward_fn; wrapper: imitation's RewardVecEnvWrapper (needs imitation)")
    parser.add_argument("--sb3-ppo", nargs="*", choices=("g_maxent", "g", "env"), default=None,
                        help="also SB3 PPO over SuperSuit's VecEnv conversion on these rewards (no value: g_maxent; "
                             "env: the control on the env's reward)")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--expert-return", type=float, default=None, help="default: the expert's exact mean return")
    parser.add_argument("--goal", type=float, default=0.9, help="fraction of the expert's return counted as a success")
    parser.add_argument("--trainer-cache", default=None, help="folder to save the trained DecAIRL per seed in and reuse it from")
    parser.add_argument("--output", default=str(RESULTS / "reward_transfer.json"))
    args = parser.parse_args(argv)
    if args.sb3_ppo == []:
        args.sb3_ppo = ["g_maxent"]
    if args.expert_return is None:
        from sb3_decairl.envs.onion.env import OnionSortingExpert

        args.expert_return = float(OnionSortingExpert().mean_return())
    from sb3_decairl.common.compat import stack_description

    rows = [run_seed(seed, args) for seed in args.seeds]
    results = {
        "what": "DecAIRL's learned reward trains a fresh learner from scratch; its true return vs the expert's",
        "stack": stack_description(),
        "config": {k: v for k, v in vars(args).items() if k not in ("output", "trainer_cache")},
        "summary": summarize(rows, args.expert_return, args.goal),
        "seeds": rows,
    }
    out = pathlib.Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(json.dumps(results["summary"], indent=2))
    return results


if __name__ == "__main__":
    main()
