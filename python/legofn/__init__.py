"""LeGO-LOAM-FN: LiDAR SLAM for orchards (LeGO-LOAM + Faster_GICP/NDT loop closure)."""

from legofn.errors import InputError, LegofnError

__version__ = "0.1.0"

__all__ = ["InputError", "LegofnError", "__version__"]


def __getattr__(name):
    # Lazy so that `import legofn` stays cheap and works before the pipeline is imported.
    if name == "Pipeline":
        from legofn.pipeline import Pipeline

        return Pipeline
    raise AttributeError(name)
