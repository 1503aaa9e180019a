"""The comparator SB3 users run today: SB3's ``PPO`` over SuperSuit's PettingZoo-to-VecEnv conversion, trained on
the same AIRL reward as Dec-AIRL.

SuperSuit turns each copy of the parallel env into ``n_agents`` VecEnv entries (entry ``c * n_agents + i`` is agent
``i`` of copy ``c``), so one PPO network is shared by all agents and each agent learns on its own local observation
as an independent learner: decentralized execution, but no centralized critic. Agents of different observation
or action widths are padded with SuperSuit's ``pad_observations_v0`` / ``pad_action_space_v0``.

The AIRL parts are Dec-AIRL's: the shaped reward net ``f = g(s, a) + gamma (1 - d) h(s') - h(s)`` on the global
state and joint action, AIRL's discriminator (:class:`~sb3_decairl.dec_airl.discriminator.AIRLDiscriminator`) with
``log pi`` the joint log-prob of the shared network (the sum of the agents' entries), and the generator reward
``f - log pi`` given to every agent of the team. The round is DecAIRL's
(:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`), with SB3's PPO as the generator: after each
PPO rollout (read as joint transitions) the discriminator is trained on it, the rollout is relabelled and its returns
and advantages recomputed, before PPO updates; SB3's PPO has no reward hook, so a rollout-end callback runs it. What SB3's PPO cannot do here, and the comparison therefore includes: no action masks (PPO has none;
on the onion line the env treats a forbidden action as it does), and SuperSuit's SB3 conversion merges
truncation into ``done``, so episode ends are all treated as terminal.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from pettingzoo.utils.env import ParallelEnv
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor

from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.deprecation import renamed_attribute
from sb3_decairl.common.joint_env import layout_of_parallel_env
from sb3_decairl.persistence.archive import load_optimizer_state
from sb3_decairl.configs.baselines import SuperSuitPPOConfig
from sb3_decairl.dec_airl.airl import learned_reward, reward_net_inputs
from sb3_decairl.dec_airl.dec_airl import DEFAULT_GEN_KWARGS, DEFAULT_POLICY_KWARGS
from sb3_decairl.dec_airl.discriminator import AIRLDiscriminator
from sb3_decairl.dec_airl.reward_nets import DEFAULT_REWARD_HID_SIZES, build_reward_net
from sb3_decairl.dec_ppo.json_state import dec_ppo_from_json, dec_ppo_to_json
from sb3_decairl.trainers.adversarial import AdversarialTrainer, Batch
from sb3_decairl.trainers.base import check_members_hold, generator_kwargs

_FORMAT = "sb3_decairl.SuperSuitPPO/1"


def parallel_env_factory(env: str | ParallelEnv | Callable[[], ParallelEnv] | VecEnv) -> Callable[[], ParallelEnv]:
    """A factory of the PettingZoo parallel env behind ``env``: a joint env id or a VecEnv of joint envs (their
    ``JointEnv``'s parallel env class, rebuilt with no arguments), a ``ParallelEnv`` class or factory, or a
    ``ParallelEnv`` (used as the template: SuperSuit copies it)."""
    if isinstance(env, VecEnv):
        try:
            parallel = env.get_attr("parallel_env", [0])[0]
        except AttributeError as error:
            raise TypeError("a VecEnv given to SuperSuitPPO must hold JointEnvs (with a parallel_env)") from error
        return type(parallel)
    if isinstance(env, str):
        joint = gym.make(env).unwrapped
        parallel = getattr(joint, "parallel_env", None)
        if not isinstance(parallel, ParallelEnv):
            raise TypeError(f"{env!r} is not a joint env over a PettingZoo parallel env; pass the ParallelEnv factory")
        return type(parallel)
    if isinstance(env, ParallelEnv):
        return lambda: env
    if callable(env):
        return env
    raise TypeError(f"env must be a joint env id, a PettingZoo ParallelEnv or a factory of one, got {type(env).__name__}")


def _spec_id(env: Any) -> str | None:
    """The gymnasium id of a VecEnv's first env (rl-zoo3 makes its envs from an id), if it has one."""
    if not isinstance(env, VecEnv):
        return None
    try:
        spec = env.get_attr("spec", [0])[0]
    except AttributeError:
        return None
    return getattr(spec, "id", None)


class _TeamTransitions(VecEnvWrapper):
    """Records what the reward relabelling needs of every step: the observations before it, the actions the env
    received, the next observations (the true terminal ones at episode ends) and the env rewards. Seeds SuperSuit's
    vector env through its ``reset(seed=...)`` (it has no ``seed()``)."""

    def __init__(self, venv: VecEnv) -> None:
        super().__init__(venv)
        self._seed: int | None = None
        self._obs: np.ndarray | None = None
        self.records: list[tuple[np.ndarray, ...]] = []

    def seed(self, seed: int | None = None) -> list[int | None]:
        self._seed = seed
        return [seed] * self.num_envs

    def reset(self) -> np.ndarray:
        if self._seed is not None:
            # SuperSuit's SB3 wrapper seeds through a seed() its vector env lacks: seed that env's reset itself
            self._obs, self.venv.reset_infos = self.venv.venv.reset(seed=self._seed)  # type: ignore[attr-defined]
            self._seed = None
        else:
            self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.array(actions)
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        next_obs = np.array(obs, dtype=np.float32)
        for i in np.flatnonzero(dones):
            if "terminal_observation" in infos[i]:
                next_obs[i] = infos[i]["terminal_observation"]
        self.records.append((np.array(self._obs, dtype=np.float32), self._actions, next_obs, np.array(dones, dtype=bool),
                             np.array(rewards, dtype=np.float32)))
        self._obs = obs
        return obs, rewards, dones, infos


class _RelabelCallback(BaseCallback):
    """At each rollout's end, the round (:meth:`SuperSuitPPO._relabel`): discriminator steps on the rollout, then the
    AIRL reward and fresh returns and advantages."""

    def __init__(self, trainer: SuperSuitPPO) -> None:
        super().__init__()
        self.trainer = trainer

    def _on_rollout_start(self) -> None:
        self.trainer._recorder.records.clear()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        self.trainer._relabel(self.model.rollout_buffer, self.locals["values"], self.locals["dones"])


class SuperSuitPPO(AdversarialTrainer):
    """SB3 PPO, one network shared by the agents over SuperSuit's conversion, on the AIRL reward.

    Same face as :class:`~sb3_decairl.DecAIRL`: ``SuperSuitPPO(env, demos).learn(T)``, ``predict`` (joint observations
    -> joint actions), ``save``/``load``, ``agent_policy``, ``reward``, callbacks, progress bar, tensorboard.
    ``T`` counts joint env steps, as for DecAIRL (PPO itself counts ``n_agents`` entries per joint step).

    :param env: a joint env id (``"sb3_decairl/OnionSorting-v0"``), a PettingZoo ``ParallelEnv`` or its factory, or a
        VecEnv of joint envs (as rl-zoo3 builds; only its parallel env's class is used)
    :param demos: the expert demonstrations (as :class:`~sb3_decairl.DecAIRL` takes them)
    :param policy: SB3 PPO's policy (``"MlpPolicy"``)
    :param n_envs: joint env copies (``n_envs * n_agents`` PPO entries), as DecAIRL's ``n_envs``; default: as many as
        a given VecEnv has (the zoo's ``n_envs``), else 32. Its earlier name ``n_copies`` is still taken, with a
        ``DeprecationWarning``.
    :param demo_batch_size: expert rows (and as many rollout rows) per discriminator step
    :param n_disc_updates_per_round: discriminator steps per rollout
    :param disc_lr: Adam learning rate of the discriminator
    :param gen_reward: ``"airl"`` (``f - log pi``), ``"softplus"`` or ``"shaped"`` (``f``), as DecAIRL's
    :param reward_hid_sizes: hidden sizes of ``g`` (and ``h``)
    :param policy_kwargs: SB3 PPO policy kwargs, merged over DecAIRL's ``DEFAULT_POLICY_KWARGS``
    :param seed: seed of PPO, the env copies, the discriminator and the demo sampling
    :param verbose: SB3 verbosity
    :param tensorboard_log: tensorboard folder
    :param device: torch device
    :param ppo_kwargs: further PPO arguments, over DecAIRL's ``DEFAULT_GEN_KWARGS``; ``n_steps`` defaults to
        ``ceil(DEFAULT_ROLLOUT_SIZE / n_envs)``, so a round holds as many joint transitions as DecAIRL's
    """

    file_layout = ("supersuit_ppo.json", _FORMAT, ("ppo.pth", "reward_net.pth"))
    #: the settings the file stores (:class:`~sb3_decairl.configs.SuperSuitPPOConfig`: their checks and schema entries)
    config_class = SuperSuitPPOConfig

    def __init__(
        self,
        env: str | ParallelEnv | Callable[[], ParallelEnv] | VecEnv,
        demos: Any,
        policy: str | type = "MlpPolicy",
        n_envs: int | None = None,
        demo_batch_size: int = 1024,
        n_disc_updates_per_round: int = 2,
        disc_lr: float = 1e-3,
        gen_reward: str = "airl",
        reward_hid_sizes: tuple[int, ...] = DEFAULT_REWARD_HID_SIZES,
        policy_kwargs: dict[str, Any] | None = None,
        seed: int | None = None,
        verbose: int = 0,
        tensorboard_log: str | None = None,
        device: th.device | str = "auto",
        _saved_ppo: tuple[dict[str, Any], dict[str, Any], dict[str, Any]] | None = None,
        **ppo_kwargs: Any,
    ) -> None:
        settings = SuperSuitPPOConfig.from_kwargs(locals())  # the settings the file stores, checked
        if "n_copies" in ppo_kwargs:  # the earlier name of n_envs
            warnings.warn("SuperSuitPPO's n_copies is now called n_envs, as DecAIRL's and SB3's; n_copies will be removed",
                          DeprecationWarning, stacklevel=2)
            if n_envs is not None:
                raise TypeError("give n_envs only (n_copies is its earlier name)")
            n_envs = ppo_kwargs.pop("n_copies")
        if n_envs is None:
            n_envs = env.num_envs if isinstance(env, VecEnv) else 32
        if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)) or n_envs < 1:
            raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
        #: the joint env id the model was built from (saved, so that :meth:`load` needs no env), if any
        self.env_id = env if isinstance(env, str) else _spec_id(env)
        self.env_factory = parallel_env_factory(env)
        template = self.env_factory()
        self.agent_layout: AgentLayout = layout_of_parallel_env(template)
        if self.agent_layout.is_discrete and len(set(self.agent_layout.action_dims)) > 1:
            raise ValueError(f"one shared network needs equal discrete action counts, got {self.agent_layout.action_dims}")
        #: joint env copies (PPO runs ``n_envs * n_agents`` entries: ``gen_algo.n_envs``)
        self.n_envs = int(n_envs)
        settings.apply_to(self)
        self.reward_hid_sizes = tuple(int(h) for h in reward_hid_sizes)
        self.seed = seed
        self._rng = np.random.default_rng(seed)

        venv = self._supersuit_venv(template)
        if _saved_ppo is not None:  # from load: JSON settings, weights-only tensors and the replacements asked for
            data, tensors, overrides = _saved_ppo
            gen_algo = dec_ppo_from_json(data, tensors, venv, device=device, overrides=overrides, algo_class=PPO)
        else:
            # n_steps from the copies: a round holds as many joint transitions as DecAIRL's
            kwargs = generator_kwargs(DEFAULT_GEN_KWARGS, ppo_kwargs, self.n_envs)
            kwargs["batch_size"] = min(int(kwargs["batch_size"]), int(kwargs["n_steps"]) * venv.num_envs)
            gen_algo = PPO(policy, venv, policy_kwargs={**DEFAULT_POLICY_KWARGS, **(policy_kwargs or {})},
                           seed=seed, verbose=verbose, tensorboard_log=tensorboard_log, device=device, **kwargs)
        reward_net = build_reward_net(self.agent_layout, hid_sizes=self.reward_hid_sizes, gamma=float(gen_algo.gamma)).to(gen_algo.device)
        self.discriminator = AIRLDiscriminator(reward_net, th.optim.Adam(reward_net.parameters(), lr=self.disc_lr), settings.gen_reward)
        self._attach(gen_algo, self.agent_layout, demos)

    def _supersuit_venv(self, template: ParallelEnv) -> VecEnv:
        """``n_envs`` copies of the parallel env as SuperSuit's VecEnv of per-agent entries (padded to a common width),
        recorded as joint transitions for the round."""
        import supersuit as ss

        padded = ss.pad_action_space_v0(ss.pad_observations_v0(template))
        venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(padded), self.n_envs, num_cpus=0,
                                     base_class="stable_baselines3")
        self._recorder = _TeamTransitions(venv)
        self.obs_width = int(self._recorder.observation_space.shape[0])  # type: ignore[index]
        return VecMonitor(self._recorder)

    def _raw_env(self) -> VecEnv | None:
        """None: SuperSuit's entries are per-agent padded observations, with no joint rules to read (and SB3's PPO
        takes no masks)."""
        return None

    # ------------------------------------------------------------------ between the joint and the per-agent view
    def _local_batch(self, obs: np.ndarray) -> np.ndarray:
        """Global observations ``[B, global]`` -> the entries' padded local observations ``[B * n_agents, width]``."""
        parts = self.agent_layout.split_obs(np.asarray(obs, dtype=np.float32))
        out = np.zeros((len(obs), self.agent_layout.n_agents, self.obs_width), dtype=np.float32)
        for i, part in enumerate(parts):
            out[:, i, : part.shape[-1]] = part
        return out.reshape(-1, self.obs_width)

    def _joint_actions(self, entry_actions: np.ndarray) -> np.ndarray:
        """The entries' (padded) actions ``[B * n_agents, ...]`` -> joint actions ``[B, joint_dim]``."""
        n = self.agent_layout.n_agents
        if self.agent_layout.is_discrete:
            return np.asarray(entry_actions).reshape(-1, n).astype(np.int64)
        acts = np.asarray(entry_actions, dtype=np.float32).reshape(-1, n, entry_actions.shape[-1])
        return self.agent_layout.join_actions([acts[:, i, :d] for i, d in enumerate(self.agent_layout.action_dims)])

    def _entry_actions(self, joint_actions: np.ndarray) -> np.ndarray:
        """Joint actions ``[B, joint_dim]`` -> the entries' padded actions ``[B * n_agents, ...]``."""
        parts = self.agent_layout.split_actions(np.asarray(joint_actions))
        if self.agent_layout.is_discrete:
            return np.stack(parts, axis=1).reshape(-1)
        width = int(self.gen_algo.action_space.shape[0])  # type: ignore[index]
        out = np.zeros((len(joint_actions), self.agent_layout.n_agents, width), dtype=np.float32)
        for i, part in enumerate(parts):
            out[:, i, : part.shape[-1]] = part
        return out.reshape(-1, width)

    def _joint_log_pi(self, obs: np.ndarray, joint_actions: np.ndarray) -> th.Tensor:
        """``log pi`` of joint actions under the shared network: the sum of the agents' log-probs, each over its own
        action dims only (padded dims are not the agent's choice)."""
        local = th.as_tensor(self._local_batch(obs), device=self.device)
        acts = th.as_tensor(self._entry_actions(joint_actions), device=self.device)
        with th.no_grad():
            dist = self.gen_algo.policy.get_distribution(local)
            if self.agent_layout.is_discrete:
                per_entry = dist.log_prob(acts)
            else:
                per_dim = dist.distribution.log_prob(acts)  # type: ignore[union-attr]
                own = th.zeros_like(per_dim, dtype=th.bool).reshape(-1, self.agent_layout.n_agents, per_dim.shape[-1])
                for i, d in enumerate(self.agent_layout.action_dims):
                    own[:, i, :d] = True
                per_entry = (per_dim * own.reshape(per_dim.shape)).sum(dim=-1)
        return per_entry.reshape(-1, self.agent_layout.n_agents).sum(dim=1)

    # ------------------------------------------------------------------ the round
    def _team_rollout(self) -> dict[str, np.ndarray]:
        """The recorded rollout as joint transitions, step-major over ``n_steps * n_envs``."""
        obs, acts, next_obs, dones, rewards = (np.stack(x) for x in zip(*self._recorder.records))
        steps, n = obs.shape[0], self.agent_layout.n_agents

        def joint_obs(x: np.ndarray) -> np.ndarray:
            x = x.reshape(steps, self.n_envs, n, self.obs_width)
            return np.concatenate([x[:, :, i, :d] for i, d in enumerate(self.agent_layout.obs_dims)], axis=-1).reshape(
                steps * self.n_envs, -1
            )

        entry_acts = acts.reshape(steps * self.n_envs * n, *acts.shape[2:])
        return {
            "obs": joint_obs(obs),
            "acts": self._joint_actions(entry_acts),
            "next_obs": joint_obs(next_obs),
            "dones": dones.reshape(steps, self.n_envs, n)[:, :, 0].reshape(-1),
            "env_rewards": rewards,
        }

    def _relabel(self, buffer: Any, last_values: th.Tensor, last_dones: np.ndarray) -> None:
        """The round on PPO's rollout (:meth:`~sb3_decairl.trainers.adversarial.AdversarialTrainer._round`), read as
        joint transitions; its AIRL rewards, given to every agent's entry, replace the env's, then fresh returns and
        advantages."""
        team = self._team_rollout()
        inputs = reward_net_inputs(self.agent_layout, self.device, team["obs"], team["acts"], team["next_obs"], team["dones"])
        if self.agent_layout.is_discrete:  # the behaviour policy's, as the rollout computed it
            log_pi = th.as_tensor(buffer.log_probs, device=self.device).reshape(-1, self.agent_layout.n_agents).sum(dim=1)
        else:
            log_pi = self._joint_log_pi(team["obs"], team["acts"])
        rewards = self._round(Batch(inputs, log_pi))
        team_rewards = rewards.cpu().numpy().reshape(buffer.buffer_size, self.n_envs, 1)
        entry_rewards = np.repeat(team_rewards, self.agent_layout.n_agents, axis=2).reshape(buffer.buffer_size, -1)
        bootstraps = buffer.rewards - team["env_rewards"]  # PPO's timeout bootstraps, if any
        buffer.rewards = (entry_rewards + bootstraps).astype(np.float32)
        buffer.compute_returns_and_advantage(last_values=last_values, dones=last_dones)
        for key, value in self.discriminator.stats.items():
            self.gen_algo.logger.record(f"disc/{key}", value)
        self.gen_algo.logger.record("disc/gen_reward_mean", float(rewards.mean()))
        self.gen_algo.logger.record("rollout/true_reward_mean", float(team["env_rewards"].mean()))

    def _disc_expert_rows(self) -> np.ndarray:
        """Every demonstration row: SB3's PPO has no masks, so no row is unusable under them."""
        return np.arange(len(self.demos))

    def _expert_batch(self, idx: np.ndarray) -> Batch:
        """Demonstration rows ``idx`` as the discriminator reads them, with the shared network's joint ``log pi``."""
        d = self.demos
        inputs = reward_net_inputs(self.agent_layout, self.device, d.obs[idx], d.acts[idx], d.next_obs[idx], d.terminals[idx])
        return Batch(inputs, self._joint_log_pi(d.obs[idx], d.acts[idx]))

    def _generator_steps(self, total_timesteps: int) -> int:
        """PPO counts ``n_agents`` entries per joint env step."""
        return int(total_timesteps) * self.agent_layout.n_agents

    def _round_callbacks(self, user: BaseCallback | None) -> BaseCallback:
        """The round's callback, which sees PPO (its rollout buffer), before the user's, which see this model."""
        return CallbackList([c for c in (_RelabelCallback(self), user) if c is not None])

    def set_env(self, env: str | ParallelEnv | Callable[[], ParallelEnv] | VecEnv, force_reset: bool = True) -> None:
        """Train on another env of the same agents (an id, a parallel env or its factory, or a VecEnv of joint envs),
        converted as the constructor converts it, with ``n_envs`` copies."""
        factory = parallel_env_factory(env)
        template = factory()
        if layout_of_parallel_env(template) != self.agent_layout:
            raise ValueError(f"the env's agents {layout_of_parallel_env(template).agents} are not this model's {self.agent_layout.agents}")
        self.env_factory = factory
        self.env_id = env if isinstance(env, str) else _spec_id(env)
        self.gen_algo.set_env(self._supersuit_venv(template), force_reset=force_reset)

    # ------------------------------------------------------------------ what the user gets
    @property
    def num_timesteps(self) -> int:
        """Joint env steps collected so far."""
        return self.gen_algo.num_timesteps // self.agent_layout.n_agents

    #: the earlier name of :attr:`n_envs` (deprecated, read-only)
    n_copies = renamed_attribute("n_copies", "n_envs")

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, None]:
        """Joint actions for global observations (batched or one): each agent's entry acts on its local slice."""
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        entry_actions, _ = self.gen_algo.predict(self._local_batch(obs.reshape(-1, self.agent_layout.global_obs_dim)),
                                            deterministic=deterministic)
        joint = self._joint_actions(entry_actions)
        return (joint[0] if single else joint), None

    def agent_policy(self, name: str) -> _SharedNetworkAgent:
        """One agent's policy on its local observation: the shared network, as SuperSuit trains it."""
        return _SharedNetworkAgent(self, self.agent_layout.index(name))

    def reward(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        """The learned common reward ``g(s, a)`` (inputs checked as :meth:`DecAIRL.reward` checks them)."""
        return learned_reward(self.reward_net, self.agent_layout, self.device, obs, acts)

    # ------------------------------------------------------------------ persistence
    def _file_contents(self) -> tuple[dict[str, Any], dict[str, Any]]:
        """``supersuit_ppo.json`` (settings, and PPO as JSON: constructor hyperparameters, spaces, counters),
        ``ppo.pth`` (PPO's policy and optimizer) and ``reward_net.pth`` (discriminator and its optimizer). The env's
        state and the random generators are not in the file: a loaded model trains on from a reset env."""
        generator, ppo_tensors = dec_ppo_to_json(self.gen_algo)
        config = {"format": _FORMAT, "n_envs": self.n_envs, **SuperSuitPPOConfig.json_of(self),
                  "reward_hid_sizes": list(self.reward_hid_sizes), "seed": self.seed,
                  "layout": self.agent_layout.to_dict(), "env_id": self.env_id, "ppo": generator}
        nets = {"reward_net": self.reward_net.state_dict(), "disc_optimizer": self.disc_optimizer.state_dict()}
        return config, {"ppo.pth": ppo_tensors, "reward_net.pth": nets}

    @classmethod
    def _loading_env(cls, env: Any) -> Any:
        """The env as given: the constructor converts ids, parallel envs, factories and VecEnvs itself."""
        return env

    @classmethod
    def _from_file(
        cls,
        config: dict[str, Any],
        members: dict[str, Any],
        path: os.PathLike[str],
        *,
        env: Any,
        demos: Any,
        device: th.device | str,
        action_mask_fn: Callable[[np.ndarray], np.ndarray] | None,
        overrides: dict[str, Any],
    ) -> SuperSuitPPO:
        """The model of a file (:meth:`load`); ``env`` defaults to the registered id the model was built from."""
        if action_mask_fn is not None:
            raise TypeError("SuperSuitPPO takes no action masks (SB3's PPO has none); load it without action_mask_fn")
        check_members_hold(path, members, {"reward_net.pth": ("reward_net", "disc_optimizer")})
        if env is None:
            env = _registered_env_id(config.get("env_id"), path)
        if env is None:
            raise ValueError(f"{path} was built from a parallel env, not an id: pass env= (the env it trained on)")
        # files written before the rename name the copies n_copies
        n_envs = config["n_envs"] if "n_envs" in config else config["n_copies"]
        model = cls(env, demos, n_envs=n_envs, **SuperSuitPPOConfig.kwargs_of_file(config),
                    reward_hid_sizes=tuple(config["reward_hid_sizes"]),
                    seed=config["seed"], device=device, _saved_ppo=(config["ppo"], members["ppo.pth"], overrides))
        saved_layout = AgentLayout.from_dict(config["layout"])
        model.reward_net.load_state_dict(members["reward_net.pth"]["reward_net"])
        load_optimizer_state(model.disc_optimizer, members["reward_net.pth"]["disc_optimizer"])
        if model.agent_layout != saved_layout:
            raise ValueError(f"{str(path)!r} was trained on agents {saved_layout.agents}, not on this env's layout")
        return model


def _registered_env_id(env_id: Any, path: Any) -> str | None:
    """The env id a file names, if it is a registered gymnasium id (``gym.make`` imports the module named before a
    ``:`` in an id, so an id from a file is looked up in the registry, never made as it is)."""
    import gymnasium as gym

    import sb3_decairl  # noqa: F401  (registers the package's ids)

    if env_id is None:
        return None
    if not isinstance(env_id, str) or ":" in env_id or env_id not in gym.registry:
        raise ValueError(f"{str(path)!r}: env_id {env_id!r} is not a registered gymnasium id; refused (pass env= to "
                         "load it on an env of your own)")
    return env_id


class _SharedNetworkAgent:
    """One agent's view of the shared PPO network: SB3's ``predict`` on that agent's local observation."""

    def __init__(self, trainer: SuperSuitPPO, agent: int) -> None:
        self.trainer = trainer
        self.agent = agent

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, None]:
        agent_layout, t = self.trainer.agent_layout, self.trainer
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = obs.reshape(-1, agent_layout.obs_dims[self.agent])
        padded = np.zeros((len(obs), t.obs_width), dtype=np.float32)
        padded[:, : obs.shape[1]] = obs
        actions, _ = t.gen_algo.predict(padded, deterministic=deterministic)
        if not agent_layout.is_discrete:
            actions = np.asarray(actions)[:, : agent_layout.action_dims[self.agent]]
        return (actions[0] if single else actions), None
