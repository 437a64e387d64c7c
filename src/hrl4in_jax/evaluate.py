"""The evaluation CLI: `python -m hrl4in_jax.evaluate RUN_DIR [--episodes N] [--greedy] ...`.

Restores a run folder's latest (or best, or a given) checkpoint, evaluates every seed at once (or
`--seed-index i`) in one jitted program, prints a table and writes the summaries to `--out`
(default `eval.json` in the current directory: evaluation never writes into the run folder);
`--policy-out` also writes the evaluated seed's policy file (`hrl4in_jax.load_policy`).
On the toy env the default is every one of the 5184 starts; elsewhere 100 random-start episodes.
Bad input exits with code 2 and one line naming what is wrong: an `--out` or `--policy-out`
that is one of a run folder's own files (its config, log, summary, lock, events or checkpoints)
or that cannot be written (checked before evaluating), a `--policy-out` of a run of several
seeds without `--seed-index`, an evaluation that does not fit in memory. A write that fails
after the evaluation (a full disk) exits with 74, the table printed.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any

import jax
import tyro

from hrl4in_jax import xla_flags
from hrl4in_jax.envs import registry
from hrl4in_jax.eval.batch import evaluate_run, take_seed
from hrl4in_jax.eval.policies import policy_params
from hrl4in_jax.eval.run_loading import LoadedRun, load_run
from hrl4in_jax.policy_file import save_policy
from hrl4in_jax.run.cli_parse import parse_cli
from hrl4in_jax.run.restore_echoes import drop_failed_restore_echoes
from hrl4in_jax.run.run_folder import MANAGED_FILES, write_atomic
from hrl4in_jax.run.seed_chunks import is_out_of_memory, memory_said


@dataclasses.dataclass(frozen=True)
class EvalArgs:
    """Evaluate a trained run folder's policy."""

    run_dir: Annotated[tyro.conf.Positional[str], tyro.conf.arg(metavar="RUN_DIR")]
    episodes: int | None = None
    """Random-start episodes per seed; default: all 5184 starts (toy), else 100."""
    greedy: bool = False
    """Take the distributions' modes instead of sampling."""
    seed_index: int | None = None
    """Evaluate only this seed of the run; default: all seeds at once."""
    checkpoint: str = "latest"
    """Which checkpoint: latest, best (its chunk's success as a Wilson lower bound over the
    chunk's episodes, then return), or an update number."""
    out: str = "eval.json"
    """Where to write the summaries (JSON)."""
    key: int = 0
    """Seed of the evaluation's own randomness (random starts, sampling)."""
    policy_out: str | None = None
    """Also write the evaluated seed's policy file here (an .npz for
    `hrl4in_jax.load_policy`, acting greedily if --greedy); a run of several seeds needs
    --seed-index."""


def _json_ready(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_ready(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


def table(summaries: list[dict[str, Any]], seeds: list[int]) -> str:
    """A fixed-width text table, one row per seed."""
    names = list(summaries[0]["selector_usage"])
    head = ["seed", "success [95% CI]", "length", "ratio", "return", "energy-saving"]
    head += ["option len", "subgoal", "usage " + "/".join(names)]
    # env-specific columns: collision steps, and the steps to each task stage
    extra = [k for k in summaries[0] if k == "collision_steps" or k.startswith("time_to/")]
    head += [k.replace("collision_steps", "collisions").replace("time_to/", "t ") for k in extra]
    rows = []
    for seed, s in zip(seeds, summaries, strict=True):
        lo, hi = s["success_ci95"]
        usage = "/".join(_fmt(v, ".2f") for v in s["selector_usage"].values())
        rows.append(
            [
                str(seed),
                f"{s['success_rate']:.3f} [{lo:.3f}, {hi:.3f}]",
                _fmt(s["episode_length"], ".1f"),
                _fmt(s.get("length_ratio", math.nan), ".3f"),
                _fmt(s["episode_return"], ".3f"),
                _fmt(s["energy_saving"], ".3f"),
                _fmt(s["option_length"], ".2f"),
                _fmt(s["subgoal_success"], ".3f"),
                usage,
                *(_fmt(s[k], ".1f") for k in extra),
            ]
        )
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    line = lambda r: "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True))
    return "\n".join([line(head), *(line(r) for r in rows)])


def report(run: LoadedRun, args: EvalArgs, summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """What `eval.json` holds: where the policy came from, how it was run, each seed's summary."""
    seeds = list(range(run.config.num_seeds)) if args.seed_index is None else [args.seed_index]
    has_fixed_starts = registry.entry(run.config.env.name).fixed_starts is not None
    return {
        "run_dir": str(run.path),
        "preset": run.preset,
        "algo": run.config.algo,
        "env": run.config.env.name,
        "checkpoint": args.checkpoint,
        "checkpoint_update": run.step,
        "greedy": args.greedy,
        "starts": "all" if args.episodes is None and has_fixed_starts else "random",
        "key": args.key,
        "seeds": seeds,
        "summaries": summaries,
    }


def check_out(out: Path, field: str = "out") -> None:
    """A one-line ValueError for an `--out` (or another output `field`) that would overwrite a
    run folder's own file, or that cannot be written: it is tried (a temporary file beside it)
    before any evaluation."""
    resolved = out.resolve()
    for folder in resolved.parents:
        if (folder / "config.yaml").is_file():  # a run folder
            managed = resolved.relative_to(folder).parts[0]
            if managed in MANAGED_FILES:
                raise ValueError(
                    f"{field}: {out} is {managed!r} of the run folder {folder}; evaluation "
                    f"writes no run folder file, pass another --{field.replace('_', '-')}"
                )
            break
    if out.is_dir():
        raise ValueError(f"{field}: {out} is a folder; expected a file to write to")
    existing = next(p for p in (out.parent, *out.parent.parents) if p.exists())
    if not existing.is_dir():
        raise ValueError(f"{field}: cannot write {out} ({existing} is a file, not a folder)")
    probe = out.with_name(out.name + ".tmp")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ValueError(
            f"{field}: cannot write {out} ({e.strerror or type(e).__name__})"
        ) from None


def policy_seed(run: LoadedRun, args: EvalArgs) -> int:
    """The seed index whose policy `--policy-out` writes: `--seed-index`, or a run's only seed."""
    if args.seed_index is not None:
        return args.seed_index
    if run.config.num_seeds != 1:
        raise ValueError(
            f"policy_out: the run has {run.config.num_seeds} seeds and a policy file holds one; "
            f"pass --seed-index"
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    """Runs the CLI; returns the exit code (0 done, 2 bad input, 74 `--out` not written)."""
    xla_flags.apply()  # before anything starts a jax backend
    try:
        args = parse_cli(
            EvalArgs, sys.argv[1:] if argv is None else argv, prog="python -m hrl4in_jax.evaluate"
        )
        out = Path(args.out)
        check_out(out)
        if args.policy_out is not None:
            if Path(args.policy_out).resolve() == out.resolve():
                raise ValueError(f"policy_out: {args.policy_out} is also --out; pass another path")
            check_out(Path(args.policy_out), "policy_out")
        try:
            run = load_run(args.run_dir, args.checkpoint)
            if args.policy_out is not None:
                seed = policy_seed(run, args)
            _, summaries = evaluate_run(
                run,
                args.greedy,
                episodes=args.episodes,
                seed_index=args.seed_index,
                key=jax.random.PRNGKey(args.key),
            )
        except (MemoryError, jax.errors.JaxRuntimeError) as e:
            if not is_out_of_memory(e):
                raise
            raise ValueError(
                f"episodes: the evaluation does not fit in memory ({memory_said(e)}); lower "
                f"--episodes, or evaluate one seed at a time with --seed-index"
            ) from e
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    result = _json_ready(report(run, args, summaries))
    print(table(summaries, result["seeds"]))
    try:
        write_atomic(out, json.dumps(result, indent=2) + "\n")
    except OSError as e:
        print(f"error: out: cannot write {out} ({e.strerror or type(e).__name__})", file=sys.stderr)
        return 74
    print(
        f"{'greedy' if args.greedy else 'stochastic'} policy of {run.path} at update {run.step}; "
        f"summaries in {out}"
    )
    if args.policy_out is not None:
        params = policy_params(run.config, take_seed(run.train_state, seed))
        try:
            save_policy(args.policy_out, run.config, params, greedy=args.greedy)
        except OSError as e:
            why = e.strerror or type(e).__name__
            print(f"error: policy_out: cannot write {args.policy_out} ({why})", file=sys.stderr)
            return 74
        print(f"policy of seed index {seed} in {args.policy_out}")
    return 0


if __name__ == "__main__":
    drop_failed_restore_echoes()
    sys.exit(main())
