"""Control-surface figures (``gfstool.plotting.fis_plots``)."""

from __future__ import annotations

import numpy as np

from gfstool.plotting.fis_plots import surface_figure
from gfstool.spec.base import validate
from gfstool.spec.fis import FisSpec
from gfstool.spec.yamlload import load_yaml


def test_cart_surface_has_no_unfilled_region(repo):
    """The two-cart FIS saturates at F = +-1 N over large regions; every pixel inside the axes is coloured
    (an automatic top contour level equal to the maximum left the F = 1.0 region white: 274 pixels)."""
    data, lines = load_yaml(repo / "specs/cart.yaml")
    fig = surface_figure(validate(FisSpec, data["fis"], lines, ("fis",)))
    fig.canvas.draw()
    ax = fig.axes[0]
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3]
    x0, y0, x1, y1 = ax.get_window_extent().extents
    H = img.shape[0]
    inside = img[int(H - y1) + 2:int(H - y0) - 2, int(x0) + 2:int(x1) - 2]
    assert inside.size > 0
    assert int((inside == 255).all(axis=-1).sum()) == 0
