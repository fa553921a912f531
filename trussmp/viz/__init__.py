"""Previews and figures: meshcat scenes (live or static HTML), matplotlib figures, progress bars."""

from __future__ import annotations

from ..progress import progress
from .figures import plot_convergence, plot_joints, plot_routes, plot_sweep, read_sweep_csv
from .scene import LiveViewer, OfflineWindow, offline_visualizer, save_html, scene, show

__all__ = [
    "LiveViewer", "OfflineWindow", "offline_visualizer", "plot_convergence", "plot_joints", "plot_routes",
    "plot_sweep", "progress", "read_sweep_csv", "save_html", "scene", "show",
]
