"""Packing the HL's decision entries: same replay, same loss and gradients, shorter scan."""

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.nn.actor_critic import ActorCritic
from hrl4in_jax.nn.heads import MultiDiscreteHead
from hrl4in_jax.rl.learner_update import Sequences, pack_counted
from hrl4in_jax.rl.ppo_loss import recurrent_ppo_loss

T, N, G = 12, 3, 8


def _hl_like(seed):
    """Sequences shaped like the HL's: counted at decisions, which alone move or reset it."""
    rng = np.random.default_rng(seed)
    decision = rng.random((T, N)) < 0.4
    decision[0] = True
    episode_start = decision & (rng.random((T, N)) < 0.3)
    return Sequences(
        obs={"sensor": jnp.asarray(rng.normal(size=(T, N, 5)), jnp.float32)},
        reset=jnp.asarray(episode_start),
        action=jnp.asarray(rng.integers(0, 3, (T, N, 1)), jnp.int32),
        log_prob=jnp.asarray(rng.normal(size=(T, N)) - 1.0, jnp.float32),
        value=jnp.asarray(rng.normal(size=(T, N)), jnp.float32),
        advantages=jnp.asarray(rng.normal(size=(T, N)), jnp.float32),
        returns=jnp.asarray(rng.normal(size=(T, N)), jnp.float32),
        mask=jnp.asarray(decision),
        keep=jnp.asarray(decision),
    )


def test_packing_moves_each_envs_counted_entries_to_the_front_in_order():
    seqs = _hl_like(0)
    packed = pack_counted(seqs)
    mask = np.asarray(seqs.mask)
    for n in range(N):
        count = mask[:, n].sum()
        np.testing.assert_array_equal(np.asarray(packed.mask[:, n]), np.arange(T) < count)
        want = np.asarray(seqs.log_prob)[mask[:, n], n]
        np.testing.assert_array_equal(np.asarray(packed.log_prob)[:count, n], want)
        np.testing.assert_array_equal(
            np.asarray(packed.obs["sensor"])[:count, n],
            np.asarray(seqs.obs["sensor"])[mask[:, n], n],
        )
    assert packed.packed and not seqs.packed
    assert not np.any(np.asarray(packed.keep | packed.reset) & ~np.asarray(packed.mask))


def test_packed_replay_gives_the_same_loss_and_gradients():
    model = ActorCritic(MultiDiscreteHead((3,)), hidden_size=16, gru_size=G)
    seqs = _hl_like(1)
    hidden0 = jnp.asarray(np.random.default_rng(2).normal(size=(N, G)), jnp.float32)
    params = model.init(jax.random.PRNGKey(0), hidden0, seqs.obs, seqs.reset)

    def loss(params, s: Sequences, steps=None):
        return recurrent_ppo_loss(
            model, params, hidden0, s.obs, s.reset, s.action, s.log_prob, s.value,
            s.advantages, s.returns, clip_eps=0.2, vf_coef=0.5, ent_coef=0.01,
            mask=s.mask, keep=s.keep, steps=steps,
        )  # fmt: skip

    packed = pack_counted(seqs)
    steps = jnp.max(jnp.sum(packed.mask, axis=0))
    assert int(steps) < T  # the packed replay really stops early
    grad = jax.jit(jax.value_and_grad(loss, has_aux=True))
    (want, want_m), want_g = grad(params, seqs)
    (got, got_m), got_g = grad(params, packed, steps)
    np.testing.assert_allclose(got, want, rtol=1e-5)
    np.testing.assert_allclose(got_m["approx_kl"], want_m["approx_kl"], rtol=1e-4, atol=1e-7)
    for g, w in zip(jax.tree.leaves(got_g), jax.tree.leaves(want_g), strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-4, atol=1e-6)
