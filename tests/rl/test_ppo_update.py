"""The epochs × minibatches loop: whole sequences, aligned hidden states, Adam and clipping."""

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hrl4in_jax.rl.ppo_update import make_optimizer, ppo_epochs

T, N, M, E = 5, 8, 4, 3


def recording_epochs(key, loss_fn, hidden0, batch, num_epochs, num_minibatches):
    """`ppo_epochs` metrics over one zero parameter, for losses that record what they see."""
    params = {"w": jnp.zeros(())}
    opt = make_optimizer(0.5)
    _, _, metrics = ppo_epochs(
        key,
        params,
        opt.init(params),
        opt,
        loss_fn,
        hidden0,
        batch,
        lr=1e-3,
        num_epochs=num_epochs,
        num_minibatches=num_minibatches,
    )
    return metrics


def test_each_epoch_partitions_the_envs_with_their_own_hidden_states():
    ids = jnp.arange(N)
    batch = {
        "env": jnp.broadcast_to(ids, (T, N)),
        "t": jnp.broadcast_to(jnp.arange(T)[:, None], (T, N)),
    }
    hidden0 = {"env": ids.astype(jnp.float32)}

    def loss_fn(p, h, mb):
        loss = p["w"] ** 2 + jnp.sum(mb["env"]) * 0.0
        return loss, {"env": mb["env"], "t": mb["t"], "hidden": h["env"]}

    m = recording_epochs(jax.random.PRNGKey(0), loss_fn, hidden0, batch, E, M)
    env = np.asarray(m["env"])  # [E, M, T, N/M]
    assert env.shape == (E, M, T, N // M)
    for e in range(E):
        np.testing.assert_array_equal(np.sort(env[e, :, 0].ravel()), np.arange(N))
        np.testing.assert_array_equal(env[e], np.broadcast_to(env[e, :, :1], env[e].shape))
        np.testing.assert_array_equal(np.asarray(m["hidden"])[e], env[e, :, 0])
        np.testing.assert_array_equal(np.asarray(m["t"])[e, :, :, 0], np.tile(np.arange(T), (M, 1)))
    assert not np.array_equal(env[0], env[1])  # reshuffled each epoch


def test_every_minibatch_takes_one_env_of_each_group_of_neighbours():
    """The shard-local deal: a contiguous block of whole groups feeds every minibatch equally."""
    n, m = 24, 4
    hidden0 = {"env": jnp.arange(n)}
    batch = {"env": jnp.broadcast_to(jnp.arange(n), (T, n))}

    def loss_fn(p, h, mb):
        return p["w"] ** 2, {"env": h["env"]}

    metrics = recording_epochs(jax.random.PRNGKey(3), loss_fn, hidden0, batch, 8, m)
    env = np.asarray(metrics["env"])  # [E, M, N/M]: the envs of each minibatch
    np.testing.assert_array_equal(env // m, np.broadcast_to(np.arange(n // m), env.shape))
    members = env % m  # [E, M, N/M]: each group's members spread over the minibatches
    np.testing.assert_array_equal(
        np.sort(members, axis=1), np.broadcast_to(np.arange(m)[None, :, None], members.shape)
    )
    assert len({tuple(members[e, 0]) for e in range(8)}) > 1  # dealt afresh each epoch


def test_update_is_clipped_adam_with_eps_1e5_and_reports_the_raw_grad_norm():
    params = {"a": jnp.array([1.0, -2.0]), "b": jnp.array(3.0)}
    batch = {"x": jnp.ones((T, N))}
    hidden0 = {"h": jnp.zeros((N,))}

    def loss_fn(p, h, mb):
        return 10.0 * (jnp.sum(p["a"] ** 2) + p["b"] ** 3) * jnp.mean(mb["x"]), {}

    opt = make_optimizer(0.5)
    lr = 3e-3
    new, _, m = ppo_epochs(
        jax.random.PRNGKey(1),
        params,
        opt.init(params),
        opt,
        loss_fn,
        hidden0,
        batch,
        lr=lr,
        num_epochs=2,
        num_minibatches=2,
    )
    ref = optax.chain(optax.clip_by_global_norm(0.5), optax.adam(lr, eps=1e-5))
    p, s = params, ref.init(params)
    norms = []
    for _ in range(4):
        g = jax.grad(lambda q: loss_fn(q, None, batch)[0])(p)
        norms.append(float(np.sqrt(sum(np.sum(np.square(x)) for x in jax.tree.leaves(g)))))
        u, s = ref.update(g, s, p)
        p = optax.apply_updates(p, u)
    for k in params:
        np.testing.assert_allclose(new[k], p[k], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(m["grad_norm"]).ravel(), norms, rtol=1e-5)
