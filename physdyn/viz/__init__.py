"""Visualisation: the MeshCat viewer (static HTML or live) and matplotlib plots.

Import cost: this package imports only numpy; meshcat and matplotlib are
imported by the functions that use them.

>>> from physdyn import viz
>>> viz.view_result("out.npz", body, scene, out="viewer.html")  # doctest: +SKIP
>>> viz.plot_all("out.npz", body, scene, "plots/")  # doctest: +SKIP
"""

from __future__ import annotations

from physdyn.viz.meshcat_view import (
    FOOT_POINTS,
    LiveViewer,
    OfflineWindow,
    Overlay,
    build_viewer,
    display_frames,
    export_html,
    result_arrays,
    result_scene,
    serve,
    view_result,
)
from physdyn.viz.plots import (
    plot_all,
    plot_clearance,
    plot_comparison,
    plot_contact_forces,
    plot_root_residual,
    plot_solve_time,
)

__all__ = [
    "FOOT_POINTS",
    "LiveViewer",
    "OfflineWindow",
    "Overlay",
    "build_viewer",
    "display_frames",
    "export_html",
    "plot_all",
    "plot_clearance",
    "plot_comparison",
    "plot_contact_forces",
    "plot_root_residual",
    "plot_solve_time",
    "result_arrays",
    "result_scene",
    "serve",
    "view_result",
]
