"""Fold eight towels along their diagonal at once and measure their coverage.

python examples/diagonal_fold.py
"""

from clothlab.cloth import make_cloth
from clothlab.metrics import coverage
from clothlab.primitives import follow, lift_and_place
from clothlab.render import Camera, Renderer
from clothlab.sim import ClothSim


def main() -> None:
    sim = ClothSim(make_cloth("square-0.5"), num_envs=8, grippers=1)
    corner = sim.positions[:, sim.mesh.corner_indices[[2]]]  # (8, 1, 3)
    sim.teleport_grippers(corner)
    print("particles grasped:", sim.close_grippers()[:, 0])
    target = sim.positions[:, sim.mesh.corner_indices[[0]]]
    follow(sim, lift_and_place(corner, target, lift_height=0.1, num_frames=60))
    sim.open_grippers()
    sim.step(30)

    camera = Camera.top_down(resolution=128, extent=0.8)
    images = Renderer(camera, sim.mesh).render(sim.positions)  # rgb, depth, mask, layers
    print("coverage:", coverage(images.mask, sim.flat_areas, camera=camera).round(3))


if __name__ == "__main__":
    main()
