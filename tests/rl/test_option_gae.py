"""The HL's entries and advantages over consecutive rollouts equal the authors' asynchronous
storage (`AsyncRolloutStorage` in their `rl/ppo/storage.py`, ported to plain numpy below): an
option enters the update of the rollout in which it ends, one still running is deferred."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from hrl4in_jax.rl.hl_entries import (
    HLRecord,
    hl_rows,
    record_decision,
    record_reward,
    trained_decisions,
)
from hrl4in_jax.rl.learner_update import Sequences, pack_counted
from hrl4in_jax.rl.option_gae import option_gae

GAMMA, LAM = 0.99, 0.95


def _stream(rng, rollouts, T, N):
    """Per env a stream of `rollouts × T` steps cut into options of 1 … 2T steps (so some span a
    boundary, a few a whole rollout); an option ends its episode by success or time limit now
    and then. Leaves `[rollouts·T, N]`."""
    S = rollouts * T
    d = {k: np.zeros((S, N), bool) for k in ("dec", "end", "term", "trunc", "ep_start")}
    for n in range(N):
        t, episode_start = 0, True
        while t < S:
            d["dec"][t, n], d["ep_start"][t, n] = True, episode_start
            k = int(rng.integers(1, 5)) if rng.random() < 0.75 else int(rng.integers(5, 2 * T))
            end = min(t + k - 1, S - 1)
            u = rng.random()
            d["term"][end, n], d["trunc"][end, n] = u < 0.12, 0.12 <= u < 0.2
            # the stream may stop mid-option
            d["end"][end, n] = end < S - 1 or u < 0.2 or rng.random() < 0.5
            episode_start = bool(u < 0.2)
            t = end + 1
    d.update(
        rew=rng.normal(size=(S, N)),
        val=rng.normal(size=(S, N)),  # the HL's value at each decision, when it was made
        logp=rng.normal(size=(S, N)),
        fval=rng.normal(size=(S, N)),  # HL value of the pre-reset final obs, at episode ends
        last=rng.normal(size=(rollouts, N)),  # HL value after each rollout's last step
    )
    return d


def _authors_storage(d, rollouts, T, smdp, timeout_terminal):
    """Their loop and storage, per env: options inserted when they end, returns by GAE over each
    rollout's inserted options, bootstrapped from the value at the running option's start
    (their `next_meta_value`, the value at `obs[valid_steps]`), storage emptied after the update.
    `smdp` and truncation bootstrapping (`timeout_terminal=False`) are ours, added in their
    form. Returns per rollout, per env, the entries `(start step, reset, advantage, return)`."""
    N = d["dec"].shape[1]
    out = []
    running = [None] * N  # (start step, value, reward so far, steps so far, reset)
    for r in range(rollouts):
        per_env = []
        for n in range(N):
            entries = []  # (start, value, reward, k, next-value mask, end value, reset)
            for t in range(r * T, (r + 1) * T):
                if d["dec"][t, n]:
                    running[n] = [t, d["val"][t, n], 0.0, 0, d["ep_start"][t, n]]
                running[n][2] += d["rew"][t, n]
                running[n][3] += 1
                if d["end"][t, n]:
                    start, value, reward, k, reset = running[n]
                    done = d["term"][t, n] or d["trunc"][t, n]
                    end_value = 0.0
                    if d["trunc"][t, n] and not d["term"][t, n] and not timeout_terminal:
                        end_value = d["fval"][t, n]
                    entries.append((start, value, reward, k, not done, end_value, reset))
                    running[n] = None
            if running[n] is not None:  # the next option's value: the running one's start
                assert not entries or running[n][0] >= r * T
                next_value = running[n][1]
            else:
                next_value = d["last"][r, n]
            gae, rows = 0.0, []
            for start, value, reward, k, mask, end_value, reset in reversed(entries):
                g = GAMMA**k if smdp else GAMMA
                delta = reward + g * (next_value * mask + end_value) - value
                gae = delta + g * LAM * mask * gae
                rows.append((start, reset, gae, gae + value))
                next_value = value
            per_env.append(rows[::-1])
        out.append(per_env)
    return out


def _ours(d, rollouts, T, smdp, timeout_terminal):
    """The learner's path: the record carried across rollouts, `hl_rows`, `trained_decisions`,
    `option_gae`, then `pack_counted`. Returns entries like `_authors_storage`."""
    N = d["dec"].shape[1]
    f32 = lambda x: jnp.asarray(x, jnp.float32)
    ids = np.broadcast_to(np.arange(rollouts * T)[:, None], d["dec"].shape)
    record = HLRecord(
        obs={"id": jnp.zeros(N, jnp.int32)},
        hidden=jnp.zeros((N, 1)),
        reset=jnp.ones(N, bool),
        action=jnp.zeros(N),
        log_prob=jnp.zeros(N),
        value=jnp.zeros(N),
        reward=jnp.zeros(N),
    )
    need_decision, length = np.ones(N, bool), np.zeros(N, np.int32)
    # the agent's record update: the decision in `act`, the env reward in `observe`
    step = jax.jit(lambda r, d, decided, rew: record_reward(record_decision(r, d, decided), rew))
    out = []
    for r in range(rollouts):
        s = slice(r * T, (r + 1) * T)
        rows = hl_rows(
            record,
            jnp.asarray(~need_decision),
            jnp.asarray(length),
            {"id": jnp.asarray(ids[s])},
            jnp.asarray(d["ep_start"][s]),
            f32(d["logp"][s]),  # any action leaf: the log-prob stands in for it
            f32(d["logp"][s]),
            f32(d["val"][s]),
            jnp.asarray(d["dec"][s]),
            f32(d["rew"][s]),
            jnp.asarray(d["term"][s]),
            jnp.asarray(d["trunc"][s]),
            f32(d["fval"][s]),
        )
        running = jnp.asarray(~d["end"][(r + 1) * T - 1])
        trained = trained_decisions(rows.decision, running)
        adv, ret = option_gae(
            rows.decision,
            rows.reward,
            rows.terminated,
            rows.truncated,
            rows.value,
            rows.final_value,
            f32(d["last"][r]),
            GAMMA,
            LAM,
            steps=rows.steps,
            trained=trained,
            smdp=smdp,
            timeout_terminal=timeout_terminal,
        )
        seqs = Sequences(
            rows.obs, rows.reset, rows.action, rows.log_prob, rows.value, adv, ret, trained, trained
        )
        packed = jax.tree.map(np.asarray, pack_counted(seqs))
        counts = np.asarray(trained).sum(0)
        fields = (packed.obs["id"], packed.reset, packed.advantages, packed.returns)
        entry = lambda i, n, f=fields: (int(f[0][i, n]), bool(f[1][i, n]), f[2][i, n], f[3][i, n])
        out.append([[entry(i, n) for i in range(counts[n])] for n in range(N)])
        for t in range(r * T, (r + 1) * T):  # the rollout scan's record update, step by step
            decided = HLRecord(
                obs={"id": jnp.full(N, t, jnp.int32)},
                hidden=jnp.zeros((N, 1)),
                reset=jnp.asarray(d["ep_start"][t]),
                action=f32(d["logp"][t]),
                log_prob=f32(d["logp"][t]),
                value=f32(d["val"][t]),
                reward=jnp.zeros(N),
            )
            record = step(record, jnp.asarray(d["dec"][t]), decided, f32(d["rew"][t]))
            length = np.where(d["dec"][t], 1, length + 1).astype(np.int32)
        need_decision = d["end"][(r + 1) * T - 1]
    return out


@pytest.mark.parametrize("smdp", [False, True])
@pytest.mark.parametrize("timeout_terminal", [True, False])  # True: the authors' time limits
def test_hl_entries_over_consecutive_rollouts_match_the_authors_storage(smdp, timeout_terminal):
    rollouts, T, N = 6, 12, 8
    rng = np.random.default_rng(int(smdp) + 2 * int(timeout_terminal))
    d = _stream(rng, rollouts, T, N)
    want = _authors_storage(d, rollouts, T, smdp, timeout_terminal)
    got = _ours(d, rollouts, T, smdp, timeout_terminal)
    carried = spanning = 0
    for r in range(rollouts):
        for n in range(len(want[r])):
            w, g = want[r][n], got[r][n]
            assert [e[:2] for e in g] == [e[:2] for e in w], (r, n)  # which options, resets
            got_targets, want_targets = [e[2:] for e in g], [e[2:] for e in w]
            np.testing.assert_allclose(got_targets, want_targets, rtol=1e-4, atol=1e-4)
            carried += sum(e[0] < r * T for e in w)
            spanning += not w and d["dec"][r * T : (r + 1) * T, n].sum() == 0
    assert carried > 10 and spanning > 0  # the cases that matter occur
