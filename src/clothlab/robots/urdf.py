"""Robot descriptions from the ``example-robot-data`` pip package, turned into MuJoCo specs.

Why by hand: MuJoCo reads URDF but not ROS ``package://`` paths, Collada (``.dae``) meshes or
the Gazebo/transmission blocks, and it keeps every joint of a description (TIAGo++'s hands
alone have 88). This module rewrites the description in memory: meshes by absolute path,
Collada collision meshes converted once into STL in the user cache (trimesh), visual elements
dropped (the collision geometry is what clothlab draws and collides), and joints a robot
does not drive frozen as fixed joints. Nothing is downloaded.
"""

from __future__ import annotations

import hashlib
import xml.etree.ElementTree as ET
from collections.abc import Collection
from pathlib import Path

from clothlab.serialization import cache_root

PACKAGE_PREFIX = "package://example-robot-data/robots"
#: Geometry that only simulators of another kind read.
FOREIGN_ELEMENTS = ("gazebo", "transmission")


def robots_folder() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data`` package.

    Raises:
        ImportError: If the package is not installed (``pip install 'clothlab[robots]'``).
    """
    import sysconfig

    for key in ("purelib", "platlib"):
        folder = Path(sysconfig.get_paths()[key]) / "cmeel.prefix/share/example-robot-data/robots"
        if folder.is_dir():
            return folder
    raise ImportError(
        "the robot models need the example-robot-data package: pip install 'clothlab[robots]'"
    )


def converted_mesh(source: Path) -> Path:
    """An STL copy of a Collada mesh, made once in ``<cache>/robots/meshes`` (trimesh)."""
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:12]
    target = cache_root() / "robots" / "meshes" / f"{source.stem}-{digest}.stl"
    if not target.exists():
        import trimesh

        mesh = trimesh.load(source, force="mesh")
        if mesh.is_empty:
            raise ValueError(f"the Collada mesh {source} holds no triangles")
        target.parent.mkdir(parents=True, exist_ok=True)
        temporary = target.with_suffix(".tmp.stl")
        mesh.export(temporary)
        temporary.replace(target)
    return target


def urdf_text(
    relative_path: str,
    keep_joints: Collection[str] | None = None,
    drop_links: Collection[str] = (),
) -> str:
    """The URDF at ``relative_path`` (inside the robots folder), ready for MuJoCo.

    Args:
        relative_path: e.g. ``"ur_description/urdf/ur5_robot.urdf"``.
        keep_joints: Movable joints to keep; every other movable joint becomes fixed (at its
            zero position). ``None`` keeps all.
        drop_links: Links removed with everything mounted below them (a hand replaced by
            another gripper).

    Raises:
        FileNotFoundError: If the description is not in the package.
    """
    folder = robots_folder()
    path = folder / relative_path
    if not path.is_file():
        raise FileNotFoundError(f"no robot description {relative_path!r} in {folder}")
    root = ET.parse(path).getroot()
    for tag in FOREIGN_ELEMENTS:
        for element in root.findall(tag):
            root.remove(element)
    _drop_subtrees(root, set(drop_links), relative_path)
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        resolved = Path(filename.replace(PACKAGE_PREFIX, str(folder)))
        if resolved.suffix.lower() == ".dae":
            resolved = converted_mesh(resolved)
        mesh.set("filename", str(resolved))
    for inertia in root.iter("inertia"):
        _repair_inertia(inertia)
    if keep_joints is not None:
        movable = {j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"}
        missing = set(keep_joints) - movable
        if missing:
            raise ValueError(f"{relative_path} has no movable joints {sorted(missing)}")
        for joint in root.findall("joint"):
            if joint.get("type") != "fixed" and joint.get("name") not in keep_joints:
                joint.set("type", "fixed")
                for child in ("limit", "axis", "dynamics", "mimic", "safety_controller"):
                    for element in joint.findall(child):
                        joint.remove(element)
    compiler = ET.SubElement(ET.SubElement(root, "mujoco"), "compiler")
    compiler.set("fusestatic", "false")
    compiler.set("strippath", "false")
    compiler.set("discardvisual", "true")
    return ET.tostring(root, encoding="unicode")


def _drop_subtrees(root: ET.Element, drop: set[str], relative_path: str) -> None:
    """Removes the links in ``drop``, every link below them and the joints leading there."""
    links = {link.get("name") for link in root.findall("link")}
    if drop - links:
        raise ValueError(f"{relative_path} has no links {sorted(drop - links)}")
    children: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        children.setdefault(joint.find("parent").get("link"), []).append(
            joint.find("child").get("link")
        )
    removed, stack = set(), list(drop)
    while stack:
        link = stack.pop()
        if link not in removed:
            removed.add(link)
            stack.extend(children.get(link, []))
    for link in root.findall("link"):
        if link.get("name") in removed:
            root.remove(link)
    for joint in root.findall("joint"):
        if joint.find("child").get("link") in removed:
            root.remove(joint)


def _repair_inertia(inertia: ET.Element) -> None:
    """Replaces an inertia tensor that is not positive definite (TIAGo's antenna links carry
    off-diagonal terms larger than the diagonal ones) by the diagonal of its magnitudes;
    MuJoCo refuses to compile such a body otherwise."""
    import numpy as np

    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    xx, xy, xz, yy, yz, zz = (float(inertia.get(name, 0.0)) for name in names)
    tensor = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    if np.all(np.linalg.eigvalsh(tensor) > 0.0):
        return
    diagonal = np.maximum(np.abs([xx, yy, zz]), 1e-9)
    for name, value in zip(
        names, (diagonal[0], 0.0, 0.0, diagonal[1], 0.0, diagonal[2]), strict=True
    ):
        inertia.set(name, repr(float(value)))


def load_urdf(
    relative_path: str,
    keep_joints: Collection[str] | None = None,
    drop_links: Collection[str] = (),
):
    """A :class:`mujoco.MjSpec` of a robot description (see :func:`urdf_text`)."""
    import mujoco

    return mujoco.MjSpec.from_string(urdf_text(relative_path, keep_joints, drop_links))
