"""Datasets: one loader per kind of recording, picked from the path by open_dataset."""

from legofn.datasets.base import Dataset, Frame
from legofn.datasets.registry import FORMATS, LOADERS, open_dataset

__all__ = ["FORMATS", "LOADERS", "Dataset", "Frame", "open_dataset"]
