"""`benchmarks/door_env.py --ablations`: each entry changes the model the way its name says."""

from __future__ import annotations

import runpy
from pathlib import Path

import mujoco

BENCH = runpy.run_path(str(Path(__file__).resolve().parents[1] / "benchmarks/door_env.py"))


def changed(name: str) -> mujoco.MjModel:
    return BENCH["ABLATIONS"][name]()


ARM = set(BENCH["ARM_PAIR_GEOMS"])


def pair_geoms(model: mujoco.MjModel) -> list[tuple[str, str]]:
    """Each contact pair's two geom names, in the model's pair order."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom)]
    return [(names[a], names[b]) for a, b in zip(model.pair_geom1, model.pair_geom2, strict=True)]


def test_each_ablation_changes_what_it_names():
    built = changed("as built")
    halved = changed("solver iterations halved")
    assert halved.opt.iterations == built.opt.iterations // 2 >= 1
    assert halved.opt.ls_iterations == built.opt.ls_iterations // 2 >= 1
    for iterations in (4, 3):
        fewer = changed(f"solver iterations {iterations} / 8")
        assert (fewer.opt.iterations, fewer.opt.ls_iterations) == (iterations, 8)
    assert set(changed("contact pairs condim 1").pair_dim) == {1} != set(built.pair_dim)
    contact = mujoco.mjtDisableBit.mjDSBL_CONTACT
    constraint = mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    assert changed("contacts off").opt.disableflags & contact
    assert changed("constraints off").opt.disableflags & constraint
    assert not built.opt.disableflags & (contact | constraint)


def test_removing_the_arm_pairs_keeps_exactly_the_base_pairs():
    built = set(pair_geoms(changed("as built")))
    base_only = set(pair_geoms(changed("arm contact pairs removed")))
    assert base_only == {p for p in built if not ARM & set(p)}
    assert len(base_only) == 7 and all("base_collision" in p for p in base_only)


def test_arm_condim_1_drops_friction_only_on_the_arm_pairs():
    model = changed("arm contact pairs condim 1")
    for pair, dim in zip(pair_geoms(model), model.pair_dim, strict=True):
        assert dim == (1 if ARM & set(pair) else 3)


def test_constraint_shape_counts_the_rows_the_pairs_make():
    built = BENCH["constraint_shape"](changed("as built"))
    base_only = BENCH["constraint_shape"](changed("arm contact pairs removed"))
    # 10 rows without contacts (latch 1, grasp connect 3, 6 joint limits), then 4 pyramidal rows
    # per condim-3 contact: 7 sphere-box base pairs of 1 contact; the arm's 17 capsule-box pairs
    # of 2 and 4 capsule-sphere or capsule-capsule pairs of 1 (door env v2).
    assert built == {"contact_slots": 45, "constraint_rows": 10 + 4 * 45}
    assert base_only == {"contact_slots": 7, "constraint_rows": 10 + 4 * 7}
