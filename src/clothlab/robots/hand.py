"""A five-finger hand built in code, after the kinematics of the Schunk SIH hand of seed
``004_4cf5b7ae640a24f4.txt`` (Fig. 2.3: five actuated degrees of freedom).

No model of the SIH hand is available offline (``example-robot-data`` ships an Allegro hand:
four fingers, sixteen actuated joints, which is neither the seed's morphology nor its number of
controls), so clothlab builds one with ``mujoco.MjSpec``, sized like a human hand:

- a palm (9 × 8 × 2.6 cm) on the flange, its face normal to the approach axis (the TCP z axis);
- four fingers on one long edge of the palm and a thumb on the other, each a proximal and a
  distal capsule hanging along the approach axis (a claw: the hand grasps from above with the
  fingers closing towards the thumb along the TCP's y axis, the closing axis of the parallel
  jaw it replaces);
- five actuators, as the SIH hand's: thumb opposition (a hinge about x tilting the thumb
  towards the index or the little finger), thumb flexion, index flexion, middle flexion,
  ring + little flexion (one actuator pulls both).
  Each flexion actuator is a position servo on a fixed tendon (proximal + distal joint angle):
  the finger is underactuated, its distal link held straight by a spring until the proximal
  link meets the object, then wrapping around it, as in tendon-driven hands. The servo's force
  is limited, so a closed hand squeezes with a bounded force instead of crushing through.

Command convention: each actuator's target spans its range; :data:`OPEN_TARGETS` and
:data:`CLOSED_TARGETS` are the ends a normalized command of +1 / -1 maps to (the jaw's
convention: -1 closed).
"""

from __future__ import annotations

import numpy as np

#: Finger names, thumb first; the four fingers from the index to the little finger.
FINGERS = ("thumb", "index", "middle", "ring", "little")
#: The five actuators, in command order.
ACTUATORS = ("thumb_opposition", "thumb_flex", "index_flex", "middle_flex", "ring_little_flex")
#: Palm half extents [m] and its centre's distance from the flange along the approach [m].
PALM_HALF = (0.045, 0.04, 0.013)
PALM_DEPTH = 0.013
#: Finger root positions in the hand frame (x across the palm, y along it) [m].
FINGER_ROOTS = {
    "thumb": (-0.038, 0.0),
    "index": (0.038, 0.027),
    "middle": (0.038, 0.009),
    "ring": (0.038, -0.009),
    "little": (0.038, -0.027),
}
#: Link lengths [m] (proximal, distal) and capsule radius [m].
PROXIMAL, DISTAL, FINGER_RADIUS = 0.04, 0.03, 0.008
THUMB_PROXIMAL = 0.035
#: Proximal flexion range [rad] (negative spreads the finger outwards) and distal range [rad].
PROXIMAL_RANGE = (-0.35, 1.4)
DISTAL_RANGE = (0.0, 1.3)
#: Thumb opposition range [rad] (about x: the thumb tilts along the row of fingers; +: towards
#: the little finger).
OPPOSITION_RANGE = (-0.5, 0.5)
#: Targets of a command of +1 (open) and -1 (closed) per actuator [rad].
OPEN_TARGETS = np.array([0.0, -0.35, -0.35, -0.35, -0.35])
CLOSED_TARGETS = np.array([0.5, 2.2, 2.2, 2.2, 2.2])
#: Servo gains: flexion tendons [N m/rad], opposition [N m/rad], and the largest torque of a
#: finger's servo [N m] (a 7 cm finger: about 3 N at the fingertip; a hard squeeze makes a
#: small convex object squirt out of the grasp).
FLEX_STIFFNESS, OPPOSITION_STIFFNESS, MAX_TORQUE = 2.0, 2.0, 0.2
#: Damping of the flexion servos [N m s/rad]: a free finger closes at up to about 2.5 rad/s
#: (the hand closes in about a second, as a tendon-driven hand does).
FLEX_DAMPING = 0.08
#: The thumb's flexion servo is this much stronger than a finger's: it opposes four fingers
#: (the human thumb's flexors likewise outweigh one finger's).
THUMB_STRENGTH = 3.0
#: Spring holding the distal link straight until the proximal link is blocked [N m/rad].
DISTAL_SPRING = 0.15
#: Reflected inertia of each finger joint [kg m^2] (keeps the servos stable at 4 ms steps).
FINGER_ARMATURE = 2e-4
#: Distance of the TCP from the flange along the approach axis [m]: between the fingertips
#: of the open hand.
TCP_DEPTH = 0.085
FINGER_FRICTION = 1.2


def _flex_axis(finger: str) -> list[float]:
    """Hinge axis of a finger's flexion: the tip swings towards the palm's centre line."""
    return [0.0, 1.0, 0.0] if finger == "thumb" else [0.0, -1.0, 0.0]


def add_five_finger_hand(world, flange: str, name: str = "hand5") -> None:
    """Adds the hand to body ``flange`` of the (uncompiled) spec ``world``.

    The hand frame is the flange frame turned by 90 degrees about z (z: approach axis; the
    fingers close along the flange's y axis, the Panda jaw's closing axis). Bodies get gravity
    compensation
    (as the robots layer's servoed links), geoms collide as robot geoms with the world, and
    contacts between the hand's own bodies are excluded.

    Args:
        world: ``mujoco.MjSpec`` of the scene (after the robots layer added its servos).
        flange: Name of the body the hand is mounted on.
        name: Prefix of the hand's element names.

    Elements (``name`` = "hand5"): servos ``hand5_<actuator>_servo`` (:data:`ACTUATORS`),
    fingertip sites ``hand5_<finger>_tip`` (:data:`FINGERS`), joints and tendons prefixed
    ``hand5_``. The TCP (between the open hand's fingertips) is :data:`TCP_DEPTH` along the
    approach from the flange; the caller places its TCP site there.
    """
    import mujoco

    from clothlab.robots.scene import ROBOT_GROUP, WORLD_GROUP

    collide = {"contype": ROBOT_GROUP, "conaffinity": ROBOT_GROUP | WORLD_GROUP}
    base = world.body(flange)
    # The hand frame is the flange frame turned a quarter turn about the approach axis: the
    # fingers close along the flange's y axis, as the Panda's jaw does.
    turn = [np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)]
    palm = base.add_body(name=f"{name}_palm", pos=[0.0, 0.0, PALM_DEPTH], quat=turn, gravcomp=1.0)
    palm.add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=list(PALM_HALF),
        mass=0.35,
        rgba=[0.25, 0.25, 0.28, 1.0],
        **collide,
    )
    bodies = [f"{name}_palm"]
    tendons: dict[str, list[str]] = {}
    for finger in FINGERS:
        x, y = FINGER_ROOTS[finger]
        parent = palm
        proximal_length = THUMB_PROXIMAL if finger == "thumb" else PROXIMAL
        if finger == "thumb":
            root = palm.add_body(name=f"{name}_thumb_base", pos=[x, y, PALM_HALF[2]], gravcomp=1.0)
            root.add_joint(
                name=f"{name}_thumb_opposition",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=[1.0, 0.0, 0.0],
                range=list(OPPOSITION_RANGE),
                armature=FINGER_ARMATURE,
                damping=0.02,
            )
            root.add_geom(
                type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.009, 0, 0], mass=0.02, **collide
            )
            bodies.append(f"{name}_thumb_base")
            parent, origin = root, [0.0, 0.0, 0.0]
        else:
            origin = [x, y, PALM_HALF[2]]
        links = []
        for link, length, limits in (
            ("proximal", proximal_length, PROXIMAL_RANGE),
            ("distal", DISTAL, DISTAL_RANGE),
        ):
            body = parent.add_body(name=f"{name}_{finger}_{link}", pos=origin, gravcomp=1.0)
            joint = f"{name}_{finger}_{link}_joint"
            body.add_joint(
                name=joint,
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=_flex_axis(finger),
                range=list(limits),
                armature=FINGER_ARMATURE,
                damping=0.02,
                stiffness=DISTAL_SPRING if link == "distal" else 0.0,
            )
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0.0, 0.0, 0.0, 0.0, 0.0, length],
                size=[FINGER_RADIUS, 0, 0],
                mass=0.02,
                friction=[FINGER_FRICTION, 0.005, 0.0001],
                condim=4,
                rgba=[0.35, 0.35, 0.4, 1.0],
                **collide,
            )
            bodies.append(f"{name}_{finger}_{link}")
            links.append(joint)
            parent, origin = body, [0.0, 0.0, length]
        parent.add_site(name=f"{name}_{finger}_tip", pos=[0.0, 0.0, DISTAL])
        group = "ring_little" if finger in ("ring", "little") else finger
        tendons.setdefault(group, []).extend(links)
    opposition = world.add_actuator(
        name=f"{name}_thumb_opposition_servo",
        target=f"{name}_thumb_opposition",
        trntype=mujoco.mjtTrn.mjTRN_JOINT,
    )
    opposition.set_to_position(kp=OPPOSITION_STIFFNESS, kv=0.1)
    for group in ("thumb", "index", "middle", "ring_little"):
        tendon = world.add_tendon(name=f"{name}_{group}_tendon")
        links = tendons[group]
        # One actuator pulls the ring and little fingers: their tendon averages both.
        weight = 1.0 / (len(links) // 2)
        for joint in links:
            tendon.wrap_joint(joint, weight)
        servo = world.add_actuator(
            name=f"{name}_{group}_flex_servo",
            target=tendon.name,
            trntype=mujoco.mjtTrn.mjTRN_TENDON,
        )
        strength = THUMB_STRENGTH if group == "thumb" else 1.0
        servo.set_to_position(kp=FLEX_STIFFNESS * strength, kv=FLEX_DAMPING * strength)
        servo.forcelimited = True
        servo.forcerange = [-MAX_TORQUE * strength, MAX_TORQUE * strength]
    for i, first in enumerate(bodies):
        for second in bodies[i + 1 :]:
            world.add_exclude(bodyname1=first, bodyname2=second)
    del mujoco


__all__ = ["ACTUATORS", "CLOSED_TARGETS", "FINGERS", "OPEN_TARGETS", "add_five_finger_hand"]
