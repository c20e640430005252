"""Demonstrations and datasets: scripted demonstrators, an episode recorder, a loader."""

from clothlab.data.dataset import FORMAT_VERSION, Dataset, DatasetWriter

__all__ = ["FORMAT_VERSION", "Dataset", "DatasetWriter"]
