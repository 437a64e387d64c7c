"""Checkpoints: keep the last k plus the best, restore exactly, clear errors when they can't."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.run.checkpoints import CheckpointError, Checkpoints, score_of

# orbax's async readers of a failed restore are collected later, with an ignored exception
pytestmark = pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")


def state(offset: float):
    return {
        "params": {"w": jnp.arange(6.0).reshape(2, 3) + offset},
        "key": jax.random.PRNGKey(int(offset)),
        "update": jnp.int32(offset),
    }


ABSTRACT = jax.eval_shape(lambda: state(0.0))


def test_keeps_the_last_k_and_the_best_by_success_then_return(tmp_path):
    ckpt = Checkpoints(tmp_path / "ckpt", keep=2)
    scores = [(0.1, 5.0), (0.9, 1.0), (0.9, 2.0), (0.2, float("nan")), (0.3, 0.0), (0.4, -1.0)]
    for step, (success, ret) in enumerate(scores, start=1):
        ckpt.save(step, state(step), success, ret)
    ckpt.wait()
    assert ckpt.steps() == [3, 5, 6]  # best (0.9 success, higher return), then the last two
    assert ckpt.best_step() == 3 and ckpt.latest_step() == 6
    ckpt.close()
    reopened = Checkpoints(tmp_path / "ckpt", keep=2)
    assert reopened.best_step() == 3


def test_a_perfect_chunk_of_few_episodes_ranks_below_a_near_perfect_one_of_many(tmp_path):
    """The best is by the Wilson lower bound of the chunk's success: 2 of 2 episodes (0.34)
    below 990 of 1000 (0.98); without an episode count a success counts as it is."""
    assert score_of({"success": 1.0, "return": 0.0, "episodes": 2.0})[0] < 0.35
    assert score_of({"success": 0.7, "return": 0.0}) == (0.7, 0.0)
    ckpt = Checkpoints(tmp_path / "ckpt", keep=1)
    for step, (success, episodes) in enumerate([(0.99, 1000.0), (1.0, 2.0), (0.5, 10.0)], 1):
        ckpt.save(step, state(step), success, 0.0, episodes)
    ckpt.wait()
    assert ckpt.best_step() == 1 and ckpt.steps() == [1, 3]
    ckpt.close()


def test_restores_exactly(tmp_path):
    ckpt = Checkpoints(tmp_path / "ckpt", keep=3)
    ckpt.save(4, state(4.0), 0.0, 0.0)
    ckpt.save(7, state(7.0), 0.0, 0.0)
    ckpt.wait()
    for step, restored in (ckpt.restore(ABSTRACT), ckpt.restore(ABSTRACT, step=4)):
        expected = state(float(step))
        for a, b in zip(jax.tree.leaves(restored), jax.tree.leaves(expected), strict=True):
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)
    assert ckpt.restore(ABSTRACT)[0] == 7


def test_zero_size_arrays_come_back_as_zeros_of_their_shape(tmp_path):
    """Regression: MJX data holds zero-size arrays (no actuator activations), which orbax
    refuses to write ("Cannot save arrays with zero size")."""
    tree = {**state(2.0), "act": jnp.zeros((4, 0), jnp.float32), "none": jnp.zeros((0,), bool)}
    ckpt = Checkpoints(tmp_path / "ckpt", keep=1)
    ckpt.save(1, tree, 0.0, 0.0)
    ckpt.wait()
    step, restored = ckpt.restore(jax.eval_shape(lambda: tree))
    assert step == 1 and jax.tree.structure(restored) == jax.tree.structure(tree)
    for a, b in zip(jax.tree.leaves(restored), jax.tree.leaves(tree), strict=True):
        assert a.dtype == b.dtype and a.shape == b.shape
        np.testing.assert_array_equal(a, b)


def test_missing_checkpoint_is_a_one_line_error(tmp_path):
    with pytest.raises(CheckpointError, match="^checkpoint: no checkpoint found in") as err:
        Checkpoints(tmp_path / "empty", keep=1).restore(ABSTRACT)
    assert "\n" not in str(err.value)
    ckpt = Checkpoints(tmp_path / "one", keep=1)
    ckpt.save(2, state(2.0), 0.0, 0.0)
    ckpt.wait()
    with pytest.raises(CheckpointError, match=r"no step 5 .* saved steps are \[2\]"):
        ckpt.restore(ABSTRACT, step=5)


def test_corrupt_checkpoint_is_a_one_line_error(tmp_path):
    ckpt = Checkpoints(tmp_path / "ckpt", keep=1)
    ckpt.save(3, state(3.0), 0.0, 0.0)
    ckpt.wait()
    data = [p for p in (tmp_path / "ckpt" / "3" / "default").rglob("*") if p.is_file()]
    for path in data:
        path.write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match=r"^checkpoint: step 3 in .* cannot be restored") as e:
        Checkpoints(tmp_path / "ckpt", keep=1).restore(ABSTRACT)
    assert "\n" not in str(e.value)
    (tmp_path / "ckpt" / "3" / "metrics" / "metrics").write_text("garbage")
    with pytest.raises(CheckpointError, match=r"^checkpoint: cannot read the checkpoints in"):
        Checkpoints(tmp_path / "ckpt", keep=1)


def test_a_checkpoint_of_another_shape_is_a_one_line_error(tmp_path):
    ckpt = Checkpoints(tmp_path / "ckpt", keep=1)
    ckpt.save(1, state(1.0), 0.0, 0.0)
    ckpt.wait()
    wider = jax.eval_shape(lambda: dict(state(0.0), params={"w": jnp.zeros((2, 4))}))
    with pytest.raises(CheckpointError, match="cannot be restored") as e:
        ckpt.restore(wider)
    assert "\n" not in str(e.value)


def test_a_failed_read_is_reported_by_the_cause_that_names_the_array(tmp_path, monkeypatch):
    """orbax wraps a damaged chunk's read error in one that names only the array's indices."""
    ckpt = Checkpoints(tmp_path / "ckpt", keep=1)
    ckpt.save(1, state(1.0), 0.0, 0.0)
    ckpt.wait()
    read_error = ValueError('DATA_LOSS: Error reading "params.w/0.0" in OCDBT database: bad frame')

    def damaged_read(*args, **kwargs):
        raise Exception("Encountered error while reading array index: (slice(0, 2, 1),)") from (
            read_error
        )

    monkeypatch.setattr(ckpt._manager, "restore", damaged_read)
    with pytest.raises(CheckpointError) as e:
        ckpt.restore(ABSTRACT)
    assert str(e.value) == (
        f"checkpoint: step 1 in {tmp_path / 'ckpt'} cannot be restored (ValueError: DATA_LOSS: "
        'Error reading "params.w/0.0" in OCDBT database: bad frame); saved steps are [1]'
    )
