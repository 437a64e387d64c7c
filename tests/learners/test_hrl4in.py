"""HRL4IN learner invariants: decision-step HL data, unmasked log-probs, frozen HL, replay."""

import dataclasses
import json
import subprocess
from pathlib import Path

import background
import jax
import numpy as np
import pytest

from hrl4in_jax.config import HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.toy.subgoals import SUBGOAL_SPACE
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.learners.api import run_updates
from hrl4in_jax.nn.actor_critic import unroll
from hrl4in_jax.nn.heads import SCHEDULE
from hrl4in_jax.rl.hrl_agent import hrl_agent, ll_observation
from hrl4in_jax.rl.rollout import collect

SMALL = TrainConfig(
    algo="hrl4in",
    num_envs=4,
    num_steps=32,  # long enough for the LL's chunked replay (chunks of 4·option_len)
    total_env_steps=4 * 32 * 3,
    network=NetworkConfig(hidden_size=16, gru_size=16),
    ppo=PPOConfig(num_minibatches=2, update_epochs=2),
    hrl=HRLConfig(
        hl=PPOConfig(lr=1e-3, num_minibatches=2, update_epochs=2),
        hl_freeze_updates=2,
        subgoal_std_final=0.25,
    ),
)
TOY_HRL = SMALL.hrl.with_defaults(SUBGOAL_SPACE.defaults)  # option_len and stds: the toy's


@pytest.fixture(scope="module")
def run():
    """Three updates of a tiny config (HL frozen for the first two, subgoal std scheduled)."""
    learner = hrl4in.learner(SMALL)
    ts0 = jax.jit(learner.init)(jax.random.PRNGKey(3))
    states, metrics = [], []
    step = jax.jit(learner.update)
    ts = ts0
    for _ in range(3):
        ts, m = step(ts)
        states.append(ts)
        metrics.append(jax.tree.map(np.asarray, m))
    return learner, ts0, states, metrics


def _collect(ts0, num_steps=32):
    setup = hrl4in.make_setup(SMALL)
    agent = hrl_agent(setup)
    run = jax.jit(lambda p, c: collect(setup.env, agent, p, c, num_steps))
    carry, traj = run((ts0.hl_params, ts0.ll_params), ts0.carry)
    return setup, carry.memory, traj.agent, traj


def test_frozen_hl_keeps_params_and_optimizer_state(run):
    _, ts0, states, metrics = run
    same = lambda a, b: all(
        np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b), strict=True)
    )
    learned = lambda params: params["params"]  # without the std schedule's scale (set, not learned)
    assert [int(m["hl_frozen"]) for m in metrics] == [1, 1, 0]
    for ts in states[:2]:
        assert same(learned(ts.hl_params), learned(ts0.hl_params))
        assert same(ts.hl_opt_state, ts0.hl_opt_state)
        assert not same(ts.ll_params, ts0.ll_params)
    assert not same(learned(states[2].hl_params), learned(ts0.hl_params))
    assert not same(states[2].hl_opt_state, ts0.hl_opt_state)


def test_first_minibatch_replays_the_rollout_exactly(run):
    """At 32 steps the LL replays in chunks (its resets, the option starts, are at most
    `option_len` apart) and the HL over its packed decisions: both still match the rollout.
    Later HL updates also train options carried in from the last rollout, whose log-probs are
    the last rollout's (under another subgoal std here), so only the first is exact."""
    *_, metrics = run
    for m in metrics:
        assert m["ratio_dev_first"] == 0.0
        assert m["nonfinite"] == 0
    assert metrics[0]["hl/ratio_dev_first"] < 1e-5  # the HL Gaussian's mean differs by ulps


def test_carried_options_replay_exactly_from_their_recorded_decision():
    """With the HL frozen (and no std schedule) every rollout acts with the same HL: the options
    carried in from the last rollout then replay exactly too, from the recorded HL state."""
    config = dataclasses.replace(
        SMALL, hrl=dataclasses.replace(SMALL.hrl, hl_freeze_updates=3, subgoal_std_final=1.0)
    )
    learner = hrl4in.learner(config)
    ts = jax.jit(learner.init)(jax.random.PRNGKey(4))
    _, m = jax.jit(lambda s: run_updates(learner, s, 3))(ts)
    assert np.all(np.asarray(m["hl/carried_options"])[1:] > 0)
    assert np.all(np.asarray(m["hl/ratio_dev_first"]) < 1e-5)


def test_log_probs_are_of_the_unmasked_samples_and_replay_matches(run):
    _, ts0, _, _ = run
    setup, _, step, traj = _collect(ts0)
    obs = ll_observation(traj.obs, step.ll_extra)
    replay = jax.jit(lambda *a: unroll(*a)[1:], static_argnums=0)  # eager replays compile slowly
    hidden = ts0.carry.memory.ll_hidden
    dist, value = replay(setup.ll_model, ts0.ll_params, hidden, obs, step.decision)
    np.testing.assert_allclose(dist.log_prob(step.ll.action), step.ll.log_prob, atol=1e-5)
    np.testing.assert_allclose(value, step.ll.value, atol=1e-5)
    # Some stored LL actions command a component that the selector masked out.
    masked = np.asarray(step.ll_extra["action_mask"]) == 0
    assert np.any((np.asarray(step.ll.action) != 0) & masked)
    hl_dist, hl_value = replay(
        setup.hl_model,
        ts0.hl_params,
        ts0.carry.memory.hl_hidden,
        traj.obs,
        step.hl.reset,
        step.decision,
    )
    dec = np.asarray(step.decision)
    hl_logp = np.asarray(hl_dist.log_prob(step.hl.action))
    np.testing.assert_allclose(hl_logp[dec], np.asarray(step.hl.log_prob)[dec], atol=1e-4)
    np.testing.assert_allclose(np.asarray(hl_value)[dec], np.asarray(step.hl.value)[dec], atol=1e-5)


def test_options_carry_over_and_respect_t(run):
    _, ts0, _, _ = run
    _, memory, step, _ = _collect(ts0)
    dec = np.asarray(step.decision)
    assert dec[0].all()  # every env starts with a decision
    length = np.asarray(step.option_length)
    assert length.max() <= TOY_HRL.option_len == 4
    # The next step after an option end is a decision; otherwise the option continues.
    ended = np.asarray(step.option_end)
    np.testing.assert_array_equal(dec[1:], ended[:-1])
    np.testing.assert_array_equal(np.asarray(memory.options.need_decision), ended[-1])
    # The selector only changes at decisions.
    sel = np.asarray(step.selector)
    assert np.all((sel[1:] == sel[:-1]) | dec[1:])


def test_a_scan_of_updates_equals_the_updates_one_by_one(run):
    """What the runner's chunks rely on: options and carries straddle update boundaries intact."""
    learner, ts0, states, metrics = run
    whole, m_whole = jax.jit(lambda s: run_updates(learner, s, 3))(ts0)
    for a, b in zip(jax.tree.leaves(whole), jax.tree.leaves(states[-1]), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(m_whole["loss/total"], [m["loss/total"] for m in metrics])


def test_subgoal_std_schedule_reaches_its_final_scale_and_gets_no_gradient(run):
    _, _, states, metrics = run
    scales = [float(jax.tree.leaves(ts.hl_params[SCHEDULE])[0]) for ts in states]
    np.testing.assert_allclose(scales, [1, 0.625, 0.25])  # linear over update 0 … num_updates − 1
    # what each update set is what it reports: the unfrozen last one's Adam step left it alone
    assert scales == [float(m["hl/subgoal_std_scale"]) for m in metrics]
    ts = states[-1]
    setup = hrl4in.make_setup(SMALL)
    apply = jax.jit(setup.hl_model.apply)
    memory = ts.carry.memory
    _, dist, _ = apply(ts.hl_params, memory.hl_hidden, ts.carry.env_state.obs, memory.episode_start)
    (b,) = [
        x for p, x in jax.tree_util.tree_leaves_with_path(ts.hl_params) if "std_param" in str(p)
    ]
    floor = np.asarray(TOY_HRL.subgoal_min_std)
    unscaled = np.maximum(jax.nn.softplus(np.asarray(b)), floor)
    subgoal_std = np.asarray(dist.parts[0].std)  # [N, 4]
    np.testing.assert_allclose(subgoal_std, np.broadcast_to(unscaled * 0.25, subgoal_std.shape))
    constant = dataclasses.replace(SMALL, hrl=dataclasses.replace(SMALL.hrl, subgoal_std_final=1.0))
    default = jax.eval_shape(hrl4in.learner(constant).init, jax.random.PRNGKey(0))
    assert SCHEDULE not in default.hl_params  # the authors' constant std: no extra state


def test_bad_subgoal_std_final_is_a_clear_error():
    for bad in (0.0, 1.5):
        hrl = dataclasses.replace(SMALL.hrl, subgoal_std_final=bad)
        with pytest.raises(
            ValueError, match=r"hrl.subgoal_std_final: expected a number in \(0, 1\]"
        ):
            dataclasses.replace(SMALL, hrl=hrl).validate()


def test_bad_subgoal_std_length_is_a_clear_error():
    hrl = dataclasses.replace(SMALL.hrl, subgoal_init_std=(0.1,) * 3, subgoal_min_std=(0.1,) * 3)
    with pytest.raises(ValueError, match="hrl.subgoal_init_std: expected 4 values"):
        hrl4in.learner(dataclasses.replace(SMALL, hrl=hrl))


def test_config_validation_names_hrl_fields():
    bad = dataclasses.replace(SMALL, hrl=dataclasses.replace(SMALL.hrl, option_len=0))
    with pytest.raises(ValueError, match="hrl.option_len"):
        bad.validate()
    bad = dataclasses.replace(SMALL, hrl=dataclasses.replace(SMALL.hrl, intrinsic="l3"))
    with pytest.raises(ValueError, match="hrl.intrinsic: expected one of paper, original"):
        bad.validate()
    bad = dataclasses.replace(
        SMALL, hrl=dataclasses.replace(SMALL.hrl, hl=PPOConfig(num_minibatches=3))
    )
    with pytest.raises(ValueError, match="hrl.hl.num_minibatches"):
        bad.validate()


# The learning check's program, run in a fresh process (below).
REDUCED_TASK = """
import json, jax, jax.numpy as jnp, numpy as np
from hrl4in_jax.config import EnvConfig, HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.learners.api import run_updates
cfg = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(timeout_terminal=True, toy=ToyConfig(start_radius=2, max_steps=8)),
    network=NetworkConfig(hidden_size=64, gru_size=32),
    ppo=PPOConfig(lr=3e-3, clip_eps=0.1, ent_coef=0.03, num_minibatches=4, anneal_clip=True),
    hrl=HRLConfig(
        hl=PPOConfig(lr=3e-3, gamma=0.999, clip_eps=0.1, ent_coef=0.03, num_minibatches=4)
    ),
    num_envs=64,
    num_steps=16,
    total_env_steps=64 * 16 * 250,
)
learner = hrl4in.learner(cfg)
run = jax.jit(jax.vmap(lambda k: run_updates(learner, learner.init(k), cfg.num_updates)[1]))
success = run(jax.vmap(jax.random.PRNGKey)(jnp.arange(4)))["success"]  # [seeds, updates]
print(json.dumps(np.asarray(success).tolist()))
"""


@background.job
def reduced_task(folder: Path) -> subprocess.CompletedProcess:
    return background.fresh_python(REDUCED_TASK)


@pytest.mark.slow
def test_hrl4in_solves_a_reduced_toy_task():
    """Starts 1–2 cells from the target in its room, 8-step limit (terminal, as the authors').

    Four seeds vmapped: one seed's final success swings by ±0.1 with float rounding alone. The
    run is a fresh process with only the flags the package sets itself: this program (both levels
    updating side by side, vmapped over seeds) deadlocks jaxlib 0.10's CPU runtime without
    `xla_flags`' scheduler flag, and a hang fails here at the time limit instead of stalling CI.
    """
    run = reduced_task.result()
    assert run.returncode == 0, run.stderr[-2000:]
    success = np.array(json.loads(run.stdout.strip().splitlines()[-1]))
    assert success[:, :5].mean() < 0.3
    final = success[:, -10:].mean(axis=1)
    assert final.mean() >= 0.85 and final.min() >= 0.75, final
