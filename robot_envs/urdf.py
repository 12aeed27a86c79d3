"""URDF reading, validation and the few edits robot_envs makes (fixed joints, inertials, payload).

Edited URDFs are written to a per-user cache folder under a name derived from their content, so the
same edit is written once and every process (PyBullet and Pinocchio alike) reads the same file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

MOVABLE_TYPES = ("revolute", "continuous", "prismatic")
REJECTED_TYPES = ("floating", "planar")


class URDFError(ValueError):
    """A URDF that robot_envs cannot use as a fixed-base serial arm."""


@dataclass(frozen=True)
class LinkInertial:
    """Inertial parameters of one link: mass m (kg), centre of mass c in the link frame (m), and the
    inertia I_c about the centre of mass in axes parallel to the link frame (kg·m², 3×3)."""

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[tuple[float, float, float], ...]

    @staticmethod
    def from_principal(mass: float, com, principal_rotation: np.ndarray, principal_moments) -> "LinkInertial":
        """From principal moments and the rotation R of the principal axes: I_c = R diag(I) Rᵀ."""
        r = np.asarray(principal_rotation, dtype=float)
        inertia = r @ np.diag(principal_moments) @ r.T
        return LinkInertial(float(mass), tuple(float(x) for x in com), tuple(tuple(float(x) for x in row) for row in inertia))


def parse(path: str | os.PathLike) -> ET.ElementTree:
    """Parse a URDF file; raise FileNotFoundError or URDFError with the path in the message."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found: '{path}'")
    try:
        return ET.parse(path)
    except ET.ParseError as exc:
        raise URDFError(f"'{path}' is not a valid URDF (XML error: {exc})") from exc


def serial_chain(tree: ET.ElementTree, source: str = "URDF") -> list[str]:
    """Names of the movable joints from the root to the tip; raise URDFError where the URDF is not a
    fixed-base serial arm (floating or planar joint, no movable joint, or a branching chain)."""
    root = tree.getroot()
    joints = root.findall("joint")
    rejected = [j.get("name") for j in joints if j.get("type") in REJECTED_TYPES]
    if rejected:
        raise URDFError(
            f"{source} has a floating base or planar joint ({', '.join(rejected)}); robot_envs supports "
            "fixed-base serial arms whose joints are revolute, continuous or prismatic"
        )
    unknown = [f"{j.get('name')} ({j.get('type')})" for j in joints if j.get("type") not in MOVABLE_TYPES + ("fixed",)]
    if unknown:
        raise URDFError(f"{source} has joints of unsupported type: {', '.join(unknown)}; valid: {', '.join(MOVABLE_TYPES + ('fixed',))}")
    movable = [j for j in joints if j.get("type") in MOVABLE_TYPES]
    if not movable:
        raise URDFError(f"{source} has no movable joint; a robot arm needs at least one revolute, continuous or prismatic joint")
    parent_of = {j.find("child").get("link"): j for j in joints}
    # Each movable joint must be an ancestor of the last one: that is what "serial" means here.
    tip_joint = movable[-1]
    chain, link = [], tip_joint.find("child").get("link")
    while link in parent_of:
        joint = parent_of[link]
        if joint.get("type") in MOVABLE_TYPES:
            chain.append(joint.get("name"))
        link = joint.find("parent").get("link")
    chain.reverse()
    if len(chain) != len(movable):
        off = sorted({j.get("name") for j in movable} - set(chain))
        raise URDFError(f"{source} is not a serial chain: movable joints {', '.join(off)} branch off the arm")
    return chain


def tip_link(tree: ET.ElementTree) -> str:
    """The child link of the last movable joint, followed through fixed joints while unambiguous."""
    joints = tree.getroot().findall("joint")
    movable = [j for j in joints if j.get("type") in MOVABLE_TYPES]
    link = movable[-1].find("child").get("link")
    while True:
        fixed_children = [j for j in joints if j.find("parent").get("link") == link and j.get("type") == "fixed"]
        if len(fixed_children) != 1:
            return link
        link = fixed_children[0].find("child").get("link")


def link_names(tree: ET.ElementTree) -> list[str]:
    return [link.get("name") for link in tree.getroot().findall("link")]


def absolutize_meshes(tree: ET.ElementTree, base_dir: str | os.PathLike) -> None:
    """Rewrite relative (and `package://`-relative) mesh file names to absolute paths under base_dir."""
    for mesh in tree.getroot().iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            name = name[len("package://"):]
        if not os.path.isabs(name):
            name = os.path.normpath(os.path.join(base_dir, name))
        mesh.set("filename", name)


def fix_joints(tree: ET.ElementTree, names: list[str]) -> None:
    """Turn the named joints into fixed joints (e.g. the Panda's fingers)."""
    found = set()
    for joint in tree.getroot().findall("joint"):
        if joint.get("name") in names:
            joint.set("type", "fixed")
            for tag in ("limit", "dynamics", "mimic", "axis", "safety_controller"):
                for child in joint.findall(tag):
                    joint.remove(child)
            found.add(joint.get("name"))
    missing = set(names) - found
    if missing:
        raise URDFError(f"cannot fix joints {sorted(missing)}: not in the URDF")


def set_inertials(tree: ET.ElementTree, inertials: Mapping[str, LinkInertial]) -> None:
    """Replace the <inertial> of each named link (origin with no rotation, full inertia tensor)."""
    links = {link.get("name"): link for link in tree.getroot().findall("link")}
    unknown = set(inertials) - set(links)
    if unknown:
        raise URDFError(f"inertials given for links not in the URDF: {sorted(unknown)}")
    for name, value in inertials.items():
        link = links[name]
        for old in link.findall("inertial"):
            link.remove(old)
        inertial = ET.Element("inertial")
        ET.SubElement(inertial, "origin", xyz=" ".join(repr(float(x)) for x in value.com), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=repr(float(value.mass)))
        i = value.inertia
        ET.SubElement(
            inertial, "inertia",
            ixx=repr(i[0][0]), iyy=repr(i[1][1]), izz=repr(i[2][2]), ixy=repr(i[0][1]), ixz=repr(i[0][2]), iyz=repr(i[1][2]),
        )
        link.insert(0, inertial)


def inertial_from_table(mass: float, com, moments) -> LinkInertial:
    """A LinkInertial from (ixx, iyy, izz, ixy, ixz, iyz) as URDFs list them."""
    ixx, iyy, izz, ixy, ixz, iyz = moments
    return LinkInertial(float(mass), tuple(com), ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz)))


def payload_inertial(mass: float, radius: float) -> LinkInertial:
    """A solid sphere of the given mass and radius: I = 2/5 m r² about its centre."""
    i = 0.4 * mass * radius**2
    return LinkInertial(float(mass), (0.0, 0.0, 0.0), ((i, 0.0, 0.0), (0.0, i, 0.0), (0.0, 0.0, i)))


def add_payload(tree: ET.ElementTree, parent_link: str, mass: float, offset=(0.0, 0.0, 0.0), radius: float = 0.03) -> None:
    """Attach a solid-sphere payload link by a fixed joint at `offset` in `parent_link`'s frame."""
    root = tree.getroot()
    if parent_link not in link_names(tree):
        raise URDFError(f"cannot attach a payload to '{parent_link}': no such link")
    link = ET.SubElement(root, "link", name="robot_envs_payload")
    joint = ET.SubElement(root, "joint", name="robot_envs_payload_joint", type="fixed")
    ET.SubElement(joint, "parent", link=parent_link)
    ET.SubElement(joint, "child", link="robot_envs_payload")
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(x)) for x in offset), rpy="0 0 0")
    set_inertials(tree, {"robot_envs_payload": payload_inertial(mass, radius)})
    visual = ET.SubElement(link, "visual")
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "sphere", radius=repr(float(radius)))


def to_string(tree: ET.ElementTree) -> str:
    return ET.tostring(tree.getroot(), encoding="unicode")


def cache_dir() -> Path:
    base = os.environ.get("ROBOT_ENVS_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(tempfile.gettempdir(), f"robot_envs-{os.getuid()}"), "robot_envs"
    )
    path = Path(base)
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_cached(tree: ET.ElementTree, stem: str) -> str:
    """Write the URDF under a content-addressed name (atomic, so parallel processes agree) and return the path."""
    text = '<?xml version="1.0"?>\n' + to_string(tree)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = cache_dir() / f"{stem}-{digest}.urdf"
    if not path.exists():
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".urdf.tmp")
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
        os.replace(tmp, path)
    return str(path)
