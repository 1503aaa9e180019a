"""The onion line drawn as a small RGB picture (``render_mode="rgb_array"``) from a joint state index."""

from __future__ import annotations

import numpy as np

from sb3_decairl.envs.onion_model import (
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


