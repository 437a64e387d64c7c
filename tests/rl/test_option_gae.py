"""HL advantages from the dense masked layout equal GAE over compacted per-env option lists."""

import numpy as np
import pytest

from hrl4in_jax.rl.option_gae import option_gae


def _compacted_reference(dec, rew, term, trunc, val, fval, last, gamma, lam, smdp, timeout_term):
    """Per env: list the options that start in the rollout, then plain GAE over that list."""
    T, N = dec.shape
    adv = np.zeros((T, N))
    for n in range(N):
        starts = [t for t in range(T) if dec[t, n]]
        options = []  # (start, reward sum, k, next value, chain continues)
        for s in starts:
            r, k, t = 0.0, 0, s
            while True:
                r += rew[t, n]
                k += 1
                if term[t, n]:
                    options.append((s, r, k, 0.0, False))
                    break
                if trunc[t, n]:
                    options.append((s, r, k, 0.0 if timeout_term else fval[t, n], False))
                    break
                if t + 1 == T:
                    options.append((s, r, k, last[n], False))
                    break
                if dec[t + 1, n]:
                    options.append((s, r, k, val[t + 1, n], True))
                    break
                t += 1
        next_adv = 0.0
        for s, r, k, next_v, chained in reversed(options):
            g = gamma**k if smdp else gamma
            delta = r + g * next_v - val[s, n]
            a = delta + g * lam * (next_adv if chained else 0.0)
            adv[s, n] = a
            next_adv = a
    return adv


def _random_rollout(rng, T=40, N=6):
    dec = np.zeros((T, N), bool)
    term = np.zeros((T, N), bool)
    trunc = np.zeros((T, N), bool)
    for n in range(N):
        t = int(rng.integers(0, 3))  # the first option may have started in the last rollout
        while t < T:
            dec[t, n] = True
            k = int(rng.integers(1, 5))
            end = min(t + k - 1, T - 1)
            u = rng.random()
            if u < 0.15:
                term[end, n] = True
            elif u < 0.25:
                trunc[end, n] = True
            t = end + 1
    return dict(
        dec=dec,
        rew=rng.normal(size=(T, N)),
        term=term,
        trunc=trunc,
        val=rng.normal(size=(T, N)),
        fval=rng.normal(size=(T, N)),
        last=rng.normal(size=N),
    )


@pytest.mark.parametrize("smdp", [False, True])
@pytest.mark.parametrize("timeout_terminal", [False, True])
def test_option_gae_matches_compacted_option_lists(smdp, timeout_terminal):
    rng = np.random.default_rng(0)
    for _ in range(5):
        d = _random_rollout(rng)
        want = _compacted_reference(
            d["dec"],
            d["rew"],
            d["term"],
            d["trunc"],
            d["val"],
            d["fval"],
            d["last"],
            0.99,
            0.95,
            smdp,
            timeout_terminal,
        )
        adv, ret = option_gae(
            d["dec"],
            d["rew"].astype(np.float32),
            d["term"],
            d["trunc"],
            d["val"].astype(np.float32),
            d["fval"].astype(np.float32),
            d["last"].astype(np.float32),
            0.99,
            0.95,
            smdp=smdp,
            timeout_terminal=timeout_terminal,
        )
        np.testing.assert_allclose(np.asarray(adv), want, rtol=1e-4, atol=1e-4)
        np.testing.assert_allclose(
            np.asarray(ret), np.where(d["dec"], want + d["val"], 0.0), rtol=1e-4, atol=1e-4
        )
        assert np.all(np.asarray(adv)[~d["dec"]] == 0.0)
