"""The onion line drawn as an RGB picture from a joint state index.

:func:`render_rgb` is the env's ``render_mode="rgb_array"`` picture (``[120, 160, 3]``, numpy only, fast: what
SB3's video recorder and the tests use). :func:`render_frame` is the same scene enlarged for a person to watch
(``scale`` times, 3 by default), with a caption line on top (:func:`step_caption`: step, each agent's action, the
reward) and a legend strip below naming every colour and mark; its text is drawn with matplotlib (a dependency
of the package), imported only when it is called.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sb3_decairl.envs.onion.model import (
    ACTIONS,
    AGENTS,
    E_BIN,
    E_CONVEYOR,
    E_FRONT,
    E_HOME,
    INTERACTION,
    N_COMBOS,
    O_CONVEYOR,
    O_FRONT,
    O_HOME,
    O_UNKNOWN,
    PREDICTIONS,
    SINK,
    decode_joint,
)

_COLORS = {
    "background": (235, 235, 225),
    "conveyor": (90, 90, 90),
    "bin": (120, 80, 40),
    "robot": (40, 90, 200),
    "human": (230, 140, 30),
    PREDICTIONS[0]: (200, 200, 200),
    PREDICTIONS[1]: (200, 30, 30),
    PREDICTIONS[2]: (30, 170, 50),
    "interaction": (250, 210, 0),
    "sink": (20, 20, 20),
}
_HEIGHT, _WIDTH = 120, 160


def _fill(img: np.ndarray, y: int, x: int, half: int, color: tuple[int, int, int]) -> None:
    img[max(y - half, 0) : y + half + 1, max(x - half, 0) : x + half + 1] = color


def _disc(img: np.ndarray, y: int, x: int, radius: int, color: tuple[int, int, int]) -> None:
    yy, xx = np.ogrid[: img.shape[0], : img.shape[1]]
    img[(yy - y) ** 2 + (xx - x) ** 2 <= radius**2] = color


def render_rgb(state_index: int) -> np.ndarray:
    """A ``[120, 160, 3]`` uint8 picture of a joint state (index 256: the sink).

    The conveyor runs across the middle, the robot works above it, the human below, the bin is on the
    right. Each sorter's hand is a square in its colour (robot blue, human orange) at its end-effector
    location; its onion is a disc coloured by prediction (grey unknown, red bad, green good). A yellow
    frame marks an interaction state; the sink is a dark picture with a red frame.
    """
    img = np.empty((_HEIGHT, _WIDTH, 3), dtype=np.uint8)
    if state_index == SINK:
        img[:] = _COLORS["sink"]
        img[:3], img[-3:], img[:, :3], img[:, -3:] = (200, 30, 30), (200, 30, 30), (200, 30, 30), (200, 30, 30)
        return img
    img[:] = _COLORS["background"]
    img[50:71, :130] = _COLORS["conveyor"]
    img[40:81, 132:158] = _COLORS["bin"]
    locals_ = decode_joint(int(state_index))
    for side, (agent, (o, e, p, flag)) in enumerate(zip(AGENTS, locals_)):
        sign = -1 if side == 0 else 1
        mid = 60
        eef_pos = {
            E_BIN: (mid + sign * 12, 145),
            E_CONVEYOR: (mid + sign * 6, 40 + 50 * side),
            E_FRONT: (mid + sign * 48, 40 + 50 * side),
            E_HOME: (mid + sign * 22, 40 + 50 * side),
        }
        onion_pos = {O_CONVEYOR: (mid + sign * 5, 20 + 50 * side), O_FRONT: eef_pos[E_FRONT], O_HOME: eef_pos[E_HOME]}
        if o != O_UNKNOWN:
            y, x = onion_pos[o]
            _disc(img, y, x + (8 if o in (O_FRONT, O_HOME) else 0), 4, _COLORS[PREDICTIONS[p]])
        y, x = eef_pos[e]
        _fill(img, y, x, 4, _COLORS[agent])
    if bool(INTERACTION[divmod(int(state_index), N_COMBOS)]):
        c = _COLORS["interaction"]
        img[:2], img[-2:], img[:, :2], img[:, -2:] = c, c, c, c
    return img


# ---------------------------------------------------------------------------------- the frame for people
#: legend entries, in reading order (3 columns): (kind of swatch, colour key, label)
_LEGEND = (
    ("square", "robot", "robot hand"),
    ("square", "human", "human hand"),
    ("block", "bin", "bin (bad onions)"),
    ("disc", PREDICTIONS[1], "onion: bad"),
    ("disc", PREDICTIONS[2], "onion: good"),
    ("block", "conveyor", "conveyor"),
    ("border", "interaction", "interaction state"),
    ("sink", "sink", "sink: invalid action"),
    ("none", "background", "no disc: no onion yet"),
)
_PANEL = (250, 250, 245)
_TEXT = "#202020"
_MUTED = "#707070"


def _legend_swatch(img: np.ndarray, kind: str, key: str, y: int, x: int, size: int) -> None:
    """A legend swatch of ``size`` pixels with its top-left corner at ``(y, x)``, drawn as the scene draws it."""
    color = _COLORS[key]
    half = size // 2
    cy, cx = y + half, x + half
    if kind == "square":
        _fill(img, cy, cx, max(half - 1, 1), color)
    elif kind == "disc":
        _disc(img, cy, cx, max(half - 1, 1), color)
    elif kind == "block":
        img[y : y + size, x : x + size] = color
    elif kind == "border":
        img[y : y + size, x : x + size] = _COLORS["background"]
        w = max(size // 5, 2)
        img[y : y + w, x : x + size] = img[y + size - w : y + size, x : x + size] = color
        img[y : y + size, x : x + w] = img[y : y + size, x + size - w : x + size] = color
    elif kind == "sink":
        img[y : y + size, x : x + size] = (200, 30, 30)
        w = max(size // 6, 1)
        img[y + w : y + size - w, x + w : x + size - w] = color
    else:  # "none": an empty patch of the scene's background, outlined
        img[y : y + size, x : x + size] = (150, 150, 150)
        img[y + 1 : y + size - 1, x + 1 : x + size - 1] = color


def frame_layout(scale: int = 3) -> dict[str, tuple[int, int]]:
    """Row ranges ``(start, stop)`` of the caption, the scene and the legend in a :func:`render_frame` picture."""
    scale = _check_scale(scale)
    caption = 14 * scale
    scene = _HEIGHT * scale
    rows = -(-len(_LEGEND) // 3)
    legend = rows * 9 * scale + 3 * scale
    return {"caption": (0, caption), "scene": (caption, caption + scene), "legend": (caption + scene, caption + scene + legend)}


def _check_scale(scale: int) -> int:
    if isinstance(scale, bool) or not isinstance(scale, (int, np.integer)) or scale < 1:
        raise ValueError(f"scale must be a positive integer, got {scale!r}")
    return int(scale)


def step_caption(
    step: int | None = None,
    actions: Sequence[int] | None = None,
    reward: float | None = None,
    prefix: str = "",
) -> str:
    """The two-line caption of a frame: ``"<prefix>step 3 | reward +1"`` then ``"robot: pick | human: inspect"``.

    :param step: the env step that led to the state (0, or ``None`` with no actions: the start of the episode)
    :param actions: the step's ``(robot, human)`` actions (indices into ``ACTIONS``); ``None`` at the start
    :param reward: the step's reward
    :param prefix: text put before the first line (e.g. ``"episode 1/3 | "``)
    """
    first = [] if step is None else [f"step {int(step)}"]
    if actions is None:
        second = "start of the episode" if step is None or int(step) == 0 else ""
    else:
        if len(actions) != len(AGENTS):
            raise ValueError(f"actions must hold one action per agent {AGENTS}, got {actions!r}")
        second = " | ".join(f"{agent}: {ACTIONS[int(a)]}" for agent, a in zip(AGENTS, actions))
    if reward is not None:
        first.append(f"reward {float(reward):+g}")
    return prefix + " | ".join(first) + "\n" + second


def render_frame(state_index: int, caption: str | None = None, scale: int = 3) -> np.ndarray:
    """A picture of a joint state for people: the :func:`render_rgb` scene ``scale`` times larger, with text.

    At the default ``scale=3`` it is ``[492, 480, 3]`` uint8: a 42-pixel caption on top (``caption``: up to two
    lines split at ``"\\n"``, e.g. from :func:`step_caption`, the first in bold; empty when ``None``), the 360x480 scene (each scene pixel a 3x3 block, so the
    colours are exactly :func:`render_rgb`'s), labelled with each sorter's side and its hand's front/home rows,
    then a 90-pixel legend of the colours and marks: robot and human hands, bad and good onions, the bin, the
    conveyor, the interaction border, the sink, and the empty patch for no onion (an onion is drawn only once
    detected, so its quality is always known: grey, "unknown", does not occur in a valid state). Every height
    scales with ``scale`` (see :func:`frame_layout`).
    """
    scale = _check_scale(scale)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    layout = frame_layout(scale)
    height, width = layout["legend"][1], _WIDTH * scale
    img = np.empty((height, width, 3), dtype=np.uint8)
    img[:] = _PANEL
    scene = render_rgb(state_index)
    y0, y1 = layout["scene"]
    img[y0:y1] = np.repeat(np.repeat(scene, scale, axis=0), scale, axis=1)
    img[y1 : y1 + max(scale // 2, 1)] = (180, 180, 175)  # a rule between the scene and the legend
    ly0 = layout["legend"][0] + scale
    row_h, col_w, size = 9 * scale, width // 3, 6 * scale
    entries = []
    for i, (kind, key, label) in enumerate(_LEGEND):
        r, c = divmod(i, 3)
        y, x = ly0 + r * row_h + (row_h - size) // 2, c * col_w + 2 * scale
        _legend_swatch(img, kind, key, y, x, size)
        entries.append((label, x + size + 2 * scale, y + size / 2))
    dpi = 100.0
    fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    fig.figimage(img, 0, 0, origin="upper")
    px = 72.0 / dpi  # points per pixel

    def text(x: float, y_from_top: float, s: str, size_px: float, color: str, weight: str = "normal") -> None:
        fig.text(x, height - y_from_top, s, transform=None, fontsize=size_px * px, color=color, va="center",
                 ha="left", family="DejaVu Sans", weight=weight)

    for label, x, y in entries:
        text(x, y, label, 3.6 * scale, _TEXT)
    if caption:
        lines = caption.split("\n")
        if len(lines) > 2:
            raise ValueError(f"caption holds at most two lines, got {len(lines)}")
        for k, line in enumerate(lines):
            text(3 * scale, (4 + 6.5 * k + (1.5 if len(lines) == 1 else 0)) * scale, line, 4.0 * scale, _TEXT,
                 weight="bold" if k == 0 else "normal")
    if state_index != SINK:
        text(4 * scale, y0 + 4 * scale, "ROBOT side", 3.2 * scale, "#1c3f8f", weight="bold")
        text(4 * scale, y1 - 4 * scale, "HUMAN side", 3.2 * scale, "#9a5a0a", weight="bold")
        for row, name in ((12, "front"), (38, "home"), (82, "home"), (108, "front")):
            text(4 * scale, y0 + row * scale, name, 3.0 * scale, _MUTED)
        text(4 * scale, y0 + 60 * scale, "conveyor", 3.2 * scale, "#e0e0e0")
    else:
        text(width / 2 - 40 * scale, y0 + 60 * scale, "SINK: an invalid joint action", 4.0 * scale, "#f0f0f0", weight="bold")
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
