"""ASF/AMC (Acclaim; the CMU motion-capture database's own format): the skeleton from an ASF
file, the motion from an AMC file, forward kinematics to joint positions.

Conventions (the Acclaim format as the CMU database uses it, and as public readers such as
AMCParser implement it):
- each bone has a rest ``direction`` (a unit vector in world axes), a ``length``, and an
  ``axis`` (three angles and their order) that defines its local frame C;
- a frame's dof values (in the order the bone's ``dof`` line lists them) give a rotation M in
  that frame, so the bone's global rotation is G = G_parent C M C^-1 and its end sits at
  start + length G direction; a bone starts where its parent ends, the root's children at the
  root's position;
- rotation orders such as ``XYZ`` mean "about X first, then Y, then Z" (R = Rz Ry Rx);
- lengths and the root's translation are in inches divided by the ASF's ``:units length``
  factor (CMU: 0.45, so 1 unit = 5.64 cm); angles in degrees unless ``:units angle rad`` /
  ``:RADIANS`` say otherwise; Y is up. AMC files carry no frame rate (CMU records at 120 Hz).

Each bone becomes a joint at its *start* (the hip joint at the start of the femur, the knee
at the start of the tibia, ...), as BVH conversions of the same data place them, so the BVH
joint map (formats/jointmap.py) maps CMU's bone names onto bml15 too.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from motionsynth.core.errors import MotionFormatError
from motionsynth.core.motion import Motion
from motionsynth.core.skeleton import Skeleton
from motionsynth.formats.bvh import Y_UP_TO_Z_UP, mirror_map
from motionsynth.formats.text import read_text

INCH_M = 0.0254
CMU_FPS = 120.0


@dataclass
class AsfBone:
    name: str
    direction: np.ndarray  # (3,) unit vector, world axes at rest
    length: float  # file units
    axis: np.ndarray  # (3,) angles of the local frame
    axis_order: str  # e.g. "xyz"
    dof: list[str] = field(default_factory=list)  # e.g. ["rx", "ry", "rz"]
    parent: str = ""


@dataclass
class AsfSkeleton:
    bones: dict[str, AsfBone]  # in file order, the root first
    length_unit: float  # the ``:units length`` factor
    degrees: bool
    root_order: list[str]  # e.g. ["tx", "ty", "tz", "rx", "ry", "rz"]
    root_axis: str
    root_position: np.ndarray
    root_orientation: np.ndarray

    def ordered(self) -> list[AsfBone]:
        """The bones parents first (the root, then the hierarchy breadth first)."""
        children: dict[str, list[str]] = {}
        for bone in self.bones.values():
            if bone.parent:
                children.setdefault(bone.parent, []).append(bone.name)
        out, queue = [], ["root"]
        while queue:
            name = queue.pop(0)
            out.append(self.bones[name])
            queue += children.get(name, [])
        return out

    def check_connected(self, path) -> None:
        """Every bone hangs from the root (a loop in :hierarchy leaves some unreachable)."""
        reached = {b.name for b in self.ordered()}
        lost = [name for name in self.bones if name not in reached]
        if lost:
            raise MotionFormatError(
                path, f"ASF bones not connected to the root (a loop in :hierarchy?): {', '.join(lost)}"
            )


def _sections(text: str) -> dict[str, list[list[str]]]:
    """``:keyword`` sections of an ASF file, each a list of tokenised lines (comments dropped)."""
    sections: dict[str, list[list[str]]] = {}
    current = None
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith(":"):
            keyword, *rest = line[1:].split()
            current = sections.setdefault(keyword.lower(), [])
            if rest:
                current.append(rest)
        elif current is not None:
            current.append(line.split())
    return sections


def parse_asf(text: str, path: str | Path = "<asf>") -> AsfSkeleton:
    """Parse an ASF skeleton; a malformed file is a :class:`MotionFormatError`."""
    sections = _sections(text)
    for needed in ("root", "bonedata", "hierarchy"):
        if needed not in sections:
            raise MotionFormatError(path, f"not an ASF skeleton: no :{needed} section")
    units = {line[0].lower(): line[1] for line in sections.get("units", []) if len(line) >= 2}
    try:
        length_unit = float(units.get("length", 1.0))
        root = {line[0].lower(): line[1:] for line in sections["root"]}
        root_order = [v.lower() for v in root.get("order", ["tx", "ty", "tz", "rx", "ry", "rz"])]
        root_axis = root.get("axis", ["XYZ"])[0].lower()
        root_position = np.array([float(v) for v in root.get("position", [0, 0, 0])])
        root_orientation = np.array([float(v) for v in root.get("orientation", [0, 0, 0])])
    except (ValueError, IndexError) as error:
        raise MotionFormatError(path, f"ASF :units or :root section is malformed ({error})") from None
    bones = {"root": AsfBone("root", np.zeros(3), 0.0, root_orientation, root_axis, [])}
    bone: dict = {}
    for line in sections["bonedata"]:
        key = line[0].lower()
        if key == "begin":
            bone = {}
        elif key == "end":
            parsed = _bone(bone, path)
            bones[parsed.name] = parsed
        elif key == "limits" or key.startswith("("):
            continue
        else:
            bone[key] = line[1:]
    for line in sections["hierarchy"]:
        if line[0].lower() in ("begin", "end"):
            continue
        parent, *children = line
        for child in [parent, *children]:
            if child not in bones:
                raise MotionFormatError(path, f"ASF :hierarchy names bone {child!r}, which :bonedata does not define")
        for child in children:
            if child == "root" or bones[child].parent:
                raise MotionFormatError(path, f"ASF :hierarchy gives bone {child!r} a second parent ({parent})")
            bones[child].parent = parent
    orphans = [b.name for b in bones.values() if b.name != "root" and not b.parent]
    if orphans:
        raise MotionFormatError(path, f"ASF bones without a parent in :hierarchy: {', '.join(orphans)}")
    if (not (np.isfinite(length_unit) and length_unit > 0) or len(root_position) != 3 or len(root_orientation) != 3
            or not np.isfinite([*root_position, *root_orientation]).all()):  # fmt: skip
        raise MotionFormatError(path, "ASF :units length must be positive and :root position / orientation 3 numbers")
    degrees = units.get("angle", "deg").lower().startswith("deg")
    rotations = [d for d in root_order if not d.startswith("t")]
    if sorted(d for d in root_order if d.startswith("t")) != ["tx", "ty", "tz"]:
        raise MotionFormatError(path, f"ASF :root order {' '.join(root_order)} lacks TX, TY and TZ")
    _check_rotations(root_axis, rotations, ":root", path)
    skeleton = AsfSkeleton(bones, length_unit, degrees, root_order, root_axis, root_position, root_orientation)
    skeleton.check_connected(path)
    return skeleton


def _bone(values: dict, path) -> AsfBone:
    name = next(iter(values.get("name", ())), None)
    try:
        if name is None:
            raise ValueError("it has no name")
        axis = values.get("axis", ["0", "0", "0", "XYZ"])
        direction = np.array([float(v) for v in values["direction"][:3]])
        if len(direction) != 3 or len(axis) < 3 or not np.isfinite(direction).all() or not direction.any():
            raise ValueError("direction needs 3 numbers, not all zero, and axis 3 angles and an order")
        if not np.isfinite([float(v) for v in [*axis[:3], values["length"][0]]]).all():
            raise ValueError("axis angles and length must be finite")
        bone = AsfBone(
            name=name,
            direction=direction / max(np.linalg.norm(direction), 1e-12),
            length=float(values["length"][0]),
            axis=np.array([float(v) for v in axis[:3]]),
            axis_order=axis[3].lower() if len(axis) > 3 else "xyz",
            dof=[d.lower() for d in values.get("dof", [])],
        )
    except (KeyError, ValueError, IndexError) as error:
        raise MotionFormatError(path, f"ASF bone {name or '?'!r} is malformed ({error})") from None
    _check_rotations(bone.axis_order, bone.dof, f"bone {bone.name}", path)
    return bone


def _check_rotations(order: str, dof: list[str], where: str, path) -> None:
    if sorted(order) != ["x", "y", "z"]:
        raise MotionFormatError(path, f"ASF {where}: axis order {order.upper()!r} is not an order of X, Y and Z")
    unsupported = [d for d in dof if d not in ("rx", "ry", "rz")]
    if unsupported or len(set(dof)) != len(dof):
        raise MotionFormatError(path, f"ASF {where}: dof {' '.join(dof)} (only rx, ry, rz, each once, are supported)")


def parse_amc(text: str, skeleton: AsfSkeleton, path: str | Path = "<amc>") -> tuple[dict[str, np.ndarray], bool]:
    """Per bone, its (T, dof) values in frame order, and whether angles are in degrees."""
    degrees = skeleton.degrees
    frames: list[dict[str, list[float]]] = []
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith(":"):
            degrees = {":DEGREES": True, ":RADIANS": False}.get(line.upper(), degrees)
            continue
        if line.isdigit():
            frames.append({})
            continue
        if not frames:
            raise MotionFormatError(path, f"line {number}: bone values before the first frame number")
        name, *values = line.split()
        try:
            numbers = [float(v) for v in values]
        except ValueError:
            numbers = [float("nan")]
        if not np.isfinite(numbers).all():
            raise MotionFormatError(path, f"line {number}: {name}'s values are not all finite numbers")
        frames[-1][name] = numbers
    if not frames:
        raise MotionFormatError(path, "no frames (an AMC file lists a frame number, then one line per bone)")
    out = {}
    for bone in skeleton.ordered():
        width = len(skeleton.root_order) if bone.name == "root" else len(bone.dof)
        if width == 0:
            continue
        rows = [frame.get(bone.name) for frame in frames]
        bad = next((i for i, r in enumerate(rows) if r is None or len(r) != width), None)
        if bad is not None:
            got = "nothing" if rows[bad] is None else f"{len(rows[bad])} values"
            raise MotionFormatError(path, f"frame {bad + 1}: bone {bone.name} needs {width} values, got {got}")
        out[bone.name] = np.array(rows, dtype=np.float64)
    return out, degrees


def _rotation(order: list[str], values: np.ndarray, degrees: bool) -> Rotation:
    """(T,) rotations from dof values in the listed order (each about a fixed axis, in turn)."""
    letters = "".join(d[1] for d in order)
    return Rotation.from_euler(letters, values, degrees=degrees)


def forward_kinematics(skeleton: AsfSkeleton, values: dict[str, np.ndarray], degrees: bool) -> np.ndarray:
    """(T, B, 3) positions in file units and axes: each bone's start, the root first."""
    bones = skeleton.ordered()
    frames = len(values["root"])
    root = values["root"]
    rotations = [d for d in skeleton.root_order if d.startswith("r")]
    translation = np.stack([root[:, skeleton.root_order.index(f"t{a}")] for a in "xyz"], axis=1)
    frame = Rotation.from_euler(skeleton.root_axis, skeleton.root_orientation, degrees=skeleton.degrees)
    moved = _rotation(rotations, root[:, [skeleton.root_order.index(r) for r in rotations]], degrees)
    glob = {"root": frame * moved * frame.inv()}
    end = {"root": translation + skeleton.root_position}
    start = {"root": end["root"]}
    for bone in bones[1:]:
        local = Rotation.from_euler(bone.axis_order, bone.axis, degrees=skeleton.degrees)
        if bone.dof:
            m = _rotation(bone.dof, values[bone.name], degrees)
            g = glob[bone.parent] * local * m * local.inv()
        else:
            g = glob[bone.parent]
        glob[bone.name] = g
        start[bone.name] = end[bone.parent]
        end[bone.name] = start[bone.name] + bone.length * g.apply(np.tile(bone.direction, (frames, 1)))
    return np.stack([start[b.name] for b in bones], axis=1)


def find_asf(amc: Path) -> Path:
    """The ASF beside an AMC file: CMU's ``<subject>.asf`` for ``<subject>_<trial>.amc``, or the
    only ASF in the folder."""
    named = amc.with_name(f"{amc.stem.split('_')[0]}.asf")
    if named.is_file():
        return named
    others = sorted(amc.parent.glob("*.asf"))
    if len(others) == 1:
        return others[0]
    found = ", ".join(p.name for p in others) or "none"
    raise MotionFormatError(
        amc, f"cannot tell which skeleton it uses: no {named.name} beside it (ASF files there: {found}); pass asf="
    )


def read_amc(
    path: str | Path, *, asf: str | Path | None = None, fps: float = CMU_FPS, unit_scale: float | None = None
) -> Motion:
    """An AMC motion on its ASF skeleton (found beside it unless ``asf`` is given), in metres,
    Z up. ``fps``: AMC files carry none (CMU: 120 Hz); ``unit_scale``: metres per file unit
    (default 0.0254 / the ASF's ``:units length``)."""
    path = Path(path)
    asf_path = Path(asf) if asf is not None else find_asf(path)
    skeleton = parse_asf(read_text(asf_path), asf_path)
    values, degrees = parse_amc(read_text(path), skeleton, path)
    if not (np.isfinite(fps) and fps > 0):
        raise MotionFormatError(path, f"fps must be a positive number, got {fps}")
    scale = INCH_M / skeleton.length_unit if unit_scale is None else unit_scale
    positions = forward_kinematics(skeleton, values, degrees) @ Y_UP_TO_Z_UP.T * scale
    bones = skeleton.ordered()
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    motion_skeleton = Skeleton(
        name=f"asf:{len(names)}",
        joint_names=tuple(names),
        parents=tuple(index[b.parent] if b.parent else -1 for b in bones),
        mirror=mirror_map(names),
    )
    subject, _, trial = path.stem.partition("_")
    metadata = {
        "asf": str(asf_path),
        "unit_scale": float(scale),
        "fps_source": "given" if fps != CMU_FPS else "assumed: CMU's 120 Hz",
    }
    return Motion(
        positions=positions.astype(np.float32),
        fps=float(fps),
        skeleton=motion_skeleton,
        labels={},
        subject=subject or None,
        source=str(path),
        metadata={**metadata, "trial": trial} if trial else metadata,
    )
