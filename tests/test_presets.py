"""Named presets: each resolves to a valid config; toy-ppo carries the paper table's values."""

from __future__ import annotations

import dataclasses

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


def test_toy_hrl4in_paper_keeps_the_paper_table():
    config = PRESETS["toy-hrl4in-paper"].config
    ll, hrl = config.ppo, config.hrl
    assert (ll.lr, hrl.hl.lr, hrl.hl_freeze_updates) == (1e-4, 1e-5, 500)
    assert (ll.gamma, hrl.hl.gamma, hrl.hl_return) == (0.99, 0.99, "original")
    assert (ll.clip_eps, ll.ent_coef, hrl.hl.clip_eps, hrl.hl.ent_coef) == (0.2, 0.01, 0.2, 0.01)
    assert (hrl.intrinsic, hrl.intrinsic_scale, hrl.option_len) == ("paper", 30.0, 4)
    assert hrl.subgoal_init_std == (0.2, 0.2, 0.5, 0.5)
    assert config.network.gru_size == 512 and config.num_steps == 256


@pytest.mark.parametrize("name", ["toy-hrl4in-quick", "toy-hrl4in-gpu"])
def test_small_hrl4in_presets_discount_the_hl_per_env_step(name):
    # With our per-cell shaping and γ ≈ 1 once per option the HL's value hardly depends on the
    # path length; these presets learn short paths only with γ^k per option of k steps.
    config = PRESETS[name].config
    toy = config.env.toy
    assert (toy.shaping_per_cell, toy.shaped_reward) == (0.1, False) and config.env.timeout_terminal
    assert (config.hrl.hl_return, config.hrl.hl.gamma, config.hrl.hl.lr) == ("smdp", 0.99, 3e-4)


def test_toy_hrl4in_gpu_is_the_quick_learner_with_more_envs_and_updates():
    quick, gpu = PRESETS["toy-hrl4in-quick"].config, PRESETS["toy-hrl4in-gpu"].config
    for c in (quick, gpu):  # minibatches of the same number of whole env sequences
        assert c.num_envs // c.ppo.num_minibatches == c.num_envs // c.hrl.hl.num_minibatches == 8
    assert gpu.num_updates >= 2 * quick.num_updates
    same = lambda c: dataclasses.replace(
        c,
        ppo=dataclasses.replace(c.ppo, num_minibatches=1),
        hrl=dataclasses.replace(c.hrl, hl=dataclasses.replace(c.hrl.hl, num_minibatches=1)),
        num_envs=1,
        total_env_steps=1,
        chunk_updates=1,
    )
    assert same(gpu) == same(quick)


def test_toy_hrl4in_decay_is_toy_hrl4in_gpu_with_a_subgoal_std_decay():
    gpu, decay = PRESETS["toy-hrl4in-gpu"].config, PRESETS["toy-hrl4in-decay"].config
    assert (gpu.hrl.subgoal_std_final, decay.hrl.subgoal_std_final) == (1.0, 0.25)
    assert dataclasses.replace(decay, hrl=gpu.hrl) == gpu
