"""The URDF corpus tests/urdf_corpus.rs holds armsweep's URDF reader to: every
arm of the `example-robot-data` package (PyPI) that is a serial chain, or
whose chain a tip link picks, copied into tests/data/urdf_corpus/NAME.urdf,
with Pinocchio's M(q), bias C(q, qd) qd + g(q) and g(q) of that chain at
three seeded states in tests/data/urdf_corpus.json.

    bash benches/pinocchio/corpus.sh        # writes both, and the LICENSE note

The chain is reduced as armsweep reduces it (docs/model.md, "URDF arms"):
- the revolute and continuous joints on the path from the root link to the
  tip link are the chain's joints, in order;
- without a tip link (a serial chain), the tip is the leaf whose path holds
  every revolute and continuous joint;
- every other joint (fixed, prismatic, floating, and any joint off the
  chain) is locked at 0 (pin.neutral) with pin.buildReducedModel, which
  merges the locked links' inertia into their parents';
- gravity is -9.81 m/s^2 along the root link's z (Pinocchio's default for a
  fixed base);
- mimic joints are independent joints (buildModelFromUrdf's mimic=False).

The states: q uniform within each joint's <limit>, clipped to [-pi, pi]
([-pi, pi] for a continuous joint or one without limits), qd uniform in
[-2, 2] rad/s, seeded by the arm's name. q is stored as joint angles; a
continuous joint's Pinocchio configuration is (cos q, sin q).

Files above STRIP_ABOVE bytes are copied without their <visual> and
<collision> elements (the dynamics read neither); the script checks that
nothing else changed. Every URDF file of the package is either an arm below
or excluded with a reason, so a new package version with new files stops
this script until someone decides.
"""
import json
import math
import os
import re
import sys
import zlib
import xml.etree.ElementTree as ET
from importlib.metadata import distribution, version

import numpy as np
import pinocchio as pin

PACKAGE = "example-robot-data"
ROBOTS_DIR = "cmeel.prefix/share/example-robot-data/robots"
STRIP_ABOVE = 100_000
STATES = 3

# (path in the package's robots folder, tip link or None for a serial chain,
#  licence as the package states it: its package.xml and the folder's README)
ARMS = [
    ("asr_twodof_description/urdf/TwoDofs.urdf", None, "BSD-3-Clause (asr_twodof_description/LICENSE, below)"),
    ("borinot_description/urdf/borinot_flying_arm_2.urdf", None, "BSD-2-Clause"),
    ("double_pendulum_description/urdf/double_pendulum.urdf", None, "BSD"),
    ("double_pendulum_description/urdf/double_pendulum_continuous.urdf", None, "BSD"),
    ("double_pendulum_description/urdf/double_pendulum_simple.urdf", None, "BSD"),
    ("finger_edu_description/robots/finger_edu.urdf", None, "BSD-3-Clause"),
    ("hextilt_description/urdf/hextilt_flying_arm_5.urdf", None, "BSD-2-Clause"),
    ("kinova_description/robots/kinova.urdf", None, "BSD"),
    ("panda_description/urdf/panda.urdf", None, "Apache-2.0"),
    ("panda_description/urdf/panda_collision.urdf", None, "Apache-2.0"),
    ("so_arm_description/urdf/so100.urdf", None, "Apache-2.0"),
    ("so_arm_description/urdf/so101.urdf", None, "Apache-2.0"),
    ("talos_data/robots/talos_left_arm.urdf", None, "Apache-2.0"),
    ("ur_description/urdf/ur3_robot.urdf", None, "BSD"),
    ("ur_description/urdf/ur3_joint_limited_robot.urdf", None, "BSD"),
    ("ur_description/urdf/ur3_gripper.urdf", None, "BSD"),
    ("ur_description/urdf/ur5_robot.urdf", None, "BSD"),
    ("ur_description/urdf/ur5_joint_limited_robot.urdf", None, "BSD"),
    ("ur_description/urdf/ur5_gripper.urdf", None, "BSD"),
    ("ur_description/urdf/ur10_robot.urdf", None, "BSD"),
    ("ur_description/urdf/ur10_joint_limited_robot.urdf", None, "BSD"),
    ("xarm_description/urdf/xarm7.urdf", None, "BSD-3-Clause"),
    ("z1_description/urdf/z1.urdf", None, "MPL-2.0"),
    # Arms of larger robots: the tip link picks the chain (the left arm of a
    # two-armed robot; its torso joints are on the chain where the file has them).
    ("anymal_b_simple_description/robots/anymal-kinova.urdf", "j2s6s200_end_effector", "BSD-3-Clause"),
    ("b1_description/urdf/b1-z1.urdf", "gripperStator", "MPL-2.0"),
    ("baxter_description/urdf/baxter.urdf", "left_gripper", "BSD (baxter_description/LICENSE, below)"),
    ("centauro_description/urdf/centauro.urdf", "arm1_8", "Apache-2.0"),
    ("g1_description/urdf/g1_29dof_rev_1_0.urdf", "left_rubber_hand", "BSD-3-Clause"),
    ("g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf", "left_hand_palm_link", "BSD-3-Clause"),
    ("human_description/robots/human.urdf", "left_hand", "BSD-2-Clause"),
    ("icub_description/robots/icub.urdf", "l_hand", "CC-BY-SA-4.0"),
    ("icub_description/robots/icub_reduced.urdf", "l_hand", "CC-BY-SA-4.0"),
    ("pr2_description/urdf/pr2.urdf", "l_gripper_tool_frame", "BSD"),
    ("romeo_description/urdf/romeo.urdf", "l_gripper", "BSD"),
    ("romeo_description/urdf/romeo_small.urdf", "l_gripper", "BSD"),
    ("romeo_description/urdf/romeo_laas_small.urdf", "l_wrist", "BSD"),
    ("simple_humanoid_description/urdf/simple_humanoid.urdf", "l_wrist", "BSD-2-Clause"),
    ("simple_humanoid_description/urdf/simple_humanoid_classical.urdf", "l_wrist", "BSD-2-Clause"),
    ("talos_data/robots/talos_full_v2.urdf", "gripper_left_base_link", "Apache-2.0"),
    ("talos_data/robots/talos_full_v2_box.urdf", "gripper_left_base_link", "Apache-2.0"),
    ("talos_data/robots/talos_reduced.urdf", "gripper_left_base_link", "Apache-2.0"),
    ("talos_data/robots/talos_reduced_box.urdf", "gripper_left_base_link", "Apache-2.0"),
    ("talos_data/robots/talos_reduced_corrected.urdf", "gripper_left_base_link", "Apache-2.0"),
    ("tiago_description/robots/tiago.urdf", "arm_tool_link", "Apache-2.0"),
    ("tiago_description/robots/tiago_no_hand.urdf", "arm_tool_link", "Apache-2.0"),
    ("tiago_description/robots/tiago_dual.urdf", "arm_left_tool_link", "Apache-2.0"),
    ("tiago_pro_description/robots/tiago_pro.urdf", "arm_left_tool_link", "Apache-2.0"),
]

LEGS = "a legged robot without an arm"
EXCLUDED = [
    ("a1_description/urdf/a1.urdf", LEGS),
    ("alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf", "the lower body of a humanoid: legs, no arm"),
    ("alex_description/urdf/alex_nub_hands.urdf", "licensed CC-BY-NC-ND-4.0 (non-commercial, no derivatives): not copied into an MIT/Apache-2.0 repository"),
    ("alex_description/urdf/alex_psyonic_hands.urdf", "licensed CC-BY-NC-ND-4.0 (non-commercial, no derivatives): not copied into an MIT/Apache-2.0 repository"),
    ("alex_description/urdf/alex_sake_hands.urdf", "licensed CC-BY-NC-ND-4.0 (non-commercial, no derivatives): not copied into an MIT/Apache-2.0 repository"),
    ("allegro_hand_description/urdf/allegro_left_hand.urdf", "a hand: four-joint fingers, no arm"),
    ("allegro_hand_description/urdf/allegro_right_hand.urdf", "a hand: four-joint fingers, no arm"),
    ("anymal_b_simple_description/robots/anymal.urdf", LEGS),
    ("anymal_c_simple_description/urdf/anymal.urdf", LEGS),
    ("b1_description/urdf/b1.urdf", LEGS),
    ("bolt_description/robots/bolt.urdf", LEGS),
    ("go1_description/urdf/go1.urdf", LEGS),
    ("go2_description/urdf/go2.urdf", LEGS),
    ("hector_description/robots/quadrotor_base.urdf", "a quadrotor: no joint"),
    ("hyq_description/robots/hyq_no_sensors.urdf", LEGS),
    ("iris_description/robots/iris.urdf", "a quadrotor: its four revolute joints are the rotors"),
    ("iris_description/robots/iris_simple.urdf", "a quadrotor: no moving joint"),
    ("laikago_description/urdf/laikago.urdf", LEGS),
    ("quadruped_description/urdf/quadruped.urdf", LEGS),
    ("solo_description/robots/solo.urdf", LEGS),
    ("solo_description/robots/solo12.urdf", LEGS),
    ("ur_description/urdf/ur3.urdf", "an empty <robot> (no link)"),
]

MOVING = ("revolute", "continuous")


def name_of(path):
    return os.path.splitext(os.path.basename(path))[0]


def strip_visuals(text):
    """`text` without its <visual> and <collision> elements, and the lines
    they leave empty."""
    for tag in ("visual", "collision"):
        text = re.sub(
            rf"[ \t]*<{tag}\b(?:[^>]*/>|.*?</{tag}\s*>)[ \t]*\n?", "", text, flags=re.S
        )
    return text


def without_visuals(element):
    """A comparable form of an XML tree, <visual> and <collision> left out."""
    kids = [without_visuals(c) for c in element if c.tag not in ("visual", "collision")]
    return (element.tag, sorted(element.attrib.items()), (element.text or "").strip(), kids)


class Tree:
    """The URDF's links and joints, as armsweep reads them."""

    def __init__(self, text):
        root = ET.fromstring(text)
        self.links = [l.get("name") for l in root.findall("link")]
        self.joints = {}
        self.parent = {}
        self.children = {l: [] for l in self.links}
        for j in root.findall("joint"):
            if j.get("type") is None:
                continue
            name = j.get("name")
            p, c = j.find("parent").get("link"), j.find("child").get("link")
            self.joints[name] = (j.get("type"), p, c, j.find("limit"))
            self.parent[c] = name
            self.children[p].append(name)

    def path_to(self, link):
        path = []
        while link in self.parent:
            j = self.parent[link]
            path.append(j)
            link = self.joints[j][1]
        return path[::-1]

    def moving(self, joints):
        return [j for j in joints if self.joints[j][0] in MOVING]

    def chain(self, tip):
        """The chain's joints and the link armsweep's tool point is at."""
        if tip is not None:
            return self.moving(self.path_to(tip)), tip
        every = self.moving(list(self.joints))
        for leaf in self.links:
            if not self.children[leaf] and len(self.moving(self.path_to(leaf))) == len(every):
                chain = self.moving(self.path_to(leaf))
                return chain, self.fixed_end(self.joints[chain[-1]][2])
        raise SystemExit("not a serial chain: give a tip link")

    def fixed_end(self, link):
        """The link single fixed joints lead to from `link`."""
        while True:
            fixed = [j for j in self.children[link] if self.joints[j][0] == "fixed"]
            if len(fixed) != 1:
                return link
            link = self.joints[fixed[0]][2]

    def range(self, joint):
        kind, _, _, limit = self.joints[joint]
        if kind == "revolute" and limit is not None:
            lo, hi = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
            lo, hi = max(lo, -math.pi), min(hi, math.pi)
            if lo < hi:
                return lo, hi
        return -math.pi, math.pi


def reference(path, tree, chain, seed):
    full = pin.buildModelFromUrdf(path)
    lock = [i for i in range(1, full.njoints) if full.names[i] not in chain]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    joints = [model.names[i] for i in range(1, model.njoints)]
    assert joints == chain, f"{path}: Pinocchio's chain {joints} is not {chain}"
    assert model.nv == len(chain)
    data = model.createData()
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(STATES):
        q = np.array([rng.uniform(*tree.range(j)) for j in chain])
        qd = rng.uniform(-2.0, 2.0, model.nv)
        config = np.zeros(model.nq)
        for i in range(1, model.njoints):
            jm, angle = model.joints[i], q[i - 1]
            if jm.nq == 1:
                config[jm.idx_q] = angle
            elif jm.nq == 2:  # continuous: (cos, sin)
                config[jm.idx_q : jm.idx_q + 2] = [math.cos(angle), math.sin(angle)]
            else:
                raise SystemExit(f"{path}: joint {model.names[i]} has nq = {jm.nq}")
        m = pin.crba(model, data, config)
        m = np.triu(m) + np.triu(m, 1).T
        bias = pin.rnea(model, data, config, qd, np.zeros(model.nv))
        g = pin.computeGeneralizedGravity(model, data, config)
        states.append({
            "q": q.tolist(),
            "qd": qd.tolist(),
            "mass": m.flatten().tolist(),
            "bias": bias.tolist(),
            "gravity": g.tolist(),
        })
    return states


def dump(value, indent=0):
    """JSON with one line per key and each list of numbers on one line."""
    pad = " " * indent
    if isinstance(value, dict):
        items = [f'{pad} {json.dumps(k)}: {dump(v, indent + 1).lstrip()}' for k, v in value.items()]
        return pad + "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and value and isinstance(value[0], (dict, list)):
        return pad + "[\n" + ",\n".join(dump(v, indent + 1) for v in value) + "\n" + pad + "]"
    return pad + json.dumps(value)


def main(root):
    dist = distribution(PACKAGE)
    robots = str(dist.locate_file(ROBOTS_DIR))
    every = sorted(
        os.path.relpath(os.path.join(d, f), robots)
        for d, _, files in os.walk(robots)
        for f in files
        if f.endswith(".urdf")
    )
    listed = [p for p, _, _ in ARMS] + [p for p, _ in EXCLUDED]
    unknown = sorted(set(every) - set(listed))
    gone = sorted(set(listed) - set(every))
    if unknown or gone:
        raise SystemExit(f"new files to sort into ARMS or EXCLUDED: {unknown}; listed but gone: {gone}")
    names = [name_of(p) for p, _, _ in ARMS]
    assert len(set(names)) == len(names), "two arms would share a name"

    out_dir = os.path.join(root, "tests/data/urdf_corpus")
    os.makedirs(out_dir, exist_ok=True)
    for f in os.listdir(out_dir):
        if f.endswith(".urdf"):
            os.remove(os.path.join(out_dir, f))
    arms = []
    for path, tip, _ in ARMS:
        name = name_of(path)
        with open(os.path.join(robots, path), encoding="utf-8") as f:
            text = f.read()
        stripped = len(text.encode()) > STRIP_ABOVE
        if stripped:
            short = strip_visuals(text)
            assert without_visuals(ET.fromstring(short)) == without_visuals(ET.fromstring(text)), path
            assert not re.search(r"<(visual|collision)[\s/>]", short), path
            text = short
        copy = os.path.join(out_dir, name + ".urdf")
        with open(copy, "w", encoding="utf-8", newline="") as f:
            f.write(text)
        tree = Tree(text)
        chain, end = tree.chain(tip)
        arms.append({
            "name": name,
            "source": path,
            "tip_link": tip,
            "chain_end": end,
            "visuals_dropped": stripped,
            "joints": chain,
            "states": reference(copy, tree, chain, zlib.crc32(name.encode())),
        })
    result = {
        "pinocchio": pin.__version__,
        PACKAGE: version(PACKAGE),
        "arms": arms,
        "excluded": [{"source": p, "reason": r} for p, r in EXCLUDED],
    }
    with open(os.path.join(root, "tests/data/urdf_corpus.json"), "w") as f:
        f.write(dump(result) + "\n")
    write_licence(root, dist, robots, out_dir)


def write_licence(root, dist, robots, out_dir):
    apache = open(os.path.join(robots, "panda_description/LICENSE")).read()
    assert apache == open(os.path.join(root, "robots/panda/LICENSE")).read()
    rows = "\n".join(
        f"  {name_of(p) + '.urdf':<36} {p}\n  {'':<36} licence: {lic}" for p, _, lic in ARMS
    )
    package_licence = open(str(dist.locate_file(
        f"example_robot_data-{dist.version}.dist-info/licenses/LICENSE"))).read()
    text = f"""The URDF files in this folder are copies of files of the PyPI package
`{PACKAGE}` {dist.version}, from its folder share/example-robot-data/robots/.
They are the URDF text only: the meshes they name are not copied (armsweep
does not read them). Files above {STRIP_ABOVE // 1000} kB were copied without their <visual>
and <collision> elements; otherwise they are unchanged
(tests/data/urdf_corpus.md says which). benches/pinocchio/corpus.sh made them.

Each file keeps the licence its robot description has in the package (the
package's package.xml and each robot folder's README.md state them):

{rows}

The MPL-2.0 files stay under the Mozilla Public License 2.0, and the
CC-BY-SA-4.0 files (the iCub models of the robotology project, as the
package's icub_description/README.md credits them) under Creative Commons
Attribution-ShareAlike 4.0; both are verbatim copies. The package's
CC-BY-NC-ND-4.0 files (alex_description) are not copied.

The Apache-2.0 text is the one in robots/panda/LICENSE (the package's
panda_description/LICENSE, identical). The package itself (its metadata
says License-Expression: BSD-3-Clause; the licence text it ships, below, is
the BSD 2-Clause licence):

--- LICENSE of {PACKAGE} {dist.version} ---
{package_licence}
--- baxter_description/LICENSE ---
{open(os.path.join(robots, "baxter_description/LICENSE")).read()}
--- asr_twodof_description/LICENSE ---
{open(os.path.join(robots, "asr_twodof_description/LICENSE")).read()}"""
    with open(os.path.join(out_dir, "LICENSE"), "w") as f:
        f.write(text)


if __name__ == "__main__":
    main(sys.argv[1])
