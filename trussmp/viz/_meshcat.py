"""meshcat, imported once without the deprecation warning of meshcat 0.3.2 (zmq.eventloop.ioloop)."""

from __future__ import annotations

import warnings

with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    from meshcat.animation import Animation
    from meshcat.servers.tree import SceneTree, find_node, walk
    from meshcat.servers.zmqserver import VIEWER_ROOT
    from meshcat.visualizer import ViewerWindow

__all__ = ["VIEWER_ROOT", "Animation", "SceneTree", "ViewerWindow", "find_node", "meshcat", "mg", "walk"]
