"""Train the DecPPO feeding expert with the feeding settings of ``zoo_configs/dec_ppo.yml`` (an Optuna study's trial).

Run::

    python -m benchmarks.train_feeding_expert [--timesteps N] [--n-envs K] \
        [--output benchmarks/results/feeding_expert]

It writes ``<output>.zip`` (the DecPPO model), ``<output>_vecnormalize.pkl`` (SB3's VecNormalize
statistics, needed to run the model), checkpoints under ``<output>_checkpoints/`` and a small
``<output>.json`` with the budget, the wall-clock time, steps/s and an evaluation of the trained model
next to the scripted expert (rewards from the unnormalized env).

The YAML is read with ``yaml.safe_load``; its ``policy_kwargs`` string (rl-zoo3 style,
``"dict(log_std_init=-2, activation_fn=nn.ReLU, ...)"``) is parsed by :func:`parse_policy_kwargs`, a
small ``ast`` walker that accepts only literals, lists/tuples, ``dict(...)``/``{...}`` and ``nn.<Name>``
of torch activation modules: no ``eval`` of file content.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import time
from pathlib import Path
from typing import Any

import torch
import yaml
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

from benchmarks.repo_paths import ROOT, display_path

ENV_ID = "sb3_decairl/Feeding-v0"

DEFAULT_CONF = ROOT / "zoo_configs" / "dec_ppo.yml"
DEFAULT_OUTPUT = ROOT / "benchmarks" / "results" / "feeding_expert"

#: the torch activations a YAML may name as ``nn.<Name>``
NN_NAMES = {
    name: getattr(torch.nn, name)
    for name in ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Identity")
}
#: hyperparameter keys that are not DecPPO constructor arguments
ZOO_ONLY_KEYS = ("normalize", "n_envs", "n_timesteps", "policy", "policy_kwargs", "normalize_kwargs", "env_wrapper",
                 "frame_stack", "callback", "vec_env_wrapper")


# ---------------------------------------------------------------------- config
def parse_policy_kwargs(text: str | dict[str, Any] | None) -> dict[str, Any]:
    """Parse an rl-zoo3 ``policy_kwargs`` string without ``eval``.

    Accepts numbers, strings, booleans, ``None``, lists, tuples, ``{...}`` dicts with string keys,
    ``dict(key=value, ...)`` and ``nn.<Activation>`` (see :data:`NN_NAMES`).

    :raises ValueError: on anything else, naming the offending expression
    """
    if text is None:
        return {}
    if isinstance(text, dict):
        return dict(text)
    if not isinstance(text, str):
        raise TypeError(f"policy_kwargs must be a string or a dict, got {type(text).__name__}")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as error:
        raise ValueError(f"policy_kwargs is not a Python expression: {text!r}") from error

    def convert(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            value = convert(node.operand)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ValueError(f"policy_kwargs: unary sign on a non-number in {text!r}")
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.List):
            return [convert(e) for e in node.elts]
        if isinstance(node, ast.Tuple):
            return tuple(convert(e) for e in node.elts)
        if isinstance(node, ast.Dict):
            keys = [convert(k) if k is not None else None for k in node.keys]
            if not all(isinstance(k, str) for k in keys):
                raise ValueError(f"policy_kwargs: dict keys must be strings in {text!r}")
            return {k: convert(v) for k, v in zip(keys, node.values)}
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict":
            if node.args or any(kw.arg is None for kw in node.keywords):
                raise ValueError(f"policy_kwargs: dict(...) takes keyword arguments only, in {text!r}")
            return {kw.arg: convert(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "nn":
            if node.attr not in NN_NAMES:
                raise ValueError(f"policy_kwargs: nn.{node.attr} is not an allowed activation ({sorted(NN_NAMES)})")
            return NN_NAMES[node.attr]
        raise ValueError(f"policy_kwargs: unsupported expression {ast.dump(node)[:80]} in {text!r}")

    result = convert(tree.body)
    if not isinstance(result, dict):
        raise ValueError(f"policy_kwargs must describe a dict, got {type(result).__name__} from {text!r}")
    return result


def load_config(conf_file: str | os.PathLike = DEFAULT_CONF, env_id: str = ENV_ID) -> dict[str, Any]:
    """The YAML entry of ``env_id`` (``yaml.safe_load``), with ``policy_kwargs`` parsed."""
    with open(conf_file, encoding="utf-8") as f:
        table = yaml.safe_load(f)
    if not isinstance(table, dict) or env_id not in table:
        raise ValueError(f"{conf_file} has no entry for {env_id!r}")
    config = dict(table[env_id])
    config["policy_kwargs"] = parse_policy_kwargs(config.get("policy_kwargs"))
    return config


def model_kwargs(config: dict[str, Any], **overrides: Any) -> dict[str, Any]:
    """DecPPO constructor keyword arguments from a config entry (zoo-only keys dropped)."""
    kwargs = {k: v for k, v in config.items() if k not in ZOO_ONLY_KEYS}
    for key in ("n_steps", "batch_size", "n_epochs", "sde_sample_freq"):
        if key in kwargs:
            kwargs[key] = int(kwargs[key])
    for key in ("learning_rate", "gamma", "gae_lambda", "ent_coef", "clip_range", "vf_coef", "max_grad_norm"):
        if key in kwargs:
            kwargs[key] = float(kwargs[key])
    kwargs["policy_kwargs"] = dict(config.get("policy_kwargs") or {})
    kwargs.update(overrides)
    return kwargs


def make_env(config: dict[str, Any], n_envs: int, seed: int, vec_env_cls: type[VecEnv] = DummyVecEnv) -> VecEnv:
    """``VecNormalize(make_joint_vec_env(<Feeding-v0>, n_envs, seed, vec_env_cls), gamma=...)`` (when ``normalize``)."""
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.envs.feeding import FeedingEnv

    # The env class, not the id string: SubprocVecEnv's default start method (forkserver) gives workers
    # that have not imported sb3_decairl, so ``gym.make("sb3_decairl/Feeding-v0")`` fails there.
    venv = make_joint_vec_env(FeedingEnv, n_envs=n_envs, seed=seed, vec_env_cls=vec_env_cls)
    normalize = config.get("normalize", False)
    if normalize:
        norm_kwargs = dict(normalize) if isinstance(normalize, dict) else {}
        norm_kwargs.update(config.get("normalize_kwargs") or {})
        venv = VecNormalize(venv, gamma=float(config.get("gamma", 0.99)), **norm_kwargs)
    return venv


def build_model(
    config: dict[str, Any],
    n_envs: int | None = None,
    seed: int = 0,
    vec_env_cls: type[VecEnv] = DummyVecEnv,
    verbose: int = 0,
    **overrides: Any,
):
    """A DecPPO on the (normalized) feeding VecEnv from a config entry; ``overrides`` replace its keys."""
    from sb3_decairl.dec_ppo import DecPPO

    n = int(n_envs if n_envs is not None else config.get("n_envs", 1))
    env = make_env(config, n, seed, vec_env_cls)
    kwargs = model_kwargs(config, **overrides)
    kwargs["batch_size"] = min(int(kwargs.get("batch_size", 64)), int(kwargs.get("n_steps", 2048)) * n)
    return DecPPO(config.get("policy", "DecMlpPolicy"), env, seed=seed, verbose=verbose, **kwargs)


def save_expert(model: Any, output: str | os.PathLike) -> tuple[Path, Path | None]:
    """Write ``<output>.zip`` and ``<output>_vecnormalize.pkl`` (each to a temporary file, then renamed)."""
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    zip_path = output.with_name(output.name + ".zip")
    tmp = output.with_name(output.name + ".tmp.zip")
    model.save(tmp)
    os.replace(tmp, zip_path)
    vec_path = None
    vec_norm = model.get_vec_normalize_env()
    if vec_norm is not None:
        vec_path = output.with_name(output.name + "_vecnormalize.pkl")
        tmp_pkl = output.with_name(output.name + "_vecnormalize.tmp.pkl")
        vec_norm.save(str(tmp_pkl))
        os.replace(tmp_pkl, vec_path)
    return zip_path, vec_path


class _NormalizedPolicy:
    """``predict`` on raw observations for a model trained under VecNormalize."""

    def __init__(self, model: Any, vec_norm: VecNormalize | None) -> None:
        self.model, self.vec_norm = model, vec_norm

    def predict(self, obs, state=None, episode_start=None, deterministic=True):  # noqa: ANN001, ANN201
        if self.vec_norm is not None:
            obs = self.vec_norm.normalize_obs(obs)
        return self.model.predict(obs, state=state, episode_start=episode_start, deterministic=deterministic)


def evaluate_against_expert(model: Any, n_episodes: int, seed: int) -> dict[str, Any]:
    """Mean episode reward (unnormalized env) of the trained model and of the scripted expert."""
    import sb3_decairl  # noqa: F401
    from sb3_decairl.common.joint_env import make_joint_vec_env
    from sb3_decairl.evaluation import evaluate_team
    from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert

    out: dict[str, Any] = {}
    venv = make_joint_vec_env(ENV_ID, n_envs=1, seed=seed, vec_env_cls=DummyVecEnv)
    learned = evaluate_team(venv, _NormalizedPolicy(model, model.get_vec_normalize_env()), n_episodes=n_episodes, seed=seed)
    venv.close()
    venv = make_joint_vec_env(ENV_ID, n_envs=1, seed=seed, vec_env_cls=DummyVecEnv)
    expert = evaluate_team(venv, FeedingScriptedExpert(venv.envs), n_episodes=n_episodes, seed=seed)
    venv.close()
    for name, res in (("dec_ppo", learned), ("scripted_expert", expert)):
        out[name] = {k: res[k] for k in ("mean_reward", "std_reward", "mean_steps", "mean_adverse", "n_episodes")}
    out["reward_ratio"] = learned["mean_reward"] / expert["mean_reward"] if expert["mean_reward"] else float("nan")
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--conf-file", default=str(DEFAULT_CONF))
    parser.add_argument("--timesteps", type=float, default=None, help="default: n_timesteps of the YAML")
    parser.add_argument("--n-envs", type=int, default=None, help="default: n_envs of the YAML")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", default=str(DEFAULT_OUTPUT))
    parser.add_argument("--checkpoint-freq", type=int, default=50_000, help="checkpoint every N env steps (total)")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--subproc", action="store_true",
                        help="SubprocVecEnv workers instead of one process (DummyVecEnv, the default: on 2 cores, 16 "
                             "workers ran at 127 steps/s against 468 in one process)")
    parser.add_argument("--dummy", action="store_true", help="one process (the default; kept for old command lines)")
    parser.add_argument("--no-progress-bar", action="store_true")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    config = load_config(args.conf_file)
    timesteps = int(args.timesteps if args.timesteps is not None else config["n_timesteps"])
    n_envs = int(args.n_envs if args.n_envs is not None else config["n_envs"])
    model = build_model(config, n_envs=n_envs, seed=args.seed, vec_env_cls=SubprocVecEnv if args.subproc else DummyVecEnv,
                        verbose=1)
    output = Path(args.output)
    checkpoint = CheckpointCallback(
        save_freq=max(args.checkpoint_freq // n_envs, 1),
        save_path=str(output.with_name(output.name + "_checkpoints")),
        name_prefix="dec_ppo_feeding",
        save_vecnormalize=True,
    )
    start = time.perf_counter()
    model.learn(timesteps, callback=checkpoint, progress_bar=not args.no_progress_bar)
    elapsed = time.perf_counter() - start
    zip_path, vec_path = save_expert(model, output)
    steps_per_s = model.num_timesteps / elapsed
    report: dict[str, Any] = {
        "env_id": ENV_ID,
        "timesteps": int(model.num_timesteps),
        "n_envs": n_envs,
        "wall_clock_s": elapsed,
        "train_steps_per_s": steps_per_s,
        "full_run_estimate_s": float(config["n_timesteps"]) / steps_per_s,
        "model": display_path(zip_path),
        "vecnormalize": None if vec_path is None else display_path(vec_path),
        "cpu_count": os.cpu_count(),
    }
    if args.eval_episodes > 0:
        model.get_vec_normalize_env().training = False
        report["evaluation"] = evaluate_against_expert(model, args.eval_episodes, seed=args.seed + 1000)
    model.get_env().close()
    with open(output.with_name(output.name + ".json"), "w", encoding="utf-8") as f:
        json.dump(report, f, indent=2, default=float)
    print(json.dumps(report, indent=2, default=float))
    return report


if __name__ == "__main__":
    main()
