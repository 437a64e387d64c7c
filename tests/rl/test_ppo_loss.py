"""The PPO objective against a plain-numpy transcription of the formulas."""

import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.rl.ppo_loss import normalize_advantages, ppo_objective

EPS, VF, ENT = 0.2, 0.5, 0.01


def _inputs(seed, shape=(8, 4)):
    rng = np.random.default_rng(seed)
    old_lp = rng.normal(size=shape) - 2
    return dict(
        log_prob=old_lp + 0.3 * rng.normal(size=shape),
        old_log_prob=old_lp,
        advantages=rng.normal(size=shape) * 3 + 1,
        value=rng.normal(size=shape),
        old_value=rng.normal(size=shape),
        returns=rng.normal(size=shape),
        entropy=rng.random(shape),
    )


def _reference(x, mask):
    m = np.ones_like(x["advantages"], bool) if mask is None else mask
    sel = {k: v[m] for k, v in x.items()}
    a = sel["advantages"]
    a = (a - a.mean()) / (a.std() + 1e-8)
    ratio = np.exp(sel["log_prob"] - sel["old_log_prob"])
    policy = -np.mean(np.minimum(ratio * a, np.clip(ratio, 1 - EPS, 1 + EPS) * a))
    v, ov, ret = sel["value"], sel["old_value"], sel["returns"]
    v_clip = ov + np.clip(v - ov, -EPS, EPS)
    value = 0.5 * np.mean(np.maximum((v - ret) ** 2, (v_clip - ret) ** 2))
    ent = sel["entropy"].mean()
    return {
        "loss/total": policy + VF * value - ENT * ent,
        "loss/policy": policy,
        "loss/value": value,
        "loss/entropy": ent,
        "approx_kl": np.mean(ratio - 1 - np.log(ratio)),
        "clip_frac": np.mean(np.abs(ratio - 1) > EPS),
        "ratio_max_dev": np.max(np.abs(ratio - 1)),
    }


def _objective(x, mask=None):
    arrays = {k: jnp.asarray(v, jnp.float32) for k, v in x.items()}
    mask = None if mask is None else jnp.asarray(mask)
    return ppo_objective(**arrays, clip_eps=EPS, vf_coef=VF, ent_coef=ENT, mask=mask)


@pytest.mark.parametrize("masked", [False, True])
def test_objective_matches_numpy_formulas(masked):
    x = _inputs(0)
    mask = np.random.default_rng(1).random((8, 4)) < 0.6 if masked else None
    total, metrics = _objective(x, mask)
    want = _reference(x, mask)
    assert float(total) == pytest.approx(want["loss/total"], rel=1e-4)
    for k, v in want.items():
        assert float(metrics[k]) == pytest.approx(v, rel=1e-4, abs=1e-6), k


def test_masked_entries_do_not_matter():
    x, mask = _inputs(2), np.random.default_rng(3).random((8, 4)) < 0.5
    y = {k: np.where(mask, v, 1e3) for k, v in x.items()}
    _, mx = _objective(x, mask)
    _, my = _objective(y, mask)
    for k in mx:
        assert float(mx[k]) == pytest.approx(float(my[k]), rel=1e-6), k


def test_unchanged_policy_has_unit_ratio_and_no_clipping():
    x = _inputs(4)
    x["log_prob"] = x["old_log_prob"]
    _, m = _objective(x)
    assert float(m["ratio_max_dev"]) == 0.0 and float(m["clip_frac"]) == 0.0
    assert float(m["approx_kl"]) == 0.0
    assert float(m["loss/policy"]) == pytest.approx(0.0, abs=1e-6)  # −mean of normalised A


def test_normalized_advantages_have_zero_mean_unit_std():
    a = normalize_advantages(jnp.asarray(np.random.default_rng(5).normal(size=(16, 3)) * 4 + 2))
    assert float(a.mean()) == pytest.approx(0.0, abs=1e-6)
    assert float(a.std()) == pytest.approx(1.0, rel=1e-5)
