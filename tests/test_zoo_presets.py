"""The generated blocks of the zoo configs (:mod:`sb3_decairl.zoo_presets`): YAML that reads back as the recipe, a
stale block found and rewritten, the hand-written rest of the file kept."""

from __future__ import annotations

import pytest
import yaml
from torch import nn

from sb3_decairl import zoo_presets


def test_an_entry_reads_back_as_the_values_it_was_written_from():
    entry = {"normalize": False, "lr": 3e-5, "rate": 0.001, "n": 8, "sizes": (256, 256), "word": "shaped",
             "tricky": "true", "env_kwargs": {"offset": 0.15},
             "policy_kwargs": {"net_arch": {"pi": [64]}, "activation_fn": nn.ReLU, "log_std_init": -3.2}}
    text = zoo_presets.render_entry("some/Env-v0", entry)
    back = yaml.safe_load(text)["some/Env-v0"]
    assert back["lr"] == 3e-5 and isinstance(back["lr"], float) and back["rate"] == 0.001
    assert back["tricky"] == "true" and back["sizes"] == [256, 256] and back["env_kwargs"] == {"offset": 0.15}
    assert eval(back["policy_kwargs"], {"__builtins__": {}, "dict": dict, "nn": nn}) == entry["policy_kwargs"]


def test_a_value_with_no_yaml_form_is_refused():
    with pytest.raises(TypeError, match="no YAML form"):
        zoo_presets.render_entry("e", {"x": object()})
    with pytest.raises(TypeError, match="no rl-zoo3 form"):
        zoo_presets.render_entry("e", {"policy_kwargs": {"activation_fn": object}})


def test_a_stale_block_is_found_and_rewritten_and_the_rest_kept(tmp_path, monkeypatch):
    monkeypatch.setattr(zoo_presets, "CONFIG_DIRS", (tmp_path,))
    monkeypatch.setattr(zoo_presets, "GENERATED", {"x.yml": {"some/Env-v0": lambda: {"n": 3}}})
    path = tmp_path / "x.yml"
    path.write_text(f"# hand-written\n{zoo_presets._BEGIN}\nsome/Env-v0:\n  n: 2\n{zoo_presets._END}\n\nother: {{a: 1}}\n")
    assert zoo_presets.stale_blocks() == [path]
    assert zoo_presets.main(["--check"]) == 1
    assert zoo_presets.write_blocks() == [path]
    data = yaml.safe_load(path.read_text())
    assert data == {"some/Env-v0": {"n": 3}, "other": {"a": 1}} and path.read_text().startswith("# hand-written\n")
    assert zoo_presets.stale_blocks() == [] and zoo_presets.main(["--check"]) == 0


def test_a_file_without_its_markers_is_named():
    with pytest.raises(ValueError, match="no '# BEGIN generated"):
        zoo_presets._split("sb3_decairl/Feeding-v0:\n  n: 1\n", "f.yml")
