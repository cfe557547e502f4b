"""World.derived: the one owner of what planners derive from a world."""

from __future__ import annotations

import pickle

from pgpp_geo import get_planner, load_world


def test_a_plan_keeps_its_derived_data_in_the_worlds_one_cache() -> None:
    world = load_world("worlds/paper/circles-1.toml")
    first = get_planner("pgpp")(world, seed=1)
    names = world.derived.names()
    for name in ("auto_cell_size", "raster", "collision_checker", "bucket_checks"):
        assert name in names, names
    pgpp = {"pgpp_seed_cell", "pgpp_reach_cells", "pgpp_window", "pgpp_setup"}
    assert {"kernel_obstacles", *pgpp} <= set(names)
    # Nothing else was written into the frozen World's own attributes.
    assert not [k for k in vars(world) if k.startswith("_") and k != "_membership"]
    # A pickled world carries its fields only; the copy plans the same path afresh.
    copy = pickle.loads(pickle.dumps(world))
    assert "derived" not in vars(copy)
    again = get_planner("pgpp")(copy, seed=1)
    assert again.path.tobytes() == first.path.tobytes()
    # Cleared, the entries are built again on the next plan, to the same plan.
    world.derived.clear()
    assert world.derived.names() == []
    assert get_planner("pgpp")(world, seed=1).path.tobytes() == first.path.tobytes()
    assert "raster" in world.derived.names()
