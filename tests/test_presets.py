"""Named presets: each resolves to a valid config; toy-ppo carries the paper table's values."""

from __future__ import annotations

import pytest

from hrl4in_jax.presets import DEFAULT_PRESET, PRESETS


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_is_a_valid_config(name):
    preset = PRESETS[name]
    assert preset.description and "\n" not in preset.description
    assert preset.config.validate() is preset.config
    assert preset.config.num_updates >= 1


def test_default_preset_exists():
    assert DEFAULT_PRESET in PRESETS


def test_toy_ppo_uses_the_paper_table():
    config = PRESETS["toy-ppo"].config
    ppo = config.ppo
    assert (config.algo, config.env.name) == ("ppo", "toy")
    assert (ppo.lr, ppo.gamma, ppo.clip_eps, ppo.ent_coef) == (1e-4, 0.99, 0.2, 0.01)
    assert (ppo.update_epochs, ppo.num_minibatches, config.num_steps) == (4, 8, 256)
    assert config.network.gru_size == 512
