"""Write franka-sim's offline FR3 model (run with the sim's own Python: MuJoCo 3.2).

The MJCF is compiled by MuJoCo's URDF importer from the ``fr3.urdf`` franka-sim ships (the URDF
the controller's Pinocchio model is read from too), without its collision and visual elements
(their meshes are not shipped), with a 0.195 kg m² armature on every joint (the rotor inertia the
model franka-sim downloads has; without it the sim's own hold between clients is unstable), and
with an optional payload at the flange the robot is not told of: a body for its inertia, and its
weight as a separate force, a spatial-tendon spring to an anchor 1 km below (franka-sim cancels
the weight of every body of its MJCF, the robot only its own and its configured load's).

Usage: python make_mjcf.py OUT.xml [--payload KG] [--com X Y Z]  (the COM in the flange frame [m])
"""

import argparse
import pathlib
import re

import franka_sim
import mujoco

ARMATURE = 0.195  # kg m², each joint
ANCHOR_DEPTH = 1000.0  # m below the payload: the spring's pull is vertical to 1e-4 rad over a 10 cm move


def urdf_text() -> str:
    text = (pathlib.Path(franka_sim.__file__).parent / "models" / "fr3.urdf").read_text()
    text = re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)
    text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
    compiler = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
    return re.sub(r"(<robot[^>]*>)", r"\1" + compiler, text, count=1)


def build(payload: float, com: list[float]) -> str:
    model = mujoco.MjModel.from_xml_string(urdf_text())
    path = pathlib.Path("/tmp") / f"fr3_from_urdf_{id(model)}.xml"
    mujoco.mj_saveLastXML(str(path), model)
    spec = mujoco.MjSpec.from_file(str(path))
    path.unlink()
    for joint in spec.joints:
        joint.armature = ARMATURE
    if payload > 0:
        flange = spec.find_body("link8") or spec.find_body("link7")
        body = flange.add_body()
        body.name = "unknown_payload"
        body.pos = com
        body.mass = payload
        body.inertia = [1e-4 * payload] * 3
        body.explicitinertial = True
        site = body.add_site()
        site.name = "payload_site"
        anchor = spec.worldbody.add_site()
        anchor.name = "payload_anchor"
        anchor.pos = [0.0, 0.0, -ANCHOR_DEPTH]
        tendon = spec.add_tendon()
        tendon.name = "payload_weight"
        tendon.wrap_site("payload_site")
        tendon.wrap_site("payload_anchor")
        tendon.stiffness = payload * 9.81 / ANCHOR_DEPTH  # k L = m g at L = the depth; 1e-2 N per m of travel
        tendon.springlength = [0.0, 0.0]
    spec.compile()
    return spec.to_xml()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--payload", type=float, default=0.0)
    parser.add_argument("--com", type=float, nargs=3, default=[0.0, 0.0, 0.0])
    args = parser.parse_args()
    pathlib.Path(args.out).write_text(build(args.payload, args.com))


if __name__ == "__main__":
    main()
