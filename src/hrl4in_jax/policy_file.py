"""A trained policy as one small file, and the policy it loads back, without the training state.

`save_policy(path, config, params)` writes an `.npz` (no pickle): every parameter array under
its pytree path, the training config as JSON and a format version. `load_policy(path)` gives a
`Policy` whose `act(obs, carry, key) -> (action, carry)` is jitted and acts exactly as the
evaluator does (`learners`' evaluation policies), for a batch of observations `{name: [N, ...]}`:

    policy = load_policy("best.npz")
    carry = policy.initial_carry(num_envs)      # at every episode start
    action, carry = policy.act(obs, carry, key)  # once per env step
"""

from __future__ import annotations

import dataclasses
import io
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.envs.core import State
from hrl4in_jax.eval.batch import evaluation_env, selectors
from hrl4in_jax.eval.policies import learned_policy
from hrl4in_jax.learners import registry
from hrl4in_jax.run import config_io
from hrl4in_jax.run.run_folder import write_atomic

FORMAT = "hrl4in_jax.policy/1"


def save_policy(path: str | Path, config: TrainConfig, params: Any, greedy: bool = False) -> Path:
    """Writes one seed's policy `params` (as the learner's `policy_params` gives them) and its
    config to `path` (an `.npz`); `greedy` is the default the loaded policy acts with."""
    leaves = jax.tree_util.tree_flatten_with_path(params)[0]
    arrays = {jax.tree_util.keystr(k): np.asarray(v) for k, v in leaves}
    arrays["__format__"] = np.asarray(FORMAT)
    arrays["__config__"] = np.asarray(json.dumps(config_io.to_dict(config)))
    arrays["__greedy__"] = np.asarray(greedy)
    path = Path(path)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_atomic(path, buffer.getvalue())  # a failed write leaves no half a file
    return path


@dataclasses.dataclass(frozen=True)
class Policy:
    """A loaded policy: `initial_carry(n)` at episode starts, then `act` once per step."""

    config: TrainConfig
    params: Any
    initial_carry: Callable[[int], Any]
    act: Callable[[dict[str, jax.Array], Any, jax.Array], tuple[jax.Array, Any]]


def load_policy(path: str | Path, greedy: bool | None = None) -> Policy:
    """The policy saved at `path`; `greedy` None acts as it was saved (sampling or modes)."""
    try:
        with np.load(path, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (OSError, ValueError) as e:
        raise ValueError(f"policy: {path} is not a readable policy file ({e})") from e
    if str(arrays.get("__format__", "")) != FORMAT:
        raise ValueError(f"policy: {path} is not a {FORMAT} file")
    config = config_io.from_dict(TrainConfig, json.loads(str(arrays["__config__"])))
    greedy = bool(arrays["__greedy__"]) if greedy is None else greedy
    env = evaluation_env(config)
    names, _ = selectors(env)
    policy = learned_policy(config, greedy, full_body=len(names) - 1)  # as the evaluator's
    params = _params_like(config, arrays)
    first = jax.eval_shape(env.reset, jax.random.PRNGKey(0))

    def as_state(obs: dict[str, jax.Array]) -> State:
        """A batch of env states holding only `obs` (what the policies read), none done."""
        n = next(iter(jax.tree.leaves(obs))).shape[0]
        false = jnp.zeros((n,), bool)
        zeros = jnp.zeros((n,), jnp.float32)
        return State(None, obs, zeros, false, false, {}, {})

    def initial_carry(n: int) -> Any:
        obs = {k: jnp.zeros((n, *v.shape), v.dtype) for k, v in first.obs.items()}
        return policy.init(params, as_state(obs)), jnp.zeros((), bool)

    @jax.jit
    def act(obs, carry, key):
        inner, started = carry
        state = as_state(obs)
        # what the evaluator does after each env step (an option may end), before the next act
        observed, _ = policy.observe(params, inner, state)
        inner = jax.tree.map(lambda a, b: jnp.where(started, a, b), observed, inner)
        inner, action, _ = policy.act(params, inner, state, key)
        return action, (inner, jnp.ones((), bool))

    return Policy(config, params, initial_carry, act)


def _params_like(config: TrainConfig, arrays: dict[str, np.ndarray]) -> Any:
    """The saved arrays in the pytree structure of the learner's policy params."""
    learner = registry.make_learner(config)
    shapes = jax.eval_shape(learner.init, jax.random.PRNGKey(0))
    structure = registry.entry(config.algo).policy_params(shapes)
    leaves, treedef = jax.tree_util.tree_flatten_with_path(structure)
    missing = [jax.tree_util.keystr(k) for k, _ in leaves if jax.tree_util.keystr(k) not in arrays]
    if missing:
        raise ValueError(f"policy: parameter {missing[0]} missing for algo {config.algo!r}")
    values = [jnp.asarray(arrays[jax.tree_util.keystr(k)]) for k, _ in leaves]
    return jax.tree_util.tree_unflatten(treedef, values)
