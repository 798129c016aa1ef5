"""`legofn ros`: the live node. live.py is the run loop (no ROS in it); ros1.py the rospy
transport. ROS is imported only here, on demand, so the rest of legofn works without it."""

from __future__ import annotations

import sys
from pathlib import Path

from legofn.errors import LegofnError

# Debian's ROS 1 packages (python3-rospy, ...) install here, outside the project's venv; the
# venv is made from the same /usr/bin/python3, so their compiled modules load in it.
SYSTEM_DIST_PACKAGES = Path("/usr/lib/python3/dist-packages")
INSTALL_HINT = "bash scripts/setup.sh ros"


def import_rospy():
    """rospy, from the venv or else from the system's packages (searched after the venv's)."""
    try:
        import rospy
    except ImportError:
        if SYSTEM_DIST_PACKAGES.is_dir() and str(SYSTEM_DIST_PACKAGES) not in sys.path:
            sys.path.append(str(SYSTEM_DIST_PACKAGES))
        try:
            import rospy
        except ImportError as e:
            raise LegofnError(
                f"ROS 1 is not installed (cannot import {e.name or 'rospy'}): "
                f"install it with `{INSTALL_HINT}`"
            ) from None
    return rospy
