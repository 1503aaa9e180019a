"""Demonstration file formats and converters: ``.npz`` (no pickle), imitation-style trajectories, per-agent
arrays and CSV. :class:`~sb3_decairl.demos.joint_demos.JointDemos` exposes each as a method (``save``, ``load``,
``from_trajectories``, ...); the functions here do the work.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from sb3_decairl.common import compat
from sb3_decairl.common.agents import AgentLayout
from sb3_decairl.common.files import atomic_write
from sb3_decairl.common.validation import field_array
from sb3_decairl.persistence.reading import check_regular_file, open_regular_file, read_npz
from sb3_decairl.demos.arrays import FORMAT_NAME, FORMAT_VERSION, REQUIRED_KEYS, Trajectory, episode_ends

if TYPE_CHECKING:
    from sb3_decairl.demos import JointDemos

#: the functions that build demonstrations take the class to build (JointDemos, or a subclass) as ``cls``: the
#: container offers each of them as a method without this module importing it


# ---------------------------------------------------------------------- .npz
def save_npz(demos: JointDemos, path: str | os.PathLike[str]) -> None:
    """Write the demonstrations to ``path`` (the exact name given) as a compressed ``.npz``.

    The archive holds a format marker and version, the layout as a JSON string and the arrays; no
    pickled objects. It is written to a temporary file in the same directory and renamed, so a crash
    never leaves a half-written file.
    """
    demos.validate()
    path = os.fspath(path)
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT_NAME),
        "version": np.array(FORMAT_VERSION, dtype=np.int64),
        "layout": np.array(json.dumps(demos.agent_layout.to_dict())),
        "obs": demos.obs,
        "acts": demos.acts,
        "next_obs": demos.next_obs,
        "dones": demos.dones,
        "episode_index": demos.episode_index,
        "truncated": demos.truncated,
    }
    for name in ("rewards", "action_masks"):
        if getattr(demos, name) is not None:
            arrays[name] = getattr(demos, name)
    atomic_write(path, lambda f: np.savez_compressed(f, **arrays), binary=True)

_SCALAR_KINDS = {"format": "U", "version": "iu", "layout": "U"}
#: (number of dimensions, allowed dtype kinds) of each array field of a JointDemos archive
_ARRAY_HEADERS = {
    "obs": (2, "iuf"),
    "next_obs": (2, "iuf"),
    "acts": (2, "iuf"),
    "dones": (1, "biu"),
    "truncated": (1, "biu"),
    "episode_index": (1, "iu"),
    "rewards": (1, "iuf"),
    "action_masks": (2, "biu"),
}


def _check_metadata_header(name: str, shape: tuple[int, ...], dtype: np.dtype) -> None:
    if shape != () or dtype.kind not in _SCALAR_KINDS[name]:
        raise ValueError(f"the field {name} must be a scalar of kind {_SCALAR_KINDS[name]!r}, got shape {shape} dtype {dtype}")


def _array_header_check(agent_layout: AgentLayout) -> Any:
    """A ``read_npz`` header check of the array fields against ``agent_layout`` (before any array is read)."""
    acts_kinds = "iu" if agent_layout.is_discrete else "iuf"
    widths = {"obs": agent_layout.global_obs_dim, "next_obs": agent_layout.global_obs_dim, "acts": agent_layout.joint_action_dim}
    if agent_layout.is_discrete:
        widths["action_masks"] = int(sum(agent_layout.action_dims))

    def check(name: str, shape: tuple[int, ...], dtype: np.dtype) -> None:
        ndim, kinds = _ARRAY_HEADERS[name]
        if name == "acts":
            kinds = acts_kinds
        if dtype.kind not in kinds:
            raise ValueError(f"the field {name} has dtype {dtype}, expected one of the kinds {kinds!r}")
        if len(shape) != ndim or (name in widths and shape[1] != widths[name]):
            expected = f"[N, {widths[name]}]" if name in widths else ("[N]" if ndim == 1 else "[N, ...]")
            raise ValueError(f"the field {name} must have shape {expected}, got {list(shape)}")

    return check


def _parse_layout(text: str) -> AgentLayout:
    """The layout JSON of an archive, exactly (see :meth:`AgentLayout.from_dict`)."""

    def refuse_nan(constant: str) -> float:
        if constant == "NaN":
            raise ValueError("NaN is not a valid bound")
        return float(constant)

    return AgentLayout.from_dict(json.loads(text, parse_constant=refuse_nan))


def load_npz(cls: type[JointDemos], path: str | os.PathLike[str], agent_layout: AgentLayout | None = None) -> JointDemos:
    """Read demonstrations written by :meth:`save` and validate them.

    The file is checked before it is read (:func:`~sb3_decairl.persistence.reading.read_npz`: a regular file, a zip of
    ``.npy`` members with plain dtypes and honest sizes, never unpickled), every array's header against the
    file's layout before the array is read, and the content as :meth:`JointDemos.validate` does.

    :param cls: the container to build
    :param path: the ``.npz`` file
    :param agent_layout: when given, the file's layout must equal it
    :raises FileNotFoundError: when ``path`` does not exist
    :raises ValueError: naming the file, for a foreign, truncated or malformed file, or invalid content
    """
    path = check_regular_file(path, "demonstrations file")
    if agent_layout is not None and not isinstance(agent_layout, AgentLayout):
        raise TypeError(f"agent_layout must be an AgentLayout or None, got {type(agent_layout).__name__}")
    meta = read_npz(path, ("format", "version", "layout"), "demonstrations file", check=_check_metadata_header)
    missing = [k for k in ("format", "version", "layout") if k not in meta]
    if missing:
        raise ValueError(f"{path!r} is not a JointDemos archive: it lacks the fields {missing}")
    if str(meta["format"]) != FORMAT_NAME:
        raise ValueError(f"{path!r} is not a JointDemos archive: format marker is {str(meta['format'])[:100]!r}")
    if int(meta["version"]) != FORMAT_VERSION:
        raise ValueError(f"{path!r}: unsupported JointDemos format version {int(meta['version'])}, expected {FORMAT_VERSION}")
    try:
        file_layout = _parse_layout(str(meta["layout"]))
    except (ValueError, TypeError, RecursionError) as exc:
        raise ValueError(f"{path!r}: the field layout is not a valid agent layout ({exc})") from exc
    if agent_layout is not None:
        diff = agent_layout.difference(file_layout)
        if diff is not None:
            raise ValueError(f"{path!r}: the file's layout does not match the expected layout: it has {diff}")
    content = read_npz(path, tuple(_ARRAY_HEADERS), "demonstrations file", check=_array_header_check(file_layout))
    missing = [k for k in REQUIRED_KEYS if k not in content and k not in meta]
    if missing:
        raise ValueError(f"{path!r} is not a JointDemos archive: it lacks the fields {missing}")
    try:
        return cls(
            content["obs"],
            content["acts"],
            content["next_obs"],
            content["dones"],
            content["episode_index"],
            file_layout,
            rewards=content.get("rewards"),
            truncated=content.get("truncated"),
            action_masks=content.get("action_masks"),
        )
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{path!r}: {exc}") from exc


# ---------------------------------------------------------------------- trajectories
def _last_info_truncated(infos: Sequence[Any] | None) -> bool:
    """Whether the last step's info of a trajectory says the episode hit a time limit (SB3's VecEnv flag)."""
    if infos is None or isinstance(infos, (str, bytes)) or not hasattr(infos, "__len__") or len(infos) == 0:
        return False
    last = infos[-1]
    if not isinstance(last, Mapping):
        return False
    flag = last.get("TimeLimit.truncated", False)
    if not isinstance(flag, (bool, np.bool_)):
        raise TypeError(f"the TimeLimit.truncated info of a trajectory must be a bool, got {flag!r}")
    return bool(flag)


def from_trajectories(cls: type[JointDemos], trajectories: Sequence[Any], agent_layout: AgentLayout) -> JointDemos:
    """Build demonstrations from imitation-style trajectories (duck typed; imitation is not needed).

    Each trajectory has ``obs`` (``T + 1`` global observations), ``acts`` (``T`` joint actions),
    ``terminal`` (bool) and optionally ``rews`` (``T``). Its last row gets ``dones=True`` and
    ``truncated = not terminal or infos[-1]["TimeLimit.truncated"]`` (imitation's ``rollout`` marks every
    finished episode ``terminal``; the time-limit flag its VecEnv wrote, kept with ``exclude_infos=False``,
    tells a time limit apart). Where every step's info has an ``"action_mask"`` (as
    :meth:`to_trajectories` writes them), they become ``action_masks``.
    """
    if not isinstance(agent_layout, AgentLayout):
        raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
    if isinstance(trajectories, (str, bytes, Mapping)) or not isinstance(trajectories, Sequence):
        raise TypeError(f"trajectories must be a sequence of trajectories, got {type(trajectories).__name__}")
    if len(trajectories) == 0:
        raise ValueError("trajectories is empty: the demonstrations are empty")
    for k, traj in enumerate(trajectories):
        lacking = [f for f in ("obs", "acts", "terminal") if not hasattr(traj, f)]
        if lacking:
            raise TypeError(f"trajectories[{k}] must have obs, acts and terminal; a {type(traj).__name__} lacks {lacking}")
        if not isinstance(traj.terminal, (bool, np.bool_)):
            raise TypeError(f"trajectories[{k}].terminal must be a bool, got {traj.terminal!r} ({type(traj.terminal).__name__})")
    obs, acts, next_obs, dones, truncs, ep, rews = [], [], [], [], [], [], []
    has_rews = all(getattr(t, "rews", None) is not None for t in trajectories)
    has_masks = all(_step_masks(t) is not None for t in trajectories)
    act_kind = "int" if agent_layout.is_discrete else "float"
    for k, traj in enumerate(trajectories):
        t_obs = field_array(f"trajectories[{k}].obs", traj.obs, "float")
        t_acts = field_array(f"trajectories[{k}].acts", traj.acts, act_kind)
        if t_acts.ndim == 0 or t_acts.shape[0] == 0:
            raise ValueError(f"trajectories[{k}].acts is empty: a trajectory needs at least one action")
        n_t = t_acts.shape[0]
        if t_obs.ndim != 2 or t_obs.shape != (n_t + 1, agent_layout.global_obs_dim):
            raise ValueError(
                f"trajectories[{k}].obs must have shape [T + 1, {agent_layout.global_obs_dim}] = [{n_t + 1}, "
                f"{agent_layout.global_obs_dim}] for T = {n_t} actions, got {t_obs.shape}"
            )
        if t_acts.ndim == 1 and agent_layout.joint_action_dim == 1:
            t_acts = t_acts[:, None]
        if t_acts.ndim != 2 or t_acts.shape[1] != agent_layout.joint_action_dim:
            raise ValueError(
                f"trajectories[{k}].acts must have shape [T, {agent_layout.joint_action_dim}] (joint actions of agents "
                f"{agent_layout.agents}), got {t_acts.shape}"
            )
        obs.append(t_obs[:-1])
        next_obs.append(t_obs[1:])
        acts.append(t_acts)
        d = np.zeros(n_t, dtype=bool)
        d[-1] = True
        dones.append(d)
        tr = np.zeros(n_t, dtype=bool)
        tr[-1] = not bool(traj.terminal) or _last_info_truncated(getattr(traj, "infos", None))
        truncs.append(tr)
        ep.append(np.full(n_t, k, dtype=np.int64))
        if has_rews:
            r = field_array(f"trajectories[{k}].rews", traj.rews, "float")
            if r.ndim != 1 or r.shape[0] != n_t:
                raise ValueError(f"trajectories[{k}].rews must have shape [T] = [{n_t}], got {r.shape}")
            rews.append(r)
    masks = None
    if has_masks:
        width = int(sum(agent_layout.action_dims)) if agent_layout.is_discrete else None
        parts = []
        for k, traj in enumerate(trajectories):
            m = field_array(f"the action_mask infos of trajectories[{k}]", _step_masks(traj), "bool")
            if width is None or m.ndim != 2 or m.shape[1] != width:
                raise ValueError(
                    f"the action_mask infos of trajectories[{k}] must be [{width}] bool masks per step "
                    f"(agents' masks concatenated), got shape {m.shape}"
                )
            parts.append(m)
        masks = np.concatenate(parts)
    return cls(
        np.concatenate(obs),
        np.concatenate(acts),
        np.concatenate(next_obs),
        np.concatenate(dones),
        np.concatenate(ep),
        agent_layout,
        rewards=np.concatenate(rews) if has_rews else None,
        truncated=np.concatenate(truncs),
        action_masks=masks,
    )


def _step_masks(traj: Any) -> list[Any] | None:
    """The ``"action_mask"`` of every step's info of ``traj`` (``None`` unless every step has one)."""
    infos = getattr(traj, "infos", None)
    if infos is None or isinstance(infos, (str, bytes)):
        return None
    try:
        if len(infos) != len(traj.acts):
            return None
        if not all(isinstance(i, Mapping) and "action_mask" in i for i in infos):
            return None
        return [i["action_mask"] for i in infos]
    except TypeError:
        return None

def to_trajectories(demos: JointDemos) -> list[Any]:
    """One trajectory per episode (``terminal`` from the last row's ``dones & ~truncated``); with
    ``action_masks``, each step's info holds its ``"action_mask"``.

    Where imitation is installed these are imitation's ``types.TrajectoryWithRew`` (with rewards) or
    ``types.Trajectory`` (infos as an object array), which its algorithms take directly; otherwise
    :class:`~sb3_decairl.demos.joint_demos.Trajectory`.

    :raises ValueError: when an episode's rows are not consecutive in time (``next_obs`` of a row
        differs from ``obs`` of the following row), as in a row subsample
    """
    out = []
    imitation_types = compat.imitation_trajectory_types()
    for ep in np.unique(demos.episode_index):
        idx = np.flatnonzero(demos.episode_index == ep)
        if not np.array_equal(demos.next_obs[idx[:-1]], demos.obs[idx[1:]]):
            raise ValueError(
                f"episode {int(ep)} is not a consecutive sequence (next_obs differs from the following obs); "
                "a row subsample cannot be turned into trajectories"
            )
        last = idx[-1]
        fields: dict[str, Any] = {
            "obs": np.concatenate([demos.obs[idx], demos.next_obs[last : last + 1]]),
            "acts": demos.acts[idx].copy(),
            "infos": None if demos.action_masks is None else [{"action_mask": m} for m in demos.action_masks[idx]],
            "terminal": bool(demos.dones[last] and not demos.truncated[last]),
        }
        rews = None if demos.rewards is None else demos.rewards[idx].copy()
        if imitation_types is None:
            out.append(Trajectory(**fields, rews=rews))
            continue
        if fields["infos"] is not None:
            infos = np.empty(len(idx), dtype=object)
            infos[:] = fields["infos"]
            fields["infos"] = infos
        plain, with_rew = imitation_types
        out.append(plain(**fields) if rews is None else with_rew(**fields, rews=rews))
    return out


# ---------------------------------------------------------------------- per-agent arrays and CSV
def from_agent_arrays(
    cls: type[JointDemos],
    agent_layout: AgentLayout,
    agent_obs: Mapping[str, np.ndarray],
    agent_acts: Mapping[str, np.ndarray],
    episode_index: np.ndarray | None = None,
    dones: np.ndarray | None = None,
    rewards: np.ndarray | None = None,
) -> JointDemos:
    """Build demonstrations from per-agent state and action columns (a state/action recogniser's output).

    Rows are time steps in order. ``next_obs`` of a row is the ``obs`` of the following row of the
    same episode; the final row of each episode is terminal (``dones=True``, ``truncated=False``)
    and its ``next_obs`` is its own ``obs``, since no later state was observed.

    :param agent_layout: the agent layout
    :param agent_obs: ``{agent: [N, d_i]}`` local states, exactly one entry per agent of the layout
    :param agent_acts: ``{agent: [N]}`` (Discrete, integers) or ``{agent: [N, a_i]}`` (Box)
    :param episode_index: ``[N]`` episode ids (non-decreasing); derived from ``dones`` when not given
        (one episode when neither is given)
    :param dones: ``[N]`` episode ends; derived from ``episode_index`` when not given; when both are
        given they must agree
    :param rewards: optional ``[N]``
    """
    if not isinstance(agent_layout, AgentLayout):
        raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
    for name, mapping in (("agent_obs", agent_obs), ("agent_acts", agent_acts)):
        if not isinstance(mapping, Mapping):
            raise TypeError(f"{name} must be a dict {{agent: array}}, got {type(mapping).__name__}")
        keys = list(mapping.keys())
        missing = [a for a in agent_layout.agents if a not in mapping]
        extra = [a for a in keys if a not in agent_layout.agents]
        if missing or extra:
            raise ValueError(
                f"{name} must have one entry per agent {agent_layout.agents}; missing {missing}, unexpected {extra}"
            )
    obs_parts = []
    for agent, dim in zip(agent_layout.agents, agent_layout.obs_dims):
        arr = field_array(f"agent_obs[{agent!r}]", agent_obs[agent], "float")
        if arr.ndim != 2 or arr.shape[1] != dim:
            raise ValueError(f"agent_obs[{agent!r}] must have shape [N, {dim}], got {arr.shape}")
        obs_parts.append(arr)
    n = obs_parts[0].shape[0]
    act_parts = []
    for agent, dim in zip(agent_layout.agents, agent_layout.action_dims):
        name = f"agent_acts[{agent!r}]"
        arr = field_array(name, agent_acts[agent], "int" if agent_layout.is_discrete else "float")
        if agent_layout.is_discrete:
            if arr.ndim == 2 and arr.shape[1] == 1:
                arr = arr[:, 0]
            if arr.ndim != 1:
                raise ValueError(f"{name} must have shape [N] (one Discrete action per row), got {arr.shape}")
            arr = arr[:, None]
        elif arr.ndim != 2 or arr.shape[1] != dim:
            raise ValueError(f"{name} must have shape [N, {dim}], got {arr.shape}")
        act_parts.append(arr)
    for agent, part in zip(agent_layout.agents, obs_parts):
        if part.shape[0] != n:
            raise ValueError(f"agent_obs[{agent!r}] has {part.shape[0]} rows, agent_obs[{agent_layout.agents[0]!r}] has {n}")
    for agent, part in zip(agent_layout.agents, act_parts):
        if part.shape[0] != n:
            raise ValueError(f"agent_acts[{agent!r}] has {part.shape[0]} rows but agent_obs has {n}")
    if n == 0:
        raise ValueError("agent_obs has 0 rows: the demonstrations are empty")
    if episode_index is None and dones is None:
        episode_index = np.zeros(n, dtype=np.int64)
    if episode_index is None:
        d = field_array("dones", dones, "bool")
        if d.shape != (n,):
            raise ValueError(f"dones must have shape [{n}], got {d.shape}")
        episode_index = np.concatenate([[0], np.cumsum(d[:-1])]).astype(np.int64)
    ep = field_array("episode_index", episode_index, "int")
    if ep.shape != (n,):
        raise ValueError(f"episode_index must have shape [{n}], got {ep.shape}")
    if (np.diff(ep) < 0).any():
        row = int(np.argmax(np.diff(ep) < 0)) + 1
        raise ValueError(f"episode_index must be non-decreasing, got {int(ep[row - 1])} then {int(ep[row])} at row {row}")
    ends = episode_ends(ep)
    if dones is not None:
        d = field_array("dones", dones, "bool")
        if d.shape != (n,):
            raise ValueError(f"dones must have shape [{n}], got {d.shape}")
        if not np.array_equal(d, ends):
            row = int(np.argmax(d != ends))
            raise ValueError(
                f"dones disagrees with the episode boundaries of episode_index at row {row} "
                f"(dones={bool(d[row])}, episode ends={bool(ends[row])})"
            )
    obs = np.concatenate(obs_parts, axis=1)
    next_obs = obs.copy()
    next_obs[:-1][~ends[:-1]] = obs[1:][~ends[:-1]]
    return cls(obs, np.concatenate(act_parts, axis=1), next_obs, ends, ep, agent_layout, rewards=rewards)

def csv_columns(agent_layout: AgentLayout) -> list[str]:
    """The column names of the per-agent CSV format (see :meth:`from_agent_csv`)."""
    cols = ["episode"]
    for agent, dim, adim in zip(agent_layout.agents, agent_layout.obs_dims, agent_layout.action_dims):
        cols += [f"{agent}_obs_{k}" for k in range(dim)]
        cols += [f"{agent}_act"] if agent_layout.is_discrete else [f"{agent}_act_{j}" for j in range(adim)]
    return cols

def from_agent_csv(
    cls: type[JointDemos], agent_layout: AgentLayout, paths: str | os.PathLike[str] | Sequence[str | os.PathLike[str]]
) -> JointDemos:
    """Read per-agent state/action columns from CSV files.

    Format: a header row, then one row per time step in order, with the columns (any order)

    - ``episode``: integer episode id, non-decreasing within a file;
    - ``<agent>_obs_<k>`` for ``k = 0 .. d_i - 1``: the agent's local state;
    - ``<agent>_act`` (Discrete, an integer) or ``<agent>_act_<j>`` for ``j = 0 .. a_i - 1`` (Box);
    - optional ``reward``.

    Any other column is an error. Several files are concatenated, each file's episodes after the
    previous file's (ids renumbered 0, 1, ...). Episode structure as in :meth:`from_agent_arrays`
    (the last row of an episode is terminal with ``next_obs = obs``). :meth:`to_agent_csv` writes it.

    :param agent_layout: the agent layout
    :param paths: one CSV path or a sequence of them
    """
    if not isinstance(agent_layout, AgentLayout):
        raise TypeError(f"agent_layout must be an AgentLayout, got {type(agent_layout).__name__}")
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not isinstance(paths, Sequence):
        raise TypeError(f"paths must be a CSV path or a sequence of them, got {type(paths).__name__}")
    if len(paths) == 0:
        raise ValueError("from_agent_csv needs at least one CSV path")
    expected = csv_columns(agent_layout)
    all_rows: list[np.ndarray] = []
    all_eps: list[np.ndarray] = []
    rewards: list[np.ndarray] = []
    offset = 0
    has_reward: bool | None = None
    for path in paths:
        path = check_regular_file(path, "CSV file")
        try:
            header, values = _read_csv(path, expected)
        except (UnicodeDecodeError, csv.Error) as exc:
            raise ValueError(f"{path!r} is not a readable CSV text file: {exc}") from exc
        file_reward = "reward" in header
        if has_reward is not None and has_reward != file_reward:
            raise ValueError(f"{path!r}: the column reward must be in all CSV files or in none")
        has_reward = file_reward
        order = [header.index(c) for c in expected]
        if not values:
            raise ValueError(f"{path!r} has no data rows: the demonstrations are empty")
        table = np.asarray(values, dtype=np.float64)
        eps = _integer_column(table[:, header.index("episode")], f"{path!r}: the column episode")
        if (np.diff(eps) < 0).any():
            row = int(np.argmax(np.diff(eps) < 0)) + 1
            raise ValueError(f"{path!r}: the column episode must be non-decreasing (row {row + 1} goes back)")
        _, renumbered = np.unique(eps, return_inverse=True)
        all_eps.append(renumbered.astype(np.int64) + offset)
        offset += int(renumbered.max()) + 1
        all_rows.append(table[:, order])
        if file_reward:
            rewards.append(table[:, header.index("reward")])
    table = np.concatenate(all_rows)
    agent_obs: dict[str, np.ndarray] = {}
    agent_acts: dict[str, np.ndarray] = {}
    col = 1
    for agent, dim, adim in zip(agent_layout.agents, agent_layout.obs_dims, agent_layout.action_dims):
        agent_obs[agent] = table[:, col : col + dim]
        col += dim
        if agent_layout.is_discrete:
            agent_acts[agent] = _integer_column(table[:, col], f"{path!r}: the column {agent}_act")
            col += 1
        else:
            agent_acts[agent] = table[:, col : col + adim]
            col += adim
    try:
        return from_agent_arrays(
            cls,
            agent_layout,
            agent_obs,
            agent_acts,
            episode_index=np.concatenate(all_eps),
            rewards=np.concatenate(rewards) if has_reward else None,
        )
    except ValueError as exc:
        names = ", ".join(repr(os.fspath(p)) for p in paths)
        raise ValueError(f"{names}: {exc}") from exc

def _read_csv(path: str, expected: Sequence[str]) -> tuple[list[str], list[list[float]]]:
    """Header and rows of one CSV file of :func:`from_agent_csv`, checked against the expected columns."""
    with open_regular_file(path, "CSV file", text=True) as f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise ValueError(f"{path!r} is empty: the demonstrations are empty") from None
        missing = [c for c in expected if c not in header]
        extra = [c for c in header if c not in expected and c != "reward"]
        if missing or extra:
            raise ValueError(
                f"{path!r}: CSV columns do not match the layout's columns {list(expected)[:8]}...: missing {missing}, unexpected {extra[:20]}"
            )
        if len(set(header)) != len(header):
            raise ValueError(f"{path!r}: duplicated CSV columns in {header}")
        values = []
        for line_no, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise ValueError(f"{path!r} line {line_no}: {len(row)} values, expected {len(header)}")
            try:
                values.append([float(v) for v in row])
            except ValueError as exc:
                raise ValueError(f"{path!r} line {line_no}: {exc}") from exc
    return header, values


def _integer_column(values: np.ndarray, name: str) -> np.ndarray:
    """A CSV column of whole numbers (``3`` or ``3.0``; not ``2.5``, ``inf`` or beyond ``2**53``) as int64."""
    whole = np.isfinite(values) & (np.abs(values) <= 2.0**53)
    whole[whole] = values[whole] == np.round(values[whole])
    if not whole.all():
        row = int(np.argmax(~whole))
        raise ValueError(f"{name} must hold integers, got {values[row]} in data row {row + 1}")
    return values.astype(np.int64)


def to_agent_csv(demos: JointDemos, path: str | os.PathLike[str]) -> None:
    """Write the per-agent CSV format read by :meth:`from_agent_csv` (atomically).

    ``next_obs`` and ``truncated`` are not stored: the reader rebuilds them from the row order.
    Floats are written with ``repr``, so float32 values read back exactly.
    """
    agent_layout = demos.agent_layout
    header = csv_columns(agent_layout) + (["reward"] if demos.rewards is not None else [])
    obs_parts = agent_layout.split_obs(demos.obs)
    act_parts = agent_layout.split_actions(demos.acts)

    def write(f: Any) -> None:
        writer = csv.writer(f)
        writer.writerow(header)
        for i in range(len(demos)):
            row: list[str] = [str(int(demos.episode_index[i]))]
            for o, a in zip(obs_parts, act_parts):
                row += [repr(float(v)) for v in o[i]]
                row += [str(int(a[i]))] if agent_layout.is_discrete else [repr(float(v)) for v in a[i]]
            if demos.rewards is not None:
                row.append(repr(float(demos.rewards[i])))
            writer.writerow(row)

    atomic_write(os.fspath(path), write, binary=False)
