"""Pick-and-place fold datasets in the format of seed ``001_b15a5bf560fb09e7.txt``.

A dataset is a folder of ``image<N>.png`` files and a ``labels.txt`` whose lines read
``image<N>.png, pick_x, pick_y, place_x, place_y`` (no header; x is the column, y the row,
origin top-left, integer pixels; pick is the tip of the folded flap, place where that corner
lies when the cloth is unfolded). Images are 100x100 layer images, stored as 8-bit RGB with
R = G = B: 0 background, 100 one layer of cloth, 200 the folded flap. The seed's own dataset
(Victores and Jardon Huete, 2025) reads unchanged.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

IMAGE_SIZE = 100
#: Grey value of each layer level: background, one layer, folded flap.
LEVEL_GREY = (0, 100, 200)
LABELS_FILE = "labels.txt"
_NAME = re.compile(r"^image(\d+)\.png$")


@dataclass(frozen=True, eq=False)
class FoldDataset:
    """Layer images and their pick/place labels.

    Attributes:
        names: Image file names, e.g. ``"image17.png"``, length N.
        images: Layer levels (0, 1, 2), shape (N, 100, 100), uint8.
        labels: ``pick_x, pick_y, place_x, place_y`` [px], shape (N, 4), int64.
    """

    names: tuple[str, ...]
    images: np.ndarray
    labels: np.ndarray

    def __len__(self) -> int:
        return len(self.names)

    def grey(self) -> np.ndarray:
        """The images as the seed stores them (0/100/200), shape (N, 100, 100), uint8."""
        return np.asarray(LEVEL_GREY, dtype=np.uint8)[self.images]

    def subset(self, indices) -> FoldDataset:
        """The samples at ``indices``."""
        indices = np.asarray(indices, dtype=np.int64)
        return FoldDataset(
            tuple(self.names[i] for i in indices), self.images[indices], self.labels[indices]
        )


def levels_from_grey(grey: np.ndarray) -> np.ndarray:
    """Layer levels of a grey image (the seed reads ``level = green // 100``), same shape."""
    grey = np.asarray(grey)
    if grey.ndim == 3:
        grey = grey[..., 1]
    return np.clip(grey.astype(np.int64) // 100, 0, 2).astype(np.uint8)


def read_fold_dataset(folder: str | Path) -> FoldDataset:
    """Reads a dataset folder (``labels.txt`` and the images it names).

    Raises:
        FileNotFoundError: If the folder, ``labels.txt`` or a listed image is missing.
        ValueError: For a malformed line (naming the file and line number) or an image that is
            not 100x100.
    """
    import imageio.v3 as iio

    folder = Path(folder)
    labels_path = folder / LABELS_FILE
    if not labels_path.is_file():
        raise FileNotFoundError(f"no {LABELS_FILE} in {folder}")
    names, labels, images = [], [], []
    for number, line in enumerate(labels_path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        where = f"{labels_path}, line {number}"
        if len(fields) != 5 or not _NAME.match(fields[0]):
            raise ValueError(
                f"{where}: expected 'image<N>.png, pick_x, pick_y, place_x, place_y', got {line!r}"
            )
        try:
            values = [int(v) for v in fields[1:]]
        except ValueError:
            raise ValueError(f"{where}: coordinates must be integer pixels, got {line!r}") from None
        if not all(0 <= v < IMAGE_SIZE for v in values):
            raise ValueError(f"{where}: coordinates must lie in [0, {IMAGE_SIZE}), got {values}")
        path = folder / fields[0]
        if not path.is_file():
            raise FileNotFoundError(f"{where}: image {path} is missing")
        image = iio.imread(path)
        if image.shape[:2] != (IMAGE_SIZE, IMAGE_SIZE):
            raise ValueError(
                f"{path}: expected a {IMAGE_SIZE}x{IMAGE_SIZE} image, got {image.shape}"
            )
        names.append(fields[0])
        labels.append(values)
        images.append(levels_from_grey(image))
    if not names:
        raise ValueError(f"{labels_path} lists no images")
    return FoldDataset(tuple(names), np.stack(images), np.asarray(labels, dtype=np.int64))


def write_fold_dataset(folder: str | Path, dataset: FoldDataset) -> Path:
    """Writes ``dataset`` in the seed's format (RGB PNGs with R = G = B); returns the folder."""
    import imageio.v3 as iio

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    grey = dataset.grey()
    lines = []
    for name, image, label in zip(dataset.names, grey, dataset.labels, strict=True):
        if not _NAME.match(name):
            raise ValueError(f"image names must look like 'image<N>.png', got {name!r}")
        iio.imwrite(folder / name, np.repeat(image[..., None], 3, axis=2))
        lines.append(f"{name}, " + ", ".join(str(int(v)) for v in label))
    (folder / LABELS_FILE).write_text("\n".join(lines) + "\n")
    return folder
