"""LeGO-LOAM-FN: LiDAR SLAM for orchards (LeGO-LOAM + Faster_GICP/NDT loop closure)."""

import os
from importlib import metadata as _metadata

from legofn.errors import InputError, LegofnError

# The core's OpenMP threads sleep between parallel regions instead of spinning: a spinning thread
# burns a core the rest of the scan needs whenever the machine is shared (measured: 2 spinning
# threads ran 2.7x slower than 1 under load). Read once, when the core loads; set it to override.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

try:  # one source: CMakeLists.txt's project version, copied into the package metadata
    __version__ = _metadata.version("lego-loam-fn")
except _metadata.PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0+unknown"

__all__ = ["InputError", "LegofnError", "__version__"]


def __getattr__(name):
    # Lazy so that `import legofn` stays cheap and works before the pipeline is imported.
    if name == "Pipeline":
        from legofn.pipeline import Pipeline

        return Pipeline
    raise AttributeError(name)
