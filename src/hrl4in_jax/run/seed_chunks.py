"""The learner over seeds: one compiled program for a chunk of K updates of N seeds.

`SeedChunks` vmaps a learner's `init` and `update` over seeds and compiles a chunk once per
length; the runner (`runner.run_chunked`) drives it and does the I/O between chunks. A train
state or chunk that does not fit in memory (device or host) is a one-line ValueError naming what
to lower. `check_counters` refuses budgets and seeds the learners' 32-bit counters cannot hold,
before anything is created.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hrl4in_jax.config import TrainConfig
from hrl4in_jax.learners.api import Learner, run_updates
from hrl4in_jax.run.divergence import PARAM_METRIC
from hrl4in_jax.run.placement import Placement, make_placement

MAX_INT32 = 2**31 - 1
MAX_SEED = 2**32 - 1


def check_counters(config: TrainConfig) -> None:
    """A one-line ValueError for counts that the learners' int32 counters (the update count) or
    the 32-bit PRNG seed cannot hold, before any folder exists; jax would raise an
    OverflowError mid-run, or a larger seed would silently repeat a smaller one."""
    spu = config.steps_per_update
    if config.num_updates > MAX_INT32:
        raise ValueError(
            f"total_env_steps: expected at most {MAX_INT32 * spu + spu - 1} ({MAX_INT32} updates "
            f"of num_envs × num_steps = {spu}, the learners' int32 update count), "
            f"got {config.total_env_steps}"
        )
    if not 0 <= config.seed <= MAX_SEED:
        raise ValueError(f"seed: expected an integer in 0 … {MAX_SEED}, got {config.seed}")


def seed_keys(seed: int, num_seeds: int) -> jax.Array:
    """`[N, 2]` uint32 keys; run i's key is fold_in(PRNGKey(seed), i), whatever N is."""
    base = jax.random.PRNGKey(seed)
    return jax.vmap(lambda i: jax.random.fold_in(base, i))(jnp.arange(num_seeds))


def finite_per_seed(train_state: Any) -> jax.Array:
    """`[N]` bool: every float leaf of each seed's train state is finite."""
    leaves = [x for x in jax.tree.leaves(train_state) if jnp.issubdtype(x.dtype, jnp.inexact)]
    flags = [jnp.isfinite(x).all(axis=tuple(range(1, x.ndim))) for x in leaves]
    return jnp.stack(flags).all(axis=0) if flags else jnp.ones((), bool)


class SeedChunks:
    """The learner over seeds: `init(keys)` (seed by seed) and `run(states, k)` (vmapped; one
    seed unbatched, `over_seeds`), each compiled once.

    The states live on `placement`'s mesh (default: the first device alone); metrics and the
    finite flags come back replicated, so every process can read them. With `params_of` (one
    seed's train state → its network parameters) the metrics hold `param_max_abs`, each seed's
    largest |parameter| at the chunk's end.
    """

    def __init__(
        self,
        learner: Learner,
        placement: Placement | None = None,
        params_of: Callable[[Any], Any] | None = None,
        compiler_options: dict[str, Any] | None = None,
    ):
        self._learner = learner
        self._params_of = params_of
        self._options = compiler_options  # XLA's per-program options (`registry.compiler_options`)
        self.placement = placement or make_placement(1)
        # Seeds one after another (same values as vmap): under vmap the orthogonal inits become
        # batched LAPACK QRs, and jaxlib 0.10's CPU runtime deadlocks when two of them split
        # their batch over an intra-op pool that they both occupy (2 cores, 4+ seeds, Dense 256).
        self._init = lambda keys: jax.lax.map(learner.init, keys)
        self._compiled: dict[int, Any] = {}
        self.compile_s = 0.0

    @property
    def compiled_lengths(self) -> list[int]:
        """Chunk lengths compiled so far (one, plus a shorter final chunk if K does not divide)."""
        return sorted(self._compiled)

    def shardings(self, keys: jax.Array) -> Any:
        """The sharding of every leaf of the seed-stacked train state."""
        return self._shardings_of(jax.eval_shape(self._init, keys))

    def _shardings_of(self, abstract: Any) -> Any:
        return self.placement.state_shardings(abstract, self._learner.env_batched(abstract))

    def init(self, keys: jax.Array) -> Any:
        """Fresh states, laid out on the mesh as restored checkpoints are, so that a fresh and a
        resumed run lower to the same program (and share a compilation cache)."""
        keys = jax.device_put(np.asarray(keys), self.placement.replicated)
        try:
            out = self.shardings(keys)
            return jax.jit(self._init, out_shardings=out, compiler_options=self._options)(keys)
        except (MemoryError, jax.errors.JaxRuntimeError) as e:
            if not is_out_of_memory(e):
                raise
            raise ValueError(_out_of_memory_message(e, "the train states do not fit")) from e

    def abstract_state(self, keys: jax.Array) -> Any:
        """Shapes, dtypes and shardings of `init(keys)` without running it (for restoring)."""
        abstract = jax.eval_shape(self._init, keys)
        return jax.tree.map(
            lambda a, s: jax.ShapeDtypeStruct(a.shape, a.dtype, sharding=s),
            abstract,
            self._shardings_of(abstract),
        )

    def run(self, states: Any, num_updates: int) -> tuple[Any, dict[str, np.ndarray], np.ndarray]:
        """`(states, metrics [N, K] on the host, finite [N])` after `num_updates` updates."""
        try:
            if num_updates not in self._compiled:
                start = time.perf_counter()
                chunk = lambda s: _chunk(self._learner, s, num_updates, self._params_of)
                shardings = jax.tree.map(lambda x: x.sharding, states)
                out = (shardings, self.placement.replicated, self.placement.replicated)
                compiled = jax.jit(
                    chunk,
                    in_shardings=(shardings,),
                    out_shardings=out,
                    compiler_options=self._options,
                )
                self._compiled[num_updates] = compiled.lower(states).compile()
                self.compile_s += time.perf_counter() - start
            states, metrics, finite = self._compiled[num_updates](states)
            return states, jax.device_get(metrics), np.asarray(finite)
        except (MemoryError, jax.errors.JaxRuntimeError) as e:
            if not is_out_of_memory(e):
                raise
            raise ValueError(_out_of_memory_message(e, "one chunk of updates does not fit")) from e


def is_out_of_memory(error: BaseException) -> bool:
    """XLA's RESOURCE_EXHAUSTED (device, or the host's for the CPU backend) or numpy's
    MemoryError. (The kernel's OOM killer ends a process with SIGKILL, which nothing sees.)"""
    return isinstance(error, MemoryError) or "RESOURCE_EXHAUSTED" in str(error)


def memory_said(error: BaseException) -> str:
    """What XLA or numpy said about the allocation, in one line."""
    said = next((line for line in str(error).splitlines() if "memory" in line.lower()), "")
    said = said or (str(error).splitlines() or [""])[0] or type(error).__name__
    return said.split(" [", 1)[0].removeprefix("RESOURCE_EXHAUSTED: ").strip().rstrip(".")


def _out_of_memory_message(error: BaseException, what: str) -> str:
    """One line for a run that does not fit in memory: what XLA said, and what to lower."""
    return (
        f"num_envs: {what} in memory ({memory_said(error)}); lower "
        f"num_envs, num_steps or num_seeds, or raise the num_minibatches of each level"
    )


def _chunk(learner: Learner, states: Any, num_updates: int, params_of: Callable | None):
    states, metrics = over_seeds(lambda s: run_updates(learner, s, num_updates))(states)
    if params_of is not None:
        largest = over_seeds(lambda s: max_abs(params_of(s)))(states)  # [N]
        metrics = {**metrics, PARAM_METRIC: jnp.repeat(largest[:, None], num_updates, axis=1)}
    return states, metrics, finite_per_seed(states)


def over_seeds(fn: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """`jax.vmap(fn)` over the leading seed axis; with one seed, `fn` on it with the axis put
    back: vmap batches every nested scan and while loop again (a one-seed door update traced in
    16 s under vmap, 7 s without)."""

    def run(states: Any) -> Any:
        if jax.tree.leaves(states)[0].shape[0] != 1:
            return jax.vmap(fn)(states)
        out = fn(jax.tree.map(lambda x: x[0], states))
        return jax.tree.map(lambda x: x[None], out)

    return run


def max_abs(tree: Any) -> jax.Array:
    """The largest |x| over the float leaves of `tree` (0 without any)."""
    leaves = [x for x in jax.tree.leaves(tree) if jnp.issubdtype(x.dtype, jnp.inexact)]
    return jnp.max(jnp.stack([jnp.max(jnp.abs(x)) for x in leaves])) if leaves else jnp.zeros(())
