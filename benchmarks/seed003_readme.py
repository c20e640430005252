"""README table of seed 003's parts: the towel-corner keypoint detector on held-out images.

Rendered by ``benchmarks/readme_tables.py`` from ``benchmarks/results/keypoints_<D>.json``
(``clothlab bench keypoints --detector D --json ...``).
"""

from __future__ import annotations

from collections.abc import Callable

DETECTOR_NAMES = {
    "net": "keypoint network (shipped, RGB only)",
    "mask-polygon": "mask polygon (engineered, ideal cloth mask)",
    "random": "random",
}


def keypoints(load: Callable[[str], dict], revision: Callable[..., str]) -> str:
    """PCK and AP of each detector per kind of state."""
    lines = [
        "| detector | state | images | visible corners | PCK@4 px | PCK@10 px | PCK@20 px "
        "| AP@10 px |",
        "|---|---|---|---|---|---|---|---|",
    ]
    results = [load(f"keypoints_{name}") for name in DETECTOR_NAMES]
    for name, result in zip(DETECTOR_NAMES.values(), results, strict=True):
        for kind, scores in [*result["kinds"].items(), ("all", result)]:
            lines.append(
                f"| {name} | {kind} | {scores['images']} | {scores['visible_corners']} | "
                + " | ".join(f"{100 * scores[f'pck{r}']:.1f} %" for r in (4, 10, 20))
                + f" | {scores['ap10']:.3f} |"
            )
    lines += ["", f"Measured at commit {revision(*results)}."]
    return "\n".join(lines)
