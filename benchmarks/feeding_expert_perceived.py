"""Is a feeding episode infeasible for a robot that trusts its perturbed view? The scripted expert acting on it.

The deployment condition offsets what the robot perceives of the human (its observation's entries 17-24: head
position, head orientation, spoon force) by ``--offset``. The scripted expert reads the simulator, so it never meets
the offset. Here the expert's robot part steers instead to the mouth as computed from the head pose *the robot
perceives* (the perceived quaternion renormalised), the human part unchanged; the same episodes as
``feeding_failures.py`` (env seed ``--seed + i``). An episode that fails for this expert is one a policy trusting the
perceived head pose cannot solve; one it solves is feasible on the robot's view (the view also holds the unperturbed
spoon-to-mouth vector, entries 7-9).

``--compare JSON`` (an output of ``feeding_failures.py`` on the same episodes) lists, for each policy there, its
failed episodes beside the perceived-view expert's.

Run::

    python -m benchmarks.feeding_expert_perceived [--episodes 100] [--offset 0.1] \
        [--compare benchmarks/results/feeding_table1.json]

Writes ``benchmarks/results/feeding_expert_perceived.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
import torch

from benchmarks.feeding_failures import run_episodes

from sb3_decairl.common.files import write_json
from sb3_decairl.envs.feeding import FeedingEnv
from sb3_decairl.envs.feeding.env import ROBOT_PERCEIVED_HUMAN
from sb3_decairl.envs.feeding.expert import FeedingScriptedExpert
from sb3_decairl.envs.feeding.scene import MOUTH_OFFSET

RESULTS = Path(__file__).resolve().parent / "results"


def perceived_mouth(robot_obs: np.ndarray) -> np.ndarray:
    """The mouth in the world as the robot's observation places it: its perceived head position and orientation."""
    head = np.asarray(robot_obs[ROBOT_PERCEIVED_HUMAN], dtype=float)
    pos, orn = head[:3], head[3:7]
    orn = orn / max(float(np.linalg.norm(orn)), 1e-9)
    return np.array(p.multiplyTransforms(tuple(pos), tuple(orn), MOUTH_OFFSET, (0, 0, 0, 1))[0])


class PerceivedViewExpert(FeedingScriptedExpert):
    """The scripted expert whose robot steers to :func:`perceived_mouth` of the current robot observation."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        self._rows = np.atleast_2d(np.asarray(observation))
        return super().predict(observation, state, episode_start, deterministic)

    def joint_action(self, env: FeedingEnv) -> np.ndarray:
        row = self._rows[self.envs.index(env)]
        true_mouth = env.mouth_position
        env.mouth_position = lambda: perceived_mouth(row)
        try:
            robot = self.robot_action(env)
        finally:
            env.mouth_position = true_mouth
        return np.concatenate([robot, self.human_action(env)])


def failed_indices(res: dict[str, Any]) -> list[int]:
    """The indices of the failed episodes of one ``run_episodes`` result."""
    return [i for i, failed in enumerate(res["failed"]) if failed]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--offset", type=float, default=0.1)
    parser.add_argument("--compare", default=str(RESULTS / "feeding_table1.json"))
    parser.add_argument("--output", default=str(RESULTS / "feeding_expert_perceived.json"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    t = time.perf_counter()
    runs = {
        "scripted expert (simulator state)": run_episodes(lambda venv: FeedingScriptedExpert(venv.envs),
                                                          args.episodes, args.seed, args.offset),
        "scripted expert on the perceived head pose": run_episodes(lambda venv: PerceivedViewExpert(venv.envs),
                                                                   args.episodes, args.seed, args.offset),
    }
    for name, res in runs.items():
        print(f"{name:>44s}: reward {res['mean_reward']:7.1f} (median {res['median_reward']:6.1f}), failed "
              f"{res['failed_episodes']:3d}/{res['n_episodes']} {failed_indices(res)}, steps {res['mean_steps']:5.1f}",
              flush=True)
    result: dict[str, Any] = {"what": __doc__.splitlines()[0], "episodes": args.episodes, "seed": args.seed,
                              "offset": args.offset, "policies": runs}
    compare = Path(args.compare)
    if compare.exists():
        data = json.loads(compare.read_text())
        if (data["episodes"], data["seed"], data["offset"]) == (args.episodes, args.seed, args.offset):
            perceived = set(failed_indices(runs["scripted expert on the perceived head pose"]))
            result["compared_with"] = compare.name
            result["failed_episodes_of"] = {}
            for name, res in data["policies"].items():
                failed = failed_indices(res)
                if 0 < len(failed) <= 10:
                    shared = sorted(perceived & set(failed))
                    result["failed_episodes_of"][name] = {"failed": failed, "also_failed_by_perceived_expert": shared}
                    print(f"{name:>44s}: failed {failed}; of these the perceived-view expert fails {shared}")
    result["seconds"] = time.perf_counter() - t
    write_json(Path(args.output), result)
    return result


if __name__ == "__main__":
    main()
