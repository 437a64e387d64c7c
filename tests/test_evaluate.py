"""Batch evaluation: the BFS optimum, a plain-Python reference, determinism, seeds, run folders."""

import dataclasses
import errno
import hashlib
import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from toy_solver_policy import solver_policy

import hrl4in_jax
from hrl4in_jax import evaluate as cli
from hrl4in_jax.config import EnvConfig, HRLConfig, NetworkConfig, PPOConfig, TrainConfig
from hrl4in_jax.envs.toy import ToyEnv, make_state
from hrl4in_jax.envs.toy.config import ToyConfig
from hrl4in_jax.envs.toy.figures import selector_usage_by_cell
from hrl4in_jax.envs.toy.solver import optimal_steps_per_start
from hrl4in_jax.envs.toy.subgoals import ACTION_MASKS, ENERGY_PER_PART, SELECTOR_NAMES
from hrl4in_jax.eval import (
    EvalPolicy,
    RunFolderError,
    evaluate_all_starts,
    evaluate_policy,
    load_run,
    run_episodes,
    summarize,
    take_seed,
    wilson_interval,
)
from hrl4in_jax.eval.batch import evaluate_run, evaluation_env
from hrl4in_jax.eval.policies import policy_params
from hrl4in_jax.learners import hrl4in
from hrl4in_jax.run.checkpoints import Checkpoints
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder
from hrl4in_jax.run.runner import SeedChunks, seed_keys

NUM_STARTS = 5184


def test_bfs_optimal_policy_solves_every_start_at_ratio_one():
    records = evaluate_policy(
        ToyEnv(), solver_policy(), (), key=jax.random.PRNGKey(0), episodes=None, env_name="toy"
    )
    optimal = optimal_steps_per_start()
    assert records["success"].shape == (NUM_STARTS,)
    np.testing.assert_array_equal(records["length"], optimal)
    summary = summarize(records, SELECTOR_NAMES, optimal)
    assert summary["success_rate"] == 1.0 and summary["successes"] == NUM_STARTS
    assert summary["length_ratio"] == 1.0
    assert summary["energy_saving"] == 0.0  # whole body every step
    assert summary["success_ci95"][1] == 1.0 and summary["unfinished"] == 0


# A random HRL-like policy: a random selector (masking the action), options that end at random,
# subgoals reached at random; its randomness comes from per-env keys in its own carry.
def _draw(key):
    k_action, k_selector, k_end, k_reached = jax.random.split(key, 4)
    action = jax.random.randint(k_action, (2,), 0, jnp.array([4, 3]))
    selector = jax.random.randint(k_selector, (), 0, 3)
    action = jnp.where(jnp.asarray(ACTION_MASKS)[selector] > 0, action, 0).astype(jnp.int32)
    return action, selector, jax.random.bernoulli(k_end), jax.random.bernoulli(k_reached)


def _random_policy(keys0):
    def act(params, keys, state, key):
        split = jax.vmap(jax.random.split)(keys)  # [N, 2, 2]
        action, selector, end, reached = jax.vmap(_draw)(split[:, 1])
        info = {"selector": selector, "subgoal": jnp.zeros((keys.shape[0], 4)), "decision": end}
        return (split[:, 0], end, reached), action, info

    def observe(params, carry, state):
        keys, end, reached = carry
        return keys, {"option_end": end | state.done, "reached": reached}

    return EvalPolicy(init=lambda params, first: keys0, act=act, observe=observe)


def _reference_episode(env, step, start, key, max_steps):
    """One episode as a plain Python loop over the env's (jitted, unbatched) steps."""
    draw = jax.jit(_draw)
    s = env.reset_to(start, jax.random.PRNGKey(0))
    out = dict(length=0, ret=0.0, energy=0.0, options=0, reached=0, success=False)
    sel_steps, cells = np.zeros(3, int), []
    for _ in range(max_steps):
        key, sub = jax.random.split(key)
        action, selector, end, reached = draw(sub)
        cells.append((int(s.env_state.row), int(s.env_state.col), int(selector)))
        s = step(s, action)
        out["length"] += 1
        out["ret"] += float(s.reward)
        out["energy"] += float(ENERGY_PER_PART[int(selector)])
        sel_steps[int(selector)] += 1
        ended = bool(end) or bool(s.done)
        out["options"] += ended
        out["reached"] += ended and bool(reached)
        out["success"] = bool(s.terminated)
        if bool(s.done):
            break
    return out, sel_steps, cells


def test_random_policy_matches_a_plain_python_loop():
    max_steps = 12
    env = ToyEnv(max_steps=max_steps)
    # Starts facing an adjacent target (often reached by chance) and far from it (truncated).
    rows = np.array([5, 5, 2, 8, 1, 3])
    cols = np.array([7, 8, 6, 9, 2, 7])
    headings = np.array([0, 1, 0, 3, 2, 2])
    targets = np.array([[5, 8], [4, 8], [2, 7], [9, 9], [9, 9], [3, 6]])
    n = len(rows)
    starts = make_state(rows, cols, headings, targets[:, 0], targets[:, 1])
    first = jax.vmap(env.reset_to)(starts, jax.random.split(jax.random.PRNGKey(1), n))
    keys0 = jax.random.split(jax.random.PRNGKey(4), n)
    pose = lambda s: {"row": s.row, "col": s.col}
    records = jax.jit(
        lambda f, k: run_episodes(
            env,
            _random_policy(keys0),
            (),
            f,
            k,
            max_steps=max_steps,
            energy_per_selector=ENERGY_PER_PART,
            pose=pose,
        )
    )(first, jax.random.PRNGKey(3))
    counts = np.zeros((3, 11, 11))
    step = jax.jit(env.step)
    for i in range(n):
        start = jax.tree.map(lambda x, i=i: x[i], starts)
        ref, sel_steps, cells = _reference_episode(env, step, start, keys0[i], max_steps)
        assert int(records["length"][i]) == ref["length"]
        assert bool(records["success"][i]) == ref["success"]
        np.testing.assert_allclose(records["return"][i], ref["ret"], rtol=1e-6)
        assert float(records["energy"][i]) == ref["energy"]
        assert int(records["options"][i]) == ref["options"]
        assert int(records["subgoals_reached"][i]) == ref["reached"]
        np.testing.assert_array_equal(records["selector_steps"][i], sel_steps)
        traj_cells = np.stack([records["traj/row"][i], records["traj/col"][i]], -1)
        np.testing.assert_array_equal(traj_cells[: ref["length"]], [c[:2] for c in cells])
        for r, c, e in cells:
            counts[e, r, c] += 1
    assert 0 < int(records["success"].sum()) < n  # both outcomes are exercised
    usage = selector_usage_by_cell(jax.device_get(records))
    total = counts.sum(axis=0)
    np.testing.assert_allclose(usage[:, total > 0], (counts / np.maximum(total, 1))[:, total > 0])
    assert np.isnan(usage[:, total == 0]).all()


def test_summary_conventions():
    lo, hi = wilson_interval(5, 10)
    np.testing.assert_allclose([lo, hi], [0.236593, 0.763407], atol=1e-6)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0
    records = {
        "success": np.array([True, True, False]),
        "finished": np.array([True, True, True]),
        "length": np.array([10, 20, 30]),
        "return": np.array([1.0, 2.0, 3.0]),
        "energy": np.array([10.0, 40.0, 30.0]),
        "options": np.array([2, 5, 3]),
        "subgoals_reached": np.array([1, 4, 0]),
        "selector_steps": np.array([[10, 0, 0], [0, 0, 20], [15, 0, 15]]),
    }
    s = summarize(records, SELECTOR_NAMES, optimal_length=np.array([5, 10, 99]))
    assert s["length_ratio"] == 30 / 15  # successful episodes only, ratio of sums
    assert s["energy_saving"] == 1 - 80 / (2 * 60)
    assert s["option_length"] == 6.0 and s["subgoal_success"] == 0.5
    assert s["selector_usage"] == {"base-only": 25 / 60, "arm-only": 0.0, "base+arm": 35 / 60}


# --- learned policies from a run folder (an untrained 2-seed HRL4IN run, no training) ---

CONFIG = TrainConfig(
    algo="hrl4in",
    env=EnvConfig(toy=ToyConfig(max_steps=20)),
    network=NetworkConfig(hidden_size=16, gru_size=16),
    ppo=PPOConfig(num_minibatches=2),
    hrl=HRLConfig(hl=PPOConfig(num_minibatches=2)),
    num_envs=4,
    num_steps=4,
    total_env_steps=16,
    num_seeds=2,
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = RunFolder(tmp_path_factory.mktemp("runs") / "hrl").create()
    folder.write_config("toy-hrl4in", CONFIG, RunConfig())
    chunks = SeedChunks(hrl4in.learner(CONFIG))
    checkpoints = Checkpoints(folder.checkpoints_path, keep=2)
    checkpoints.save(1, chunks.init(seed_keys(CONFIG.seed, CONFIG.num_seeds)), 0.0, 0.0)
    checkpoints.wait()
    checkpoints.close()
    return folder.path


@pytest.fixture(scope="module")
def loaded(run_dir):
    return load_run(run_dir)


def test_greedy_evaluation_of_all_starts_is_deterministic(loaded):
    """`evaluate_all_starts` of one seed: whatever the key, the same greedy episodes."""
    one_seed = take_seed(loaded.train_state, 0)
    evaluate = lambda k: evaluate_all_starts(
        loaded.config, one_seed, greedy=True, key=jax.random.PRNGKey(k)
    )
    (a, summary), (b, _) = evaluate(0), evaluate(1)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    assert a["length"].shape == (NUM_STARTS,)
    assert a["traj/row"].shape == (NUM_STARTS, CONFIG.env.max_steps + 1)
    assert summary["episodes"] == NUM_STARTS and "length_ratio" in summary
    assert selector_usage_by_cell(a).shape == (3, 11, 11)
    hrl = dataclasses.replace(loaded.config.hrl, intrinsic="paper")
    door = dataclasses.replace(loaded.config, env=EnvConfig(name="door"), hrl=hrl)
    with pytest.raises(ValueError, match="episodes: this env has no fixed set of starts"):
        evaluate_all_starts(door, one_seed, greedy=True)


def test_all_seeds_at_once_equal_one_seed_at_a_time(loaded):
    key = jax.random.PRNGKey(4)
    both, summaries = evaluate_run(loaded, False, episodes=32, key=key)
    assert both["length"].shape == (2, 32) and len(summaries) == 2
    one, _ = evaluate_run(loaded, False, episodes=32, seed_index=1, key=key)
    np.testing.assert_array_equal(both["length"][1], one["length"][0])
    np.testing.assert_array_equal(both["selector_steps"][1], one["selector_steps"][0])
    np.testing.assert_allclose(both["return"][1], one["return"][0], rtol=1e-5)
    other, _ = evaluate_run(loaded, False, episodes=32, key=jax.random.PRNGKey(5))
    assert not np.array_equal(other["selector_steps"], both["selector_steps"])  # keys matter


def _snapshot(path):
    return {
        str(p.relative_to(path)): (p.stat().st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in sorted(path.rglob("*"))
        if p.is_file()
    } | {str(p.relative_to(path)): "dir" for p in path.rglob("*") if p.is_dir()}


def test_cli_writes_eval_json_and_leaves_the_run_folder_unchanged(run_dir, tmp_path, capsys):
    before = _snapshot(run_dir)
    out = tmp_path / "out" / "eval.json"
    assert cli.main([str(run_dir), "--episodes", "32", "--out", str(out)]) == 0
    assert _snapshot(run_dir) == before
    result = json.loads(out.read_text())
    assert result["seeds"] == [0, 1] and result["checkpoint_update"] == 1
    assert [s["episodes"] for s in result["summaries"]] == [32, 32]
    assert "success [95% CI]" in capsys.readouterr().out


def _corrupt_checkpoint(path):
    for p in (path / "checkpoints").rglob("*"):
        if p.is_file() and p.parent.name == "d":
            p.write_bytes(b"garbage")


BAD_FOLDERS = {
    "missing": (lambda p: shutil.rmtree(p), "does not exist"),
    "no config": (lambda p: (p / "config.yaml").unlink(), "no config.yaml"),
    "corrupt config": (lambda p: (p / "config.yaml").write_text("train: [1, 2"), "config.yaml"),
    "another env": (  # a door config beside the toy run's checkpoints
        lambda p: (p / "config.yaml").write_text(
            (p / "config.yaml")
            .read_text()
            .replace("name: toy", "name: door")
            .replace("intrinsic: original", "intrinsic: paper")
        ),
        "cannot be restored",
    ),
    "no checkpoints": (lambda p: shutil.rmtree(p / "checkpoints"), "no checkpoints"),
    "corrupt checkpoint": (_corrupt_checkpoint, "cannot be restored"),
}


@pytest.mark.parametrize("case", list(BAD_FOLDERS))
def test_bad_run_folders_give_one_line_errors(run_dir, tmp_path, case, capsys):
    damage, expected = BAD_FOLDERS[case]
    bad = tmp_path / "run"
    shutil.copytree(run_dir, bad)
    damage(bad)
    with pytest.raises(RunFolderError, match=expected) as info:
        load_run(bad)
    assert "\n" not in str(info.value)
    assert cli.main([str(bad), "--out", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err
    assert not (tmp_path / "e.json").exists()


def test_bad_checkpoint_choice(run_dir):
    with pytest.raises(RunFolderError, match="latest, best"):
        load_run(run_dir, "newest")
    with pytest.raises(RunFolderError, match="no step 7"):
        load_run(run_dir, 7)


@pytest.mark.parametrize("args", [[], ["RUN", "--episodes", "many"], ["RUN", "--bogus"]])
def test_bad_arguments_give_one_line_errors(args, capsys):
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err


def _never_evaluated(*args, **kwargs):
    raise AssertionError("evaluated before --out was checked")


@pytest.mark.parametrize("managed", ["config.yaml", "metrics.jsonl", "checkpoints/1/x.json"])
def test_out_may_not_be_a_run_folder_file(run_dir, managed, monkeypatch, capsys):
    """Regression: `--out RUN/config.yaml` overwrote the config, and the run could not resume."""
    monkeypatch.setattr(cli, "evaluate_run", _never_evaluated)
    before = _snapshot(run_dir)
    assert cli.main([str(run_dir), "--out", str(run_dir / managed)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"error: out: {run_dir / managed} is {managed.split('/')[0]!r} of the run folder "
        f"{run_dir.resolve()}; evaluation writes no run folder file, pass another --out"
    )
    assert _snapshot(run_dir) == before


@pytest.mark.parametrize("case", ["under a file", "a folder"])
def test_an_unwritable_out_is_one_line_before_evaluating(run_dir, tmp_path, case, monkeypatch,
                                                         capsys):  # fmt: skip
    """Regression: it failed only after the whole evaluation, losing it."""
    monkeypatch.setattr(cli, "evaluate_run", _never_evaluated)
    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "eval.json" if case == "under a file" else tmp_path
    assert cli.main([str(run_dir), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    expected = "is a file, not a folder)" if case == "under a file" else "is a folder; expected"
    assert err.startswith("error: out: ") and expected in err and "\n" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.parametrize(
    "error",
    [
        jax.errors.JaxRuntimeError(
            "RESOURCE_EXHAUSTED: Out of memory while trying to allocate 9.50GiB. [name='x']"
        ),
        MemoryError("Unable to allocate 32.0 GiB for an array with shape (8589934592,)"),
    ],
    ids=["device", "host"],
)
def test_an_evaluation_out_of_memory_is_one_line_naming_what_to_lower(
    run_dir, tmp_path, error, monkeypatch, capsys
):
    def out_of_memory(*args, **kwargs):
        raise error

    monkeypatch.setattr(cli, "evaluate_run", out_of_memory)
    assert cli.main([str(run_dir), "--out", str(tmp_path / "e.json")]) == 2
    err = capsys.readouterr().err.strip()
    said = "Out of memory while trying to allocate 9.50GiB" if "GiB." in str(error) else str(error)
    assert err == (
        f"error: episodes: the evaluation does not fit in memory ({said}); lower --episodes, "
        f"or evaluate one seed at a time with --seed-index"
    )


def test_a_failed_write_of_out_after_the_evaluation_is_one_line_with_the_table(
    run_dir, tmp_path, monkeypatch, capsys
):
    def full_disk(path, text):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(cli, "write_atomic", full_disk)
    out = tmp_path / "e.json"
    assert cli.main([str(run_dir), "--episodes", "8", "--out", str(out)]) == 74
    captured = capsys.readouterr()
    assert "success [95% CI]" in captured.out
    assert captured.err.strip() == f"error: out: cannot write {out} (No space left on device)"
    assert not out.exists()


def test_policy_out_writes_the_evaluated_seeds_policy_file(run_dir, loaded, tmp_path):
    policy_out = tmp_path / "policy.npz"
    args = [str(run_dir), "--episodes", "8", "--seed-index", "1", "--greedy"]
    assert (
        cli.main(args + ["--out", str(tmp_path / "e.json"), "--policy-out", str(policy_out)]) == 0
    )
    policy = hrl4in_jax.load_policy(policy_out)
    assert policy.config == loaded.config
    expected = policy_params(loaded.config, take_seed(loaded.train_state, 1))
    other = policy_params(loaded.config, take_seed(loaded.train_state, 0))
    jax.tree.map(np.testing.assert_array_equal, policy.params, expected)
    assert not all(jax.tree.leaves(jax.tree.map(np.array_equal, policy.params, other)))
    # saved greedy: it takes the modes, so two keys give the same actions
    obs = jax.tree.map(lambda x: x[None], jax.jit(evaluation_env(loaded.config).reset)(
        jax.random.PRNGKey(0)).obs)  # fmt: skip
    carry = policy.initial_carry(1)
    (a, _), (b, _) = (policy.act(obs, carry, jax.random.PRNGKey(k)) for k in (0, 1))
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("case", ["several seeds", "the same path as out"])
def test_a_policy_out_that_cannot_be_one_seeds_file_is_one_line_before_evaluating(
    run_dir, tmp_path, case, monkeypatch, capsys
):
    monkeypatch.setattr(cli, "evaluate_run", _never_evaluated)
    out = tmp_path / "e.json"
    policy_out = out if case == "the same path as out" else tmp_path / "policy.npz"
    assert cli.main([str(run_dir), "--out", str(out), "--policy-out", str(policy_out)]) == 2
    err = capsys.readouterr().err.strip()
    expected = {
        "several seeds": "error: policy_out: the run has 2 seeds and a policy file holds one; "
        "pass --seed-index",
        "the same path as out": f"error: policy_out: {out} is also --out; pass another path",
    }[case]
    assert err == expected
    assert not policy_out.exists()
