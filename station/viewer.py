"""The one way this project opens a Meshcat: serving this machine only, unless asked.

Meshcat's websocket takes any client, from any Origin, without authentication: whoever
reaches it sees the scene and can change it. So it binds to localhost; another host is an
explicit choice, with a warning.
"""
from __future__ import annotations

import warnings

from pydrake.geometry import Meshcat, MeshcatParams

LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


def new_meshcat(host: str = "localhost") -> Meshcat:
    """A Meshcat listening on ``host`` (default localhost); any other than a loopback name
    warns that the scene is open to everyone who can reach it."""
    if host not in LOOPBACK_HOSTS:
        warnings.warn(f"Meshcat listens on {host!r}: anyone who can reach it sees the scene "
                      "and can change it (it has no authentication)", stacklevel=2)
    return Meshcat(MeshcatParams(host=host))
