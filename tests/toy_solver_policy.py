"""The toy env's BFS-optimal policy as an evaluation policy (whole body), for reference rows."""

import jax

from hrl4in_jax.envs.toy.solver import optimal_action
from hrl4in_jax.envs.toy.subgoals import BASE_AND_ARM
from hrl4in_jax.eval import EvalPolicy, callable_policy


def solver_policy() -> EvalPolicy:
    act = lambda state, key: jax.vmap(optimal_action)(state.env_state)
    return callable_policy(act, full_body=BASE_AND_ARM)
