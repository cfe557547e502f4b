"""Pictures of hostile worlds: extreme aspect, huge ids, mathtext in names, far obstacles;
polygons drawn at their vertices, their ids inside them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from pgpp_geo.errors import PlotError
from pgpp_geo.geometry.shapes import Circle, Polygon, Rectangle
from pgpp_geo.geometry.world import World
from pgpp_geo.planning.result import PlanResult, PlanStatus, validated_result
from pgpp_geo.recording.plot import LABEL_CHARS, label_point, plot_results

pytestmark = pytest.mark.matplotlib


def straight(world: World):
    return validated_result(
        world, "astar8", np.array([world.start, world.goal]), failure=PlanStatus.NO_PATH,
        iterations=1, time_s=0.0,
    )  # fmt: skip


@pytest.mark.parametrize("bounds", [(0, 0, 1, 10000), (0, 0, 10000, 1), (0, 0, 1e-8, 1e-8)])
def test_extreme_aspect_and_scale_draw_a_bounded_image(tmp_path: Path, bounds) -> None:
    """1 x 10000 asked for an 80,000-inch figure ("image size too large")."""
    w, h = bounds[2], bounds[3]
    world = World(bounds, (0.1 * w, 0.1 * h), (0.9 * w, 0.9 * h))
    out = plot_results(world, straight(world), tmp_path / "p.png")
    from PIL import Image

    with Image.open(out) as image:
        assert max(image.size) <= 2000


def test_huge_ids_mathtext_names_and_far_obstacles_are_cheap(tmp_path: Path, monkeypatch) -> None:
    """A 10 MB id took minutes and 4.9 GB; 100k obstacles outside the bounds, 210 s (here 30k)."""
    far = tuple(Circle((100.0 + k % 300, 100.0 + k // 300), 0.4) for k in range(30_000))
    world = World(
        (0, 0, 10, 10),
        (1, 1),
        (9, 9),
        (Circle((5, 5), 1, id="x" * 10_000_000), Circle((2, 8), 1, id="$\\frac{a}{"), *far),
        name="$^{unbalanced",
    )
    from matplotlib.collections import PatchCollection
    from matplotlib.figure import Figure

    figures = []
    savefig = Figure.savefig

    def kept(self, *args, **kwargs):
        figures.append(self)
        return savefig(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", kept)
    out = plot_results(world, straight(world), tmp_path / "p.png", title="$x_{")
    assert out.stat().st_size > 0
    ((ax,),) = [figure.axes for figure in figures]
    # What is drawn is what is visible: the two circles inside, none of the 30,000 far ones.
    (patches,) = [c for c in ax.collections if isinstance(c, PatchCollection)]
    assert len(patches.get_paths()) == 2
    # The ids as plain text, the 10 MB one cut; the title and the name never as mathtext.
    labels = sorted(ax.texts, key=lambda t: len(t.get_text()))
    assert [t.get_text() for t in labels] == [
        "$\\frac{a}{",
        f"{'x' * LABEL_CHARS}... (10,000,000 characters)",
    ]
    assert not any(t.get_parse_math() for t in [*labels, ax.title])
    assert ax.title.get_text() == "$x_{"


def test_a_failure_to_draw_is_a_plot_error(tmp_path: Path) -> None:
    world = World((0, 0, 10, 10), (1, 1), (9, 9))
    with pytest.raises(PlotError, match="cannot draw the picture"):
        plot_results(world, straight(world), tmp_path / "missing" / "p.png")


def _drawn_axes(monkeypatch: pytest.MonkeyPatch) -> list:
    """The axes of every figure saved from now on (the picture's one)."""
    from matplotlib.figure import Figure

    axes: list = []
    savefig = Figure.savefig

    def kept(self, *args, **kwargs):
        axes.extend(self.axes)
        return savefig(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", kept)
    return axes


def test_polygons_are_drawn_at_their_vertices_with_their_ids_inside(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A U (its centre and centroid in its cup) and an L among a circle and a rectangle."""
    from matplotlib.collections import PatchCollection

    u = Polygon([(2, 2), (8, 2), (8, 8), (2, 8), (2, 7), (7, 7), (7, 3), (2, 3)], id="u")
    ell = Polygon([(12, 1), (13, 1), (13, 8), (18, 8), (18, 9), (12, 9)], id="ell")
    world = World(
        (0, 0, 20, 10),
        (1, 5),
        (19, 5),
        (Circle((10, 5), 1, id="c"), u, Rectangle((15, 4), (2, 1), 30, id="r"), ell),
    )
    axes = _drawn_axes(monkeypatch)
    none = PlanResult("astar8", PlanStatus.NO_PATH, np.zeros((0, 2)), 1, 0.0)
    plot_results(world, none, tmp_path / "p.png")
    ((ax,),) = [axes]
    (patches,) = [c for c in ax.collections if isinstance(c, PatchCollection)]
    paths = patches.get_paths()
    assert len(paths) == 4
    for k, o in ((1, u), (3, ell)):
        np.testing.assert_array_equal(paths[k].vertices[: len(o.vertices)], o.points)
    np.testing.assert_allclose(paths[2].vertices[:4], world.obstacles[2].corners)
    spots = {t.get_text(): t.xy for t in ax.texts}
    assert spots["c"] == (10, 5) and spots["r"] == (15, 4)
    for o in (u, ell):
        assert o.to_shapely().contains(shapely.Point(spots[o.id]))
    assert label_point(Polygon([(0, 0), (4, 0), (0, 4)])) == pytest.approx((4 / 3, 4 / 3))
