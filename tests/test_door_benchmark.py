"""`benchmarks/door_env.py --ablations`: each entry changes the model the way its name says."""

from __future__ import annotations

import runpy
from pathlib import Path

import mujoco

BENCH = runpy.run_path(str(Path(__file__).resolve().parents[1] / "benchmarks/door_env.py"))


def changed(name: str) -> mujoco.MjModel:
    model = BENCH["_load_model"]()
    BENCH["ABLATIONS"][name](model)
    return model


def test_each_ablation_changes_what_it_names():
    built = changed("as built")
    halved = changed("solver iterations halved")
    assert halved.opt.iterations == built.opt.iterations // 2 >= 1
    assert halved.opt.ls_iterations == built.opt.ls_iterations // 2 >= 1
    assert set(changed("contact pairs condim 1").pair_dim) == {1} != set(built.pair_dim)
    contact = mujoco.mjtDisableBit.mjDSBL_CONTACT
    constraint = mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    assert changed("contacts off").opt.disableflags & contact
    assert changed("constraints off").opt.disableflags & constraint
    assert not built.opt.disableflags & (contact | constraint)
