"""Two UR5 arms 90 cm apart (seed 003's rig) lift a towel by two corners and stretch it until
the cloth pulls with 2 N (the ICRA 2024 unfolding protocol's "stretch until tension > 2 N").

Writes ``dual_ur5_lift.gif`` (side and top camera).

python examples/dual_ur5_lift.py
"""

import numpy as np

from clothlab.cloth import make_cloth
from clothlab.primitives.trajectory import minimum_jerk
from clothlab.robots.coupling import ArmClothScene
from clothlab.robots.primitives import ArmController, grasp_rotation, stretch_until
from clothlab.robots.render import SceneRecorder


def main() -> None:
    scene = ArmClothScene("dual_ur5", make_cloth("towel-0.5x0.7"))
    scene.sim.step(10)
    recorder = SceneRecorder(scene, cameras=("side", "top"), size=(240, 180), every=3)
    controller = ArmController(scene, on_frame=recorder)
    down = grasp_rotation(np.zeros(3), np.array([0.0, 1.0, 0.0]))
    corners = scene.sim.mesh.corner_indices
    for arm, corner in (("left", corners[0]), ("right", corners[1])):
        above = scene.sim.positions[:, corner] + [0.0, 0.0, 0.15]
        controller.move_to(arm, above, down, 1.0)
        controller.guarded_descent(arm, down)
        print(f"{arm} arm grasped {scene.close(arm)[0]} particle(s)")
    # Lift to 0.45 m with the grippers 10 cm closer than the towel is wide: it hangs slack.
    tcp = scene.tcp_positions()
    lifted = tcp.copy()
    lifted[..., 2] = 0.45
    lifted[:, 0, 0] += 0.05
    lifted[:, 1, 0] -= 0.05
    lifted[..., 1] += 0.1
    for waypoint in minimum_jerk(tcp, lifted, 90):
        for index, arm in enumerate(scene.arm_names):
            targets, _ = controller.solve(arm, waypoint[:, index], down)
            scene.set_joint_targets(targets)
        controller.step(1)
    controller.step(30)
    weight = -scene.wrist_forces()[0, :, 2].sum()
    print(f"both wrists carry {weight:.2f} N (part of the towel still lies on the table)")
    print(f"failed IK steps: {controller.ik_failures}")
    tension, reached = stretch_until(controller, ("left", "right"), down, tension=2.0)
    distance = np.linalg.norm(np.diff(scene.tcp_positions()[0], axis=0))
    print(
        f"tension {tension[0]:.2f} N reached: {bool(reached[0])}; grippers {distance:.3f} m apart"
    )
    recorder.save_gif("dual_ur5_lift.gif")
    print("wrote dual_ur5_lift.gif")


if __name__ == "__main__":
    main()
