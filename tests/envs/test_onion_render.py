"""The onion line's pictures: the env's small ``render_rgb`` and the enlarged, captioned ``render_frame``."""

import numpy as np
import pytest

from sb3_decairl.envs.onion.model import (
    E_BIN,
    E_FRONT,
    E_HOME,
    GOOD,
    O_FRONT,
    O_UNKNOWN,
    SINK,
    UNKNOWN,
    encode_joint,
)
from sb3_decairl.envs.onion.render import (
    _COLORS,
    _PANEL,
    frame_layout,
    render_frame,
    render_rgb,
    step_caption,
)

SCALE = 3
#: scene columns (in frame pixels) right of every label drawn on the scene: there the frame is the scene enlarged
FREE_X = 100


@pytest.fixture(scope="module")
def states():
    holding = encode_joint((O_FRONT, E_FRONT, GOOD), (O_UNKNOWN, E_HOME, UNKNOWN))
    other = encode_joint((O_UNKNOWN, E_BIN, UNKNOWN), (O_UNKNOWN, E_HOME, UNKNOWN))
    return holding, other


@pytest.fixture(scope="module")
def frames(states):
    holding, other = states
    return {
        "holding": render_frame(holding, step_caption(3, (2, 3), 1.0)),
        "holding_other_caption": render_frame(holding, step_caption(4, (0, 0), 0.0)),
        "other": render_frame(other, step_caption(3, (2, 3), 1.0)),
        "sink": render_frame(SINK, "step 5 | reward +0\nrobot: pick | human: pick"),
    }


def _enlarged(state):
    return np.repeat(np.repeat(render_rgb(state), SCALE, axis=0), SCALE, axis=1)


def test_env_picture_keeps_its_shape():
    img = render_rgb(0)
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8


def test_frame_shape_dtype_and_layout(frames):
    layout = frame_layout(SCALE)
    assert layout["caption"][0] == 0 and layout["caption"][1] == layout["scene"][0]
    assert layout["scene"][1] - layout["scene"][0] == 120 * SCALE and layout["scene"][1] == layout["legend"][0]
    for f in frames.values():
        assert f.dtype == np.uint8 and f.shape == (layout["legend"][1], 160 * SCALE, 3) == (492, 480, 3)
    assert render_frame(0, scale=2).shape == (frame_layout(2)["legend"][1], 320, 3)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="scale"):
            render_frame(0, scale=bad)


def test_scene_is_the_env_picture_enlarged(frames, states):
    y0, y1 = frame_layout(SCALE)["scene"]
    for name, state in (("holding", states[0]), ("other", states[1])):
        assert np.array_equal(frames[name][y0:y1, FREE_X:], _enlarged(state)[:, FREE_X:])


def test_legend_shows_every_colour(frames):
    y0, y1 = frame_layout(SCALE)["legend"]
    legend = frames["other"][y0:y1]
    assert not np.all(legend == np.array(_PANEL, dtype=np.uint8))
    ink = np.any(legend != np.array(_PANEL, dtype=np.uint8), axis=-1).mean()
    assert 0.05 < ink < 0.6  # swatches and labels, not a solid block
    colours = {tuple(c) for c in legend.reshape(-1, 3)}
    for key in ("robot", "human", "bad", "good", "bin", "conveyor", "interaction", "sink"):
        assert tuple(_COLORS[key]) in colours, key
    assert np.array_equal(legend, frames["sink"][y0:y1])  # the same legend on every frame


def test_different_states_and_captions_give_different_frames(frames):
    (c0, c1), (s0, s1) = frame_layout(SCALE)["caption"], frame_layout(SCALE)["scene"]
    a, b = frames["holding"], frames["other"]
    assert not np.array_equal(a[s0:s1], b[s0:s1])
    assert np.array_equal(a[c0:c1], b[c0:c1])  # same caption
    other_caption = frames["holding_other_caption"]
    assert not np.array_equal(a[c0:c1], other_caption[c0:c1])
    assert np.array_equal(a[c1:], other_caption[c1:])  # the caption touches its own rows only
    blank = render_frame(encode_joint((O_UNKNOWN, E_BIN, UNKNOWN), (O_UNKNOWN, E_HOME, UNKNOWN)))
    assert np.all(blank[c0:c1] == np.array(_PANEL, dtype=np.uint8))


def test_sink_frame_is_the_sink_picture(frames):
    y0, y1 = frame_layout(SCALE)["scene"]
    scene, sink = frames["sink"][y0:y1], _enlarged(SINK)
    border = np.zeros(scene.shape[:2], dtype=bool)
    border[: 3 * SCALE], border[-3 * SCALE :], border[:, : 3 * SCALE], border[:, -3 * SCALE :] = True, True, True, True
    assert np.all(scene[border] == (200, 30, 30))
    assert np.array_equal(scene[border], sink[border])
    same = np.all(scene == sink, axis=-1).mean()
    assert same > 0.95  # all but the centred "SINK" label
    assert np.all(scene[~border & np.all(scene == sink, axis=-1)] == _COLORS["sink"])
    assert not np.array_equal(frames["sink"][y0:y1], frames["other"][y0:y1])


def test_step_caption():
    assert step_caption(3, (2, 3), 1.0) == "step 3 | reward +1\nrobot: pick | human: inspect"
    assert step_caption(0) == "step 0\nstart of the episode"
    assert step_caption(7, (0, 5), prefix="ep 1/2 | ") == "ep 1/2 | step 7\nrobot: noop | human: place_bin"
    with pytest.raises(ValueError, match="one action per agent"):
        step_caption(1, (0,))
    with pytest.raises(ValueError, match="two lines"):
        render_frame(0, "a\nb\nc")
