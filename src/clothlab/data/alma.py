"""The fold datasets of seed ``001_b15a5bf560fb09e7.txt`` (the ALMA format: ``image<N>.png``
and ``labels.txt``), re-exported where the data tools live. The implementation is in
:mod:`clothlab.perception.fold_dataset` (tasks below this layer read it too)."""

from clothlab.perception.fold_dataset import (
    IMAGE_SIZE,
    LABELS_FILE,
    LEVEL_GREY,
    FoldDataset,
    levels_from_grey,
    read_fold_dataset,
    write_fold_dataset,
)
from clothlab.perception.fold_images import synthetic_fold, synthetic_folds

__all__ = [
    "IMAGE_SIZE",
    "LABELS_FILE",
    "LEVEL_GREY",
    "FoldDataset",
    "levels_from_grey",
    "read_fold_dataset",
    "synthetic_fold",
    "synthetic_folds",
    "write_fold_dataset",
]
